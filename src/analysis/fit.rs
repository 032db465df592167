//! Time-domain fit of the model to recordings (SPEC §11, paper section 3.3).
//!
//! The recorded steering angle and speed drive the model open loop (`sim::replay`); a bounded
//! Levenberg-Marquardt adjusts the free parameters to minimise, over all runs at once,
//!
//!   S = sum (ay_rec - ay_sim)^2 / s_ay^2 + sum (Td_rec - Td_sim)^2 / s_Td^2 [+ sum (r_rec - r_sim)^2 / s_r^2]
//!
//! where s_ay and s_Td are the measurement noise levels (estimated from the data unless given), so
//! each signal counts by how well it is measured and S is about the number of samples once only
//! noise is left. Runs without a torque channel contribute their lateral acceleration only. Where a
//! run also recorded the yaw rate (the canonical format's optional `yaw_rate_dps`), it enters the
//! same way: a gyro sees the car's motion but none of the accelerometer's own effects (position,
//! body roll, offset), which the steering ratio and the tyre could otherwise absorb
//! (`FitConfig::use_yaw_rate`, on by default; the paper had no gyro).
//!
//! - Parameters are fitted in scaled form: a base parameter as its relative change from the start
//!   (z = p/p0 - 1), an effect parameter in units of its typical magnitude (`EffectDef::typical`),
//!   so one damping and one finite-difference step suit them all.
//! - Bounds: base parameters within +-50 % of the start (the paper fitted "within physical
//!   limits"), effect parameters within [0, 10 typical] (or +-10 typical for signed ones), always
//!   inside the admissible range of `ParamDef`. Bounds are handled by projection: a variable at a
//!   bound whose gradient pushes outward is held for that step.
//! - The Jacobian is by forward differences, one replay of every run per free parameter, in
//!   parallel over (parameter, run).
//! - Covariance: (J^T J)^-1 s^2 with s^2 = S/(N - n), inflated by the residual's long-run variance
//!   factor (`residual::long_run_variance_factor`): a residual that is not white carries fewer
//!   independent samples than it has, and plain least squares would claim intervals too narrow.
//!   95 % intervals are +-1.96 standard deviations.
//! - Warnings name parameters the data cannot tell apart (|correlation| > 0.95), and the structural
//!   case SPEC §11 points out: the linear tyre sees the three Pacejka coefficients only through
//!   mu(alpha_ref).
//!
//! Two-step mode (the paper's): step A fits the lateral parameters on ay alone with the kinematic
//! steering of SPEC §11 (delta = theta Rs/Larm); step B fits the steering parameters on Td alone with
//! the compliant steering, starting from step A's result.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

use super::residual;
use crate::data::Recording;
use crate::model::effects::Signal;
use crate::model::{EffectDef, Group, Model, Params, SteeringMode, G, P};
use crate::sim::replay::{replay_with_step, ReplayInput, ANGLE_SMOOTHING_HZ};

/// The default free set, fitted when the user names only the recordings. It covers what real cars
/// differ in, one parameter per thing the data can see:
/// - `pinion_radius`: the steering ratio Larm/Rs (Larm stays: ay and Td see only the ratio);
/// - `yaw_inertia`: the yaw response (mass stays: the lateral dynamics see only Iz/m, because the
///   cornering stiffness scales with the axle load; mass comes from the car's specification, as in
///   the paper);
/// - `pacejka_d`: the tyre's cornering stiffness (B, C and D enter the linear tyre only through
///   mu(alpha_ref), so one of them);
/// - `assist_t_min`, `assist_gain`: where the assist starts and how strongly it rises. `assist_t_max`
///   stays: the driver torque of a double lane change stays far below it (about 3 Nm against 8),
///   where the map is Tgain Tmax S(u) with a small u, so Tmax and Tgain act almost as one factor;
/// - `steer_trail`, `lift_lever`: the aligning torque from the front force and from lifting the car,
///   told apart by speed (the lift term follows the wheel angle, large at low speed).
pub const DEFAULT_FREE: &[P] = &[P::PinionRadius, P::YawInertia, P::PacejkaD, P::AssistTMin, P::AssistGain, P::SteerTrail, P::LiftLever];

/// Default largest replay step of a fit, s. The step actually used is 0.75 of the rack mode's RK4
/// bound (`Model::max_step`, about 2 ms for the paper's car, so 1.5 ms) when that is smaller: the
/// replay's accuracy is then still far inside the noise (checked in `tests/hidden_effect.rs`), and a
/// fit replays every run a few hundred times.
pub const FIT_MAX_DT: f64 = 2e-3;

/// Default absolute convergence tolerance on the weighted cost S (see `FitConfig::tolerance`).
pub const ABS_TOLERANCE: f64 = 0.2;

/// Smallest relaxation length a fit tries, m ("off" for the fit: a lag of 3 ms at 60 km/h). The
/// relaxed slip angles decay at the rate vx/sigma, which the replay step must resolve (see
/// `integration_step`); near sigma = 0 that rate is unbounded and finite differences there would
/// measure the integrator, not the tyre.
pub const MIN_RELAXATION_M: f64 = 0.05;
/// Forward-difference step in the scaled variables (a relative 1e-4 of a base parameter).
const FD_STEP: f64 = 1e-4;
/// |correlation| above which two parameters are reported as indistinguishable.
pub const CORRELATION_WARNING: f64 = 0.95;
/// Floors of the estimated noise levels (noise-free synthetic data would otherwise give weights of
/// 1e12 and an ill-conditioned fit): 0.002 g, 0.01 Nm and 0.02 deg/s.
pub const MIN_LAT_ACC_NOISE_MPS2: f64 = 0.002 * G;
pub const MIN_TORQUE_NOISE_NM: f64 = 0.01;
/// 0.02 deg/s.
pub const MIN_YAW_RATE_NOISE_RADPS: f64 = 0.02 * std::f64::consts::PI / 180.0;

/// Something the fit cannot do; one sentence naming the file or parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("{0}")]
    Input(String),
    #[error("{0}")]
    Simulation(String),
}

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
    /// Recorded lateral acceleration, m/s^2, at the recorded sample times.
    pub lat_acc: Vec<f64>,
    /// Recorded torque, Nm (None: the run has no torque channel).
    pub torque: Option<Vec<f64>>,
    /// Recorded yaw rate, rad/s (None: no gyro).
    pub yaw_rate: Option<Vec<f64>>,
    /// Recorded (unsmoothed) steering angle, rad.
    pub angle: Vec<f64>,
    pub mean_speed_mps: f64,
    pub test_speed_kmh: Option<f64>,
    /// Sample rate of the recording (of its median step when it is not uniform), Hz.
    pub sample_rate_hz: f64,
}

impl FitRun {
    pub fn len(&self) -> usize {
        self.lat_acc.len()
    }
    pub fn is_empty(&self) -> bool {
        self.lat_acc.is_empty()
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
}

impl FitData {
    /// Prepare recordings: smooth the angle (SPEC §5, 5 Hz) and estimate the noise levels.
    pub fn new(recordings: &[Recording]) -> Result<Self, FitError> {
        Self::with_smoothing(recordings, ANGLE_SMOOTHING_HZ)
    }

    pub fn with_smoothing(recordings: &[Recording], smoothing_hz: f64) -> Result<Self, FitError> {
        if recordings.is_empty() {
            return Err(FitError::Input("no recordings to fit".into()));
        }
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
                Ok(FitRun {
                    source: rec.source.clone(),
                    input,
                    lat_acc: rec.lat_acc_mps2.clone(),
                    torque: rec.steer_torque_nm.clone(),
                    yaw_rate: rec.yaw_rate_radps.clone(),
                    angle: rec.steer_angle_rad.clone(),
                    mean_speed_mps: mean,
                    test_speed_kmh: rec.test_speed_kmh(),
                    sample_rate_hz: 1.0 / crate::signal::median_step(&rec.time_s).unwrap_or(0.01),
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let noise = estimate_noise(&runs);
        Ok(FitData { runs, noise })
    }

    /// Use given noise levels instead of the estimate.
    pub fn with_noise(mut self, lat_acc_mps2: f64, torque_nm: f64, yaw_rate_radps: f64) -> Result<Self, FitError> {
        for (name, v) in [("lateral acceleration noise", lat_acc_mps2), ("torque noise", torque_nm), ("yaw rate noise", yaw_rate_radps)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FitError::Input(format!("{name} {v} must be a positive number")));
            }
        }
        self.noise = NoiseLevels { lat_acc_mps2, torque_nm, yaw_rate_radps, estimated: false };
        Ok(self)
    }

    pub fn has_torque(&self) -> bool {
        self.runs.iter().any(|r| r.torque.is_some())
    }

    pub fn has_yaw_rate(&self) -> bool {
        self.runs.iter().any(|r| r.yaw_rate.is_some())
    }

    pub fn samples(&self) -> usize {
        self.runs.iter().map(FitRun::len).sum()
    }

    pub fn max_speed_mps(&self) -> f64 {
        self.runs.iter().flat_map(|r| r.input.vx.iter()).fold(1.0, |a, &v| a.max(v.abs()))
    }
}

/// White-noise level from second differences: x[k+1] - 2 x[k] + x[k-1] removes a smooth signal
/// (at 100 Hz a manoeuvre's curvature contributes ~1e-4 of its amplitude) and leaves noise of
/// variance 6 s^2; the median absolute value (/0.6745) ignores the few steps of quick reversals.
pub fn estimate_noise(runs: &[FitRun]) -> NoiseLevels {
    let level = |series: Vec<&[f64]>| -> Option<f64> {
        let mut d: Vec<f64> = series.iter().flat_map(|x| x.windows(3).map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())).collect();
        if d.is_empty() {
            return None;
        }
        let mid = d.len() / 2;
        let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
        Some(*m / 0.6745 / 6f64.sqrt())
    };
    let ay = level(runs.iter().map(|r| r.lat_acc.as_slice()).collect()).unwrap_or(0.0);
    let td = level(runs.iter().filter_map(|r| r.torque.as_deref()).collect()).unwrap_or(0.0);
    let yr = level(runs.iter().filter_map(|r| r.yaw_rate.as_deref()).collect()).unwrap_or(0.0);
    NoiseLevels {
        lat_acc_mps2: ay.max(MIN_LAT_ACC_NOISE_MPS2),
        torque_nm: td.max(MIN_TORQUE_NOISE_NM),
        yaw_rate_radps: yr.max(MIN_YAW_RATE_NOISE_RADPS),
        estimated: true,
    }
}

/// Which signals enter the cost (each only where a run recorded it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Signals {
    pub lat_acc: bool,
    pub torque: bool,
    pub yaw_rate: bool,
}

impl Signals {
    pub const ALL: Signals = Signals { lat_acc: true, torque: true, yaw_rate: true };
    /// Step A of the two-step mode: the lateral response.
    pub const LATERAL: Signals = Signals { lat_acc: true, torque: false, yaw_rate: true };
    /// Step B: the steering.
    pub const STEERING: Signals = Signals { lat_acc: false, torque: true, yaw_rate: false };

    fn without_yaw_rate(self, drop: bool) -> Self {
        Signals { yaw_rate: self.yaw_rate && !drop, ..self }
    }
}

/// A measured channel of the cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Channel {
    LatAcc,
    Torque,
    YawRate,
}

impl Channel {
    fn recorded(self, run: &FitRun) -> Option<&[f64]> {
        match self {
            Channel::LatAcc => Some(&run.lat_acc),
            Channel::Torque => run.torque.as_deref(),
            Channel::YawRate => run.yaw_rate.as_deref(),
        }
    }
    fn noise(self, n: &NoiseLevels) -> f64 {
        match self {
            Channel::LatAcc => n.lat_acc_mps2,
            Channel::Torque => n.torque_nm,
            Channel::YawRate => n.yaw_rate_radps,
        }
    }
}

/// The channels of one run that enter the cost, in the residual's layout order.
fn channels(signals: Signals, run: &FitRun) -> Vec<Channel> {
    let mut c = Vec::with_capacity(3);
    if signals.lat_acc {
        c.push(Channel::LatAcc);
    }
    if signals.torque && run.torque.is_some() {
        c.push(Channel::Torque);
    }
    if signals.yaw_rate && run.yaw_rate.is_some() {
        c.push(Channel::YawRate);
    }
    c
}

/// Joint fit of everything, or the paper's two steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Default)]
pub enum FitMode {
    #[default]
    Joint,
    TwoStep,
}

/// Settings of a fit.
#[derive(Clone, Debug, PartialEq)]
pub struct FitConfig {
    /// Free parameters (base or effect parameters). Effect parameters that are on in the start set
    /// are added automatically (see [`fit`]).
    pub free: Vec<P>,
    pub mode: FitMode,
    pub max_iterations: usize,
    /// Stop when an accepted step lowers S by less than this fraction of S, or by less than
    /// `abs_tolerance` (S is in units of noise variance, so a fall of 0.2 is far below anything a
    /// test or an interval could resolve).
    pub tolerance: f64,
    pub abs_tolerance: f64,
    /// Largest integration step of the replays, s (the rack mode's stability bound usually decides;
    /// see `integration_step`).
    pub dt: f64,
    /// Fit the yaw rate too where a run recorded it (a gyro tells the steering ratio and the tyre
    /// apart from what only the accelerometer sees: its position, body roll, its offset).
    pub use_yaw_rate: bool,
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            free: DEFAULT_FREE.to_vec(),
            mode: FitMode::Joint,
            max_iterations: 40,
            tolerance: 1e-6,
            abs_tolerance: ABS_TOLERANCE,
            dt: FIT_MAX_DT,
            use_yaw_rate: true,
        }
    }
}

/// RMS of the residual (recorded - simulated) in the units engineers read: g and Nm.
///
/// `lat_acc_g` and `torque_nm` are taken after the 2 Hz zero-phase filter of SPEC §8, applied to
/// the residual of each run (the same as filtering both signals, the filter being linear), as the
/// paper's RMS errors were (0.052 g and 0.973 Nm on filtered signals): this is the error a plot of
/// recorded against simulated shows, and what an effect can explain. The raw values include the
/// sensors' white noise, which no model explains, and are reported beside them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Rms {
    pub lat_acc_g: f64,
    /// None when no run has a torque channel.
    pub torque_nm: Option<f64>,
    /// None when no run has a yaw-rate channel.
    pub yaw_rate_dps: Option<f64>,
    pub raw_lat_acc_g: f64,
    pub raw_torque_nm: Option<f64>,
    pub raw_yaw_rate_dps: Option<f64>,
}

impl Rms {
    pub const NONE: Rms = Rms {
        lat_acc_g: f64::NAN,
        torque_nm: None,
        yaw_rate_dps: None,
        raw_lat_acc_g: f64::NAN,
        raw_torque_nm: None,
        raw_yaw_rate_dps: None,
    };
}

/// Cut-off of the filter applied before RMS values are reported, Hz (SPEC §8).
pub const RMS_FILTER_HZ: f64 = crate::metrics::METRIC_FILTER_HZ;

/// Accumulates squared residuals, raw and filtered, over runs.
#[derive(Default)]
struct RmsAcc {
    /// Raw and filtered sums of squares and the sample count per channel (ay, Td, r).
    sums: [[f64; 2]; 3],
    counts: [usize; 3],
}

impl RmsAcc {
    fn sums(x: &[f64], fs: f64) -> [f64; 2] {
        let raw = x.iter().map(|v| v * v).sum();
        // Runs too short for the filter count with their raw residual.
        let filt = crate::signal::lowpass_zero_phase(x, fs, RMS_FILTER_HZ).map(|f| f.iter().map(|v| v * v).sum()).unwrap_or(raw);
        [raw, filt]
    }
    fn add(&mut self, ch: Channel, x: &[f64], fs: f64) {
        let s = Self::sums(x, fs);
        let i = ch as usize;
        self.sums[i][0] += s[0];
        self.sums[i][1] += s[1];
        self.counts[i] += x.len();
    }
    fn finish(&self) -> Rms {
        let get = |i: usize, k: usize, unit: f64| (self.counts[i] > 0).then(|| (self.sums[i][k] / self.counts[i] as f64).sqrt() / unit);
        let deg = std::f64::consts::PI / 180.0;
        Rms {
            lat_acc_g: get(0, 1, G).unwrap_or(f64::NAN),
            torque_nm: get(1, 1, 1.0),
            yaw_rate_dps: get(2, 1, deg),
            raw_lat_acc_g: get(0, 0, G).unwrap_or(f64::NAN),
            raw_torque_nm: get(1, 0, 1.0),
            raw_yaw_rate_dps: get(2, 0, deg),
        }
    }
}

/// One accepted iteration (iteration 0 is the start), for the live error plot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Iteration {
    pub iteration: usize,
    /// "joint", "A" (lateral, kinematic steering) or "B" (steering).
    pub step: &'static str,
    pub rms_lat_acc_g: f64,
    pub rms_torque_nm: Option<f64>,
    pub rms_yaw_rate_dps: Option<f64>,
    /// The weighted cost S.
    pub cost: f64,
    /// Levenberg-Marquardt damping after the iteration.
    pub damping: f64,
    /// The parameters after the iteration (the window redraws the model with them while the fit
    /// runs); left out of JSON, where the final set is reported once.
    #[serde(skip)]
    pub params: Params,
}

/// A fitted parameter.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FittedParam {
    pub name: &'static str,
    /// The effect it belongs to, if any.
    pub effect: Option<&'static str>,
    pub start: f64,
    pub value: f64,
    /// Standard deviation, SI units (None when the data do not determine it at all).
    pub std: Option<f64>,
    /// 95 % interval.
    pub ci95: Option<[f64; 2]>,
    /// Search box.
    pub bounds: [f64; 2],
    pub at_bound: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum FitStatus {
    /// The cost stopped falling (relative change below the tolerance).
    Converged,
    /// No step lowered the cost any more.
    Stalled,
    MaxIterations,
    Cancelled,
}

/// The outcome of a fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FitResult {
    /// The whole fitted parameter set.
    #[serde(skip)]
    pub params: Params,
    pub free: Vec<FittedParam>,
    pub rms_before: Rms,
    pub rms_after: Rms,
    pub history: Vec<Iteration>,
    /// Correlation matrix of the free parameters (order of `free`).
    pub correlation: Vec<Vec<f64>>,
    pub warnings: Vec<String>,
    pub status: FitStatus,
    /// Weighted cost S at the end, and the number of residuals N (S/N ~ 1 means noise only).
    pub cost: f64,
    pub residuals: usize,
    /// Long-run variance factor of the final residual (1 for white noise; see `residual`).
    pub kappa: f64,
    pub noise: NoiseLevels,
    pub mode: FitMode,
}

impl FitResult {
    pub fn value(&self, p: P) -> f64 {
        self.params[p]
    }
}

/// A free parameter's scaling: p = reference + scale z, z in [lo, hi].
#[derive(Clone, Copy, Debug)]
struct Scaled {
    p: P,
    reference: f64,
    scale: f64,
    lo: f64,
    hi: f64,
}

impl Scaled {
    fn new(p: P, start: f64) -> Self {
        let d = p.def();
        let (mut lo, mut hi, scale);
        match EffectDef::owning(p) {
            Some(e) if p.def().group == Group::Effect => {
                let typ = e.typical[e.params.iter().position(|&q| q == p).unwrap_or(0)].abs().max(1e-9);
                scale = typ;
                lo = if d.min < 0.0 { -10.0 * typ } else { 0.0 };
                hi = 10.0 * typ;
                if p == P::RelaxationLength {
                    lo = MIN_RELAXATION_M;
                }
            }
            _ => {
                scale = if start != 0.0 { start.abs() } else { d.nominal.abs().max(1e-6) };
                lo = start - 0.5 * scale;
                hi = start + 0.5 * scale;
            }
        }
        lo = lo.max(d.min);
        hi = hi.min(d.max);
        // An effect started beyond its usual box (a user's large value) widens the box; a start
        // below the lower bound is clamped (a relaxation length of 0 means "off": start at the floor).
        if start > hi {
            hi = (2.0 * start).min(d.max).max(start);
        }
        let reference = start.clamp(lo, hi);
        Scaled { p, reference, scale, lo: (lo - reference) / scale, hi: (hi - reference) / scale }
    }

    fn value(&self, z: f64) -> f64 {
        self.reference + self.scale * z
    }
}

/// The replay step for a fit: `FitConfig::dt`, smaller when the start set's rack mode or the
/// relaxed tyre's rate vx/sigma needs it (`Model::max_step` only knows the rack). Fixed for the whole
/// fit, so that finite differences never straddle a change in the number of sub-steps.
fn integration_step(start: &Params, free: &[Scaled], dt: f64, vmax: f64) -> Result<f64, FitError> {
    let model = Model::new(start).map_err(|e| FitError::Input(format!("start parameters: {e}")))?;
    // 0.75: perturbed parameters (a stiffer rack) must not cross the bound, which would change the
    // number of sub-steps between two finite-difference points.
    let mut h = dt.min(0.75 * model.max_step());
    let sigma_lo = free.iter().find(|s| s.p == P::RelaxationLength).map(|s| s.value(s.lo));
    let sigma = match (sigma_lo, start[P::RelaxationLength]) {
        (Some(lo), _) => Some(lo),
        (None, s) if s > 0.0 => Some(s),
        _ => None,
    };
    if let Some(s) = sigma {
        // vx/sigma * h <= 0.5: RK4's error on that decay is then below 3e-4 per step.
        h = h.min(0.5 * s / vmax);
    }
    Ok(h)
}

/// Simulated outputs of every run for one parameter set.
pub struct Simulation {
    pub lat_acc: Vec<Vec<f64>>,
    pub torque: Vec<Vec<f64>>,
    pub yaw_rate: Vec<Vec<f64>>,
}

/// Replay every run (in parallel).
pub fn simulate(data: &FitData, params: &Params, mode: SteeringMode, dt: f64) -> Result<Simulation, FitError> {
    let model = Model::new(params).map_err(|e| FitError::Input(e.to_string()))?.with_mode(mode);
    let runs: Vec<_> = data
        .runs
        .par_iter()
        .map(|r| replay_with_step(&model, &r.input, dt).map_err(|e| FitError::Simulation(format!("{}: {e}", r.source))))
        .collect::<Result<_, _>>()?;
    let mut sim = Simulation { lat_acc: Vec::new(), torque: Vec::new(), yaw_rate: Vec::new() };
    for r in runs {
        sim.lat_acc.push(r.lat_acc);
        sim.torque.push(r.torque);
        sim.yaw_rate.push(r.yaw_rate);
    }
    Ok(sim)
}

/// The problem in scaled variables.
struct Problem<'a> {
    data: &'a FitData,
    base: Params,
    vars: Vec<Scaled>,
    mode: SteeringMode,
    signals: Signals,
    dt: f64,
    /// Keep lf + lr fixed when only one of them is free (SPEC §11).
    wheelbase: Option<(P, P, f64)>,
}

impl Problem<'_> {
    fn params(&self, z: &[f64]) -> Params {
        let mut p = self.base;
        for (v, &zi) in self.vars.iter().zip(z) {
            p[v.p] = v.value(zi);
        }
        if let Some((free, other, l)) = self.wheelbase {
            p[other] = l - p[free];
        }
        p
    }

    /// Scaled residual of one run ((recorded - simulated)/noise), channels in `channels` order.
    fn run_residual(&self, model: &Model, k: usize) -> Result<Vec<f64>, FitError> {
        let run = &self.data.runs[k];
        let out = replay_with_step(model, &run.input, self.dt).map_err(|e| FitError::Simulation(format!("{}: {e}", run.source)))?;
        let chans = channels(self.signals, run);
        let mut r = Vec::with_capacity(chans.len() * run.len());
        for ch in chans {
            let s = 1.0 / ch.noise(&self.data.noise);
            let sim = match ch {
                Channel::LatAcc => &out.lat_acc,
                Channel::Torque => &out.torque,
                Channel::YawRate => &out.yaw_rate,
            };
            if let Some(m) = ch.recorded(run) {
                r.extend(m.iter().zip(sim).map(|(m, y)| (m - y) * s));
            }
        }
        Ok(r)
    }

    /// The residual's segments: (run, channel, range).
    fn segments(&self) -> Vec<(usize, Channel, std::ops::Range<usize>)> {
        let mut out = Vec::new();
        let mut i = 0;
        for (k, run) in self.data.runs.iter().enumerate() {
            for ch in channels(self.signals, run) {
                out.push((k, ch, i..i + run.len()));
                i += run.len();
            }
        }
        out
    }

    /// Residuals for several parameter sets at once, in parallel over (set, run).
    fn residuals(&self, sets: &[Params]) -> Vec<Result<Vec<f64>, FitError>> {
        let models: Vec<Result<Model, FitError>> =
            sets.iter().map(|p| Model::new(p).map(|m| m.with_mode(self.mode)).map_err(|e| FitError::Input(e.to_string()))).collect();
        let nr = self.data.runs.len();
        let parts: Vec<Result<Vec<f64>, FitError>> = (0..sets.len() * nr)
            .into_par_iter()
            .map(|i| match &models[i / nr] {
                Ok(m) => self.run_residual(m, i % nr),
                Err(e) => Err(e.clone()),
            })
            .collect();
        let mut out = Vec::with_capacity(sets.len());
        let mut it = parts.into_iter();
        for _ in 0..sets.len() {
            let mut all = Vec::new();
            let mut err = None;
            for part in it.by_ref().take(nr) {
                match part {
                    Ok(v) => all.extend(v),
                    Err(e) => err = err.or(Some(e)),
                }
            }
            out.push(match err {
                Some(e) => Err(e),
                None => Ok(all),
            });
        }
        out
    }

    fn residual(&self, z: &[f64]) -> Result<Vec<f64>, FitError> {
        self.residuals(&[self.params(z)]).pop().unwrap_or_else(|| Err(FitError::Simulation("no runs".into())))
    }

    /// Jacobian columns d r / d z_j by forward differences (backward at an upper bound or when the
    /// forward point cannot be simulated).
    fn jacobian(&self, z: &[f64], r0: &[f64]) -> Vec<Vec<f64>> {
        let n = z.len();
        let steps: Vec<f64> = (0..n).map(|j| if z[j] + FD_STEP > self.vars[j].hi { -FD_STEP } else { FD_STEP }).collect();
        let sets: Vec<Params> = (0..n)
            .map(|j| {
                let mut zz = z.to_vec();
                zz[j] += steps[j];
                self.params(&zz)
            })
            .collect();
        let res = self.residuals(&sets);
        res.into_iter()
            .enumerate()
            .map(|(j, rj)| {
                let h = steps[j];
                let forward = match rj {
                    Ok(v) if v.len() == r0.len() => Some(v.iter().zip(r0).map(|(a, b)| (a - b) / h).collect()),
                    _ => None,
                };
                forward
                    .or_else(|| {
                        let mut zz = z.to_vec();
                        zz[j] -= h;
                        match self.residual(&zz) {
                            Ok(v) if v.len() == r0.len() => Some(v.iter().zip(r0).map(|(a, b)| (b - a) / h).collect()),
                            _ => None,
                        }
                    })
                    // Neither side can be simulated: the column is zero and the parameter is held.
                    .unwrap_or_else(|| vec![0.0; r0.len()])
            })
            .collect()
    }
}

fn cost(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// RMS in g and Nm of a scaled residual laid out as `Problem::run_residual` does.
fn rms_of(pb: &Problem, r: &[f64]) -> Rms {
    let mut acc = RmsAcc::default();
    for (k, ch, range) in pb.segments() {
        let s = ch.noise(&pb.data.noise);
        acc.add(ch, &r[range].iter().map(|v| v * s).collect::<Vec<_>>(), pb.data.runs[k].sample_rate_hz);
    }
    acc.finish()
}

/// RMS of both signals of a parameter set with the compliant model (what `rms_before`/`rms_after`
/// report whatever the mode).
pub fn rms(data: &FitData, params: &Params, dt: f64) -> Result<Rms, FitError> {
    let sim = simulate(data, params, SteeringMode::Compliant, dt)?;
    Ok(rms_of_simulation(data, &sim))
}

/// RMS of recorded - simulated, pooled over runs.
pub fn rms_of_simulation(data: &FitData, sim: &Simulation) -> Rms {
    let mut acc = RmsAcc::default();
    for (k, run) in data.runs.iter().enumerate() {
        let diff = |m: &[f64], y: &[f64]| m.iter().zip(y).map(|(m, y)| m - y).collect::<Vec<_>>();
        acc.add(Channel::LatAcc, &diff(&run.lat_acc, &sim.lat_acc[k]), run.sample_rate_hz);
        if let Some(td) = &run.torque {
            acc.add(Channel::Torque, &diff(td, &sim.torque[k]), run.sample_rate_hz);
        }
        if let Some(yr) = &run.yaw_rate {
            acc.add(Channel::YawRate, &diff(yr, &sim.yaw_rate[k]), run.sample_rate_hz);
        }
    }
    acc.finish()
}

/// Callback for each accepted iteration (live plots); called on the fitting thread.
pub type Observer<'a> = &'a mut dyn FnMut(&Iteration);

/// Is a parameter fitted in step A (lateral response, on ay) of the two-step mode?
pub fn is_lateral(p: P) -> bool {
    match p {
        P::TorqueOffset => false,
        P::AngleOffset | P::LatAccOffset | P::PinionRadius | P::SteeringArm => true,
        _ => match p.def().group {
            Group::Vehicle | Group::Tyre => true,
            Group::Effect => EffectDef::owning(p).is_some_and(|e| e.touches.contains(&Signal::LatAcc)),
            _ => false,
        },
    }
}

/// The free set actually fitted: the requested parameters, plus the parameters of every effect that
/// is on in the start set (an effect the user switched on is part of the model and is fitted with
/// it), without duplicates, in the order given.
pub fn effective_free(start: &Params, requested: &[P]) -> Vec<P> {
    let mut free: Vec<P> = Vec::new();
    for &p in requested {
        if !free.contains(&p) {
            free.push(p);
        }
    }
    for e in crate::model::EFFECTS.iter().filter(|e| e.is_on(start)) {
        for &p in e.params {
            if !free.contains(&p) {
                free.push(p);
            }
        }
    }
    free
}

/// Fit. `observer` sees every accepted iteration; `cancel` stops the fit after the current
/// iteration (the result so far is returned with status `Cancelled`).
pub fn fit(data: &FitData, start: &Params, cfg: &FitConfig, observer: Observer, cancel: &AtomicBool) -> Result<FitResult, FitError> {
    start.validate().map_err(|e| FitError::Input(format!("start parameters: {e}")))?;
    if !(cfg.dt.is_finite() && cfg.dt > 0.0) {
        return Err(FitError::Input(format!("integration step {} s must be positive", cfg.dt)));
    }
    let free = effective_free(start, &cfg.free);
    if free.is_empty() {
        return Err(FitError::Input("no free parameters to fit".into()));
    }
    for &p in &free {
        if matches!(p, P::CorneringSlipRef) {
            return Err(FitError::Input("cornering_slip_ref only relabels the tyre curve; fit pacejka_d instead".into()));
        }
    }
    let rms_dt = {
        let vars: Vec<Scaled> = free.iter().map(|&p| Scaled::new(p, start[p])).collect();
        integration_step(start, &vars, cfg.dt, data.max_speed_mps())?
    };
    let rms_before = rms(data, start, rms_dt)?;
    let mut warnings = structural_warnings(&free, start);
    let mut history = Vec::new();
    let mut observer = observer;
    let result = match cfg.mode {
        FitMode::Joint => run_lm(
            data,
            start,
            &free,
            SteeringMode::Compliant,
            Signals::ALL.without_yaw_rate(!cfg.use_yaw_rate),
            "joint",
            cfg,
            &mut history,
            &mut observer,
            cancel,
        )?,
        FitMode::TwoStep => {
            let lat: Vec<P> = free.iter().copied().filter(|&p| is_lateral(p)).collect();
            let steer: Vec<P> = free.iter().copied().filter(|&p| !is_lateral(p)).collect();
            let mut params = *start;
            let mut parts = Vec::new();
            if !lat.is_empty() {
                let a = run_lm(
                    data,
                    &params,
                    &lat,
                    SteeringMode::Kinematic,
                    Signals::LATERAL.without_yaw_rate(!cfg.use_yaw_rate),
                    "A",
                    cfg,
                    &mut history,
                    &mut observer,
                    cancel,
                )?;
                params = a.params;
                parts.push(a);
            }
            if !steer.is_empty() && !cancel.load(Ordering::Relaxed) {
                if data.has_torque() {
                    let b = run_lm(
                        data,
                        &params,
                        &steer,
                        SteeringMode::Compliant,
                        Signals::STEERING,
                        "B",
                        cfg,
                        &mut history,
                        &mut observer,
                        cancel,
                    )?;
                    params = b.params;
                    parts.push(b);
                } else {
                    warnings.push(format!("no recording has a torque channel, so step B (steering: {}) was skipped", names(&steer)));
                }
            }
            merge_steps(parts, params)
        }
    };
    let rms_after = rms(data, &result.params, rms_dt)?;
    warnings.extend(result.warnings.iter().cloned());
    for f in result.free.iter().filter(|f| f.at_bound) {
        warnings.push(format!(
            "{} ended at the edge of its search box [{}, {}]: the data push it further, which often means it is standing in for something the model lacks",
            f.name, sig(f.bounds[0]), sig(f.bounds[1])
        ));
    }
    if cfg.mode == FitMode::Joint && !data.has_torque() && free.iter().any(|&p| !is_lateral(p)) {
        warnings.push(
            "no recording has a torque channel: steering parameters are fitted on the lateral acceleration alone and are poorly determined"
                .into(),
        );
    }
    Ok(FitResult { rms_before, rms_after, history, warnings, ..result })
}

fn names(ps: &[P]) -> String {
    ps.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
}

/// Four significant digits for messages.
fn sig(v: f64) -> String {
    format!("{}", format!("{v:.4e}").parse::<f64>().unwrap_or(v))
}

/// The free Pacejka coefficients when the linear tyre sees them only through mu(alpha_ref) (two or
/// more free, saturation off); empty otherwise.
fn linear_tyre_pacejka(free: &[P], start: &Params) -> Vec<P> {
    let pac: Vec<P> = [P::PacejkaB, P::PacejkaC, P::PacejkaD].into_iter().filter(|p| free.contains(p)).collect();
    let saturation = start[P::Saturation] != 0.0 || free.contains(&P::Saturation);
    if pac.len() >= 2 && !saturation {
        pac
    } else {
        Vec::new()
    }
}

/// Warnings known before fitting: combinations the model's equations cannot tell apart.
fn structural_warnings(free: &[P], start: &Params) -> Vec<String> {
    let mut w = Vec::new();
    let pac = linear_tyre_pacejka(free, start);
    if !pac.is_empty() {
        w.push(format!(
            "{} enter the linear tyre only through mu(alpha_ref) = D sin(C atan(B alpha_ref)), so the data cannot tell them apart; fit one of them (pacejka_d)",
            names(&pac)
        ));
    }
    if free.contains(&P::PinionRadius) && free.contains(&P::SteeringArm) {
        w.push(
            "pinion_radius and steering_arm act almost only through the steering ratio steering_arm/pinion_radius; fit one of them".into(),
        );
    }
    if free.contains(&P::Mass) && free.contains(&P::YawInertia) {
        w.push("mass and yaw_inertia: the lateral dynamics see only yaw_inertia/mass (the cornering stiffness scales with the axle load); take the mass from the car's specification".into());
    }
    w
}

/// Combine the two steps into one result: parameters of both, block-diagonal correlation.
fn merge_steps(parts: Vec<FitResult>, params: Params) -> FitResult {
    let mut free = Vec::new();
    let mut blocks = Vec::new();
    let mut warnings = Vec::new();
    let mut status = FitStatus::Converged;
    let (mut cost, mut residuals, mut kappa) = (0.0, 0, 1.0f64);
    let mut noise = None;
    for p in parts {
        free.extend(p.free);
        blocks.push(p.correlation);
        warnings.extend(p.warnings);
        if p.status != FitStatus::Converged {
            status = p.status;
        }
        cost += p.cost;
        residuals += p.residuals;
        kappa = kappa.max(p.kappa);
        noise = Some(p.noise);
    }
    let n: usize = blocks.iter().map(Vec::len).sum();
    let mut corr = vec![vec![0.0; n]; n];
    let mut o = 0;
    for b in blocks {
        for (i, row) in b.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                corr[o + i][o + j] = *v;
            }
        }
        o += b.len();
    }
    let empty = Rms::NONE;
    FitResult {
        params,
        free,
        rms_before: empty,
        rms_after: empty,
        history: Vec::new(),
        correlation: corr,
        warnings,
        status,
        cost,
        residuals,
        kappa,
        noise: noise.unwrap_or(NoiseLevels { lat_acc_mps2: f64::NAN, torque_nm: f64::NAN, yaw_rate_radps: f64::NAN, estimated: false }),
        mode: FitMode::TwoStep,
    }
}

/// One bounded Levenberg-Marquardt run. Appends to `history` (continuing its numbering).
#[allow(clippy::too_many_arguments)]
fn run_lm(
    data: &FitData,
    start: &Params,
    free: &[P],
    mode: SteeringMode,
    signals: Signals,
    step: &'static str,
    cfg: &FitConfig,
    history: &mut Vec<Iteration>,
    observer: &mut Observer,
    cancel: &AtomicBool,
) -> Result<FitResult, FitError> {
    let vars: Vec<Scaled> = free.iter().map(|&p| Scaled::new(p, start[p])).collect();
    let dt = integration_step(start, &vars, cfg.dt, data.max_speed_mps())?;
    let wheelbase = match (free.contains(&P::CgToFront), free.contains(&P::CgToRear)) {
        (true, false) => Some((P::CgToFront, P::CgToRear, start.wheelbase())),
        (false, true) => Some((P::CgToRear, P::CgToFront, start.wheelbase())),
        _ => None,
    };
    let pb = Problem { data, base: *start, vars, mode, signals, dt, wheelbase };
    let n = free.len();
    let mut z: Vec<f64> = vec![0.0; n];
    // A start outside the box was clamped into it by `Scaled::new` (reference = clamped start).
    let mut r = pb.residual(&z).map_err(|e| match e {
        FitError::Simulation(m) => FitError::Simulation(format!("the start parameters cannot be simulated: {m}")),
        other => other,
    })?;
    if r.is_empty() {
        return Err(FitError::Input("the recordings hold no samples of the fitted signals".into()));
    }
    let mut s = cost(&r);
    let mut lambda = 1e-3;
    let first = history.last().map_or(0, |h| h.iteration + 1);
    let push = |history: &mut Vec<Iteration>, observer: &mut Observer, it: usize, z: &[f64], r: &[f64], s: f64, lambda: f64| {
        let rms = rms_of(&pb, r);
        let rec = Iteration {
            iteration: it,
            step,
            rms_lat_acc_g: rms.lat_acc_g,
            rms_torque_nm: rms.torque_nm,
            rms_yaw_rate_dps: rms.yaw_rate_dps,
            cost: s,
            damping: lambda,
            params: pb.params(z),
        };
        observer(&rec);
        history.push(rec);
    };
    if first == 0 {
        push(history, observer, 0, &z, &r, s, lambda);
    }
    let mut status = FitStatus::MaxIterations;
    let mut jac = Vec::new();
    // Whether `jac` was taken at the current z (the covariance needs it there).
    let mut jac_current = false;
    let mut it_no = first.max(1);
    for _ in 0..cfg.max_iterations {
        if cancel.load(Ordering::Relaxed) {
            status = FitStatus::Cancelled;
            break;
        }
        jac = pb.jacobian(&z, &r);
        jac_current = true;
        let (a, g) = normal_equations(&jac, &r);
        // Projection: hold variables at a bound whose descent direction (-g) points outside.
        let eps = 1e-12;
        let active: Vec<bool> =
            (0..n).map(|j| (z[j] <= pb.vars[j].lo + eps && g[j] > 0.0) || (z[j] >= pb.vars[j].hi - eps && g[j] < 0.0)).collect();
        let idx: Vec<usize> = (0..n).filter(|&j| !active[j] && a[(j, j)] > 0.0).collect();
        if idx.is_empty() {
            status = FitStatus::Converged;
            break;
        }
        let mut accepted = false;
        for _ in 0..12 {
            let m = idx.len();
            let mut lhs = DMatrix::<f64>::zeros(m, m);
            let mut rhs = DVector::<f64>::zeros(m);
            let dmax = idx.iter().map(|&j| a[(j, j)]).fold(0.0, f64::max);
            for (ii, &i) in idx.iter().enumerate() {
                rhs[ii] = -g[i];
                for (jj, &j) in idx.iter().enumerate() {
                    lhs[(ii, jj)] = a[(i, j)];
                }
                // Marquardt's scaling with a floor, so a weakly determined variable still damps.
                lhs[(ii, ii)] += lambda * a[(i, i)].max(1e-9 * dmax);
            }
            let Some(delta) = lhs.cholesky().map(|c| c.solve(&rhs)) else {
                lambda *= 10.0;
                continue;
            };
            let mut zn = z.clone();
            for (ii, &i) in idx.iter().enumerate() {
                zn[i] = (z[i] + delta[ii]).clamp(pb.vars[i].lo, pb.vars[i].hi);
            }
            match pb.residual(&zn) {
                Ok(rn) if cost(&rn) < s => {
                    let sn = cost(&rn);
                    let small = s - sn < cfg.tolerance * s || s - sn < cfg.abs_tolerance;
                    z = zn;
                    r = rn;
                    s = sn;
                    lambda = (lambda / 3.0).max(1e-9);
                    accepted = true;
                    jac_current = false;
                    push(history, observer, it_no, &z, &r, s, lambda);
                    it_no += 1;
                    if small {
                        status = FitStatus::Converged;
                    }
                    break;
                }
                _ => lambda *= 4.0,
            }
            if lambda > 1e10 {
                break;
            }
        }
        if !accepted {
            status = FitStatus::Stalled;
            break;
        }
        if status == FitStatus::Converged {
            break;
        }
    }
    if !jac_current && (status != FitStatus::Cancelled || jac.is_empty()) {
        // The covariance at the final point.
        jac = pb.jacobian(&z, &r);
    }
    let params = pb.params(&z);
    let (a, _) = normal_equations(&jac, &r);
    let m = r.len();
    let s2 = s / (m.saturating_sub(n)).max(1) as f64;
    let kappa = residual_kappa(&pb, &r);
    let cov = pseudo_inverse(&a) * (s2 * kappa);
    let mut fitted = Vec::new();
    for (j, v) in pb.vars.iter().enumerate() {
        let var = cov[(j, j)];
        let std = (var.is_finite() && var > 0.0 && a[(j, j)] > 0.0).then(|| var.sqrt() * v.scale);
        let value = params[v.p];
        // An effect parameter at its lower bound is simply "off" (0, or the relaxation floor).
        let off_at_lo = EffectDef::owning(v.p).is_some() && (v.value(v.lo) == 0.0 || v.p == P::RelaxationLength);
        let at_bound = (z[j] - v.hi).abs() < 1e-9 || ((z[j] - v.lo).abs() < 1e-9 && !off_at_lo);
        fitted.push(FittedParam {
            name: v.p.name(),
            effect: EffectDef::owning(v.p).map(|e| e.name),
            start: start[v.p],
            value,
            std,
            ci95: std.map(|s| [value - 1.96 * s, value + 1.96 * s]),
            bounds: [v.value(v.lo), v.value(v.hi)],
            at_bound,
        });
    }
    let mut corr = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..n {
            let d = (cov[(i, i)] * cov[(j, j)]).sqrt();
            corr[i][j] = if d > 0.0 && d.is_finite() {
                (cov[(i, j)] / d).clamp(-1.0, 1.0)
            } else if i == j {
                1.0
            } else {
                0.0
            };
        }
    }
    // The Pacejka case has its own, more specific warning (`structural_warnings`).
    let mut warnings = correlation_warnings(&pb.vars, &corr, &linear_tyre_pacejka(free, start));
    for (j, v) in pb.vars.iter().enumerate() {
        if a[(j, j)] == 0.0 {
            let sig_name = match (signals.lat_acc, signals.torque) {
                (true, false) => "the lateral response",
                (false, true) => "the torque",
                _ => "the fitted signals",
            };
            warnings.push(format!("{} does not change {sig_name} of these recordings at all, so it was not fitted", v.p.name()));
        }
    }
    let empty = Rms::NONE;
    Ok(FitResult {
        params,
        free: fitted,
        rms_before: empty,
        rms_after: empty,
        history: Vec::new(),
        correlation: corr,
        warnings,
        status,
        cost: s,
        residuals: m,
        kappa,
        noise: data.noise,
        mode: if step == "joint" { FitMode::Joint } else { FitMode::TwoStep },
    })
}

/// The linearised gain of adding one group of parameters (an effect) to a converged fit.
#[derive(Clone, Debug, PartialEq)]
pub struct Score {
    /// Predicted fall of the weighted cost S when the group is fitted jointly with the base
    /// parameters, by one Gauss-Newton step from the fit (0 when the step leaves the effect's box
    /// through its "off" side).
    pub delta_cost: f64,
    /// The group's parameter values after that step (clamped into the box), SI units.
    pub values: Vec<(P, f64)>,
    /// Where a refit of the group should start: of the fitted point with the group off (where off
    /// is inside the box), with the group at `values`, the whole Gauss-Newton point (base parameters
    /// moved too) and the group at its typical size, the one with the lowest cost (checked by
    /// replaying: a linear step can overshoot). Infinite cost: not checked.
    pub start: Params,
    pub start_cost: f64,
}

/// One Jacobian at a fitted point, scoring several candidate groups at once.
#[derive(Clone, Debug, PartialEq)]
pub struct Screening {
    pub cost: f64,
    pub residuals: usize,
    /// Long-run variance factor of the residual at the fitted point.
    pub kappa: f64,
    pub scores: Vec<Score>,
}

/// Score candidate parameter groups at a fitted point (the Lagrange-multiplier idea: how much would
/// the cost fall if each group were freed as well). Base parameters get forward-difference columns
/// at the point; an effect parameter gets the secant from "off" (its zero) to its typical size,
/// since some effects cannot be linearised at zero (the relaxed tyre's rate vx/sigma is unbounded
/// there, and small relaxation lengths couple with the rack mode). Then for each group
/// dS = g' A^-1 g over base + group minus the same over the base alone (A = J'J, g = J'r), the
/// Gauss-Newton prediction of a joint refit: exact for effects that enter linearly (friction,
/// inertia, offsets, ...), a first-order estimate for the others. All replays run in parallel.
/// The warm starts (`Score::start`) of the `verify_top` groups of largest predicted gain are
/// checked by replay; the others keep the fitted point.
pub fn screen(
    data: &FitData,
    params: &Params,
    base_free: &[P],
    groups: &[Vec<P>],
    cfg: &FitConfig,
    verify_top: usize,
) -> Result<Screening, FitError> {
    let base_vars: Vec<Scaled> = base_free.iter().map(|&p| Scaled::new(p, params[p])).collect();
    let effect_params: Vec<P> = {
        let mut v: Vec<P> = Vec::new();
        for &p in groups.iter().flatten() {
            if !v.contains(&p) && !base_free.contains(&p) {
                v.push(p);
            }
        }
        v
    };
    let effect_vars: Vec<Scaled> = effect_params.iter().map(|&p| Scaled::new(p, 0.0)).collect();
    let mut all_vars = base_vars.clone();
    all_vars.extend(effect_vars.iter().copied());
    let dt = integration_step(params, &all_vars, cfg.dt, data.max_speed_mps())?;
    let pb = Problem {
        data,
        base: *params,
        vars: base_vars,
        mode: SteeringMode::Compliant,
        signals: Signals::ALL.without_yaw_rate(!cfg.use_yaw_rate),
        dt,
        wheelbase: None,
    };
    let z = vec![0.0; base_free.len()];
    let r = pb.residual(&z)?;
    let mut cols = pb.jacobian(&z, &r);
    // Secant columns, per unit of typical size.
    let secant_sets: Vec<Params> = effect_vars.iter().map(|v| params.with(v.p, v.scale)).collect();
    for res in pb.residuals(&secant_sets) {
        cols.push(match res {
            Ok(rt) if rt.len() == r.len() => rt.iter().zip(&r).map(|(a, b)| a - b).collect(),
            // Not simulable at its typical size: the effect cannot be scored.
            _ => vec![0.0; r.len()],
        });
    }
    let (a, g) = normal_equations(&cols, &r);
    let gain = |idx: &[usize]| -> (f64, Vec<f64>) {
        let m = idx.len();
        let sub = DMatrix::from_fn(m, m, |i, j| a[(idx[i], idx[j])]);
        let gv = DVector::from_iterator(m, idx.iter().map(|&i| g[i]));
        let step = -(pseudo_inverse(&sub) * &gv);
        (-(gv.dot(&step)), step.iter().copied().collect())
    };
    let nb = base_free.len();
    let base_idx: Vec<usize> = (0..nb).collect();
    let (base_gain, _) = gain(&base_idx);
    let s0 = cost(&r);
    // Per group: predicted gain, and the trial starts (effect only, whole Gauss-Newton point, the
    // effect at its typical size).
    let mut scores = Vec::with_capacity(groups.len());
    let mut trials_of: Vec<[Params; 3]> = Vec::with_capacity(groups.len());
    for grp in groups {
        let gi: Vec<usize> = grp.iter().filter_map(|p| effect_params.iter().position(|q| q == p)).map(|k| nb + k).collect();
        let mut idx = base_idx.clone();
        idx.extend(gi.iter().copied());
        let (total, step) = gain(&idx);
        let mut delta = (total - base_gain).max(0.0);
        let mut values = Vec::new();
        let (mut only, mut typical) = (*params, *params);
        for (k, &j) in gi.iter().enumerate() {
            let v = &effect_vars[j - nb];
            // z counts from "off" (0) in units of the typical size.
            let zj = step[nb + k];
            let value = (zj * v.scale).clamp(v.value(v.lo), v.value(v.hi));
            // A one-sided effect asked to go below "off" explains nothing.
            if zj < 0.0 && v.value(v.lo) >= 0.0 && gi.len() == 1 {
                delta = 0.0;
            }
            values.push((v.p, value));
            only[v.p] = value;
            typical[v.p] = v.scale;
        }
        let mut full = only;
        for (k, v) in pb.vars.iter().enumerate() {
            full[v.p] = v.value(step[k].clamp(v.lo, v.hi));
        }
        trials_of.push([only, full, typical]);
        // Without a check the refit starts from the fitted point (the effect at its box's floor).
        scores.push(Score { delta_cost: delta, values, start: *params, start_cost: f64::INFINITY });
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[b].delta_cost.total_cmp(&scores[a].delta_cost));
    let checked: Vec<usize> = order.into_iter().take(verify_top).filter(|&k| scores[k].delta_cost > 0.0).collect();
    let sets: Vec<Params> = checked.iter().flat_map(|&k| trials_of[k]).collect();
    let trials = pb.residuals(&sets);
    for (c, &k) in checked.iter().enumerate() {
        let sc = &mut scores[k];
        // The fitted point itself is a candidate start only where the effect can be exactly off.
        let off_ok = groups[k].iter().all(|&p| Scaled::new(p, 0.0).reference == 0.0);
        if off_ok {
            sc.start_cost = s0;
        }
        for t in 0..3 {
            if let Ok(rt) = &trials[3 * c + t] {
                let trial_cost = cost(rt);
                if trial_cost < sc.start_cost {
                    sc.start_cost = trial_cost;
                    sc.start = sets[3 * c + t];
                }
            }
        }
    }
    Ok(Screening { cost: s0, residuals: r.len(), kappa: residual_kappa(&pb, &r), scores })
}

/// Long-run variance factor of a scaled residual, pooled over runs and signals.
fn residual_kappa(pb: &Problem, r: &[f64]) -> f64 {
    let segments: Vec<&[f64]> = pb.segments().into_iter().map(|(_, _, range)| &r[range]).collect();
    residual::long_run_variance_factor(&segments, residual::KAPPA_MAX_LAG)
}

/// J^T J and J^T r from Jacobian columns.
fn normal_equations(cols: &[Vec<f64>], r: &[f64]) -> (DMatrix<f64>, Vec<f64>) {
    let n = cols.len();
    let mut a = DMatrix::<f64>::zeros(n, n);
    let pairs: Vec<(usize, usize)> = (0..n).flat_map(|i| (i..n).map(move |j| (i, j))).collect();
    let dots: Vec<f64> = pairs.par_iter().map(|&(i, j)| cols[i].iter().zip(&cols[j]).map(|(x, y)| x * y).sum()).collect();
    for (&(i, j), d) in pairs.iter().zip(dots) {
        a[(i, j)] = d;
        a[(j, i)] = d;
    }
    let g: Vec<f64> = cols.par_iter().map(|c| c.iter().zip(r).map(|(x, y)| x * y).sum()).collect();
    (a, g)
}

/// Moore-Penrose inverse of a symmetric positive semi-definite matrix (directions the data do not
/// determine get zero weight instead of an overflow).
fn pseudo_inverse(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    if n == 0 {
        return DMatrix::zeros(0, 0);
    }
    // Equilibrate first so the cut-off is relative to each variable's own scale.
    let d: Vec<f64> = (0..n).map(|i| if a[(i, i)] > 0.0 { 1.0 / a[(i, i)].sqrt() } else { 0.0 }).collect();
    let mut b = a.clone();
    for i in 0..n {
        for j in 0..n {
            b[(i, j)] *= d[i] * d[j];
        }
    }
    let eig = b.symmetric_eigen();
    let lmax = eig.eigenvalues.iter().fold(0.0f64, |m, &v| m.max(v));
    let mut inv = DMatrix::<f64>::zeros(n, n);
    for k in 0..n {
        let l = eig.eigenvalues[k];
        if l > 1e-12 * lmax {
            let v = eig.eigenvectors.column(k);
            inv += (v * v.transpose()) / l;
        }
    }
    for i in 0..n {
        for j in 0..n {
            inv[(i, j)] *= d[i] * d[j];
        }
    }
    inv
}

/// One warning per group of parameters whose estimates are correlated beyond 0.95, except groups
/// that lie within `explained` (already warned about).
fn correlation_warnings(vars: &[Scaled], corr: &[Vec<f64>], explained: &[P]) -> Vec<String> {
    let n = vars.len();
    let mut group: Vec<usize> = (0..n).collect();
    fn root(g: &mut [usize], i: usize) -> usize {
        let mut i = i;
        while g[i] != i {
            g[i] = g[g[i]];
            i = g[i];
        }
        i
    }
    for (i, row) in corr.iter().enumerate() {
        for (j, c) in row.iter().enumerate().skip(i + 1) {
            if c.abs() > CORRELATION_WARNING {
                let (a, b) = (root(&mut group, i), root(&mut group, j));
                group[a] = b;
            }
        }
    }
    let mut out = Vec::new();
    for g in 0..n {
        let members: Vec<usize> = (0..n).filter(|&i| root(&mut group, i) == g).collect();
        if members.len() < 2 || members.iter().all(|&i| explained.contains(&vars[i].p)) {
            continue;
        }
        let worst = members
            .iter()
            .flat_map(|&i| members.iter().map(move |&j| (i, j)))
            .filter(|(i, j)| i < j)
            .map(|(i, j)| corr[i][j].abs())
            .fold(0.0, f64::max);
        let list = members.iter().map(|&i| vars[i].p.name()).collect::<Vec<_>>().join(", ");
        out.push(format!(
            "the data cannot tell {list} apart (correlation {worst:.3}): only a combination of them is determined; fix all but one, or add runs that separate them (other speeds or cone distances)"
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boxes_and_scaling() {
        let s = Scaled::new(P::PinionRadius, 0.011);
        assert!((s.value(s.lo) - 0.0055).abs() < 1e-12 && (s.value(s.hi) - 0.0165).abs() < 1e-12);
        let f = Scaled::new(P::FrictionTorque, 0.0);
        assert_eq!(f.value(f.lo), 0.0);
        assert!((f.value(f.hi) - 3.0).abs() < 1e-12);
        let o = Scaled::new(P::AccelOffset, 0.0);
        assert!(o.value(o.lo) < 0.0);
        let r = Scaled::new(P::RelaxationLength, 0.0);
        assert_eq!(r.value(0.0), MIN_RELAXATION_M);
    }

    #[test]
    fn pseudo_inverse_of_a_singular_matrix() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        let p = pseudo_inverse(&a);
        let back = &a * &p * &a;
        assert!((back - a).abs().max() < 1e-9);
    }

    #[test]
    fn lateral_classification() {
        assert!(is_lateral(P::YawInertia) && is_lateral(P::PinionRadius) && is_lateral(P::AngleOffset) && is_lateral(P::RollGradient));
        assert!(!is_lateral(P::AssistGain) && !is_lateral(P::TorqueOffset) && !is_lateral(P::FrictionTorque) && !is_lateral(P::SteerTrail));
    }
}
