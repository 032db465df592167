//! `sensor_offsets` (MODEL.md §12): constant zero offsets of the steering-angle sensor, the lateral
//! accelerometer and the torque sensor, measured = true + offset. A pure measurement effect.

use super::{EffectDef, Evidence, Measured, Signal, Signature, Slot, Truth};
use crate::model::param_def::{G, P, ParamDecl, Values};

const SLOT: usize = Slot::sensor_offsets as usize;

/// |t| of a straight-line residual mean (batch means, `Evidence::straight_means`) beyond which it
/// is an offset: under "no offset" |t| exceeds 4 with a probability of about 1e-4 per band.
pub const MIN_OFFSET_T: f64 = 4.0;

pub const PARAMS: &[ParamDecl] = &[
    ParamDecl {
        name: "angle_offset",
        symbol: "theta0",
        unit: "rad",
        min: -0.5,
        max: 0.5,
        meaning: "Zero offset of the steering angle sensor.",
        lateral: true,
        fit_min: None,
        tunable: false,
        search: None,
        alias: Some("angle_offset"),
        plausible: None,
    },
    ParamDecl {
        name: "lat_acc_offset",
        symbol: "ay0",
        unit: "m/s^2",
        min: -5.0,
        max: 5.0,
        meaning: "Zero offset of the lateral accelerometer.",
        lateral: true,
        fit_min: None,
        tunable: false,
        search: None,
        alias: Some("lat_acc_offset"),
        plausible: None,
    },
    ParamDecl {
        name: "torque_offset",
        symbol: "Td0",
        unit: "Nm",
        min: -10.0,
        max: 10.0,
        meaning: "Zero offset of the steering torque sensor.",
        lateral: false,
        fit_min: None,
        tunable: true,
        search: None,
        alias: Some("torque_offset"),
        plausible: None,
    },
];

#[allow(non_upper_case_globals)]
impl P {
    pub const AngleOffset: P = P::of_effect(SLOT, 0);
    pub const LatAccOffset: P = P::of_effect(SLOT, 1);
    pub const TorqueOffset: P = P::of_effect(SLOT, 2);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "sensor_offsets",
    params: &[P::AngleOffset, P::LatAccOffset, P::TorqueOffset],
    typical: &[0.01, 0.1, 0.2],
    physics: "measured = true + offset, for the angle, ay and Td",
    explanation: "A sensor reads a constant non-zero value when the true signal is zero (a misaligned steering wheel, a tilted accelerometer, a drifting torque amplifier): the loops shift off the origin.",
    touches: &[Signal::Angle, Signal::LatAcc, Signal::Torque],
    calibration: false,
    measure: Some(measure),
    signature,
    companions: &[],
    start: None,
    validate: None,
};

fn measure(p: &Values, _: &Truth, m: &mut Measured) {
    m.theta += p[P::AngleOffset];
    m.lat_acc += p[P::LatAccOffset];
    m.torque += p[P::TorqueOffset];
}

/// The residuals' means on the straights, where the model reads zero, per speed band, tested against
/// their batch standard errors. Per band, because the replay turns an angle offset into a lateral
/// acceleration and a torque that grow with speed and can cancel another offset at one speed, never
/// at all of them.
fn signature(f: &Evidence) -> Signature {
    let ay = f.straight_means(&f.ay_res_slices());
    let td = if f.has_torque() { f.straight_means(&f.td_res_slices()) } else { Vec::new() };
    let list = |v: &[(f64, f64, f64)], scale: f64, unit: &str, digits: usize| -> String {
        v.iter().map(|(s, m, t)| format!("{:.prec$} {unit} at {s:.0} km/h (t = {t:.1})", m * scale, prec = digits)).collect::<Vec<_>>().join(", ")
    };
    let td_text = if td.is_empty() { String::new() } else { format!("; the torque residual {}", list(&td, 1.0, "Nm", 3)) };
    let means = format!("on the straights the lateral-acceleration residual averages {}{td_text}", list(&ay, 1.0 / G, "g", 4));
    let beyond = |v: &[(f64, f64, f64)]| v.iter().any(|&(_, _, t)| t.abs() >= MIN_OFFSET_T);
    Signature {
        present: format!("{means} where the model reads zero: constant sensor offsets"),
        absent: format!("no offset beyond the noise: {means}"),
        agrees: beyond(&ay) || beyond(&td),
    }
}
