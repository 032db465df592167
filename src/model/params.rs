//! Every model parameter, declared once (MODEL.md §2 and the effect parameters of §12).
//!
//! The base model's parameters are the `base_params!` table in `param_def.rs` (with the types
//! every effect imports); each effect declares its own parameters in its module
//! (`effects/<name>.rs`), and [`PARAMS`] is assembled here, above both, at compile time in
//! registry order (`effects::REGISTRY`). That table is the only place a parameter's name,
//! unit, nominal value, bounds, group and meaning are written. Preset files, CLI flags, the
//! sensitivity table, the fitter and the GUI sliders all iterate [`PARAMS`]. Values live in a flat
//! array ([`Params`]) indexed by [`P`], so a whole parameter set is `Copy` and cheap to perturb in a
//! parallel sweep.
//!
//! Bounds are the physically admissible range: a preset outside them is rejected with a sentence
//! naming the parameter. They are deliberately wide (a tiny rack mass is admissible so that an
//! unstable combination is reported as "diverged", not refused); the fitter uses its own tighter
//! box around the starting point.

use super::effects;
use super::param_def::BASE;
pub use super::param_def::{Group, ParamDecl, ParamDef, Values, G, N_BASE, P};

/// Number of parameters.
pub const N_PARAMS: usize = N_BASE + effects::declared_params();

/// The declaration table: the base rows, then each effect's in registry order.
pub const PARAMS: &[ParamDef] = &build_table();

const fn build_table() -> [ParamDef; N_PARAMS] {
    let mut out = [BASE[0]; N_PARAMS];
    let mut i = 0;
    while i < N_BASE {
        out[i] = BASE[i];
        i += 1;
    }
    let decls = effects::DECLS;
    let mut e = 0;
    while e < decls.len() {
        let mut k = 0;
        while k < decls[e].len() {
            let d = decls[e][k];
            out[i] = ParamDef {
                id: P::at(i),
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
                tunable: d.tunable,
                search: d.search,
                alias: d.alias,
                plausible: d.plausible,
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

impl std::fmt::Debug for P {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl P {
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

/// The effects read a set as [`Values`] (they sit below this table and cannot name its size).
impl std::ops::Deref for Params {
    type Target = Values;
    #[inline]
    fn deref(&self) -> &Values {
        &self.values
    }
}

impl std::ops::DerefMut for Params {
    #[inline]
    fn deref_mut(&mut self) -> &mut Values {
        &mut self.values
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
    /// An effect's own check (`EffectDef::validate`), its sentence.
    #[error("{0}")]
    Effect(String),
}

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
        for check in super::effects::REGISTRY.iter().filter_map(|e| e.validate) {
            check(&self.values).map_err(ParamError::Effect)?;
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
        assert!(Params::nominal()
            .with(P::RelaxationLength, crate::model::effects::tyre_relaxation::MIN_RELAXATION_LENGTH_M)
            .validate()
            .is_ok());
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
