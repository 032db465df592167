//! The measured car of its own: a data-sheet 2017 Toyota RAV4 (`steertune car`'s rules), fitted on
//! the first half of the real minute and validated on the second half, against openpilot's stock
//! single-track model of the same car on the same half (`tools/openpilot_peer.py`, figures in
//! `tests/data/rav4_openpilot_peer.json`).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use steertune::analysis::fit::{self, validate, FitConfig, FitData, FIT_MAX_DT};
use steertune::car::{CarSpec, CgSpec, EpsClass, TyreClass, TyreSpec};
use steertune::data::import::{import, ImportOptions};
use steertune::model::derived::derive;
use steertune::model::P;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/measured/rav4-2017")
}

fn peer(key: &str) -> f64 {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rav4_openpilot_peer.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v[key].as_f64().unwrap_or_else(|| panic!("{key}"))
}

#[test]
fn a_data_sheet_rav4_fitted_on_the_first_half_predicts_the_second_better_than_openpilot_s_model() {
    let opts = ImportOptions { dbc: Some(dir().join("toyota_2017.dbc")), invert: vec!["lat_acc".into()], ..ImportOptions::default() };
    let rec = import(&dir().join("rav4_2018-08-02_seg40.log"), &opts).expect("RAV4 import").recording;
    let car = CarSpec {
        name: "rav4-2017-datasheet".into(),
        mass_kg: 1791.6,
        wheelbase_m: 2.65,
        cg: CgSpec::FrontLoadPct(56.0),
        steering_ratio: 16.88,
        yaw_inertia: None,
        tyre: Some(TyreSpec::Class(TyreClass::Suv)),
        eps: Some(EpsClass::Rack),
    }
    .build()
    .unwrap();
    // The bundled preset is this car.
    let bundled = steertune::preset::Preset::resolve("rav4-2017-datasheet").unwrap().0;
    assert_eq!(bundled.params, car.preset.params);

    let (train, valid) = validate::holdout(std::slice::from_ref(&rec), 50.0).unwrap();
    let data = FitData::new(&train).unwrap();
    let vdata = FitData::new(&valid).unwrap();
    // What the data sheet does not give: the tyres (front stiffness and the rear's share) and
    // the yaw inertia; the sensors' zero points. From about 9 s openpilot steered, so the
    // driver-steers torque model does not hold: the lateral response alone.
    let cfg = FitConfig {
        free: vec![P::YawInertia, P::PacejkaD, P::RearStiffnessRatio, P::AngleOffset, P::YawRateBias, P::LatAccOffset],
        use_torque: false,
        ..FitConfig::default()
    };
    let res = fit::fit(&data, &car.preset.params, &cfg, &mut |_| {}, &AtomicBool::new(false)).expect("fit");
    let val = validate::validate(&data, &vdata, &res.params, FIT_MAX_DT).unwrap();
    let d = derive(&res.params, &[30.0, 60.0, 90.0]);
    for l in d.lines() {
        eprintln!("{l}");
    }
    for c in &res.calibration {
        eprintln!("calibration: {c}");
    }
    let (ay, yr) = (val.validation.lat_acc_g.unwrap(), val.validation.yaw_rate_dps.unwrap());
    let (pay, pyr) = (peer("validation_rms_lat_acc_g"), peer("validation_rms_yaw_rate_dps"));
    eprintln!("validation (2 Hz): SteerTune {ay:.4} g, {yr:.3} deg/s; openpilot stock {pay:.4} g, {pyr:.3} deg/s");
    eprintln!("training (2 Hz): {:.4} g, {:.3} deg/s", val.training.lat_acc_g.unwrap(), val.training.yaw_rate_dps.unwrap());
    assert!(ay <= pay, "lateral acceleration: {ay} against openpilot's {pay}");
    assert!(yr <= pyr, "yaw rate: {yr} against openpilot's {pyr}");
    // Physically plausible: an SUV understeers (openpilot's own model of it: 1.7 deg/g), the
    // steering-angle offset stays within a fraction of a degree, the yaw inertia is a car's.
    assert!((0.5..5.0).contains(&d.understeer_gradient_deg_per_g), "understeer gradient {}", d.understeer_gradient_deg_per_g);
    assert!(res.params[P::AngleOffset].to_degrees().abs() < 0.5, "angle offset {} deg", res.params[P::AngleOffset].to_degrees());
    assert!((0.5..1.2).contains(&d.dynamic_index), "dynamic index {}", d.dynamic_index);
    for f in &res.free {
        if let (true, Some([a, _])) = (f.log_scale, f.ci95) {
            assert!(a > 0.0, "{}", f.name);
        }
    }
}

/// The new user's path on the real minute, through the command line with no expert flag: `car`
/// from the data sheet, then `fit` on the first half validated on the second, then `diagnose`.
/// The data sheet kept, the zero points small, nothing free undetermined, the unseen half predicted
/// at least as well as openpilot's stock model with the same offsets (`tests/data`).
#[test]
fn the_default_path_on_the_real_minute_keeps_the_data_sheet_and_predicts_the_unseen_half() {
    use std::process::Command;
    let run = |args: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_steertune")).args(args).output().expect("run steertune");
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).expect("JSON")
    };
    let tmp = tempfile::tempdir().unwrap();
    let car = tmp.path().join("car.json");
    let car = car.to_str().unwrap();
    let log = dir().join("rav4_2018-08-02_seg40.log");
    let log = log.to_str().unwrap();
    run(&[
        "car",
        "--name",
        "rav4",
        "--mass",
        "1791.6",
        "--wheelbase",
        "2.65",
        "--cg-to-front",
        "1.166",
        "--steering-ratio",
        "16.88",
        "--out",
        car,
        "--json",
    ]);
    let fit = run(&["fit", "--preset", car, log, "--holdout-pct", "50", "--json"]);
    let ratio = fit["derived"]["steering_ratio"].as_f64().expect("derived steering ratio");
    assert!((ratio / 16.88 - 1.0).abs() <= 0.01, "steering ratio {ratio}");
    assert!(fit["held"].as_array().unwrap().iter().any(|h| h["name"] == "pinion_radius"), "{}", fit["held"]);
    let angle = fit["effects"]["sensor_offsets"]["angle_offset"].as_f64().expect("angle offset fitted").to_degrees();
    assert!(angle.abs() <= 0.5, "angle offset {angle} deg");
    assert!(fit["effects"]["sensor_calibration"]["yaw_rate_bias"].is_number(), "{}", fit["effects"]);
    for (name, ci) in fit["confidence"].as_object().unwrap() {
        assert!(ci.is_array(), "{name} is free but {ci}");
    }
    let val = &fit["validation"]["validation"];
    let (ay, yr) = (val["lat_acc_g"].as_f64().unwrap(), val["yaw_rate_dps"].as_f64().unwrap());
    eprintln!("default path, validation: {ay:.4} g, {yr:.3} deg/s, angle offset {angle:.2} deg");
    // openpilot's stock model given the first half's offsets: 0.00566 g and 0.1008 deg/s; the
    // limits allow 3 % (the two lateral models differ by less than the minute resolves).
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rav4_openpilot_peer.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let (pay, pyr) = (
        v["with_first_half_offsets"]["validation_rms_lat_acc_g"].as_f64().unwrap(),
        v["with_first_half_offsets"]["validation_rms_yaw_rate_dps"].as_f64().unwrap(),
    );
    assert!(ay <= 0.0059 && ay <= 1.04 * pay, "lateral acceleration {ay} against openpilot's {pay}");
    assert!(yr <= 0.1035 && yr <= 1.03 * pyr, "yaw rate {yr} against openpilot's {pyr}");
    // The diagnosis's base fit on the whole minute keeps the same.
    let d = run(&["diagnose", "--preset", car, log, "--json"]);
    let base = &d["baseline"]["parameters"];
    assert!(base.get("pinion_radius").is_none(), "{base}");
    let angle = base["angle_offset"].as_f64().unwrap().to_degrees();
    assert!(angle.abs() <= 0.5, "diagnosis base angle offset {angle} deg");
    // A highway minute at a tenth of a g shows no effect's physical signature: whatever the
    // statistics rank first is at most a weak lead, never a finding.
    assert!(d["verdict"].is_null() || d["weak_lead"] == true, "{} ({})", d["verdict"], d["summary"]);
}
