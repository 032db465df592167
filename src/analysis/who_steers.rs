//! Who steers (MODEL.md §15.8): the stretches of a recording in which a driver-assistance system
//! (lane keeping, openpilot, park assist) applies the steering torque, so that the driver's torque
//! is hands resting on the wheel and not the paper's driver-steers-the-car torque.
//!
//! - A logged request or state (`system_steering`, mapped from `STEER_REQUEST`, `LKA_STATE`,
//!   `LatActive`, `HCA_Status`, ...) marks its stretches directly: every sample where it is not
//!   zero, widened by [`MARGIN_S`] each side (the torque settles after a hand-over).
//! - Without one, the torque's own evidence marks where a system probably steers (said to be
//!   inferred): in windows of [`WINDOW_S`] where the car turns (its lateral response, through the
//!   metrics' 2 Hz low-pass, moves by more than [`MIN_ACTIVITY_G`]), a driver's torque follows the
//!   lateral acceleration with the car's torque gradient (the aligning torque through the trail),
//!   while hands resting on a wheel that a system turns stay in a band many times smaller (the
//!   window's torque amplitude per lateral acceleration, the ratio of their deviations). The
//!   windows' gradients are split into two groups at the widest gap of their logarithms (the
//!   groups' means at least [`MIN_GRADIENT_RATIO`] apart): the low group is the system's. Windows where
//!   the car hardly turns take the nearer decided neighbour's side. Scale-free: a raw-count torque reads the same. One group of
//!   gradients is one side, and nothing is inferred.
//!
//! `FitData::new` leaves every stretch out of the torque comparison (the lateral response still
//! counts) and lists them (`torque_excluded`); the metrics and the events leave them out of their
//! torque figures.

use serde::Serialize;

use crate::data::schema::{G, SYSTEM_STEERING};
use crate::data::signal_map::RAW_TORQUE;
use crate::data::Recording;
use crate::metrics::METRIC_FILTER_HZ;

/// Each logged stretch is widened by this much each side, s (`schema::SYSTEM_MARGIN_S`).
pub const MARGIN_S: f64 = crate::data::schema::SYSTEM_MARGIN_S;
/// The inference's window, s: long enough to hold a steering correction, short enough to follow
/// a hand-over.
pub const WINDOW_S: f64 = 4.0;
/// Step between windows, s.
const HOP_S: f64 = 0.5;
/// A window whose lateral response (after the metrics' 2 Hz low-pass) moves less than this
/// (standard deviation) tells nothing, g.
pub const MIN_ACTIVITY_G: f64 = 0.003;
/// The driver's torque per lateral acceleration must be at least this many times the hands'
/// for the two to be told apart (one cluster of gradients is one side only).
pub const MIN_GRADIENT_RATIO: f64 = 5.0;
/// The gap between the two groups must be at least this ratio (a continuum has no break).
pub const MIN_GAP_RATIO: f64 = 1.5;
/// Shortest inferred stretch kept, s (a single window's doubt is not a hand-over).
pub const MIN_INFERRED_S: f64 = 2.0;

/// A stretch in which the torque is not the driver's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Stretch {
    pub start_s: f64,
    pub end_s: f64,
    pub reason: String,
    /// True when inferred from the torque (no request channel was logged).
    pub inferred: bool,
}

/// The recording's stretches in which a system steers (see the module header), in time order.
pub fn system_stretches(rec: &Recording) -> Vec<Stretch> {
    if rec.len() < 2 {
        return Vec::new();
    }
    if let Some((_, flag)) = rec.extra.iter().find(|(n, _)| n == SYSTEM_STEERING) {
        return logged(rec, flag);
    }
    inferred(rec)
}

/// The stretches where the logged request is not zero, widened by [`MARGIN_S`] and merged.
fn logged(rec: &Recording, flag: &[f64]) -> Vec<Stretch> {
    let t = &rec.time_s;
    let (t0, t1) = (t[0], t[t.len() - 1]);
    let mut spans: Vec<(f64, f64)> = Vec::new();
    let mut k = 0;
    while k < flag.len() {
        if !(flag[k] != 0.0 && flag[k].is_finite()) {
            k += 1;
            continue;
        }
        let a = k;
        while k < flag.len() && flag[k] != 0.0 && flag[k].is_finite() {
            k += 1;
        }
        spans.push(((t[a] - MARGIN_S).max(t0), (t[k - 1] + MARGIN_S).min(t1)));
    }
    merge(spans)
        .into_iter()
        .map(|(start_s, end_s)| Stretch {
            start_s,
            end_s,
            reason: format!("the {SYSTEM_STEERING} channel says an assistance system steered (widened by {MARGIN_S} s each side)"),
            inferred: false,
        })
        .collect()
}

fn merge(mut spans: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    spans.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::new();
    for s in spans {
        match out.last_mut() {
            Some(last) if s.0 <= last.1 => last.1 = last.1.max(s.1),
            _ => out.push(s),
        }
    }
    out
}

/// What one window says.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Side {
    Driver,
    System,
    Unknown,
}

/// The stretches the torque's evidence gives (module header); empty without a torque channel or
/// when its gradients do not fall into two groups.
fn inferred(rec: &Recording) -> Vec<Stretch> {
    let Some(td) = rec.steer_torque_nm.as_deref().or_else(|| rec.extra.iter().find(|(n, _)| n == RAW_TORQUE).map(|(_, v)| v.as_slice()))
    else {
        return Vec::new();
    };
    // The lateral response: the accelerometer, else v r.
    let lat: Vec<f64> = match (&rec.lat_acc_mps2, &rec.yaw_rate_radps) {
        (Some(a), _) => a.clone(),
        (None, Some(r)) => rec.speed_mps.iter().zip(r).map(|(v, r)| v * r).collect(),
        (None, None) => return Vec::new(),
    };
    let t = &rec.time_s;
    let n = t.len();
    let (t0, t1) = (t[0], t[n - 1]);
    if t1 - t0 < WINDOW_S || n < 16 {
        return Vec::new();
    }
    // Both through the metrics' zero-phase low-pass: the sensors' noise and steps out.
    let fs = 1.0 / crate::signal::median_step(t).unwrap_or(0.01);
    let smooth = |x: &[f64]| crate::signal::lowpass_zero_phase(x, fs, METRIC_FILTER_HZ).unwrap_or_else(|_| x.to_vec());
    let (lat, td) = (smooth(&lat), smooth(td));
    // The torque gradient of each window where the car turns.
    let mut windows: Vec<(f64, Option<f64>)> = Vec::new();
    let mut start = t0;
    let (mut a, mut b) = (0usize, 0usize);
    while start + WINDOW_S <= t1 + 1e-9 {
        while a < n && t[a] < start {
            a += 1;
        }
        while b < n && t[b] <= start + WINDOW_S {
            b += 1;
        }
        windows.push((start + 0.5 * WINDOW_S, gradient(&lat[a..b], &td[a..b])));
        start += HOP_S;
    }
    // Two groups of gradients, the hands' and the driver's (the natural break of their logarithms).
    let logs: Vec<f64> = windows.iter().filter_map(|w| w.1).filter(|g| *g > 0.0).map(f64::ln).collect();
    let Some(split) = two_groups(&logs) else { return Vec::new() };
    let sides: Vec<Side> = windows
        .iter()
        .map(|w| match w.1 {
            Some(g) if g > 0.0 && g.ln() < split => Side::System,
            Some(g) if g > 0.0 => Side::Driver,
            _ => Side::Unknown,
        })
        .collect();
    let sides = fill_unknown(&sides);
    // Runs of system windows become stretches (each window stands for its hop around its centre).
    let mut spans = Vec::new();
    let mut i = 0;
    while i < sides.len() {
        if sides[i] != Side::System {
            i += 1;
            continue;
        }
        let j0 = i;
        while i < sides.len() && sides[i] == Side::System {
            i += 1;
        }
        let first = if j0 == 0 { t0 } else { windows[j0].0 - 0.5 * HOP_S };
        let last = if i == sides.len() { t1 } else { windows[i - 1].0 + 0.5 * HOP_S };
        if last - first >= MIN_INFERRED_S {
            spans.push((first, last));
        }
    }
    let ratio = {
        let (lo, hi): (Vec<f64>, Vec<f64>) = logs.iter().partition(|&&l| l < split);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        (mean(&hi) - mean(&lo)).exp()
    };
    spans
        .into_iter()
        .map(|(start_s, end_s)| Stretch {
            start_s,
            end_s,
            reason: format!(
                "inferred: the car turns while the torque stays in a hands-resting band, its torque per lateral acceleration {ratio:.0} times below the driver's (over {WINDOW_S} s windows); no request channel was logged"
            ),
            inferred: true,
        })
        .collect()
}

/// The torque's amplitude per lateral acceleration over one window (the ratio of their standard
/// deviations, per g): a driver's torque moves with the car's torque gradient, resting hands' stay
/// in their band; None where the car hardly turns. (A regression slope would be the noise's where
/// the lateral acceleration hardly moves; the amplitude ratio is not.)
fn gradient(lat: &[f64], td: &[f64]) -> Option<f64> {
    let n = lat.len().min(td.len());
    if n < 10 {
        return None;
    }
    let (lat, td) = (&lat[..n], &td[..n]);
    let sd = |x: &[f64]| {
        let m = x.iter().sum::<f64>() / n as f64;
        (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n as f64).sqrt()
    };
    let (sl, st) = (sd(lat), sd(td));
    (sl / G >= MIN_ACTIVITY_G).then(|| st / sl * G)
}

/// The threshold (on the logarithms of the gradients) at the widest gap between two consecutive
/// ones (the natural break between the hands' band and the driver's gradients), when the two
/// groups' means are at least [`MIN_GRADIENT_RATIO`] apart and each holds two windows; None when
/// the gradients are one group.
fn two_groups(logs: &[f64]) -> Option<f64> {
    if logs.len() < 4 {
        return None;
    }
    let mut v = logs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let k = (2..=n - 2).max_by(|&a, &b| (v[a] - v[a - 1]).total_cmp(&(v[b] - v[b - 1])))?;
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let apart = mean(&v[k..]) - mean(&v[..k]) >= MIN_GRADIENT_RATIO.ln();
    (apart && v[k] - v[k - 1] >= MIN_GAP_RATIO.ln()).then(|| 0.5 * (v[k - 1] + v[k]))
}

/// Undecided windows take the nearer decided neighbour's side.
fn fill_unknown(sides: &[Side]) -> Vec<Side> {
    let decided: Vec<usize> = (0..sides.len()).filter(|&i| sides[i] != Side::Unknown).collect();
    (0..sides.len())
        .map(|i| {
            if sides[i] != Side::Unknown {
                return sides[i];
            }
            let j = decided.partition_point(|&d| d < i);
            match (j.checked_sub(1).map(|k| decided[k]), decided.get(j).copied()) {
                (Some(p), Some(q)) => sides[if i - p <= q - i { p } else { q }],
                (Some(p), None) => sides[p],
                (None, Some(q)) => sides[q],
                (None, None) => Side::Unknown,
            }
        })
        .collect()
}

/// Seconds of the recording's span outside `stretches`.
pub fn driver_seconds(rec: &Recording, stretches: &[Stretch]) -> f64 {
    let n = rec.len();
    if n < 2 {
        return 0.0;
    }
    let total = rec.time_s[n - 1] - rec.time_s[0];
    (total - stretches.iter().map(|s| s.end_s - s.start_s).sum::<f64>()).max(0.0)
}
