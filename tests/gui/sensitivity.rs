//! The sensitivity view driven headless: a reduced sweep in the background filling the heatmap,
//! cancelling it, and the parameter picker it shares with the global study.

use crate::common::{demo_app, labels_containing, settle, shows, type_path};
use egui_kittest::kittest::Queryable;
use steertune::app::egui::accesskit::Role;
use steertune::app::View;
use steertune::model::{P, TABLE5};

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
    h.state_mut().flows.sensitivity.config = SweepConfig {
        speeds_kmh: vec![20.0, 50.0],
        cone_distances_m: vec![35.0],
        parameters: vec![P::PinionRadius, P::AssistGain, P::Mass],
        ..Default::default()
    };
    h.get_by_label("Run sweep").click();
    h.step();
    assert!(h.state().flows.sensitivity.running(), "the sweep runs in the background");
    // The window keeps drawing while it runs: a progress bar with done / total, the total being
    // the grid's runs: (1 nominal + 3 parameters x 6 levels) x 2 speeds x 1 cone distance.
    let total = (1 + 3 * 6) * 2;
    h.step();
    let bar = labels_containing(&h, " / ").into_iter().find(|l| l.ends_with(" runs")).expect("a progress bar");
    assert!(bar.ends_with(&format!(" / {total} runs")), "{bar}");
    settle(&mut h);
    let app = h.state();
    assert!(app.flows.sensitivity.error.is_none(), "{:?}", app.flows.sensitivity.error);
    let table = app.flows.sensitivity.table.as_ref().expect("the sweep finished");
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
    assert_eq!(h.state().flows.sensitivity.selected, Some(P::PinionRadius), "clicking a cell picks its parameter");
    assert!(h.query_all_by_label_contains("against speed").next().is_some(), "the Fig. 10 curves are drawn");

    let dir = tempfile::tempdir().unwrap();
    // The Fig. 10 curves export like every plot: one column per level and the nominal.
    let curves = dir.path().join("curves.csv");
    let text = crate::export::exported_csv(&mut h, "against speed, b = 35 m, per level", &curves);
    let header = text.lines().next().unwrap();
    assert!(header.contains("nominal") && header.contains("+35 %") && header.contains("-35 %"), "{header}");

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
    assert!(app.flows.sensitivity.table.is_none());
    assert!(app.flows.sensitivity.error.as_deref().is_some_and(|e| e.contains("cancelled")), "{:?}", app.flows.sensitivity.error);
}

/// One parameter picker for both studies: the same heading with the count picked, and unticking
/// a parameter takes it out of that study's list only.
#[test]
fn the_sensitivity_sweep_and_the_global_study_share_one_parameter_picker() {
    let mut h = demo_app();
    let all = format!("parameters ({} of {}):", TABLE5.len(), TABLE5.len());
    let one_less = format!("parameters ({} of {}):", TABLE5.len() - 1, TABLE5.len());
    h.get_by_label(View::Sensitivity.label()).click();
    h.step();
    h.get_by_label("Sweep grid").click();
    h.step();
    h.step();
    assert!(shows(&h, &all), "the sweep's picker heading");
    h.get_by_role_and_label(Role::CheckBox, P::PinionRadius.name()).click();
    h.step();
    h.step();
    assert!(shows(&h, &one_less));
    assert!(!h.state().flows.sensitivity.config.parameters.contains(&P::PinionRadius));

    h.get_by_label(View::GlobalSensitivity.label()).click();
    h.step();
    h.step();
    assert!(shows(&h, &all), "the global study's picker is the same widget, with its own list");
    h.get_by_role_and_label(Role::CheckBox, P::Mass.name()).click();
    h.step();
    h.get_by_role_and_label(Role::CheckBox, P::Mass.name()).click();
    h.step();
    h.step();
    let gsa = &h.state().flows.gsa.parameters;
    assert_eq!(gsa.len(), TABLE5.len(), "ticked again");
    let order: Vec<usize> = gsa.iter().map(|p| TABLE5.iter().position(|q| q == p).unwrap()).collect();
    assert!(order.windows(2).all(|w| w[0] < w[1]), "kept in Table 5's order: {order:?}");
    assert!(!h.state().flows.sensitivity.config.parameters.contains(&P::PinionRadius), "the sweep's list is untouched");
}
