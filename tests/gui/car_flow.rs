//! "From log to simulator" driven headless: the measured RAV4 ends as a fitted car whose
//! validation error on the unseen part is shown; a car at the limit with hidden tyre saturation
//! ends with the effect named and added, and both its training and validation errors lower.

use std::time::Duration;

use crate::common::{empty_app, harness, labels_containing, settle, settle_long, shows, type_path};
use steertune::app::View;
use steertune::data;
use steertune::model::P;
use steertune::synth::limit;

fn open_flow(h: &mut egui_kittest::Harness<'_, steertune::app::App>) {
    h.get_by_label(View::CarFlow.label()).click();
    h.step();
    h.step();
}

use egui_kittest::kittest::Queryable;

#[test]
fn the_measured_example_ends_as_a_fitted_rav4_with_its_validation_error_shown() {
    let mut h = harness(empty_app());
    settle(&mut h);
    open_flow(&mut h);
    h.get_by_label("Try the measured example").click();
    settle(&mut h);
    h.step();
    // The example came with its data sheet: the steering ratio is given.
    assert!(shows(&h, "preset rav4-2017-datasheet"), "{:?}", labels_containing(&h, "preset"));
    assert!(shows(&h, "pinion_radius"));
    // The README's split: the second half of the minute unseen.
    h.state_mut().flows.car_flow.holdout_pct = 50.0;
    h.get_by_label("Fit and validate").click();
    h.step();
    settle_long(&mut h, Duration::from_secs(300));
    h.step();
    let app = h.state();
    assert!(app.flows.car_flow.error.is_none(), "{:?}", app.flows.car_flow.error);
    let f = app.flows.car_flow.fitted.as_ref().expect("fitted");
    let v = f.fit.validation.validation;
    // docs/MODEL.md §11.9: the ratio held, the validation at most openpilot's stock model's.
    assert_eq!(f.fit.result.params[P::PinionRadius], app.base.preset.params[P::PinionRadius]);
    assert!(v.lat_acc_g.unwrap() <= 0.0059, "{v:?}");
    assert!(v.yaw_rate_dps.unwrap() <= 0.1035, "{v:?}");
    // Shown: the validation column and its figure in the table.
    assert!(shows(&h, "validation (50 % unseen)"));
    assert!(shows(&h, "the last 50 % of each recording held out"));
    assert!(shows(&h, &format!("{:.4}", v.lat_acc_g.unwrap())), "{:?}", labels_containing(&h, "0.00"));
    // The unseen part's plot exports its data like every plot (right-click, CSV).
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("unseen.csv");
    let text = crate::export::exported_csv(&mut h, "lateral acceleration (g)", &csv);
    let header = text.lines().next().unwrap();
    assert!(header.contains("recorded") && header.contains("fitted car"), "{header}");
    assert!(text.lines().count() > 1000, "the unseen half at 100 Hz: {} lines", text.lines().count());
    h.get_by_label("Use the fitted car").click();
    h.step();
    h.step();
    assert_eq!(h.state().params, h.state().flows.car_flow.fitted.as_ref().unwrap().fit.result.params);
    // What leaves the window says what was done (issue 31): the preset's provenance names the
    // fitted parameters and the validation errors; a hand edit after the fit is listed as such.
    let fitted_names: Vec<&str> = h.state().flows.car_flow.fitted.as_ref().unwrap().fit.result.free.iter().map(|f| f.name).collect();
    let preset = dir.path().join("fitted.json");
    type_path(&mut h, "Preset JSON…", "Export to path", &preset);
    settle(&mut h);
    let saved: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&preset).unwrap()).unwrap();
    let fitted = &saved["provenance"]["fitted"];
    let listed: Vec<&str> = fitted["fitted"]
        .as_array()
        .unwrap()
        .iter()
        .chain(fitted["zero_points"].as_array().unwrap())
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    for name in &fitted_names {
        assert!(listed.contains(name), "{name} in the provenance: {fitted}");
    }
    assert!((fitted["validation_rms"]["lat_acc_g"].as_f64().unwrap() - v.lat_acc_g.unwrap()).abs() < 1e-12, "{fitted}");
    assert!(saved["description"].as_str().unwrap().contains("fitted to 1 run(s)"), "{}", saved["description"]);
    assert!(saved["provenance"]["edited_after_fit"].as_object().unwrap().is_empty());
    assert!(shows(&h, "written:"), "step 7 lists what it wrote");
    h.state_mut().params[P::AssistGain] *= 1.1;
    h.step();
    let table = dir.path().join("fitted.csv");
    type_path(&mut h, "Flat parameter table…", "Export to path", &table);
    settle(&mut h);
    let text = std::fs::read_to_string(&table).unwrap();
    let last = text.lines().last().unwrap();
    assert!(
        last.starts_with("provenance,") && last.contains("fitted to 1 run(s)") && last.contains("1 parameter(s) edited by hand"),
        "{last}"
    );
}

#[test]
fn a_car_at_the_limit_ends_with_its_hidden_effect_named_added_and_both_errors_lower() {
    let dir = tempfile::tempdir().unwrap();
    let car = limit::data_sheet();
    let truth = limit::truth(&car.preset.params, 0.7);
    let mut paths = Vec::new();
    for (i, r) in limit::logged(&truth, &[25.0, 30.0, 35.0], 11).unwrap().iter().enumerate() {
        let p = dir.path().join(format!("lap{i}.csv"));
        data::write_recording(r, &p).unwrap();
        paths.push(p);
    }
    let preset = dir.path().join("limit-car.json");
    car.preset.save(&preset).unwrap();
    let mut app = empty_app();
    app.load_paths(&paths);
    app.open_preset(&preset);
    let mut h = harness(app);
    settle(&mut h);
    open_flow(&mut h);
    h.get_by_label("Fit and validate").click();
    h.step();
    settle_long(&mut h, Duration::from_secs(300));
    h.step();
    let fitted = h
        .state()
        .flows
        .car_flow
        .fitted
        .as_ref()
        .unwrap_or_else(|| panic!("fitted: {:?} {:?}", h.state().flows.car_flow.error, h.state().problems))
        .fit
        .validation;
    h.get_by_label("Use the fitted car").click();
    h.step();
    settle(&mut h);
    h.get_by_label("Diagnose this car").click();
    h.step();
    settle_long(&mut h, Duration::from_secs(600));
    h.step();
    assert_eq!(h.state().flows.diagnose.found.as_ref().expect("diagnosed").diagnosis.verdict, Some("tyre_saturation"));
    assert!(shows(&h, "missing: tyre_saturation"));
    // The same diagnosis in "What is missing?": its plots export like every plot.
    h.get_by_label(View::Diagnose.label()).click();
    h.step();
    h.step();
    let csv = dir.path().join("gap.csv");
    let text = crate::export::exported_csv(&mut h, "lateral acceleration (g)", &csv);
    let header = text.lines().next().unwrap();
    assert!(header.contains("recorded") && header.contains("base model"), "{header}");
    open_flow(&mut h);
    h.get_by_label("Add tyre_saturation").click();
    h.step();
    settle_long(&mut h, Duration::from_secs(600));
    h.step();
    settle(&mut h);
    h.step();
    let app = h.state();
    let now = app.flows.car_flow.current.as_ref().expect("the errors with the effect").validation;
    let (t0, t1) = (fitted.training.lat_acc_g.unwrap(), now.training.lat_acc_g.unwrap());
    let (v0, v1) = (fitted.validation.lat_acc_g.unwrap(), now.validation.lat_acc_g.unwrap());
    eprintln!("training {t0:.4} -> {t1:.4} g, validation {v0:.4} -> {v1:.4} g");
    assert!(t1 < 0.7 * t0 && v1 < 0.7 * v0, "training {t0} -> {t1}, validation {v0} -> {v1}");
    assert_eq!(app.params[P::PinionRadius], car.preset.params[P::PinionRadius], "the given steering ratio is kept");
    assert!(shows(&h, "validation now"));
    // The report and an export: every step of the flow then marks itself done (issue 31).
    let report = dir.path().join("limit-car-report.html");
    type_path(&mut h, "Write the report…", "Export to path", &report);
    settle_long(&mut h, Duration::from_secs(300));
    for _ in 0..200 {
        if h.state().report_task.is_none() {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
        h.step();
    }
    h.step();
    assert!(report.is_file(), "the report is written: {:?}", h.state().notices.iter().map(|n| &n.text).collect::<Vec<_>>());
    // The report says what the flow did: the fit's validation table and the diagnosis made.
    let html = std::fs::read_to_string(&report).unwrap();
    assert!(html.contains(r#"id="fit-rms""#) && html.contains("validation RMS"), "the fit's section");
    let diag = &html[html.find(r#"id="section-diagnosis""#).expect("the diagnosis section")..];
    assert!(diag.contains("tyre_saturation"), "the diagnosis the window made");
    type_path(&mut h, "Preset JSON…", "Export to path", &dir.path().join("limit-car-fitted.json"));
    settle(&mut h);
    h.step();
    let done = h.query_all_by_label("done").count();
    let to_do = h.query_all_by_label("to do").count();
    assert_eq!((done, to_do), (7, 0), "steps 1-7 done after the whole flow");
}

/// *Enter the data sheet…* on the measured RAV4 opens on its sheet (its mass, axle loads, ratio,
/// SUV tyres and rack EPS), so *Use this car* on the unchanged form gives the same car back.
#[test]
fn the_data_sheet_form_opens_on_the_loaded_car_s_sheet() {
    let mut h = harness(empty_app());
    settle(&mut h);
    h.get_by_label("Load measured example").click();
    settle(&mut h);
    h.step();
    assert_eq!(h.state().view, View::CarFlow, "a measured example opens the car flow");
    h.get_by_label("Enter the data sheet…").click();
    h.step();
    h.step();
    let f = &h.state().new_car;
    assert!(f.open);
    assert!((f.mass_kg - 1791.6).abs() < 1.0, "{}", f.mass_kg);
    assert!((f.front_load_pct - 56.0).abs() < 0.1, "{}", f.front_load_pct);
    assert!((f.steering_ratio - 16.88).abs() < 0.01, "{}", f.steering_ratio);
    assert_eq!((f.tyre.name(), f.eps.name()), ("suv", "rack"));
    let car = f.build().expect("the sheet builds");
    for p in [P::Mass, P::CgToFront, P::PinionRadius, P::PacejkaD, P::AssistGain] {
        let (a, b) = (car.preset.params[p], h.state().params[p]);
        assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{p:?}: {a} against the loaded {b}");
    }
}
