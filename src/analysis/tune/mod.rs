//! Comparison of a car with the model at the metric level (paper section 5.1, Fig. 11) and the
//! guided tuning step (the paper's Sim nominal -> Sim A -> Sim B, made systematic).
//!
//! Comparison: every recorded run of the car gives its metrics at its mean speed and cone distance;
//! the model drives the same course at those same mean speeds ("the test speed used for the
//! simulation was the mean speed from the recorded tests"); RMS errors are reported per metric
//! (steering sensitivity and lat. acc. range over all runs, torque gradient per cone distance).
//!
//! Proposal: the metric residuals, each metric scaled by its current RMS error (floored by the
//! recordings' repeatability) so that every metric's relative improvement weighs alike, are
//! matched by a linear model built from the sensitivity of every tunable Table 5 parameter at the
//! recorded conditions (the sensitivity table used as a Jacobian, one +10 % finite difference per
//! parameter). The step uses the smallest subset of at most three parameters that does the job
//! (exhaustive search over subsets; one more parameter only if it removes another 10 % of the
//! misfit), each bounded to +-35 % per step. When every metric's error is already
//! at the repeatability of the recordings, the proposal is "no change needed".

mod comparison;
mod proposal;
mod session;

pub use comparison::{
    car_runs, compare, lat_acc_noise_std, runs_for_step, speed_fits, CarRun, Comparison, Control, RmsErrors, RunComparison, SpeedFits,
    CANCELLED,
};
pub use proposal::{misfit, propose, Change, Proposal};
pub use session::{apply, auto_tune, start_session, step_name, take_step, TuningRun, TuningStep};

use crate::model::{P, TABLE5};

/// Parameters a tuning step may change: Table 5 without the mass (a car is weighed, not tuned;
/// letting the mass absorb a torque mismatch would make the simulator's dynamics wrong).
pub fn tunable() -> Vec<P> {
    TABLE5.iter().copied().filter(|&p| p != P::Mass).collect()
}

/// Largest change of one parameter in one step, fraction.
pub const MAX_STEP: f64 = 0.35;
/// At most this many parameters change in one step.
pub const MAX_PARAMS_PER_STEP: usize = 3;
/// A parameter enters the step only if it removes this fraction of the initial misfit.
pub const MIN_GAIN: f64 = 0.10;
