//! A drive on which a driver-assistance system steers most of the time, as a car's own EPS log of
//! it reads (MODEL.md §15.8, issue 29): highway curves and straights at 80-100 km/h that the
//! system steers with the driver's hands resting on the wheel, and one override window in which
//! the driver steers through a double lane change. Recorded as a car's bus carries it: the
//! torsion-bar torque in raw counts (no unit), the system's request (`system_steering`, 1 while it
//! steers) and its torque command, the lateral acceleration, the yaw rate and the speed, at
//! 100 Hz, not marked synthetic.
//!
//! The car's motion is the same whoever turns the wheel (the angle is the model's input); only
//! the bar's torque differs. Where the system steers, the EPS motor carries the rack and the bar
//! reads what resting hands put on it: their damping on the wheel's rate and noise
//! ([`HANDS_DAMPING_NMS`], [`HANDS_NOISE_NM`]); where the driver steers it is the model's Ts.

use crate::data::schema::{META_SYNTHETIC, META_TORQUE_SENSOR, SYSTEM_STEERING, SYSTEM_TORQUE};
use crate::data::signal_map::RAW_TORQUE;
use crate::data::Recording;
use crate::model::{Model, Params, TorqueSensor};
use crate::sim::replay::{replay_with_step, ReplayInput};
use crate::stats::Rng;

use super::drive::{generate_drive, DriveConfig, Piece};
use super::NoiseModel;

/// Torque of hands resting on a wheel the system turns: damping on the wheel's rate, N m s/rad.
pub const HANDS_DAMPING_NMS: f64 = 0.05;
/// ... and their noise (a hand's tremor, a thumb's slip), N m.
pub const HANDS_NOISE_NM: f64 = 0.08;

/// The drive, the truth's override window (start, end), s, and the stretches the system steered.
pub struct Assisted {
    pub recording: Recording,
    /// The driver steers here (the double lane change, 1 s of margin each side).
    pub override_s: (f64, f64),
    /// Where the system steered: everything else.
    pub system_s: Vec<(f64, f64)>,
}

/// The drive of the module header for the true car `truth`, its torque in counts of
/// `counts_per_nm`, with the request channel logged or not.
pub fn system_steers(truth: &Params, counts_per_nm: f64, with_request: bool, seed: u64) -> Result<Assisted, String> {
    use Piece::*;
    let turn = |v: f64, a: f64| Turn { speed_kmh: v, angle_deg: a, seconds: 7.0 };
    let pieces = vec![
        Straight { speed_kmh: 100.0, seconds: 3.0 },
        turn(100.0, 6.0),
        Straight { speed_kmh: 100.0, seconds: 3.0 },
        turn(100.0, -5.0),
        Ramp { from_kmh: 100.0, to_kmh: 80.0, seconds: 4.0 },
        LaneChanges { speed_kmh: 80.0, cone_distance_m: 55.0 },
        Straight { speed_kmh: 80.0, seconds: 3.0 },
        turn(80.0, 8.0),
        Ramp { from_kmh: 80.0, to_kmh: 95.0, seconds: 4.0 },
        turn(95.0, -6.0),
        Straight { speed_kmh: 95.0, seconds: 3.0 },
    ];
    let mut cfg = DriveConfig {
        params: *truth,
        car: "assisted".into(),
        pieces,
        noise: NoiseModel { speed_spread: 0.0, torque_std_nm: 0.0, ..NoiseModel::realistic() },
        seed,
        cone_offset_m: 3.0,
    };
    cfg.noise.remnant_rms_deg = 0.3;
    let drive = generate_drive(&cfg)?;
    let mut rec = drive.recording;
    let lc = drive.truth.iter().find(|e| e.kind == "double_lane_change").ok_or("the drive has its lane change")?;
    let override_s = ((lc.start_s - 1.0).max(0.0), lc.end_s + 1.0);
    let t1 = rec.time_s[rec.len() - 1];
    let system_s = vec![(rec.time_s[0], override_s.0), (override_s.1, t1)];
    // The bar's torque along the driven path (the true model at the recorded angle).
    rec.set_meta(META_TORQUE_SENSOR, TorqueSensor::TorsionBar.name());
    let input = ReplayInput::from_recording(&rec, crate::sim::replay::ANGLE_SMOOTHING_HZ).map_err(|e| e.to_string())?;
    let model = Model::new(truth).map_err(|e| e.to_string())?;
    let ts = replay_with_step(&model, &input, 1e-3).map_err(|e| e.to_string())?.torque;
    let mut rng = Rng::new(seed ^ 0xA551_57ED);
    let driver = |t: f64| t >= override_s.0 && t <= override_s.1;
    let n = rec.len();
    let mut counts = Vec::with_capacity(n);
    let mut request = Vec::with_capacity(n);
    let mut command = Vec::with_capacity(n);
    for (k, (&t, &bar)) in rec.time_s.iter().zip(&ts).enumerate() {
        let rate = input.theta_dot.get(k).copied().unwrap_or(0.0);
        let (torque, cmd) = if driver(t) { (bar, 0.0) } else { (HANDS_DAMPING_NMS * rate + HANDS_NOISE_NM * rng.normal(), bar) };
        // The bus carries whole counts of the bar's sensor, plus its own white noise (0.02 Nm).
        counts.push(((torque + 0.02 * rng.normal()) * counts_per_nm).round());
        request.push(if driver(t) { 0.0 } else { 1.0 });
        command.push((cmd * counts_per_nm).round());
    }
    rec.steer_torque_nm = None;
    rec.extra.retain(|(n, _)| n != RAW_TORQUE);
    rec.extra.push((RAW_TORQUE.to_string(), counts));
    if with_request {
        rec.extra.push((SYSTEM_STEERING.to_string(), request));
        rec.extra.push((SYSTEM_TORQUE.to_string(), command));
    }
    rec.metadata.retain(|(k, _)| k != META_SYNTHETIC);
    rec.source = if with_request { "assisted.csv".into() } else { "assisted-no-request.csv".into() };
    Ok(Assisted { recording: rec, override_s, system_s })
}
