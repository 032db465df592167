//! The car beside the model at the metric level (MODEL.md §9.4, §16): each recorded run's metrics
//! at its mean speed and cone distance, the model driving the same course at that speed, RMS errors
//! per metric and the fits over speed of both sides.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::Serialize;

use super::tunable;
use crate::analysis::evaluate::{evaluate_course, CourseResult};
use crate::data::Recording;
use crate::metrics::{self, fit_over_speed, Metric, Metrics};
use crate::model::Params;
use crate::sim::{Course, SimConfig};
use crate::stats::{white_noise_level, Rng};

/// One recorded run reduced to its metrics and test conditions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CarRun {
    pub source: String,
    pub cone_distance_m: f64,
    pub cone_offset_m: f64,
    pub metrics: Metrics,
    /// White-noise level of the recorded lateral acceleration, m/s^2 (see [`lat_acc_noise_std`]).
    pub lat_acc_noise_mps2: f64,
}

/// Realisations of sensor noise averaged when the simulated side is measured like the car.
const NOISE_REALISATIONS: u64 = 4;

/// Lowest sample rate at which the noise level is estimated, Hz: below it a manoeuvre's curvature
/// enters the second differences (MODEL.md §17.2).
const MIN_NOISE_RATE_HZ: f64 = 40.0;

/// Standard deviation of the white noise on a recording's lateral acceleration, m/s^2: the
/// second-difference estimate of the fit's weights (`stats::white_noise_level`, MODEL.md §17.1).
/// 0 when the recording is shorter than 64 samples, not uniform, or sampled below 40 Hz.
pub fn lat_acc_noise_std(rec: &Recording) -> f64 {
    let n = rec.len();
    if n < 64 || !crate::signal::resample::is_uniform(&rec.time_s, 1e-3) {
        return 0.0;
    }
    let fs = (n - 1) as f64 / (rec.time_s[n - 1] - rec.time_s[0]);
    if fs < MIN_NOISE_RATE_HZ {
        return 0.0;
    }
    rec.lat_acc_mps2.as_deref().and_then(|a| white_noise_level(&[a])).unwrap_or(0.0)
}

/// Metrics of the recorded runs usable for the comparison (mean speed >= 10 km/h, torque channel
/// present). Runs without a cone distance are an error naming the file.
pub fn car_runs(recordings: &[Recording]) -> Result<(Vec<CarRun>, Vec<String>), String> {
    let mut runs = Vec::new();
    let mut notes = Vec::new();
    for rec in recordings {
        let m = metrics::of_recording(rec).map_err(|e| e.to_string())?;
        let b = rec
            .cone_distance_m()
            .ok_or_else(|| format!("{}: no cone_distance_m in the metadata; the comparison needs the course of each run", rec.source))?;
        if !m.usable_for_fits {
            notes.push(format!("{}: mean speed {:.1} km/h is below 10 km/h; left out of the comparison", rec.source, m.mean_speed_kmh));
            continue;
        }
        if m.torque_gradient_nm_per_g.is_none() {
            notes.push(format!("{}: no torque channel; its torque gradient is not compared", rec.source));
        }
        runs.push(CarRun {
            source: rec.source.clone(),
            cone_distance_m: b,
            cone_offset_m: rec.cone_offset_m().unwrap_or(3.0),
            metrics: m,
            lat_acc_noise_mps2: lat_acc_noise_std(rec),
        });
    }
    if runs.is_empty() {
        return Err("no recorded run is usable for the comparison (each needs a mean speed of at least 10 km/h)".into());
    }
    Ok((runs, notes))
}

/// RMS errors between car and model, per metric.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RmsErrors {
    pub steering_sensitivity: f64,
    /// Keyed by cone distance in m (rounded), e.g. 35 and 55.
    pub torque_gradient: BTreeMap<u32, f64>,
    pub lat_acc_range: f64,
}

impl RmsErrors {
    /// Keys as the CLI prints them: steering_sensitivity, torque_gradient_b35, ..., lat_acc_range.
    pub fn named(&self) -> BTreeMap<String, f64> {
        let mut m = BTreeMap::new();
        m.insert(Metric::Sensitivity.name().to_string(), self.steering_sensitivity);
        for (b, v) in &self.torque_gradient {
            m.insert(format!("{}_b{b}", Metric::TorqueGradient.name()), *v);
        }
        m.insert(Metric::Range.name().to_string(), self.lat_acc_range);
        m
    }
}

/// One run of the car beside the model at the same conditions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunComparison {
    pub run: CarRun,
    pub simulated: CourseResult,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    pub runs: Vec<RunComparison>,
    pub rms: RmsErrors,
}

pub(super) fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    }
}

pub(super) fn b_key(b: f64) -> u32 {
    b.round() as u32
}

/// Simulate the model at each run's conditions (in parallel) and compute the RMS errors.
///
/// The lateral-acceleration range is a max - min, so sensor noise biases it upwards (by about
/// two standard deviations of the filtered noise); the simulated side is therefore measured like
/// the car: white noise of the level estimated from the recording is added to the simulated
/// lateral acceleration before its range is taken (mean of a few fixed-seed realisations). The
/// regression metrics are unbiased by noise in their dependent variable and use the clean signal.
pub fn compare(params: &Params, runs: &[CarRun], cfg: &SimConfig) -> Result<Comparison, String> {
    compare_cancellable(params, runs, cfg, Control::none())
}

/// The error of a step that was cancelled (the window discards the step quietly).
pub const CANCELLED: &str = "the tuning step was cancelled";

/// A cancel flag nobody sets, for callers that do not cancel.
static NEVER: AtomicBool = AtomicBool::new(false);

/// What a caller on another thread shares with a tuning computation: a cancel flag it may set
/// (the work stops before its next closed-loop run) and a counter of the closed-loop runs done,
/// for a progress bar. `runs_for_step` says how many a step will take.
#[derive(Clone, Copy)]
pub struct Control<'a> {
    pub cancel: &'a AtomicBool,
    pub runs_done: Option<&'a AtomicUsize>,
}

impl Control<'_> {
    /// Neither cancelled nor watched.
    pub fn none() -> Control<'static> {
        Control { cancel: &NEVER, runs_done: None }
    }
}

/// Closed-loop runs of `take_step` (or `start_session`) followed by `propose` for a car with
/// `car_runs` runs: the comparison, then one per tunable parameter for the Jacobian.
pub fn runs_for_step(car_runs: usize) -> usize {
    car_runs * (1 + tunable().len())
}

/// `compare`, stopping with `CANCELLED` before any further run once `ctl.cancel` is set.
pub(super) fn compare_cancellable(params: &Params, runs: &[CarRun], cfg: &SimConfig, ctl: Control<'_>) -> Result<Comparison, String> {
    let cancel = ctl.cancel;
    let sims: Vec<CourseResult> = runs
        .par_iter()
        .enumerate()
        .map(|(i, r)| {
            if cancel.load(Ordering::Relaxed) {
                return Err(CANCELLED.to_string());
            }
            let (mut c, run) = evaluate_course(params, &Course::new(r.cone_offset_m, r.cone_distance_m), r.metrics.mean_speed_kmh, cfg)?;
            if r.lat_acc_noise_mps2 > 0.0 {
                let mut sum = 0.0;
                for k in 0..NOISE_REALISATIONS {
                    let mut rng = Rng::new(0xA11CE ^ (i as u64) << 8 ^ k);
                    let mut noisy = run.clone();
                    noisy.lat_acc.iter_mut().for_each(|a| *a += r.lat_acc_noise_mps2 * rng.normal());
                    sum += metrics::of_course_run(&noisy).map_err(|e| e.to_string())?.lat_acc_range_g;
                }
                c.metrics.lat_acc_range_g = sum / NOISE_REALISATIONS as f64;
            }
            if let Some(done) = ctl.runs_done {
                done.fetch_add(1, Ordering::Relaxed);
            }
            Ok(c)
        })
        .collect::<Result<_, String>>()?;
    let runs: Vec<RunComparison> = runs.iter().cloned().zip(sims).map(|(run, simulated)| RunComparison { run, simulated }).collect();
    let rms_errors = rms_of(&runs);
    Ok(Comparison { runs, rms: rms_errors })
}

fn rms_of(runs: &[RunComparison]) -> RmsErrors {
    let ss: Vec<f64> = runs
        .iter()
        .map(|r| r.simulated.metrics.steering_sensitivity_g_per_100deg - r.run.metrics.steering_sensitivity_g_per_100deg)
        .collect();
    let range: Vec<f64> = runs.iter().map(|r| r.simulated.metrics.lat_acc_range_g - r.run.metrics.lat_acc_range_g).collect();
    let mut tg: BTreeMap<u32, Vec<f64>> = BTreeMap::new();
    for r in runs {
        if let (Some(a), Some(b)) = (r.run.metrics.torque_gradient_nm_per_g, r.simulated.metrics.torque_gradient_nm_per_g) {
            tg.entry(b_key(r.run.cone_distance_m)).or_default().push(b - a);
        }
    }
    RmsErrors {
        steering_sensitivity: rms(&ss),
        torque_gradient: tg.into_iter().map(|(k, v)| (k, rms(&v))).collect(),
        lat_acc_range: rms(&range),
    }
}

impl Comparison {
    /// Fits over speed of the recorded and of the simulated metrics (Fig. 11's lines).
    pub fn fits(&self) -> (SpeedFits, SpeedFits) {
        let rec: Vec<CarRun> = self.runs.iter().map(|r| r.run.clone()).collect();
        let sim: Vec<CarRun> = self.runs.iter().map(|r| CarRun { metrics: r.simulated.metrics.clone(), ..r.run.clone() }).collect();
        (speed_fits(&rec), speed_fits(&sim))
    }
}

/// Fits over speed for plotting (Fig. 4/11), per cone distance: steering sensitivity and lat. acc.
/// range quadratic, torque gradient linear; coefficients in km/h.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SpeedFits {
    /// Per cone distance (m, rounded), MODEL.md §9 "across runs of one car and one cone distance":
    /// robust quadratic over mean speed (lower degree when fewer distinct speeds support it).
    pub steering_sensitivity: BTreeMap<u32, Option<Vec<f64>>>,
    /// Per cone distance: robust linear fit over mean speed.
    pub torque_gradient: BTreeMap<u32, Option<Vec<f64>>>,
    /// Per cone distance: robust quadratic over mean speed.
    pub lat_acc_range: BTreeMap<u32, Option<Vec<f64>>>,
}

impl SpeedFits {
    /// The fits of `metric` per cone distance (None: the metric is not fitted over speed).
    pub fn of(&self, metric: Metric) -> Option<&BTreeMap<u32, Option<Vec<f64>>>> {
        match metric {
            Metric::Sensitivity => Some(&self.steering_sensitivity),
            Metric::TorqueGradient => Some(&self.torque_gradient),
            Metric::Range => Some(&self.lat_acc_range),
            _ => None,
        }
    }
}

pub fn speed_fits(runs: &[CarRun]) -> SpeedFits {
    let mut bs: Vec<u32> = runs.iter().map(|r| b_key(r.cone_distance_m)).collect();
    bs.sort();
    bs.dedup();
    let mut out = SpeedFits { steering_sensitivity: BTreeMap::new(), torque_gradient: BTreeMap::new(), lat_acc_range: BTreeMap::new() };
    for b in bs {
        let at_b: Vec<&CarRun> = runs.iter().filter(|r| b_key(r.cone_distance_m) == b).collect();
        let fit = |metric: &dyn Fn(&Metrics) -> Option<f64>, degree: usize| {
            let (v, y): (Vec<f64>, Vec<f64>) = at_b.iter().filter_map(|r| Some((r.metrics.mean_speed_kmh, metric(&r.metrics)?))).unzip();
            fit_over_speed(&v, &y, degree)
        };
        out.steering_sensitivity.insert(b, fit(&|m| Some(m.steering_sensitivity_g_per_100deg), 2));
        out.torque_gradient.insert(b, fit(&|m| m.torque_gradient_nm_per_g, 1));
        out.lat_acc_range.insert(b, fit(&|m| Some(m.lat_acc_range_g), 2));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::robust::poly_eval;

    fn run(b: f64, v: f64, ss: f64, tg: f64, range: f64) -> CarRun {
        let metrics = Metrics {
            steering_sensitivity_g_per_100deg: ss,
            sensitivity_correlation: 1.0,
            torque_gradient_nm_per_g: Some(tg),
            torque_correlation: Some(1.0),
            lat_acc_range_g: range,
            mean_speed_kmh: v,
            max_driver_torque_nm: None,
            hysteresis: None,
            samples: 1000,
            usable_for_fits: true,
        };
        CarRun { source: format!("b{b}_v{v}"), cone_distance_m: b, cone_offset_m: 3.0, metrics, lat_acc_noise_mps2: 0.0 }
    }

    /// White noise of 0.1 m/s^2 on a 0.4 Hz lateral acceleration of 4 m/s^2 at 100 Hz: the estimate
    /// is the noise's level (the sine adds 4 (2 pi 0.4 / 100)^2 = 0.0025 m/s^2 at most to a second
    /// difference whose noise std is 0.1 sqrt 6 = 0.24); at 20 Hz it is not estimated.
    #[test]
    fn lat_acc_noise_is_the_white_level_and_needs_40_hz() {
        let rec_at = |fs: f64| {
            let mut rng = Rng::new(17);
            let mut rec = Recording::new("noise.csv");
            rec.time_s = (0..3000).map(|k| k as f64 / fs).collect();
            rec.lat_acc_mps2 =
                Some(rec.time_s.iter().map(|t| 4.0 * (2.0 * std::f64::consts::PI * 0.4 * t).sin() + 0.1 * rng.normal()).collect());
            rec
        };
        let s = lat_acc_noise_std(&rec_at(100.0));
        assert!((s / 0.1 - 1.0).abs() < 0.05, "{s}");
        assert_eq!(lat_acc_noise_std(&rec_at(20.0)), 0.0);
    }

    /// MODEL.md §9: the fits over speed are per cone distance. A 55 m lane change asks for half the
    /// lateral acceleration of a 35 m one at the same speed; one fit through both would miss both.
    #[test]
    fn fits_over_speed_are_per_cone_distance() {
        let mut runs = Vec::new();
        for v in [20.0, 30.0, 40.0, 50.0] {
            // Exact quadratics in v, different per b.
            runs.push(run(35.0, v, 0.01 * v + 1e-4 * v * v, 30.0 - 0.4 * v, 0.02 * v + 2e-4 * v * v));
            runs.push(run(55.0, v, 0.012 * v, 25.0 - 0.3 * v, 0.008 * v + 1e-4 * v * v));
        }
        let f = speed_fits(&runs);
        for r in &runs {
            let b = b_key(r.cone_distance_m);
            let v = r.metrics.mean_speed_kmh;
            let at = |m: &BTreeMap<u32, Option<Vec<f64>>>| poly_eval(m[&b].as_ref().expect("a fit"), v);
            assert!((at(&f.steering_sensitivity) - r.metrics.steering_sensitivity_g_per_100deg).abs() < 1e-9, "{}", r.source);
            assert!((at(&f.torque_gradient) - r.metrics.torque_gradient_nm_per_g.unwrap()).abs() < 1e-9, "{}", r.source);
            assert!((at(&f.lat_acc_range) - r.metrics.lat_acc_range_g).abs() < 1e-9, "{}", r.source);
        }
    }
}
