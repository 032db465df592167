//! Time-domain fit of the model to recordings (MODEL.md §11, paper section 3.3).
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
//!   factor (`stats::long_run_variance_factor`): a residual that is not white carries fewer
//!   independent samples than it has, and plain least squares would claim intervals too narrow.
//!   95 % intervals are +-1.96 standard deviations.
//! - Warnings name parameters the data cannot tell apart (|correlation| > 0.95), and the structural
//!   case MODEL.md §11 points out: the linear tyre sees the three Pacejka coefficients only through
//!   mu(alpha_ref).
//!
//! Two-step mode (the paper's): step A fits the lateral parameters on ay alone with the kinematic
//! steering of MODEL.md §11 (delta = theta Rs/Larm); step B fits the steering parameters on Td alone with
//! the compliant steering, starting from step A's result.

mod bounds;
pub mod calibration;
mod covariance;
mod data;
pub mod feel;
pub mod free_set;
mod problem;
mod solver;
pub mod validate;
pub mod zero_points;

use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

use crate::model::{Group, Params, SteeringMode, G, P};
pub use bounds::{is_log_scale, physical_range, search_range};
pub(crate) use covariance::{normal_equations, pseudo_inverse, residual_kappa};
pub use data::{estimate_noise, Excluded, FitData, FitRun, NoiseLevels};
pub use free_set::{fit_default, Held};
pub(crate) use problem::integration_step;
pub(crate) use problem::{cost, Problem, Scaled};
pub use problem::{rms, rms_of_simulation, rms_of_simulation_in_nm, simulate, Rms, Signals, Simulation};
use solver::run_lm;
pub use zero_points::Prior;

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

/// Smallest relaxation length a fit tries, m ("off" for the fit: a lag of 3 ms at 60 km/h), the
/// `fit_min` of `relaxation_length`. The relaxed slip angles decay at the rate vx/sigma, which the
/// replay step must resolve (see `integration_step`); near sigma = 0 that rate is unbounded and
/// finite differences there would measure the integrator, not the tyre.
pub const MIN_RELAXATION_M: f64 = crate::model::effects::tyre_relaxation::MIN_FITTED_RELAXATION_M;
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
    /// Fit the torque where a run recorded it (off: the lateral response alone, for a drive where
    /// the driver did not steer, e.g. a driver-assistance system did).
    pub use_torque: bool,
    /// Search ranges the user tightened, (parameter, low, high) in SI units; the others search
    /// their physical range (`ParamDef::search`).
    pub bounds: Vec<(P, f64, f64)>,
    /// Parameters held at their start, with the reason (`free_set::choose`): never fitted, even
    /// when their effect is on, and reported in the result.
    pub held: Vec<Held>,
    /// Priors on free parameters (the zero points from the straights, `zero_points::priors`).
    pub priors: Vec<Prior>,
    /// Sentences on how the free set was chosen, reported with the warnings.
    pub notes: Vec<String>,
    /// What each signal's residual is divided by, when not the data's noise levels: a default fit
    /// weighs a signal the model cannot follow down to its misfit (`free_set::fit_default`).
    pub weights: Option<NoiseLevels>,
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
            use_torque: true,
            bounds: Vec::new(),
            held: Vec::new(),
            priors: Vec::new(),
            notes: Vec::new(),
            weights: None,
        }
    }
}

/// One accepted iteration (iteration 0 is the start), for the live error plot.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Iteration {
    pub iteration: usize,
    /// "joint", "A" (lateral, kinematic steering) or "B" (steering).
    pub step: &'static str,
    /// NaN when no run has a lateral-acceleration channel.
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
    /// 95 % interval (on the log scale for positive quantities, so never below zero); None when
    /// the parameter is not determined.
    pub ci95: Option<[f64; 2]>,
    /// False when the data cannot determine it: its 95 % interval would be wider than its search
    /// range (or the data do not change with it at all).
    pub determined: bool,
    /// Searched on the log scale.
    pub log_scale: bool,
    /// Search range.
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
    /// What the fit found for each sensor calibration term, one sentence each.
    pub calibration: Vec<String>,
    /// Parameters held at their start and why (the default free set's choice).
    pub held: Vec<Held>,
    /// The priors the fit used (zero points from the straights).
    pub priors: Vec<Prior>,
}

impl FitResult {
    pub fn value(&self, p: P) -> f64 {
        self.params[p]
    }
}

/// Callback for each accepted iteration (live plots); called on the fitting thread.
pub type Observer<'a> = &'a mut dyn FnMut(&Iteration);

/// Is a parameter fitted in step A (lateral response, on ay) of the two-step mode?
/// Base parameters: the vehicle's, the tyres' and the steering ratio's; effect parameters: as
/// their declaration says (`ParamDef::lateral`).
pub fn is_lateral(p: P) -> bool {
    if !p.is_base() {
        return p.def().lateral;
    }
    matches!(p, P::PinionRadius | P::SteeringArm) || matches!(p.def().group, Group::Vehicle | Group::Tyre)
}

/// The free set actually fitted: the requested parameters, plus the parameters of every effect that
/// is on in the start set and the base parameters it makes identifiable (`EffectDef::companions`:
/// an effect the user switched on is part of the model and is fitted with it), without
/// duplicates, in the order given.
pub fn effective_free(start: &Params, requested: &[P]) -> Vec<P> {
    effective_free_holding(start, requested, &[])
}

/// As [`effective_free`], leaving out the parameters `held` (by name).
fn effective_free_holding(start: &Params, requested: &[P], held: &[Held]) -> Vec<P> {
    let mut free: Vec<P> = Vec::new();
    for &p in requested {
        if !free.contains(&p) {
            free.push(p);
        }
    }
    for e in crate::model::effects::all_effects().filter(|e| e.is_on(start)) {
        for &p in e.params.iter().chain(e.companions) {
            if !free.contains(&p) && !held.iter().any(|h| h.name == p.name()) {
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
    let mut free = effective_free_holding(start, &cfg.free, &cfg.held);
    for p in calibration::required_terms(data).into_iter().filter(|_| cfg.use_torque) {
        if !free.contains(&p) && !cfg.held.iter().any(|h| h.name == p.name()) {
            free.push(p);
        }
    }
    if free.is_empty() {
        return Err(FitError::Input("no free parameters to fit".into()));
    }
    for &p in &free {
        if matches!(p, P::CorneringSlipRef) {
            return Err(FitError::Input("cornering_slip_ref only relabels the tyre curve; fit pacejka_d instead".into()));
        }
    }
    let rms_dt = {
        let vars: Vec<Scaled> = free.iter().map(|&p| Scaled::new(p, start[p], &cfg.bounds)).collect();
        integration_step(start, &vars, cfg.dt, data.max_speed_mps())?
    };
    // A torque channel in raw counts: start its scale at the least-squares gain, in the right decade.
    let mut start = *start;
    if free.contains(&P::TorqueGainLog) && start[P::TorqueGainLog] == 0.0 {
        if let Some(g) = calibration::initial_torque_gain_log(data, &start, rms_dt) {
            start[P::TorqueGainLog] = g.clamp(P::TorqueGainLog.def().min, P::TorqueGainLog.def().max);
        }
    }
    let start = &start;
    let rms_before = rms(data, start, rms_dt)?;
    let mut warnings = cfg.notes.clone();
    warnings.extend(structural_warnings(&free, start));
    if free.contains(&P::EffectiveCgHeight) {
        let without = data.runs.iter().filter(|r| !r.input.ax_measured).count();
        if without > 0 {
            warnings.push(format!(
                "{without} of {} recording(s) log no longitudinal accelerometer: the load transfer follows the speed's derivative there, so a road's grade reads as acceleration and effective_cg_height absorbs it",
                data.runs.len()
            ));
        }
    }
    let mut history = Vec::new();
    let mut observer = observer;
    let result = match cfg.mode {
        FitMode::Joint => run_lm(
            data,
            start,
            &free,
            SteeringMode::Compliant,
            Signals { torque: cfg.use_torque, ..Signals::ALL }.without_yaw_rate(!cfg.use_yaw_rate),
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
            if !steer.is_empty() && !cancel.load(Ordering::Relaxed) && cfg.use_torque {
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
    let held = cfg.held.clone();
    let priors = cfg.priors.iter().filter(|q| free.contains(&q.param)).copied().collect();
    let mut out = FitResult { rms_before, rms_after, history, warnings, held, priors, ..result };
    let (found, flags) = calibration::findings(&out, data);
    out.calibration = found;
    out.warnings.extend(flags);
    out.warnings.extend(implausible(&out));
    Ok(out)
}

/// A sentence for each fitted parameter outside the band a car has (`ParamDef::plausible`): the
/// value absorbs something the model lacks, as a zero point far from zero does.
fn implausible(res: &FitResult) -> Vec<String> {
    res.free
        .iter()
        .filter_map(|f| {
            let p = P::from_name(f.name)?;
            let (lo, hi, what) = (p.def().plausible?)(&res.params);
            let v = res.params[p];
            (v < lo || v > hi).then(|| {
                format!(
                    "{} = {} {} is outside what a car has ({}: {} to {} {}): it stands in for something the model lacks, not for a measurement of the car",
                    f.name,
                    sig(v),
                    p.def().unit,
                    what,
                    sig(lo),
                    sig(hi),
                    p.def().unit
                )
            })
        })
        .collect()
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
        calibration: Vec::new(),
        held: Vec::new(),
        priors: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lateral_classification() {
        assert!(is_lateral(P::YawInertia) && is_lateral(P::PinionRadius) && is_lateral(P::AngleOffset) && is_lateral(P::RollGradient));
        assert!(!is_lateral(P::AssistGain) && !is_lateral(P::TorqueOffset) && !is_lateral(P::FrictionTorque) && !is_lateral(P::SteerTrail));
    }
}
