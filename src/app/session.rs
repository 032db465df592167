//! The session: what the window restores on the next start (loaded files, preset and parameter
//! edits, view state, remembered column mappings). Stored as JSON in the user's config folder,
//! written atomically (`data::atomic_write`), so a crash mid-save never leaves a broken file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::data::{atomic_write, ColumnMapping};

use super::views::View;

pub const SESSION_FILE: &str = "session.json";
/// Overrides the config folder (tests, portable installs).
pub const CONFIG_ENV: &str = "STEERTUNE_CONFIG_DIR";

/// Per-file state of a loaded run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    pub path: PathBuf,
    #[serde(default)]
    pub hidden: bool,
    /// Metric window [start, end] s chosen by the user.
    #[serde(default)]
    pub trim: Option<(f64, f64)>,
    /// For files read through a column mapping: the mapping's layout key and the test conditions
    /// the user typed (logger files do not carry them).
    #[serde(default)]
    pub mapped: Option<MappedInfo>,
    /// For CAN logs and MDF4 files: the DBC and the signal mapping chosen in the signal picker.
    #[serde(default)]
    pub signals: Option<SignalChoice>,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SignalChoice {
    pub dbc: Option<PathBuf>,
    pub mapping: crate::data::signal_map::SignalMapping,
    pub car: String,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MappedInfo {
    pub layout_key: String,
    pub car: String,
    pub cone_distance_m: Option<f64>,
    pub cone_offset_m: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Session {
    pub version: u32,
    pub runs: Vec<RunState>,
    /// Bundled preset name or path of the preset file the parameters came from.
    pub preset: String,
    /// Current parameter values by name (edits on top of the preset).
    pub params: BTreeMap<String, f64>,
    pub view: View,
    /// Path of the selected run.
    pub selected: Option<PathBuf>,
    /// Remembered column mappings by layout key.
    pub mappings: BTreeMap<String, ColumnMapping>,
}

impl Default for Session {
    fn default() -> Self {
        Session {
            version: 1,
            runs: Vec::new(),
            preset: "paper-nominal".into(),
            params: BTreeMap::new(),
            view: View::default(),
            selected: None,
            mappings: BTreeMap::new(),
        }
    }
}

impl Session {
    /// `$STEERTUNE_CONFIG_DIR`, else `$XDG_CONFIG_HOME/steertune`, else `~/.config/steertune`
    /// (`%APPDATA%\steertune` on Windows).
    pub fn default_path() -> Option<PathBuf> {
        let env = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
        let dir = env(CONFIG_ENV)
            .or_else(|| env("XDG_CONFIG_HOME").map(|d| d.join("steertune")))
            .or_else(|| env("APPDATA").map(|d| d.join("steertune")))
            .or_else(|| env("HOME").map(|d| d.join(".config/steertune")))?;
        Some(dir.join(SESSION_FILE))
    }

    /// Ok(None) when there is no session yet; Err with a sentence when the file is unreadable
    /// (the window then starts fresh and says so).
    pub fn load(path: &Path) -> Result<Option<Session>, String> {
        match std::fs::read_to_string(path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| format!("{}: line {}: the saved session is not readable ({e}); starting a new one", path.display(), e.line())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(format!("{}: cannot read the saved session: {e}", path.display())),
        }
    }

    pub fn save(&self, path: &Path) -> Result<(), String> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the config folder: {e}", dir.display()))?;
        }
        let text = serde_json::to_string_pretty(self).map_err(|e| format!("cannot serialise the session: {e}"))? + "\n";
        atomic_write(path, text.as_bytes()).map_err(|e| format!("{}: cannot save the session: {e}", path.display()))
    }
}
