//! The column-mapping model for logger CSVs ([`ColumnMapping`]: one column per channel, with unit
//! and sign), the name-based guess the mapping dialog starts from, and the reader that applies a
//! mapping. The AiM Race Studio layout the guess knows best:
//!
//! AiM Race Studio CSV layout (RS2 writes "AIM CSV File", RS3 "AiM CSV File";
//! every cell is usually quoted; European exports use `;` and a decimal comma):
//!
//! ```text
//! "Format","AiM CSV File"
//! "Session","Lane change"          <- key/value rows: Venue/Session, Vehicle,
//! "Vehicle","Toyota Avensis"          Racer, Championship, Comment, Date, Time
//! "Sample Rate","20"                  (of day!), Sample Rate, Duration, Segment,
//! "Beacon Markers","10","19.5"        Beacon Markers, Segment Times
//!                                  <- blank line ends the block
//! "Time","GPS Speed","Steering Angle","LateralAcc"
//! "s","km/h","deg","g"             <- units row
//!                                  <- optional blank line
//! "0.000","49.80","0.4","0.002"
//! ```

use std::path::Path;

use super::csv_format::rows::{read_rows, ChannelPlan, TablePlan};
use super::csv_text::{is_blank, line_text, split_fields, split_lines};
use super::layout::{aim_block, aim_delimiter, aim_metadata, normalize_name, unit_in_name, FileLayout, LayoutKind};
use super::recording::{sanitize_meta, DataError, LoadReport};
use super::schema::{is_reserved_column, Quantity, Unit};

/// One log column feeding a recording channel.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ChannelMap {
    /// Header name as in the file (matched trimmed, then case-insensitively).
    pub column: String,
    /// Unit text such as "km/h"; empty means "take it from the units row".
    #[serde(default)]
    pub unit: String,
    /// Flips the sign, for logs whose steering angle (or lateral acceleration,
    /// yaw rate) is positive to the right.
    #[serde(default)]
    pub invert: bool,
}

impl ChannelMap {
    pub fn new(column: impl Into<String>, unit: impl Into<String>) -> Self {
        Self { column: column.into(), unit: unit.into(), invert: false }
    }

    /// The same channel with its sign flipped.
    pub fn inverted(mut self) -> Self {
        self.invert = !self.invert;
        self
    }
}

fn default_delimiter() -> u8 {
    b','
}

/// How to read a CSV the canonical reader does not understand.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ColumnMapping {
    pub time: ChannelMap,
    pub speed: ChannelMap,
    pub steer_angle: ChannelMap,
    /// None for a log without a lateral accelerometer (MODEL.md §15.7).
    #[serde(default)]
    pub lat_acc: Option<ChannelMap>,
    #[serde(default)]
    pub steer_torque: Option<ChannelMap>,
    #[serde(default)]
    pub yaw_rate: Option<ChannelMap>,
    /// `b','` by default; `b';'` and `b'\t'` are common too.
    #[serde(default = "default_delimiter")]
    pub delimiter: u8,
    /// 1-based line of the channel-name row.
    pub header_line: usize,
    /// 1-based line of the units row, if the file has one.
    #[serde(default)]
    pub units_line: Option<usize>,
    /// 1-based line of the first sample; every later line is data.
    pub first_data_line: usize,
}

impl ColumnMapping {
    /// Takes delimiter and line numbers from a sniffed layout.
    pub fn with_layout(mut self, layout: &FileLayout) -> Self {
        self.delimiter = layout.delimiter;
        self.header_line = layout.header_line;
        self.units_line = layout.units_line;
        self.first_data_line = layout.first_data_line;
        self
    }

    fn roles(&self) -> [(Quantity, Option<&ChannelMap>); 6] {
        [
            (Quantity::Time, Some(&self.time)),
            (Quantity::Speed, Some(&self.speed)),
            (Quantity::SteerAngle, Some(&self.steer_angle)),
            (Quantity::LatAcc, self.lat_acc.as_ref()),
            (Quantity::SteerTorque, self.steer_torque.as_ref()),
            (Quantity::YawRate, self.yaw_rate.as_ref()),
        ]
    }
}

/// Channel names each role accepts, best first (normalised; see `normalize_name`).
/// The IMU "LateralAcc" beats "GPS LatAcc" because GPS-derived acceleration
/// lags and is smoothed.
const ROLE_NAMES: [(Quantity, &[&str]); 6] = [
    (Quantity::Time, &["time"]),
    (Quantity::Speed, &["gpsspeed", "speed", "vehiclespeed", "vehspeed"]),
    (Quantity::SteerAngle, &["steeringangle", "steerangle", "steeringwheelangle", "steering"]),
    (Quantity::LatAcc, &["lateralacc", "lateralacceleration", "gpslatacc", "latacc", "acclat"]),
    (Quantity::SteerTorque, &["steeringtorque", "steertorque"]),
    (Quantity::YawRate, &["yawrate"]),
];

/// Guesses a mapping from AiM-style channel names and their units row; the
/// required role that could not be matched otherwise.
pub(super) fn guess_roles(channels: &[String], units: &[String]) -> Result<ColumnMapping, Quantity> {
    let norm: Vec<String> = channels.iter().map(|c| normalize_name(c)).collect();
    let mut used = vec![false; channels.len()];
    let mut pick = |quantity: Quantity| {
        let names = ROLE_NAMES.iter().find(|(q, _)| *q == quantity).map_or(&[][..], |(_, n)| *n);
        let i = names.iter().find_map(|want| (0..norm.len()).find(|&i| !used[i] && norm[i] == *want))?;
        used[i] = true;
        let mut unit = units.get(i).map_or("", |u| u.trim()).to_string();
        if unit.is_empty() {
            unit = unit_in_name(&channels[i]).unwrap_or("").to_string();
        }
        // AiM always logs time in seconds, even when the units row is missing.
        if unit.is_empty() && quantity == Quantity::Time {
            unit = "s".into();
        }
        Some(ChannelMap::new(channels[i].trim(), unit))
    };
    let time = pick(Quantity::Time).ok_or(Quantity::Time)?;
    let speed = pick(Quantity::Speed).ok_or(Quantity::Speed)?;
    let steer_angle = pick(Quantity::SteerAngle).ok_or(Quantity::SteerAngle)?;
    let lat_acc = pick(Quantity::LatAcc);
    let steer_torque = pick(Quantity::SteerTorque);
    let yaw_rate = pick(Quantity::YawRate);
    if lat_acc.is_none() && steer_torque.is_none() && yaw_rate.is_none() {
        return Err(Quantity::LatAcc);
    }
    Ok(ColumnMapping {
        time,
        speed,
        steer_angle,
        lat_acc,
        steer_torque,
        yaw_rate,
        delimiter: b',',
        header_line: 0,
        units_line: None,
        first_data_line: 0,
    })
}

/// Guesses a mapping from common AiM channel names (Time; GPS Speed / Speed /
/// Vehicle Speed; Steering Angle / Steer Angle; Lateral Acc / GPS LatAcc /
/// LatAcc / Acc Lat; Steering Torque / Steer Torque; Yaw Rate) with units from
/// `units`. Line numbers are left 0 and the delimiter `,`: complete them with
/// [`ColumnMapping::with_layout`], or use [`guess_mapping`].
pub fn aim_default_mapping(channels: &[String], units: &[String]) -> Option<ColumnMapping> {
    guess_roles(channels, units).ok()
}

/// A ready-to-use mapping proposal for an AiM or generic layout.
pub fn guess_mapping(layout: &FileLayout) -> Option<ColumnMapping> {
    match layout.kind {
        LayoutKind::Canonical => None,
        LayoutKind::Aim | LayoutKind::Generic => aim_default_mapping(&layout.columns, &layout.units).map(|m| m.with_layout(layout)),
    }
}

/// "Time, GPS Speed, …" for messages, capped so one sentence stays readable.
pub(super) fn column_list(columns: &[String]) -> String {
    const SHOWN: usize = 12;
    let mut out = columns.iter().take(SHOWN).map(|c| if c.is_empty() { "(unnamed)" } else { c.as_str() }).collect::<Vec<_>>().join(", ");
    if columns.len() > SHOWN {
        out.push_str(&format!(" and {} more", columns.len() - SHOWN));
    }
    out
}

/// Header index of `wanted`: exact (trimmed) match first, then case-insensitive.
fn find_column(header: &[String], wanted: &str) -> Result<usize, String> {
    let wanted = wanted.trim();
    let exact: Vec<usize> = (0..header.len()).filter(|&i| header[i] == wanted).collect();
    let found =
        if exact.is_empty() { (0..header.len()).filter(|&i| header[i].to_lowercase() == wanted.to_lowercase()).collect() } else { exact };
    match found.as_slice() {
        [i] => Ok(*i),
        [] => Err(format!("column {wanted:?} is not in the header")),
        many => Err(format!(
            "column {wanted:?} appears {} times in the header (columns {}), so the mapping is ambiguous",
            many.len(),
            many.iter().map(|i| (i + 1).to_string()).collect::<Vec<_>>().join(", ")
        )),
    }
}

struct UnitSource<'a> {
    file: &'a str,
    header: &'a [String],
    units_row: &'a [String],
    units_line: Option<usize>,
}

fn resolve_unit(
    src: &UnitSource,
    quantity: Quantity,
    map: &ChannelMap,
    index: usize,
    warnings: &mut Vec<String>,
) -> Result<Unit, DataError> {
    let label = quantity.label();
    let accepted = quantity.accepted_units();
    let name = &src.header[index];
    let row_unit = src.units_row.get(index).map(|u| u.trim()).filter(|u| !u.is_empty());
    let mapped = map.unit.trim();
    if !mapped.is_empty() {
        let unit = Unit::parse(quantity, mapped).ok_or_else(|| {
            DataError::in_file(
                src.file,
                format!("unknown {label} unit {mapped:?} in the mapping for column {name:?}; accepted: {accepted}"),
            )
        })?;
        if let (Some(row), Some(line)) = (row_unit, src.units_line) {
            if Unit::parse(quantity, row).is_some_and(|r| r != unit) {
                warnings.push(format!(
                    "column {} ({name}): the mapping says {} but the units row on line {line} says {row}; using {}",
                    index + 1,
                    unit.symbol(),
                    unit.symbol()
                ));
            }
        }
        return Ok(unit);
    }
    match (row_unit, src.units_line) {
        (Some(row), Some(line)) => Unit::parse(quantity, row).ok_or_else(|| {
            DataError::at_cell(src.file, line, index + 1, name, format!("unknown {label} unit {row:?}; accepted: {accepted}"))
        }),
        _ => Err(DataError::in_file(
            src.file,
            format!("no unit for the {label} column {name:?}; give one in the mapping (accepted: {accepted})"),
        )),
    }
}

/// Checks the mapping's delimiter and line numbers against a file of `n` lines.
fn check_mapping_lines(mapping: &ColumnMapping, n: usize, file: &str) -> Result<char, DataError> {
    let d = mapping.delimiter;
    if !d.is_ascii() || matches!(d, b'"' | b'\n' | b'\r') || d.is_ascii_alphanumeric() {
        return Err(DataError::in_file(file, format!("the mapping's delimiter {:?} cannot separate fields", d as char)));
    }
    let h = mapping.header_line;
    let f = mapping.first_data_line;
    let fail = |m: String| Err(DataError::in_file(file, m));
    if h == 0 {
        return fail("the mapping's header line must be 1 or more".into());
    }
    if h > n {
        return fail(format!("the mapping's header line {h} is past the end of the file ({n} lines)"));
    }
    if f <= h {
        return fail(format!("the mapping's first data line {f} must come after its header line {h}"));
    }
    if let Some(u) = mapping.units_line {
        if u == 0 || u > n || u == h || u >= f {
            return fail(format!(
                "the mapping's units line {u} must be in the file ({n} lines), not the header line, and before the first data line {f}"
            ));
        }
    }
    Ok(d as char)
}

/// Reads any delimited log through `mapping`. Unmapped numeric columns become
/// extras; unmapped columns with text or gaps are dropped with one warning.
/// If the file is an AiM export its header block becomes `aim_*` metadata.
pub fn read_mapped(bytes: &[u8], source: &str, mapping: &ColumnMapping) -> Result<LoadReport, DataError> {
    let lines = split_lines(bytes);
    if lines.iter().all(|l| is_blank(l)) {
        return Err(DataError::in_file(source, "the file is empty"));
    }
    let delimiter = check_mapping_lines(mapping, lines.len(), source)?;
    let split = |line: usize| -> Result<Vec<String>, DataError> {
        split_fields(line_text(source, line, lines[line - 1])?, delimiter).map_err(|m| DataError::at_line(source, line, m))
    };
    let header = split(mapping.header_line)?;
    let units_row = match mapping.units_line {
        Some(u) => split(u)?,
        None => Vec::new(),
    };
    let src = UnitSource { file: source, header: &header, units_row: &units_row, units_line: mapping.units_line };

    let mut warnings = Vec::new();
    let mut channels: Vec<ChannelPlan> = Vec::new();
    for (quantity, map) in mapping.roles() {
        let Some(map) = map else { continue };
        if map.column.trim().is_empty() {
            return Err(DataError::in_file(source, format!("the mapping names no column for {}", quantity.label())));
        }
        let index = find_column(&header, &map.column).map_err(|why| {
            DataError::at_line(
                source,
                mapping.header_line,
                format!("{why} (mapped as {}; columns: {})", quantity.label(), column_list(&header)),
            )
        })?;
        if let Some(other) = channels.iter().find(|c| c.index == index) {
            return Err(DataError::in_file(
                source,
                format!(
                    "the mapping uses column {} ({}) for both {} and {}",
                    index + 1,
                    header[index],
                    other.quantity.label(),
                    quantity.label()
                ),
            ));
        }
        let unit = resolve_unit(&src, quantity, map, index, &mut warnings)?;
        channels.push(ChannelPlan { index, quantity, unit, invert: map.invert });
    }

    // Extras keep their log names, made unique and clear of canonical column
    // names so the recording saves and reloads unchanged.
    let mut taken: Vec<String> = Vec::new();
    let mut extras = Vec::new();
    for (index, raw) in header.iter().enumerate() {
        if channels.iter().any(|c| c.index == index) {
            continue;
        }
        let base = match sanitize_meta(raw) {
            b if b.is_empty() => format!("column {}", index + 1),
            b => b,
        };
        let mut name = base.clone();
        let mut n = 1;
        while taken.contains(&name.to_lowercase()) || is_reserved_column(&name.to_lowercase()) {
            n += 1;
            name = format!("{base} ({n})");
        }
        if name != *raw {
            warnings.push(format!("column {} ({raw}) is stored as {name:?}", index + 1));
        }
        taken.push(name.to_lowercase());
        extras.push((index, name));
    }

    let plan = TablePlan { file: source, header, delimiter, decimal_comma: delimiter != ',', channels, extras, strict_extras: false };
    let mut report = read_rows(&lines, mapping.first_data_line - 1, &plan)?;
    if let Some(first) = lines.iter().position(|l| !is_blank(l)) {
        let is_aim = std::str::from_utf8(lines[first]).ok().and_then(aim_delimiter) == Some(delimiter);
        if is_aim {
            match aim_block(&lines, first, delimiter, source) {
                Ok((raw, _)) => report.recording.metadata = aim_metadata(&raw),
                Err(e) => warnings.push(format!("ignored the AiM header block: {e}")),
            }
        }
    }
    warnings.append(&mut report.warnings);
    report.warnings = warnings;
    report.recording.validate()?;
    Ok(report)
}

/// Reads a file through `mapping`.
pub fn read_mapped_file(path: &Path, mapping: &ColumnMapping) -> Result<LoadReport, DataError> {
    let source = path.display().to_string();
    let bytes = super::bounded::read_bounded(path, super::bounded::MAX_RECORDING_BYTES, "a recording")
        .map_err(|e| DataError::io(&source, "read", e))?;
    read_mapped(&bytes, &source, mapping)
}
