//! The steering feel a fit read from the driver's own torque (MODEL.md §15.8): how much of the
//! drive the driver steered, the raw torque's scale (counts per Nm) and the torque gradient of
//! the fitted car with their 95 % intervals, or, with too little driver steering, one sentence
//! saying so.

use serde::Serialize;

use super::{FitData, FitResult};
use crate::model::derived::derive;
use crate::model::{Params, P};

/// Fewer seconds of driver steering than this tell a torque's scale and gradient only roughly.
pub const MIN_DRIVER_STEERING_S: f64 = 5.0;

/// A value with its 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval {
    pub value: f64,
    pub ci95: [f64; 2],
}

/// The torque gradient of the fitted car at a speed.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Gradient {
    /// Static driver torque per g at the operating point of `model::derived`, Nm/g.
    pub value: f64,
    pub ci95: [f64; 2],
    /// The mean speed of the driver's stretches, km/h.
    pub speed_kmh: f64,
}

/// What the driver's torque told the fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SteeringFeel {
    /// Seconds whose torque the fit compared (the driver's), and of the recordings in all.
    pub driver_seconds: f64,
    pub total_seconds: f64,
    /// Counts per Nm of a raw torque channel, when its scale was fitted.
    pub counts_per_nm: Option<Interval>,
    pub torque_gradient: Option<Gradient>,
    /// The finding, or what the data cannot tell, in one sentence.
    pub sentence: String,
}

/// The steering feel of `res`, fitted on `data`; None when no recording has a torque channel and
/// nothing was left out (there is nothing to say about a torque).
pub fn steering_feel(data: &FitData, res: &FitResult) -> Option<SteeringFeel> {
    let secs = |r: &super::FitRun| {
        let t = &r.input.t_recorded;
        t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0)
    };
    let total: f64 = data.runs.iter().map(secs).sum();
    let driver: f64 = data.runs.iter().filter(|r| r.torque.is_some()).map(secs).sum();
    if driver == 0.0 && data.torque_excluded.is_empty() {
        return None;
    }
    let raw = data.runs.iter().any(|r| r.torque.is_some() && !r.torque_unit_known);
    let used = res.rms_after.torque_nm.is_some() || res.free.iter().any(|f| f.name == P::TorqueGainLog.name());
    let gain = res.free.iter().find(|f| f.name == P::TorqueGainLog.name() && f.determined);
    let counts_per_nm = gain.and_then(|f| Some(Interval { value: f.value.exp(), ci95: f.ci95.map(|[a, b]| [a.exp(), b.exp()])? }));
    let speed_kmh = {
        let (mut sv, mut st) = (0.0, 0.0);
        for r in data.runs.iter().filter(|r| r.torque.is_some()) {
            sv += r.mean_speed_mps * secs(r);
            st += secs(r);
        }
        if st > 0.0 {
            3.6 * sv / st
        } else {
            f64::NAN
        }
    };
    let scale_known = !raw || counts_per_nm.is_some();
    // The torque gradient is measured only through a free parameter of the steering side (trail,
    // lift, the assist); with all of them held it is the data sheet's.
    let steering_free = res.free.iter().any(|f| {
        P::from_name(f.name).is_some_and(|p| !super::is_lateral(p) && crate::model::EffectDef::owning(p).is_none_or(|e| !e.calibration))
    });
    let measured = used && scale_known && speed_kmh.is_finite();
    let torque_gradient = (measured && steering_free).then(|| gradient(res, speed_kmh)).flatten();
    let sentence = match (&counts_per_nm, &torque_gradient) {
        _ if driver < MIN_DRIVER_STEERING_S => format!(
            "only {driver:.1} s of the {total:.1} s are the driver's own steering: too little for the torque's {} and the torque gradient, which stay the data sheet's (the lateral response is fitted throughout)",
            if raw { "scale" } else { "level" }
        ),
        (_, Some(g)) => format!(
            "on {driver:.1} s of the driver's own steering (of {total:.1} s): torque gradient {:.2} Nm/g at {:.0} km/h (95 % [{:.2}, {:.2}]){}",
            g.value,
            g.speed_kmh,
            g.ci95[0],
            g.ci95[1],
            counts_per_nm.map_or(String::new(), |c| format!(", the torque channel's scale {:.2} counts per Nm (95 % [{:.2}, {:.2}])", c.value, c.ci95[0], c.ci95[1]))
        ),
        (Some(c), None) if measured => format!(
            "on {driver:.1} s of the driver's own steering (of {total:.1} s): the torque channel's scale {:.2} counts per Nm (95 % [{:.2}, {:.2}]); the steering side (trail, lift, assist) is held at the data sheet, so the torque gradient ({:.2} Nm/g at {:.0} km/h) is the sheet's, not measured",
            c.value,
            c.ci95[0],
            c.ci95[1],
            derive(&res.params, &[speed_kmh]).at_speeds[0].torque_gradient_nm_per_g,
            speed_kmh
        ),
        (None, None) if raw => format!(
            "{driver:.1} s of the driver's own steering (of {total:.1} s) do not determine the raw torque's scale, so the torque takes no part and its gradient stays the data sheet's"
        ),
        _ => format!("{driver:.1} s of the driver's own steering (of {total:.1} s) do not determine the torque gradient"),
    };
    Some(SteeringFeel { driver_seconds: driver, total_seconds: total, counts_per_nm, torque_gradient, sentence })
}

/// The fitted car's torque gradient at `speed_kmh`, with its interval by the delta method over the
/// free parameters (their standard deviations and correlation).
fn gradient(res: &FitResult, speed_kmh: f64) -> Option<Gradient> {
    let tg = |p: &Params| derive(p, &[speed_kmh]).at_speeds[0].torque_gradient_nm_per_g;
    let value = tg(&res.params);
    if !value.is_finite() {
        return None;
    }
    // d TG / d p_i by central differences, each at a tenth of the parameter's standard deviation.
    let mut g = Vec::with_capacity(res.free.len());
    for f in &res.free {
        let (Some(p), Some(sd)) = (P::from_name(f.name), f.std) else {
            g.push(0.0);
            continue;
        };
        let h = (0.1 * sd).max(1e-9 * f.value.abs().max(1e-9));
        let (mut up, mut down) = (res.params, res.params);
        up[p] += h;
        down[p] -= h;
        let d = (tg(&up) - tg(&down)) / (2.0 * h);
        g.push(if d.is_finite() { d * sd } else { 0.0 });
    }
    let n = g.len();
    let mut var = 0.0;
    for i in 0..n {
        for j in 0..n {
            let rho = res.correlation.get(i).and_then(|r| r.get(j)).copied().unwrap_or(if i == j { 1.0 } else { 0.0 });
            var += g[i] * g[j] * rho;
        }
    }
    let sd = var.max(0.0).sqrt();
    Some(Gradient { value, ci95: [value - 1.96 * sd, value + 1.96 * sd], speed_kmh })
}
