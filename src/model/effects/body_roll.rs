//! `body_roll` (MODEL.md §12): the body rolls with the lateral acceleration through a fixed roll
//! mode, phi'' = w^2 (kphi ay - phi) - 2 zeta w phi', and a body-fixed accelerometer tilts with it,
//! ay_measured = ay + g phi - h phi'' (a sensor h above the roll axis is swung by the roll). The roll angle and rate are states of the model core (`ix::PHI`,
//! `ix::PHI_DOT`), which integrates [`roll_accel`]; the diagnosis' signature drives the same
//! [`roll_accel`] with the simulated ay.

use super::{EffectDef, Evidence, Measured, Signal, Signature, Slot, Truth};
use crate::model::param_def::{G, P, ParamDecl, Values};

const SLOT: usize = Slot::body_roll as usize;

/// Height of the accelerometer above the roll axis, m (choice: a sensor in the centre console,
/// about 0.5 m above the road, over a roll axis about 0.2 m up): rolling accelerates it sideways,
/// -h phi'', about a tenth of g phi at 0.3 Hz and as much as g phi at 1 Hz.
pub const SENSOR_HEIGHT_M: f64 = 0.3;

/// Roll mode: fixed 1.5 Hz, damping ratio 0.5.
pub const ROLL_FREQ_HZ: f64 = 1.5;
pub const ROLL_DAMPING_RATIO: f64 = 0.5;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "roll_gradient",
    symbol: "kphi",
    unit: "rad/(m/s^2)",
    min: 0.0,
    max: 0.05,
    meaning: "Body roll angle per lateral acceleration, seen by a body-fixed accelerometer.",
    lateral: true,
    fit_min: None,
    tunable: false,
    search: None,
    alias: None,
    plausible: Some(|_| (0.0, 0.02, "cars roll 2-10 deg/g (0.004-0.018 rad per m/s^2)")),
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const RollGradient: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "body_roll",
    params: &[P::RollGradient],
    typical: &[0.005],
    physics: "phi'' = w^2 (kphi ay - phi) - 2 zeta w phi', w = 2 pi 1.5 Hz, zeta = 0.5; ay_measured = ay + g phi - h phi'', h = 0.3 m",
    explanation: "The body rolls in a corner and a body-fixed accelerometer tilts with it, so it picks up a share of gravity: measured lateral acceleration is larger and lags the true one by the roll dynamics.",
    touches: &[Signal::LatAcc],
    calibration: false,
    measure: Some(measure),
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// Roll acceleration, rad/s^2: phi'' = w^2 (kphi ay - phi) - 2 zeta w phi'.
#[inline]
pub fn roll_accel(kphi: f64, ay: f64, phi: f64, phi_dot: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * ROLL_FREQ_HZ;
    w * w * (kphi * ay - phi) - 2.0 * ROLL_DAMPING_RATIO * w * phi_dot
}

/// The tilted sensor picks up g phi; above the roll axis it is also accelerated by the roll,
/// -h phi'' (ISO 8855: positive roll lowers the right side, so the sensor swings to the right).
fn measure(_: &Values, t: &Truth, m: &mut Measured) {
    m.lat_acc += G * t.roll - SENSOR_HEIGHT_M * t.roll_accel;
}

/// Roll angle per unit roll gradient (kphi = 1) driven by a sampled ay: [`roll_accel`] integrated
/// with the semi-implicit Euler at a sub-step of the sample step (at most 0.05/w).
pub fn roll_response(ay: &[f64], h: f64) -> Vec<f64> {
    let w = 2.0 * std::f64::consts::PI * ROLL_FREQ_HZ;
    let (mut phi, mut dphi) = (0.0, 0.0);
    let sub = ((h * w / 0.05).ceil() as usize).max(1);
    let hs = h / sub as f64;
    ay.iter()
        .map(|&a| {
            let out = phi;
            for _ in 0..sub {
                dphi += hs * roll_accel(1.0, a, phi, dphi);
                phi += hs * dphi;
            }
            out
        })
        .collect()
}

/// The ay residual regressed on g times the roll response to the simulated ay.
fn signature(f: &Evidence) -> Signature {
    let xs: Vec<Vec<f64>> = f
        .ay_sim
        .iter()
        .zip(&f.dt)
        .map(|(ay, &h)| {
            let phi = roll_response(ay, h);
            let acc = crate::sim::replay::central_difference(&crate::sim::replay::central_difference(&phi, h), h);
            phi.iter().zip(&acc).map(|(p, a)| G * p - SENSOR_HEIGHT_M * a).collect()
        })
        .collect();
    let (k, r) = f.regress_ay(&xs);
    Signature {
        present: format!(
            "the measured lateral acceleration exceeds the model's by {:.1} % and trails it like a {ROLL_FREQ_HZ} Hz roll mode (correlation {r:.2}): the accelerometer tilts with the body ({:.1} deg/g)",
            100.0 * G * k,
            (k * G).to_degrees()
        ),
        absent: format!("no roll-mode signature in the lateral acceleration ({:+.1} %, correlation {r:.2})", 100.0 * G * k),
        agrees: k > 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roll_response_settles_at_the_input() {
        let ay = vec![1.0; 500];
        let phi = roll_response(&ay, 0.01);
        assert!((phi[499] - 1.0).abs() < 1e-3);
        assert!(phi[10] < 0.5);
    }
}
