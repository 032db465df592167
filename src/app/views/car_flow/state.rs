//! The car flow's state and jobs: the fit with validation runs as a `jobs::Task` on the active
//! car's visible runs; the validation of the window's current parameters (after an effect was
//! added, or an edit) is recomputed as a second, cheap task whenever they change.

use std::sync::atomic::AtomicBool;

use std::sync::Arc;

use crate::analysis::events::{find_events, DriveEvents, Thresholds};
use crate::analysis::fit::validate::{fit_with_holdout, validate, HoldoutFit, Validation};
use crate::analysis::fit::{simulate, FitData, FitStatus, Rms, FIT_MAX_DT};
use crate::data::Recording;
use crate::model::{Params, SteeringMode};

use super::super::super::jobs::Task;
use super::super::super::workbench::Workbench;

/// The held-out share the flow starts with, % (the README's RAV4 figures hold out half).
pub const DEFAULT_HOLDOUT_PCT: f64 = 30.0;

/// One unseen part as the flow plots it: recorded against the fitted model, 2 Hz filtered.
#[derive(Clone, Debug)]
pub struct UnseenPart {
    pub source: String,
    pub t: Vec<f64>,
    /// g; None without an accelerometer.
    pub lat_acc_recorded: Option<Vec<f64>>,
    pub lat_acc_model: Vec<f64>,
    /// deg/s; None without a gyro.
    pub yaw_rate_recorded: Option<Vec<f64>>,
    pub yaw_rate_model: Vec<f64>,
}

/// A finished fit with its validation.
pub struct Fitted {
    pub car: String,
    /// Shared with each re-validation's job (its split's prepared runs are not copied).
    pub fit: Arc<HoldoutFit>,
    pub pct: f64,
    /// The window's parameters before the fit ("Use the fitted car" is one undo step).
    pub start: Params,
    pub unseen: Vec<UnseenPart>,
}

/// Training and validation errors of one parameter set.
#[derive(Clone, Copy, Debug)]
pub struct Errors {
    pub params: Params,
    pub validation: Validation,
}

/// What the view asks for; [`apply`] carries it out.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    SetHoldout(f64),
    /// Fit the active car's visible runs on the default path and validate on the held-out part.
    Fit(String),
    Cancel,
    /// Take the fitted parameters into the window.
    UseFitted,
}

pub struct State {
    pub holdout_pct: f64,
    pub(super) task: Option<Task<Fitted>>,
    pub fitted: Option<Fitted>,
    pub error: Option<String>,
    /// The errors of the window's current parameters on the fit's split, when they differ from the
    /// fitted ones (an effect added in "What is missing?", a hand edit).
    pub current: Option<Errors>,
    check: Option<(Params, Task<Validation>)>,
    /// The manoeuvres of the selected run (source, result), found off the UI thread: a long drive
    /// takes seconds.
    pub events: Option<(String, Result<DriveEvents, String>)>,
    events_task: Option<(String, Task<DriveEvents>)>,
}

impl Default for State {
    fn default() -> Self {
        State {
            holdout_pct: DEFAULT_HOLDOUT_PCT,
            task: None,
            fitted: None,
            error: None,
            current: None,
            check: None,
            events: None,
            events_task: None,
        }
    }
}

impl State {
    pub fn running(&self) -> bool {
        self.task.is_some() || self.check.is_some() || self.events_task.is_some()
    }

    /// The held-out share, kept where each part of a split stays a part (5-95 %); a value that is
    /// not a number leaves it as it was.
    pub fn set_holdout(&mut self, pct: f64) {
        if pct.is_finite() {
            self.holdout_pct = pct.clamp(5.0, 95.0);
        }
    }

    pub fn fitting(&self) -> bool {
        self.task.is_some()
    }

    /// Progress of the running fit: iterations done of the limit.
    pub fn progress(&self) -> Option<(usize, usize)> {
        self.task.as_ref().map(|t| (t.done.load(std::sync::atomic::Ordering::Relaxed), t.total.load(std::sync::atomic::Ordering::Relaxed)))
    }

    /// Collect finished work; with the window's parameters, start checking them on the split when
    /// they are neither the fitted ones nor the ones last checked.
    pub fn refresh(&mut self, params: &Params, selected: Option<&Arc<Recording>>, threads: super::super::super::jobs::Threads) {
        if let Some(out) = self.events_task.as_ref().and_then(|(_, t)| t.poll()) {
            let (src, _) = self.events_task.take().expect("polled");
            self.events = Some((src, out));
        }
        if let Some(rec) = selected {
            let known = self.events.as_ref().is_some_and(|(s, _)| *s == rec.source)
                || self.events_task.as_ref().is_some_and(|(s, _)| *s == rec.source);
            if !known {
                let work = rec.clone();
                let task = Task::spawn("manoeuvres", threads.clone(), move |_| find_events(&work, &Thresholds::default()));
                self.events_task = Some((rec.source.clone(), task));
            }
        }
        if let Some(out) = self.task.as_ref().and_then(Task::poll) {
            self.task = None;
            match out {
                Ok(f) => {
                    self.fitted = Some(f);
                    self.current = None;
                    self.error = None;
                }
                Err(e) => self.error = Some(e),
            }
        }
        if let Some((p, out)) = self.check.as_ref().and_then(|(p, t)| Some((*p, t.poll()?))) {
            self.check = None;
            match out {
                Ok(v) => self.current = Some(Errors { params: p, validation: v }),
                Err(e) => self.error = Some(e),
            }
        }
        let Some(f) = &self.fitted else { return };
        // The start is what the fit improved on, not a change to compare.
        // One check at a time: while a slider is dragged the next starts when the last is done,
        // with the parameters of that moment.
        let stale = *params != f.fit.result.params && *params != f.start && self.current.as_ref().is_none_or(|c| c.params != *params);
        if stale && self.task.is_none() && self.check.is_none() {
            let (fit, p) = (f.fit.clone(), *params);
            let task =
                Task::spawn("validation", threads, move |_| validate(&fit.train, &fit.valid, &p, FIT_MAX_DT).map_err(|e| e.to_string()));
            self.check = Some((p, task));
        }
        if *params == f.fit.result.params || *params == f.start {
            self.current = None;
        }
    }
}

/// Carry out what the view asked for.
pub fn apply(state: &mut State, wb: &mut Workbench, action: Action) {
    match action {
        Action::SetHoldout(p) => state.set_holdout(p),
        Action::Fit(car) => start_fit(state, wb, &car),
        Action::Cancel => {
            if let Some(t) = &state.task {
                t.request_cancel();
            }
        }
        Action::UseFitted => {
            if let Some(f) = &state.fitted {
                let p = f.fit.result.params;
                // The window's history takes it as one step (Undo goes back).
                wb.params = p;
                let runs: Vec<String> = wb.runs.visible_of(&f.car).map(|r| r.path.display().to_string()).collect();
                wb.fit_origin = Some(crate::app::presets::FitOrigin { record: f.fit.provenance(&runs), params: p });
                wb.notify("the fitted car is now the window's parameters (Undo goes back)".to_string(), false);
            }
        }
    }
}

fn start_fit(state: &mut State, wb: &mut Workbench, car: &str) {
    let recs: Vec<Recording> = wb.runs.visible_of(car).map(|r| (*r.rec).clone()).collect();
    let (start, given, pct, car) = (wb.params, wb.base.preset.given(), state.holdout_pct, car.to_string());
    state.error = None;
    state.task = Some(Task::spawn("fit with validation", wb.threads(), move |ctx| {
        let mut obs =
            |it: &crate::analysis::fit::Iteration| ctx.progress(it.iteration, crate::analysis::fit::FitConfig::default().max_iterations);
        let fit = fit_with_holdout(&recs, &start, &given, pct, &mut obs, &ctx.cancel).map_err(|e| e.to_string())?;
        if fit.result.status == FitStatus::Cancelled {
            return Err("the fit was cancelled; the parameters are unchanged".into());
        }
        let unseen = unseen_parts(&fit.valid, &fit.result.params, &ctx.cancel)?;
        Ok(Fitted { car, fit: Arc::new(fit), pct, start, unseen })
    }));
}

/// The held-out parts replayed with the fitted car, filtered as the RMS errors are.
fn unseen_parts(valid: &FitData, params: &Params, _cancel: &AtomicBool) -> Result<Vec<UnseenPart>, String> {
    let sim = simulate(valid, params, SteeringMode::Compliant, FIT_MAX_DT).map_err(|e| e.to_string())?;
    let smooth = |x: &[f64], fs: f64, k: f64| -> Vec<f64> {
        let f = crate::signal::lowpass_zero_phase(x, fs, crate::metrics::METRIC_FILTER_HZ).unwrap_or_else(|_| x.to_vec());
        f.into_iter().map(|v| v * k).collect()
    };
    let (g, deg) = (1.0 / crate::model::G, 180.0 / std::f64::consts::PI);
    Ok(valid
        .runs
        .iter()
        .enumerate()
        .map(|(k, run)| {
            let fs = run.sample_rate_hz;
            UnseenPart {
                source: run.source.clone(),
                t: run.input.t_recorded.clone(),
                lat_acc_recorded: run.lat_acc.as_deref().map(|a| smooth(a, fs, g)),
                lat_acc_model: smooth(&sim.lat_acc[k], fs, g),
                yaw_rate_recorded: run.yaw_rate.as_deref().map(|r| smooth(r, fs, deg)),
                yaw_rate_model: smooth(&sim.yaw_rate[k], fs, deg),
            }
        })
        .collect())
}

/// "-34 %": the change from `a` to `b`.
pub fn change(a: Option<f64>, b: Option<f64>) -> String {
    match (a, b) {
        (Some(a), Some(b)) if a > 0.0 => format!("{:+.0} %", 100.0 * (b - a) / a),
        _ => "—".into(),
    }
}

/// The signals an `Rms` compares, for the flow's table: (label, value, decimals).
pub fn rows(r: &Rms) -> [(&'static str, Option<f64>, usize); 3] {
    [("ay (g)", r.lat_acc_g, 4), ("Td (Nm)", r.torque_nm, 3), ("yaw rate (deg/s)", r.yaw_rate_dps, 3)]
}

impl super::super::Flow for State {
    /// The finished fit, and the manoeuvres of the selected run found once per run.
    fn poll(&mut self, wb: &mut Workbench) {
        let selected = wb.selected_run().map(|r| r.rec.clone());
        self.refresh(&wb.params, selected.as_ref(), wb.threads());
    }

    fn running(&self) -> bool {
        State::running(self)
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::super::jobs::test_threads;
    use super::*;

    fn rec(source: &str) -> Arc<Recording> {
        Arc::new(Recording::new(source))
    }

    #[test]
    fn the_manoeuvres_of_a_run_are_found_once_and_a_refusal_is_shown_as_its_error() {
        let mut s = State::default();
        let p = Params::nominal();
        s.refresh(&p, Some(&rec("a.csv")), test_threads::refusing());
        assert!(s.running(), "the search starts with the selected run");
        // The refused job finishes at once with the refusal as its result; the same run is not
        // searched again.
        s.refresh(&p, Some(&rec("a.csv")), test_threads::idle());
        assert!(!s.running());
        let (src, res) = s.events.as_ref().expect("the refused search ended");
        assert_eq!(src, "a.csv");
        assert!(res.as_ref().is_err_and(|e| e.contains("refused")), "{res:?}");
        // Another run is searched; nothing without a selection.
        s.refresh(&p, Some(&rec("b.csv")), test_threads::idle());
        assert!(s.running());
        let mut idle = State::default();
        idle.refresh(&p, None, test_threads::idle());
        assert!(!idle.running());
    }

    #[test]
    fn the_hold_out_stays_within_what_a_split_can_leave_and_no_fit_means_no_check() {
        let mut s = State::default();
        assert_eq!(s.holdout_pct, DEFAULT_HOLDOUT_PCT);
        for (asked, kept) in [(0.0, 5.0), (50.0, 50.0), (f64::NAN, 50.0), (120.0, 95.0)] {
            s.set_holdout(asked);
            assert_eq!(s.holdout_pct, kept, "asked {asked}");
        }
        // Without a fit there is nothing to validate the window's parameters against.
        s.refresh(&Params::nominal().with(crate::model::P::Mass, 1500.0), None, test_threads::idle());
        assert!(s.current.is_none() && !s.running());
        assert_eq!(change(Some(0.02), Some(0.01)), "-50 %");
        assert_eq!(change(None, Some(0.01)), "—");
    }
}
