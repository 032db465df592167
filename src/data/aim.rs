//! AiM Race Studio CSV exports: the header block becomes metadata (`car` from `Vehicle`, every
//! field kept as `aim_*`), the channels are read through the guessed mapping.

use super::column_mapping::{column_list, guess_roles, read_mapped, ColumnMapping};
use super::layout::{sniff_layout, LayoutKind};
use super::recording::{DataError, LoadReport};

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
