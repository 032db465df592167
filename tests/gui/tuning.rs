//! The tuning view driven headless: two proposed steps lower the RMS error against the car, and a
//! cancelled step leaves the history as it was.

use std::path::Path;
use std::time::Instant;

use crate::common::{demo_app, settle, type_path};
use egui_kittest::kittest::Queryable;
use steertune::app::View;
use steertune::model::P;
use steertune::preset::Preset;

/// Tuning view: the clean demo car against its own preset with a hidden pinion-radius
/// mismatch; two proposed steps are applied and the RMS error falls at each.
#[test]
fn two_tuning_steps_lower_the_rms_error_against_the_car() {
    use steertune::analysis::tune::misfit;
    let mut h = demo_app();
    let car = "demo-small-970";
    let (preset, _) = Preset::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/cars").join(format!("{car}.json"))).unwrap();
    {
        let app = h.state_mut();
        let id = app.runs.runs.iter().find(|r| r.car() == car).map(|r| r.id).expect("the demo has the clean car");
        app.selected = Some(id);
        let mut p = preset.params;
        p[P::PinionRadius] *= 1.2; // the hidden mismatch
        app.params = p;
    }
    settle(&mut h);
    h.get_by_label(View::Tuning.label()).click();
    h.step();
    h.get_by_label("Start tuning session").click();
    settle(&mut h);
    assert!(h.state().flows.tuning.error.is_none(), "{:?}", h.state().flows.tuning.error);
    assert_eq!(h.state().flows.tuning.steps.len(), 1);
    assert!(h.query_all_by_label("Sim nominal").next().is_some());
    for _ in 0..2 {
        let app = h.state();
        let p = app.flows.tuning.proposal.as_ref().expect("a proposal").as_ref().expect("the proposal worked");
        assert!(!p.no_change_needed, "the mismatch needs a change: {}", p.summary);
        assert!(p.changes.iter().all(|c| !c.reason.is_empty()), "every change says why");
        h.get_by_label("Apply").click();
        settle(&mut h);
        assert!(h.state().flows.tuning.error.is_none(), "{:?}", h.state().flows.tuning.error);
    }
    let app = h.state();
    let steps = &app.flows.tuning.steps;
    assert_eq!(steps.len(), 3);
    assert_eq!(steps[2].name, "Sim B");
    let reference = &steps[0].comparison;
    let m: Vec<f64> = steps.iter().map(|s| misfit(&s.comparison, reference)).collect();
    assert!(m[1] < m[0] && m[2] < m[1], "the misfit falls step by step: {m:?}");
    assert!(
        steps[2].rms.steering_sensitivity < 0.5 * steps[0].rms.steering_sensitivity,
        "steering sensitivity RMS {} -> {}",
        steps[0].rms.steering_sensitivity,
        steps[2].rms.steering_sensitivity
    );
    assert!(h.query_all_by_label("Sim B").next().is_some(), "the history table shows the new step");

    // The Fig. 11 overlay exports like every plot: the recorded runs and every step's curve.
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("overlay.csv");
    let text = crate::export::exported_csv(&mut h, "steering sensitivity (", &csv);
    let header = text.lines().next().unwrap();
    assert!(["recorded", "Sim nominal", "Sim A", "Sim B"].iter().all(|s| header.contains(s)), "{header}");

    // Use the last step: the App's parameters take it, and undo goes back.
    let before = h.state().params;
    let tuned = h.state().flows.tuning.steps[2].params;
    h.get_by_label("Use Sim B").click();
    settle(&mut h);
    assert_eq!(h.state().params, tuned);
    h.get_by_label("Undo").click();
    settle(&mut h);
    assert_eq!(h.state().params, before);

    // Export the step as a preset and read it back.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sim-b.json");
    type_path(&mut h, "Export step as preset…", "Export to path", &path);
    let (back, _) = Preset::load(&path).expect("the preset was written");
    assert_eq!(back.params, tuned);
}

/// A tuning step is stopped midway by Cancel: the history keeps its steps and says so.
#[test]
fn a_tuning_step_can_be_cancelled_and_leaves_the_history_unchanged() {
    let mut h = demo_app();
    {
        let app = h.state_mut();
        let id = app.runs.runs.iter().find(|r| r.car() == "demo-small-970").map(|r| r.id).expect("the demo has the clean car");
        app.selected = Some(id);
        app.params[P::PinionRadius] *= 1.2;
    }
    settle(&mut h);
    h.get_by_label(View::Tuning.label()).click();
    h.step();
    h.get_by_label("Start tuning session").click();
    // Starting a session costs what a step costs: one comparison and a proposal's Jacobian.
    let t0 = Instant::now();
    settle(&mut h);
    let full = t0.elapsed().as_secs_f64();
    assert_eq!(h.state().flows.tuning.steps.len(), 1);
    h.get_by_label("Apply").click();
    h.step();
    assert!(h.state().flows.tuning.running(), "the step runs in the background");
    h.step();
    let t0 = Instant::now();
    h.get_by_label("Cancel").click();
    settle(&mut h);
    let cancelled = t0.elapsed().as_secs_f64();
    eprintln!("a session start took {full:.2} s; the cancelled step ended after {cancelled:.2} s");
    assert!(cancelled < 0.5 * full, "the step stops midway: {cancelled:.2} s against {full:.2} s for a whole one");
    assert_eq!(h.state().flows.tuning.steps.len(), 1, "no step was added");
    assert!(h.state().flows.tuning.error.as_deref().is_some_and(|e| e.contains("cancelled")), "{:?}", h.state().flows.tuning.error);
    // The proposal is still there to edit: rejecting it unticks every change.
    assert!(h.state().flows.tuning.edits.iter().any(|e| e.accepted));
    h.get_by_label("Reject all").click();
    h.step();
    assert!(h.state().flows.tuning.edits.iter().all(|e| !e.accepted), "every change rejected");
}
