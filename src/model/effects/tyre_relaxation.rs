//! `tyre_relaxation` (MODEL.md §12): the lateral force lags the slip angle over a relaxation length,
//! sigma dalpha_eff/dt + vx alpha_eff = vx alpha. A state-carrying effect: the relaxed slips are
//! states of the model core (`ix::ALPHA_F`, `ix::ALPHA_R`), which calls [`decay_rate`] and bounds
//! its step by the decay (`Model::max_step_at`).

use super::{EffectDef, Evidence, Signal, Signature, Slot};
use crate::model::param_def::{P, ParamDecl, Values};

const SLOT: usize = Slot::tyre_relaxation as usize;

/// Smallest relaxation length a fit searches, m: below it the effect is indistinguishable from off
/// on 100 Hz data and the replay step it needs would be tiny.
pub const MIN_FITTED_RELAXATION_M: f64 = 0.05;

/// Shortest non-zero tyre relaxation length, m. The relaxed slip decays at vx/sigma; below this the
/// integration step it needs (`Model::max_step_at`) would fall under the smallest step the
/// simulations take.
pub const MIN_RELAXATION_LENGTH_M: f64 = 1e-3;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "relaxation_length",
    symbol: "sigma",
    unit: "m",
    min: 0.0,
    max: 5.0,
    meaning: "Tyre relaxation length (both axles): the lateral force lags the slip angle over this distance.",
    lateral: true,
    fit_min: Some(MIN_FITTED_RELAXATION_M),
    tunable: false,
    search: None,
    alias: None,
    plausible: Some(|_| (0.1, 1.5, "a car tyre's relaxation length is 0.2-1 m")),
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const RelaxationLength: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "tyre_relaxation",
    params: &[P::RelaxationLength],
    typical: &[0.4],
    physics: "sigma d(alpha_eff)/dt + v alpha_eff = v alpha, per axle, v = max(vx, 1 m/s); the forces use alpha_eff",
    explanation: "A tyre builds lateral force only after rolling about one relaxation length: force, lateral acceleration and aligning torque lag the steering more at low speed.",
    touches: &[Signal::LatAcc, Signal::Torque],
    calibration: false,
    measure: None,
    signature,
    companions: &[],
    start: None,
    validate: Some(validate),
};

/// A relaxation length is 0 (off) or long enough to simulate.
fn validate(p: &Values) -> Result<(), String> {
    let sigma = p[P::RelaxationLength];
    if sigma > 0.0 && sigma < MIN_RELAXATION_LENGTH_M {
        return Err(format!(
            "relaxation_length = {sigma} m is too short to simulate: use 0 (the effect off) or at least {MIN_RELAXATION_LENGTH_M} m (real tyres: 0.1-1 m)"
        ));
    }
    Ok(())
}

/// Rate at which the relaxed slip follows the geometric one, 1/s: dalpha_eff/dt = rate (alpha -
/// alpha_eff), with the slip angles' max(vx, 1 m/s) (MODEL.md §4).
#[inline]
pub fn decay_rate(vx: f64, sigma: f64) -> f64 {
    vx.max(1.0) / sigma
}

/// The ay residual regressed on -ay' in the slowest and fastest speed bands (a lag), and pooled on
/// -ay'/v (whose coefficient is a length).
fn signature(f: &Evidence) -> Signature {
    let (lo, hi) = f.speed_extremes();
    let neg_rate: Vec<Vec<f64>> = f.ay_sim_rate.iter().map(|r| r.iter().map(|v| -v).collect()).collect();
    let ay_res = f.ay_res_slices();
    let (tau_lo, tau_hi) = (f.regress_band(lo.0, &neg_rate, &ay_res), f.regress_band(hi.0, &neg_rate, &ay_res));
    let xs: Vec<Vec<f64>> =
        neg_rate.iter().zip(&f.speed).map(|(r, v)| r.iter().zip(v).map(|(a, s)| a / (s / 3.6).max(1.0)).collect()).collect();
    let (sigma, r) = f.regress_ay(&xs);
    let lags = format!("{:.0} ms at {:.0} km/h and {:.0} ms at {:.0} km/h", 1e3 * tau_lo, lo.1, 1e3 * tau_hi, hi.1);
    Signature {
        present: format!("the measured lateral acceleration lags the model by {lags} (correlation {r:.2}): a lag that shrinks with speed, as a tyre relaxation length of {sigma:.2} m gives"),
        absent: format!("no lag of the lateral acceleration that shrinks with speed ({lags})"),
        agrees: tau_lo > 0.0 && tau_lo > tau_hi,
    }
}
