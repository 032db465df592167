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
//! 5. The verdict is the best significant candidate, or a comparable one whose signature the data
//!    show when the best one's is not, or none (MODEL.md §19 step 6). One sentence of physical evidence per
//!    candidate comes from its signature (`EffectDef::signature`, in the effect's own module)
//!    applied to the baseline residual and the recorded signals ([`Evidence`], built here), with
//!    whether its statistic agrees (e.g. the torque residual regressed on the sign of the steering
//!    rate for column friction).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

pub mod either_or;
mod screen;

use super::fit::{fit, fit_default, simulate, FitConfig, FitData, FitError, FitMode, FitResult, FitStatus, Iteration, Rms, Simulation};
use super::residual::{self, Phase, ResidualReport};
use crate::metrics::METRIC_FILTER_HZ;
use crate::model::effects::evidence::SPEED_BAND_KMH;
use crate::model::effects::{Evidence, Signal};
use crate::model::{EffectDef, Params, SteeringMode, EFFECTS, P};
use crate::sim::integrator::DEFAULT_DT;
use crate::sim::replay::central_difference;
use crate::stats::f_survival;
pub use screen::{screen, Score, Screening};

/// A candidate is refitted only when its screening gain is at least this share of the smallest
/// explained fraction a finding needs (`DiagnoseConfig::min_explained`).
pub const REFIT_MIN_SHARE: f64 = 0.2;

/// A candidate whose screened gain is below this share of what a refitted candidate already
/// explained is not refitted (its linearised figures stand): it cannot overtake the leader, and
/// on an hour of driving each refit costs seconds. The screening's probe sees an effect that starts
/// at a bound, so the linearised gain is not far below the refitted one (MODEL.md §19).
pub const OVERTAKE_SHARE: f64 = 0.25;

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
    /// The default base fit (`fit::free_set`) with these parameters given by the user (the
    /// preset's provenance): the baseline's free set is then chosen from what the data can see,
    /// and `fit.free` lists only what the user named. None: `fit.free` is the base free set.
    pub given: Option<Vec<P>>,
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
            given: None,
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
    /// Whether the effect's signature statistic points its way (false without the signals it needs).
    pub agrees: bool,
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
    /// The base fit reaches the floor by moving parameters far, and an effect reaches it with them
    /// kept (`either_or`): the data cannot tell which.
    Ambiguous,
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
    /// The configuration the baseline was fitted with (the default free set's choice, its held
    /// parameters and priors): a fit that adds an effect to the baseline starts from it.
    #[serde(skip)]
    pub fit_config: FitConfig,
    /// The start values each effect's `start` hook read from these data (`EffectDef::start`).
    #[serde(skip)]
    pub starts: Vec<(&'static str, Vec<(P, f64)>)>,
    /// The road each recording was driven on, estimated from the baseline (`analysis::road`):
    /// the `road_bank` effect replays on it (None without an accelerometer and a gyro).
    pub road: Vec<Option<super::road::Road>>,
    /// Either the moved base parameters or an effect with them kept (`either_or`), when both fit
    /// alike and no candidate is a finding.
    pub ambiguous: Option<either_or::Ambiguous>,
}

impl Diagnosis {
    /// The fit configuration that adds `effect` to the baseline: the baseline's free set plus the
    /// effect's parameters, with its held parameters and priors.
    pub fn config_with(&self, effect: &EffectDef) -> FitConfig {
        let mut free: Vec<P> = self.baseline.free.iter().filter_map(|f| P::from_name(f.name)).collect();
        for &p in effect.params.iter().chain(effect.companions) {
            if !free.contains(&p) && !held_by_user(&self.fit_config, p) {
                free.push(p);
            }
        }
        let held = self.fit_config.held.iter().filter(|h| !free.iter().any(|p| p.name() == h.name)).cloned().collect();
        FitConfig { free, held, mode: FitMode::Joint, ..self.fit_config.clone() }
    }

    /// Where a fit that adds `effect` to the baseline starts: the baseline with the effect at its
    /// typical size and the values its `start` hook read from the data.
    pub fn start_with(&self, effect: &EffectDef) -> Params {
        let mut p = self.baseline.params;
        for (&q, &v) in effect.params.iter().zip(effect.typical) {
            p[q] = v;
        }
        for (_, vals) in self.starts.iter().filter(|(n, _)| *n == effect.name) {
            for &(q, v) in vals {
                p[q] = v;
            }
        }
        p
    }

    pub fn candidate(&self, effect: &str) -> Option<&Candidate> {
        self.candidates.iter().find(|c| c.effect == effect)
    }

    /// The verdict is a weak lead: it explains little of what the baseline leaves
    /// ([`WEAK_LEAD_EXPLAINED`]) and either its signature is not in the data or, added, it leaves
    /// the signals it touches above their measurement floor (or their floor is unknown, as a raw
    /// torque's is).
    pub fn weak_lead(&self) -> bool {
        self.verdict.and_then(|v| self.candidate(v)).is_some_and(|c| weak(c, &self.floor))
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
    let base_cfg = FitConfig { mode: FitMode::Joint, ..cfg.fit.clone() };
    let mut on_base = |it: &Iteration| progress(Progress::Baseline(it.clone()));
    // The configuration every fit of the diagnosis shares: the default choice when asked for.
    let (baseline, fit_cfg) = match &cfg.given {
        Some(given) => fit_default(data, start, given, &base_cfg, &mut on_base, cancel)?,
        None => (fit(data, start, &base_cfg, &mut on_base, cancel)?, base_cfg),
    };
    // Without the torque in the cost, an effect that acts only through it cannot be seen.
    let torque = fit_cfg.use_torque && data.has_torque();
    let candidates: Vec<&'static EffectDef> = names
        .iter()
        .filter_map(|n| EffectDef::by_name(n))
        .filter(|e| !e.is_on(start))
        .filter(|e| torque || e.params.iter().any(|&p| super::fit::is_lateral(p)))
        .collect();
    // The road under the car, from the baseline's residual (`analysis::road`): every fit after
    // the baseline replays on it, scaled by the `road_bank` parameter (0 for every candidate but
    // road_bank itself, so the others see a level road as the baseline did).
    let level = data;
    let mut road = super::road::estimate(level, &baseline.params)?;
    let road_dof = super::road::degrees_of_freedom(&road);
    let banked = super::road::with_bank(level, &road);
    let data = &banked;
    let base_sim = simulate(data, &baseline.params, SteeringMode::Compliant, DEFAULT_DT)?;
    let baseline_residual = residual::analyse_simulation(data, &base_sim)?;
    let floor = residual::measurement_floor(data, &baseline.params)?;
    let features = evidence_of(data, &base_sim, baseline.params[P::TorqueGainLog].exp());
    let base_free: Vec<P> = baseline.free.iter().filter_map(|f| P::from_name(f.name)).collect();
    // A candidate adds something only through a parameter the baseline does not fit already.
    let candidates: Vec<&'static EffectDef> = candidates
        .into_iter()
        .filter(|e| e.params.iter().any(|&q| !base_free.contains(&q) && (torque || super::fit::is_lateral(q))))
        .collect();
    let starts: Vec<(&'static str, Vec<(P, f64)>)> =
        candidates.iter().filter_map(|e| Some((e.name, (e.start?)(&features, &baseline.params)))).collect();
    let (s0, n, p) = (baseline.cost, baseline.residuals, base_free.len());
    let mut cancelled = baseline.status == FitStatus::Cancelled;
    let groups: Vec<Vec<P>> = candidates.iter().map(|e| e.params.to_vec()).collect();
    let screening = if candidates.is_empty() || cancelled {
        None
    } else {
        Some(screen(data, &baseline.params, &base_free, &groups, &fit_cfg, cfg.refit_top)?)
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
            // Neither the secant nor the probe sees a fifth of what a finding must explain: a
            // refit would not change the ranking (on a drive at constant speed, load transfer).
            ds > REFIT_MIN_SHARE * cfg.min_explained * s0 && (rank < cfg.refit_top || p_lin < cfg.alpha)
        })
        .collect();
    progress(Progress::Screened { candidates: candidates.len(), refits: refit.iter().filter(|&&r| r).count() });
    let mut out = Vec::new();
    for (index, &i) in order.iter().enumerate() {
        let e = candidates[i];
        // The effect's own parameters and the companions it frees (`EffectDef::companions`).
        let companions: Vec<P> = e.companions.iter().copied().filter(|&p| !base_free.contains(&p) && !held_by_user(&fit_cfg, p)).collect();
        // An effect whose input the diagnosis estimated from the data counts the estimate's
        // degrees of freedom too (the road's bank profile).
        let estimated = if e.params.contains(&P::RoadBank) { road_dof } else { 0 };
        let q = e.params.len() + companions.len() + estimated;
        let score = screening.as_ref().map(|s| &s.scores[i]);
        let mut parameters = BTreeMap::new();
        let mut confidence = BTreeMap::new();
        let best_so_far = out.iter().filter(|c: &&Candidate| c.refitted).map(|c| c.explained_fraction * s0).fold(0.0, f64::max);
        let behind = score.is_some_and(|s| s.delta_cost < OVERTAKE_SHARE * best_so_far);
        if !refit[i] || behind || cancelled || cancel.load(Ordering::Relaxed) {
            cancelled |= cancel.load(Ordering::Relaxed);
            let ds = score.map_or(0.0, |s| s.delta_cost);
            let (f_stat, p_value) = test(ds, s0 - ds, q, screening.as_ref().map_or(1.0, |s| s.kappa));
            let mut params = baseline.params;
            for &(ep, v) in score.map_or(&[][..], |s| s.values.as_slice()) {
                parameters.insert(ep.name(), v);
                params[ep] = v;
            }
            let (evidence, agrees) = evidence(e, &features, &params, false);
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
                evidence,
                agrees,
                params,
                fit: None,
            });
            continue;
        }
        progress(Progress::CandidateStarted { effect: e.name, index, total: candidates.len() });
        let mut free = base_free.clone();
        free.extend(e.params.iter().copied());
        free.extend(companions.iter().copied());
        // Warm start: the best checked point of the screening (the baseline at worst), moved to
        // where the effect's start hook says a fit can begin (the grip above the peak reached).
        let mut start_c = score.map_or(baseline.params, |s| s.start);
        if let Some((_, vals)) = starts.iter().find(|(n, _)| *n == e.name).filter(|(_, v)| !v.is_empty()) {
            for (&q, &t) in e.params.iter().zip(e.typical) {
                if start_c[q] == 0.0 {
                    start_c[q] = t;
                }
            }
            for &(q, v) in vals {
                start_c[q] = v;
            }
        }
        // A candidate's cost need not be known closer than a unit of noise variance: the test
        // thresholds are tens to thousands of units.
        let held = fit_cfg.held.iter().filter(|h| !companions.iter().any(|p| p.name() == h.name)).cloned().collect();
        let ccfg = FitConfig {
            free,
            held,
            mode: FitMode::Joint,
            max_iterations: cfg.candidate_iterations,
            abs_tolerance: CANDIDATE_ABS_TOLERANCE,
            ..fit_cfg.clone()
        };
        let name = e.name;
        let mut res =
            fit(data, &start_c, &ccfg, &mut |it| progress(Progress::CandidateIteration { effect: name, iteration: it.clone() }), cancel)?;
        if e.params.contains(&P::RoadBank) && res.status != FitStatus::Cancelled && road.iter().any(Option::is_some) {
            // The bank was read at the baseline's car; read again at the refitted car's and refitted
            // once more, the road stops holding the car's own mismatch (and the car the road's).
            road = super::road::estimate(level, &res.params.with(P::RoadBank, 0.0))?;
            let rebanked = super::road::with_bank(level, &road);
            res = fit(
                &rebanked,
                &res.params,
                &ccfg,
                &mut |it| progress(Progress::CandidateIteration { effect: name, iteration: it.clone() }),
                cancel,
            )?;
        }
        if res.status == FitStatus::Cancelled {
            cancelled = true;
        }
        let s1 = res.cost.min(s0);
        let kappa = res.kappa.max(1.0);
        let (f_stat, p_value) = test(s0 - s1, s1, q, kappa);
        let moved = e.params.iter().any(|&ep| (res.params[ep] - ep.def().fit_min.unwrap_or(0.0)).abs() > 1e-3 * e.typical_of(ep));
        let explained_fraction = if s0 > 0.0 { ((s0 - s1) / s0).clamp(0.0, 1.0) } else { 0.0 };
        let significant = p_value < cfg.alpha && moved && explained_fraction >= cfg.min_explained && !cancelled;
        for &ep in e.params {
            parameters.insert(ep.name(), res.params[ep]);
            if let Some(ci) = res.free.iter().find(|f| f.name == ep.name()).and_then(|f| f.ci95) {
                confidence.insert(ep.name(), ci);
            }
        }
        let (evidence, agrees) = evidence(e, &features, &res.params, significant);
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
            agrees,
            params: res.params,
            fit: Some(Box::new(res)),
        });
    }
    out.sort_by(|a, b| b.explained_fraction.total_cmp(&a.explained_fraction));
    let verdict = verdict_of(&out).map(|c| c.effect);
    let (conclusion, summary) = match verdict.and_then(|v| out.iter().find(|c| c.effect == v)) {
        Some(c) => {
            let e = EffectDef::by_name(c.effect).map_or("", |e| e.explanation);
            let mut text =
                format!("{} explains {:.0} % of what the baseline leaves ({}): {e}", c.effect, 100.0 * c.explained_fraction, fmt_p(c.p_value));
            if weak(c, &floor) {
                text += if c.agrees {
                    " Added, it leaves the error above the measurement floor (or the floor is unknown): take it as a weak lead, not a finding."
                } else {
                    " The data do not show its signature (see its evidence): take it as a weak lead, not a finding."
                };
            }
            if let Some(first) = out.iter().find(|o| o.significant).filter(|o| o.effect != c.effect) {
                text += &format!(
                    " It is named before {}, which explains {:.0} % but whose signature the data do not show.",
                    first.effect,
                    100.0 * first.explained_fraction
                );
            }
            (Conclusion::Found, text)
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
    // No finding (or a weak lead): an effect may fit as well as the base parameters' far moves.
    let lead_is_weak = verdict.and_then(|v| out.iter().find(|c| c.effect == v)).is_none_or(|c| weak(c, &floor));
    let ambiguous = if lead_is_weak && !cancelled {
        either_or::check(data, &baseline, &fit_cfg, &candidates, &starts, 2 * cfg.candidate_iterations, cancel)?
    } else {
        None
    };
    let (conclusion, summary) = match &ambiguous {
        Some(a) => (Conclusion::Ambiguous, either_or::sentence(a)),
        None => (conclusion, summary),
    };
    Ok(Diagnosis {
        ambiguous,
        baseline,
        baseline_residual,
        floor,
        candidates: out,
        verdict,
        conclusion,
        summary,
        cancelled,
        fit_config: fit_cfg,
        starts,
        road,
    })
}

/// A parameter the configuration holds for a reason other than the data: given by the user, or
/// out of the data's reach (an effect's companion is freed only when the data left it undetermined).
fn held_by_user(cfg: &FitConfig, p: P) -> bool {
    cfg.held.iter().any(|h| h.name == p.name() && !h.undetermined)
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
    ok(rms.lat_acc_g, floor.lat_acc_g) && ok(rms.torque_nm, floor.torque_nm) && ok(rms.yaw_rate_dps, floor.yaw_rate_dps)
}

fn fmt_rms_short(r: &Rms) -> String {
    r.short()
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
// Evidence: the baseline's signals each effect's signature reads (`model::effects::Evidence`).

/// The evidence of a baseline simulation: residuals, simulated signals and inputs on every
/// recording's samples; a raw torque's in Nm through the baseline's scale (`counts_per_nm`), so
/// the signatures' sentences speak Nm.
fn evidence_of(data: &FitData, sim: &Simulation, counts_per_nm: f64) -> Evidence {
    let mut f = Evidence::default();
    for (k, run) in data.runs.iter().enumerate() {
        let n = run.len();
        let t = &run.input.t_recorded;
        let h = (t[n - 1] - t[0]) / (n - 1).max(1) as f64;
        let on_grid = |v: &[f64]| if run.input.resampled { crate::signal::interp_linear_many(&run.input.t, v, t) } else { v.to_vec() };
        // Without an accelerometer the evidence reads v (r - r_model), the lateral acceleration
        // the gyro's residual stands for (MODEL.md §15.7); an EPS log has no lateral evidence.
        let ay_res: Vec<f64> = match (&run.lat_acc, &run.yaw_rate) {
            (Some(a), _) => a.iter().zip(&sim.lat_acc[k]).map(|(m, y)| m - y).collect(),
            (None, Some(r)) => run.speed_at_samples().iter().zip(r.iter().zip(&sim.yaw_rate[k])).map(|(v, (m, y))| v * (m - y)).collect(),
            (None, None) => vec![0.0; n],
        };
        f.ay_res.push(ay_res);
        let per = if run.torque_unit_known { 1.0 } else { 1.0 / counts_per_nm };
        f.td_res.push(run.torque.as_ref().map(|td| td.iter().zip(&sim.torque[k]).map(|(m, y)| (m - y) * per).collect()));
        f.yr_res.push(run.yaw_rate.as_ref().map(|r| r.iter().zip(&sim.yaw_rate[k]).map(|(m, y)| m - y).collect()));
        f.ay_sim.push(sim.lat_acc[k].clone());
        f.ay_sim_rate.push(central_difference(&sim.lat_acc[k], h));
        f.td_sim.push(sim.torque[k].iter().map(|y| y * if run.torque_unit_known { 1.0 } else { 1.0 / counts_per_nm }).collect());
        f.yaw_acc.push(central_difference(&sim.yaw_rate[k], h));
        f.angle.push(on_grid(&run.input.theta));
        f.rate.push(on_grid(&run.input.theta_dot));
        f.accel.push(on_grid(&run.input.theta_ddot));
        let v: Vec<f64> = on_grid(&run.input.vx).iter().map(|x| x * 3.6).collect();
        f.band.push(v.iter().map(|x| (x / SPEED_BAND_KMH).round() as i64).collect());
        f.speed.push(v);
        let ay = run.lateral_response().map_or_else(|| sim.lat_acc[k].clone(), |a| a.into_owned());
        let ay_f = crate::signal::lowpass_zero_phase(&ay, 1.0 / h, METRIC_FILTER_HZ).unwrap_or(ay);
        f.straight.push(residual::phases(&ay_f).iter().map(|&p| p == Phase::Straight).collect());
        f.dt.push(h);
    }
    f
}

/// A significant candidate whose signature is in the data is named before a better one whose
/// signature is not when it explains at least this share of what the better one explains: between
/// candidates the statistics hardly separate, the physics decides; far apart, the statistics do
/// (a signature is a coarse test, and the baseline can absorb part of an effect's mark).
pub const COMPARABLE_SHARE: f64 = 0.5;
/// A verdict whose signature is not in the data and that explains less than this share of what
/// the baseline leaves is a weak lead, not a finding.
pub const WEAK_LEAD_EXPLAINED: f64 = 0.10;

/// A verdict that explains under [`WEAK_LEAD_EXPLAINED`] and either lacks its signature or does not
/// bring what it touches to the floor (`AT_FLOOR`; a touched signal without a known floor, such as
/// a raw torque, does not count as reached).
fn weak(c: &Candidate, floor: &Rms) -> bool {
    if c.explained_fraction >= WEAK_LEAD_EXPLAINED {
        return false;
    }
    if !c.agrees {
        return true;
    }
    let Some(after) = &c.rms_after else { return true };
    let e = EffectDef::by_name(c.effect);
    let touches = |s: Signal| e.is_some_and(|e| e.touches.contains(&s) || e.touches.contains(&Signal::Angle));
    let reached = |a: Option<f64>, f: Option<f64>| matches!((a, f), (Some(a), Some(f)) if a <= AT_FLOOR * f);
    let lateral = !touches(Signal::LatAcc) || reached(after.lat_acc_g, floor.lat_acc_g) || after.lat_acc_g.is_none();
    let torque = !touches(Signal::Torque) || reached(after.torque_nm, floor.torque_nm);
    !(lateral && torque)
}

/// The effect a careful engineer adds first: the best significant candidate (`out` is sorted by
/// explained fraction), unless its signature is not in the data and a comparable significant
/// candidate's is ([`COMPARABLE_SHARE`]).
fn verdict_of(out: &[Candidate]) -> Option<&Candidate> {
    let best = out.iter().find(|c| c.significant)?;
    if best.agrees {
        return Some(best);
    }
    let comparable = out.iter().find(|c| c.significant && c.agrees && c.explained_fraction >= COMPARABLE_SHARE * best.explained_fraction);
    Some(comparable.unwrap_or(best))
}

fn fitted_note(e: &EffectDef, params: &Params) -> String {
    let parts: Vec<String> = e.params.iter().map(|&p| format!("{} = {:.4} {}", p.name(), params[p], p.def().unit)).collect();
    format!(" (fitted {})", parts.join(", "))
}

/// The evidence sentence of one effect and whether its signature agrees: the effect's signature
/// statistic computed from the baseline residual and the recorded signals, phrased as support
/// when the candidate was found (`found`) and the statistic agrees, as its absence otherwise.
pub fn evidence(e: &EffectDef, f: &Evidence, fitted: &Params, found: bool) -> (String, bool) {
    let needs_torque = e.touches.iter().all(|&s| s == Signal::Torque);
    if needs_torque && !f.has_torque() {
        return (format!("no recording has a torque channel, so {} (a torque effect) cannot be seen", e.name), false);
    }
    let sig = (e.signature)(f);
    // The sentence follows the statistic's own numbers: a candidate the test does not confirm is
    // not called absent when its signature points its way.
    let text = match (found, sig.agrees) {
        (true, true) => sig.present,
        (true, false) => format!("the fit finds it, although {}", sig.absent),
        (false, true) => format!("too small to be significant, although its signature points its way: {}", sig.present),
        (false, false) => sig.absent,
    };
    (text + &fitted_note(e, fitted), sig.agrees)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidate(effect: &'static str, explained: f64, significant: bool, agrees: bool) -> Candidate {
        Candidate {
            effect,
            explained_fraction: explained,
            significant,
            p_value: if significant { 1e-6 } else { 0.5 },
            f_statistic: 0.0,
            kappa: 1.0,
            refitted: true,
            rms_after: None,
            parameters: BTreeMap::new(),
            confidence: BTreeMap::new(),
            evidence: String::new(),
            agrees,
            params: Params::nominal(),
            fit: None,
        }
    }

    #[test]
    fn between_comparable_candidates_the_signature_decides_and_far_apart_the_statistics_do() {
        // Sorted by explained fraction, as `diagnose` leaves them.
        let out = [
            candidate("body_roll", 0.30, false, true),
            candidate("tyre_relaxation", 0.064, true, false),
            candidate("long_load_transfer", 0.052, true, true),
        ];
        assert_eq!(verdict_of(&out).map(|c| c.effect), Some("long_load_transfer"), "0.052 is comparable to 0.064: its signature decides");
        // Far apart: the one that explains ten times more stays the verdict without its signature
        // (the baseline can absorb an effect's mark: the probe effect's test).
        let out = [candidate("probe", 0.26, true, false), candidate("column_friction", 0.02, true, true)];
        assert_eq!(verdict_of(&out).map(|c| c.effect), Some("probe"));
        // No significant candidate agrees: the best significant one.
        let out = [candidate("tyre_relaxation", 0.064, true, false), candidate("long_load_transfer", 0.052, true, false)];
        assert_eq!(verdict_of(&out).map(|c| c.effect), Some("tyre_relaxation"));
        // Agreeing but not significant is never the verdict.
        let out = [candidate("body_roll", 0.30, false, true)];
        assert_eq!(verdict_of(&out).map(|c| c.effect), None);
    }
}
