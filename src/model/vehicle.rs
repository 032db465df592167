//! Single-track (bicycle) vehicle (paper eqs. 9-15, MODEL.md §4). The accelerometer's effects of
//! §12 (`accel_offset`, `body_roll`) live in `effects/`.
//!
//! Assumptions, as in the paper: constant forward speed given from outside (never integrated),
//! small angles (cos delta = 1), linear slip angles, static axle loads; the `long_load_transfer`
//! effect moves load between the axles with the longitudinal acceleration (an input, like vx).

use super::effects::long_load_transfer::LoadTransfer;
use super::params::{Params, P};
use super::tyre::{axle_loads, effective_cornering_stiffness, AxleTyre};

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
    /// `long_load_transfer` (None when off).
    pub load_transfer: Option<LoadTransfer>,
    // Reciprocals: the derivative is called ~10^5 times a run and divisions dominate its latency.
    inv_m: f64,
    inv_iz: f64,
}

impl Vehicle {
    pub fn new(p: &Params) -> Self {
        let (cf, cr) = effective_cornering_stiffness(p);
        let (ffz, frz) = axle_loads(p);
        Vehicle {
            m: p[P::Mass],
            iz: p[P::YawInertia],
            lf: p[P::CgToFront],
            lr: p[P::CgToRear],
            ffz,
            front: AxleTyre::new(cf, ffz, p),
            rear: AxleTyre::new(cr, frz, p),
            sigma: p[P::RelaxationLength],
            load_transfer: LoadTransfer::new(p[P::EffectiveCgHeight], p[P::CgToFront], p[P::CgToRear], p[P::TyreLoadSensitivity]),
            inv_m: 1.0 / p[P::Mass],
            inv_iz: 1.0 / p[P::YawInertia],
        }
    }

    /// Axle slip angles (eq. 9), with max(vx, 1 m/s) in the division (MODEL.md §4 choice).
    #[inline]
    pub fn slip_angles(&self, delta: f64, vy: f64, r: f64, vx: f64) -> (f64, f64) {
        let inv_v = 1.0 / vx.max(1.0);
        (delta - (vy + self.lf * r) * inv_v, -(vy - self.lr * r) * inv_v)
    }

    /// Axle lateral forces at the slips the forces use and the front axle load the lift torque
    /// sees (eq. 23), at the longitudinal acceleration `ax`: (Ffy, Fry, Ffz). Static loads unless
    /// `long_load_transfer` is on.
    #[inline(always)]
    pub fn forces(&self, af: f64, ar: f64, ax: f64) -> (f64, f64, f64) {
        match &self.load_transfer {
            None => (self.front.force(af), self.rear.force(ar), self.ffz),
            Some(lt) => {
                let (lf, lr) = lt.factors(ax);
                let (sf, sr) = (lt.stiffness_factor(lf), lt.stiffness_factor(lr));
                (self.front.force_at_load(af, lf, sf), self.rear.force_at_load(ar, lr, sr), self.ffz * lf)
            }
        }
    }

    /// The front tyres' sliding fraction theta = Cf |alpha_f| / (3 Dpac Ffz) of the brush model at
    /// the load of the instant (`pneumatic_trail`).
    #[inline]
    pub fn front_sliding(&self, af: f64, ax: f64) -> f64 {
        match &self.load_transfer {
            None => self.front.sliding(af, 1.0, 1.0),
            Some(lt) => {
                let lf = lt.factors(ax).0;
                self.front.sliding(af, lf, lt.stiffness_factor(lf))
            }
        }
    }

    /// Lateral and yaw accelerations from the axle forces (eqs. 12-13): (ay, dr/dt).
    #[inline]
    pub fn accelerations(&self, ffy: f64, fry: f64) -> (f64, f64) {
        ((ffy + fry) * self.inv_m, (self.lf * ffy - self.lr * fry) * self.inv_iz)
    }
}
