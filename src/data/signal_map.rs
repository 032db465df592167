//! The one mapping model of every format (MODEL.md §15.2): which source signals feed which
//! recording channel ([`SignalMapping`], JSON), the channel names and their units, the
//! expressions a channel may be (`STEER_ANGLE + STEER_FRACTION`, `-KINEMATICS.ACCEL_Y`,
//! `0.5*X`), finding a signal by name, and the reading of an older session's column mappings. The
//! roles are `schema::Quantity`; `data::time_base` builds the recording a mapping makes.

use std::collections::BTreeMap;

use super::recording::DataError;
use super::schema::{Quantity, Unit, G};
use super::signals::{Signal, SignalSet};

/// Channel names of a canonical recording that a mapping can fill.
pub const CHANNELS: [&str; 12] = [
    "time_s",
    "speed_kmh",
    "speed_mps",
    "steer_angle_deg",
    "steer_angle_rad",
    "steer_torque_nm",
    "steer_torque_raw",
    "lat_acc_g",
    "lat_acc_mps2",
    "yaw_rate_dps",
    "system_steering",
    "system_torque_cmd",
];

pub use super::recording::RAW_TORQUE;

/// The role and unit a channel name stands for (`lat_acc_mps2` → lateral acceleration in m/s²);
/// `steer_torque_raw` is a torque with no unit; `time_s` is a CSV's time column.
pub fn channel_role(channel: &str) -> Option<(Quantity, &'static str)> {
    Some(match channel.trim().to_ascii_lowercase().as_str() {
        "time_s" => (Quantity::Time, "s"),
        "speed_kmh" => (Quantity::Speed, "km/h"),
        "speed_mps" => (Quantity::Speed, "m/s"),
        "steer_angle_deg" => (Quantity::SteerAngle, "deg"),
        "steer_angle_rad" => (Quantity::SteerAngle, "rad"),
        "steer_torque_nm" => (Quantity::SteerTorque, "Nm"),
        "steer_torque_raw" => (Quantity::SteerTorque, ""),
        "lat_acc_g" => (Quantity::LatAcc, "g"),
        "lat_acc_mps2" => (Quantity::LatAcc, "m/s^2"),
        "yaw_rate_dps" => (Quantity::YawRate, "deg/s"),
        "yaw_rate_radps" => (Quantity::YawRate, "rad/s"),
        "system_steering" => (Quantity::SystemSteering, "1"),
        "system_torque_cmd" => (Quantity::SystemTorque, ""),
        _ => return None,
    })
}

/// The role named by `--invert NAME`: a channel name or a stem such as `lat_acc`.
pub fn role_by_name(name: &str) -> Option<Quantity> {
    let n = name.trim().to_ascii_lowercase();
    channel_role(&n).map(|(r, _)| r).or_else(|| Quantity::CHANNELS.into_iter().find(|r| r.stem() == n))
}

/// Factor from `unit` to SI for `role`; `None` for a unit that is not one of the role's, and
/// `Some(None)`-like semantics are expressed by [`unit_is_unknown`] for a torque without a unit.
pub fn si_factor(role: Quantity, unit: &str) -> Option<f64> {
    let norm: String = unit.chars().filter(|c| !c.is_whitespace()).collect::<String>().to_lowercase();
    if let Some(u) = Unit::parse(role, &norm) {
        return Some(u.to_si(1.0));
    }
    let extra = match (role, norm.as_str()) {
        (Quantity::Speed, "kmh" | "kph" | "km/hr" | "kmph") => 1.0 / 3.6,
        (Quantity::LatAcc, "gs" | "gee") => G,
        (Quantity::LatAcc, "m/sec^2" | "m/sec2" | "ms^-2" | "ms-2") => 1.0,
        (Quantity::SteerTorque, "dnm") => 0.1,
        (Quantity::SteerTorque, "cnm" | "ncm") => 0.01,
        (Quantity::SteerTorque, "mnm") => 0.001,
        (Quantity::YawRate, "deg/sec" | "degps" | "degrees/s") => std::f64::consts::PI / 180.0,
        (Quantity::SteerAngle, "degree") => std::f64::consts::PI / 180.0,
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
    /// Unit of the expression's value; empty: the unit its source declares for the signals when
    /// that is one of the channel's quantity (a CSV's units row, a DBC unit), else the channel
    /// name's (`speed_kmh`: km/h; `steer_torque_raw`: unknown).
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
    pub fn get(&self, role: Quantity) -> Option<(&str, &MappedChannel)> {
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
            // The same rule as `--invert`: by no route is a time or a speed inverted.
            if v.inverted && matches!(role, Quantity::Time | Quantity::Speed) {
                return Err(format!("channel {k}: a {} is never negative, so it cannot be inverted", role.label()));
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

/// A column mapping saved by SteerTune before one mapping model served every format (a session's
/// remembered mapping per CSV layout: `{"time": {"column", "unit", "invert"}, "speed": …,
/// "steer_angle": …, "lat_acc"?, "steer_torque"?, "yaw_rate"?, "delimiter", "header_line", …}`)
/// as the [`SignalMapping`] it meant; None when `value` is not one. Its line numbers and
/// delimiter are dropped: the reader finds them in the file, as it did for the dialog. An empty
/// unit meant "from the units row", which an empty unit still means for a CSV column.
pub fn from_column_mapping_json(value: &serde_json::Value) -> Option<SignalMapping> {
    let obj = value.as_object()?;
    obj.get("header_line")?;
    let mut m = SignalMapping::default();
    for (field, q) in [
        ("time", Quantity::Time),
        ("speed", Quantity::Speed),
        ("steer_angle", Quantity::SteerAngle),
        ("lat_acc", Quantity::LatAcc),
        ("steer_torque", Quantity::SteerTorque),
        ("yaw_rate", Quantity::YawRate),
    ] {
        let Some(c) = obj.get(field).filter(|c| !c.is_null()) else {
            if matches!(q, Quantity::Time | Quantity::Speed | Quantity::SteerAngle) {
                return None;
            }
            continue;
        };
        let text = |k: &str| c.get(k).and_then(|v| v.as_str()).map(str::to_string);
        let entry = MappedChannel {
            source: text("column")?,
            unit: text("unit").unwrap_or_default(),
            inverted: c.get("invert").and_then(|v| v.as_bool()).unwrap_or(false),
            confidence: 1.0,
            reason: "chosen in the column-mapping dialog".into(),
        };
        m.channels.insert(q.canonical_channel().to_string(), entry);
    }
    Some(m)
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
            if let Some((n, why)) = set.unusable.iter().find(|(n, _)| n.trim().eq_ignore_ascii_case(name.trim())) {
                return Err(format!("{n:?} was left out of {}: {why}", set.source));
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
