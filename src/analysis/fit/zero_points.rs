//! Sensor zero points of measured recordings (docs/MODEL.md §11.10). A real car's steering-angle
//! sensor, accelerometer and gyro each read something other than zero when the car goes straight,
//! and the model's zero is "straight". A fit of a measured car therefore estimates the three zero
//! points with the physics, by default.
//!
//! The angle offset and the gyro's bias are correlated in a fit of a curvy drive: an angle offset
//! turns the car a little all the time, which the model shows as a constant yaw rate. The straights
//! tell them apart: driving straight the yaw rate is zero whatever the angle, so the gyro's reading
//! there *is* its bias, and the angle's reading is the offset up to what the road's crossfall needs.
//! Each straight reading enters the fit as a prior: one residual row (value - reading)/sd beside the
//! measured samples, with sd its uncertainty (the spread between runs, floored by what a straight
//! can vouch for), so the data may still move a zero point, but one never stands in for the other.

use serde::Serialize;

use super::FitData;
use crate::model::P;

/// A prior on a parameter: one residual row (value - mean)/sd in the fit's cost.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Prior {
    #[serde(skip)]
    pub param: P,
    pub name: &'static str,
    pub mean: f64,
    pub sd: f64,
    /// The row's weight against the samples' (`commensurate_weight`; 1 until the fit sets it).
    #[serde(skip)]
    pub weight: f64,
}

impl Prior {
    pub fn new(param: P, mean: f64, sd: f64) -> Self {
        Prior { param, name: param.name(), mean, sd, weight: 1.0 }
    }

    /// The residual row for a parameter value.
    pub fn residual(&self, value: f64) -> f64 {
        self.weight * (value - self.mean) / self.sd
    }
}

/// The weight that puts a prior row on the samples' footing. The samples are weighted by their
/// white noise, but a real car's residual is mostly model error: S/N noise variances per sample,
/// and slow (a long-run variance factor kappa), so N samples carry about N/(kappa S/N) units of
/// information, not N. A prior row in plain units would then count for nothing against them and
/// the zero points would drift wherever the model's error pulls them; scaled by sqrt(kappa S/N) it
/// counts as one reading of its own uncertainty, as it should.
pub fn commensurate_weight(cost_per_sample: f64, kappa: f64) -> f64 {
    (cost_per_sample.max(1.0) * kappa.max(1.0)).sqrt()
}

/// Least straight driving that vouches for a zero point, s: a few seconds of a straight average out
/// the driver's small corrections.
pub const MIN_STRAIGHT_S: f64 = 3.0;
/// Floor of the yaw-rate bias's uncertainty from the straights, rad/s (0.15 deg/s: a MEMS gyro's
/// bias drifts by 0.1-0.2 deg/s over minutes with temperature, so the straights of one part of a
/// drive vouch for another's only that well).
pub const YAW_BIAS_SD_RADPS: f64 = 0.15 * std::f64::consts::PI / 180.0;
/// Floor of the angle offset's uncertainty from the straights, rad (0.25 deg: a 2 % crossfall or a
/// slightly pulling car needs a few tenths of a degree at the wheel to go straight).
pub const ANGLE_OFFSET_SD_RAD: f64 = 0.25 * std::f64::consts::PI / 180.0;

/// The calibration terms a fit of these recordings estimates by default: for measured runs the
/// angle offset, the accelerometer's offset and, with a gyro whose rate is fitted, its bias.
pub fn default_terms(data: &FitData, use_yaw_rate: bool) -> Vec<P> {
    if !data.measured() {
        return Vec::new();
    }
    let mut t = vec![P::AngleOffset];
    if data.has_lat_acc() {
        t.push(P::LatAccOffset);
    }
    if use_yaw_rate && data.has_yaw_rate() {
        t.push(P::YawRateBias);
    }
    t
}

/// One sensor's straight reading (deg or deg/s).
type Reading = fn(&crate::analysis::events::SensorReadings) -> Option<f64>;

/// Priors from the straights for the free zero points among `free` (the angle offset and the yaw-rate
/// bias), pooled over the runs weighted by their straight samples. None for a term without
/// `MIN_STRAIGHT_S` of straight driving.
pub fn priors(data: &FitData, free: &[P]) -> Vec<Prior> {
    let deg = std::f64::consts::PI / 180.0;
    let mut out = Vec::new();
    let terms: [(P, Reading, f64); 2] =
        [(P::AngleOffset, |s| s.angle_deg, ANGLE_OFFSET_SD_RAD), (P::YawRateBias, |s| s.yaw_rate_dps, YAW_BIAS_SD_RADPS)];
    for (p, read, floor) in terms {
        if !free.contains(&p) {
            continue;
        }
        // (reading in rad or rad/s, straight seconds) per run.
        let readings: Vec<(f64, f64)> = data
            .runs
            .iter()
            .filter_map(|r| {
                let s = r.straight.as_ref()?;
                Some((read(s)? * deg, s.samples as f64 / r.sample_rate_hz.max(1e-9)))
            })
            .collect();
        let secs: f64 = readings.iter().map(|r| r.1).sum();
        if secs < MIN_STRAIGHT_S {
            continue;
        }
        let mean = readings.iter().map(|(v, w)| v * w).sum::<f64>() / secs;
        let spread = (readings.iter().map(|(v, w)| w * (v - mean).powi(2)).sum::<f64>() / secs).sqrt();
        out.push(Prior::new(p, mean, spread.max(floor)));
    }
    out
}
