//! The global study's state and job: its settings, the running [`Task`] and the last result. The
//! view's [`Action`]s are applied here after the frame's drawing.

use crate::analysis::gsa::study::{self, default_factors, GsaError, Method, StudyResult, StudySpec, METRICS};
use crate::model::{Params, P, TABLE5};

use super::super::super::jobs::{Task, Threads};
use super::super::super::workbench::Workbench;

/// The study's settings and last result (kept in the App so they survive switching views).
pub struct State {
    pub parameters: Vec<P>,
    /// Vary every parameter by +- this %; None: Table 5's ranges.
    pub range_pct: Option<f64>,
    pub sobol: bool,
    /// Sobol base samples N, or Morris trajectories r.
    pub samples: usize,
    pub speed_kmh: f64,
    pub cone_distance_m: f64,
    pub seed: u64,
    /// Index into [`METRICS`] of the metric shown.
    pub metric: usize,
    pub(super) task: Option<Task<StudyResult>>,
    pub result: Option<StudyResult>,
    pub error: Option<String>,
}

impl Default for State {
    fn default() -> Self {
        State {
            parameters: TABLE5.to_vec(),
            range_pct: None,
            sobol: true,
            samples: 256,
            speed_kmh: 50.0,
            cone_distance_m: 35.0,
            seed: 1,
            metric: 0,
            task: None,
            result: None,
            error: None,
        }
    }
}

/// What the view asks for; [`apply`] carries it out. The settings are locked while a study runs.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Run the study of the settings around the current parameters.
    Run,
    Cancel,
    /// Sobol indices (true) or Morris screening.
    SetSobol(bool),
    SetSamples(usize),
    /// None: Table 5's ranges; Some: every parameter by ± this %.
    SetRange(Option<f64>),
    SetSpeed(f64),
    SetConeDistance(f64),
    SetParameters(Vec<P>),
    /// Index into [`METRICS`] of the metric shown.
    ShowMetric(usize),
    /// Save the indices chart (its context menu).
    ExportPlot(Box<crate::app::export::ExportRequest>),
}

impl State {
    pub fn running(&self) -> bool {
        self.task.is_some()
    }

    /// True once Cancel was asked for the running study.
    pub fn cancelling(&self) -> bool {
        self.task.as_ref().is_some_and(Task::cancelling)
    }

    pub fn take_finished(&mut self) {
        let Some(out) = self.task.as_ref().and_then(Task::poll) else { return };
        self.task = None;
        match out {
            Ok(r) => {
                self.result = Some(r);
                self.error = None;
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// The study the Run button starts, around `base`.
    pub fn spec(&self, base: &Params) -> StudySpec {
        let method = if self.sobol {
            Method::Sobol { samples: self.samples }
        } else {
            Method::Morris { trajectories: self.samples, levels: 4, candidates: (10 * self.samples).clamp(self.samples, 400) }
        };
        let mut spec = StudySpec::new(base, method, vec![self.speed_kmh], self.seed);
        spec.factors = default_factors(base, &self.parameters, self.range_pct);
        spec.cone_distances_m = vec![self.cone_distance_m];
        spec.bootstrap = 500;
        spec
    }

    /// Carry out `action`; `params` is where a study starts from.
    pub fn apply(&mut self, action: Action, params: &Params, threads: Threads) {
        let idle = !self.running();
        match action {
            Action::Run if idle => {
                let spec = self.spec(params);
                if spec.validate().is_err() {
                    return;
                }
                self.task = Some(Task::spawn("global sensitivity", threads, move |ctx| {
                    study::run(&spec, &|d, t| ctx.progress(d, t), &ctx.cancel).map_err(|e| match e {
                        GsaError::Cancelled => "the study was cancelled; the previous result (if any) is kept".to_string(),
                        e => e.to_string(),
                    })
                }));
                self.error = None;
            }
            Action::Cancel => {
                if let Some(t) = &self.task {
                    t.request_cancel();
                }
            }
            Action::SetSobol(v) if idle => self.sobol = v,
            Action::SetSamples(n) if idle => self.samples = n,
            Action::SetRange(r) if idle => self.range_pct = r,
            Action::SetSpeed(v) if idle => self.speed_kmh = v,
            Action::SetConeDistance(b) if idle => self.cone_distance_m = b,
            Action::SetParameters(p) if idle => self.parameters = p,
            Action::ShowMetric(i) => self.metric = i.min(METRICS.len() - 1),
            _ => {}
        }
    }
}

/// Carry out what the view asked for.
pub fn apply(state: &mut State, wb: &mut Workbench, action: Action) {
    if action == Action::Run && wb.sim.invalid.is_some() {
        return;
    }
    if let Action::ExportPlot(req) = action {
        return wb.request_export(*req);
    }
    let threads = wb.threads();
    state.apply(action, &wb.params, threads);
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

    #[test]
    fn run_starts_the_study_cancel_sets_its_flag_and_the_settings_are_locked() {
        let mut s = State { samples: 8, parameters: vec![P::Mass, P::PinionRadius], ..State::default() };
        s.apply(Action::Run, &Params::nominal(), test_threads::idle());
        assert!(s.running(), "Run starts the task");
        s.apply(Action::SetSamples(4096), &Params::nominal(), test_threads::idle());
        assert_eq!(s.samples, 8, "settings are locked while the study runs");
        s.apply(Action::ShowMetric(usize::MAX), &Params::nominal(), test_threads::idle());
        assert_eq!(s.metric, METRICS.len() - 1, "the shown metric can change and stays in range");
        s.apply(Action::Cancel, &Params::nominal(), test_threads::idle());
        assert!(s.cancelling(), "Cancel sets the task's flag");
    }

    #[test]
    fn an_invalid_study_is_not_started() {
        let mut s = State { parameters: Vec::new(), ..State::default() };
        assert!(s.spec(&Params::nominal()).validate().is_err(), "no parameter is no study");
        s.apply(Action::Run, &Params::nominal(), test_threads::idle());
        assert!(!s.running());
    }

    #[test]
    fn settings_change_when_idle_and_a_refused_thread_is_an_error() {
        let mut s = State::default();
        s.apply(Action::SetSobol(false), &Params::nominal(), test_threads::idle());
        s.apply(Action::SetRange(Some(20.0)), &Params::nominal(), test_threads::idle());
        s.apply(Action::SetParameters(vec![P::Mass, P::PinionRadius]), &Params::nominal(), test_threads::idle());
        s.apply(Action::SetSamples(6), &Params::nominal(), test_threads::idle());
        assert!(matches!(s.spec(&Params::nominal()).method, Method::Morris { trajectories: 6, .. }));
        assert_eq!((s.range_pct, s.parameters.len()), (Some(20.0), 2));
        s.apply(Action::Run, &Params::nominal(), test_threads::refusing());
        s.take_finished();
        assert!(!s.running());
        assert!(s.error.as_deref().is_some_and(|e| e.contains("refused")), "{:?}", s.error);
    }
}
