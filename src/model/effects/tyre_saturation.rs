//! `tyre_saturation` (MODEL.md §12): a blend from the linear tyre to the Magic Formula's fall-off,
//! Fy = C [(1-kappa) alpha + kappa mu(alpha)/(Bpac Cpac Dpac)]. The tyre law (`tyre::AxleTyre`)
//! calls [`blended_slip`].

use super::{EffectDef, Evidence, Signal, Signature, Slot};
use crate::model::param_def::{G, P, ParamDecl};
use crate::model::magic_formula::mu;

const SLOT: usize = Slot::tyre_saturation as usize;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "saturation",
    symbol: "kappa",
    unit: "-",
    min: 0.0,
    max: 1.0,
    meaning: "Blend from the linear tyre (0) to the Magic Formula fall-off at large slip (1).",
    lateral: true,
    fit_min: None,
    tunable: false,
    search: None,
    alias: None,
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const Saturation: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "tyre_saturation",
    params: &[P::Saturation],
    typical: &[0.5],
    physics: "Fy = C [(1 - kappa) alpha + kappa mu(alpha)/(Bpac Cpac Dpac)], per axle",
    explanation: "Real tyres lose stiffness at larger slip angles: lateral acceleration and aligning torque grow less than linearly at the peaks of the manoeuvre.",
    touches: &[Signal::LatAcc, Signal::Torque],
    calibration: false,
    measure: None,
    signature,    validate: None,
};

/// The slip the cornering stiffness multiplies, rad: (1-kappa) alpha + kappa mu(alpha)/(B C D),
/// the same slope on centre as the linear tyre (mu'(0) = B C D).
#[inline]
pub fn blended_slip(kappa: f64, b: f64, c: f64, d: f64, alpha: f64) -> f64 {
    let nl = mu(b, c, d, alpha) / (b * c * d);
    (1.0 - kappa) * alpha + kappa * nl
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
