//! Fixed-step classical Runge-Kutta (RK4), and [`advance`]: the model's state over one
//! interval of given inputs.
//!
//! Why RK4 with a chosen step rather than an implicit scheme: the only stiff mode is the rack
//! (docs/MODEL.md §5), and its rate depends on the assist slope: about 27 Hz with no assist (|Ts|
//! below Tmin) and 106 Hz at the steepest point of the map for the paper's car. Measured on the
//! Table 8 grid, bounding each step by a fixed factor over that mode's rate *for the torque band
//! the step can reach* keeps RK4 accurate where a slow lane change spends most of its time below
//! Tmin, with one or two steps per 10 ms driver period instead of five:
//! - the closed loop (`closed_loop.rs`, [`advance`]) uses `Model::local_max_step`,
//!   `RACK_STEP_FACTOR` = 1.75 over the band's rate; every metric of the Table 8 grid stays within
//!   1.2e-3 relative of a 0.25 ms reference (`tests/integrator_accuracy.rs`, limit 2e-3);
//! - the replay keeps the global bound `Model::max_step_at` (1.5 over the steepest-slope rate, at
//!   most 2 ms): its input comes from a recording at any rate, and its fits compare residuals
//!   at the measurement floor.
//!
//! Each RK4 step costs four allocation-free derivative calls; halving the step is tested in
//! `tests/conformance.rs` (limit 1 %, MODEL.md §5).

use crate::model::{Input, Model, State};

/// Default (largest) integration step of the replay, s.
pub const DEFAULT_DT: f64 = 2e-3;

/// Smallest step the automatic step choice goes down to, s. A parameter set stiffer than this
/// resolves (rack mode above ~10 kHz) is not a steering system; it is run at this step and, being
/// unstable there, reported as diverged instead of stalling the program.
pub const MIN_DT: f64 = 20e-6;

/// One RK4 step of length `dt`. `f(tau, x)` returns dx/dt at `tau` in [0, dt] after the start of
/// the step (so the caller can interpolate its inputs).
#[inline(always)]
pub fn rk4_step<const N: usize>(x: &[f64; N], dt: f64, mut f: impl FnMut(f64, &[f64; N]) -> [f64; N]) -> [f64; N] {
    let k1 = f(0.0, x);
    let k2 = f(0.5 * dt, &axpy(x, 0.5 * dt, &k1));
    let k3 = f(0.5 * dt, &axpy(x, 0.5 * dt, &k2));
    let k4 = f(dt, &axpy(x, dt, &k3));
    let mut out = *x;
    for i in 0..N {
        out[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

#[inline(always)]
fn axpy<const N: usize>(x: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
    let mut out = *x;
    for i in 0..N {
        out[i] += a * k[i];
    }
    out
}

/// Advance the model's state by `h` seconds under inputs that go linearly from `u0` (at the start)
/// to `u1` (at the end): the stepping call for a co-simulation master (an FMU's doStep) or any
/// caller with its own time loop. Substeps are RK4 at the closed loop's bound for the torsion
/// torque band around the start (`Model::local_max_step`, docs/MODEL.md §5), so any `h` is
/// integrated stably; the state is not checked (see `sim::check_state` for the divergence bounds).
pub fn advance(model: &Model, x: &State, u0: &Input, u1: &Input, h: f64) -> State {
    if h.is_nan() || h <= 0.0 {
        return *x;
    }
    let ts = model.outputs(x, u0).torsion.abs().max(model.outputs(x, u1).torsion.abs());
    let bound = model.local_max_step(0.0f64.max(ts - 0.5), ts + 0.5, u0.vx.abs().max(u1.vx.abs())).max(MIN_DT);
    let n = (h / bound - 1e-9).ceil().max(1.0) as usize;
    let dt = h / n as f64;
    let lerp = |a: f64, b: f64, f: f64| a + f * (b - a);
    let at = |f: f64| Input {
        theta: lerp(u0.theta, u1.theta, f),
        theta_dot: lerp(u0.theta_dot, u1.theta_dot, f),
        theta_ddot: lerp(u0.theta_ddot, u1.theta_ddot, f),
        vx: lerp(u0.vx, u1.vx, f),
        ax: lerp(u0.ax, u1.ax, f),
        bank_accel: lerp(u0.bank_accel, u1.bank_accel, f),
    };
    let mut s = *x;
    for j in 0..n {
        let f0 = j as f64 / n as f64;
        s = rk4_step(&s, dt, |tau, st| model.derivatives(st, &at(f0 + tau / h)));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Params, NX};

    #[test]
    fn advance_settles_on_the_static_equilibrium_and_splits_consistently() {
        // A constant 30 deg steering wheel angle at 50 km/h: two seconds of 10 ms doSteps end on
        // the Newton equilibrium of the model, and one 20 ms call equals two 10 ms calls closely.
        let model = Model::new(&Params::nominal()).unwrap();
        let u = Input { theta: 30f64.to_radians(), vx: 50.0 / 3.6, ..Input::default() };
        let eq = model.equilibrium(&u);
        let mut x = [0.0; NX];
        for _ in 0..400 {
            x = advance(&model, &x, &u, &u, 0.01);
        }
        for i in [crate::model::ix::VY, crate::model::ix::R, crate::model::ix::XR] {
            assert!((x[i] - eq[i]).abs() < 1e-6 * (1.0 + eq[i].abs()), "state {i}: {} vs {}", x[i], eq[i]);
        }
        let ramp = Input { theta: 0.2, theta_dot: 2.0, ..u };
        let one = advance(&model, &x, &u, &ramp, 0.02);
        let mid = Input { theta: 0.5 * (u.theta + 0.2), theta_dot: 1.0, ..u };
        let two = advance(&model, &advance(&model, &x, &u, &mid, 0.01), &mid, &ramp, 0.01);
        assert!((one[crate::model::ix::XR] - two[crate::model::ix::XR]).abs() < 1e-3 * one[crate::model::ix::XR].abs());
    }

    /// What `Model::max_step` says of its bound: at omega h = 1.5, RK4 on x'' = -omega^2 x
    /// advances the phase by 1.5 rad less 1.4 % and keeps 94 % of the amplitude per step (from
    /// the amplification factor 1 - z^2/2 + z^4/24 + i (z - z^3/6), z = 1.5: 0.0859 + 0.9375 i).
    #[test]
    fn rk4_phase_and_amplitude_at_the_replay_step_bound() {
        let (w, h) = (666.0, 1.5 / 666.0);
        let x = rk4_step(&[1.0, 0.0], h, |_, s| [s[1], -w * w * s[0]]);
        let (re, im) = (x[0], -x[1] / w);
        let phase_err = 1.0 - im.atan2(re) / 1.5;
        let amp = re.hypot(im);
        assert!((phase_err - 0.0137).abs() < 5e-4, "phase error {phase_err}");
        assert!((amp - 0.9414).abs() < 5e-4, "amplitude {amp}");
    }

    #[test]
    fn fourth_order_on_an_oscillator() {
        // x'' = -x from (1, 0): exact cos t. Halving the step must cut the error ~16x.
        let run = |dt: f64| {
            let n = (1.0 / dt).round() as usize;
            let mut x = [1.0, 0.0];
            for _ in 0..n {
                x = rk4_step(&x, dt, |_, s| [s[1], -s[0]]);
            }
            (x[0] - 1f64.cos()).abs()
        };
        let (e1, e2) = (run(0.1), run(0.05));
        assert!(e1 / e2 > 14.0 && e1 / e2 < 18.0, "ratio {}", e1 / e2);
    }
}
