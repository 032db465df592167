//! Tuning (paper section 5.1, Fig. 11): step by step from the current parameters towards the
//! active car. Each step is the model against the car's runs (RMS errors per metric); the library
//! proposes the next changes with a reason each, the user accepts, edits or rejects them, and the
//! accepted ones are simulated into the next step (Sim nominal, Sim A, Sim B, …). Every step's
//! fitted curves are overlaid on the metric-vs-speed plots so the error is seen to fall.
//!
//! Starting a session and taking a step are a few hundred closed-loop runs (the proposal's
//! sensitivities), so they run as a [`Task`]; the window stays usable meanwhile.

use super::super::dialogs::Purpose;
use std::path::Path;

use eframe::egui::{self, Color32, RichText};
use egui_plot::{LineStyle, Plot};

use crate::analysis::tune::{
    propose, runs_for_step, start_session, take_step, tunable, CarRun, Change, Control, Proposal, SpeedFits, TuningStep, CANCELLED,
};
use crate::model::P;
use crate::preset::Preset;
use crate::signal::robust::poly_eval;
use crate::sim::SimConfig;

use super::super::jobs::Task;
use super::super::plots::{self, line, markers};
use super::super::App;
use super::sensitivity::Metric;

/// A finished step and the proposal for the one after it.
type Outcome = (TuningStep, Result<Proposal, String>);

/// One proposed change as the user edits it.
#[derive(Clone, Debug)]
pub struct Edit {
    pub accepted: bool,
    pub change: Change,
}

#[derive(Default)]
pub struct State {
    /// The car the session tunes against (a new car starts a new session).
    pub car: Option<String>,
    pub steps: Vec<TuningStep>,
    pub proposal: Option<Result<Proposal, String>>,
    pub edits: Vec<Edit>,
    task: Option<Task<Outcome>>,
    pub error: Option<String>,
    /// Step whose parameters "Use this step" and "Export step as preset" take.
    pub chosen: usize,
    /// Step a pending "Export step as preset" dialog is for.
    pub exporting: Option<usize>,
    /// Car of a new session being started: the old history stays until it succeeds.
    starting: Option<String>,
}

impl State {
    pub fn running(&self) -> bool {
        self.task.is_some()
    }

    pub fn poll(&mut self) {
        let Some(out) = self.task.as_ref().and_then(Task::poll) else { return };
        self.task = None;
        match out {
            Ok((step, proposal)) => {
                if let Some(car) = self.starting.take() {
                    // The new session replaces the old one only now that it exists.
                    *self = State { car: Some(car), ..Default::default() };
                }
                self.edits = match &proposal {
                    Ok(p) => p.changes.iter().cloned().map(|change| Edit { accepted: true, change }).collect(),
                    Err(_) => Vec::new(),
                };
                self.proposal = Some(proposal);
                self.steps.push(step);
                self.chosen = self.steps.len() - 1;
                self.error = None;
            }
            Err(e) if e == CANCELLED => {
                let what = if self.starting.take().is_some() { "the new session" } else { "the step" };
                self.error = Some(format!("{what} was cancelled; the history is unchanged"));
            }
            Err(e) => {
                self.starting = None;
                self.error = Some(e);
            }
        }
    }

    /// Simulate the accepted changes from the last step (off the UI thread).
    pub fn apply(&mut self, threads: super::super::jobs::Threads) {
        let Some(prev) = self.steps.last().cloned() else { return };
        let changes: Vec<Change> = self.edits.iter().filter(|e| e.accepted && e.change.pct != 0.0).map(|e| e.change.clone()).collect();
        if changes.is_empty() {
            self.error = Some("no change is accepted: tick at least one to take a step".into());
            return;
        }
        let index = self.steps.len();
        self.task = Some(Task::spawn("tuning step", threads, move |ctx| {
            let cfg = SimConfig::default();
            ctx.progress(0, runs_for_step(prev.comparison.runs.len()));
            let ctl = Control { cancel: &ctx.cancel, runs_done: Some(&ctx.done) };
            let step = take_step(&prev, index, &changes, &cfg, ctl)?;
            let proposal = propose(&step.params, &step.comparison, &cfg, ctl);
            if ctx.cancel.load(std::sync::atomic::Ordering::Relaxed) {
                return Err(CANCELLED.into());
            }
            Ok((step, proposal))
        }));
    }
}

pub fn ui(ui: &mut egui::Ui, app: &mut App) {
    let Some(car) = app.active_car() else {
        plots::placeholder(ui, "Load a car's recordings to tune the model against them.", 200.0);
        return;
    };
    let car_runs: Vec<CarRun> = app.runs.visible_of(&car).filter_map(|r| r.car_run.clone()).collect();
    header(ui, app, &car, car_runs);
    if let Some(e) = &app.tuning.error {
        ui.label(RichText::new(e).color(plots::ERROR));
    }
    if app.tuning.steps.is_empty() {
        if !app.tuning.running() {
            plots::placeholder(
                ui,
                "A tuning session compares the current parameters with this car's runs metric by metric (Sim nominal), then proposes one step at a time (Sim A, Sim B, …) with the reason for every change; you accept, edit or reject each.",
                120.0,
            );
        }
        return;
    }
    egui::ScrollArea::vertical().id_salt("tuning_scroll").show(ui, |ui| {
        history(ui, app);
        ui.separator();
        proposal(ui, app);
        ui.separator();
        overlay(ui, &app.tuning.steps);
    });
}

/// Car, start/restart, progress.
fn header(ui: &mut egui::Ui, app: &mut App, car: &str, car_runs: Vec<CarRun>) {
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new(car).strong());
        ui.label(format!("{} run(s) in the comparison", car_runs.len()));
        let other_car = app.tuning.car.as_deref().is_some_and(|c| c != car);
        let label = if app.tuning.steps.is_empty() || other_car { "Start tuning session" } else { "Restart from current parameters" };
        let can = !app.tuning.running() && !car_runs.is_empty() && app.sim.invalid.is_none();
        if ui
            .add_enabled(can, egui::Button::new(label))
            .on_hover_text("compare the current parameters with this car (Sim nominal) and propose the first step")
            .clicked()
        {
            let params = app.params;
            app.tuning.starting = Some(car.to_string());
            app.tuning.error = None;
            app.tuning.task = Some(Task::spawn("tuning session", app.threads(), move |ctx| {
                let cfg = SimConfig::default();
                ctx.progress(0, runs_for_step(car_runs.len()));
                let ctl = Control { cancel: &ctx.cancel, runs_done: Some(&ctx.done) };
                let step = start_session(&params, &car_runs, &cfg, ctl)?;
                let proposal = propose(&step.params, &step.comparison, &cfg, ctl);
                if ctx.cancel.load(std::sync::atomic::Ordering::Relaxed) {
                    return Err(CANCELLED.into());
                }
                Ok((step, proposal))
            }));
        }
        if app.tuning.running() {
            ui.spinner();
            ui.label(RichText::new("simulating the step…").color(plots::WARN));
            // The step's runs check the flag before each closed-loop run, so this stops within
            // one run (tens of ms); the history is left as it was.
            if let Some(t) = &app.tuning.task {
                // Always drawn while running, so the Cancel button beside it does not move when
                // the worker announces its total.
                let (done, total) = t.progress();
                let frac = if total > 0 { done as f32 / total as f32 } else { 0.0 };
                ui.add(egui::ProgressBar::new(frac).desired_width(180.0).text(format!("{done} / {total} closed-loop runs")));
                if ui.add_enabled(!t.cancelling(), egui::Button::new("Cancel")).on_hover_text("stop the step being simulated").clicked() {
                    t.request_cancel();
                }
            }
        }
        if other_car && !app.tuning.steps.is_empty() {
            ui.label(
                RichText::new(format!("the session below was tuned against {}", app.tuning.car.as_deref().unwrap_or("?")))
                    .color(plots::WARN),
            );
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
fn history(ui: &mut egui::Ui, app: &mut App) {
    let steps = &app.tuning.steps;
    let keys: Vec<String> = steps.first().map(|s| s.rms.named().into_keys().collect()).unwrap_or_default();
    ui.label(RichText::new("RMS error per step (model against the car)").strong());
    let mut chosen = app.tuning.chosen;
    // Its own horizontal scroller: many steps' changes must not widen the plots below.
    egui::ScrollArea::horizontal().id_salt("tuning_history_scroll").show(ui, |ui| {
        egui::Grid::new("tuning_history").striped(true).spacing([12.0, 3.0]).show(ui, |ui| {
            ui.strong("step");
            for k in &keys {
                ui.strong(k.replace('_', " "));
            }
            ui.strong("changes");
            ui.end_row();
            for (i, s) in steps.iter().enumerate() {
                ui.selectable_value(&mut chosen, i, RichText::new(&s.name).color(step_colour(i, steps.len())));
                let named = s.rms.named();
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
                let changes: Vec<String> = s.changes.iter().map(|(p, pct)| format!("{p} {pct:+.1} %")).collect();
                ui.label(if changes.is_empty() { "—".to_string() } else { changes.join(", ") });
                ui.end_row();
            }
        });
    });
    app.tuning.chosen = chosen.min(app.tuning.steps.len().saturating_sub(1));
    step_actions(ui, app);
}

/// "Use this step" (undoable) and "Export step as preset".
fn step_actions(ui: &mut egui::Ui, app: &mut App) {
    let Some(step) = app.tuning.steps.get(app.tuning.chosen) else { return };
    let (name, params) = (step.name.clone(), step.params);
    ui.horizontal_wrapped(|ui| {
        if ui.button(format!("Use {name}")).on_hover_text("make this step's parameters the current ones (Ctrl+Z undoes it)").clicked() {
            // The history commits the change at the end of the frame: one undo step.
            app.params = params;
            app.notify(format!("parameters of {name} in use"), false);
        }
        ui.separator();
        if ui.button("Export step as preset…").on_hover_text("a preset file the simulator (or SteerTune) loads").clicked() {
            app.tuning.exporting = Some(app.tuning.chosen);
            let car = app.tuning.car.clone().unwrap_or_else(|| "car".into());
            let file = format!("{car}-{}.json", name.to_lowercase().replace(' ', "-"));
            app.dialogs.request(Purpose::ExportStepPreset, &file);
        }
    });
}

/// Write the step chosen when "Export step as preset" was clicked to `path`.
pub fn export_step(app: &mut App, path: &Path) {
    let Some(step) = app.tuning.exporting.take().and_then(|k| app.tuning.steps.get(k)) else {
        app.notify("the tuning step to export is gone (a new session was started)", true);
        return;
    };
    let desc = format!("{} of a tuning session against {}", step.name, app.tuning.car.as_deref().unwrap_or("the loaded car"));
    let preset_name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| step.name.clone());
    let (name, result) = (step.name.clone(), Preset::new(&preset_name, &desc, step.params).save(path));
    match result {
        Ok(()) => app.notify(format!("{name} saved as {}", path.display()), false),
        Err(e) => app.notify(format!("cannot save {}: {e}", path.display()), true),
    }
}

/// The proposed next step: its summary, and each change with its reason, editable.
fn proposal(ui: &mut egui::Ui, app: &mut App) {
    let next = crate::analysis::tune::step_name(app.tuning.steps.len());
    match &app.tuning.proposal {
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
            for e in app.tuning.edits.iter_mut() {
                ui.horizontal(|ui| {
                    ui.checkbox(&mut e.accepted, e.change.parameter).on_hover_text("accept (ticked) or reject this change");
                    ui.add_enabled(e.accepted, egui::DragValue::new(&mut e.change.pct).speed(0.1).range(-90.0..=300.0).suffix(" %"));
                });
                ui.indent(("tuning_reason", e.change.parameter), |ui| {
                    ui.label(RichText::new(&e.change.reason).weak());
                });
            }
            edit_controls(ui, app, &next);
        }
    }
}

/// Apply, reject all, or add a change of the user's own to the proposal.
fn edit_controls(ui: &mut egui::Ui, app: &mut App, next: &str) {
    ui.horizontal_wrapped(|ui| {
        let can = !app.tuning.running() && app.tuning.edits.iter().any(|e| e.accepted && e.change.pct != 0.0);
        if ui.add_enabled(can, egui::Button::new("Apply")).on_hover_text(format!("simulate the ticked changes as {next}")).clicked() {
            let threads = app.threads();
            app.tuning.apply(threads);
        }
        if ui.button("Reject all").on_hover_text("untick every proposed change (tick the ones to keep, or add your own)").clicked() {
            app.tuning.edits.iter_mut().for_each(|e| e.accepted = false);
        }
        // Any tunable parameter not in the list yet, at 0 % for the user to set.
        let missing: Vec<P> = tunable().into_iter().filter(|p| app.tuning.edits.iter().all(|e| e.change.id != *p)).collect();
        let mut pick: Option<P> = None;
        egui::ComboBox::from_id_salt("tuning_add_change").selected_text("Add a change…").show_ui(ui, |ui| {
            for p in missing {
                if ui.selectable_label(false, p.name()).clicked() {
                    pick = Some(p);
                }
            }
        });
        if let Some(p) = pick {
            let reason = "added by hand".to_string();
            app.tuning.edits.push(Edit { accepted: true, change: Change { parameter: p.name(), id: p, pct: 0.0, reason } });
        }
    });
}

/// Fig. 11: the recorded runs and their fit, and every step's fitted curve, per metric.
fn overlay(ui: &mut egui::Ui, steps: &[TuningStep]) {
    let Some(first) = steps.first() else { return };
    let rec_pts = |metric: Metric| -> Vec<[f64; 2]> {
        first.comparison.runs.iter().filter_map(|r| Some([r.run.metrics.mean_speed_kmh, metric.of(&r.run.metrics)?])).collect()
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
    let curve = |b: u32, k: &[f64]| -> Vec<[f64; 2]> {
        let (lo, hi) = range_of(b);
        if lo < hi {
            (0..=40).map(|i| lo + (hi - lo) * i as f64 / 40.0).map(|v| [v, poly_eval(k, v)]).collect()
        } else {
            Vec::new()
        }
    };
    let fits: Vec<(SpeedFits, SpeedFits)> = steps.iter().map(|s| s.comparison.fits()).collect();
    let h = ((ui.available_height() - 3.0 * 30.0) / 3.0).max(160.0);
    let group = egui::Id::unique("tuning_overlay_x");
    for metric in Metric::ALL {
        ui.label(RichText::new(format!("{} ({})", metric.label(), metric.unit())).strong());
        let mut plot = Plot::new(("tuning_overlay", metric.label()))
            .allow_scroll(false)
            .height(h)
            .link_axis(group, [true, false])
            .x_axis_label("mean speed (km/h)");
        if metric == Metric::Sensitivity {
            plot = plot.legend(plots::legend().position(egui_plot::Corner::LeftTop));
        }
        plot.show(ui, |p| {
            p.points(markers("recorded", rec_pts(metric), plots::RECORDED, true));
            for (i, (rec, sim)) in fits.iter().enumerate() {
                // (cone distance, coefficients) of each fitted distance.
                let pick = |f: &SpeedFits| -> Vec<(u32, Vec<f64>)> {
                    let m = match metric {
                        Metric::Sensitivity => &f.steering_sensitivity,
                        Metric::Range => &f.lat_acc_range,
                        Metric::TorqueGradient => &f.torque_gradient,
                    };
                    m.iter().filter_map(|(&b, k)| Some((b, k.clone()?))).collect()
                };
                // One legend entry per step; the cone distances share its colour.
                if i == 0 {
                    for (b, k) in pick(rec) {
                        p.line(line("fit of recorded", curve(b, &k).into(), plots::RECORDED).style(LineStyle::dashed_loose()));
                    }
                }
                for (b, k) in pick(sim) {
                    p.line(line(steps[i].name.clone(), curve(b, &k).into(), step_colour(i, steps.len())).width(2.0));
                }
            }
        });
    }
}
