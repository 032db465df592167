//! `accel_offset` (MODEL.md §12): an accelerometer ahead of the centre of gravity also reads the
//! yaw acceleration times its distance, ay_measured = ay + xa dr/dt. A pure measurement effect.

use super::evidence::MIN_CORRELATION;
use super::{EffectDef, Evidence, Measured, Signal, Signature, Slot, Truth};
use crate::model::param_def::{P, ParamDecl, Values};

const SLOT: usize = Slot::accel_offset as usize;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "accel_offset",
    symbol: "xa",
    unit: "m",
    min: -5.0,
    max: 5.0,
    meaning: "Accelerometer position ahead of the centre of gravity.",
    lateral: true,
    fit_min: None,
    tunable: false,
    search: None,
    alias: None,
    plausible: Some(|p| {
        let l = p[P::CgToFront] + p[P::CgToRear];
        (-l, l, "a car's accelerometer sits within its wheelbase")
    }),
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const AccelOffset: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "accel_offset",
    params: &[P::AccelOffset],
    typical: &[0.5],
    physics: "ay_measured = ay + xa dr/dt",
    explanation: "The accelerometer is not at the centre of gravity: it also measures the yaw acceleration times its distance ahead, so the measured lateral acceleration leads (or lags) during steering reversals.",
    touches: &[Signal::LatAcc],
    calibration: false,
    measure: Some(measure),
    signature,
    companions: &[],
    start: None,
    validate: None,
};

fn measure(p: &Values, t: &Truth, m: &mut Measured) {
    m.lat_acc += p[P::AccelOffset] * t.yaw_accel;
}

/// The ay residual regressed on the yaw acceleration: the sensor may sit ahead or behind, so the
/// statistic is the correlation's size, not its sign.
fn signature(f: &Evidence) -> Signature {
    let (xa, r) = f.regress_ay(&f.yaw_acc);
    let side = if xa >= 0.0 { "ahead of" } else { "behind" };
    Signature {
        present: format!(
            "the lateral-acceleration residual follows the yaw acceleration (correlation {r:.2}, {:.2} m per rad/s^2), as an accelerometer {side} the centre of gravity reads",
            xa.abs()
        ),
        absent: format!("the lateral-acceleration residual hardly follows the yaw acceleration (correlation {r:.2})"),
        agrees: r.abs() >= MIN_CORRELATION,
    }
}
