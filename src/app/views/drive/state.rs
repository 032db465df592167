//! The drive overview's state and job: the drive on show with its analysis, the job analysing
//! the next one, and the [`Action`]s of the view (events made runs, selected, ticked).

use std::path::PathBuf;
use std::sync::Arc;

use crate::analysis::events::Thresholds;
use crate::analysis::segments::{self, DriveAnalysis};
use crate::data::Recording;

use super::super::super::jobs::{Task, Threads};
use super::super::super::runs::{event_path, event_recording, LoadedRun, RunId};
use super::super::super::workbench::Workbench;

/// (run, its path, its recording, the analysis) of the drive on show.
pub type Shown = (RunId, PathBuf, Arc<Recording>, Result<Arc<DriveAnalysis>, String>);

/// The analysed drive and the job analysing the next one.
#[derive(Default)]
pub struct State {
    pub shown: Option<Shown>,
    task: Option<(RunId, PathBuf, Arc<Recording>, Task<DriveAnalysis>)>,
}

/// What the view asks for; [`apply`] carries it out.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// Make event `index` of the drive on show a run, select it if `select`; `visible` sets
    /// whether the comparisons use it.
    UseEvent { index: usize, select: bool, visible: bool },
    /// A plot's export (SVG, PNG, CSV) from its context menu.
    ExportPlot(Box<crate::app::export::ExportRequest>),
}

impl State {
    /// True while a drive is being analysed.
    pub fn busy(&self) -> bool {
        self.task.is_some()
    }

    /// The analysis on show, when done.
    pub fn analysis(&self) -> Option<&DriveAnalysis> {
        self.shown.as_ref().and_then(|s| s.3.as_ref().ok().map(|a| a.as_ref()))
    }

    /// Whether run `id` is on show or being analysed.
    fn has(&self, id: RunId) -> bool {
        self.shown.as_ref().is_some_and(|s| s.0 == id) || self.task.as_ref().is_some_and(|t| t.0 == id)
    }

    /// Start analysing run `id` (its `path` and `rec`) unless it is on show or under way.
    pub fn analyse(&mut self, id: RunId, path: PathBuf, rec: Arc<Recording>, threads: Threads) {
        if self.has(id) {
            return;
        }
        let work = rec.clone();
        let task = Task::spawn("drive analysis", threads, move |_| segments::analyse(&work, &Thresholds::default()));
        self.task = Some((id, path, rec, task));
    }

    /// Put a finished analysis on show (called every frame from the App's poll).
    pub fn take_finished(&mut self) {
        let Some(res) = self.task.as_ref().and_then(|t| t.3.poll()) else { return };
        if let Some((id, path, rec, _)) = self.task.take() {
            self.shown = Some((id, path, rec, res.map(Arc::new)));
        }
    }
}

/// Before drawing: analyse the selected run unless it is on show (or is itself an event of it).
pub fn follow_selection(state: &mut State, wb: &mut Workbench) {
    let Some(run) = wb.selected_run() else { return };
    if run.rec.meta("event_of").is_some() {
        return;
    }
    let (id, path, rec) = (run.id, run.path.clone(), run.original.clone());
    let threads = wb.threads();
    state.analyse(id, path, rec, threads);
}

/// Carry out what the view asked for.
pub fn apply(state: &mut State, wb: &mut Workbench, action: Action) {
    match action {
        Action::UseEvent { index, select, visible } => use_event(state, wb, index, select, visible),
        Action::ExportPlot(req) => wb.request_export(*req),
    }
}

/// Make event `index` of the drive on show a run (added once, grouped under the drive by its car
/// name) and select it if `select`; `visible` sets whether the comparisons use it.
pub fn use_event(state: &mut State, wb: &mut Workbench, index: usize, select: bool, visible: bool) {
    let (path, recording) = match &state.shown {
        Some((_, p, _, Ok(an))) => match an.runs.iter().find(|r| r.event.index == index) {
            Some(r) => (p.clone(), r.recording.clone()),
            None => return,
        },
        _ => return,
    };
    let ep = event_path(&path, index);
    let existing = wb.runs.by_path(&ep).map(|r| r.id);
    let id = match existing {
        Some(id) => id,
        None => {
            // The drive's signal choice and mapping go with it, so a restart can load it again.
            let (signals, mapped) = wb.runs.by_path(&path).map_or((None, None), |d| (d.signals.clone(), d.mapped.clone()));
            let mut run = LoadedRun::new(ep.clone(), event_recording(&path, recording), Vec::new(), mapped, None);
            run.signals = signals;
            wb.add_run(run);
            match wb.runs.by_path(&ep) {
                Some(r) => r.id,
                None => return,
            }
        }
    };
    if let Some(r) = wb.runs.get_mut(id) {
        r.hidden = !visible;
    }
    if select {
        wb.selected = Some(id);
    }
}

impl super::super::Flow for State {
    fn poll(&mut self, _wb: &mut Workbench) {
        self.take_finished();
    }

    fn running(&self) -> bool {
        State::busy(self)
    }
}

#[cfg(test)]
mod tests {
    use super::super::super::super::jobs::test_threads;
    use super::*;

    fn rec() -> Arc<Recording> {
        Arc::new(Recording::new("drive.csv"))
    }

    #[test]
    fn a_run_is_analysed_once_and_a_refusal_is_shown_as_its_error() {
        let mut s = State::default();
        s.analyse(1, "drive.csv".into(), rec(), test_threads::refusing());
        assert!(s.busy());
        // The same run again starts nothing new while it is under way.
        s.analyse(1, "drive.csv".into(), rec(), test_threads::idle());
        s.take_finished();
        assert!(!s.busy());
        let shown = s.shown.as_ref().expect("the refused job finished");
        assert_eq!(shown.0, 1);
        assert!(shown.3.as_ref().is_err_and(|e| e.contains("refused")), "the first job (refused) is the one on show");
        // On show: not analysed again.
        s.analyse(1, "drive.csv".into(), rec(), test_threads::idle());
        assert!(!s.busy());
        s.analyse(2, "other.csv".into(), rec(), test_threads::idle());
        assert!(s.busy(), "another run is analysed");
    }
}
