//! `road_bank` (MODEL.md §4.2, §12.2): the road is banked (or has crossfall), so gravity has a
//! component along it, g sin(bank), that pushes the car sideways. The accelerometer reads the
//! tyres' forces (a specific force) and does not see that push, while the gyro sees the turn it
//! makes: on a road banked into a curve the car turns more than its lateral acceleration says,
//! ay = v r + dvy/dt - g sin(bank).
//!
//! The bank is an input of the model (`Input::bank_accel`): the FMU's `road_bank_angle`, or in a
//! replay the profile a diagnosis estimated from the recording itself (`analysis::road`: the slow
//! part of (v r - ay)/g that the base model leaves, as a smooth function of the distance driven).
//! The effect's parameter scales that profile: 0 a level road, 1 the estimate.

use super::{EffectDef, Evidence, Signal, Signature, Slot};
use crate::model::param_def::{ParamDecl, G, P};

const SLOT: usize = Slot::road_bank as usize;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "road_bank",
    symbol: "wb",
    unit: "-",
    min: 0.0,
    max: 2.0,
    meaning: "Share of the road bank estimated from the recording that the replay applies (0: a level road, 1: the estimate; the FMU takes the bank as its input road_bank_angle).",
    lateral: true,
    fit_min: None,
    tunable: false,
    search: Some((0.0, 2.0)),
    alias: None,
    plausible: None,
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const RoadBank: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "road_bank",
    params: &[P::RoadBank],
    typical: &[1.0],
    physics: "dvy/dt = ay + g sin(wb bank(s)) - vx r, bank(s) the road's bank along the distance s estimated from (v r - ay)/g; the accelerometer reads ay",
    explanation: "The road is banked: gravity's component along the road helps the car round a curve banked into it, so the car turns more than its lateral acceleration says; the accelerometer, which reads the tyres' forces, does not see the push. It follows the place on the road, not the steering.",
    touches: &[Signal::LatAcc],
    calibration: false,
    measure: None,
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// Cut-off of the slow part of the disagreement between v r and ay, Hz: the bank changes with the
/// place, over tens of metres, slower than the car's own yaw and roll modes (1-2 Hz).
pub const SLOW_HZ: f64 = 0.3;

/// The slow part of (v r_res - ay_res)/g regressed on ay_sim/g: a road banked into its curves
/// makes the measured lateral acceleration fall short of v r in them (positive), a body's roll
/// the opposite (a tilted accelerometer reads more).
fn signature(f: &Evidence) -> Signature {
    let mut d: Vec<Vec<f64>> = Vec::new();
    let mut x: Vec<Vec<f64>> = Vec::new();
    for k in 0..f.ay_res.len() {
        let Some(yr) = f.yr_res.get(k).and_then(|r| r.as_ref()) else { continue };
        let raw: Vec<f64> = f.speed[k].iter().zip(yr).zip(&f.ay_res[k]).map(|((v, r), a)| (v / 3.6 * r - a) / G).collect();
        let fs = 1.0 / f.dt[k];
        let slow = if fs > 4.0 * SLOW_HZ { crate::signal::lowpass_zero_phase(&raw, fs, SLOW_HZ).unwrap_or(raw) } else { raw };
        d.push(slow);
        x.push(f.ay_sim[k].iter().map(|a| a / G).collect());
    }
    if d.is_empty() {
        return Signature {
            present: String::new(),
            absent: "without a gyro the road's bank cannot be told from the car's response".into(),
            agrees: false,
        };
    }
    let (c, r) = super::evidence::regress(x.iter().zip(&d).map(|(a, b)| (a.as_slice(), b.as_slice())));
    Signature {
        present: format!(
            "in the curves the measured lateral acceleration falls {:.1} % short of speed times yaw rate, slowly (correlation {r:.2}): gravity along a road banked into them does the rest",
            100.0 * c
        ),
        absent: format!("the lateral acceleration and speed times yaw rate do not part slowly in the curves ({:+.1} %, correlation {r:.2})", 100.0 * c),
        agrees: c > 0.0 && r >= super::evidence::MIN_CORRELATION,
    }
}
