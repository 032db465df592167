//! The candidate physical effects the paper's baseline lacks (MODEL.md §12), declared once.
//!
//! An effect is a named group of parameters from `params.rs`; it is "on" exactly when one of its
//! parameters is non-zero, so the baseline (all zero) is the paper's model. The equations live
//! where the physics lives (`tyre.rs`, `steering.rs`, `vehicle.rs`); this table carries what the
//! rest of the product needs to talk about an effect: its parameters, the physics in one sentence,
//! which measured signals it touches, and the evidence the diagnosis looks for.

use super::params::{Params, P};

/// Which recorded signal an effect changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    LatAcc,
    Torque,
    Angle,
}

#[derive(Clone, Copy, Debug)]
pub struct EffectDef {
    /// Name in code, files and CLI (MODEL.md §12).
    pub name: &'static str,
    /// Its parameters (all off at 0).
    pub params: &'static [P],
    /// A typical magnitude per parameter, used as the starting value when the effect is added to a
    /// fit and as the scale of its search box.
    pub typical: &'static [f64],
    /// The equation in words.
    pub physics: &'static str,
    /// What it is in a real car.
    pub explanation: &'static str,
    /// The signals it touches.
    pub touches: &'static [Signal],
}

pub const EFFECTS: &[EffectDef] = &[
    EffectDef {
        name: "column_friction",
        params: &[P::FrictionTorque],
        typical: &[0.3],
        physics: "Td = Ts + Tc tanh(dtheta/dt / 0.05 rad/s)",
        explanation: "Coulomb friction in the column bearings and seals above the torque sensor: the driver feels a constant extra torque that opposes the steering rate, widening the torque loop at zero lateral acceleration.",
        touches: &[Signal::Torque],
    },
    EffectDef {
        name: "tyre_relaxation",
        params: &[P::RelaxationLength],
        typical: &[0.4],
        physics: "sigma dalpha_eff/dt + vx alpha_eff = vx alpha; forces use alpha_eff",
        explanation: "A tyre builds lateral force only after rolling about one relaxation length: force, lateral acceleration and aligning torque lag the steering more at low speed.",
        touches: &[Signal::LatAcc, Signal::Torque],
    },
    EffectDef {
        name: "tyre_saturation",
        params: &[P::Saturation],
        typical: &[0.5],
        physics: "Fy = C [(1-kappa) alpha + kappa mu(alpha)/(Bpac Cpac Dpac)]",
        explanation: "Real tyres lose stiffness at larger slip angles: lateral acceleration and aligning torque grow less than linearly at the peaks of the manoeuvre.",
        touches: &[Signal::LatAcc, Signal::Torque],
    },
    EffectDef {
        name: "accel_offset",
        params: &[P::AccelOffset],
        typical: &[0.5],
        physics: "ay_measured = ay + xa dr/dt",
        explanation: "The accelerometer is not at the centre of gravity: it also measures the yaw acceleration times its distance ahead, so the measured lateral acceleration leads (or lags) during steering reversals.",
        touches: &[Signal::LatAcc],
    },
    EffectDef {
        name: "body_roll",
        params: &[P::RollGradient],
        typical: &[0.005],
        physics: "phi'' = w^2 (kphi ay - phi) - 2 zeta w phi' (1.5 Hz, zeta 0.5); ay_measured = ay + g phi",
        explanation: "The body rolls in a corner and a body-fixed accelerometer tilts with it, so it picks up a share of gravity: measured lateral acceleration is larger and lags the true one by the roll dynamics.",
        touches: &[Signal::LatAcc],
    },
    EffectDef {
        name: "speed_assist",
        params: &[P::AssistSpeedFactor],
        typical: &[0.03],
        physics: "Tassist = Tgain Tmap(Ts) / (1 + kv vx)",
        explanation: "Speed-sensitive power steering lowers the assist as speed rises, so the steering gets heavier at speed: the torque gradient grows with speed more than the fixed map predicts.",
        touches: &[Signal::Torque],
    },
    EffectDef {
        name: "wheel_inertia",
        params: &[P::SteeringWheelInertia],
        typical: &[0.04],
        physics: "eq. 16 with Js > 0: Td = Ts + Js d2theta/dt2",
        explanation: "The steering wheel has inertia: the driver must also accelerate it, so the measured torque carries a term proportional to the steering acceleration, strongest at the quick reversals.",
        touches: &[Signal::Torque],
    },
    EffectDef {
        name: "sensor_offsets",
        params: &[P::AngleOffset, P::LatAccOffset, P::TorqueOffset],
        typical: &[0.01, 0.1, 0.2],
        physics: "measured = true + offset (angle, lateral acceleration, torque)",
        explanation: "A sensor reads a constant non-zero value when the true signal is zero (a misaligned steering wheel, a tilted accelerometer, a drifting torque amplifier): the loops shift off the origin.",
        touches: &[Signal::Angle, Signal::LatAcc, Signal::Torque],
    },
    EffectDef {
        name: "axle_balance",
        params: &[P::RearStiffnessRatio],
        typical: &[0.3],
        physics: "Cr' = Cr (1 + k), front unchanged",
        explanation: "Real cars understeer: the rear axle is stiffer per unit load than the front, so the car needs more steering for the same lateral acceleration and the yaw response is better damped, more so at speed.",
        touches: &[Signal::LatAcc, Signal::Torque],
    },
];

/// Sensor calibration terms, in the same form as the effects (off at 0) but not physics a car lacks:
/// a fit estimates them when asked or when a channel's unit is unknown, the diagnosis never proposes
/// them (a free gain would absorb any torque-level effect), and the window's effect list leaves them
/// out. Offsets stay in `sensor_offsets`.
pub const CALIBRATIONS: &[EffectDef] = &[EffectDef {
    name: "sensor_calibration",
    params: &[P::TorqueGainLog, P::LatAccGainLog, P::YawRateBias],
    typical: &[0.1, 0.02, 0.002],
    physics: "Td_measured = exp(gT) (Td + Td0); ay_measured = exp(ga) (ay + ay0); r_measured = r + r0",
    explanation: "A sensor's gain is not what its unit says (a torque channel in raw counts, an amplifier set wrong, an accelerometer's scale error), or a gyro reads a constant bias at rest.",
    touches: &[Signal::LatAcc, Signal::Torque],
}];

/// The effects and the calibration terms.
pub fn all_effects() -> impl Iterator<Item = &'static EffectDef> {
    EFFECTS.iter().chain(CALIBRATIONS)
}

impl EffectDef {
    pub fn by_name(name: &str) -> Option<&'static EffectDef> {
        all_effects().find(|e| e.name == name)
    }

    /// The effect (or calibration) that owns a parameter, if any.
    pub fn owning(p: P) -> Option<&'static EffectDef> {
        all_effects().find(|e| e.params.contains(&p))
    }

    /// A sensor calibration term rather than a physical effect.
    pub fn is_calibration(&self) -> bool {
        CALIBRATIONS.iter().any(|c| c.name == self.name)
    }

    pub fn is_on(&self, params: &Params) -> bool {
        self.params.iter().any(|&p| params[p] != 0.0)
    }

    /// Switch the effect off (all its parameters to zero).
    pub fn switch_off(&self, params: &mut Params) {
        for &p in self.params {
            params[p] = 0.0;
        }
    }
}

/// Names of the effects that are on in a parameter set.
pub fn active_effects(params: &Params) -> Vec<&'static str> {
    all_effects().filter(|e| e.is_on(params)).map(|e| e.name).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{Group, PARAMS};

    #[test]
    fn every_effect_parameter_belongs_to_exactly_one_effect() {
        for d in PARAMS.iter().filter(|d| d.group == Group::Effect) {
            let n = all_effects().filter(|e| e.params.contains(&d.id)).count();
            assert_eq!(n, 1, "{}", d.name);
            assert_eq!(d.nominal, 0.0, "effect parameter {} must be off at nominal", d.name);
        }
        for e in all_effects() {
            assert_eq!(e.params.len(), e.typical.len(), "{}", e.name);
        }
    }

    #[test]
    fn nominal_has_no_effect_on() {
        assert!(active_effects(&Params::nominal()).is_empty());
    }
}
