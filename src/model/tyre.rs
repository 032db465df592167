//! Tyre lateral force (paper eqs. 4-8, MODEL.md §3), with the `tyre_saturation`, `axle_balance`
//! and `long_load_transfer` effects of §12 (`effects/tyre_saturation.rs`, `effects/axle_balance.rs`,
//! `effects/long_load_transfer.rs`).
//!
//! The paper evaluates the Magic Formula friction coefficient at a reference slip angle (eq. 4) and
//! uses the resulting *linear* cornering stiffness per axle (eqs. 7-8). Static axle loads (eq. 5)
//! are used throughout (the stiffnesses here are the static ones); the `long_load_transfer` effect
//! scales each axle's force law with its load at the instant ([`AxleTyre::force_at_load`]).

use super::effects::{axle_balance, tyre_saturation};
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
    /// Peak force D Fz at the static axle load, N (`tyre_saturation`: the force never exceeds it).
    pub peak: f64,
    /// `tyre_saturation` shape kappa (0 = the paper's linear tyre, no peak).
    pub kappa: f64,
    /// Magic Formula shape factor Cpac.
    shape: f64,
    /// C / (D Fz), 1/rad: the demand x per slip.
    demand: f64,
}

impl AxleTyre {
    /// An axle of cornering stiffness `stiffness` (N/rad) carrying the static load `load` (N).
    pub fn new(stiffness: f64, load: f64, p: &Params) -> Self {
        let peak = p[P::PacejkaD] * load;
        AxleTyre { stiffness, peak, kappa: p[P::Saturation], shape: p[P::PacejkaC], demand: stiffness / peak }
    }

    /// Fy = C alpha (the paper's linear tyre), or with `tyre_saturation`
    /// D Fz [(1 - kappa) sat(x) + kappa mf(x)] at x = C alpha / (D Fz): the same slope on centre,
    /// and never more than the peak D Fz.
    #[inline]
    pub fn force(&self, alpha: f64) -> f64 {
        if self.kappa == 0.0 {
            self.stiffness * alpha
        } else {
            self.peak * tyre_saturation::normalised_force(self.kappa, self.shape, self.demand * alpha)
        }
    }

    /// The force at `lambda` times the static axle load (`long_load_transfer`): on-centre slope
    /// C lambda^n and, with saturation, the peak D Fz lambda in proportion to the load;
    /// `s` is the stiffness factor lambda^n (`LoadTransfer::stiffness_factor`).
    #[inline]
    pub fn force_at_load(&self, alpha: f64, lambda: f64, s: f64) -> f64 {
        if self.kappa == 0.0 {
            self.stiffness * s * alpha
        } else {
            let peak = self.peak * lambda;
            peak * tyre_saturation::normalised_force(self.kappa, self.shape, self.demand * s / lambda * alpha)
        }
    }

    /// The slip at which the axle gives the force `fy` (N) at its static load, on the rising part
    /// of the curve: None beyond its peak (`tyre_saturation`), fy / C for the linear tyre.
    pub fn slip_for(&self, fy: f64) -> Option<f64> {
        if self.kappa == 0.0 {
            return Some(fy / self.stiffness);
        }
        if fy.abs() > self.peak {
            return None;
        }
        // The curve rises up to the Magic Formula's peak demand (a plateau for Cpac <= 1).
        let x_peak = if self.shape > 1.0 { self.shape * (std::f64::consts::FRAC_PI_2 / self.shape).tan() } else { 50.0 };
        let (mut lo, mut hi) = (0.0, x_peak / self.demand);
        let target = fy.abs();
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.force(mid) < target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some((0.5 * (lo + hi)).copysign(fy))
    }

    /// How far the slip is towards full sliding in the brush model, theta = C |alpha| / (3 D Fz)
    /// at `lambda` times the static load with the stiffness factor `s` = lambda^n (1 at the
    /// sliding slip; `pneumatic_trail` reads it).
    #[inline]
    pub fn sliding(&self, alpha: f64, lambda: f64, s: f64) -> f64 {
        self.demand * (s / lambda) * alpha.abs() * (1.0 / 3.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_keeps_the_on_centre_slope_and_falls_off() {
        for kappa in [0.5, 1.0] {
            let p = Params::nominal().with(P::Saturation, kappa);
            let t = AxleTyre::new(50_000.0, 7_000.0, &p);
            let lin = AxleTyre::new(50_000.0, 7_000.0, &Params::nominal());
            let a = 1e-5;
            assert!((t.force(a) / lin.force(a) - 1.0).abs() < 1e-6);
            // At x = 0.794 the Magic Formula gives 0.676 (sin(1.7 atan(0.467))), 85 % of linear.
            assert!(t.force(0.1) < (1.0 - 0.1 * kappa) * lin.force(0.1));
            assert_eq!(t.force(-0.05), -t.force(0.05));
            // The peak is D Fz = 0.9 x 7000 N, reached at the Magic Formula's peak demand
            // x = Cpac tan(pi / (2 Cpac)) = 1.7 tan(0.92400) = 1.7 x 1.32421 = 2.25116 (hand
            // calculation), i.e. at alpha = 2.25116 x 6300 / 50000 = 0.283646 rad.
            let peak = (1..20_000).map(|i| t.force(i as f64 * 5e-5)).fold(0.0f64, f64::max);
            assert!((peak / 6300.0 - 1.0).abs() < 1e-6, "kappa {kappa}: peak {peak}");
            assert!((t.force(0.283646) / 6300.0 - 1.0).abs() < 1e-9, "{}", t.force(0.283646));
            // Beyond it the force falls, towards (1 - kappa) + kappa sin(Cpac pi/2) of the peak.
            assert!(t.force(1.0) < t.force(0.283646));
        }
    }

    #[test]
    fn the_peak_is_the_axle_s_own_friction_whatever_its_stiffness() {
        // axle_balance raises the rear stiffness, not its grip: the same load and D give the same
        // peak at any stiffness (issue 35: the rear's peak had scaled with 1 + k).
        let p = Params::nominal().with(P::Saturation, 0.5);
        let soft = AxleTyre::new(40_000.0, 5_000.0, &p);
        let stiff = AxleTyre::new(1.44 * 40_000.0, 5_000.0, &p);
        let peak = |t: &AxleTyre| (1..20_000).map(|i| t.force(i as f64 * 5e-5)).fold(0.0f64, f64::max);
        assert!(
            (peak(&soft) / 4_500.0 - 1.0).abs() < 1e-6 && (peak(&stiff) / 4_500.0 - 1.0).abs() < 1e-6,
            "{} {}",
            peak(&soft),
            peak(&stiff)
        );
    }
}
