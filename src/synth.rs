//! Synthetic recordings with hidden effects: the test data of the diagnosis (MODEL.md §21).
//!
//! A "true" car (a preset plus any effects of MODEL.md §12) drives the closed-loop double lane change
//! of MODEL.md §6-7 with a human steering remnant, and the run is "measured" the way a real logger would
//! measure it:
//! - steering angle quantised to 0.5 deg (after the angle sensor's zero offset, since the encoder
//!   reads the offset angle);
//! - torque with white noise of 0.05 Nm and lateral acceleration with 0.01 g;
//! - speed from a 10 Hz GPS: a noisy sample every 0.1 s, held by the 100 Hz logger;
//! - yaw rate with white gyro noise of 0.1 deg/s;
//! - a band-limited remnant added to the driver's command (real drivers make small corrections the
//!   preview driver does not), and a mean speed a little off the nominal test speed.
//!
//! `NoiseModel::none()` switches every artefact off (exact angle, exact nominal speed, no remnant).
//! Everything is deterministic for a seed: a splitmix64 generator per run, seeded from the seed and
//! the run's index, so runs can be generated in parallel and in any order.
//!
//! One canonical recording per run (`# synthetic: true`) plus `TRUTH.json` (the true preset with its
//! effects, the noise settings and the seed) make a data set; see [`write_dataset`].

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;
use serde_json::{json, Value};

use crate::data::schema::{META_SYNTHETIC, META_TEST_SPEED_KMH, META_TORQUE_SENSOR, META_WINDOW_END_S, META_WINDOW_START_S};
use crate::data::{self, Recording};
use crate::model::{Model, Params, TorqueSensor, EFFECTS};
use crate::preset::Preset;
use crate::signal::butterworth;
use crate::sim::replay::{replay_with_step, ReplayInput};
use crate::sim::{simulate_course_with_remnant, Course, SimConfig};
use crate::stats::Rng;

pub mod assisted;
pub mod drive;
pub mod limit;
pub mod road;

/// Sample period of the closed-loop runs and of the synthetic logger, s (MODEL.md §7: 10 ms decisions).
const LOGGER_DT: f64 = 0.01;

/// The remnant fades in over this time, s.
const REMNANT_FADE_IN_S: f64 = 2.0;

/// Name of the truth file written beside the recordings.
pub const TRUTH_FILE: &str = "TRUTH.json";

/// The measurement artefacts of a synthetic logger. Every field at 0 switches that artefact off.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct NoiseModel {
    /// Steering angle encoder resolution, deg (0: exact).
    pub angle_resolution_deg: f64,
    /// Standard deviation of the torque sensor's white noise, Nm.
    pub torque_std_nm: f64,
    /// Standard deviation of the accelerometer's white noise, g.
    pub lat_acc_std_g: f64,
    /// Standard deviation of the gyro's white noise, deg/s.
    pub yaw_rate_std_dps: f64,
    /// GPS update rate, Hz (0: speed sampled at the logger rate, exactly).
    pub gps_rate_hz: f64,
    /// Standard deviation of one GPS speed sample, km/h.
    pub gps_speed_std_kmh: f64,
    /// RMS of the driver's steering remnant at the steering wheel command, deg.
    pub remnant_rms_deg: f64,
    /// Bandwidth of the remnant (zero-phase second-order low-pass of white noise), Hz.
    pub remnant_bandwidth_hz: f64,
    /// The mean speed of each run is the nominal test speed times (1 + u spread), u uniform in
    /// [-1, 1]: drivers do not hit the nominal speed exactly.
    pub speed_spread: f64,
}

impl NoiseModel {
    /// What the issue asks for: 0.5 deg encoder, 0.05 Nm, 0.01 g, 10 Hz GPS, a little remnant.
    pub fn realistic() -> Self {
        NoiseModel {
            angle_resolution_deg: 0.5,
            torque_std_nm: 0.05,
            lat_acc_std_g: 0.01,
            yaw_rate_std_dps: 0.1,
            gps_rate_hz: 10.0,
            gps_speed_std_kmh: 0.1,
            remnant_rms_deg: 1.0,
            remnant_bandwidth_hz: 2.0,
            speed_spread: 0.03,
        }
    }

    /// No artefact at all: the recordings are the simulation sampled at 100 Hz.
    pub fn none() -> Self {
        NoiseModel {
            angle_resolution_deg: 0.0,
            torque_std_nm: 0.0,
            lat_acc_std_g: 0.0,
            yaw_rate_std_dps: 0.0,
            gps_rate_hz: 0.0,
            gps_speed_std_kmh: 0.0,
            remnant_rms_deg: 0.0,
            remnant_bandwidth_hz: 2.0,
            speed_spread: 0.0,
        }
    }

    /// `realistic` or `none` (the CLI's `--noise`).
    pub fn by_name(name: &str) -> Result<Self, String> {
        match name.trim() {
            "realistic" => Ok(Self::realistic()),
            "none" => Ok(Self::none()),
            other => Err(format!("--noise {other}: expected 'realistic' or 'none'")),
        }
    }

    fn validate(&self) -> Result<(), String> {
        let fields = [
            ("angle_resolution_deg", self.angle_resolution_deg),
            ("torque_std_nm", self.torque_std_nm),
            ("lat_acc_std_g", self.lat_acc_std_g),
            ("yaw_rate_std_dps", self.yaw_rate_std_dps),
            ("gps_rate_hz", self.gps_rate_hz),
            ("gps_speed_std_kmh", self.gps_speed_std_kmh),
            ("remnant_rms_deg", self.remnant_rms_deg),
            ("remnant_bandwidth_hz", self.remnant_bandwidth_hz),
            ("speed_spread", self.speed_spread),
        ];
        for (name, v) in fields {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("noise setting {name} = {v} must be a finite number >= 0"));
            }
        }
        if self.speed_spread >= 0.5 {
            return Err(format!("noise setting speed_spread = {} must be below 0.5", self.speed_spread));
        }
        if self.gps_rate_hz > 1.0 / LOGGER_DT {
            return Err(format!("noise setting gps_rate_hz = {} cannot exceed the logger's 100 Hz", self.gps_rate_hz));
        }
        if self.remnant_rms_deg > 0.0 && !(self.remnant_bandwidth_hz > 0.0 && self.remnant_bandwidth_hz < 0.5 / LOGGER_DT) {
            return Err(format!("noise setting remnant_bandwidth_hz = {} must be in (0, 50) Hz", self.remnant_bandwidth_hz));
        }
        Ok(())
    }
}

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthConfig {
    /// The true car: preset parameters with the hidden effects switched on.
    pub params: Params,
    /// Name written as the recordings' `car` and into TRUTH.json.
    pub car: String,
    /// Nominal test speeds, km/h.
    pub speeds_kmh: Vec<f64>,
    /// Cone distances b, m.
    pub cone_distances_m: Vec<f64>,
    /// Cone offset a, m (MODEL.md §6: 3 m).
    pub cone_offset_m: f64,
    pub seed: u64,
    pub noise: NoiseModel,
    /// The recording starts where the car passes this X (m); 0 keeps the whole course. Shorter
    /// recordings make tests faster; the first 40 m are straight driving.
    pub start_x_m: f64,
    pub sim: SimConfig,
    /// Where the recorded torque is measured: a measurement wheel (the paper's: the driver's
    /// torque of the closed loop) or the EPS's torsion bar (Ts, as a car's bus carries it).
    pub torque_sensor: TorqueSensor,
}

impl SynthConfig {
    /// The defaults: 20-50 km/h, b = 35 and 55 m, realistic noise, seed 1.
    pub fn new(params: Params, car: &str) -> Self {
        SynthConfig {
            params,
            car: car.to_string(),
            speeds_kmh: vec![20.0, 30.0, 40.0, 50.0],
            cone_distances_m: vec![35.0, 55.0],
            cone_offset_m: 3.0,
            seed: 1,
            noise: NoiseModel::realistic(),
            start_x_m: 0.0,
            sim: SimConfig::default(),
            torque_sensor: TorqueSensor::Wheel,
        }
    }

    /// The runs in generation order (cone distance major, then speed), with their file names.
    pub fn runs(&self) -> Vec<RunSpec> {
        let mut out = Vec::new();
        for &b in &self.cone_distances_m {
            for &v in &self.speeds_kmh {
                let index = out.len();
                out.push(RunSpec {
                    index,
                    speed_kmh: v,
                    cone_distance_m: b,
                    file_name: format!("synth_b{}_v{}.csv", fmt_num(b), fmt_num(v)),
                });
            }
        }
        out
    }

    fn validate(&self) -> Result<(), String> {
        self.params.validate().map_err(|e| format!("the true parameter set is invalid: {e}"))?;
        self.noise.validate()?;
        if self.speeds_kmh.is_empty() || self.cone_distances_m.is_empty() {
            return Err("give at least one speed and one cone distance".into());
        }
        for &v in &self.speeds_kmh {
            if !(v.is_finite() && (5.0..=200.0).contains(&v)) {
                return Err(format!("test speed {v} km/h must be between 5 and 200 km/h"));
            }
        }
        for &b in &self.cone_distances_m {
            Course::new(self.cone_offset_m, b).validate()?;
        }
        if !(self.start_x_m.is_finite() && self.start_x_m >= 0.0 && self.start_x_m < crate::sim::course::FIRST_CONE_X) {
            return Err(format!(
                "start_x_m = {} must be in [0, {}) m, before the first cone",
                self.start_x_m,
                crate::sim::course::FIRST_CONE_X
            ));
        }
        Ok(())
    }
}

/// One run of a data set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSpec {
    pub index: usize,
    pub speed_kmh: f64,
    pub cone_distance_m: f64,
    pub file_name: String,
}

/// `35` rather than `35.0`, `22.5` as `22.5`: for file names.
fn fmt_num(v: f64) -> String {
    if v.fract() == 0.0 {
        format!("{}", v as i64)
    } else {
        format!("{v}").replace('.', "p")
    }
}

/// Per-run generator: independent of the other runs and of the order they are generated in.
fn run_rng(seed: u64, index: usize) -> Rng {
    let mut mix = Rng::new(seed ^ 0xD1B5_4A32_D192_ED03u64.wrapping_mul(index as u64 + 1));
    Rng::new(mix.next_u64())
}

/// Generate every run of the configuration (in the order of [`SynthConfig::runs`]).
pub fn generate(cfg: &SynthConfig) -> Result<Vec<Recording>, String> {
    cfg.validate()?;
    cfg.runs().par_iter().map(|spec| generate_run(cfg, spec)).collect()
}

fn generate_run(cfg: &SynthConfig, spec: &RunSpec) -> Result<Recording, String> {
    let ctx = |e: String| format!("synthetic run at {} km/h, b = {} m: {e}", spec.speed_kmh, spec.cone_distance_m);
    let nz = &cfg.noise;
    let mut rng = run_rng(cfg.seed, spec.index);
    let speed = spec.speed_kmh / 3.6 * (1.0 + nz.speed_spread * (2.0 * rng.uniform() - 1.0));
    let course = Course::new(cfg.cone_offset_m, spec.cone_distance_m);

    // The remnant: white noise through a zero-phase low-pass, scaled to the requested RMS; one value
    // per 10 ms driver decision, long enough for the slowest possible run.
    let n_max = ((2.0 * course.end_x() / speed + 10.0) / LOGGER_DT) as usize + 2;
    let remnant = if nz.remnant_rms_deg > 0.0 {
        // Padding on both sides keeps the filter's edge transient (which starts at the raw white
        // value, five times the filtered RMS) out of the run; a fade-in over the first seconds keeps
        // the start a steady straight run, as the replay's initial state (MODEL.md §5) assumes.
        let pad = 500;
        let white: Vec<f64> = (0..n_max + 2 * pad).map(|_| rng.normal()).collect();
        let filtered = butterworth::lowpass_zero_phase(&white, 1.0 / LOGGER_DT, nz.remnant_bandwidth_hz).map_err(|e| ctx(e.to_string()))?;
        let mut r = filtered[pad..pad + n_max].to_vec();
        let rms = (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt();
        let k = nz.remnant_rms_deg.to_radians() / rms.max(1e-300);
        // The remnant starts where the recording starts (the car reaches start_x on the straight at
        // about start_x / speed), so every recording begins in the steady state the replay assumes.
        let first = (cfg.start_x_m / speed / LOGGER_DT) as usize;
        let fade = (REMNANT_FADE_IN_S / LOGGER_DT) as usize;
        for (i, v) in r.iter_mut().enumerate() {
            let j = i.saturating_sub(first) as f64;
            let w = if i < first {
                0.0
            } else if j < fade as f64 {
                0.5 * (1.0 - (std::f64::consts::PI * j / fade as f64).cos())
            } else {
                1.0
            };
            *v *= k * w;
        }
        r
    } else {
        Vec::new()
    };

    // (Steering-wheel inertia is in the run: the closed loop adds Js times the sampled angle's
    // second difference, what a logger's torque sensor reads.)
    let run = simulate_course_with_remnant(&cfg.params, &course, speed, &cfg.sim, &remnant).map_err(|e| ctx(e.to_string()))?;
    let mut rec = run.to_recording(&cfg.car);
    if cfg.torque_sensor == TorqueSensor::TorsionBar {
        // The bar's torque along the driven path: the true model replayed at the driver's angle
        // (before the sensors' noise), read at the torsion bar.
        rec.set_meta(META_TORQUE_SENSOR, TorqueSensor::TorsionBar.name());
        let input = ReplayInput::from_recording(&rec, 0.0).map_err(|e| ctx(e.to_string()))?;
        let model = Model::new(&cfg.params).map_err(|e| ctx(e.to_string()))?;
        rec.steer_torque_nm = Some(replay_with_step(&model, &input, 5e-4).map_err(|e| ctx(e.to_string()))?.torque);
    }

    // Crop the lead-in.
    if cfg.start_x_m > 0.0 {
        let first = run.x.iter().position(|&x| x >= cfg.start_x_m).unwrap_or(0);
        crop_front(&mut rec, first);
    }
    let n = rec.len();
    let t0 = rec.time_s.first().copied().unwrap_or(0.0);
    for t in rec.time_s.iter_mut() {
        // Restart the clock at 0 and round away the float noise of k * dt.
        *t = ((*t - t0) / LOGGER_DT).round() * LOGGER_DT;
    }

    measure(&mut rec, nz, &mut rng, &vec![speed; n]);

    rec.source = spec.file_name.clone();
    rec.set_meta(META_TEST_SPEED_KMH, spec.speed_kmh);
    rec.set_meta(META_SYNTHETIC, "true");
    rec.set_meta("synthetic_seed", cfg.seed);
    rec.set_meta("synthetic_truth", TRUTH_FILE);
    rec.set_meta("synthetic_note", format!("generated by steertune synth; the hidden effects are listed in {TRUTH_FILE}"));
    if let Some((w0, w1)) = rec.metric_window() {
        // The window was stored in the simulation's clock; shift it with the crop.
        rec.set_meta(META_WINDOW_START_S, round6((w0 - t0).max(0.0)));
        rec.set_meta(META_WINDOW_END_S, round6(w1 - t0));
    }
    rec.validate().map_err(|e| ctx(e.to_string()))?;
    Ok(rec)
}

/// What the synthetic logger records of a true run (angle, torque, lateral acceleration, yaw rate
/// exact in `rec`; `true_speed_mps` per sample): quantised angle, sensor noise, a held GPS speed.
pub(crate) fn measure(rec: &mut Recording, nz: &NoiseModel, rng: &mut Rng, true_speed_mps: &[f64]) {
    let n = rec.len();
    let q = nz.angle_resolution_deg.to_radians();
    if q > 0.0 {
        rec.steer_angle_rad.iter_mut().for_each(|a| *a = (*a / q).round() * q);
    }
    if let Some(td) = rec.steer_torque_nm.as_mut() {
        td.iter_mut().for_each(|v| *v += nz.torque_std_nm * rng.normal());
    }
    let ay_std = nz.lat_acc_std_g * crate::model::G;
    rec.lat_acc_mps2.iter_mut().flatten().for_each(|v| *v += ay_std * rng.normal());
    if let Some(r) = rec.yaw_rate_radps.as_mut() {
        let s = nz.yaw_rate_std_dps.to_radians();
        r.iter_mut().for_each(|v| *v += s * rng.normal());
    }
    rec.speed_mps = if nz.gps_rate_hz > 0.0 {
        let hold = (1.0 / (nz.gps_rate_hz * LOGGER_DT)).round().max(1.0) as usize;
        let mut v = Vec::with_capacity(n);
        let mut last = true_speed_mps.first().copied().unwrap_or(0.0);
        for (k, &vt) in true_speed_mps.iter().enumerate().take(n) {
            if k % hold == 0 {
                // A GPS reads a speed magnitude: never below zero at a standstill.
                last = (vt + nz.gps_speed_std_kmh / 3.6 * rng.normal()).max(0.0);
            }
            v.push(last);
        }
        v
    } else {
        true_speed_mps[..n].to_vec()
    };
}

fn round6(v: f64) -> f64 {
    (v * 1e6).round() / 1e6
}

fn crop_front(rec: &mut Recording, first: usize) {
    if first == 0 {
        return;
    }
    let cut = |v: &mut Vec<f64>| {
        v.drain(..first.min(v.len()));
    };
    cut(&mut rec.time_s);
    cut(&mut rec.speed_mps);
    cut(&mut rec.steer_angle_rad);
    if let Some(v) = rec.lat_acc_mps2.as_mut() {
        cut(v);
    }
    if let Some(v) = rec.steer_torque_nm.as_mut() {
        cut(v);
    }
    if let Some(v) = rec.yaw_rate_radps.as_mut() {
        cut(v);
    }
    for (_, v) in rec.extra.iter_mut() {
        cut(v);
    }
}

/// The content of TRUTH.json: the true car, its hidden effects, the noise settings and the seed.
pub fn truth_json(cfg: &SynthConfig, base_preset: &str, recordings: &[Recording]) -> Value {
    let preset = Preset::new(&cfg.car, "true parameters of a synthetic data set", cfg.params);
    let effects: serde_json::Map<String, Value> = EFFECTS
        .iter()
        .filter(|e| e.is_on(&cfg.params))
        .map(|e| (e.name.to_string(), Value::Object(e.params.iter().map(|&p| (p.name().to_string(), json!(cfg.params[p]))).collect())))
        .collect();
    let runs: Vec<Value> = cfg
        .runs()
        .iter()
        .zip(recordings)
        .map(|(s, r)| {
            let mean = r.speed_mps.iter().sum::<f64>() / r.len().max(1) as f64 * 3.6;
            json!({"file": s.file_name, "test_speed_kmh": s.speed_kmh, "cone_distance_m": s.cone_distance_m, "mean_speed_kmh": mean, "samples": r.len()})
        })
        .collect();
    json!({
        "format": "steertune-synthetic-truth",
        "version": 1,
        "base_preset": base_preset,
        "seed": cfg.seed,
        "effects": effects,
        "preset": preset.to_json(),
        "noise": cfg.noise,
        "cone_offset_m": cfg.cone_offset_m,
        "start_x_m": cfg.start_x_m,
        "runs": runs,
    })
}

/// Generate and write a data set: one canonical CSV per run and TRUTH.json, all into `dir`
/// (created if missing). Returns the recording paths in run order.
pub fn write_dataset(cfg: &SynthConfig, base_preset: &str, dir: &Path) -> Result<Vec<PathBuf>, String> {
    let recs = generate(cfg)?;
    // One complete set or nothing: no earlier run's recording stays beside the new truth.
    data::atomic::replace_folder(dir, is_synth_output, |staging| {
        for (spec, rec) in cfg.runs().iter().zip(&recs) {
            data::write_recording(rec, &staging.join(&spec.file_name)).map_err(|e| e.to_string())?;
        }
        let truth = truth_json(cfg, base_preset, &recs);
        let text = serde_json::to_string_pretty(&truth).map_err(|e| format!("{TRUTH_FILE}: cannot serialise: {e}"))? + "\n";
        let tpath = staging.join(TRUTH_FILE);
        data::atomic_write(&tpath, text.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", tpath.display()))
    })?;
    Ok(cfg.runs().iter().map(|spec| dir.join(&spec.file_name)).collect())
}

/// What `synth` writes into its folder: recordings (`.csv`) and a truth file.
pub fn is_synth_output(path: &Path) -> bool {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    name == TRUTH_FILE || name == "DRIVE_TRUTH.json" || name.ends_with(".csv")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_and_determinism() {
        let mut cfg = SynthConfig::new(Params::nominal(), "t");
        cfg.speeds_kmh = vec![40.0];
        cfg.cone_distances_m = vec![35.0];
        cfg.start_x_m = 20.0;
        let a = generate(&cfg).unwrap();
        let b = generate(&cfg).unwrap();
        assert_eq!(a, b);
        let q = 0.5f64.to_radians();
        assert!(a[0].steer_angle_rad.iter().all(|v| ((v / q) - (v / q).round()).abs() < 1e-9));
        assert!(a[0].synthetic());
        cfg.seed = 2;
        assert_ne!(generate(&cfg).unwrap()[0].lat_acc_mps2, a[0].lat_acc_mps2);
    }
}
