//! `speed_assist` (MODEL.md §12): speed-sensitive power steering, Tassist = Tgain Tmap(Ts) / (1 +
//! kv vx). The assist (`steering::Steering::assist` and its rigid-bar inversion) calls
//! [`assist_divisor`].

use super::{EffectDef, Evidence, Signal, Signature, Slot};
use crate::model::param_def::{P, ParamDecl};

const SLOT: usize = Slot::speed_assist as usize;

pub const PARAMS: &[ParamDecl] = &[ParamDecl {
    name: "assist_speed_factor",
    symbol: "kv",
    unit: "s/m",
    min: 0.0,
    max: 5.0,
    meaning: "Speed-dependent assist: assist divided by (1 + kv vx).",
    lateral: false,
    fit_min: None,
    tunable: true,
    search: None,
    alias: None,
    plausible: None,
}];

#[allow(non_upper_case_globals)]
impl P {
    pub const AssistSpeedFactor: P = P::of_effect(SLOT, 0);
}

pub const EFFECT: EffectDef = EffectDef {
    name: "speed_assist",
    params: &[P::AssistSpeedFactor],
    typical: &[0.03],
    physics: "Tassist = Tgain Tmap(Ts) / (1 + kv vx)",
    explanation: "Speed-sensitive power steering lowers the assist as speed rises, so the steering gets heavier at speed: the torque gradient grows with speed more than the fixed map predicts.",
    touches: &[Signal::Torque],
    calibration: false,
    measure: None,
    signature,
    companions: &[],
    start: None,
    validate: None,
};

/// What the assist of eq. 18 is divided by at speed vx (m/s).
#[inline]
pub fn assist_divisor(kv: f64, vx: f64) -> f64 {
    1.0 + kv * vx
}

/// The torque residual per simulated torque in the slowest and fastest speed bands: a lighter
/// assist at speed makes the measured torque grow against the model's with speed.
fn signature(f: &Evidence) -> Signature {
    let (lo, hi) = f.speed_extremes();
    let td_res = f.td_res_slices();
    let (n, sum) = f.speed.iter().flatten().fold((0usize, 0.0), |(n, s), v| (n + 1, s + v));
    let vbar = sum / n.max(1) as f64;
    let xs: Vec<Vec<f64>> = f.td_sim.iter().zip(&f.speed).map(|(t, v)| t.iter().zip(v).map(|(x, s)| x * (s - vbar)).collect()).collect();
    let (_, r) = f.regress_td(&xs);
    let (glo, ghi) = (f.regress_band(lo.0, &f.td_sim, &td_res), f.regress_band(hi.0, &f.td_sim, &td_res));
    let trend = format!("{:+.1} % against the model at {:.0} km/h and {:+.1} % at {:.0} km/h", 100.0 * glo, lo.1, 100.0 * ghi, hi.1);
    Signature {
        present: format!("the measured torque is {trend} (correlation with torque x speed {r:.2}): the steering gets heavier with speed, as a speed-dependent assist makes it"),
        absent: format!("the torque's deviation from the model does not grow with speed ({trend})"),
        agrees: ghi > glo,
    }
}
