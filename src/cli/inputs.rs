//! The inputs every command that reads recordings accepts: canonical CSVs, AiM and other CSVs,
//! MDF4 files, raw CAN logs with `--dbc`, plus `--map/--mapping/--invert/--car`. Loading goes
//! through `data::import`, so a `.log` reads the same in `metrics`, `fit`, `diagnose`, `tune`,
//! `replay` and the window as in `import`.

use std::path::{Path, PathBuf};

use clap::Args;

use crate::data::import::{import, ImportOptions, Imported};
use crate::data::signal_map::SignalMapping;
use crate::data::Recording;

#[derive(Args, Debug, Clone, Default)]
pub struct InputArgs {
    /// DBC file decoding raw CAN logs (candump -l `.log`, Vector `.asc`); repeatable, the
    /// messages of each added (a car's own and an assistance system's). Without it, the `.dbc`
    /// files next to the log are used.
    #[arg(long, value_name = "FILE.dbc")]
    pub dbc: Vec<PathBuf>,
    /// Map a channel: CHANNEL=EXPR, e.g. `steer_angle_deg=STEER_ANGLE+STEER_FRACTION`,
    /// `lat_acc_mps2=-KINEMATICS.ACCEL_Y`. CHANNEL: speed_kmh, speed_mps, steer_angle_deg,
    /// steer_angle_rad, steer_torque_nm, steer_torque_raw, lat_acc_g, lat_acc_mps2, yaw_rate_dps,
    /// and for a CSV time_s (its time column, in the unit its units row or name gives, else s).
    /// Unmapped channels are proposed from names, units and values. Repeatable.
    #[arg(long = "map", value_name = "CHANNEL=EXPR")]
    pub maps: Vec<String>,
    /// A saved mapping (the `mapping` object of `import --json`).
    #[arg(long, value_name = "FILE.json")]
    pub mapping: Option<PathBuf>,
    /// Flip the sign of a channel after mapping (e.g. `lat_acc` when the plausibility check says
    /// it is inverted). Repeatable.
    #[arg(long = "invert", value_name = "CHANNEL")]
    pub invert: Vec<String>,
    /// Car name stored in the recordings' metadata.
    #[arg(long)]
    pub car: Option<String>,
    /// Keep a channel's sign even when speed, yaw rate and angle agree that it is inverted (by
    /// default such a channel is flipped to ISO 8855, with a note).
    #[arg(long)]
    pub keep_sign: bool,
}

impl InputArgs {
    /// The library options for one input file (finding a DBC next to a log if none is given).
    pub fn options_for(&self, path: &Path) -> Result<ImportOptions, String> {
        let mut o =
            ImportOptions { invert: self.invert.clone(), car: self.car.clone(), fix_sign: !self.keep_sign, ..ImportOptions::default() };
        for m in &self.maps {
            o.maps.push(ImportOptions::parse_map(m)?);
        }
        if let Some(f) = &self.mapping {
            o.mapping = Some(SignalMapping::load(f).map_err(|e| e.to_string())?);
        }
        let dbcs = if self.dbc.is_empty() { crate::data::import::dbcs_next_to(path) } else { self.dbc.clone() };
        o.dbc = dbcs.first().cloned();
        o.more_dbc = dbcs.into_iter().skip(1).collect();
        Ok(o)
    }
}

/// A file name that is not UTF-8 is shown (and written in `--json`) with U+FFFD for its
/// undecodable bytes; say so once per such name, so nobody takes the shown name for the file's.
fn note_if_not_utf8(path: &Path) {
    if path.to_str().is_none() {
        eprintln!("note: the file name {} is not UTF-8; messages and --json show its undecodable bytes as U+FFFD", path.display());
    }
}

/// Imports one input; loader notes and plausibility warnings go to stderr.
pub fn import_one(path: &Path, inputs: &InputArgs) -> Result<Imported, String> {
    note_if_not_utf8(path);
    let opts = inputs.options_for(path)?;
    let imp = import(path, &opts).map_err(|e| e.to_string())?;
    for n in &imp.notes {
        eprintln!("note: {n}");
    }
    for w in &imp.warnings {
        eprintln!("warning: {}: {}", imp.recording.source, w.message);
    }
    Ok(imp)
}

/// Imports one drive (one input, or the CAN logs of one drive read together,
/// `data::import::drives`); notes and warnings go to stderr.
pub fn import_drive(paths: &[PathBuf], inputs: &InputArgs) -> Result<Imported, String> {
    let Some(first) = paths.first() else { return Err("no input given".into()) };
    paths.iter().for_each(|p| note_if_not_utf8(p));
    let opts = inputs.options_for(first)?;
    let imp = crate::data::import::import_drive(paths, &opts).map_err(|e| e.to_string())?;
    for n in &imp.notes {
        eprintln!("note: {n}");
    }
    for w in &imp.warnings {
        eprintln!("warning: {}: {}", imp.recording.source, w.message);
    }
    Ok(imp)
}

/// Loads the recordings of `paths`: one per drive (`data::import::drives`: a car's CAN log and the
/// log of what an assistance computer sent beside it are one recording).
/// A folder among `paths` stands for the recordings in it (`data::files`).
pub fn load_recordings(paths: &[PathBuf], inputs: &InputArgs) -> Result<Vec<Recording>, String> {
    let paths = expand(paths)?;
    crate::data::import::drives(&paths).iter().map(|g| import_drive(g, inputs).map(|i| i.recording)).collect()
}

/// Files of `paths`, folders walked (`data::files`); a folder that cannot be read or holds no
/// recording is the error, what was left out on purpose a note on stderr.
pub fn expand(paths: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let l = crate::data::files::expand(paths);
    if let Some(p) = l.problems.into_iter().next() {
        return Err(p);
    }
    for n in &l.notes {
        eprintln!("note: {n}");
    }
    Ok(l.files)
}

/// One recording.
pub fn load_recording(path: &Path, inputs: &InputArgs) -> Result<Recording, String> {
    import_one(path, inputs).map(|i| i.recording)
}
