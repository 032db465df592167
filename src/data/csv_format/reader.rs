//! The canonical reader: metadata, header and rows of a SteerTune recording file.

use super::rows::{read_meta_block, read_rows, ChannelPlan, TablePlan};
use crate::data::csv_text::{is_blank, line_text, split_fields, split_lines};
use crate::data::recording::{meta_entry_problem, window_problem, DataError, LoadReport};
use crate::data::schema::{canonical_column, Quantity, META_WINDOW_END_S, META_WINDOW_START_S, STEMS};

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
    // Linear in the number of columns: a header of 250,000 columns is checked at once.
    let mut seen: std::collections::HashMap<String, usize> = std::collections::HashMap::with_capacity(header.len());
    for (index, name) in header.iter().enumerate() {
        if name.is_empty() {
            return Err(DataError::at_line(file, line, format!("column {} has no name", index + 1)));
        }
        if let Some(&first) = seen.get(&name.to_ascii_lowercase()) {
            return Err(DataError::at_cell(file, line, index + 1, name, format!("repeats column {}", first + 1)));
        }
        seen.insert(name.to_ascii_lowercase(), index);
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
        // Without a lateral accelerometer the car is fitted on what it has (MODEL.md §15.7); a
        // lat_acc column in a unit not understood is still an error, not a silent loss.
        if matches!(quantity, Quantity::SteerTorque | Quantity::YawRate) || (quantity == Quantity::LatAcc && found.is_empty()) {
            if !found.is_empty() {
                warnings.push(format!("no {} column: expected {expected}{found}; kept as an extra channel", quantity.label()));
            }
        } else {
            return Err(DataError::at_line(file, line, format!("no {} column: expected {expected}{found}", quantity.label())));
        }
    }
    Ok(CanonicalPlan { table: TablePlan { file, header, delimiter: ',', decimal_comma: false, channels, extras }, warnings })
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
