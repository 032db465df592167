//! Plausibility of a loaded recording from physics, run on every import (docs/MODEL.md §15):
//!
//! - **Sign**: at speed, lateral acceleration ≈ speed × yaw rate, and both follow the steering
//!   angle with the same sign (ISO 8855: all positive to the left). The three pairwise
//!   correlations of the smoothed signals (0.5 s moving mean, means removed) vote: the channel
//!   that disagrees with both others is probably inverted. With no yaw rate, a negative
//!   angle–acceleration correlation flags the acceleration (the angle's sign is the convention).
//! - **Scale**: the slope of ay on v·r is 1 for consistent units; near 9.81 or 1/9.81 the
//!   acceleration is in the other of g / m/s², near 57.3 or 1/57.3 the yaw rate in the other of
//!   deg/s / rad/s.
//! - **Speed unit**: wheel speeds present as extra channels (names with "wheel" and "speed")
//!   should agree with the speed; a ratio of 3.6 or 1.609 names the unit mix-up. Without them, a
//!   speed above 90 m/s is flagged.
//! - **Rate and gaps** per channel: gaps longer than five median steps (and 0.1 s).
//! - **Quantisation**: the smallest step between distinct values, flagged when it is coarse
//!   against the channel's spread (more than a twentieth of its 5-95 % range).
//! - **Range**: values a car cannot show.

use super::recording::Recording;
use super::schema::{Quantity, G};

/// What kind of problem a warning is about (the `kind` of `import --json`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    Sign,
    Unit,
    Rate,
    Gap,
    Quantisation,
    Range,
}

/// A suggested one-click fix.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Fix {
    /// Flip the sign of the channel of this role (`--invert`).
    Invert(String),
    /// Read the channel with another unit (`--map CHANNEL=…` with that unit).
    Unit { channel: String, unit: String },
}

/// One plausibility finding, with its evidence in the message.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Warning {
    pub channel: String,
    pub kind: Kind,
    pub message: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fix: Option<Fix>,
}

/// Per-channel facts shown beside the warnings.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ChannelFacts {
    pub channel: String,
    pub rate_hz: f64,
    pub quantisation_step: Option<f64>,
    pub min: f64,
    pub max: f64,
}

/// Below this speed the kinematic relation ay = v r is dominated by noise and low-speed effects.
const MIN_SPEED_FOR_SIGN_MPS: f64 = 5.0;
/// Correlations weaker than this say nothing about a sign.
const MIN_CORRELATION: f64 = 0.3;

fn moving_mean(x: &[f64], half: usize) -> Vec<f64> {
    let n = x.len();
    let mut prefix = vec![0.0; n + 1];
    for i in 0..n {
        prefix[i + 1] = prefix[i] + x[i];
    }
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(n));
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len()) as f64;
    if n < 3.0 {
        return 0.0;
    }
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// Least-squares slope of y on x (means removed).
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
    }
    if sxx > 0.0 {
        sxy / sxx
    } else {
        f64::NAN
    }
}

fn median_step(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return 0.0;
    }
    let mid = d.len() / 2;
    *d.select_nth_unstable_by(mid, f64::total_cmp).1
}

/// Smallest positive difference between distinct values (the sensor's step), if it repeats.
pub fn quantisation_step(x: &[f64]) -> Option<f64> {
    let mut v: Vec<f64> = x.to_vec();
    v.sort_by(f64::total_cmp);
    v.dedup();
    if v.len() < 3 || v.len() > x.len() / 2 {
        // Nearly every value distinct: no visible step.
        return None;
    }
    let steps: Vec<f64> = v.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
    let min = steps.iter().copied().fold(f64::INFINITY, f64::min);
    // Float rounding of scaled integers makes steps differ in the last digits: take the smallest
    // step that others are (near) multiples of.
    min.is_finite().then_some(min)
}

fn percentile_range(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let at = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    at(0.95) - at(0.05)
}

/// The channels of `rec` with their role names and display scale (to the canonical unit).
fn channels(rec: &Recording) -> Vec<(&'static str, &[f64], f64)> {
    let mut out: Vec<(&'static str, &[f64], f64)> =
        vec![("speed_kmh", &rec.speed_mps, 3.6), ("steer_angle_deg", &rec.steer_angle_rad, 180.0 / std::f64::consts::PI)];
    if let Some(a) = &rec.lat_acc_mps2 {
        out.push(("lat_acc_g", a, 1.0 / G));
    }
    if let Some(t) = &rec.steer_torque_nm {
        out.push(("steer_torque_nm", t, 1.0));
    }
    if let Some(r) = &rec.yaw_rate_radps {
        out.push(("yaw_rate_dps", r, 180.0 / std::f64::consts::PI));
    }
    if let Some((_, raw)) = rec.extra.iter().find(|(n, _)| n == super::signal_map::RAW_TORQUE) {
        out.push(("steer_torque_raw", raw, 1.0));
    }
    out
}

/// Every check of the module header on `rec`.
pub fn check(rec: &Recording) -> (Vec<Warning>, Vec<ChannelFacts>) {
    let mut warnings = Vec::new();
    let mut facts = Vec::new();
    let dt = median_step(&rec.time_s);
    let rate = if dt > 0.0 { 1.0 / dt } else { 0.0 };
    // Gaps in the common time base (the channels share it after mapping).
    let gap_limit = (5.0 * dt).max(0.1);
    let gaps: Vec<(f64, f64)> = rec.time_s.windows(2).filter(|w| w[1] - w[0] > gap_limit).map(|w| (w[0], w[1] - w[0])).collect();
    if let Some(&(at, len)) = gaps.iter().max_by(|a, b| a.1.total_cmp(&b.1)) {
        let span = rec.time_s[rec.len() - 1] - rec.time_s[0];
        let recorded = span - gaps.iter().map(|g| g.1).sum::<f64>();
        // A gap longer than everything recorded is no dropout: two recordings were joined.
        let message = if len > recorded.max(60.0) {
            format!(
                "two recordings joined: a gap of {len:.1} s at {at:.3} s, longer than the {recorded:.1} s recorded; every command treats the stretches apart"
            )
        } else {
            format!("{} gaps longer than {gap_limit:.3} s in the samples (longest {len:.3} s at {at:.3} s); the model is not fitted across them", gaps.len())
        };
        warnings.push(Warning { channel: "time_s".into(), kind: Kind::Gap, message, fix: None });
    }
    if rate > 0.0 && rate < 10.0 {
        warnings.push(Warning {
            channel: "time_s".into(),
            kind: Kind::Rate,
            message: format!("{rate:.1} samples per second is too slow for steering dynamics (the paper's loggers record 100 Hz)"),
            fix: None,
        });
    }
    for (name, values, scale) in channels(rec) {
        let (lo, hi) = values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let step = quantisation_step(values);
        facts.push(ChannelFacts {
            channel: name.into(),
            rate_hz: rate,
            quantisation_step: step.map(|s| s * scale),
            min: lo * scale,
            max: hi * scale,
        });
        if let Some(s) = step {
            let spread = percentile_range(values);
            if spread > 0.0 && s > spread / 20.0 {
                warnings.push(Warning {
                    channel: name.into(),
                    kind: Kind::Quantisation,
                    message: format!(
                        "{name} moves in steps of {:.4} against a 5-95 % range of {:.4}: coarse, so its noise floor is at least step/sqrt(12) = {:.4}",
                        s * scale,
                        spread * scale,
                        s * scale / 12f64.sqrt()
                    ),
                    fix: None,
                });
            }
        }
    }
    let range_check = |name: &str, v: &[f64], limit: f64, unit: &str, scale: f64, warnings: &mut Vec<Warning>| {
        let peak = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if peak > limit {
            warnings.push(Warning {
                channel: name.into(),
                kind: Kind::Range,
                message: format!(
                    "{name} reaches {:.3} {unit}, more than a car shows ({:.3} {unit}); check its unit and scale",
                    peak * scale,
                    limit * scale
                ),
                fix: None,
            });
        }
    };
    if let Some(a) = &rec.lat_acc_mps2 {
        range_check("lat_acc_g", a, 1.5 * G, "g", 1.0 / G, &mut warnings);
    }
    range_check("steer_angle_deg", &rec.steer_angle_rad, 15.0, "deg", 180.0 / std::f64::consts::PI, &mut warnings);
    if let Some(r) = &rec.yaw_rate_radps {
        range_check("yaw_rate_dps", r, 2.5, "deg/s", 180.0 / std::f64::consts::PI, &mut warnings);
    }
    speed_unit(rec, &mut warnings);
    sign_and_scale(rec, dt, &mut warnings);
    (warnings, facts)
}

fn speed_unit(rec: &Recording, warnings: &mut Vec<Warning>) {
    let wheels: Vec<&Vec<f64>> = rec
        .extra
        .iter()
        .filter(|(n, _)| {
            let w = super::propose::words(n);
            w.iter().any(|x| x == "wheel" || x.starts_with("whl")) && w.iter().any(|x| x == "speed" || x == "spd")
        })
        .map(|(_, v)| v)
        .collect();
    let v_med = {
        let mut v = rec.speed_mps.clone();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    if !wheels.is_empty() && v_med > 1.0 {
        let mut w: Vec<f64> = (0..rec.len()).map(|i| wheels.iter().map(|c| c[i]).sum::<f64>() / wheels.len() as f64).collect();
        w.sort_by(f64::total_cmp);
        let ratio = w[w.len() / 2] / v_med;
        // The wheel speeds are in the source's unit: km/h gives 3.6, mph 2.237, m/s 1.
        let known = [(3.6, "km/h"), (1.0 / 0.44704, "mph"), (1.0, "m/s")];
        let fits = known.iter().any(|(r, _)| (ratio / r - 1.0).abs() < 0.05);
        if !fits {
            let near = known.iter().map(|(r, u)| ((ratio / r).ln().abs(), *u)).min_by(|a, b| a.0.total_cmp(&b.0));
            warnings.push(Warning {
                channel: "speed_kmh".into(),
                kind: Kind::Unit,
                message: format!(
                    "the wheel speeds are {ratio:.3} times the speed in m/s, which matches no unit of theirs (km/h 3.6, mph 2.237, m/s 1){}; check the speed's unit",
                    near.map_or(String::new(), |(_, u)| format!(", nearest {u}"))
                ),
                fix: None,
            });
        }
    }
    // A speed is never negative: a car reversing for a moment is possible, a run mostly below
    // zero is a sign error in the mapping.
    if v_med < -1.0 {
        warnings.push(Warning {
            channel: "speed_kmh".into(),
            kind: Kind::Sign,
            message: format!(
                "the speed is negative for most of the run (median {:.1} km/h): a speed is never negative, so its sign is wrong (fix: map its magnitude, e.g. --map speed_kmh=-SIGNAL)",
                v_med * 3.6
            ),
            fix: None,
        });
    }
    let v_max = rec.speed_mps.iter().fold(0.0f64, |m, &v| m.max(v));
    if v_max > 90.0 {
        warnings.push(Warning {
            channel: "speed_kmh".into(),
            kind: Kind::Unit,
            message: format!("the speed reaches {v_max:.1} m/s ({:.0} km/h): probably km/h read as m/s", v_max * 3.6),
            fix: Some(Fix::Unit { channel: "speed_kmh".into(), unit: "km/h".into() }),
        });
    }
}

fn sign_and_scale(rec: &Recording, dt: f64, warnings: &mut Vec<Warning>) {
    let keep: Vec<usize> = (0..rec.len()).filter(|&i| rec.speed_mps[i] > MIN_SPEED_FOR_SIGN_MPS).collect();
    if keep.len() < 50 || dt <= 0.0 {
        return;
    }
    let half = ((0.25 / dt).round() as usize).max(1);
    let pick = |x: &[f64]| -> Vec<f64> { moving_mean(&keep.iter().map(|&i| x[i]).collect::<Vec<_>>(), half) };
    let angle = pick(&rec.steer_angle_rad);
    let Some(ay_rec) = &rec.lat_acc_mps2 else {
        // A gyro alone: its sign against the steering angle is all there is to check.
        if let Some(r) = &rec.yaw_rate_radps {
            let c = correlation(&angle, &pick(r));
            if c < -MIN_CORRELATION {
                warnings.push(sign_warning(Quantity::YawRate, format!("yaw rate correlates {c:.2} with the steering angle at speed")));
            }
        }
        return;
    };
    let ay = pick(ay_rec);
    let Some(r) = &rec.yaw_rate_radps else {
        let c = correlation(&angle, &ay);
        if c < -MIN_CORRELATION {
            warnings
                .push(sign_warning(Quantity::LatAcc, format!("lateral acceleration correlates {c:.2} with the steering angle at speed")));
        }
        return;
    };
    let vr: Vec<f64> = moving_mean(&keep.iter().map(|&i| rec.speed_mps[i] * r[i]).collect::<Vec<_>>(), half);
    let yaw = pick(r);
    let c_ay_vr = correlation(&ay, &vr);
    let c_angle_yaw = correlation(&angle, &yaw);
    let c_angle_ay = correlation(&angle, &ay);
    let strong = |c: f64| c.abs() >= MIN_CORRELATION;
    let evidence = format!(
        "lateral acceleration correlates {c_ay_vr:.2} with speed × yaw rate, the steering angle {c_angle_yaw:.2} with the yaw rate and {c_angle_ay:.2} with the lateral acceleration"
    );
    // Which channel is the odd one out: negative correlations on both of its pairs.
    let odd = if c_ay_vr < 0.0 && c_angle_ay < 0.0 && c_angle_yaw > 0.0 && strong(c_ay_vr) {
        Some(Quantity::LatAcc)
    } else if c_ay_vr < 0.0 && c_angle_yaw < 0.0 && c_angle_ay > 0.0 && strong(c_ay_vr) {
        Some(Quantity::YawRate)
    } else if c_angle_ay < 0.0 && c_angle_yaw < 0.0 && c_ay_vr > 0.0 && strong(c_angle_yaw) {
        Some(Quantity::SteerAngle)
    } else {
        None
    };
    if let Some(role) = odd {
        warnings.push(sign_warning(role, evidence));
    } else if c_ay_vr > 0.0 && strong(c_ay_vr) {
        // Signs agree: check the scale of ay against v r.
        let k = slope(&vr, &ay);
        let check = |target: f64, channel: &str, msg: &str, unit: &str, warnings: &mut Vec<Warning>| {
            if (k / target).ln().abs() < 0.35 {
                warnings.push(Warning {
                    channel: channel.into(),
                    kind: Kind::Unit,
                    message: format!("lateral acceleration is {k:.2} times speed × yaw rate (1 expected): {msg}"),
                    fix: Some(Fix::Unit { channel: channel.into(), unit: unit.into() }),
                });
            }
        };
        check(G, "lat_acc_g", "the lateral acceleration is probably in m/s² read as g", "m/s^2", warnings);
        check(1.0 / G, "lat_acc_mps2", "the lateral acceleration is probably in g read as m/s²", "g", warnings);
        check(180.0 / std::f64::consts::PI, "yaw_rate_dps", "the yaw rate is probably in rad/s read as deg/s", "rad/s", warnings);
        check(std::f64::consts::PI / 180.0, "yaw_rate_dps", "the yaw rate is probably in deg/s read as rad/s", "deg/s", warnings);
    }
}

/// Correlation every pair of the sign vote must reach for an import to flip a channel by itself
/// (`sure_inversion`): each of the three checks then says the same on its own.
pub const SURE_SIGN_CORRELATION: f64 = 0.6;

/// The channel whose sign is inverted beyond doubt, with the evidence: the three-way vote of
/// ay, v·r and the angle, each pair's |correlation| at least `SURE_SIGN_CORRELATION`, the odd one
/// negative on both its pairs. None without a yaw rate (two channels cannot outvote each other).
pub fn sure_inversion(rec: &Recording) -> Option<(Quantity, String)> {
    let dt = median_step(&rec.time_s);
    let keep: Vec<usize> = (0..rec.len()).filter(|&i| rec.speed_mps[i] > MIN_SPEED_FOR_SIGN_MPS).collect();
    let r = rec.yaw_rate_radps.as_ref()?;
    if keep.len() < 50 || dt <= 0.0 {
        return None;
    }
    let half = ((0.25 / dt).round() as usize).max(1);
    let pick = |x: &[f64]| -> Vec<f64> { moving_mean(&keep.iter().map(|&i| x[i]).collect::<Vec<_>>(), half) };
    let (ay, angle, yaw) = (pick(rec.lat_acc_mps2.as_ref()?), pick(&rec.steer_angle_rad), pick(r));
    let vr: Vec<f64> = moving_mean(&keep.iter().map(|&i| rec.speed_mps[i] * r[i]).collect::<Vec<_>>(), half);
    let (a, b, c) = (correlation(&ay, &vr), correlation(&angle, &yaw), correlation(&angle, &ay));
    if ![a, b, c].iter().all(|v| v.abs() >= SURE_SIGN_CORRELATION) {
        return None;
    }
    let evidence = format!(
        "lateral acceleration correlates {a:.2} with speed × yaw rate, the steering angle {b:.2} with the yaw rate and {c:.2} with the lateral acceleration"
    );
    let role = match (a > 0.0, b > 0.0, c > 0.0) {
        (false, true, false) => Quantity::LatAcc,
        (false, false, true) => Quantity::YawRate,
        (true, false, false) => Quantity::SteerAngle,
        _ => return None,
    };
    Some((role, evidence))
}

fn sign_warning(role: Quantity, evidence: String) -> Warning {
    Warning {
        channel: role.stem().to_string(),
        kind: Kind::Sign,
        message: format!("{evidence}: the sign of the {} is probably inverted (fix: --invert {})", role.label(), role.stem()),
        fix: Some(Fix::Invert(role.stem().to_string())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A car weaving at 20 m/s: ay = v r exactly, angle in phase.
    fn weave(invert_ay: bool) -> Recording {
        let n = 2000;
        let mut rec = Recording::new("w");
        rec.time_s = (0..n).map(|i| i as f64 * 0.01).collect();
        rec.speed_mps = vec![20.0; n];
        let r: Vec<f64> = rec.time_s.iter().map(|t| 0.1 * (t * 1.3).sin() + 0.03 * (t * 0.4).sin()).collect();
        rec.lat_acc_mps2 = Some(r.iter().map(|r| if invert_ay { -20.0 * r } else { 20.0 * r }).collect());
        rec.steer_angle_rad = r.iter().map(|r| 1.2 * r + 0.01).collect();
        rec.yaw_rate_radps = Some(r);
        rec
    }

    #[test]
    fn inverted_lateral_acceleration_is_named_with_evidence() {
        let (w, _) = check(&weave(true));
        let sign: Vec<&Warning> = w.iter().filter(|w| w.kind == Kind::Sign).collect();
        assert_eq!(sign.len(), 1, "{w:?}");
        assert!(sign[0].message.contains("correlates -1.00 with speed × yaw rate"), "{}", sign[0].message);
        assert_eq!(sign[0].fix, Some(Fix::Invert("lat_acc".into())));
        let (w, _) = check(&weave(false));
        assert!(w.iter().all(|w| w.kind != Kind::Sign && w.kind != Kind::Unit), "{w:?}");
    }

    #[test]
    fn a_negative_speed_is_a_sign_warning() {
        let mut rec = weave(false);
        rec.speed_mps.iter_mut().for_each(|v| *v = -*v);
        let (w, _) = check(&rec);
        assert!(w.iter().any(|w| w.kind == Kind::Sign && w.channel == "speed_kmh" && w.message.contains("never negative")), "{w:?}");
    }

    #[test]
    fn g_read_as_mps2_is_a_unit_warning() {
        let mut rec = weave(false);
        rec.lat_acc_mps2.iter_mut().flatten().for_each(|a| *a /= G);
        let (w, _) = check(&rec);
        assert!(w.iter().any(|w| w.kind == Kind::Unit && w.channel == "lat_acc_mps2"), "{w:?}");
    }

    #[test]
    fn quantisation_and_gaps() {
        let mut rec = weave(false);
        rec.yaw_rate_radps = Some(rec.yaw_rate_radps.unwrap().iter().map(|r| (r / 0.02).round() * 0.02).collect());
        for t in rec.time_s.iter_mut().skip(1000) {
            *t += 2.0;
        }
        let (w, f) = check(&rec);
        assert!(w.iter().any(|w| w.kind == Kind::Quantisation && w.channel == "yaw_rate_dps"), "{w:?}");
        assert!(w.iter().any(|w| w.kind == Kind::Gap && w.message.contains("2.010 s")), "{w:?}");
        let yaw = f.iter().find(|c| c.channel == "yaw_rate_dps").unwrap();
        assert!((yaw.quantisation_step.unwrap() - 0.02f64.to_degrees()).abs() < 1e-9);
    }
}
