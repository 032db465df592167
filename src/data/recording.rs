//! The in-memory form of one steering test run ([`Recording`], always in SI
//! units; its column names, units and metadata keys are in `schema`), and the
//! error type every loader in `data` returns.
//!
//! Errors carry their location (file, 1-based physical line, 1-based column
//! with its name) as fields so a GUI can highlight the cell, and render as one
//! sentence such as `run.csv: line 17, column 3 (steer_angle_deg): "abc" is not a number`.

use std::fmt::Write as _;

use super::schema::{
    is_reserved_column, FORMAT_KEY, META_CAR, META_CONE_DISTANCE_M, META_CONE_OFFSET_M, META_SYNTHETIC, META_TEST_SPEED_KMH,
    META_WINDOW_END_S, META_WINDOW_START_S, NUMERIC_META_KEYS,
};

/// A column position for error messages: 1-based index and the header name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColumnRef {
    pub index: usize,
    pub name: String,
}

/// Everything that can go wrong loading, validating or saving a recording.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    /// The content is unusable; `line`/`column` locate it when they apply.
    #[error("{file}: {}{message}", location_prefix(.line, .column))]
    Invalid { file: String, line: Option<usize>, column: Option<ColumnRef>, message: String },
    /// The operating system refused to read or write the file.
    #[error("{file}: cannot {action} the file: {error}")]
    Io {
        file: String,
        action: &'static str,
        #[source]
        error: std::io::Error,
    },
}

fn location_prefix(line: &Option<usize>, column: &Option<ColumnRef>) -> String {
    let mut out = String::new();
    if let Some(line) = line {
        let _ = write!(out, "line {line}");
    }
    if let Some(col) = column {
        if !out.is_empty() {
            out.push_str(", ");
        }
        let _ = write!(out, "column {} ({})", col.index, col.name);
    }
    if !out.is_empty() {
        out.push_str(": ");
    }
    out
}

impl DataError {
    /// A problem with the file as a whole (no line applies).
    pub fn in_file(file: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid { file: file.into(), line: None, column: None, message: message.into() }
    }

    /// A problem on one physical line (1-based).
    pub fn at_line(file: impl Into<String>, line: usize, message: impl Into<String>) -> Self {
        Self::Invalid { file: file.into(), line: Some(line), column: None, message: message.into() }
    }

    /// A problem in one cell: 1-based line, 1-based column index and its name.
    pub fn at_cell(file: impl Into<String>, line: usize, index: usize, name: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid { file: file.into(), line: Some(line), column: Some(ColumnRef { index, name: name.into() }), message: message.into() }
    }

    /// An I/O failure; `action` is a verb such as "read" or "write".
    pub fn io(file: impl Into<String>, action: &'static str, error: std::io::Error) -> Self {
        Self::Io { file: file.into(), action, error }
    }

    /// The file or label the error is about.
    pub fn file(&self) -> &str {
        match self {
            Self::Invalid { file, .. } | Self::Io { file, .. } => file,
        }
    }

    /// The 1-based physical line, when the error has one.
    pub fn line(&self) -> Option<usize> {
        match self {
            Self::Invalid { line, .. } => *line,
            Self::Io { .. } => None,
        }
    }

    /// The column, when the error is about one cell or column.
    pub fn column(&self) -> Option<&ColumnRef> {
        match self {
            Self::Invalid { column, .. } => column.as_ref(),
            Self::Io { .. } => None,
        }
    }
}

/// One steering test run. All channels share `time_s` and are in SI units.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Recording {
    /// Path or label, used in messages.
    pub source: String,
    /// Ordered `key: value` pairs; unknown keys are kept.
    pub metadata: Vec<(String, String)>,
    pub time_s: Vec<f64>,
    pub speed_mps: Vec<f64>,
    /// Positive to the left (counter-clockwise seen by the driver).
    pub steer_angle_rad: Vec<f64>,
    /// None: the car had no lateral accelerometer (a yaw-rate-only or EPS log); the model's is
    /// then simulated, not compared, and the metrics that need it are unavailable.
    pub lat_acc_mps2: Option<Vec<f64>>,
    pub steer_torque_nm: Option<Vec<f64>>,
    pub yaw_rate_radps: Option<Vec<f64>>,
    /// Other numeric columns, named as in the source file.
    pub extra: Vec<(String, Vec<f64>)>,
}

/// Name of the extra channel holding a driver torque whose scale to Nm is unknown (raw counts).
pub const RAW_TORQUE: &str = "steer_torque_raw";

/// Metadata text may not hold line breaks (it lives on `# key: value` lines)
/// and is trimmed on load, so it is normalised the same way when set.
pub(super) fn sanitize_meta(text: &str) -> String {
    text.chars().map(|c| if c.is_control() { ' ' } else { c }).collect::<String>().trim().to_string()
}

/// Why a metadata entry cannot be stored or used, or `None` if it is fine.
pub(super) fn meta_entry_problem(key: &str, value: &str) -> Option<String> {
    if NUMERIC_META_KEYS.contains(&key) {
        match value.parse::<f64>() {
            Ok(v) if v.is_finite() => None,
            _ => Some(format!("metadata {key} {value:?} is not a number")),
        }
    } else {
        None
    }
}

impl Recording {
    /// An empty recording labelled `source`; fill the channels before use.
    pub fn new(source: impl Into<String>) -> Self {
        Self { source: source.into(), ..Self::default() }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// First value stored under `key`.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    /// Replaces the value of `key` in place (keeping its position) or appends it.
    /// Line breaks become spaces and ends are trimmed so the value survives a save.
    pub fn set_meta(&mut self, key: &str, value: impl ToString) {
        let key = sanitize_meta(key);
        let value = sanitize_meta(&value.to_string());
        match self.metadata.iter_mut().find(|(k, _)| *k == key) {
            Some(entry) => entry.1 = value,
            None => self.metadata.push((key, value)),
        }
    }

    /// Removes every entry of `key`, returning the first value.
    pub fn remove_meta(&mut self, key: &str) -> Option<String> {
        let first = self.meta(key).map(str::to_string);
        self.metadata.retain(|(k, _)| k != key);
        first
    }

    fn meta_f64(&self, key: &str) -> Option<f64> {
        self.meta(key)?.trim().parse::<f64>().ok().filter(|v| v.is_finite())
    }

    pub fn car(&self) -> Option<&str> {
        self.meta(META_CAR).filter(|s| !s.is_empty())
    }

    pub fn cone_offset_m(&self) -> Option<f64> {
        self.meta_f64(META_CONE_OFFSET_M)
    }

    pub fn cone_distance_m(&self) -> Option<f64> {
        self.meta_f64(META_CONE_DISTANCE_M)
    }

    pub fn test_speed_kmh(&self) -> Option<f64> {
        self.meta_f64(META_TEST_SPEED_KMH)
    }

    /// True when the run came from the simulator rather than a real car.
    /// The measured longitudinal acceleration (an extra channel of `schema::LONG_ACC_CHANNELS`).
    pub fn long_acc(&self) -> Option<&[f64]> {
        super::schema::LONG_ACC_CHANNELS.iter().find_map(|n| self.extra.iter().find(|(k, _)| k == n).map(|(_, v)| v.as_slice()))
    }

    /// What the recording holds of the driver's torque, in the one sentence every view, plot
    /// note and report uses: None for a torque in Nm.
    pub fn torque_in_words(&self) -> Option<&'static str> {
        match (&self.steer_torque_nm, self.extra.iter().any(|(n, _)| n == RAW_TORQUE)) {
            (Some(_), _) => None,
            (None, true) => Some("torque in raw counts only (its scale to Nm unknown)"),
            (None, false) => Some("no torque channel"),
        }
    }

    pub fn synthetic(&self) -> bool {
        self.meta(META_SYNTHETIC).is_some_and(|v| matches!(v.trim().to_ascii_lowercase().as_str(), "true" | "yes" | "1"))
    }

    /// `(start, end)` in seconds when both window keys are numbers and start < end.
    pub fn metric_window(&self) -> Option<(f64, f64)> {
        let start = self.meta_f64(META_WINDOW_START_S)?;
        let end = self.meta_f64(META_WINDOW_END_S)?;
        (start < end).then_some((start, end))
    }

    /// Every channel with its SI name, time first, in canonical order then extras.
    pub fn channels(&self) -> impl Iterator<Item = (&str, &[f64])> {
        let fixed = [
            Some(("time_s", self.time_s.as_slice())),
            Some(("speed_mps", self.speed_mps.as_slice())),
            Some(("steer_angle_rad", self.steer_angle_rad.as_slice())),
            self.steer_torque_nm.as_deref().map(|v| ("steer_torque_nm", v)),
            self.lat_acc_mps2.as_deref().map(|v| ("lat_acc_mps2", v)),
            self.yaw_rate_radps.as_deref().map(|v| ("yaw_rate_radps", v)),
        ];
        fixed.into_iter().flatten().chain(self.extra.iter().map(|(n, v)| (n.as_str(), v.as_slice())))
    }

    fn label(&self) -> &str {
        if self.source.is_empty() {
            "recording"
        } else {
            &self.source
        }
    }

    /// Checks the invariants every consumer relies on: equal lengths, at least
    /// two samples, finite values, strictly increasing time, and extras and
    /// metadata that can be saved and read back unchanged.
    pub fn validate(&self) -> Result<(), DataError> {
        let fail = |message: String| Err(DataError::in_file(self.label(), message));
        let n = self.len();
        for (name, values) in self.channels().skip(1) {
            if values.len() != n {
                return fail(format!("{name} has {} samples but time_s has {n}", values.len()));
            }
        }
        if n < 2 {
            return fail(format!("{n} {}; a recording needs at least 2", plural(n, "sample", "samples")));
        }
        let raw_torque = self.extra.iter().any(|(k, _)| k == RAW_TORQUE);
        if self.lat_acc_mps2.is_none() && self.yaw_rate_radps.is_none() && self.steer_torque_nm.is_none() && !raw_torque {
            return fail(
                "no lateral acceleration, yaw rate or steering torque: a recording needs at least one response of the car besides speed and steering angle".into(),
            );
        }
        for (name, values) in self.channels() {
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                return fail(format!("sample {} of {name} is {}; values must be finite", i + 1, values[i]));
            }
        }
        for (i, w) in self.time_s.windows(2).enumerate() {
            if w[1] <= w[0] {
                return fail(format!(
                    "sample {}: time {} s is not after the previous sample ({} s); time must strictly increase",
                    i + 2,
                    w[1],
                    w[0]
                ));
            }
        }
        let mut names: std::collections::HashSet<String> = std::collections::HashSet::with_capacity(self.extra.len());
        for (name, _) in &self.extra {
            let lower = name.to_lowercase();
            if name.is_empty() || name.trim() != name || name.chars().any(char::is_control) {
                return fail(format!("extra channel name {name:?} must be non-empty text without surrounding spaces or line breaks"));
            }
            if is_reserved_column(&lower) {
                return fail(format!("extra channel {name:?} uses a reserved column name"));
            }
            if !names.insert(lower) {
                return fail(format!("extra channel {name:?} appears twice"));
            }
        }
        let mut keys: Vec<&str> = Vec::with_capacity(self.metadata.len());
        for (key, value) in &self.metadata {
            if key.is_empty() || key.contains(':') || sanitize_meta(key) != *key {
                return fail(format!("metadata key {key:?} must be non-empty text without ':', surrounding spaces or line breaks"));
            }
            if key == FORMAT_KEY {
                return fail(format!("metadata key {key:?} is reserved for the file format version"));
            }
            if sanitize_meta(value) != *value {
                return fail(format!("metadata {key} value {value:?} has surrounding spaces or line breaks"));
            }
            if keys.contains(&key.as_str()) {
                return fail(format!("metadata key {key:?} appears twice"));
            }
            if let Some(problem) = meta_entry_problem(key, value) {
                return fail(problem);
            }
            keys.push(key);
        }
        if let Some(problem) = window_problem(self.meta(META_WINDOW_START_S), self.meta(META_WINDOW_END_S)) {
            return fail(problem);
        }
        Ok(())
    }
}

/// The metric window needs both ends, start before end; numeric checks come first.
pub(super) fn window_problem(start: Option<&str>, end: Option<&str>) -> Option<String> {
    match (start, end) {
        (None, None) => None,
        (Some(_), None) => Some(format!("{META_WINDOW_START_S} is set but {META_WINDOW_END_S} is missing")),
        (None, Some(_)) => Some(format!("{META_WINDOW_END_S} is set but {META_WINDOW_START_S} is missing")),
        (Some(s), Some(e)) => match (s.parse::<f64>(), e.parse::<f64>()) {
            (Ok(s), Ok(e)) if s >= e => Some(format!("the metric window starts at {s} s but does not end after it ({e} s)")),
            _ => None,
        },
    }
}

pub(super) fn plural(n: usize, one: &'static str, many: &'static str) -> &'static str {
    if n == 1 {
        one
    } else {
        many
    }
}

/// What one file load produced, including everything it had to skip.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadReport {
    pub recording: Recording,
    /// One sentence each; shown to the user next to the loaded run.
    pub warnings: Vec<String>,
    /// Rows that held no sample (blank lines), also described in `warnings`.
    pub skipped_rows: usize,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::schema::{Quantity, Unit};

    fn sample() -> Recording {
        Recording {
            source: "r".into(),
            time_s: vec![0.0, 0.1, 0.2],
            speed_mps: vec![10.0; 3],
            steer_angle_rad: vec![0.0; 3],
            lat_acc_mps2: Some(vec![0.0; 3]),
            ..Recording::default()
        }
    }

    #[test]
    fn metadata_accessors() {
        let mut r = sample();
        r.set_meta("car", "Toyota Avensis");
        r.set_meta("cone_offset_m", 3);
        r.set_meta("test_speed_kmh", "50.5");
        r.set_meta("synthetic", "TRUE");
        r.set_meta("metric_window_start_s", 1.5);
        r.set_meta("metric_window_end_s", 4);
        r.set_meta("car", "Toyota\nCorolla ");
        assert_eq!(r.car(), Some("Toyota Corolla"));
        assert_eq!(r.metadata[0].0, "car", "replacing keeps the position");
        assert_eq!(r.cone_offset_m(), Some(3.0));
        assert_eq!(r.cone_distance_m(), None);
        assert_eq!(r.test_speed_kmh(), Some(50.5));
        assert!(r.synthetic());
        assert_eq!(r.metric_window(), Some((1.5, 4.0)));
        assert_eq!(r.remove_meta("car").as_deref(), Some("Toyota Corolla"));
        assert!(r.car().is_none());
        r.validate().unwrap();
    }

    #[test]
    fn validate_reports_each_invariant() {
        let check = |r: Recording, want: &str| {
            let msg = r.validate().unwrap_err().to_string();
            assert!(msg.starts_with("r: ") && msg.contains(want), "{msg}");
        };
        let mut r = sample();
        r.speed_mps.pop();
        check(r, "speed_mps has 2 samples but time_s has 3");
        let mut r = sample();
        r.steer_torque_nm = Some(vec![0.0, f64::NAN, 0.0]);
        check(r, "sample 2 of steer_torque_nm is NaN");
        let mut r = sample();
        r.time_s[2] = 0.1;
        check(r, "sample 3: time 0.1 s is not after the previous sample (0.1 s)");
        let mut r = sample();
        r.time_s.truncate(1);
        r.speed_mps.truncate(1);
        r.steer_angle_rad.truncate(1);
        r.lat_acc_mps2.as_mut().unwrap().truncate(1);
        check(r, "1 sample; a recording needs at least 2");
        let mut r = sample();
        r.extra.push(("speed_kmh".into(), vec![0.0; 3]));
        check(r, "reserved column name");
        let mut r = sample();
        r.metadata.push(("cone_offset_m".into(), "three".into()));
        check(r, "metadata cone_offset_m \"three\" is not a number");
        let mut r = sample();
        r.set_meta("metric_window_start_s", 2);
        check(r, "metric_window_end_s is missing");
    }

    #[test]
    fn units_parse_loosely_and_convert_to_si() {
        assert_eq!(Unit::parse(Quantity::Speed, " KM/H "), Some(Unit::KilometrePerHour));
        assert_eq!(Unit::parse(Quantity::SteerTorque, "N m"), Some(Unit::NewtonMetre));
        assert_eq!(Unit::parse(Quantity::LatAcc, "m/s²"), Some(Unit::MetrePerSecondSquared));
        assert_eq!(Unit::parse(Quantity::YawRate, "°/s"), Some(Unit::DegreePerSecond));
        assert_eq!(Unit::parse(Quantity::Speed, "deg"), None);
        assert_eq!(Unit::MilePerHour.to_si(100.0), 44.704);
        assert_eq!(Unit::StandardGravity.to_si(1.0), 9.81);
        assert_eq!(Unit::Millisecond.to_si(1500.0), 1.5);
        assert!(Quantity::Speed.accepted_units().starts_with("km/h (kph, kmh), m/s (mps), mph"));
    }
}
