//! Tuning (paper section 5.1, Fig. 11): step by step from the current parameters towards the
//! active car. Each step is the model against the car's runs (RMS errors per metric); the library
//! proposes the next changes with a reason each, the user accepts, edits or rejects them, and the
//! accepted ones are simulated into the next step (Sim nominal, Sim A, Sim B, …). Every step's
//! fitted curves are overlaid on the metric-vs-speed plots so the error is seen to fall.
//!
//! Starting a session and taking a step are a few hundred closed-loop runs (the proposal's
//! sensitivities), so they run as a `Task`; the window stays usable meanwhile.
//!
//! `state.rs` holds the session's state and jobs; this file draws from its `State` and the `Workbench` and returns
//! [`Action`]s, which `state::apply` carries out after the frame's drawing.

mod state;

use eframe::egui::{self, Color32, RichText};
use egui_plot::Plot;

use crate::analysis::tune::{tunable, SpeedFits, TuningStep};
use crate::model::P;
use crate::signal::robust::poly_eval;

use super::super::export::ExportRequest;
use super::super::plots;
use super::super::workbench::Workbench;
use super::sensitivity::Metric;

pub use state::{apply, export_step, Action, Edit, State};

pub fn ui(ui: &mut egui::Ui, state: &mut State, wb: &mut Workbench) {
    let actions = draw(ui, state, wb);
    super::apply_after_drawing(ui, actions, |a| apply(state, wb, a));
}

/// The view from the window's state; what the user asked for comes back as actions.
pub fn draw(ui: &mut egui::Ui, state: &State, wb: &Workbench) -> Vec<Action> {
    let mut out = Vec::new();
    let Some(car) = wb.active_car() else {
        plots::placeholder(ui, "Load a car's recordings to tune the model against them.", 200.0);
        return out;
    };
    let s = &state;
    let n_runs = wb.runs.visible_of(&car).filter(|r| r.car_run.is_some()).count();
    header(ui, s, &car, n_runs, wb.sim.invalid.is_none(), &mut out);
    if let Some(e) = &s.error {
        ui.label(RichText::new(e).color(plots::ERROR));
    }
    if s.steps.is_empty() {
        if !s.running() {
            plots::placeholder(
                ui,
                "A tuning session compares the current parameters with this car's runs metric by metric (Sim nominal), then proposes one step at a time (Sim A, Sim B, …) with the reason for every change; you accept, edit or reject each.",
                120.0,
            );
        }
        return out;
    }
    egui::ScrollArea::vertical().id_salt("tuning_scroll").show(ui, |ui| {
        history(ui, s, &mut out);
        ui.separator();
        proposal(ui, s, &mut out);
        ui.separator();
        if let Some(req) = overlay(ui, &s.steps) {
            out.push(Action::ExportPlot(Box::new(req)));
        }
    });
    out
}

/// Car, start/restart, progress.
fn header(ui: &mut egui::Ui, s: &State, car: &str, n_runs: usize, valid: bool, out: &mut Vec<Action>) {
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new(car).strong());
        ui.label(format!("{n_runs} run(s) in the comparison"));
        if n_runs == 0 {
            ui.label(RichText::new("none of this car's runs is a double lane change with a cone distance, so there is nothing to tune against").color(plots::WARN));
        }
        let other_car = s.car.as_deref().is_some_and(|c| c != car);
        let label = if s.steps.is_empty() || other_car { "Start tuning session" } else { "Restart from current parameters" };
        let can = !s.running() && n_runs > 0 && valid;
        // A disabled button says why.
        let why = if s.running() {
            "a step is being simulated"
        } else if n_runs == 0 {
            "no run of this car can be compared: tuning compares the paper's metrics of double lane changes with a cone distance (a drive's runs: use its valid events)"
        } else {
            "the current parameters are not valid (see the parameters panel)"
        };
        if ui
            .add_enabled(can, egui::Button::new(label))
            .on_hover_text("compare the current parameters with this car (Sim nominal) and propose the first step")
            .on_disabled_hover_text(why)
            .clicked()
        {
            out.push(Action::Start(car.to_string()));
        }
        if let Some(t) = &s.task {
            ui.spinner();
            ui.label(RichText::new("simulating the step…").color(plots::WARN));
            // The step's runs check the flag before each closed-loop run, so this stops within
            // one run (tens of ms); the history is left as it was. Always drawn while running,
            // so the Cancel button beside it does not move when the worker announces its total.
            let (done, total) = t.progress();
            let frac = if total > 0 { done as f32 / total as f32 } else { 0.0 };
            ui.add(egui::ProgressBar::new(frac).desired_width(180.0).text(format!("{done} / {total} closed-loop runs")));
            if ui.add_enabled(!t.cancelling(), egui::Button::new("Cancel")).on_hover_text("stop the step being simulated").clicked() {
                out.push(Action::Cancel);
            }
        }
        if other_car && !s.steps.is_empty() {
            ui.label(RichText::new(format!("the session below was tuned against {}", s.car.as_deref().unwrap_or("?"))).color(plots::WARN));
        }
    });
}

fn step_colour(i: usize, n: usize) -> Color32 {
    // From grey (nominal) to the model's orange (latest), so the eye follows the steps.
    let t = if n > 1 { i as f32 / (n - 1) as f32 } else { 1.0 };
    let lerp = |a: u8, b: u8| (a as f32 + (b as f32 - a as f32) * t) as u8;
    let (g, s) = (plots::FIT, plots::SIMULATED);
    Color32::from_rgb(lerp(g.r(), s.r()), lerp(g.g(), s.g()), lerp(g.b(), s.b()))
}

/// The RMS errors of every step, one row each; the chosen step's parameters can be used or saved.
fn history(ui: &mut egui::Ui, s: &State, out: &mut Vec<Action>) {
    let steps = &s.steps;
    let keys: Vec<String> = steps.first().map(|s| s.rms.named().into_keys().collect()).unwrap_or_default();
    ui.label(RichText::new("RMS error per step (model against the car)").strong());
    // Its own horizontal scroller: many steps' changes must not widen the plots below.
    egui::ScrollArea::horizontal().id_salt("tuning_history_scroll").show(ui, |ui| {
        egui::Grid::new("tuning_history").striped(true).spacing([12.0, 3.0]).show(ui, |ui| {
            ui.strong("step");
            for k in &keys {
                ui.strong(k.replace('_', " "));
            }
            ui.strong("changes");
            ui.end_row();
            for (i, step) in steps.iter().enumerate() {
                if ui.selectable_label(s.chosen == i, RichText::new(&step.name).color(step_colour(i, steps.len()))).clicked() {
                    out.push(Action::Choose(i));
                }
                let named = step.rms.named();
                for k in &keys {
                    let prev = i.checked_sub(1).and_then(|j| steps[j].rms.named().get(k).copied());
                    let v = named.get(k).copied();
                    let text = plots::fmt_opt(v, 4, "");
                    // Green when the step lowered this error, red when it raised it.
                    let colour = match (v, prev) {
                        (Some(v), Some(p)) if v < p => Color32::from_rgb(80, 180, 90),
                        (Some(v), Some(p)) if v > p => plots::ERROR,
                        _ => ui.visuals().text_color(),
                    };
                    ui.label(RichText::new(text).monospace().color(colour));
                }
                let changes: Vec<String> = step.changes.iter().map(|(p, pct)| format!("{p} {pct:+.1} %")).collect();
                ui.label(if changes.is_empty() { "—".to_string() } else { changes.join(", ") });
                ui.end_row();
            }
        });
    });
    step_actions(ui, s, out);
}

/// "Use this step" (undoable) and "Export step as preset".
fn step_actions(ui: &mut egui::Ui, s: &State, out: &mut Vec<Action>) {
    let Some(step) = s.steps.get(s.chosen) else { return };
    ui.horizontal_wrapped(|ui| {
        if ui
            .button(format!("Use {}", step.name))
            .on_hover_text("make this step's parameters the current ones (Ctrl+Z undoes it)")
            .clicked()
        {
            out.push(Action::UseChosen);
        }
        ui.separator();
        if ui.button("Export step as preset…").on_hover_text("a preset file the simulator (or SteerTune) loads").clicked() {
            out.push(Action::ExportChosen);
        }
    });
}

/// The proposed next step: its summary, and each change with its reason, editable.
fn proposal(ui: &mut egui::Ui, s: &State, out: &mut Vec<Action>) {
    let next = crate::analysis::tune::step_name(s.steps.len());
    match &s.proposal {
        None => {}
        Some(Err(e)) => {
            ui.label(RichText::new(format!("no proposal: {e}")).color(plots::ERROR));
        }
        Some(Ok(p)) if p.no_change_needed || p.changes.is_empty() => {
            ui.label(RichText::new("No change needed").strong());
            ui.label(&p.summary);
        }
        Some(Ok(p)) => {
            ui.label(RichText::new(format!("Proposed {next}")).strong());
            ui.label(&p.summary);
            // One block per change: the reason wraps under its controls instead of widening
            // the view past the plots.
            for (k, edit) in s.edits.iter().enumerate() {
                let mut e = edit.clone();
                ui.horizontal(|ui| {
                    ui.checkbox(&mut e.accepted, e.change.parameter).on_hover_text("accept (ticked) or reject this change");
                    ui.add_enabled(e.accepted, egui::DragValue::new(&mut e.change.pct).speed(0.1).range(-90.0..=300.0).suffix(" %"));
                });
                ui.indent(("tuning_reason", e.change.parameter), |ui| {
                    ui.label(RichText::new(&e.change.reason).weak());
                });
                if e != *edit {
                    out.push(Action::Edit(k, e));
                }
            }
            edit_controls(ui, s, &next, out);
        }
    }
}

/// Apply, reject all, or add a change of the user's own to the proposal.
fn edit_controls(ui: &mut egui::Ui, s: &State, next: &str, out: &mut Vec<Action>) {
    ui.horizontal_wrapped(|ui| {
        let can = !s.running() && s.edits.iter().any(|e| e.accepted && e.change.pct != 0.0);
        if ui.add_enabled(can, egui::Button::new("Apply")).on_hover_text(format!("simulate the ticked changes as {next}")).clicked() {
            out.push(Action::TakeStep);
        }
        if ui.button("Reject all").on_hover_text("untick every proposed change (tick the ones to keep, or add your own)").clicked() {
            out.push(Action::RejectAll);
        }
        // Any tunable parameter not in the list yet, at 0 % for the user to set.
        let missing: Vec<P> = tunable().into_iter().filter(|p| s.edits.iter().all(|e| e.change.id != *p)).collect();
        egui::ComboBox::from_id_salt("tuning_add_change").selected_text("Add a change…").show_ui(ui, |ui| {
            for p in missing {
                if ui.selectable_label(false, p.name()).clicked() {
                    out.push(Action::AddChange(p));
                }
            }
        });
    });
}

/// Fig. 11: the recorded runs and their fit, and every step's fitted curve, per metric, drawn
/// from the library's plot description (each exports as SVG, PNG or CSV).
fn overlay(ui: &mut egui::Ui, steps: &[TuningStep]) -> Option<ExportRequest> {
    use crate::plot::{colour, Axes, Marker, Quantity, Series};
    let first = steps.first()?;
    let rec_pts = |metric: Metric| -> (Vec<f64>, Vec<f64>) {
        first.comparison.runs.iter().filter_map(|r| Some((r.run.metrics.mean_speed_kmh, metric.of(&r.run.metrics)?))).unzip()
    };
    // Each cone distance's fit is drawn over that distance's own recorded speeds (no extrapolation).
    let range_of = |b: u32| {
        first
            .comparison
            .runs
            .iter()
            .filter(|r| r.run.cone_distance_m.round() as u32 == b)
            .map(|r| r.run.metrics.mean_speed_kmh)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)))
    };
    let curve = |b: u32, k: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let (lo, hi) = range_of(b);
        if lo < hi {
            (0..=40).map(|i| lo + (hi - lo) * i as f64 / 40.0).map(|v| (v, poly_eval(k, v))).unzip()
        } else {
            (Vec::new(), Vec::new())
        }
    };
    let fits: Vec<(SpeedFits, SpeedFits)> = steps.iter().map(|s| s.comparison.fits()).collect();
    let h = ((ui.available_height() - 3.0 * 30.0) / 3.0).max(160.0);
    let group = egui::Id::unique("tuning_overlay_x");
    let mut req = None;
    for metric in Metric::PAPER {
        ui.label(RichText::new(format!("{} ({})", metric.label(), metric.unit())).strong());
        let mut a = Axes::new(
            format!("{} against mean speed, per step", metric.label()),
            Quantity::new("mean speed", "km/h"),
            Quantity::new(metric.label(), metric.unit()),
        );
        a.legend = (metric == Metric::Sensitivity).then_some(crate::plot::Corner::LeftTop);
        let (x, y) = rec_pts(metric);
        a.push(Series::points("recorded", x, y, colour::RECORDED, Marker::Circle, true));
        for (i, (rec, sim)) in fits.iter().enumerate() {
            // (cone distance, coefficients) of each fitted distance.
            let pick = |f: &SpeedFits| -> Vec<(u32, Vec<f64>)> {
                f.of(metric).into_iter().flatten().filter_map(|(&b, k)| Some((b, k.clone()?))).collect()
            };
            if i == 0 {
                for (b, k) in pick(rec) {
                    let (x, y) = curve(b, &k);
                    a.push(Series::line("fit of recorded", x, y, colour::RECORDED).dashed());
                }
            }
            let c = step_colour(i, steps.len());
            for (b, k) in pick(sim) {
                let (x, y) = curve(b, &k);
                a.push(Series::line(steps[i].name.clone(), x, y, [c.r(), c.g(), c.b()]).width(2.0));
            }
        }
        let plot = Plot::new(("tuning_overlay", metric.label())).allow_scroll(false).height(h).link_axis(group, [true, false]);
        let (_, r) = super::super::render::show(ui, plot, &a, true);
        req = req.or(r);
    }
    req
}
