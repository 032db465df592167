//! The plot views and the parameters panel driven headless: every view draws on the demo, a
//! pointer drag re-simulates and is one undo step, runs without torque or too short to replay say
//! so, trimming and hiding a run, and a background thread the system refuses.

use std::time::Instant;

use crate::common::{demo_app, harness, settle, shows, write_run};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use steertune::app::egui;
use steertune::app::views::VIEWS;
use steertune::app::{App, AppConfig, Spawner, View};
use steertune::model::P;

fn model_sensitivity(h: &Harness<'_, App>) -> f64 {
    let app = h.state();
    let id = app.selected.expect("a run is selected");
    let sim = app.sim_of(id).expect("replayed").as_ref().expect("replay ok");
    sim.metrics.as_ref().expect("metrics").steering_sensitivity_g_per_100deg
}

#[test]
fn starts_with_the_demo_and_every_view_draws() {
    let mut h = demo_app();
    {
        let app = h.state();
        assert!(app.problems.is_empty(), "{:?}", app.problems);
        assert_eq!(app.runs.cars().len(), 5, "five demo cars");
        assert_eq!(app.runs.runs.len(), 40, "5 cars x 2 cone distances x 2 speeds x 2 repeats");
        assert!(app.runs.runs.iter().all(|r| r.rec.synthetic()), "the demo is labelled synthetic");
        assert_eq!(app.base.preset.name, "paper-nominal");
    }
    assert!(h.query_all_by_label_contains("SYNTHETIC").next().is_some());
    for v in VIEWS.iter().map(|d| d.view) {
        h.get_by_label(v.label()).click();
        settle(&mut h);
        assert_eq!(h.state().view, v);
        assert!(h.state().sim.invalid.is_none());
        if v.needs_course_runs() {
            assert!(matches!(h.state().sim.curves, Some(Ok(_))), "{v:?}: model curves");
            assert!(matches!(h.state().sim.course, Some(Ok(_))), "{v:?}: course run");
        }
    }
    // The metrics view reports the RMS errors against the car.
    h.get_by_label(View::MetricsVsSpeed.label()).click();
    settle(&mut h);
    assert!(h.query_all_by_label_contains("RMS error").next().is_some());
    eprintln!(
        "replays of the active car's runs: {:.1} ms; closed-loop curves + comparison + course: {:.0} ms",
        h.state().sim.replay_ms,
        h.state().sim.course_ms
    );
}

#[test]
fn dragging_a_parameter_redraws_with_a_new_metric_and_undo_restores_it() {
    let mut h = demo_app();
    let before = model_sensitivity(&h);
    let rs_before = h.state().params[P::PinionRadius];
    // A real pointer drag on the pinion radius: steering sensitivity follows Rs about 1:1.
    let rect = h.get_by_label("pinion_radius").rect();
    let start = rect.center();
    h.hover_at(start);
    h.step();
    h.drag_at(start);
    h.step();
    h.state_mut().frame.clear();
    let mut frame_ms = Vec::new();
    for i in 1..=40 {
        h.hover_at(start + egui::vec2(3.0 * i as f32, 0.0));
        let t = Instant::now();
        h.step();
        frame_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    h.drop_at(start + egui::vec2(120.0, 0.0));
    settle(&mut h);
    let rs_after = h.state().params[P::PinionRadius];
    let after = model_sensitivity(&h);
    assert!(rs_after > rs_before * 1.05, "the drag moved Rs: {rs_before} -> {rs_after}");
    assert!(after > before * 1.04, "steering sensitivity follows Rs: {before} -> {after}");
    // The parameters panel shows the change from the preset, computed here from the two values.
    let base = h.state().base.preset.params[P::PinionRadius];
    let delta = format!("{:+.1} %", 100.0 * (rs_after - base) / base);
    assert!(h.query_by_label(&delta).is_some(), "the change from the preset is shown as {delta}");
    frame_ms.sort_by(f64::total_cmp);
    let (_, med, max) = h.state().frame.summary();
    eprintln!(
        "while dragging on the demo: App::show {med:.2} ms median, {max:.2} ms max; whole headless step (with kittest's accessibility tree) {:.2} ms median, {:.2} ms max",
        frame_ms[frame_ms.len() / 2],
        frame_ms[frame_ms.len() - 1]
    );

    // One drag is one undo step.
    h.get_by_label("Undo").click();
    settle(&mut h);
    assert_eq!(h.state().params[P::PinionRadius], rs_before);
    assert!((model_sensitivity(&h) - before).abs() < 1e-12);
    h.get_by_label("Redo").click();
    settle(&mut h);
    assert_eq!(h.state().params[P::PinionRadius], rs_after);
}

#[test]
fn a_run_without_torque_says_so_in_every_torque_plot() {
    let dir = tempfile::tempdir().unwrap();
    let a = write_run(dir.path(), "no_torque_50.csv", 50.0, 35.0, false);
    let b = write_run(dir.path(), "no_torque_30.csv", 30.0, 35.0, false);
    let mut cfg = AppConfig::headless(None);
    cfg.files = vec![a, b];
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    assert_eq!(h.state().runs.runs.len(), 2);
    assert!(h.state().problems.is_empty(), "{:?}", h.state().problems);
    for v in VIEWS.iter().map(|d| d.view) {
        h.get_by_label(v.label()).click();
        settle(&mut h);
        let torque_view = matches!(v, View::TimeSeries | View::Loops | View::MetricsVsSpeed);
        if torque_view {
            assert!(h.query_all_by_label_contains("no torque channel").next().is_some(), "{v:?} says no torque channel");
        }
        // The model side still simulates (it always has a torque).
        let id = h.state().selected.unwrap();
        assert!(matches!(h.state().sim_of(id), Some(Ok(_))), "{v:?}");
    }
}

#[test]
fn trimming_a_run_changes_its_metric_window_and_hiding_leaves_the_comparison() {
    let mut h = demo_app();
    let id = h.state().selected.unwrap();
    let (a, b) = h.state().runs.get(id).unwrap().window();
    let samples = h.state().runs.get(id).unwrap().metrics.as_ref().unwrap().samples;
    h.get_all_by_label("trim").next().unwrap().click();
    h.step();
    h.step();
    assert_eq!(h.state().trim_edit.map(|t| t.0), Some(id));
    // Narrow the window by editing the state the editor shows, then apply through the button.
    h.state_mut().trim_edit = Some((id, a + 2.0, b - 2.0));
    h.step();
    h.get_by_label("apply").click();
    settle(&mut h);
    let run = h.state().runs.get(id).unwrap();
    assert_eq!(run.trim, Some((a + 2.0, b - 2.0)));
    assert!(run.metrics.as_ref().unwrap().samples < samples);
    assert!(h.query_all_by_label_contains("trimmed to").next().is_some());
    // Hide it with its checkbox (the first run of the list): it stays listed but leaves the
    // car's comparison.
    let runs_before = h.state().runs.visible_of(&h.state().active_car().unwrap()).count();
    h.get_all_by_role(egui::accesskit::Role::CheckBox).next().unwrap().click();
    settle(&mut h);
    let app = h.state();
    assert!(app.runs.get(id).unwrap().hidden);
    assert_eq!(app.runs.visible_of(&app.active_car().unwrap()).count(), runs_before - 1);
    assert_eq!(app.runs.runs.len(), 40);
}

#[test]
fn a_run_too_short_to_replay_shows_why_in_every_view_without_panicking() {
    let dir = tempfile::tempdir().unwrap();
    let mut short = String::from(
        "# steertune-recording: 1\n# car: short car\n# cone_distance_m: 35\ntime_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g\n",
    );
    for i in 0..5 {
        short.push_str(&format!("{:.2},50,{}.0,0.5,0.01\n", i as f64 * 0.01, i));
    }
    let path = dir.path().join("short.csv");
    std::fs::write(&path, short).unwrap();
    let mut cfg = AppConfig::headless(None);
    cfg.files = vec![path];
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    assert_eq!(h.state().runs.runs.len(), 1, "{:?}", h.state().problems);
    assert!(h.state().runs.runs[0].metrics.is_err());
    for v in VIEWS.iter().map(|d| d.view) {
        h.get_by_label(v.label()).click();
        settle(&mut h);
    }
    h.get_by_label(View::TimeSeries.label()).click();
    settle(&mut h);
    assert!(h.query_all_by_label_contains("cannot replay this run").next().is_some());
    assert!(h.query_all_by_label_contains("no metrics").next().is_some());
}

/// The system may refuse a thread (limits, memory). The replay worker refused: every run says why
/// instead of "updating…" for ever; a guided flow's job refused: its error is shown and the view is
/// no longer busy.
#[test]
fn a_thread_the_system_refuses_is_an_error_not_a_job_waiting_for_ever() {
    let refuse = |name: &str| name.contains("replay") || name.contains("sweep");
    let mut cfg = AppConfig::headless(None);
    cfg.spawner = Spawner::new(move |name, f| {
        if refuse(&name) {
            Err(std::io::Error::new(std::io::ErrorKind::WouldBlock, "Resource temporarily unavailable"))
        } else {
            std::thread::Builder::new().name(name).spawn(f).map(drop)
        }
    });
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.runs.runs.len(), 40, "the loader still runs: {:?}", app.problems);
    assert!(!app.sim.replay_updating(), "no replay is awaited from a worker that never started");
    let id = app.selected.expect("a run is selected");
    match app.sim_of(id) {
        Some(Err(e)) => assert!(e.contains("cannot start the replay worker"), "{e}"),
        other => panic!("the run's replay should carry the reason, got {:?}", other.map(|r| r.as_ref().err())),
    }
    assert!(app.notices.iter().any(|n| n.error && n.text.contains("replay worker")), "the status bar says so");
    assert!(!shows(&h, "updating…"));

    h.get_by_label(View::Sensitivity.label()).click();
    h.step();
    h.state_mut().flows.sensitivity.config.parameters = vec![P::Mass];
    h.get_by_label("Run sweep").click();
    settle(&mut h);
    let s = &h.state().flows.sensitivity;
    assert!(!s.running(), "the refused sweep is not running");
    assert!(s.error.as_deref().is_some_and(|e| e.contains("cannot start the sensitivity sweep")), "{:?}", s.error);
    assert!(shows(&h, "cannot start the sensitivity sweep"), "the view shows the error");
}
