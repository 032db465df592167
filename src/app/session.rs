//! The session: what the window restores on the next start (loaded files, preset and parameter
//! edits, view state, remembered column mappings). Stored as JSON in the user's config folder,
//! written atomically (`data::atomic_write`), so a crash mid-save never leaves a broken file.
//! The file format is [`Session`]; [`capture`], [`restore_saved`] and [`autosave`] move it in and
//! out of the [`App`] through its public state and `App::load_runs`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::data::{atomic_write, ColumnMapping};
use crate::model::PARAMS;

use super::params_panel::History;
use super::presets::PresetSource;
use super::runs::LoadedRun;
use super::views::View;
use super::App;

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
    /// The car flow's held-out share of each run, %.
    #[serde(default = "default_holdout")]
    pub holdout_pct: f64,
}

fn default_holdout() -> f64 {
    super::views::car_flow::DEFAULT_HOLDOUT_PCT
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
            holdout_pct: default_holdout(),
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
        match crate::data::bounded::read_bounded_text(path, crate::data::bounded::MAX_JSON_BYTES, "a session") {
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

/// The session file of a window: its path (None: no session, as in most tests), the session last
/// written or read there, and when it was written.
pub struct Store {
    path: Option<PathBuf>,
    saved: Option<Session>,
    last_save: Instant,
}

impl Store {
    pub fn new(path: Option<PathBuf>) -> Store {
        Store { path, saved: None, last_save: Instant::now() }
    }

    /// How notices name the file.
    fn name(&self) -> String {
        self.path.as_ref().map_or("the saved session".into(), |p| p.display().to_string())
    }
}

/// The window's state as a session.
pub fn capture(app: &App) -> Session {
    let params = PARAMS.iter().map(|d| (d.name.to_string(), app.params[d.id])).collect();
    Session {
        version: 1,
        runs: app.runs.runs.iter().map(LoadedRun::state).collect(),
        preset: app.base.reference(),
        params,
        view: app.view,
        selected: app.selected_run().map(|r| r.path.clone()),
        mappings: app.mappings.clone(),
        holdout_pct: app.car_flow.holdout_pct,
    }
}

/// Restore the saved session, if there is one (its runs only when `with_runs`: files on the
/// command line replace them). False when there was none; an unreadable file is a problem listed
/// in the runs panel and the window starts fresh.
pub fn restore_saved(app: &mut App, with_runs: bool) -> bool {
    let Some(path) = app.store.path.clone() else { return false };
    match Session::load(&path) {
        Ok(Some(s)) => {
            restore(app, &s, with_runs);
            app.store.saved = Some(s);
            true
        }
        Ok(None) => false,
        Err(e) => {
            app.problems.push(e);
            false
        }
    }
}

/// Put a session's preset, parameters, view and mappings into the window and start loading its
/// runs. Parameters this version does not know are named in a notice, never dropped silently.
pub fn restore(app: &mut App, s: &Session, with_runs: bool) {
    match PresetSource::resolve(&s.preset) {
        Ok((p, _)) => app.base = p,
        Err(e) => app.problems.push(format!("the session's preset could not be restored: {e}")),
    }
    let mut params = app.base.preset.params;
    let mut unknown = Vec::new();
    for (name, v) in &s.params {
        match PARAMS.iter().find(|d| d.name == name) {
            Some(d) => params[d.id] = *v,
            None => unknown.push(name.as_str()),
        }
    }
    if !unknown.is_empty() {
        let file = app.store.name();
        app.notify(
            format!(
                "{file}: unknown parameter(s) {} ignored (not parameters of this version); the other values were restored",
                unknown.join(", ")
            ),
            true,
        );
    }
    app.params = params;
    app.history = History::new(params);
    app.view = s.view;
    app.car_flow.set_holdout(s.holdout_pct);
    app.mappings = s.mappings.clone();
    if with_runs {
        app.load_runs(&s.runs, s.selected.clone());
    }
}

/// Save the session if it changed (at most once a second; always when `force`).
pub fn autosave(app: &mut App, force: bool) {
    let Some(path) = app.store.path.clone() else { return };
    // While files are still loading the run list is incomplete: do not overwrite the session.
    if app.loading() && !force {
        return;
    }
    if !force && app.store.last_save.elapsed() < Duration::from_secs(1) {
        return;
    }
    let s = capture(app);
    if app.store.saved.as_ref() == Some(&s) {
        return;
    }
    app.store.last_save = Instant::now();
    match s.save(&path) {
        Ok(()) => app.store.saved = Some(s),
        Err(e) => app.notify(e, true),
    }
}
