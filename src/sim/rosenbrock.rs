//! Verwer's ROS2, a linearly implicit two-stage W-method (docs/MODEL.md §5.5): L-stable, and of
//! order 2 whatever matrix stands in for the Jacobian. The closed loop uses it where the stiff
//! rack/torsion-bar mode would hold an explicit RK4 to a few milliseconds.
//!
//! With W = I - gamma h J, gamma = 1 + 1/sqrt 2, and the input's time dependence f_t:
//! ```text
//! W k1 = f(t, y) + gamma h f_t
//! W k2 = f(t + h, y + h k1) - 2 k1 - gamma h f_t
//! y+   = y + h (3/2 k1 + 1/2 k2)
//! ```
//! J is the rack block of `Model::rack_jacobian` (identity rows elsewhere), so each step is two
//! derivative calls and a 2x2 solve; allocation-free.

use crate::model::{ix, Input, Model, State};

/// gamma = 1 + 1/sqrt(2): the L-stable choice.
pub const GAMMA: f64 = 1.0 + std::f64::consts::FRAC_1_SQRT_2;

/// One ROS2 step of length `h` from `x`; `u0` and `u1` are the inputs at the start and at the end
/// of the step.
#[inline(always)]
pub fn ros2_step(model: &Model, x: &State, u0: &Input, u1: &Input, h: f64) -> State {
    let j = model.rack_jacobian(x, u0);
    let gh = GAMMA * h;
    // W's rack block and its inverse (det >= 1 for a damped, stiffened rack).
    let (w00, w01, w10, w11) = (1.0 - gh * j.a[0][0], -gh * j.a[0][1], -gh * j.a[1][0], 1.0 - gh * j.a[1][1]);
    let inv_det = 1.0 / (w00 * w11 - w01 * w10);
    let solve = |k: &mut State| {
        let (b0, b1) = (k[ix::XR], k[ix::XR_DOT]);
        k[ix::XR] = (w11 * b0 - w01 * b1) * inv_det;
        k[ix::XR_DOT] = (w00 * b1 - w10 * b0) * inv_det;
    };
    let ft = gh * j.dt;
    let mut k1 = model.derivatives(x, u0);
    k1[ix::XR_DOT] += ft;
    solve(&mut k1);
    let mut x1 = *x;
    for i in 0..x1.len() {
        x1[i] += h * k1[i];
    }
    let mut k2 = model.derivatives(&x1, u1);
    for i in 0..k2.len() {
        k2[i] -= 2.0 * k1[i];
    }
    k2[ix::XR_DOT] -= ft;
    solve(&mut k2);
    let mut out = *x;
    for i in 0..out.len() {
        out[i] += h * (1.5 * k1[i] + 0.5 * k2[i]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Params, NX};

    /// Order 2 on the model itself: a constant steering ramp from the straight at 50 km/h,
    /// integrated for 0.5 s at 10, 5 and 2.5 ms against RK4 at 0.05 ms. Halving the step divides
    /// the error of the yaw rate by about 4 (second order), and the 10 ms step is stable although
    /// the rack mode (666 rad/s at the steepest assist) is 3.8 times RK4's limit there.
    #[test]
    fn second_order_and_stable_across_the_rack_mode() {
        let model = Model::new(&Params::nominal()).unwrap();
        let vx = 50.0 / 3.6;
        let input = |t: f64| Input { theta: 0.5 * t * t, theta_dot: t, theta_ddot: 1.0, vx };
        let end = 0.5;
        let run = |h: f64, rk4: bool| {
            let n = (end / h).round() as usize;
            let mut x = [0.0; NX];
            for k in 0..n {
                let t = k as f64 * h;
                x = if rk4 {
                    crate::sim::integrator::rk4_step(&x, h, |tau, s| model.derivatives(s, &input(t + tau)))
                } else {
                    ros2_step(&model, &x, &input(t), &input(t + h), h)
                };
            }
            x
        };
        let reference = run(0.05e-3, true);
        let err = |h: f64| {
            let x = run(h, false);
            (x[ix::R] - reference[ix::R]).abs() / reference[ix::R].abs()
        };
        let (e1, e2, e3) = (err(10e-3), err(5e-3), err(2.5e-3));
        assert!(e1 < 0.05, "10 ms step: yaw rate off by {e1:.2e} (relative)");
        for (a, b) in [(e1, e2), (e2, e3)] {
            assert!(a / b > 3.0 && a / b < 5.5, "error ratio {} for halving the step ({e1:.2e}, {e2:.2e}, {e3:.2e})", a / b);
        }
    }
}
