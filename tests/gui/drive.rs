//! The drive overview headless (egui_kittest): a stitched drive loaded as one recording, its
//! manoeuvres listed from the library's event finder, an event clicked into the selected run with
//! the library's per-event metrics, and an event ticked out of the comparisons.

use crate::common::{empty_app, harness_sized, settle};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use steertune::analysis::events::Thresholds;
use steertune::analysis::segments::analyse;
use steertune::app::{App, View};
use steertune::data;
use steertune::model::Params;
use steertune::synth::drive::{generate_drive, DriveConfig};

/// The standard stitched drive written to `dir`/drive.csv, opened in `app` on the drive overview
/// and analysed.
fn drive_window(dir: &std::path::Path, mut app: App) -> (steertune::synth::drive::Drive, Harness<'static, App>) {
    let d = generate_drive(&DriveConfig::standard(Params::nominal(), "drive car")).unwrap();
    let path = dir.join("drive.csv");
    data::write_recording(&d.recording, &path).unwrap();
    app.load_paths(std::slice::from_ref(&path));
    app.view = View::Drive;
    let mut h = harness_sized(app, 1600.0, 1600.0);
    settle(&mut h);
    h.run_steps(3);
    settle(&mut h);
    (d, h)
}

#[test]
fn drive_overview_lists_the_events_and_makes_a_clicked_one_the_selected_run() {
    let dir = tempfile::tempdir().unwrap();
    let (d, mut h) = drive_window(dir.path(), empty_app());
    let want = analyse(&d.recording, &Thresholds::default()).unwrap();

    // Every event of the library's analysis has its row, valid or with its reason.
    let shown = h.state().flows.drive.analysis().expect("the drive is analysed").drive.events.len();
    assert_eq!(shown, want.drive.events.len());
    for r in &want.runs {
        h.get_by_label(&format!("event {}", r.event.index));
    }
    h.get_by_label("speed falls to 7.7 km/h, below the 10 km/h floor");

    // Click event 3: it becomes the selected run, with the library's per-event metrics.
    h.get_by_label("event 3").click();
    h.run_steps(2);
    settle(&mut h);
    let app = h.state();
    let sel = app.selected_run().expect("an event is selected");
    assert!(sel.path.display().to_string().ends_with("drive.csv#event3"), "{}", sel.path.display());
    let m = sel.metrics.as_ref().expect("metrics of the event");
    let lib = want.runs[2].metrics.as_ref().unwrap();
    assert!((m.steering_sensitivity_g_per_100deg - lib.steering_sensitivity_g_per_100deg).abs() < 1e-9);
    // Grouped under the drive in the runs panel (the car name carries the drive's name).
    assert_eq!(sel.car(), "drive car · drive");
    assert!(!sel.hidden, "a clicked valid event is used in the comparisons");

    // Use all valid events, then tick event 3 out again.
    h.get_by_label("Use all valid events").click();
    h.run_steps(2);
    settle(&mut h);
    let visible =
        |h: &Harness<'_, App>| h.state().runs.runs.iter().filter(|r| r.path.to_string_lossy().contains("#event") && !r.hidden).count();
    assert_eq!(visible(&h), 8);
    h.get_by_label("use 3").click();
    h.run_steps(2);
    assert_eq!(visible(&h), 7);

    // The overview's plots export like every plot: the speed over the whole drive as CSV.
    let csv = dir.path().join("speed.csv");
    let text = crate::export::exported_csv(&mut h, "speed, km/h", &csv);
    assert!(text.lines().next().unwrap().contains("speed"), "{}", text.lines().next().unwrap());
    assert_eq!(text.lines().count() - 1, d.recording.len(), "every sample of the drive");
}

/// Event runs (`drive.csv#eventN`) and the car flow's split survive a restart: the session names the runs by their drive and
/// index, and the next start finds them again in the drive, with their visibility and samples.
#[test]
fn event_runs_are_restored_with_the_session() {
    let dir = tempfile::tempdir().unwrap();
    let session = dir.path().join("session.json");
    let mut cfg = steertune::app::AppConfig::headless(Some(session.clone()));
    cfg.demo_on_first_start = false;
    let (_, mut h) = drive_window(dir.path(), steertune::app::App::new(cfg));
    h.get_by_label("Use all valid events").click();
    h.run_steps(2);
    settle(&mut h);
    h.get_by_label("use 3").click();
    h.run_steps(2);
    let events = |app: &steertune::app::App| {
        let mut v: Vec<(String, bool, usize)> = app
            .runs
            .runs
            .iter()
            .filter(|r| r.path.to_string_lossy().contains("#event"))
            .map(|r| (r.path.display().to_string(), r.hidden, r.rec.len()))
            .collect();
        v.sort();
        v
    };
    let before = events(h.state());
    assert_eq!(before.len(), 8, "{before:?}");
    // The car flow's split goes with the session too.
    h.state_mut().flows.car_flow.holdout_pct = 45.0;
    h.state_mut().autosave(true);
    drop(h);

    let mut cfg = steertune::app::AppConfig::headless(Some(session));
    cfg.demo_on_first_start = false;
    let mut h = harness_sized(steertune::app::App::new(cfg), 1600.0, 1600.0);
    settle(&mut h);
    let app = h.state();
    assert!(app.problems.is_empty(), "{:?}", app.problems);
    assert_eq!(events(app), before);
    assert_eq!(app.flows.car_flow.holdout_pct, 45.0);
    assert!(app.runs.runs.iter().filter(|r| r.path.to_string_lossy().contains("#event")).all(|r| r.car() == "drive car · drive"));
}
