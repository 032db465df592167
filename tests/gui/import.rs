//! Measured data in the window: the RAV4 minute one click away as a measured example, and a CAN
//! log opened with its DBC going through the signal picker (proposal, the sign warning and its
//! one-click fix, Load).

use std::path::Path;

use crate::common::{empty_app, harness_sized, settle};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use steertune::app::App;

fn harness() -> Harness<'static, App> {
    harness_sized(empty_app(), 1500.0, 1400.0)
}

/// Correlation of lateral acceleration with speed × yaw rate: positive when the signs agree.
fn ay_vs_vr(rec: &steertune::data::Recording) -> f64 {
    let r = rec.yaw_rate_radps.as_ref().expect("the RAV4 has a gyro");
    let vr: Vec<f64> = rec.speed_mps.iter().zip(r).map(|(v, r)| v * r).collect();
    let n = vr.len() as f64;
    let (ma, mb) = (rec.lat_acc_mps2.iter().flatten().sum::<f64>() / n, vr.iter().sum::<f64>() / n);
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (a, b) in rec.lat_acc_mps2.iter().flatten().zip(&vr) {
        ab += (a - ma) * (b - mb);
        aa += (a - ma).powi(2);
        bb += (b - mb).powi(2);
    }
    ab / (aa * bb).sqrt()
}

#[test]
fn the_measured_example_is_one_click_away_and_labelled_measured() {
    let mut h = harness();
    settle(&mut h);
    h.get_by_label("Load measured example").click();
    settle(&mut h);
    let app = h.state();
    assert!(app.problems.is_empty(), "{:?}", app.problems);
    assert_eq!(app.runs.runs.len(), 1);
    let run = &app.runs.runs[0];
    assert!(run.rec.car().unwrap().contains("MEASURED"), "{:?}", run.rec.car());
    assert!(!run.rec.synthetic());
    assert!(run.rec.len() > 4900);
    // The accelerometer's sign was fixed as the plausibility check said: ay now follows v r.
    assert!(ay_vs_vr(&run.rec) > 0.2, "{}", ay_vs_vr(&run.rec));
    assert!(run.warnings.iter().all(|w| !w.contains("probably inverted")), "{:?}", run.warnings);
}

#[test]
fn the_measured_example_opens_with_its_own_data_sheet_and_its_run_selected() {
    // After the demo (five synthetic cars, one of them selected), the example takes over: its
    // preset is the RAV4's data sheet, not the paper's car, and its run is the one the views show.
    let mut h = harness();
    settle(&mut h);
    h.state_mut().load_demo();
    settle(&mut h);
    assert!(h.state().selected_run().is_some_and(|r| r.rec.synthetic()));
    h.get_by_label("Load measured example").click();
    settle(&mut h);
    let app = h.state();
    assert!(app.problems.is_empty(), "{:?}", app.problems);
    assert_eq!(app.base.preset.name, "rav4-2017-datasheet");
    // The data sheet's figures, not the paper's: 1,792 kg and a steering ratio of 16.88.
    assert!((app.params[steertune::model::P::Mass] - 1792.0).abs() < 1.0, "{}", app.params[steertune::model::P::Mass]);
    let run = app.selected_run().expect("a run is selected");
    assert!(!run.rec.synthetic() && run.rec.car().unwrap().contains("MEASURED"), "{:?}", run.rec.car());
}

#[test]
fn a_can_log_goes_through_the_signal_picker_with_its_sign_fix() {
    let mut h = harness();
    settle(&mut h);
    let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/measured/rav4-2017/rav4_2018-08-02_seg40.log");
    h.state_mut().load_paths(&[log]);
    settle(&mut h);
    assert_eq!(h.state().runs.runs.len(), 0, "a CAN log is not loaded before its signals are confirmed");
    h.get_by_label("Choose signals");
    // The proposal is filled in: the angle is the coarse + fine sum.
    assert!(h.query_by_label("KINEMATICS.ACCEL_Y").is_some(), "the signal list shows the DBC's signals");
    h.get_by_label("Invert lat_acc").click();
    h.step();
    h.step();
    let picked = &h.state().signal_queue[0].mapping;
    assert!(picked.channels["lat_acc_g"].inverted, "{picked:?}");
    h.get_by_label("Load").click();
    settle(&mut h);
    h.step();
    settle(&mut h);
    let app = h.state();
    assert!(app.problems.is_empty(), "{:?}", app.problems);
    assert_eq!(app.runs.runs.len(), 1);
    let run = &app.runs.runs[0];
    assert!(ay_vs_vr(&run.rec) > 0.2, "the fix was applied: {}", ay_vs_vr(&run.rec));
    let choice = run.signals.as_ref().expect("the choice is kept for the session");
    assert_eq!(choice.mapping.channels["steer_angle_deg"].source, "STEER_ANGLE_SENSOR.STEER_ANGLE + STEER_ANGLE_SENSOR.STEER_FRACTION");
    assert!(choice.mapping.channels["lat_acc_g"].inverted);
}
