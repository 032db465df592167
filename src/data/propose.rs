//! A mapping that proposes itself: for each channel (speed, steering-wheel angle, driver torque,
//! lateral acceleration, yaw rate) the source signal whose name, unit and values fit it best, with
//! a confidence and the reason, and the sign a name promises (`left_pos`, `right +`,
//! `SteerAngleRight`).
//!
//! Scoring, per candidate signal and role (documented in docs/MODEL.md §15):
//! - name: words of the signal and its group against the role's words (a required word, e.g.
//!   "steer"/"steering"/"swa" for the angle, plus words that confirm it, "angle"); words that
//!   mark something else (command, request, rate for the angle, wheel for the vehicle speed,
//!   motor/assist for the driver torque, the x axis for lateral acceleration) exclude it;
//! - unit: a unit of the role (+), no unit (0: raw counts are allowed only for the torque), a unit
//!   of another quantity (excluded);
//! - values: a constant signal (but a constant speed), or values outside what a car can do in that unit, exclude it;
//! - ties go to the higher sample rate.
//!
//! A coarse angle with a fine part in the same group (`STEER_ANGLE` + `STEER_FRACTION`: same
//! unit, the fine range within a step of the coarse one, "fraction"/"fine" in the name) is
//! proposed as their sum. Confidence is the best score's margin over the runner-up.

use super::schema::Quantity;
use super::signal_map::{si_factor, unit_is_unknown, Expr, MappedChannel, SignalMapping, Term};
use super::signals::{Signal, SignalSet};

/// Words of a name: split at non-alphanumerics and lower/upper-case boundaries, lower-cased.
pub fn words(name: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let chars: Vec<char> = name.chars().collect();
    for (i, &c) in chars.iter().enumerate() {
        if !c.is_alphanumeric() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            continue;
        }
        let boundary = i > 0 && c.is_uppercase() && chars[i - 1].is_lowercase();
        if boundary && !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
        cur.extend(c.to_lowercase());
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Unit words a name may carry (`steer_angle_deg`, `lat_accel_mps2`, `Speed (MPH)`), with the role
/// they belong to and the unit text [`si_factor`] understands.
const NAME_UNITS: [(&str, Quantity, &str); 16] = [
    ("deg", Quantity::SteerAngle, "deg"),
    ("degrees", Quantity::SteerAngle, "deg"),
    ("rad", Quantity::SteerAngle, "rad"),
    ("mps2", Quantity::LatAcc, "m/s^2"),
    ("ms2", Quantity::LatAcc, "m/s^2"),
    ("g", Quantity::LatAcc, "g"),
    ("gs", Quantity::LatAcc, "g"),
    ("mps", Quantity::Speed, "m/s"),
    ("ms", Quantity::Speed, "m/s"),
    ("kph", Quantity::Speed, "km/h"),
    ("kmh", Quantity::Speed, "km/h"),
    ("mph", Quantity::Speed, "mph"),
    ("nm", Quantity::SteerTorque, "Nm"),
    ("dps", Quantity::YawRate, "deg/s"),
    ("degps", Quantity::YawRate, "deg/s"),
    ("radps", Quantity::YawRate, "rad/s"),
];

/// The unit a name spells for `role`, if any (`yaw_rate_deg_s` → deg/s).
pub fn unit_from_name(name: &str, role: Quantity) -> Option<&'static str> {
    let w = words(name);
    if role == Quantity::YawRate {
        for pair in w.windows(2) {
            match (pair[0].as_str(), pair[1].as_str()) {
                ("deg", "s") | ("deg", "sec") => return Some("deg/s"),
                ("rad", "s") | ("rad", "sec") => return Some("rad/s"),
                _ => {}
            }
        }
    }
    if role == Quantity::Speed {
        for pair in w.windows(2) {
            match (pair[0].as_str(), pair[1].as_str()) {
                ("km", "h") => return Some("km/h"),
                ("m", "s") => return Some("m/s"),
                _ => {}
            }
        }
    }
    if role == Quantity::LatAcc && w.windows(3).any(|p| p[0] == "m" && p[1] == "s" && p[2] == "2") {
        return Some("m/s^2");
    }
    w.iter().rev().find_map(|word| {
        NAME_UNITS.iter().find(|(u, r, _)| *u == word && (*r == role || (role == Quantity::YawRate && *u == "dps"))).map(|(_, _, t)| *t)
    })
}

/// +1 when the name says positive is to the left, -1 to the right, 0 when it says nothing.
pub fn sign_hint(name: &str) -> i32 {
    let lower = name.to_ascii_lowercase();
    let compact: String = lower.chars().filter(|c| !c.is_whitespace()).collect();
    let w = words(name);
    let said = |side: &str| {
        compact.contains(&format!("{side}+"))
            || compact.contains(&format!("+{side}"))
            || w.windows(2).any(|p| p[0] == side && matches!(p[1].as_str(), "pos" | "positive" | "plus"))
            || w.windows(2).any(|p| matches!(p[0].as_str(), "pos" | "positive") && p[1] == side)
            || w.iter().any(|x| *x == format!("{side}pos"))
    };
    // A name ending in a side after the quantity ("SteerAngleRight", "lat_acc_left") says which
    // way is positive; a side before it ("right_wheel_speed") is a place, not a sign.
    let trailing = |side: &str| {
        w.len() >= 2
            && w[w.len() - 1] == side
            && matches!(w[w.len() - 2].as_str(), "angle" | "ang" | "acc" | "accel" | "acceleration" | "rate" | "torque" | "ay" | "yaw")
    };
    match (said("left") || trailing("left"), said("right") || trailing("right")) {
        (true, false) => 1,
        (false, true) => -1,
        _ => 0,
    }
}

struct RoleWords {
    /// At least one of these must appear.
    required: &'static [&'static str],
    /// Each one present adds to the score.
    confirming: &'static [&'static str],
    /// Any one present excludes the signal.
    excluding: &'static [&'static str],
}

fn role_words(role: Quantity) -> RoleWords {
    match role {
        // A CSV's time column is found by its first word (`data::import`), never proposed.
        Quantity::Time => RoleWords { required: &["time", "t", "timestamp", "zeit", "temps", "tiempo"], confirming: &[], excluding: &[] },
        Quantity::Speed => RoleWords {
            // German, French, Spanish and Italian loggers' words too (issue 30).
            required: &[
                "speed",
                "velocity",
                "vel",
                "vx",
                "spd",
                "kph",
                "mph",
                "kmh",
                "geschwindigkeit",
                "geschw",
                "vitesse",
                "velocidad",
                "velocita",
            ],
            confirming: &["vehicle", "veh", "gps", "speed", "forward", "ground"],
            excluding: &[
                "wheel", "whl", "fl", "fr", "rl", "rr", "set", "cruise", "lead", "rel", "target", "limit", "engine", "rpm", "fault",
                "wind", "ui", "cmd", "lockout", "sound", "fan", "lat", "lateral", "y", "vy", "yaw", "lacet", "gier", "rad", "roue",
            ],
        },
        Quantity::SteerAngle => RoleWords {
            required: &[
                "steer",
                "steering",
                "swa",
                "handwheel",
                "sw",
                "steerangle",
                "steeringangle",
                "lenkwinkel",
                "lenkradwinkel",
                "volant",
                "braquage",
            ],
            confirming: &["angle", "ang", "position", "pos", "wheel", "deg", "sensor", "winkel"],
            excluding: &[
                "rate",
                "speed",
                "vel",
                "velocity",
                "torque",
                "trq",
                "cmd",
                "command",
                "req",
                "request",
                "lka",
                "lkas",
                "ipas",
                "fraction",
                "fine",
                "initializing",
                "fault",
                "valid",
                "override",
                "target",
                "status",
                "state",
                "active",
                "latactive",
                "hca",
            ],
        },
        Quantity::SteerTorque => RoleWords {
            required: &["torque", "trq", "tq", "tqe", "lenkmoment", "handmoment", "lenkradmoment", "couple"],
            confirming: &["steer", "steering", "driver", "column", "torsion", "sw", "hand", "sensor"],
            excluding: &[
                "eps", "motor", "assist", "cmd", "command", "req", "request", "lka", "lkas", "engine", "wheel", "brake", "override", "max",
                "limit", "status", "state", "valid", "active", "hca",
            ],
        },
        Quantity::LatAcc => RoleWords {
            required: &[
                "acc",
                "accel",
                "acceleration",
                "ay",
                "accy",
                "latacc",
                "lateralacc",
                "lateralacceleration",
                "accely",
                "querbeschleunigung",
                "querbeschl",
                "beschl",
                "beschleunigung",
                "accélération",
                "aceleracion",
                "aceleración",
            ],
            confirming: &["lat", "lateral", "y", "imu", "sensor", "g", "quer", "laterale", "latérale", "transversale"],
            excluding: &[
                "x",
                "z",
                "lon",
                "long",
                "longitudinal",
                "cmd",
                "command",
                "req",
                "pedal",
                "net",
                "ax",
                "az",
                "vertical",
                "gps",
                "laengs",
                "längs",
                "longitudinale",
                "vertikal",
            ],
        },
        Quantity::YawRate => RoleWords {
            required: &["yaw", "yawrate", "gyro", "gz", "wz", "rz", "gierrate", "giergeschwindigkeit", "gier", "lacet"],
            confirming: &["rate", "velocity", "z", "imu", "sensor"],
            excluding: &["cmd", "command", "req", "angle", "acc", "accel", "x", "y"],
        },
        // STEER_REQUEST (Toyota, openpilot), LKA_STATE / LKAS_Active, LatActive, HCA_Status (VW's
        // heading control), ...: a request or a state of a lateral assistance system.
        Quantity::SystemSteering => RoleWords {
            required: &["request", "req", "lka", "lkas", "latactive", "hca", "lat", "lcc", "alc", "ipas", "apa"],
            confirming: &["steer", "steering", "active", "state", "status", "engaged", "enabled", "on"],
            excluding: &[
                "torque",
                "trq",
                "cmd",
                "command",
                "angle",
                "rate",
                "acc",
                "accel",
                "speed",
                "hud",
                "ui",
                "warning",
                "alert",
                "fault",
                "error",
                "checksum",
                "counter",
                "avail",
                "available",
                "toggle",
                "button",
                "btn",
                "switch",
                "setting",
                "sound",
                "lamp",
                "light",
            ],
        },
        Quantity::SystemTorque => RoleWords {
            required: &["cmd", "command", "request", "req", "output", "apply"],
            confirming: &["torque", "trq", "steer", "steering", "lka", "lkas", "hca"],
            excluding: &["angle", "speed", "acc", "accel", "brake", "gas", "throttle", "engine", "checksum", "counter", "state", "status"],
        },
    }
}

/// What a car can show in SI units, for the range test (generous on purpose).
fn plausible_si(role: Quantity) -> (f64, f64) {
    match role {
        Quantity::Time => (f64::NEG_INFINITY, f64::INFINITY),
        Quantity::Speed => (-5.0, 110.0),       // m/s
        Quantity::SteerAngle => (-20.0, 20.0),  // rad (≈ 3 turns each way)
        Quantity::SteerTorque => (-60.0, 60.0), // Nm
        Quantity::LatAcc => (-25.0, 25.0),      // m/s^2
        Quantity::YawRate => (-3.0, 3.0),       // rad/s
        Quantity::SystemSteering => (f64::NEG_INFINITY, f64::INFINITY),
        Quantity::SystemTorque => (-60.0, 60.0), // Nm
    }
}

/// One scored candidate.
#[derive(Clone, Debug)]
pub struct Candidate {
    pub signal: usize,
    pub score: f64,
    pub unit: String,
    pub reason: String,
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)))
}

/// Words that make a signal protocol bookkeeping, never a physical quantity: checksums, CRCs,
/// message and alive counters.
const BOOKKEEPING: [&str; 14] = [
    "checksum",
    "chksum",
    "crc",
    "counter",
    "cnt",
    "alive",
    "alivecounter",
    "rolling",
    "msgcnt",
    "msgcounter",
    "sequence",
    "seq",
    "parity",
    "chk",
];

/// True when the name (or a word of it) says the signal is a checksum or a counter.
pub fn is_bookkeeping(name: &str) -> bool {
    let w = words(name);
    let joined = w.concat();
    w.iter().any(|x| BOOKKEEPING.contains(&x.as_str()) || x.starts_with("crc") || x.starts_with("checksum"))
        || ["checksum", "counter", "alivecnt", "alivecount"].iter().any(|b| joined.contains(b))
}

/// A cap on the confidence of `s` as `role` when its values do not look like the quantity,
/// with the reason: an angle, acceleration or yaw rate that takes only whole numbers 0-255 over a
/// span of at least 16 is a raw byte (a checksum, a counter or a status), and a quantity without a
/// unit is a guess. A column named exactly as the canonical channel is taken at its word.
fn plausibility_cap(s: &Signal, role: Quantity, unit: &str) -> Option<(f64, &'static str)> {
    if s.name.eq_ignore_ascii_case(role.canonical_channel()) {
        return None;
    }
    let (lo, hi) = min_max(&s.values);
    let whole = s.values.iter().all(|v| v.fract() == 0.0);
    if matches!(role, Quantity::SteerAngle | Quantity::LatAcc | Quantity::YawRate) && whole && lo >= 0.0 && hi <= 255.0 && hi - lo >= 16.0 {
        return Some((0.3, "its values are only whole numbers 0-255, like a raw byte or a counter, not a signed physical quantity"));
    }
    if unit.is_empty() && role != Quantity::SteerTorque {
        return Some((0.6, "it has no unit, so its scale is a guess"));
    }
    None
}

/// A signal's words (name and group) and whether it is bookkeeping, read once for every role.
struct Named {
    own: Vec<String>,
    group: Vec<String>,
    bookkeeping: bool,
}

impl Named {
    fn of(s: &Signal) -> Self {
        Named { own: words(&s.name), group: words(&s.group), bookkeeping: is_bookkeeping(&s.name) }
    }
}

/// Scores `s` for `role`; `None` when it is excluded.
fn score(s: &Signal, role: Quantity, named: &Named) -> Option<(f64, String, String)> {
    if named.bookkeeping {
        return None;
    }
    let rw = role_words(role);
    let own = &named.own;
    // The group's words help (message SPEED, KINEMATICS) but weigh less than the name's.
    let gw = &named.group;
    if own.iter().any(|x| rw.excluding.contains(&x.as_str())) {
        return None;
    }
    let joined: String = own.concat();
    let required_in_name =
        own.iter().any(|x| rw.required.contains(&x.as_str())) || rw.required.iter().any(|r| r.len() > 6 && joined.contains(r));
    let required_in_group = gw.iter().any(|x| rw.required.contains(&x.as_str()));
    if !(required_in_name || (required_in_group && own.len() <= 2)) {
        return None;
    }
    let mut score = if required_in_name { 3.0 } else { 1.5 };
    let confirming = own.iter().filter(|x| rw.confirming.contains(&x.as_str())).count() as f64
        + 0.5 * gw.iter().filter(|x| rw.confirming.contains(&x.as_str())).count() as f64;
    score += confirming;
    // Unit: the source's field, else one spelled in the name.
    let (unit, unit_from) = if !s.unit.trim().is_empty() {
        (s.unit.trim().to_string(), "its unit")
    } else if let Some(u) = unit_from_name(&s.name, role) {
        (u.to_string(), "the unit in its name")
    } else {
        (String::new(), "")
    };
    // A torque may be raw counts, a request a bare state.
    let unitless_ok = role.may_be_unitless();
    let factor = if unit.is_empty() {
        if !unitless_ok {
            // A unitless speed/angle/acceleration could be anything: weak.
            score -= 1.5;
        }
        None
    } else {
        match si_factor(role, &unit) {
            Some(f) => {
                score += 2.0;
                Some(f)
            }
            None if unitless_ok && unit_is_unknown(&unit) => None,
            None => return None,
        }
    };
    let (lo, hi) = min_max(&s.values);
    if role == Quantity::SystemSteering {
        // A request or state: a few whole, non-negative values (constant when the system steered
        // throughout, or never, which says less). A display's status (LKAS_HUD) is no request.
        let whole = s.values.iter().all(|v| v.fract() == 0.0 && *v >= 0.0 && *v <= 16.0);
        if !whole || gw.iter().any(|x| matches!(x.as_str(), "hud" | "ui" | "display" | "dash" | "cluster")) {
            return None;
        }
        if hi == lo {
            score -= 2.0;
        }
    } else if !(hi > lo || (role == Quantity::Speed && lo > 0.0)) {
        // A constant channel carries no information, except a speed (constant-speed test runs).
        return None;
    }
    if let Some(f) = factor {
        let (plo, phi) = plausible_si(role);
        if lo * f < plo || hi * f > phi {
            return None;
        }
    }
    let rate = super::time_base::sample_rate(&s.time_s);
    score += (rate.max(1.0)).log10() * 0.1;
    let mut reason = format!("{} by its name", s.qualified_name());
    if !unit.is_empty() {
        reason.push_str(&format!(", {unit} by {unit_from}"));
    } else if matches!(role, Quantity::SteerTorque | Quantity::SystemTorque) {
        reason.push_str(", no unit (raw counts, scale unknown)");
    }
    reason.push_str(&format!(", {rate:.0} Hz, {lo:.4}..{hi:.4}"));
    Some((score, unit, reason))
}

/// The candidates for `role`, best first.
pub fn candidates(set: &SignalSet, role: Quantity) -> Vec<Candidate> {
    let named: Vec<Named> = set.signals.iter().map(Named::of).collect();
    candidates_named(set, role, &named)
}

fn candidates_named(set: &SignalSet, role: Quantity, named: &[Named]) -> Vec<Candidate> {
    let mut out: Vec<Candidate> = set
        .signals
        .iter()
        .zip(named)
        .enumerate()
        .filter(|(_, (s, _))| s.len() >= 2)
        .filter_map(|(i, (s, n))| score(s, role, n).map(|(score, unit, reason)| Candidate { signal: i, score, unit, reason }))
        .collect();
    out.sort_by(|a, b| b.score.total_cmp(&a.score));
    out
}

/// A fine part in the same group as the coarse angle `coarse`, if one exists.
fn fine_part(set: &SignalSet, coarse: usize) -> Option<usize> {
    let c = &set.signals[coarse];
    let step = c.resolution?;
    (0..set.signals.len()).find(|&i| {
        let s = &set.signals[i];
        let w = words(&s.name);
        i != coarse
            && s.group == c.group
            && !c.group.is_empty()
            && s.unit.trim() == c.unit.trim()
            && w.iter().any(|x| matches!(x.as_str(), "fraction" | "fine" | "frac"))
            && s.time_s == c.time_s
            && {
                let (lo, hi) = min_max(&s.values);
                hi - lo <= step * 1.01 && hi - lo > 0.0
            }
    })
}

/// The proposed mapping of `set`: the best candidate per role, with confidence and reason, and
/// the sign its name promises. Roles without a candidate are left out.
pub fn propose(set: &SignalSet) -> SignalMapping {
    let mut m = SignalMapping::default();
    let mut used: Vec<usize> = Vec::new();
    let named: Vec<Named> = set.signals.iter().map(Named::of).collect();
    for role in [
        Quantity::SteerAngle,
        Quantity::LatAcc,
        Quantity::YawRate,
        Quantity::SteerTorque,
        Quantity::Speed,
        Quantity::SystemSteering,
        Quantity::SystemTorque,
    ] {
        let cands: Vec<Candidate> = candidates_named(set, role, &named).into_iter().filter(|c| !used.contains(&c.signal)).collect();
        let Some(best) = cands.first() else { continue };
        used.push(best.signal);
        let s = &set.signals[best.signal];
        let margin = cands.get(1).map_or(3.0, |c| best.score - c.score);
        let mut confidence = (0.5 + margin / 6.0).clamp(0.3, 0.99);
        let mut terms = vec![Term { coefficient: 1.0, signal: s.qualified_name() }];
        let mut reason = best.reason.clone();
        if let Some((cap, why)) = plausibility_cap(s, role, &best.unit) {
            if confidence > cap {
                confidence = cap;
                reason.push_str(&format!("; not sure: {why}"));
            }
        }
        if role == Quantity::SteerAngle {
            if let Some(f) = fine_part(set, best.signal) {
                used.push(f);
                terms.push(Term { coefficient: 1.0, signal: set.signals[f].qualified_name() });
                reason.push_str(&format!(
                    "; plus its fine part {} (same message and unit, within one step)",
                    set.signals[f].qualified_name()
                ));
            }
        }
        let hint = sign_hint(&s.name);
        if hint != 0 {
            reason.push_str(if hint > 0 {
                "; the name says positive is left"
            } else {
                "; the name says positive is right, so it is inverted"
            });
        }
        let raw_torque = role == Quantity::SteerTorque && unit_is_unknown(&best.unit);
        let channel = if raw_torque { super::signal_map::RAW_TORQUE } else { role.canonical_channel() };
        let entry = MappedChannel { source: Expr { terms }.to_text(), unit: best.unit.clone(), inverted: hint < 0, confidence, reason };
        m.set(channel, entry).expect("canonical channel names are valid");
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal(name: &str, unit: &str, values: Vec<f64>) -> Signal {
        let time_s = (0..values.len()).map(|k| k as f64 * 0.02).collect();
        Signal { name: name.into(), group: "STEERING_LKA".into(), unit: unit.into(), time_s, values, ..Signal::default() }
    }

    #[test]
    fn an_assistance_system_s_request_and_command_are_proposed_by_their_names() {
        let n = 200;
        let flag: Vec<f64> = (0..n).map(|k| (k > 60) as u8 as f64).collect();
        let cmd: Vec<f64> = (0..n).map(|k| ((k as f64) * 0.1).sin() * 300.0).collect();
        for (req, ok) in [("STEER_REQUEST", true), ("LKA_STATE", true), ("LatActive", true), ("HCA_Status", true), ("LKAS_HUD", false)] {
            let set = SignalSet {
                source: "x".into(),
                signals: vec![signal(req, "", flag.clone()), signal("STEER_TORQUE_CMD", "", cmd.clone())],
                ..SignalSet::default()
            };
            let c = candidates(&set, Quantity::SystemSteering);
            assert_eq!(c.first().map(|c| c.signal) == Some(0), ok, "{req}: {c:?}");
            let t = candidates(&set, Quantity::SystemTorque);
            assert_eq!(t.first().map(|c| c.signal), Some(1), "{req}: {t:?}");
            // Neither is taken for the driver's torque or the angle.
            assert!(candidates(&set, Quantity::SteerTorque).is_empty());
            assert!(candidates(&set, Quantity::SteerAngle).is_empty());
        }
        // A signal with fractional values is no request.
        let set = SignalSet { source: "x".into(), signals: vec![signal("STEER_REQUEST", "", cmd)], ..SignalSet::default() };
        assert!(candidates(&set, Quantity::SystemSteering).is_empty());
    }

    #[test]
    fn words_units_and_signs_from_names() {
        assert_eq!(words("lat_accel_mps2_left_pos"), ["lat", "accel", "mps2", "left", "pos"]);
        assert_eq!(words("SteerAngle (deg)"), ["steer", "angle", "deg"]);
        assert_eq!(unit_from_name("Speed (MPH)", Quantity::Speed), Some("mph"));
        assert_eq!(unit_from_name("steer_angle_deg", Quantity::SteerAngle), Some("deg"));
        assert_eq!(unit_from_name("yaw_rate_deg_s", Quantity::YawRate), Some("deg/s"));
        assert_eq!(unit_from_name("lat_accel_mps2_left_pos", Quantity::LatAcc), Some("m/s^2"));
        assert_eq!(sign_hint("lat_accel_mps2_left_pos"), 1);
        assert_eq!(sign_hint("Lateral acc (right +)"), -1);
        assert_eq!(sign_hint("yaw_rate"), 0);
        assert_eq!(sign_hint("SteerAngleRight"), -1);
        assert_eq!(sign_hint("wheel_speed_right"), 0);
    }
}
