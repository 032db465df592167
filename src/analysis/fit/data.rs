//! Recordings prepared for fitting: the replay input built once, the measured outputs, and the
//! measurement noise levels that weight them.

use rayon::prelude::*;
use serde::Serialize;

use super::{FitError, MIN_LAT_ACC_NOISE_MPS2, MIN_TORQUE_NOISE_NM, MIN_YAW_RATE_NOISE_RADPS};
use crate::analysis::events::{find_events, SensorReadings, Thresholds};
use crate::data::Recording;
use crate::sim::replay::{ReplayInput, ANGLE_SMOOTHING_HZ};
use crate::stats::white_noise_level;

/// Measurement noise levels, SI units: the weights of the signals.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseLevels {
    pub lat_acc_mps2: f64,
    pub torque_nm: f64,
    pub yaw_rate_radps: f64,
    /// True when estimated from the recordings (second differences), false when given.
    pub estimated: bool,
}

/// One recording prepared for fitting: the replay input (built once) and the measured outputs.
#[derive(Clone, Debug)]
pub struct FitRun {
    pub source: String,
    pub input: ReplayInput,
    /// Recorded lateral acceleration, m/s^2, at the recorded sample times (None: no lateral
    /// accelerometer; the model's is simulated, not compared).
    pub lat_acc: Option<Vec<f64>>,
    /// Recorded torque, Nm, or raw counts when `torque_unit_known` is false (None: the run has no
    /// torque channel).
    pub torque: Option<Vec<f64>>,
    /// False for a torque channel in unknown units (`data::signal_map::RAW_TORQUE`): the fit then
    /// estimates the sensor's scale (`calibration::required_terms`).
    pub torque_unit_known: bool,
    /// Recorded yaw rate, rad/s (None: no gyro).
    pub yaw_rate: Option<Vec<f64>>,
    /// Recorded (unsmoothed) steering angle, rad.
    pub angle: Vec<f64>,
    pub mean_speed_mps: f64,
    pub test_speed_kmh: Option<f64>,
    /// Sample rate of the recording (of its median step when it is not uniform), Hz.
    pub sample_rate_hz: f64,
    /// Recorded on a real car (not `# synthetic: true`): its sensors' zero points are unknown, so
    /// the default fit estimates them (`zero_points`).
    pub measured: bool,
    /// The sensor readings while driving straight (`analysis::events`), where the model's zero
    /// is; None when the run has no such stretch.
    pub straight: Option<SensorReadings>,
}

impl FitRun {
    pub fn len(&self) -> usize {
        self.angle.len()
    }
    pub fn is_empty(&self) -> bool {
        self.angle.is_empty()
    }
    /// The lateral acceleration at the recorded samples as the evidence reads it: measured, else
    /// v r from the gyro (MODEL.md §15.7), else None.
    pub fn lateral_response(&self) -> Option<std::borrow::Cow<'_, [f64]>> {
        if let Some(a) = &self.lat_acc {
            return Some(std::borrow::Cow::Borrowed(a));
        }
        let r = self.yaw_rate.as_ref()?;
        Some(std::borrow::Cow::Owned(self.speed_at_samples().iter().zip(r).map(|(v, r)| v * r).collect()))
    }

    /// The speed at the recorded sample times, m/s.
    pub fn speed_at_samples(&self) -> Vec<f64> {
        if self.input.resampled {
            crate::signal::interp_linear_many(&self.input.t, &self.input.vx, &self.input.t_recorded)
        } else {
            self.input.vx.clone()
        }
    }

    /// The run's nominal speed for grouping: the test speed of the metadata, else the mean speed.
    pub fn speed_kmh(&self) -> f64 {
        self.test_speed_kmh.unwrap_or(self.mean_speed_mps * 3.6)
    }
}

/// The recordings of one fit (or diagnosis), prepared once.
#[derive(Clone, Debug)]
pub struct FitData {
    pub runs: Vec<FitRun>,
    pub noise: NoiseLevels,
    /// Stretches left out of every torque comparison, and why (an assistance system steered).
    pub torque_excluded: Vec<Excluded>,
    /// One sentence per recording that lost torque stretches: what is left of the driver's.
    pub notes: Vec<String>,
}

/// A stretch of a recording whose torque is not compared.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Excluded {
    pub source: String,
    pub start_s: f64,
    pub end_s: f64,
    pub reason: String,
    pub inferred: bool,
}

/// Shortest piece of driver steering whose torque is compared, s: a shorter one between two
/// system stretches is a hand-over, not steering.
pub const MIN_DRIVER_PIECE_S: f64 = 2.0;
/// A step of the clock longer than this splits a recording into stretches replayed apart, s
/// (choice: a replay interpolates its input over at most a second; MODEL.md §11.1).
pub const MAX_GAP_S: f64 = 1.0;
/// Fewest samples of a piece (a replay needs seven).
const MIN_PIECE_SAMPLES: usize = 8;

/// A recording cut where an assistance system takes over or hands back the steering
/// (`who_steers::system_stretches`): the pieces (those the system steered without their torque),
/// the stretches left out, and a note. A recording without a torque channel, or without such a
/// stretch, is one piece, itself.
fn split_at_system_steering(rec: &Recording) -> (Vec<Recording>, Vec<Excluded>, Option<String>) {
    let has_torque = rec.steer_torque_nm.is_some() || rec.extra.iter().any(|(n, _)| n == crate::data::signal_map::RAW_TORQUE);
    if !has_torque || rec.len() < 2 {
        return (vec![rec.clone()], Vec::new(), None);
    }
    let stretches = crate::analysis::who_steers::system_stretches(rec);
    if stretches.is_empty() {
        return (vec![rec.clone()], Vec::new(), None);
    }
    let t = &rec.time_s;
    let n = t.len();
    // Per sample: is its torque the driver's?
    let mut driver: Vec<bool> = t.iter().map(|&x| !stretches.iter().any(|s| x >= s.start_s && x <= s.end_s)).collect();
    // Driver pieces too short to count are left out too.
    let mut k = 0;
    while k < n {
        if !driver[k] {
            k += 1;
            continue;
        }
        let a = k;
        while k < n && driver[k] {
            k += 1;
        }
        if t[k - 1] - t[a] < MIN_DRIVER_PIECE_S {
            driver[a..k].iter_mut().for_each(|d| *d = false);
        }
    }
    // Maximal runs of one side; a run too short to replay joins its predecessor without torque.
    let mut runs: Vec<(usize, usize, bool)> = Vec::new();
    let mut k = 0;
    while k < n {
        let a = k;
        while k < n && driver[k] == driver[a] {
            k += 1;
        }
        match runs.last_mut() {
            Some(last) if k - a < MIN_PIECE_SAMPLES => {
                last.1 = k;
                last.2 = false;
            }
            _ => runs.push((a, k, driver[a])),
        }
    }
    let mut pieces = Vec::new();
    for &(a, b, with_torque) in &runs {
        let name = format!("{} [{:.1}-{:.1} s]", rec.source, t[a], t[b - 1]);
        let mut p = crate::analysis::segments::slice(rec, a, b, name);
        if !with_torque {
            p.steer_torque_nm = None;
            p.extra.retain(|(n, _)| n != crate::data::signal_map::RAW_TORQUE);
        }
        pieces.push(p);
    }
    let excluded: Vec<Excluded> = stretches
        .iter()
        .map(|s| Excluded {
            source: rec.source.clone(),
            start_s: s.start_s,
            end_s: s.end_s,
            reason: s.reason.clone(),
            inferred: s.inferred,
        })
        .collect();
    let total = t[n - 1] - t[0];
    let kept: f64 = runs.iter().filter(|r| r.2).map(|&(a, b, _)| t[b - 1] - t[a]).sum();
    let how = if stretches.iter().all(|s| s.inferred) { "inferred from the torque (no request channel)" } else { "logged" };
    let note = format!(
        "{}: {:.1} s of {:.1} s left out of the torque comparison, where an assistance system steered ({how}; {} stretch(es)); the lateral response counts throughout; {:.1} s of the driver's own steering remain",
        rec.source,
        total - kept,
        total,
        stretches.len(),
        kept
    );
    (pieces, excluded, Some(note))
}

impl FitData {
    /// Prepare recordings: smooth the angle (MODEL.md §5, 5 Hz) and estimate the noise levels.
    pub fn new(recordings: &[Recording]) -> Result<Self, FitError> {
        Self::with_smoothing(recordings, ANGLE_SMOOTHING_HZ)
    }

    pub fn with_smoothing(recordings: &[Recording], smoothing_hz: f64) -> Result<Self, FitError> {
        if recordings.is_empty() {
            return Err(FitError::Input("no recordings to fit".into()));
        }
        // Where an assistance system steered, the torque is not the driver's: those stretches
        // become pieces without their torque (the lateral response still counts), MODEL.md §15.8.
        let mut torque_excluded = Vec::new();
        let mut notes = Vec::new();
        let mut pieces: Vec<Recording> = Vec::new();
        for whole in recordings {
            // A replay across a gap in the clock would invent the input there: each stretch is
            // replayed on its own (MODEL.md §11.1).
            let (stretches, dropped) = crate::analysis::segments::split_at_gaps(whole, MAX_GAP_S, MIN_PIECE_SAMPLES);
            if stretches.len() > 1 || dropped > 0 {
                notes.push(format!(
                    "{}: its clock has gaps longer than {MAX_GAP_S} s: fitted as {} stretch(es) replayed apart{}",
                    whole.source,
                    stretches.len(),
                    if dropped > 0 { format!(", {dropped} too short to replay left out") } else { String::new() }
                ));
            }
            for rec in &stretches {
                let (parts, excluded, note) = split_at_system_steering(rec);
                torque_excluded.extend(excluded);
                notes.extend(note);
                pieces.extend(parts);
            }
        }
        if pieces.is_empty() {
            return Err(FitError::Input("every stretch of the recordings is too short to replay".into()));
        }
        let recordings = pieces.as_slice();
        let runs = recordings
            .par_iter()
            .map(|rec| {
                rec.validate().map_err(|e| FitError::Input(e.to_string()))?;
                let input = ReplayInput::from_recording(rec, smoothing_hz).map_err(|e| FitError::Input(e.to_string()))?;
                let mean = rec.speed_mps.iter().sum::<f64>() / rec.len() as f64;
                if mean < 1.0 {
                    return Err(FitError::Input(format!(
                        "{}: mean speed {:.1} km/h is too low to fit a vehicle model",
                        rec.source,
                        mean * 3.6
                    )));
                }
                let raw = rec.extra.iter().find(|(n, _)| n == crate::data::signal_map::RAW_TORQUE).map(|(_, v)| v.clone());
                let (torque, torque_unit_known) = match (&rec.steer_torque_nm, raw) {
                    (Some(t), _) => (Some(t.clone()), true),
                    (None, Some(r)) => (Some(r), false),
                    (None, None) => (None, true),
                };
                Ok(FitRun {
                    source: rec.source.clone(),
                    input,
                    lat_acc: rec.lat_acc_mps2.clone(),
                    torque: torque.clone(),
                    torque_unit_known,
                    yaw_rate: rec.yaw_rate_radps.clone(),
                    angle: rec.steer_angle_rad.clone(),
                    mean_speed_mps: mean,
                    test_speed_kmh: rec.test_speed_kmh(),
                    sample_rate_hz: 1.0 / crate::signal::median_step(&rec.time_s).unwrap_or(0.01),
                    measured: !rec.synthetic(),
                    straight: find_events(rec, &Thresholds::default()).ok().map(|d| d.offsets.driving_straight).filter(|s| s.samples > 0),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let noise = estimate_noise(&runs);
        Ok(FitData { runs, noise, torque_excluded, notes })
    }

    pub fn has_torque(&self) -> bool {
        self.runs.iter().any(|r| r.torque.is_some())
    }

    pub fn samples(&self) -> usize {
        self.runs.iter().map(FitRun::len).sum()
    }

    /// Any run recorded on a real car?
    pub fn measured(&self) -> bool {
        self.runs.iter().any(|r| r.measured)
    }

    pub fn has_lat_acc(&self) -> bool {
        self.runs.iter().any(|r| r.lat_acc.is_some())
    }

    pub fn has_yaw_rate(&self) -> bool {
        self.runs.iter().any(|r| r.yaw_rate.is_some())
    }

    pub fn max_speed_mps(&self) -> f64 {
        self.runs.iter().flat_map(|r| r.input.vx.iter()).fold(1.0, |a, &v| a.max(v.abs()))
    }
}

/// White-noise levels of the recorded outputs pooled over runs (`stats::white_noise_level`,
/// MODEL.md §17.1), each floored so noise-free synthetic data does not get weights of 1e12.
pub fn estimate_noise(runs: &[FitRun]) -> NoiseLevels {
    let level = |series: Vec<&[f64]>| white_noise_level(&series).unwrap_or(0.0);
    let ay = level(runs.iter().filter_map(|r| r.lat_acc.as_deref()).collect());
    let td = level(runs.iter().filter_map(|r| r.torque.as_deref()).collect());
    let yr = level(runs.iter().filter_map(|r| r.yaw_rate.as_deref()).collect());
    NoiseLevels {
        lat_acc_mps2: ay.max(MIN_LAT_ACC_NOISE_MPS2),
        torque_nm: td.max(MIN_TORQUE_NOISE_NM),
        yaw_rate_radps: yr.max(MIN_YAW_RATE_NOISE_RADPS),
        estimated: true,
    }
}
