//! Two explanations that fit alike (MODEL.md §19.1). The base fit can reach the measurement floor
//! by moving parameters far from where they started (the data sheet, the preset), where an effect
//! reaches the same floor with them kept: on a car logged without a gyro, a body's roll raises the
//! accelerometer's reading by a tenth, and so does a steering ratio a tenth quicker with a trail a
//! fifth shorter (the torque then matches again). The data cannot tell them apart; the diagnosis
//! says so, names both and what data would separate them, rather than calling the rest noise.
//!
//! The check: hold the parameters the baseline moved far at their start, refit the rest
//! (the anchored baseline), screen the candidate effects from there, refit the best few with the
//! moved parameters still held. Each that fits alike (its weighted cost within [`ALIKE`] of the
//! free baseline's) is an alternative.

use std::sync::atomic::AtomicBool;

use serde::Serialize;

use super::screen::screen;
use crate::analysis::fit::{fit, FitConfig, FitData, FitError, FitMode, FitResult, FitStatus, Held};
use crate::model::effects::Signal;
use crate::model::{EffectDef, Params, P};

/// A base parameter the baseline moved by more than this fraction of its start (and beyond its
/// own 95 % interval) moved far: a data sheet's mass, ratio or trail is rarely off by more.
pub const FAR_MOVE: f64 = 0.05;
/// Two fits are alike when their weighted costs differ by less than this fraction (RMS within
/// about 5 %: what the eye cannot tell on a plot, and far beyond the costs' noise of sqrt(2 N)).
pub const ALIKE: f64 = 0.1;
/// The anchored baseline must be clearly worse than the free one for the moved parameters to
/// matter (its cost at least this much above).
pub const NEEDED: f64 = 0.25;
/// How many of the screened candidates are refitted with the moved parameters held.
pub const REFITS: usize = 3;

/// A parameter the baseline moved far from its start.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Moved {
    pub name: &'static str,
    pub start: f64,
    pub value: f64,
    /// value/start - 1.
    pub change: f64,
}

/// Either the base parameters moved, or an effect with them kept: both fit alike.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ambiguous {
    /// The effects that fit alike with the moved parameters held at their start.
    pub effects: Vec<&'static str>,
    /// The parameters the base fit moved far instead (names).
    pub parameters: Vec<&'static str>,
    pub moved: Vec<Moved>,
    /// What data would tell the explanations apart, one sentence.
    pub separate_by: String,
    /// Each effect's fit with the moved parameters held: its weighted cost over the free
    /// baseline's (1 = alike).
    pub cost_ratio: Vec<f64>,
    /// The fitted parameter set of each alternative (same order as `effects`).
    #[serde(skip)]
    pub params: Vec<Params>,
}

/// The base parameters `baseline` moved far from their start.
pub fn moved_far(baseline: &FitResult) -> Vec<Moved> {
    baseline
        .free
        .iter()
        .filter_map(|f| {
            let p = P::from_name(f.name)?;
            // A raw torque's counts per Nm starts from a guess: its move is calibration, not physics.
            if !p.is_base() || p == P::TorqueGainLog || f.start == 0.0 {
                return None;
            }
            let change = f.value / f.start - 1.0;
            let outside = f.ci95.is_some_and(|[lo, hi]| f.start < lo || f.start > hi);
            (change.abs() > FAR_MOVE && outside).then_some(Moved { name: f.name, start: f.start, value: f.value, change })
        })
        .collect()
}

/// The check of the module docs. `candidates` are the effects the diagnosis tried; `starts`
/// their start hooks' values. None when nothing moved far, the moved parameters are not
/// needed, or no effect fits alike with them held.
#[allow(clippy::too_many_arguments)]
pub fn check(
    data: &FitData,
    baseline: &FitResult,
    fit_cfg: &FitConfig,
    candidates: &[&'static EffectDef],
    starts: &[(&'static str, Vec<(P, f64)>)],
    iterations: usize,
    cancel: &AtomicBool,
) -> Result<Option<Ambiguous>, FitError> {
    let moved = moved_far(baseline);
    if moved.is_empty() || candidates.is_empty() || baseline.status == FitStatus::Cancelled {
        return Ok(None);
    }
    let held_ps: Vec<P> = moved.iter().filter_map(|m| P::from_name(m.name)).collect();
    let base_free: Vec<P> = baseline.free.iter().filter_map(|f| P::from_name(f.name)).filter(|p| !held_ps.contains(p)).collect();
    let mut held = fit_cfg.held.clone();
    let mut start = baseline.params;
    for m in &moved {
        let p = P::from_name(m.name).expect("a fitted parameter's name");
        start[p] = m.start;
        held.push(Held {
            name: m.name,
            value: m.start,
            reason: "held at its start to try an effect in its place".into(),
            undetermined: false,
        });
    }
    let acfg = FitConfig { free: base_free.clone(), held: held.clone(), mode: FitMode::Joint, ..fit_cfg.clone() };
    let anchored = fit(data, &start, &acfg, &mut |_| {}, cancel)?;
    let s0 = baseline.cost.max(1e-300);
    if anchored.status == FitStatus::Cancelled || anchored.cost < (1.0 + NEEDED) * s0 {
        return Ok(None);
    }
    let effects: Vec<&'static EffectDef> =
        candidates.iter().copied().filter(|e| e.params.iter().all(|p| !held_ps.contains(p) && !base_free.contains(p))).collect();
    if effects.is_empty() {
        return Ok(None);
    }
    let groups: Vec<Vec<P>> = effects.iter().map(|e| e.params.to_vec()).collect();
    let scr = screen(data, &anchored.params, &base_free, &groups, &acfg, REFITS)?;
    let mut order: Vec<usize> = (0..effects.len()).filter(|&i| scr.scores[i].delta_cost > 0.0).collect();
    order.sort_by(|&a, &b| scr.scores[b].delta_cost.total_cmp(&scr.scores[a].delta_cost));
    let mut out = Ambiguous {
        effects: Vec::new(),
        parameters: moved.iter().map(|m| m.name).collect(),
        moved,
        separate_by: String::new(),
        cost_ratio: Vec::new(),
        params: Vec::new(),
    };
    for &i in order.iter().take(REFITS) {
        let e = effects[i];
        let mut free = base_free.clone();
        free.extend(e.params.iter().copied());
        for &c in e.companions {
            if !free.contains(&c) && !held_ps.contains(&c) {
                free.push(c);
            }
        }
        let mut s = scr.scores[i].start;
        for (&q, &t) in e.params.iter().zip(e.typical) {
            if s[q] == 0.0 {
                s[q] = t;
            }
        }
        for (_, vals) in starts.iter().filter(|(n, _)| *n == e.name) {
            for &(q, v) in vals {
                s[q] = v;
            }
        }
        let held_e = held.iter().filter(|h| !free.iter().any(|p| p.name() == h.name)).cloned().collect();
        let ecfg = FitConfig { free, held: held_e, mode: FitMode::Joint, max_iterations: iterations, ..fit_cfg.clone() };
        let res = fit(data, &s, &ecfg, &mut |_| {}, cancel)?;
        if res.status == FitStatus::Cancelled {
            return Ok(None);
        }
        let ratio = res.cost / s0;
        if ratio <= 1.0 + ALIKE {
            out.effects.push(e.name);
            out.cost_ratio.push(ratio);
            out.params.push(res.params);
        }
    }
    // Best fitting first.
    let mut idx: Vec<usize> = (0..out.effects.len()).collect();
    idx.sort_by(|&a, &b| out.cost_ratio[a].total_cmp(&out.cost_ratio[b]));
    out.effects = idx.iter().map(|&i| out.effects[i]).collect();
    out.cost_ratio = idx.iter().map(|&i| out.cost_ratio[i]).collect();
    out.params = idx.iter().map(|&i| out.params[i]).collect();
    if out.effects.is_empty() {
        return Ok(None);
    }
    out.separate_by = separate_by(data, &out);
    Ok(Some(out))
}

/// What would tell the explanations apart: a signal the alternatives change differently that
/// the recording lacks, and always the moved parameters measured on the car.
fn separate_by(data: &FitData, a: &Ambiguous) -> String {
    let mut ways = Vec::new();
    let effects: Vec<&EffectDef> = a.effects.iter().filter_map(|n| EffectDef::by_name(n)).collect();
    let no_gyro = !data.has_yaw_rate();
    // An effect that acts on the lateral acceleration alone (what the accelerometer reads, or a
    // push the tyres do not make) is told from a quicker car by the yaw rate.
    let lateral_only: Vec<&str> =
        effects.iter().filter(|e| e.touches.contains(&Signal::LatAcc) && !e.touches.contains(&Signal::Torque)).map(|e| e.name).collect();
    if no_gyro && !lateral_only.is_empty() {
        ways.push(format!(
            "a yaw-rate gyro ({} changes the lateral acceleration the accelerometer reads, not how much the car turns; moved {} change both)",
            lateral_only.join(" or "),
            a.parameters.join(", ")
        ));
    }
    if !data.has_torque() && effects.iter().any(|e| e.touches.contains(&Signal::Torque)) {
        ways.push("the steering torque".to_string());
    }
    ways.push(format!("{} taken from the car's data sheet or measured on it and given (held) in the fit", a.parameters.join(", ")));
    ways.push("runs at other speeds and lateral accelerations, where the two part".to_string());
    ways.join("; or ")
}

/// The sentence the summary carries.
pub fn sentence(a: &Ambiguous) -> String {
    let moved: Vec<String> = a.moved.iter().map(|m| format!("{} {:+.0} %", m.name, 100.0 * m.change)).collect();
    format!(
        "Two explanations fit alike: either the base parameters are far from their start ({}), or {} is missing and they are kept (it fits within {:.0} % of the same cost). These data cannot tell them apart; they would be separated by {}.",
        moved.join(", "),
        a.effects.join(" or "),
        100.0 * (a.cost_ratio.iter().copied().fold(1.0, f64::max) - 1.0).max(0.0),
        a.separate_by
    )
}
