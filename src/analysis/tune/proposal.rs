//! The proposal of the next tuning step (MODEL.md §16): metric residuals scaled per metric, a
//! Jacobian of the tunable Table 5 parameters (one +10 % closed-loop finite difference each) and the
//! best small subset of parameters by bounded least squares.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use serde::Serialize;

use super::comparison::{b_key, compare_cancellable, rms, CarRun, Comparison, Control, RunComparison};
use super::{tunable, MAX_PARAMS_PER_STEP, MAX_STEP, MIN_GAIN};
use crate::model::{Params, P};
use crate::sim::SimConfig;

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

/// Scaled misfit of a comparison, with the scales of a reference comparison (so two steps are
/// measured with one ruler).
pub fn misfit(c: &Comparison, reference: &Comparison) -> f64 {
    residuals(c, &Scales::of(reference)).e.iter().map(|x| x * x).sum()
}
