//! Screening of candidate effects at a fitted point: one Jacobian scores every candidate by the
//! Gauss-Newton fall of the cost it would bring (the diagnosis ranks and refits from it).

use nalgebra::{DMatrix, DVector};

use crate::analysis::fit::{
    cost, integration_step, normal_equations, pseudo_inverse, residual_kappa, FitConfig, FitData, FitError, Problem, Scaled, Signals,
};
use crate::model::{Params, SteeringMode, P};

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

/// The probe step into an effect's feasible side, in units of its typical size.
pub const PROBE: f64 = 0.05;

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
    let base_vars: Vec<Scaled> = base_free.iter().map(|&p| Scaled::new(p, params[p], &cfg.bounds)).collect();
    let effect_params: Vec<P> = {
        let mut v: Vec<P> = Vec::new();
        for &p in groups.iter().flatten() {
            if !v.contains(&p) && !base_free.contains(&p) {
                v.push(p);
            }
        }
        v
    };
    let effect_vars: Vec<Scaled> = effect_params.iter().map(|&p| Scaled::new(p, 0.0, &cfg.bounds)).collect();
    let mut all_vars = base_vars.clone();
    all_vars.extend(effect_vars.iter().copied());
    let dt = integration_step(params, &all_vars, cfg.dt, data.max_speed_mps())?;
    let pb = Problem {
        data,
        base: *params,
        vars: base_vars,
        mode: SteeringMode::Compliant,
        signals: Signals { torque: cfg.use_torque, ..Signals::ALL }.without_yaw_rate(!cfg.use_yaw_rate),
        dt,
        wheelbase: None,
        priors: cfg.priors.iter().filter(|q| base_free.contains(&q.param)).copied().collect(),
        noise: cfg.weights.unwrap_or(data.noise),
    };
    let z = vec![0.0; base_free.len()];
    let r = pb.residual(&z)?;
    let mut cols = pb.jacobian(&z, &r);
    // Secant columns per unit of typical size, then the probe columns: a small step from "off"
    // into the feasible side, per unit of typical size (a one-sided score test). The secant alone
    // can miss an effect whose full typical size overshoots (a saturation whose typical fall-off is
    // far more than the data show scores as a loss); the probe sees the slope where it starts.
    let ne = effect_vars.len();
    let secant_sets: Vec<Params> = effect_vars.iter().map(|v| params.with(v.p, v.scale)).collect();
    // Never below an effect's fit floor (a relaxation length shorter than the step resolves).
    let probe_at: Vec<f64> = effect_vars.iter().map(|v| (PROBE * v.scale).max(v.value(v.lo)).min(v.scale)).collect();
    let probe_sets: Vec<Params> = effect_vars.iter().zip(&probe_at).map(|(v, &x)| params.with(v.p, x)).collect();
    let all_sets: Vec<Params> = secant_sets.into_iter().chain(probe_sets).collect();
    for (k, res) in pb.residuals(&all_sets).into_iter().enumerate() {
        let per = if k < ne { 1.0 } else { probe_at[k - ne] / effect_vars[k - ne].scale };
        cols.push(match res {
            Ok(rt) if rt.len() == r.len() => rt.iter().zip(&r).map(|(a, b)| (a - b) / per).collect(),
            // Not simulable there: the effect cannot be scored that way.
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
        // The secant's and the probe's predictions; the better one scores the group.
        let score_with = |offset: usize| -> (f64, Vec<f64>) {
            let mut idx = base_idx.clone();
            idx.extend(gi.iter().map(|&j| j + offset));
            let (total, step) = gain(&idx);
            let mut delta = (total - base_gain).max(0.0);
            // A one-sided effect asked to go below "off" explains nothing.
            for (k, &j) in gi.iter().enumerate() {
                let v = &effect_vars[j - nb];
                if step[nb + k] < 0.0 && v.value(v.lo) >= 0.0 && gi.len() == 1 {
                    delta = 0.0;
                }
            }
            (delta, step)
        };
        let (sec, probe) = (score_with(0), score_with(ne));
        let (delta, step) = if probe.0 > sec.0 { probe } else { sec };
        let mut values = Vec::new();
        let (mut only, mut typical) = (*params, *params);
        for (k, &j) in gi.iter().enumerate() {
            let v = &effect_vars[j - nb];
            // z counts from "off" (0) in units of the typical size.
            let value = (step[nb + k] * v.scale).clamp(v.value(v.lo), v.value(v.hi));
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
        let off_ok = groups[k].iter().all(|&p| Scaled::new(p, 0.0, &cfg.bounds).reference == 0.0);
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
