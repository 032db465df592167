//! Cars side by side (paper Fig. 4: five cars' metrics over speed): each car's robust fits over
//! mean speed per cone distance (docs/MODEL.md §9), read at common speeds so cars driven at
//! slightly different speeds can be compared in one table. A fit is read only within the speeds
//! the car was driven at (plus [`SPEED_MARGIN_KMH`]), never extrapolated.

use std::collections::BTreeMap;

use serde::Serialize;

use super::tune::{speed_fits, CarRun, SpeedFits};
use crate::signal::robust::poly_eval;

/// How far outside a car's driven speed range its fit is still read, km/h (a run "at 50 km/h"
/// averages 49.6 km/h; refusing 50 would empty the table for no reason).
pub const SPEED_MARGIN_KMH: f64 = 2.0;

/// One car's fits over speed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CarFits {
    pub car: String,
    pub runs: Vec<CarRun>,
    pub fits: SpeedFits,
    /// Driven mean-speed range per cone distance (m, rounded), km/h.
    pub speed_range: BTreeMap<u32, (f64, f64)>,
}

impl CarFits {
    pub fn new(car: impl Into<String>, runs: Vec<CarRun>) -> Self {
        let mut speed_range: BTreeMap<u32, (f64, f64)> = BTreeMap::new();
        for r in &runs {
            let e = speed_range.entry(r.cone_distance_m.round() as u32).or_insert((f64::INFINITY, f64::NEG_INFINITY));
            e.0 = e.0.min(r.metrics.mean_speed_kmh);
            e.1 = e.1.max(r.metrics.mean_speed_kmh);
        }
        CarFits { car: car.into(), fits: speed_fits(&runs), runs, speed_range }
    }

    /// The three metrics from the fits at `speed_kmh` and cone distance `b` (m, rounded); None
    /// per metric where there is no fit or the speed is outside the driven range.
    pub fn at(&self, b: u32, speed_kmh: f64) -> MetricsAt {
        let inside =
            self.speed_range.get(&b).is_some_and(|&(lo, hi)| speed_kmh >= lo - SPEED_MARGIN_KMH && speed_kmh <= hi + SPEED_MARGIN_KMH);
        let read = |m: &BTreeMap<u32, Option<Vec<f64>>>| -> Option<f64> {
            let k = m.get(&b)?.as_ref()?;
            inside.then(|| poly_eval(k, speed_kmh))
        };
        MetricsAt {
            steering_sensitivity: read(&self.fits.steering_sensitivity),
            torque_gradient: read(&self.fits.torque_gradient),
            lat_acc_range: read(&self.fits.lat_acc_range),
        }
    }
}

/// The metrics of one car at one speed and cone distance, from its fits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MetricsAt {
    /// g/100°.
    pub steering_sensitivity: Option<f64>,
    /// Nm/g.
    pub torque_gradient: Option<f64>,
    /// g.
    pub lat_acc_range: Option<f64>,
}

/// One row of the side-by-side table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CompareRow {
    pub car: String,
    pub cone_distance_m: u32,
    pub speed_kmh: f64,
    pub metrics: MetricsAt,
}

/// Speeds every car was driven at, per cone distance: the overlap of the cars' speed ranges
/// (with the margin), its ends rounded inward to 5 km/h, and the middle when the ends are more
/// than 10 km/h apart. Empty when the cars share no speed at `b`.
pub fn common_speeds(cars: &[CarFits], b: u32) -> Vec<f64> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for c in cars {
        let Some(&(l, h)) = c.speed_range.get(&b) else { return Vec::new() };
        lo = lo.max(l - SPEED_MARGIN_KMH);
        hi = hi.min(h + SPEED_MARGIN_KMH);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let (lo, hi) = ((lo / 5.0).ceil() * 5.0, (hi / 5.0).floor() * 5.0);
    match hi - lo {
        d if d < 0.0 => Vec::new(),
        d if d < 1e-9 => vec![lo],
        d if d > 10.0 => vec![lo, ((lo + hi) / 10.0).round() * 5.0, hi],
        _ => vec![lo, hi],
    }
}

/// The table: for every cone distance the cars share, every car at every common speed.
pub fn table(cars: &[CarFits]) -> Vec<CompareRow> {
    let mut bs: Vec<u32> = cars.iter().flat_map(|c| c.speed_range.keys().copied()).collect();
    bs.sort();
    bs.dedup();
    let mut rows = Vec::new();
    for b in bs {
        for v in common_speeds(cars, b) {
            for c in cars {
                rows.push(CompareRow { car: c.car.clone(), cone_distance_m: b, speed_kmh: v, metrics: c.at(b, v) });
            }
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::Metrics;

    fn run(b: f64, v: f64, ss: f64) -> CarRun {
        let metrics = Metrics {
            steering_sensitivity_g_per_100deg: ss,
            sensitivity_correlation: 1.0,
            torque_gradient_nm_per_g: Some(10.0 + v / 10.0),
            torque_correlation: Some(1.0),
            lat_acc_range_g: 0.01 * v,
            mean_speed_kmh: v,
            max_driver_torque_nm: None,
            hysteresis: None,
            samples: 1000,
            usable_for_fits: true,
        };
        CarRun { source: format!("b{b}v{v}"), cone_distance_m: b, cone_offset_m: 3.0, metrics, lat_acc_noise_mps2: 0.0 }
    }

    #[test]
    fn fits_are_read_at_common_speeds_and_never_extrapolated() {
        // Car A: SS = 0.01 v exactly linear (the quadratic fit reproduces it); driven 24-51 km/h
        // (five speeds: a robust quadratic needs more points than coefficients).
        let a = CarFits::new("A", [24.0, 30.0, 37.0, 44.0, 51.0].iter().map(|&v| run(35.0, v, 0.01 * v)).collect());
        // Car B driven 30-49 km/h only.
        let b = CarFits::new("B", [30.0, 35.0, 40.0, 45.0, 49.0].iter().map(|&v| run(35.0, v, 0.02 * v)).collect());
        let cars = [a, b];
        // Overlap 28..51 with the margin, rounded inward: 30 and 50, middle 40.
        assert_eq!(common_speeds(&cars, 35), vec![30.0, 40.0, 50.0]);
        assert!(common_speeds(&cars, 55).is_empty());
        let rows = table(&cars);
        assert_eq!(rows.len(), 6);
        let at = |car: &str, v: f64| rows.iter().find(|r| r.car == car && r.speed_kmh == v).unwrap().metrics;
        assert!((at("A", 40.0).steering_sensitivity.unwrap() - 0.40).abs() < 1e-6);
        assert!((at("B", 50.0).steering_sensitivity.unwrap() - 1.00).abs() < 1e-6);
        assert!((at("B", 30.0).torque_gradient.unwrap() - 13.0).abs() < 1e-6);
        // Car B's fit is not read at 60 km/h (driven up to 49).
        assert_eq!(cars[1].at(35, 60.0).steering_sensitivity, None);
        assert_eq!(cars[1].at(55, 40.0).steering_sensitivity, None);
    }
}
