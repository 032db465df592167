//! What every GUI test shares: the window driven headless (egui_kittest, no GPU) through the real
//! `App::show` each frame, and waiting for its background work.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use egui_kittest::kittest::{NodeT, Queryable};
use egui_kittest::Harness;
use steertune::app::egui;
use steertune::app::{App, AppConfig};
use steertune::data::{self, Recording};
use steertune::model::Params;
use steertune::sim::{self, Course, SimConfig};

/// Tall enough that the parameters panel needs no scrolling (kittest only sees widgets on screen).
pub fn harness(app: App) -> Harness<'static, App> {
    harness_sized(app, 1500.0, 2300.0)
}

pub fn harness_sized(app: App, width: f32, height: f32) -> Harness<'static, App> {
    Harness::builder().with_size(egui::vec2(width, height)).build_ui_state(|ui, app: &mut App| app.show(ui), app)
}

/// A window without the demo (no session, nothing loaded).
pub fn empty_app() -> App {
    let mut cfg = AppConfig::headless(None);
    cfg.demo_on_first_start = false;
    App::new(cfg)
}

/// Step frames until no background work is pending for three frames (or fail after three minutes).
pub fn settle(h: &mut Harness<'_, App>) {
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
        assert!(t0.elapsed() < Duration::from_secs(180), "background work did not finish");
    }
}

/// `settle` with a longer limit (a diagnosis is a few dozen fits).
pub fn settle_long(h: &mut Harness<'_, App>, limit: Duration) {
    let t0 = Instant::now();
    while h.state().busy() {
        h.step();
        std::thread::sleep(Duration::from_millis(20));
        assert!(t0.elapsed() < limit, "background work did not finish in {limit:?}");
    }
    settle(h);
}

/// The window with the bundled demo loaded and replayed.
pub fn demo_app() -> Harness<'static, App> {
    let mut h = harness(App::new(AppConfig::headless(None)));
    settle(&mut h);
    h
}

/// A canonical recording of the model driving the course (what a logger would have written).
pub fn write_run(dir: &Path, name: &str, speed_kmh: f64, b: f64, torque: bool) -> PathBuf {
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
pub fn type_path(h: &mut Harness<'_, App>, button: &str, action: &str, path: &Path) {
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

/// Some label of the window contains `text`.
pub fn shows(h: &Harness<'_, App>, text: &str) -> bool {
    h.query_all_by_label_contains(text).next().is_some()
}

/// The labels of the window that contain `text`, as drawn in the last frame.
pub fn labels_containing(h: &Harness<'_, App>, text: &str) -> Vec<String> {
    h.query_all_by_label_contains(text).filter_map(|n| n.accesskit_node().label()).collect()
}
