//! On synthetic recordings with a hidden effect of MODEL.md §12 and base
//! parameters moved 3-15 % away from the starting preset, `diagnose` (from that preset) names the
//! hidden effect and that effect's signature statistic agrees; fitting with it cuts the RMS of the affected signal by at least half and to
//! within 1.5x the noise floor; its parameters come back within 20 %. A control set with nothing
//! hidden gives no verdict and not every signature agrees; two hidden effects are found one after the other.
//!
//! Expected values are the truth the data were generated from. The noise floor is what the true
//! parameter set itself leaves on the same noisy recordings (the best any fit can do); RMS values
//! are taken after the 2 Hz filter of MODEL.md §8, as `fit` reports them.
//!
//! Data design: 20, 40 and 60 km/h at b = 35 and 55 m (speed separates lift from trail, relaxation
//! from yaw inertia, speed-dependent assist from the map; 60 km/h reaches 0.55 g, where the tyres
//! saturate), realistic measurement noise, recordings starting 20 m before the first cone. Each
//! case has its own seed; `SEED_OFFSET=N cargo test --test hidden_effect` reruns them on other
//! noise realisations (0, 100 and 200 pass).
//!
//! The closed loop drives at a constant speed, so an effect of the longitudinal acceleration
//! (`long_load_transfer`) cannot show in those runs: its case adds a minute of braked corners
//! (`DriveConfig::corners`: braking at 0.35-0.6 g into turns, accelerating out) to the same runs.

use std::sync::atomic::AtomicBool;

use steertune::analysis::diagnose::{diagnose, Conclusion, DiagnoseConfig, Diagnosis};
use steertune::analysis::fit::{self, FitConfig, FitData, FitResult, Rms, DEFAULT_FREE};
use steertune::analysis::residual::{self, ResidualReport};
use steertune::model::effects::Signal;
use steertune::model::{EffectDef, Params, EFFECTS, P};
use steertune::synth::drive::{generate_drive, DriveConfig};
use steertune::synth::{generate, NoiseModel, SynthConfig};

/// Each effect of MODEL.md §12 at a realistic magnitude. Relaxation 0.6 m and a roll gradient of
/// 0.01 rad/(m/s^2) (5.6 deg/g) are a family car's; 0.95 of the Magic Formula's fall-off is close
/// to a real tyre; the assist factor lowers the assist by a quarter from 20 to 60 km/h; 0.05 kg m^2
/// is a steering wheel with its column; an offset of 1 deg on the steering wheel, 0.01 g and 0.2 Nm
/// are what a logger shows before zeroing.
const HIDDEN: &[(&str, &[(P, f64)])] = &[
    ("column_friction", &[(P::FrictionTorque, 0.3)]),
    ("tyre_relaxation", &[(P::RelaxationLength, 0.6)]),
    ("tyre_saturation", &[(P::Saturation, 0.95)]),
    ("accel_offset", &[(P::AccelOffset, 0.5)]),
    ("body_roll", &[(P::RollGradient, 0.01)]),
    ("speed_assist", &[(P::AssistSpeedFactor, 0.045)]),
    ("wheel_inertia", &[(P::SteeringWheelInertia, 0.05)]),
    ("sensor_offsets", &[(P::AngleOffset, 0.0175), (P::LatAccOffset, 0.1), (P::TorqueOffset, 0.2)]),
    ("axle_balance", &[(P::RearStiffnessRatio, 0.3)]),
    // A family car's centre of gravity: 0.55 m above the road.
    ("long_load_transfer", &[(P::EffectiveCgHeight, 0.55)]),
    // 40 mm of the 55 mm total trail is the contact patch's (Pacejka ch. 3: 20-40 mm on a car tyre).
    ("pneumatic_trail", &[(P::PneumaticTrail, 0.04)]),
    // 150 N on the rack, 1.5 Nm at the pinion before the assist shares it.
    ("rack_friction", &[(P::RackFriction, 150.0)]),
];

/// Effects whose hidden case needs other data than a car's manoeuvres, tested in their own file:
/// a road's bank needs a road (a banked curve, a lap with bank and grade).
const ELSEWHERE: &[(&str, &str)] = &[("road_bank", "tests/road_bank.rs")];

/// How the true car differs from the starting preset (paper-nominal): every parameter of the
/// default free set, by 3 to 15 %, both ways.
const MOVED: &[(P, f64)] = &[
    (P::PinionRadius, 1.08),
    (P::YawInertia, 0.90),
    (P::PacejkaD, 1.05),
    (P::AssistTMin, 1.12),
    (P::AssistGain, 0.92),
    (P::SteerTrail, 1.10),
    (P::LiftLever, 0.93),
];

fn start() -> Params {
    Params::nominal()
}

fn truth_with(effects: &[(P, f64)]) -> Params {
    let mut t = start();
    for &(p, f) in MOVED {
        t[p] *= f;
    }
    for &(p, v) in effects {
        t[p] = v;
    }
    t
}

fn dataset(truth: &Params, seed: u64) -> FitData {
    FitData::new(&lane_changes(truth, seed)).expect("prepared recordings")
}

fn lane_changes(truth: &Params, seed: u64) -> Vec<steertune::data::Recording> {
    let mut cfg = SynthConfig::new(*truth, "hidden-effect test car");
    cfg.speeds_kmh = vec![20.0, 40.0, 60.0];
    cfg.cone_distances_m = vec![35.0, 55.0];
    cfg.start_x_m = 20.0;
    cfg.seed = seed;
    generate(&cfg).expect("synthetic recordings")
}

/// The lane changes and a minute of braked corners (the speed changes at up to 0.6 g).
fn dataset_with_corners(truth: &Params, seed: u64) -> FitData {
    dataset_with_corners_measured(truth, seed, DriveConfig::corners(*truth, "").noise)
}

/// The same with the corners measured by `noise`.
fn dataset_with_corners_measured(truth: &Params, seed: u64, noise: NoiseModel) -> FitData {
    let mut recs = lane_changes(truth, seed);
    let mut drive = DriveConfig::corners(*truth, "hidden-effect test car");
    drive.seed = seed;
    drive.noise = noise;
    recs.push(generate_drive(&drive).expect("corners").recording);
    FitData::new(&recs).expect("prepared recordings")
}

/// The lane changes and two wider ones (4.5 m at 50 and 60 km/h, about 0.8 g) that take the
/// tyres towards their peak: a tyre with a real peak (MODEL.md §3.1) is nearly linear at the
/// 0.55 g of the standard runs (about 5 % short of linear), as real tyres are.
fn dataset_to_the_limit(truth: &Params, seed: u64) -> FitData {
    let mut recs = lane_changes(truth, seed);
    let mut cfg = SynthConfig::new(*truth, "hidden-effect test car");
    cfg.speeds_kmh = vec![50.0, 60.0];
    cfg.cone_distances_m = vec![35.0];
    cfg.cone_offset_m = 4.5;
    cfg.start_x_m = 20.0;
    cfg.seed = seed + 1000;
    recs.extend(generate(&cfg).expect("synthetic recordings"));
    FitData::new(&recs).expect("prepared recordings")
}

/// The lane changes with the torque measured by the EPS's own torsion-bar sensor (a car's bus)
/// instead of a measurement wheel: what is below the bar shows, what is above it does not.
fn dataset_at_the_torsion_bar(truth: &Params, seed: u64) -> FitData {
    let mut cfg = SynthConfig::new(*truth, "hidden-effect test car");
    cfg.speeds_kmh = vec![20.0, 40.0, 60.0];
    cfg.cone_distances_m = vec![35.0, 55.0];
    cfg.start_x_m = 20.0;
    cfg.seed = seed;
    cfg.torque_sensor = steertune::model::TorqueSensor::TorsionBar;
    FitData::new(&generate(&cfg).expect("synthetic recordings")).expect("prepared recordings")
}

/// The data of an effect's case: the lane changes, with the braked corners for an effect of the
/// longitudinal acceleration and wider lane changes for the tyre's limit.
fn dataset_for(name: &str, truth: &Params, seed: u64) -> FitData {
    match name {
        "long_load_transfer" => dataset_with_corners(truth, seed),
        "tyre_saturation" | "pneumatic_trail" => dataset_to_the_limit(truth, seed),
        "rack_friction" => dataset_at_the_torsion_bar(truth, seed),
        _ => dataset(truth, seed),
    }
}

fn never() -> AtomicBool {
    AtomicBool::new(false)
}

fn run_diagnose(data: &FitData, from: &Params) -> Diagnosis {
    diagnose(data, from, &DiagnoseConfig::default(), &mut |_| {}, &never()).expect("diagnosis")
}

fn ranking(d: &Diagnosis) -> String {
    d.candidates
        .iter()
        .map(|c| format!("{} {:.3}{}", c.effect, c.explained_fraction, if c.significant { "*" } else { "" }))
        .collect::<Vec<_>>()
        .join(", ")
}

fn signal_rms(r: &Rms, s: Signal) -> f64 {
    match s {
        Signal::LatAcc => r.lat_acc_g.unwrap(),
        Signal::Torque => r.torque_nm.expect("torque channel"),
        Signal::Angle => unreachable!("an angle effect is judged on the signals it moves"),
    }
}

/// Fit from the starting preset with the effect switched on at its typical size: the user's
/// "add it and watch the error fall".
fn fit_with(data: &FitData, e: &EffectDef) -> FitResult {
    let mut p = start();
    for (&q, &t) in e.params.iter().zip(e.typical) {
        p[q] = t;
    }
    fit::fit(data, &p, &FitConfig::default(), &mut |_| {}, &never()).expect("fit with the effect")
}

fn check_hidden(name: &str, seed: u64) {
    let seed = seed + std::env::var("SEED_OFFSET").ok().and_then(|v| v.parse::<u64>().ok()).unwrap_or(0);
    let (_, values) = HIDDEN.iter().find(|(n, _)| *n == name).expect("listed effect");
    let e = EffectDef::by_name(name).expect("known effect");
    let truth = truth_with(values);
    let data = dataset_for(name, &truth, seed);
    let floor = fit::rms(&data, &truth, 1e-3).expect("replay of the truth");

    let d = run_diagnose(&data, &start());
    assert_eq!(d.verdict, Some(name), "{name}: ranking {}", ranking(&d));
    assert_eq!(d.conclusion, Conclusion::Found);
    let best = &d.candidates[0];
    assert!(best.significant, "{name}: {best:?}");
    // Its own signature, computed from the baseline residual independently of the refit, points
    // its way.
    assert!(best.agrees, "{name}: the signature does not agree: {}", best.evidence);
    // Found and agreeing: its "present" sentence, which names the effect's own numbers.
    assert!(!best.evidence.contains("although") && !best.evidence.starts_with("no "), "{name}: {}", best.evidence);
    println!("{name}: evidence: {}", best.evidence);
    for w in d.candidates.windows(2) {
        assert!(w[0].explained_fraction >= w[1].explained_fraction, "{name}: candidates not sorted: {}", ranking(&d));
    }

    let with = fit_with(&data, e);
    let base = &d.baseline.rms_after;
    // The affected signal: of those the effect touches, the one it spoils most.
    let touched: Vec<Signal> = if e.touches.contains(&Signal::Angle) { vec![Signal::LatAcc, Signal::Torque] } else { e.touches.to_vec() };
    let affected = touched
        .iter()
        .copied()
        .max_by(|&a, &b| (signal_rms(base, a) / signal_rms(&floor, a)).total_cmp(&(signal_rms(base, b) / signal_rms(&floor, b))))
        .expect("an effect touches a signal");
    let (b, a, f) = (signal_rms(base, affected), signal_rms(&with.rms_after, affected), signal_rms(&floor, affected));
    assert!(a <= 0.5 * b, "{name}: {affected:?} RMS {b:.5} -> {a:.5} (floor {f:.5}) is not cut by half");
    assert!(a <= 1.5 * f, "{name}: {affected:?} RMS {a:.5} is not within 1.5x the noise floor {f:.5}");
    for s in [Signal::LatAcc, Signal::Torque] {
        let (a, f) = (signal_rms(&with.rms_after, s), signal_rms(&floor, s));
        assert!(a <= 1.5 * f, "{name}: {s:?} RMS {a:.5} after the fit, floor {f:.5}");
    }
    let errors: Vec<String> = values.iter().map(|&(p, v)| format!("{} {:+.1} %", p.name(), 100.0 * (with.value(p) / v - 1.0))).collect();
    println!(
        "{name}: explains {:.3}; {affected:?} {b:.5} -> {a:.5} (cut {:.0} %, {:.2}x floor); {}",
        best.explained_fraction,
        100.0 * (1.0 - a / b),
        a / f,
        errors.join(", ")
    );
    for &(p, v) in *values {
        let got = with.value(p);
        assert!((got - v).abs() <= 0.2 * v.abs(), "{name}: {} fitted {got:.5}, truth {v:.5}", p.name());
    }
    // The error falls iteration by iteration, and the history ends where the fit ends.
    let h = &with.history;
    assert!(h.len() >= 2 && h[0].iteration == 0);
    assert!(h.windows(2).all(|w| w[1].cost < w[0].cost), "{name}: cost history not falling");
    let last = h[h.len() - 1].rms_torque_nm.expect("torque");
    let end = with.rms_after.torque_nm.expect("torque");
    assert!((last - end).abs() <= 0.05 * end, "{name}: history ends at {last}, fit at {end}");
}

#[test]
fn every_effect_of_the_library_has_a_hidden_effect_case() {
    for e in EFFECTS {
        if let Some((_, file)) = ELSEWHERE.iter().find(|(n, _)| *n == e.name) {
            let text = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file)).expect("its test file");
            assert!(text.contains(&format!("\"{}\"", e.name)), "{file} does not diagnose {}", e.name);
            continue;
        }
        let case = HIDDEN.iter().find(|(n, _)| *n == e.name);
        assert!(case.is_some(), "{} has no hidden-effect test", e.name);
        let (_, values) = case.expect("checked");
        for &p in e.params {
            assert!(values.iter().any(|&(q, v)| q == p && v != 0.0), "{}: {} is not hidden", e.name, p.name());
        }
    }
    for &(p, f) in MOVED {
        let change = (f - 1.0f64).abs();
        assert!((0.03..=0.15).contains(&change), "{} moved by {change}", p.name());
        assert!(DEFAULT_FREE.contains(&p), "{} is moved but not fitted by default", p.name());
    }
}

#[test]
fn hidden_column_friction() {
    check_hidden("column_friction", 11);
}

#[test]
fn residual_report_tells_structure_from_noise() {
    let data = dataset(&truth_with(&[(P::FrictionTorque, 0.3)]), 22);
    let without = residual::analyse(&data, &truth_with(&[])).expect("residual");
    let with = residual::analyse(&data, &truth_with(&[(P::FrictionTorque, 0.3)])).expect("residual");
    let td = |r: &ResidualReport| r.torque.clone().expect("torque checks");
    // Missing friction leaves a torque residual that is not white and follows the steering rate.
    assert!(without.structured && td(&without).kappa > 5.0, "kappa {}", td(&without).kappa);
    assert!(td(&without).whiteness.outside_fraction > 0.5);
    let peak_rate = td(&without).vs_rate.values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(peak_rate > 0.3, "cross-correlation with the steering rate {peak_rate}");
    // The true model leaves noise.
    assert!(!with.structured, "kappa {} / {}", with.lat_acc.as_ref().unwrap().kappa, td(&with).kappa);
    assert!(td(&with).vs_rate.values.iter().all(|v| v.abs() < 0.1));
    // Summaries by phase (all four occur in a double lane change) and by speed (three speeds).
    let phases: Vec<&str> = without.by_phase.iter().map(|g| g.group.as_str()).collect();
    assert_eq!(phases, ["straight", "build-up", "peak lateral acceleration", "steering reversal"]);
    assert_eq!(without.by_speed.len(), 3);
    let total: usize = without.by_phase.iter().map(|g| g.samples).sum();
    assert_eq!(total, data.samples());
    // Friction follows the sign of the steering rate, which the driver's small corrections flip on
    // the straights too: every phase shows it (raw RMS near the friction torque). The true model
    // leaves the 0.05 Nm sensor noise, and on the straights a little more: there the rate hovers
    // around zero and the sign of a rate differentiated from a 0.5 deg encoder is uncertain.
    for (a, b) in without.by_phase.iter().zip(&with.by_phase) {
        let (a, b) = (a.torque_rms_nm.expect("torque"), b.torque_rms_nm.expect("torque"));
        assert!(a > 0.2 && b < 0.1, "{a} against {b}: {:?}", with.by_phase);
    }
}

#[test]
fn recordings_without_torque_are_fitted_on_what_they_have() {
    let truth = truth_with(&[]);
    let mut cfg = SynthConfig::new(truth, "no torque sensor");
    cfg.speeds_kmh = vec![20.0, 50.0];
    cfg.start_x_m = 20.0;
    let mut recs = generate(&cfg).expect("recordings");
    for r in &mut recs {
        r.steer_torque_nm = None;
    }
    let data = FitData::new(&recs).expect("prepared");
    let res = fit::fit(&data, &start(), &FitConfig::default(), &mut |_| {}, &never()).expect("fit");
    assert!(res.rms_after.torque_nm.is_none());
    assert!(res.warnings.iter().any(|w| w.contains("no recording has a torque channel")), "{:?}", res.warnings);
    // The lateral parameters still come out.
    assert!((res.value(P::PinionRadius) / truth[P::PinionRadius] - 1.0).abs() < 0.02);
    let d = run_diagnose(&data, &start());
    // An effect that acts only through the torque cannot be seen without it: it is not tried.
    for e in ["column_friction", "speed_assist", "wheel_inertia"] {
        assert!(d.candidate(e).is_none(), "{e} is a candidate without a torque channel");
    }
    assert!(d.verdict.is_none(), "{:?}", d.verdict);
}

#[test]
fn a_cancelled_fit_stops_and_says_so() {
    let data = dataset(&truth_with(&[]), 23);
    let cancel = AtomicBool::new(true);
    let res = fit::fit(&data, &start(), &FitConfig::default(), &mut |_| {}, &cancel).expect("fit");
    assert_eq!(res.status, fit::FitStatus::Cancelled);
    assert_eq!(res.history.len(), 1, "only the start was evaluated");
    assert_eq!(res.params, start());
    let d = diagnose(&data, &start(), &DiagnoseConfig::default(), &mut |_| {}, &cancel).expect("diagnosis");
    assert!(d.cancelled && d.verdict.is_none());
}

#[test]
fn hidden_tyre_relaxation() {
    check_hidden("tyre_relaxation", 12);
}

#[test]
fn hidden_tyre_saturation() {
    check_hidden("tyre_saturation", 13);
}

#[test]
fn hidden_accel_offset() {
    check_hidden("accel_offset", 14);
}

#[test]
fn hidden_body_roll() {
    check_hidden("body_roll", 15);
}

#[test]
fn hidden_speed_assist() {
    check_hidden("speed_assist", 16);
}

#[test]
fn hidden_wheel_inertia() {
    check_hidden("wheel_inertia", 17);
}

#[test]
fn hidden_sensor_offsets() {
    check_hidden("sensor_offsets", 18);
}

#[test]
fn hidden_axle_balance() {
    check_hidden("axle_balance", 19);
}

#[test]
fn hidden_long_load_transfer() {
    check_hidden("long_load_transfer", 24);
}

#[test]
fn hidden_pneumatic_trail() {
    check_hidden("pneumatic_trail", 111);
}

#[test]
fn hidden_rack_friction() {
    check_hidden("rack_friction", 112);
}

#[test]
fn control_with_nothing_hidden_has_no_verdict() {
    let data = dataset(&truth_with(&[]), 20);
    let d = run_diagnose(&data, &start());
    assert_eq!(d.verdict, None, "ranking {}", ranking(&d));
    assert_eq!(d.conclusion, Conclusion::Noise, "{}", d.summary);
    assert!(d.summary.contains("looks like noise"), "{}", d.summary);
    assert!(d.candidates.iter().all(|c| !c.significant));
    // The signatures are statistics, not constants: on data without any effect some do not agree.
    let agreeing: Vec<&str> = d.candidates.iter().filter(|c| c.agrees).map(|c| c.effect).collect();
    println!("control: signatures agreeing: {agreeing:?}");
    assert!(agreeing.len() < d.candidates.len(), "every signature agrees on data without an effect: {agreeing:?}");
    // In particular the two threshold tests (a correlation, a t statistic) stay below threshold.
    for name in ["accel_offset", "sensor_offsets"] {
        let c = d.candidate(name).expect("candidate");
        assert!(!c.agrees, "{name} agrees on data without it: {}", c.evidence);
    }
    // Each sentence follows its own statistic (issue 35): not significant and agreeing is "too
    // small", not "absent"; not agreeing is its absent sentence.
    for c in &d.candidates {
        let e = EffectDef::by_name(c.effect).expect("effect");
        if c.agrees {
            assert!(
                c.evidence.starts_with("too small to be significant, although its signature points its way"),
                "{}: {}",
                c.effect,
                c.evidence
            );
        } else if e.touches.iter().any(|&s| s != Signal::Torque) || data.has_torque() {
            assert!(!c.evidence.contains("points its way"), "{}: {}", c.effect, c.evidence);
        }
    }
}

/// The braked corners alone do not make the load transfer: with nothing hidden the same data give
/// no verdict, whether the speed is measured exactly or by the 10 Hz GPS (whose lag reads as a
/// transfer of the wrong sign, which h >= 0 cannot take; see
/// `cg_height_comes_from_the_speed_and_a_held_gps_speed_reads_as_less_transfer`). Its signature is
/// a sign statistic: on such data it comes out either way.
#[test]
fn control_with_braked_corners_and_nothing_hidden_has_no_verdict() {
    let seed = 26 + std::env::var("SEED_OFFSET").ok().and_then(|v| v.parse::<u64>().ok()).unwrap_or(0);
    let realistic = DriveConfig::corners(truth_with(&[]), "").noise;
    for (label, noise) in [("exact speed", NoiseModel { gps_rate_hz: 0.0, gps_speed_std_kmh: 0.0, ..realistic }), ("GPS speed", realistic)]
    {
        let data = dataset_with_corners_measured(&truth_with(&[]), seed, noise);
        let d = run_diagnose(&data, &start());
        let c = d.candidate("long_load_transfer").expect("candidate");
        println!("control with corners, {label}: {}; long_load_transfer: {}", ranking(&d), c.evidence);
        assert!(!c.significant, "{label}: {}", c.evidence);
        assert_eq!(d.verdict, None, "{label}: ranking {}", ranking(&d));
    }
}

#[test]
fn two_hidden_effects_are_found_one_after_the_other() {
    let values = [(P::FrictionTorque, 0.3), (P::RearStiffnessRatio, 0.3)];
    let data = dataset(&truth_with(&values), 21);
    let first = run_diagnose(&data, &start());
    let a = first.verdict.expect("a first effect");
    assert!(a == "column_friction" || a == "axle_balance", "first verdict {a}: {}", ranking(&first));
    // Add it (with what its refit found) and ask again.
    let with_a = first.candidate(a).expect("candidate").params;
    let second = run_diagnose(&data, &with_a);
    let b = second.verdict.expect("a second effect");
    assert_ne!(a, b);
    assert!(b == "column_friction" || b == "axle_balance", "second verdict {b}: {}", ranking(&second));
    assert!(second.candidates.iter().all(|c| c.effect != a), "an effect already in the model is not a candidate");
    // With both in the model nothing is left to find, and both parameters are the truth's.
    let with_both = second.candidate(b).expect("candidate").params;
    let third = run_diagnose(&data, &with_both);
    assert_eq!(third.verdict, None, "ranking {}", ranking(&third));
    for (p, v) in values {
        let got = third.baseline.value(p);
        assert!((got - v).abs() <= 0.2 * v, "{} fitted {got}, truth {v}", p.name());
    }
}

#[test]
fn saturation_and_load_transfer_are_found_one_after_the_other() {
    // What a car at the limit leaves: saturating tyres, and braking into the
    // corners moving load between the axles. The first pass names one, the second (with it in the
    // model) the other, and the lateral-acceleration error falls after each.
    let values = [(P::Saturation, 0.95), (P::EffectiveCgHeight, 0.55)];
    let names = ["tyre_saturation", "long_load_transfer"];
    let seed = 25 + std::env::var("SEED_OFFSET").ok().and_then(|v| v.parse::<u64>().ok()).unwrap_or(0);
    let data = dataset_with_corners(&truth_with(&values), seed);
    let first = run_diagnose(&data, &start());
    let a = first.verdict.expect("a first effect");
    assert!(names.contains(&a), "first verdict {a}: {}", ranking(&first));
    let with_a = first.candidate(a).expect("candidate").params;
    let second = run_diagnose(&data, &with_a);
    let b = second.verdict.expect("a second effect");
    assert!(names.contains(&b) && b != a, "second verdict {b} after {a}: {}", ranking(&second));
    let with_both = second.candidate(b).expect("candidate").params;
    let third = run_diagnose(&data, &with_both);
    let e = [
        first.baseline.rms_after.lat_acc_g.unwrap(),
        second.baseline.rms_after.lat_acc_g.unwrap(),
        third.baseline.rms_after.lat_acc_g.unwrap(),
    ];
    println!(
        "saturation + load transfer: {a} then {b}; ay RMS {:.5} -> {:.5} -> {:.5} g; third pass: {}",
        e[0],
        e[1],
        e[2],
        ranking(&third)
    );
    assert!(e[1] < 0.8 * e[0] && e[2] < 0.8 * e[1], "ay RMS {e:?}");
    for (p, v) in values {
        let got = third.baseline.value(p);
        println!("  {} fitted {got:.4}, truth {v}", p.name());
        assert!((got - v).abs() <= 0.2 * v, "{} fitted {got}, truth {v}", p.name());
    }
}

/// The braked corners are the replay of the true model: without noise, replaying the truth gives
/// the recording back (up to the replay's smoothing of the angle and of ax across the pieces'
/// seams, where the car drives straight), and the same car without the load transfer misses it by
/// far more.
#[test]
fn braked_corners_are_the_truth_s_replay() {
    let truth = truth_with(&[(P::EffectiveCgHeight, 0.55)]);
    let mut cfg = DriveConfig::corners(truth, "corners");
    cfg.noise = NoiseModel::none();
    let rec = generate_drive(&cfg).expect("corners").recording;
    let data = FitData::new(std::slice::from_ref(&rec)).expect("prepared");
    let same = fit::rms(&data, &truth, 1e-3).expect("replay");
    let without = fit::rms(&data, &truth.with(P::EffectiveCgHeight, 0.0), 1e-3).expect("replay");
    let peak_ay = rec.lat_acc_mps2.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs())) / 9.81;
    let dv: Vec<f64> = rec.speed_mps.windows(2).map(|w| (w[1] - w[0]) / 0.01).collect();
    let peak_brake = -dv.iter().copied().fold(0.0f64, f64::min) / 9.81;
    println!(
        "corners: peak ay {peak_ay:.2} g, braking up to {peak_brake:.2} g; ay RMS truth {:.5} g, without the transfer {:.5} g",
        same.raw_lat_acc_g.unwrap(),
        without.raw_lat_acc_g.unwrap()
    );
    assert!((0.4..0.7).contains(&peak_ay) && (0.5..0.65).contains(&peak_brake), "{peak_ay} g, {peak_brake} g");
    assert!(same.raw_lat_acc_g.unwrap() < 5e-4, "{same:?}");
    assert!(without.raw_lat_acc_g.unwrap() > 10.0 * same.raw_lat_acc_g.unwrap(), "{without:?} against {same:?}");
}

#[test]
fn noise_none_is_the_model_and_realistic_noise_has_the_advertised_size() {
    let truth = truth_with(&[]);
    let mut cfg = SynthConfig::new(truth, "noise check");
    cfg.speeds_kmh = vec![30.0, 50.0];
    cfg.cone_distances_m = vec![35.0];
    cfg.noise = NoiseModel::none();
    let exact = generate(&cfg).expect("noise-free recordings");
    // Exact nominal speed, no remnant, no quantisation: replaying the truth gives the recording back
    // (up to the replay's smoothing of the angle and the driver's 10 ms steps).
    assert!(exact.iter().all(|r| r.speed_mps.iter().all(|&v| (v - r.speed_mps[0]).abs() < 1e-12)));
    let data = FitData::new(&exact).expect("prepared");
    let rms = fit::rms(&data, &truth, 1e-3).expect("replay");
    assert!(rms.raw_lat_acc_g.unwrap() < 5e-4 && rms.raw_torque_nm.expect("torque") < 0.01, "{rms:?}");
    cfg.noise = NoiseModel::realistic();
    let noisy = generate(&cfg).expect("noisy recordings");
    let data = FitData::new(&noisy).expect("prepared");
    let rms = fit::rms(&data, &truth, 1e-3).expect("replay");
    assert!((rms.raw_lat_acc_g.unwrap() / 0.01 - 1.0).abs() < 0.1, "{rms:?}");
    assert!((rms.raw_torque_nm.expect("torque") / 0.05 - 1.0).abs() < 0.1, "{rms:?}");
    // The fit's coarser replay step (the rack mode's bound, not 1 ms) changes nothing visible.
    let coarse = fit::rms(&data, &truth, fit::FIT_MAX_DT).expect("replay");
    assert!((coarse.torque_nm.expect("torque") / rms.torque_nm.expect("torque") - 1.0).abs() < 0.01, "{coarse:?} against {rms:?}");
    assert!((coarse.lat_acc_g.unwrap() / rms.lat_acc_g.unwrap() - 1.0).abs() < 0.01);
    // The noise estimate of the fit finds the same levels.
    assert!((data.noise.lat_acc_mps2 / (0.01 * 9.81) - 1.0).abs() < 0.1, "{:?}", data.noise);
    assert!((data.noise.torque_nm / 0.05 - 1.0).abs() < 0.1, "{:?}", data.noise);
    // GPS: the speed changes at most every 0.1 s, and the mean is off the nominal speed by < 3 %.
    for r in &noisy {
        let changes = r.speed_mps.windows(2).filter(|w| w[0] != w[1]).count();
        assert!(changes <= r.len() / 10 + 1, "{} speed changes in {} samples", changes, r.len());
        let mean = r.speed_mps.iter().sum::<f64>() / r.len() as f64 * 3.6;
        let nominal = r.test_speed_kmh().expect("test speed");
        assert!((mean / nominal - 1.0).abs() <= 0.031, "mean {mean} km/h for {nominal}");
    }
}

/// Speed figures of fit and diagnosis (not a timed test): `cargo test --release --test hidden_effect -- --ignored --nocapture`.
#[test]
#[ignore]
fn speed_figures() {
    use std::time::Instant;
    let mut cfg = SynthConfig::new(truth_with(&[(P::FrictionTorque, 0.3)]), "speed");
    cfg.speeds_kmh = vec![20.0, 30.0, 40.0, 50.0];
    let recs = generate(&cfg).expect("recordings");
    let data = FitData::new(&recs).expect("prepared");
    let secs: f64 = recs.iter().map(|r| r.time_s[r.len() - 1] - r.time_s[0]).sum();
    // Time between accepted iterations of a full fit (one Jacobian of 7 parameters x 8 runs, in
    // parallel, plus the trial step).
    let mut stamps = Vec::new();
    let t0 = Instant::now();
    let res = fit::fit(&data, &start(), &FitConfig::default(), &mut |_| stamps.push(Instant::now()), &never()).expect("fit");
    let whole = t0.elapsed().as_secs_f64();
    let one = (stamps[stamps.len() - 1] - stamps[0]).as_secs_f64() / (stamps.len() - 1).max(1) as f64;
    let t0 = Instant::now();
    let mut marks: Vec<(String, f64)> = Vec::new();
    let d = diagnose(
        &data,
        &start(),
        &DiagnoseConfig::default(),
        &mut |p| {
            use steertune::analysis::diagnose::Progress;
            let label = match p {
                Progress::Screened { .. } => "screened".to_string(),
                Progress::CandidateStarted { effect, .. } => format!("start {effect}"),
                Progress::CandidateDone { effect, .. } => format!("done {effect}"),
                _ => return,
            };
            marks.push((label, t0.elapsed().as_secs_f64()));
        },
        &never(),
    )
    .expect("diagnosis");
    let diag = t0.elapsed().as_secs_f64();
    println!("diagnose steps: {}", marks.iter().map(|(l, t)| format!("{l} {t:.2}")).collect::<Vec<_>>().join(", "));
    println!("{} runs, {secs:.0} s of data, {} threads", recs.len(), rayon::current_num_threads());
    println!("fit: {} iterations in {whole:.2} s, {one:.3} s per iteration ({:?})", stamps.len() - 1, res.status);
    println!("diagnose: {diag:.2} s, verdict {:?}", d.verdict);
    println!("  baseline history: {}", d.baseline.history.iter().map(|i| format!("{:.1}", i.cost)).collect::<Vec<_>>().join(" "));
    for c in &d.candidates {
        println!("  {} explains {:.3} refitted {}", c.effect, c.explained_fraction, c.refitted);
    }
    for c in d.candidates.iter().filter(|c| c.refitted) {
        let h = &c.fit.as_ref().expect("refit").history;
        println!("  {} history: {}", c.effect, h.iter().map(|i| format!("{:.1}", i.cost)).collect::<Vec<_>>().join(" "));
    }
}

/// The measurement floor the library estimates from the recordings alone (sensor noise levels and
/// the angle encoder's resolution, propagated through the replay) is the error the true parameters
/// actually leave on recordings generated with them: an independent check, since the generator
/// drives the car in closed loop and quantises and perturbs its signals on its own.
#[test]
fn the_measurement_floor_is_the_error_the_true_model_leaves() {
    for (seed, effects) in [(30, vec![]), (31, vec![(P::FrictionTorque, 0.3)])] {
        let truth = truth_with(&effects);
        let data = dataset(&truth, seed);
        let floor = residual::measurement_floor(&data, &truth).unwrap();
        let actual = residual::analyse(&data, &truth).unwrap().rms;
        let ratio = |f: f64, a: f64| f / a;
        for (name, f, a) in [
            ("ay", floor.lat_acc_g.unwrap(), actual.lat_acc_g.unwrap()),
            ("Td", floor.torque_nm.unwrap(), actual.torque_nm.unwrap()),
            ("yaw rate", floor.yaw_rate_dps.unwrap(), actual.yaw_rate_dps.unwrap()),
        ] {
            let r = ratio(f, a);
            eprintln!("seed {seed}: {name} floor {f:.5}, true model {a:.5} (ratio {r:.2})");
            assert!((0.7..=1.4).contains(&r), "{name}: floor {f} against the true model's {a}");
        }
    }
}

/// cg_height is what the braked corners determine: from the exact speed the fit of h alone (from
/// 0.3 m) finds the truth; from the 10 Hz GPS speed held by the logger it finds less, since the
/// held speed lags the true one by half a GPS period (0.05 s): while braking the replay's vx is
/// too high (more lateral acceleration for the angle), while accelerating too low, which is what
/// a load transfer of the opposite sign does.
#[test]
fn cg_height_comes_from_the_speed_and_a_held_gps_speed_reads_as_less_transfer() {
    let truth = truth_with(&[(P::EffectiveCgHeight, 0.55)]);
    let realistic = NoiseModel { speed_spread: 0.0, ..NoiseModel::realistic() };
    let mut got = Vec::new();
    for (label, noise) in [
        ("no noise", NoiseModel::none()),
        ("exact speed", NoiseModel { gps_rate_hz: 0.0, gps_speed_std_kmh: 0.0, ..realistic }),
        ("10 Hz GPS speed", realistic),
    ] {
        let mut cfg = DriveConfig::corners(truth, "corners");
        cfg.noise = noise;
        let rec = generate_drive(&cfg).expect("corners").recording;
        let data = FitData::new(std::slice::from_ref(&rec)).expect("prepared");
        let fc = FitConfig { free: vec![P::EffectiveCgHeight], ..FitConfig::default() };
        let res = fit::fit(&data, &truth.with(P::EffectiveCgHeight, 0.3), &fc, &mut |_| {}, &never()).expect("fit");
        let floor = fit::rms(&data, &truth, 1e-3).expect("replay");
        println!(
            "{label}: cg_height {:.4} m; ay RMS {:.5} g, the truth's {:.5} g",
            res.value(P::EffectiveCgHeight),
            res.rms_after.lat_acc_g.unwrap(),
            floor.lat_acc_g.unwrap()
        );
        got.push(res.value(P::EffectiveCgHeight));
    }
    assert!((got[0] / 0.55 - 1.0).abs() < 0.02 && (got[1] / 0.55 - 1.0).abs() < 0.02, "{got:?}");
    assert!(got[2] < 0.55 && got[2] > 0.8 * 0.55, "{got:?}");
}
