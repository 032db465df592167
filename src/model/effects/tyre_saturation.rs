//! `tyre_saturation` (MODEL.md §3.1, §12): a tyre that cannot exceed its peak friction. With the
//! effect on, each axle's lateral force is its peak D Fz times a normalised curve of the linear
//! tyre's demand x = C alpha / (D Fz):
//!
//!   Fy = D Fz [(1 - kappa) sat(x) + kappa mf(x)],   mf(x) = sin(Cpac atan(x / Cpac)),
//!
//! where sat is the linear tyre clamped at its peak (a short quadratic fillet,
//! [`FILLET_HALF_WIDTH`], keeps it smooth) and mf the Magic Formula (Pacejka, *Tyre and Vehicle
//! Dynamics*, 3rd ed., eq. 4.49 with E = 0) with its stiffness factor set so that its slope at the
//! origin is the linear tyre's, mf'(0) = 1. Both parts have the linear tyre's slope C on centre
//! and the peak D Fz (mf's at x = Cpac tan(pi / (2 Cpac)), 2.25 for the paper's Cpac 1.7), so the
//! limit is D g at every kappa > 0; kappa sets how early the curve bends (the first term of the
//! fall-off is kappa times the Magic Formula's). The tyre law (`tyre::AxleTyre`) calls
//! [`normalised_force`].

use super::{EffectDef, Evidence, Signal, Signature, Slot};
use crate::model::param_def::{ParamDecl, Values, G, P};

const SLOT: usize = Slot::tyre_saturation as usize;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "saturation",
    symbol: "kappa",
    unit: "-",
    min: 0.0,
    max: 1.0,
    meaning: "How early the tyre's force bends towards its peak D Fz: 0 the paper's linear tyre, above 0 a tyre with a peak, 1 the Magic Formula's curve.",
    lateral: true,
    fit_min: None,
    tunable: false,
    search: None,
    alias: None,
    plausible: None,
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const Saturation: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "tyre_saturation",
    params: &[P::Saturation],
    typical: &[0.5],
    physics: "Fy = Dpac Fz [(1 - kappa) sat(x) + kappa sin(Cpac atan(x/Cpac))], x = C alpha/(Dpac Fz), sat = x clamped at 1, per axle: slope C on centre, peak Dpac Fz",
    explanation: "Real tyres lose stiffness at larger slip angles and cannot exceed their peak friction: lateral acceleration and aligning torque grow less than linearly at the peaks of the manoeuvre, and the car's grip ends at about Dpac g.",
    touches: &[Signal::LatAcc, Signal::Torque],
    calibration: false,
    measure: None,
    signature,
    // With a peak, the stiffness (through B) and the grip (D) are two things the data can tell apart.
    companions: &[P::PacejkaB, P::PacejkaD],
    start: Some(start),
    validate: None,
};

/// Half-width of the fillet that rounds the clamped linear tyre at its peak, in units of the
/// peak (choice): the clamp bends from 95 % to 105 % of the peak demand, so the force stays
/// smooth (RK4 keeps its order) and within 0.25 % of the peak of a hard clamp.
pub const FILLET_HALF_WIDTH: f64 = 0.05;

/// The linear tyre clamped at +-1 with a quadratic fillet of half-width [`FILLET_HALF_WIDTH`]:
/// x for |x| <= 1 - w, 1 - (1 + w - |x|)^2 / (4 w) up to 1 + w, 1 beyond (value and slope
/// continuous).
#[inline]
pub fn soft_clamp(x: f64) -> f64 {
    let w = FILLET_HALF_WIDTH;
    let a = x.abs();
    let y = if a <= 1.0 - w {
        a
    } else if a < 1.0 + w {
        let d = 1.0 + w - a;
        1.0 - d * d / (4.0 * w)
    } else {
        1.0
    };
    y.copysign(x)
}

/// The Magic Formula with unit slope at the origin and unit peak, sin(Cpac atan(x / Cpac)); at
/// Cpac > 2 the formula would turn negative at large slip, and is held at 0 there.
#[inline]
pub fn unit_magic_formula(cpac: f64, x: f64) -> f64 {
    let v = (cpac * (x / cpac).atan()).sin();
    if v * x < 0.0 {
        0.0
    } else {
        v
    }
}

/// The lateral force over the peak D Fz at the linear tyre's demand x = C alpha / (D Fz):
/// (1 - kappa) sat(x) + kappa mf(x). Slope 1 at the origin and peak 1 for every kappa in (0, 1]
/// (at mf's peak, x = Cpac tan(pi / (2 Cpac)), when Cpac > 1).
#[inline]
pub fn normalised_force(kappa: f64, cpac: f64, x: f64) -> f64 {
    (1.0 - kappa) * soft_clamp(x) + kappa * unit_magic_formula(cpac, x)
}

/// A tyre with a peak below the lateral acceleration the car reached cannot be fitted from the
/// linear tyre (any saturation caps the force there): the grip D starts 10 % above the largest
/// recorded lateral response, with B chosen so that the cornering stiffness (eq. 8) stays.
fn start(f: &Evidence, p: &Values) -> Vec<(P, f64)> {
    let peak = f.ay_res.iter().zip(&f.ay_sim).flat_map(|(r, s)| r.iter().zip(s).map(|(r, s)| (r + s).abs())).fold(0.0f64, f64::max) / G;
    let d = p[P::PacejkaD];
    if peak.is_nan() || peak <= 0.95 * d {
        return Vec::new();
    }
    let a = p[P::CorneringSlipRef];
    let coefficient = crate::model::magic_formula::mu(p[P::PacejkaB], p[P::PacejkaC], d, a) / a;
    let grip = 1.1 * peak;
    match crate::model::magic_formula::stiffness_factor_for(coefficient, grip, p[P::PacejkaC], a) {
        Some(b) => vec![(P::PacejkaD, grip), (P::PacejkaB, b)],
        None => Vec::new(),
    }
}

/// The ay residual regressed on -ay^3 (the first term of the fall-off).
fn signature(f: &Evidence) -> Signature {
    let amax = f.ay_sim.iter().flat_map(|v| v.iter()).fold(0.0f64, |m, v| m.max(v.abs())).max(1e-9);
    let xs: Vec<Vec<f64>> = f.ay_sim.iter().map(|v| v.iter().map(|a| -a * a * a / (amax * amax)).collect()).collect();
    let (c, r) = f.regress_ay(&xs);
    Signature {
        present: format!(
            "at the peaks ({:.2} g) the measured lateral acceleration falls {:.1} % short of the linear tyre's, growing with its cube (correlation {r:.2}): the tyres saturate",
            amax / G,
            100.0 * c
        ),
        absent: format!("no fall-off of the lateral acceleration at the peaks ({:.1} %, correlation with its cube {r:.2})", 100.0 * c),
        agrees: c > 0.0,
    }
}
