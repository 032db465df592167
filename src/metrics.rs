//! Steering metrics (paper eqs. 1-3, section 2.6; MODEL.md §8-9) and the torque hysteresis loop's
//! geometry (one step past the paper, which discusses the loop but does not measure it).
//!
//! Pipeline, identical for recordings and simulations so both sides are comparable:
//! 1. lateral acceleration and torque are low-pass filtered over the *whole* signal with the 2 Hz
//!    zero-phase second-order Butterworth (MATLAB `filtfilt` semantics, `signal::butterworth`);
//! 2. the filtered signals are cut to the metric window;
//! 3. robust (bisquare IRLS, MATLAB `robustfit` defaults) lines: ay [g] on steering angle [deg]
//!    (angle as recorded, unfiltered) for steering sensitivity, Td [Nm] on ay [g] for the torque
//!    gradient.

use serde::Serialize;

use crate::data::Recording;
use crate::model::G;
use crate::signal::robust::LineFit;
use crate::signal::{butterworth, resample, robust, SignalError};
use crate::sim::{CourseRun, ReplayRun};

/// Cut-off of the metric filter, Hz (paper section 2.6).
pub const METRIC_FILTER_HZ: f64 = 2.0;
/// Runs slower than this are excluded from fits over speed (MODEL.md §4; the paper's 3 km/h runs).
pub const MIN_FIT_SPEED_KMH: f64 = 10.0;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    #[error("{source_name}: {what}")]
    Signal { source_name: String, what: String },
}

/// A quantity of a run's metrics. [`METRICS`] declares each once (its names, unit, JSON key and
/// where its value is); every list of metrics iterates the table or one of the groups below:
/// the plots, the sensitivity table and the tuning views [`Metric::PAPER`], the global study's
/// outputs [`Metric::RESPONSES`], the JSON output (`Metrics`' serde form) the whole table.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
pub enum Metric {
    #[default]
    Sensitivity,
    TorqueGradient,
    Range,
    MaxDriverTorque,
    MeanSpeed,
    SensitivityCorrelation,
    TorqueCorrelation,
    HysteresisArea,
    HysteresisWidth,
}

/// One row of the metric table.
pub struct MetricDef {
    pub metric: Metric,
    /// Short snake_case name: the global study's outputs, a sensitivity table's columns.
    pub name: &'static str,
    /// The JSON field, with its unit (`steering_sensitivity_g_per_100deg`).
    pub key: &'static str,
    /// Short name, for tabs and table headers.
    pub label: &'static str,
    /// Full name, for plot titles.
    pub title: &'static str,
    pub unit: &'static str,
    /// Its value for a run (None: no torque channel, or no loop to measure).
    pub of: fn(&Metrics) -> Option<f64>,
}

/// Every metric, in the order the JSON output lists them.
pub const METRICS: [MetricDef; 9] = [
    MetricDef {
        metric: Metric::Sensitivity,
        name: "steering_sensitivity",
        key: "steering_sensitivity_g_per_100deg",
        label: "steering sensitivity",
        title: "steering sensitivity",
        unit: "g/100°",
        of: |m| Some(m.steering_sensitivity_g_per_100deg),
    },
    MetricDef {
        metric: Metric::TorqueGradient,
        name: "torque_gradient",
        key: "torque_gradient_nm_per_g",
        label: "torque gradient",
        title: "steering torque gradient",
        unit: "Nm/g",
        of: |m| m.torque_gradient_nm_per_g,
    },
    MetricDef {
        metric: Metric::Range,
        name: "lat_acc_range",
        key: "lat_acc_range_g",
        label: "lat. acc. range",
        title: "lateral acceleration range",
        unit: "g",
        of: |m| Some(m.lat_acc_range_g),
    },
    MetricDef {
        metric: Metric::MeanSpeed,
        name: "mean_speed",
        key: "mean_speed_kmh",
        label: "mean speed",
        title: "mean speed in the metric window",
        unit: "km/h",
        of: |m| Some(m.mean_speed_kmh),
    },
    MetricDef {
        metric: Metric::MaxDriverTorque,
        name: "max_driver_torque",
        key: "max_driver_torque_nm",
        label: "max driver torque",
        title: "largest driver torque",
        unit: "Nm",
        of: |m| m.max_driver_torque_nm,
    },
    MetricDef {
        metric: Metric::SensitivityCorrelation,
        name: "sensitivity_correlation",
        key: "sensitivity_correlation",
        label: "sensitivity r",
        title: "correlation of the sensitivity fit",
        unit: "",
        of: |m| Some(m.sensitivity_correlation),
    },
    MetricDef {
        metric: Metric::TorqueCorrelation,
        name: "torque_correlation",
        key: "torque_correlation",
        label: "torque gradient r",
        title: "correlation of the torque gradient fit",
        unit: "",
        of: |m| m.torque_correlation,
    },
    MetricDef {
        metric: Metric::HysteresisArea,
        name: "hysteresis_area",
        key: "hysteresis_area_nm_g",
        label: "loop area",
        title: "torque vs lateral acceleration loop area",
        unit: "Nm g",
        of: |m| m.hysteresis.map(|h| h.area_nm_g),
    },
    MetricDef {
        metric: Metric::HysteresisWidth,
        name: "hysteresis_width",
        key: "hysteresis_width_nm",
        label: "loop width",
        title: "torque width of the loop at zero lateral acceleration",
        unit: "Nm",
        of: |m| m.hysteresis.map(|h| h.width_at_zero_ay_nm),
    },
];

impl Metric {
    /// The paper's three, in the order of Fig. 4.
    pub const PAPER: [Metric; 3] = [Metric::Sensitivity, Metric::TorqueGradient, Metric::Range];
    /// What a parameter study reads from each closed-loop run: the paper's three and the largest
    /// driver torque.
    pub const RESPONSES: [Metric; 4] = [Metric::Sensitivity, Metric::TorqueGradient, Metric::Range, Metric::MaxDriverTorque];

    /// Its row of [`METRICS`].
    pub fn def(self) -> &'static MetricDef {
        METRICS.iter().find(|d| d.metric == self).expect("every metric has a row in METRICS")
    }
    pub fn label(self) -> &'static str {
        self.def().label
    }
    pub fn title(self) -> &'static str {
        self.def().title
    }
    pub fn unit(self) -> &'static str {
        self.def().unit
    }
    pub fn name(self) -> &'static str {
        self.def().name
    }
    /// The metric of a run (None: no torque gradient without a torque in Nm).
    pub fn of(self, m: &Metrics) -> Option<f64> {
        (self.def().of)(m)
    }
}

/// Geometry of the torque vs lateral-acceleration loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Hysteresis {
    /// |line integral of Td d(ay)| over the window, Nm g: the area the loop encloses (both lobes of
    /// the double lane change add, since the torque leads the lateral acceleration in both).
    pub area_nm_g: f64,
    /// Torque width at ay = 0: mean Td where ay crosses zero upwards minus mean Td where it crosses
    /// downwards, Nm (crossings counted with a 5 % hysteresis band so noise on the straights does
    /// not count).
    pub width_at_zero_ay_nm: f64,
}

/// The metrics of one run. Its JSON form is flat: every row of [`METRICS`] by its key (null when
/// the run has none), then `samples` and `usable_for_fits`.
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    pub steering_sensitivity_g_per_100deg: f64,
    pub sensitivity_correlation: f64,
    /// None when the run has no torque channel.
    pub torque_gradient_nm_per_g: Option<f64>,
    pub torque_correlation: Option<f64>,
    pub lat_acc_range_g: f64,
    pub mean_speed_kmh: f64,
    /// max |filtered Td| in the window, Nm.
    pub max_driver_torque_nm: Option<f64>,
    pub hysteresis: Option<Hysteresis>,
    /// Samples in the metric window.
    pub samples: usize,
    /// False for runs below 10 km/h mean speed (kept, but not used in fits over speed).
    pub usable_for_fits: bool,
}

impl Serialize for Metrics {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(METRICS.len() + 2))?;
        for d in &METRICS {
            // Non-finite values are null, as serde_json writes them.
            map.serialize_entry(d.key, &(d.of)(self).filter(|v| v.is_finite()))?;
        }
        map.serialize_entry("samples", &self.samples)?;
        map.serialize_entry("usable_for_fits", &self.usable_for_fits)?;
        map.end()
    }
}

/// Signals of one run on a uniform grid (SI units) and the window the metrics use.
pub struct MetricInput<'a> {
    pub sample_rate_hz: f64,
    pub theta_rad: &'a [f64],
    pub lat_acc_mps2: &'a [f64],
    pub torque_nm: Option<&'a [f64]>,
    pub speed_mps: &'a [f64],
    /// Sample index range [start, end).
    pub window: (usize, usize),
}

/// Compute the metrics of one run from its signals.
pub fn compute(source: &str, inp: &MetricInput) -> Result<Metrics, MetricsError> {
    let err = |what: String| MetricsError::Signal { source_name: source.to_string(), what };
    let sig = |e: SignalError| err(e.to_string());
    let (w0, w1) = inp.window;
    if w1 <= w0 || w1 > inp.lat_acc_mps2.len() || w1 - w0 < 8 {
        return Err(err(format!("the metric window holds {} samples; at least 8 are needed", w1.saturating_sub(w0))));
    }
    // Lateral acceleration and torque filtered side by side (each exactly as alone).
    let filter = butterworth::butter_lowpass2(METRIC_FILTER_HZ, inp.sample_rate_hz).map_err(sig)?;
    let (ay_f, td_f) = match inp.torque_nm {
        Some(td) if td.len() == inp.lat_acc_mps2.len() => {
            let (a, t) = butterworth::filtfilt_pair(&filter, inp.lat_acc_mps2, td).map_err(sig)?;
            (a, Some(t))
        }
        Some(td) => {
            (butterworth::filtfilt(&filter, inp.lat_acc_mps2).map_err(sig)?, Some(butterworth::filtfilt(&filter, td).map_err(sig)?))
        }
        None => (butterworth::filtfilt(&filter, inp.lat_acc_mps2).map_err(sig)?, None),
    };
    let ay_g: Vec<f64> = ay_f[w0..w1].iter().map(|a| a / G).collect();
    let theta_deg: Vec<f64> = inp.theta_rad[w0..w1].iter().map(|a| a.to_degrees()).collect();
    let sens = robust::robust_line(&theta_deg, &ay_g).map_err(|e| err(format!("steering sensitivity fit: {e}")))?;
    let (max_ay, min_ay) = ay_g.iter().fold((f64::MIN, f64::MAX), |(hi, lo), &a| (hi.max(a), lo.min(a)));
    let speed = &inp.speed_mps[w0..w1];
    let mean_speed_kmh = speed.iter().sum::<f64>() / speed.len() as f64 * 3.6;
    let (mut grad, mut corr, mut max_td, mut hyst) = (None, None, None, None);
    if let Some(td_f) = td_f {
        let td_w = &td_f[w0..w1];
        let fit = robust::robust_line(&ay_g, td_w).map_err(|e| err(format!("torque gradient fit: {e}")))?;
        grad = Some(fit.slope);
        corr = Some(fit.correlation);
        max_td = Some(td_w.iter().map(|v| v.abs()).fold(0.0, f64::max));
        hyst = Some(hysteresis(&ay_g, td_w));
    }
    Ok(Metrics {
        steering_sensitivity_g_per_100deg: 100.0 * sens.slope,
        sensitivity_correlation: sens.correlation,
        torque_gradient_nm_per_g: grad,
        torque_correlation: corr,
        lat_acc_range_g: max_ay - min_ay,
        mean_speed_kmh,
        max_driver_torque_nm: max_td,
        hysteresis: hyst,
        samples: w1 - w0,
        usable_for_fits: mean_speed_kmh >= MIN_FIT_SPEED_KMH,
    })
}

/// Loop geometry of torque (Nm) against lateral acceleration (g), both filtered and windowed.
pub fn hysteresis(ay_g: &[f64], td: &[f64]) -> Hysteresis {
    let mut integral = 0.0;
    for i in 1..ay_g.len() {
        integral += 0.5 * (td[i] + td[i - 1]) * (ay_g[i] - ay_g[i - 1]);
    }
    let (hi, lo) = ay_g.iter().fold((f64::MIN, f64::MAX), |(h, l), &a| (h.max(a), l.min(a)));
    let band = 0.05 * (hi - lo);
    // Track which side of the band we were last on; at a confirmed side change, take the last
    // zero crossing in between.
    let (mut up, mut down) = (Vec::new(), Vec::new());
    let mut side = 0i8;
    let mut last_cross = None;
    for i in 1..ay_g.len() {
        let (a0, a1) = (ay_g[i - 1], ay_g[i]);
        if (a0 <= 0.0) != (a1 <= 0.0) {
            let f = a0 / (a0 - a1);
            last_cross = Some(td[i - 1] + f * (td[i] - td[i - 1]));
        }
        let now = if a1 > band {
            1
        } else if a1 < -band {
            -1
        } else {
            side
        };
        if now != side {
            if side != 0 {
                if let Some(c) = last_cross {
                    if now > 0 {
                        up.push(c)
                    } else {
                        down.push(c)
                    }
                }
            }
            side = now;
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let width = if up.is_empty() || down.is_empty() { 0.0 } else { mean(&up) - mean(&down) };
    Hysteresis { area_nm_g: integral.abs(), width_at_zero_ay_nm: width }
}

/// Metrics of a recording: resampled to a uniform grid if needed (MODEL.md §8), windowed by its
/// `metric_window_*` metadata or else the whole recording.
pub fn of_recording(rec: &Recording) -> Result<Metrics, MetricsError> {
    on_uniform_grid(rec, |inp| compute(&rec.source, inp))
}

/// Time, angle, lateral acceleration, torque and speed of one run.
type Channels<'a> = (&'a [f64], &'a [f64], &'a [f64], Option<&'a [f64]>, &'a [f64]);

/// Runs `f` on the recording's signals on a uniform grid (resampled if needed) with the metric
/// window of its metadata, so metrics and loop plots see exactly the same samples.
fn on_uniform_grid<R>(rec: &Recording, f: impl FnOnce(&MetricInput) -> Result<R, MetricsError>) -> Result<R, MetricsError> {
    let err = |what: String| MetricsError::Signal { source_name: rec.source.clone(), what };
    if rec.len() < 8 {
        return Err(err(format!("{} samples; the metrics need at least 8", rec.len())));
    }
    let ay_rec = rec.lat_acc_mps2.as_deref().ok_or_else(|| {
        err("unavailable: no lateral acceleration channel, and the steering sensitivity and torque gradient are slopes on a measured one".into())
    })?;
    let uniform = resample::is_uniform(&rec.time_s, 1e-3);
    let owned;
    let (t, theta, ay, td, v): Channels = if uniform {
        (&rec.time_s, &rec.steer_angle_rad, ay_rec, rec.steer_torque_nm.as_deref(), &rec.speed_mps)
    } else {
        let dt = resample::median_step(&rec.time_s).ok_or_else(|| err("cannot find a sample step".into()))?;
        // A run's metrics need one stretch of data: nothing is invented across a gap.
        if let Some((at, len)) = resample::longest_gap(&rec.time_s, dt) {
            return Err(err(format!(
                "its clock has a gap of {len:.1} s at {at:.2} s, and a run's metrics need one stretch of samples; use its events (`events`, `metrics --events`) or a --time-range on one side"
            )));
        }
        let t = resample::uniform_grid_checked(rec.time_s[0], rec.time_s[rec.len() - 1], dt)
            .map_err(|e| err(format!("cannot resample onto a uniform {dt} s grid: {e}")))?;
        let f = |x: &[f64]| resample::interp_linear_many(&rec.time_s, x, &t);
        owned = (f(&rec.steer_angle_rad), f(ay_rec), rec.steer_torque_nm.as_deref().map(f), f(&rec.speed_mps), t);
        (&owned.4, &owned.0, &owned.1, owned.2.as_deref(), &owned.3)
    };
    let window = match rec.metric_window() {
        Some((a, b)) => {
            let first = t.iter().position(|&x| x >= a).unwrap_or(t.len());
            let last = t.iter().rposition(|&x| x <= b).map_or(0, |i| i + 1);
            (first, last)
        }
        None => (0, t.len()),
    };
    let fs = (t.len() - 1) as f64 / (t[t.len() - 1] - t[0]);
    // Who steers (MODEL.md §15.8): the torque of a run in which an assistance system steered is
    // not the driver's, so it has no torque metrics (its lateral ones stand).
    let td = if system_steered(rec, t[window.0.min(t.len() - 1)], t[window.1.saturating_sub(1).max(window.0).min(t.len() - 1)]) {
        None
    } else {
        td
    };
    f(&MetricInput { sample_rate_hz: fs, theta_rad: theta, lat_acc_mps2: ay, torque_nm: td, speed_mps: v, window })
}

/// Whether the recording's logged system-steering request (`system_steering`) is on anywhere in
/// [t0, t1], or within the hand-over margin (`schema::SYSTEM_MARGIN_S`) of it.
pub fn system_steered(rec: &Recording, t0: f64, t1: f64) -> bool {
    use crate::data::schema::SYSTEM_MARGIN_S as MARGIN_S;
    let Some((_, flag)) = rec.extra.iter().find(|(n, _)| n == crate::data::schema::SYSTEM_STEERING) else { return false };
    rec.time_s.iter().zip(flag).any(|(&t, &f)| f != 0.0 && f.is_finite() && t >= t0 - MARGIN_S && t <= t1 + MARGIN_S)
}

/// The recording with the model's replayed lateral acceleration and torque in place of the
/// measured ones (angle, speed, times and metric window stay the recording's), so the model side
/// goes through the same resampling, filter, window and fits as the measured side.
fn with_replay_signals(rec: &Recording, run: &ReplayRun) -> Result<Recording, MetricsError> {
    if run.lat_acc.len() != rec.len() || run.torque.len() != rec.len() {
        return Err(MetricsError::Signal {
            source_name: rec.source.clone(),
            what: format!("the replay has {} samples but the recording {}; replay this recording again", run.lat_acc.len(), rec.len()),
        });
    }
    let mut sim = rec.clone();
    sim.lat_acc_mps2 = Some(run.lat_acc.clone());
    sim.steer_torque_nm = Some(run.torque.clone());
    Ok(sim)
}

/// The model's metrics for a recorded run, from its open-loop replay ([`crate::sim::replay`]).
pub fn of_replay(rec: &Recording, run: &ReplayRun) -> Result<Metrics, MetricsError> {
    of_recording(&with_replay_signals(rec, run)?)
}

/// What the hysteresis-loop plots (Fig. 3/9) draw: the filtered, windowed signals the metrics
/// regress and the robust lines through them.
#[derive(Clone, Debug, PartialEq)]
pub struct LoopSignals {
    /// Steering angle as recorded (unfiltered, like the regression), deg.
    pub theta_deg: Vec<f64>,
    /// Filtered lateral acceleration, g.
    pub ay_g: Vec<f64>,
    /// Filtered torque, Nm; None without a torque channel.
    pub torque_nm: Option<Vec<f64>>,
    /// ay [g] on theta [deg]: slope x 100 is the steering sensitivity.
    pub sensitivity_fit: LineFit,
    /// Td [Nm] on ay [g]: the slope is the torque gradient.
    pub torque_fit: Option<LineFit>,
}

/// Loop signals and fits of one run (the same filter, window and robust fits as [`compute`]).
pub fn loop_signals(source: &str, inp: &MetricInput) -> Result<LoopSignals, MetricsError> {
    let err = |what: String| MetricsError::Signal { source_name: source.to_string(), what };
    let (w0, w1) = inp.window;
    if w1 <= w0 || w1 > inp.lat_acc_mps2.len() || w1 - w0 < 8 {
        return Err(err(format!("the metric window holds {} samples; at least 8 are needed", w1.saturating_sub(w0))));
    }
    let ay_f = butterworth::lowpass_zero_phase(inp.lat_acc_mps2, inp.sample_rate_hz, METRIC_FILTER_HZ).map_err(|e| err(e.to_string()))?;
    let ay_g: Vec<f64> = ay_f[w0..w1].iter().map(|a| a / G).collect();
    let theta_deg: Vec<f64> = inp.theta_rad[w0..w1].iter().map(|a| a.to_degrees()).collect();
    let sensitivity_fit = robust::robust_line(&theta_deg, &ay_g).map_err(|e| err(format!("steering sensitivity fit: {e}")))?;
    let (torque_nm, torque_fit) = match inp.torque_nm {
        Some(td) => {
            let td_f = butterworth::lowpass_zero_phase(td, inp.sample_rate_hz, METRIC_FILTER_HZ).map_err(|e| err(e.to_string()))?;
            let td_w = td_f[w0..w1].to_vec();
            let fit = robust::robust_line(&ay_g, &td_w).map_err(|e| err(format!("torque gradient fit: {e}")))?;
            (Some(td_w), Some(fit))
        }
        None => (None, None),
    };
    Ok(LoopSignals { theta_deg, ay_g, torque_nm, sensitivity_fit, torque_fit })
}

/// Loop signals of a recording (measured side).
pub fn loops_of_recording(rec: &Recording) -> Result<LoopSignals, MetricsError> {
    on_uniform_grid(rec, |inp| loop_signals(&rec.source, inp))
}

/// Loop signals of a recording's replay (model side).
pub fn loops_of_replay(rec: &Recording, run: &ReplayRun) -> Result<LoopSignals, MetricsError> {
    let sim = with_replay_signals(rec, run)?;
    on_uniform_grid(&sim, |inp| loop_signals(&sim.source, inp))
}

/// Metrics of a simulated course run over its X window.
pub fn of_course_run(run: &CourseRun) -> Result<Metrics, MetricsError> {
    let speed = vec![run.speed_mps; run.len()];
    let fs = 1.0 / crate::sim::driver::UPDATE_PERIOD;
    compute(
        "simulation",
        &MetricInput {
            sample_rate_hz: fs,
            theta_rad: &run.theta,
            lat_acc_mps2: &run.lat_acc,
            torque_nm: Some(&run.torque),
            speed_mps: &speed,
            window: run.window,
        },
    )
}

/// Robust polynomial fit of a metric over mean speed (Fig. 4): quadratic for steering sensitivity
/// and lateral-acceleration range, linear for the torque gradient. The degree drops to what the
/// number of distinct speeds supports (two test speeds cannot fix a quadratic). Returns
/// coefficients c0 + c1 v + c2 v^2 (v in km/h), or None with fewer than two distinct speeds.
pub fn fit_over_speed(speed_kmh: &[f64], value: &[f64], degree: usize) -> Option<Vec<f64>> {
    let mut distinct: Vec<f64> = speed_kmh.to_vec();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup_by(|a, b| (*a - *b).abs() < 0.5);
    let deg = degree.min(distinct.len().saturating_sub(1));
    if deg == 0 {
        return None;
    }
    robust::robust_poly(speed_kmh, value, deg).ok()
}

#[cfg(test)]
mod replay_and_loop_tests {
    use super::*;
    use crate::model::{Model, Params};
    use crate::sim::{self, Course, ReplayInput, SimConfig};

    /// The loop plots must show the very fits the metrics report, and the model side of a replay
    /// of a simulated run must reproduce the simulated run's own metrics (open loop = closed loop
    /// when the model is the car).
    #[test]
    fn loop_fits_are_the_metrics_and_replay_reproduces_the_car() {
        let p = Params::nominal();
        let run = sim::simulate_course(&p, &Course::paper(35.0), 50.0 / 3.6, &SimConfig::default()).unwrap();
        let rec = run.to_recording("t");
        let m = of_recording(&rec).unwrap();
        let loops = loops_of_recording(&rec).unwrap();
        assert!((100.0 * loops.sensitivity_fit.slope - m.steering_sensitivity_g_per_100deg).abs() < 1e-12);
        assert!((loops.torque_fit.unwrap().slope - m.torque_gradient_nm_per_g.unwrap()).abs() < 1e-12);
        let input = ReplayInput::from_recording(&rec, sim::replay::ANGLE_SMOOTHING_HZ).unwrap();
        let rep = sim::replay(&Model::new(&p).unwrap(), &input).unwrap();
        let ms = of_replay(&rec, &rep).unwrap();
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        assert!(rel(ms.steering_sensitivity_g_per_100deg, m.steering_sensitivity_g_per_100deg) < 0.03, "{ms:?} vs {m:?}");
        assert!(rel(ms.torque_gradient_nm_per_g.unwrap(), m.torque_gradient_nm_per_g.unwrap()) < 0.05, "{ms:?} vs {m:?}");
        let mut no_torque = rec.clone();
        no_torque.steer_torque_nm = None;
        assert!(loops_of_recording(&no_torque).unwrap().torque_fit.is_none());
        // A system's steering request on anywhere in the run takes its torque metrics away
        // (MODEL.md §15.8); off everywhere, they stand.
        let n = rec.len();
        let mut assisted = rec.clone();
        let mut flag = vec![0.0; n];
        flag[n / 2] = 1.0;
        assisted.extra.push((crate::data::schema::SYSTEM_STEERING.into(), flag));
        let ma = of_recording(&assisted).unwrap();
        assert!(ma.torque_gradient_nm_per_g.is_none() && ma.steering_sensitivity_g_per_100deg == m.steering_sensitivity_g_per_100deg);
        assisted.extra.last_mut().expect("the flag").1 = vec![0.0; n];
        assert_eq!(of_recording(&assisted).unwrap().torque_gradient_nm_per_g, m.torque_gradient_nm_per_g);
        let mut short = rep.clone();
        short.lat_acc.pop();
        assert!(of_replay(&rec, &short).unwrap_err().to_string().contains("replay"));
    }
}

#[cfg(test)]
mod table_tests {
    use super::*;

    fn sample() -> Metrics {
        Metrics {
            steering_sensitivity_g_per_100deg: 1.5,
            sensitivity_correlation: 0.99,
            torque_gradient_nm_per_g: Some(12.0),
            torque_correlation: Some(0.95),
            lat_acc_range_g: 0.6,
            mean_speed_kmh: 50.0,
            max_driver_torque_nm: Some(4.5),
            hysteresis: Some(Hysteresis { area_nm_g: 0.8, width_at_zero_ay_nm: 1.1 }),
            samples: 1200,
            usable_for_fits: true,
        }
    }

    #[test]
    fn every_metric_has_one_row_and_the_json_names_each_field_by_its_key() {
        let keys: std::collections::BTreeSet<_> = METRICS.iter().map(|d| d.key).collect();
        let names: std::collections::BTreeSet<_> = METRICS.iter().map(|d| d.name).collect();
        assert_eq!((keys.len(), names.len()), (METRICS.len(), METRICS.len()), "keys and names are distinct");
        for d in &METRICS {
            assert_eq!(METRICS.iter().filter(|e| e.metric == d.metric).count(), 1, "{:?}", d.metric);
        }
        // The JSON form holds each field under the key its unit suffix says.
        let v = serde_json::to_value(sample()).unwrap();
        let expect = [
            ("steering_sensitivity_g_per_100deg", 1.5),
            ("sensitivity_correlation", 0.99),
            ("torque_gradient_nm_per_g", 12.0),
            ("torque_correlation", 0.95),
            ("lat_acc_range_g", 0.6),
            ("mean_speed_kmh", 50.0),
            ("max_driver_torque_nm", 4.5),
            ("hysteresis_area_nm_g", 0.8),
            ("hysteresis_width_nm", 1.1),
        ];
        for (k, x) in expect {
            assert_eq!(v[k].as_f64(), Some(x), "{k}");
        }
        assert_eq!(v["samples"], 1200);
        assert_eq!(v["usable_for_fits"], true);
        assert_eq!(v.as_object().unwrap().len(), METRICS.len() + 2);
        // A run without torque or loop: null, never a number.
        let none = Metrics { torque_gradient_nm_per_g: None, hysteresis: None, steering_sensitivity_g_per_100deg: f64::NAN, ..sample() };
        let v = serde_json::to_value(none).unwrap();
        assert!(
            v["torque_gradient_nm_per_g"].is_null()
                && v["hysteresis_width_nm"].is_null()
                && v["steering_sensitivity_g_per_100deg"].is_null()
        );
    }

    #[test]
    fn the_global_study_keeps_its_output_names() {
        // Shard files written before the table name their outputs so; they must still merge.
        assert_eq!(Metric::RESPONSES.map(Metric::name), ["steering_sensitivity", "torque_gradient", "lat_acc_range", "max_driver_torque"]);
        assert_eq!(Metric::PAPER.map(|m| m.unit()), ["g/100°", "Nm/g", "g"]);
    }
}
