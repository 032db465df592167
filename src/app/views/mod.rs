//! The views: each is one plot or table of the paper, for the user's data and the model side by
//! side, in its own file with one `ui(ui, app)` function. Adding a view is a variant here, a file,
//! and a line in [`show`]. A view with jobs (the guided flows) is a folder: `state.rs` with its
//! `State`, `Action` and `apply`, and `mod.rs`, whose `draw(ui, &App)` returns the actions that
//! [`apply_after_drawing`] carries out.

use eframe::egui;
use serde::{Deserialize, Serialize};

use super::App;

pub mod assist_map;
pub mod car_flow;
pub mod course;
pub mod diagnose;
pub mod drive;
pub mod gsa;
pub mod loops;
pub mod metrics_speed;
pub mod sensitivity;
pub mod time_series;
pub mod tuning;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum View {
    /// Fig. 8: recorded vs replayed signals over time, residuals below.
    #[default]
    TimeSeries,
    /// Fig. 3/9: steering angle and torque against lateral acceleration.
    Loops,
    /// Fig. 4/11: the metrics against mean speed, car and model.
    MetricsVsSpeed,
    /// Fig. 1: cones, desired and simulated path.
    Course,
    /// Fig. 7: the power-assist map of the current parameters.
    AssistMap,
    /// Tables 6/8, Fig. 10: each parameter changed alone, the metrics' relative change.
    Sensitivity,
    /// Section 5.1, Fig. 11: step-by-step tuning against the car (Sim nominal, Sim A, ...).
    Tuning,
    /// Which physical effect the model is missing, and adding it.
    Diagnose,
    /// Sobol indices and Morris screening over whole parameter ranges (beyond the paper's Table 6).
    GlobalSensitivity,
    /// An ordinary drive: its manoeuvres as bands over speed, angle and lateral acceleration.
    Drive,
    /// A real car from log to simulator, one step after another.
    CarFlow,
}

impl View {
    pub const ALL: [View; 11] = [
        View::CarFlow,
        View::TimeSeries,
        View::Loops,
        View::MetricsVsSpeed,
        View::Course,
        View::AssistMap,
        View::Sensitivity,
        View::GlobalSensitivity,
        View::Tuning,
        View::Diagnose,
        View::Drive,
    ];

    /// Tab label (also what tests click).
    pub fn label(self) -> &'static str {
        match self {
            View::TimeSeries => "Time series",
            View::Loops => "Hysteresis loops",
            View::MetricsVsSpeed => "Metrics vs speed",
            View::Course => "Course",
            View::AssistMap => "Assist map",
            View::Sensitivity => "Sensitivity",
            View::Tuning => "Tuning",
            View::Diagnose => "What is missing?",
            View::GlobalSensitivity => "Global sensitivity",
            View::Drive => "Drive overview",
            View::CarFlow => "From log to simulator",
        }
    }

    pub fn figure(self) -> &'static str {
        match self {
            View::TimeSeries => "Fig. 8",
            View::Loops => "Fig. 3/9",
            View::MetricsVsSpeed => "Fig. 4/11",
            View::Course => "Fig. 1",
            View::AssistMap => "Fig. 7",
            View::Sensitivity => "Tables 6/8, Fig. 10",
            View::Tuning => "Fig. 11",
            View::Diagnose => "MODEL.md §12",
            View::GlobalSensitivity => "Sobol / Morris",
            View::Drive => "drives",
            View::CarFlow => "a real car",
        }
    }

    /// Whether the view needs the closed-loop worker (the others only need replays).
    pub fn needs_course_runs(self) -> bool {
        matches!(self, View::MetricsVsSpeed | View::Course)
    }
}

/// Carry out a view's actions after its drawing. When there were any the pass is drawn again at
/// once (its input is not replayed), so what a click did (a started job's Cancel button, a new
/// selection) shows in the same frame rather than the next.
pub(crate) fn apply_after_drawing<A>(ui: &egui::Ui, app: &mut App, actions: Vec<A>, apply: fn(&mut App, A)) {
    if actions.is_empty() {
        return;
    }
    for a in actions {
        apply(app, a);
    }
    ui.ctx().request_discard("a view's actions changed the state it draws");
    ui.ctx().request_repaint();
}

pub fn show(view: View, ui: &mut egui::Ui, app: &mut App) {
    match view {
        View::TimeSeries => time_series::ui(ui, app),
        View::Loops => loops::ui(ui, app),
        View::MetricsVsSpeed => metrics_speed::ui(ui, app),
        View::Course => course::ui(ui, app),
        View::AssistMap => assist_map::ui(ui, app),
        View::Sensitivity => sensitivity::ui(ui, app),
        View::Tuning => tuning::ui(ui, app),
        View::Diagnose => diagnose::ui(ui, app),
        View::GlobalSensitivity => gsa::ui(ui, app),
        View::Drive => drive::ui(ui, app),
        View::CarFlow => car_flow::ui(ui, app),
    }
}
