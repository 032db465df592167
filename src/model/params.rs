//! Every model parameter, declared once (MODEL.md §2 and the effect parameters of §12).
//!
//! The base model's parameters are the `base_params!` table below; each effect declares its own
//! parameters in its module (`effects/<name>.rs`), and [`PARAMS`] is assembled from both at compile
//! time in registry order (`effects::REGISTRY`). That table is the only place a parameter's name,
//! unit, nominal value, bounds, group and meaning are written. Preset files, CLI flags, the
//! sensitivity table, the fitter and the GUI sliders all iterate [`PARAMS`]. Values live in a flat
//! array ([`Params`]) indexed by [`P`], so a whole parameter set is `Copy` and cheap to perturb in a
//! parallel sweep.
//!
//! Bounds are the physically admissible range: a preset outside them is rejected with a sentence
//! naming the parameter. They are deliberately wide (a tiny rack mass is admissible so that an
//! unstable combination is reported as "diverged", not refused); the fitter uses its own tighter
//! box around the starting point.

use serde::{Deserialize, Serialize};

/// Gravitational acceleration (MODEL.md §1); also the unit "g".
pub const G: f64 = 9.81;

/// Where a parameter belongs in the UI and in reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Group {
    Vehicle,
    Tyre,
    Steering,
    Assist,
    /// A parameter of one of the candidate effects of MODEL.md §12 (see `effects/`).
    Effect,
}

impl Group {
    pub fn label(self) -> &'static str {
        match self {
            Group::Vehicle => "vehicle",
            Group::Tyre => "tyre",
            Group::Steering => "steering",
            Group::Assist => "assist",
            Group::Effect => "effects",
        }
    }
}

/// Declaration of one parameter.
#[derive(Clone, Copy, Debug)]
pub struct ParamDef {
    pub id: P,
    /// Name in code, files and CLI (MODEL.md §2 / §12).
    pub name: &'static str,
    /// Symbol in the paper.
    pub symbol: &'static str,
    /// SI unit as displayed.
    pub unit: &'static str,
    pub nominal: f64,
    pub min: f64,
    pub max: f64,
    pub group: Group,
    /// One sentence for tooltips and reports.
    pub meaning: &'static str,
    /// Effect parameters: fitted in step A (the lateral response, on ay) of the two-step fit.
    pub lateral: bool,
    /// Effect parameters: the lower end of the fit's search box when it is not 0 (the parameter's
    /// smallest value the fit can simulate and tell from "off").
    pub fit_min: Option<f64>,
}

/// Index of a parameter in [`Params`] (its row in [`PARAMS`]). The base parameters and every
/// effect's parameters are associated constants (`P::Mass`, `P::FrictionTorque`, ...).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct P(u16);

impl std::fmt::Debug for P {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Declaration of one effect parameter, written in the effect's module: always off at 0, in the
/// group `Effect`.
#[derive(Clone, Copy, Debug)]
pub struct ParamDecl {
    pub name: &'static str,
    pub symbol: &'static str,
    pub unit: &'static str,
    pub min: f64,
    pub max: f64,
    pub meaning: &'static str,
    /// See [`ParamDef::lateral`].
    pub lateral: bool,
    /// See [`ParamDef::fit_min`].
    pub fit_min: Option<f64>,
}

macro_rules! base_params {
    ($( $id:ident : $name:literal, $sym:literal, $unit:literal, $nom:expr, [$min:expr, $max:expr], $group:ident, $meaning:literal; )*) => {
        #[allow(non_camel_case_types, dead_code, clippy::upper_case_acronyms)]
        #[repr(u16)]
        enum BaseIndex { $($id),* }

        #[allow(non_upper_case_globals)]
        impl P {
            $(pub const $id: P = P(BaseIndex::$id as u16);)*
        }

        /// The base model's rows (MODEL.md §2), in index order.
        const BASE: &[ParamDef] = &[
            $(ParamDef { id: P::$id, name: $name, symbol: $sym, unit: $unit, nominal: $nom,
                         min: $min, max: $max, group: Group::$group, meaning: $meaning,
                         lateral: false, fit_min: None }),*
        ];
    };
}

base_params! {
    // --- vehicle (Table 3/5) ---
    Mass: "mass", "m", "kg", 1300.0, [50.0, 50_000.0], Vehicle, "Vehicle mass.";
    YawInertia: "yaw_inertia", "Iz", "kg m^2", 1900.0, [10.0, 500_000.0], Vehicle, "Yaw moment of inertia about the centre of gravity.";
    CgToFront: "cg_to_front", "lf", "m", 1.04, [0.05, 10.0], Vehicle, "Distance from the centre of gravity to the front axle.";
    CgToRear: "cg_to_rear", "lr", "m", 1.56, [0.05, 10.0], Vehicle, "Distance from the centre of gravity to the rear axle.";
    // --- tyre (eqs. 4-8) ---
    PacejkaB: "pacejka_b", "Bpac", "-", 6.9, [0.1, 100.0], Tyre, "Magic Formula stiffness factor B.";
    PacejkaC: "pacejka_c", "Cpac", "-", 1.7, [0.05, 3.0], Tyre, "Magic Formula shape factor C.";
    PacejkaD: "pacejka_d", "Dpac", "-", 0.9, [0.01, 3.0], Tyre, "Magic Formula peak factor D (peak friction coefficient).";
    CorneringSlipRef: "cornering_slip_ref", "alpha_ref", "rad", 0.1, [1e-4, 0.5], Tyre, "Slip angle at which the linear cornering stiffness is taken from the Magic Formula.";
    // --- power assist (eq. 18, Fig. 7) ---
    AssistTMin: "assist_t_min", "Tmin", "Nm", 0.7, [0.0, 50.0], Assist, "Torsion-bar torque below which the assist is zero.";
    AssistTMax: "assist_t_max", "Tmax", "Nm", 8.0, [0.01, 100.0], Assist, "Torsion-bar torque at which the assist reaches its maximum.";
    AssistGain: "assist_gain", "Tgain", "-", 9.0, [0.0, 10_000.0], Assist, "Power-assist gain: assist torque = gain x map(torsion).";
    // --- steering system (eqs. 16-23, Table 4) ---
    PinionRadius: "pinion_radius", "Rs", "m", 0.011, [1e-4, 0.2], Steering, "Pinion gear radius; with the steering arm it sets the steering ratio Larm/Rs.";
    TorsionBarStiffness: "torsion_bar_stiffness", "ks", "Nm/rad", 170.0, [0.1, 1e7], Steering, "Torsion bar stiffness between steering wheel and pinion.";
    SteeringWheelInertia: "steering_wheel_inertia", "Js", "kg m^2", 0.0, [0.0, 2.0], Effect, "Steering wheel inertia felt by the driver (paper: 0).";
    TorsionBarDamping: "torsion_bar_damping", "bs", "Nm s/rad", 0.07, [0.0, 1000.0], Steering, "Damping across the torsion bar (Table 4 column damping).";
    RackDamping: "rack_damping", "br", "N s/m", 0.2, [0.0, 1e6], Steering, "Rack damping (Table 4, as printed).";
    RackMass: "rack_mass", "mr", "kg", 50.0, [1e-4, 10_000.0], Steering, "Equivalent mass of rack, suspension and wheels.";
    SteeringArm: "steering_arm", "Larm", "m", 0.1667, [0.01, 2.0], Steering, "Lever from tie-rod to upright: wheel angle = rack travel / Larm.";
    SteerTrail: "steer_trail", "Ltrail", "m", 0.05, [-0.2, 0.5], Steering, "Total steer trail (mechanical + pneumatic): aligning torque per front lateral force.";
    LiftLever: "lift_lever", "Llift", "m", 0.05, [-0.5, 0.5], Steering, "Lift-torque lever Ldist cos(caster) sin(kingpin): centring from raising the car.";
}

/// Number of base-model parameters (the first rows of [`PARAMS`]).
pub const N_BASE: usize = BASE.len();

/// Number of parameters.
pub const N_PARAMS: usize = N_BASE + super::effects::declared_params();

/// The declaration table: the base rows, then each effect's in registry order.
pub const PARAMS: &[ParamDef] = &build_table();

const fn build_table() -> [ParamDef; N_PARAMS] {
    let mut out = [BASE[0]; N_PARAMS];
    let mut i = 0;
    while i < N_BASE {
        out[i] = BASE[i];
        i += 1;
    }
    let decls = super::effects::DECLS;
    let mut e = 0;
    while e < decls.len() {
        let mut k = 0;
        while k < decls[e].len() {
            let d = decls[e][k];
            out[i] = ParamDef {
                id: P(i as u16),
                name: d.name,
                symbol: d.symbol,
                unit: d.unit,
                nominal: 0.0,
                min: d.min,
                max: d.max,
                group: Group::Effect,
                meaning: d.meaning,
                lateral: d.lateral,
                fit_min: d.fit_min,
            };
            i += 1;
            k += 1;
        }
        e += 1;
    }
    out
}

/// The twelve Table 5 parameters of the sensitivity analysis, in the paper's order.
pub const TABLE5: [P; 12] = [
    P::Mass,
    P::YawInertia,
    P::AssistTMin,
    P::AssistTMax,
    P::AssistGain,
    P::SteeringArm,
    P::LiftLever,
    P::SteerTrail,
    P::PinionRadius,
    P::PacejkaB,
    P::PacejkaC,
    P::PacejkaD,
];

impl P {
    /// The `k`-th parameter declared by the effect in registry slot `slot` (const: an effect
    /// module names its parameters with it, and a `k` beyond its declarations fails to compile).
    pub(crate) const fn of_effect(slot: usize, k: usize) -> P {
        assert!(k < super::effects::DECLS[slot].len(), "an effect names a parameter it does not declare");
        P((N_BASE + super::effects::declared_before(slot) + k) as u16)
    }

    /// Row in [`PARAMS`] and index in [`Params::values`].
    #[inline]
    pub const fn index(self) -> usize {
        self.0 as usize
    }

    pub fn def(self) -> &'static ParamDef {
        &PARAMS[self.index()]
    }
    pub fn name(self) -> &'static str {
        self.def().name
    }
    /// Look a parameter up by its file/CLI name.
    pub fn from_name(name: &str) -> Option<P> {
        PARAMS.iter().find(|d| d.name == name).map(|d| d.id)
    }
    /// Parameters of the paper's model (MODEL.md §2), i.e. not declared by an effect. The
    /// steering-wheel inertia Js of eq. 16 is one (the paper's value is 0); the `wheel_inertia`
    /// effect switches it on.
    pub fn is_base(self) -> bool {
        self.index() < N_BASE
    }
}

/// A complete parameter set (base model + effects), SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    pub values: [f64; N_PARAMS],
}

impl Default for Params {
    fn default() -> Self {
        Self::nominal()
    }
}

impl std::ops::Index<P> for Params {
    type Output = f64;
    #[inline]
    fn index(&self, p: P) -> &f64 {
        &self.values[p.index()]
    }
}

impl std::ops::IndexMut<P> for Params {
    #[inline]
    fn index_mut(&mut self, p: P) -> &mut f64 {
        &mut self.values[p.index()]
    }
}

/// A parameter value that cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("parameter {name} = {value} {unit} is outside its admissible range [{min}, {max}]")]
    OutOfRange { name: &'static str, value: f64, unit: &'static str, min: f64, max: f64 },
    #[error("parameter {name} is not a finite number")]
    NotFinite { name: &'static str },
    #[error("assist_t_max ({tmax} Nm) must be larger than assist_t_min ({tmin} Nm)")]
    AssistMap { tmin: f64, tmax: f64 },
    #[error("relaxation_length = {value} m is too short to simulate: use 0 (the effect off) or at least {MIN_RELAXATION_LENGTH_M} m (real tyres: 0.1-1 m)")]
    RelaxationTooShort { value: f64 },
}

/// Shortest non-zero tyre relaxation length, m. The relaxed slip decays at vx/sigma; below this the
/// integration step it needs (`Model::max_step_at`) would fall under the smallest step the
/// simulations take.
pub const MIN_RELAXATION_LENGTH_M: f64 = 1e-3;

impl Params {
    /// The paper's "Sim nominal" (Table 5 / 3 / 4), all effects off.
    pub fn nominal() -> Self {
        let mut values = [0.0; N_PARAMS];
        for d in PARAMS {
            values[d.id.index()] = d.nominal;
        }
        Params { values }
    }

    pub fn get(&self, p: P) -> f64 {
        self[p]
    }

    pub fn set(&mut self, p: P, v: f64) {
        self[p] = v;
    }

    /// Builder-style setter.
    pub fn with(mut self, p: P, v: f64) -> Self {
        self[p] = v;
        self
    }

    /// Check every value against its declared range, and the assist map's ordering.
    pub fn validate(&self) -> Result<(), ParamError> {
        for d in PARAMS {
            let v = self[d.id];
            if !v.is_finite() {
                return Err(ParamError::NotFinite { name: d.name });
            }
            if v < d.min || v > d.max {
                return Err(ParamError::OutOfRange { name: d.name, value: v, unit: d.unit, min: d.min, max: d.max });
            }
        }
        let (tmin, tmax) = (self[P::AssistTMin], self[P::AssistTMax]);
        if tmax <= tmin {
            return Err(ParamError::AssistMap { tmin, tmax });
        }
        let sigma = self[P::RelaxationLength];
        if sigma > 0.0 && sigma < MIN_RELAXATION_LENGTH_M {
            return Err(ParamError::RelaxationTooShort { value: sigma });
        }
        Ok(())
    }

    /// Wheelbase lf + lr.
    pub fn wheelbase(&self) -> f64 {
        self[P::CgToFront] + self[P::CgToRear]
    }

    /// Steering ratio Larm / Rs (steering-wheel angle per road-wheel angle).
    pub fn steering_ratio(&self) -> f64 {
        self[P::SteeringArm] / self[P::PinionRadius]
    }

    /// Parameters that differ from another set, with their relative change.
    pub fn diff<'a>(&'a self, other: &'a Params) -> impl Iterator<Item = (P, f64, f64)> + 'a {
        PARAMS.iter().filter_map(move |d| {
            let (a, b) = (self[d.id], other[d.id]);
            (a != b).then_some((d.id, a, b))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_relaxation_length_is_off_or_long_enough_to_simulate() {
        assert!(Params::nominal().with(P::RelaxationLength, 0.0).validate().is_ok());
        assert!(Params::nominal().with(P::RelaxationLength, MIN_RELAXATION_LENGTH_M).validate().is_ok());
        let e = Params::nominal().with(P::RelaxationLength, 1e-4).validate().unwrap_err().to_string();
        assert!(e.contains("relaxation_length") && e.contains("too short"), "{e}");
    }

    #[test]
    fn table_order_matches_enum() {
        for (i, d) in PARAMS.iter().enumerate() {
            assert_eq!(d.id.index(), i, "{}", d.name);
            assert!(d.min <= d.nominal && d.nominal <= d.max, "{} nominal outside bounds", d.name);
        }
    }

    #[test]
    fn names_are_unique_and_found() {
        for d in PARAMS {
            assert_eq!(P::from_name(d.name), Some(d.id));
            assert_eq!(PARAMS.iter().filter(|e| e.name == d.name).count(), 1);
        }
    }

    #[test]
    fn nominal_steering_ratio_is_15_15() {
        assert!((Params::nominal().steering_ratio() - 15.15).abs() < 0.01);
    }

    #[test]
    fn negative_mass_is_rejected_by_name() {
        let p = Params::nominal().with(P::Mass, -5.0);
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("mass") && e.contains("-5"), "{e}");
    }
}
