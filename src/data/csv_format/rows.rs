//! The canonical reader's row engine: a table's data rows into a
//! [`Recording`] by a [`TablePlan`], and the `# key: value` metadata block before a header.

use crate::data::csv_text::{describe_number_problem, line_list, line_text, parse_number, split_fields};
use crate::data::recording::{plural, sanitize_meta, DataError, LoadReport, Recording};
use crate::data::schema::{Quantity, Unit, FORMAT_KEY, FORMAT_VERSION};

/// A header column that feeds one of the recording's fixed channels.
pub(in crate::data) struct ChannelPlan {
    pub index: usize,
    pub quantity: Quantity,
    pub unit: Unit,
    pub invert: bool,
}

/// How to turn the data rows of a table into a [`Recording`].
pub(in crate::data) struct TablePlan<'a> {
    pub file: &'a str,
    pub header: Vec<String>,
    pub delimiter: char,
    pub decimal_comma: bool,
    /// Exactly one each for time, speed, steering angle and lateral acceleration.
    pub channels: Vec<ChannelPlan>,
    /// Other columns: header index and the name to store them under. A canonical file promises
    /// numeric extras, so a bad cell there is an error like any other.
    pub extras: Vec<(usize, String)>,
}

enum Slot {
    Ignored,
    Channel(usize),
    Extra(usize),
}

struct ExtraColumn {
    name: String,
    values: Vec<f64>,
}

/// Reads rows from `first_index` (0-based into `lines`) to the end of the file.
pub(in crate::data) fn read_rows(lines: &[&[u8]], first_index: usize, plan: &TablePlan) -> Result<LoadReport, DataError> {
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
    let mut extras: Vec<ExtraColumn> = plan.extras.iter().map(|(_, name)| ExtraColumn { name: name.clone(), values: Vec::new() }).collect();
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
                    let v = parse_number(field, plan.decimal_comma).map_err(|p| cell_error(describe_number_problem(field, p)))?;
                    extras[k].values.push(v);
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
    let mut rec = Recording::new(file);
    for (ch, vals) in plan.channels.iter().zip(values) {
        match ch.quantity {
            Quantity::Time => rec.time_s = vals,
            Quantity::Speed => rec.speed_mps = vals,
            Quantity::SteerAngle => rec.steer_angle_rad = vals,
            Quantity::LatAcc => rec.lat_acc_mps2 = Some(vals),
            Quantity::SteerTorque => rec.steer_torque_nm = Some(vals),
            Quantity::YawRate => rec.yaw_rate_radps = Some(vals),
            // Not canonical columns (`CANONICAL_COLUMNS`): kept as the extras they are.
            Quantity::SystemSteering | Quantity::SystemTorque => {}
        }
    }
    rec.extra = extras.into_iter().map(|e| (e.name, e.values)).collect();
    warnings.extend(crate::data::recording::missing_response_note(&rec));
    Ok(LoadReport { recording: rec, warnings, skipped_rows: blank_lines.len() })
}

/// `# key: value` lines before the header, with their line numbers.
pub(in crate::data) struct MetaBlock {
    pub entries: Vec<(String, String, usize)>,
    /// The `# steertune-recording: 1` line was present.
    pub has_marker: bool,
    pub header_index: Option<usize>,
    pub warnings: Vec<String>,
}

/// Collects the metadata lines and finds the header (first other non-blank line).
pub(in crate::data) fn read_meta_block(lines: &[&[u8]], file: &str) -> Result<MetaBlock, DataError> {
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
