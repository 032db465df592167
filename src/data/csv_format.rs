//! The canonical SteerTune recording CSV (MODEL.md §13): reader, writer, and the
//! line/field tokenizer and row engine the logger importers share.
//!
//! ```text
//! # steertune-recording: 1
//! # car: Toyota Avensis
//! time_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g
//! 0.00,49.8,0.4,0.03,0.002
//! ```
//!
//! Lines are split by hand rather than with the `csv` crate's reader because
//! every message must name the *physical* line, blank lines must be counted
//! rather than silently skipped, and invalid UTF-8 must be pinned to its line.
//! Quoted fields (with `""` escapes) are supported on a single line.

use std::io::{self, Write};
use std::path::Path;

use super::atomic::atomic_write;
pub(super) use super::csv_text::{describe_number_problem, is_blank, line_list, line_text, parse_number, split_fields, split_lines};
use super::recording::{
    meta_entry_problem, plural, sanitize_meta, window_problem, DataError, LoadReport, Quantity, Recording, Unit, G, META_WINDOW_END_S,
    META_WINDOW_START_S,
};

/// First metadata key of every canonical file; its value is the format version.
pub const FORMAT_KEY: &str = "steertune-recording";
pub const FORMAT_VERSION: &str = "1";

/// Canonical column names (lower-case) and what they hold.
const CANONICAL_COLUMNS: [(&str, Quantity, Unit); 10] = [
    ("time_s", Quantity::Time, Unit::Second),
    ("speed_kmh", Quantity::Speed, Unit::KilometrePerHour),
    ("speed_mps", Quantity::Speed, Unit::MetrePerSecond),
    ("steer_angle_deg", Quantity::SteerAngle, Unit::Degree),
    ("steer_angle_rad", Quantity::SteerAngle, Unit::Radian),
    ("lat_acc_g", Quantity::LatAcc, Unit::StandardGravity),
    ("lat_acc_mps2", Quantity::LatAcc, Unit::MetrePerSecondSquared),
    ("steer_torque_nm", Quantity::SteerTorque, Unit::NewtonMetre),
    ("yaw_rate_dps", Quantity::YawRate, Unit::DegreePerSecond),
    ("yaw_rate_radps", Quantity::YawRate, Unit::RadianPerSecond),
];

/// Name stem of each quantity's columns and the names the reader accepts,
/// so a `speed_mph` column can be diagnosed as an unknown unit.
const STEMS: [(Quantity, &str, &str); 6] = [
    (Quantity::Time, "time", "time_s"),
    (Quantity::Speed, "speed", "speed_kmh or speed_mps"),
    (Quantity::SteerAngle, "steer_angle", "steer_angle_deg or steer_angle_rad"),
    (Quantity::LatAcc, "lat_acc", "lat_acc_g or lat_acc_mps2"),
    (Quantity::SteerTorque, "steer_torque", "steer_torque_nm"),
    (Quantity::YawRate, "yaw_rate", "yaw_rate_dps or yaw_rate_radps"),
];

/// True for names the canonical reader interprets, which extras must avoid.
pub(super) fn is_reserved_column(lower: &str) -> bool {
    CANONICAL_COLUMNS.iter().any(|(n, _, _)| *n == lower)
}

/// The quantity and unit of a canonical column name (case-insensitive).
pub(super) fn canonical_column(name: &str) -> Option<(Quantity, Unit)> {
    let lower = name.to_ascii_lowercase();
    CANONICAL_COLUMNS.iter().find(|(n, _, _)| *n == lower).map(|&(_, q, u)| (q, u))
}

// ---------------------------------------------------------------------------
// Row engine shared by the canonical and the mapped readers
// ---------------------------------------------------------------------------

/// A header column that feeds one of the recording's fixed channels.
pub(super) struct ChannelPlan {
    pub index: usize,
    pub quantity: Quantity,
    pub unit: Unit,
    pub invert: bool,
}

/// How to turn the data rows of a table into a [`Recording`].
pub(super) struct TablePlan<'a> {
    pub file: &'a str,
    pub header: Vec<String>,
    pub delimiter: char,
    pub decimal_comma: bool,
    /// Exactly one each for time, speed, steering angle and lateral acceleration.
    pub channels: Vec<ChannelPlan>,
    /// Other columns: header index and the name to store them under.
    pub extras: Vec<(usize, String)>,
    /// Canonical files promise numeric extras, so a bad cell is an error there;
    /// logger exports often carry text columns, which are dropped with a warning.
    pub strict_extras: bool,
}

enum Slot {
    Ignored,
    Channel(usize),
    Extra(usize),
}

struct ExtraColumn {
    name: String,
    values: Vec<f64>,
    /// First unusable cell: line and description; the column is then dropped.
    bad: Option<(usize, String)>,
}

/// Reads rows from `first_index` (0-based into `lines`) to the end of the file.
pub(super) fn read_rows(lines: &[&[u8]], first_index: usize, plan: &TablePlan) -> Result<LoadReport, DataError> {
    let file = plan.file;
    let mut slots: Vec<Slot> = (0..plan.header.len()).map(|_| Slot::Ignored).collect();
    for (k, ch) in plan.channels.iter().enumerate() {
        slots[ch.index] = Slot::Channel(k);
    }
    for (k, (index, _)) in plan.extras.iter().enumerate() {
        slots[*index] = Slot::Extra(k);
    }
    let time_slot = plan.channels.iter().position(|c| c.quantity == Quantity::Time);
    let mut values: Vec<Vec<f64>> = plan.channels.iter().map(|_| Vec::new()).collect();
    let mut extras: Vec<ExtraColumn> =
        plan.extras.iter().map(|(_, name)| ExtraColumn { name: name.clone(), values: Vec::new(), bad: None }).collect();
    let mut blank_lines = Vec::new();
    let mut prev_time: Option<f64> = None;

    for (i, raw) in lines.iter().enumerate().skip(first_index) {
        let line = i + 1;
        let text = line_text(file, line, raw)?;
        if text.trim().is_empty() {
            blank_lines.push(line);
            continue;
        }
        let fields = split_fields(text, plan.delimiter).map_err(|m| DataError::at_line(file, line, m))?;
        if fields.iter().all(String::is_empty) {
            blank_lines.push(line);
            continue;
        }
        if fields.len() != plan.header.len() {
            return Err(DataError::at_line(
                file,
                line,
                format!("{} {}, header has {}", fields.len(), plural(fields.len(), "field", "fields"), plan.header.len()),
            ));
        }
        for (index, field) in fields.iter().enumerate() {
            let cell_error = |message: String| DataError::at_cell(file, line, index + 1, &plan.header[index], message);
            match slots[index] {
                Slot::Ignored => {}
                Slot::Channel(k) => {
                    let ch = &plan.channels[k];
                    let raw_value = parse_number(field, plan.decimal_comma).map_err(|p| cell_error(describe_number_problem(field, p)))?;
                    let si = ch.unit.to_si(raw_value);
                    if !si.is_finite() {
                        return Err(cell_error(format!("{raw_value} {} is too large to convert", ch.unit.symbol())));
                    }
                    values[k].push(if ch.invert { -si } else { si });
                }
                Slot::Extra(k) => {
                    let extra = &mut extras[k];
                    if extra.bad.is_some() {
                        continue;
                    }
                    match parse_number(field, plan.decimal_comma) {
                        Ok(v) => extra.values.push(v),
                        Err(p) if plan.strict_extras => return Err(cell_error(describe_number_problem(field, p))),
                        Err(p) => {
                            extra.bad = Some((line, describe_number_problem(field, p)));
                            extra.values = Vec::new();
                        }
                    }
                }
            }
        }
        if let Some(k) = time_slot {
            let t = values[k][values[k].len() - 1];
            if let Some(p) = prev_time {
                if t <= p {
                    return Err(DataError::at_line(
                        file,
                        line,
                        format!("time {t} s is not after the previous sample ({p} s); time must strictly increase"),
                    ));
                }
            }
            prev_time = Some(t);
        }
    }

    let rows = values.first().map_or(0, Vec::len);
    if rows == 0 {
        return Err(DataError::in_file(file, "header only, no data rows"));
    }
    if rows == 1 {
        return Err(DataError::in_file(file, "1 data row; a recording needs at least 2"));
    }

    let mut warnings = Vec::new();
    if !blank_lines.is_empty() {
        warnings.push(format!(
            "skipped {} blank {} (line {})",
            blank_lines.len(),
            plural(blank_lines.len(), "row", "rows"),
            line_list(&blank_lines)
        ));
    }
    let dropped: Vec<String> = plan
        .extras
        .iter()
        .zip(&extras)
        .filter_map(|((index, _), e)| {
            let (line, why) = e.bad.as_ref()?;
            Some(format!("column {} ({}) at line {line}: {why}", index + 1, e.name))
        })
        .collect();
    if !dropped.is_empty() {
        warnings.push(format!("ignored non-numeric {}: {}", plural(dropped.len(), "column", "columns"), dropped.join("; ")));
    }

    let mut rec = Recording::new(file);
    for (ch, vals) in plan.channels.iter().zip(values) {
        match ch.quantity {
            Quantity::Time => rec.time_s = vals,
            Quantity::Speed => rec.speed_mps = vals,
            Quantity::SteerAngle => rec.steer_angle_rad = vals,
            Quantity::LatAcc => rec.lat_acc_mps2 = vals,
            Quantity::SteerTorque => rec.steer_torque_nm = Some(vals),
            Quantity::YawRate => rec.yaw_rate_radps = Some(vals),
        }
    }
    rec.extra = extras.into_iter().filter(|e| e.bad.is_none()).map(|e| (e.name, e.values)).collect();
    Ok(LoadReport { recording: rec, warnings, skipped_rows: blank_lines.len() })
}

// ---------------------------------------------------------------------------
// Canonical reader
// ---------------------------------------------------------------------------

/// `# key: value` lines before the header, with their line numbers.
pub(super) struct MetaBlock {
    pub entries: Vec<(String, String, usize)>,
    /// The `# steertune-recording: 1` line was present.
    pub has_marker: bool,
    pub header_index: Option<usize>,
    pub warnings: Vec<String>,
}

/// Collects the metadata lines and finds the header (first other non-blank line).
pub(super) fn read_meta_block(lines: &[&[u8]], file: &str) -> Result<MetaBlock, DataError> {
    let mut block = MetaBlock { entries: Vec::new(), has_marker: false, header_index: None, warnings: Vec::new() };
    for (i, raw) in lines.iter().enumerate() {
        let line = i + 1;
        let text = line_text(file, line, raw)?.trim();
        if text.is_empty() {
            continue;
        }
        let Some(body) = text.strip_prefix('#') else {
            block.header_index = Some(i);
            break;
        };
        let Some((key, value)) = body.split_once(':').map(|(k, v)| (sanitize_meta(k), sanitize_meta(v))) else {
            block.warnings.push(format!("line {line}: ignored a comment that is not a 'key: value' metadata line"));
            continue;
        };
        if key.is_empty() {
            block.warnings.push(format!("line {line}: ignored a metadata line with no key"));
            continue;
        }
        if key == FORMAT_KEY {
            if value != FORMAT_VERSION {
                return Err(DataError::at_line(
                    file,
                    line,
                    format!("unsupported {FORMAT_KEY} version {value:?}; this build reads version {FORMAT_VERSION}"),
                ));
            }
            block.has_marker = true;
            continue;
        }
        if let Some(pos) = block.entries.iter().position(|(k, _, _)| *k == key) {
            block
                .warnings
                .push(format!("line {line}: metadata {key} repeats line {}; the later value {value:?} is used", block.entries[pos].2));
            block.entries.remove(pos);
        }
        block.entries.push((key, value, line));
    }
    Ok(block)
}

/// Parses a canonical recording. `source` names the file in messages.
pub fn parse_canonical(bytes: &[u8], source: &str) -> Result<LoadReport, DataError> {
    let lines = split_lines(bytes);
    if lines.iter().all(|l| is_blank(l)) {
        return Err(DataError::in_file(source, "the file is empty"));
    }
    let block = read_meta_block(&lines, source)?;
    for (key, value, line) in &block.entries {
        if let Some(problem) = meta_entry_problem(key, value) {
            return Err(DataError::at_line(source, *line, problem));
        }
    }
    let find = |key: &str| block.entries.iter().find(|(k, _, _)| k == key);
    let (start, end) = (find(META_WINDOW_START_S), find(META_WINDOW_END_S));
    if let Some(problem) = window_problem(start.map(|e| e.1.as_str()), end.map(|e| e.1.as_str())) {
        // Blame the later of the two lines: that is where the window became wrong.
        let line = start.map_or(0, |e| e.2).max(end.map_or(0, |e| e.2));
        return Err(DataError::at_line(source, line, problem));
    }
    let Some(h) = block.header_index else {
        return Err(DataError::in_file(source, "no column header row after the metadata lines"));
    };
    let header_line = h + 1;
    let header = split_fields(line_text(source, header_line, lines[h])?, ',').map_err(|m| DataError::at_line(source, header_line, m))?;
    let plan = canonical_plan(source, header_line, header)?;
    let mut report = read_rows(&lines, header_line, &plan.table)?;
    report.recording.metadata = block.entries.into_iter().map(|(k, v, _)| (k, v)).collect();
    let mut warnings = block.warnings;
    warnings.extend(plan.warnings);
    warnings.append(&mut report.warnings);
    report.warnings = warnings;
    report.recording.validate()?;
    Ok(report)
}

struct CanonicalPlan<'a> {
    table: TablePlan<'a>,
    warnings: Vec<String>,
}

fn canonical_plan(file: &str, line: usize, header: Vec<String>) -> Result<CanonicalPlan<'_>, DataError> {
    let mut channels: Vec<ChannelPlan> = Vec::new();
    let mut extras = Vec::new();
    let mut warnings = Vec::new();
    for (index, name) in header.iter().enumerate() {
        if name.is_empty() {
            return Err(DataError::at_line(file, line, format!("column {} has no name", index + 1)));
        }
        if let Some(first) = header[..index].iter().position(|n| n.eq_ignore_ascii_case(name)) {
            return Err(DataError::at_cell(file, line, index + 1, name, format!("repeats column {}", first + 1)));
        }
        match canonical_column(name) {
            Some((quantity, unit)) => {
                if let Some(other) = channels.iter().find(|c| c.quantity == quantity) {
                    return Err(DataError::at_cell(
                        file,
                        line,
                        index + 1,
                        name,
                        format!(
                            "a second {} column (column {} is {}); keep only one",
                            quantity.label(),
                            other.index + 1,
                            header[other.index]
                        ),
                    ));
                }
                channels.push(ChannelPlan { index, quantity, unit, invert: false });
            }
            None => extras.push((index, name.clone())),
        }
    }
    for &(quantity, stem, expected) in &STEMS {
        if channels.iter().any(|c| c.quantity == quantity) {
            continue;
        }
        let found: Vec<String> = header
            .iter()
            .filter_map(|n| stem_unit(n, stem).map(|u| (n, u)))
            .map(|(n, u)| match u {
                "" => format!("{n}: no unit suffix"),
                u => format!("{n}: unknown unit '{u}'"),
            })
            .collect();
        let found = if found.is_empty() { String::new() } else { format!(" (found {})", found.join("; ")) };
        if matches!(quantity, Quantity::SteerTorque | Quantity::YawRate) {
            if !found.is_empty() {
                warnings.push(format!("no {} column: expected {expected}{found}; kept as an extra channel", quantity.label()));
            }
        } else {
            return Err(DataError::at_line(file, line, format!("no {} column: expected {expected}{found}", quantity.label())));
        }
    }
    Ok(CanonicalPlan {
        table: TablePlan { file, header, delimiter: ',', decimal_comma: false, channels, extras, strict_extras: true },
        warnings,
    })
}

/// For a column named `<stem>` or `<stem>_<unit>`, the unit text ("" if none).
fn stem_unit<'n>(name: &'n str, stem: &str) -> Option<&'n str> {
    let lower_ok = name.len() >= stem.len() && name.is_char_boundary(stem.len());
    if !lower_ok || !name[..stem.len()].eq_ignore_ascii_case(stem) {
        return None;
    }
    match &name[stem.len()..] {
        "" => Some(""),
        rest => rest.strip_prefix('_'),
    }
}

// ---------------------------------------------------------------------------
// Canonical writer
// ---------------------------------------------------------------------------

/// A channel's samples and the conversion from SI to the file's unit.
type OutColumn<'a> = (&'a [f64], fn(f64) -> f64);

/// Writes `rec` as a canonical file: the format line, metadata in order, the
/// header `time_s,speed_kmh,steer_angle_deg[,steer_torque_nm],lat_acc_g[,yaw_rate_dps],extras…`
/// and one row per sample. Numbers use Rust's shortest round-trip formatting,
/// so reading the output back reproduces `rec` up to the unit conversions.
/// The caller should [`Recording::validate`] first (as [`write_recording`] does).
pub fn write_canonical<W: Write>(rec: &Recording, mut out: W) -> io::Result<()> {
    writeln!(out, "# {FORMAT_KEY}: {FORMAT_VERSION}")?;
    for (key, value) in &rec.metadata {
        if key == FORMAT_KEY {
            continue;
        }
        if value.is_empty() {
            writeln!(out, "# {key}:")?;
        } else {
            writeln!(out, "# {key}: {value}")?;
        }
    }

    let mut names: Vec<&str> = vec!["time_s", "speed_kmh", "steer_angle_deg"];
    let mut columns: Vec<OutColumn> = vec![(&rec.time_s, |v| v), (&rec.speed_mps, |v| v * 3.6), (&rec.steer_angle_rad, f64::to_degrees)];
    if let Some(torque) = &rec.steer_torque_nm {
        names.push("steer_torque_nm");
        columns.push((torque, |v| v));
    }
    names.push("lat_acc_g");
    columns.push((&rec.lat_acc_mps2, |v| v / G));
    if let Some(yaw) = &rec.yaw_rate_radps {
        names.push("yaw_rate_dps");
        columns.push((yaw, f64::to_degrees));
    }
    for (name, values) in &rec.extra {
        names.push(name);
        columns.push((values, |v| v));
    }

    // The csv writer quotes extra names that contain commas or quotes.
    let mut header = csv::WriterBuilder::new().terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new());
    header.write_record(&names).map_err(io::Error::other)?;
    out.write_all(&header.into_inner().map_err(|e| io::Error::other(e.to_string()))?)?;

    let mut row = String::new();
    for i in 0..rec.len() {
        row.clear();
        for (c, (values, convert)) in columns.iter().enumerate() {
            if c > 0 {
                row.push(',');
            }
            let v = values.get(i).copied().unwrap_or(f64::NAN);
            // `{}` on f64 is the shortest text that parses back to the same value.
            let _ = std::fmt::Write::write_fmt(&mut row, format_args!("{}", convert(v)));
        }
        row.push('\n');
        out.write_all(row.as_bytes())?;
    }
    out.flush()
}

/// The canonical file text for `rec` (see [`write_canonical`]).
pub fn recording_to_csv_string(rec: &Recording) -> String {
    let mut buf = Vec::new();
    // Writing to a Vec cannot fail and every piece is valid UTF-8.
    let _ = write_canonical(rec, &mut buf);
    String::from_utf8_lossy(&buf).into_owned()
}

/// Validates `rec` and saves it atomically as a canonical file at `path`.
pub fn write_recording(rec: &Recording, path: &Path) -> Result<(), DataError> {
    rec.validate()?;
    // Values finite in SI can still overflow in the file's units (m/s -> km/h).
    let overflow = |name: &str, values: &[f64], convert: fn(f64) -> f64| {
        values
            .iter()
            .position(|&v| !convert(v).is_finite())
            .map(|i| DataError::in_file(&rec.source, format!("sample {} of {name} is too large to store", i + 1)))
    };
    let checks = [
        overflow("speed_mps", &rec.speed_mps, |v| v * 3.6),
        overflow("steer_angle_rad", &rec.steer_angle_rad, f64::to_degrees),
        overflow("yaw_rate_radps", rec.yaw_rate_radps.as_deref().unwrap_or(&[]), f64::to_degrees),
    ];
    if let Some(err) = checks.into_iter().flatten().next() {
        return Err(err);
    }
    let text = recording_to_csv_string(rec);
    atomic_write(path, text.as_bytes()).map_err(|e| DataError::io(path.display().to_string(), "write", e))
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    pub(crate) const GOOD: &str = "# steertune-recording: 1\n# car: Toyota Avensis\n# cone_offset_m: 3\n# cone_distance_m: 35\n\
# test_speed_kmh: 50\n# synthetic: false\ntime_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g\n\
0.00,49.8,0.4,0.03,0.002\n0.01,49.9,0.5,0.04,0.003\n0.02,50.0,0.6,0.05,0.004\n";

    fn err(text: &str) -> String {
        parse_canonical(text.as_bytes(), "run.csv").unwrap_err().to_string()
    }

    fn assert_err(text: &str, want: &str) {
        let msg = err(text);
        assert_eq!(msg, want);
    }

    #[test]
    fn reads_the_spec_example_in_si() {
        let r = parse_canonical(GOOD.as_bytes(), "run.csv").unwrap();
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        let rec = r.recording;
        assert_eq!(rec.len(), 3);
        assert_eq!(rec.car(), Some("Toyota Avensis"));
        assert_eq!(rec.cone_offset_m(), Some(3.0));
        assert_eq!(rec.cone_distance_m(), Some(35.0));
        assert_eq!(rec.test_speed_kmh(), Some(50.0));
        assert!(!rec.synthetic());
        assert_eq!(rec.speed_mps[0], 49.8 / 3.6);
        assert_eq!(rec.steer_angle_rad[1], 0.5 * (std::f64::consts::PI / 180.0));
        assert_eq!(rec.lat_acc_mps2[2], 0.004 * 9.81);
        assert_eq!(rec.steer_torque_nm.as_deref(), Some(&[0.03, 0.04, 0.05][..]));
        assert_eq!(rec.yaw_rate_radps, None);
        assert_eq!(rec.meta(FORMAT_KEY), None, "the format line is not metadata");
    }

    #[test]
    fn keeps_unknown_metadata_extras_and_reads_alternate_units() {
        let text = "\u{feff}# steertune-recording: 1\r\n# driver: Ann\r\n# metric_window_start_s: 0.5\r\n\
# metric_window_end_s: 2\r\n# tyre: winter: studded\r\n\
time_s,speed_mps,steer_angle_rad,lat_acc_mps2,yaw_rate_radps,\"body roll, deg\"\r\n0,10,0.1,1,0.2,1.5\r\n1,11,0.2,2,0.3,2.5\r\n\r\n\r\n";
        let r = parse_canonical(text.as_bytes(), "run.csv").unwrap();
        let rec = &r.recording;
        let keys: Vec<&str> = rec.metadata.iter().map(|(k, _)| k.as_str()).collect();
        assert_eq!(keys, ["driver", "metric_window_start_s", "metric_window_end_s", "tyre"]);
        assert_eq!(rec.meta("tyre"), Some("winter: studded"));
        assert_eq!(rec.metric_window(), Some((0.5, 2.0)));
        assert_eq!(rec.speed_mps, [10.0, 11.0]);
        assert_eq!(rec.yaw_rate_radps.as_deref(), Some(&[0.2, 0.3][..]));
        assert_eq!(rec.extra, [("body roll, deg".to_string(), vec![1.5, 2.5])]);
        assert_eq!(r.skipped_rows, 2);
        assert_eq!(r.warnings, ["skipped 2 blank rows (line 9, 10)"]);
    }

    #[test]
    fn round_trip_is_exact_up_to_unit_conversion() {
        let mut rec = Recording::new("rt.csv");
        rec.set_meta("car", "Test car");
        rec.set_meta("empty", "");
        rec.set_meta("cone_offset_m", 3.5);
        rec.time_s = vec![0.0, 0.1, 0.30000000000000004, 1e-3 + 1.0];
        rec.speed_mps = vec![13.9, 14.0, -0.0, 1.0 / 3.0];
        rec.steer_angle_rad = vec![0.1, -0.2, 1e-9, std::f64::consts::PI];
        rec.lat_acc_mps2 = vec![9.81, -4.2, 0.0, 1e-300];
        rec.steer_torque_nm = Some(vec![1.0, 2.0, 3.0, 4.0]);
        rec.yaw_rate_radps = Some(vec![0.01, 0.02, -0.03, 0.04]);
        rec.extra = vec![("brake, \"bar\"".into(), vec![1.0, 2.0, 3.0, 5.5])];
        let text = recording_to_csv_string(&rec);
        assert!(text.starts_with("# steertune-recording: 1\n# car: Test car\n# empty:\n# cone_offset_m: 3.5\n"));
        assert!(text.contains("time_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g,yaw_rate_dps,\"brake, \"\"bar\"\"\"\n"));
        let back = parse_canonical(text.as_bytes(), "rt.csv").unwrap();
        assert!(back.warnings.is_empty());
        assert_close(&rec, &back.recording);
    }

    pub(crate) fn assert_close(a: &Recording, b: &Recording) {
        assert_eq!(a.metadata, b.metadata);
        assert_eq!(a.source, b.source);
        let (ca, cb): (Vec<_>, Vec<_>) = (a.channels().collect(), b.channels().collect());
        assert_eq!(ca.len(), cb.len());
        for ((na, va), (nb, vb)) in ca.iter().zip(&cb) {
            assert_eq!(na, nb);
            assert_eq!(va.len(), vb.len());
            for (x, y) in va.iter().zip(vb.iter()) {
                assert!((x - y).abs() <= 1e-12 * x.abs().max(y.abs()), "{na}: {x} vs {y}");
            }
        }
    }

    #[test]
    fn write_recording_is_atomic_and_validates() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let mut rec = parse_canonical(GOOD.as_bytes(), "run.csv").unwrap().recording;
        write_recording(&rec, &path).unwrap();
        let back = parse_canonical(&std::fs::read(&path).unwrap(), "run.csv").unwrap();
        assert_close(&rec, &back.recording);
        rec.speed_mps[0] = f64::MAX;
        let msg = write_recording(&rec, &path).unwrap_err().to_string();
        assert_eq!(msg, "run.csv: sample 1 of speed_mps is too large to store");
        rec.speed_mps[0] = f64::NAN;
        assert!(write_recording(&rec, &path).unwrap_err().to_string().contains("values must be finite"));
        let io = write_recording(&back.recording, &dir.path().join("missing/out.csv")).unwrap_err().to_string();
        assert!(io.contains("missing/out.csv: cannot write the file: "), "{io}");
    }

    #[test]
    fn empty_file() {
        assert_err("", "run.csv: the file is empty");
        assert_err(" \n\r\n", "run.csv: the file is empty");
    }

    #[test]
    fn header_only() {
        assert_err("# car: x\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n", "run.csv: header only, no data rows");
        assert_err("# car: x\n", "run.csv: no column header row after the metadata lines");
    }

    #[test]
    fn missing_required_column() {
        assert_err(
            "# steertune-recording: 1\ntime_s,speed_kmh,lat_acc_g\n0,1,0\n1,1,0\n",
            "run.csv: line 2: no steering angle column: expected steer_angle_deg or steer_angle_rad",
        );
    }

    #[test]
    fn unknown_unit() {
        assert_err(
            "time_s,speed_mph,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,0,0\n",
            "run.csv: line 1: no speed column: expected speed_kmh or speed_mps (found speed_mph: unknown unit 'mph')",
        );
        let msg = err("time_ms,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n");
        assert!(msg.contains("no time column: expected time_s (found time_ms: unknown unit 'ms')"), "{msg}");
        // An optional channel with an unknown unit is kept, with a warning.
        let r = parse_canonical(b"time_s,speed_kmh,steer_angle_deg,lat_acc_g,steer_torque_kgm\n0,1,0,0,1\n1,1,0,0,2\n", "run.csv").unwrap();
        assert_eq!(r.recording.extra[0].0, "steer_torque_kgm");
        assert!(r.warnings[0].contains("unknown unit 'kgm'"), "{:?}", r.warnings);
    }

    #[test]
    fn text_in_a_number() {
        let mut text = String::from("time_s,speed_kmh,steer_angle_deg,lat_acc_g\n");
        for i in 0..15 {
            text.push_str(&format!("{i},50,0,0\n"));
        }
        text.push_str("15,50,abc,0\n");
        assert_err(&text, "run.csv: line 17, column 3 (steer_angle_deg): \"abc\" is not a number");
        assert_err(
            "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,50,,0\n",
            "run.csv: line 2, column 3 (steer_angle_deg): the cell is empty; every sample needs a number",
        );
    }

    #[test]
    fn nan_and_inf() {
        assert_err(
            "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,NaN,0,0\n1,1,0,0\n",
            "run.csv: line 2, column 2 (speed_kmh): \"NaN\" is not a finite number",
        );
        assert_err(
            "time_s,speed_kmh,steer_angle_deg,lat_acc_g,x\n0,1,0,0,1\n1,1,0,0,-inf\n",
            "run.csv: line 3, column 5 (x): \"-inf\" is not a finite number",
        );
        assert_err(
            "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,1e309\n",
            "run.csv: line 2, column 4 (lat_acc_g): \"1e309\" is not a finite number",
        );
    }

    #[test]
    fn time_not_increasing_and_duplicated() {
        assert_err(
            "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n2,1,0,0\n1,1,0,0\n",
            "run.csv: line 4: time 1 s is not after the previous sample (2 s); time must strictly increase",
        );
        let mut text = String::from("# a: b\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n");
        for t in ["1.2", "1.21", "1.22", "1.225", "1.229", "1.23", "1.23"] {
            text.push_str(&format!("{t},1,0,0\n"));
        }
        assert_err(&text, "run.csv: line 9: time 1.23 s is not after the previous sample (1.23 s); time must strictly increase");
    }

    #[test]
    fn one_row() {
        assert_err("time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n\n", "run.csv: 1 data row; a recording needs at least 2");
    }

    #[test]
    fn ragged_row() {
        assert_err(
            "# a: 1\n# b: 2\ntime_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g\n0,1,0,0,0\n1,1,0,0\n",
            "run.csv: line 5: 4 fields, header has 5",
        );
        assert_err("time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0,\n", "run.csv: line 2: 5 fields, header has 4");
    }

    #[test]
    fn invalid_utf8_names_the_line() {
        let mut bytes = b"# car: x\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,".to_vec();
        bytes.extend_from_slice(b"\xff\xfe,0\n");
        let msg = parse_canonical(&bytes, "run.csv").unwrap_err().to_string();
        assert_eq!(msg, "run.csv: line 4: not valid UTF-8 text (byte 5 of the line); save the file as UTF-8");
        let msg = parse_canonical(b"# car: \xc3\n", "run.csv").unwrap_err().to_string();
        assert!(msg.starts_with("run.csv: line 1: not valid UTF-8"), "{msg}");
    }

    #[test]
    fn bad_numeric_metadata_names_line_and_key() {
        assert_err(
            "# steertune-recording: 1\n# car: x\n# cone_offset_m: three\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,0,0\n",
            "run.csv: line 3: metadata cone_offset_m \"three\" is not a number",
        );
        assert_err(
            "# metric_window_start_s: 5\n# metric_window_end_s: 2\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,0,0\n",
            "run.csv: line 2: the metric window starts at 5 s but does not end after it (2 s)",
        );
        assert_err(
            "# steertune-recording: 2\ntime_s\n",
            "run.csv: line 1: unsupported steertune-recording version \"2\"; this build reads version 1",
        );
    }

    #[test]
    fn header_problems() {
        assert_err(
            "time_s,speed_kmh,speed_mps,steer_angle_deg,lat_acc_g\n",
            "run.csv: line 1, column 3 (speed_mps): a second speed column (column 2 is speed_kmh); keep only one",
        );
        assert_err("time_s,x,steer_angle_deg,x,lat_acc_g\n", "run.csv: line 1, column 4 (x): repeats column 2");
        assert_err("time_s,,x\n", "run.csv: line 1: column 2 has no name");
        assert_err("time_s,\"speed_kmh\" x,steer_angle_deg\n", "run.csv: line 1: unexpected 'x' after the closing quote of field 2");
    }

    #[test]
    fn tokenizer_handles_quotes_and_tabs() {
        assert_eq!(split_fields(" a , \"b,\"\"c\"\" \" ,", ',').unwrap(), ["a", "b,\"c\"", ""]);
        assert_eq!(split_fields("1\t 2\t", '\t').unwrap(), ["1", "2", ""]);
        assert!(split_fields("\"open", ',').is_err());
        assert_eq!(parse_number("1,5", true), Ok(1.5));
        assert_eq!(parse_number("1,5", false), Err(super::super::csv_text::NumberProblem::NotANumber));
        assert_eq!(parse_number(" inf", false), Err(super::super::csv_text::NumberProblem::NotFinite));
        assert_eq!(split_lines(b"a\r\nb\n\nc"), [&b"a"[..], b"b", b"", b"c"]);
    }
}
