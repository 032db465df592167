//! The diagnose view driven headless: the hidden effect found, added and fitted down to the
//! measurement floor; nothing promoted on a car with nothing missing; the progress shown by phase.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::common::{demo_app, labels_containing, settle, settle_long, shows};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use steertune::analysis::diagnose::Progress;
use steertune::analysis::fit::Iteration;
use steertune::app::views::diagnose::DiagnoseProgress;
use steertune::app::{App, View};
use steertune::data::Recording;
use steertune::model::Params;
use steertune::preset::Preset;

/// Select a demo car's first run with the car's base preset as the parameters, open the
/// diagnose view and click Diagnose; returns that preset.
fn start_diagnosis(h: &mut Harness<'_, App>, car: &str) -> Preset {
    let (preset, _) = Preset::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/cars").join(format!("{car}.json"))).unwrap();
    {
        let app = h.state_mut();
        let id = app.runs.runs.iter().find(|r| r.car() == car).map(|r| r.id).unwrap_or_else(|| panic!("the demo has {car}"));
        app.selected = Some(id);
        app.params = preset.params;
    }
    settle(h);
    h.get_by_label(View::Diagnose.label()).click();
    h.step();
    h.get_by_label("Diagnose").click();
    h.step();
    preset
}

/// The parameters the demo car's data was generated with (its TRUTH.json, which the window never
/// reads): the error they leave on the recordings is the floor any model can reach.
fn demo_truth(car: &str) -> Params {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo").join(car).join("run1/TRUTH.json");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    Preset::parse(&v["preset"].to_string(), "TRUTH.json").unwrap().0.params
}

/// "What is the model missing?": the demo hatch carries column friction its preset lacks;
/// the diagnosis names it, one click adds and fits it, the window takes the fitted parameters, and
/// the torque error falls to the floor the true parameters themselves leave on these recordings
/// (sensor noise, angle quantisation, the replay's smoothing).
#[test]
fn the_diagnosis_finds_the_hidden_effect_and_adding_it_closes_the_gap_to_the_noise_floor() {
    let mut h = demo_app();
    let car = "demo-hatch-1330";
    let preset = start_diagnosis(&mut h, car);
    assert!(h.state().flows.diagnose.running(), "the diagnosis runs in the background");
    // The rest of the window stays usable meanwhile: another view draws.
    h.get_by_label(View::TimeSeries.label()).click();
    h.step();
    h.get_by_label(View::Diagnose.label()).click();
    h.step();
    let t0 = Instant::now();
    settle_long(&mut h, Duration::from_secs(900));
    eprintln!("diagnosis of {car}: {:.1} s", t0.elapsed().as_secs_f64());
    assert!(h.state().flows.diagnose.error.is_none(), "{:?}", h.state().flows.diagnose.error);
    let d = &h.state().flows.diagnose.found.as_ref().expect("a diagnosis").diagnosis;
    assert_eq!(d.verdict, Some("column_friction"), "{}", d.summary);
    let before = d.baseline.rms_after;
    assert!(h.query_all_by_label_contains("Missing effect found: column_friction").next().is_some());

    // A cancelled fit changes nothing.
    h.get_by_label("Add column_friction and fit").click();
    h.step();
    h.step();
    h.get_by_label("Cancel fit").click();
    settle_long(&mut h, Duration::from_secs(600));
    assert!(h.state().flows.diagnose.added.is_none(), "a cancelled fit adds nothing");
    assert_eq!(h.state().params, preset.params, "a cancelled fit leaves the parameters as they were");
    assert!(h.state().flows.diagnose.error.as_deref().is_some_and(|e| e.contains("cancelled")), "{:?}", h.state().flows.diagnose.error);

    h.get_by_label("Add column_friction and fit").click();
    h.step();
    let t0 = Instant::now();
    settle_long(&mut h, Duration::from_secs(600));
    eprintln!("fit with column friction: {:.1} s", t0.elapsed().as_secs_f64());
    assert!(h.state().flows.diagnose.error.is_none(), "{:?}", h.state().flows.diagnose.error);
    let added = h.state().flows.diagnose.added.as_ref().expect("the effect was fitted");
    let fitted = added.result.params;
    let after = added.result.rms_after.torque_nm.expect("torque");
    assert_eq!(h.state().params, fitted, "the window takes the fitted parameters at once");
    assert!(h.query_all_by_label_contains("Closing the gap").next().is_some(), "the gap plots show the model with the effect");

    // The floor, independently: replay the same recordings with the hidden true parameters.
    let recs: Vec<Recording> = h.state().runs.visible_of(car).map(|r| (*r.rec).clone()).collect();
    let data = steertune::analysis::fit::FitData::new(&recs).unwrap();
    let floor = steertune::analysis::residual::analyse(&data, &demo_truth(car)).unwrap().rms.torque_nm.unwrap();
    let b = before.torque_nm.expect("torque");
    eprintln!("torque RMS: base model {b:.4} Nm, with friction {after:.4} Nm, true parameters {floor:.4} Nm");
    assert!(b > 2.0 * floor, "the base model misses the friction by more than the floor ({b} vs {floor})");
    assert!(after < 1.25 * floor, "with friction the torque RMS falls to the floor: {b} -> {after}, floor {floor}");
    // The floor the window estimates without knowing the truth agrees, and it says the gap is closed.
    let shown = h.state().flows.diagnose.added.as_ref().unwrap().floor.torque_nm.unwrap();
    assert!((0.7..=1.4).contains(&(shown / floor)), "estimated floor {shown} against the true model's {floor}");
    assert!(h.query_all_by_label_contains("the gap is closed").next().is_some(), "the view says the error reached the floor");

    // The fit's error per iteration: one row per iteration, falling to the fitted value (first: a
    // notice of the export may then cover the top of the view).
    let dir = tempfile::tempdir().unwrap();
    let csv = crate::export::exported_csv(&mut h, "Td RMS per fit iteration", &dir.path().join("iterations.csv"));
    let td: Vec<f64> = csv.lines().skip(1).filter_map(|l| l.split(',').nth(1)?.parse().ok()).collect();
    assert!(td.len() >= 2 && td[0] > 2.0 * td[td.len() - 1], "{csv}");
    assert!((td[td.len() - 1] - after).abs() < 0.05 * after, "last iteration {} against the fit's {after}", td[td.len() - 1]);
    // The bars by phase and speed export what the library computed, base and with the effect.
    let csv = crate::export::exported_csv(&mut h, "Td RMS by phase and speed", &dir.path().join("groups.csv"));
    let found = h.state().flows.diagnose.found.as_ref().unwrap();
    let (base_rep, with_rep) = (&found.diagnosis.baseline_residual, &h.state().flows.diagnose.added.as_ref().unwrap().residual);
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("category,group,base model: Td RMS (Nm),with the effect: Td RMS (Nm)"), "{csv}");
    let rows: Vec<Vec<String>> = lines.map(|l| l.split(',').map(String::from).collect()).collect();
    let groups: Vec<_> = base_rep.by_phase.iter().chain(&base_rep.by_speed).collect();
    assert_eq!(rows.len(), groups.len(), "one row per phase and speed: {csv}");
    for (row, g) in rows.iter().zip(&groups) {
        let w = with_rep.by_phase.iter().chain(&with_rep.by_speed).find(|x| x.group == g.group).unwrap();
        let (b, a): (f64, f64) = (row[2].parse().unwrap(), row[3].parse().unwrap());
        assert!((b - g.torque_rms_nm.unwrap()).abs() < 1e-12 && (a - w.torque_rms_nm.unwrap()).abs() < 1e-12, "{row:?}");
    }
    assert!(rows.iter().all(|r| r[3].parse::<f64>().unwrap() < r[2].parse::<f64>().unwrap()), "friction lowers every group: {csv}");

    h.get_by_label("Remove it").click();
    settle(&mut h);
    assert_eq!(h.state().params, preset.params, "Remove it goes back to the parameters before");
    h.get_by_label("Use the fitted parameters").click();
    settle(&mut h);
    assert_eq!(h.state().params, fitted);
    h.get_by_label("Undo").click();
    settle(&mut h);
    assert_eq!(h.state().params, preset.params, "undo removes the effect again");
}

/// When nothing in the library explains the residual the view says so plainly and offers
/// no effect to add. The demo's clean car against its own preset: only noise is left.
#[test]
fn a_car_with_nothing_missing_gets_no_effect_promoted() {
    let mut h = demo_app();
    start_diagnosis(&mut h, "demo-small-970");
    h.step();
    // The bar says which phase runs: the base fit first, never "0 / 0".
    assert!(shows(&h, "base fit"), "the bar names the base fit");
    assert!(!shows(&h, "0 / 0"));
    let refits_shown = follow_refits(&mut h);
    let d = &h.state().flows.diagnose.found.as_ref().expect("a diagnosis").diagnosis;
    let refitted = d.candidates.iter().filter(|c| c.refitted).count();
    assert!(refitted < d.candidates.len(), "some candidates are only scored linearised ({refitted} of {})", d.candidates.len());
    // With no refit the screened phase lasts no frame (drawing follows at once): nothing to count.
    assert_eq!(refits_shown.unwrap_or(0), refitted, "the bar counts the refitted candidates only");
    assert_eq!(d.verdict, None, "{}", d.summary);
    assert!(d.candidates.iter().all(|c| !c.significant));
    assert!(h.query_all_by_label_contains("Nothing is missing").next().is_some(), "the view says so: {}", d.summary);
    assert!(h.query_all_by_label_contains("and fit").next().is_none(), "no effect is offered to add");
    assert!(h.query_all_by_label_contains("nothing to add with confidence").next().is_some());
}

/// Step a running diagnosis to its end, reading its progress bar as drawn; returns the n of the
/// last "candidate k of n" it showed.
fn follow_refits(h: &mut Harness<'_, App>) -> Option<usize> {
    let t0 = Instant::now();
    let mut n_shown = None;
    while h.state().busy() {
        h.step();
        for l in labels_containing(h, "candidate ") {
            if let Some((k, n)) = l.strip_prefix("candidate ").and_then(|r| r.split_once(" of ")) {
                let (k, n): (usize, usize) = (k.parse().expect("k"), n.parse().expect("n"));
                assert!(k <= n, "{l}");
                n_shown = Some(n);
            }
        }
        std::thread::sleep(Duration::from_millis(20));
        assert!(t0.elapsed() < Duration::from_secs(900), "the diagnosis did not finish");
    }
    settle(h);
    n_shown
}

fn iteration(i: usize) -> Iteration {
    Iteration {
        iteration: i,
        step: "joint",
        rms_lat_acc_g: 0.01,
        rms_torque_nm: Some(0.2),
        rms_yaw_rate_dps: None,
        cost: 1.0,
        damping: 1e-3,
        params: Params::nominal(),
    }
}

/// The library reports every candidate in ranking order with its index among all of them; the
/// bar counts only those refitted, and says "base fit" before any candidate.
#[test]
fn the_diagnosis_progress_counts_only_the_refitted_candidates() {
    let mut p = DiagnoseProgress::default();
    assert!(p.bar().1.starts_with("base fit"), "{}", p.bar().1);
    p.on(Progress::Baseline(iteration(1)));
    p.on(Progress::Baseline(iteration(2)));
    assert_eq!(p.bar(), (0.0, "base fit, iteration 2".to_string()));
    assert_eq!(p.baseline.len(), 2);
    // Nine scored, three refitted: ranks 0, 2 and 5 (the others are skipped without a report).
    p.on(Progress::Screened { candidates: 9, refits: 3 });
    assert_eq!(p.bar().1, "candidate 0 of 3");
    p.on(Progress::CandidateStarted { effect: "column_friction", index: 0, total: 9 });
    assert_eq!(p.bar(), (0.0, "candidate 1 of 3".to_string()));
    p.on(Progress::CandidateDone { effect: "column_friction", explained_fraction: 0.5, significant: true });
    p.on(Progress::CandidateStarted { effect: "body_roll", index: 2, total: 9 });
    p.on(Progress::CandidateIteration { effect: "body_roll", iteration: iteration(1) });
    assert_eq!(p.bar(), (1.0 / 3.0, "candidate 2 of 3".to_string()));
    assert_eq!(p.stage(), "fitting body_roll");
    p.on(Progress::CandidateStarted { effect: "speed_assist", index: 5, total: 9 });
    assert_eq!(p.bar(), (2.0 / 3.0, "candidate 3 of 3".to_string()));
}
