//! The path a new user takes on a real car, with no expert flag: a data-sheet preset, recordings
//! without a torque channel at the limit, `diagnose` with its defaults. Generated with the same
//! physics as the held-out race car of docs/MODEL.md §11.9: a human-like preview driver at
//! 60-80 km/h through tight lane changes (b = 25-35 m, a = 6 m, above 1 g), road-wheel angle, lateral
//! acceleration, yaw rate and speed at 100 Hz, no torque channel, sensor zero points that a real
//! logger has, and tyres that saturate. The data sheet gives the mass, wheelbase, centre of
//! gravity and steering ratio; the truth differs from its other defaults as a real car would.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use steertune::analysis::diagnose::{diagnose, DiagnoseConfig};
use steertune::analysis::fit::{self, validate, FitConfig, FitData, FIT_MAX_DT};
use steertune::data::Recording;
use steertune::model::{Params, G, P};
use steertune::synth::limit;

fn race_car() -> steertune::car::Car {
    limit::data_sheet()
}

fn truth(sheet: &Params, saturation: f64) -> Params {
    limit::truth(sheet, saturation)
}

fn logged(params: &Params, cone_distances: &[f64], seed: u64) -> Vec<Recording> {
    limit::logged(params, cone_distances, seed).expect("synthetic runs")
}

fn peak_g(recs: &[Recording]) -> f64 {
    recs.iter().flat_map(|r| r.lat_acc_mps2.iter().flatten()).fold(0.0f64, |m, a| m.max(a.abs())) / G
}

#[test]
fn the_default_diagnosis_names_tyre_saturation_at_the_limit_without_a_torque_channel_and_keeps_the_ratio() {
    let car = race_car();
    let sheet = car.preset.params;
    let t = truth(&sheet, 0.7);
    let train = logged(&t, &[25.0, 30.0, 35.0], 11);
    let valid = logged(&t, &[27.5, 32.5], 12);
    let seconds: f64 = train.iter().map(|r| r.time_s[r.len() - 1] - r.time_s[0]).sum();
    let peak = peak_g(&train);
    eprintln!("{} runs, {seconds:.0} s, peak {peak:.2} g", train.len());
    assert!(peak >= 1.0, "the runs must reach the limit: {peak:.2} g");
    let data = FitData::new(&train).unwrap();
    let vdata = FitData::new(&valid).unwrap();
    assert!(data.measured() && !data.has_torque());

    let cfg = DiagnoseConfig {
        fit: FitConfig { free: Vec::new(), ..FitConfig::default() },
        given: Some(car.given()),
        ..DiagnoseConfig::default()
    };
    let t0 = Instant::now();
    let d = diagnose(&data, &sheet, &cfg, &mut |_| {}, &AtomicBool::new(false)).expect("diagnosis");
    eprintln!("diagnosis in {:.2} s: {:?} — {}", t0.elapsed().as_secs_f64(), d.verdict, d.summary);
    for c in &d.candidates {
        eprintln!("  {} {:.3} {} {}", c.effect, c.explained_fraction, c.significant, c.evidence);
    }
    for h in &d.baseline.held {
        eprintln!("  held {} = {}: {}", h.name, h.value, h.reason);
    }
    // The data sheet kept: the steering ratio is given, so it is held, not fitted.
    assert_eq!(d.baseline.params[P::PinionRadius], sheet[P::PinionRadius]);
    assert!(d.baseline.held.iter().any(|h| h.name == "pinion_radius"));
    // Only what the data can see: nothing that acts through the torque is free, nothing free is undetermined.
    for f in &d.baseline.free {
        let p = P::from_name(f.name).unwrap();
        assert!(fit::is_lateral(p), "{} is free without a torque channel", f.name);
        assert!(f.determined, "{} left free but not determined", f.name);
    }
    // No torque effect is a candidate.
    assert!(d.candidates.iter().all(|c| !["column_friction", "speed_assist", "wheel_inertia"].contains(&c.effect)));
    assert_eq!(d.verdict, Some("tyre_saturation"), "{}", d.summary);

    // Adding it: the unseen runs' error falls by at least 30 %.
    let found = d.candidate("tyre_saturation").unwrap();
    // The zero points found, on the model that fits (at the limit the linear baseline, many times
    // the floor, leans on every free term).
    let deg = |p: P| found.params[p].to_degrees();
    assert!((deg(P::YawRateBias) - limit::YAW_RATE_BIAS_DPS).abs() < 0.1, "yaw-rate bias {} deg/s", deg(P::YawRateBias));
    assert!((deg(P::AngleOffset) - limit::ANGLE_OFFSET_DEG).abs() < 0.25, "angle offset {} deg", deg(P::AngleOffset));
    // The tyre's grip and stiffness come back apart (MODEL.md §3.1): the grip within 5 %.
    assert!(
        (found.params[P::PacejkaD] / t[P::PacejkaD] - 1.0).abs() < 0.05,
        "grip {} against {}",
        found.params[P::PacejkaD],
        t[P::PacejkaD]
    );
    assert!((found.params[P::Saturation] - 0.7).abs() < 0.1, "saturation {}", found.params[P::Saturation]);
    let before = validate::validate(&data, &vdata, &d.baseline.params, FIT_MAX_DT).unwrap().validation;
    let after = validate::validate(&data, &vdata, &found.params, FIT_MAX_DT).unwrap().validation;
    eprintln!(
        "validation: {:.4} g, {:.3} deg/s -> {:.4} g, {:.3} deg/s",
        before.lat_acc_g.unwrap(),
        before.yaw_rate_dps.unwrap(),
        after.lat_acc_g.unwrap(),
        after.yaw_rate_dps.unwrap()
    );
    let (b, a) = (before.lat_acc_g.unwrap(), after.lat_acc_g.unwrap());
    assert!(a <= 0.7 * b, "{b} -> {a}");
    assert_eq!(found.params[P::PinionRadius], sheet[P::PinionRadius]);
}

#[test]
fn below_the_limit_without_torque_the_default_fit_keeps_the_data_sheet_and_recovers_the_tyre_and_zero_points() {
    // The same car with linear tyres, lateral acceleration and yaw rate but no torque: the
    // default fit keeps the data sheet, recovers the tyre and finds the gyro's zero point.
    let car = race_car();
    let sheet = car.preset.params;
    let t = truth(&sheet, 0.0);
    let train = logged(&t, &[30.0, 35.0], 21);
    let data = FitData::new(&train).unwrap();
    let (res, used) = fit::fit_default(
        &data,
        &sheet,
        &car.given(),
        &FitConfig { free: Vec::new(), ..FitConfig::default() },
        &mut |_| {},
        &AtomicBool::new(false),
    )
    .unwrap();
    assert!(!used.use_torque || !data.has_torque());
    assert_eq!(res.params[P::PinionRadius], sheet[P::PinionRadius]);
    assert!(res.free.iter().all(|f| f.determined), "{:?}", res.free);
    let rel = |p: P| res.params[p] / t[p] - 1.0;
    // The linear tyre sees B and D only through the cornering stiffness (eq. 8): that is what the
    // fit of pacejka_d must recover.
    let cf = |p: &Params| steertune::model::tyre::effective_cornering_stiffness(p).0;
    let rel_cf = cf(&res.params) / cf(&t) - 1.0;
    eprintln!("front cornering stiffness {rel_cf:+.3}, yaw_inertia {:+.3}", rel(P::YawInertia));
    assert!(rel_cf.abs() < 0.05, "front cornering stiffness off by {rel_cf:.3}");
    assert!((res.params[P::YawRateBias].to_degrees() - limit::YAW_RATE_BIAS_DPS).abs() < 0.05);
}
