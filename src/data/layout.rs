//! Format sniffing: which reader a table needs (canonical, AiM Race Studio, any other CSV) and
//! where its header, units row and data are, so a mapping can be proposed and remembered per file
//! layout ([`layout_key`]).

use super::csv_format::rows::read_meta_block;
use super::csv_text::{is_blank, line_text, parse_number, parse_time_cell, split_fields, split_lines};
use super::recording::{sanitize_meta, DataError};
use super::schema::{canonical_column, META_CAR};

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
    /// The file carries the canonical format line (`# steertune-recording: 1`): a parse error is
    /// then the file's, not a sign that it is a logger export.
    pub marked: bool,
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
        marked: block.has_marker,
    }))
}

/// The delimiter with which `text` reads as the AiM `"Format","AiM CSV File"` row.
pub(super) fn aim_delimiter(text: &str) -> Option<char> {
    DELIMITERS.into_iter().find(|&d| {
        split_fields(text, d)
            .is_ok_and(|f| f.len() >= 2 && f[0].eq_ignore_ascii_case("format") && f[1].eq_ignore_ascii_case("aim csv file"))
    })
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

/// The AiM key/value block starting at `first`, and the index just after it.
pub(super) fn aim_block(lines: &[&[u8]], first: usize, delimiter: char, source: &str) -> Result<(Vec<(String, String)>, usize), DataError> {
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
        marked: false,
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
    // Data rows start with a time (a number or a clock time) and are mostly numbers; a text
    // column such as a comment must not hide the table.
    let numbers = fields.iter().filter(|f| parse_number(f, delimiter != ',').is_ok()).count();
    let first_is_number = fields.first().is_some_and(|f| parse_time_cell(f, delimiter != ',').is_ok());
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
        marked: false,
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

pub(super) fn unit_in_name(name: &str) -> Option<&str> {
    split_unit(name).map(|(_, unit)| unit)
}
