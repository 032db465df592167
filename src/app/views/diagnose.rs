//! "What is the model missing?" (issue 6, item 3): fit the base model to the active car's runs,
//! show where the residual of ay and Td is largest (over time, by manoeuvre phase and speed), rank
//! the candidate effects of the library by how much of that residual each explains, and add the
//! named effect with one click — the fit runs off the UI thread with its RMS drawn falling
//! iteration by iteration. When no candidate is significant the view says so instead of promoting
//! the least-bad one.

use std::sync::{Arc, Mutex};

use eframe::egui::{self, Color32, RichText};
use egui_plot::{MarkerShape, Plot, Points};

use crate::analysis::diagnose::{diagnose, fmt_p, Conclusion, DiagnoseConfig, Diagnosis, Progress};
use crate::analysis::fit::{fit, simulate, FitConfig, FitData, FitResult, Iteration, Rms};
use crate::data::Recording;
use crate::model::{EffectDef, Params, SteeringMode, G};
use crate::sim::integrator::DEFAULT_DT;

use super::super::jobs::Task;
use super::super::plots::{self, line, xy};
use super::super::App;

/// A candidate's predicted signature on the plotted run: sim(with effect) - sim(baseline), the
/// shape its share of the residual should have.
#[derive(Clone, Debug)]
pub struct Signature {
    pub effect: &'static str,
    pub lat_acc_g: Vec<f64>,
    pub torque_nm: Option<Vec<f64>>,
}

/// A finished diagnosis with what the view needs beside it.
pub struct Found {
    pub data: Arc<FitData>,
    pub diagnosis: Diagnosis,
    pub signatures: Vec<Signature>,
}

/// A finished "add the effect" fit.
pub struct Added {
    pub effect: &'static str,
    pub result: FitResult,
}

#[derive(Default)]
pub struct State {
    pub car: Option<String>,
    task: Option<Task<Found>>,
    pub found: Option<Found>,
    pub error: Option<String>,
    /// Stage of the running diagnosis and the baseline fit's iterations so far.
    live: Arc<Mutex<(String, Vec<Iteration>)>>,
    fit_task: Option<(&'static str, Task<FitResult>)>,
    fit_live: Arc<Mutex<Vec<Iteration>>>,
    pub added: Option<Added>,
    /// Candidate whose explanation and signature are shown.
    pub shown: Option<&'static str>,
    /// Run whose residual is drawn.
    pub run: usize,
}

impl State {
    pub fn running(&self) -> bool {
        self.task.is_some() || self.fit_task.is_some()
    }

    pub fn poll(&mut self) {
        if let Some(out) = self.task.as_ref().and_then(Task::poll) {
            self.task = None;
            match out {
                Ok(f) => {
                    self.shown = f.diagnosis.verdict.or_else(|| f.diagnosis.candidates.first().map(|c| c.effect));
                    self.found = Some(f);
                    self.error = None;
                }
                Err(e) => self.error = Some(e),
            }
        }
        if let Some(out) = self.fit_task.as_ref().and_then(|(_, t)| t.poll()) {
            let effect = self.fit_task.take().map_or("", |(e, _)| e);
            match out {
                Ok(result) => self.added = Some(Added { effect, result }),
                Err(e) => self.error = Some(e),
            }
        }
    }
}

pub fn ui(ui: &mut egui::Ui, app: &mut App) {
    let Some(car) = app.active_car() else {
        plots::placeholder(ui, "Load a car's recordings to find what the model is missing.", 200.0);
        return;
    };
    controls(ui, app, &car);
    if let Some(e) = &app.diagnose.error {
        ui.label(RichText::new(e).color(plots::ERROR));
    }
    let Some(found) = app.diagnose.found.take() else {
        if !app.diagnose.running() {
            plots::placeholder(
                ui,
                "Diagnose fits the paper's model to this car's runs, shows where it still fails, and tries every physical effect of the library to see which one explains the rest.",
                120.0,
            );
        }
        return;
    };
    egui::ScrollArea::vertical().id_salt("diagnose_scroll").show(ui, |ui| {
        // The verdict and its one-click action first: the flow's answer, then its evidence.
        verdict(ui, &found.diagnosis);
        add_it(ui, app, &found);
        ui.separator();
        candidates(ui, app, &found);
        ui.separator();
        where_it_fails(ui, &mut app.diagnose, &found);
    });
    app.diagnose.found = Some(found);
}

fn controls(ui: &mut egui::Ui, app: &mut App, car: &str) {
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new(car).strong());
        let n = app.runs.visible_of(car).count();
        ui.label(format!("{n} run(s)"));
        let can = !app.diagnose.running() && n > 0 && app.sim.invalid.is_none();
        if ui
            .add_enabled(can, egui::Button::new("Diagnose"))
            .on_hover_text("fit the current parameters to this car's runs, then try every candidate effect")
            .clicked()
        {
            // Copied once, on the click: the worker owns them while the user may unload runs.
            let recs: Vec<Recording> = app.runs.visible_of(car).map(|r| (*r.rec).clone()).collect();
            let params = app.params;
            let live = Arc::new(Mutex::new((String::from("preparing the recordings"), Vec::new())));
            app.diagnose = State { car: Some(car.to_string()), live: live.clone(), ..Default::default() };
            app.diagnose.task = Some(Task::spawn("diagnosis", app.waker(), move |ctx| {
                let data = Arc::new(FitData::new(&recs).map_err(|e| e.to_string())?);
                let mut on = |p: Progress| {
                    if let Ok(mut g) = live.lock() {
                        match p {
                            Progress::Baseline(it) => {
                                g.0 = "fitting the base model".into();
                                g.1.push(it);
                            }
                            Progress::Screened { candidates, refits } => {
                                g.0 = format!("{candidates} candidate effects scored; refitting the best {refits}");
                            }
                            Progress::CandidateStarted { effect, index, total } => {
                                g.0 = format!("fitting {effect}");
                                ctx.progress(index, total);
                            }
                            Progress::CandidateIteration { .. } => {}
                            Progress::CandidateDone { .. } => {}
                        }
                    }
                };
                let d = diagnose(&data, &params, &DiagnoseConfig::default(), &mut on, &ctx.cancel).map_err(|e| e.to_string())?;
                let signatures = signatures(&data, &d, 0);
                Ok(Found { data, diagnosis: d, signatures })
            }));
        }
        if app.diagnose.task.is_some() {
            let stage = app.diagnose.live.lock().map(|g| g.0.clone()).unwrap_or_default();
            ui.spinner();
            ui.label(RichText::new(stage).color(plots::WARN));
            if let Some(t) = &app.diagnose.task {
                let (done, total) = t.progress();
                if total > 0 {
                    ui.add(
                        egui::ProgressBar::new(done as f32 / total as f32).desired_width(160.0).text(format!("{done} / {total} refits")),
                    );
                }
                if ui.add_enabled(!t.cancelling(), egui::Button::new("Cancel")).clicked() {
                    t.request_cancel();
                }
            }
        }
    });
    // The baseline fit's error falling while it runs.
    if app.diagnose.task.is_some() {
        let its = app.diagnose.live.lock().map(|g| g.1.clone()).unwrap_or_default();
        if !its.is_empty() {
            rms_plot(ui, "diagnose_baseline_live", &its);
        }
    }
}

/// The candidates' signatures on run `k` (those refitted: the others have no converged set).
fn signatures(data: &FitData, d: &Diagnosis, k: usize) -> Vec<Signature> {
    let Some(sub) = data.runs.get(k).map(|r| FitData { runs: vec![r.clone()], noise: data.noise }) else { return Vec::new() };
    let Ok(base) = simulate(&sub, &d.baseline.params, SteeringMode::Compliant, DEFAULT_DT) else { return Vec::new() };
    d.candidates
        .iter()
        .filter(|c| c.refitted)
        .filter_map(|c| {
            let s = simulate(&sub, &c.params, SteeringMode::Compliant, DEFAULT_DT).ok()?;
            let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<f64>>();
            let ay: Vec<f64> = diff(s.lat_acc.first()?, base.lat_acc.first()?).into_iter().map(|v| v / G).collect();
            let td = match (s.torque.first(), base.torque.first()) {
                (Some(a), Some(b)) if !a.is_empty() => Some(diff(a, b)),
                _ => None,
            };
            Some(Signature { effect: c.effect, lat_acc_g: ay, torque_nm: td })
        })
        .collect()
}

fn fmt_rms(r: &Rms) -> String {
    format!("ay {:.4} g, Td {}", r.lat_acc_g, plots::fmt_opt(r.torque_nm, 3, "Nm"))
}

/// The conclusion in plain words.
fn verdict(ui: &mut egui::Ui, d: &Diagnosis) {
    let (head, colour) = match (d.conclusion, d.verdict) {
        (Conclusion::Found, Some(v)) => (format!("Missing effect found: {v}"), Color32::from_rgb(80, 180, 90)),
        (Conclusion::Noise, _) => ("Nothing is missing: what remains of the residual looks like sensor noise".to_string(), plots::FIT),
        _ => ("Nothing in the library explains the residual".to_string(), plots::WARN),
    };
    ui.label(RichText::new(head).strong().size(16.0).color(colour));
    ui.label(&d.summary);
    if d.cancelled {
        ui.label(RichText::new("the diagnosis was cancelled: only the candidates fitted so far are ranked").color(plots::WARN));
    }
    ui.label(
        RichText::new(format!(
            "base model fitted: {} before, {} after ({} iterations)",
            fmt_rms(&d.baseline.rms_before),
            fmt_rms(&d.baseline.rms_after),
            d.baseline.history.len()
        ))
        .weak(),
    );
}

/// Residual of ay and Td over time for one run, with the largest misfits marked and the shown
/// candidate's signature drawn over it; RMS by manoeuvre phase and by speed.
fn where_it_fails(ui: &mut egui::Ui, s: &mut State, f: &Found) {
    let rep = &f.diagnosis.baseline_residual;
    ui.label(RichText::new("Where it fails").strong());
    egui::Grid::new("diagnose_groups").striped(true).spacing([14.0, 2.0]).show(ui, |ui| {
        ui.strong("group");
        ui.strong("ay RMS (g)");
        ui.strong("ay mean (g)");
        ui.strong("Td RMS (Nm)");
        ui.strong("Td mean (Nm)");
        ui.end_row();
        for (kind, groups) in [("phase", &rep.by_phase), ("speed", &rep.by_speed)] {
            for g in groups.iter() {
                ui.label(format!("{kind}: {}", g.group));
                ui.label(format!("{:.4}", g.lat_acc_rms_g));
                ui.label(format!("{:+.4}", g.lat_acc_mean_g));
                ui.label(plots::fmt_opt(g.torque_rms_nm, 3, ""));
                ui.label(plots::fmt_opt(g.torque_mean_nm, 3, ""));
                ui.end_row();
            }
        }
    });
    let Some(run) = rep.runs.get(s.run).or_else(|| rep.runs.first()) else { return };
    ui.label(
        RichText::new(format!(
            "residual (recorded − fitted base model) of {} at {:.0} km/h; crosses: the largest misfits; dashed: the shown candidate's predicted signature",
            run.source, run.speed_kmh
        ))
        .weak(),
    );
    let sig = f.signatures.iter().find(|g| Some(g.effect) == s.shown).filter(|_| s.run == 0);
    let group = egui::Id::unique("diagnose_residual_x");
    for (name, res, sig) in [
        ("ay residual (g)", Some(&run.lat_acc_g), sig.map(|g| &g.lat_acc_g)),
        ("Td residual (Nm)", run.torque_nm.as_ref(), sig.and_then(|g| g.torque_nm.as_ref())),
    ] {
        let Some(res) = res else {
            plots::no_torque_note(ui, "no torque residual");
            continue;
        };
        Plot::new(("diagnose_residual", name))
            .height(150.0)
            .link_axis(group, [true, false])
            .y_axis_label(name)
            .legend(plots::legend())
            .show(ui, |p| {
                p.line(line("residual", xy(&run.t, res, 2000), plots::RESIDUAL));
                p.points(Points::new("largest misfit", worst(&run.t, res, 5)).shape(MarkerShape::Cross).radius(6.0).color(plots::ERROR));
                if let Some(sig) = sig {
                    p.line(
                        line(format!("{} signature", s.shown.unwrap_or("")), xy(&run.t, sig, 2000), plots::SIMULATED)
                            .style(egui_plot::LineStyle::dashed_loose()),
                    );
                }
            });
    }
}

/// The `n` largest |residual| samples, at least a second apart (one mark per misfit, not a cluster).
fn worst(t: &[f64], r: &[f64], n: usize) -> Vec<[f64; 2]> {
    let mut idx: Vec<usize> = (0..t.len().min(r.len())).filter(|&i| r[i].is_finite()).collect();
    idx.sort_by(|&a, &b| r[b].abs().total_cmp(&r[a].abs()));
    let mut out: Vec<[f64; 2]> = Vec::new();
    for i in idx {
        if out.len() >= n {
            break;
        }
        if out.iter().all(|p| (p[0] - t[i]).abs() > 1.0) {
            out.push([t[i], r[i]]);
        }
    }
    out
}

/// The ranked candidates and the physics of the one shown.
fn candidates(ui: &mut egui::Ui, app: &mut App, f: &Found) {
    let d = &f.diagnosis;
    ui.label(RichText::new("Which effect").strong());
    egui::Grid::new("diagnose_candidates").striped(true).spacing([12.0, 3.0]).show(ui, |ui| {
        for h in ["effect", "explains", "significant", "p"] {
            ui.strong(h);
        }
        ui.end_row();
        for c in &d.candidates {
            let shown = app.diagnose.shown == Some(c.effect);
            if ui.selectable_label(shown, c.effect).on_hover_text("show its physics and signature").clicked() {
                app.diagnose.shown = Some(c.effect);
            }
            ui.label(format!("{:.1} %{}", 100.0 * c.explained_fraction, if c.refitted { "" } else { " (linearised)" }));
            ui.label(if c.significant { RichText::new("yes").color(Color32::from_rgb(80, 180, 90)) } else { RichText::new("no").weak() });
            ui.label(fmt_p(c.p_value));
            ui.end_row();
        }
    });
    if let Some(e) = app.diagnose.shown.and_then(EffectDef::by_name) {
        ui.label(RichText::new(e.name).strong());
        // The evidence sits here, not in the table, so a long sentence wraps to the view's width.
        if let Some(c) = d.candidate(e.name) {
            ui.label(format!("evidence: {}", c.evidence));
        }
        ui.label(e.explanation);
        let touches: Vec<&str> = e
            .touches
            .iter()
            .map(|s| match s {
                crate::model::effects::Signal::LatAcc => "lateral acceleration",
                crate::model::effects::Signal::Torque => "steering torque",
                crate::model::effects::Signal::Angle => "steering angle",
            })
            .collect();
        ui.label(RichText::new(format!("model: {}; touches {}", e.physics, touches.join(", "))).weak());
    }
}

/// One click adds the named effect and fits it with the base parameters; the RMS falls live.
fn add_it(ui: &mut egui::Ui, app: &mut App, f: &Found) {
    let d = &f.diagnosis;
    ui.label(RichText::new("Add it").strong());
    let Some(effect) = d.verdict.and_then(EffectDef::by_name) else {
        ui.label("No candidate is significant, so there is nothing to add with confidence; adding the best-scoring one would fit noise or the wrong structure.");
        return;
    };
    ui.horizontal_wrapped(|ui| {
        let can = !app.diagnose.running();
        if ui.add_enabled(can, egui::Button::new(format!("Add {} and fit", effect.name))).clicked() {
            // From the fitted base model, with the effect switched on at its typical size.
            let mut start: Params = d.baseline.params;
            for (&q, &v) in effect.params.iter().zip(effect.typical) {
                start[q] = v;
            }
            let data = f.data.clone();
            let live = Arc::new(Mutex::new(Vec::new()));
            app.diagnose.fit_live = live.clone();
            app.diagnose.added = None;
            let task = Task::spawn("effect fit", app.waker(), move |ctx| {
                let mut obs = |it: &Iteration| {
                    if let Ok(mut g) = live.lock() {
                        g.push(it.clone());
                    }
                    ctx.progress(it.iteration, 0);
                };
                fit(&data, &start, &FitConfig::default(), &mut obs, &ctx.cancel).map_err(|e| e.to_string())
            });
            app.diagnose.fit_task = Some((effect.name, task));
        }
        if let Some((_, t)) = &app.diagnose.fit_task {
            ui.spinner();
            ui.label(RichText::new("fitting…").color(plots::WARN));
            if ui.add_enabled(!t.cancelling(), egui::Button::new("Cancel fit")).clicked() {
                t.request_cancel();
            }
        }
    });
    let its = app.diagnose.fit_live.lock().map(|g| g.clone()).unwrap_or_default();
    if !its.is_empty() {
        rms_plot(ui, "diagnose_fit_live", &its);
    }
    let Some(added) = &app.diagnose.added else { return };
    let r = &added.result;
    ui.label(RichText::new(format!("with {}: {}", added.effect, fmt_rms(&r.rms_after))).strong().color(plots::SIMULATED));
    ui.label(format!("before (base model fitted): {}", fmt_rms(&d.baseline.rms_after)));
    for p in r.free.iter().filter(|p| p.effect.is_some()) {
        ui.label(format!("{} = {:.4}{}", p.name, p.value, p.std.map_or(String::new(), |s| format!(" ± {:.4}", 1.96 * s))));
    }
    for w in &r.warnings {
        ui.label(RichText::new(w).color(plots::WARN));
    }
    let params = r.params;
    if ui
        .button("Use the fitted parameters")
        .on_hover_text("make them the current parameters (Ctrl+Z or Undo removes the effect again)")
        .clicked()
    {
        app.params = params;
        app.notify(format!("{} added with the fitted parameters", added.effect), false);
    }
}

/// The filtered RMS of ay and Td per fit iteration.
fn rms_plot(ui: &mut egui::Ui, id: &str, its: &[Iteration]) {
    let ay: Vec<[f64; 2]> = its.iter().map(|i| [i.iteration as f64, i.rms_lat_acc_g]).collect();
    let td: Vec<[f64; 2]> = its.iter().filter_map(|i| Some([i.iteration as f64, i.rms_torque_nm?])).collect();
    ui.horizontal(|ui| {
        let w = (ui.available_width() / 2.0 - 8.0).max(150.0);
        Plot::new((id, "ay")).height(120.0).width(w).x_axis_label("iteration").y_axis_label("ay RMS (g)").include_y(0.0).show(ui, |p| {
            p.line(line("ay RMS", ay.into(), plots::RECORDED));
        });
        if !td.is_empty() {
            Plot::new((id, "td")).height(120.0).width(w).x_axis_label("iteration").y_axis_label("Td RMS (Nm)").include_y(0.0).show(
                ui,
                |p| {
                    p.line(line("Td RMS", td.into(), plots::SIMULATED));
                },
            );
        }
    });
}
