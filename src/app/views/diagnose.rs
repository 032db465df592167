//! "What is the model missing?": fit the base model to the active car's runs,
//! show where the residual of ay and Td is largest (over time, by manoeuvre phase and speed), rank
//! the candidate effects of the library by how much of that residual each explains, and add the
//! named effect with one click — the fit runs off the UI thread with its RMS drawn falling
//! iteration by iteration. Plots here leave the mouse wheel to the view's scrolling (drag pans,
//! Ctrl+wheel zooms). When no candidate is significant the view says so instead of promoting
//! the least-bad one.

use std::sync::{Arc, Mutex};

use eframe::egui::{self, Color32, RichText};
use egui_plot::{Bar, BarChart, Plot};

use crate::analysis::diagnose::{at_floor, diagnose, fmt_p, Conclusion, DiagnoseConfig, Diagnosis, Progress, AT_FLOOR};
use crate::analysis::fit::{fit, simulate, FitConfig, FitData, FitResult, FitRun, FitStatus, Iteration, Rms, Simulation};
use crate::analysis::residual::{GroupSummary, ResidualReport, MISFIT_MARKS};
use crate::data::Recording;
use crate::metrics::METRIC_FILTER_HZ;
use crate::model::{EffectDef, Params, SteeringMode, G};
use crate::sim::integrator::DEFAULT_DT;

use super::super::jobs::Task;
use super::super::plots::{self, line, misfit_marks, worst, xy};
use super::super::App;

/// A candidate's predicted signature on one run: sim(with effect) - sim(baseline), the shape its
/// share of the residual should have.
#[derive(Clone, Debug)]
pub struct Signature {
    pub effect: &'static str,
    pub lat_acc_g: Vec<f64>,
    pub torque_nm: Option<Vec<f64>>,
}

/// One run's lateral acceleration (g) and torque (Nm) on its recorded time grid, 2 Hz filtered as
/// the RMS errors are measured (MODEL.md §8), for the "closing the gap" plots.
#[derive(Clone, Debug, Default)]
pub struct Traces {
    pub lat_acc_g: Vec<f64>,
    pub torque_nm: Option<Vec<f64>>,
}

impl Traces {
    /// The recorded signals of `run`.
    fn recorded(run: &FitRun) -> Traces {
        let fs = run.sample_rate_hz;
        Traces { lat_acc_g: smooth(&run.lat_acc, fs, 1.0 / G), torque_nm: run.torque.as_deref().map(|x| smooth(x, fs, 1.0)) }
    }

    /// Run `k` of a simulation of the data set.
    fn simulated(data: &FitData, sim: &Simulation, k: usize) -> Traces {
        let (run, fs) = (&data.runs[k], data.runs[k].sample_rate_hz);
        Traces {
            lat_acc_g: smooth(&sim.lat_acc[k], fs, 1.0 / G),
            torque_nm: run.torque.as_ref().and(sim.torque.get(k)).filter(|t| !t.is_empty()).map(|x| smooth(x, fs, 1.0)),
        }
    }

    /// Replay run `k` alone with `params` (the live redraw while a fit runs).
    fn replay(data: &FitData, k: usize, params: &Params) -> Option<Traces> {
        let sub = FitData { runs: vec![data.runs.get(k)?.clone()], noise: data.noise };
        let sim = simulate(&sub, params, SteeringMode::Compliant, DEFAULT_DT).ok()?;
        Some(Traces::simulated(&sub, &sim, 0))
    }
}

/// `x * scale`, low-pass filtered at the RMS filter's cut-off (unfiltered when the run is too short).
fn smooth(x: &[f64], fs: f64, scale: f64) -> Vec<f64> {
    let f = crate::signal::lowpass_zero_phase(x, fs, METRIC_FILTER_HZ).unwrap_or_else(|_| x.to_vec());
    f.into_iter().map(|v| v * scale).collect()
}

/// A finished diagnosis with what the view draws beside it, per run.
pub struct Found {
    pub data: Arc<FitData>,
    pub diagnosis: Diagnosis,
    /// Per run: the refitted candidates' signatures.
    pub signatures: Vec<Vec<Signature>>,
    pub recorded: Vec<Traces>,
    /// The fitted base model.
    pub base: Vec<Traces>,
    /// Per run: recorded - base model (both filtered) and its largest misfits.
    pub gaps: Vec<Gap>,
}

/// The filtered residual of the base model on one run and where it is largest (computed once,
/// in the worker, not in every frame).
pub struct Gap {
    pub lat_acc_g: Vec<f64>,
    pub torque_nm: Option<Vec<f64>>,
    pub worst_lat_acc: Vec<usize>,
    pub worst_torque: Vec<usize>,
}

impl Gap {
    fn of(t: &[f64], rec: &Traces, base: &Traces) -> Gap {
        let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<f64>>();
        let lat_acc_g = diff(&rec.lat_acc_g, &base.lat_acc_g);
        let torque_nm = rec.torque_nm.as_deref().zip(base.torque_nm.as_deref()).map(|(a, b)| diff(a, b));
        Gap {
            worst_lat_acc: worst(t, &lat_acc_g, MISFIT_MARKS, 1.0),
            worst_torque: torque_nm.as_deref().map(|r| worst(t, r, MISFIT_MARKS, 1.0)).unwrap_or_default(),
            lat_acc_g,
            torque_nm,
        }
    }
}

/// A finished "add the effect" fit.
pub struct Added {
    pub effect: &'static str,
    pub result: FitResult,
    /// The residual with the effect, for the before/after bars by phase and speed.
    pub residual: ResidualReport,
    /// The model with the effect, per run.
    pub traces: Vec<Traces>,
    /// The measurement floor of the model with the effect (it depends on the model: column
    /// friction, for one, turns the angle sensor's noise into torque steps).
    pub floor: Rms,
    /// The window's parameters before the effect was applied ("Remove it" restores them).
    pub previous: Params,
}

/// What the running effect fit has shown so far.
#[derive(Default)]
struct LiveFit {
    iterations: Vec<Iteration>,
    /// Run the worker redraws at each iteration (the view's run picker writes it).
    run: usize,
    traces: Option<(usize, Traces)>,
}

#[derive(Default)]
pub struct State {
    pub car: Option<String>,
    task: Option<Task<Found>>,
    pub found: Option<Found>,
    pub error: Option<String>,
    /// Stage of the running diagnosis and the baseline fit's iterations so far.
    live: Arc<Mutex<(String, Vec<Iteration>)>>,
    fit_task: Option<(&'static str, Params, Task<Added>)>,
    fit_live: Arc<Mutex<LiveFit>>,
    pub added: Option<Added>,
    /// Candidate whose explanation and signature are shown.
    pub shown: Option<&'static str>,
    /// Run whose residual and traces are drawn.
    pub run: usize,
    /// Source of the run selected when Diagnose was clicked (the view starts on it).
    start_on: Option<String>,
}

impl State {
    pub fn running(&self) -> bool {
        self.task.is_some() || self.fit_task.is_some()
    }

    /// Collect finished work; returns a finished effect fit's name, the parameters it started from
    /// and its fitted parameters. The window applies them at once (one undo step) so every view
    /// shows the closed gap, unless the user changed the parameters while it ran.
    pub fn poll(&mut self) -> Option<(&'static str, Params, Params)> {
        if let Some(out) = self.task.as_ref().and_then(Task::poll) {
            self.task = None;
            match out {
                Ok(f) => {
                    self.shown = f.diagnosis.verdict.or_else(|| f.diagnosis.candidates.first().map(|c| c.effect));
                    self.run = self.start_on.as_ref().and_then(|src| f.data.runs.iter().position(|r| &r.source == src)).unwrap_or(0);
                    self.found = Some(f);
                    self.error = None;
                }
                Err(e) => self.error = Some(e),
            }
        }
        let out = self.fit_task.as_ref().and_then(|(_, _, t)| t.poll())?;
        self.fit_task = None;
        match out {
            Ok(added) => {
                let apply = (added.effect, added.previous, added.result.params);
                self.added = Some(added);
                self.error = None;
                Some(apply)
            }
            Err(e) => {
                self.error = Some(e);
                None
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
    app.diagnose.run = app.diagnose.run.min(found.data.runs.len().saturating_sub(1));
    if let Ok(mut g) = app.diagnose.fit_live.lock() {
        g.run = app.diagnose.run;
    }
    let width = ui.available_width();
    egui::ScrollArea::vertical().id_salt("diagnose_scroll").show(ui, |ui| {
        // Plots size themselves from the width: never wider than the view.
        ui.set_max_width(width);
        // The verdict and its one-click action first: the flow's answer, then its evidence.
        verdict(ui, &found.diagnosis);
        add_it(ui, app, &found);
        ui.separator();
        run_picker(ui, &mut app.diagnose, &found);
        closing_the_gap(ui, &app.diagnose, &found);
        ui.separator();
        candidates(ui, app, &found);
        ui.separator();
        where_it_fails(ui, &app.diagnose, &found);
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
            let start_on = app.selected_run().filter(|r| r.car() == car).map(|r| r.rec.source.clone());
            app.diagnose = State { car: Some(car.to_string()), live: live.clone(), start_on, ..Default::default() };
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
                if let Ok(mut g) = live.lock() {
                    g.0 = "drawing the signatures".into();
                }
                let base = simulate(&data, &d.baseline.params, SteeringMode::Compliant, DEFAULT_DT).map_err(|e| e.to_string())?;
                let signatures = signatures(&data, &d, &base);
                let recorded: Vec<Traces> = data.runs.iter().map(Traces::recorded).collect();
                let base: Vec<Traces> = (0..data.runs.len()).map(|k| Traces::simulated(&data, &base, k)).collect();
                let gaps = (0..data.runs.len()).map(|k| Gap::of(&data.runs[k].input.t_recorded, &recorded[k], &base[k])).collect();
                Ok(Found { data, diagnosis: d, signatures, recorded, base, gaps })
            }));
        }
        if app.diagnose.task.is_some() {
            let stage = app.diagnose.live.lock().map(|g| g.0.clone()).unwrap_or_default();
            ui.spinner();
            // Cancel and the bar first, at fixed places: the stage text after them changes width.
            if let Some(t) = &app.diagnose.task {
                if ui.add_enabled(!t.cancelling(), egui::Button::new("Cancel")).clicked() {
                    t.request_cancel();
                }
                let (done, total) = t.progress();
                let frac = if total > 0 { done as f32 / total as f32 } else { 0.0 };
                ui.add(egui::ProgressBar::new(frac).desired_width(160.0).text(format!("{done} / {total} refits")));
            }
            ui.label(RichText::new(stage).color(plots::WARN));
        }
    });
    // The baseline fit's error falling while it runs.
    if app.diagnose.task.is_some() {
        let its = app.diagnose.live.lock().map(|g| g.1.clone()).unwrap_or_default();
        if !its.is_empty() {
            rms_plot(ui, "diagnose_baseline_live", &its, None);
        }
    }
}

/// The refitted candidates' signatures on every run (the others have no converged set).
fn signatures(data: &FitData, d: &Diagnosis, base: &Simulation) -> Vec<Vec<Signature>> {
    let sims: Vec<(&'static str, Simulation)> = d
        .candidates
        .iter()
        .filter(|c| c.refitted)
        .filter_map(|c| Some((c.effect, simulate(data, &c.params, SteeringMode::Compliant, DEFAULT_DT).ok()?)))
        .collect();
    let diff = |a: &[f64], b: &[f64], scale: f64| a.iter().zip(b).map(|(x, y)| (x - y) * scale).collect::<Vec<f64>>();
    (0..data.runs.len())
        .map(|k| {
            sims.iter()
                .map(|(effect, s)| Signature {
                    effect,
                    lat_acc_g: diff(&s.lat_acc[k], &base.lat_acc[k], 1.0 / G),
                    torque_nm: (data.runs[k].torque.is_some() && !s.torque[k].is_empty()).then(|| diff(&s.torque[k], &base.torque[k], 1.0)),
                })
                .collect()
        })
        .collect()
}

fn fmt_rms(r: &Rms) -> String {
    format!("ay {:.4} g, Td {}", r.lat_acc_g, plots::fmt_opt(r.torque_nm, 3, "Nm"))
}

/// The conclusion in plain words.
fn verdict(ui: &mut egui::Ui, d: &Diagnosis) {
    let (head, colour) = match (d.conclusion, d.verdict) {
        (Conclusion::Found, Some(v)) => (format!("Missing effect found: {v}"), plots::GOOD),
        (Conclusion::Noise, _) => ("Nothing is missing: what is left is measurement noise".to_string(), plots::FIT),
        _ => ("Nothing in the library explains the residual".to_string(), plots::WARN),
    };
    ui.label(RichText::new(head).strong().size(16.0).color(colour));
    ui.label(&d.summary);
    if d.cancelled {
        ui.label(RichText::new("the diagnosis was cancelled: only the candidates fitted so far are ranked").color(plots::WARN));
    }
    ui.label(
        RichText::new(format!(
            "base model fitted: {} before, {} after ({} iterations); measurement floor {} (what a model identical to the car would leave: sensor noise and angle resolution)",
            fmt_rms(&d.baseline.rms_before),
            fmt_rms(&d.baseline.rms_after),
            d.baseline.history.len(),
            fmt_rms(&d.floor),
        ))
        .weak(),
    );
}

/// A run's file name and its folder: the full path does not fit and says nothing more.
fn short(src: &str) -> String {
    let p = std::path::Path::new(src);
    let file = p.file_name().map_or(src.to_string(), |f| f.to_string_lossy().into_owned());
    match p.parent().and_then(|d| d.file_name()) {
        Some(d) => format!("{}/{file}", d.to_string_lossy()),
        None => file,
    }
}

/// Which run the residual and gap plots show.
fn run_picker(ui: &mut egui::Ui, s: &mut State, f: &Found) {
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new("Run").strong());
        let name = |k: usize| f.data.runs.get(k).map_or(String::new(), |r| format!("{} ({:.0} km/h)", short(&r.source), r.speed_kmh()));
        egui::ComboBox::from_id_salt("diagnose_run").selected_text(name(s.run)).width(240.0).show_ui(ui, |ui| {
            for k in 0..f.data.runs.len() {
                ui.selectable_value(&mut s.run, k, name(k));
            }
        });
        let rep = &f.diagnosis.baseline_residual;
        if let Some(r) = rep.runs.get(s.run) {
            let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
            ui.label(
                RichText::new(format!(
                    "raw residual of this run: ay {:.4} g, Td {}",
                    rms(&r.lat_acc_g),
                    plots::fmt_opt(r.torque_nm.as_deref().map(rms), 3, "Nm")
                ))
                .weak(),
            );
        }
    });
}

/// Recorded against the base model and, once added, the model with the effect: ay and Td over
/// time and the torque loop, with the largest misfits of the base model marked.
fn closing_the_gap(ui: &mut egui::Ui, s: &State, f: &Found) {
    let k = s.run;
    let (Some(rec), Some(base), Some(run)) = (f.recorded.get(k), f.base.get(k), f.diagnosis.baseline_residual.runs.get(k)) else { return };
    // The model with the effect: the finished fit, else the running fit's latest iteration.
    let live = s.fit_live.lock().ok().and_then(|g| g.traces.clone().filter(|(r, _)| *r == k && s.fit_task.is_some()).map(|t| t.1));
    let (with, label): (Option<Traces>, String) = match (&s.added, live) {
        (_, Some(t)) => (Some(t), "with the effect (fit running)".into()),
        (Some(a), None) => (a.traces.get(k).cloned(), format!("with {}", a.effect)),
        (None, None) => (None, String::new()),
    };
    ui.label(RichText::new(if with.is_some() { "Closing the gap" } else { "Recorded against the fitted base model" }).strong());
    ui.label(
        RichText::new("2 Hz filtered as the RMS errors are (MODEL.md §8); crosses: the base model's largest misfits, on the recording; the legend of the ay plot holds for all three").weak(),
    );
    let t = &run.t;
    let Some(gap) = f.gaps.get(k) else { return };
    let (ay_worst, td_worst) = (&gap.worst_lat_acc, &gap.worst_torque);
    let at = |idx: &[usize], y: &[f64], x: Option<&[f64]>| -> Vec<[f64; 2]> {
        idx.iter().filter(|&&i| i < y.len()).map(|&i| [x.map_or(t[i], |x| x[i]), y[i]]).collect()
    };
    let group = egui::Id::unique("diagnose_gap_x");
    let w = (ui.available_width() * 0.62).max(260.0);
    ui.horizontal_top(|ui| {
        ui.vertical(|ui| {
            ui.set_width(w);
            plots::nice_y(Plot::new("diagnose_gap_ay"))
                .allow_scroll(false)
                .height(150.0)
                .width(w)
                .link_axis(group, [true, false])
                .y_axis_label("ay (g)")
                .legend(plots::legend())
                .show(ui, |p| {
                    p.line(line("recorded", xy(t, &rec.lat_acc_g, 2000), plots::RECORDED));
                    p.line(line("base model", xy(t, &base.lat_acc_g, 2000), plots::FIT).style(egui_plot::LineStyle::dashed_loose()));
                    if let Some(wt) = &with {
                        p.line(line(label.clone(), xy(t, &wt.lat_acc_g, 2000), plots::SIMULATED));
                    }
                    p.points(misfit_marks(at(ay_worst, &rec.lat_acc_g, None)));
                });
            match (&rec.torque_nm, &base.torque_nm) {
                (Some(rt), Some(bt)) => {
                    plots::nice_y(Plot::new("diagnose_gap_td"))
                        .allow_scroll(false)
                        .height(150.0)
                        .width(w)
                        .link_axis(group, [true, false])
                        .x_axis_label("time (s)")
                        .y_axis_label("Td (Nm)")
                        .show(ui, |p| {
                            p.line(line("recorded", xy(t, rt, 2000), plots::RECORDED));
                            p.line(line("base model", xy(t, bt, 2000), plots::FIT).style(egui_plot::LineStyle::dashed_loose()));
                            if let Some(wt) = with.as_ref().and_then(|w| w.torque_nm.as_ref()) {
                                p.line(line(label.clone(), xy(t, wt, 2000), plots::SIMULATED));
                            }
                            p.points(misfit_marks(at(td_worst, rt, None)));
                        });
                }
                _ => plots::no_torque_note(ui, "no torque to compare"),
            }
        });
        // The torque loop (Td against ay, paper Fig. 8): where the hysteresis differs.
        if let (Some(rt), Some(bt)) = (&rec.torque_nm, &base.torque_nm) {
            plots::nice_x(plots::nice_y(Plot::new("diagnose_gap_loop")))
                .allow_scroll(false)
                .height(306.0)
                .width((ui.available_width() - 4.0).max(200.0))
                .x_axis_label("ay (g)")
                .y_axis_label("Td (Nm)")
                .show(ui, |p| {
                    p.line(line("recorded", xy(&rec.lat_acc_g, rt, 2000), plots::RECORDED));
                    p.line(line("base model", xy(&base.lat_acc_g, bt, 2000), plots::FIT).style(egui_plot::LineStyle::dashed_loose()));
                    if let Some(wt) = &with {
                        if let Some(wtd) = &wt.torque_nm {
                            p.line(line(label.clone(), xy(&wt.lat_acc_g, wtd, 2000), plots::SIMULATED));
                        }
                    }
                    p.points(misfit_marks(at(td_worst, rt, Some(&rec.lat_acc_g))));
                });
        }
    });
}

/// Residual of ay and Td over time for the picked run with the shown candidate's signature drawn
/// over it, and the RMS by manoeuvre phase and by speed (before and, once added, after).
fn where_it_fails(ui: &mut egui::Ui, s: &State, f: &Found) {
    let rep = &f.diagnosis.baseline_residual;
    ui.label(RichText::new("Where it fails").strong());
    let after = s.added.as_ref().map(|a| &a.residual);
    by_group(ui, rep, after);
    let Some(run) = rep.runs.get(s.run) else { return };
    ui.label(
        RichText::new(format!(
            "residual (recorded − fitted base model) of {} at {:.0} km/h; thin: raw, bold: 2 Hz filtered; crosses: the largest misfits; dashed: the shown candidate's predicted signature",
            short(&run.source),
            run.speed_kmh
        ))
        .weak(),
    );
    let sig = f.signatures.get(s.run).and_then(|sigs| sigs.iter().find(|g| Some(g.effect) == s.shown));
    let gap = f.gaps.get(s.run);
    let group = egui::Id::unique("diagnose_residual_x");
    for (name, res, filt, sig) in [
        ("ay residual (g)", Some(&run.lat_acc_g), gap.map(|g| (&g.lat_acc_g, &g.worst_lat_acc)), sig.map(|g| &g.lat_acc_g)),
        (
            "Td residual (Nm)",
            run.torque_nm.as_ref(),
            gap.and_then(|g| Some((g.torque_nm.as_ref()?, &g.worst_torque))),
            sig.and_then(|g| g.torque_nm.as_ref()),
        ),
    ] {
        let Some(res) = res else {
            plots::no_torque_note(ui, "no torque residual");
            continue;
        };
        let mut plot = plots::nice_y(Plot::new(("diagnose_residual", name)))
            .allow_scroll(false)
            .height(140.0)
            .link_axis(group, [true, false])
            .y_axis_label(name);
        // One legend for both (the Td plot's lines are the same kinds).
        if name.starts_with("ay") {
            plot = plot.legend(plots::legend());
        }
        plot.show(ui, |p| {
            p.line(line("residual", xy(&run.t, res, 2000), plots::RESIDUAL.gamma_multiply(0.45)).width(1.0));
            if let Some((fr, idx)) = filt {
                p.line(line("filtered", xy(&run.t, fr, 2000), plots::RESIDUAL).width(2.0));
                p.points(misfit_marks(idx.iter().filter(|&&i| i < fr.len()).map(|&i| [run.t[i], fr[i]]).collect()));
            }
            if let Some(sig) = sig {
                p.line(
                    line(format!("{} signature", s.shown.unwrap_or("")), xy(&run.t, sig, 2000), plots::SIMULATED)
                        .style(egui_plot::LineStyle::dashed_loose()),
                );
            }
        });
    }
}

/// RMS of the residual by manoeuvre phase and by speed as bars, base model against the model with
/// the added effect; the table below gives the numbers and the means (a mean off zero is a bias).
fn by_group(ui: &mut egui::Ui, before: &ResidualReport, after: Option<&ResidualReport>) {
    let groups: Vec<&GroupSummary> = before.by_phase.iter().chain(&before.by_speed).collect();
    let labels: Vec<String> =
        groups.iter().map(|g| g.group.replace("peak lateral acceleration", "peak ay").replace("steering ", "")).collect();
    // Phases at 0.., speeds after a one-slot gap.
    let xs: Vec<f64> = (0..groups.len()).map(|i| i as f64 + if i >= before.by_phase.len() { 1.0 } else { 0.0 }).collect();
    let find = |rep: &ResidualReport, name: &str| rep.by_phase.iter().chain(&rep.by_speed).find(|g| g.group == name).cloned();
    let w = ui.available_width().max(300.0);
    ui.label(
        RichText::new(if after.is_some() {
            "RMS of the residual by manoeuvre phase and by speed: grey the base model, orange with the effect"
        } else {
            "RMS of the residual by manoeuvre phase and by speed"
        })
        .weak(),
    );
    ui.vertical(|ui| {
        for (title, pick) in [
            ("ay RMS (g)", (|g: &GroupSummary| Some(g.lat_acc_rms_g)) as fn(&GroupSummary) -> Option<f64>),
            ("Td RMS (Nm)", |g: &GroupSummary| g.torque_rms_nm),
        ] {
            let bars = |rep: Option<&ResidualReport>, shift: f64, colour: Color32, name: &str| {
                let b: Vec<Bar> = groups
                    .iter()
                    .zip(&xs)
                    .filter_map(|(g, &x)| {
                        let g = match rep {
                            Some(r) => find(r, &g.group)?,
                            None => (*g).clone(),
                        };
                        Some(Bar::new(x + shift, pick(&g)?).width(0.38).fill(colour).name(&g.group))
                    })
                    .collect();
                BarChart::new(name.to_string(), b).color(colour)
            };
            let top = groups.iter().filter_map(|g| pick(g)).fold(0.0, f64::max);
            let (labels, marks, at) = (labels.clone(), xs.clone(), xs.clone());
            // Group names need less room than the default 60 points between x labels.
            let x_axis = egui_plot::AxisHints::new_x()
                .label_spacing(30.0..=40.0)
                .formatter(move |m, _| at.iter().position(|&x| (x - m.value).abs() < 1e-6).map(|i| labels[i].clone()).unwrap_or_default());
            Plot::new(("diagnose_groups", title))
                .allow_scroll(false)
                .height(115.0)
                .width(w)
                .custom_x_axes(vec![x_axis])
                .y_axis_label(title)
                .include_y(0.0)
                .include_y(1.15 * top)
                .include_x(-0.6)
                .include_x(xs.last().copied().unwrap_or(0.0) + 0.6)
                .allow_drag(false)
                .allow_zoom(false)
                .show_grid([false, true])
                // One mark per group, labelled with its name.
                .x_grid_spacer(move |_| marks.iter().map(|&x| egui_plot::GridMark { value: x, step_size: 1.0 }).collect())
                .show(ui, |p| {
                    let shift = if after.is_some() { -0.2 } else { 0.0 };
                    p.bar_chart(bars(None, shift, plots::FIT, "base model"));
                    if let Some(a) = after {
                        p.bar_chart(bars(Some(a), 0.2, plots::SIMULATED, "with the effect"));
                    }
                });
        }
    });
    egui::CollapsingHeader::new("residual by phase and speed (numbers)").id_salt("diagnose_groups_table").show(ui, |ui| {
        egui::Grid::new("diagnose_groups").striped(true).spacing([14.0, 2.0]).show(ui, |ui| {
            for h in ["group", "ay RMS (g)", "ay mean (g)", "Td RMS (Nm)", "Td mean (Nm)"] {
                ui.strong(h);
            }
            ui.end_row();
            for (kind, groups) in [("phase", &before.by_phase), ("speed", &before.by_speed)] {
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
    });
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
            ui.label(if c.significant { RichText::new("yes").color(plots::GOOD) } else { RichText::new("no").weak() });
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
        if !f.signatures.iter().flatten().any(|g| g.effect == e.name) {
            ui.label(RichText::new("its signature is not drawn: it was only scored linearised, not refitted").weak());
        }
    }
}

/// One click adds the named effect, fits it with the base parameters (the RMS falls live and the
/// gap plots redraw at each iteration) and applies the result; "Remove it" goes back.
fn add_it(ui: &mut egui::Ui, app: &mut App, f: &Found) {
    let d = &f.diagnosis;
    ui.label(RichText::new("Add it").strong());
    let Some(effect) = d.verdict.and_then(EffectDef::by_name) else {
        ui.label("No candidate is significant, so there is nothing to add with confidence; adding the best-scoring one would fit noise or the wrong structure.");
        return;
    };
    ui.horizontal_wrapped(|ui| {
        let can = !app.diagnose.running();
        if ui
            .add_enabled(can, egui::Button::new(format!("Add {} and fit", effect.name)))
            .on_hover_text("switch the effect on at its typical size and fit it together with the base parameters; the result becomes the current parameters (Undo or Remove it goes back)")
            .clicked()
        {
            // From the fitted base model, with the effect switched on at its typical size.
            let mut start: Params = d.baseline.params;
            for (&q, &v) in effect.params.iter().zip(effect.typical) {
                start[q] = v;
            }
            let data = f.data.clone();
            let live = Arc::new(Mutex::new(LiveFit { run: app.diagnose.run, ..Default::default() }));
            app.diagnose.fit_live = live.clone();
            app.diagnose.added = None;
            app.diagnose.error = None;
            let previous = app.params;
            let name = effect.name;
            let task = Task::spawn("effect fit", app.waker(), move |ctx| {
                let mut obs = |it: &Iteration| {
                    let run = live.lock().map(|mut g| {
                        g.iterations.push(it.clone());
                        g.run
                    });
                    // Redraw the picked run with this iteration's parameters (one replay, a few
                    // ms against the iteration's tenth of a second).
                    if let Some((k, tr)) = run.ok().and_then(|k| Some((k, Traces::replay(&data, k, &it.params)?))) {
                        if let Ok(mut g) = live.lock() {
                            g.traces = Some((k, tr));
                        }
                    }
                    ctx.progress(it.iteration, FitConfig::default().max_iterations);
                };
                let result = fit(&data, &start, &FitConfig::default(), &mut obs, &ctx.cancel).map_err(|e| e.to_string())?;
                // A cancelled fit stops with half-fitted parameters: nothing to apply.
                if result.status == FitStatus::Cancelled {
                    return Err(format!("the fit of {name} was cancelled; the parameters are unchanged"));
                }
                let all = simulate(&data, &result.params, SteeringMode::Compliant, DEFAULT_DT).map_err(|e| e.to_string())?;
                let residual = crate::analysis::residual::analyse_simulation(&data, &all).map_err(|e| e.to_string())?;
                let traces = (0..data.runs.len()).map(|k| Traces::simulated(&data, &all, k)).collect();
                let floor = crate::analysis::residual::measurement_floor(&data, &result.params).map_err(|e| e.to_string())?;
                Ok(Added { effect: name, result, residual, traces, floor, previous })
            });
            app.diagnose.fit_task = Some((effect.name, previous, task));
        }
        if let Some((_, _, t)) = &app.diagnose.fit_task {
            ui.spinner();
            ui.label(RichText::new("fitting…").color(plots::WARN));
            // Iterations so far against the limit (a converging fit stops well before it).
            // Always drawn while running, so Cancel fit beside it stays where it is.
            let (done, limit) = t.progress();
            let frac = if limit > 0 { done as f32 / limit as f32 } else { 0.0 };
            ui.add(egui::ProgressBar::new(frac).desired_width(180.0).text(format!("iteration {done} (at most {limit})")));
            if ui.add_enabled(!t.cancelling(), egui::Button::new("Cancel fit")).clicked() {
                t.request_cancel();
            }
        }
    });
    let its = app.diagnose.fit_live.lock().map(|g| g.iterations.clone()).unwrap_or_default();
    if !its.is_empty() {
        rms_plot(ui, "diagnose_fit_live", &its, app.diagnose.added.as_ref().map(|a| &a.floor));
    }
    let Some(added) = &app.diagnose.added else { return };
    let r = &added.result;
    let (b, a) = (&d.baseline.rms_after, &r.rms_after);
    egui::Grid::new("diagnose_before_after").striped(true).spacing([14.0, 2.0]).show(ui, |ui| {
        for h in ["RMS error (2 Hz filtered)", "ay (g)", "Td (Nm)", "yaw rate (deg/s)"] {
            ui.strong(h);
        }
        ui.end_row();
        ui.label("base model fitted");
        ui.label(format!("{:.4}", b.lat_acc_g));
        ui.label(plots::fmt_opt(b.torque_nm, 3, ""));
        ui.label(plots::fmt_opt(b.yaw_rate_dps, 3, ""));
        ui.end_row();
        ui.label(RichText::new(format!("with {}", added.effect)).color(plots::SIMULATED));
        ui.label(format!("{:.4}", a.lat_acc_g));
        ui.label(plots::fmt_opt(a.torque_nm, 3, ""));
        ui.label(plots::fmt_opt(a.yaw_rate_dps, 3, ""));
        ui.end_row();
        ui.label(RichText::new("measurement floor").weak()).on_hover_text(
            "what a model identical to the car would leave on these recordings: sensor noise and angle resolution replayed through the model with the effect",
        );
        ui.label(RichText::new(format!("{:.4}", added.floor.lat_acc_g)).weak());
        ui.label(RichText::new(plots::fmt_opt(added.floor.torque_nm, 3, "")).weak());
        ui.label(RichText::new(plots::fmt_opt(added.floor.yaw_rate_dps, 3, "")).weak());
        ui.end_row();
        let cut = |x: f64, y: f64| if x > 0.0 { format!("{:+.0} %", 100.0 * (y - x) / x) } else { "—".into() };
        ui.label("change");
        ui.label(cut(b.lat_acc_g, a.lat_acc_g));
        ui.label(b.torque_nm.zip(a.torque_nm).map_or("—".into(), |(x, y)| cut(x, y)));
        ui.label(b.yaw_rate_dps.zip(a.yaw_rate_dps).map_or("—".into(), |(x, y)| cut(x, y)));
        ui.end_row();
    });
    // Closed when every signal is down at what a perfect model would leave.
    let floor = &added.floor;
    if at_floor(a, floor) {
        ui.label(
            RichText::new(format!("the error is at the measurement floor (within {AT_FLOOR}x): the gap is closed")).color(plots::GOOD),
        );
    } else {
        let above: Vec<String> = [
            ("ay", Some(a.lat_acc_g), Some(floor.lat_acc_g)),
            ("Td", a.torque_nm, floor.torque_nm),
            ("yaw rate", a.yaw_rate_dps, floor.yaw_rate_dps),
        ]
        .into_iter()
        .filter_map(|(n, e, f)| Some((n, e?, f?)).filter(|(_, e, f)| *e > AT_FLOOR * f).map(|(n, e, f)| format!("{n} {:.1}x", e / f)))
        .collect();
        ui.label(
            RichText::new(format!(
                "still above the measurement floor ({}): diagnose again from here to look for a second effect",
                above.join(", ")
            ))
            .color(plots::WARN),
        );
    }
    for p in r.free.iter().filter(|p| p.effect.is_some()) {
        ui.label(format!("{} = {:.4}{}", p.name, p.value, p.std.map_or(String::new(), |s| format!(" ± {:.4} (95 %)", 1.96 * s))));
    }
    for w in &r.warnings {
        ui.label(RichText::new(w).color(plots::WARN));
    }
    let (params, previous, name) = (r.params, added.previous, added.effect);
    ui.horizontal(|ui| {
        if app.params != params {
            if ui.button("Use the fitted parameters").on_hover_text("make them the current parameters again").clicked() {
                app.params = params;
                app.notify(format!("{name} added with the fitted parameters"), false);
            }
        } else {
            ui.label(RichText::new("these are the current parameters").weak());
        }
        if ui.button("Remove it").on_hover_text("go back to the parameters before the effect was added").clicked() {
            app.params = previous;
            app.notify(format!("{name} removed: back to the parameters before"), false);
        }
    });
}

/// The filtered RMS of ay and Td per fit iteration, with the measurement floor when known.
fn rms_plot(ui: &mut egui::Ui, id: &str, its: &[Iteration], floor: Option<&Rms>) {
    let ay: Vec<[f64; 2]> = its.iter().map(|i| [i.iteration as f64, i.rms_lat_acc_g]).collect();
    let td: Vec<[f64; 2]> = its.iter().filter_map(|i| Some([i.iteration as f64, i.rms_torque_nm?])).collect();
    ui.horizontal(|ui| {
        let w = (ui.available_width() / 2.0 - 8.0).max(150.0);
        for (name, axis, pts, colour, floor) in [
            ("ay RMS", "ay RMS (g)", ay, plots::RECORDED, floor.map(|f| f.lat_acc_g)),
            ("Td RMS", "Td RMS (Nm)", td, plots::SIMULATED, floor.and_then(|f| f.torque_nm)),
        ] {
            if pts.is_empty() {
                continue;
            }
            plots::nice_y(Plot::new((id, name)))
                .allow_scroll(false)
                .height(120.0)
                .width(w)
                .x_axis_label("iteration")
                .y_axis_label(axis)
                .include_y(0.0)
                .legend(plots::legend())
                .show(ui, |p| {
                    p.line(line(name, pts.into(), colour));
                    if let Some(v) = floor {
                        p.hline(
                            egui_plot::HLine::new("measurement floor", v).color(plots::FIT).style(egui_plot::LineStyle::dashed_loose()),
                        );
                    }
                });
        }
    });
}
