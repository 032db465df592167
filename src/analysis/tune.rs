//! Comparison of a car with the model at the metric level (paper section 5.1, Fig. 11) and the
//! guided tuning step (the paper's Sim nominal -> Sim A -> Sim B, made systematic).
//!
//! Comparison: every recorded run of the car gives its metrics at its mean speed and cone distance;
//! the model drives the same course at those same mean speeds ("the test speed used for the
//! simulation was the mean speed from the recorded tests"); RMS errors are reported per metric
//! (steering sensitivity and lat. acc. range over all runs, torque gradient per cone distance).
//!
//! Proposal: the metric residuals, each metric scaled by its current RMS error (floored by the
//! recordings' repeatability) so that every metric's relative improvement weighs alike, are
//! matched by a linear model built from the sensitivity of every tunable Table 5 parameter at the
//! recorded conditions (the sensitivity table used as a Jacobian, one +10 % finite difference per
//! parameter). The step uses the smallest subset of at most three parameters that does the job
//! (exhaustive search over subsets; one more parameter only if it removes another 10 % of the
//! misfit), each bounded to +-35 % per step. When every metric's error is already
//! at the repeatability of the recordings, the proposal is "no change needed".

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

use super::evaluate::{evaluate_course, CourseResult};
use crate::data::Recording;
use crate::metrics::{self, fit_over_speed, Metrics};
use crate::model::{Params, P, TABLE5};
use crate::sim::{Course, SimConfig};

/// Parameters a tuning step may change: Table 5 without the mass (a car is weighed, not tuned;
/// letting the mass absorb a torque mismatch would make the simulator's dynamics wrong).
pub fn tunable() -> Vec<P> {
    TABLE5.iter().copied().filter(|&p| p != P::Mass).collect()
}

/// Largest change of one parameter in one step, fraction.
pub const MAX_STEP: f64 = 0.35;
/// At most this many parameters change in one step.
pub const MAX_PARAMS_PER_STEP: usize = 3;
/// A parameter enters the step only if it removes this fraction of the initial misfit.
pub const MIN_GAIN: f64 = 0.10;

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

/// Cut-off above which the recorded lateral acceleration is taken to be sensor noise, Hz.
const NOISE_BAND_HZ: f64 = 10.0;

/// Standard deviation of the white noise on a recording's lateral acceleration, estimated from
/// its content above 10 Hz (a car's lateral acceleration has none in a lane change) and scaled by
/// the share of white noise that the same high-pass lets through (computed on a unit white
/// sequence of the same length and rate, so no closed-form filter algebra is needed). 0 when the
/// rate is too low to tell.
pub fn lat_acc_noise_std(rec: &Recording) -> f64 {
    use crate::signal::{butterworth, resample};
    let n = rec.len();
    if n < 64 || !resample::is_uniform(&rec.time_s, 1e-3) {
        return 0.0;
    }
    let fs = (n - 1) as f64 / (rec.time_s[n - 1] - rec.time_s[0]);
    if fs < 4.0 * NOISE_BAND_HZ {
        return 0.0;
    }
    let hp_std = |x: &[f64]| -> Option<f64> {
        let lp = butterworth::lowpass_zero_phase(x, fs, NOISE_BAND_HZ).ok()?;
        let d: Vec<f64> = x.iter().zip(&lp).map(|(a, b)| a - b).collect();
        Some(rms(&d))
    };
    let mut rng = crate::synth::Rng::new(0x5EED);
    let unit: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    match (hp_std(&rec.lat_acc_mps2), hp_std(&unit)) {
        (Some(a), Some(u)) if u > 0.0 => a / u,
        _ => 0.0,
    }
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
        m.insert("steering_sensitivity".to_string(), self.steering_sensitivity);
        for (b, v) in &self.torque_gradient {
            m.insert(format!("torque_gradient_b{b}"), *v);
        }
        m.insert("lat_acc_range".to_string(), self.lat_acc_range);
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

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    }
}

fn b_key(b: f64) -> u32 {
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
fn compare_cancellable(params: &Params, runs: &[CarRun], cfg: &SimConfig, ctl: Control<'_>) -> Result<Comparison, String> {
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
                    let mut rng = crate::synth::Rng::new(0xA11CE ^ (i as u64) << 8 ^ k);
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

/// Which metric a residual entry belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Group {
    Sensitivity,
    Torque,
    Range,
}

/// The scaled residual vector (model - car) and each entry's group, plus per-group scales.
struct Residuals {
    e: Vec<f64>,
    group: Vec<Group>,
}

fn scaled_values(runs: &[RunComparison], model_side: bool, scale: &Scales) -> (Vec<f64>, Vec<Group>) {
    let mut e = Vec::new();
    let mut g = Vec::new();
    let pick = |r: &RunComparison| if model_side { r.simulated.metrics.clone() } else { r.run.metrics.clone() };
    for r in runs {
        e.push(pick(r).steering_sensitivity_g_per_100deg / scale.ss);
        g.push(Group::Sensitivity);
    }
    for r in runs.iter().filter(|r| r.run.metrics.torque_gradient_nm_per_g.is_some()) {
        e.push(pick(r).torque_gradient_nm_per_g.unwrap_or(0.0) / scale.tg);
        g.push(Group::Torque);
    }
    for r in runs {
        e.push(pick(r).lat_acc_range_g / scale.range);
        g.push(Group::Range);
    }
    (e, g)
}

/// Scale of each metric's residuals, fixed for one proposal. Each metric is divided by
/// sqrt(n) x its current RMS error, so that every metric's *relative* improvement weighs alike
/// (the goal is to cut every RMS error, not only the largest in absolute terms). The RMS error is
/// floored by the recordings' repeatability and by 0.5 % of the metric's typical value, so a
/// metric already at noise level is not chased.
struct Scales {
    ss: f64,
    tg: f64,
    range: f64,
}

impl Scales {
    fn of(c: &Comparison) -> Scales {
        let runs = &c.runs;
        let raw = |g: Group| -> (Vec<f64>, Vec<f64>) {
            runs.iter()
                .filter_map(|r| {
                    let (m, k) = (&r.simulated.metrics, &r.run.metrics);
                    match g {
                        Group::Sensitivity => Some((m.steering_sensitivity_g_per_100deg, k.steering_sensitivity_g_per_100deg)),
                        Group::Torque => Some((m.torque_gradient_nm_per_g?, k.torque_gradient_nm_per_g?)),
                        Group::Range => Some((m.lat_acc_range_g, k.lat_acc_range_g)),
                    }
                })
                .unzip()
        };
        let scale = |g: Group| {
            let (sim, rec) = raw(g);
            let err: Vec<f64> = sim.iter().zip(&rec).map(|(a, b)| a - b).collect();
            let noise = repeat_sd(c, g);
            let s = rms(&err).max(noise).max(0.005 * rms(&rec));
            (s * (err.len().max(1) as f64).sqrt()).max(1e-12)
        };
        Scales { ss: scale(Group::Sensitivity), tg: scale(Group::Torque), range: scale(Group::Range) }
    }
}

/// Runs grouped into repeats of one condition: same cone distance, mean speeds within 4 km/h (the
/// paper drove every condition twice).
fn repeat_groups(c: &Comparison) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, rc) in c.runs.iter().enumerate() {
        let r = &rc.run;
        match groups.iter_mut().find(|g| {
            let q = &c.runs[g[0]].run;
            b_key(q.cone_distance_m) == b_key(r.cone_distance_m) && (q.metrics.mean_speed_kmh - r.metrics.mean_speed_kmh).abs() < 4.0
        }) {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// Standard deviation of the residual (model - car) of one metric within repeats: what noise alone
/// leaves between runs the model treats as one condition. 0 without repeats.
fn repeat_sd(c: &Comparison, g: Group) -> f64 {
    let resid = |i: usize| -> Option<f64> {
        let (m, k) = (&c.runs[i].simulated.metrics, &c.runs[i].run.metrics);
        match g {
            Group::Sensitivity => Some(m.steering_sensitivity_g_per_100deg - k.steering_sensitivity_g_per_100deg),
            Group::Torque => Some(m.torque_gradient_nm_per_g? - k.torque_gradient_nm_per_g?),
            Group::Range => Some(m.lat_acc_range_g - k.lat_acc_range_g),
        }
    };
    let (mut ss, mut dof) = (0.0, 0usize);
    for grp in repeat_groups(c) {
        let v: Vec<f64> = grp.iter().filter_map(|&i| resid(i)).collect();
        if v.len() > 1 {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            ss += v.iter().map(|x| (x - m).powi(2)).sum::<f64>();
            dof += v.len() - 1;
        }
    }
    if dof > 0 {
        (ss / dof as f64).sqrt()
    } else {
        0.0
    }
}

fn residuals(c: &Comparison, scale: &Scales) -> Residuals {
    let (m, group) = scaled_values(&c.runs, true, scale);
    let (r, _) = scaled_values(&c.runs, false, scale);
    Residuals { e: m.iter().zip(&r).map(|(a, b)| a - b).collect(), group }
}

/// One proposed parameter change.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Change {
    pub parameter: &'static str,
    #[serde(skip)]
    pub id: P,
    /// Relative change, percent.
    pub pct: f64,
    pub reason: String,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Proposal {
    pub changes: Vec<Change>,
    /// True when the model already matches the car within the repeatability of the recordings.
    pub no_change_needed: bool,
    /// One paragraph for the user.
    pub summary: String,
    /// Misfit (sum of squared scaled residuals) now, predicted after the step, and the floor the
    /// repeatability of the recordings allows.
    pub misfit: f64,
    pub predicted_misfit: f64,
    pub noise_floor: f64,
}

/// Misfit floor from the recordings' own repeatability: the expected misfit if the model were
/// right and only run-to-run noise remained (repeat variance of each metric x its entries).
fn noise_floor(c: &Comparison, scale: &Scales) -> f64 {
    let res = residuals(c, scale);
    let sd = |g: Group| match g {
        Group::Sensitivity => repeat_sd(c, g) / scale.ss,
        Group::Torque => repeat_sd(c, g) / scale.tg,
        Group::Range => repeat_sd(c, g) / scale.range,
    };
    res.group.iter().map(|&g| sd(g).powi(2)).sum()
}

/// All subsets of `items` with `k` elements, in lexicographic order.
fn subsets(items: &[usize], k: usize) -> Vec<Vec<usize>> {
    if k == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for (i, &first) in items.iter().enumerate() {
        for mut rest in subsets(&items[i + 1..], k - 1) {
            rest.insert(0, first);
            out.push(rest);
        }
    }
    out
}

/// Bounded least squares on a parameter subset: unconstrained solve, clamp what exceeds the box,
/// fix it and re-solve the rest (a small active-set loop; subsets have at most three columns).
fn bounded_ls(j: &DMatrix<f64>, e: &DVector<f64>, cols: &[usize]) -> (Vec<f64>, f64) {
    let mut x = vec![0.0; cols.len()];
    let mut fixed = vec![false; cols.len()];
    for _ in 0..=cols.len() {
        let free: Vec<usize> = (0..cols.len()).filter(|&k| !fixed[k]).collect();
        let mut target = -e.clone();
        for (k, &c) in cols.iter().enumerate() {
            if fixed[k] {
                target -= j.column(c) * x[k];
            }
        }
        if !free.is_empty() {
            let a = DMatrix::from_fn(j.nrows(), free.len(), |i, k| j[(i, cols[free[k]])]);
            let ata = a.transpose() * &a + DMatrix::identity(free.len(), free.len()) * 1e-9;
            let sol = ata.lu().solve(&(a.transpose() * &target)).unwrap_or_else(|| DVector::zeros(free.len()));
            for (k, &f) in free.iter().enumerate() {
                x[f] = sol[k];
            }
        }
        let mut changed = false;
        for k in 0..cols.len() {
            if !fixed[k] && x[k].abs() > MAX_STEP {
                x[k] = MAX_STEP.copysign(x[k]);
                fixed[k] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let mut r = e.clone();
    for (k, &c) in cols.iter().enumerate() {
        r += j.column(c) * x[k];
    }
    (x, r.norm_squared())
}

/// RMS error (model - car) and RMS recorded value of one metric.
fn group_rms_and_typical(c: &Comparison, g: Group) -> (f64, f64) {
    let (err, rec): (Vec<f64>, Vec<f64>) = c
        .runs
        .iter()
        .filter_map(|r| {
            let (m, k) = (&r.simulated.metrics, &r.run.metrics);
            match g {
                Group::Sensitivity => {
                    Some((m.steering_sensitivity_g_per_100deg - k.steering_sensitivity_g_per_100deg, k.steering_sensitivity_g_per_100deg))
                }
                Group::Torque => Some((m.torque_gradient_nm_per_g? - k.torque_gradient_nm_per_g?, k.torque_gradient_nm_per_g?)),
                Group::Range => Some((m.lat_acc_range_g - k.lat_acc_range_g, k.lat_acc_range_g)),
            }
        })
        .unzip();
    (rms(&err), rms(&rec))
}

fn group_mean_rel_error(c: &Comparison, g: Group) -> f64 {
    let v: Vec<f64> = c
        .runs
        .iter()
        .filter_map(|r| {
            let (m, k) = (&r.simulated.metrics, &r.run.metrics);
            match g {
                Group::Sensitivity => Some(m.steering_sensitivity_g_per_100deg / k.steering_sensitivity_g_per_100deg - 1.0),
                Group::Torque => Some(m.torque_gradient_nm_per_g? / k.torque_gradient_nm_per_g? - 1.0),
                Group::Range => Some(m.lat_acc_range_g / k.lat_acc_range_g - 1.0),
            }
        })
        .collect();
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Propose the next tuning step from the current parameters and their comparison with the car.
pub fn propose(params: &Params, current: &Comparison, cfg: &SimConfig, ctl: Control<'_>) -> Result<Proposal, String> {
    let runs: Vec<CarRun> = current.runs.iter().map(|r| r.run.clone()).collect();
    let scale = Scales::of(current);
    let res = residuals(current, &scale);
    let e = DVector::from_vec(res.e.clone());
    let misfit = e.norm_squared();
    let floor = noise_floor(current, &scale);
    // Jacobian: +10 % on each Table 5 parameter, all runs, in parallel.
    const H: f64 = 0.10;
    let tunable = tunable();
    let columns: Vec<Vec<f64>> = tunable
        .par_iter()
        .map(|&p| {
            let mut q = *params;
            q[p] *= 1.0 + H;
            let c = compare_cancellable(&q, &runs, cfg, ctl)?;
            let (m, _) = scaled_values(&c.runs, true, &scale);
            let (m0, _) = scaled_values(&current.runs, true, &scale);
            Ok(m.iter().zip(&m0).map(|(a, b)| (a - b) / H).collect())
        })
        .collect::<Result<_, String>>()?;
    let j = DMatrix::from_fn(e.len(), tunable.len(), |i, k| columns[k][i]);

    // Best subset of each size up to three, searched exhaustively (165 tiny solves at most):
    // greedy forward selection misses pairs whose members help little alone but much together
    // (the assist threshold and gain trade against each other). A larger subset is taken only when
    // it removes at least MIN_GAIN of the misfit more than the smaller one.
    let usable: Vec<usize> = (0..tunable.len()).filter(|&k| j.column(k).norm() > 1e-9).collect();
    let mut chosen: Vec<usize> = Vec::new();
    let mut best_x = Vec::new();
    let mut cost = misfit;
    for size in 1..=MAX_PARAMS_PER_STEP.min(usable.len()) {
        let mut best: Option<(Vec<usize>, Vec<f64>, f64)> = None;
        for subset in subsets(&usable, size) {
            let (x, c) = bounded_ls(&j, &e, &subset);
            if best.as_ref().is_none_or(|b| c < b.2) {
                best = Some((subset, x, c));
            }
        }
        match best {
            Some((subset, x, c)) if cost - c >= MIN_GAIN * misfit => {
                chosen = subset;
                best_x = x;
                cost = c;
            }
            _ => break,
        }
    }
    // At the floor when every metric's RMS error is within twice the scatter of repeated runs (or
    // below 0.5 % of the metric's typical value): nothing left that parameters should explain.
    let at_floor = [Group::Sensitivity, Group::Torque, Group::Range].iter().all(|&g| {
        let (err, typical) = group_rms_and_typical(current, g);
        err <= 2.0 * repeat_sd(current, g) || err <= 0.005 * typical
    });
    let worthwhile = !chosen.is_empty() && (misfit - cost) > 0.10 * misfit;
    if at_floor || !worthwhile {
        let summary = if at_floor {
            "No change needed: every metric's RMS error is within twice the run-to-run scatter of repeated recordings; changing parameters now would fit noise.".to_string()
        } else {
            format!("No change needed: no Table 5 parameter removes a meaningful part of the remaining misfit ({misfit:.3}, floor {floor:.3}); what is left is not a parameter mismatch (see the diagnosis for missing effects).")
        };
        return Ok(Proposal { changes: vec![], no_change_needed: true, summary, misfit, predicted_misfit: misfit, noise_floor: floor });
    }
    let errs = [
        (Group::Sensitivity, "steering sensitivity", group_mean_rel_error(current, Group::Sensitivity)),
        (Group::Torque, "torque gradient", group_mean_rel_error(current, Group::Torque)),
        (Group::Range, "lat. acc. range", group_mean_rel_error(current, Group::Range)),
    ];
    let changes: Vec<Change> = chosen
        .iter()
        .zip(&best_x)
        .map(|(&k, &x)| {
            let p = tunable[k];
            // Effect of this parameter's change on each metric, in % of the model's current value.
            let effect = |g: Group| {
                let idx: Vec<usize> = (0..e.len()).filter(|&i| res.group[i] == g).collect();
                let (m, _) = scaled_values(&current.runs, true, &scale);
                let num: f64 = idx.iter().map(|&i| j[(i, k)] * x).sum();
                let den: f64 = idx.iter().map(|&i| m[i]).sum();
                if den.abs() > 0.0 {
                    100.0 * num / den
                } else {
                    0.0
                }
            };
            let (main_g, main_name, main_err) =
                errs.iter().copied().max_by(|a, b| effect(a.0).abs().total_cmp(&effect(b.0).abs())).expect("three groups");
            let side: Vec<String> = errs.iter().filter(|g| g.0 != main_g).map(|g| format!("{} {:+.1} %", g.1, effect(g.0))).collect();
            let reason = format!(
                "{} {:+.1} %: the model's {} is {:.0} % {} the car's on average; this change moves it {:+.1} % (and {}).",
                p.name(),
                100.0 * x,
                main_name,
                100.0 * main_err.abs(),
                if main_err > 0.0 { "above" } else { "below" },
                effect(main_g),
                side.join(", ")
            );
            Change { parameter: p.name(), id: p, pct: 100.0 * x, reason }
        })
        .collect();
    let summary = format!(
        "Change {}: predicted misfit {:.3} -> {:.3} (repeatability floor {:.3}).",
        changes.iter().map(|c| format!("{} {:+.1} %", c.parameter, c.pct)).collect::<Vec<_>>().join(", "),
        misfit,
        cost,
        floor
    );
    Ok(Proposal { changes, no_change_needed: false, summary, misfit, predicted_misfit: cost, noise_floor: floor })
}

/// Apply percentage changes to a parameter set.
pub fn apply(params: &Params, changes: &[(P, f64)]) -> Params {
    let mut q = *params;
    for &(p, pct) in changes {
        q[p] *= 1.0 + pct / 100.0;
    }
    q
}

/// One kept step of a tuning session (Sim nominal, Sim A, Sim B, ...).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TuningStep {
    pub name: String,
    #[serde(skip)]
    pub params: Params,
    /// Changes from the previous step, percent.
    pub changes: BTreeMap<&'static str, f64>,
    pub rms: RmsErrors,
    pub reasons: Vec<String>,
    #[serde(skip)]
    pub comparison: Comparison,
}

/// Names the paper used: Sim nominal, Sim A, Sim B, ...
pub fn step_name(i: usize) -> String {
    if i == 0 {
        "Sim nominal".to_string()
    } else if i <= 26 {
        format!("Sim {}", (b'A' + (i - 1) as u8) as char)
    } else {
        format!("Sim {i}")
    }
}

/// The first step of a session: the starting parameters against the car.
pub fn start_session(params: &Params, runs: &[CarRun], cfg: &SimConfig, ctl: Control<'_>) -> Result<TuningStep, String> {
    let c = compare_cancellable(params, runs, cfg, ctl)?;
    Ok(TuningStep { name: step_name(0), params: *params, changes: BTreeMap::new(), rms: c.rms.clone(), reasons: vec![], comparison: c })
}

/// Accept (possibly edited) changes: simulate them and make the next step.
pub fn take_step(prev: &TuningStep, index: usize, changes: &[Change], cfg: &SimConfig, ctl: Control<'_>) -> Result<TuningStep, String> {
    let params = apply(&prev.params, &changes.iter().map(|c| (c.id, c.pct)).collect::<Vec<_>>());
    params.validate().map_err(|e| e.to_string())?;
    let runs: Vec<CarRun> = prev.comparison.runs.iter().map(|r| r.run.clone()).collect();
    let c = compare_cancellable(&params, &runs, cfg, ctl)?;
    Ok(TuningStep {
        name: step_name(index),
        params,
        changes: changes.iter().map(|c| (c.parameter, c.pct)).collect(),
        rms: c.rms.clone(),
        reasons: changes.iter().map(|c| c.reason.clone()).collect(),
        comparison: c,
    })
}

/// Scaled misfit of a comparison, with the scales of a reference comparison (so two steps are
/// measured with one ruler).
pub fn misfit(c: &Comparison, reference: &Comparison) -> f64 {
    residuals(c, &Scales::of(reference)).e.iter().map(|x| x * x).sum()
}

/// The steps an automatic session took and, when it stopped early, why.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TuningRun {
    pub steps: Vec<TuningStep>,
    pub stopped: Option<String>,
}

/// Apply up to `steps` proposals automatically. A step whose simulated misfit is not lower than
/// its predecessor's is retried at half size once, then the session stops.
pub fn auto_tune(params: &Params, runs: &[CarRun], steps: usize, cfg: &SimConfig) -> Result<TuningRun, String> {
    let mut out = vec![start_session(params, runs, cfg, Control::none())?];
    let mut stopped = None;
    for i in 1..=steps {
        let prev = out.last().expect("start step");
        let prop = propose(&prev.params, &prev.comparison, cfg, Control::none())?;
        if prop.no_change_needed {
            stopped = Some(prop.summary);
            break;
        }
        let mut next = take_step(prev, i, &prop.changes, cfg, Control::none())?;
        if misfit(&next.comparison, &prev.comparison) >= misfit(&prev.comparison, &prev.comparison) {
            let half: Vec<Change> = prop
                .changes
                .iter()
                .map(|c| Change { pct: c.pct / 2.0, reason: format!("{} (halved: the full step overshot)", c.reason), ..c.clone() })
                .collect();
            next = take_step(prev, i, &half, cfg, Control::none())?;
            if misfit(&next.comparison, &prev.comparison) >= misfit(&prev.comparison, &prev.comparison) {
                stopped = Some(format!("Stopped: the proposed step ({}) did not lower the simulated misfit, even at half size; the linear prediction does not hold here.", prop.summary));
                break;
            }
        }
        out.push(next);
    }
    Ok(TuningRun { steps: out, stopped })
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
