//! `wheel_inertia` (MODEL.md §12): the steering wheel's inertia Js of eq. 16, Td = Ts + Js theta''.
//! The paper sets Js = 0; the parameter is a base parameter (`P::SteeringWheelInertia`, in
//! presets), so this effect declares none of its own and only switches that one on.

use super::{EffectDef, Evidence, Signal, Signature};
use crate::model::param_def::{P, ParamDecl};

pub const PARAMS: &[ParamDecl] = &[];

pub const EFFECT: EffectDef = EffectDef {
    name: "wheel_inertia",
    params: &[P::SteeringWheelInertia],
    typical: &[0.04],
    physics: "eq. 16 with Js > 0: Td = Ts + Js d2theta/dt2",
    explanation: "The steering wheel has inertia: the driver must also accelerate it, so the measured torque carries a term proportional to the steering acceleration, strongest at the quick reversals.",
    touches: &[Signal::Torque],
    calibration: false,
    measure: None,
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// The torque residual regressed on the steering acceleration (its coefficient is an inertia).
fn signature(f: &Evidence) -> Signature {
    let (js, r) = f.regress_td(&f.accel);
    Signature {
        present: format!("the torque residual follows the steering acceleration (correlation {r:.2}), as a steering-wheel inertia of {js:.3} kg m^2 would"),
        absent: format!("the torque residual does not follow the steering acceleration ({js:.3} kg m^2, correlation {r:.2})"),
        agrees: js > 0.0,
    }
}
