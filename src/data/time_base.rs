//! The recording a [`SignalMapping`] makes of a [`SignalSet`]: its channels in SI on one time base
//! (MODEL.md §15.4).
//!
//! Time base: the samples of the required signal with the highest sample rate, inside the span
//! every required signal covers; the others are interpolated linearly at those times and never
//! extrapolated past their first or last sample (the recording is cut to the common span, and the
//! cut is reported). Signals of one CAN message share frame times, so a sum such as the Toyota
//! angle is exact. A mapped signal interpolated across a gap is named.

use super::csv_text::capped_list;
use super::recording::{missing_response_note, sanitize_meta, DataError, LoadReport, Recording, RAW_TORQUE};
use super::schema::{reads_as_channel, Quantity};
use super::signal_map::{channel_role, find_signal, si_factor, unit_is_unknown, Expr, SignalMapping};
use super::signals::{Signal, SignalSet};

/// Linear interpolation of `s` at `t`, which lies within its time span.
fn interp(s: &Signal, t: &[f64], out: &mut Vec<f64>) {
    out.clear();
    let mut j = 0;
    for &ti in t {
        while j + 1 < s.time_s.len() && s.time_s[j + 1] < ti {
            j += 1;
        }
        let v = if j + 1 >= s.time_s.len() || s.time_s[j] >= ti {
            s.values[j]
        } else {
            let (t0, t1) = (s.time_s[j], s.time_s[j + 1]);
            let w = (ti - t0) / (t1 - t0);
            s.values[j] + w * (s.values[j + 1] - s.values[j])
        };
        out.push(v);
    }
}

/// Samples per second from the median step.
pub fn sample_rate(t: &[f64]) -> f64 {
    if t.len() < 2 {
        return 0.0;
    }
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    if *m > 0.0 {
        1.0 / *m
    } else {
        0.0
    }
}

/// The recording the mapping makes of `set`: channels in SI on one time base (see the module
/// header), speed/angle/lateral acceleration required, torque and yaw rate optional. A torque of
/// unknown unit goes to the [`RAW_TORQUE`] extra channel, never into `steer_torque_nm`.
pub fn build_recording(set: &SignalSet, mapping: &SignalMapping) -> Result<LoadReport, DataError> {
    build(set, mapping, false)
}

/// [`build_recording`] for a table (a logger CSV): its unmapped numeric columns that have a
/// sample at every time of the recording are kept as extra channels under their own names (made
/// unique and clear of the canonical column names, so the recording saves and reloads
/// unchanged); one with gaps there is named, not interpolated.
pub fn build_table_recording(set: &SignalSet, mapping: &SignalMapping) -> Result<LoadReport, DataError> {
    build(set, mapping, true)
}

/// Steps longer than this many median sample steps are gaps, reported. A table's rows are one
/// time grid, so one missing cell is a gap; a bus's frames jitter and drop now and then, so
/// only a dropout of many frames is.
const TABLE_GAP_STEPS: f64 = 1.5;
const SIGNAL_GAP_STEPS: f64 = 10.0;

/// "signal X has N gaps …" for a mapped signal that the recording interpolates across: a gap of
/// the signal where the time base `time` has samples. A gap every channel shares is the
/// recording's own (the plausibility checks name it), not interpolated.
fn gap_note(s: &Signal, time: &[f64], steps: f64) -> Option<String> {
    let (lo, hi) = (time[0], time[time.len() - 1]);
    let rate = sample_rate(&s.time_s);
    if rate <= 0.0 {
        return None;
    }
    let limit = steps / rate;
    let (mut n, mut longest, mut at) = (0usize, 0.0f64, 0.0);
    for w in s.time_s.windows(2) {
        let d = w[1] - w[0];
        // The time base has samples inside the gap, which the recording interpolates, unless the
        // base jumps over it too (a gap every channel shares).
        let (a, b) = (time.partition_point(|&t| t <= w[0]), time.partition_point(|&t| t < w[1]));
        let shared = time[a.saturating_sub(1)..(b + 1).min(time.len())].windows(2).any(|s| s[1] - s[0] > limit);
        let inside = b > a && !shared;
        if d > limit && w[1] > lo && w[0] < hi && inside {
            n += 1;
            if d > longest {
                (longest, at) = (d, w[0]);
            }
        }
    }
    (n > 0).then(|| {
        format!(
            "signal {} has {n} gap{} longer than {steps} sample steps (the longest {longest:.3} s from {:.3} s); the recording interpolates across {}",
            s.qualified_name(),
            if n == 1 { "" } else { "s" },
            at - lo,
            if n == 1 { "it" } else { "them" }
        )
    })
}

/// Values of `s` at each of `time` when it has a sample at exactly every one of them.
fn on_time_base(s: &Signal, time: &[f64]) -> Option<Vec<f64>> {
    let mut out = Vec::with_capacity(time.len());
    let mut j = 0;
    for &t in time {
        while j < s.time_s.len() && s.time_s[j] < t {
            j += 1;
        }
        if s.time_s.get(j) != Some(&t) {
            return None;
        }
        out.push(s.values[j]);
    }
    Some(out)
}

fn build(set: &SignalSet, mapping: &SignalMapping, table: bool) -> Result<LoadReport, DataError> {
    let src = set.source.as_str();
    let fail = |m: String| DataError::in_file(src, m);
    mapping.validate().map_err(fail)?;
    for role in [Quantity::Speed, Quantity::SteerAngle] {
        if mapping.get(role).is_none() {
            return Err(fail(format!("no {} channel is mapped; map one with --map {}=SIGNAL", role.label(), role.canonical_channel())));
        }
    }
    if [Quantity::LatAcc, Quantity::YawRate, Quantity::SteerTorque].iter().all(|&r| mapping.get(r).is_none()) {
        return Err(fail(format!(
            "no lateral acceleration, yaw rate or steering torque channel is mapped; the fit needs at least one response of the car (map one with --map {}=SIGNAL)",
            Quantity::LatAcc.canonical_channel()
        )));
    }
    let known: Vec<String> = set.signals.iter().flat_map(|s| [s.qualified_name(), s.name.clone()]).collect();
    // Resolve every channel: (role, terms as (signal index, coefficient × unit factor × sign), unknown-scale torque).
    struct Plan {
        role: Quantity,
        channel: String,
        terms: Vec<(usize, f64)>,
        raw_torque: bool,
    }
    let mut plans = Vec::new();
    let mut warnings = Vec::new();
    for (channel, entry) in &mapping.channels {
        let (role, channel_unit) = channel_role(channel).expect("validated");
        // A CSV's time column was read with its table (`logger_csv::csv_signals`).
        if role == Quantity::Time {
            continue;
        }
        let expr = Expr::parse(&entry.source, &known).map_err(|e| fail(format!("channel {channel}: {e}")))?;
        let mut found = Vec::with_capacity(expr.terms.len());
        for term in &expr.terms {
            found.push(find_signal(set, &term.signal).map_err(|e| fail(format!("channel {channel}: {e}")))?);
        }
        // No unit in the mapping: the one the source declares for its signals, if it is one of
        // the role's (a CSV's units row, a DBC unit), else the channel name's; a raw torque stays raw.
        let declared = || -> Result<Option<&str>, DataError> {
            let units: Vec<&str> = found.iter().map(|&i| set.signals[i].unit.trim()).collect();
            let first = units.first().copied().unwrap_or("");
            if channel_unit.is_empty() || first.is_empty() || units.iter().any(|u| *u != first) {
                return Ok(None);
            }
            if si_factor(role, first).is_none() && !(role.may_be_unitless() && unit_is_unknown(first)) {
                return Err(fail(format!(
                    "channel {channel}: signal {} is in {first:?} by its source, which is not a unit of {}; give the unit in the mapping",
                    set.signals[found[0]].qualified_name(),
                    role.label()
                )));
            }
            Ok(si_factor(role, first).map(|_| first))
        };
        let unit = match entry.unit.trim() {
            "" => declared()?.unwrap_or(channel_unit),
            u => u,
        };
        let unitless = role.may_be_unitless() && unit_is_unknown(unit);
        let raw_torque = role == Quantity::SteerTorque && unitless;
        let factor = if unitless {
            1.0
        } else {
            si_factor(role, unit).ok_or_else(|| fail(format!("channel {channel}: {unit:?} is not a unit of {}", role.label())))?
        };
        let sign = if entry.inverted { -1.0 } else { 1.0 };
        let mut terms = Vec::new();
        for (term, &i) in expr.terms.iter().zip(&found) {
            let s = &set.signals[i];
            if s.len() < 2 {
                return Err(fail(format!("channel {channel}: signal {} has {} samples in this file", s.qualified_name(), s.len())));
            }
            // A declared unit that contradicts the channel's is worth a sentence.
            if !s.unit.trim().is_empty() && !unitless {
                if let Some(f) = si_factor(role, &s.unit) {
                    if (f / factor - 1.0).abs() > 1e-6 {
                        warnings.push(format!(
                            "channel {channel}: signal {} is in {} by its source, but the mapping reads it as {unit}",
                            s.qualified_name(),
                            s.unit
                        ));
                    }
                }
            }
            terms.push((i, term.coefficient * factor * sign));
        }
        plans.push(Plan { role, channel: channel.clone(), terms, raw_torque });
    }
    // One signal feeding two channels is a slip of the mapping (a column picked twice).
    for (a, pa) in plans.iter().enumerate() {
        for pb in &plans[a + 1..] {
            if let Some(&(i, _)) = pa.terms.iter().find(|(i, _)| pb.terms.iter().any(|(j, _)| j == i)) {
                return Err(fail(format!(
                    "signal {} feeds both the {} ({}) and the {} ({}); map each channel to its own signal",
                    set.signals[i].qualified_name(),
                    pa.role.label(),
                    pa.channel,
                    pb.role.label(),
                    pb.channel
                )));
            }
        }
    }
    // Time base: the fastest required signal, cut to the span all of them cover (an assistance
    // system's request or command is read where the car's signals are, never sets the base).
    let required: Vec<usize> = plans.iter().filter(|p| !p.role.is_auxiliary()).flat_map(|p| p.terms.iter().map(|t| t.0)).collect();
    let base = *required
        .iter()
        .max_by(|&&a, &&b| sample_rate(&set.signals[a].time_s).total_cmp(&sample_rate(&set.signals[b].time_s)))
        .expect("speed and angle are required");
    let lo = required.iter().map(|&i| set.signals[i].time_s[0]).fold(f64::NEG_INFINITY, f64::max);
    let hi = required.iter().map(|&i| *set.signals[i].time_s.last().expect("2+ samples")).fold(f64::INFINITY, f64::min);
    let time: Vec<f64> = set.signals[base].time_s.iter().copied().filter(|&t| t >= lo && t <= hi).collect();
    if time.len() < 2 {
        return Err(fail(format!(
            "the mapped signals do not overlap in time ({} covers {:.3}-{:.3} s; together they cover {lo:.3}-{hi:.3} s)",
            set.signals[base].qualified_name(),
            set.signals[base].time_s[0],
            set.signals[base].time_s.last().copied().unwrap_or(f64::NAN)
        )));
    }
    let cut = set.signals[base].len() - time.len();
    if cut > 0 {
        warnings.push(format!(
            "{cut} samples of {} outside {lo:.3}-{hi:.3} s, where not every mapped signal has data, were left out (no extrapolation)",
            set.signals[base].qualified_name()
        ));
    }
    let mut noted = Vec::new();
    for &i in &required {
        if !noted.contains(&i) {
            noted.push(i);
            let steps = if table { TABLE_GAP_STEPS } else { SIGNAL_GAP_STEPS };
            warnings.extend(gap_note(&set.signals[i], &time, steps));
        }
    }
    let mut rec = Recording::new(src);
    rec.metadata = set.metadata.clone();
    if table {
        let mut taken: std::collections::HashSet<String> = std::collections::HashSet::new();
        let (mut gappy, mut renamed) = (Vec::new(), Vec::new());
        for (i, s) in set.signals.iter().enumerate() {
            if required.contains(&i) {
                continue;
            }
            let Some(values) = on_time_base(s, &time) else {
                gappy.push(s.qualified_name());
                continue;
            };
            let raw = s.qualified_name();
            let base = match sanitize_meta(&raw) {
                b if b.is_empty() => format!("signal {}", i + 1),
                // A name the canonical reader would take for a channel (`lat_acc_g`, `speed_mph`,
                // `steer_torque_raw`) would not reload as an extra: it is marked as one.
                b if reads_as_channel(&b) => format!("extra {b}"),
                b => b,
            };
            let mut name = base.clone();
            let mut n = 1;
            while taken.contains(&name.to_lowercase()) {
                n += 1;
                name = format!("{base} ({n})");
            }
            if name != raw {
                renamed.push(format!("{raw:?} as {name:?}"));
            }
            taken.insert(name.to_lowercase());
            rec.extra.push((name, values));
        }
        if !renamed.is_empty() {
            warnings.push(format!(
                "extra channels stored under other names (unique, and clear of the canonical ones): {}",
                capped_list(renamed.iter(), ", ")
            ));
        }
        if !gappy.is_empty() {
            warnings.push(format!(
                "not kept as extra channels, since they lack samples at times of the recording (a slower channel, or gaps): {}",
                capped_list(gappy.iter(), ", ")
            ));
        }
    }
    let mut buf = Vec::with_capacity(time.len());
    for p in &plans {
        let mut values = vec![0.0; time.len()];
        for &(i, c) in &p.terms {
            interp(&set.signals[i], &time, &mut buf);
            for (v, b) in values.iter_mut().zip(&buf) {
                *v += c * b;
            }
        }
        match (p.role, p.raw_torque) {
            (Quantity::Time, _) => {}
            (Quantity::Speed, _) => rec.speed_mps = values,
            (Quantity::SteerAngle, _) => rec.steer_angle_rad = values,
            (Quantity::LatAcc, _) => rec.lat_acc_mps2 = Some(values),
            (Quantity::YawRate, _) => rec.yaw_rate_radps = Some(values),
            (Quantity::SteerTorque, false) => rec.steer_torque_nm = Some(values),
            (Quantity::SystemSteering | Quantity::SystemTorque, _) => rec.extra.push((p.role.canonical_channel().to_string(), values)),
            (Quantity::SteerTorque, true) => {
                warnings.push(format!(
                    "channel {}: the driver torque has no unit, so it is kept as {RAW_TORQUE} (scale to Nm unknown) and the torque metrics are unavailable until a scale is fitted or given",
                    p.channel
                ));
                rec.extra.push((RAW_TORQUE.to_string(), values));
            }
        }
    }
    if let Some(note) = missing_response_note(&rec) {
        warnings.push(note);
    }
    // Times relative to the first sample keep six significant decimals readable in the CSV.
    let t0 = time[0];
    rec.set_meta("time_origin_s", t0);
    rec.time_s = time.iter().map(|t| t - t0).collect();
    rec.validate()?;
    Ok(LoadReport { recording: rec, warnings, skipped_rows: 0 })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::signal_map::MappedChannel;

    fn sig(group: &str, name: &str, unit: &str, t: &[f64], v: &[f64]) -> Signal {
        Signal { name: name.into(), group: group.into(), unit: unit.into(), time_s: t.to_vec(), values: v.to_vec(), ..Signal::default() }
    }

    #[test]
    fn builds_on_the_fastest_signal_without_extrapolating() {
        let mut set = SignalSet::new("t.log");
        let fast: Vec<f64> = (0..11).map(|i| i as f64 * 0.1).collect();
        set.signals.push(sig("A", "COARSE", "deg", &fast, &fast.iter().map(|t| 1.5 * (t * 10.0).round()).collect::<Vec<_>>()));
        set.signals.push(sig("A", "FINE", "deg", &fast, &[0.1; 11]));
        set.signals.push(sig("V", "SPEED", "km/h", &[0.25, 0.65], &[36.0, 72.0]));
        set.signals.push(sig("K", "ACC", "m/s^2", &fast, &[1.0; 11]));
        let mut m = SignalMapping::default();
        let entry =
            |s: &str| MappedChannel { source: s.into(), unit: String::new(), inverted: false, confidence: 1.0, reason: String::new() };
        m.set("steer_angle_deg", entry("COARSE + FINE")).unwrap();
        m.set("speed_kmh", entry("SPEED")).unwrap();
        m.set("lat_acc_mps2", MappedChannel { inverted: true, ..entry("ACC") }).unwrap();
        let r = build_recording(&set, &m).unwrap();
        let rec = &r.recording;
        // Fast times inside [0.25, 0.65]: 0.3, 0.4, 0.5, 0.6.
        assert_eq!(rec.len(), 4);
        assert!((rec.time_s[3] - 0.3).abs() < 1e-12);
        assert!((rec.speed_mps[0] - (36.0 + 36.0 * (0.05 / 0.4)) / 3.6).abs() < 1e-12);
        assert!((rec.steer_angle_rad[1] - (6.0 + 0.1f64).to_radians()).abs() < 1e-12);
        assert_eq!(rec.lat_acc_mps2.as_ref().unwrap()[0], -1.0);
        assert!(r.warnings.iter().any(|w| w.contains("no extrapolation")), "{:?}", r.warnings);
        // Raw torque stays raw.
        set.signals.push(sig("T", "TQ", "", &fast, &[5.0; 11]));
        m.set("steer_torque_raw", entry("TQ")).unwrap();
        let r = build_recording(&set, &m).unwrap();
        assert!(r.recording.steer_torque_nm.is_none());
        assert_eq!(r.recording.extra[0].0, RAW_TORQUE);
    }
}
