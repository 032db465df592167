//! The FMU's variable interface, declared once: value references, names, units, causality and
//! variability. The model description (`model_description.rs`) is written from it and the FMU's
//! model library (`fmu/`) serves `fmi2GetReal` / `fmi2SetReal` from it, so the two cannot drift.
//!
//! Inputs are the simulator's steering wheel angle and speed (the open-loop replay's inputs,
//! docs/MODEL.md §5 and §13); outputs are what the simulator renders and displays; every model and
//! effect parameter (docs/MODEL.md §2 and §12) is a `parameter`.

use crate::model::{Group, ParamDef, P, PARAMS};

/// A signal of the FMU (input or output), SI units.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Signal {
    pub vr: u32,
    pub name: &'static str,
    /// Unit name as declared in `<UnitDefinitions>`.
    pub unit: &'static str,
    pub description: &'static str,
}

pub const VR_STEERING_WHEEL_ANGLE: u32 = 1;
pub const VR_VEHICLE_SPEED: u32 = 2;
pub const VR_STEERING_WHEEL_RATE: u32 = 3;
pub const VR_ROAD_BANK_ANGLE: u32 = 4;
pub const VR_STEERING_WHEEL_TORQUE: u32 = 10;
pub const VR_ROAD_WHEEL_ANGLE: u32 = 11;
pub const VR_RACK_POSITION: u32 = 12;
pub const VR_LATERAL_ACCELERATION: u32 = 13;
pub const VR_YAW_RATE: u32 = 14;
/// Parameter `P::X` has the value reference `PARAM_VR_BASE + P::X.index()`.
pub const PARAM_VR_BASE: u32 = 100;

/// Inputs, in declaration order. Their start values are [`INPUT_START`].
pub const INPUTS: [Signal; 4] = [
    Signal {
        vr: VR_STEERING_WHEEL_ANGLE,
        name: "steering_wheel_angle",
        unit: "rad",
        description: "Steering wheel angle as the simulator's encoder reads it, positive to the left (a sensor offset of the sensor_offsets effect is removed from it).",
    },
    Signal {
        vr: VR_VEHICLE_SPEED,
        name: "vehicle_speed",
        unit: "m/s",
        description: "Forward speed of the vehicle (held over a communication step).",
    },
    Signal {
        vr: VR_STEERING_WHEEL_RATE,
        name: "steering_wheel_rate",
        unit: "rad/s",
        description: "Optional steering wheel rate; until it is first set, the rate is the second-order backward difference of the angle at the last three communication points.",
    },
    Signal {
        vr: VR_ROAD_BANK_ANGLE,
        name: "road_bank_angle",
        unit: "rad",
        description: "Bank (crossfall) of the road under the car, positive where it falls to the left (road_bank, MODEL.md §12.2): gravity's component g sin(angle) pushes the car sideways; the lateral_acceleration output, a body-fixed accelerometer's, does not read it. Within +-0.5 rad.",
    },
];

/// Start values of [`INPUTS`]: straight ahead at 50 km/h, rate 0, a level road.
pub const INPUT_START: [f64; 4] = [0.0, 50.0 / 3.6, 0.0, 0.0];

/// Largest road bank the FMU accepts, rad (28.6 deg: steeper than any road or banked track).
pub const MAX_ROAD_BANK_RAD: f64 = 0.5;

/// Outputs, in declaration order.
pub const OUTPUTS: [Signal; 5] = [
    Signal {
        vr: VR_STEERING_WHEEL_TORQUE,
        name: "steering_wheel_torque",
        unit: "N.m",
        description: "Torque the steering wheel actuator must render: the driver torque of the model (eq. 16 with column friction, wheel inertia and torque sensor offset).",
    },
    Signal { vr: VR_ROAD_WHEEL_ANGLE, name: "road_wheel_angle", unit: "rad", description: "Road wheel angle delta = rack travel / steering arm (eq. 20)." },
    Signal { vr: VR_RACK_POSITION, name: "rack_position", unit: "m", description: "Rack travel xr (eq. 19), positive to the left." },
    Signal {
        vr: VR_LATERAL_ACCELERATION,
        name: "lateral_acceleration",
        unit: "m/s2",
        description: "Lateral acceleration as the car's accelerometer reads it (eq. 12 with the accelerometer effects), as the replay reports it.",
    },
    Signal { vr: VR_YAW_RATE, name: "yaw_rate", unit: "rad/s", description: "Yaw rate r (eq. 13)." },
];

/// Value reference of a parameter.
pub fn param_vr(p: P) -> u32 {
    PARAM_VR_BASE + p.index() as u32
}

/// The parameter with a value reference, if any.
pub fn param_of_vr(vr: u32) -> Option<P> {
    let i = vr.checked_sub(PARAM_VR_BASE)? as usize;
    PARAMS.get(i).map(|d| d.id)
}

/// Parameters a simulator may change while the FMU runs (`variability="tunable"`), as each
/// parameter declares (`ParamDef::tunable`); the rest are `fixed`.
pub fn is_tunable(p: P) -> bool {
    p.def().tunable
}

/// A unit of the FMU: its name in the model description and its SI base-unit exponents
/// (kg, m, s, rad).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnitDef {
    pub name: &'static str,
    pub kg: i8,
    pub m: i8,
    pub s: i8,
    pub rad: i8,
}

const fn u(name: &'static str, kg: i8, m: i8, s: i8, rad: i8) -> UnitDef {
    UnitDef { name, kg, m, s, rad }
}

/// Every unit the FMU declares.
pub const UNITS: [UnitDef; 15] = [
    u("kg", 1, 0, 0, 0),
    u("N", 1, 1, -2, 0),
    u("kg.m2", 1, 2, 0, 0),
    u("m", 0, 1, 0, 0),
    u("rad", 0, 0, 0, 1),
    u("N.m", 1, 2, -2, 0),
    u("N.m/rad", 1, 2, -2, -1),
    u("N.m.s/rad", 1, 2, -1, -1),
    u("N.s/m", 1, 0, -1, 0),
    u("s/m", 0, -1, 1, 0),
    u("rad/(m/s2)", 0, -1, 2, 1),
    u("m/s2", 0, 1, -2, 0),
    u("m/s", 0, 1, -1, 0),
    u("rad/s", 0, 0, -1, 1),
    u("1", 0, 0, 0, 0),
];

/// The FMU unit of a parameter (from the unit text of the parameter table), or `None` for an
/// unknown unit text (a test checks every parameter has one).
pub fn param_unit(d: &ParamDef) -> Option<&'static str> {
    Some(match d.unit {
        "kg" => "kg",
        "kg m^2" => "kg.m2",
        "m" => "m",
        "rad" => "rad",
        "Nm" => "N.m",
        "N" => "N",
        "Nm/rad" => "N.m/rad",
        "Nm s/rad" => "N.m.s/rad",
        "N s/m" => "N.s/m",
        "s/m" => "s/m",
        "rad/(m/s^2)" => "rad/(m/s2)",
        "m/s^2" => "m/s2",
        "rad/s" => "rad/s",
        "-" => "1",
        _ => return None,
    })
}

/// What a value reference names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Var {
    Input(usize),
    Output(usize),
    Param(P),
}

/// Look a value reference up.
pub fn var_of_vr(vr: u32) -> Option<Var> {
    if let Some(i) = INPUTS.iter().position(|s| s.vr == vr) {
        return Some(Var::Input(i));
    }
    if let Some(i) = OUTPUTS.iter().position(|s| s.vr == vr) {
        return Some(Var::Output(i));
    }
    param_of_vr(vr).map(Var::Param)
}

/// Name of a value reference (for messages).
pub fn vr_name(vr: u32) -> Option<&'static str> {
    Some(match var_of_vr(vr)? {
        Var::Input(i) => INPUTS[i].name,
        Var::Output(i) => OUTPUTS[i].name,
        Var::Param(p) => p.name(),
    })
}

/// Description of a parameter in the model description: its meaning, symbol and group.
pub fn param_description(d: &ParamDef) -> String {
    let group = if d.group == Group::Effect {
        match crate::model::EffectDef::owning(d.id) {
            Some(e) => format!("effect {}", e.name),
            None => "effect".to_string(),
        }
    } else {
        d.group.label().to_string()
    };
    format!("{} ({}, {group})", d.meaning, d.symbol)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn every_parameter_has_a_declared_unit() {
        let declared: HashSet<&str> = UNITS.iter().map(|u| u.name).collect();
        for d in PARAMS {
            let unit = param_unit(d).unwrap_or_else(|| panic!("{}: unit '{}' has no FMU unit", d.name, d.unit));
            assert!(declared.contains(unit), "{}: {unit} not in UNITS", d.name);
        }
        for s in INPUTS.iter().chain(&OUTPUTS) {
            assert!(declared.contains(s.unit), "{}: {} not in UNITS", s.name, s.unit);
        }
    }

    #[test]
    fn value_references_are_unique_and_round_trip() {
        let mut seen = HashSet::new();
        for s in INPUTS.iter().chain(&OUTPUTS) {
            assert!(seen.insert(s.vr), "{}", s.name);
            assert!(s.vr < PARAM_VR_BASE);
        }
        for d in PARAMS {
            assert!(seen.insert(param_vr(d.id)), "{}", d.name);
            assert_eq!(var_of_vr(param_vr(d.id)), Some(Var::Param(d.id)));
        }
        assert_eq!(var_of_vr(PARAM_VR_BASE + PARAMS.len() as u32), None);
        assert_eq!(var_of_vr(0), None);
    }
}
