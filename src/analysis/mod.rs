//! Analyses over the model: closed-loop evaluation of the course, the sensitivity table, tuning,
//! comparison with recordings, fitting and diagnosis.

pub mod compare;
pub mod diagnose;
pub mod evaluate;
pub mod events;
pub mod fit;
pub mod gap;
pub mod gsa;
pub mod residual;
pub mod road;
pub mod segments;
pub mod sensitivity;
pub mod tune;
pub mod who_steers;

pub use evaluate::{evaluate_course, CourseResult};
