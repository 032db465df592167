//! The window's exports and the cars side by side, driven headless (egui_kittest): a plot's
//! context menu saves its visible data as CSV (zoomed: only the visible range) and the plot as
//! SVG; the metrics-vs-speed view shows the five demo cars at once with their table.

use std::path::Path;

use crate::common::{harness_sized, settle};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use steertune::app::egui;
use steertune::app::views::metrics_speed::ALL_CARS;
use steertune::app::{App, AppConfig, View};

/// Right-click inside the plot under the label `title`, pick `entry`, type `path` in the path bar
/// (native dialogs are off headless).
pub(crate) fn export_plot(h: &mut Harness<'_, App>, title: &str, entry: &str, path: &Path, zoom: Option<f32>) {
    // The plot's title, exactly or as part of a longer title, scrolled into view with room for
    // the plot below it.
    let title_node =
        |h: &Harness<'_, App>| h.query_by_label(title).or_else(|| h.query_all_by_label_contains(title).next()).map(|n| n.rect());
    if title_node(h).is_some_and(|r| r.bottom() + 120.0 > h.ctx.content_rect().bottom()) {
        h.query_by_label(title).or_else(|| h.query_all_by_label_contains(title).next()).unwrap().scroll_to_me();
        h.step();
        h.step();
    }
    let r = h
        .query_by_label(title)
        .or_else(|| h.query_all_by_label_contains(title).next())
        .unwrap_or_else(|| panic!("no plot titled {title:?}"))
        .rect();
    // Past the y axis, well inside a wide plot; else nearer its left edge (a narrow plot, two
    // side by side in a column), where a plot drawn right of its title starts.
    for dx in [300.0, 100.0] {
        let pos = egui::pos2(r.left() + dx, r.bottom() + 40.0);
        h.event(egui::Event::PointerMoved(pos));
        h.step();
        if let Some(z) = zoom {
            h.event(egui::Event::Zoom(z));
            h.step();
            h.step();
        }
        for pressed in [true, false] {
            h.event(egui::Event::PointerButton { pos, button: egui::PointerButton::Secondary, pressed, modifiers: Default::default() });
        }
        h.step();
        h.step();
        if h.query_by_label(entry).is_some() {
            break;
        }
    }
    h.get_by_label(entry).click();
    h.step();
    h.step();
    h.get_by_label("path").focus();
    h.step();
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::A);
    h.step();
    h.get_by_label("path").type_text(&path.display().to_string());
    h.step();
    h.get_by_label("Export to path").click();
    h.step();
}

/// The visible data of the plot titled `title` (exactly or in part), exported as CSV to `path`
/// through its context menu and read back.
pub(crate) fn exported_csv(h: &mut Harness<'_, App>, title: &str, path: &Path) -> String {
    export_plot(h, title, "Export visible data as CSV…", path, None);
    crate::common::settle(h);
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("the plot {title:?} was not exported to {}: {e}", path.display()))
}

#[test]
fn a_plot_exports_its_visible_data_as_csv_and_itself_as_svg() {
    let mut h = harness_sized(App::new(AppConfig::headless(None)), 1500.0, 1400.0);
    settle(&mut h);
    h.get_by_label(View::TimeSeries.label()).click();
    settle(&mut h);
    let dir = tempfile::tempdir().unwrap();
    let (id, run_t) = {
        let run = h.state().selected_run().expect("the demo selects a run");
        (run.id, run.rec.time_s.clone())
    };
    assert!(matches!(h.state().sim_of(id), Some(Ok(_))));
    let full = dir.path().join("full.csv");
    export_plot(&mut h, "lateral acceleration (g)", "Export visible data as CSV…", &full, None);
    let zoomed = dir.path().join("zoomed.csv");
    export_plot(&mut h, "lateral acceleration (g)", "Export visible data as CSV…", &zoomed, Some(4.0));
    let times = |p: &Path| -> Vec<f64> {
        let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}; notices {:?}", p.display(), h.state().notices.len()));
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("time (s),recorded: ay (g),simulated: ay (g),largest misfit: time (s),largest misfit: ay (g)"));
        lines.filter_map(|l| l.split(',').next()?.parse().ok()).collect()
    };
    let (tf, tz) = (times(&full), times(&zoomed));
    // Unzoomed the whole run is visible; zoomed 4x only about a quarter of it, one contiguous span.
    assert_eq!(tf.len(), run_t.len());
    assert!(tz.len() < run_t.len() / 2 && tz.len() > run_t.len() / 8, "{} of {} samples", tz.len(), run_t.len());
    let i0 = run_t.iter().position(|&t| t == tz[0]).unwrap();
    assert_eq!(&run_t[i0..i0 + tz.len()], &tz[..], "the visible samples, in order, none skipped");

    let svg = dir.path().join("torque.svg");
    export_plot(&mut h, "steering torque (Nm)", "Save as SVG…", &svg, None);
    let text = std::fs::read_to_string(&svg).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let series = doc.descendants().filter(|n| n.attribute("class") == Some("series")).count();
    // Recorded, simulated, the misfit crosses, the window lines.
    assert_eq!(series, 4, "{text:.300}");
    assert!(doc.descendants().any(|n| n.text() == Some("Td (Nm)")));
}

#[test]
fn the_five_demo_cars_side_by_side_in_metrics_vs_speed() {
    let mut h = harness_sized(App::new(AppConfig::headless(None)), 1500.0, 1400.0);
    settle(&mut h);
    h.get_by_label(View::MetricsVsSpeed.label()).click();
    settle(&mut h);
    assert!(h.query_by_label_contains("metrics at common speeds").is_none());
    h.get_by_label(ALL_CARS).click();
    settle(&mut h);
    assert!(h.query_by_label_contains("5 cars").is_some());
    assert!(h.query_by_label_contains("metrics at common speeds").is_some());
    // Every demo car appears in the table (its name as a row label).
    for car in h.state().runs.cars() {
        assert!(h.query_all_by_label(&car).next().is_some(), "{car} in the table");
    }
}
