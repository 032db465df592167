//! Tyre lateral force (paper eqs. 4-8, MODEL.md §3), with the `tyre_saturation`, `axle_balance`
//! and `long_load_transfer` effects of §12 (`effects/tyre_saturation.rs`, `effects/axle_balance.rs`,
//! `effects/long_load_transfer.rs`).
//!
//! The paper evaluates the Magic Formula friction coefficient at a reference slip angle (eq. 4) and
//! uses the resulting *linear* cornering stiffness per axle (eqs. 7-8). Static axle loads (eq. 5)
//! are used throughout (the stiffnesses here are the static ones); the `long_load_transfer` effect
//! scales each axle's force law with its load at the instant ([`AxleTyre::force_at_load`]).

use super::effects::{axle_balance, long_load_transfer, tyre_saturation};
use super::params::{Params, G, P};

pub use super::magic_formula::mu;

/// Static front and rear axle loads Ffz = m g lr / L, Frz = m g lf / L (eq. 5), N.
pub fn axle_loads(p: &Params) -> (f64, f64) {
    let l = p.wheelbase();
    let w = p[P::Mass] * G;
    (w * p[P::CgToRear] / l, w * p[P::CgToFront] / l)
}

/// Baseline cornering stiffnesses Cf, Cr = mu(alpha_ref) Fz / alpha_ref (eqs. 7-8), N/rad.
/// The `axle_balance` effect is not applied here; see [`effective_cornering_stiffness`].
pub fn cornering_stiffness(p: &Params) -> (f64, f64) {
    let (ffz, frz) = axle_loads(p);
    let a = p[P::CorneringSlipRef];
    let m = mu(p[P::PacejkaB], p[P::PacejkaC], p[P::PacejkaD], a);
    (m * ffz / a, m * frz / a)
}

/// Cornering stiffnesses including the `axle_balance` effect (Cr' = Cr (1 + k)).
pub fn effective_cornering_stiffness(p: &Params) -> (f64, f64) {
    let (cf, cr) = cornering_stiffness(p);
    (cf, axle_balance::rear_stiffness(cr, p))
}

/// An axle's lateral force law, precomputed for the hot loop.
#[derive(Clone, Copy, Debug)]
pub struct AxleTyre {
    /// Cornering stiffness C, N/rad.
    pub stiffness: f64,
    /// `tyre_saturation` blend kappa (0 = the paper's linear tyre).
    pub kappa: f64,
    b: f64,
    c: f64,
    d: f64,
}

impl AxleTyre {
    pub fn new(stiffness: f64, p: &Params) -> Self {
        AxleTyre { stiffness, kappa: p[P::Saturation], b: p[P::PacejkaB], c: p[P::PacejkaC], d: p[P::PacejkaD] }
    }

    /// Fy = C [(1-kappa) alpha + kappa mu(alpha)/(B C D)]: the same slope on centre as the linear
    /// tyre (mu'(0) = B C D), with the Magic Formula's fall-off at large slip.
    #[inline]
    pub fn force(&self, alpha: f64) -> f64 {
        if self.kappa == 0.0 {
            self.stiffness * alpha
        } else {
            self.stiffness * tyre_saturation::blended_slip(self.kappa, self.b, self.c, self.d, alpha)
        }
    }

    /// The force at `lambda` times the static axle load (`long_load_transfer`): on-centre slope
    /// C lambda^n and, with saturation, peak force in proportion to the load (`loaded_slip`).
    #[inline]
    pub fn force_at_load(&self, alpha: f64, lambda: f64) -> f64 {
        self.stiffness * long_load_transfer::loaded_slip(self.kappa, self.b, self.c, self.d, alpha, lambda)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_keeps_the_on_centre_slope_and_falls_off() {
        let p = Params::nominal().with(P::Saturation, 1.0);
        let t = AxleTyre::new(50_000.0, &p);
        let lin = AxleTyre::new(50_000.0, &Params::nominal());
        let a = 1e-5;
        assert!((t.force(a) / lin.force(a) - 1.0).abs() < 1e-6);
        assert!(t.force(0.1) < 0.9 * lin.force(0.1));
        assert_eq!(t.force(-0.05), -t.force(0.05));
    }
}
