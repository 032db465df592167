//! Single-track (bicycle) vehicle (paper eqs. 9-15, MODEL.md §4) and the measurement-side effects of
//! §12 that act on the accelerometer (`accel_offset`, `body_roll`).
//!
//! Assumptions, as in the paper: constant forward speed given from outside (never integrated),
//! small angles (cos delta = 1), linear slip angles, static axle loads, no load transfer.

use super::params::{Params, G, P};
use super::tyre::{axle_loads, effective_cornering_stiffness, AxleTyre};

/// Roll mode of the `body_roll` effect (MODEL.md §12): fixed 1.5 Hz, damping ratio 0.5.
pub const ROLL_FREQ_HZ: f64 = 1.5;
pub const ROLL_DAMPING_RATIO: f64 = 0.5;

/// Vehicle coefficients, precomputed once per run.
#[derive(Clone, Copy, Debug)]
pub struct Vehicle {
    pub m: f64,
    pub iz: f64,
    pub lf: f64,
    pub lr: f64,
    /// Static front axle load, N (used by the lift torque, eq. 23).
    pub ffz: f64,
    pub front: AxleTyre,
    pub rear: AxleTyre,
    /// `tyre_relaxation` length sigma, m (0: forces follow the slip angle instantly).
    pub sigma: f64,
    pub xa: f64,
    pub kphi: f64,
    // Reciprocals: the derivative is called ~10^5 times a run and divisions dominate its latency.
    inv_m: f64,
    inv_iz: f64,
}

impl Vehicle {
    pub fn new(p: &Params) -> Self {
        let (cf, cr) = effective_cornering_stiffness(p);
        let (ffz, _) = axle_loads(p);
        Vehicle {
            m: p[P::Mass],
            iz: p[P::YawInertia],
            lf: p[P::CgToFront],
            lr: p[P::CgToRear],
            ffz,
            front: AxleTyre::new(cf, p),
            rear: AxleTyre::new(cr, p),
            sigma: p[P::RelaxationLength],
            xa: p[P::AccelOffset],
            kphi: p[P::RollGradient],
            inv_m: 1.0 / p[P::Mass],
            inv_iz: 1.0 / p[P::YawInertia],
        }
    }

    /// Axle slip angles (eq. 10-11), with max(vx, 1 m/s) in the division (MODEL.md §4 choice).
    #[inline]
    pub fn slip_angles(&self, delta: f64, vy: f64, r: f64, vx: f64) -> (f64, f64) {
        let inv_v = 1.0 / vx.max(1.0);
        (delta - (vy + self.lf * r) * inv_v, -(vy - self.lr * r) * inv_v)
    }

    /// Lateral and yaw accelerations from the axle forces (eqs. 12-13): (ay, dr/dt).
    #[inline]
    pub fn accelerations(&self, ffy: f64, fry: f64) -> (f64, f64) {
        ((ffy + fry) * self.inv_m, (self.lf * ffy - self.lr * fry) * self.inv_iz)
    }

    /// Roll acceleration of the `body_roll` effect: phi'' = w^2 (kphi ay - phi) - 2 zeta w phi'.
    #[inline]
    pub fn roll_accel(&self, ay: f64, phi: f64, phi_dot: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * ROLL_FREQ_HZ;
        w * w * (self.kphi * ay - phi) - 2.0 * ROLL_DAMPING_RATIO * w * phi_dot
    }

    /// What a body-fixed accelerometer ahead of the CG reads (before a sensor offset):
    /// ay + xa dr/dt + g phi.
    #[inline]
    pub fn measured_lat_acc(&self, ay: f64, r_dot: f64, phi: f64) -> f64 {
        ay + self.xa * r_dot + G * phi
    }

    /// Understeer gradient K (s^2/m... as rad per m/s^2): delta = L/R + K ay in steady state.
    pub fn understeer_gradient(&self) -> f64 {
        let l = self.lf + self.lr;
        self.m * (self.lr * self.rear.stiffness - self.lf * self.front.stiffness) / (l * self.front.stiffness * self.rear.stiffness)
    }

    /// Closed-form steady-state lateral acceleration per wheel angle of the linear single-track
    /// model: ay/delta = vx^2 / (L + K vx^2).
    pub fn steady_state_gain(&self, vx: f64) -> f64 {
        vx * vx / (self.lf + self.lr + self.understeer_gradient() * vx * vx)
    }
}
