//! Open-loop stepping of the model over one interval: the shared core of the replay of a recording
//! and of the FMU's `fmi2DoStep` (docs/MODEL.md §5), so both advance with the same RK4 step bound.

use super::integrator::{rk4_step, MIN_DT};
use crate::model::{Input, Model, State, NX};

/// Number of equal RK4 sub-steps for an interval of length `h`: the step is at most `dt_max`, at
/// most the model's own bound at the fastest speed `vx_max` driven (`Model::max_step_at`), and at
/// least `MIN_DT`.
#[inline]
pub fn substeps(model: &Model, h: f64, dt_max: f64, vx_max: f64) -> usize {
    (h / dt_max.min(model.max_step_at(vx_max)).max(MIN_DT) - 1e-9).ceil().max(1.0) as usize
}

/// Advance `x` over an interval of length `h` in `sub` equal RK4 steps. `input(f)` gives the input at
/// the fraction `f` in [0, 1] of the interval (the caller interpolates or extrapolates its samples).
/// Allocation-free.
#[inline(always)]
pub fn advance(model: &Model, x: &State, h: f64, sub: usize, input: impl Fn(f64) -> Input) -> State {
    let dt = h / sub as f64;
    let mut x = *x;
    for j in 0..sub {
        let f0 = j as f64 / sub as f64;
        x = rk4_step::<NX>(&x, dt, |tau, s| model.derivatives(s, &input(f0 + tau / h)));
    }
    x
}
