//! The views: each is one plot or table of the paper, for the user's data and the model side by
//! side, in its own file with one `ui(ui, app)` function. Adding a view (issue 6: sensitivity,
//! tuning, diagnosis) is a variant here, a file, and a line in [`show`].

use eframe::egui;
use serde::{Deserialize, Serialize};

use super::App;

pub mod assist_map;
pub mod course;
pub mod loops;
pub mod metrics_speed;
pub mod time_series;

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
}

impl View {
    pub const ALL: [View; 5] = [View::TimeSeries, View::Loops, View::MetricsVsSpeed, View::Course, View::AssistMap];

    /// Tab label (also what tests click).
    pub fn label(self) -> &'static str {
        match self {
            View::TimeSeries => "Time series",
            View::Loops => "Hysteresis loops",
            View::MetricsVsSpeed => "Metrics vs speed",
            View::Course => "Course",
            View::AssistMap => "Assist map",
        }
    }

    pub fn figure(self) -> &'static str {
        match self {
            View::TimeSeries => "Fig. 8",
            View::Loops => "Fig. 3/9",
            View::MetricsVsSpeed => "Fig. 4/11",
            View::Course => "Fig. 1",
            View::AssistMap => "Fig. 7",
        }
    }

    /// Whether the view needs the closed-loop worker (the others only need replays).
    pub fn needs_course_runs(self) -> bool {
        matches!(self, View::MetricsVsSpeed | View::Course)
    }
}

pub fn show(view: View, ui: &mut egui::Ui, app: &mut App) {
    match view {
        View::TimeSeries => time_series::ui(ui, app),
        View::Loops => loops::ui(ui, app),
        View::MetricsVsSpeed => metrics_speed::ui(ui, app),
        View::Course => course::ui(ui, app),
        View::AssistMap => assist_map::ui(ui, app),
    }
}
