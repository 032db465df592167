//! `steertune car`: a preset from a car's data sheet (`crate::car`), with the provenance of every
//! value and the derived quantities engineers read.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use crate::car::{CarSpec, CgSpec, EpsClass, TyreClass, TyreSpec};
use crate::model::derived::{derive, DEFAULT_SPEEDS_KMH};

#[derive(Args, Debug)]
pub struct CarArgs {
    /// Name of the car (the preset's name).
    #[arg(long)]
    pub name: String,
    /// Mass with occupants, kg.
    #[arg(long)]
    pub mass: f64,
    /// Wheelbase, m.
    #[arg(long)]
    pub wheelbase: f64,
    /// Centre of gravity to the front axle, m.
    #[arg(long, conflicts_with = "front_axle_load_pct", required_unless_present = "front_axle_load_pct")]
    pub cg_to_front: Option<f64>,
    /// Front axle's share of the static weight, %.
    #[arg(long)]
    pub front_axle_load_pct: Option<f64>,
    /// Overall steering ratio (steering-wheel angle per road-wheel angle).
    #[arg(long)]
    pub steering_ratio: f64,
    /// Yaw moment of inertia, kg m^2 (default: mass (0.48 wheelbase)^2).
    #[arg(long)]
    pub yaw_inertia: Option<f64>,
    /// Front axle cornering stiffness, N/rad (with --cornering-stiffness-rear).
    #[arg(long, requires = "cornering_stiffness_rear", conflicts_with = "tyre")]
    pub cornering_stiffness_front: Option<f64>,
    /// Rear axle cornering stiffness, N/rad.
    #[arg(long, requires = "cornering_stiffness_front")]
    pub cornering_stiffness_rear: Option<f64>,
    /// Typical tyre class: paper, touring (default), suv, performance.
    #[arg(long)]
    pub tyre: Option<String>,
    /// EPS type: column, pinion (default), rack.
    #[arg(long)]
    pub eps: Option<String>,
    /// Speeds of the derived quantities, km/h (comma separated).
    #[arg(long, value_delimiter = ',', value_parser = super::values::speed_kmh)]
    pub speeds: Option<Vec<f64>>,
    /// Write the preset here (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

pub fn cmd_car(a: CarArgs) -> Result<(), String> {
    let cg = match (a.cg_to_front, a.front_axle_load_pct) {
        (Some(lf), _) => CgSpec::ToFront(lf),
        (None, Some(p)) => CgSpec::FrontLoadPct(p),
        (None, None) => return Err("give --cg-to-front M or --front-axle-load-pct P".into()),
    };
    let tyre = match (a.cornering_stiffness_front, a.cornering_stiffness_rear, &a.tyre) {
        (Some(f), Some(r), _) => Some(TyreSpec::Stiffness(f, r)),
        (_, _, Some(t)) => Some(TyreSpec::Class(
            TyreClass::from_name(t)
                .ok_or_else(|| format!("--tyre {t}: unknown tyre class (known: {})", TyreClass::ALL.map(|t| t.name()).join(", ")))?,
        )),
        _ => None,
    };
    let eps = match &a.eps {
        Some(e) => Some(
            EpsClass::from_name(e)
                .ok_or_else(|| format!("--eps {e}: unknown EPS type (known: {})", EpsClass::ALL.map(|t| t.name()).join(", ")))?,
        ),
        None => None,
    };
    let spec = CarSpec {
        name: a.name.clone(),
        mass_kg: a.mass,
        wheelbase_m: a.wheelbase,
        cg,
        steering_ratio: a.steering_ratio,
        yaw_inertia: a.yaw_inertia,
        tyre,
        eps,
    };
    let car = spec.build().map_err(|e| e.to_string())?;
    let speeds = a.speeds.unwrap_or_else(|| DEFAULT_SPEEDS_KMH.to_vec());
    let derived = derive(&car.preset.params, &speeds);
    if let Some(out) = &a.out {
        car.preset.save(out).map_err(|e| e.to_string())?;
    }
    if a.json {
        let mut preset = car.preset.to_json();
        preset["derived"] = json!(derived);
        println!("{}", serde_json::to_string_pretty(&preset).expect("JSON of numbers and strings"));
        return Ok(());
    }
    println!("{}: {}", car.preset.name, car.preset.description);
    println!("{:<24} {:>12}  source", "parameter", "value");
    for (p, src) in &car.provenance {
        println!("{:<24} {:>12.6}  {src}", p.name(), car.preset.params[*p]);
    }
    println!("derived:");
    for l in derived.lines() {
        println!("  {l}");
    }
    if let Some(out) = &a.out {
        println!("wrote {}", out.display());
    }
    Ok(())
}
