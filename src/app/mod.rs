//! The workbench window: an egui shell over the library.
//!
//! Everything the window computes is a library call (`data`, `metrics`, `sim`, `analysis`,
//! `preset`); this module only holds state, runs the long calls off the UI thread
//! ([`jobs`]) and draws. Layout:
//!
//! ```text
//! ┌ top bar: file / preset actions, view tabs, "updating…" ───────────────────────┐
//! │ runs panel (left)  │ current view (centre)               │ parameters (right)  │
//! │ car ▸ b ▸ runs     │ time series | loops | metrics vs    │ vehicle, tyre,      │
//! │ hide/trim/remove   │ speed | course | assist map | …     │ steering, assist,   │
//! │ load problems      │ (one file per view in `views/`)     │ effects; undo/redo  │
//! └ status bar: messages, frame time ──────────────────────────────────────────────┘
//! ```
//!
//! Views are a [`View`] enum with one file each in `views/`; the guided sensitivity, tuning and
//! diagnosis views plug in as more variants. A guided flow keeps its state and jobs in its own
//! `State` (a field of [`App`]); the diagnose view draws from it and returns actions that its
//! `state::apply` carries out (`views/diagnose/`). Every background thread starts through one
//! [`Spawner`], so a thread the system refuses becomes the job's error.

// `app::app` holds the `App` struct itself; the module is the window as a whole.
#[allow(clippy::module_inception)]
mod app;
mod demo;
mod dialogs;
mod export;
mod frame_stats;
mod jobs;
mod loading;
mod mapping;
mod new_car;
mod param_picker;
mod params_panel;
mod plots;
mod presets;
mod render;
mod runs;
mod runs_panel;
mod session;
mod signal_picker;
mod sim_results;
mod toolbar;
pub mod views;

use std::path::PathBuf;

pub use app::{App, AppConfig};
pub use demo::demo_dir;
pub use frame_stats::FrameStats;
pub use jobs::Spawner;
pub use runs::{LoadedRun, RunId};
pub use session::{Session, SignalChoice};
pub use signal_picker::SignalPicker;
pub use sim_results::SimResults;
pub use views::View;

/// The egui version the window uses (for headless tests driving it).
pub use eframe::egui;

/// Open the window (blocks until it is closed). `files` replace the restored session's runs.
pub fn run(files: Vec<PathBuf>) -> Result<(), String> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("SteerTune")
            .with_app_id("steertune")
            .with_inner_size([1280.0, 800.0])
            .with_min_inner_size([800.0, 500.0])
            .with_drag_and_drop(true),
        ..Default::default()
    };
    let config = AppConfig::for_desktop(files);
    eframe::run_native("SteerTune", options, Box::new(move |_cc| Ok(Box::new(App::new(config)))))
        .map_err(|e| format!("cannot open the window: {e} (SteerTune needs a desktop session with OpenGL 2+ or GLES 2; see the README section \"Running the window\")"))
}
