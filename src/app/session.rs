//! The session: what the window restores on the next start (loaded files, preset and parameter
//! edits, view state, remembered column mappings). Stored as JSON in the user's config folder,
//! written atomically (`data::atomic_write`), so a crash mid-save never leaves a broken file.
//! The file format is [`Session`]; [`capture`], [`restore_saved`] and [`autosave`] move it in and
//! out of the [`Workbench`] (with the window's view and the car flow's hold-out, which [`Window`]
//! carries) and start loading its runs through `Workbench::load_runs`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::data::atomic_write;
use crate::data::signal_map::{from_column_mapping_json, SignalMapping};
use crate::model::PARAMS;

use super::history::History;
use super::presets::PresetSource;
use super::runs::{LoadedRun, RunState};
use super::views::View;
use super::workbench::Workbench;

pub const SESSION_FILE: &str = "session.json";
/// Overrides the config folder (tests, portable installs).
pub const CONFIG_ENV: &str = "STEERTUNE_CONFIG_DIR";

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
    /// Remembered CSV mappings by layout key (see [`Remembered`]).
    #[serde(default)]
    pub mappings: Remembered,
    /// The car flow's held-out share of each run, %.
    #[serde(default = "default_holdout")]
    pub holdout_pct: f64,
}

/// Remembered CSV mappings by layout key, as a session holds them. A session of an older
/// SteerTune holds column mappings there, which read as the mappings they meant; an entry that is
/// neither is left out and its layout named in `unreadable` (the window says so, and its files
/// ask for their columns again) rather than losing the whole session.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Remembered {
    pub mappings: BTreeMap<String, SignalMapping>,
    /// Layout keys whose entry could not be read; not written back.
    pub unreadable: Vec<String>,
}

impl Serialize for Remembered {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.mappings.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Remembered {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let mut out = Remembered::default();
        for (key, v) in BTreeMap::<String, serde_json::Value>::deserialize(d)? {
            let m =
                from_column_mapping_json(&v).or_else(|| serde_json::from_value::<SignalMapping>(v).ok().filter(|m| m.validate().is_ok()));
            match m {
                Some(m) => {
                    out.mappings.insert(key, m);
                }
                None => out.unreadable.push(key),
            }
        }
        Ok(out)
    }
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
            mappings: Remembered::default(),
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

/// What a session holds beyond the workbench: the shown view and the car flow's hold-out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Window {
    pub view: View,
    pub holdout_pct: f64,
}

/// The window's state as a session.
pub fn capture(wb: &Workbench, w: Window) -> Session {
    let params = PARAMS.iter().map(|d| (d.name.to_string(), wb.params[d.id])).collect();
    Session {
        version: 1,
        runs: wb.runs.runs.iter().map(LoadedRun::state).collect(),
        preset: wb.base.reference(),
        params,
        view: w.view,
        selected: wb.selected_run().map(|r| r.path.clone()),
        mappings: Remembered { mappings: wb.mappings.clone(), unreadable: Vec::new() },
        holdout_pct: w.holdout_pct,
    }
}

/// Restore the saved session, if there is one (its runs only when `with_runs`: files on the
/// command line replace them). None when there was none; an unreadable file is a problem listed
/// in the runs panel and the window starts fresh.
pub fn restore_saved(store: &mut Store, wb: &mut Workbench, with_runs: bool) -> Option<Window> {
    let path = store.path.clone()?;
    match Session::load(&path) {
        Ok(Some(s)) => {
            let w = restore(store, wb, &s, with_runs);
            store.saved = Some(s);
            Some(w)
        }
        Ok(None) => None,
        Err(e) => {
            wb.problems.push(e);
            None
        }
    }
}

/// Put a session's preset, parameters and mappings into the workbench and start loading its
/// runs; the view and hold-out come back for the window. Parameters this version does not know
/// are named in a notice, never dropped silently.
pub fn restore(store: &Store, wb: &mut Workbench, s: &Session, with_runs: bool) -> Window {
    match PresetSource::resolve(&s.preset) {
        Ok((p, _)) => wb.base = p,
        Err(e) => wb.problems.push(format!("the session's preset could not be restored: {e}")),
    }
    let mut params = wb.base.preset.params;
    let mut unknown = Vec::new();
    for (name, v) in &s.params {
        match PARAMS.iter().find(|d| d.name == name) {
            Some(d) => params[d.id] = *v,
            None => unknown.push(name.as_str()),
        }
    }
    if !unknown.is_empty() {
        let file = store.name();
        wb.notify(
            format!(
                "{file}: unknown parameter(s) {} ignored (not parameters of this version); the other values were restored",
                unknown.join(", ")
            ),
            true,
        );
    }
    wb.params = params;
    wb.history = History::new(params);
    wb.mappings = s.mappings.mappings.clone();
    if !s.mappings.unreadable.is_empty() {
        wb.notify(
            format!(
                "{}: the remembered column mapping(s) of layout {} could not be read and were left out; files of that layout ask for their columns again",
                store.name(),
                s.mappings.unreadable.iter().map(|k| format!("{k:?}")).collect::<Vec<_>>().join(", ")
            ),
            true,
        );
    }
    if with_runs {
        wb.load_runs(&s.runs, s.selected.clone());
    }
    Window { view: s.view, holdout_pct: s.holdout_pct }
}

/// Save the session if it changed (at most once a second; always when `force`).
pub fn autosave(store: &mut Store, wb: &mut Workbench, w: Window, force: bool) {
    let Some(path) = store.path.clone() else { return };
    // While files are still loading the run list is incomplete: do not overwrite the session.
    if wb.loading() && !force {
        return;
    }
    if !force && store.last_save.elapsed() < Duration::from_secs(1) {
        return;
    }
    let s = capture(wb, w);
    if store.saved.as_ref() == Some(&s) {
        return;
    }
    store.last_save = Instant::now();
    match s.save(&path) {
        Ok(()) => store.saved = Some(s),
        Err(e) => wb.notify(e, true),
    }
}
