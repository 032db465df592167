//! Synthetic ordinary drives: closed-loop double lane changes (the data-set runs of
//! [`super::generate`], measured as there) stitched together with straights, speed ramps, a stop and
//! a slow turn, and the truth of where each manoeuvre starts and ends. [`DriveConfig::corners`] is
//! a drive of braked corners (braking into the turn, accelerating out of it) for the
//! longitudinal load transfer.
//!
//! The pieces between the lane changes are driven by a prescribed steering angle and speed through
//! the same true model (open-loop replay, docs/MODEL.md §5.3), so a hidden effect is in every piece;
//! where the angle is zero the car goes straight and its outputs are the model's straight-ahead
//! readings (also at a standstill, where the model itself cannot run).

use serde::Serialize;

use super::{generate, measure, run_rng, NoiseModel, SynthConfig, LOGGER_DT};
use crate::data::schema::{META_CAR, META_CONE_OFFSET_M, META_SYNTHETIC};
use crate::data::Recording;
use crate::model::{Model, Params};
use crate::sim::{self, Course, ReplayInput, SimConfig};
use crate::stats::Rng;

/// One stretch of a drive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub enum Piece {
    /// The paper's double lane change (a = the drive's cone offset) at a constant speed.
    LaneChanges {
        speed_kmh: f64,
        cone_distance_m: f64,
    },
    Straight {
        speed_kmh: f64,
        seconds: f64,
    },
    /// Straight, the speed changing linearly.
    Ramp {
        from_kmh: f64,
        to_kmh: f64,
        seconds: f64,
    },
    Stop {
        seconds: f64,
    },
    /// A slow turn (a junction): the angle eases to `angle_deg` over 2 s, holds, eases back.
    Turn {
        speed_kmh: f64,
        angle_deg: f64,
        seconds: f64,
    },
    /// A braked corner: over `brake_s` the speed falls linearly from `entry_kmh` to `apex_kmh`
    /// while the angle eases (half a cosine) to `angle_deg`; both hold for `hold_s`; over `exit_s`
    /// the speed rises linearly back to `entry_kmh` while the angle eases back to 0; then 1.5 s
    /// straight at that speed while the car settles.
    Corner {
        entry_kmh: f64,
        apex_kmh: f64,
        angle_deg: f64,
        brake_s: f64,
        hold_s: f64,
        exit_s: f64,
    },
}

/// A drive to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveConfig {
    pub params: Params,
    pub car: String,
    pub pieces: Vec<Piece>,
    pub noise: NoiseModel,
    pub seed: u64,
    pub cone_offset_m: f64,
}

impl DriveConfig {
    /// About four minutes: eight double lane changes at 20-50 km/h (b = 35 and 55 m) with
    /// straights and speed ramps between them, a stop and a slow turn at 8 km/h. Realistic noise
    /// with the speed spread off (the ramps set each manoeuvre's speed).
    pub fn standard(params: Params, car: &str) -> Self {
        use Piece::*;
        let lc = |v: f64, b: f64| LaneChanges { speed_kmh: v, cone_distance_m: b };
        let pieces = vec![
            Straight { speed_kmh: 20.0, seconds: 4.0 },
            lc(20.0, 35.0),
            Straight { speed_kmh: 20.0, seconds: 3.0 },
            lc(20.0, 55.0),
            Ramp { from_kmh: 20.0, to_kmh: 30.0, seconds: 6.0 },
            lc(30.0, 35.0),
            Straight { speed_kmh: 30.0, seconds: 3.0 },
            lc(30.0, 55.0),
            Ramp { from_kmh: 30.0, to_kmh: 0.0, seconds: 6.0 },
            Stop { seconds: 8.0 },
            Ramp { from_kmh: 0.0, to_kmh: 8.0, seconds: 3.0 },
            Turn { speed_kmh: 8.0, angle_deg: 200.0, seconds: 12.0 },
            Ramp { from_kmh: 8.0, to_kmh: 40.0, seconds: 10.0 },
            lc(40.0, 35.0),
            Straight { speed_kmh: 40.0, seconds: 3.0 },
            lc(40.0, 55.0),
            Ramp { from_kmh: 40.0, to_kmh: 50.0, seconds: 5.0 },
            lc(50.0, 35.0),
            Straight { speed_kmh: 50.0, seconds: 3.0 },
            lc(50.0, 55.0),
            Straight { speed_kmh: 50.0, seconds: 4.0 },
        ];
        DriveConfig {
            params,
            car: car.to_string(),
            pieces,
            noise: NoiseModel { speed_spread: 0.0, ..NoiseModel::realistic() },
            seed: 1,
            cone_offset_m: 3.0,
        }
    }
}

impl DriveConfig {
    /// About a minute of braked corners, left and right: braking at 0.35-0.6 g from 55-80 km/h
    /// into turns of up to 0.5 g, accelerating out at 0.2-0.3 g, with straights between them.
    /// Realistic noise (the speed from the 10 Hz GPS), speed spread off.
    pub fn corners(params: Params, car: &str) -> Self {
        use Piece::*;
        let corner = |entry: f64, apex: f64, angle: f64, brake: f64, exit: f64| Corner {
            entry_kmh: entry,
            apex_kmh: apex,
            angle_deg: angle,
            brake_s: brake,
            hold_s: 1.0,
            exit_s: exit,
        };
        let pieces = vec![
            Straight { speed_kmh: 60.0, seconds: 2.0 },
            corner(60.0, 35.0, 60.0, 1.6, 3.0),
            Straight { speed_kmh: 60.0, seconds: 1.5 },
            corner(60.0, 35.0, -60.0, 1.3, 3.0),
            Ramp { from_kmh: 60.0, to_kmh: 70.0, seconds: 2.0 },
            corner(70.0, 40.0, 50.0, 2.2, 4.0),
            Straight { speed_kmh: 70.0, seconds: 1.5 },
            corner(70.0, 40.0, -50.0, 1.8, 3.5),
            Ramp { from_kmh: 70.0, to_kmh: 55.0, seconds: 2.0 },
            corner(55.0, 30.0, 80.0, 1.8, 3.0),
            Straight { speed_kmh: 55.0, seconds: 1.5 },
            corner(55.0, 30.0, -80.0, 1.2, 2.5),
            Ramp { from_kmh: 55.0, to_kmh: 80.0, seconds: 3.0 },
            corner(80.0, 50.0, 35.0, 2.4, 4.5),
            Straight { speed_kmh: 80.0, seconds: 1.5 },
            corner(80.0, 50.0, -35.0, 2.0, 4.0),
            Straight { speed_kmh: 80.0, seconds: 2.0 },
        ];
        DriveConfig {
            params,
            car: car.to_string(),
            pieces,
            noise: NoiseModel { speed_spread: 0.0, ..NoiseModel::realistic() },
            seed: 1,
            cone_offset_m: 3.0,
        }
    }
}

/// Where a manoeuvre of the drive truly is: the first and last sample where the noise-free,
/// remnant-free steering angle exceeds 10 % of its peak.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TruthEvent {
    pub kind: &'static str,
    pub start_s: f64,
    pub end_s: f64,
    pub speed_kmh: f64,
    pub cone_distance_m: Option<f64>,
    /// Index into [`Drive::runs`] for the lane changes.
    pub run: Option<usize>,
}

/// A generated drive.
#[derive(Clone, Debug, PartialEq)]
pub struct Drive {
    pub recording: Recording,
    pub truth: Vec<TruthEvent>,
    /// The double lane changes as the separate files a test track would give (the very samples
    /// stitched into the drive, own clock from 0, metric window set).
    pub runs: Vec<Recording>,
}

/// Start of each lane-change recording on the course, m (the first 20 m of the run-up are cut).
const RUN_START_X_M: f64 = 20.0;
/// Truth threshold: fraction of the peak steering angle.
const TRUTH_FRACTION: f64 = 0.1;
/// Duration of the turn's ease in and out, s.
const TURN_EASE_S: f64 = 2.0;

/// Generate a drive.
pub fn generate_drive(cfg: &DriveConfig) -> Result<Drive, String> {
    let model = Model::new(&cfg.params).map_err(|e| e.to_string())?;
    let straight = straight_outputs(&model)?;
    let mut drive = Recording::new(format!("{}-drive", cfg.car));
    drive.lat_acc_mps2 = Some(Vec::new());
    drive.steer_torque_nm = Some(Vec::new());
    drive.yaw_rate_radps = Some(Vec::new());
    let mut truth = Vec::new();
    let mut runs = Vec::new();
    for (i, piece) in cfg.pieces.iter().enumerate() {
        let t0 = drive.len() as f64 * LOGGER_DT;
        let mut rng = run_rng(cfg.seed ^ 0x5EED_D21E, i);
        let part = match *piece {
            Piece::LaneChanges { speed_kmh, cone_distance_m } => {
                let mut sc = SynthConfig::new(cfg.params, &cfg.car);
                sc.speeds_kmh = vec![speed_kmh];
                sc.cone_distances_m = vec![cone_distance_m];
                sc.cone_offset_m = cfg.cone_offset_m;
                sc.noise = NoiseModel { speed_spread: 0.0, ..cfg.noise };
                sc.seed = cfg.seed.wrapping_add(i as u64);
                sc.start_x_m = RUN_START_X_M;
                let mut run = generate(&sc)?.remove(0);
                run.extra.clear();
                run.source = format!("{}_b{}_v{}.csv", cfg.car, cone_distance_m, speed_kmh);
                let (a, b) = lane_change_truth(&cfg.params, &Course::new(cfg.cone_offset_m, cone_distance_m), speed_kmh)?;
                truth.push(TruthEvent {
                    kind: "double_lane_change",
                    start_s: t0 + a,
                    end_s: t0 + b,
                    speed_kmh,
                    cone_distance_m: Some(cone_distance_m),
                    run: Some(runs.len()),
                });
                runs.push(run.clone());
                run
            }
            Piece::Straight { speed_kmh, seconds } => {
                prescribed(&model, &straight, &cfg.noise, &mut rng, &[speed_kmh / 3.6; 2], seconds, 0.0)?
            }
            Piece::Ramp { from_kmh, to_kmh, seconds } => {
                prescribed(&model, &straight, &cfg.noise, &mut rng, &[from_kmh / 3.6, to_kmh / 3.6], seconds, 0.0)?
            }
            Piece::Stop { seconds } => prescribed(&model, &straight, &cfg.noise, &mut rng, &[0.0; 2], seconds, 0.0)?,
            Piece::Turn { speed_kmh, angle_deg, seconds } => {
                let part = prescribed(&model, &straight, &cfg.noise, &mut rng, &[speed_kmh / 3.6; 2], seconds, angle_deg.to_radians())?;
                // The eased angle exceeds 10 % of its peak from ease^-1(0.1) after the start.
                let lead = TURN_EASE_S * (1.0 - 2.0 * TRUTH_FRACTION).acos() / std::f64::consts::PI;
                truth.push(TruthEvent {
                    kind: "steady_turn",
                    start_s: t0 + lead,
                    end_s: t0 + seconds - lead,
                    speed_kmh,
                    cone_distance_m: None,
                    run: None,
                });
                part
            }
            Piece::Corner { entry_kmh, apex_kmh, angle_deg, brake_s, hold_s, exit_s } => {
                let (v, angle) = corner_profile(entry_kmh / 3.6, apex_kmh / 3.6, angle_deg.to_radians(), [brake_s, hold_s, exit_s]);
                if v.iter().any(|&x| x < 1.0) {
                    return Err("a corner piece needs a speed of at least 3.6 km/h (the model is singular at a standstill)".into());
                }
                truth.push(TruthEvent {
                    kind: "braked_corner",
                    start_s: t0,
                    end_s: t0 + brake_s + hold_s + exit_s,
                    speed_kmh: apex_kmh,
                    cone_distance_m: None,
                    run: None,
                });
                replayed(&model, &straight, &cfg.noise, &mut rng, v, &angle)?
            }
        };
        append(&mut drive, &part);
    }
    for (k, t) in drive.time_s.iter_mut().enumerate() {
        *t = (k as f64 * LOGGER_DT * 1e6).round() / 1e6;
    }
    drive.set_meta(META_CAR, &cfg.car);
    drive.set_meta(META_CONE_OFFSET_M, cfg.cone_offset_m);
    drive.set_meta(META_SYNTHETIC, "true");
    drive.set_meta("synthetic_seed", cfg.seed);
    drive
        .set_meta("synthetic_note", "an ordinary drive stitched by steertune (double lane changes, straights, ramps, a stop, a slow turn)");
    drive.validate().map_err(|e| e.to_string())?;
    Ok(Drive { recording: drive, truth, runs })
}

/// Start and end (s, in the recording's clock from `RUN_START_X_M`) of the noise-free run's steering.
fn lane_change_truth(params: &Params, course: &Course, speed_kmh: f64) -> Result<(f64, f64), String> {
    let run = sim::simulate_course(params, course, speed_kmh / 3.6, &SimConfig::default()).map_err(|e| e.to_string())?;
    let crop = run.x.iter().position(|&x| x >= RUN_START_X_M).unwrap_or(0);
    let off = Model::new(params).map_err(|e| e.to_string())?.angle_offset();
    let dev: Vec<f64> = run.theta.iter().map(|a| (a - off).abs()).collect();
    let peak = dev.iter().copied().fold(0.0, f64::max);
    let first = dev.iter().position(|&d| d > TRUTH_FRACTION * peak).unwrap_or(0);
    let last = dev.iter().rposition(|&d| d > TRUTH_FRACTION * peak).unwrap_or(0);
    let tc = run.t[crop];
    Ok((run.t[first] - tc, run.t[last] - tc))
}

/// (lateral acceleration, torque, yaw rate, measured angle) the true model reads going straight.
fn straight_outputs(model: &Model) -> Result<[f64; 4], String> {
    let mut r = Recording::new("straight");
    r.time_s = (0..200).map(|k| k as f64 * LOGGER_DT).collect();
    r.speed_mps = vec![10.0; 200];
    r.steer_angle_rad = vec![model.angle_offset(); 200];
    r.lat_acc_mps2 = Some(vec![0.0; 200]);
    let input = ReplayInput::from_recording(&r, 0.0).map_err(|e| e.to_string())?;
    let out = sim::replay(model, &input).map_err(|e| e.to_string())?;
    Ok([out.lat_acc[199], out.torque[199], out.yaw_rate[199], model.angle_offset()])
}

/// A straight (peak_angle 0) or a turn over `seconds`, speed linear between `speeds`, measured.
fn prescribed(
    model: &Model,
    straight: &[f64; 4],
    noise: &NoiseModel,
    rng: &mut Rng,
    speeds: &[f64; 2],
    seconds: f64,
    peak_angle: f64,
) -> Result<Recording, String> {
    let n = ((seconds / LOGGER_DT).round() as usize).max(2);
    let v: Vec<f64> = (0..n).map(|k| speeds[0] + (speeds[1] - speeds[0]) * k as f64 / (n - 1) as f64).collect();
    if peak_angle == 0.0 {
        let mut r = Recording::new("piece");
        r.time_s = (0..n).map(|k| k as f64 * LOGGER_DT).collect();
        r.steer_angle_rad = vec![straight[3]; n];
        r.speed_mps = v.clone();
        r.lat_acc_mps2 = Some(vec![straight[0]; n]);
        r.steer_torque_nm = Some(vec![straight[1]; n]);
        r.yaw_rate_radps = Some(vec![straight[2]; n]);
        measure(&mut r, noise, rng, &v);
        Ok(r)
    } else {
        if v.iter().any(|&x| x < 1.0) {
            return Err("a turn piece needs a speed of at least 3.6 km/h (the model is singular at a standstill)".into());
        }
        let ease = |t: f64| 0.5 * (1.0 - (std::f64::consts::PI * (t / TURN_EASE_S).clamp(0.0, 1.0)).cos());
        let angle: Vec<f64> = (0..n).map(|k| k as f64 * LOGGER_DT).map(|t| peak_angle * ease(t).min(ease(seconds - t))).collect();
        replayed(model, straight, noise, rng, v, &angle)
    }
}

/// The true model replayed (open loop, exact inputs) with the true angle `angle` and speed `v` at
/// the logger's rate, then measured.
fn replayed(
    model: &Model,
    straight: &[f64; 4],
    noise: &NoiseModel,
    rng: &mut Rng,
    v: Vec<f64>,
    angle: &[f64],
) -> Result<Recording, String> {
    let n = v.len();
    let mut r = Recording::new("piece");
    r.time_s = (0..n).map(|k| k as f64 * LOGGER_DT).collect();
    r.steer_angle_rad = angle.iter().map(|a| a + straight[3]).collect();
    r.speed_mps = v.clone();
    r.lat_acc_mps2 = Some(vec![0.0; n]);
    let input = ReplayInput::from_recording(&r, 0.0).map_err(|e| e.to_string())?;
    let out = sim::replay(model, &input).map_err(|e| e.to_string())?;
    r.lat_acc_mps2 = Some(out.lat_acc);
    r.steer_torque_nm = Some(out.torque);
    r.yaw_rate_radps = Some(out.yaw_rate);
    measure(&mut r, noise, rng, &v);
    Ok(r)
}

/// Straight driving at the entry speed a corner piece ends with, s: each piece is replayed from
/// the straight-ahead state, so the car must have settled (the yaw and rack transients decayed) when
/// the next one starts, or the drive would hold a jump the model cannot follow.
const CORNER_SETTLE_S: f64 = 1.5;

/// Speed (m/s) and true angle (rad) of a braked corner at the logger's rate (see [`Piece::Corner`]),
/// with [`CORNER_SETTLE_S`] of straight driving after it.
fn corner_profile(entry: f64, apex: f64, peak_angle: f64, [brake, hold, exit]: [f64; 3]) -> (Vec<f64>, Vec<f64>) {
    let total = brake + hold + exit + CORNER_SETTLE_S;
    let n = ((total / LOGGER_DT).round() as usize).max(2);
    let ease = |f: f64| 0.5 * (1.0 - (std::f64::consts::PI * f.clamp(0.0, 1.0)).cos());
    let (mut v, mut a) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..n {
        let t = k as f64 * LOGGER_DT;
        let (speed, f) = if t < brake {
            (entry + (apex - entry) * t / brake, ease(t / brake))
        } else if t < brake + hold {
            (apex, 1.0)
        } else {
            let s = ((t - brake - hold) / exit).min(1.0);
            (apex + (entry - apex) * s, 1.0 - ease(s))
        };
        v.push(speed);
        a.push(peak_angle * f);
    }
    (v, a)
}

fn append(drive: &mut Recording, part: &Recording) {
    drive.time_s.extend_from_slice(&part.time_s);
    drive.speed_mps.extend_from_slice(&part.speed_mps);
    drive.steer_angle_rad.extend_from_slice(&part.steer_angle_rad);
    let n = part.len();
    if let Some(ay) = drive.lat_acc_mps2.as_mut() {
        ay.extend(part.lat_acc_mps2.clone().unwrap_or_else(|| vec![0.0; n]));
    }
    if let Some(td) = drive.steer_torque_nm.as_mut() {
        td.extend(part.steer_torque_nm.clone().unwrap_or_else(|| vec![0.0; n]));
    }
    if let Some(y) = drive.yaw_rate_radps.as_mut() {
        y.extend(part.yaw_rate_radps.clone().unwrap_or_else(|| vec![0.0; n]));
    }
}

/// The drive repeated until it lasts at least `seconds` (for the benchmark: one hour of driving).
pub fn repeat_to(rec: &Recording, seconds: f64) -> Recording {
    let mut out = Recording::new(format!("{} (repeated)", rec.source));
    out.metadata = rec.metadata.clone();
    out.lat_acc_mps2 = rec.lat_acc_mps2.as_ref().map(|_| Vec::new());
    out.steer_torque_nm = rec.steer_torque_nm.as_ref().map(|_| Vec::new());
    out.yaw_rate_radps = rec.yaw_rate_radps.as_ref().map(|_| Vec::new());
    let dt = crate::signal::median_step(&rec.time_s).unwrap_or(LOGGER_DT);
    let span = rec.time_s[rec.len() - 1] - rec.time_s[0] + dt;
    let mut k = 0;
    while out.time_s.last().is_none_or(|&t| t < seconds) {
        let off = k as f64 * span;
        let mut part = rec.clone();
        part.time_s.iter_mut().for_each(|t| *t += off - rec.time_s[0]);
        append(&mut out, &part);
        k += 1;
    }
    out
}
