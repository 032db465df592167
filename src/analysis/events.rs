//! Steering manoeuvres in an ordinary drive (docs/MODEL.md §8-9 for the metrics they feed).
//!
//! The paper's metrics assume one recording = one manoeuvre at one constant speed. A drive holds
//! many manoeuvres between straights, speed changes and stops, so this module finds them:
//! 1. angle and lateral acceleration are low-pass filtered with the metrics' 2 Hz zero-phase filter
//!    and referred to their straight-ahead values (the medians of the quiet moving samples, found in
//!    two passes so the manoeuvres do not bias them);
//! 2. an *excitation* e(t) = max(|ay - ay0| / detect_lat_acc, |theta - theta0| / detect_angle)
//!    marks a manoeuvre where it exceeds 1; the manoeuvre spans the neighbouring samples down to
//!    e = exit_fraction, and two spans with less than `merge_gap_s` of quiet between them are one
//!    manoeuvre (a double lane change crosses straight-ahead in its middle without being straight);
//! 3. each manoeuvre gets its kind (from its steering lobes, heading change and lateral
//!    displacement), its speed, acceleration and peak figures, and whether it is valid for the
//!    paper's metrics, with the reason when it is not.
//!
//! Every threshold is a field of [`Thresholds`] with its reason; all are overridable.

use serde::Serialize;

use crate::data::Recording;
use crate::metrics::METRIC_FILTER_HZ;
use crate::model::G;
use crate::signal::{butterworth, resample};
use crate::stats::{filtered_noise_gain, white_noise_level};

/// Speed floor, km/h: below it the single-track model's slip angles (vy / vx) become singular and
/// the paper's own slowest runs (3 km/h) were left out of its fits (docs/MODEL.md §4).
pub const MIN_SPEED_KMH: f64 = 10.0;
/// Largest speed deviation from the event's mean, fraction: the paper's metrics are defined at one
/// constant speed and steering sensitivity grows with speed squared, so ±10 % keeps it within ~±20 %.
pub const MAX_SPEED_VARIATION: f64 = 0.10;
/// Largest |longitudinal acceleration|, m/s^2: braking or accelerating shifts load between the axles
/// (0.5 m/s^2 moves ~3 % of it on a car) and so the cornering stiffnesses the model holds constant.
pub const MAX_LONG_ACC_MPS2: f64 = 0.5;
/// Smallest filtered lateral-acceleration range, g: below it the torque-gradient slope is set by road
/// noise and the sensors' resolution rather than by the steering.
pub const MIN_LAT_ACC_RANGE_G: f64 = 0.03;
/// The range must also exceed this multiple of the filtered accelerometer noise.
pub const NOISE_FACTOR: f64 = 10.0;
/// Longest sample step inside a valid event, s: longer steps are logger drop-outs the filter would
/// bridge with a straight line.
pub const MAX_GAP_S: f64 = 0.25;
/// Lateral acceleration that starts a manoeuvre, g: a highway lane-keeping correction reaches
/// 0.015-0.04 g (the RAV4 minute), a driver's steady weaving on a straight stays below.
pub const DETECT_LAT_ACC_G: f64 = 0.015;
/// Steering angle that starts a manoeuvre at low speed (where ay stays small), deg.
pub const DETECT_ANGLE_DEG: f64 = 15.0;
/// A manoeuvre extends until the excitation falls below this fraction of the start level.
pub const EXIT_FRACTION: f64 = 0.3;
/// Quiet shorter than this between two spans does not end a manoeuvre, s.
pub const MERGE_GAP_S: f64 = 0.5;
/// Quiet shorter than this fraction of the neighbouring spans does not end a manoeuvre either: a
/// slow double lane change (20 km/h, b = 55 m) spends 1.5 s near straight-ahead between its lobes.
pub const MERGE_RELATIVE: f64 = 0.35;
/// A manoeuvre's ends are trimmed to where its angle or lateral acceleration exceeds this fraction
/// of its own peak, so the small corrections merged into it do not stretch it.
pub const TRIM_FRACTION: f64 = 0.1;
/// Shorter spans are not manoeuvres, s.
pub const MIN_DURATION_S: f64 = 0.5;
/// Heading change that makes a one-lobe manoeuvre a turn rather than a correction, deg.
pub const TURN_HEADING_DEG: f64 = 15.0;
/// Lateral displacement that makes a manoeuvre a lane change, m (half a lane).
pub const LANE_CHANGE_OFFSET_M: f64 = 1.5;
/// A lobe is a same-sign stretch of the steering angle above this fraction of its peak.
pub const LOBE_FRACTION: f64 = 0.3;

/// The event finder's and the validity test's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Thresholds {
    pub min_speed_kmh: f64,
    pub max_speed_variation: f64,
    pub max_long_acc_mps2: f64,
    pub min_lat_acc_range_g: f64,
    pub noise_factor: f64,
    pub max_gap_s: f64,
    pub detect_lat_acc_g: f64,
    pub detect_angle_deg: f64,
    pub exit_fraction: f64,
    pub merge_gap_s: f64,
    pub min_duration_s: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            min_speed_kmh: MIN_SPEED_KMH,
            max_speed_variation: MAX_SPEED_VARIATION,
            max_long_acc_mps2: MAX_LONG_ACC_MPS2,
            min_lat_acc_range_g: MIN_LAT_ACC_RANGE_G,
            noise_factor: NOISE_FACTOR,
            max_gap_s: MAX_GAP_S,
            detect_lat_acc_g: DETECT_LAT_ACC_G,
            detect_angle_deg: DETECT_ANGLE_DEG,
            exit_fraction: EXIT_FRACTION,
            merge_gap_s: MERGE_GAP_S,
            min_duration_s: MIN_DURATION_S,
        }
    }
}

impl Thresholds {
    /// Set one threshold by its field name (`min_speed_kmh`, `detect_lat_acc_g`, ...).
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), String> {
        // JSON has no NaN or infinity: say so in our words, not serde's "invalid type: null".
        if !value.is_finite() {
            return Err(format!("event threshold {name} must be a finite number, not {value}"));
        }
        let mut v = serde_json::to_value(*self).map_err(|e| e.to_string())?;
        let map = v.as_object_mut().expect("a struct serialises to an object");
        if !map.contains_key(name) {
            return Err(format!("unknown event threshold '{name}' (known: {})", map.keys().cloned().collect::<Vec<_>>().join(", ")));
        }
        map.insert(name.to_string(), serde_json::json!(value));
        *self = serde_json::from_value(v).map_err(|e| e.to_string())?;
        self.validate()
    }

    /// Every setting must be a positive finite number (the variation and exit fractions below 1).
    pub fn validate(&self) -> Result<(), String> {
        let f = [
            ("min_speed_kmh", self.min_speed_kmh),
            ("max_speed_variation", self.max_speed_variation),
            ("max_long_acc_mps2", self.max_long_acc_mps2),
            ("min_lat_acc_range_g", self.min_lat_acc_range_g),
            ("noise_factor", self.noise_factor),
            ("max_gap_s", self.max_gap_s),
            ("detect_lat_acc_g", self.detect_lat_acc_g),
            ("detect_angle_deg", self.detect_angle_deg),
            ("exit_fraction", self.exit_fraction),
            ("merge_gap_s", self.merge_gap_s),
            ("min_duration_s", self.min_duration_s),
        ];
        for (name, v) in f {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("event threshold {name} = {v} must be a positive number"));
            }
        }
        if self.exit_fraction >= 1.0 || self.max_speed_variation >= 1.0 {
            return Err("event thresholds exit_fraction and max_speed_variation must be below 1".into());
        }
        Ok(())
    }
}

/// What kind of manoeuvre an event is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    LaneChange,
    DoubleLaneChange,
    Weave,
    SteadyTurn,
    Correction,
}

impl EventKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::LaneChange => "lane_change",
            Self::DoubleLaneChange => "double_lane_change",
            Self::Weave => "weave",
            Self::SteadyTurn => "steady_turn",
            Self::Correction => "correction",
        }
    }
}

/// One steering manoeuvre of a recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    /// 1-based, in time order.
    pub index: usize,
    pub kind: EventKind,
    pub start_s: f64,
    pub end_s: f64,
    pub mean_speed_kmh: f64,
    pub min_speed_kmh: f64,
    /// Largest |v - mean| / mean, %.
    pub speed_variation_pct: f64,
    /// Largest |longitudinal acceleration| (measured channel when there is one, else from the
    /// speed), m/s^2.
    pub max_long_acc_mps2: f64,
    /// Largest |filtered ay - straight-ahead ay|, g.
    pub peak_lat_acc_g: f64,
    /// Filtered lateral-acceleration range, g.
    pub lat_acc_range_g: f64,
    /// Largest |angle - straight-ahead angle|, deg.
    pub peak_angle_deg: f64,
    /// Largest |steering rate| of the filtered angle, deg/s.
    pub peak_rate_dps: f64,
    pub heading_change_deg: f64,
    pub lateral_offset_m: f64,
    /// Same-sign stretches of the steering angle.
    pub lobes: usize,
    /// For lane changes: distance between the first and last steering peak per lobe step, m (the
    /// cone distance b of the paper's course for a double lane change).
    pub cone_distance_estimate_m: Option<f64>,
    pub valid: bool,
    /// One sentence per failed condition; empty when valid.
    pub invalid_reasons: Vec<String>,
}

impl Event {
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }
    /// The reasons as one sentence, or None when valid.
    pub fn invalid_reason(&self) -> Option<String> {
        (!self.valid).then(|| self.invalid_reasons.join("; "))
    }
}

/// Sensor readings where the car goes straight, the zero the model assumes (docs/MODEL.md §12,
/// `sensor_offsets`). Medians; None when the drive has no such samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct SensorReadings {
    pub angle_deg: Option<f64>,
    pub lat_acc_g: Option<f64>,
    pub torque_nm: Option<f64>,
    /// An unscaled torque sensor (`steer_torque_raw`, counts) when the torque is not in Nm.
    pub torque_raw: Option<f64>,
    pub yaw_rate_dps: Option<f64>,
    pub samples: usize,
}

/// Offsets at rest (standstill) and while driving straight (moving, outside every event).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Offsets {
    pub at_rest: SensorReadings,
    pub driving_straight: SensorReadings,
}

/// The events of one recording and what surrounds them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DriveEvents {
    pub source: String,
    pub events: Vec<Event>,
    pub offsets: Offsets,
    pub duration_s: f64,
    /// Time at or above the speed floor, s.
    pub moving_s: f64,
    /// Time below 0.5 km/h, s.
    pub standstill_s: f64,
    /// White-noise level of the accelerometer after the 2 Hz filter, g.
    pub filtered_lat_acc_noise_g: f64,
    /// No accelerometer: the lateral accelerations above are v r from the gyro (MODEL.md §15.7).
    pub lat_acc_estimated: bool,
    pub thresholds: Thresholds,
}

impl DriveEvents {
    pub fn valid(&self) -> impl Iterator<Item = &Event> {
        self.events.iter().filter(|e| e.valid)
    }
}

/// Below this speed the car is standing, m/s (GPS speed noise is ~0.03 m/s).
const STANDSTILL_MPS: f64 = 0.5 / 3.6;
/// Cut-off for the longitudinal acceleration from the speed, Hz: a 10 Hz GPS speed differentiated
/// unfiltered is mostly noise.
const LONG_ACC_FILTER_HZ: f64 = 1.0;
pub use crate::data::schema::LONG_ACC_CHANNELS;

/// The extra channel of a torque sensor whose scale to Nm is unknown.
pub const TORQUE_RAW_CHANNEL: &str = "steer_torque_raw";

/// The recording's channels on a uniform grid (its own samples when already uniform).
pub(crate) struct Grid {
    pub t: Vec<f64>,
    pub fs: f64,
    pub theta: Vec<f64>,
    /// Measured, or v r when the car had no lateral accelerometer (`ay_estimated`).
    pub ay: Vec<f64>,
    pub ay_estimated: bool,
    pub v: Vec<f64>,
    pub td: Option<Vec<f64>>,
    pub td_raw: Option<Vec<f64>>,
    pub yaw: Option<Vec<f64>>,
    pub ax: Option<Vec<f64>>,
}

impl Grid {
    pub fn new(rec: &Recording) -> Result<Self, String> {
        let err = |m: String| format!("{}: {m}", rec.source);
        if rec.len() < 16 {
            return Err(err(format!("{} samples; finding manoeuvres needs at least 16", rec.len())));
        }
        let ax_raw = rec.long_acc();
        let dt = resample::median_step(&rec.time_s).ok_or_else(|| err("cannot find a sample step".into()))?;
        let uniform = resample::is_uniform(&rec.time_s, 1e-3);
        // Nothing is interpolated across a gap (`stretch_grid`): the stretches on either side sit
        // on one grid that jumps over it, so a day between two stretches costs nothing.
        let t = if uniform {
            rec.time_s.clone()
        } else {
            resample::stretch_grid(&rec.time_s, dt).map_err(|e| err(format!("cannot resample onto a uniform {dt} s grid: {e}")))?
        };
        let on = |x: &[f64]| if uniform { x.to_vec() } else { resample::interp_linear_many(&rec.time_s, x, &t) };
        let fs = if uniform { (t.len() - 1) as f64 / (t[t.len() - 1] - t[0]) } else { 1.0 / dt };
        // Without an accelerometer the manoeuvres are found from v r, the steady-state lateral
        // acceleration the gyro sees (MODEL.md §15.7); it is never reported as a measurement.
        let (ay, ay_estimated) = match (&rec.lat_acc_mps2, &rec.yaw_rate_radps) {
            (Some(a), _) => (on(a), false),
            (None, Some(r)) => (on(&rec.speed_mps.iter().zip(r).map(|(v, r)| v * r).collect::<Vec<_>>()), true),
            (None, None) => {
                return Err(err("no lateral acceleration or yaw-rate channel: manoeuvres are found from the car's lateral response".into()))
            }
        };
        Ok(Grid {
            fs,
            theta: on(&rec.steer_angle_rad),
            ay,
            ay_estimated,
            v: on(&rec.speed_mps),
            td: rec.steer_torque_nm.as_deref().map(on),
            td_raw: rec.extra.iter().find(|(k, _)| k == TORQUE_RAW_CHANNEL).map(|(_, v)| on(v)),
            yaw: rec.yaw_rate_radps.as_deref().map(on),
            ax: ax_raw.map(on),
            t,
        })
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m)
}

/// Find the manoeuvres of a recording.
pub fn find_events(rec: &Recording, th: &Thresholds) -> Result<DriveEvents, String> {
    th.validate()?;
    let g = Grid::new(rec)?;
    let lp = |x: &[f64], fc: f64| butterworth::lowpass_zero_phase(x, g.fs, fc).map_err(|e| format!("{}: {e}", rec.source));
    let theta_f = lp(&g.theta, METRIC_FILTER_HZ)?;
    let ay_f = lp(&g.ay, METRIC_FILTER_HZ)?;
    let v_f = lp(&g.v, LONG_ACC_FILTER_HZ)?;
    let ax: Vec<f64> = match &g.ax {
        Some(a) => lp(a, LONG_ACC_FILTER_HZ)?,
        None => crate::sim::replay::central_difference(&v_f, 1.0 / g.fs),
    };
    let n = g.t.len();
    let floor = th.min_speed_kmh / 3.6;
    let moving: Vec<bool> = g.v.iter().map(|&v| v >= floor).collect();

    // Two passes: straight-ahead references from all moving samples, then from the quiet ones.
    let mut quiet = moving.clone();
    let mut spans = Vec::new();
    let (mut theta0, mut ay0) = (0.0, 0.0);
    for _ in 0..2 {
        let pick = |x: &[f64]| median(x.iter().zip(&quiet).filter(|(_, &q)| q).map(|(v, _)| *v).collect()).unwrap_or(0.0);
        theta0 = pick(&theta_f);
        ay0 = pick(&ay_f);
        let det_a = th.detect_angle_deg.to_radians();
        let det_y = th.detect_lat_acc_g * G;
        let e: Vec<f64> = theta_f.iter().zip(&ay_f).map(|(a, y)| ((y - ay0).abs() / det_y).max((a - theta0).abs() / det_a)).collect();
        spans = find_spans(&e, &g.t, th)
            .into_iter()
            .filter_map(|(a, b)| trim(&theta_f[a..b], theta0, &ay_f[a..b], ay0).map(|(i, j)| (a + i, a + j)))
            .filter(|&(a, b)| g.t[b - 1] - g.t[a] >= th.min_duration_s)
            .collect();
        quiet = moving.clone();
        for &(a, b) in &spans {
            quiet[a..b].iter_mut().for_each(|q| *q = false);
        }
    }

    let noise_g = white_noise_level(&[&g.ay]).unwrap_or(0.0) * filtered_noise_gain(g.fs, METRIC_FILTER_HZ) / G;
    let gaps = gap_list(&rec.time_s, th.max_gap_s);
    let yaw0 = g.yaw.as_ref().map(|y| median(y.iter().zip(&quiet).filter(|(_, &q)| q).map(|(v, _)| *v).collect()).unwrap_or(0.0));
    let ctx = Ctx { g: &g, theta_f: &theta_f, ay_f: &ay_f, ax: &ax, theta0, ay0, yaw0, noise_g, gaps: &gaps, th };
    let events = spans.iter().enumerate().map(|(i, &(a, b))| ctx.describe(i + 1, a, b)).collect();

    let h = 1.0 / g.fs;
    let at_rest: Vec<bool> = g.v.iter().map(|&v| v.abs() < STANDSTILL_MPS).collect();
    let offsets = Offsets { at_rest: readings(&g, &at_rest), driving_straight: readings(&g, &quiet) };
    Ok(DriveEvents {
        source: rec.source.clone(),
        events,
        offsets,
        // The time recorded, not the clock's span: a gap the grid jumps over is no driving.
        duration_s: (n - 1) as f64 * h,
        moving_s: moving.iter().filter(|&&m| m).count() as f64 * h,
        standstill_s: at_rest.iter().filter(|&&m| m).count() as f64 * h,
        filtered_lat_acc_noise_g: noise_g,
        lat_acc_estimated: g.ay_estimated,
        thresholds: *th,
    })
}

/// Sample ranges [a, b) of the manoeuvres: cores where e > 1 grown to e < exit_fraction, merged
/// across short quiet, short ones dropped.
fn find_spans(e: &[f64], t: &[f64], th: &Thresholds) -> Vec<(usize, usize)> {
    let n = e.len();
    let mut raw: Vec<(usize, usize)> = Vec::new();
    let mut k = 0;
    while k < n {
        if e[k] <= 1.0 {
            k += 1;
            continue;
        }
        let mut a = k;
        while a > 0 && e[a - 1] >= th.exit_fraction {
            a -= 1;
        }
        let mut b = k;
        while b < n && e[b] >= th.exit_fraction {
            b += 1;
        }
        raw.push((a, b));
        k = b.max(k + 1);
    }
    let len = |s: (usize, usize)| t[s.1 - 1] - t[s.0];
    let mut spans: Vec<(usize, usize)> = Vec::new();
    for s in raw {
        match spans.last_mut() {
            // A quiet shorter than the merge gap, or than MERGE_RELATIVE of the shorter neighbour, is
            // a slow manoeuvre crossing straight-ahead, not a straight.
            Some(last) if t[s.0] - t[last.1 - 1] < th.merge_gap_s.max(MERGE_RELATIVE * len(*last).min(len(s))) => last.1 = s.1,
            _ => spans.push(s),
        }
    }
    spans.retain(|&s| len(s) >= th.min_duration_s);
    spans
}

/// Sub-range [i, j) of a span where |angle - theta0| or |ay - ay0| exceeds TRIM_FRACTION of its peak.
fn trim(theta: &[f64], theta0: f64, ay: &[f64], ay0: f64) -> Option<(usize, usize)> {
    let pa = theta.iter().map(|x| (x - theta0).abs()).fold(0.0, f64::max);
    let py = ay.iter().map(|x| (x - ay0).abs()).fold(0.0, f64::max);
    let big = |k: usize| (theta[k] - theta0).abs() >= TRIM_FRACTION * pa || (ay[k] - ay0).abs() >= TRIM_FRACTION * py;
    let i = (0..theta.len()).find(|&k| big(k))?;
    let j = (0..theta.len()).rev().find(|&k| big(k))?;
    (j > i).then_some((i, j + 1))
}

/// (time of the sample after the gap, gap length) for every step longer than `max_gap_s`.
fn gap_list(t: &[f64], max_gap_s: f64) -> Vec<(f64, f64)> {
    t.windows(2).filter(|w| w[1] - w[0] > max_gap_s).map(|w| (w[1], w[1] - w[0])).collect()
}

fn readings(g: &Grid, mask: &[bool]) -> SensorReadings {
    let pick = |x: &[f64]| median(x.iter().zip(mask).filter(|(_, &m)| m).map(|(v, _)| *v).collect());
    SensorReadings {
        angle_deg: pick(&g.theta).map(f64::to_degrees),
        lat_acc_g: if g.ay_estimated { None } else { pick(&g.ay).map(|a| a / G) },
        torque_nm: g.td.as_deref().and_then(pick),
        torque_raw: g.td_raw.as_deref().and_then(pick),
        yaw_rate_dps: g.yaw.as_deref().and_then(pick).map(f64::to_degrees),
        samples: mask.iter().filter(|&&m| m).count(),
    }
}

struct Ctx<'a> {
    g: &'a Grid,
    theta_f: &'a [f64],
    ay_f: &'a [f64],
    ax: &'a [f64],
    theta0: f64,
    ay0: f64,
    yaw0: Option<f64>,
    noise_g: f64,
    gaps: &'a [(f64, f64)],
    th: &'a Thresholds,
}

impl Ctx<'_> {
    fn describe(&self, index: usize, a: usize, b: usize) -> Event {
        let (g, th) = (self.g, self.th);
        let h = 1.0 / g.fs;
        let v = &g.v[a..b];
        let mean_v = v.iter().sum::<f64>() / v.len() as f64;
        let min_v = v.iter().copied().fold(f64::INFINITY, f64::min);
        let var = v.iter().map(|x| (x - mean_v).abs()).fold(0.0, f64::max) / mean_v.abs().max(1e-9);
        let max_ax = self.ax[a..b].iter().map(|x| x.abs()).fold(0.0, f64::max);
        let dth: Vec<f64> = self.theta_f[a..b].iter().map(|x| x - self.theta0).collect();
        let ay: Vec<f64> = self.ay_f[a..b].iter().map(|x| x - self.ay0).collect();
        let peak_ay = ay.iter().map(|x| x.abs()).fold(0.0, f64::max) / G;
        let (hi, lo) = ay.iter().fold((f64::MIN, f64::MAX), |(h, l), &x| (h.max(x), l.min(x)));
        let range = (hi - lo) / G;
        let peak_th = dth.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let peak_rate = dth.windows(3).map(|w| ((w[2] - w[0]) / (2.0 * h)).abs()).fold(0.0, f64::max);
        // Heading and lateral displacement: yaw rate (bias removed) or ay / v.
        let (mut psi, mut y) = (0.0, 0.0);
        let mut path = Vec::with_capacity(b - a);
        for i in a..b {
            let r = match (&g.yaw, self.yaw0) {
                (Some(yr), Some(r0)) => yr[i] - r0,
                _ => (self.ay_f[i] - self.ay0) / g.v[i].abs().max(1.0),
            };
            psi += r * h;
            y += g.v[i] * psi.sin() * h;
            path.push(y);
        }
        let lobes = lobe_peaks(&dth);
        let excursion = path.iter().map(|y| y.abs()).fold(0.0, f64::max);
        let kind = classify(lobes.len(), psi.to_degrees(), y, excursion);
        let cone = cone_distance(kind, &path, &g.v[a..b], h);
        let (start_s, end_s) = (g.t[a], g.t[b - 1]);
        let mut why = Vec::new();
        if min_v < th.min_speed_kmh / 3.6 {
            why.push(format!("speed falls to {:.1} km/h, below the {} km/h floor", min_v * 3.6, th.min_speed_kmh));
        }
        if var > th.max_speed_variation {
            // As many decimals as it takes for the value not to read as the limit (10.04 > 10).
            let (v, lim) = (100.0 * var, 100.0 * th.max_speed_variation);
            let d = (0..4).find(|&d| format!("{v:.d$}") != format!("{lim:.d$}")).unwrap_or(4);
            why.push(format!("speed varies by {v:.d$} % around its mean {:.1} km/h (more than the limit ±{lim:.0} %)", mean_v * 3.6));
        }
        if max_ax > th.max_long_acc_mps2 {
            why.push(format!("longitudinal acceleration reaches {max_ax:.2} m/s^2 (limit {} m/s^2)", th.max_long_acc_mps2));
        }
        let need = th.min_lat_acc_range_g.max(th.noise_factor * self.noise_g);
        if range < need {
            why.push(format!("lateral acceleration range {range:.3} g is below the {need:.3} g a slope needs above the sensor noise"));
        }
        if let Some(&(tg, len)) = self.gaps.iter().find(|&&(tg, len)| tg > start_s && tg - len < end_s) {
            why.push(format!("the log has a gap of {len:.2} s at {tg:.2} s"));
        }
        Event {
            index,
            kind,
            start_s,
            end_s,
            mean_speed_kmh: mean_v * 3.6,
            min_speed_kmh: min_v * 3.6,
            speed_variation_pct: 100.0 * var,
            max_long_acc_mps2: max_ax,
            peak_lat_acc_g: peak_ay,
            lat_acc_range_g: range,
            peak_angle_deg: peak_th.to_degrees(),
            peak_rate_dps: peak_rate.to_degrees(),
            heading_change_deg: psi.to_degrees(),
            lateral_offset_m: y,
            lobes: lobes.len(),
            cone_distance_estimate_m: cone,
            valid: why.is_empty(),
            invalid_reasons: why,
        }
    }
}

/// The cone distance b of the paper's course (docs/MODEL.md §6) from the path: on the half-cosine
/// lane change Y = 2a S1(x / b) the car is half-way across b/2 after the start, so a double lane
/// change passes half its offset first at X1 + b/2 and last at X2 + b/2, b apart; a single lane
/// change goes from 10 % to 90 % of its offset over 0.59 b (S1(u) = 0.1 at u = 0.205).
fn cone_distance(kind: EventKind, path: &[f64], v: &[f64], h: f64) -> Option<f64> {
    let dist = |i: usize, j: usize| v[i..j].iter().sum::<f64>() * h;
    match kind {
        EventKind::DoubleLaneChange => {
            let ymax = path.iter().map(|y| y.abs()).fold(0.0, f64::max);
            let first = path.iter().position(|y| y.abs() >= 0.5 * ymax)?;
            let last = path.iter().rposition(|y| y.abs() >= 0.5 * ymax)?;
            (last > first).then(|| dist(first, last))
        }
        EventKind::LaneChange => {
            let end = *path.last()?;
            let first = path.iter().position(|y| y / end >= 0.1)?;
            let last = path.iter().position(|y| y / end >= 0.9)?;
            (last > first).then(|| dist(first, last) / (1.0 - 2.0 * 0.205))
        }
        _ => None,
    }
}

/// Index of the peak of each steering lobe: same-sign stretches above LOBE_FRACTION of the peak,
/// adjacent stretches of one sign merged.
fn lobe_peaks(dth: &[f64]) -> Vec<usize> {
    let peak = dth.iter().map(|x| x.abs()).fold(0.0, f64::max);
    let level = LOBE_FRACTION * peak;
    let mut out: Vec<(bool, usize, f64)> = Vec::new();
    for (i, &x) in dth.iter().enumerate() {
        if x.abs() < level || peak == 0.0 {
            continue;
        }
        let s = x > 0.0;
        match out.last_mut() {
            Some(last) if last.0 == s => {
                if x.abs() > last.2 {
                    last.1 = i;
                    last.2 = x.abs();
                }
            }
            _ => out.push((s, i, x.abs())),
        }
    }
    out.into_iter().map(|(_, i, _)| i).collect()
}

/// Kind from the lobes, the heading change (deg), the lateral displacement at the end and the
/// largest lateral excursion (m): a lane change moves the car half a lane or more, a correction less.
fn classify(lobes: usize, heading_deg: f64, offset_m: f64, excursion_m: f64) -> EventKind {
    if lobes <= 1 && heading_deg.abs() >= TURN_HEADING_DEG {
        EventKind::SteadyTurn
    } else if lobes < 2 || excursion_m < LANE_CHANGE_OFFSET_M {
        EventKind::Correction
    } else if offset_m.abs() >= LANE_CHANGE_OFFSET_M {
        EventKind::LaneChange
    } else if lobes == 3 {
        EventKind::DoubleLaneChange
    } else if lobes >= 4 {
        EventKind::Weave
    } else {
        EventKind::Correction
    }
}

#[cfg(test)]
#[path = "events_tests.rs"]
mod tests;
