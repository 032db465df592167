//! The bounded Levenberg-Marquardt solver and the covariance at its end point.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{DMatrix, DVector};

use super::covariance::{correlation_warnings, normal_equations, pseudo_inverse, residual_kappa};
use super::problem::{cost, integration_step, rms_of, Problem, Scaled};
use super::zero_points::commensurate_weight;
use super::{
    linear_tyre_pacejka, FitConfig, FitData, FitError, FitMode, FitResult, FitStatus, FittedParam, Iteration, Observer, Rms, Signals,
};
use crate::model::{EffectDef, Params, SteeringMode, P};

/// One bounded Levenberg-Marquardt run. Appends to `history` (continuing its numbering).
#[allow(clippy::too_many_arguments)]
pub(crate) fn run_lm(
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
    let vars: Vec<Scaled> = free.iter().map(|&p| Scaled::new(p, start[p], &cfg.bounds)).collect();
    let dt = integration_step(start, &vars, cfg.dt, data.max_speed_mps())?;
    let wheelbase = match (free.contains(&P::CgToFront), free.contains(&P::CgToRear)) {
        (true, false) => Some((P::CgToFront, P::CgToRear, start.wheelbase())),
        (false, true) => Some((P::CgToRear, P::CgToFront, start.wheelbase())),
        _ => None,
    };
    let priors = cfg.priors.iter().filter(|q| free.contains(&q.param)).copied().collect();
    let mut pb = Problem { data, base: *start, vars, mode, signals, dt, wheelbase, priors, noise: cfg.weights.unwrap_or(data.noise) };
    let n = free.len();
    let mut z: Vec<f64> = vec![0.0; n];
    // A start outside the box was clamped into it by `Scaled::new` (reference = clamped start).
    let mut r = pb.residual(&z).map_err(|e| match e {
        FitError::Simulation(m) => FitError::Simulation(format!("the start parameters cannot be simulated: {m}")),
        other => other,
    })?;
    if !pb.priors.is_empty() {
        // The priors on the samples' footing at the start (fixed for the fit, so the cost stays one function).
        let samples = r.len() - pb.priors.len();
        let w = commensurate_weight(cost(&r[..samples]) / samples.max(1) as f64, residual_kappa(&pb, &r));
        for q in &mut pb.priors {
            q.weight = w;
        }
        r = pb.residual(&z)?;
    }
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
            rms_lat_acc_g: rms.lat_acc_g.unwrap_or(f64::NAN),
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
        let sd_z = (var.is_finite() && var > 0.0 && a[(j, j)] > 0.0).then(|| var.sqrt());
        let determined = sd_z.is_some_and(|sz| v.determined(z[j], sz));
        let std = sd_z.map(|sz| v.sd(z[j], sz));
        let value = params[v.p];
        // An effect parameter at its lower bound is simply "off" (0, or its declared fit floor).
        let off_at_lo = EffectDef::owning(v.p).is_some() && (v.value(v.lo) == 0.0 || v.p.def().fit_min.is_some());
        let at_bound = (z[j] - v.hi).abs() < 1e-9 || ((z[j] - v.lo).abs() < 1e-9 && !off_at_lo);
        fitted.push(FittedParam {
            name: v.p.name(),
            effect: EffectDef::owning(v.p).map(|e| e.name),
            start: start[v.p],
            value,
            std,
            ci95: sd_z.filter(|_| determined).map(|sz| v.ci95(z[j], sz)),
            determined,
            log_scale: v.log,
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
    // The Pacejka case has its own, more specific warning (`structural_warnings`); a pair one of
    // whose members has a prior is told apart by it (the straights' readings).
    let mut skip = linear_tyre_pacejka(free, start);
    skip.extend(pb.priors.iter().map(|q| q.param));
    let mut warnings = correlation_warnings(&pb.vars, &corr, &skip);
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
        noise: pb.noise,
        mode: if step == "joint" { FitMode::Joint } else { FitMode::TwoStep },
        calibration: Vec::new(),
        held: Vec::new(),
        priors: Vec::new(),
    })
}
