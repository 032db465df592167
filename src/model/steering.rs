//! Electric power steering (paper eqs. 16-23, Fig. 7; MODEL.md §5), with the `speed_assist` divisor
//! of §12 (`effects/speed_assist.rs`); Js of eq. 16 is what the `wheel_inertia` effect switches on.
//!
//! The steering wheel angle theta is an input (a recording, or the driver model). The torsion bar
//! of stiffness ks and damping bs connects it to the pinion; the rack (mass mr, damping br) is pushed
//! by the pinion torque plus assist and held back by the aligning moment of the front tyres.

use super::effects::rack_friction;
use super::effects::speed_assist::assist_divisor;
use super::params::{Params, P};

/// Smooth-step assist map (MODEL.md §5 choice for Fig. 7): zero below Tmin, cubic Hermite rise to Tmax
/// at |Ts| = Tmax, saturated beyond. Returns Tmap(Ts) in Nm (before the gain of eq. 18).
#[inline]
pub fn assist_map(ts: f64, t_min: f64, t_max: f64) -> f64 {
    let u = ((ts.abs() - t_min) / (t_max - t_min)).clamp(0.0, 1.0);
    ts.signum() * t_max * u * u * (3.0 - 2.0 * u)
}

/// Slope dTmap/dTs, used by the kinematic-limit inversion and the equilibrium solver.
#[inline]
pub fn assist_map_slope(ts: f64, t_min: f64, t_max: f64) -> f64 {
    let w = t_max - t_min;
    let u = (ts.abs() - t_min) / w;
    if u <= 0.0 || u >= 1.0 {
        0.0
    } else {
        t_max * 6.0 * u * (1.0 - u) / w
    }
}

/// sin(x): an odd Taylor polynomial to x^15 for |x| <= 0.5 rad (truncation below 3e-20, so
/// within rounding of the library sine; a road-wheel angle is never larger), to x^11 for
/// |x| <= 1/8 (truncation below 1e-20 relative: the wheel angles of a lane change), the library
/// sine beyond. Eq. 23 is evaluated four times per integration step, and the call was a tenth of it.
#[inline(always)]
pub fn small_sin(x: f64) -> f64 {
    let x2 = x * x;
    if x2 <= 1.0 / 64.0 {
        // Estrin's scheme: the three pairs side by side, a shorter chain of dependent operations
        // than Horner's (this is on the rack's path through every RK4 stage).
        let x4 = x2 * x2;
        let p01 = 1.0 - x2 * (1.0 / 6.0);
        let p23 = 1.0 / 120.0 - x2 * (1.0 / 5040.0);
        let p45 = 1.0 / 362_880.0 - x2 * (1.0 / 39_916_800.0);
        return x * (p01 + x4 * (p23 + x4 * p45));
    }
    if x.abs() > 0.5 {
        return x.sin();
    }
    // Horner in x^2 of sum (-1)^n x^(2n+1) / (2n+1)!, n = 0..7.
    let mut p = -1.0 / 1_307_674_368_000.0;
    for c in [1.0 / 6_227_020_800.0, -1.0 / 39_916_800.0, 1.0 / 362_880.0, -1.0 / 5040.0, 1.0 / 120.0, -1.0 / 6.0, 1.0] {
        p = p * x2 + c;
    }
    p * x
}

/// Steering coefficients, precomputed from [`Params`] once per run.
#[derive(Clone, Copy, Debug)]
pub struct Steering {
    pub ks: f64,
    pub bs: f64,
    pub rs: f64,
    pub mr: f64,
    pub br: f64,
    pub larm: f64,
    pub ltrail: f64,
    /// `pneumatic_trail` tp, m: the part of Ltrail that falls with the front tyres' sliding.
    pub tp: f64,
    pub llift: f64,
    pub t_min: f64,
    pub t_max: f64,
    pub gain: f64,
    /// `speed_assist` kv, s/m.
    pub kv: f64,
    /// `wheel_inertia` Js, kg m^2.
    pub js: f64,
    // Reciprocals for the hot loop.
    inv_rs: f64,
    inv_mr: f64,
    inv_larm: f64,
    inv_width: f64,
    /// 1/(Rs mr), br/mr, Ltrail/(Larm mr), Llift/(Larm mr): eq. 19's coefficients.
    acc_drive: f64,
    acc_damp: f64,
    acc_trail: f64,
    acc_lift: f64,
    /// tp/(Larm mr).
    acc_pneumatic: f64,
    /// `rack_friction` Fc, N (0: none).
    pub rack_friction: f64,
}

impl Steering {
    pub fn new(p: &Params) -> Self {
        Steering {
            ks: p[P::TorsionBarStiffness],
            bs: p[P::TorsionBarDamping],
            rs: p[P::PinionRadius],
            mr: p[P::RackMass],
            br: p[P::RackDamping],
            larm: p[P::SteeringArm],
            ltrail: p[P::SteerTrail],
            tp: p[P::PneumaticTrail],
            llift: p[P::LiftLever],
            t_min: p[P::AssistTMin],
            t_max: p[P::AssistTMax],
            gain: p[P::AssistGain],
            kv: p[P::AssistSpeedFactor],
            js: p[P::SteeringWheelInertia],
            inv_rs: 1.0 / p[P::PinionRadius],
            inv_mr: 1.0 / p[P::RackMass],
            inv_larm: 1.0 / p[P::SteeringArm],
            inv_width: 1.0 / (p[P::AssistTMax] - p[P::AssistTMin]),
            acc_drive: 1.0 / (p[P::PinionRadius] * p[P::RackMass]),
            acc_damp: p[P::RackDamping] / p[P::RackMass],
            acc_trail: p[P::SteerTrail] / (p[P::SteeringArm] * p[P::RackMass]),
            acc_lift: p[P::LiftLever] / (p[P::SteeringArm] * p[P::RackMass]),
            acc_pneumatic: p[P::PneumaticTrail] / (p[P::SteeringArm] * p[P::RackMass]),
            rack_friction: p[P::RackFriction],
        }
    }

    /// Torsion-bar torque, eq. 17.
    #[inline]
    pub fn torsion(&self, theta: f64, theta_dot: f64, xr: f64, xr_dot: f64) -> f64 {
        self.ks * (theta - xr * self.inv_rs) + self.bs * (theta_dot - xr_dot * self.inv_rs)
    }

    /// Assist torque, eq. 18 (with the `speed_assist` divisor, 1 when kv = 0).
    #[inline]
    pub fn assist(&self, ts: f64, vx: f64) -> f64 {
        // Same as `assist_map`, with the division by (Tmax - Tmin) precomputed, and the clamp as
        // branches: the torque stays on one side of Tmin or Tmax for many steps, so they are
        // predicted, and off the map's slope the result does not wait for u at all.
        let u = (ts.abs() - self.t_min) * self.inv_width;
        let a = if u <= 0.0 {
            0.0f64.copysign(ts)
        } else if u >= 1.0 {
            (self.gain * self.t_max).copysign(ts)
        } else {
            (self.gain * self.t_max * u * u * (3.0 - 2.0 * u)).copysign(ts)
        };
        if self.kv == 0.0 {
            a
        } else {
            a / assist_divisor(self.kv, vx)
        }
    }

    /// Road-wheel angle from rack travel, eq. 20.
    #[inline]
    pub fn wheel_angle(&self, xr: f64) -> f64 {
        xr * self.inv_larm
    }

    /// Highest eigenvalue magnitude of the rack mode (rad/s), at the steepest point of the assist
    /// map: the integrator picks its step from it.
    pub fn rack_mode_rate(&self) -> f64 {
        self.rack_mode_rate_between(0.0, f64::INFINITY)
    }

    /// Highest eigenvalue magnitude of the rack mode (rad/s) while |Ts| stays in [lo, hi] Nm: at the
    /// steepest point of the assist map in that band (the smooth step's slope 6 u (1 - u) Tmax / w
    /// peaks at u = 1/2). Below Tmin the assist adds nothing and the mode is the bare torsion bar's
    /// (about 27 Hz for the paper's car instead of 106 Hz at the steepest assist).
    pub fn rack_mode_rate_between(&self, lo: f64, hi: f64) -> f64 {
        let w = self.t_max - self.t_min;
        let slope = if w > 0.0 {
            let u_lo = ((lo - self.t_min) / w).clamp(0.0, 1.0);
            let u_hi = ((hi - self.t_min) / w).clamp(0.0, 1.0);
            let u = 0.5f64.clamp(u_lo, u_hi);
            6.0 * u * (1.0 - u) * self.t_max / w
        } else {
            0.0
        };
        let amp = 1.0 + self.gain * slope;
        let k = self.ks * amp * self.inv_rs * self.inv_rs;
        let c = self.bs * amp * self.inv_rs * self.inv_rs + self.br;
        let wn = (k * self.inv_mr).sqrt();
        let zeta_wn = 0.5 * c * self.inv_mr;
        // |lambda| = wn for an underdamped mode; the fast real root for an overdamped one.
        if zeta_wn <= wn {
            wn
        } else {
            zeta_wn + (zeta_wn * zeta_wn - wn * wn).sqrt()
        }
    }

    /// The aligning moment about the steer axes, eqs. 22-23: Talign = Ffy Ltrail_eff + Llift Ffz sin delta,
    /// with the trail Ltrail_eff = Ltrail - tp (1 - tau) of `pneumatic_trail` (`tau` the share of
    /// the pneumatic trail left, 1 without the effect).
    #[inline]
    pub fn aligning_moment(&self, ffy: f64, ffz: f64, delta: f64, tau: f64) -> f64 {
        ffy * (self.ltrail - self.tp * (1.0 - tau)) + self.llift * ffz * small_sin(delta)
    }

    /// Rack force from the aligning moment, eq. 21: Fr = Talign / Larm.
    #[inline]
    pub fn rack_force(&self, ffy: f64, ffz: f64, delta: f64, tau: f64) -> f64 {
        self.aligning_moment(ffy, ffz, delta, tau) * self.inv_larm
    }

    /// Rack acceleration, eq. 19 with the rack force of eqs. 21-23:
    /// xr'' = ((Ts + Tassist)/Rs - br xr' - (Ffy Ltrail_eff + Llift Ffz sin delta)/Larm) / mr,
    /// the constants multiplied out beforehand so the terms add side by side.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn rack_accel(&self, ts: f64, tassist: f64, xr_dot: f64, ffy: f64, ffz: f64, delta: f64, tau: f64, theta_dot: f64) -> f64 {
        let trail = self.acc_trail - self.acc_pneumatic * (1.0 - tau);
        let acc = (ts + tassist) * self.acc_drive - (self.acc_damp * xr_dot + (ffy * trail + ffz * self.acc_lift * small_sin(delta)));
        if self.rack_friction == 0.0 {
            acc
        } else {
            acc - rack_friction::friction_force(self.rack_friction, theta_dot) * self.inv_mr
        }
    }

    /// The rack's friction force at the steering-wheel rate `theta_dot`, N (`rack_friction`; 0
    /// without it).
    #[inline]
    pub fn rack_friction_force(&self, theta_dot: f64) -> f64 {
        if self.rack_friction == 0.0 {
            0.0
        } else {
            rack_friction::friction_force(self.rack_friction, theta_dot)
        }
    }

    /// Driver torque, eq. 16: Td = Ts + Js theta'' (the sensor effects, column friction among them,
    /// are added by `effects::SensorModel`).
    #[inline]
    pub fn driver_torque(&self, ts: f64, theta_ddot: f64) -> f64 {
        ts + self.js * theta_ddot
    }

    /// Torsion torque in the rigid-torsion-bar limit (MODEL.md §11 step A): with xr = Rs theta the rack
    /// equation 19 gives Ts + Tassist(Ts) = Rs (mr xr'' + br xr' + Fr); the left side is strictly
    /// increasing in Ts, so it has one root, found by safeguarded Newton.
    pub fn rigid_torsion(&self, required: f64, vx: f64) -> f64 {
        let f = |ts: f64| ts + self.assist(ts, vx) - required;
        let (mut lo, mut hi) = if required >= 0.0 { (0.0, required) } else { (required, 0.0) };
        let mut ts = required / (1.0 + self.gain / assist_divisor(self.kv, vx)).max(1.0);
        for _ in 0..60 {
            let fx = f(ts);
            if fx.abs() <= 1e-12 * (1.0 + required.abs()) {
                break;
            }
            if fx > 0.0 {
                hi = ts;
            } else {
                lo = ts;
            }
            let slope = 1.0 + self.gain * assist_map_slope(ts, self.t_min, self.t_max) / assist_divisor(self.kv, vx);
            let next = ts - fx / slope;
            ts = if next > lo && next < hi { next } else { 0.5 * (lo + hi) };
        }
        ts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assist_map_shape() {
        assert_eq!(assist_map(0.5, 0.7, 8.0), 0.0);
        assert_eq!(assist_map(-0.69, 0.7, 8.0), 0.0);
        assert!((assist_map(8.0, 0.7, 8.0) - 8.0).abs() < 1e-12);
        assert!((assist_map(20.0, 0.7, 8.0) - 8.0).abs() < 1e-12);
        // Midpoint of the smooth step is half the maximum, odd symmetric.
        assert!((assist_map(4.35, 0.7, 8.0) - 4.0).abs() < 1e-12);
        assert!((assist_map(-4.35, 0.7, 8.0) + 4.0).abs() < 1e-12);
        // Slope against a central difference.
        let h = 1e-6;
        let num = (assist_map(3.0 + h, 0.7, 8.0) - assist_map(3.0 - h, 0.7, 8.0)) / (2.0 * h);
        assert!((num - assist_map_slope(3.0, 0.7, 8.0)).abs() < 1e-6);
    }

    #[test]
    fn small_sin_matches_the_library_sine() {
        for i in -1000..=1000 {
            let x = i as f64 * 1e-3;
            assert!((small_sin(x) - x.sin()).abs() <= 2.0 * f64::EPSILON * x.abs().max(1e-300), "{x}");
        }
    }

    #[test]
    fn rigid_torsion_inverts_the_assist() {
        let s = Steering::new(&Params::nominal());
        for req in [-80.0, -10.0, -0.3, 0.0, 0.5, 3.0, 12.0, 90.0] {
            let ts = s.rigid_torsion(req, 10.0);
            assert!((ts + s.assist(ts, 10.0) - req).abs() < 1e-9, "req {req}: ts {ts}");
        }
    }
}
