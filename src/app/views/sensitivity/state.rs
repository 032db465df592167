//! The sweep's state and job: what the next sweep runs, the running [`Task`], the last table and
//! what the heatmap shows. The view's [`Action`]s are applied here after the frame's drawing.

use std::path::Path;

use crate::analysis::sensitivity::{run_sweep, SensitivityTable, SweepConfig, SweepError};
use crate::model::{Params, P};

use super::super::super::dialogs::Purpose;
use super::super::super::jobs::{Task, Threads};
use super::super::super::workbench::Workbench;
use super::Metric;

/// The sweep's state (kept in the App so it survives switching views).
pub struct State {
    /// What the next sweep runs (the paper's grid; tests use a smaller one).
    pub config: SweepConfig,
    pub(super) task: Option<Task<SensitivityTable>>,
    pub table: Option<SensitivityTable>,
    pub error: Option<String>,
    pub metric: Metric,
    pub speed_kmh: f64,
    pub cone_distance_m: f64,
    /// Parameter whose Fig. 10 curves are drawn.
    pub selected: Option<P>,
}

impl Default for State {
    fn default() -> Self {
        State {
            config: SweepConfig::default(),
            task: None,
            table: None,
            error: None,
            metric: Metric::Sensitivity,
            speed_kmh: 50.0,
            cone_distance_m: 35.0,
            selected: None,
        }
    }
}

/// What the view asks for; [`apply`] carries it out.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Run the sweep of `config` from the current parameters.
    RunSweep,
    Cancel,
    /// Ask for the file the last table is written to.
    ExportCsv,
    /// The grid as edited (speeds, cone distances, parameters).
    SetConfig(SweepConfig),
    SetMetric(Metric),
    SetSpeed(f64),
    SetConeDistance(f64),
    /// Parameter whose curves are drawn (None: none).
    Select(Option<P>),
    /// A plot's export (SVG, PNG, CSV) from its context menu.
    ExportPlot(Box<crate::app::export::ExportRequest>),
}

impl State {
    pub fn running(&self) -> bool {
        self.task.is_some()
    }

    /// True once Cancel was asked for the running sweep.
    pub fn cancelling(&self) -> bool {
        self.task.as_ref().is_some_and(Task::cancelling)
    }

    /// Take the finished sweep's result (called every frame from the App's poll).
    pub fn take_finished(&mut self) {
        let Some(out) = self.task.as_ref().and_then(Task::poll) else { return };
        self.task = None;
        match out {
            Ok(t) => {
                // Keep the chosen speed and cone distance if the new grid has them.
                let speeds: Vec<f64> = t.nominal.iter().map(|r| r.speed_kmh).collect();
                let cones: Vec<f64> = t.nominal.iter().map(|r| r.cone_distance_m).collect();
                if !speeds.contains(&self.speed_kmh) {
                    self.speed_kmh = speeds.iter().copied().fold(f64::NAN, f64::max);
                }
                if !cones.contains(&self.cone_distance_m) {
                    self.cone_distance_m = cones.first().copied().unwrap_or(35.0);
                }
                self.table = Some(t);
                self.error = None;
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// The actions that concern this state alone (`params`: where a sweep starts from).
    pub fn apply(&mut self, action: Action, params: &Params, threads: Threads) {
        match action {
            Action::RunSweep => {
                if self.running() || self.config.parameters.is_empty() || super::sweep_runs(&self.config) == 0 {
                    return;
                }
                let (params, cfg) = (*params, self.config.clone());
                self.task = Some(Task::spawn("sensitivity sweep", threads, move |ctx| {
                    run_sweep(&params, &cfg, &|d, t| ctx.progress(d, t), &ctx.cancel).map_err(|e| match e {
                        SweepError::Cancelled => "the sweep was cancelled; the previous table (if any) is kept".to_string(),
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
            // The grid is locked while a sweep runs (its progress total comes from it).
            Action::SetConfig(c) if !self.running() => self.config = c,
            Action::SetConfig(_) | Action::ExportCsv | Action::ExportPlot(_) => {}
            Action::SetMetric(m) => self.metric = m,
            Action::SetSpeed(v) => self.speed_kmh = v,
            Action::SetConeDistance(b) => self.cone_distance_m = b,
            Action::Select(p) => self.selected = p,
        }
    }
}

/// Carry out what the view asked for.
pub fn apply(state: &mut State, wb: &mut Workbench, action: Action) {
    match action {
        Action::RunSweep if wb.sim.invalid.is_some() => {}
        Action::ExportCsv => wb.dialogs.request(Purpose::ExportSensitivityCsv, "sensitivity.csv"),
        Action::ExportPlot(req) => wb.request_export(*req),
        a => {
            let threads = wb.threads();
            state.apply(a, &wb.params, threads);
        }
    }
}

/// Write the last sweep's table to `path` (chosen in a dialog or typed).
pub fn export_csv(state: &mut State, wb: &mut Workbench, path: &Path) {
    let Some(t) = &state.table else {
        wb.notify("there is no sensitivity table to export: run the sweep first", true);
        return;
    };
    match crate::data::atomic_write(path, t.to_csv().as_bytes()) {
        Ok(()) => wb.notify(format!("sensitivity table written to {}", path.display()), false),
        Err(e) => wb.notify(format!("cannot write {}: {e}", path.display()), true),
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

    fn small() -> State {
        let config =
            SweepConfig { speeds_kmh: vec![50.0], cone_distances_m: vec![35.0], parameters: vec![P::Mass], ..SweepConfig::default() };
        State { config, ..State::default() }
    }

    #[test]
    fn run_sweep_starts_a_task_and_cancel_sets_its_flag() {
        let mut s = small();
        s.apply(Action::RunSweep, &Params::nominal(), test_threads::idle());
        assert!(s.running(), "Run sweep starts the task");
        assert!(!s.cancelling());
        // The grid is locked while it runs.
        s.apply(Action::SetConfig(SweepConfig::default()), &Params::nominal(), test_threads::idle());
        assert_eq!(s.config.parameters, vec![P::Mass]);
        s.apply(Action::Cancel, &Params::nominal(), test_threads::idle());
        assert!(s.cancelling(), "Cancel sets the task's flag");
    }

    #[test]
    fn an_empty_parameter_list_starts_nothing() {
        let mut s = small();
        s.config.parameters.clear();
        s.apply(Action::RunSweep, &Params::nominal(), test_threads::idle());
        assert!(!s.running());
    }

    #[test]
    fn a_refused_thread_ends_the_sweep_with_its_sentence() {
        let mut s = small();
        s.apply(Action::RunSweep, &Params::nominal(), test_threads::refusing());
        s.take_finished();
        assert!(!s.running());
        assert!(s.error.as_deref().is_some_and(|e| e.contains("refused")), "{:?}", s.error);
    }

    #[test]
    fn selections_change_only_what_they_name() {
        let mut s = small();
        s.apply(Action::Select(Some(P::PinionRadius)), &Params::nominal(), test_threads::idle());
        s.apply(Action::SetMetric(Metric::Range), &Params::nominal(), test_threads::idle());
        s.apply(Action::SetSpeed(30.0), &Params::nominal(), test_threads::idle());
        assert_eq!((s.selected, s.metric, s.speed_kmh, s.cone_distance_m), (Some(P::PinionRadius), Metric::Range, 30.0, 35.0));
        assert!(!s.running());
    }
}
