//! Sensor calibration as fitted quantities (docs/MODEL.md §11-§12): which terms a fit estimates, a
//! first guess for a torque channel in unknown units, what the fit found in the units of the
//! sensors, and the flags for offsets and gains too large to be calibration (they then stand in for
//! physics the model lacks).

use super::{FitData, FitResult};
use crate::model::{Model, Params, SteeringMode, G, P};
use crate::sim::replay::replay_with_step;
use crate::stats::quantisation_step;

/// The names `fit --calibrate` accepts and the parameter each fits: the command-line alias each
/// calibration term's parameter declares (`ParamDef::alias`), in registry order.
pub fn calibration_terms() -> Vec<(&'static str, P)> {
    crate::model::effects::CALIBRATIONS.iter().flat_map(|e| e.params.iter()).filter_map(|&p| Some((p.def().alias?, p))).collect()
}

/// An offset larger than this many resolution steps of its sensor is flagged.
pub const OFFSET_RESOLUTIONS: f64 = 5.0;
/// Smallest offsets flagged whatever the resolution: 0.5 deg of steering angle (a wheel set
/// straight by eye), 0.02 g (a 2 % road crossfall tilts an accelerometer by that much), 1 deg/s of
/// gyro bias (automotive MEMS yaw-rate sensors are specified to about +-1 deg/s).
pub const MIN_FLAGGED_ANGLE_RAD: f64 = 0.5 * std::f64::consts::PI / 180.0;
pub const MIN_FLAGGED_LAT_ACC_MPS2: f64 = 0.02 * G;
pub const MIN_FLAGGED_YAW_RATE_RADPS: f64 = 1.0 * std::f64::consts::PI / 180.0;
/// A lateral accelerometer's gain error beyond 5 % (a real sensor's is about 1 %) or a torque
/// sensor's beyond 15 % with a known unit is flagged.
pub const MAX_LAT_ACC_GAIN_ERROR: f64 = 0.05;
pub const MAX_TORQUE_GAIN_ERROR: f64 = 0.15;

/// Parameters for a list of calibration term names.
pub fn parse_terms(names: &[String]) -> Result<Vec<P>, String> {
    let terms = calibration_terms();
    names
        .iter()
        .map(|n| {
            terms.iter().find(|(m, _)| m == n).map(|&(_, p)| p).ok_or_else(|| {
                format!(
                    "--calibrate {n}: unknown calibration term (known: {})",
                    terms.iter().map(|(m, _)| *m).collect::<Vec<_>>().join(", ")
                )
            })
        })
        .collect()
}

/// Terms the data themselves ask for: the torque scale when a run's torque is in unknown units.
pub fn required_terms(data: &FitData) -> Vec<P> {
    if data.runs.iter().any(|r| r.torque.is_some() && !r.torque_unit_known) {
        vec![P::TorqueGainLog]
    } else {
        Vec::new()
    }
}

/// Least-squares torque gain of the recorded torque over the model's (ln of it), for a start in
/// the right decade when the channel is in raw counts; None when it cannot be formed.
pub fn initial_torque_gain_log(data: &FitData, params: &Params, dt: f64) -> Option<f64> {
    let model = Model::new(&params.with(P::TorqueGainLog, 0.0)).ok()?.with_mode(SteeringMode::Compliant);
    let (mut num, mut den) = (0.0, 0.0);
    for run in &data.runs {
        let Some(td) = &run.torque else { continue };
        let sim = replay_with_step(&model, &run.input, dt).ok()?;
        num += td.iter().zip(&sim.torque).map(|(a, b)| a * b).sum::<f64>();
        den += sim.torque.iter().map(|b| b * b).sum::<f64>();
    }
    let g = num / den;
    (g.is_finite() && g > 0.0).then(|| g.ln())
}

/// Resolution of a channel over the runs (its quantisation step, else 0).
fn resolution<'a>(series: impl Iterator<Item = &'a [f64]>) -> f64 {
    series.filter_map(quantisation_step).fold(0.0, f64::max)
}

/// What the fit found for each fitted calibration term, one sentence each, and the flags.
pub fn findings(res: &FitResult, data: &FitData) -> (Vec<String>, Vec<String>) {
    let (mut found, mut flags) = (Vec::new(), Vec::new());
    let fitted = |p: P| res.free.iter().find(|f| f.name == p.name());
    let deg = 180.0 / std::f64::consts::PI;
    let unknown_unit = data.runs.iter().any(|r| r.torque.is_some() && !r.torque_unit_known);
    if let Some(f) = fitted(P::TorqueGainLog) {
        let g = f.value.exp();
        if unknown_unit {
            found.push(format!("torque sensor scale: {g:.4} counts per Nm (1 count = {:.5} Nm)", 1.0 / g));
        } else {
            found.push(format!("torque sensor gain: {g:.4} (the channel reads {:+.1} % of the torque)", 100.0 * (g - 1.0)));
            if (g - 1.0).abs() > MAX_TORQUE_GAIN_ERROR {
                flags.push(format!("the torque gain {g:.3} is far from 1 for a channel in Nm: it probably stands in for the assist or the aligning torque (fit those instead)"));
            }
        }
    }
    if let Some(f) = fitted(P::LatAccGainLog) {
        let g = f.value.exp();
        found.push(format!("lateral accelerometer gain: {g:.4}"));
        if (g - 1.0).abs() > MAX_LAT_ACC_GAIN_ERROR {
            flags.push(format!(
                "the lateral accelerometer gain {g:.3} is more than {:.0} % from 1: it probably stands in for the tyre, the steering ratio or body roll",
                100.0 * MAX_LAT_ACC_GAIN_ERROR
            ));
        }
    }
    let offset = |p: P, unit: f64, unit_name: &str, res: f64, min: f64, what: &str, found: &mut Vec<String>, flags: &mut Vec<String>| {
        if let Some(f) = fitted(p) {
            found.push(format!("{what}: {:+.4} {unit_name}", f.value * unit));
            let limit = (OFFSET_RESOLUTIONS * res).max(min);
            if f.value.abs() > limit {
                let resolution = if res > 0.0 { format!("{} {unit_name}", sig3(res * unit)) } else { "not found in the data".to_string() };
                flags.push(format!(
                    "the {what} {:+.3} {unit_name} is larger than {OFFSET_RESOLUTIONS} x the sensor's resolution ({resolution}), at least {} {unit_name}: it probably stands in for something the model lacks (an asymmetry, a drift, a missing effect)",
                    f.value * unit,
                    sig3(limit * unit)
                ));
            }
        }
    };
    let ang = resolution(data.runs.iter().map(|r| r.angle.as_slice()));
    offset(P::AngleOffset, deg, "deg", ang, MIN_FLAGGED_ANGLE_RAD, "steering-angle offset", &mut found, &mut flags);
    let ay = resolution(data.runs.iter().filter_map(|r| r.lat_acc.as_deref()));
    offset(P::LatAccOffset, 1.0, "m/s^2", ay, MIN_FLAGGED_LAT_ACC_MPS2, "lateral-acceleration offset", &mut found, &mut flags);
    let yr = resolution(data.runs.iter().filter_map(|r| r.yaw_rate.as_deref()));
    offset(P::YawRateBias, deg, "deg/s", yr, MIN_FLAGGED_YAW_RATE_RADPS, "yaw-rate bias", &mut found, &mut flags);
    (found, flags)
}

/// Three significant digits, never "0.000" for a small non-zero value (a 0.1 deg fine part and a
/// 0.0004 g accelerometer step both read right).
fn sig3(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

#[cfg(test)]
mod tests {
    #[test]
    fn small_resolutions_keep_three_significant_digits() {
        assert_eq!(super::sig3(0.1), "0.100");
        assert_eq!(super::sig3(0.000392), "0.000392");
        assert_eq!(super::sig3(12.345), "12.3");
        assert_eq!(super::sig3(0.5), "0.500");
    }
}
