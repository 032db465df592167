//! Benchmark of `fmi2DoStep` through the C API of an exported FMU, as a simulator calls it:
//! `cargo run --release -p steertune-fmu --example dostep_bench`. Per step: set the angle and speed,
//! `fmi2DoStep`, get the torque. Prints the median over repetitions.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Instant;

use common::{export_and_load, Instance, OK};
use steertune::export::interface::{VR_STEERING_WHEEL_ANGLE, VR_STEERING_WHEEL_TORQUE, VR_VEHICLE_SPEED};
use steertune::preset::Preset;

fn main() {
    let (preset, _) = Preset::resolve("paper-nominal").expect("bundled preset");
    let fmu = export_and_load(&preset, &preset.params);
    for (h, label) in [(1e-3, "1 kHz"), (1e-2, "100 Hz")] {
        let steps = (20.0 / h) as usize;
        let mut per_step: Vec<f64> = (0..7)
            .map(|_| {
                let inst = Instance::of(&fmu);
                assert_eq!(inst.setup(0.0, None), OK);
                assert_eq!(inst.enter(), OK);
                assert_eq!(inst.set(&[VR_VEHICLE_SPEED], &[50.0 / 3.6]), OK);
                assert_eq!(inst.exit(), OK);
                let t0 = Instant::now();
                for k in 0..steps {
                    let t = k as f64 * h;
                    inst.set(&[VR_STEERING_WHEEL_ANGLE], &[0.5 * (std::f64::consts::PI * t).sin()]);
                    assert_eq!(inst.step(t, h), OK);
                    std::hint::black_box(inst.get(&[VR_STEERING_WHEEL_TORQUE]).unwrap());
                }
                t0.elapsed().as_secs_f64() / steps as f64
            })
            .collect();
        per_step.sort_by(f64::total_cmp);
        let med = per_step[per_step.len() / 2];
        println!(
            "fmi2DoStep at {label} (step {} ms), nominal car at 50 km/h, with fmi2SetReal + fmi2GetReal: {:.2} us per step = {:.3} % of real time",
            h * 1e3,
            med * 1e6,
            100.0 * med / h
        );
    }
}
