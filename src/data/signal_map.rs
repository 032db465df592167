//! Which source signals feed which recording channel ([`SignalMapping`]), the expressions a
//! channel may be (`STEER_ANGLE + STEER_FRACTION`, `-KINEMATICS.ACCEL_Y`, `0.5*X`), and
//! [`build_recording`]: the mapped channels of a [`SignalSet`] on one time base.
//!
//! Time base: the samples of the required signal with the highest sample rate, inside the span
//! every required signal covers; the others are interpolated linearly at those times and never
//! extrapolated past their first or last sample (the recording is cut to the common span, and the
//! cut is reported). Signals of one CAN message share frame times, so a sum such as the Toyota
//! angle is exact.

use std::collections::BTreeMap;

use super::recording::{DataError, LoadReport, Recording};
use super::schema::{Quantity, Unit, G};
use super::signals::{Signal, SignalSet};

/// Channel names of a canonical recording that a mapping can fill.
pub const CHANNELS: [&str; 9] = [
    "speed_kmh",
    "speed_mps",
    "steer_angle_deg",
    "steer_angle_rad",
    "steer_torque_nm",
    "steer_torque_raw",
    "lat_acc_g",
    "lat_acc_mps2",
    "yaw_rate_dps",
];

pub use super::recording::RAW_TORQUE;

/// What a channel is, independent of its unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Role {
    Speed,
    SteerAngle,
    SteerTorque,
    LatAcc,
    YawRate,
}

impl Role {
    pub const ALL: [Role; 5] = [Role::Speed, Role::SteerAngle, Role::SteerTorque, Role::LatAcc, Role::YawRate];

    pub fn label(self) -> &'static str {
        match self {
            Role::Speed => "speed",
            Role::SteerAngle => "steering-wheel angle",
            Role::SteerTorque => "driver torque",
            Role::LatAcc => "lateral acceleration",
            Role::YawRate => "yaw rate",
        }
    }

    fn quantity(self) -> Quantity {
        match self {
            Role::Speed => Quantity::Speed,
            Role::SteerAngle => Quantity::SteerAngle,
            Role::SteerTorque => Quantity::SteerTorque,
            Role::LatAcc => Quantity::LatAcc,
            Role::YawRate => Quantity::YawRate,
        }
    }

    /// The channel name the canonical writer uses for this role.
    pub fn canonical_channel(self) -> &'static str {
        match self {
            Role::Speed => "speed_kmh",
            Role::SteerAngle => "steer_angle_deg",
            Role::SteerTorque => "steer_torque_nm",
            Role::LatAcc => "lat_acc_g",
            Role::YawRate => "yaw_rate_dps",
        }
    }

    /// Short names accepted for `--invert` (`lat_acc`, `steer_angle`, …) besides channel names.
    pub fn stem(self) -> &'static str {
        match self {
            Role::Speed => "speed",
            Role::SteerAngle => "steer_angle",
            Role::SteerTorque => "steer_torque",
            Role::LatAcc => "lat_acc",
            Role::YawRate => "yaw_rate",
        }
    }
}

/// The role and unit a channel name stands for (`lat_acc_mps2` → lateral acceleration in m/s²);
/// `steer_torque_raw` is a torque with no unit.
pub fn channel_role(channel: &str) -> Option<(Role, &'static str)> {
    Some(match channel.trim().to_ascii_lowercase().as_str() {
        "speed_kmh" => (Role::Speed, "km/h"),
        "speed_mps" => (Role::Speed, "m/s"),
        "steer_angle_deg" => (Role::SteerAngle, "deg"),
        "steer_angle_rad" => (Role::SteerAngle, "rad"),
        "steer_torque_nm" => (Role::SteerTorque, "Nm"),
        "steer_torque_raw" => (Role::SteerTorque, ""),
        "lat_acc_g" => (Role::LatAcc, "g"),
        "lat_acc_mps2" => (Role::LatAcc, "m/s^2"),
        "yaw_rate_dps" => (Role::YawRate, "deg/s"),
        "yaw_rate_radps" => (Role::YawRate, "rad/s"),
        _ => return None,
    })
}

/// The role named by `--invert NAME`: a channel name or a stem such as `lat_acc`.
pub fn role_by_name(name: &str) -> Option<Role> {
    let n = name.trim().to_ascii_lowercase();
    channel_role(&n).map(|(r, _)| r).or_else(|| Role::ALL.into_iter().find(|r| r.stem() == n))
}

/// Factor from `unit` to SI for `role`; `None` for a unit that is not one of the role's, and
/// `Some(None)`-like semantics are expressed by [`unit_is_unknown`] for a torque without a unit.
pub fn si_factor(role: Role, unit: &str) -> Option<f64> {
    let norm: String = unit.chars().filter(|c| !c.is_whitespace()).collect::<String>().to_lowercase();
    if let Some(u) = Unit::parse(role.quantity(), &norm) {
        return Some(u.to_si(1.0));
    }
    let extra = match (role, norm.as_str()) {
        (Role::Speed, "kmh" | "kph" | "km/hr" | "kmph") => 1.0 / 3.6,
        (Role::LatAcc, "gs" | "gee") => G,
        (Role::LatAcc, "m/sec^2" | "m/sec2" | "ms^-2" | "ms-2") => 1.0,
        (Role::SteerTorque, "dnm") => 0.1,
        (Role::SteerTorque, "cnm" | "ncm") => 0.01,
        (Role::SteerTorque, "mnm") => 0.001,
        (Role::YawRate, "deg/sec" | "degps" | "degrees/s") => std::f64::consts::PI / 180.0,
        (Role::SteerAngle, "degree") => std::f64::consts::PI / 180.0,
        _ => return None,
    };
    Some(extra)
}

/// True when a torque channel's unit says nothing (raw counts): its scale to Nm is unknown.
pub fn unit_is_unknown(unit: &str) -> bool {
    matches!(unit.trim().to_ascii_lowercase().as_str(), "" | "-" | "raw" | "counts" | "count" | "lsb" | "1")
}

/// One term of a channel expression: `coefficient × signal`.
#[derive(Clone, Debug, PartialEq)]
pub struct Term {
    pub coefficient: f64,
    pub signal: String,
}

/// A channel expression: a sum of scaled signals.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub terms: Vec<Term>,
}

impl Expr {
    /// Parses `A`, `-A`, `A + B`, `A - 0.5*B`, `2*A`, `A*2`, `"Name with spaces (unit)"`.
    /// A whole text equal to one of `known` names is taken as that name (CSV headers may contain
    /// `-` or `+`).
    pub fn parse(text: &str, known: &[String]) -> Result<Expr, String> {
        let t = text.trim();
        if t.is_empty() {
            return Err("the expression is empty".into());
        }
        if known.iter().any(|k| k == t) {
            return Ok(Expr { terms: vec![Term { coefficient: 1.0, signal: t.to_string() }] });
        }
        let chars: Vec<char> = t.chars().collect();
        let mut i = 0;
        let mut terms = Vec::new();
        let skip_ws = |i: &mut usize| {
            while *i < chars.len() && chars[*i].is_whitespace() {
                *i += 1;
            }
        };
        loop {
            skip_ws(&mut i);
            let mut sign = 1.0;
            while i < chars.len() && (chars[i] == '+' || chars[i] == '-') {
                if chars[i] == '-' {
                    sign = -sign;
                }
                i += 1;
                skip_ws(&mut i);
            }
            let mut coefficient = sign;
            let mut name: Option<String> = None;
            // Factors separated by '*': numbers multiply the coefficient, one of them is the name.
            loop {
                skip_ws(&mut i);
                if i >= chars.len() {
                    return Err(format!("{t:?} ends where a signal name or number was expected"));
                }
                let token = if chars[i] == '"' {
                    let end = chars[i + 1..].iter().position(|&c| c == '"').ok_or_else(|| format!("{t:?} has an unclosed quote"))?;
                    let s: String = chars[i + 1..i + 1 + end].iter().collect();
                    i += end + 2;
                    Err(s)
                } else {
                    let start = i;
                    while i < chars.len() && !matches!(chars[i], '+' | '*' | '"') && !chars[i].is_whitespace() {
                        // A '-' inside a number's exponent belongs to the number.
                        if chars[i] == '-' && !(i > start && matches!(chars[i - 1], 'e' | 'E') && chars[start].is_ascii_digit()) {
                            break;
                        }
                        i += 1;
                    }
                    let s: String = chars[start..i].iter().collect();
                    if s.is_empty() {
                        return Err(format!("{t:?}: expected a signal name or number at character {}", i + 1));
                    }
                    match s.parse::<f64>() {
                        Ok(v) if v.is_finite() => Ok(v),
                        _ => Err(s),
                    }
                };
                match token {
                    Ok(number) => coefficient *= number,
                    Err(n) if name.is_none() => name = Some(n),
                    Err(n) => {
                        return Err(format!(
                            "{t:?} multiplies two signals ({} and {n}); only sums of scaled signals are allowed",
                            name.unwrap_or_default()
                        ))
                    }
                }
                skip_ws(&mut i);
                if i < chars.len() && chars[i] == '*' {
                    i += 1;
                    continue;
                }
                break;
            }
            let signal = name.ok_or_else(|| format!("{t:?} has a term without a signal"))?;
            terms.push(Term { coefficient, signal });
            skip_ws(&mut i);
            if i >= chars.len() {
                break;
            }
            if chars[i] != '+' && chars[i] != '-' {
                return Err(format!("{t:?}: unexpected {:?} at character {}", chars[i], i + 1));
            }
        }
        Ok(Expr { terms })
    }

    /// The expression as text that [`Expr::parse`] reads back.
    pub fn to_text(&self) -> String {
        let mut out = String::new();
        for (k, term) in self.terms.iter().enumerate() {
            let name = if term.signal.chars().all(|c| c.is_alphanumeric() || matches!(c, '_' | '.')) {
                term.signal.clone()
            } else {
                format!("{:?}", term.signal)
            };
            let c = term.coefficient;
            let sign = if c < 0.0 { "-" } else { "+" };
            if k == 0 {
                if c < 0.0 {
                    out.push('-');
                }
            } else {
                out.push_str(&format!(" {sign} "));
            }
            if (c.abs() - 1.0).abs() > 0.0 {
                out.push_str(&format!("{}*", c.abs()));
            }
            out.push_str(&name);
        }
        out
    }
}

/// One mapped channel as saved in a mapping file and printed by `import --json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MappedChannel {
    /// The expression over source signals.
    pub source: String,
    /// Unit of the expression's value; empty: the channel name's unit (or unknown for raw torque).
    #[serde(default)]
    pub unit: String,
    /// Flip the sign (a source positive to the right).
    #[serde(default)]
    pub inverted: bool,
    /// 1 for a mapping given by the user; the proposal's certainty otherwise.
    #[serde(default = "one")]
    pub confidence: f64,
    /// Why this was chosen (the proposal's evidence), for the user.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub reason: String,
}

fn one() -> f64 {
    1.0
}

/// Channel name → what feeds it. Serialises as a JSON object keyed by channel name.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(transparent)]
pub struct SignalMapping {
    pub channels: BTreeMap<String, MappedChannel>,
}

impl SignalMapping {
    /// The entry for `role`, with its channel name.
    pub fn get(&self, role: Role) -> Option<(&str, &MappedChannel)> {
        self.channels.iter().find(|(k, _)| channel_role(k).is_some_and(|(r, _)| r == role)).map(|(k, v)| (k.as_str(), v))
    }

    /// Puts `entry` under `channel`, replacing any other channel of the same role.
    pub fn set(&mut self, channel: &str, entry: MappedChannel) -> Result<(), String> {
        let (role, _) = channel_role(channel).ok_or_else(|| format!("unknown channel {channel:?}; use one of {}", CHANNELS.join(", ")))?;
        self.channels.retain(|k, _| channel_role(k).is_none_or(|(r, _)| r != role));
        self.channels.insert(channel.trim().to_ascii_lowercase(), entry);
        Ok(())
    }

    /// Checks every key; errors name the bad one.
    pub fn validate(&self) -> Result<(), String> {
        let mut seen = Vec::new();
        for (k, v) in &self.channels {
            let (role, _) = channel_role(k).ok_or_else(|| format!("unknown channel {k:?}; use one of {}", CHANNELS.join(", ")))?;
            if seen.contains(&role) {
                return Err(format!("two channels map the {}", role.label()));
            }
            seen.push(role);
            if !(v.confidence.is_finite() && (0.0..=1.0).contains(&v.confidence)) {
                return Err(format!("channel {k}: confidence {} is not between 0 and 1", v.confidence));
            }
        }
        Ok(())
    }

    /// Loads a mapping JSON file (the `mapping` object `import --json` prints).
    pub fn load(path: &std::path::Path) -> Result<Self, DataError> {
        let source = path.display().to_string();
        let text = super::bounded::read_bounded_text(path, super::bounded::MAX_JSON_BYTES, "a mapping file")
            .map_err(|e| DataError::io(&source, "read", e))?;
        let value: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| DataError::at_line(&source, e.line(), format!("column {}: {e}", e.column())))?;
        // Accept the whole `import --json` output too.
        let inner = value.get("mapping").cloned().unwrap_or(value);
        let m: SignalMapping =
            serde_json::from_value(inner).map_err(|e| DataError::in_file(&source, format!("not a channel mapping: {e}")))?;
        m.validate().map_err(|e| DataError::in_file(&source, e))?;
        Ok(m)
    }
}

/// Finds a signal of `set` by `NAME` or `GROUP.NAME`; ambiguity and absence are one sentence.
pub fn find_signal(set: &SignalSet, name: &str) -> Result<usize, String> {
    let exact: Vec<usize> = (0..set.signals.len()).filter(|&i| set.signals[i].qualified_name() == name).collect();
    if let [i] = exact.as_slice() {
        return Ok(*i);
    }
    let bare: Vec<usize> = (0..set.signals.len()).filter(|&i| set.signals[i].name == name).collect();
    match bare.as_slice() {
        [i] => Ok(*i),
        [] => {
            let ci: Vec<usize> = (0..set.signals.len()).filter(|&i| set.signals[i].name.eq_ignore_ascii_case(name)).collect();
            if let [i] = ci.as_slice() {
                return Ok(*i);
            }
            let names: Vec<String> = set.signals.iter().take(12).map(Signal::qualified_name).collect();
            Err(format!(
                "signal {name:?} is not in {} (signals: {}{})",
                set.source,
                names.join(", "),
                if set.signals.len() > 12 { ", …" } else { "" }
            ))
        }
        many => Err(format!(
            "signal {name:?} is ambiguous in {}; write one of {}",
            set.source,
            many.iter().map(|&i| set.signals[i].qualified_name()).collect::<Vec<_>>().join(", ")
        )),
    }
}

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

/// What a recording without a lateral accelerometer or gyro is fitted on, or None when it has both
/// (MODEL.md §15.7): the missing outputs are simulated, not compared.
pub fn missing_response_note(rec: &Recording) -> Option<String> {
    let torque = rec.steer_torque_nm.is_some() || rec.extra.iter().any(|(k, _)| k == RAW_TORQUE);
    let mut fitted = Vec::new();
    if rec.lat_acc_mps2.is_some() {
        fitted.push("the lateral acceleration");
    }
    if rec.yaw_rate_radps.is_some() {
        fitted.push("the yaw rate");
    }
    if torque {
        fitted.push("the steering torque");
    }
    let missing = match (rec.lat_acc_mps2.is_some(), rec.yaw_rate_radps.is_some()) {
        (true, true) => return None,
        (true, false) => return None,
        (false, true) => "no lateral acceleration channel",
        (false, false) => "no lateral acceleration or yaw-rate channel",
    };
    let metrics = if rec.lat_acc_mps2.is_none() {
        "; the steering sensitivity and torque gradient, which need a measured lateral acceleration, are unavailable"
    } else {
        ""
    };
    Some(format!(
        "{missing}: the model is fitted on {} alone and the missing outputs are simulated, not compared{metrics}",
        fitted.join(" and ")
    ))
}

/// The recording the mapping makes of `set`: channels in SI on one time base (see the module
/// header), speed/angle/lateral acceleration required, torque and yaw rate optional. A torque of
/// unknown unit goes to the [`RAW_TORQUE`] extra channel, never into `steer_torque_nm`.
pub fn build_recording(set: &SignalSet, mapping: &SignalMapping) -> Result<LoadReport, DataError> {
    let src = set.source.as_str();
    let fail = |m: String| DataError::in_file(src, m);
    mapping.validate().map_err(fail)?;
    for role in [Role::Speed, Role::SteerAngle] {
        if mapping.get(role).is_none() {
            return Err(fail(format!("no {} channel is mapped; map one with --map {}=SIGNAL", role.label(), role.canonical_channel())));
        }
    }
    if [Role::LatAcc, Role::YawRate, Role::SteerTorque].iter().all(|&r| mapping.get(r).is_none()) {
        return Err(fail(format!(
            "no lateral acceleration, yaw rate or steering torque channel is mapped; the fit needs at least one response of the car (map one with --map {}=SIGNAL)",
            Role::LatAcc.canonical_channel()
        )));
    }
    let known: Vec<String> = set.signals.iter().flat_map(|s| [s.qualified_name(), s.name.clone()]).collect();
    // Resolve every channel: (role, terms as (signal index, coefficient × unit factor × sign), unknown-scale torque).
    struct Plan {
        role: Role,
        channel: String,
        terms: Vec<(usize, f64)>,
        raw_torque: bool,
    }
    let mut plans = Vec::new();
    let mut warnings = Vec::new();
    for (channel, entry) in &mapping.channels {
        let (role, channel_unit) = channel_role(channel).expect("validated");
        let expr = Expr::parse(&entry.source, &known).map_err(|e| fail(format!("channel {channel}: {e}")))?;
        let unit = if entry.unit.trim().is_empty() { channel_unit } else { entry.unit.trim() };
        let raw_torque = role == Role::SteerTorque && unit_is_unknown(unit);
        let factor = if raw_torque {
            1.0
        } else {
            si_factor(role, unit).ok_or_else(|| fail(format!("channel {channel}: {unit:?} is not a unit of {}", role.label())))?
        };
        let sign = if entry.inverted { -1.0 } else { 1.0 };
        let mut terms = Vec::new();
        for term in &expr.terms {
            let i = find_signal(set, &term.signal).map_err(|e| fail(format!("channel {channel}: {e}")))?;
            let s = &set.signals[i];
            if s.len() < 2 {
                return Err(fail(format!("channel {channel}: signal {} has {} samples in this file", s.qualified_name(), s.len())));
            }
            // A declared unit that contradicts the channel's is worth a sentence.
            if !s.unit.trim().is_empty() && !raw_torque {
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
    // Time base: the fastest required signal, cut to the span all of them cover.
    let required: Vec<usize> = plans.iter().flat_map(|p| p.terms.iter().map(|t| t.0)).collect();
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
    let mut rec = Recording::new(src);
    rec.metadata = set.metadata.clone();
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
            (Role::Speed, _) => rec.speed_mps = values,
            (Role::SteerAngle, _) => rec.steer_angle_rad = values,
            (Role::LatAcc, _) => rec.lat_acc_mps2 = Some(values),
            (Role::YawRate, _) => rec.yaw_rate_radps = Some(values),
            (Role::SteerTorque, false) => rec.steer_torque_nm = Some(values),
            (Role::SteerTorque, true) => {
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

    fn sig(group: &str, name: &str, unit: &str, t: &[f64], v: &[f64]) -> Signal {
        Signal { name: name.into(), group: group.into(), unit: unit.into(), time_s: t.to_vec(), values: v.to_vec(), ..Signal::default() }
    }

    #[test]
    fn expressions_parse_and_print() {
        let known = vec!["Speed (MPH)".to_string()];
        let e = Expr::parse("STEER_ANGLE_SENSOR.STEER_ANGLE+STEER_ANGLE_SENSOR.STEER_FRACTION", &known).unwrap();
        assert_eq!(e.terms.len(), 2);
        assert_eq!(e.terms[1].signal, "STEER_ANGLE_SENSOR.STEER_FRACTION");
        let e = Expr::parse("-KINEMATICS.ACCEL_Y", &known).unwrap();
        assert_eq!(e.terms[0].coefficient, -1.0);
        let e = Expr::parse("0.5*A - B*2 + -1e-3*C", &known).unwrap();
        assert_eq!(e.terms.iter().map(|t| t.coefficient).collect::<Vec<_>>(), [0.5, -2.0, -1e-3]);
        assert_eq!(Expr::parse("Speed (MPH)", &known).unwrap().terms[0].signal, "Speed (MPH)");
        assert_eq!(Expr::parse("\"Speed (MPH)\" * 2", &[]).unwrap().terms[0].coefficient, 2.0);
        assert!(Expr::parse("A*B", &[]).unwrap_err().contains("multiplies two signals"));
        assert!(Expr::parse("A +", &[]).is_err());
        let e = Expr::parse("-A + 0.5*B", &[]).unwrap();
        assert_eq!(Expr::parse(&e.to_text(), &[]).unwrap(), e);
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
