//! SteerTune: steering-feel workbench for driving-simulator and vehicle engineers.
//!
//! Reconstructs Katzourakis et al. (2012): a single-track vehicle coupled to an electric power
//! steering model, driven through a double lane change by a preview driver or by a recording, and
//! the paper's steering metrics. See `ARCHITECTURE.md` for the data flow. No module here depends on
//! a GUI crate.

pub mod analysis;
#[cfg(feature = "gui")]
pub mod app;
pub mod car;
pub mod cli;
pub mod data;
pub mod export;
pub mod metrics;
pub mod model;
pub mod plot;
pub mod preset;
pub mod report;
pub mod signal;
pub mod sim;
pub mod stats;
pub mod synth;
