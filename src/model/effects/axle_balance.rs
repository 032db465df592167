//! `axle_balance` (MODEL.md §12): extra rear cornering stiffness per unit load (understeer),
//! Cr' = Cr (1 + k). `tyre::effective_cornering_stiffness` calls [`rear_stiffness`].

use super::{EffectDef, Evidence, Signal, Signature, Slot};
use crate::model::param_def::{P, ParamDecl, Values};

const SLOT: usize = Slot::axle_balance as usize;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "rear_stiffness_ratio",
    symbol: "k",
    unit: "-",
    min: -0.9,
    max: 5.0,
    meaning: "Extra rear cornering stiffness per unit load (understeer): Cr' = Cr (1 + k).",
    lateral: true,
    fit_min: None,
    tunable: false,
    search: None,
    alias: None,
    plausible: None,
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const RearStiffnessRatio: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "axle_balance",
    params: &[P::RearStiffnessRatio],
    typical: &[0.3],
    physics: "Cr' = Cr (1 + k), front unchanged",
    explanation: "Real cars understeer: the rear axle is stiffer per unit load than the front, so the car needs more steering for the same lateral acceleration, more so at speed, and its yaw rate per steering angle levels off at the characteristic speed.",
    touches: &[Signal::LatAcc, Signal::Torque],
    calibration: false,
    measure: None,
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// The rear axle's cornering stiffness with the effect, N/rad, from the baseline's (eq. 8).
#[inline]
pub fn rear_stiffness(cr: f64, p: &Values) -> f64 {
    cr * (1.0 + p[P::RearStiffnessRatio])
}

/// The ay residual per simulated ay in the slowest and fastest speed bands: understeer lowers the
/// steering sensitivity more at speed.
fn signature(f: &Evidence) -> Signature {
    let (lo, hi) = f.speed_extremes();
    let ay_res = f.ay_res_slices();
    let xs: Vec<Vec<f64>> = f.ay_sim.iter().zip(&f.speed).map(|(a, v)| a.iter().zip(v).map(|(x, s)| -x * (s / 3.6).powi(2)).collect()).collect();
    let (_, r) = f.regress_ay(&xs);
    let (glo, ghi) = (f.regress_band(lo.0, &f.ay_sim, &ay_res), f.regress_band(hi.0, &f.ay_sim, &ay_res));
    let trend = format!("{:+.1} % against the model at {:.0} km/h and {:+.1} % at {:.0} km/h", 100.0 * glo, lo.1, 100.0 * ghi, hi.1);
    Signature {
        present: format!("the measured lateral acceleration per steering angle is {trend} (correlation {r:.2}): the car understeers, more so with speed"),
        absent: format!("the steering sensitivity's deviation from the model does not fall with speed ({trend})"),
        agrees: ghi < glo,
    }
}
