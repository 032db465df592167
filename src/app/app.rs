//! The application state and the frame: panels, background results, session, shortcuts.

use std::collections::{BTreeMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::time::{Duration, Instant};

use eframe::egui::{self, Key, KeyboardShortcut, Modifiers};

use crate::data::ColumnMapping;
use crate::model::Params;

use super::demo;
use super::dialogs::{Dialogs, Purpose};
use super::frame_stats::FrameStats;
use super::jobs::{Jobs, Reply, RunSim, Spawner, Threads};
use super::loading::{self, LoadItem, LoadOutcome};
use super::mapping::{self, MappingDialog};
use super::params_panel::{self, History};
use super::presets::{self, PresetSource};
use super::runs::{LoadedRun, RunId, RunSet};
use super::runs_panel;
use super::session::{self, RunState, Session};
use super::sim_results::SimResults;
use super::views::{self, View};

/// How the window starts.
#[derive(Clone, Debug)]
pub struct AppConfig {
    /// Redraw continuously (`STEERTUNE_FRAME_BENCH=1`): the status bar's frame interval then
    /// measures build + render time, not the input event rate.
    pub continuous_redraw: bool,
    /// Session file to restore and autosave; None = no persistence.
    pub session_file: Option<PathBuf>,
    /// Files from the command line (replace the session's runs).
    pub files: Vec<PathBuf>,
    /// Use native file dialogs (rfd); off in headless tests.
    pub native_dialogs: bool,
    /// Load the bundled demo when there is no session (first start).
    pub demo_on_first_start: bool,
    /// Starts every background thread (the loader, the workers, the guided flows' jobs).
    pub spawner: Spawner,
}

impl AppConfig {
    pub fn for_desktop(files: Vec<PathBuf>) -> Self {
        let continuous_redraw = std::env::var_os("STEERTUNE_FRAME_BENCH").is_some_and(|v| v == "1");
        AppConfig {
            session_file: Session::default_path(),
            files,
            native_dialogs: true,
            demo_on_first_start: true,
            continuous_redraw,
            spawner: Spawner::os(),
        }
    }

    /// Headless: no dialogs; session in the given file (a temp dir) if any.
    pub fn headless(session_file: Option<PathBuf>) -> Self {
        AppConfig {
            session_file,
            files: Vec::new(),
            native_dialogs: false,
            demo_on_first_start: true,
            continuous_redraw: false,
            spawner: Spawner::os(),
        }
    }
}

/// A message in the status bar.
#[derive(Clone, Debug)]
pub struct Notice {
    pub text: String,
    pub error: bool,
    pub at: Instant,
}

pub struct App {
    pub runs: RunSet,
    pub selected: Option<RunId>,
    pub view: View,
    pub params: Params,
    pub base: PresetSource,
    pub history: History,
    /// Load and session problems, one sentence each (runs panel).
    pub problems: Vec<String>,
    pub notices: Vec<Notice>,
    pub sim: SimResults,
    pub mappings: BTreeMap<String, ColumnMapping>,
    pub mapping_queue: VecDeque<MappingDialog>,
    /// CAN logs and MDF4 files waiting for the signal picker.
    pub signal_queue: VecDeque<super::SignalPicker>,
    pub dialogs: Dialogs,
    /// The *New car* form (`new_car.rs`).
    pub new_car: super::new_car::NewCarForm,
    pub frame: FrameStats,
    /// Run whose trim editor is open, with the edited window.
    pub trim_edit: Option<(RunId, f64, f64)>,
    /// The guided flows' state; their jobs run on their own threads.
    pub sensitivity: views::sensitivity::State,
    pub gsa: views::gsa::State,
    pub tuning: views::tuning::State,
    pub diagnose: views::diagnose::State,
    /// "From log to simulator": the fit with validation of the car flow.
    pub car_flow: views::car_flow::State,
    pub drive: views::drive::State,
    /// A plot export waiting for its file name, and a report being written (file, job).
    pub export: Option<super::export::ExportRequest>,
    pub report_task: Option<(PathBuf, super::jobs::Task<usize>)>,
    pub(super) jobs: Jobs,
    loading: Vec<Receiver<LoadOutcome>>,
    config: AppConfig,
    /// The session file: where, and what was last written there.
    pub(super) store: session::Store,
    waker_set: bool,
    /// The session's selected run, selected once it has loaded.
    pending_selection: Option<PathBuf>,
}

impl App {
    pub fn new(config: AppConfig) -> App {
        let (base, _) = PresetSource::bundled("paper-nominal").expect("the bundled nominal preset parses");
        let mut app = App {
            runs: RunSet::default(),
            selected: None,
            view: View::default(),
            params: base.preset.params,
            history: History::new(base.preset.params),
            base,
            problems: Vec::new(),
            notices: Vec::new(),
            sim: SimResults::default(),
            mappings: BTreeMap::new(),
            mapping_queue: VecDeque::new(),
            signal_queue: VecDeque::new(),
            dialogs: Dialogs::new(config.native_dialogs),
            new_car: Default::default(),
            frame: FrameStats::default(),
            trim_edit: None,
            sensitivity: Default::default(),
            gsa: Default::default(),
            tuning: Default::default(),
            diagnose: Default::default(),
            car_flow: Default::default(),
            drive: Default::default(),
            export: None,
            report_task: None,
            jobs: Jobs::start(config.spawner.clone()),
            loading: Vec::new(),
            store: session::Store::new(config.session_file.clone()),
            waker_set: false,
            pending_selection: None,
            config,
        };
        for e in app.jobs.down() {
            app.notify(e, true);
        }
        app.start();
        app
    }

    /// Restore the session (or start with the demo), then apply command-line files.
    fn start(&mut self) {
        let cli_files = std::mem::take(&mut self.config.files);
        let restored = session::restore_saved(self, cli_files.is_empty());
        if !restored && cli_files.is_empty() && self.config.demo_on_first_start {
            self.load_demo();
        }
        if !cli_files.is_empty() {
            self.runs = RunSet::default();
            self.load_paths(&cli_files);
        }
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
                let signals =
                    mapping.map(|mapping| super::session::SignalChoice { dbc: Some(dbc), mapping, car: demo::MEASURED_CAR.into() });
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
                "{}: no recordings (.csv, .txt, .tsv, .log, .asc, .mf4) found",
                paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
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
        let rx = loading::spawn(items, self.mappings.clone(), &self.config.spawner, move || {
            if let Ok(g) = waker.lock() {
                if let Some(f) = g.as_ref() {
                    f();
                }
            }
        });
        self.loading.push(rx);
    }

    /// Something is still running in the background.
    pub fn busy(&self) -> bool {
        !self.loading.is_empty()
            || self.sim.replay_updating()
            || self.sim.course_updating()
            || self.dialogs.busy()
            || self.sensitivity.running()
            || self.gsa.running()
            || self.tuning.running()
            || self.diagnose.running()
            || self.car_flow.running()
            || self.signal_queue.iter().any(|p| p.busy())
            || self.drive.busy()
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

    /// Sources of the active car's visible runs (preset provenance).
    pub(super) fn source_runs(&self) -> Vec<String> {
        let Some(car) = self.active_car() else { return Vec::new() };
        self.runs.visible_of(&car).map(|r| r.path.display().to_string()).collect()
    }

    /// Save the current parameters as a preset file (atomic).
    pub fn save_preset_to(&mut self, path: &Path, make_current: bool) {
        let path = presets::with_extension(path.to_path_buf(), "json");
        let preset = presets::build(&presets::name_for(&path), &self.params, &self.base, &self.source_runs());
        match preset.save(&path) {
            Ok(()) => {
                self.notify(format!("preset saved to {}", path.display()), false);
                if make_current {
                    self.base = PresetSource { preset, path: Some(path) };
                    self.history = History::new(self.params);
                }
            }
            Err(e) => self.notify(e.to_string(), true),
        }
    }

    /// Save to the current file, or ask where when the preset is bundled.
    pub fn save_preset(&mut self) {
        match self.base.path.clone() {
            Some(p) => self.save_preset_to(&p, true),
            None => self.dialogs.request(Purpose::SavePresetAs, &format!("{}-edited.json", self.base.preset.name)),
        }
    }

    pub fn export_flat_to(&mut self, path: &Path) {
        let path = presets::with_extension(path.to_path_buf(), "csv");
        let preset = presets::build(&presets::name_for(&path), &self.params, &self.base, &self.source_runs());
        match presets::export_flat(&preset, &path) {
            Ok(()) => self.notify(format!("parameter table exported to {}", path.display()), false),
            Err(e) => self.notify(e, true),
        }
    }

    pub fn open_preset(&mut self, path: &Path) {
        match PresetSource::open(path) {
            Ok((src, w)) => self.use_preset(src, w),
            Err(e) => self.notify(e, true),
        }
    }

    /// A path chosen in a dialog or typed in the path field.
    pub fn path_chosen(&mut self, purpose: Purpose, paths: Vec<PathBuf>) {
        let Some(first) = paths.first().cloned() else { return };
        self.dialogs.remember_dir(&paths);
        match purpose {
            Purpose::OpenRecordings | Purpose::OpenFolder => self.load_paths(&paths),
            Purpose::OpenPreset => self.open_preset(&first),
            Purpose::SavePresetAs => self.save_preset_to(&first, true),
            Purpose::ExportPresetJson => self.save_preset_to(&first, false),
            Purpose::ExportFlatTable => self.export_flat_to(&first),
            Purpose::ExportSensitivityCsv => views::sensitivity::export_csv(self, &first),
            Purpose::ExportStepPreset => views::tuning::export_step(self, &first),
            Purpose::ExportFmu => self.export_fmu_to(&first),
            Purpose::ExportPlotSvg | Purpose::ExportPlotPng | Purpose::ExportPlotCsv => super::export::export_to(self, &first),
            Purpose::ExportReport => super::export::report_to(self, &first),
        }
    }

    pub fn remove_run(&mut self, id: RunId) {
        self.runs.remove(id);
        self.sim.runs.remove(&id);
        if self.selected == Some(id) {
            self.selected = self.runs.runs.first().map(|r| r.id);
        }
    }

    // ----- background results ------------------------------------------------------------

    fn poll_background(&mut self) {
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
                match o {
                    LoadOutcome::Loaded(run) => self.add_run(*run),
                    LoadOutcome::NeedsMapping(n) => {
                        self.mapping_queue.push_back(MappingDialog::for_file(*n, &self.mappings));
                    }
                    LoadOutcome::NeedsSignals(n) => self.signal_queue.push_back(super::signal_picker::SignalPicker::new(*n)),
                    LoadOutcome::Failed(e) => self.problems.push(e),
                    LoadOutcome::Done => done = true,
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
        if let Some((purpose, paths)) = self.dialogs.poll() {
            self.path_chosen(purpose, paths);
        }
        self.sensitivity.poll();
        self.gsa.poll();
        self.tuning.poll();
        self.drive.poll();
        let threads = self.threads();
        let selected = self.selected_run().map(|r| r.rec.clone());
        self.car_flow.poll(&self.params, selected.as_ref(), threads);
        if let Some((effect, previous, fitted)) = self.diagnose.poll() {
            if self.params == previous {
                // One undo step: Undo (or the view's "Remove it") takes the effect out again.
                self.params = fitted;
                self.notify(
                    format!("{effect} added with its fitted parameters: every view now shows the model with it (Undo removes it)"),
                    false,
                );
            } else {
                // The user edited the parameters while the fit ran: theirs stay.
                self.notify(format!("{effect} fitted; the parameters were edited meanwhile, so they are kept (\"Use the fitted parameters\" takes the fit)"), false);
            }
        }
    }

    /// What the guided flows' tasks start with (thread spawner and the UI's waker).
    pub(super) fn threads(&self) -> Threads {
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

    // ----- session (`session.rs`) -------------------------------------------------------------

    /// The window's state as the session file stores it.
    pub fn session(&self) -> Session {
        session::capture(self)
    }

    /// Save the session if it changed (at most once a second; always when `force`).
    pub fn autosave(&mut self, force: bool) {
        session::autosave(self, force);
    }

    // ----- the frame ---------------------------------------------------------------------

    /// Build one frame (what `eframe::App::ui` and the headless tests call).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let t0 = Instant::now();
        self.frame.start(t0);
        let ctx = ui.ctx().clone();
        if !self.waker_set {
            if let Ok(mut g) = self.jobs.waker.lock() {
                let c = ctx.clone();
                *g = Some(Box::new(move || c.request_repaint()));
            }
            self.waker_set = true;
        }
        self.poll_background();
        super::export::poll_report(self);
        self.handle_drops(&ctx);
        self.shortcuts(&ctx);

        egui::Panel::top("top_bar").show(ui, |ui| self.top_bar(ui));
        egui::Panel::bottom("status_bar").show(ui, |ui| self.status_bar(ui));
        egui::Panel::left("runs_panel").resizable(true).default_size(300.0).min_size(220.0).show(ui, |ui| runs_panel::ui(ui, self));
        egui::Panel::right("params_panel").resizable(true).default_size(450.0).min_size(260.0).show(ui, |ui| params_panel::ui(ui, self));
        egui::CentralPanel::default().show(ui, |ui| {
            self.view_tabs(ui);
            ui.separator();
            let view = self.view;
            views::show(view, ui, self);
        });
        mapping::show(&ctx, self);
        super::signal_picker::show(&ctx, self);
        super::new_car::show(&ctx, self);

        // Commit the parameter edit to the undo history once the pointer is released, so a
        // drag is one undo step but re-simulates on every frame.
        let dragging = ctx.input(|i| i.pointer.any_down());
        self.history.end_frame(self.params, dragging);
        self.submit_jobs();
        if !dragging {
            self.autosave(false);
        }
        self.frame.record(t0.elapsed().as_secs_f64() * 1e3);
        if self.config.continuous_redraw {
            ctx.request_repaint();
        } else if self.busy() {
            // The workers wake us too; this is the fallback for the loader and dialogs.
            ctx.request_repaint_after(Duration::from_millis(50));
        }
    }

    fn handle_drops(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| i.raw.dropped_files.iter().map(|f| f.path().to_path_buf()).collect());
        if !dropped.is_empty() {
            self.dialogs.remember_dir(&dropped);
            let (presets, recordings): (Vec<PathBuf>, Vec<PathBuf>) =
                dropped.into_iter().partition(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")));
            for p in presets {
                self.open_preset(&p);
            }
            self.load_paths(&recordings);
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
        let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        let redo2 = KeyboardShortcut::new(Modifiers::COMMAND, Key::Y);
        let save = KeyboardShortcut::new(Modifiers::COMMAND, Key::S);
        let open = KeyboardShortcut::new(Modifiers::COMMAND, Key::O);
        // Redo first: Ctrl+Shift+Z also matches a plain Ctrl+Z check.
        let (r, u, s, o) = ctx.input_mut(|i| {
            (
                i.consume_shortcut(&redo) || i.consume_shortcut(&redo2),
                i.consume_shortcut(&undo),
                i.consume_shortcut(&save),
                i.consume_shortcut(&open),
            )
        });
        if r {
            if let Some(p) = self.history.redo(self.params) {
                self.params = p;
            }
        }
        if u {
            if let Some(p) = self.history.undo(self.params) {
                self.params = p;
            }
        }
        if s {
            self.save_preset();
        }
        if o {
            self.dialogs.request(Purpose::OpenRecordings, "");
        }
    }
}

impl eframe::App for App {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.show(ui);
    }

    fn on_exit(&mut self, _gl: Option<&eframe::glow::Context>) {
        self.autosave(true);
    }
}
