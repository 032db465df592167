//! A car at the limit without a torque channel, as a new user's real recording of one would be
//! (docs/MODEL.md §11.9): a data-sheet performance car (1250 kg, wheelbase 2.6 m, CG 1.17 m behind
//! the front axle, steering ratio 16) whose true tyres are grippier than the class default and
//! saturate, with a lighter yaw inertia and the zero points of a real logger; wide (6 m) lane
//! changes at 60-80 km/h as a circuit's chicane asks, above 1 g; recorded at 100 Hz without a
//! torque sensor and not marked synthetic (a real car's zero points are unknown). The default-path
//! tests (`tests/real_car_defaults.rs`) and `steertune bench --diagnose-only` use it.

use crate::car::{Car, CarSpec, CgSpec, TyreClass, TyreSpec};
use crate::data::schema::META_SYNTHETIC;
use crate::data::Recording;
use crate::model::{Params, P};

use super::{generate, SynthConfig};

/// The true angle offset, deg, and gyro bias, deg/s, of the logger.
pub const ANGLE_OFFSET_DEG: f64 = 0.3;
pub const YAW_RATE_BIAS_DPS: f64 = -0.4;
/// The test speeds, km/h.
pub const SPEEDS_KMH: [f64; 5] = [60.0, 65.0, 70.0, 75.0, 80.0];

/// The car as its data sheet gives it.
pub fn data_sheet() -> Car {
    CarSpec {
        name: "limit-car".into(),
        mass_kg: 1250.0,
        wheelbase_m: 2.6,
        cg: CgSpec::ToFront(1.17),
        steering_ratio: 16.0,
        yaw_inertia: None,
        tyre: Some(TyreSpec::Class(TyreClass::Performance)),
        eps: None,
    }
    .build()
    .expect("the data sheet lies inside every plausible range")
}

/// How much stiffer the true tyres are than the data sheet's class (semi-slicks), and how much
/// grippier: stiffness and grip are two properties of a tyre (MODEL.md §3.1).
pub const STIFFNESS_FACTOR: f64 = 1.35;
pub const GRIP_FACTOR: f64 = 1.1;

/// The true car: the data sheet's figures, tyres 35 % stiffer (the stiffness factor B for it) and
/// 10 % grippier (D) than the class, the rear's share 10 % higher, the yaw inertia 12 % lower,
/// `saturation` of the tyres, and the logger's zero points.
pub fn truth(sheet: &Params, saturation: f64) -> Params {
    let mut t = *sheet;
    let a = sheet[P::CorneringSlipRef];
    let coefficient = crate::model::tyre::mu(sheet[P::PacejkaB], sheet[P::PacejkaC], sheet[P::PacejkaD], a) / a;
    t[P::PacejkaD] *= GRIP_FACTOR;
    t[P::PacejkaB] = crate::model::magic_formula::stiffness_factor_for(STIFFNESS_FACTOR * coefficient, t[P::PacejkaD], t[P::PacejkaC], a)
        .expect("a stiffer tyre of the same shape exists");
    t[P::YawInertia] *= 0.88;
    t[P::RearStiffnessRatio] = sheet[P::RearStiffnessRatio] * 1.1;
    t[P::Saturation] = saturation;
    t[P::AngleOffset] = ANGLE_OFFSET_DEG.to_radians();
    t[P::YawRateBias] = YAW_RATE_BIAS_DPS.to_radians();
    t
}

/// The runs at `SPEEDS_KMH` over the cone distances `cone_distances_m`, as a logger without a
/// torque sensor writes them.
pub fn logged(params: &Params, cone_distances_m: &[f64], seed: u64) -> Result<Vec<Recording>, String> {
    let mut cfg = SynthConfig::new(*params, "limit-car");
    cfg.speeds_kmh = SPEEDS_KMH.to_vec();
    cfg.cone_distances_m = cone_distances_m.to_vec();
    cfg.cone_offset_m = 6.0;
    cfg.seed = seed;
    let mut recs = generate(&cfg)?;
    for r in &mut recs {
        r.steer_torque_nm = None;
        r.metadata.retain(|(k, _)| k != META_SYNTHETIC);
    }
    Ok(recs)
}
