//! The window driven headless (egui_kittest, no GPU): the real `App::show` each frame, widgets
//! found through the accessibility tree by their labels, clicks and drags as pointer events.
//! Background work (loading, replays, closed-loop runs) is waited for with `settle`.
#![cfg(feature = "gui")]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use steertune::app::egui;
use steertune::app::{App, AppConfig, View};
use steertune::data::{self, Recording};
use steertune::model::{Params, P};
use steertune::preset::Preset;
use steertune::sim::{self, Course, SimConfig};

/// Tall enough that the parameters panel needs no scrolling (kittest only sees widgets on screen).
fn harness(app: App) -> Harness<'static, App> {
    Harness::builder().with_size(egui::vec2(1500.0, 2300.0)).build_ui_state(|ui, app: &mut App| app.show(ui), app)
}

/// Step frames until no background work is pending (or fail after a minute).
fn settle(h: &mut Harness<'_, App>) {
    let t0 = Instant::now();
    let mut quiet = 0;
    while quiet < 3 {
        h.step();
        if h.state().busy() {
            quiet = 0;
            std::thread::sleep(Duration::from_millis(5));
        } else {
            quiet += 1;
        }
        assert!(t0.elapsed() < Duration::from_secs(120), "background work did not finish");
    }
}

fn demo_app() -> Harness<'static, App> {
    let mut h = harness(App::new(AppConfig::headless(None)));
    settle(&mut h);
    h
}

/// A canonical recording of the model driving the course (what a logger would have written).
fn write_run(dir: &Path, name: &str, speed_kmh: f64, b: f64, torque: bool) -> PathBuf {
    let run = sim::simulate_course(&Params::nominal(), &Course::paper(b), speed_kmh / 3.6, &SimConfig::default()).unwrap();
    let mut rec: Recording = run.to_recording("test car");
    rec.extra.clear();
    if !torque {
        rec.steer_torque_nm = None;
    }
    let path = dir.join(name);
    data::write_recording(&rec, &path).unwrap();
    path
}

/// Open the typed-path bar for `button` (native dialogs are off headless) and submit `path`.
fn type_path(h: &mut Harness<'_, App>, button: &str, action: &str, path: &Path) {
    h.get_by_label(button).click();
    h.step();
    h.step();
    h.get_by_label("path").focus();
    h.step();
    // Replace whatever the field suggested.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.step();
    h.get_by_label("path").type_text(&path.display().to_string());
    h.step();
    h.get_by_label(action).click();
    h.step();
}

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
    for v in View::ALL {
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
    assert!(h.query_all_by_label_contains("%").next().is_some(), "the change from the preset is shown");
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
fn a_malformed_file_shows_one_sentence_and_the_rest_still_load() {
    let dir = tempfile::tempdir().unwrap();
    write_run(dir.path(), "good.csv", 50.0, 35.0, true);
    let mut bad = String::from(
        "# steertune-recording: 1\n# car: test car\n# cone_distance_m: 35\ntime_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g\n",
    );
    for i in 0..20 {
        bad.push_str(&format!("{:.2},50,1.0,0.5,0.01\n", i as f64 * 0.01));
    }
    bad.push_str("0.20,50,abc,0.5,0.01\n");
    std::fs::write(dir.path().join("bad.csv"), bad).unwrap();

    let mut cfg = AppConfig::headless(None);
    cfg.demo_on_first_start = false;
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    type_path(&mut h, "Open recordings…", "Open path", dir.path());
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.runs.runs.len(), 1, "the good file loaded");
    assert_eq!(app.problems.len(), 1, "{:?}", app.problems);
    let p = &app.problems[0];
    assert!(p.contains("bad.csv") && p.contains("line 25"), "names file and line: {p}");
    assert!(!p.trim_end_matches('.').contains(". "), "one sentence: {p}");
    assert!(h.query_all_by_label_contains("bad.csv").next().is_some(), "the sentence is on screen");
}

#[test]
fn a_preset_saves_atomically_and_loads_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("my-car.json");
    let mut h = demo_app();
    h.get_by_label("assist_gain").set_value_accesskit(12.5);
    settle(&mut h);
    assert_eq!(h.state().params[P::AssistGain], 12.5);
    assert!(h.query_by_label_contains("(modified)").is_some());
    type_path(&mut h, "Save as…", "Save to path", &path);
    settle(&mut h);
    let (saved, _) = Preset::load(&path).unwrap();
    assert_eq!(saved.name, "my-car");
    assert_eq!(saved.params[P::AssistGain], 12.5);
    for key in ["date", "based_on", "changed_parameters", "source_runs", "fitted"] {
        assert!(saved.provenance.contains_key(key), "provenance has {key}: {:?}", saved.provenance);
    }
    assert!(saved.provenance["changed_parameters"].get("assist_gain").is_some());
    assert_eq!(h.state().base.preset.name, "my-car", "save as makes it the current preset");
    assert!(std::fs::read_dir(dir.path()).unwrap().count() == 1, "no temporary file left behind");

    // Flat table export.
    let table = dir.path().join("table.csv");
    h.get_by_label("Export").click();
    h.step();
    h.step();
    type_path(&mut h, "Flat parameter table (CSV)…", "Export to path", &table);
    settle(&mut h);
    let text = std::fs::read_to_string(&table).unwrap();
    assert!(text.starts_with("parameter,symbol,value,unit") && text.contains("assist_gain,Tgain,12.5"), "{text}");

    // Back to nominal, then open the saved preset.
    h.get_by_label("Presets").click();
    h.step();
    h.step();
    h.get_by_label("paper-nominal").click();
    settle(&mut h);
    assert_eq!(h.state().params[P::AssistGain], 9.0);
    h.get_by_label("Presets").click();
    h.step();
    h.step();
    type_path(&mut h, "Open preset file…", "Open path", &path);
    settle(&mut h);
    assert_eq!(h.state().params[P::AssistGain], 12.5);
    assert_eq!(h.state().base.preset.name, "my-car");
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
    for v in View::ALL {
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
fn a_logger_csv_goes_through_the_mapping_dialog_which_remembers_the_layout() {
    let dir = tempfile::tempdir().unwrap();
    let run = sim::simulate_course(&Params::nominal(), &Course::paper(35.0), 40.0 / 3.6, &SimConfig::default()).unwrap();
    let write = |name: &str| {
        let mut s = String::from("Zeit;Geschw;Lenkwinkel;QuerBeschl\ns;km/h;deg;m/s2\n");
        for i in 0..run.t.len() {
            // Angle logged positive to the right: the dialog must invert it.
            s.push_str(&format!("{:.3};{:.2};{:.3};{:.4}\n", run.t[i], run.speed_mps * 3.6, -run.theta[i].to_degrees(), run.lat_acc[i]));
        }
        let p = dir.path().join(name);
        std::fs::write(&p, s).unwrap();
        p
    };
    let first = write("log1.csv");
    let mut cfg = AppConfig::headless(None);
    cfg.files = vec![first];
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    assert_eq!(h.state().mapping_queue.len(), 1, "asks for a mapping");
    assert!(h.query_by_label("Column mapping").is_some());
    // Time, speed, angle and lateral acceleration are guessed in column order; invert the angle.
    let invert = h.get_all_by_label("invert").nth(2).expect("angle row");
    invert.click();
    h.step();
    h.get_by_label("Load").click();
    settle(&mut h);
    let app = h.state();
    assert!(app.mapping_queue.is_empty());
    assert_eq!(app.runs.runs.len(), 1);
    let m = app.runs.runs[0].metrics.as_ref().unwrap();
    assert!(m.steering_sensitivity_g_per_100deg > 0.0, "inverted angle gives a positive sensitivity");
    assert_eq!(app.mappings.len(), 1, "the mapping is remembered for the layout");
    // A second file of the same layout loads without asking.
    let second = write("log2.csv");
    h.state_mut().load_paths(&[second]);
    settle(&mut h);
    assert!(h.state().mapping_queue.is_empty());
    assert_eq!(h.state().runs.runs.len(), 2);
}

#[test]
fn the_session_is_restored_on_the_next_start() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("session.json");
    let mut h = harness(App::new(AppConfig::headless(Some(session.clone()))));
    settle(&mut h);
    h.get_by_label(View::Loops.label()).click();
    h.get_by_label("mass").set_value_accesskit(1555.0);
    settle(&mut h);
    let hidden = h.state().runs.runs[3].path.clone();
    let id = h.state().runs.runs[3].id;
    h.state_mut().runs.get_mut(id).unwrap().hidden = true;
    h.state_mut().autosave(true);
    drop(h);
    assert!(session.is_file());

    let mut h = harness(App::new(AppConfig::headless(Some(session))));
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.view, View::Loops);
    assert_eq!(app.params[P::Mass], 1555.0);
    assert_eq!(app.runs.runs.len(), 40);
    assert!(app.runs.by_path(&hidden).unwrap().hidden);
}

/// A file dropped on the window, as the windowing backend would hand it over.
#[derive(Debug)]
struct Dropped(PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

#[test]
fn dropping_a_folder_loads_its_runs_grouped_by_cone_distance() {
    let dir = tempfile::tempdir().unwrap();
    let sub = dir.path().join("car");
    std::fs::create_dir(&sub).unwrap();
    write_run(&sub, "b35_v30.csv", 30.0, 35.0, true);
    write_run(&sub, "b55_v30.csv", 30.0, 55.0, true);
    std::fs::write(sub.join("notes.md"), "not a recording").unwrap();
    let mut cfg = AppConfig::headless(None);
    cfg.demo_on_first_start = false;
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    h.input_mut().dropped_files.push(std::sync::Arc::new(Dropped(dir.path().to_path_buf())));
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.runs.runs.len(), 2, "{:?}", app.problems);
    assert!(app.problems.is_empty(), "{:?}", app.problems);
    let groups = app.runs.groups();
    assert_eq!(groups.len(), 1);
    assert_eq!(groups[0].cones.iter().map(|c| c.cone_distance).collect::<Vec<_>>(), vec![Some(35.0), Some(55.0)]);
    assert!(h.query_by_label("b = 35 m").is_some() && h.query_by_label("b = 55 m").is_some());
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
fn the_shipped_logger_example_maps_itself_without_torque() {
    // Semicolons, a units row in ms, m/s, rad, m/s2, and an angle whose name says positive is to
    // the right: the proposal is sure of every channel, so no dialog asks.
    let example = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/examples/logger-no-torque.csv");
    let mut cfg = AppConfig::headless(None);
    cfg.files = vec![example];
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    let app = h.state();
    assert!(app.mapping_queue.is_empty(), "nothing stays ambiguous");
    assert_eq!(app.runs.runs.len(), 1, "{:?}", app.problems);
    let m = app.runs.runs[0].metrics.as_ref().unwrap();
    assert!(m.torque_gradient_nm_per_g.is_none());
    assert!((m.mean_speed_kmh - 50.0).abs() < 3.0, "units from the file's units row: {}", m.mean_speed_kmh);
    // Positive only if the right-positive angle was inverted.
    assert!(m.steering_sensitivity_g_per_100deg > 0.5, "{}", m.steering_sensitivity_g_per_100deg);
    assert!(h.query_all_by_label_contains("no torque channel").next().is_some());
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
    for v in View::ALL {
        h.get_by_label(v.label()).click();
        settle(&mut h);
    }
    h.get_by_label(View::TimeSeries.label()).click();
    settle(&mut h);
    assert!(h.query_all_by_label_contains("cannot replay this run").next().is_some());
    assert!(h.query_all_by_label_contains("no metrics").next().is_some());
}

/// Sensitivity view: a reduced sweep (three parameters, one cone distance, two speeds) runs
/// off the UI thread with a progress bar, its heatmap cell shows the relative change in percent,
/// clicking a cell selects the parameter's Fig. 10 curves, and the table exports as CSV.
#[test]
fn the_sensitivity_sweep_runs_in_the_background_and_fills_the_heatmap() {
    use steertune::analysis::sensitivity::SweepConfig;
    use steertune::app::views::sensitivity::cell_text;
    let mut h = demo_app();
    h.get_by_label(View::Sensitivity.label()).click();
    h.step();
    h.state_mut().sensitivity.config = SweepConfig {
        speeds_kmh: vec![20.0, 50.0],
        cone_distances_m: vec![35.0],
        parameters: vec![P::PinionRadius, P::AssistGain, P::Mass],
        ..Default::default()
    };
    h.get_by_label("Run sweep").click();
    h.step();
    assert!(h.state().sensitivity.running(), "the sweep runs in the background");
    // The window keeps drawing while it runs: a progress bar with done / total.
    assert!(h.query_all_by_label_contains("runs").next().is_some());
    settle(&mut h);
    let app = h.state();
    assert!(app.sensitivity.error.is_none(), "{:?}", app.sensitivity.error);
    let table = app.sensitivity.table.as_ref().expect("the sweep finished");
    assert_eq!(table.nominal.len(), 2);
    assert_eq!(table.rows.len(), 3 * 6 * 2);
    let row = table.row(P::PinionRadius, 35.0, 50.0, 35.0).expect("pinion radius +35 % at 50 km/h");
    // A larger pinion radius steers more per degree of steering wheel.
    assert!(row.steering_sensitivity > 0.1, "{}", row.steering_sensitivity);
    let text = cell_text(row.steering_sensitivity);
    h.step();
    let cell = h.query_all_by_label(&text).next().expect("the heatmap shows the cell's value in %");
    cell.click();
    h.step();
    h.step();
    assert_eq!(h.state().sensitivity.selected, Some(P::PinionRadius), "clicking a cell picks its parameter");
    assert!(h.query_all_by_label_contains("against speed").next().is_some(), "the Fig. 10 curves are drawn");

    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("sens.csv");
    type_path(&mut h, "Export CSV…", "Export to path", &csv);
    let text = std::fs::read_to_string(&csv).expect("the CSV was written");
    assert_eq!(text.lines().count(), 1 + 36);
    assert!(text.starts_with("parameter,change_pct"));
}

/// A sweep can be cancelled; the window says so and keeps no half table.
#[test]
fn the_sensitivity_sweep_can_be_cancelled() {
    let mut h = demo_app();
    h.get_by_label(View::Sensitivity.label()).click();
    h.step();
    h.get_by_label("Run sweep").click();
    h.step();
    h.get_by_label("Cancel").click();
    settle(&mut h);
    let app = h.state();
    assert!(app.sensitivity.table.is_none());
    assert!(app.sensitivity.error.as_deref().is_some_and(|e| e.contains("cancelled")), "{:?}", app.sensitivity.error);
}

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
    assert!(h.state().tuning.error.is_none(), "{:?}", h.state().tuning.error);
    assert_eq!(h.state().tuning.steps.len(), 1);
    assert!(h.query_all_by_label("Sim nominal").next().is_some());
    for _ in 0..2 {
        let app = h.state();
        let p = app.tuning.proposal.as_ref().expect("a proposal").as_ref().expect("the proposal worked");
        assert!(!p.no_change_needed, "the mismatch needs a change: {}", p.summary);
        assert!(p.changes.iter().all(|c| !c.reason.is_empty()), "every change says why");
        h.get_by_label("Apply").click();
        settle(&mut h);
        assert!(h.state().tuning.error.is_none(), "{:?}", h.state().tuning.error);
    }
    let app = h.state();
    let steps = &app.tuning.steps;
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

    // Use the last step: the App's parameters take it, and undo goes back.
    let before = h.state().params;
    let tuned = h.state().tuning.steps[2].params;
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
    assert_eq!(h.state().tuning.steps.len(), 1);
    h.get_by_label("Apply").click();
    h.step();
    assert!(h.state().tuning.running(), "the step runs in the background");
    h.step();
    let t0 = Instant::now();
    h.get_by_label("Cancel").click();
    settle(&mut h);
    let cancelled = t0.elapsed().as_secs_f64();
    eprintln!("a session start took {full:.2} s; the cancelled step ended after {cancelled:.2} s");
    assert!(cancelled < 0.5 * full, "the step stops midway: {cancelled:.2} s against {full:.2} s for a whole one");
    assert_eq!(h.state().tuning.steps.len(), 1, "no step was added");
    assert!(h.state().tuning.error.as_deref().is_some_and(|e| e.contains("cancelled")), "{:?}", h.state().tuning.error);
    // The proposal is still there to edit: rejecting it unticks every change.
    assert!(h.state().tuning.edits.iter().any(|e| e.accepted));
    h.get_by_label("Reject all").click();
    h.step();
    assert!(h.state().tuning.edits.iter().all(|e| !e.accepted), "every change rejected");
}

/// Step frames until the background work is done, with a longer limit than `settle` (a diagnosis
/// is a few dozen fits).
fn settle_long(h: &mut Harness<'_, App>, limit: Duration) {
    let t0 = Instant::now();
    while h.state().busy() {
        h.step();
        std::thread::sleep(Duration::from_millis(20));
        assert!(t0.elapsed() < limit, "background work did not finish in {limit:?}");
    }
    settle(h);
}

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
    assert!(h.state().diagnose.running(), "the diagnosis runs in the background");
    // The rest of the window stays usable meanwhile: another view draws.
    h.get_by_label(View::TimeSeries.label()).click();
    h.step();
    h.get_by_label(View::Diagnose.label()).click();
    h.step();
    let t0 = Instant::now();
    settle_long(&mut h, Duration::from_secs(900));
    eprintln!("diagnosis of {car}: {:.1} s", t0.elapsed().as_secs_f64());
    assert!(h.state().diagnose.error.is_none(), "{:?}", h.state().diagnose.error);
    let d = &h.state().diagnose.found.as_ref().expect("a diagnosis").diagnosis;
    assert_eq!(d.verdict, Some("column_friction"), "{}", d.summary);
    let before = d.baseline.rms_after;
    assert!(h.query_all_by_label_contains("Missing effect found: column_friction").next().is_some());

    // A cancelled fit changes nothing.
    h.get_by_label("Add column_friction and fit").click();
    h.step();
    h.step();
    h.get_by_label("Cancel fit").click();
    settle_long(&mut h, Duration::from_secs(600));
    assert!(h.state().diagnose.added.is_none(), "a cancelled fit adds nothing");
    assert_eq!(h.state().params, preset.params, "a cancelled fit leaves the parameters as they were");
    assert!(h.state().diagnose.error.as_deref().is_some_and(|e| e.contains("cancelled")), "{:?}", h.state().diagnose.error);

    h.get_by_label("Add column_friction and fit").click();
    h.step();
    let t0 = Instant::now();
    settle_long(&mut h, Duration::from_secs(600));
    eprintln!("fit with column friction: {:.1} s", t0.elapsed().as_secs_f64());
    assert!(h.state().diagnose.error.is_none(), "{:?}", h.state().diagnose.error);
    let added = h.state().diagnose.added.as_ref().expect("the effect was fitted");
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
    let shown = h.state().diagnose.added.as_ref().unwrap().floor.torque_nm.unwrap();
    assert!((0.7..=1.4).contains(&(shown / floor)), "estimated floor {shown} against the true model's {floor}");
    assert!(h.query_all_by_label_contains("the gap is closed").next().is_some(), "the view says the error reached the floor");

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
    settle_long(&mut h, Duration::from_secs(900));
    let d = &h.state().diagnose.found.as_ref().expect("a diagnosis").diagnosis;
    assert_eq!(d.verdict, None, "{}", d.summary);
    assert!(d.candidates.iter().all(|c| !c.significant));
    assert!(h.query_all_by_label_contains("Nothing is missing").next().is_some(), "the view says so: {}", d.summary);
    assert!(h.query_all_by_label_contains("and fit").next().is_none(), "no effect is offered to add");
    assert!(h.query_all_by_label_contains("nothing to add with confidence").next().is_some());
}
