//! Linearisation of the rack (docs/MODEL.md §5.5): what the closed loop's linearly implicit
//! step needs to treat the stiff rack/torsion-bar mode implicitly.

use super::steering::assist_map_slope;
use super::{ix, Input, Model, SteeringMode, State};

/// The rack rows of the Jacobian at one state and input.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RackJacobian {
    /// d(xr', xr'')/d(xr, xr'), row-major.
    pub a: [[f64; 2]; 2],
    /// d(xr'')/dt through the input theta(t): the torsion bar's ks theta' + bs theta''.
    pub dt: f64,
}

impl Model {
    /// The rack block of the Jacobian (eqs. 17-23 differentiated; MODEL.md §5.5): the torsion bar
    /// and the assist at the map's slope at the current Ts, the rack damping, and the aligning
    /// moment's stiffness through the front tyre's on-centre cornering stiffness (its dependence on
    /// xr; with relaxation the force follows a relaxed slip state instead, so only the lift term is
    /// left). The couplings to vy and r and the tyre's fall-off are left out: the W-method's order
    /// holds for any matrix, and those terms are not stiff. Zero in the kinematic mode.
    pub fn rack_jacobian(&self, x: &State, u: &Input) -> RackJacobian {
        if self.mode == SteeringMode::Kinematic {
            return RackJacobian::default();
        }
        let st = &self.steering;
        let ts = st.torsion(u.theta, u.theta_dot, x[ix::XR], x[ix::XR_DOT]);
        let mut gain = st.gain * assist_map_slope(ts, st.t_min, st.t_max);
        if st.kv != 0.0 {
            gain /= 1.0 + st.kv * u.vx;
        }
        let amp = 1.0 + gain;
        let (inv_rs, inv_mr, inv_larm) = (1.0 / st.rs, 1.0 / st.mr, 1.0 / st.larm);
        let delta = x[ix::XR] * inv_larm;
        let tyre = if self.relax { 0.0 } else { self.vehicle.front.stiffness * st.ltrail };
        // d Fr / d xr = (Cf Ltrail + Llift Ffz cos delta) / Larm^2.
        let dfr = (tyre + st.llift * self.vehicle.ffz * (1.0 - 0.5 * delta * delta)) * inv_larm * inv_larm;
        let k = amp * st.ks * inv_rs * inv_rs + dfr;
        let c = amp * st.bs * inv_rs * inv_rs + st.br;
        RackJacobian {
            a: [[0.0, 1.0], [-k * inv_mr, -c * inv_mr]],
            dt: amp * inv_rs * inv_mr * (st.ks * u.theta_dot + st.bs * u.theta_ddot),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Params, NX};

    /// The analytic rack block against central differences of `Model::derivatives`, inside the
    /// assist band (where the slope matters) and below Tmin, with the linear tyre.
    #[test]
    fn rack_jacobian_matches_central_differences() {
        let model = Model::new(&Params::nominal()).unwrap();
        for (theta, theta_dot) in [(0.5, 0.3), (0.02, -0.1), (-0.3, 1.0)] {
            let u = Input { theta, theta_dot, theta_ddot: -theta_dot / 0.1, vx: 50.0 / 3.6 };
            let mut x = [0.0; NX];
            x[ix::XR] = theta * 0.011 * 0.97;
            x[ix::XR_DOT] = 0.001;
            let j = model.rack_jacobian(&x, &u);
            for (col, s) in [(0, ix::XR), (1, ix::XR_DOT)] {
                let h = 1e-7;
                let (mut xp, mut xm) = (x, x);
                xp[s] += h;
                xm[s] -= h;
                let num = (model.derivatives(&xp, &u)[ix::XR_DOT] - model.derivatives(&xm, &u)[ix::XR_DOT]) / (2.0 * h);
                let rel = (num - j.a[1][col]).abs() / num.abs().max(1.0);
                // The lift term's cos is expanded to second order: 1e-4 relative at 0.1 rad.
                assert!(rel < 1e-4, "theta {theta}: column {col}: {} vs {num}", j.a[1][col]);
            }
            // Time derivative through theta(t) at constant theta'' (= d/dt of theta').
            let h = 1e-6;
            let at = |d: f64| Input { theta: theta + d * theta_dot + 0.5 * d * d * u.theta_ddot, theta_dot: theta_dot + d * u.theta_ddot, ..u };
            let num = (model.derivatives(&x, &at(h))[ix::XR_DOT] - model.derivatives(&x, &at(-h))[ix::XR_DOT]) / (2.0 * h);
            assert!((num - j.dt).abs() < 1e-5 * num.abs().max(1.0), "d/dt: {} vs {num}", j.dt);
        }
    }
}
