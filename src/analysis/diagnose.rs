//! Diagnosis: which physical effect of the candidate library (MODEL.md §12) is the model missing?
//!
//! 1. Baseline: fit the base parameters (default free set, plus any effect already on) to all
//!    recordings at once (`fit::fit`, joint ay + Td).
//! 2. For every effect of `EFFECTS` not already in the model: switch it on and refit it jointly with
//!    the base parameters, warm-started from the baseline (so the base parameters may move to make
//!    room for it, and an effect is not credited with what a better base fit would explain).
//!    Every candidate is first scored by one Gauss-Newton step from the baseline (`screen::screen`,
//!    one Jacobian for all of them); the best `refit_top` (and any whose linearised gain is already
//!    significant) are then refitted to convergence. The others keep the linearised figures and
//!    `refitted: false`: they explain too little for a refit to change the ranking.
//! 3. Rank by the explained fraction (S0 - S1)/S0 of the remaining weighted residual S0.
//! 4. Significance against the noise, accounting for residual autocorrelation: under "the effect is
//!    absent", adding q parameters to a fit of N residuals lowers S by about q times the residual's
//!    long-run variance (white noise: q s^2; a residual with slow structure the effect does not
//!    describe: kappa q s^2, where kappa is the long-run variance factor of the candidate's own
//!    residual, `stats::long_run_variance_factor`). The statistic
//!    F = ((S0 - S1)/q) / (kappa S1/(N - p - q))
//!    is compared with the F(q, N/kappa - p - q) distribution; a candidate is significant when
//!    p < `alpha` (default 1e-3 per candidate, about 1 % over the nine candidates by Bonferroni),
//!    its parameter has moved off zero, and it explains at least `min_explained` (1 %) of S0. So
//!    fitting noise, or chasing a structure the effect does not have, is not "explaining". The last
//!    condition is practical significance: with tens of thousands of samples the F test alone
//!    flags structures far too small to matter (1 % of S0 is, when the residual is noise, an effect
//!    whose RMS is a tenth of the noise's), such as the few-mNm mismatch between any replay and
//!    a recording of the same model sampled at 100 Hz.
//! 5. The verdict is the best significant candidate, or none. One sentence of physical evidence per
//!    candidate is computed from the baseline residual and the recorded signals (e.g. the torque
//!    residual regressed on the sign of the steering rate for column friction).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

mod screen;

use super::fit::{fit, simulate, FitConfig, FitData, FitError, FitMode, FitResult, FitStatus, Iteration, Rms, Simulation};
use super::residual::{self, Phase, ResidualReport};
use crate::metrics::METRIC_FILTER_HZ;
use crate::model::effects::Signal;
use crate::model::vehicle::{ROLL_DAMPING_RATIO, ROLL_FREQ_HZ};
use crate::model::{EffectDef, Params, SteeringMode, EFFECTS, G, P};
use crate::sim::integrator::DEFAULT_DT;
use crate::sim::replay::central_difference;
use crate::stats::f_survival;
pub use screen::{screen, Score, Screening};

/// Convergence tolerance of the candidate refits on the weighted cost (units of noise variance).
pub const CANDIDATE_ABS_TOLERANCE: f64 = 1.0;

/// Settings of a diagnosis.
#[derive(Clone, Debug, PartialEq)]
pub struct DiagnoseConfig {
    /// The baseline fit (its free set is the base of every candidate fit). The mode is forced to
    /// joint: every candidate is judged on both signals at once.
    pub fit: FitConfig,
    /// Significance level of each candidate's test.
    pub alpha: f64,
    /// Effects to try (default: all of MODEL.md §12 not already on in the start set).
    pub candidates: Option<Vec<&'static str>>,
    /// Iteration limit of each candidate fit (warm-started, so few are needed).
    pub candidate_iterations: usize,
    /// How many of the best-scored candidates are refitted to convergence (usize::MAX: all).
    pub refit_top: usize,
    /// Smallest explained fraction a significant candidate must reach.
    pub min_explained: f64,
}

impl Default for DiagnoseConfig {
    fn default() -> Self {
        DiagnoseConfig {
            fit: FitConfig::default(),
            alpha: 1e-3,
            candidates: None,
            candidate_iterations: 8,
            refit_top: 3,
            min_explained: 0.01,
        }
    }
}

/// One candidate effect, fitted.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    pub effect: &'static str,
    /// (S0 - S1)/S0: the share of the baseline's remaining weighted residual the effect removes.
    pub explained_fraction: f64,
    pub significant: bool,
    pub p_value: f64,
    pub f_statistic: f64,
    /// Long-run variance factor of the candidate's residual used in the test.
    pub kappa: f64,
    /// False when only the linearised (one Gauss-Newton step) figures are available.
    pub refitted: bool,
    /// RMS after the refit (None when not refitted).
    pub rms_after: Option<Rms>,
    /// Fitted effect parameters, SI units.
    pub parameters: BTreeMap<&'static str, f64>,
    /// Their 95 % intervals.
    pub confidence: BTreeMap<&'static str, [f64; 2]>,
    /// One sentence of physical evidence from the data.
    pub evidence: String,
    /// The whole fitted parameter set (base parameters moved too).
    #[serde(skip)]
    pub params: Params,
    #[serde(skip)]
    pub fit: Option<Box<FitResult>>,
}

/// What the diagnosis concludes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Conclusion {
    /// A candidate explains a significant part of the residual.
    Found,
    /// No candidate is significant and the residual looks like noise.
    Noise,
    /// No candidate is significant but the residual has structure.
    Unexplained,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Diagnosis {
    pub baseline: FitResult,
    pub baseline_residual: ResidualReport,
    /// The error a model identical to the car would leave (`residual::measurement_floor` at the
    /// baseline's parameters): the target an added effect should bring the error down to.
    pub floor: Rms,
    /// Sorted best first.
    pub candidates: Vec<Candidate>,
    pub verdict: Option<&'static str>,
    pub conclusion: Conclusion,
    /// The conclusion in plain language.
    pub summary: String,
    pub cancelled: bool,
}

impl Diagnosis {
    pub fn candidate(&self, effect: &str) -> Option<&Candidate> {
        self.candidates.iter().find(|c| c.effect == effect)
    }
}

/// Progress of a diagnosis, for a progress bar and the live error plot.
#[derive(Clone, Debug, PartialEq)]
pub enum Progress {
    Baseline(Iteration),
    /// All candidates scored at the baseline; the refits follow.
    Screened {
        candidates: usize,
        refits: usize,
    },
    CandidateStarted {
        effect: &'static str,
        index: usize,
        total: usize,
    },
    CandidateIteration {
        effect: &'static str,
        iteration: Iteration,
    },
    CandidateDone {
        effect: &'static str,
        explained_fraction: f64,
        significant: bool,
    },
}

/// Run the diagnosis. `cancel` stops it after the current fit iteration; the candidates done so far
/// are returned with `cancelled = true`.
pub fn diagnose(
    data: &FitData,
    start: &Params,
    cfg: &DiagnoseConfig,
    progress: &mut dyn FnMut(Progress),
    cancel: &AtomicBool,
) -> Result<Diagnosis, FitError> {
    if !(cfg.alpha > 0.0 && cfg.alpha < 1.0) {
        return Err(FitError::Input(format!("significance level {} must be between 0 and 1", cfg.alpha)));
    }
    let names: Vec<&'static str> = match &cfg.candidates {
        Some(list) => {
            for n in list {
                if EffectDef::by_name(n).is_none() {
                    return Err(FitError::Input(format!(
                        "unknown effect '{n}' (known: {})",
                        EFFECTS.iter().map(|e| e.name).collect::<Vec<_>>().join(", ")
                    )));
                }
            }
            list.clone()
        }
        None => EFFECTS.iter().map(|e| e.name).collect(),
    };
    let candidates: Vec<&'static EffectDef> = names.iter().filter_map(|n| EffectDef::by_name(n)).filter(|e| !e.is_on(start)).collect();
    let base_cfg = FitConfig { mode: FitMode::Joint, ..cfg.fit.clone() };
    let baseline = fit(data, start, &base_cfg, &mut |it| progress(Progress::Baseline(it.clone())), cancel)?;
    let base_sim = simulate(data, &baseline.params, SteeringMode::Compliant, DEFAULT_DT)?;
    let baseline_residual = residual::analyse_simulation(data, &base_sim)?;
    let floor = residual::measurement_floor(data, &baseline.params)?;
    let features = Features::new(data, &base_sim);
    let base_free: Vec<P> = baseline.free.iter().filter_map(|f| P::from_name(f.name)).collect();
    let (s0, n, p) = (baseline.cost, baseline.residuals, base_free.len());
    let mut cancelled = baseline.status == FitStatus::Cancelled;
    let groups: Vec<Vec<P>> = candidates.iter().map(|e| e.params.to_vec()).collect();
    let screening = if candidates.is_empty() || cancelled {
        None
    } else {
        Some(screen(data, &baseline.params, &base_free, &groups, &cfg.fit, cfg.refit_top)?)
    };
    // Refit order: best linearised gain first.
    let mut order: Vec<usize> = (0..candidates.len()).collect();
    if let Some(scr) = &screening {
        order.sort_by(|&a, &b| scr.scores[b].delta_cost.total_cmp(&scr.scores[a].delta_cost));
    }
    let test = |ds: f64, s1: f64, q: usize, kappa: f64| {
        let kappa = kappa.max(1.0);
        let dof = (n as f64 - (p + q) as f64).max(1.0);
        let f_stat = (ds.max(0.0) / q as f64) / (kappa * s1.max(1e-300) / dof);
        let nu2 = (n as f64 / kappa - (p + q) as f64).max(1.0);
        (f_stat, f_survival(f_stat, q as f64, nu2))
    };
    let refit: Vec<bool> = (0..candidates.len())
        .map(|i| {
            let Some(scr) = &screening else { return false };
            let rank = order.iter().position(|&j| j == i).unwrap_or(usize::MAX);
            let ds = scr.scores[i].delta_cost;
            let (_, p_lin) = test(ds, s0 - ds, candidates[i].params.len(), scr.kappa);
            ds > 0.0 && (rank < cfg.refit_top || p_lin < cfg.alpha)
        })
        .collect();
    progress(Progress::Screened { candidates: candidates.len(), refits: refit.iter().filter(|&&r| r).count() });
    let mut out = Vec::new();
    for (index, &i) in order.iter().enumerate() {
        let e = candidates[i];
        let q = e.params.len();
        let score = screening.as_ref().map(|s| &s.scores[i]);
        let mut parameters = BTreeMap::new();
        let mut confidence = BTreeMap::new();
        if !refit[i] || cancelled || cancel.load(Ordering::Relaxed) {
            cancelled |= cancel.load(Ordering::Relaxed);
            let ds = score.map_or(0.0, |s| s.delta_cost);
            let (f_stat, p_value) = test(ds, s0 - ds, q, screening.as_ref().map_or(1.0, |s| s.kappa));
            let mut params = baseline.params;
            for &(ep, v) in score.map_or(&[][..], |s| s.values.as_slice()) {
                parameters.insert(ep.name(), v);
                params[ep] = v;
            }
            out.push(Candidate {
                effect: e.name,
                explained_fraction: if s0 > 0.0 { (ds / s0).clamp(0.0, 1.0) } else { 0.0 },
                significant: false,
                p_value,
                f_statistic: f_stat,
                kappa: screening.as_ref().map_or(1.0, |s| s.kappa),
                refitted: false,
                rms_after: None,
                parameters,
                confidence,
                evidence: evidence(e, &features, &params, false),
                params,
                fit: None,
            });
            continue;
        }
        progress(Progress::CandidateStarted { effect: e.name, index, total: candidates.len() });
        let mut free = base_free.clone();
        free.extend(e.params.iter().copied());
        // Warm start: the best checked point of the screening (the baseline at worst).
        let start_c = score.map_or(baseline.params, |s| s.start);
        // A candidate's cost need not be known closer than a unit of noise variance: the test
        // thresholds are tens to thousands of units.
        let ccfg = FitConfig {
            free,
            mode: FitMode::Joint,
            max_iterations: cfg.candidate_iterations,
            abs_tolerance: CANDIDATE_ABS_TOLERANCE,
            ..cfg.fit.clone()
        };
        let name = e.name;
        let res =
            fit(data, &start_c, &ccfg, &mut |it| progress(Progress::CandidateIteration { effect: name, iteration: it.clone() }), cancel)?;
        if res.status == FitStatus::Cancelled {
            cancelled = true;
        }
        let s1 = res.cost.min(s0);
        let kappa = res.kappa.max(1.0);
        let (f_stat, p_value) = test(s0 - s1, s1, q, kappa);
        let moved = e.params.iter().any(|&ep| (res.params[ep] - off_value(ep)).abs() > 1e-3 * typical(e, ep));
        let explained_fraction = if s0 > 0.0 { ((s0 - s1) / s0).clamp(0.0, 1.0) } else { 0.0 };
        let significant = p_value < cfg.alpha && moved && explained_fraction >= cfg.min_explained && !cancelled;
        for &ep in e.params {
            parameters.insert(ep.name(), res.params[ep]);
            if let Some(ci) = res.free.iter().find(|f| f.name == ep.name()).and_then(|f| f.ci95) {
                confidence.insert(ep.name(), ci);
            }
        }
        let evidence = evidence(e, &features, &res.params, significant);
        progress(Progress::CandidateDone { effect: e.name, explained_fraction, significant });
        out.push(Candidate {
            effect: e.name,
            explained_fraction,
            significant,
            p_value,
            f_statistic: f_stat,
            kappa,
            refitted: true,
            rms_after: Some(res.rms_after),
            parameters,
            confidence,
            evidence,
            params: res.params,
            fit: Some(Box::new(res)),
        });
    }
    out.sort_by(|a, b| b.explained_fraction.total_cmp(&a.explained_fraction));
    let verdict = out.iter().find(|c| c.significant).map(|c| c.effect);
    let (conclusion, summary) = match verdict.and_then(|v| out.iter().find(|c| c.effect == v)) {
        Some(c) => {
            let e = EffectDef::by_name(c.effect).map_or("", |e| e.explanation);
            (Conclusion::Found, format!("{} explains {:.0} % of what the baseline leaves ({}): {e}", c.effect, 100.0 * c.explained_fraction, fmt_p(c.p_value)))
        }
        // Structure at the measurement floor is the replay's own (a measured, quantised angle
        // drives it): nothing a model could still explain.
        None if baseline_residual.structured && at_floor(&baseline.rms_after, &floor) => (
            Conclusion::Noise,
            format!(
                "nothing in the library explains what is left, and nothing needs to: the error ({}) is at the measurement floor ({}) that sensor noise and angle resolution leave",
                fmt_rms_short(&baseline.rms_after),
                fmt_rms_short(&floor)
            ),
        ),
        None if baseline_residual.structured => (
            Conclusion::Unexplained,
            "the residual looks structured but no candidate explains it: the model lacks something outside the library, or the base parameters are far from the car's".to_string(),
        ),
        None => (Conclusion::Noise, "nothing in the library explains what is left; the residual looks like noise".to_string()),
    };
    Ok(Diagnosis { baseline, baseline_residual, floor, candidates: out, verdict, conclusion, summary, cancelled })
}

/// How far above the measurement floor an error may be and still count as at it (the floor is an
/// estimate: it leaves out the input smoothing's own error and the speed sensor's).
pub const AT_FLOOR: f64 = 1.5;

/// Every signal's error within `AT_FLOOR` of its floor.
pub fn at_floor(rms: &Rms, floor: &Rms) -> bool {
    let ok = |e: Option<f64>, f: Option<f64>| match (e, f) {
        (Some(e), Some(f)) => e <= AT_FLOOR * f,
        _ => true,
    };
    ok(Some(rms.lat_acc_g), Some(floor.lat_acc_g)) && ok(rms.torque_nm, floor.torque_nm) && ok(rms.yaw_rate_dps, floor.yaw_rate_dps)
}

fn fmt_rms_short(r: &Rms) -> String {
    let mut s = format!("{:.4} g", r.lat_acc_g);
    if let Some(t) = r.torque_nm {
        s += &format!(", {t:.3} Nm");
    }
    if let Some(y) = r.yaw_rate_dps {
        s += &format!(", {y:.3} deg/s");
    }
    s
}

fn off_value(p: P) -> f64 {
    if p == P::RelaxationLength {
        super::fit::MIN_RELAXATION_M
    } else {
        0.0
    }
}

fn typical(e: &EffectDef, p: P) -> f64 {
    e.params.iter().position(|&q| q == p).map_or(1.0, |i| e.typical[i].abs())
}

/// A p-value for messages: "p < 1e-12", "p = 3.2e-5", "p = 0.041".
pub fn fmt_p(p: f64) -> String {
    if p < 1e-12 {
        "p < 1e-12".into()
    } else if p < 1e-3 {
        format!("p = {p:.1e}")
    } else {
        format!("p = {p:.3}")
    }
}

// ---------------------------------------------------------------------------------------------
// Evidence: each effect's signature in the baseline residual, computed from the data.

/// Per-run signals the evidence sentences regress on.
struct Features {
    /// Recorded - simulated, per run: ay (m/s^2) and Td (Nm, None without a torque channel).
    ay_res: Vec<Vec<f64>>,
    td_res: Vec<Option<Vec<f64>>>,
    ay_sim: Vec<Vec<f64>>,
    td_sim: Vec<Vec<f64>>,
    yaw_acc: Vec<Vec<f64>>,
    rate: Vec<Vec<f64>>,
    accel: Vec<Vec<f64>>,
    /// Speed of every sample, km/h: speed-dependent signatures use the speed within recordings
    /// (a drive holds many speeds), binned into bands of `SPEED_BAND_KMH`.
    speed: Vec<Vec<f64>>,
    band: Vec<Vec<i64>>,
    straight: Vec<Vec<bool>>,
    dt: Vec<f64>,
}

/// Width of the speed bands the speed-dependent signatures compare, km/h.
const SPEED_BAND_KMH: f64 = 10.0;
/// A band takes part when it holds this many samples ...
const MIN_BAND_SAMPLES: usize = 300;
/// ... and this share of the largest band's manoeuvring (sum of the model's ay^2), so a band of
/// straight driving does not stand for its speed.
const MIN_BAND_EXCITATION: f64 = 0.05;

impl Features {
    fn new(data: &FitData, sim: &Simulation) -> Self {
        let mut f = Features {
            ay_res: Vec::new(),
            td_res: Vec::new(),
            ay_sim: Vec::new(),
            td_sim: Vec::new(),
            yaw_acc: Vec::new(),
            rate: Vec::new(),
            accel: Vec::new(),
            speed: Vec::new(),
            band: Vec::new(),
            straight: Vec::new(),
            dt: Vec::new(),
        };
        for (k, run) in data.runs.iter().enumerate() {
            let n = run.len();
            let t = &run.input.t_recorded;
            let h = (t[n - 1] - t[0]) / (n - 1).max(1) as f64;
            let on_grid = |v: &[f64]| if run.input.resampled { crate::signal::interp_linear_many(&run.input.t, v, t) } else { v.to_vec() };
            f.ay_res.push(run.lat_acc.iter().zip(&sim.lat_acc[k]).map(|(m, y)| m - y).collect());
            f.td_res.push(run.torque.as_ref().map(|td| td.iter().zip(&sim.torque[k]).map(|(m, y)| m - y).collect()));
            f.ay_sim.push(sim.lat_acc[k].clone());
            f.td_sim.push(sim.torque[k].clone());
            f.yaw_acc.push(central_difference(&sim.yaw_rate[k], h));
            f.rate.push(on_grid(&run.input.theta_dot));
            f.accel.push(on_grid(&run.input.theta_ddot));
            let v: Vec<f64> = on_grid(&run.input.vx).iter().map(|x| x * 3.6).collect();
            f.band.push(v.iter().map(|x| (x / SPEED_BAND_KMH).round() as i64).collect());
            f.speed.push(v);
            let ay_f = crate::signal::lowpass_zero_phase(&run.lat_acc, 1.0 / h, METRIC_FILTER_HZ).unwrap_or_else(|_| run.lat_acc.clone());
            f.straight.push(residual::phases(&ay_f).iter().map(|&p| p == Phase::Straight).collect());
            f.dt.push(h);
        }
        f
    }

    fn has_torque(&self) -> bool {
        self.td_res.iter().any(Option::is_some)
    }

    /// The slowest and fastest speed bands with enough manoeuvring: (band, mean speed km/h) each.
    fn speed_extremes(&self) -> ((i64, f64), (i64, f64)) {
        let mut bands: std::collections::BTreeMap<i64, (usize, f64, f64)> = Default::default();
        for k in 0..self.band.len() {
            for (i, &b) in self.band[k].iter().enumerate() {
                let e = bands.entry(b).or_insert((0, 0.0, 0.0));
                e.0 += 1;
                e.1 += self.speed[k][i];
                e.2 += self.ay_sim[k][i] * self.ay_sim[k][i];
            }
        }
        let most = bands.values().map(|e| e.2).fold(0.0, f64::max);
        let ok: Vec<(i64, f64)> = bands
            .iter()
            .filter(|(_, e)| e.0 >= MIN_BAND_SAMPLES && e.2 >= MIN_BAND_EXCITATION * most)
            .map(|(&b, e)| (b, e.1 / e.0 as f64))
            .collect();
        match (ok.first(), ok.last()) {
            (Some(&lo), Some(&hi)) => (lo, hi),
            // Too little data in every band: use all samples as one band.
            _ => {
                let (n, sum) = self.speed.iter().flatten().fold((0usize, 0.0), |(n, s), v| (n + 1, s + v));
                let b = (i64::MIN, sum / n.max(1) as f64);
                (b, b)
            }
        }
    }

    /// Least squares through the origin of y on x over the samples of one speed band (`i64::MIN`:
    /// every sample).
    fn regress_band(&self, band: i64, x: &[Vec<f64>], y: &[Option<&[f64]>]) -> f64 {
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for k in 0..x.len() {
            let Some(yk) = y[k] else { continue };
            for i in 0..x[k].len().min(yk.len()) {
                if band == i64::MIN || self.band[k][i] == band {
                    sxy += x[k][i] * yk[i];
                    sxx += x[k][i] * x[k][i];
                }
            }
        }
        if sxx > 0.0 {
            sxy / sxx
        } else {
            0.0
        }
    }
}

/// Least squares through the origin of y on x, pooled: (coefficient, correlation).
fn regress<'a>(pairs: impl Iterator<Item = (&'a [f64], &'a [f64])>) -> (f64, f64) {
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in pairs {
        for (a, b) in x.iter().zip(y) {
            sxy += a * b;
            sxx += a * a;
            syy += b * b;
        }
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return (0.0, 0.0);
    }
    (sxy / sxx, sxy / (sxx * syy).sqrt())
}

fn fitted_note(e: &EffectDef, params: &Params) -> String {
    let parts: Vec<String> = e.params.iter().map(|&p| format!("{} = {:.4} {}", p.name(), params[p], p.def().unit)).collect();
    format!(" (fitted {})", parts.join(", "))
}

/// What the data say about one effect: the sentence when the effect is there, the sentence when
/// it is not, and whether the statistic points the effect's way.
struct Signature {
    present: String,
    absent: String,
    agrees: bool,
}

/// The evidence sentence of one effect: the signature statistic computed from the baseline
/// residual and the recorded signals, phrased as support when the candidate was found
/// (`found`) and the statistic agrees, as its absence otherwise.
fn evidence(e: &EffectDef, f: &Features, fitted: &Params, found: bool) -> String {
    let Some(sig) = signature(e, f) else {
        return format!("no recording has a torque channel, so {} (a torque effect) cannot be seen", e.name);
    };
    let text = match (found, sig.agrees) {
        (true, true) => sig.present,
        (true, false) => format!("the fit finds it, although {}", sig.absent),
        (false, _) => sig.absent,
    };
    text + &fitted_note(e, fitted)
}

/// The signature statistic of each effect (None: it needs a torque channel and there is none).
fn signature(e: &EffectDef, f: &Features) -> Option<Signature> {
    let torque_pairs = |x: &Vec<Vec<f64>>| -> Vec<(Vec<f64>, Vec<f64>)> {
        x.iter().zip(&f.td_res).filter_map(|(a, r)| r.as_ref().map(|r| (a.clone(), r.clone()))).collect()
    };
    let reg_td = |x: &Vec<Vec<f64>>| {
        let pairs = torque_pairs(x);
        regress(pairs.iter().map(|(a, b)| (a.as_slice(), b.as_slice())))
    };
    let reg_ay = |x: &Vec<Vec<f64>>| regress(x.iter().zip(&f.ay_res).map(|(a, b)| (a.as_slice(), b.as_slice())));
    let needs_torque = e.touches.iter().all(|&s| s == Signal::Torque);
    if needs_torque && !f.has_torque() {
        return None;
    }
    let (lo, hi) = f.speed_extremes();
    let sig = match e.name {
        "column_friction" => {
            let sign: Vec<Vec<f64>> =
                f.rate.iter().map(|r| r.iter().map(|v| (v / crate::model::steering::FRICTION_RATE_SCALE).tanh()).collect()).collect();
            let (c, r) = reg_td(&sign);
            Signature {
                present: format!("torque leads the lateral acceleration by a constant offset of {c:.2} Nm that flips sign with the steering rate (correlation {r:.2}): friction above the torque sensor"),
                absent: format!("no torque offset that flips sign with the steering rate ({c:.2} Nm, correlation {r:.2})"),
                agrees: c > 0.0,
            }
        }
        "tyre_relaxation" => {
            let neg_rate: Vec<Vec<f64>> =
                (0..f.ay_sim.len()).map(|k| central_difference(&f.ay_sim[k], f.dt[k]).iter().map(|v| -v).collect()).collect();
            let ay_res: Vec<Option<&[f64]>> = f.ay_res.iter().map(|r| Some(r.as_slice())).collect();
            let (tau_lo, tau_hi) = (f.regress_band(lo.0, &neg_rate, &ay_res), f.regress_band(hi.0, &neg_rate, &ay_res));
            // Pooled: residual on -ay'/v (v of each sample), whose coefficient is a relaxation length.
            let xs: Vec<Vec<f64>> =
                neg_rate.iter().zip(&f.speed).map(|(r, v)| r.iter().zip(v).map(|(a, s)| a / (s / 3.6).max(1.0)).collect()).collect();
            let (sigma, r) = reg_ay(&xs);
            let lags = format!("{:.0} ms at {:.0} km/h and {:.0} ms at {:.0} km/h", 1e3 * tau_lo, lo.1, 1e3 * tau_hi, hi.1);
            Signature {
                present: format!("the measured lateral acceleration lags the model by {lags} (correlation {r:.2}): a lag that shrinks with speed, as a tyre relaxation length of {sigma:.2} m gives"),
                absent: format!("no lag of the lateral acceleration that shrinks with speed ({lags})"),
                agrees: tau_lo > 0.0 && tau_lo > tau_hi,
            }
        }
        "tyre_saturation" => {
            let amax = f.ay_sim.iter().flat_map(|v| v.iter()).fold(0.0f64, |m, v| m.max(v.abs())).max(1e-9);
            let xs: Vec<Vec<f64>> = f.ay_sim.iter().map(|v| v.iter().map(|a| -a * a * a / (amax * amax)).collect()).collect();
            let (c, r) = reg_ay(&xs);
            Signature {
                present: format!(
                    "at the peaks ({:.2} g) the measured lateral acceleration falls {:.1} % short of the linear tyre's, growing with its cube (correlation {r:.2}): the tyres saturate",
                    amax / G,
                    100.0 * c
                ),
                absent: format!("no fall-off of the lateral acceleration at the peaks ({:.1} %, correlation with its cube {r:.2})", 100.0 * c),
                agrees: c > 0.0,
            }
        }
        "accel_offset" => {
            let (xa, r) = reg_ay(&f.yaw_acc);
            let side = if xa >= 0.0 { "ahead of" } else { "behind" };
            Signature {
                present: format!("the lateral-acceleration residual follows the yaw acceleration (correlation {r:.2}), as an accelerometer {:.2} m {side} the centre of gravity reads", xa.abs()),
                absent: format!("the lateral-acceleration residual hardly follows the yaw acceleration (correlation {r:.2})"),
                agrees: true,
            }
        }
        "body_roll" => {
            let xs: Vec<Vec<f64>> =
                f.ay_sim.iter().zip(&f.dt).map(|(ay, &h)| roll_response(ay, h).iter().map(|p| G * p).collect()).collect();
            let (k, r) = reg_ay(&xs);
            Signature {
                present: format!(
                    "the measured lateral acceleration exceeds the model's by {:.1} % and trails it like a {ROLL_FREQ_HZ} Hz roll mode (correlation {r:.2}): the accelerometer tilts with the body ({:.1} deg/g)",
                    100.0 * G * k,
                    (k * G).to_degrees()
                ),
                absent: format!("no roll-mode signature in the lateral acceleration ({:+.1} %, correlation {r:.2})", 100.0 * G * k),
                agrees: k > 0.0,
            }
        }
        "speed_assist" => {
            let td_res: Vec<Option<&[f64]>> = f.td_res.iter().map(|r| r.as_deref()).collect();
            let (n, sum) = f.speed.iter().flatten().fold((0usize, 0.0), |(n, s), v| (n + 1, s + v));
            let vbar = sum / n.max(1) as f64;
            let xs: Vec<Vec<f64>> =
                f.td_sim.iter().zip(&f.speed).map(|(t, v)| t.iter().zip(v).map(|(x, s)| x * (s - vbar)).collect()).collect();
            let (_, r) = reg_td(&xs);
            let (glo, ghi) = (f.regress_band(lo.0, &f.td_sim, &td_res), f.regress_band(hi.0, &f.td_sim, &td_res));
            let trend =
                format!("{:+.1} % against the model at {:.0} km/h and {:+.1} % at {:.0} km/h", 100.0 * glo, lo.1, 100.0 * ghi, hi.1);
            Signature {
                present: format!("the measured torque is {trend} (correlation with torque x speed {r:.2}): the steering gets heavier with speed, as a speed-dependent assist makes it"),
                absent: format!("the torque's deviation from the model does not grow with speed ({trend})"),
                agrees: ghi > glo,
            }
        }
        "wheel_inertia" => {
            let (js, r) = reg_td(&f.accel);
            Signature {
                present: format!("the torque residual follows the steering acceleration (correlation {r:.2}), as a steering-wheel inertia of {js:.3} kg m^2 would"),
                absent: format!("the torque residual does not follow the steering acceleration ({js:.3} kg m^2, correlation {r:.2})"),
                agrees: js > 0.0,
            }
        }
        "sensor_offsets" => {
            let (mut say, mut nay, mut std, mut ntd) = (0.0, 0usize, 0.0, 0usize);
            for k in 0..f.ay_res.len() {
                let any = f.straight[k].iter().any(|&m| m);
                let take = |i: usize| !any || f.straight[k][i];
                for (i, v) in f.ay_res[k].iter().enumerate().filter(|(i, _)| take(*i)) {
                    say += v;
                    nay += 1;
                    if let Some(td) = &f.td_res[k] {
                        std += td[i];
                        ntd += 1;
                    }
                }
            }
            let ay = say / nay.max(1) as f64 / G;
            let td = if ntd > 0 { format!(" and the torque residual {:.3} Nm", std / ntd as f64) } else { String::new() };
            let means = format!("on the straights the lateral-acceleration residual averages {ay:.4} g{td}");
            Signature {
                present: format!("{means} where the model reads zero: constant sensor offsets"),
                absent: format!("no offset beyond the noise: {means}"),
                agrees: true,
            }
        }
        "axle_balance" => {
            let ay_res: Vec<Option<&[f64]>> = f.ay_res.iter().map(|r| Some(r.as_slice())).collect();
            let xs: Vec<Vec<f64>> =
                f.ay_sim.iter().zip(&f.speed).map(|(a, v)| a.iter().zip(v).map(|(x, s)| -x * (s / 3.6).powi(2)).collect()).collect();
            let (_, r) = reg_ay(&xs);
            let (glo, ghi) = (f.regress_band(lo.0, &f.ay_sim, &ay_res), f.regress_band(hi.0, &f.ay_sim, &ay_res));
            let trend =
                format!("{:+.1} % against the model at {:.0} km/h and {:+.1} % at {:.0} km/h", 100.0 * glo, lo.1, 100.0 * ghi, hi.1);
            Signature {
                present: format!("the measured lateral acceleration per steering angle is {trend} (correlation {r:.2}): the car understeers, more so with speed"),
                absent: format!("the steering sensitivity's deviation from the model does not fall with speed ({trend})"),
                agrees: ghi < glo,
            }
        }
        other => {
            let s = if needs_torque { "torque" } else { "lateral acceleration" };
            let t = format!("{other} has no dedicated signature; it is judged by the {s} residual it removes");
            Signature { present: t.clone(), absent: t, agrees: true }
        }
    };
    Some(sig)
}

/// Roll angle per unit roll gradient (kphi = 1) driven by ay: phi'' = w^2 (ay - phi) - 2 zeta w phi',
/// the `body_roll` dynamics, integrated with the semi-implicit Euler at the sample step.
fn roll_response(ay: &[f64], h: f64) -> Vec<f64> {
    let w = 2.0 * std::f64::consts::PI * ROLL_FREQ_HZ;
    let (mut phi, mut dphi) = (0.0, 0.0);
    let sub = ((h * w / 0.05).ceil() as usize).max(1);
    let hs = h / sub as f64;
    ay.iter()
        .map(|&a| {
            let out = phi;
            for _ in 0..sub {
                dphi += hs * (w * w * (a - phi) - 2.0 * ROLL_DAMPING_RATIO * w * dphi);
                phi += hs * dphi;
            }
            out
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roll_response_settles_at_the_input() {
        let ay = vec![1.0; 500];
        let phi = roll_response(&ay, 0.01);
        assert!((phi[499] - 1.0).abs() < 1e-3);
        assert!(phi[10] < 0.5);
    }
}
