//! `rack_friction` (MODEL.md §5.1, §12): Coulomb friction in the rack, its guides and the steering
//! gear, below the torsion bar. It acts on the rack beside the tie-rod force (eq. 19):
//!
//!   mr xr'' = (Ts + Tassist)/Rs - br xr' - Fr - Fc tanh(theta' / 0.05 rad/s)
//!
//! so the torsion bar and the assist share it: the driver (and the bar's own sensor) feel
//! Rs Fc / (1 + assist slope), less the more the assist helps. Column friction, above the bar,
//! reaches a measurement wheel only. The steering (`Steering::rack_accel`) calls [`friction_force`].
//!
//! (choice) The smooth sign follows the steering-wheel rate, which the rack follows through the
//! stiff torsion bar: the rack's own speed in the tanh would make the rack equation stiff (near
//! rest an effective damping Fc / (Rs 0.05 rad/s), thirty times the assist's), and the step of
//! every replay a tenth of what it is.

use super::evidence::MIN_CORRELATION;
use super::{EffectDef, Evidence, Signal, Signature, Slot};
use crate::model::param_def::{ParamDecl, P};

const SLOT: usize = Slot::rack_friction as usize;

/// The steering-wheel rate at which the friction's tanh reaches 76 % of Fc, rad/s (the same smooth
/// sign as `column_friction`'s, seen at the pinion).
pub const FRICTION_RATE_SCALE: f64 = 0.05;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "rack_friction",
    symbol: "Fc",
    unit: "N",
    min: 0.0,
    max: 5000.0,
    meaning: "Coulomb friction of the rack and gear below the torsion bar: the bar and the assist share it, so the driver feels it reduced by the assist.",
    lateral: false,
    fit_min: None,
    tunable: true,
    search: None,
    alias: None,
    plausible: Some(|_| (0.0, 800.0, "a car's rack and gear friction is 50-500 N")),
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const RackFriction: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "rack_friction",
    params: &[P::RackFriction],
    typical: &[100.0],
    physics: "mr xr'' = (Ts + Tassist)/Rs - br xr' - Fr - Fc tanh((dtheta/dt) / 0.05 rad/s)",
    explanation: "Coulomb friction in the rack and the steering gear below the torsion bar: the torsion-bar torque (and a car's own EPS torque signal) carries an offset that flips with the steering rate, smaller where the assist helps more.",
    touches: &[Signal::Torque],
    calibration: false,
    measure: None,
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// The friction force on the rack, N, at the steering-wheel rate `theta_dot` (rad/s).
#[inline]
pub fn friction_force(fc: f64, theta_dot: f64) -> f64 {
    fc * (theta_dot / FRICTION_RATE_SCALE).tanh()
}

/// The torque residual regressed on the sign of the steering rate (the rack follows the wheel),
/// in Nm at the sensor.
fn signature(f: &Evidence) -> Signature {
    // The rate's smooth sign and the rate itself: friction follows the first beyond what a damping
    // (which the second describes) would.
    let sign: Vec<Vec<f64>> = f.rate.iter().map(|r| r.iter().map(|&v| (v / FRICTION_RATE_SCALE).tanh()).collect()).collect();
    let (c, _, r) = f.regress_td2(&sign, &f.rate);
    Signature {
        present: format!("the torque carries an offset of {c:.2} Nm that flips sign with the steering rate, beyond what damping explains (partial correlation {r:.2}): friction in the steering"),
        absent: format!("no torque offset that flips sign with the steering rate beyond damping ({c:.2} Nm, partial correlation {r:.2})"),
        agrees: c > 0.0 && r >= MIN_CORRELATION,
    }
}
