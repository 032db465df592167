//! AiM Race Studio CSV exports: the header block becomes metadata (`car` from `Vehicle`, every
//! field kept as `aim_*`), the channels are read through the guessed mapping.

use super::column_mapping::{column_list, guess_roles, read_mapped, ColumnMapping};
use super::layout::{sniff_layout, LayoutKind};
use super::recording::{sanitize_meta, DataError, LoadReport};
use super::schema::META_CAR;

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
