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
//! The window is four layers, imported downwards only (`tests/module_graph.rs` checks it):
//! - the pieces: runs, jobs, simulations, dialogs, presets, plot rendering and export, and the
//!   dialogs' own state (mapping, signal picker, new car), none of which knows the window;
//! - the [`Workbench`] (`workbench/`): what every view and panel shares;
//! - the views and panels, each taking `&mut Workbench` (and a guided flow its own state, a
//!   [`Flow`] in [`Flows`]); `views::VIEWS` is the one table of views;
//! - at the top the [`App`] (`app.rs`, `toolbar.rs`): workbench + flows + the view shown + the
//!   session file, which builds the frame.
//!
//! Every background thread starts through one [`Spawner`], so a thread the system refuses
//! becomes the job's error.

// `app::app` holds the `App` struct itself; the module is the window as a whole.
#[allow(clippy::module_inception)]
mod app;
mod demo;
mod dialogs;
mod export;
mod frame_stats;
mod history;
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
mod workbench;

use std::path::PathBuf;

pub use app::{App, AppConfig};
pub use demo::demo_dir;
pub use frame_stats::FrameStats;
pub use jobs::Spawner;
pub use runs::{LoadedRun, RunId, SignalChoice};
pub use session::Session;
pub use signal_picker::SignalPicker;
pub use sim_results::SimResults;
pub use views::{Flow, Flows, View};
pub use workbench::{Notice, Workbench};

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
