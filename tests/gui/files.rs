//! Files in and out of the window driven headless: recordings (malformed, logger CSVs through
//! the mapping dialog, dropped folders, the shipped logger example), presets, and the session.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::common::{demo_app, empty_app, harness, settle, shows, type_path, write_run};
use egui_kittest::kittest::Queryable;
use steertune::app::egui;
use steertune::app::{App, AppConfig, View};
use steertune::model::{Params, P};
use steertune::preset::Preset;
use steertune::sim::{self, Course, SimConfig};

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

    let mut h = harness(empty_app());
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
    // The columns are proposed by their German names; the sign the physics disputes (without a
    // gyro it cannot be sure) is the user's: invert the angle (the first sign in the grid: a time
    // and a speed have none).
    let invert = h.get_all_by_label("invert").next().expect("angle row");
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
    let mut h = harness(empty_app());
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

/// A logger CSV with German names (the layout an old session remembers below).
fn write_logger_csv(dir: &Path, name: &str) -> PathBuf {
    write_csv_with_header(dir, name, "Zeit;Geschw;Lenkwinkel;QuerBeschl")
}

/// A logger CSV whose channels no name says (the mapping dialog asks for them).
fn write_unnamed_logger_csv(dir: &Path, name: &str) -> PathBuf {
    write_csv_with_header(dir, name, "Zeit;K1;K2;K3")
}

fn write_csv_with_header(dir: &Path, name: &str, header: &str) -> PathBuf {
    let run = sim::simulate_course(&Params::nominal(), &Course::paper(35.0), 40.0 / 3.6, &SimConfig::default()).unwrap();
    let mut s = format!("{header}\ns;km/h;deg;m/s2\n");
    for i in 0..run.t.len() {
        s.push_str(&format!("{:.3};{:.2};{:.3};{:.4}\n", run.t[i], run.speed_mps * 3.6, run.theta[i].to_degrees(), run.lat_acc[i]));
    }
    let p = dir.join(name);
    std::fs::write(&p, s).unwrap();
    p
}

/// A session written by another version names a parameter this one does not have: the known
/// values are restored and the status bar names the ignored one and the session file.
#[test]
fn unknown_parameter_names_in_a_saved_session_are_named_not_dropped_silently() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("session.json");
    let text = r#"{"version":1,"runs":[],"preset":"paper-nominal","params":{"mass":1555.0,"tyre_wear_factor":0.3},"view":"Loops","selected":null,"mappings":{}}"#;
    std::fs::write(&session, text).unwrap();
    let mut h = harness(App::new(AppConfig::headless(Some(session.clone()))));
    settle(&mut h);
    let app = h.state();
    assert_eq!(app.params[P::Mass], 1555.0, "the known value is restored");
    assert_eq!(app.view, View::Loops);
    let said: Vec<&str> = app.notices.iter().map(|n| n.text.as_str()).collect();
    let notice = said.iter().find(|t| t.contains("tyre_wear_factor")).unwrap_or_else(|| panic!("the ignored name is reported: {said:?}"));
    assert!(notice.contains(&session.display().to_string()), "names the session file: {notice}");
    assert!(!notice.contains("mass"), "only the unknown name is listed: {notice}");
    assert!(shows(&h, "tyre_wear_factor"), "the notice is on screen");
}

/// While the mapping dialog waits for the user, parameter edits still reach the session file.
#[test]
fn the_session_is_saved_while_a_mapping_dialog_is_open() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("session.json");
    let mut cfg = AppConfig::headless(Some(session.clone()));
    cfg.files = vec![write_unnamed_logger_csv(dir.path(), "log1.csv")];
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    assert_eq!(h.state().mapping_queue.len(), 1, "the dialog is open");
    h.get_by_label("mass").set_value_accesskit(1555.0);
    // Autosave runs at most once a second.
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(1500) {
        h.step();
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(h.state().mapping_queue.len(), 1, "the dialog is still open");
    let saved: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&session).expect("a session was written")).unwrap();
    assert_eq!(saved["params"]["mass"].as_f64(), Some(1555.0), "the edit is in the session file");
}

/// A session saved before one mapping model served every format remembers a CSV layout as an old
/// column mapping: it still opens, and a file of that layout loads through it without asking,
/// with the units and sign it chose; an entry that is no mapping at all is left out, and the rest
/// of the session still restores.
#[test]
fn an_old_session_s_column_mappings_still_load_their_files() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("session.json");
    let old = r#"{"time":{"column":"Zeit","unit":"s","invert":false},"speed":{"column":"Geschw","unit":"","invert":false},
        "steer_angle":{"column":"Lenkwinkel","unit":"deg","invert":false},"lat_acc":{"column":"QuerBeschl","unit":"m/s^2","invert":false},
        "steer_torque":null,"yaw_rate":null,"delimiter":59,"header_line":1,"units_line":2,"first_data_line":3}"#;
    let text = format!(
        r#"{{"version":1,"runs":[],"preset":"paper-nominal","params":{{"mass":1555.0}},"view":"Loops","selected":null,
        "mappings":{{"zeit|geschw|lenkwinkel|querbeschl":{old},"broken|layout":{{"speed":3}}}}}}"#
    );
    std::fs::write(&session, text).unwrap();
    let mut h = harness(App::new(AppConfig::headless(Some(session.clone()))));
    settle(&mut h);
    assert_eq!(h.state().params[P::Mass], 1555.0, "the rest of the session restores");
    assert_eq!(h.state().mappings.len(), 1, "the old mapping is kept, the broken entry left out");
    let said: Vec<&str> = h.state().notices.iter().map(|n| n.text.as_str()).collect();
    assert!(said.iter().any(|t| t.contains("\"broken|layout\"") && t.contains("left out")), "the broken entry is named: {said:?}");
    let file = write_logger_csv(dir.path(), "log1.csv");
    h.state_mut().load_paths(&[file]);
    settle(&mut h);
    let app = h.state();
    assert!(app.mapping_queue.is_empty(), "the remembered layout loads without asking");
    assert_eq!(app.runs.runs.len(), 1);
    let m = app.runs.runs[0].metrics.as_ref().unwrap();
    assert!((m.mean_speed_kmh - 40.0).abs() < 3.0, "the speed in the units row's km/h: {}", m.mean_speed_kmh);
    assert!(m.steering_sensitivity_g_per_100deg > 0.5, "{}", m.steering_sensitivity_g_per_100deg);
}

/// A logger export whose time column is not named as one (`Stamp`, in ms by its units row, and a
/// yaw rate the proposal cannot name): the dialog says why it asks, proposes the other columns by
/// their names (the time from the first column, saying no name says so) with the units of the
/// units row, and the user's choice, a yaw rate instead of "(none)" among
/// them, loads the run on the file's own times, through the reader the command line uses.
#[test]
fn the_mapping_dialog_asks_for_a_time_column_and_reads_the_file_as_the_cli_does() {
    use steertune::data::signal_map::MappedChannel;
    let dir = tempfile::tempdir().unwrap();
    let run = sim::simulate_course(&Params::nominal(), &Course::paper(35.0), 40.0 / 3.6, &SimConfig::default()).unwrap();
    let mut s = String::from("Stamp;Geschw;Lenkwinkel;QuerBeschl;Kanal5\nms;km/h;deg;m/s2;deg/s\n");
    for i in 0..run.t.len() {
        let r = run.lat_acc[i] / run.speed_mps;
        s.push_str(&format!(
            "{:.0};{:.2};{:.3};{:.4};{:.4}\n",
            run.t[i] * 1000.0,
            run.speed_mps * 3.6,
            run.theta[i].to_degrees(),
            run.lat_acc[i],
            r.to_degrees()
        ));
    }
    let path = dir.path().join("stamp.csv");
    std::fs::write(&path, s).unwrap();
    let mut cfg = AppConfig::headless(None);
    cfg.files = vec![path];
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    assert_eq!(h.state().mapping_queue.len(), 1, "asks for the columns");
    assert!(shows(&h, "no time column"), "the dialog says why it asks");
    let d = &h.state().mapping_queue[0];
    assert_eq!(d.mapping.channels["time_s"].source, "Stamp", "no name says time: the first column");
    assert_eq!(d.mapping.channels["speed_kmh"].source, "Geschw", "the speed by its name");
    assert_eq!(d.mapping.channels["time_s"].unit, "", "its unit from the file (the units row's ms)");
    assert!(d.mapping.get(steertune::data::Quantity::YawRate).is_none(), "no name says yaw rate");
    let yaw = MappedChannel { source: "Kanal5".into(), unit: String::new(), inverted: false, confidence: 1.0, reason: String::new() };
    h.state_mut().mapping_queue[0].mapping.channels.insert("yaw_rate_dps".into(), yaw);
    h.step();
    h.get_by_label("Load").click();
    settle(&mut h);
    let app = h.state();
    assert!(app.mapping_queue.is_empty(), "{:?}", app.mapping_queue.front().and_then(|d| d.error.clone()));
    let rec = &app.runs.runs[0].rec;
    let duration = rec.time_s[rec.len() - 1] - rec.time_s[0];
    assert!((duration - (run.t[run.t.len() - 1] - run.t[0])).abs() < 1e-3, "the file's own times: {duration} s");
    assert!(rec.yaw_rate_radps.is_some(), "the yaw rate the user chose");
}

/// A Tesla Track Mode style export (issue 30): its own names and units, a clock restarting at each
/// lap, repeated stamps, irregular rows, whole mph and an angle positive to the right. The window
/// opens it with no dialog, on one time line, the angle flipped by physics, and lists each repair.
#[test]
fn a_tesla_style_export_opens_without_a_dialog_and_says_what_was_repaired() {
    let dir = tempfile::tempdir().unwrap();
    let run = sim::simulate_course(&Params::nominal(), &Course::paper(35.0), 50.0 / 3.6, &SimConfig::default()).unwrap();
    let s = tesla_csv(&run, true);
    let path = dir.path().join("tesla.csv");
    std::fs::write(&path, s).unwrap();
    let mut cfg = AppConfig::headless(None);
    cfg.files = vec![path];
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    let app = h.state();
    assert!(app.mapping_queue.is_empty(), "{:?}", app.mapping_queue.front().and_then(|d| d.error.clone()));
    assert_eq!(app.runs.runs.len(), 1, "{:?}", app.problems);
    let r = &app.runs.runs[0];
    let said = r.warnings.join("\n");
    assert!(said.contains("restarted 1 time(s) at the lap column's changes"), "{said}");
    assert!(said.contains("repeated a time stamp"), "{said}");
    assert!(said.contains("flipped"), "{said}");
    let span = r.rec.time_s[r.rec.len() - 1] - r.rec.time_s[0];
    assert!((span - (run.t[run.t.len() - 1] - run.t[0])).abs() < 0.1, "one time line: {span} s");
    let m = r.metrics.as_ref().unwrap();
    assert!(m.steering_sensitivity_g_per_100deg > 0.5, "the right-positive angle flipped: {}", m.steering_sensitivity_g_per_100deg);
}

/// The window reads the folder of every format that `report DIR` reads (`tests/log_formats.rs`):
/// the CSV loads at once, each file with named signals waits for its signals to be confirmed, and
/// after *Load* on each the runs are the same seven recordings.
#[test]
fn a_folder_of_every_format_reads_as_report_dir_reads_it() {
    let dir = tempfile::tempdir().unwrap();
    let files = crate::format_folder::write(dir.path());
    let mut h = harness(empty_app());
    settle(&mut h);
    h.state_mut().load_paths(&[dir.path().to_path_buf()]);
    settle(&mut h);
    let mut confirmed = 0;
    while !h.state().signal_queue.is_empty() && confirmed < 10 {
        h.get_by_label("Load").click();
        settle(&mut h);
        h.step();
        settle(&mut h);
        confirmed += 1;
    }
    let app = h.state();
    assert!(app.problems.is_empty(), "{:?}", app.problems);
    assert_eq!(confirmed, 6, "every file but the CSV asks for its signals");
    let mut got: Vec<PathBuf> = app.runs.runs.iter().map(|r| r.path.clone()).collect();
    got.sort();
    let mut want = files.clone();
    want.sort();
    assert_eq!(got, want);
    for r in &app.runs.runs {
        let cli = steertune::data::import::import(
            &r.path,
            &steertune::data::import::ImportOptions { dbc: Some(dir.path().join("toyota_2017.dbc")), fix_sign: true, ..Default::default() },
        )
        .unwrap();
        assert_eq!(r.rec.len(), cli.recording.len(), "{}: the window's recording is the command line's", r.path.display());
    }
}

/// A Tesla Track Mode style export of `run`: laps restarting the clock, repeated stamps, rows about
/// every 24 ms, whole mph, the angle positive to the right; `yaw`: with the yaw-rate column.
fn tesla_csv(run: &sim::CourseRun, yaw: bool) -> String {
    let mut s = String::from("Lap,Elapsed Time (ms),Speed (MPH),Lateral Acceleration (m/s^2),Steering Angle (deg)");
    s.push_str(if yaw { ",Yaw Rate (rad/s)\n" } else { "\n" });
    let lap_at = run.t[run.t.len() / 2];
    let (mut k, mut row) = (0, 0usize);
    while k < run.t.len() {
        let lap = usize::from(run.t[k] >= lap_at);
        let ms = ((run.t[k] - if lap == 1 { lap_at } else { 0.0 }) * 1e3).round();
        let r = run.lat_acc[k] / run.speed_mps;
        let mut line = format!("{lap},{ms},{},{:.3},{:.1}", (run.speed_mps / 0.44704).round(), run.lat_acc[k], -run.theta[k].to_degrees());
        line.push_str(&if yaw { format!(",{r:.4}\n") } else { "\n".to_string() });
        s.push_str(&line);
        if row % 50 == 7 {
            s.push_str(&line);
        }
        row += 1;
        // About every 24 ms, irregularly.
        k += if row % 3 == 0 { 3 } else { 2 };
    }
    s
}

/// The same export without a yaw rate: the angle's sign rests on one pair (angle against lateral
/// acceleration), so the physics cannot be sure and the dialog asks. It opens with the columns
/// the file's names say, with how sure the proposal is, not paired by position.
#[test]
fn the_mapping_dialog_proposes_a_tesla_export_s_columns_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let run = sim::simulate_course(&Params::nominal(), &Course::paper(35.0), 50.0 / 3.6, &SimConfig::default()).unwrap();
    let path = dir.path().join("tesla-no-yaw.csv");
    std::fs::write(&path, tesla_csv(&run, false)).unwrap();
    let mut cfg = AppConfig::headless(None);
    cfg.files = vec![path];
    let mut h = harness(App::new(cfg));
    settle(&mut h);
    assert_eq!(h.state().mapping_queue.len(), 1, "the disputed sign is asked about");
    let m = h.state().mapping_queue[0].mapping.clone();
    for (channel, column) in [
        ("time_s", "Elapsed Time (ms)"),
        ("speed_kmh", "Speed (MPH)"),
        ("steer_angle_deg", "Steering Angle (deg)"),
        ("lat_acc_mps2", "Lateral Acceleration (m/s^2)"),
    ] {
        let (_, e) =
            m.get(steertune::data::signal_map::role_by_name(channel).unwrap()).unwrap_or_else(|| panic!("{channel} proposed: {m:?}"));
        assert_eq!(e.source.trim_matches('"'), column, "{channel}");
        assert!(e.confidence >= 0.6, "{channel}: {}", e.confidence);
    }
    assert!(h.query_all_by_label_contains("by its name").next().is_some(), "the dialog shows why");
    assert!(h.query_all_by_label_contains("% sure").next().is_some(), "and how sure");
    h.state_mut().mapping_queue[0].mapping.channels.get_mut("steer_angle_deg").unwrap().inverted = true;
    h.step();
    h.get_by_label("Load").click();
    settle(&mut h);
    let app = h.state();
    assert!(app.mapping_queue.is_empty(), "{:?}", app.mapping_queue.front().and_then(|d| d.error.clone()));
    let m = app.runs.runs[0].metrics.as_ref().unwrap();
    assert!(m.steering_sensitivity_g_per_100deg > 0.5, "{}", m.steering_sensitivity_g_per_100deg);
}
