//! `sensor_calibration` (MODEL.md §12): the gains of the torque sensor and the accelerometer and
//! the gyro's bias, Td_measured = exp(gT) (Td + Td0), ay_measured = exp(ga) (ay + ay0),
//! r_measured = r + r0. A calibration term, not physics a car lacks (`EffectDef::calibration`).

use super::{EffectDef, Evidence, Measured, Signal, Signature, Slot, Truth};
use crate::model::param_def::{P, ParamDecl, Values};

const SLOT: usize = Slot::sensor_calibration as usize;

pub const PARAMS: &[ParamDecl] = &[
    ParamDecl {
        name: "torque_gain_log",
        symbol: "ln gT",
        unit: "-",
        min: -12.0,
        max: 12.0,
        meaning: "Natural log of the torque sensor's gain: measured = exp(gT) (true + torque_offset); a channel in raw counts has a large gain.",
        lateral: false,
        fit_min: None,
        tunable: false,
        search: None,
        alias: Some("torque_scale"),
        plausible: None,
    },
    ParamDecl {
        name: "lat_acc_gain_log",
        symbol: "ln ga",
        unit: "-",
        min: -1.0,
        max: 1.0,
        meaning: "Natural log of the lateral accelerometer's gain: measured = exp(ga) (true + lat_acc_offset).",
        lateral: true,
        fit_min: None,
        tunable: false,
        search: None,
        alias: Some("lat_acc_scale"),
        plausible: None,
    },
    ParamDecl {
        name: "yaw_rate_bias",
        symbol: "r0",
        unit: "rad/s",
        min: -0.2,
        max: 0.2,
        meaning: "Zero offset (bias) of the yaw-rate gyro: measured = true + r0.",
        lateral: true,
        fit_min: None,
        tunable: false,
        search: None,
        alias: Some("yaw_rate_bias"),
        plausible: None,
    },
];

#[allow(non_upper_case_globals)]
impl P {
    pub const TorqueGainLog: P = P::of_effect(SLOT, 0);
    pub const LatAccGainLog: P = P::of_effect(SLOT, 1);
    pub const YawRateBias: P = P::of_effect(SLOT, 2);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "sensor_calibration",
    params: &[P::TorqueGainLog, P::LatAccGainLog, P::YawRateBias],
    typical: &[0.1, 0.02, 0.002],
    physics: "Td_measured = exp(gT) (Td + Td0); ay_measured = exp(ga) (ay + ay0); r_measured = r + r0",
    explanation: "A sensor's gain is not what its unit says (a torque channel in raw counts, an amplifier set wrong, an accelerometer's scale error), or a gyro reads a constant bias at rest.",
    touches: &[Signal::LatAcc, Signal::Torque],
    calibration: true,
    measure: Some(measure),
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// Applied after every other term (the last slot of the registry but test-only ones).
fn measure(p: &Values, _: &Truth, m: &mut Measured) {
    m.lat_acc *= p[P::LatAccGainLog].exp();
    m.torque *= p[P::TorqueGainLog].exp();
    m.yaw_rate += p[P::YawRateBias];
}

/// The torque residual regressed on the simulated torque (a gain error scales it); the diagnosis
/// never proposes a calibration term, so this serves reports of a fit.
fn signature(f: &Evidence) -> Signature {
    let (g, r) = f.regress_td(&f.td_sim);
    Signature {
        present: format!("the torque residual is {:+.1} % of the simulated torque (correlation {r:.2}): a torque sensor gain error", 100.0 * g),
        absent: format!("the torque residual does not scale with the simulated torque ({:+.1} %, correlation {r:.2})", 100.0 * g),
        agrees: r.abs() >= super::evidence::MIN_CORRELATION,
    }
}
