//! The views: each is one plot or table of the paper, for the user's data and the model side by
//! side, in its own file with one `ui(ui, …, wb)` function. [`VIEWS`] is the one table of them
//! (tab label, paper figure, what it needs simulated, how it is drawn): adding a view is a
//! variant, a file and a row there.
//!
//! A view with jobs (the guided flows) is a folder: `state.rs` with its `State` (a [`Flow`]: the
//! window polls it each frame and asks whether it runs), `Action` and `apply(state, wb, action)`,
//! and `mod.rs`, whose `draw(ui, &state, &wb)` returns the actions that [`apply_after_drawing`]
//! carries out. A flow sees its own state and the [`Workbench`], never the window (`App`).

use eframe::egui;
use serde::{Deserialize, Serialize};

use super::workbench::Workbench;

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

/// One row of the view table.
pub struct ViewDef {
    pub view: View,
    /// Tab label (also what tests click).
    pub label: &'static str,
    /// Where the paper shows it.
    pub figure: &'static str,
    /// The view draws closed-loop runs (the others only need replays).
    pub course_runs: bool,
    pub show: fn(&mut egui::Ui, &mut Flows, &mut Workbench),
}

/// Every view, in the order of the tabs.
pub const VIEWS: [ViewDef; 11] = [
    ViewDef {
        view: View::CarFlow,
        label: "From log to simulator",
        figure: "a real car",
        course_runs: false,
        show: |ui, f, wb| car_flow::ui(ui, &mut f.car_flow, &mut f.diagnose, wb),
    },
    ViewDef {
        view: View::TimeSeries,
        label: "Time series",
        figure: "Fig. 8",
        course_runs: false,
        show: |ui, _, wb| time_series::ui(ui, wb),
    },
    ViewDef { view: View::Loops, label: "Hysteresis loops", figure: "Fig. 3/9", course_runs: false, show: |ui, _, wb| loops::ui(ui, wb) },
    ViewDef {
        view: View::MetricsVsSpeed,
        label: "Metrics vs speed",
        figure: "Fig. 4/11",
        course_runs: true,
        show: |ui, _, wb| metrics_speed::ui(ui, wb),
    },
    ViewDef { view: View::Course, label: "Course", figure: "Fig. 1", course_runs: true, show: |ui, _, wb| course::ui(ui, wb) },
    ViewDef { view: View::AssistMap, label: "Assist map", figure: "Fig. 7", course_runs: false, show: |ui, _, wb| assist_map::ui(ui, wb) },
    ViewDef {
        view: View::Sensitivity,
        label: "Sensitivity",
        figure: "Tables 6/8, Fig. 10",
        course_runs: false,
        show: |ui, f, wb| sensitivity::ui(ui, &mut f.sensitivity, wb),
    },
    ViewDef {
        view: View::GlobalSensitivity,
        label: "Global sensitivity",
        figure: "Sobol / Morris",
        course_runs: false,
        show: |ui, f, wb| gsa::ui(ui, &mut f.gsa, wb),
    },
    ViewDef {
        view: View::Tuning,
        label: "Tuning",
        figure: "Fig. 11",
        course_runs: false,
        show: |ui, f, wb| tuning::ui(ui, &mut f.tuning, wb),
    },
    ViewDef {
        view: View::Diagnose,
        label: "What is missing?",
        figure: "MODEL.md §12",
        course_runs: false,
        show: |ui, f, wb| diagnose::ui(ui, &mut f.diagnose, wb),
    },
    ViewDef {
        view: View::Drive,
        label: "Drive overview",
        figure: "drives",
        course_runs: false,
        show: |ui, f, wb| drive::ui(ui, &mut f.drive, wb),
    },
];

impl View {
    /// Its row of [`VIEWS`].
    pub fn def(self) -> &'static ViewDef {
        VIEWS.iter().find(|d| d.view == self).expect("every view has a row in VIEWS")
    }

    pub fn label(self) -> &'static str {
        self.def().label
    }

    pub fn figure(self) -> &'static str {
        self.def().figure
    }

    pub fn needs_course_runs(self) -> bool {
        self.def().course_runs
    }
}

/// A guided view's state: its jobs run on their own threads, and the window takes what they
/// finished each frame.
pub trait Flow {
    /// Take what the flow's jobs finished (a result may change the workbench: a fitted effect's
    /// parameters, a notice).
    fn poll(&mut self, wb: &mut Workbench);
    /// A job of the flow is running: the window keeps repainting.
    fn running(&self) -> bool;
}

/// The guided flows' states, one per guided view.
#[derive(Default)]
pub struct Flows {
    pub sensitivity: sensitivity::State,
    pub gsa: gsa::State,
    pub tuning: tuning::State,
    pub diagnose: diagnose::State,
    /// "From log to simulator": the fit with validation of the car flow.
    pub car_flow: car_flow::State,
    pub drive: drive::State,
}

impl Flows {
    pub fn all_mut(&mut self) -> [&mut dyn Flow; 6] {
        [&mut self.sensitivity, &mut self.gsa, &mut self.tuning, &mut self.diagnose, &mut self.car_flow, &mut self.drive]
    }

    pub fn all(&self) -> [&dyn Flow; 6] {
        [&self.sensitivity, &self.gsa, &self.tuning, &self.diagnose, &self.car_flow, &self.drive]
    }

    pub fn running(&self) -> bool {
        self.all().iter().any(|f| f.running())
    }
}

/// Carry out a view's actions after its drawing. When there were any the pass is drawn again at
/// once (its input is not replayed), so what a click did (a started job's Cancel button, a new
/// selection) shows in the same frame rather than the next.
pub(crate) fn apply_after_drawing<A>(ui: &egui::Ui, actions: Vec<A>, mut apply: impl FnMut(A)) {
    if actions.is_empty() {
        return;
    }
    for a in actions {
        apply(a);
    }
    ui.ctx().request_discard("a view's actions changed the state it draws");
    ui.ctx().request_repaint();
}

/// Draw `view`.
pub fn show(view: View, ui: &mut egui::Ui, flows: &mut Flows, wb: &mut Workbench) {
    (view.def().show)(ui, flows, wb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_view_has_one_row() {
        for d in &VIEWS {
            assert_eq!(VIEWS.iter().filter(|e| e.view == d.view).count(), 1, "{:?} has one row", d.view);
        }
        let labels: std::collections::BTreeSet<_> = VIEWS.iter().map(|d| d.label).collect();
        assert_eq!(labels.len(), VIEWS.len(), "tab labels are distinct (tests click them)");
    }
}
