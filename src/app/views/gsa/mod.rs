//! Global sensitivity, beside the one-at-a-time table: which parameters, over their whole range,
//! drive each metric alone (first-order Sobol index) and together with others (total index; the
//! difference is the interaction share), or a Morris screening (mu*, sigma). A thin shell over
//! `analysis::gsa::study`: the study runs as a `Task` with progress and Cancel, and the last
//! finished result stays on screen meanwhile.
//!
//! `state.rs` holds the study's settings, job and result; this file draws from its `State` and the `Workbench` and
//! returns [`Action`]s, which `state::apply` carries out after the frame's drawing.

mod state;

use eframe::egui::{self, RichText};

use crate::analysis::gsa::study::{Indices, METRICS};

use super::super::export::ExportRequest;
use super::super::plots;
use super::super::render;
use super::super::workbench::Workbench;

pub use state::{apply, Action, State};

const SPEEDS_KMH: [f64; 5] = [10.0, 20.0, 30.0, 40.0, 50.0];
const CONES_M: [f64; 2] = [35.0, 55.0];

pub fn ui(ui: &mut egui::Ui, state: &mut State, wb: &mut Workbench) {
    let actions = draw(ui, state, wb);
    super::apply_after_drawing(ui, actions, |a| apply(state, wb, a));
}

/// The view from the window's state; what the user asked for comes back as actions.
pub fn draw(ui: &mut egui::Ui, state: &State, wb: &Workbench) -> Vec<Action> {
    let mut out = Vec::new();
    let s = &state;
    controls(ui, state, wb, &mut out);
    settings(ui, s, &mut out);
    if let Some(e) = &s.error {
        ui.label(RichText::new(e).color(plots::ERROR));
    }
    let Some(r) = &s.result else {
        plots::placeholder(
            ui,
            "Run the study to see which parameters, over their whole range, drive each metric: alone (first-order index) and through interactions with the others (total − first order).",
            120.0,
        );
        return out;
    };
    ui.horizontal_wrapped(|ui| {
        ui.label("metric");
        for (i, m) in METRICS.iter().enumerate() {
            if ui.selectable_label(s.metric == i, m.label()).clicked() {
                out.push(Action::ShowMetric(i));
            }
        }
    });
    if let Some(req) = indices(ui, s, r) {
        out.push(Action::ExportPlot(Box::new(req)));
    }
    out
}

/// The shown metric's indices: a bar chart (`plot::charts::gsa_indices`, exported from its context
/// menu) and the numbers. Returns an export asked for.
fn indices(ui: &mut egui::Ui, s: &State, r: &crate::analysis::gsa::study::StudyResult) -> Option<ExportRequest> {
    let metric = METRICS[s.metric.min(METRICS.len() - 1)];
    let case = r.results.iter().find(|c| c.metric == metric.name())?;
    ui.label(
        RichText::new(format!(
            "{} study of {} at {} km/h, b = {} m: {} closed-loop runs in {:.1} s{}",
            r.spec.method.name(),
            metric.label(),
            case.speed_kmh,
            case.cone_distance_m,
            r.runs,
            r.elapsed_s,
            if r.failed_runs > 0 { format!(", {} failed (left out)", r.failed_runs) } else { String::new() }
        ))
        .weak(),
    );
    let names: Vec<&str> = r.spec.factors.iter().map(|f| f.parameter.as_str()).collect();
    // Sorted by the total index (Sobol) or mu* (Morris), largest first.
    let mut order: Vec<usize> = (0..names.len()).collect();
    match &case.indices {
        Indices::Sobol(x) => order.sort_by(|&i, &j| x.total[j].total_cmp(&x.total[i])),
        Indices::Morris(x) => order.sort_by(|&i, &j| x.mu_star[j].total_cmp(&x.mu_star[i])),
    }
    let fig = crate::plot::charts::gsa_indices(metric.name(), &names, &order, &case.indices);
    let mut req = None;
    egui::ScrollArea::vertical().id_salt("gsa_scroll").show(ui, |ui| {
        if let Some(a) = fig.panels.first() {
            ui.label(RichText::new(&fig.title).strong());
            let plot = egui_plot::Plot::new("gsa_indices").allow_scroll(false).height(220.0).width(ui.available_width().max(300.0));
            req = render::show(ui, plot, a, false).1;
        }
        table(ui, &names, &order, &case.indices);
    });
    req
}

/// The indices as numbers, in the chart's order.
fn table(ui: &mut egui::Ui, names: &[&str], order: &[usize], indices: &Indices) {
    match indices {
        Indices::Sobol(x) => {
            ui.horizontal(|ui| {
                ui.label(RichText::new("whiskers: 95 % bootstrap intervals; sorted by total index").weak());
            });
            egui::Grid::new("gsa_sobol").spacing([10.0, 4.0]).show(ui, |ui| {
                ui.strong("parameter");
                ui.strong("first order");
                ui.strong("total");
                ui.strong("interaction");
                ui.end_row();
                for &i in order {
                    ui.label(names[i]);
                    ui.label(RichText::new(interval_text(x.first_order[i], x.first_order_ci[i])).monospace());
                    ui.label(RichText::new(interval_text(x.total[i], x.total_ci[i])).monospace());
                    ui.label(RichText::new(format!("{:.3}", x.total[i] - x.first_order[i])).monospace());
                    ui.end_row();
                }
            });
            ui.label(format!(
                "first-order indices sum to {} (at most 1; the rest is interaction)",
                interval_text(x.first_order_sum, x.first_order_sum_ci)
            ));
        }
        Indices::Morris(x) => {
            ui.label(
                RichText::new(
                    "mu*: mean |elementary effect| in the metric's units per full range; sigma: spread (non-linearity or interaction)",
                )
                .weak(),
            );
            egui::Grid::new("gsa_morris").spacing([10.0, 4.0]).show(ui, |ui| {
                ui.strong("parameter");
                ui.strong("mu* [95 %]");
                ui.strong("sigma");
                ui.end_row();
                for &i in order {
                    ui.label(names[i]);
                    ui.label(
                        RichText::new(format!("{:.3e} [{:.2e}, {:.2e}]", x.mu_star[i], x.mu_star_ci[i][0], x.mu_star_ci[i][1])).monospace(),
                    );
                    ui.label(RichText::new(format!("{:.3e}", x.sigma[i])).monospace());
                    ui.end_row();
                }
            });
        }
    }
}

/// `0.493 [0.439, 0.552]` (also what tests look for).
pub fn interval_text(v: f64, ci: [f64; 2]) -> String {
    format!("{v:.3} [{:.3}, {:.3}]", ci[0], ci[1])
}

/// Run / Cancel and progress.
fn controls(ui: &mut egui::Ui, state: &State, wb: &Workbench, out: &mut Vec<Action>) {
    let s = &state;
    ui.horizontal_wrapped(|ui| {
        let spec = s.spec(&wb.params);
        let runs = spec.runs().unwrap_or(0);
        let valid = spec.validate();
        if ui
            .add_enabled(!s.running() && wb.sim.invalid.is_none() && valid.is_ok(), egui::Button::new("Run study"))
            .on_hover_text(format!("{runs} closed-loop runs from the current parameters"))
            .clicked()
        {
            out.push(Action::Run);
        }
        ui.label(RichText::new(format!("{runs} runs")).weak());
        if let Err(e) = valid {
            ui.label(RichText::new(e).color(plots::WARN));
        }
        if let Some(task) = &s.task {
            let (done, total) = task.progress();
            let frac = if total > 0 { done as f32 / total as f32 } else { 0.0 };
            ui.add(egui::ProgressBar::new(frac).desired_width(220.0).text(format!("{done} / {total} runs")));
            if ui.add_enabled(!task.cancelling(), egui::Button::new("Cancel")).clicked() {
                out.push(Action::Cancel);
            }
        }
    });
}

/// Method, samples, parameters, ranges, speed and cone distance of the next study.
fn settings(ui: &mut egui::Ui, s: &State, out: &mut Vec<Action>) {
    egui::CollapsingHeader::new("Study settings").id_salt("gsa_settings").default_open(true).show(ui, |ui| {
        ui.add_enabled_ui(!s.running(), |ui| {
            ui.horizontal_wrapped(|ui| {
                ui.label("method:");
                if ui.selectable_label(s.sobol, "Sobol indices").on_hover_text("first-order and total indices, N (k + 2) runs").clicked() {
                    out.push(Action::SetSobol(true));
                }
                if ui.selectable_label(!s.sobol, "Morris screening").on_hover_text("elementary effects, r (k + 1) runs").clicked() {
                    out.push(Action::SetSobol(false));
                }
                ui.separator();
                ui.label(if s.sobol { "samples N" } else { "trajectories r" });
                let mut samples = s.samples;
                if ui.add(egui::DragValue::new(&mut samples).range(2..=65536)).changed() {
                    out.push(Action::SetSamples(samples));
                }
                ui.separator();
                let mut table5 = s.range_pct.is_none();
                if ui.checkbox(&mut table5, "Table 5 ranges (±35 %, tyre ±15 %)").changed() {
                    out.push(Action::SetRange(if table5 { None } else { Some(35.0) }));
                }
                if let Some(mut r) = s.range_pct {
                    ui.label("±");
                    if ui.add(egui::DragValue::new(&mut r).range(1.0..=90.0).suffix(" %")).changed() {
                        out.push(Action::SetRange(Some(r)));
                    }
                }
            });
            ui.horizontal_wrapped(|ui| {
                ui.label("speed:");
                for v in SPEEDS_KMH {
                    if ui.selectable_label(s.speed_kmh == v, format!("{v:.0} km/h")).clicked() {
                        out.push(Action::SetSpeed(v));
                    }
                }
                ui.separator();
                ui.label("cone distance:");
                for b in CONES_M {
                    if ui.selectable_label(s.cone_distance_m == b, format!("b = {b:.0} m")).clicked() {
                        out.push(Action::SetConeDistance(b));
                    }
                }
            });
            let mut parameters = s.parameters.clone();
            if super::super::param_picker::ui(ui, &mut parameters) {
                out.push(Action::SetParameters(parameters));
            }
        });
    });
}
