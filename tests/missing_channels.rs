//! Recordings that lack a response channel are fitted on what they have (docs/MODEL.md §15.7):
//! a car with a gyro but no lateral accelerometer, and an EPS log of torque, angle and speed only.
//! The missing output is simulated, not compared, and the metrics that need it say unavailable.
//! Generated with the same physics as the other default-path tests (`synth::limit`).

use std::sync::atomic::AtomicBool;

use steertune::analysis::diagnose::{diagnose, DiagnoseConfig};
use steertune::analysis::fit::{self, validate, FitConfig, FitData, FIT_MAX_DT};
use steertune::data::Recording;
use steertune::model::{Params, P};
use steertune::synth::{generate, limit, SynthConfig};

fn without_lat_acc(mut recs: Vec<Recording>) -> Vec<Recording> {
    for r in &mut recs {
        r.lat_acc_mps2 = None;
    }
    recs
}

#[test]
fn a_gyro_without_an_accelerometer_still_names_tyre_saturation_at_the_limit_and_keeps_the_ratio() {
    let car = limit::data_sheet();
    let sheet = car.preset.params;
    let t = limit::truth(&sheet, 0.7);
    let train = without_lat_acc(limit::logged(&t, &[25.0, 30.0, 35.0], 11).unwrap());
    let valid = without_lat_acc(limit::logged(&t, &[27.5, 32.5], 12).unwrap());
    let data = FitData::new(&train).unwrap();
    let vdata = FitData::new(&valid).unwrap();
    assert!(!data.has_lat_acc() && data.has_yaw_rate());

    // The metrics that are slopes on a measured lateral acceleration are unavailable, in words.
    let m = steertune::metrics::of_recording(&train[0]).unwrap_err().to_string();
    assert!(m.contains("unavailable") && m.contains("lateral acceleration"), "{m}");

    let cfg = DiagnoseConfig {
        fit: FitConfig { free: Vec::new(), ..FitConfig::default() },
        given: Some(car.given()),
        ..DiagnoseConfig::default()
    };
    let d = diagnose(&data, &sheet, &cfg, &mut |_| {}, &AtomicBool::new(false)).expect("diagnosis");
    eprintln!("{:?} — {}", d.verdict, d.summary);
    for c in &d.candidates {
        eprintln!("  {} {:.3} {} {}", c.effect, c.explained_fraction, c.significant, c.evidence);
    }
    // Nothing compared in ay: its RMS is absent, not zero or NaN.
    assert_eq!(d.baseline.rms_after.lat_acc_g, None);
    // The accelerometer's zero point is not a free parameter when there is no accelerometer.
    assert!(d.baseline.free.iter().all(|f| f.name != "lat_acc_offset"), "{:?}", d.baseline.free);
    assert!(d.baseline.free.iter().all(|f| f.determined), "{:?}", d.baseline.free);
    assert_eq!(d.baseline.params[P::PinionRadius], sheet[P::PinionRadius]);
    assert_eq!(d.verdict, Some("tyre_saturation"), "{}", d.summary);

    let found = d.candidate("tyre_saturation").unwrap();
    // The gyro's zero point, on the model that fits (at the limit the linear baseline, many times
    // the floor, leans on every free term).
    assert!(
        (found.params[P::YawRateBias].to_degrees() - limit::YAW_RATE_BIAS_DPS).abs() < 0.1,
        "{}",
        found.params[P::YawRateBias].to_degrees()
    );
    // The tyre's grip and stiffness come back apart (MODEL.md §3.1).
    assert!(
        (found.params[P::PacejkaD] / t[P::PacejkaD] - 1.0).abs() < 0.05,
        "grip {} against {}",
        found.params[P::PacejkaD],
        t[P::PacejkaD]
    );
    let before = validate::validate(&data, &vdata, &d.baseline.params, FIT_MAX_DT).unwrap().validation;
    let after = validate::validate(&data, &vdata, &found.params, FIT_MAX_DT).unwrap().validation;
    let (b, a) = (before.yaw_rate_dps.unwrap(), after.yaw_rate_dps.unwrap());
    eprintln!("validation yaw rate {b:.3} -> {a:.3} deg/s");
    assert!(a <= 0.7 * b, "{b} -> {a}");
}

#[test]
fn an_eps_log_of_torque_angle_and_speed_is_fitted_on_the_torque_alone() {
    // A steering rig's log: torque, angle and speed, no inertial sensor. The truth's assist is 25 %
    // stronger than the start's; the torque alone must show it.
    let start = Params::nominal();
    let mut truth = start;
    truth[P::AssistGain] *= 1.25;
    let mut cfg = SynthConfig::new(truth, "eps-log");
    cfg.speeds_kmh = vec![40.0, 60.0, 80.0];
    cfg.seed = 5;
    let mut recs = generate(&cfg).unwrap();
    for r in &mut recs {
        r.lat_acc_mps2 = None;
        r.yaw_rate_radps = None;
    }
    let data = FitData::new(&recs).unwrap();
    assert!(!data.has_lat_acc() && !data.has_yaw_rate() && data.has_torque());
    let (res, used) =
        fit::fit_default(&data, &start, &[], &FitConfig { free: Vec::new(), ..FitConfig::default() }, &mut |_| {}, &AtomicBool::new(false))
            .expect("fit on the torque alone");
    eprintln!("free {:?}", res.free.iter().map(|f| (f.name, f.value, f.determined)).collect::<Vec<_>>());
    eprintln!("held {:?}", res.held.iter().map(|h| (h.name, &h.reason)).collect::<Vec<_>>());
    assert!(used.use_torque);
    assert_eq!(res.rms_after.lat_acc_g, None);
    assert_eq!(res.rms_after.yaw_rate_dps, None);
    let (t0, t1) = (res.rms_before.torque_nm.unwrap(), res.rms_after.torque_nm.unwrap());
    assert!(t1 < 0.5 * t0, "torque error {t0} -> {t1} Nm");
    assert!(res.free.iter().all(|f| f.determined), "{:?}", res.free);
    // The model still simulates the lateral acceleration it was not compared with.
    let run = steertune::sim::replay::replay(&steertune::model::Model::new(&res.params).unwrap(), &data.runs[0].input).unwrap();
    assert!(run.lat_acc.iter().any(|a| a.abs() > 1.0));
}

#[test]
fn a_csv_without_a_lateral_acceleration_column_loads_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gyro.csv");
    let mut text = String::from("time_s,speed_kmh,steer_angle_deg,yaw_rate_dps\n");
    for i in 0..200 {
        let t = i as f64 * 0.01;
        text += &format!("{t},60,{},{}\n", 10.0 * (t * 3.0).sin(), 5.0 * (t * 3.0).sin());
    }
    std::fs::write(&path, text).unwrap();
    let imported = steertune::data::import::import(&path, &Default::default()).expect("a gyro-only log loads");
    assert!(imported.recording.lat_acc_mps2.is_none());
    assert!(
        imported.notes.iter().any(|w| w.contains("no lateral acceleration channel") && w.contains("yaw rate alone")),
        "{:?}",
        imported.notes
    );
    // Speed and angle alone are not a recording of the car's response.
    let bare = dir.path().join("bare.csv");
    std::fs::write(&bare, "time_s,speed_kmh,steer_angle_deg\n0,60,0\n0.01,60,1\n").unwrap();
    let err = steertune::data::import::import(&bare, &Default::default()).unwrap_err().to_string();
    assert!(err.contains("bare.csv") && err.contains("at least one response"), "{err}");
}
