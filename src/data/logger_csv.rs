//! The one reader of logger CSVs (AiM Race Studio exports and any other table): every numeric
//! column becomes a [`Signal`] on the file's time column, and the mapping step
//! (`time_base::build_recording`) picks and converts the channels, as for a CAN log or an MDF4
//! file. The window's column-mapping dialog and the command line read a CSV the same way.
//!
//! - **Time**: the column a mapping's `time_s` entry names (its unit the entry's, else the units
//!   row's, else the name's, `time_ms`, else seconds), or without one the first column whose
//!   name's first word is time, t, timestamp (or the German or French word). A time is a number
//!   or a clock time (`10:15:02.250`, ISO `2024-05-01T10:15:02.250Z`; past midnight the next
//!   day); a cell there that is neither is an error naming line and column.
//! - **Gaps**: an empty cell, a missing trailing field, `NaN`, `inf` or a missing-value word
//!   (`-`, `n/a`, `null`) is no sample: the column keeps its other samples on its own time base,
//!   as a slower channel of a mixed-rate export is, and `build_recording` says where a mapped
//!   signal is interpolated across a gap.
//! - **Text**: a column with any other non-numeric cell is left out, with the first such cell
//!   (line, column, text) in [`SignalSet::unusable`]; mapping it is then that sentence.

use super::csv_text::{
    capped_list, describe_number_problem, is_blank, line_text, parse_number, parse_time_cell, split_fields, split_lines, NumberProblem,
    TimeCell, TimeProblem,
};
use super::layout::{aim_metadata, sniff_layout, FileLayout, LayoutKind};
use super::recording::DataError;
use super::schema::{Quantity, Unit};
use super::signal_map::{Expr, MappedChannel};
use super::signals::{Signal, SignalSet};

/// Words a logger writes into a cell that has no value.
const MISSING_WORDS: [&str; 7] = ["-", "--", "n/a", "na", "null", "none", "nil"];

/// The time column a CSV is read on: its header index, name and unit as written (may be empty).
#[derive(Clone, Debug, PartialEq)]
pub struct TimeColumn {
    pub index: usize,
    pub name: String,
    pub unit: String,
}

/// "Time, GPS Speed, …" for messages, capped so one sentence stays readable.
pub(super) fn column_list(columns: &[String]) -> String {
    capped_list(columns.iter().map(|c| if c.is_empty() { "(unnamed)" } else { c.as_str() }), ", ")
}

/// Header index of `wanted`: exact (trimmed) match first, then case-insensitive.
fn find_column(header: &[String], wanted: &str) -> Result<usize, String> {
    let wanted = wanted.trim();
    let exact: Vec<usize> = (0..header.len()).filter(|&i| header[i].trim() == wanted).collect();
    let found = if exact.is_empty() {
        (0..header.len()).filter(|&i| header[i].trim().to_lowercase() == wanted.to_lowercase()).collect()
    } else {
        exact
    };
    match found.as_slice() {
        [i] => Ok(*i),
        [] => Err(format!("column {wanted:?} is not in the header (columns: {})", column_list(header))),
        many => Err(format!(
            "column {wanted:?} appears {} times in the header (columns {}), so the mapping is ambiguous",
            many.len(),
            many.iter().map(|i| (i + 1).to_string()).collect::<Vec<_>>().join(", ")
        )),
    }
}

/// The time column of `layout`: the one `mapped` names, else found by name (see the module
/// header). The error names the header line.
pub fn time_column(layout: &FileLayout, mapped: Option<&MappedChannel>, source: &str) -> Result<TimeColumn, DataError> {
    let at_header = |m: String| DataError::at_line(source, layout.header_line, m);
    let index = match mapped {
        Some(entry) => {
            // One column, unscaled: a time is not a sum of signals.
            let expr = Expr::parse(&entry.source, &layout.columns).map_err(|e| at_header(format!("the time column: {e}")))?;
            let [term] = expr.terms.as_slice() else {
                return Err(at_header(format!("the time column must be one column, not {:?}", entry.source)));
            };
            if term.coefficient != 1.0 {
                return Err(at_header(format!("the time column must be one column as it is, not {:?}", entry.source)));
            }
            find_column(&layout.columns, &term.signal).map_err(|e| at_header(format!("the mapping's time column: {e}")))?
        }
        None => find_time_column(&layout.columns).ok_or_else(|| {
            at_header(format!(
                "no time column (a column named time, t, timestamp, elapsed time, Zeit or temps); choose one in the mapping (columns: {})",
                column_list(&layout.columns)
            ))
        })?,
    };
    let written = match layout.units.get(index).map(|u| u.trim()).filter(|u| !u.is_empty()) {
        Some(u) => u.to_string(),
        None => unit_from_time_name(&layout.columns[index]),
    };
    let unit = match mapped.map(|m| m.unit.trim()).filter(|u| !u.is_empty()) {
        Some(u) => u.to_string(),
        None => written,
    };
    Ok(TimeColumn { index, name: layout.columns[index].clone(), unit })
}

/// Words that name a time.
const TIME_WORDS: [&str; 6] = ["time", "t", "timestamp", "zeit", "temps", "tiempo"];
/// Words that may stand before a time word in a logger's clock column (`Elapsed Time (ms)`,
/// `Session Time`, `Log Time [s]`); a lap's, a split's or a best time is no clock.
const CLOCK_WORDS: [&str; 10] = ["elapsed", "session", "log", "logger", "record", "recording", "run", "relative", "absolute", "sample"];

/// The clock column of a header: the first whose first word is a time word (`Time [s]`, `Zeit`,
/// `t`), else the first of a clock word and a time word (`Elapsed Time (ms)`).
pub fn find_time_column(columns: &[String]) -> Option<usize> {
    let words: Vec<Vec<String>> = columns.iter().map(|c| super::propose::words(c)).collect();
    let is_time = |w: &str| TIME_WORDS.contains(&w);
    words
        .iter()
        .position(|w| w.first().is_some_and(|f| is_time(f)))
        .or_else(|| words.iter().position(|w| w.len() >= 2 && CLOCK_WORDS.contains(&w[0].as_str()) && is_time(&w[1])))
}

pub(super) fn unit_from_time_name(name: &str) -> String {
    let w = super::propose::words(name);
    match w.last().map(String::as_str) {
        Some("ms") => "ms".into(),
        Some("us") => "us".into(),
        Some("s") | Some("sec") => "s".into(),
        _ => String::new(),
    }
}

/// Every numeric column of a CSV as a signal on its time column (see the module header);
/// `time`: the mapping's `time_s` entry, if it has one.
pub fn csv_signals(bytes: &[u8], source: &str, time: Option<&MappedChannel>) -> Result<SignalSet, DataError> {
    let layout = sniff_layout(bytes, source)?;
    let lines = split_lines(bytes);
    let delimiter = layout.delimiter as char;
    let decimal_comma = delimiter != ',';
    let cols = &layout.columns;
    let tc = time_column(&layout, time, source)?;
    // The unit of numeric times; clock times (`10:00:00.010`) carry their own.
    let unit_error = || {
        DataError::at_cell(
            source,
            layout.units_line.unwrap_or(layout.header_line),
            tc.index + 1,
            &tc.name,
            format!("unknown time unit {:?}; accepted: {}", tc.unit, Quantity::Time.accepted_units()),
        )
    };
    let time_unit = if tc.unit.is_empty() { Some(Unit::Second) } else { Unit::parse(Quantity::Time, &tc.unit) };
    // A clock time without a date that runs back past midnight has started the next day.
    let mut day = 0.0;
    struct Column {
        /// The row (index into `row_time`) of each value.
        rows: Vec<usize>,
        values: Vec<f64>,
        gaps: usize,
        /// First cell that is text: line and why.
        text: Option<(usize, String)>,
    }
    let mut columns: Vec<Column> = (0..cols.len()).map(|_| Column { rows: Vec::new(), values: Vec::new(), gaps: 0, text: None }).collect();
    let (mut blank, mut rows) = (0usize, 0usize);
    // Each row's time as written (SI) and line; the clock is repaired after the last row.
    let (mut row_time, mut row_line): (Vec<f64>, Vec<usize>) = (Vec::new(), Vec::new());
    let lap_index = lap_column(cols, tc.index);
    let mut prev: Option<f64> = None;
    // The zone of the last clock time, and the first change (line, from, to) with their count.
    let mut zone: Option<(Option<i32>, usize)> = None;
    let mut zone_changes: Option<(usize, Option<i32>, Option<i32>)> = None;
    let mut zone_change_count = 0usize;
    // The midnights after each leap second read (`23:59:60`), on the file's scale.
    let mut leap_midnights: Vec<f64> = Vec::new();
    let mut short: Option<(usize, usize)> = None;
    let mut long: Option<(usize, usize)> = None;
    for (i, raw) in lines.iter().enumerate().skip(layout.first_data_line - 1) {
        let line = i + 1;
        if is_blank(raw) {
            blank += 1;
            continue;
        }
        let text = line_text(source, line, raw)?;
        let fields = split_fields(text, delimiter).map_err(|m| DataError::at_line(source, line, m))?;
        if fields.iter().all(|f| f.trim().is_empty()) {
            blank += 1;
            continue;
        }
        let count = |c: &mut Option<(usize, usize)>| *c = Some(c.map_or((line, 1), |(first, n)| (first, n + 1)));
        if fields.len() < cols.len() {
            count(&mut short);
        } else if fields.len() > cols.len() {
            count(&mut long);
        }
        let cell = fields.get(tc.index).map_or("", |f| f.as_str());
        let t = match parse_time_cell(cell, decimal_comma) {
            Ok(TimeCell::Number(t)) => time_unit.ok_or_else(unit_error)?.to_si(t),
            Ok(TimeCell::Clock { seconds, dated, zone_s, leap }) => {
                match zone {
                    Some((z, _)) if z == zone_s => {}
                    Some((from, _)) => {
                        zone_changes.get_or_insert((line, from, zone_s));
                        zone_change_count += 1;
                        zone = Some((zone_s, line));
                    }
                    None => zone = Some((zone_s, line)),
                }
                if !dated && prev.is_some_and(|p| seconds + day < p - 43_200.0) {
                    day += 86_400.0;
                }
                // A leap second is the instant after 23:59:59: it and the stamps from the next
                // midnight on run one second later per leap second before them, on one
                // continuous scale (ISO 8601 / UTC), so none is "not after" the one before.
                let at = seconds + day;
                let shift = |upto: f64| leap_midnights.iter().filter(|&&m| m <= upto).count() as f64;
                if leap {
                    let midnight = at.floor();
                    let before = leap_midnights.iter().filter(|&&m| m < midnight).count() as f64;
                    if !leap_midnights.contains(&midnight) {
                        leap_midnights.push(midnight);
                    }
                    at + before
                } else {
                    at + shift(at)
                }
            }
            Err(TimeProblem::Impossible(m)) => return Err(DataError::at_cell(source, line, tc.index + 1, &tc.name, m)),
            Err(TimeProblem::Number(p)) => {
                return Err(DataError::at_cell(
                    source,
                    line,
                    tc.index + 1,
                    &tc.name,
                    format!("not a time: {}", describe_number_problem(cell, p)),
                ))
            }
        };
        if !t.is_finite() {
            return Err(DataError::at_cell(source, line, tc.index + 1, &tc.name, format!("{cell} is too large a time")));
        }
        prev = Some(t);
        row_time.push(t);
        row_line.push(line);
        rows += 1;
        for (c, col) in columns.iter_mut().enumerate() {
            if c == tc.index || col.text.is_some() {
                continue;
            }
            let cell = fields.get(c).map_or("", |f| f.as_str());
            match parse_number(cell, decimal_comma) {
                Ok(v) => {
                    col.rows.push(rows - 1);
                    col.values.push(v);
                }
                Err(NumberProblem::Empty | NumberProblem::NotFinite) => col.gaps += 1,
                Err(NumberProblem::NotANumber) if MISSING_WORDS.contains(&cell.trim().to_ascii_lowercase().as_str()) => col.gaps += 1,
                Err(p) => {
                    col.text = Some((line, describe_number_problem(cell, p)));
                    (col.rows, col.values) = (Vec::new(), Vec::new());
                }
            }
        }
    }
    if rows == 0 {
        return Err(DataError::in_file(source, "header only, no data rows"));
    }
    // A lap column counts laps only where it holds a whole number in every row.
    let laps: Option<Vec<f64>> = lap_index.and_then(|c| {
        let col = &columns[c];
        (col.text.is_none() && col.values.len() == rows && col.values.iter().all(|v| v.fract() == 0.0)).then(|| col.values.clone())
    });
    let clock = super::clock::repair(&row_time, laps.as_deref(), &|r| row_line[r]).ok_or_else(|| {
        DataError::at_cell(
            source,
            row_line[0],
            tc.index + 1,
            &tc.name,
            format!("the time never moves forward from one row to the next (the first row is stamped {} s)", row_time[0]),
        )
    })?;
    let mut set = SignalSet::new(source);
    for n in &clock.notes {
        set.warnings.push(format!("{source}: column {} ({}): {n}", tc.index + 1, tc.name));
    }
    set.metadata = if layout.kind == LayoutKind::Aim { aim_metadata(&layout.metadata) } else { layout.metadata.clone() };
    if blank > 0 {
        set.warnings.push(format!("{source}: skipped {blank} blank lines among the data"));
    }
    if let Some((line, from, to)) = zone_changes {
        let name = |z: Option<i32>| {
            z.map_or("no zone".to_string(), |z| {
                format!("{}{:02}:{:02}", if z < 0 { '-' } else { '+' }, z.abs() / 3600, z.abs() % 3600 / 60)
            })
        };
        set.warnings.push(format!(
            "{source}: column {} ({}): the time zone changes {zone_change_count} time(s), first on line {line} from {} to {}; every stamp with a zone is read in UTC, so the clock runs on",
            tc.index + 1,
            tc.name,
            name(from),
            name(to)
        ));
    }
    if !leap_midnights.is_empty() {
        set.warnings.push(format!(
            "{source}: column {} ({}): {} leap second(s) (23:59:60) read as the instants they are; the stamps after each run one second later",
            tc.index + 1,
            tc.name,
            leap_midnights.len()
        ));
    }
    if let Some((first, n)) = short {
        set.warnings.push(format!(
            "{source}: {n} rows have fewer fields than the header's {} (the first on line {first}); their missing cells are gaps",
            cols.len()
        ));
    }
    if let Some((first, n)) = long {
        set.warnings.push(format!(
            "{source}: {n} rows have more fields than the header's {} (the first on line {first}); the extra fields were ignored",
            cols.len()
        ));
    }
    let mut left_out: Vec<String> = Vec::new();
    for (c, (name, col)) in cols.iter().zip(columns).enumerate() {
        if c == tc.index {
            continue;
        }
        let why = match (&col.text, col.values.len()) {
            (Some((line, why)), _) => format!("line {line}, column {}: {why}", c + 1),
            (None, 0) => format!("column {} has no numeric sample", c + 1),
            (None, _) => {
                let unit = layout.units.get(c).map_or("", |u| u.trim()).to_string();
                // An unnamed column is named by its place, so a mapping can still pick it.
                let name = if name.trim().is_empty() { format!("column {}", c + 1) } else { name.clone() };
                let (time_s, values) = on_samples(&clock, &col.rows, &col.values);
                set.signals.push(Signal { name, unit, time_s, values, ..Signal::default() });
                continue;
            }
        };
        left_out.push(format!("{} ({why})", if name.is_empty() { "(unnamed)" } else { name }));
        set.unusable.push((name.clone(), why));
    }
    if !left_out.is_empty() {
        set.warnings.push(format!("{source}: left out non-numeric columns: {}", capped_list(left_out.iter(), "; ")));
    }
    Ok(set)
}

/// A column counting laps or segments (`Lap`, `Lap Number`, `Segment`, `Runde`, `Tour`): where
/// its value changes a logger's clock may restart.
fn lap_column(columns: &[String], time: usize) -> Option<usize> {
    columns.iter().enumerate().position(|(i, c)| {
        let w = super::propose::words(c);
        i != time
            && matches!(w.first().map(String::as_str), Some("lap" | "segment" | "runde" | "tour" | "session"))
            && w.iter().skip(1).all(|x| matches!(x.as_str(), "number" | "no" | "nr" | "index" | "count" | "id"))
    })
}

/// A column's values on the repaired clock: in time order, the rows of one stamp merged into their
/// mean.
pub(super) fn on_samples(clock: &super::clock::Repaired, rows: &[usize], values: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut pairs: Vec<(usize, f64)> = rows.iter().map(|&r| clock.sample_of_row[r]).zip(values.iter().copied()).collect();
    if !pairs.windows(2).all(|w| w[0].0 <= w[1].0) {
        pairs.sort_by_key(|p| p.0);
    }
    let (mut t, mut v) = (Vec::with_capacity(pairs.len()), Vec::with_capacity(pairs.len()));
    let mut k = 0;
    while k < pairs.len() {
        let (sample, mut sum, mut count) = (pairs[k].0, 0.0, 0.0);
        while k < pairs.len() && pairs[k].0 == sample {
            sum += pairs[k].1;
            count += 1.0;
            k += 1;
        }
        t.push(clock.time_s[sample]);
        v.push(sum / count);
    }
    (t, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(source: &str, unit: &str) -> MappedChannel {
        MappedChannel { source: source.into(), unit: unit.into(), inverted: false, confidence: 1.0, reason: String::new() }
    }

    #[test]
    fn gaps_are_missing_samples_and_text_leaves_a_column_out() {
        let text = "time,a,b,c\n0,1,x,5\n0.1,,2,NaN\n0.2,3,4\n0.3,n/a,5,6\n";
        let set = csv_signals(text.as_bytes(), "g.csv", None).unwrap();
        let a = set.signals.iter().find(|s| s.name == "a").unwrap();
        assert_eq!((a.time_s.as_slice(), a.values.as_slice()), (&[0.0, 0.2][..], &[1.0, 3.0][..]));
        let c = set.signals.iter().find(|s| s.name == "c").unwrap();
        assert_eq!(c.time_s, [0.0, 0.3]);
        assert!(set.signals.iter().all(|s| s.name != "b"));
        assert_eq!(set.unusable, [("b".to_string(), "line 2, column 3: \"x\" is not a number".to_string())]);
        assert!(set.warnings.iter().any(|w| w.contains("1 rows have fewer fields") && w.contains("line 4")), "{:?}", set.warnings);
    }

    #[test]
    fn clock_times_are_seconds_and_cross_midnight() {
        let text = "Time,v\n23:59:59.990,1\n23:59:59.995,2\n00:00:00.000,3\n00:00:00.005,4\n";
        let set = csv_signals(text.as_bytes(), "c.csv", None).unwrap();
        let t = &set.signals[0].time_s;
        let steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(steps.iter().all(|d| (d - 0.005).abs() < 1e-6), "{steps:?}");
        // With the date (and a zone every row shares), the day comes from the date.
        let text = "timestamp;v\n2024-02-29T23:59:59,990Z;1\n2024-03-01T00:00:00,010Z;2\n";
        let set = csv_signals(text.as_bytes(), "c.csv", None).unwrap();
        let t = &set.signals[0].time_s;
        assert!((t[1] - t[0] - 0.02).abs() < 1e-6, "{t:?}");
        assert!((t[0] - (19_782.0 * 86_400.0 + 86_399.99)).abs() < 1e-3, "2024-02-29 is day 19782 since 1970: {}", t[0]);
        // A units row that says hh:mm:ss does not matter for clock times; a clock time that is
        // not one is an error at its cell.
        let text = "Time,v\nhh:mm:ss,km/h\n10:00:00.0,1\n10:00:00.5,2\n10:00:61.5,2\n";
        let e = csv_signals(text.as_bytes(), "c.csv", None).unwrap_err().to_string();
        assert!(e.contains("line 5") && e.contains("not a time"), "{e}");
    }

    #[test]
    fn the_mapping_names_the_time_column_and_its_unit() {
        let text = "stamp,v\n0,1\n10,2\n20,3\n";
        let e = csv_signals(text.as_bytes(), "m.csv", None).unwrap_err().to_string();
        assert!(e.contains("m.csv") && e.contains("line 1") && e.contains("no time column"), "{e}");
        let set = csv_signals(text.as_bytes(), "m.csv", Some(&entry("stamp", "ms"))).unwrap();
        assert_eq!(set.signals[0].time_s, [0.0, 0.01, 0.02]);
        let e = csv_signals(text.as_bytes(), "m.csv", Some(&entry("stamp", "h"))).unwrap_err().to_string();
        assert!(e.contains("unknown time unit \"h\""), "{e}");
        let e = csv_signals(text.as_bytes(), "m.csv", Some(&entry("stamp + v", ""))).unwrap_err().to_string();
        assert!(e.contains("must be one column"), "{e}");
        let e = csv_signals(b"time,v\n0,1\n0.1,2\nabc,3\n", "m.csv", None).unwrap_err().to_string();
        assert!(e.contains("line 4") && e.contains("column 1") && e.contains("not a time"), "{e}");
    }
}

#[cfg(test)]
mod clock_proptests {
    use super::super::csv_text::parse_time_cell;
    use proptest::prelude::*;

    proptest! {
        /// Any text is a time, or not, without a panic (multi-byte characters where digits
        /// belong among them).
        #[test]
        fn any_cell_parses_or_not(cell in "[0-9T:.,+Zé -]{0,30}", comma in any::<bool>()) {
            let _ = parse_time_cell(&cell, comma);
        }
    }
}
