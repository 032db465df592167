//! The effect registry: the candidate physical effects the paper's baseline lacks and the sensor
//! calibration terms (MODEL.md §12), one module each, one line each in [`effects!`] below.
//!
//! An effect's module owns everything about it: its parameter declarations (which become rows of
//! `params::PARAMS` and constants `P::...`), the physics in one sentence and its explanation, the
//! signals it touches, whether it is a calibration term, its physics (a measurement hook
//! [`EffectDef::measure`] and/or functions the model core calls), and its diagnosis signature
//! ([`EffectDef::signature`], a statistic of the baseline residual in [`Evidence`]).
//!
//! An effect is "on" exactly when one of its parameters is non-zero, so the baseline (all zero) is
//! the paper's model. The registry order fixes the parameters' indices and the order in which the
//! measurement hooks apply.

use super::param_def::{ParamDecl, Values, N_BASE, P};

pub mod evidence;
pub use evidence::{Evidence, Signature};

/// The registry: declares each effect's module, its slot (position) and its parameter
/// declarations, and builds [`REGISTRY`]. Adding an effect is one line here and one file.
macro_rules! effects {
    ($( $(#[$attr:meta])* $m:ident ),* $(,)?) => {
        $( $(#[$attr])* pub mod $m; )*

        /// Registry position of each effect (its module's `SLOT`).
        #[allow(non_camel_case_types, dead_code)]
        #[derive(Clone, Copy)]
        enum Slot { $( $(#[$attr])* $m ),* }

        /// Each effect's parameter declarations, in registry order.
        pub(crate) const DECLS: &[&[ParamDecl]] = &[ $( $(#[$attr])* $m::PARAMS ),* ];

        /// Every effect and calibration term, in registry order.
        pub const REGISTRY: &[&EffectDef] = &[ $( $(#[$attr])* &$m::EFFECT ),* ];
    };
}

effects! {
    column_friction,
    tyre_relaxation,
    tyre_saturation,
    accel_offset,
    body_roll,
    speed_assist,
    wheel_inertia,
    sensor_offsets,
    axle_balance,
    sensor_calibration,
    long_load_transfer,
    pneumatic_trail,
    rack_friction,
    road_bank,
    #[cfg(test)]
    probe,
}

impl P {
    /// The `k`-th parameter declared by the effect in registry slot `slot` (const: an effect
    /// module names its parameters with it, and a `k` beyond its declarations fails to compile).
    pub(crate) const fn of_effect(slot: usize, k: usize) -> P {
        assert!(k < DECLS[slot].len(), "an effect names a parameter it does not declare");
        P::at(N_BASE + declared_before(slot) + k)
    }
}

/// Number of parameters the effects declare.
pub(crate) const fn declared_params() -> usize {
    declared_before(DECLS.len())
}

/// Number of parameters declared by the effects before registry slot `slot`.
pub(crate) const fn declared_before(slot: usize) -> usize {
    let (mut n, mut i) = (0, 0);
    while i < slot {
        n += DECLS[i].len();
        i += 1;
    }
    n
}

/// An effect's own check of a parameter set (`EffectDef::validate`).
pub type ValidateHook = fn(&Values) -> Result<(), String>;

/// Where a fit that adds an effect starts, read from the data (`EffectDef::start`): values for
/// the effect's parameters or its companions.
pub type StartHook = fn(&Evidence, &Values) -> Vec<(P, f64)>;

/// Which recorded signal an effect changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    LatAcc,
    Torque,
    Angle,
}

/// The true quantities at one instant, as the model computes them (input of [`EffectDef::measure`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Truth {
    /// Lateral acceleration at the centre of gravity (eq. 12), m/s^2.
    pub ay: f64,
    /// Yaw acceleration (eq. 13), rad/s^2.
    pub yaw_accel: f64,
    /// Body roll angle (the `body_roll` state; 0 when that effect is off), rad, and its
    /// acceleration, rad/s^2.
    pub roll: f64,
    pub roll_accel: f64,
    /// True steering-wheel angle and rate, rad and rad/s.
    pub theta: f64,
    pub theta_dot: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// The torque sensor is a measurement steering wheel (above the torsion bar): the terms above
    /// the bar (column friction) reach it. False for the EPS's own torsion-bar sensor.
    pub torque_at_wheel: bool,
}

/// What the sensors read; each on effect's hook changes it in registry order, starting from the
/// truth (the driver torque of eq. 16 for the torque).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measured {
    pub lat_acc: f64,
    pub torque: f64,
    pub theta: f64,
    pub yaw_rate: f64,
}

/// A measurement hook: how an effect changes what the sensors read.
pub type MeasureHook = fn(&Values, &Truth, &mut Measured);

#[derive(Clone, Copy, Debug)]
pub struct EffectDef {
    /// Name in code, files and CLI (MODEL.md §12).
    pub name: &'static str,
    /// Its parameters (all off at 0): usually the ones its module declares.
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
    /// A sensor calibration term rather than physics a car lacks: a fit estimates it when asked or
    /// when a channel's unit is unknown, the diagnosis never proposes it (a free gain would absorb
    /// any torque-level effect), and the window's effect list leaves it out.
    pub calibration: bool,
    /// Its term in the sensor model, if it has one (the model calls it only while the effect is on).
    pub measure: Option<MeasureHook>,
    /// Its signature in the baseline residual, for the diagnosis.
    pub signature: fn(&Evidence) -> Signature,
    /// Base parameters the data can tell apart from the others only with this effect on: a fit
    /// that adds the effect (a diagnosis candidate, *Add it*) frees them with it. With
    /// `tyre_saturation` the peak D and the stiffness factor B become two things (grip and
    /// cornering stiffness), where the linear tyre sees only mu(alpha_ref).
    pub companions: &'static [P],
    /// Values a fit that adds the effect starts from, read from the data when its typical size
    /// alone would start it where the fit cannot move (a tyre whose grip is below what the car
    /// already reached); None: the typical size.
    pub start: Option<StartHook>,
    /// A check of its parameters beyond their ranges (`Params::validate` calls it): one sentence
    /// naming the parameter when the values cannot be simulated.
    pub validate: Option<ValidateHook>,
}

const fn count(calibration: bool) -> usize {
    let (mut n, mut i) = (0, 0);
    while i < REGISTRY.len() {
        if REGISTRY[i].calibration == calibration {
            n += 1;
        }
        i += 1;
    }
    n
}

const fn select<const N: usize>(calibration: bool) -> [&'static EffectDef; N] {
    let mut out = [REGISTRY[0]; N];
    let (mut n, mut i) = (0, 0);
    while i < REGISTRY.len() {
        if REGISTRY[i].calibration == calibration {
            out[n] = REGISTRY[i];
            n += 1;
        }
        i += 1;
    }
    out
}

/// The physical effects (the diagnosis' candidates and the window's effect list), registry order.
pub const EFFECTS: &[&EffectDef] = &select::<{ count(false) }>(false);

/// The sensor calibration terms: in the same form as the effects (off at 0), see
/// [`EffectDef::calibration`]. Offsets stay in `sensor_offsets`.
pub const CALIBRATIONS: &[&EffectDef] = &select::<{ count(true) }>(true);

/// The effects and the calibration terms.
pub fn all_effects() -> impl Iterator<Item = &'static EffectDef> {
    REGISTRY.iter().copied()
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
        self.calibration
    }

    pub fn is_on(&self, params: &Values) -> bool {
        self.params.iter().any(|&p| params[p] != 0.0)
    }

    /// Switch the effect off (all its parameters to zero).
    pub fn switch_off(&self, params: &mut Values) {
        for &p in self.params {
            params[p] = 0.0;
        }
    }

    /// Its typical magnitude for one of its parameters (1 for a parameter it does not own).
    pub fn typical_of(&self, p: P) -> f64 {
        self.params.iter().position(|&q| q == p).map_or(1.0, |i| self.typical[i].abs())
    }
}

/// Names of the effects that are on in a parameter set.
pub fn active_effects(params: &Values) -> Vec<&'static str> {
    all_effects().filter(|e| e.is_on(params)).map(|e| e.name).collect()
}

/// The measurement hooks of the effects that are on, in registry order, in a fixed array (the model
/// keeps it, so computing outputs allocates nothing).
#[derive(Clone, Copy, Debug)]
pub struct SensorModel {
    hooks: [Option<MeasureHook>; REGISTRY.len()],
}

impl SensorModel {
    pub fn new(params: &Values) -> Self {
        let mut hooks = [None; REGISTRY.len()];
        for (slot, e) in hooks.iter_mut().zip(REGISTRY) {
            if e.is_on(params) {
                *slot = e.measure;
            }
        }
        SensorModel { hooks }
    }

    /// What the sensors read, from the truth and the driver torque of eq. 16.
    #[inline]
    pub fn measure(&self, params: &Values, t: &Truth, driver_torque: f64) -> Measured {
        let mut m = Measured { lat_acc: t.ay, torque: driver_torque, theta: t.theta, yaw_rate: t.yaw_rate };
        for h in self.hooks.iter().flatten() {
            h(params, t, &mut m);
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{Group, Params, PARAMS};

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

    #[test]
    fn effect_parameters_follow_the_base_rows_in_registry_order() {
        let mut next = crate::model::params::N_BASE;
        for (slot, e) in REGISTRY.iter().enumerate() {
            for (k, d) in DECLS[slot].iter().enumerate() {
                let p = P::of_effect(slot, k);
                assert_eq!((p.index(), p.name()), (next, d.name), "{}", e.name);
                assert!(e.params.contains(&p), "{} does not list its parameter {}", e.name, d.name);
                next += 1;
            }
        }
        assert_eq!(next, PARAMS.len());
    }
}
