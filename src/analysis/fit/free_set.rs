//! The default free set (docs/MODEL.md §11.9): what a fit frees when the user names no parameter,
//! chosen from what the user gave and what the recordings can see, with the reason for every
//! parameter held.
//!
//! 1. A value the user gave (the data sheet's mass, wheelbase, centre of gravity, steering ratio,
//!    a stated yaw inertia: provenance "given") stays fixed unless it is freed by name.
//! 2. Without a torque channel in the cost, a parameter that reaches the lateral response only
//!    through the steering torque or the rack's compliance (the assist, the aligning torque's trail
//!    and lift lever, the torsion bar) is held: with the angle imposed, what it does to the lateral
//!    acceleration is a fraction of a percent that a misfit of the tyres would take over.
//! 3. A torque channel the model cannot follow is not the driver's steering torque (a
//!    driver-assistance system steered, or the sensor reads something else): below
//!    `MIN_TORQUE_CORRELATION` between the recorded torque and the start model's, the fit uses the
//!    lateral response alone and says so.
//! 4. Of the rest, an identifiable subset: the Jacobian at the start, weighted as the fit weights
//!    it, is orthogonalised greedily (the column with the most information left first, as in a
//!    pivoted QR). A column that keeps less than `MIN_INDEPENDENCE` of its length after the chosen
//!    ones are projected out is a combination of them (collinearity index above 1/MIN_INDEPENDENCE)
//!    and is held, naming the chosen parameter it is most alike; one whose predicted 95 % interval
//!    is wider than its search range is held as unseen.
//! 5. After the fit, a parameter left *not determined* is held at its start and the fit repeated
//!    (`fit_default`), so nothing left free is undetermined.

use std::sync::atomic::AtomicBool;

use serde::Serialize;

use super::problem::{integration_step, Problem, Scaled};
use super::residual_kappa;
use super::{
    calibration, effective_free, fit, is_lateral, zero_points, FitConfig, FitData, FitError, FitResult, NoiseLevels, Observer, Signals,
};
use super::{DEFAULT_FREE, FIT_MAX_DT};
use crate::model::{Model, Params, SteeringMode, P};
use crate::sim::replay::replay_with_step;

/// A parameter the fit holds, with its value and why (one sentence).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Held {
    pub name: &'static str,
    pub value: f64,
    pub reason: String,
    /// Held because these data could not determine it (not given by the user): a fit that adds
    /// an effect which makes it identifiable (`EffectDef::companions`) frees it again.
    #[serde(skip)]
    pub undetermined: bool,
}

/// Smallest share of a Jacobian column's length left after projecting out the chosen columns for it
/// to be fitted (0.1: a collinearity index of 10, Belsley's "moderate" dependence; above it the
/// pair's interval grows tenfold and the fit trades one for the other).
pub const MIN_INDEPENDENCE: f64 = 0.1;
/// Smallest correlation between a recorded torque and the start model's for the torque to enter
/// the default fit as the driver's steering torque.
pub const MIN_TORQUE_CORRELATION: f64 = 0.5;
/// Rounds of "hold what is not determined, fit again" in [`fit_default`].
const MAX_ROUNDS: usize = 3;

/// The default fit's configuration for these recordings and this start: free parameters, held ones
/// with reasons, whether the torque is used, the zero points' priors. `given` are the parameters
/// the user gave; `base` the settings to start from, whose `free` lists parameters named by the
/// user (e.g. `--calibrate` terms): those are fitted whatever the choice.
pub fn choose(data: &FitData, start: &Params, given: &[P], base: &FitConfig) -> Result<FitConfig, FitError> {
    let mut cfg = base.clone();
    let mut held: Vec<Held> = Vec::new();
    let hold = |held: &mut Vec<Held>, p: P, reason: String, undetermined: bool| {
        if !held.iter().any(|h| h.name == p.name()) {
            held.push(Held { name: p.name(), value: start[p], reason, undetermined });
        }
    };
    let mut notes = Vec::new();
    // 3. A torque channel the model cannot follow.
    if cfg.use_torque && data.has_torque() {
        if let Some(r) = torque_correlation(data, start, cfg.dt) {
            if r < MIN_TORQUE_CORRELATION {
                cfg.use_torque = false;
                notes.push(format!(
                    "the recorded torque does not follow the steering as a driver's torque would (correlation {r:.2} with the model's, below {MIN_TORQUE_CORRELATION}): a driver-assistance system probably steered, so the lateral response alone is fitted"
                ));
            }
        }
    }
    let torque = cfg.use_torque && data.has_torque();
    // A recording without a response channel is fitted on the others (MODEL.md §15.7).
    if !data.has_lat_acc() {
        let on = match (data.has_yaw_rate() && cfg.use_yaw_rate, torque) {
            (true, true) => "the yaw rate and the steering torque",
            (true, false) => "the yaw rate",
            (false, _) => "the steering torque",
        };
        notes.push(format!(
            "no recording has a lateral acceleration channel: the model is fitted on {on}, its lateral acceleration is simulated, not compared, and the diagnosis reads the lateral evidence from v r"
        ));
    }
    let mut cands: Vec<P> = effective_free(start, DEFAULT_FREE);
    for p in zero_points::default_terms(data, cfg.use_yaw_rate) {
        if !cands.contains(&p) {
            cands.push(p);
        }
    }
    let named = base.free.clone();
    // A torque in raw counts is compared only through its scale: the scale is chosen first, and
    // the steering-side parameters are then judged by what the data see beside it (the assist's
    // curve, in Nm, tells the scale from the trail).
    let mut forced = named.clone();
    if torque {
        for p in calibration::required_terms(data) {
            if !forced.contains(&p) {
                forced.push(p);
            }
        }
    }
    let mut keep = Vec::new();
    for p in cands.into_iter().filter(|p| !named.contains(p)) {
        if given.contains(&p) {
            let what = if p == P::PinionRadius { "the steering ratio is given" } else { "given" };
            hold(&mut held, p, format!("held at the data-sheet value: {what}"), false);
        } else if !torque && !is_lateral(p) {
            let why = if data.has_torque() { "the fit leaves out" } else { "no recording has" };
            hold(&mut held, p, format!("held: it reaches the lateral response only through the steering torque, which {why}"), false);
        } else {
            keep.push(p);
        }
    }
    // Given parameters of effects that are on are held as well (effective_free would add them).
    for &p in given {
        if !p.is_base() && start[p] != 0.0 {
            hold(&mut held, p, "held at the data-sheet value: given".into(), false);
        }
    }
    let signals = Signals { torque, ..Signals::ALL }.without_yaw_rate(!cfg.use_yaw_rate);
    keep.retain(|p| !forced.contains(p));
    let (free, unseen) = identifiable(data, start, &forced, &keep, signals, &cfg)?;
    for (p, reason) in unseen {
        hold(&mut held, p, reason, true);
    }
    cfg.free = free;
    cfg.priors = zero_points::priors(data, &cfg.free);
    cfg.held = held;
    cfg.notes = notes;
    Ok(cfg)
}

/// Correlation of the recorded torque with the start model's over the runs that have one (None
/// when it cannot be formed). A raw channel in counts correlates just the same.
fn torque_correlation(data: &FitData, start: &Params, dt: f64) -> Option<f64> {
    let dt = integration_step(start, &[], dt.min(FIT_MAX_DT), data.max_speed_mps()).ok()?;
    let model = Model::new(&start.with(P::TorqueGainLog, 0.0)).ok()?.with_mode(SteeringMode::Compliant);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for run in &data.runs {
        let Some(td) = &run.torque else { continue };
        let sim = replay_with_step(&model, &run.input, dt).ok()?;
        let mx = td.iter().sum::<f64>() / td.len() as f64;
        let my = sim.torque.iter().sum::<f64>() / sim.torque.len() as f64;
        for (x, y) in td.iter().zip(&sim.torque) {
            sxy += (x - mx) * (y - my);
            sxx += (x - mx) * (x - mx);
            syy += (y - my) * (y - my);
        }
    }
    let r = sxy / (sxx * syy).sqrt();
    r.is_finite().then_some(r)
}

/// A candidate the identifiability test left out, with the reason.
type Unseen = (P, String);

/// Step 4: `forced` and the identifiable subset of `optional` at the start, and the reason for
/// each one left out.
fn identifiable(
    data: &FitData,
    start: &Params,
    forced: &[P],
    optional: &[P],
    signals: Signals,
    cfg: &FitConfig,
) -> Result<(Vec<P>, Vec<Unseen>), FitError> {
    if optional.is_empty() {
        return Ok((forced.to_vec(), Vec::new()));
    }
    let cands: Vec<P> = forced.iter().chain(optional).copied().collect();
    let vars: Vec<Scaled> = cands.iter().map(|&p| Scaled::new(p, start[p], &cfg.bounds)).collect();
    let dt = integration_step(start, &vars, cfg.dt, data.max_speed_mps())?;
    // The straights' priors take part: a zero point they pin down is not confused with another.
    let priors = zero_points::priors(data, &cands);
    let pb = Problem {
        data,
        base: *start,
        vars,
        mode: SteeringMode::Compliant,
        signals,
        dt,
        wheelbase: None,
        priors,
        noise: cfg.weights.unwrap_or(data.noise),
    };
    let z = vec![0.0; cands.len()];
    let r = pb.residual(&z)?;
    let cols = pb.jacobian(&z, &r);
    // The noise scale of the intervals if the fit reaches the noise: the residual's long-run
    // variance factor at the start (its structure), not its size, which the fit is there to
    // lower; step 5 catches a parameter this judges too kindly.
    let s2 = residual_kappa(&pb, &r).max(1.0);
    let norms: Vec<f64> = cols.iter().map(|c| c.iter().map(|v| v * v).sum::<f64>().sqrt()).collect();
    let mut chosen: Vec<usize> = Vec::new();
    // The chosen columns projected out of the rest (the zero points with priors are not).
    let mut projected: Vec<usize> = Vec::new();
    let mut left: Vec<usize> = (0..cands.len()).collect();
    let mut out = Vec::new();
    let mut resid: Vec<Vec<f64>> = cols.clone();
    while !left.is_empty() {
        // The forced ones first, then the column with the most information left.
        let k = if left[0] < forced.len() {
            0
        } else {
            (0..left.len()).max_by(|&a, &b| norm(&resid[left[a]]).total_cmp(&norm(&resid[left[b]]))).unwrap_or(0)
        };
        let j = left.remove(k);
        let rest = norm(&resid[j]);
        let v = &pb.vars[j];
        // A zero point with a prior from the straights is bounded by it: fitted, and kept out of
        // the others' tests (its data column alone may well repeat another's).
        if pb.priors.iter().any(|q| q.param == cands[j]) {
            chosen.push(j);
            continue;
        }
        let is_forced = j < forced.len();
        if is_forced && rest > 0.0 && rest.is_finite() {
            project_out(&mut resid, &left, j, rest);
            projected.push(j);
            chosen.push(j);
            continue;
        }
        if norms[j] == 0.0 || !rest.is_finite() || is_forced {
            out.push((cands[j], format!("held: {} does not change the fitted signals of these recordings", cands[j].name())));
            continue;
        }
        if rest < MIN_INDEPENDENCE * norms[j] {
            let like = projected
                .iter()
                .copied()
                .max_by(|&a, &b| cosine(&cols[a], &cols[j]).abs().total_cmp(&cosine(&cols[b], &cols[j]).abs()))
                .map(|a| cands[a].name())
                .unwrap_or("the others");
            out.push((cands[j], format!("held at its start value: the data cannot tell {} from {like}", cands[j].name())));
            continue;
        }
        // Its standard deviation with the chosen ones free is at least sqrt(s2)/rest (in z).
        let sd_z = s2.sqrt() / rest;
        if !v.determined(0.0, sd_z) {
            out.push((
                cands[j],
                format!(
                    "held at its start value: these recordings do not see {} (its interval would be wider than its range)",
                    cands[j].name()
                ),
            ));
            continue;
        }
        project_out(&mut resid, &left, j, rest);
        projected.push(j);
        chosen.push(j);
    }
    chosen.sort_unstable();
    // Keep the candidates' own order for the report.
    Ok((chosen.into_iter().map(|j| cands[j]).collect(), out))
}

/// Remove the direction of column `j` (of length `len`) from the columns `left` (Gram-Schmidt).
fn project_out(resid: &mut [Vec<f64>], left: &[usize], j: usize, len: f64) {
    let e: Vec<f64> = resid[j].iter().map(|x| x / len).collect();
    for &i in left {
        let d: f64 = resid[i].iter().zip(&e).map(|(a, b)| a * b).sum();
        for (x, b) in resid[i].iter_mut().zip(&e) {
            *x -= d * b;
        }
    }
}

fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn cosine(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    d / (norm(a) * norm(b)).max(1e-300)
}

/// The default fit: [`choose`], the fit, and while a free parameter is left *not determined*, that
/// parameter held at its start and the fit repeated (at most `MAX_ROUNDS` times). Returns the
/// result and the configuration it was fitted with (a diagnosis refits its candidates with it).
pub fn fit_default(
    data: &FitData,
    start: &Params,
    given: &[P],
    base: &FitConfig,
    observer: Observer,
    cancel: &AtomicBool,
) -> Result<(FitResult, FitConfig), FitError> {
    let mut cfg = choose(data, start, given, base)?;
    let mut res = fit(data, start, &cfg, &mut *observer, cancel)?;
    for _ in 0..MAX_ROUNDS {
        let named = |n: &str| base.free.iter().any(|p| p.name() == n);
        let undetermined: Vec<&'static str> = res.free.iter().filter(|f| !f.determined && !named(f.name)).map(|f| f.name).collect();
        if undetermined.is_empty() || res.status == super::FitStatus::Cancelled {
            break;
        }
        for name in undetermined {
            let Some(p) = P::from_name(name) else { continue };
            cfg.free.retain(|&q| q != p);
            cfg.held.push(Held {
                name,
                value: start[p],
                reason: "held at its start value: the fit left it not determined (its interval is wider than its range)".into(),
                undetermined: true,
            });
        }
        cfg.priors.retain(|q| cfg.free.contains(&q.param));
        if cfg.free.is_empty() {
            break;
        }
        res = fit(data, start, &cfg, &mut *observer, cancel)?;
    }
    // A torque the model cannot follow (its misfit far above its noise: a sensor or an EPS the
    // model does not describe) would bend the lateral parameters to chase it; weighed by its
    // misfit it sets its scale and the steering side without outweighing the lateral response.
    if let Some(w) = misfit_weights(data, &res, &cfg).filter(|_| res.status != super::FitStatus::Cancelled) {
        let ratio = w.torque_nm / cfg.weights.unwrap_or(data.noise).torque_nm;
        cfg.weights = Some(w);
        cfg.notes.push(format!(
            "the torque's misfit is {ratio:.1} times its noise level, more than the model can follow, so it is weighed by its misfit: it sets the steering side and its scale without outweighing the lateral response"
        ));
        res = fit(data, start, &cfg, &mut *observer, cancel)?;
    }
    Ok((res, cfg))
}

/// A torque misfit this many times its noise level is more than noise: the model's own error.
pub const TORQUE_MISFIT_FACTOR: f64 = 3.0;

/// The weights a torque the fit could not follow is refitted with: its residual's RMS per sample
/// (in the channel's own unit, counts for a raw torque) in place of its noise level; None when the
/// torque is not in the cost or is within [`TORQUE_MISFIT_FACTOR`] of its noise.
fn misfit_weights(data: &FitData, res: &FitResult, cfg: &FitConfig) -> Option<NoiseLevels> {
    if !(cfg.use_torque && data.has_torque()) {
        return None;
    }
    let noise = cfg.weights.unwrap_or(data.noise);
    let misfit_nm = res.rms_after.raw_torque_nm?;
    // A raw torque's residual is in counts: exp(gT) counts per Nm.
    let raw = data.runs.iter().any(|r| r.torque.is_some() && !r.torque_unit_known);
    let misfit = if raw { misfit_nm * res.params[P::TorqueGainLog].exp() } else { misfit_nm };
    (misfit > TORQUE_MISFIT_FACTOR * noise.torque_nm).then_some(NoiseLevels { torque_nm: misfit, estimated: false, ..noise })
}
