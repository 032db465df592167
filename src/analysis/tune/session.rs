//! A tuning session: steps kept as Sim nominal, Sim A, Sim B, ... (the paper's names), each the
//! previous parameters with accepted changes, and the automatic session over proposals.

use std::collections::BTreeMap;

use serde::Serialize;

use super::comparison::{compare_cancellable, CarRun, Comparison, Control, RmsErrors};
use super::proposal::{misfit, propose, Change};
use crate::model::{Params, P};
use crate::sim::SimConfig;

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
