//! Preset files from the window: open, save (atomic, `Preset::save`), save as, export JSON and the
//! flat table for porting to another simulator (`Preset::flat_table_csv`), with provenance.

use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::data::atomic_write;
use crate::model::Params;
use crate::preset::{Preset, BUNDLED};

/// Where the current parameters came from.
#[derive(Clone, Debug)]
pub struct PresetSource {
    pub preset: Preset,
    /// The file it was read from or last saved to; None for a bundled preset.
    pub path: Option<PathBuf>,
}

impl PresetSource {
    pub fn bundled(name: &str) -> Result<(PresetSource, Vec<String>), String> {
        let text = BUNDLED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).ok_or_else(|| format!("no bundled preset named '{name}'"))?;
        let (preset, w) = Preset::parse(text, &format!("bundled preset {name}")).map_err(|e| e.to_string())?;
        Ok((PresetSource { preset, path: None }, w))
    }

    /// A session or command-line reference: bundled name or path.
    pub fn resolve(name_or_path: &str) -> Result<(PresetSource, Vec<String>), String> {
        if BUNDLED.iter().any(|(n, _)| *n == name_or_path) {
            return Self::bundled(name_or_path);
        }
        Self::open(Path::new(name_or_path))
    }

    pub fn open(path: &Path) -> Result<(PresetSource, Vec<String>), String> {
        let (preset, w) = Preset::load(path).map_err(|e| e.to_string())?;
        Ok((PresetSource { preset, path: Some(path.to_path_buf()) }, w))
    }

    /// What the session stores to find it again.
    pub fn reference(&self) -> String {
        match &self.path {
            Some(p) => p.display().to_string(),
            None => self.preset.name.clone(),
        }
    }

    pub fn is_bundled(&self) -> bool {
        self.path.is_none()
    }
}

/// Today's date (UTC) as YYYY-MM-DD, from the system clock (no calendar crate needed).
pub fn today() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let days = (secs / 86_400) as i64;
    // Howard Hinnant's civil-from-days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}

/// The fit the window's parameters came from ("Use the fitted car"): what it did, and the
/// parameters it gave, so later hand edits are told apart from it.
#[derive(Clone, Debug)]
pub struct FitOrigin {
    /// `HoldoutFit::provenance`.
    pub record: Value,
    pub params: Params,
}

/// The preset to write: current parameters, named after the file, with provenance (what it was
/// based on, what changed, the runs it was compared with, the date, what was fitted and what was
/// edited by hand after).
pub fn build(name: &str, params: &Params, base: &PresetSource, source_runs: &[String], fit: Option<&FitOrigin>) -> Preset {
    let changed = crate::preset::changes_from(params, &base.preset.params);
    let edited_after = fit.map(|f| crate::preset::changes_from(params, &f.params));
    let description = match (fit, &edited_after) {
        (Some(f), Some(after)) => {
            let what = f.record["what"].as_str().unwrap_or("fitted");
            let edits = if after.is_empty() { String::new() } else { format!(", then {} parameter(s) edited by hand", after.len()) };
            let effects = f.record["effects"]
                .as_array()
                .filter(|e| !e.is_empty())
                .map_or(String::new(), |e| format!(" with {}", e.iter().filter_map(|v| v.as_str()).collect::<Vec<_>>().join(", ")));
            format!("{}{effects} {what}{edits}", base.preset.name)
        }
        _ if changed.is_empty() => format!("{} (unchanged)", base.preset.name),
        _ => format!("{} with {} parameter(s) edited in SteerTune", base.preset.name, changed.len()),
    };
    let mut p = Preset::new(name, &description, *params);
    let prov = &mut p.provenance;
    prov.insert("made_with".into(), json!(format!("SteerTune {} (window)", env!("CARGO_PKG_VERSION"))));
    prov.insert("date".into(), json!(today()));
    prov.insert("based_on".into(), json!(base.reference()));
    prov.insert("changed_parameters".into(), Value::Object(changed));
    match (fit, edited_after) {
        (Some(f), Some(after)) => {
            prov.insert("fitted".into(), f.record.clone());
            prov.insert("edited_after_fit".into(), Value::Object(after));
        }
        _ => {
            prov.insert("fitted".into(), json!("nothing fitted: parameters edited by hand in the window"));
        }
    }
    prov.insert("source_runs".into(), json!(source_runs));
    if !base.preset.provenance.is_empty() {
        prov.insert("based_on_provenance".into(), Value::Object(base.preset.provenance.clone()));
    }
    p
}

/// The name a preset saved to `path` gets: its file stem.
pub fn name_for(path: &Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "preset".into())
}

/// Write the flat table atomically.
pub fn export_flat(preset: &Preset, path: &Path) -> Result<(), String> {
    atomic_write(path, preset.flat_table_csv().as_bytes()).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// Add `.json` / `.csv` when the user typed a bare name.
pub fn with_extension(path: PathBuf, ext: &str) -> PathBuf {
    if path.extension().is_some() {
        path
    } else {
        path.with_extension(ext)
    }
}
