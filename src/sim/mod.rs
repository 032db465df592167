//! Simulation: the integrator, the double lane change with the preview driver (closed loop) and
//! the open-loop replay of a recording.

pub mod closed_loop;
pub mod course;
pub mod driver;
pub mod integrator;
pub mod replay;
pub mod stepper;

pub use closed_loop::{simulate_course, simulate_course_pair, simulate_course_with_remnant, CourseRun, SimConfig};
pub use course::Course;
pub use replay::{replay, ReplayInput, ReplayRun};

use crate::model::{ix, ParamError, State};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error("the simulation diverged at t = {t:.3} s ({what}); the parameter set is unstable (check rack mass, assist gain and torsion bar stiffness)")]
    Diverged { t: f64, what: String },
    #[error("{0}")]
    Input(String),
}

/// Bounds a physically meaningful state never leaves; outside them (or at NaN) the run has diverged.
#[inline]
pub fn check_state(x: &State, t: f64) -> Result<(), SimError> {
    let bad = |what: &str| Err(SimError::Diverged { t, what: what.to_string() });
    if x.iter().any(|v| !v.is_finite()) {
        return bad("a state became NaN or infinite");
    }
    if x[ix::XR].abs() > 1.0 {
        return bad("rack travel beyond 1 m");
    }
    if x[ix::VY].abs() > 100.0 || x[ix::R].abs() > 50.0 {
        return bad("lateral velocity or yaw rate beyond any car's range");
    }
    Ok(())
}
