//! The tuning session's state and jobs: the steps so far, the proposal and the user's edits of it,
//! the running [`Task`] (a new session or the next step). The view's [`Action`]s are applied here
//! after the frame's drawing.

use std::path::Path;

use crate::analysis::tune::{propose, runs_for_step, start_session, take_step, CarRun, Change, Control, Proposal, TuningStep, CANCELLED};
use crate::model::{Params, P};
use crate::preset::Preset;
use crate::sim::SimConfig;

use super::super::super::dialogs::Purpose;
use super::super::super::jobs::{Task, Threads};
use super::super::super::workbench::Workbench;

/// A finished step and the proposal for the one after it.
type Outcome = (TuningStep, Result<Proposal, String>);

/// One proposed change as the user edits it.
#[derive(Clone, Debug, PartialEq)]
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
    pub(super) task: Option<Task<Outcome>>,
    pub error: Option<String>,
    /// Step whose parameters "Use this step" and "Export step as preset" take.
    pub chosen: usize,
    /// Step a pending "Export step as preset" dialog is for.
    pub exporting: Option<usize>,
    /// Car of a new session being started: the old history stays until it succeeds.
    starting: Option<String>,
}

/// What the view asks for; [`apply`] carries it out.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Compare the current parameters with the car's visible runs (Sim nominal) and propose.
    Start(String),
    Cancel,
    /// Simulate the accepted changes as the next step.
    TakeStep,
    /// The step whose parameters the buttons below the history take.
    Choose(usize),
    /// Make the chosen step's parameters the current ones.
    UseChosen,
    /// Ask for the file the chosen step is saved to as a preset.
    ExportChosen,
    /// Change `k` of the proposal as edited (ticked, percentage).
    Edit(usize, Edit),
    RejectAll,
    /// A change of the user's own, at 0 %.
    AddChange(P),
    /// A plot's export (SVG, PNG, CSV) from its context menu.
    ExportPlot(Box<crate::app::export::ExportRequest>),
}

impl State {
    pub fn running(&self) -> bool {
        self.task.is_some()
    }

    /// True once Cancel was asked for the running job.
    pub fn cancelling(&self) -> bool {
        self.task.as_ref().is_some_and(Task::cancelling)
    }

    pub fn take_finished(&mut self) {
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

    /// Start a session against `car` from `params` (off the UI thread).
    pub fn start(&mut self, car: &str, params: &Params, car_runs: Vec<CarRun>, threads: Threads) {
        if self.running() || car_runs.is_empty() {
            return;
        }
        let params = *params;
        self.starting = Some(car.to_string());
        self.error = None;
        self.task = Some(Task::spawn("tuning session", threads, move |ctx| {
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

    /// Simulate the accepted changes from the last step (off the UI thread).
    pub fn take_step(&mut self, threads: Threads) {
        if self.running() {
            return;
        }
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

    /// The actions that concern this state alone (Start, UseChosen and ExportChosen need the workbench).
    pub fn apply(&mut self, action: Action, threads: Threads) {
        match action {
            Action::Cancel => {
                if let Some(t) = &self.task {
                    t.request_cancel();
                }
            }
            Action::TakeStep => self.take_step(threads),
            Action::Choose(k) => self.chosen = k.min(self.steps.len().saturating_sub(1)),
            Action::Edit(k, e) => {
                if let Some(slot) = self.edits.get_mut(k) {
                    *slot = e;
                }
            }
            Action::RejectAll => self.edits.iter_mut().for_each(|e| e.accepted = false),
            Action::AddChange(p) => {
                if self.edits.iter().all(|e| e.change.id != p) {
                    let reason = "added by hand".to_string();
                    self.edits.push(Edit { accepted: true, change: Change { parameter: p.name(), id: p, pct: 0.0, reason } });
                }
            }
            Action::Start(_) | Action::UseChosen | Action::ExportChosen | Action::ExportPlot(_) => {}
        }
    }
}

/// Carry out what the view asked for.
pub fn apply(state: &mut State, wb: &mut Workbench, action: Action) {
    match action {
        Action::Start(car) => {
            if wb.sim.invalid.is_some() {
                return;
            }
            let car_runs: Vec<CarRun> = wb.runs.visible_of(&car).filter_map(|r| r.car_run.clone()).collect();
            let threads = wb.threads();
            state.start(&car, &wb.params, car_runs, threads);
        }
        Action::UseChosen => {
            let Some(step) = state.steps.get(state.chosen) else { return };
            let (name, params) = (step.name.clone(), step.params);
            // The history commits the change at the end of the frame: one undo step.
            wb.params = params;
            wb.notify(format!("parameters of {name} in use"), false);
        }
        Action::ExportChosen => {
            let Some(step) = state.steps.get(state.chosen) else { return };
            let car = state.car.clone().unwrap_or_else(|| "car".into());
            let file = format!("{car}-{}.json", step.name.to_lowercase().replace(' ', "-"));
            state.exporting = Some(state.chosen);
            wb.dialogs.request(Purpose::ExportStepPreset, &file);
        }
        Action::ExportPlot(req) => wb.request_export(*req),
        a => {
            let threads = wb.threads();
            state.apply(a, threads);
        }
    }
}

/// Write the step chosen when "Export step as preset" was clicked to `path`.
pub fn export_step(state: &mut State, wb: &mut Workbench, path: &Path) {
    let Some(step) = state.exporting.take().and_then(|k| state.steps.get(k)) else {
        wb.notify("the tuning step to export is gone (a new session was started)", true);
        return;
    };
    let desc = format!("{} of a tuning session against {}", step.name, state.car.as_deref().unwrap_or("the loaded car"));
    let preset_name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| step.name.clone());
    let (name, result) = (step.name.clone(), Preset::new(&preset_name, &desc, step.params).save(path));
    match result {
        Ok(()) => wb.notify(format!("{name} saved as {}", path.display()), false),
        Err(e) => wb.notify(format!("cannot save {}: {e}", path.display()), true),
    }
}

impl super::super::Flow for State {
    fn poll(&mut self, _wb: &mut Workbench) {
        self.take_finished();
    }

    fn running(&self) -> bool {
        State::running(self)
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::super::jobs::test_threads;
    use super::*;

    fn edit(p: P, pct: f64, accepted: bool) -> Edit {
        Edit { accepted, change: Change { parameter: p.name(), id: p, pct, reason: String::new() } }
    }

    #[test]
    fn without_a_step_apply_starts_nothing_and_a_session_needs_runs() {
        let mut s = State { edits: vec![edit(P::Mass, 5.0, true)], ..State::default() };
        s.apply(Action::TakeStep, test_threads::idle());
        assert!(!s.running(), "no step to start from");
        s.start("car", &Params::nominal(), Vec::new(), test_threads::idle());
        assert!(!s.running(), "a session without runs is not started");
    }

    #[test]
    fn edits_reject_all_and_add_change() {
        let mut s = State { edits: vec![edit(P::Mass, 5.0, true), edit(P::PinionRadius, -3.0, true)], ..State::default() };
        s.apply(Action::Edit(1, edit(P::PinionRadius, -7.5, false)), test_threads::idle());
        assert_eq!(s.edits[1], edit(P::PinionRadius, -7.5, false));
        s.apply(Action::RejectAll, test_threads::idle());
        assert!(s.edits.iter().all(|e| !e.accepted));
        s.apply(Action::AddChange(P::Mass), test_threads::idle());
        assert_eq!(s.edits.len(), 2, "a parameter already in the list is not added twice");
        let q = crate::analysis::tune::tunable().into_iter().find(|q| s.edits.iter().all(|e| e.change.id != *q)).expect("a free one");
        s.apply(Action::AddChange(q), test_threads::idle());
        assert_eq!(s.edits.last().map(|e| (e.accepted, e.change.id, e.change.pct)), Some((true, q, 0.0)));
    }

    fn one_step() -> TuningStep {
        use crate::analysis::tune::{Comparison, RmsErrors};
        let rms = RmsErrors { steering_sensitivity: 0.1, torque_gradient: Default::default(), lat_acc_range: 0.1 };
        let comparison = Comparison { runs: Vec::new(), rms: rms.clone() };
        TuningStep {
            name: "Sim nominal".into(),
            params: Params::nominal(),
            changes: Default::default(),
            rms,
            reasons: Vec::new(),
            comparison,
        }
    }

    #[test]
    fn nothing_ticked_is_refused_with_a_sentence() {
        let mut s =
            State { steps: vec![one_step()], edits: vec![edit(P::Mass, 5.0, false), edit(P::PinionRadius, 0.0, true)], ..State::default() };
        s.apply(Action::TakeStep, test_threads::idle());
        assert!(!s.running(), "an unticked change and a 0 % one are no step");
        assert!(s.error.as_deref().is_some_and(|e| e.contains("no change is accepted")), "{:?}", s.error);
    }

    #[test]
    fn apply_starts_the_step_and_cancel_sets_its_flag() {
        let mut s = State { steps: vec![one_step()], edits: vec![edit(P::Mass, 5.0, true)], ..State::default() };
        s.apply(Action::TakeStep, test_threads::idle());
        assert!(s.running(), "Apply starts the step's task");
        assert!(!s.cancelling());
        s.apply(Action::Cancel, test_threads::idle());
        assert!(s.cancelling(), "Cancel sets the task's flag");
        s.apply(Action::Choose(7), test_threads::idle());
        assert_eq!(s.chosen, 0, "the choice stays within the history");
    }
}
