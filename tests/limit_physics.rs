//! Physics at the limit and the derived quantities of the simulated car (issue 35, MODEL.md §3.1,
//! §5.1, §5.7).
//!
//! - A slow ramp steer to 320 deg at 60 km/h on the paper's car with `tyre_saturation`: the
//!   lateral acceleration ends within 0.85-1.05 Dpac g (the tyre's own peak friction), at
//!   kappa 0.5 and 1; with `pneumatic_trail` the aligning torque peaks before the front force
//!   does (the steering goes light before the car lets go).
//! - The derived steady-state gains (`model::derived`) equal a constant-steer replay's within 1 %
//!   at 30, 60, 90 and 120 km/h on three presets (the replay starts straight and steers in, so
//!   it reaches the steady state through the model's own dynamics).
//!
//! Expected values come from the tyre's definition (the peak Dpac Fz) and from the replay of the
//! same model; nothing is pasted from a run.

use steertune::data::Recording;
use steertune::model::derived::{derive, steady_state};
use steertune::model::{Input, Model, Params, TorqueSensor, G, P};
use steertune::preset::Preset;
use steertune::sim::replay::{replay_with_step, ReplayInput};
use steertune::sim::stepper::advance;

/// One sample of a ramp steer: time, ay, front force, the tyres' aligning torque.
type Sample = (f64, f64, f64, f64);

/// A ramp of the steering wheel from 0 to `theta_end` (rad) over `duration` s at `speed` (m/s),
/// stepped at 10 ms: (time, ay, front force, the tyres' aligning torque) at every step. The
/// tyres' aligning torque is Talign without the lift torque of eq. 23 (the kingpin geometry's,
/// which grows with the wheel angle whatever the tyre does).
fn ramp_steer(p: &Params, speed: f64, theta_end: f64, duration: f64) -> Vec<Sample> {
    let model = Model::new(p).expect("valid parameters");
    let h = 0.01;
    let rate = theta_end / duration;
    let mut x = model.equilibrium(&Input { vx: speed, ..Input::default() });
    let mut out = Vec::new();
    let n = (duration / h).round() as usize;
    for k in 0..=n {
        let t = k as f64 * h;
        let input = |f: f64| Input { theta: rate * (t + f * h), theta_dot: rate, vx: speed, ..Input::default() };
        let o = model.outputs(&x, &input(0.0));
        let lift = p[P::LiftLever] * (p[P::Mass] * G * p[P::CgToRear] / p.wheelbase()) * o.delta.sin();
        out.push((t, o.ay, o.front_force, o.aligning - lift));
        x = advance(&model, &x, h, 10, input);
    }
    out
}

#[test]
fn the_tyres_grip_ends_at_their_peak_friction_and_the_steering_goes_light_first() {
    let d = Params::nominal()[P::PacejkaD];
    for kappa in [0.5, 1.0] {
        let p = Params::nominal().with(P::Saturation, kappa).with(P::PneumaticTrail, 0.03);
        let run = ramp_steer(&p, 60.0 / 3.6, 320f64.to_radians(), 32.0);
        let ay_max = run.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
        let limit = ay_max / (d * G);
        assert!((0.85..=1.05).contains(&limit), "kappa {kappa}: lateral-acceleration limit {:.3} g = {limit:.3} D g", ay_max / G);
        // The aligning torque peaks before the front force does.
        let argmax = |f: &dyn Fn(&Sample) -> f64| run.iter().max_by(|a, b| f(a).total_cmp(&f(b))).map(|r| r.0).unwrap();
        let (t_align, t_force) = (argmax(&|r| r.3), argmax(&|r| r.2));
        assert!(t_align < t_force - 0.5, "kappa {kappa}: aligning torque peaks at {t_align:.2} s, front force at {t_force:.2} s");
        // And falls by more than a tenth before the force peaks (the wheel goes light).
        let peak_align = run.iter().map(|r| r.3).fold(f64::MIN, f64::max);
        let at_force_peak = run.iter().find(|r| r.0 == t_force).unwrap().3;
        assert!(at_force_peak < 0.9 * peak_align, "kappa {kappa}: {at_force_peak} against {peak_align}");
    }
    // The paper's linear tyre has no limit: the same ramp goes far beyond D g.
    let lin = ramp_steer(&Params::nominal(), 60.0 / 3.6, 320f64.to_radians(), 32.0);
    assert!(lin.iter().map(|r| r.1.abs()).fold(0.0, f64::max) > 2.0 * d * G);
}

#[test]
fn the_rear_s_grip_is_its_own_whatever_the_axle_balance() {
    // With axle_balance the rear is stiffer per load, not grippier: the limit stays at D g, where
    // scaling the rear's peak by 1 + k would have carried more (issue 35).
    let d = Params::nominal()[P::PacejkaD];
    let p = Params::nominal().with(P::Saturation, 1.0).with(P::RearStiffnessRatio, 0.44);
    let run = ramp_steer(&p, 60.0 / 3.6, 320f64.to_radians(), 32.0);
    let ay_max = run.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    assert!(ay_max <= 1.0001 * d * G, "{:.4} g", ay_max / G);
}

/// A recording that steers in from straight over 1 s to `theta` and holds it for 19 s.
fn constant_steer(theta: f64, speed: f64) -> Recording {
    let mut r = Recording::new("constant steer");
    let n = 2001;
    r.time_s = (0..n).map(|k| k as f64 * 0.01).collect();
    // A smooth step: half a sine period up to 1 s, then constant.
    r.steer_angle_rad =
        r.time_s.iter().map(|&t| if t < 1.0 { theta * 0.5 * (1.0 - (std::f64::consts::PI * t).cos()) } else { theta }).collect();
    r.speed_mps = vec![speed; n];
    r.lat_acc_mps2 = Some(vec![0.0; n]);
    r.steer_torque_nm = Some(vec![0.0; n]);
    r
}

#[test]
fn the_derived_gains_are_the_simulated_car_s() {
    for name in ["paper-nominal", "peugeot-3008-fit", "rav4-2017-datasheet"] {
        let p = Preset::resolve(name).expect("bundled preset").0.params;
        let model = Model::new(&p).expect("valid preset");
        let d = derive(&p, &[30.0, 60.0, 90.0, 120.0]);
        for a in &d.at_speeds {
            let u = a.speed_kmh / 3.6;
            let ay = a.operating_point_g * G;
            let theta = steady_state(&p, u, ay).expect("within the grip").theta;
            let input = ReplayInput::from_recording(&constant_steer(theta, u), 0.0).expect("replay input");
            let run = replay_with_step(&model, &input, 1e-3).expect("replay");
            let last = run.lat_acc.len() - 1;
            let (ay_sim, r_sim) = (run.lat_acc[last], run.yaw_rate[last]);
            let rel = |x: f64, y: f64| (x / y - 1.0).abs();
            let ay_gain = ay_sim / theta / G * 100f64.to_radians();
            assert!(
                rel(ay_gain, a.lat_acc_gain_g_per_100deg) < 0.01,
                "{name} at {} km/h: replay {ay_gain:.4} g/100deg, derived {:.4}",
                a.speed_kmh,
                a.lat_acc_gain_g_per_100deg
            );
            assert!(
                rel(r_sim / theta, a.yaw_rate_gain_per_s) < 0.01,
                "{name} at {} km/h: replay {:.4} 1/s, derived {:.4}",
                a.speed_kmh,
                r_sim / theta,
                a.yaw_rate_gain_per_s
            );
            // The rigid formula u^2/((L + K u^2) i) leaves out the torsion bar's twist: at highway
            // speeds it is off by far more than the test's tolerance (issue 35: 10-16 %).
            let k = d.understeer_gradient_rad_per_mps2;
            let rigid = u * u / ((d.wheelbase_m + k * u * u) * d.steering_ratio) / G * 100f64.to_radians();
            println!("{name} at {} km/h: replay {ay_gain:.4} g/100deg, rigid formula {rigid:.4}", a.speed_kmh);
            if a.speed_kmh >= 90.0 {
                assert!(rel(rigid, ay_gain) > 0.05, "{name} at {} km/h: the twist matters ({rigid:.4} vs {ay_gain:.4})", a.speed_kmh);
            }
        }
    }
}

#[test]
fn friction_above_the_torsion_bar_is_felt_at_the_wheel_but_not_read_by_the_bar() {
    // A steering sweep replayed twice, with and without column friction: at a measurement wheel
    // the driver's torque carries the friction (it flips with the rate, Tc = 0.5 Nm); the EPS's own
    // torsion-bar sensor reads the same Ts either way (the angle is the input, and the friction
    // sits above the bar). Rack friction, below the bar, reaches both.
    let mut rec = constant_steer(0.0, 60.0 / 3.6);
    rec.steer_angle_rad = rec.time_s.iter().map(|&t| 0.1 * (2.0 * std::f64::consts::PI * 0.5 * t).sin()).collect();
    let replay = |p: &Params, sensor: TorqueSensor| {
        let mut r = rec.clone();
        r.set_meta(steertune::data::schema::META_TORQUE_SENSOR, sensor.name());
        let input = ReplayInput::from_recording(&r, 0.0).expect("input");
        replay_with_step(&Model::new(p).expect("valid"), &input, 1e-3).expect("replay").torque
    };
    let base = Params::nominal();
    let friction = base.with(P::FrictionTorque, 0.5);
    let max_diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let at_wheel = max_diff(&replay(&base, TorqueSensor::Wheel), &replay(&friction, TorqueSensor::Wheel));
    let at_bar = max_diff(&replay(&base, TorqueSensor::TorsionBar), &replay(&friction, TorqueSensor::TorsionBar));
    assert!((at_wheel - 0.5).abs() < 0.01, "the wheel reads the friction: {at_wheel}");
    assert!(at_bar < 1e-12, "the bar does not: {at_bar}");
    let rack = base.with(P::RackFriction, 150.0);
    let at_bar = max_diff(&replay(&base, TorqueSensor::TorsionBar), &replay(&rack, TorqueSensor::TorsionBar));
    assert!(at_bar > 0.1, "rack friction below the bar reaches it: {at_bar}");
}

/// A minute of braked corners of a car whose tyres' load sensitivity is `n` and whose centre of
/// gravity is 0.5 m up, measured without noise, the speed exact or held from a 10 Hz GPS (the
/// usual logger), with or without a longitudinal accelerometer (the exact specific force).
fn braked_corners(n: f64, accelerometer: bool, gps: bool) -> steertune::analysis::fit::FitData {
    use steertune::synth::drive::{generate_drive, DriveConfig};
    use steertune::synth::NoiseModel;
    let truth = Params::nominal().with(P::TyreLoadSensitivity, n).with(P::EffectiveCgHeight, 0.5);
    let mut cfg = DriveConfig::corners(truth, "corners");
    cfg.noise = NoiseModel::none();
    let mut rec = generate_drive(&cfg).expect("corners").recording;
    let h = 0.01;
    let v = rec.speed_mps.clone();
    let ax: Vec<f64> = (0..v.len())
        .map(|k| (v[(k + 1).min(v.len() - 1)] - v[k.saturating_sub(1)]) / (h * ((k + 1).min(v.len() - 1) - k.saturating_sub(1)) as f64))
        .collect();
    if gps {
        rec.speed_mps = (0..v.len()).map(|k| v[k - k % 10]).collect();
    }
    if accelerometer {
        rec.extra.push(("long_acc_mps2".into(), ax));
    }
    steertune::analysis::fit::FitData::new(&[rec]).expect("prepared")
}

#[test]
fn the_fitted_height_is_the_effective_one_and_the_accelerometer_drives_the_transfer() {
    use std::sync::atomic::AtomicBool;
    use steertune::analysis::fit::{fit, FitConfig};
    let fit_h = |data: &steertune::analysis::fit::FitData| {
        let cfg = FitConfig { free: vec![P::EffectiveCgHeight], use_torque: false, ..FitConfig::default() };
        let start = Params::nominal().with(P::EffectiveCgHeight, 0.3);
        let res = fit(data, &start, &cfg, &mut |_| {}, &AtomicBool::new(false)).expect("fit");
        (res.value(P::EffectiveCgHeight), res.warnings)
    };
    // Tyres of load sensitivity 0.9 and h = 0.5 m, fitted with the model's n = 0.7: the outputs see
    // n h, so the height found is the effective n h / 0.7 = 0.643 m.
    let (h, warnings) = fit_h(&braked_corners(0.9, true, false));
    assert!((h / (0.9 * 0.5 / 0.7) - 1.0).abs() < 0.03, "effective height {h:.4} m, expected {:.4}", 0.9 * 0.5 / 0.7);
    assert!(!warnings.iter().any(|w| w.contains("longitudinal accelerometer")), "{warnings:?}");
    let (h, _) = fit_h(&braked_corners(0.7, true, false));
    assert!((h / 0.5 - 1.0).abs() < 0.03, "with n right, the true height: {h:.4} m");
    // A speed held from a 10 Hz GPS lags: its derivative drives the transfer late and reads as a
    // lower height (MODEL.md §12.1); the accelerometer's specific force does not lag, so the
    // height comes out nearer the truth, and without it the fit says what drove the transfer.
    let (h_acc, _) = fit_h(&braked_corners(0.7, true, true));
    let (h_gps, warnings) = fit_h(&braked_corners(0.7, false, true));
    println!("held GPS speed: {h_acc:.4} m with the accelerometer, {h_gps:.4} m without");
    assert!((h_acc - 0.5).abs() < (h_gps - 0.5).abs(), "the accelerometer helps: {h_acc:.4} against {h_gps:.4}");
    assert!(warnings.iter().any(|w| w.contains("no longitudinal accelerometer")), "{warnings:?}");
}

#[test]
fn a_fitted_value_no_car_has_is_flagged() {
    use std::sync::atomic::AtomicBool;
    use steertune::analysis::fit::{fit, FitConfig, FitData};
    use steertune::synth::{generate, SynthConfig};
    // Lane changes of a car whose accelerometer reads as if 4 m ahead of the centre of gravity (on a
    // 2.6 m wheelbase: no car's sensor is there; some other effect would be speaking through it).
    let truth = Params::nominal().with(P::AccelOffset, 4.0);
    let mut cfg = SynthConfig::new(truth, "flag");
    cfg.speeds_kmh = vec![40.0, 60.0];
    cfg.cone_distances_m = vec![35.0];
    let data = FitData::new(&generate(&cfg).expect("recordings")).expect("prepared");
    let fc = FitConfig { free: vec![P::AccelOffset], ..FitConfig::default() };
    let res = fit(&data, &Params::nominal().with(P::AccelOffset, 0.5), &fc, &mut |_| {}, &AtomicBool::new(false)).expect("fit");
    assert!((res.value(P::AccelOffset) - 4.0).abs() < 0.3, "{}", res.value(P::AccelOffset));
    let flag = res.warnings.iter().find(|w| w.starts_with("accel_offset")).unwrap_or_else(|| panic!("{:?}", res.warnings));
    assert!(flag.contains("within its wheelbase") && flag.contains("-2.6 to 2.6 m"), "{flag}");
    // A plausible one is not flagged.
    let truth = Params::nominal().with(P::AccelOffset, 0.8);
    let mut cfg = SynthConfig::new(truth, "no flag");
    cfg.speeds_kmh = vec![40.0, 60.0];
    cfg.cone_distances_m = vec![35.0];
    let data = FitData::new(&generate(&cfg).expect("recordings")).expect("prepared");
    let res = fit(&data, &Params::nominal().with(P::AccelOffset, 0.5), &fc, &mut |_| {}, &AtomicBool::new(false)).expect("fit");
    assert!(!res.warnings.iter().any(|w| w.starts_with("accel_offset")), "{:?}", res.warnings);
}
