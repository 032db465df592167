//! `column_friction` (MODEL.md §12): Coulomb friction in the column bearings and seals above the
//! torque sensor, Td = Ts + Js theta'' + Tc tanh(theta' / 0.05 rad/s).

use super::evidence::MIN_CORRELATION;
use super::{EffectDef, Evidence, Measured, Signal, Signature, Slot, Truth};
use crate::model::param_def::{P, ParamDecl, Values};

const SLOT: usize = Slot::column_friction as usize;

/// Steering-rate scale of the friction's tanh, rad/s.
pub const FRICTION_RATE_SCALE: f64 = 0.05;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "friction_torque",
    symbol: "Tc",
    unit: "Nm",
    min: 0.0,
    max: 20.0,
    meaning: "Coulomb friction in the column above the torsion bar, felt directly by the driver (a measurement wheel reads it, the EPS's own bar sensor does not).",
    lateral: false,
    fit_min: None,
    tunable: true,
    search: None,
    alias: None,
    plausible: Some(|_| (0.0, 2.0, "a car's column friction is 0.1-1 Nm")),
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const FrictionTorque: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "column_friction",
    params: &[P::FrictionTorque],
    typical: &[0.3],
    physics: "Td = Ts + Tc tanh((dtheta/dt) / 0.05 rad/s)",
    explanation: "Coulomb friction in the column bearings and seals above the torque sensor: the driver feels a constant extra torque that opposes the steering rate, widening the torque loop at zero lateral acceleration.",
    touches: &[Signal::Torque],
    calibration: false,
    measure: Some(measure),
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// The friction torque the driver overcomes, Nm.
#[inline]
pub fn friction_torque(tc: f64, theta_dot: f64) -> f64 {
    tc * (theta_dot / FRICTION_RATE_SCALE).tanh()
}

/// Above the torsion bar: a measurement wheel reads it, the EPS's own bar sensor does not.
fn measure(p: &Values, t: &Truth, m: &mut Measured) {
    if t.torque_at_wheel {
        m.torque += friction_torque(p[P::FrictionTorque], t.theta_dot);
    }
}

/// The torque residual regressed on the friction's shape of the steering rate.
fn signature(f: &Evidence) -> Signature {
    // The rate's smooth sign and the rate itself: friction follows the first beyond what a damping
    // (which the second describes) would.
    let sign: Vec<Vec<f64>> = f.rate.iter().map(|r| r.iter().map(|&v| friction_torque(1.0, v)).collect()).collect();
    let (c, _, r) = f.regress_td2(&sign, &f.rate);
    Signature {
        present: format!("torque leads the lateral acceleration by a constant offset of {c:.2} Nm that flips sign with the steering rate, beyond what damping explains (partial correlation {r:.2}): friction above the torque sensor"),
        absent: format!("no torque offset that flips sign with the steering rate beyond damping ({c:.2} Nm, partial correlation {r:.2})"),
        agrees: c > 0.0 && r >= MIN_CORRELATION,
    }
}
