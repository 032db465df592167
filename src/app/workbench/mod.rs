//! The workbench: what every view and panel shares (the loaded runs and the selection, the
//! parameters with their preset and undo history, the simulations of them, the notices, the file
//! dialogs and the files waiting for a mapping). A view takes `&mut Workbench` and its own flow
//! state, never the [`App`](super::App) that holds both, so no view imports the window.
//!
//! Loading, selection and the preset live here; writing files (presets, the FMU, plots, the
//! report) is in `files.rs`.

use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::Instant;

use crate::data::signal_map::SignalMapping;
use crate::model::Params;

use super::demo;
use super::dialogs::Dialogs;
use super::export::ExportRequest;
use super::history::History;
use super::jobs::{Jobs, Reply, RunSim, Spawner, Task, Threads};
use super::loading::{self, LoadItem, LoadOutcome};
use super::mapping::MappingDialog;
use super::new_car::NewCarForm;
use super::presets::PresetSource;
use super::runs::{LoadedRun, RunId, RunSet, RunState, SignalChoice};
use super::signal_picker::SignalPicker;
use super::sim_results::SimResults;

mod files;

/// A message in the status bar.
#[derive(Clone, Debug)]
pub struct Notice {
    pub text: String,
    pub error: bool,
    pub at: Instant,
}

pub struct Workbench {
    pub runs: RunSet,
    pub selected: Option<RunId>,
    pub params: Params,
    pub base: PresetSource,
    pub history: History,
    /// Load and session problems, one sentence each (runs panel).
    pub problems: Vec<String>,
    pub notices: Vec<Notice>,
    pub sim: SimResults,
    /// Remembered column mappings by layout key (the session keeps them).
    pub mappings: BTreeMap<String, SignalMapping>,
    /// Logger CSVs waiting for the mapping dialog.
    pub mapping_queue: VecDeque<MappingDialog>,
    /// CAN logs and MDF4 files waiting for the signal picker.
    pub signal_queue: VecDeque<SignalPicker>,
    pub dialogs: Dialogs,
    /// The *New car* form (`new_car.rs`).
    pub new_car: NewCarForm,
    /// Run whose trim editor is open, with the edited window.
    pub trim_edit: Option<(RunId, f64, f64)>,
    /// A plot export waiting for its file name, and a report being written (file, job).
    pub export: Option<ExportRequest>,
    pub report_task: Option<(PathBuf, Task<usize>)>,
    pub(super) jobs: Jobs,
    loading: Vec<Receiver<LoadOutcome>>,
    spawner: Spawner,
    /// The session's selected run, selected once it has loaded.
    pending_selection: Option<PathBuf>,
    /// The fit the parameters came from, while they do ("Use the fitted car"); what leaves the
    /// window says so (`presets::build`).
    pub fit_origin: Option<super::presets::FitOrigin>,
    /// What the window wrote this session, in order (the car flow's steps 6 and 7 mark themselves
    /// done from it).
    pub wrote: Vec<(Written, PathBuf)>,
}

/// A kind of file the window writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Written {
    Report,
    Preset,
    Table,
    Fmu,
}

impl Workbench {
    /// The paper's nominal car, nothing loaded; the workers start on `spawner`'s threads.
    pub fn new(native_dialogs: bool, spawner: Spawner) -> Workbench {
        let (base, _) = PresetSource::bundled("paper-nominal").expect("the bundled nominal preset parses");
        let mut wb = Workbench {
            runs: RunSet::default(),
            selected: None,
            params: base.preset.params,
            history: History::new(base.preset.params),
            base,
            problems: Vec::new(),
            notices: Vec::new(),
            sim: SimResults::default(),
            mappings: BTreeMap::new(),
            mapping_queue: VecDeque::new(),
            signal_queue: VecDeque::new(),
            dialogs: Dialogs::new(native_dialogs),
            new_car: Default::default(),
            trim_edit: None,
            export: None,
            report_task: None,
            jobs: Jobs::start(spawner.clone()),
            loading: Vec::new(),
            spawner,
            pending_selection: None,
            fit_origin: None,
            wrote: Vec::new(),
        };
        for e in wb.jobs.down() {
            wb.notify(e, true);
        }
        wb
    }

    /// Load the runs of a session; `select` is selected once it has loaded.
    pub(super) fn load_runs(&mut self, runs: &[RunState], select: Option<PathBuf>) {
        self.pending_selection = select;
        self.spawn_load(runs.iter().cloned().map(|state| LoadItem { state }).collect());
    }

    /// The bundled demo (five synthetic cars) and the nominal preset.
    pub fn load_demo(&mut self) {
        match demo::demo_dir() {
            Ok(dir) => self.load_paths(&[dir]),
            Err(e) => self.problems.push(e),
        }
    }

    /// The measured example: one minute of a real Toyota RAV4 (CAN log + DBC), read with the
    /// proposed mapping and the accelerometer's sign fixed as the plausibility check says.
    pub fn load_measured_example(&mut self) {
        match demo::measured_example() {
            Ok((log, dbc)) => {
                let mut mapping = None;
                let opts = crate::data::import::ImportOptions { dbc: Some(dbc.clone()), ..Default::default() };
                if let Ok(imp) = crate::data::import::import(&log, &opts) {
                    let mut m = imp.mapping;
                    for w in &imp.warnings {
                        if let Some(crate::data::plausibility::Fix::Invert(stem)) = &w.fix {
                            if let Some((k, _)) =
                                crate::data::signal_map::role_by_name(stem).and_then(|r| m.get(r)).map(|(k, v)| (k.to_string(), v.clone()))
                            {
                                if let Some(e) = m.channels.get_mut(&k) {
                                    e.inverted = !e.inverted;
                                }
                            }
                        }
                    }
                    mapping = Some(m);
                }
                let signals = mapping.map(|mapping| SignalChoice { dbc: Some(dbc), mapping, car: demo::MEASURED_CAR.into() });
                // The example opens as a new user needs it: its own data sheet as the preset and
                // its run selected (its group open), not the paper's car beside a closed group.
                match PresetSource::bundled(demo::MEASURED_PRESET) {
                    Ok((src, w)) => self.use_preset(src, w),
                    Err(e) => self.problems.push(e),
                }
                self.pending_selection = Some(log.clone());
                self.spawn_load(vec![LoadItem { state: RunState { path: log, signals, ..Default::default() } }]);
            }
            Err(e) => self.problems.push(e),
        }
    }

    /// Load files and folders (dialog, drop, command line, path field).
    pub fn load_paths(&mut self, paths: &[PathBuf]) {
        let (files, errors) = loading::expand(paths);
        self.problems.extend(errors);
        if files.is_empty() && !paths.is_empty() {
            self.problems.push(format!(
                "{}: no recordings ({}) found",
                paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
                crate::data::files::extension_list()
            ));
        }
        let items = files.into_iter().map(|path| LoadItem { state: RunState { path, ..Default::default() } }).collect();
        self.spawn_load(items);
    }

    fn spawn_load(&mut self, items: Vec<LoadItem>) {
        if items.is_empty() {
            return;
        }
        let waker = self.jobs.waker.clone();
        let rx = loading::spawn(items, self.mappings.clone(), &self.spawner, move || {
            if let Ok(g) = waker.lock() {
                if let Some(f) = g.as_ref() {
                    f();
                }
            }
        });
        self.loading.push(rx);
    }

    /// Something shared is still running in the background (the flows say for themselves).
    pub fn busy(&self) -> bool {
        !self.loading.is_empty()
            || self.sim.replay_updating()
            || self.sim.course_updating()
            || self.dialogs.busy()
            || self.signal_queue.iter().any(|p| p.busy())
            || self.report_task.is_some()
    }

    pub fn loading(&self) -> bool {
        !self.loading.is_empty()
    }

    pub fn selected_run(&self) -> Option<&LoadedRun> {
        self.selected.and_then(|id| self.runs.get(id))
    }

    /// The car the views compare: the selected run's, else the first loaded.
    pub fn active_car(&self) -> Option<String> {
        self.selected_run().map(LoadedRun::car).or_else(|| self.runs.cars().into_iter().next())
    }

    pub fn sim_of(&self, id: RunId) -> Option<&Result<RunSim, String>> {
        self.sim.runs.get(&id)
    }

    pub fn notify(&mut self, text: impl Into<String>, error: bool) {
        self.notices.push(Notice { text: text.into(), error, at: Instant::now() });
        if self.notices.len() > 20 {
            self.notices.remove(0);
        }
    }

    /// Load a preset as the new base (history restarts: the base of the % column changed).
    pub fn use_preset(&mut self, src: PresetSource, warnings: Vec<String>) {
        self.params = src.preset.params;
        self.fit_origin = None;
        self.history = History::new(self.params);
        self.notify(format!("preset {} loaded", src.preset.name), false);
        for w in warnings {
            self.notify(w, false);
        }
        self.base = src;
    }

    /// The current parameters differ from the loaded preset.
    pub fn modified(&self) -> bool {
        self.params != self.base.preset.params
    }

    pub fn remove_run(&mut self, id: RunId) {
        self.runs.remove(id);
        self.sim.runs.remove(&id);
        if self.selected == Some(id) {
            self.selected = self.runs.runs.first().map(|r| r.id);
        }
    }

    /// Take what the loader and the simulation workers finished since the last frame.
    pub(super) fn poll_background(&mut self) {
        let mut i = 0;
        while i < self.loading.len() {
            let mut done = false;
            loop {
                let o = match self.loading[i].try_recv() {
                    Ok(o) => o,
                    Err(TryRecvError::Empty) => break,
                    // The loader died before `Done`: nothing more will come.
                    Err(TryRecvError::Disconnected) => {
                        done = true;
                        break;
                    }
                };
                if matches!(o, LoadOutcome::Done) {
                    done = true;
                } else {
                    self.take_outcome(o);
                }
            }
            if done {
                self.loading.remove(i);
            } else {
                i += 1;
            }
        }
        while let Ok(reply) = self.jobs.replies.try_recv() {
            match reply {
                Reply::Replay(r) => self.sim.take_replay(r),
                Reply::Course(r) => self.sim.take_course(*r),
            }
        }
    }

    /// One file's outcome, from the loader, the mapping dialog or the signal picker.
    pub(super) fn take_outcome(&mut self, o: LoadOutcome) {
        match o {
            LoadOutcome::Loaded(run) => self.add_run(*run),
            LoadOutcome::NeedsMapping(n) => self.mapping_queue.push_back(MappingDialog::for_file(*n, &self.mappings)),
            LoadOutcome::NeedsSignals(n) => self.signal_queue.push_back(SignalPicker::new(*n)),
            LoadOutcome::Failed(e) => self.problems.push(e),
            LoadOutcome::Done => {}
        }
    }

    /// What the guided flows' tasks start with (thread spawner and the UI's waker).
    pub fn threads(&self) -> Threads {
        self.jobs.threads()
    }

    pub fn add_run(&mut self, run: LoadedRun) {
        for w in &run.warnings {
            self.notify(w.clone(), false);
        }
        let path = run.path.clone();
        let id = self.runs.add(run);
        let wanted = self.pending_selection.as_ref().is_some_and(|p| *p == path);
        if wanted || self.selected.is_none() {
            self.selected = Some(id);
            if wanted {
                self.pending_selection = None;
            }
        }
    }

    /// Post the simulations the views draw when what they depend on changed; closed-loop runs
    /// only when the shown view draws them (`course_runs`).
    pub(super) fn submit_jobs(&mut self, course_runs: bool) {
        let car = self.active_car();
        self.sim.submit(&self.params, &self.runs, self.selected, car.as_deref(), course_runs, &self.jobs);
    }
}
