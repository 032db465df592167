//! Racelogic VBOX files (`.vbo`, MODEL.md §15.1): text in sections, `[header]` (the channels),
//! `[channel units]`, `[comments]`, `[column names]` (one line, space separated) and `[data]`
//! (one row per line, fields separated by spaces). Every numeric column becomes a [`Signal`] on
//! the `time` column, as a logger CSV's do, and the mapping step proposes the channels by name.
//!
//! - **Time** is UTC written as `HHMMSS.SS` (`101502.25` is 10:15:02.25); a clock that falls back
//!   by more than 12 h has passed midnight. The clock is repaired as a CSV's is (`data::clock`:
//!   repeated stamps merged, rows out of order sorted, restarts stitched), with a note each.
//! - **Units**: the `[channel units]` section when it gives one per column; else the units of the
//!   VBOX's own channels (`velocity` km/h, `heading` deg, `height` m, `vert-vel` km/h; latitude and
//!   longitude in minutes are kept, under their unit `min`); analog channels carry their unit in
//!   their name or none.
//! - A field that is not a number (`-`, text) is no sample in its column; a row with more fields
//!   than columns has the extra ones ignored, counted in a note.

use super::csv_text::{describe_number_problem, parse_number};
use super::recording::DataError;
use super::signals::{Signal, SignalSet};

/// Whether `bytes` look like a VBOX file: its first non-blank line within the first 4 KiB is a
/// `File created` line or the `[header]` section.
pub fn is_vbo(bytes: &[u8]) -> bool {
    let head = &bytes[..bytes.len().min(4096)];
    let text = String::from_utf8_lossy(head);
    text.lines().map(str::trim).filter(|l| !l.is_empty()).take(4).any(|l| l.eq_ignore_ascii_case("[header]"))
}

/// The unit of one of the VBOX's own channels, by its column name.
fn own_unit(name: &str) -> &'static str {
    match name.to_ascii_lowercase().as_str() {
        "velocity" | "vert-vel" | "vertical_velocity" => "km/h",
        "heading" => "deg",
        "height" => "m",
        "lat" | "long" | "latitude" | "longitude" => "min",
        _ => "",
    }
}

/// `HHMMSS.SS` as seconds since midnight; None when it is no such time.
fn clock_seconds(v: f64) -> Option<f64> {
    if !(0.0..240_000.0).contains(&v) {
        return None;
    }
    let h = (v / 10_000.0).floor();
    let m = ((v - h * 10_000.0) / 100.0).floor();
    let s = v - h * 10_000.0 - m * 100.0;
    (m < 60.0 && s < 60.0 + 1e-9).then_some(h * 3600.0 + m * 60.0 + s)
}

/// Every numeric column of a VBOX file as a signal on its time column (see the module header).
pub fn vbo_signals(bytes: &[u8], source: &str) -> Result<SignalSet, DataError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| DataError::in_file(source, format!("a VBOX file is text, but byte {} is not UTF-8", e.valid_up_to())))?;
    let mut section = String::new();
    let mut names: Vec<String> = Vec::new();
    let mut units: Vec<String> = Vec::new();
    let mut names_line = 0;
    let mut data_lines: Vec<(usize, &str)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') && line.ends_with(']') {
            section = line[1..line.len() - 1].trim().to_ascii_lowercase();
            continue;
        }
        if line.is_empty() {
            continue;
        }
        match section.as_str() {
            "column names" if names.is_empty() => {
                names = line.split_whitespace().map(str::to_string).collect();
                names_line = i + 1;
            }
            "channel units" => units.extend(line.split_whitespace().map(str::to_string)),
            "data" => data_lines.push((i + 1, line)),
            _ => {}
        }
    }
    if names.is_empty() {
        return Err(DataError::in_file(source, "a VBOX file needs a [column names] section naming its columns"));
    }
    let time_index = names.iter().position(|n| n.eq_ignore_ascii_case("time")).ok_or_else(|| {
        DataError::at_line(source, names_line, format!("no column named time among the column names ({})", names.join(" ")))
    })?;
    if data_lines.is_empty() {
        return Err(DataError::in_file(source, "the [data] section holds no rows"));
    }
    let unit_of = |c: usize| if units.len() == names.len() { units[c].clone() } else { own_unit(&names[c]).to_string() };
    let mut rows_of: Vec<Vec<usize>> = vec![Vec::new(); names.len()];
    let mut values_of: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    let (mut row_time, mut row_line) = (Vec::with_capacity(data_lines.len()), Vec::with_capacity(data_lines.len()));
    let (mut day, mut long_rows) = (0.0, 0usize);
    for &(line, row) in &data_lines {
        let fields: Vec<&str> = row.split_whitespace().collect();
        if fields.len() > names.len() {
            long_rows += 1;
        }
        let cell = fields.get(time_index).copied().unwrap_or("");
        let t = match parse_number(cell, false) {
            Ok(v) => clock_seconds(v).ok_or_else(|| {
                DataError::at_cell(source, line, time_index + 1, "time", format!("{cell} is not a VBOX time (HHMMSS.SS, UTC)"))
            })?,
            Err(p) => {
                return Err(DataError::at_cell(
                    source,
                    line,
                    time_index + 1,
                    "time",
                    format!("not a time: {}", describe_number_problem(cell, p)),
                ))
            }
        };
        if row_time.last().is_some_and(|&p: &f64| t + day < p - 43_200.0) {
            day += 86_400.0;
        }
        let r = row_time.len();
        row_time.push(t + day);
        row_line.push(line);
        for c in (0..names.len()).filter(|&c| c != time_index) {
            // Anything but a finite number is no sample in its column.
            if let Ok(v) = parse_number(fields.get(c).copied().unwrap_or(""), false) {
                rows_of[c].push(r);
                values_of[c].push(v);
            }
        }
    }
    let clock = super::clock::repair(&row_time, None, &|r| row_line[r]).ok_or_else(|| {
        DataError::at_cell(source, row_line[0], time_index + 1, "time", "the time never moves forward from one row to the next")
    })?;
    let mut set = SignalSet::new(source);
    for n in &clock.notes {
        set.warnings.push(format!("{source}: column {} (time): {n}", time_index + 1));
    }
    if long_rows > 0 {
        set.warnings.push(format!(
            "{source}: {long_rows} rows have more fields than the {} column names; the extra fields were ignored",
            names.len()
        ));
    }
    for (c, name) in names.iter().enumerate() {
        if c == time_index || values_of[c].is_empty() {
            continue;
        }
        let (time_s, values) = super::logger_csv::on_samples(&clock, &rows_of[c], &values_of[c]);
        set.signals.push(Signal { name: name.clone(), unit: unit_of(c), time_s, values, ..Signal::default() });
    }
    Ok(set)
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = "File created on 24/12/2026 at 23:59:50\r\n\r\n[header]\r\nsatellites\r\ntime\r\nvelocity kmh\r\nSteer_Angle\r\n\r\n[column names]\r\nsats time velocity Steer_Angle\r\n\r\n[data]\r\n008 235959.90 050.00 +001.5\r\n008 000000.00 050.10 -\r\n008 000000.10 050.20 +002.0\r\n";

    #[test]
    fn sections_columns_units_and_a_clock_past_midnight() {
        assert!(is_vbo(FILE.as_bytes()));
        assert!(!is_vbo(b"time,speed\n0,1\n"));
        let set = vbo_signals(FILE.as_bytes(), "run.vbo").unwrap();
        let v = set.signals.iter().find(|s| s.name == "velocity").unwrap();
        assert_eq!(v.unit, "km/h");
        assert_eq!(v.values, vec![50.0, 50.1, 50.2]);
        let t0 = 23.0 * 3600.0 + 59.0 * 60.0 + 59.9;
        assert!(v.time_s.iter().zip([t0, 86_400.0, 86_400.1]).all(|(a, b)| (a - b).abs() < 1e-6), "{:?}", v.time_s);
        let a = set.signals.iter().find(|s| s.name == "Steer_Angle").unwrap();
        assert_eq!(a.values.len(), 2, "a '-' is no sample");
    }

    #[test]
    fn a_broken_file_is_one_sentence() {
        let no_time = FILE.replace("sats time velocity", "sats clock velocity");
        assert!(vbo_signals(no_time.as_bytes(), "run.vbo").unwrap_err().to_string().contains("no column named time"));
        let bad = FILE.replace("000000.10", "009999.99");
        let e = vbo_signals(bad.as_bytes(), "run.vbo").unwrap_err().to_string();
        assert!(e.starts_with("run.vbo: line 15, column 2 (time): 009999.99 is not a VBOX time"), "{e}");
        assert!(vbo_signals(b"[header]\ntime\n[column names]\ntime\n", "x.vbo").unwrap_err().to_string().contains("no rows"));
    }
}
