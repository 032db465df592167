//! Multi-point preview driver (paper section 4; MODEL.md §7).
//!
//! Formulation (the one MODEL.md §7 verifies, after MacAdam 1981 and Sharp et al. 2000):
//! - The driver knows the car: an internal *linear* single-track model with the simulated car's own
//!   mass, inertia, axle positions, cornering stiffnesses (including `axle_balance`) and steering
//!   ratio, at the run's constant speed vx. Its states are z = [vy, r, psi, Y, delta_a], where
//!   delta_a is the driver's own view of the road-wheel angle with a neuromuscular lag
//!   delta_a' = (delta_c - delta_a) / 0.1 s.
//! - Every 10 ms the driver picks the constant road-wheel command delta_c that minimises
//!   sum_i (Yd(X + vx tau_i) - Y_pred(tau_i))^2 for tau_i = 0.2, 0.4, ..., 1.2 s. Because the
//!   internal model is linear and time-invariant, Y_pred(tau_i) = phi_i . z0 + gamma_i delta_c with
//!   phi_i, gamma_i from the matrix exponential of the augmented system [[A, B], [0, 0]] tau_i,
//!   computed once per run; the least-squares optimum is closed-form:
//!   delta_c = sum gamma_i (Yd_i - phi_i . z0) / sum gamma_i^2.
//! - The steering wheel follows theta' = (theta_c - theta) / 0.1 s with theta_c = (Larm/Rs) delta_c.
//!   Since both lags are 0.1 s, delta_a = theta / ratio exactly, so delta_a is read from theta.
//!
//! The gains (preview times, lags) are fixed, never retuned per parameter set.

use nalgebra::SMatrix;

use super::course::{Course, PathAhead};
use crate::model::tyre::effective_cornering_stiffness;
use crate::model::{ix, Params, State, P};

/// Preview times, s.
pub const PREVIEW_TIMES: [f64; 6] = [0.2, 0.4, 0.6, 0.8, 1.0, 1.2];
/// Neuromuscular lag of the driver's arms, s (both the internal delta_a and the steering wheel).
pub const LAG: f64 = 0.1;
/// Interval between driver decisions, s.
pub const UPDATE_PERIOD: f64 = 0.01;

/// A driver who knows one car at one constant speed.
#[derive(Clone, Debug)]
pub struct PreviewDriver {
    /// The desired path at the preview points (evenly spaced: see the test below).
    path: PathAhead,
    ratio: f64,
    /// Y row of exp(A tau_i) for each preview time.
    phi: [[f64; 5]; PREVIEW_TIMES.len()],
    /// Y response to a unit constant command at each preview time.
    gamma: [f64; PREVIEW_TIMES.len()],
    gamma_sq: f64,
}

impl PreviewDriver {
    pub fn new(params: &Params, vx: f64, course: &Course) -> Self {
        let (cf, cr) = effective_cornering_stiffness(params);
        let (m, iz) = (params[P::Mass], params[P::YawInertia]);
        let (lf, lr) = (params[P::CgToFront], params[P::CgToRear]);
        let v = vx.max(1.0);
        // Augmented 6x6 [A B; 0 0] over z = [vy, r, psi, Y, delta_a, delta_c].
        let mut a = SMatrix::<f64, 6, 6>::zeros();
        a[(0, 0)] = -(cf + cr) / (m * v);
        a[(0, 1)] = (lr * cr - lf * cf) / (m * v) - vx;
        a[(0, 4)] = cf / m;
        a[(1, 0)] = (lr * cr - lf * cf) / (iz * v);
        a[(1, 1)] = -(lf * lf * cf + lr * lr * cr) / (iz * v);
        a[(1, 4)] = lf * cf / iz;
        a[(2, 1)] = 1.0;
        a[(3, 0)] = 1.0;
        a[(3, 2)] = vx;
        a[(4, 4)] = -1.0 / LAG;
        a[(4, 5)] = 1.0 / LAG;
        let mut phi = [[0.0; 5]; PREVIEW_TIMES.len()];
        let mut gamma = [0.0; PREVIEW_TIMES.len()];
        // The preview times are 1, 2, ... times the first (tested below), so exp(A tau_i) is the
        // i-th power of exp(A tau_1): one matrix exponential and products, a tenth of the
        // driver's set-up, which a sweep pays once per run.
        let step = (a * PREVIEW_TIMES[0]).exp();
        let mut e = SMatrix::<f64, 6, 6>::identity();
        for i in 0..PREVIEW_TIMES.len() {
            e *= step;
            for j in 0..5 {
                phi[i][j] = e[(3, j)];
            }
            gamma[i] = e[(3, 5)];
        }
        let gamma_sq = gamma.iter().map(|g| g * g).sum();
        let path = course.path_ahead(vx * PREVIEW_TIMES[0], vx * (PREVIEW_TIMES[1] - PREVIEW_TIMES[0]));
        PreviewDriver { path, ratio: params.steering_ratio(), phi, gamma, gamma_sq }
    }

    /// Steering wheel angle command theta_c (rad) for the current vehicle state and wheel angle.
    #[inline]
    pub fn command(&self, x: &State, theta: f64) -> f64 {
        let z = [x[ix::VY], x[ix::R], x[ix::PSI], x[ix::Y], theta / self.ratio];
        let targets = self.path.at::<{ PREVIEW_TIMES.len() }>(x[ix::X]);
        let mut num = 0.0;
        for ((phi, gamma), target) in self.phi.iter().zip(&self.gamma).zip(targets) {
            let free: f64 = phi.iter().zip(&z).map(|(p, z)| p * z).sum();
            num += gamma * (target - free);
        }
        self.ratio * num / self.gamma_sq
    }
}

#[cfg(test)]
mod tests {
    use super::PREVIEW_TIMES;

    /// `PathAhead` takes the preview points as evenly spaced, and `PreviewDriver::new` as multiples of the first.
    #[test]
    fn preview_times_are_evenly_spaced() {
        let step = PREVIEW_TIMES[1] - PREVIEW_TIMES[0];
        for (k, t) in PREVIEW_TIMES.iter().enumerate() {
            assert!((t - (PREVIEW_TIMES[0] + k as f64 * step)).abs() < 1e-12, "{t}");
        }
        // `PreviewDriver::new` takes powers of exp(A tau_1).
        assert!((PREVIEW_TIMES[0] - step).abs() < 1e-12);
    }
}
