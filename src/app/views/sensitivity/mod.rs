//! Sensitivity (paper Tables 6 and 8, Fig. 10): every Table 5 parameter changed alone by each
//! level from the current parameters, the closed-loop course at each speed and cone distance, and
//! the metrics' relative change (eq. 24) as a heatmap parameter × level. Clicking a parameter
//! draws its metric-vs-speed curves for every level beside the nominal.
//!
//! The sweep is ~900 closed-loop runs (tens of seconds), so it runs as a `Task` with a progress
//! bar and Cancel; the table of the last finished sweep stays on screen meanwhile.
//!
//! `state.rs` holds the sweep's state and job; this file draws from its `State` and the `Workbench` and returns
//! [`Action`]s, which `state::apply` carries out after the frame's drawing.

mod state;

use eframe::egui::{self, Color32, RichText};
use egui_plot::Plot;

use crate::analysis::sensitivity::{levels, SensitivityRow, SensitivityTable, SweepConfig};
use crate::metrics::Metrics;
use crate::model::{P, TABLE5};

use super::super::export::ExportRequest;
use super::super::plots;
use super::super::workbench::Workbench;

pub use state::{apply, export_csv, Action, State};

pub use crate::metrics::Metric;

/// The relative change of `metric` in a sweep row (fraction).
fn relative(metric: Metric, r: &SensitivityRow) -> f64 {
    r.change(metric).unwrap_or(f64::NAN)
}

pub fn ui(ui: &mut egui::Ui, state: &mut State, wb: &mut Workbench) {
    let actions = draw(ui, state, wb);
    super::apply_after_drawing(ui, actions, |a| apply(state, wb, a));
}

/// The view from the window's state; what the user asked for comes back as actions.
pub fn draw(ui: &mut egui::Ui, state: &State, wb: &Workbench) -> Vec<Action> {
    let mut out = Vec::new();
    let s = &state;
    controls(ui, s, wb.sim.invalid.is_none(), &mut out);
    let mut config = s.config.clone();
    grid(ui, &mut config, !s.running());
    if config != s.config {
        out.push(Action::SetConfig(config));
    }
    if let Some(e) = &s.error {
        ui.label(RichText::new(e).color(plots::ERROR));
    }
    let Some(table) = &s.table else {
        plots::placeholder(
            ui,
            "Run the sweep to see how much each parameter moves each metric (paper Tables 6 and 8): every parameter changed alone by each level from the current parameters.",
            120.0,
        );
        return out;
    };
    selectors(ui, s, table, &mut out);
    egui::ScrollArea::vertical().id_salt("sensitivity_scroll").show(ui, |ui| {
        heatmap(ui, s, table, &mut out);
        ui.separator();
        if let Some(req) = curves(ui, s, table) {
            out.push(Action::ExportPlot(Box::new(req)));
        }
    });
    out
}

/// Run / Cancel, progress and export.
fn controls(ui: &mut egui::Ui, s: &State, valid: bool, out: &mut Vec<Action>) {
    ui.horizontal_wrapped(|ui| {
        let n_runs = sweep_runs(&s.config);
        if ui
            .add_enabled(!s.running() && valid && n_runs > 0 && !s.config.parameters.is_empty(), egui::Button::new("Run sweep"))
            .on_hover_text(format!("{n_runs} closed-loop runs from the current parameters"))
            .clicked()
        {
            out.push(Action::RunSweep);
        }
        ui.label(RichText::new(format!("{n_runs} runs")).weak());
        if let Some(task) = &s.task {
            // Until the sweep reports its count, the count its grid implies (the grid is locked
            // while it runs).
            let (done, total) = task.progress();
            let total = if total > 0 { total } else { n_runs };
            let frac = if total > 0 { done as f32 / total as f32 } else { 0.0 };
            ui.add(egui::ProgressBar::new(frac).desired_width(220.0).text(format!("{done} / {total} runs")));
            if ui.add_enabled(!task.cancelling(), egui::Button::new("Cancel")).clicked() {
                out.push(Action::Cancel);
            }
        }
        ui.separator();
        let export = ui
            .add_enabled(s.table.is_some(), egui::Button::new("Export CSV…"))
            .on_hover_text("Table 8: every row, relative changes in %, with the absolute metrics behind them");
        if export.clicked() {
            out.push(Action::ExportCsv);
        }
        if let Some(t) = &s.table {
            ui.label(RichText::new(format!("last sweep: {} runs in {:.1} s", t.rows.len() + t.nominal.len(), t.elapsed_s)).weak());
        }
    });
}

/// Speeds the grid offers: the paper's, MODEL.md §10.
const GRID_SPEEDS_KMH: [f64; 5] = [10.0, 20.0, 30.0, 40.0, 50.0];
const GRID_CONES_M: [f64; 2] = [35.0, 55.0];

/// Which speeds, cone distances and parameters the next sweep runs (a subset of Table 8's grid
/// for a quick look; the full grid is the default).
fn grid(ui: &mut egui::Ui, c: &mut SweepConfig, enabled: bool) {
    egui::CollapsingHeader::new("Sweep grid").id_salt("sensitivity_grid").show(ui, |ui| {
        ui.add_enabled_ui(enabled, |ui| {
            ui.horizontal_wrapped(|ui| {
                ui.label("speeds (km/h):");
                for v in GRID_SPEEDS_KMH {
                    toggle(ui, &mut c.speeds_kmh, v, &format!("{v:.0}"));
                }
                ui.separator();
                ui.label("cone distance b (m):");
                for b in GRID_CONES_M {
                    toggle(ui, &mut c.cone_distances_m, b, &format!("{b:.0}"));
                }
            });
            super::super::param_picker::ui(ui, &mut c.parameters);
            ui.horizontal(|ui| {
                if ui.button("Paper grid").on_hover_text("every Table 5 parameter at every speed and cone distance (Table 8)").clicked() {
                    let sim = c.sim;
                    *c = SweepConfig { sim, ..SweepConfig::default() };
                }
                if c.speeds_kmh.is_empty() || c.cone_distances_m.is_empty() {
                    ui.label(RichText::new("pick at least one speed and one cone distance").color(plots::WARN));
                }
            });
        });
    });
}

/// A checkbox that keeps `v` in the sorted list `list` or out of it.
fn toggle(ui: &mut egui::Ui, list: &mut Vec<f64>, v: f64, label: &str) {
    let mut on = list.contains(&v);
    if ui.checkbox(&mut on, label).changed() {
        list.retain(|&x| x != v);
        if on {
            list.push(v);
            list.sort_by(f64::total_cmp);
        }
    }
}

pub(super) fn sweep_runs(c: &SweepConfig) -> usize {
    let variants = 1 + c.parameters.iter().map(|&p| levels(p).len()).sum::<usize>();
    variants * c.speeds_kmh.len() * c.cone_distances_m.len()
}

/// Metric, speed and cone distance of the heatmap.
fn selectors(ui: &mut egui::Ui, s: &State, t: &SensitivityTable, out: &mut Vec<Action>) {
    let mut speeds: Vec<f64> = t.nominal.iter().map(|r| r.speed_kmh).collect();
    let mut cones: Vec<f64> = t.nominal.iter().map(|r| r.cone_distance_m).collect();
    for v in [&mut speeds, &mut cones] {
        v.sort_by(f64::total_cmp);
        v.dedup();
    }
    ui.horizontal_wrapped(|ui| {
        ui.label("metric");
        for m in Metric::PAPER {
            if ui.selectable_label(s.metric == m, m.label()).clicked() {
                out.push(Action::SetMetric(m));
            }
        }
        ui.separator();
        ui.label("speed");
        for v in speeds {
            if ui.selectable_label(s.speed_kmh == v, format!("{v} km/h")).clicked() {
                out.push(Action::SetSpeed(v));
            }
        }
        ui.separator();
        ui.label("cone distance");
        for b in cones {
            if ui.selectable_label(s.cone_distance_m == b, format!("b = {b} m")).clicked() {
                out.push(Action::SetConeDistance(b));
            }
        }
    });
}

/// Red for an increase, blue for a decrease, stronger for a larger change (relative to the
/// largest in view, square-root scaled so small but real effects still show).
fn cell_colour(v: f64, max_abs: f64) -> Color32 {
    let k = if max_abs > 0.0 { (v.abs() / max_abs).sqrt().min(1.0) } else { 0.0 };
    let a = (30.0 + 200.0 * k) as u8;
    if v >= 0.0 {
        Color32::from_rgba_unmultiplied(220, 70, 60, a)
    } else {
        Color32::from_rgba_unmultiplied(60, 110, 220, a)
    }
}

/// The text of a heatmap cell (also what tests look for).
pub fn cell_text(v: f64) -> String {
    if v.is_finite() {
        format!("{:+.1} %", 100.0 * v)
    } else {
        "—".into()
    }
}

fn heatmap(ui: &mut egui::Ui, s: &State, t: &SensitivityTable, out: &mut Vec<Action>) {
    let (metric, speed, b) = (s.metric, s.speed_kmh, s.cone_distance_m);
    let params: Vec<P> = TABLE5.iter().copied().filter(|p| t.rows.iter().any(|r| r.parameter == p.name())).collect();
    let max_abs = t
        .rows
        .iter()
        .filter(|r| r.speed_kmh == speed && r.cone_distance_m == b)
        .map(|r| relative(metric, r).abs())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    ui.label(
        RichText::new(format!(
            "relative change of {} at {speed} km/h, b = {b} m (eq. 24); red: increases, blue: decreases. Click a parameter for its curves over speed.",
            metric.label()
        ))
        .weak(),
    );
    egui::ScrollArea::horizontal().id_salt("sensitivity_heatmap_scroll").show(ui, |ui| {
        egui::Grid::new("sensitivity_heatmap").striped(false).spacing([4.0, 3.0]).show(ui, |ui| {
            ui.strong("parameter");
            for i in 0..6 {
                ui.strong(["−−−", "−−", "−", "+", "++", "+++"][i]);
            }
            ui.end_row();
            for p in params {
                let lv = levels(p);
                let picked = s.selected == Some(p);
                if ui.selectable_label(picked, p.name()).on_hover_text("draw its metric-vs-speed curves per level (Fig. 10)").clicked() {
                    out.push(Action::Select(if picked { None } else { Some(p) }));
                }
                for &l in lv {
                    match t.row(p, l, speed, b) {
                        Some(r) => {
                            let v = relative(metric, r);
                            let btn = egui::Button::new(RichText::new(cell_text(v)).monospace().color(Color32::WHITE))
                                .fill(cell_colour(v, max_abs))
                                .min_size(egui::vec2(66.0, 0.0));
                            if ui.add(btn).on_hover_text(format!("{} {l:+} %: {} {} ", p.name(), metric.label(), cell_text(v))).clicked() {
                                out.push(Action::Select(Some(p)));
                            }
                        }
                        None => {
                            ui.label("—");
                        }
                    }
                }
                ui.end_row();
            }
        });
    });
}

/// Fig. 10: the selected parameter's metric against speed for every level, and the nominal,
/// drawn from the library's plot description (so it exports as SVG, PNG or CSV).
fn curves(ui: &mut egui::Ui, s: &State, t: &SensitivityTable) -> Option<ExportRequest> {
    use crate::plot::{Axes, Marker, Quantity, Series};
    let Some(p) = s.selected else {
        plots::placeholder(ui, "Click a parameter to see its curves over speed for every level.", 60.0);
        return None;
    };
    let (metric, b) = (s.metric, s.cone_distance_m);
    ui.label(RichText::new(format!("{}: {} ({}) against speed, b = {b} m, per level", p.name(), metric.label(), metric.unit())).strong());
    let series = |rows: Vec<(f64, &Metrics)>| -> (Vec<f64>, Vec<f64>) {
        let mut v: Vec<[f64; 2]> = rows.into_iter().filter_map(|(s, m)| Some([s, metric.of(m)?])).collect();
        v.sort_by(|a, b| a[0].total_cmp(&b[0]));
        v.into_iter().map(|[x, y]| (x, y)).unzip()
    };
    let rgb = |c: Color32| [c.r(), c.g(), c.b()];
    let curve = |name: String, (x, y): (Vec<f64>, Vec<f64>), c: Color32, width: f64| {
        if x.len() > 1 {
            Series::line(name, x, y, rgb(c)).width(width)
        } else {
            Series::points(name, x, y, rgb(c), Marker::Circle, true)
        }
    };
    let mut a = Axes::new(
        format!("{} against speed, {} per level", metric.label(), p.name()),
        Quantity::new("speed", "km/h"),
        Quantity::new(metric.label(), metric.unit()),
    );
    let lv = levels(p);
    let span = 35.0_f64.max(lv.iter().fold(0.0, |a, x| f64::max(a, x.abs())));
    for &l in lv {
        let rows = t.rows.iter().filter(|r| r.parameter == p.name() && r.change_pct == l && r.cone_distance_m == b);
        a.push(curve(
            format!("{l:+} %"),
            series(rows.map(|r| (r.speed_kmh, &r.result.metrics)).collect()),
            cell_colour(l, span).to_opaque(),
            1.5,
        ));
    }
    let nominal = series(t.nominal.iter().filter(|r| r.cone_distance_m == b).map(|r| (r.speed_kmh, &r.metrics)).collect());
    a.push(curve("nominal".into(), nominal, Color32::GRAY, 2.5));
    let h = (ui.available_height() - 10.0).max(220.0);
    let (_, req) = super::super::render::show(ui, Plot::new(("sensitivity_curves", p.name())).allow_scroll(false).height(h), &a, true);
    req
}
