//! What a parameter is, below the effect registry (MODEL.md §2): the declaration types, the index
//! [`P`] with the base model's constants (`P::Mass`, ...), the base model's rows, and [`Values`],
//! a parameter set as the effects read it. Nothing here knows the effects, so every effect module
//! imports it; the full table (`params::PARAMS`, base rows then every effect's declarations) and
//! the sized [`Params`](super::params::Params) are assembled above both, in `params.rs`.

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
    /// A simulator may change it while the FMU runs (`variability="tunable"`): it sets the feel of
    /// the steering at the wheel and leaves the meaning of the state alone. Geometry, masses and
    /// tyres are `fixed` (changing them mid-run would make the state jump or describe another car).
    pub tunable: bool,
    /// Where the fit searches it: the physical range for road cars (from a city car to a light
    /// truck), narrower than the admissible `min..max` (`analysis::fit::bounds`); None: `min..max`.
    pub search: Option<(f64, f64)>,
    /// A second name on the command line (`fit --calibrate torque_scale`).
    pub alias: Option<&'static str>,
    /// What a car has (`Plausible`): a fitted value outside it is flagged as absorbing
    /// something else, not as a measurement of the car.
    pub plausible: Option<Plausible>,
}

/// The band a car's value lies in, given the rest of the parameter set (an accelerometer's
/// position within the wheelbase): (low, high, the sentence that says where cars are).
pub type Plausible = fn(&Values) -> (f64, f64, &'static str);

/// Index of a parameter in [`Params`] (its row in [`PARAMS`]). The base parameters and every
/// effect's parameters are associated constants (`P::Mass`, `P::FrictionTorque`, ...).
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct P(u16);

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
    /// See [`ParamDef::tunable`].
    pub tunable: bool,
    /// See [`ParamDef::search`].
    pub search: Option<(f64, f64)>,
    /// See [`ParamDef::alias`].
    pub alias: Option<&'static str>,
    /// See [`ParamDef::plausible`].
    pub plausible: Option<Plausible>,
}

macro_rules! base_params {
    (@search) => { None };
    (@search $lo:expr, $hi:expr) => { Some(($lo, $hi)) };
    (@tunable tunable) => { true };
    (@tunable fixed) => { false };
    ($( $id:ident : $name:literal, $sym:literal, $unit:literal, $nom:expr, [$min:expr, $max:expr] $(search [$slo:expr, $shi:expr])?, $tun:ident, $group:ident, $meaning:literal; )*) => {
        #[allow(non_camel_case_types, dead_code, clippy::upper_case_acronyms)]
        #[repr(u16)]
        enum BaseIndex { $($id),* }

        #[allow(non_upper_case_globals)]
        impl P {
            $(pub const $id: P = P(BaseIndex::$id as u16);)*
        }

        /// The base model's rows (MODEL.md §2), in index order.
        pub(crate) const BASE: &[ParamDef] = &[
            $(ParamDef { id: P::$id, name: $name, symbol: $sym, unit: $unit, nominal: $nom,
                         min: $min, max: $max, group: Group::$group, meaning: $meaning,
                         lateral: false, fit_min: None, tunable: base_params!(@tunable $tun),
                         search: base_params!(@search $($slo, $shi)?), alias: None, plausible: None }),*
        ];
    };
}

base_params! {
    // --- vehicle (Table 3/5) ---
    // Search: a city car to a light truck, with occupants.
    Mass: "mass", "m", "kg", 1300.0, [50.0, 50_000.0] search [500.0, 5000.0], fixed, Vehicle, "Vehicle mass.";
    // Search: Iz = m k^2 with k from 0.8 to 2.5 m (k/L 0.35-0.6 over wheelbases 2.2-4 m).
    YawInertia: "yaw_inertia", "Iz", "kg m^2", 1900.0, [10.0, 500_000.0] search [300.0, 20_000.0], fixed, Vehicle, "Yaw moment of inertia about the centre of gravity.";
    CgToFront: "cg_to_front", "lf", "m", 1.04, [0.05, 10.0] search [0.4, 3.0], fixed, Vehicle, "Distance from the centre of gravity to the front axle.";
    CgToRear: "cg_to_rear", "lr", "m", 1.56, [0.05, 10.0] search [0.4, 3.0], fixed, Vehicle, "Distance from the centre of gravity to the rear axle.";
    // --- tyre (eqs. 4-8) ---
    PacejkaB: "pacejka_b", "Bpac", "-", 6.9, [0.1, 100.0] search [2.0, 30.0], fixed, Tyre, "Magic Formula stiffness factor B.";
    PacejkaC: "pacejka_c", "Cpac", "-", 1.7, [0.05, 3.0] search [1.0, 2.5], fixed, Tyre, "Magic Formula shape factor C.";
    // Search: with the paper's B, C at 0.1 rad, 1.7 to 25 /rad per unit load (worn winter tyre to slick).
    PacejkaD: "pacejka_d", "Dpac", "-", 0.9, [0.01, 3.0] search [0.2, 3.0], fixed, Tyre, "Magic Formula peak factor D (peak friction coefficient).";
    // The load sensitivity of the cornering stiffness, C ~ Fz^n: only load transfer reads it.
    TyreLoadSensitivity: "tyre_load_sensitivity", "n", "-", 0.7, [0.05, 1.5], fixed, Tyre, "Load sensitivity of the cornering stiffness, C = C0 (Fz/Fz0)^n: how the tyres follow a load transfer.";
    CorneringSlipRef: "cornering_slip_ref", "alpha_ref", "rad", 0.1, [1e-4, 0.5], fixed, Tyre, "Slip angle at which the linear cornering stiffness is taken from the Magic Formula.";
    // --- power assist (eq. 18, Fig. 7) ---
    AssistTMin: "assist_t_min", "Tmin", "Nm", 0.7, [0.0, 50.0] search [0.01, 6.0], tunable, Assist, "Torsion-bar torque below which the assist is zero.";
    AssistTMax: "assist_t_max", "Tmax", "Nm", 8.0, [0.01, 100.0] search [1.0, 40.0], tunable, Assist, "Torsion-bar torque at which the assist reaches its maximum.";
    AssistGain: "assist_gain", "Tgain", "-", 9.0, [0.0, 10_000.0] search [0.05, 60.0], tunable, Assist, "Power-assist gain: assist torque = gain x map(torsion).";
    // --- steering system (eqs. 16-23, Table 4) ---
    // Search: steering ratios 8-40 with the paper's 0.1667 m steering arm.
    PinionRadius: "pinion_radius", "Rs", "m", 0.011, [1e-4, 0.2] search [0.004, 0.021], fixed, Steering, "Pinion gear radius; with the steering arm it sets the steering ratio Larm/Rs.";
    TorsionBarStiffness: "torsion_bar_stiffness", "ks", "Nm/rad", 170.0, [0.1, 1e7] search [30.0, 10_000.0], fixed, Steering, "Torsion bar stiffness between steering wheel and pinion.";
    SteeringWheelInertia: "steering_wheel_inertia", "Js", "kg m^2", 0.0, [0.0, 2.0], tunable, Effect, "Steering wheel inertia felt by the driver (paper: 0).";
    TorsionBarDamping: "torsion_bar_damping", "bs", "Nm s/rad", 0.07, [0.0, 1000.0] search [1e-3, 5.0], tunable, Steering, "Damping across the torsion bar (Table 4 column damping).";
    RackDamping: "rack_damping", "br", "N s/m", 0.2, [0.0, 1e6] search [1e-3, 1e5], tunable, Steering, "Rack damping (Table 4, as printed).";
    RackMass: "rack_mass", "mr", "kg", 50.0, [1e-4, 10_000.0] search [2.0, 500.0], fixed, Steering, "Equivalent mass of rack, suspension and wheels.";
    SteeringArm: "steering_arm", "Larm", "m", 0.1667, [0.01, 2.0] search [0.05, 0.5], fixed, Steering, "Lever from tie-rod to upright: wheel angle = rack travel / Larm.";
    SteerTrail: "steer_trail", "Ltrail", "m", 0.05, [-0.2, 0.5] search [-0.05, 0.2], tunable, Steering, "Total steer trail (mechanical + pneumatic): aligning torque per front lateral force.";
    LiftLever: "lift_lever", "Llift", "m", 0.05, [-0.5, 0.5] search [-0.2, 0.2], tunable, Steering, "Lift-torque lever Ldist cos(caster) sin(kingpin): centring from raising the car.";
}

/// Number of base-model parameters (the first rows of the table).
pub const N_BASE: usize = BASE.len();

impl P {
    /// The parameter at row `i` of the table (the table's assembly and the effect registry
    /// number the effect parameters with it).
    pub(crate) const fn at(i: usize) -> P {
        assert!(i < u16::MAX as usize);
        P(i as u16)
    }

    /// Row in the table and index in a parameter set's values.
    #[inline]
    pub const fn index(self) -> usize {
        self.0 as usize
    }
}

/// A parameter set as the effects read it: every value, indexed by [`P`] (`p[P::FrictionTorque]`).
/// A `Params` derefs to it, so a `&Params` is passed where a `&Values` is asked for.
pub type Values = [f64];

impl std::ops::Index<P> for Values {
    type Output = f64;
    #[inline]
    fn index(&self, p: P) -> &f64 {
        &self[p.index()]
    }
}

impl std::ops::IndexMut<P> for Values {
    #[inline]
    fn index_mut(&mut self, p: P) -> &mut f64 {
        &mut self[p.index()]
    }
}
