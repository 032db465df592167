//! The diagnose flow's state and jobs: the diagnosis and the effect fit run as `jobs::Task`s, their
//! progress is kept here for the view to draw, and the view's [`Action`]s are applied here.

use std::sync::{Arc, Mutex};

use crate::analysis::diagnose::{diagnose, DiagnoseConfig, Diagnosis, Progress};
use crate::analysis::fit::{fit, FitConfig, FitData, FitResult, FitStatus, Iteration, Rms};
use crate::analysis::gap::{DiagnosisGap, Traces, WithEffect};
use crate::analysis::residual::ResidualReport;
use crate::data::Recording;
use crate::model::{EffectDef, Params};

use super::super::super::jobs::Task;
use super::super::super::workbench::Workbench;

/// A finished diagnosis with what the view draws beside it, per run.
pub struct Found {
    pub data: Arc<FitData>,
    pub diagnosis: Diagnosis,
    pub gap: DiagnosisGap,
}

/// A finished "add the effect" fit.
pub struct Added {
    pub effect: &'static str,
    pub result: FitResult,
    /// The residual with the effect, for the before/after bars by phase and speed.
    pub residual: ResidualReport,
    /// The model with the effect, per run.
    pub traces: Vec<Traces>,
    /// The measurement floor of the model with the effect.
    pub floor: Rms,
    /// The window's parameters before the effect was applied ("Remove it" restores them).
    pub previous: Params,
}

/// Where a running diagnosis is: the base fit first, then the refits of the candidates the
/// screening kept (the others are only scored linearised and are not counted).
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Phase {
    #[default]
    Preparing,
    BaseFit {
        iteration: usize,
    },
    Screened {
        candidates: usize,
        refits: usize,
    },
    Candidate {
        effect: &'static str,
        k: usize,
        n: usize,
    },
    Drawing,
}

/// A running diagnosis as the view shows it.
#[derive(Clone, Debug, Default)]
pub struct DiagnoseProgress {
    pub phase: Phase,
    /// The base fit's iterations so far (its RMS is drawn falling).
    pub baseline: Vec<Iteration>,
    /// Refits the screening kept, once known.
    refits: usize,
    /// Refits started so far.
    started: usize,
}

impl DiagnoseProgress {
    /// Follow the library's progress report.
    pub fn on(&mut self, p: Progress) {
        match p {
            Progress::Baseline(it) => {
                self.phase = Phase::BaseFit { iteration: it.iteration };
                self.baseline.push(it);
            }
            Progress::Screened { candidates, refits } => {
                self.refits = refits;
                self.phase = Phase::Screened { candidates, refits };
            }
            Progress::CandidateStarted { effect, .. } => {
                self.started += 1;
                self.phase = Phase::Candidate { effect, k: self.started, n: self.refits.max(self.started) };
            }
            Progress::CandidateIteration { .. } | Progress::CandidateDone { .. } => {}
        }
    }

    pub fn drawing(&mut self) {
        self.phase = Phase::Drawing;
    }

    /// The progress bar: fraction done and its text.
    pub fn bar(&self) -> (f32, String) {
        match &self.phase {
            Phase::Preparing => (0.0, "base fit (preparing the recordings)".into()),
            Phase::BaseFit { iteration } => (0.0, format!("base fit, iteration {iteration}")),
            Phase::Screened { refits, .. } => (0.0, format!("candidate 0 of {refits}")),
            Phase::Candidate { k, n, .. } => ((*k - 1) as f32 / (*n).max(1) as f32, format!("candidate {k} of {n}")),
            Phase::Drawing => (1.0, "drawing".into()),
        }
    }

    /// The sentence beside the bar.
    pub fn stage(&self) -> String {
        match &self.phase {
            Phase::Preparing => "preparing the recordings".into(),
            Phase::BaseFit { .. } => "fitting the base model".into(),
            Phase::Screened { candidates, refits } => format!("{candidates} candidate effects scored; refitting the best {refits}"),
            Phase::Candidate { effect, .. } => format!("fitting {effect}"),
            Phase::Drawing => "drawing the signatures".into(),
        }
    }
}

/// What the running effect fit has shown so far.
#[derive(Default)]
pub(super) struct LiveFit {
    pub iterations: Vec<Iteration>,
    /// Run the worker redraws at each iteration (the view's run picker sets it).
    pub run: usize,
    pub traces: Option<(usize, Traces)>,
}

/// What the view asks for; [`apply`] carries it out.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Diagnose the car's visible runs from the current parameters.
    Diagnose(String),
    CancelDiagnosis,
    /// Add the named effect to the fitted base model and fit it.
    AddEffect(&'static str),
    CancelFit,
    /// Show a candidate's physics and signature.
    Show(&'static str),
    /// Draw another run.
    PickRun(usize),
    UseFitted,
    RemoveEffect,
    /// A plot's export (SVG, PNG, CSV) from its context menu.
    ExportPlot(Box<crate::app::export::ExportRequest>),
}

#[derive(Default)]
pub struct State {
    pub car: Option<String>,
    pub(super) task: Option<Task<Found>>,
    pub found: Option<Found>,
    pub error: Option<String>,
    pub(super) live: Arc<Mutex<DiagnoseProgress>>,
    pub(super) fit_task: Option<(&'static str, Params, Task<Added>)>,
    pub(super) fit_live: Arc<Mutex<LiveFit>>,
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

    /// An "add the effect" fit is running.
    pub fn fitting(&self) -> bool {
        self.fit_task.is_some()
    }

    /// The running diagnosis's progress (a copy: the worker keeps writing).
    pub fn progress(&self) -> Option<DiagnoseProgress> {
        self.task.as_ref()?;
        self.live.lock().ok().map(|g| g.clone())
    }

    /// The running fit's model on run `k` at its latest iteration.
    pub(super) fn live_traces(&self, k: usize) -> Option<Traces> {
        self.fit_task.as_ref()?;
        self.fit_live.lock().ok()?.traces.clone().filter(|(r, _)| *r == k).map(|t| t.1)
    }

    pub(super) fn fit_iterations(&self) -> Vec<Iteration> {
        self.fit_live.lock().map(|g| g.iterations.clone()).unwrap_or_default()
    }

    /// Collect finished work; returns a finished effect fit's name, the parameters it started from
    /// and its fitted parameters. The window applies them at once (one undo step) so every view
    /// shows the closed gap, unless the user changed the parameters while it ran.
    pub fn take_finished(&mut self) -> Option<(&'static str, Params, Params)> {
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

/// Carry out what the view asked for.
pub fn apply(state: &mut State, wb: &mut Workbench, action: Action) {
    match action {
        Action::Diagnose(car) => start_diagnosis(state, wb, &car),
        Action::CancelDiagnosis => {
            if let Some(t) = &state.task {
                t.request_cancel();
            }
        }
        Action::AddEffect(name) => start_fit(state, wb, name),
        Action::CancelFit => {
            if let Some((_, _, t)) = &state.fit_task {
                t.request_cancel();
            }
        }
        Action::Show(name) => state.shown = Some(name),
        Action::PickRun(k) => {
            let n = state.found.as_ref().map_or(0, |f| f.data.runs.len());
            state.run = k.min(n.saturating_sub(1));
            if let Ok(mut g) = state.fit_live.lock() {
                g.run = state.run;
            }
        }
        Action::UseFitted => {
            if let Some(a) = &state.added {
                let (params, name) = (a.result.params, a.effect);
                wb.params = params;
                wb.notify(format!("{name} added with the fitted parameters"), false);
            }
        }
        Action::ExportPlot(req) => wb.request_export(*req),
        Action::RemoveEffect => {
            if let Some(a) = &state.added {
                let (previous, name) = (a.previous, a.effect);
                wb.params = previous;
                wb.notify(format!("{name} removed: back to the parameters before"), false);
            }
        }
    }
}

/// Fit the current parameters to the car's visible runs, then try every candidate effect.
fn start_diagnosis(state: &mut State, wb: &mut Workbench, car: &str) {
    // Copied once, on the click: the worker owns them while the user may unload runs.
    let recs: Vec<Recording> = wb.runs.visible_of(car).map(|r| (*r.rec).clone()).collect();
    let params = wb.params;
    // The default base fit, as on the command line: what the preset gives stays (its provenance).
    let cfg = DiagnoseConfig {
        fit: FitConfig { free: Vec::new(), ..FitConfig::default() },
        given: Some(wb.base.preset.given()),
        ..DiagnoseConfig::default()
    };
    let live = Arc::new(Mutex::new(DiagnoseProgress::default()));
    let start_on = wb.selected_run().filter(|r| r.car() == car).map(|r| r.rec.source.clone());
    *state = State { car: Some(car.to_string()), live: live.clone(), start_on, ..Default::default() };
    state.task = Some(Task::spawn("diagnosis", wb.threads(), move |ctx| {
        let data = Arc::new(FitData::new(&recs).map_err(|e| e.to_string())?);
        let mut on = |p: Progress| {
            if let Ok(mut g) = live.lock() {
                g.on(p);
            }
            ctx.wake();
        };
        let d = diagnose(&data, &params, &cfg, &mut on, &ctx.cancel).map_err(|e| e.to_string())?;
        if let Ok(mut g) = live.lock() {
            g.drawing();
        }
        // The road the diagnosis estimated is part of the data every later fit replays on.
        let data = Arc::new(crate::analysis::road::with_bank(&data, &d.road));
        let gap = DiagnosisGap::of(&data, &d)?;
        Ok(Found { data, diagnosis: d, gap })
    }));
}

/// Switch the effect on at its typical size in the fitted base model and fit it; the observer
/// replays the picked run with each iteration's parameters for the live redraw.
fn start_fit(state: &mut State, wb: &mut Workbench, name: &'static str) {
    let (Some(effect), Some(f)) = (EffectDef::by_name(name), &state.found) else { return };
    let start: Params = f.diagnosis.start_with(effect);
    let data = f.data.clone();
    let cfg = f.diagnosis.config_with(effect);
    let live = Arc::new(Mutex::new(LiveFit { run: state.run, ..Default::default() }));
    state.fit_live = live.clone();
    state.added = None;
    state.error = None;
    let previous = wb.params;
    let task = Task::spawn("effect fit", wb.threads(), move |ctx| {
        let mut obs = |it: &Iteration| {
            let run = live.lock().map(|mut g| {
                g.iterations.push(it.clone());
                g.run
            });
            // One replay of the picked run, a few ms against the iteration's tenth of a second.
            if let Some((k, tr)) = run.ok().and_then(|k| Some((k, Traces::replay(&data, k, &it.params)?))) {
                if let Ok(mut g) = live.lock() {
                    g.traces = Some((k, tr));
                }
            }
            ctx.progress(it.iteration, cfg.max_iterations);
        };
        let result = fit(&data, &start, &cfg, &mut obs, &ctx.cancel).map_err(|e| e.to_string())?;
        // A cancelled fit stops with half-fitted parameters: nothing to apply.
        if result.status == FitStatus::Cancelled {
            return Err(format!("the fit of {name} was cancelled; the parameters are unchanged"));
        }
        let w = WithEffect::of(&data, &result)?;
        Ok(Added { effect: name, result, residual: w.residual, traces: w.traces, floor: w.floor, previous })
    });
    state.fit_task = Some((name, previous, task));
}

impl super::super::Flow for State {
    /// A finished effect fit goes into the window's parameters as one undo step, unless the user
    /// edited them while it ran (theirs stay; "Use the fitted parameters" takes the fit).
    fn poll(&mut self, wb: &mut Workbench) {
        let Some((effect, previous, fitted)) = self.take_finished() else { return };
        if wb.params == previous {
            // One undo step: Undo (or the view's "Remove it") takes the effect out again.
            wb.params = fitted;
            wb.notify(
                format!("{effect} added with its fitted parameters: every view now shows the model with it (Undo removes it)"),
                false,
            );
        } else {
            wb.notify(
                format!(
                    "{effect} fitted; the parameters were edited meanwhile, so they are kept (\"Use the fitted parameters\" takes the fit)"
                ),
                false,
            );
        }
    }

    fn running(&self) -> bool {
        State::running(self)
    }
}
