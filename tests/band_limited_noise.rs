//! Sensor noise as real loggers deliver it: low-pass filtered (anti-aliasing, a CAN sensor's own
//! filter). Runs with nothing hidden whose torque and lateral-acceleration noise is white noise
//! through a 10 Hz low-pass, scaled to the white-noise demo's standard deviation (0.05 Nm, 0.01 g):
//! the diagnosis must call it noise, with a measurement floor close to the error the true model
//! leaves.

use std::sync::atomic::AtomicBool;

use steertune::analysis::diagnose::{diagnose, Conclusion, DiagnoseConfig};
use steertune::analysis::fit::{self, FitData};
use steertune::model::{Params, G, P};
use steertune::signal::butter_lowpass2;
use steertune::stats::Rng;
use steertune::synth::{generate, NoiseModel, SynthConfig};

/// White noise through a one-way 2nd-order Butterworth at `fc`, scaled to standard deviation `std`.
fn band_limited(n: usize, fs: f64, fc: f64, std: f64, rng: &mut Rng) -> Vec<f64> {
    let mut x: Vec<f64> = (0..n + 200).map(|_| rng.normal()).collect();
    butter_lowpass2(fc, fs).unwrap().filter_in_place(&mut x, [0.0, 0.0]).unwrap();
    let x = x.split_off(200);
    let s = (x.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    x.iter().map(|v| v * std / s).collect()
}

fn truth() -> Params {
    // The hidden-effect tests' moved car, nothing hidden.
    let mut t = Params::nominal();
    for (p, f) in [
        (P::PinionRadius, 1.08),
        (P::YawInertia, 0.90),
        (P::PacejkaD, 1.05),
        (P::AssistTMin, 1.12),
        (P::AssistGain, 0.92),
        (P::SteerTrail, 1.10),
        (P::LiftLever, 0.93),
    ] {
        t[p] *= f;
    }
    t
}

#[test]
fn band_limited_noise_is_called_noise_with_a_floor_at_the_true_model_s_error() {
    let truth = truth();
    let mut cfg = SynthConfig::new(truth, "band-limited noise control");
    cfg.speeds_kmh = vec![20.0, 40.0, 60.0];
    cfg.cone_distances_m = vec![35.0, 55.0];
    cfg.start_x_m = 20.0;
    cfg.seed = 30;
    // Everything realistic except the output noise, which is added below, band-limited.
    cfg.noise = NoiseModel { torque_std_nm: 0.0, lat_acc_std_g: 0.0, yaw_rate_std_dps: 0.0, ..NoiseModel::realistic() };
    let mut recs = generate(&cfg).expect("synthetic recordings");
    let mut rng = Rng::new(77);
    for r in &mut recs {
        let n = r.len();
        let fs = 1.0 / steertune::signal::median_step(&r.time_s).unwrap();
        let ay = band_limited(n, fs, 10.0, 0.01 * G, &mut rng);
        let td = band_limited(n, fs, 10.0, 0.05, &mut rng);
        r.lat_acc_mps2.iter_mut().flatten().zip(&ay).for_each(|(v, e)| *v += e);
        if let Some(t) = r.steer_torque_nm.as_mut() {
            t.iter_mut().zip(&td).for_each(|(v, e)| *v += e);
        }
    }
    let data = FitData::new(&recs).expect("prepared");
    let d = diagnose(&data, &Params::nominal(), &DiagnoseConfig::default(), &mut |_| {}, &AtomicBool::new(false)).expect("diagnosis");
    let at_truth = fit::rms(&data, &truth, 1e-3).expect("replay of the truth");
    let (fa, ft) = (d.floor.lat_acc_g.unwrap(), d.floor.torque_nm.unwrap());
    let (ta, tt) = (at_truth.lat_acc_g.unwrap(), at_truth.torque_nm.unwrap());
    eprintln!("floor {fa:.5} g {ft:.4} Nm; true model leaves {ta:.5} g {tt:.4} Nm; {}", d.summary);
    assert!(d.candidates.iter().all(|c| !c.significant), "{}", d.summary);
    assert_eq!(d.verdict, None, "{}", d.summary);
    assert_eq!(d.conclusion, Conclusion::Noise, "{}", d.summary);
    for (f, t, what) in [(fa, ta, "lateral acceleration"), (ft, tt, "torque")] {
        assert!(f / t < 1.5 && t / f < 1.5, "{what}: floor {f} against the true model's error {t}");
    }
}
