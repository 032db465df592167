//! A car from its data sheet: every model parameter filled from the few figures a manufacturer or
//! a spec sheet gives, with the rule for each default stated and the provenance of every value kept
//! in the preset (docs/MODEL.md §2-§5).
//!
//! Rules (each a default only where the user gave nothing):
//! - lf, lr from the wheelbase and either lf itself or the front axle's share of the static weight
//!   (front share = lr / L, eqs. 6-7).
//! - The steering ratio is Larm/Rs; Larm keeps the paper's 0.1667 m and Rs = Larm/ratio (the data
//!   see only the ratio, `analysis::fit`).
//! - Yaw inertia Iz = m (rho L)^2 with the radius-of-gyration ratio rho = [`GYRATION_RATIO`] = 0.48
//!   (passenger cars and SUVs: k/L about 0.45-0.50; openpilot scales Iz the same way, m L^2 times
//!   2500/(1462 2.70^2) = 0.235 = 0.485^2).
//! - Cornering stiffnesses: given per axle, or from a tyre class's cornering coefficient (axle
//!   stiffness per unit of axle load, 1/rad, [`TyreClass`]); the peak friction from the class
//!   (the default class's when the stiffnesses are given). They enter the model as the Magic
//!   Formula's peak D (the class's friction: the grip `tyre_saturation` ends at, MODEL.md §3.1),
//!   the reference slip alpha_ref at which that Magic Formula's secant is the front stiffness
//!   (Cf = mu(alpha_ref) Ffz / alpha_ref with the paper's B and C, eq. 8) and the `axle_balance`
//!   ratio k (Cr = (1 + k) mu Frz / alpha_ref). The paper's class gives back the paper's
//!   D = 0.9 at alpha_ref = 0.1 rad.
//! - EPS: the assist map, torsion bar and rack from a typical class ([`EpsClass`]); the paper's car
//!   (a pinion-type EPS) is the reference.

use serde::Serialize;
use serde_json::{json, Map, Value};

use crate::model::tyre::mu;
use crate::model::{Params, G, P};
use crate::preset::Preset;

/// Yaw radius of gyration over wheelbase used when the yaw inertia is not given.
pub const GYRATION_RATIO: f64 = 0.48;

/// A typical tyre, as axle cornering coefficients (N/rad per N of axle load).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum TyreClass {
    /// The paper's tyre (B 6.9, C 1.7, D 0.9 at 0.1 rad: 7.7 /rad on both axles, neutral steer).
    Paper,
    /// Touring / comfort passenger-car tyres: 9.5 front, 12.5 rear.
    Touring,
    /// SUV all-season tyres, softer carcass and the higher rear share of an understeering SUV: 9 front,
    /// 13 rear (openpilot's RAV4 gives 12.4 and 19.5 1/rad; effective axle values, with compliance).
    Suv,
    /// Performance tyres: 12 front, 14 rear.
    Performance,
}

impl TyreClass {
    pub const ALL: [TyreClass; 4] = [TyreClass::Paper, TyreClass::Touring, TyreClass::Suv, TyreClass::Performance];

    pub fn name(self) -> &'static str {
        match self {
            TyreClass::Paper => "paper",
            TyreClass::Touring => "touring",
            TyreClass::Suv => "suv",
            TyreClass::Performance => "performance",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == s)
    }

    /// Cornering coefficients (front, rear), 1/rad. Gillespie (ch. 6) gives about 0.2 per degree
    /// (11.5 /rad) for a radial tyre alone; the axle's effective value is lower on the steered axle
    /// (steering compliance) and higher at the rear of an understeering car.
    pub fn coefficients(self) -> (f64, f64) {
        match self {
            TyreClass::Paper => {
                let c = mu(6.9, 1.7, 0.9, 0.1) / 0.1;
                (c, c)
            }
            TyreClass::Touring => (9.5, 12.5),
            TyreClass::Suv => (9.0, 13.0),
            TyreClass::Performance => (12.0, 14.0),
        }
    }

    /// Peak friction coefficient (the Magic Formula's D): dry-road figures, the paper's 0.9 for its
    /// own tyre (Milliken ch. 2: 0.9-1.1 for road tyres, above 1.1 for performance compounds).
    pub fn peak_friction(self) -> f64 {
        match self {
            TyreClass::Paper => 0.9,
            TyreClass::Touring => 1.0,
            TyreClass::Suv => 0.9,
            TyreClass::Performance => 1.15,
        }
    }
}

/// The Magic Formula's peak D and reference slip alpha_ref (rad) at which its secant
/// D sin(C atan(B alpha_ref)) / alpha_ref is the cornering coefficient `c` (1/rad per N of load),
/// with the paper's B and C, for the peak friction `peak`. The secant falls from B C D at no slip,
/// so alpha_ref is found by bisection in the admissible range; a coefficient beyond B C D asks for
/// more friction, and D is raised to give it at the smallest reference slip, said in the rule.
pub fn tyre_for(c: f64, peak: f64, b: f64, cpac: f64) -> (f64, f64, Option<String>) {
    let (lo_a, hi_a) = (1e-3, 0.5);
    let secant = |d: f64, a: f64| mu(b, cpac, d, a) / a;
    let (d, note) = if secant(peak, lo_a) < c {
        let d = c / secant(1.0, lo_a);
        (d, Some(format!("peak friction raised from {peak} to {d:.3}: that stiffness needs it")))
    } else if secant(peak, hi_a) > c {
        let d = c / secant(1.0, hi_a);
        (d, Some(format!("peak friction lowered from {peak} to {d:.3}: that stiffness allows no more")))
    } else {
        (peak, None)
    };
    let (mut lo, mut hi) = (lo_a, hi_a);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if secant(d, mid) > c {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (d, 0.5 * (lo + hi), note)
}

/// Where the assist motor sits; sets the assist map and the rack's equivalent mass.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum EpsClass {
    /// Column EPS (small cars): less assist (gain 6), lighter rack (40 kg).
    Column,
    /// Pinion EPS: the paper's car (Tmin 0.7, Tmax 8, gain 9, rack 50 kg).
    Pinion,
    /// Rack EPS (large cars, SUVs): more assist (gain 12), Tmin 1.0 Nm, rack 60 kg.
    Rack,
}

impl EpsClass {
    pub const ALL: [EpsClass; 3] = [EpsClass::Column, EpsClass::Pinion, EpsClass::Rack];

    pub fn name(self) -> &'static str {
        match self {
            EpsClass::Column => "column",
            EpsClass::Pinion => "pinion",
            EpsClass::Rack => "rack",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == s)
    }

    /// (Tmin, Tmax, gain, rack mass).
    fn values(self) -> (f64, f64, f64, f64) {
        match self {
            EpsClass::Column => (0.7, 8.0, 6.0, 40.0),
            EpsClass::Pinion => (0.7, 8.0, 9.0, 50.0),
            EpsClass::Rack => (1.0, 8.0, 12.0, 60.0),
        }
    }
}

/// Where the centre of gravity is given from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CgSpec {
    /// lf, m.
    ToFront(f64),
    /// Front axle's share of the static weight, %.
    FrontLoadPct(f64),
}

/// How the tyres are given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TyreSpec {
    /// Axle cornering stiffnesses Cf, Cr, N/rad.
    Stiffness(f64, f64),
    Class(TyreClass),
}

/// A data sheet. `None` fields take the stated defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct CarSpec {
    pub name: String,
    pub mass_kg: f64,
    pub wheelbase_m: f64,
    pub cg: CgSpec,
    pub steering_ratio: f64,
    pub yaw_inertia: Option<f64>,
    pub tyre: Option<TyreSpec>,
    pub eps: Option<EpsClass>,
}

/// The default tyre class when neither stiffnesses nor a class are given.
pub const DEFAULT_TYRE: TyreClass = TyreClass::Touring;
/// The default EPS class.
pub const DEFAULT_EPS: EpsClass = EpsClass::Pinion;

/// A value the builder cannot use; the sentence names the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct CarError(pub String);

fn check(name: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), CarError> {
    if !(v.is_finite() && v >= lo && v <= hi) {
        return Err(CarError(format!("{name} {v} {unit} is outside the plausible range [{lo}, {hi}] {unit}")));
    }
    Ok(())
}

/// The built car: the preset (with provenance) and, per parameter, "given" or the default's rule.
#[derive(Clone, Debug)]
pub struct Car {
    pub preset: Preset,
    pub provenance: Vec<(P, String)>,
}

impl CarSpec {
    /// Fill every parameter. Errors name the field and its plausible range.
    pub fn build(&self) -> Result<Car, CarError> {
        check("--mass", self.mass_kg, 100.0, 40_000.0, "kg")?;
        check("--wheelbase", self.wheelbase_m, 1.0, 8.0, "m")?;
        check("--steering-ratio", self.steering_ratio, 5.0, 40.0, "")?;
        let l = self.wheelbase_m;
        let mut prov: Vec<(P, String)> = Vec::new();
        let given = "given".to_string();
        let lf = match self.cg {
            CgSpec::ToFront(lf) => {
                check("--cg-to-front", lf, 0.1 * l, 0.9 * l, "m (10-90 % of the wheelbase)")?;
                prov.push((P::CgToFront, given.clone()));
                prov.push((P::CgToRear, "wheelbase - cg_to_front (given)".into()));
                lf
            }
            CgSpec::FrontLoadPct(pct) => {
                check("--front-axle-load-pct", pct, 10.0, 90.0, "%")?;
                prov.push((P::CgToFront, format!("wheelbase (1 - front axle load {pct} %) (given)")));
                prov.push((P::CgToRear, format!("wheelbase x front axle load {pct} % (given)")));
                l * (1.0 - pct / 100.0)
            }
        };
        let mut p = Params::nominal();
        p[P::Mass] = self.mass_kg;
        prov.push((P::Mass, given.clone()));
        p[P::CgToFront] = lf;
        p[P::CgToRear] = l - lf;
        p[P::PinionRadius] = p[P::SteeringArm] / self.steering_ratio;
        prov.push((P::PinionRadius, format!("steering_arm / steering ratio {} (given)", self.steering_ratio)));
        prov.push((P::SteeringArm, "the paper's 0.1667 m (the data see only the ratio steering_arm/pinion_radius)".into()));
        match self.yaw_inertia {
            Some(iz) => {
                check("--yaw-inertia", iz, 0.05 * self.mass_kg * l * l, 1.0 * self.mass_kg * l * l, "kg m^2 (0.05-1 m L^2)")?;
                p[P::YawInertia] = iz;
                prov.push((P::YawInertia, given.clone()));
            }
            None => {
                p[P::YawInertia] = self.mass_kg * (GYRATION_RATIO * l).powi(2);
                prov.push((P::YawInertia, format!("mass (radius of gyration {GYRATION_RATIO} x wheelbase)^2")));
            }
        }
        let (ffz, frz) = (self.mass_kg * G * (l - lf) / l, self.mass_kg * G * lf / l);
        let (cf, cr, class, rule) = match self.tyre {
            Some(TyreSpec::Stiffness(cf, cr)) => {
                for (n, c, load) in [("--cornering-stiffness-front", cf, ffz), ("--cornering-stiffness-rear", cr, frz)] {
                    check(n, c / load, 2.0, 40.0, "N/rad per N of axle load")?;
                }
                (cf, cr, DEFAULT_TYRE, "from the axle cornering stiffnesses (given)".to_string())
            }
            Some(TyreSpec::Class(t)) => {
                let (a, b) = t.coefficients();
                (a * ffz, b * frz, t, format!("tyre class {} ({a:.2} and {b:.2} 1/rad per N of axle load)", t.name()))
            }
            None => {
                let (a, b) = DEFAULT_TYRE.coefficients();
                (
                    a * ffz,
                    b * frz,
                    DEFAULT_TYRE,
                    format!("default tyre class {} ({a:.2} and {b:.2} 1/rad per N of axle load)", DEFAULT_TYRE.name()),
                )
            }
        };
        // D is the class's peak friction; alpha_ref the slip at which Cf = mu(alpha_ref) Ffz / alpha_ref.
        let (d, a, note) = tyre_for(cf / ffz, class.peak_friction(), p[P::PacejkaB], p[P::PacejkaC]);
        p[P::PacejkaD] = d;
        p[P::CorneringSlipRef] = a;
        p[P::RearStiffnessRatio] = cr / (cf * frz / ffz) - 1.0;
        let peak_rule = match (&self.tyre, note) {
            (Some(TyreSpec::Stiffness(..)), Some(n)) => format!("{n}, with the cornering stiffnesses (given)"),
            (_, Some(n)) => n,
            (Some(TyreSpec::Stiffness(..)), None) => {
                format!("the default tyre class {}'s peak friction, with the cornering stiffnesses (given)", DEFAULT_TYRE.name())
            }
            (_, None) => format!("the peak friction of tyre class {}", class.name()),
        };
        prov.push((P::PacejkaD, peak_rule));
        prov.push((
            P::CorneringSlipRef,
            format!("the slip at which that peak's Magic Formula gives the front cornering stiffness {cf:.0} N/rad {rule}"),
        ));
        prov.push((P::RearStiffnessRatio, format!("rear cornering stiffness {cr:.0} N/rad {rule}")));
        let eps = self.eps.unwrap_or(DEFAULT_EPS);
        let (tmin, tmax, gain, mr) = eps.values();
        p[P::AssistTMin] = tmin;
        p[P::AssistTMax] = tmax;
        p[P::AssistGain] = gain;
        p[P::RackMass] = mr;
        let how = if self.eps.is_some() { "" } else { "default " };
        for q in [P::AssistTMin, P::AssistTMax, P::AssistGain, P::RackMass] {
            prov.push((q, format!("{how}EPS class {}", eps.name())));
        }
        p.validate().map_err(|e| CarError(format!("the data sheet gives a car the model cannot simulate: {e}")))?;
        let rest: Vec<P> =
            crate::model::PARAMS.iter().map(|d| d.id).filter(|&q| q.is_base() && !prov.iter().any(|(r, _)| *r == q)).collect();
        prov.extend(rest.into_iter().map(|q| (q, "the paper's nominal value".to_string())));
        let mut map = Map::new();
        map.insert("source".into(), json!("steertune car (data sheet)"));
        let per: Map<String, Value> = prov.iter().map(|(q, s)| (q.name().to_string(), json!(s))).collect();
        map.insert("parameters".into(), Value::Object(per));
        let preset = Preset {
            name: self.name.clone(),
            description: format!(
                "{} from its data sheet: {} kg, wheelbase {} m, steering ratio {}",
                self.name, self.mass_kg, self.wheelbase_m, self.steering_ratio
            ),
            params: p,
            provenance: map,
        };
        Ok(Car { preset, provenance: prov })
    }
}

impl Car {
    /// Parameters the user gave.
    pub fn given(&self) -> Vec<P> {
        self.provenance.iter().filter(|(_, s)| crate::preset::is_given(s)).map(|(p, _)| *p).collect()
    }
}
