//! The application state and the frame: panels, background results, session, shortcuts.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use eframe::egui::{self, Key, KeyboardShortcut, Modifiers};

use super::dialogs::Purpose;
use super::frame_stats::FrameStats;
use super::jobs::Spawner;
use super::session::{self, Session, Window};
use super::views::{self, Flows, View};
use super::workbench::Workbench;
use super::{mapping, new_car, params_panel, runs_panel, signal_picker};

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

/// The window: the [`Workbench`] every view shares, the guided flows' states and the view shown,
/// plus what only the window has (its session file, frame timing). It derefs to its workbench,
/// so scripts and tests read `app.params` or call `app.load_paths(…)` directly.
pub struct App {
    pub wb: Workbench,
    /// The guided flows' state; their jobs run on their own threads.
    pub flows: Flows,
    pub view: View,
    pub frame: FrameStats,
    config: AppConfig,
    /// The session file: where, and what was last written there.
    store: session::Store,
    waker_set: bool,
}

impl std::ops::Deref for App {
    type Target = Workbench;
    fn deref(&self) -> &Workbench {
        &self.wb
    }
}

impl std::ops::DerefMut for App {
    fn deref_mut(&mut self) -> &mut Workbench {
        &mut self.wb
    }
}

impl App {
    pub fn new(config: AppConfig) -> App {
        let mut app = App {
            wb: Workbench::new(config.native_dialogs, config.spawner.clone()),
            flows: Flows::default(),
            view: View::default(),
            frame: FrameStats::default(),
            store: session::Store::new(config.session_file.clone()),
            waker_set: false,
            config,
        };
        app.start();
        app
    }

    /// Restore the session (or start with the demo), then apply command-line files.
    fn start(&mut self) {
        let cli_files = std::mem::take(&mut self.config.files);
        let restored = session::restore_saved(&mut self.store, &mut self.wb, cli_files.is_empty());
        if let Some(w) = restored {
            self.set_window(w);
        }
        if restored.is_none() && cli_files.is_empty() && self.config.demo_on_first_start {
            self.wb.load_demo();
        }
        if !cli_files.is_empty() {
            self.wb.runs = Default::default();
            self.wb.load_paths(&cli_files);
        }
    }

    fn window(&self) -> Window {
        Window { view: self.view, holdout_pct: self.flows.car_flow.holdout_pct }
    }

    fn set_window(&mut self, w: Window) {
        self.view = w.view;
        self.flows.car_flow.set_holdout(w.holdout_pct);
    }

    /// Something is still running in the background.
    pub fn busy(&self) -> bool {
        self.wb.busy() || self.flows.running()
    }

    /// A path chosen in a dialog or typed in the path field.
    pub fn path_chosen(&mut self, purpose: Purpose, paths: Vec<PathBuf>) {
        let Some(first) = paths.first().cloned() else { return };
        let wb = &mut self.wb;
        wb.dialogs.remember_dir(&paths);
        match purpose {
            Purpose::OpenRecordings | Purpose::OpenFolder => wb.load_paths(&paths),
            Purpose::OpenPreset => wb.open_preset(&first),
            Purpose::SavePresetAs => wb.save_preset_to(&first, true),
            Purpose::ExportPresetJson => wb.save_preset_to(&first, false),
            Purpose::ExportFlatTable => wb.export_flat_to(&first),
            Purpose::ExportSensitivityCsv => views::sensitivity::export_csv(&mut self.flows.sensitivity, wb, &first),
            Purpose::ExportStepPreset => views::tuning::export_step(&mut self.flows.tuning, wb, &first),
            Purpose::ExportFmu => wb.export_fmu_to(&first),
            Purpose::ExportPlotSvg | Purpose::ExportPlotPng | Purpose::ExportPlotCsv => wb.export_to(&first),
            // The diagnosis the window made for this car is the report's, not run again.
            Purpose::ExportReport => {
                let car = wb.active_car();
                let found =
                    self.flows.diagnose.found.as_ref().filter(|_| self.flows.diagnose.car.is_some() && self.flows.diagnose.car == car);
                wb.report_to(&first, found.map(|f| f.diagnosis.clone()))
            }
        }
    }

    fn poll_background(&mut self) {
        let before = self.wb.runs.runs.len();
        self.wb.poll_background();
        // The first measured run of an empty window opens the flow "From log to simulator",
        // where a newcomer with a log starts (a synthetic demo keeps the view it opened on).
        let loaded = &self.wb.runs.runs[before.min(self.wb.runs.runs.len())..];
        if before == 0 && !loaded.is_empty() && loaded.iter().all(|r| !r.rec.synthetic()) && self.view == View::TimeSeries {
            self.view = View::CarFlow;
        }
        if let Some((purpose, paths)) = self.wb.dialogs.poll() {
            self.path_chosen(purpose, paths);
        }
        for f in self.flows.all_mut() {
            f.poll(&mut self.wb);
        }
        self.wb.poll_report();
    }

    // ----- session (`session.rs`) -------------------------------------------------------------

    /// The window's state as the session file stores it.
    pub fn session(&self) -> Session {
        session::capture(&self.wb, self.window())
    }

    /// Save the session if it changed (at most once a second; always when `force`).
    pub fn autosave(&mut self, force: bool) {
        let w = self.window();
        session::autosave(&mut self.store, &mut self.wb, w, force);
    }

    // ----- the frame ---------------------------------------------------------------------

    /// Build one frame (what `eframe::App::ui` and the headless tests call).
    pub fn show(&mut self, ui: &mut egui::Ui) {
        let t0 = Instant::now();
        self.frame.start(t0);
        let ctx = ui.ctx().clone();
        if !self.waker_set {
            if let Ok(mut g) = self.wb.jobs.waker.lock() {
                let c = ctx.clone();
                *g = Some(Box::new(move || c.request_repaint()));
            }
            self.waker_set = true;
        }
        self.poll_background();
        self.handle_drops(&ctx);
        self.shortcuts(&ctx);

        egui::Panel::top("top_bar").show(ui, |ui| self.top_bar(ui));
        egui::Panel::bottom("status_bar").show(ui, |ui| self.status_bar(ui));
        egui::Panel::left("runs_panel").resizable(true).default_size(300.0).min_size(220.0).show(ui, |ui| runs_panel::ui(ui, &mut self.wb));
        egui::Panel::right("params_panel")
            .resizable(true)
            .default_size(450.0)
            .min_size(260.0)
            .show(ui, |ui| params_panel::ui(ui, &mut self.wb));
        egui::CentralPanel::default().show(ui, |ui| {
            self.view_tabs(ui);
            ui.separator();
            views::show(self.view, ui, &mut self.flows, &mut self.wb);
        });
        let wb = &mut self.wb;
        if let Some(r) = mapping::show(&ctx, &mut wb.mapping_queue, &mut wb.mappings) {
            match r {
                Ok(run) => wb.add_run(run),
                Err(problem) => wb.problems.push(problem),
            }
        }
        if let Some(o) = signal_picker::show(&ctx, &mut wb.signal_queue, &wb.jobs.waker) {
            wb.take_outcome(o);
        }
        if let Some(car) = new_car::show(&ctx, &mut wb.new_car) {
            wb.use_preset(car, Vec::new());
        }

        // Commit the parameter edit to the undo history once the pointer is released, so a
        // drag is one undo step but re-simulates on every frame.
        let dragging = ctx.input(|i| i.pointer.any_down());
        let params = self.wb.params;
        self.wb.history.end_frame(params, dragging);
        self.wb.submit_jobs(self.view.needs_course_runs());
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
            self.wb.dialogs.remember_dir(&dropped);
            let (presets, recordings): (Vec<PathBuf>, Vec<PathBuf>) =
                dropped.into_iter().partition(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")));
            for p in presets {
                self.wb.open_preset(&p);
            }
            self.wb.load_paths(&recordings);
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
        let wb = &mut self.wb;
        if r {
            if let Some(p) = wb.history.redo(wb.params) {
                wb.params = p;
            }
        }
        if u {
            if let Some(p) = wb.history.undo(wb.params) {
                wb.params = p;
            }
        }
        if s {
            wb.save_preset();
        }
        if o {
            wb.dialogs.request(Purpose::OpenRecordings, "");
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
