//! Importers for data-logger exports: AiM Race Studio CSV and any other CSV
//! through a user-supplied [`ColumnMapping`], plus layout sniffing so the GUI
//! can propose a mapping and remember it per file layout ([`layout_key`]).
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

use super::csv_format::{
    canonical_column, is_blank, is_reserved_column, line_text, parse_canonical, parse_number, read_meta_block, read_rows, split_fields,
    split_lines, ChannelPlan, TablePlan,
};
use super::recording::{sanitize_meta, DataError, LoadReport, Quantity, Unit, META_CAR};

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
    pub lat_acc: ChannelMap,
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
            (Quantity::LatAcc, Some(&self.lat_acc)),
            (Quantity::SteerTorque, self.steer_torque.as_ref()),
            (Quantity::YawRate, self.yaw_rate.as_ref()),
        ]
    }
}

/// Which reader a file needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum LayoutKind {
    /// SteerTune's own format; no mapping needed.
    Canonical,
    /// AiM Race Studio CSV export; a mapping can usually be guessed.
    Aim,
    /// Some other table of numbers; needs a mapping.
    Generic,
}

/// What [`sniff_layout`] found: enough to propose a mapping.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FileLayout {
    pub kind: LayoutKind,
    pub header_line: usize,
    pub units_line: Option<usize>,
    pub first_data_line: usize,
    pub delimiter: u8,
    pub columns: Vec<String>,
    /// One per column ("" where unknown): the units row, or for generic files
    /// without one a unit written in the name ("Speed [km/h]").
    pub units: Vec<String>,
    /// Canonical `# key: value` pairs or the raw AiM header block.
    pub metadata: Vec<(String, String)>,
}

impl FileLayout {
    /// See [`layout_key`].
    pub fn key(&self) -> String {
        layout_key(&self.columns)
    }
}

/// Stable key for remembering a mapping per file layout: trimmed, lower-cased
/// column names joined by `|`.
pub fn layout_key(columns: &[String]) -> String {
    columns.iter().map(|c| c.trim().to_lowercase()).collect::<Vec<_>>().join("|")
}

/// Delimiters tried when sniffing, in order of preference.
const DELIMITERS: [char; 3] = [',', ';', '\t'];

/// Lines scanned to find a generic table; a preamble longer than this is unusual.
const SNIFF_LINES: usize = 2000;

/// Works out which reader `bytes` needs and where its header, units and data are.
pub fn sniff_layout(bytes: &[u8], source: &str) -> Result<FileLayout, DataError> {
    let lines = split_lines(bytes);
    let Some(first) = lines.iter().position(|l| !is_blank(l)) else {
        return Err(DataError::in_file(source, "the file is empty"));
    };
    let text = line_text(source, first + 1, lines[first])?;
    let canonical_header = || split_fields(text, ',').is_ok_and(|f| f.iter().any(|n| n.eq_ignore_ascii_case("time_s")));
    if text.trim_start().starts_with('#') || canonical_header() {
        if let Some(layout) = sniff_canonical(&lines, source)? {
            return Ok(layout);
        }
    }
    if let Some(delimiter) = aim_delimiter(text) {
        return sniff_aim(&lines, first, delimiter, source);
    }
    sniff_generic(&lines, source)
}

/// The canonical layout, or `None` for a file that merely starts with `#`
/// comments (many loggers write those) and has neither the format line nor
/// a `time_s` column.
fn sniff_canonical(lines: &[&[u8]], source: &str) -> Result<Option<FileLayout>, DataError> {
    let block = read_meta_block(lines, source)?;
    let Some(h) = block.header_index else {
        return Err(DataError::in_file(source, "no column header row after the metadata lines"));
    };
    let columns = split_fields(line_text(source, h + 1, lines[h])?, ',').map_err(|m| DataError::at_line(source, h + 1, m))?;
    if !block.has_marker && !columns.iter().any(|c| c.eq_ignore_ascii_case("time_s")) {
        return Ok(None);
    }
    let units = columns.iter().map(|c| canonical_column(c).map_or("", |(_, u)| u.symbol()).to_string()).collect();
    Ok(Some(FileLayout {
        kind: LayoutKind::Canonical,
        header_line: h + 1,
        units_line: None,
        first_data_line: h + 2,
        delimiter: b',',
        columns,
        units,
        metadata: block.entries.into_iter().map(|(k, v, _)| (k, v)).collect(),
    }))
}

/// The delimiter with which `text` reads as the AiM `"Format","AiM CSV File"` row.
fn aim_delimiter(text: &str) -> Option<char> {
    DELIMITERS.into_iter().find(|&d| {
        split_fields(text, d)
            .is_ok_and(|f| f.len() >= 2 && f[0].eq_ignore_ascii_case("format") && f[1].eq_ignore_ascii_case("aim csv file"))
    })
}

/// The AiM key/value block starting at `first`, and the index just after it.
fn aim_block(lines: &[&[u8]], first: usize, delimiter: char, source: &str) -> Result<(Vec<(String, String)>, usize), DataError> {
    let mut entries = Vec::new();
    let mut i = first;
    while i < lines.len() && !is_blank(lines[i]) {
        let text = line_text(source, i + 1, lines[i])?;
        let fields = split_fields(text, delimiter).map_err(|m| DataError::at_line(source, i + 1, m))?;
        // Some exporters omit the blank line; the block also has a "Time"
        // (time of day) row, but only the channel row has more than one value.
        if i > first && fields.len() > 2 && fields[0].eq_ignore_ascii_case("time") {
            break;
        }
        let value = fields[1..].iter().filter(|v| !v.is_empty()).cloned().collect::<Vec<_>>().join(", ");
        entries.push((fields[0].clone(), value));
        i += 1;
    }
    Ok((entries, i))
}

fn sniff_aim(lines: &[&[u8]], first: usize, delimiter: char, source: &str) -> Result<FileLayout, DataError> {
    let (metadata, mut i) = aim_block(lines, first, delimiter, source)?;
    while i < lines.len() && is_blank(lines[i]) {
        i += 1;
    }
    if i >= lines.len() {
        return Err(DataError::in_file(source, "the AiM export has no channel-name row after its header block"));
    }
    let header = i;
    let columns =
        split_fields(line_text(source, header + 1, lines[header])?, delimiter).map_err(|m| DataError::at_line(source, header + 1, m))?;
    let decimal_comma = delimiter != ',';
    let mut next = header + 1;
    let mut units_line = None;
    let mut units = Vec::new();
    // The units row is the next row unless it already holds numbers; problems
    // in it (bad UTF-8) are left for the reader, which names the line.
    if let Some(fields) =
        lines.get(next).filter(|l| !is_blank(l)).and_then(|l| std::str::from_utf8(l).ok()).and_then(|t| split_fields(t, delimiter).ok())
    {
        if fields.first().is_some_and(|f| parse_number(f, decimal_comma).is_err()) {
            units = fields;
            units_line = Some(next + 1);
            next += 1;
        }
    }
    while next < lines.len() && is_blank(lines[next]) {
        next += 1;
    }
    units.resize(columns.len(), String::new());
    Ok(FileLayout {
        kind: LayoutKind::Aim,
        header_line: header + 1,
        units_line,
        first_data_line: next + 1,
        delimiter: delimiter as u8,
        columns,
        units,
        metadata,
    })
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum LineKind {
    Blank,
    /// Starts with a number and is mostly numbers.
    Data(usize),
    Text(usize),
    Unreadable,
}

fn classify(line: &[u8], delimiter: char) -> LineKind {
    if is_blank(line) {
        return LineKind::Blank;
    }
    let Some(fields) = std::str::from_utf8(line).ok().and_then(|t| split_fields(t, delimiter).ok()) else {
        return LineKind::Unreadable;
    };
    // Data rows start with a number (the time) and are mostly numbers; a
    // text column such as a comment must not hide the table.
    let numbers = fields.iter().filter(|f| parse_number(f, delimiter != ',').is_ok()).count();
    let first_is_number = fields.first().is_some_and(|f| parse_number(f, delimiter != ',').is_ok());
    if fields.len() >= 2 && first_is_number && numbers * 2 >= fields.len() {
        LineKind::Data(fields.len())
    } else {
        LineKind::Text(fields.len())
    }
}

/// Finds a header row (optionally followed by a units row) above the first
/// pair of data rows with the same field count; the widest table wins
/// across delimiters.
fn sniff_generic(lines: &[&[u8]], source: &str) -> Result<FileLayout, DataError> {
    let scan = &lines[..lines.len().min(SNIFF_LINES)];
    let mut best: Option<(usize, char, usize, Option<usize>, usize)> = None;
    for delimiter in DELIMITERS {
        let kinds: Vec<LineKind> = scan.iter().map(|l| classify(l, delimiter)).collect();
        let prev_non_blank = |i: usize| (0..i).rev().find(|&j| kinds[j] != LineKind::Blank);
        let next_non_blank = |i: usize| (i + 1..kinds.len()).find(|&j| kinds[j] != LineKind::Blank);
        let found = (0..kinds.len()).find_map(|i| {
            let LineKind::Data(n) = kinds[i] else {
                return None;
            };
            if next_non_blank(i).is_some_and(|j| kinds[j] != LineKind::Data(n)) {
                return None;
            }
            let j = prev_non_blank(i).filter(|&j| kinds[j] == LineKind::Text(n))?;
            match prev_non_blank(j).filter(|&k| kinds[k] == LineKind::Text(n)) {
                Some(k) => Some((n, k, Some(j), i)),
                None => Some((n, j, None, i)),
            }
        });
        if let Some((n, header, units, data)) = found {
            if best.is_none_or(|b| n > b.0) {
                best = Some((n, delimiter, header, units, data));
            }
        }
    }
    let Some((_, delimiter, header, units_index, data)) = best else {
        return Err(DataError::in_file(source, "no table found; expected a row of column names followed by rows of numbers"));
    };
    // Sniffing checked these lines are UTF-8 and split cleanly.
    let split = |i: usize| std::str::from_utf8(lines[i]).ok().and_then(|t| split_fields(t, delimiter).ok()).unwrap_or_default();
    let columns = split(header);
    let units = match units_index {
        Some(u) => split(u),
        None => columns.iter().map(|c| unit_in_name(c).unwrap_or("").to_string()).collect(),
    };
    Ok(FileLayout {
        kind: LayoutKind::Generic,
        header_line: header + 1,
        units_line: units_index.map(|u| u + 1),
        first_data_line: data + 1,
        delimiter: delimiter as u8,
        columns,
        units,
        metadata: Vec::new(),
    })
}

/// "Speed [km/h]" or "Speed (km/h)" -> ("Speed", "km/h").
fn split_unit(name: &str) -> Option<(&str, &str)> {
    let name = name.trim_end();
    let (open, close) = if name.ends_with(']') { ('[', ']') } else { ('(', ')') };
    let inner = name.strip_suffix(close)?;
    let start = inner.rfind(open)?;
    Some((inner[..start].trim_end(), inner[start + open.len_utf8()..].trim()))
}

fn unit_in_name(name: &str) -> Option<&str> {
    split_unit(name).map(|(_, unit)| unit)
}

/// Lower-case alphanumerics of a channel name without a trailing unit, so
/// "GPS Speed", "GPS_Speed" and "gps speed [km/h]" compare equal.
fn normalize_name(name: &str) -> String {
    let base = split_unit(name).map_or(name, |(base, _)| base);
    base.chars().filter(|c| c.is_alphanumeric()).flat_map(char::to_lowercase).collect()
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
fn guess_roles(channels: &[String], units: &[String]) -> Result<ColumnMapping, Quantity> {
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
    let lat_acc = pick(Quantity::LatAcc).ok_or(Quantity::LatAcc)?;
    let steer_torque = pick(Quantity::SteerTorque);
    let yaw_rate = pick(Quantity::YawRate);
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
fn column_list(columns: &[String]) -> String {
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

/// AiM header rows as metadata: `car` from Vehicle, then every row as
/// `aim_<snake_case key>` in file order (repeated keys get `_2`, `_3`).
pub(super) fn aim_metadata(raw: &[(String, String)]) -> Vec<(String, String)> {
    let mut out: Vec<(String, String)> = Vec::new();
    if let Some((_, vehicle)) = raw.iter().find(|(k, _)| k.eq_ignore_ascii_case("vehicle")) {
        let vehicle = sanitize_meta(vehicle);
        if !vehicle.is_empty() {
            out.push((META_CAR.into(), vehicle));
        }
    }
    for (key, value) in raw {
        let mut snake = String::new();
        for c in key.chars().flat_map(char::to_lowercase) {
            if c.is_alphanumeric() {
                snake.push(c);
            } else if !snake.is_empty() && !snake.ends_with('_') {
                snake.push('_');
            }
        }
        let snake = snake.trim_end_matches('_');
        let base = format!("aim_{}", if snake.is_empty() { "field" } else { snake });
        let mut name = base.clone();
        let mut n = 1;
        while out.iter().any(|(k, _)| *k == name) {
            n += 1;
            name = format!("{base}_{n}");
        }
        out.push((name, sanitize_meta(value)));
    }
    out
}

/// Reads a file through `mapping`.
pub fn read_mapped_file(path: &Path, mapping: &ColumnMapping) -> Result<LoadReport, DataError> {
    let source = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| DataError::io(&source, "read", e))?;
    read_mapped(&bytes, &source, mapping)
}

/// Reads an AiM Race Studio CSV export, guessing the mapping unless one is given.
pub fn read_aim(bytes: &[u8], source: &str, mapping: Option<&ColumnMapping>) -> Result<LoadReport, DataError> {
    let layout = sniff_layout(bytes, source)?;
    if layout.kind != LayoutKind::Aim {
        return Err(DataError::in_file(source, "not an AiM CSV export: it does not start with \"Format\",\"AiM CSV File\""));
    }
    let mapping = match mapping {
        Some(m) => m.clone(),
        None => guess_roles(&layout.columns, &layout.units).map(|m| m.with_layout(&layout)).map_err(|missing| {
            DataError::in_file(
                source,
                format!(
                    "the AiM export has no recognisable {} channel (channels: {}); choose the columns with a column mapping",
                    missing.label(),
                    column_list(&layout.columns)
                ),
            )
        })?,
    };
    read_mapped(bytes, source, &mapping)
}

/// Loads a recording from disk: canonical files and AiM exports directly;
/// anything else is refused with a request for a column mapping.
pub fn read_recording(path: &Path) -> Result<LoadReport, DataError> {
    let source = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| DataError::io(&source, "read", e))?;
    let layout = sniff_layout(&bytes, &source)?;
    match layout.kind {
        LayoutKind::Canonical => parse_canonical(&bytes, &source),
        LayoutKind::Aim => read_aim(&bytes, &source, None),
        LayoutKind::Generic => Err(DataError::in_file(
            &source,
            format!(
                "not a SteerTune recording or an AiM export; map its time, speed, steering angle and lateral acceleration columns with a column mapping (columns on line {}: {})",
                layout.header_line,
                column_list(&layout.columns)
            ),
        )),
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Shaped like a Race Studio 3 export: quoted cells, metadata block, blank
    /// line, channel and units rows, blank line, samples.
    pub(crate) const AIM: &str = "\"Format\",\"AiM CSV File\"\r
\"Session\",\"Lane change\"\r
\"Vehicle\",\"Toyota Avensis\"\r
\"Racer\",\"Test Driver\"\r
\"Championship\",\"\"\r
\"Comment\",\"ISO 3888-2, 50 km/h\"\r
\"Date\",\"Saturday, April 18, 2026\"\r
\"Time\",\"1:48 PM\"\r
\"Sample Rate\",\"20\"\r
\"Duration\",\"0.15\"\r
\"Segment\",\"Session\"\r
\"Beacon Markers\",\"0.15\"\r
\"Segment Times\",\"0:00.150\"\r
\r
\"Time\",\"GPS Speed\",\"GPS Nsat\",\"GPS LatAcc\",\"Steering Angle\",\"LateralAcc\",\"YawRate\",\"Lap Number\"\r
\"s\",\"km/h\",\"#\",\"g\",\"deg\",\"g\",\"deg/s\",\"\"\r
\r
\"0.000\",\"49.80\",\"12\",\"0.01\",\"0.4\",\"0.002\",\"0.1\",\"\"\r
\"0.050\",\"49.85\",\"12\",\"0.02\",\"1.5\",\"0.010\",\"0.6\",\"\"\r
\"0.100\",\"49.90\",\"11\",\"0.04\",\"3.0\",\"0.031\",\"1.4\",\"\"\r
\"0.150\",\"49.92\",\"11\",\"0.06\",\"4.1\",\"0.058\",\"2.3\",\"\"\r
";

    const DEG: f64 = PI / 180.0;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn sniffs_the_aim_layout() {
        let l = sniff_layout(AIM.as_bytes(), "aim.csv").unwrap();
        assert_eq!(l.kind, LayoutKind::Aim);
        assert_eq!((l.header_line, l.units_line, l.first_data_line, l.delimiter), (15, Some(16), 18, b','));
        assert_eq!(l.columns[4], "Steering Angle");
        assert_eq!(l.units[4], "deg");
        assert_eq!(l.metadata[2], ("Vehicle".to_string(), "Toyota Avensis".to_string()));
        assert_eq!(l.key(), "time|gps speed|gps nsat|gps latacc|steering angle|lateralacc|yawrate|lap number");
    }

    #[test]
    fn reads_an_aim_export() {
        let r = read_aim(AIM.as_bytes(), "aim.csv", None).unwrap();
        let rec = &r.recording;
        assert_eq!(rec.time_s, [0.0, 0.05, 0.1, 0.15]);
        assert_eq!(rec.speed_mps[0], 49.8 / 3.6);
        assert_eq!(rec.steer_angle_rad[1], 1.5 * DEG);
        assert_eq!(rec.lat_acc_mps2[2], 0.031 * 9.81, "IMU LateralAcc preferred over GPS LatAcc");
        assert_eq!(rec.yaw_rate_radps.as_ref().unwrap()[3], 2.3 * DEG);
        assert_eq!(rec.steer_torque_nm, None);
        let extra: Vec<&str> = rec.extra.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(extra, ["GPS Nsat", "GPS LatAcc"]);
        assert_eq!(rec.car(), Some("Toyota Avensis"));
        assert_eq!(rec.meta("aim_sample_rate"), Some("20"));
        assert_eq!(rec.meta("aim_comment"), Some("ISO 3888-2, 50 km/h"));
        assert_eq!(rec.meta("aim_championship"), Some(""));
        assert_eq!(rec.meta("aim_time"), Some("1:48 PM"));
        assert_eq!(
            r.warnings,
            ["ignored non-numeric column: column 8 (Lap Number) at line 18: the cell is empty; every sample needs a number"]
        );
        assert_eq!(r.skipped_rows, 0);
        // Survives a save and reload as a canonical file.
        let text = super::super::csv_format::recording_to_csv_string(rec);
        let back = parse_canonical(text.as_bytes(), "aim.csv").unwrap().recording;
        super::super::csv_format::tests::assert_close(rec, &back);
    }

    #[test]
    fn reads_a_european_aim_export_without_blank_lines() {
        let text = "\"Format\";\"AIM CSV File\"\n\"Venue\";\"Test\"\n\"Vehicle\";\"\"\n\"Time\";\"10:03\"\n\
\"Time\";\"Speed\";\"SteerAngle\";\"Acc Lat\";\"Steer Torque\"\n\"sec\";\"mph\";\"rad\";\"m/s^2\";\"Nm\"\n\
\"0,0\";\"10,5\";\"0,1\";\"1,0\";\"2,5\"\n\"0,5\";\"11\";\"0,2\";\"2,0\";\"3\"\n\n";
        let l = sniff_layout(text.as_bytes(), "eu.csv").unwrap();
        assert_eq!((l.kind, l.header_line, l.units_line, l.first_data_line, l.delimiter), (LayoutKind::Aim, 5, Some(6), 7, b';'));
        let r = read_aim(text.as_bytes(), "eu.csv", None).unwrap();
        let rec = &r.recording;
        assert_eq!(rec.time_s, [0.0, 0.5]);
        assert_eq!(rec.speed_mps, [10.5 * 0.44704, 11.0 * 0.44704]);
        assert_eq!(rec.steer_angle_rad, [0.1, 0.2]);
        assert_eq!(rec.steer_torque_nm.as_deref(), Some(&[2.5, 3.0][..]));
        assert_eq!(rec.car(), None, "an empty Vehicle sets no car");
        assert_eq!(rec.meta("aim_venue"), Some("Test"));
        assert_eq!(r.skipped_rows, 1);
        assert_eq!(r.warnings, ["skipped 1 blank row (line 9)"]);
    }

    #[test]
    fn aim_without_a_steering_channel_asks_for_a_mapping() {
        let text = AIM.replace("Steering Angle", "Brake");
        let msg = read_aim(text.as_bytes(), "aim.csv", None).unwrap_err().to_string();
        assert!(msg.starts_with("aim.csv: the AiM export has no recognisable steering angle channel (channels: Time, GPS Speed,"), "{msg}");
        assert!(msg.ends_with("choose the columns with a column mapping"));
    }

    /// A generic logger file: preamble, header, units row; speed in mph and
    /// steering angle positive to the right.
    pub(crate) const GENERIC: &str = "Logger XYZ export\ndate;2024-05-01\nt;v;delta;ay;comment\nms;mph;deg;m/s2;\n\
0;31,07;-2,0;0,5;ok\n100;31,10;-2,5;0,6;ok\n200;31,2;-3;0,7;late\n";

    pub(crate) fn generic_mapping() -> ColumnMapping {
        ColumnMapping {
            time: ChannelMap::new("t", "ms"),
            speed: ChannelMap::new("v", ""),
            steer_angle: ChannelMap::new("delta", "deg").inverted(),
            lat_acc: ChannelMap::new("ay", "m/s^2"),
            steer_torque: None,
            yaw_rate: None,
            delimiter: b';',
            header_line: 3,
            units_line: Some(4),
            first_data_line: 5,
        }
    }

    #[test]
    fn mapped_log_with_inverted_angle_and_mph() {
        let r = read_mapped(GENERIC.as_bytes(), "log.csv", &generic_mapping()).unwrap();
        let rec = &r.recording;
        assert_eq!(rec.time_s, [0.0, 0.1, 0.2]);
        assert_eq!(rec.speed_mps, [31.07 * 0.44704, 31.10 * 0.44704, 31.2 * 0.44704]);
        assert_eq!(rec.steer_angle_rad, [2.0 * DEG, 2.5 * DEG, 3.0 * DEG]);
        assert_eq!(rec.lat_acc_mps2, [0.5, 0.6, 0.7]);
        assert!(rec.extra.is_empty() && rec.metadata.is_empty());
        assert_eq!(r.warnings, ["ignored non-numeric column: column 5 (comment) at line 5: \"ok\" is not a number"]);
    }

    #[test]
    fn sniffs_generic_layouts() {
        let l = sniff_layout(GENERIC.as_bytes(), "log.csv").unwrap();
        assert_eq!(l.kind, LayoutKind::Generic);
        assert_eq!((l.header_line, l.units_line, l.first_data_line, l.delimiter), (3, Some(4), 5, b';'));
        assert_eq!(l.columns, names(&["t", "v", "delta", "ay", "comment"]));
        assert_eq!(guess_mapping(&l), None, "names too terse to guess");

        let text = "Time [s]\tSpeed [km/h]\tSteering angle [deg]\tLat Acc (g)\n0\t50\t1\t0.1\n0.1\t50\t2\t0.2\n";
        let l = sniff_layout(text.as_bytes(), "tab.txt").unwrap();
        assert_eq!((l.header_line, l.units_line, l.first_data_line, l.delimiter), (1, None, 2, b'\t'));
        assert_eq!(l.units, names(&["s", "km/h", "deg", "g"]));
        let m = guess_mapping(&l).unwrap();
        assert_eq!(m.steer_angle, ChannelMap::new("Steering angle [deg]", "deg"));
        let r = read_mapped(text.as_bytes(), "tab.txt", &m).unwrap();
        assert_eq!(r.recording.lat_acc_mps2, [0.1 * 9.81, 0.2 * 9.81]);

        // Leading `#` comments alone do not make a file canonical.
        let text = "# Logger v2.1\n# rate: 100 Hz\nTime,Speed,Steer Angle,LatAcc\n0,1,2,3\n1,1,2,3\n";
        let l = sniff_layout(text.as_bytes(), "c.csv").unwrap();
        assert_eq!((l.kind, l.header_line, l.first_data_line), (LayoutKind::Generic, 3, 4));

        let msg = sniff_layout(b"just some words\nand more\n", "x.txt").unwrap_err().to_string();
        assert_eq!(msg, "x.txt: no table found; expected a row of column names followed by rows of numbers");
    }

    #[test]
    fn mapping_errors_name_column_unit_and_file() {
        let mut m = generic_mapping();
        m.speed.column = "speed".into();
        let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
        assert_eq!(msg, "log.csv: line 3: column \"speed\" is not in the header (mapped as speed; columns: t, v, delta, ay, comment)");

        let mut m = generic_mapping();
        m.speed.unit = "furlong/fortnight".into();
        let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
        assert_eq!(
            msg,
            "log.csv: unknown speed unit \"furlong/fortnight\" in the mapping for column \"v\"; accepted: km/h (kph, kmh), m/s (mps), mph (mi/h), kn (kt, kts, knots)"
        );

        let text = GENERIC.replace("ms;mph", "ms;fps");
        let msg = read_mapped(text.as_bytes(), "log.csv", &generic_mapping()).unwrap_err().to_string();
        assert!(msg.starts_with("log.csv: line 4, column 2 (v): unknown speed unit \"fps\"; accepted: km/h"), "{msg}");

        let mut m = generic_mapping();
        m.units_line = None;
        let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
        assert!(msg.starts_with("log.csv: no unit for the speed column \"v\"; give one in the mapping"), "{msg}");

        let mut m = generic_mapping();
        m.lat_acc = ChannelMap::new("V", "g");
        let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
        assert_eq!(msg, "log.csv: the mapping uses column 2 (v) for both speed and lateral acceleration");

        for (h, u, f, want) in [
            (0, None, 5, "the mapping's header line must be 1 or more"),
            (30, None, 40, "the mapping's header line 30 is past the end of the file (7 lines)"),
            (3, None, 3, "the mapping's first data line 3 must come after its header line 3"),
            (3, Some(9), 5, "the mapping's units line 9 must be in the file"),
        ] {
            let mut m = generic_mapping();
            (m.header_line, m.units_line, m.first_data_line) = (h, u, f);
            let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
            assert!(msg.starts_with(&format!("log.csv: {want}")), "{msg}");
        }
        let mut m = generic_mapping();
        m.delimiter = b'"';
        assert!(read_mapped(GENERIC.as_bytes(), "log.csv", &m).is_err());
    }

    #[test]
    fn mapped_rows_are_checked_like_canonical_ones() {
        let m = generic_mapping();
        let check = |text: String, want: &str| {
            let msg = read_mapped(text.as_bytes(), "log.csv", &m).unwrap_err().to_string();
            assert_eq!(msg, want);
        };
        check(
            GENERIC.replace("100;31,10", "0;31,10"),
            "log.csv: line 6: time 0 s is not after the previous sample (0 s); time must strictly increase",
        );
        check(GENERIC.replace("-2,5", "x"), "log.csv: line 6, column 3 (delta): \"x\" is not a number");
        check(GENERIC.replace("-2,5;", ""), "log.csv: line 6: 4 fields, header has 5");
        check(GENERIC.replace("-2,5", "nan"), "log.csv: line 6, column 3 (delta): \"nan\" is not a finite number");
        check("a;b\nb\nt;v;delta;ay;comment\nms;mph;deg;m/s2;\n".into(), "log.csv: header only, no data rows");
        check(GENERIC.replace("200;", ""), "log.csv: line 7: 4 fields, header has 5");
    }

    #[test]
    fn extras_get_unique_names() {
        let text = "Time,Speed,Steer Angle,LatAcc,x,X,speed_kmh,\ns,km/h,deg,g,,,,\n0,1,2,3,4,5,6,7\n1,1,2,3,4,5,6,7\n";
        let l = sniff_layout(text.as_bytes(), "d.csv").unwrap();
        let m = guess_mapping(&l).unwrap();
        let r = read_mapped(text.as_bytes(), "d.csv", &m).unwrap();
        let extra: Vec<&str> = r.recording.extra.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(extra, ["x", "X (2)", "speed_kmh (2)", "column 8"]);
        assert_eq!(r.warnings.len(), 3, "{:?}", r.warnings);
    }

    #[test]
    fn read_recording_dispatches_on_layout() {
        let dir = tempfile::tempdir().unwrap();
        let aim = dir.path().join("aim.csv");
        std::fs::write(&aim, AIM).unwrap();
        assert_eq!(read_recording(&aim).unwrap().recording.len(), 4);

        let canon = dir.path().join("run.csv");
        std::fs::write(&canon, "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,0,0\n").unwrap();
        let r = read_recording(&canon).unwrap();
        assert_eq!(r.recording.source, canon.display().to_string());

        let generic = dir.path().join("log.csv");
        std::fs::write(&generic, GENERIC).unwrap();
        let msg = read_recording(&generic).unwrap_err().to_string();
        assert!(msg.contains("not a SteerTune recording or an AiM export; map its time"), "{msg}");
        assert!(msg.ends_with("(columns on line 3: t, v, delta, ay, comment)"), "{msg}");
        let r = read_mapped_file(&generic, &generic_mapping()).unwrap();
        assert_eq!(r.recording.len(), 3);

        let missing = dir.path().join("nope.csv");
        let msg = read_recording(&missing).unwrap_err().to_string();
        assert!(msg.starts_with(&format!("{}: cannot read the file: ", missing.display())), "{msg}");
    }

    #[test]
    fn mapping_serialises_with_defaults() {
        let m = generic_mapping();
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(serde_json::from_str::<ColumnMapping>(&json).unwrap(), m);
        let minimal = r#"{"time":{"column":"t"},"speed":{"column":"v","unit":"mph"},
            "steer_angle":{"column":"d","unit":"deg","invert":true},"lat_acc":{"column":"a","unit":"g"},
            "header_line":1,"first_data_line":2}"#;
        let m: ColumnMapping = serde_json::from_str(minimal).unwrap();
        assert_eq!((m.delimiter, m.units_line, m.steer_torque), (b',', None, None));
        assert!(m.steer_angle.invert && !m.speed.invert);
    }

    #[test]
    fn default_mapping_names() {
        let m = aim_default_mapping(
            &names(&["Time", "Vehicle Speed", "SteerAngle", "GPS LatAcc", "Steering Torque"]),
            &names(&["s", "km/h", "deg", "g", "Nm"]),
        )
        .unwrap();
        assert_eq!(m.speed.column, "Vehicle Speed");
        assert_eq!(m.lat_acc, ChannelMap::new("GPS LatAcc", "g"));
        assert_eq!(m.steer_torque, Some(ChannelMap::new("Steering Torque", "Nm")));
        assert_eq!(m.header_line, 0);
        assert!(aim_default_mapping(&names(&["Time", "Speed"]), &[]).is_none());
        assert_eq!(normalize_name(" GPS_Speed [km/h]"), "gpsspeed");
        assert_eq!(unit_in_name("Acc (m/s^2)"), Some("m/s^2"));
        assert_eq!(layout_key(&names(&[" Time", "GPS Speed "])), "time|gps speed");
    }
}
