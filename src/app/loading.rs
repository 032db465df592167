//! Loading recordings off the UI thread: files and folders in, one outcome per file out.
//!
//! The library decides what a file is (`data::open`): canonical files, AiM exports and logger CSVs
//! it is sure of load directly; others load through a remembered column mapping for their layout,
//! or come back as `NeedsMapping` for the mapping dialog; CAN logs and MDF4 files come back as
//! `NeedsSignals` for the signal picker until their signals are chosen. Each file fails alone: an error is one sentence naming the file (and line),
//! and the other files still load.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{channel, Receiver};

use crate::data::open::Opened;
use crate::data::signal_map::SignalMapping;
use crate::data::{self, FileLayout};

use super::jobs::Spawner;
use super::runs::LoadedRun;
use super::runs::{MappedInfo, RunState};

/// One file to load, with what the session knew about it.
#[derive(Clone, Debug)]
pub struct LoadItem {
    pub state: RunState,
}

/// A logger CSV with no remembered mapping: what the mapping dialog needs.
pub struct NeedsMapping {
    pub path: PathBuf,
    pub bytes: Vec<u8>,
    pub layout: FileLayout,
    pub guess: Option<SignalMapping>,
    pub state: RunState,
    /// Why the file did not load without the dialog (a reader's error, a disputed sign), shown in
    /// the dialog so the user sees what to change instead of a bare question.
    pub reason: Option<String>,
}

/// A CAN log or MDF4 file seen for the first time: what the signal picker needs.
pub struct NeedsSignals {
    pub path: PathBuf,
    pub dbc: Option<PathBuf>,
    /// The import with the proposed mapping, or why it failed (e.g. no DBC yet).
    pub preview: Result<data::import::Imported, String>,
    pub state: RunState,
}

pub enum LoadOutcome {
    Loaded(Box<LoadedRun>),
    /// Ask the user to confirm or choose signals (CAN log + DBC, MDF4).
    NeedsSignals(Box<NeedsSignals>),
    /// Ask the user for a column mapping.
    NeedsMapping(Box<NeedsMapping>),
    Failed(String),
    /// Everything sent.
    Done,
}

/// Files of `paths`, folders expanded recursively (sorted, recordings only, each once:
/// `data::files`), and the sentences on what was not listed.
pub fn expand(paths: &[PathBuf]) -> (Vec<PathBuf>, Vec<String>) {
    let l = data::files::expand(paths);
    (l.files, l.problems.into_iter().chain(l.notes).collect())
}

/// Start loading on a background thread; outcomes arrive on the receiver, then `Done`.
/// When no thread can be started the receiver gets that sentence as a failure, then `Done`.
pub fn spawn(
    items: Vec<LoadItem>,
    mappings: BTreeMap<String, SignalMapping>,
    spawner: &Spawner,
    wake: impl Fn() + Send + 'static,
) -> Receiver<LoadOutcome> {
    let (tx, rx) = channel();
    let on_error = tx.clone();
    let started = spawner.spawn("steertune-loader", "loading the files", move || {
        use rayon::prelude::*;
        // Files are independent; the replay input and metrics of each take a few ms.
        let outcomes: Vec<LoadOutcome> = items
            .into_par_iter()
            .map(|it| {
                let path = it.state.path.clone();
                match super::jobs::guarded(&format!("loading {}", path.display()), || Ok(load_one(it.state, &mappings))) {
                    Ok(o) => o,
                    Err(e) => LoadOutcome::Failed(e),
                }
            })
            .collect();
        for o in outcomes {
            if tx.send(o).is_err() {
                return;
            }
        }
        let _ = tx.send(LoadOutcome::Done);
        wake();
    });
    if let Err(e) = started {
        let _ = on_error.send(LoadOutcome::Failed(e));
        let _ = on_error.send(LoadOutcome::Done);
    }
    rx
}

/// Load one file (also used synchronously after the mapping dialog).
pub fn load_one(state: RunState, mappings: &BTreeMap<String, SignalMapping>) -> LoadOutcome {
    // A drive's event (`drive.csv#event3`, from the drive overview) is found again in its drive.
    if let Some((drive, index)) = super::runs::event_of(&state.path).filter(|_| !state.path.exists()) {
        return load_event(state, drive, index, mappings);
    }
    let path = state.path.clone();
    let source = path.display().to_string();
    let bytes = match data::bounded::read_bounded(&path, data::bounded::MAX_RECORDING_BYTES, "a recording") {
        Ok(b) => b,
        Err(e) => return LoadOutcome::Failed(data::DataError::io(&source, "read", e).to_string()),
    };
    // A file mapped before (session) or a layout mapped before (this file's siblings).
    let remembered = |key: &str| state.mapped.as_ref().and_then(|m| mappings.get(&m.layout_key)).or_else(|| mappings.get(key)).cloned();
    let signals = state.signals.as_ref().map(|choice| data::import::ImportOptions {
        dbc: choice.dbc.clone(),
        mapping: Some(choice.mapping.clone()),
        car: Some(choice.car.clone()).filter(|c| !c.is_empty()),
        ..data::import::ImportOptions::default()
    });
    match data::open::open(&bytes, &path, signals.as_ref(), &remembered) {
        Err(e) => LoadOutcome::Failed(e.to_string()),
        Ok(Opened::Imported(imp)) => finish_import(path, *imp, &state),
        Ok(Opened::NeedsSignals(q)) => {
            let q = *q;
            LoadOutcome::NeedsSignals(Box::new(NeedsSignals { path, dbc: q.dbc, preview: q.preview, state }))
        }
        Ok(Opened::NeedsMapping(q)) => {
            let q = *q;
            LoadOutcome::NeedsMapping(Box::new(NeedsMapping { guess: q.guess, path, bytes, layout: q.layout, state, reason: q.reason }))
        }
        Ok(Opened::Recording { mut report, mapped }) => {
            // The test conditions typed in the mapping dialog before, else the defaults.
            let info = mapped.map(|m| {
                let fresh =
                    || MappedInfo { layout_key: m.layout_key.clone(), car: default_car(&path), cone_distance_m: None, cone_offset_m: 3.0 };
                if m.remembered {
                    state.mapped.clone().unwrap_or_else(fresh)
                } else {
                    fresh()
                }
            });
            if let Some(info) = &info {
                apply_info(&mut report.recording, info);
            }
            finish(path, Ok(*report), info, &state)
        }
    }
}

/// Event `index` of the drive at `drive`, loaded with the event run's own signal choice.
fn load_event(state: RunState, drive: PathBuf, index: usize, mappings: &BTreeMap<String, SignalMapping>) -> LoadOutcome {
    let inner = RunState { path: drive.clone(), hidden: false, trim: None, ..state.clone() };
    match load_one(inner, mappings) {
        LoadOutcome::Loaded(run) => {
            let an = match crate::analysis::segments::analyse(&run.rec, &crate::analysis::events::Thresholds::default()) {
                Ok(an) => an,
                Err(e) => return LoadOutcome::Failed(e),
            };
            let Some(ev) = an.runs.into_iter().find(|r| r.event.index == index) else {
                return LoadOutcome::Failed(format!("{}: the drive has no event {index} any more", drive.display()));
            };
            let rec = super::runs::event_recording(&drive, ev.recording);
            let mut out = LoadedRun::new(state.path.clone(), rec, Vec::new(), run.mapped.clone(), state.trim);
            out.hidden = state.hidden;
            out.signals = run.signals.clone();
            LoadOutcome::Loaded(Box::new(out))
        }
        LoadOutcome::Failed(e) => LoadOutcome::Failed(e),
        _ => LoadOutcome::Failed(format!(
            "{}: its drive needs its signals or columns chosen again; open {} and use the event from the drive overview",
            state.path.display(),
            drive.display()
        )),
    }
}

/// A CAN/MDF import as a run: loader notes and plausibility warnings shown with it.
pub fn finish_import(path: PathBuf, imp: data::import::Imported, state: &RunState) -> LoadOutcome {
    let mut warnings = imp.notes.clone();
    warnings.extend(imp.warnings.iter().map(|w| format!("{}: {}", path.display(), w.message)));
    let mut run = LoadedRun::new(path, imp.recording, warnings, None, state.trim);
    run.hidden = state.hidden;
    run.signals = state.signals.clone().or_else(|| Some(super::runs::SignalChoice { dbc: None, mapping: imp.mapping, car: String::new() }));
    LoadOutcome::Loaded(Box::new(run))
}

fn finish(path: PathBuf, report: Result<data::LoadReport, data::DataError>, mapped: Option<MappedInfo>, state: &RunState) -> LoadOutcome {
    match report {
        Ok(r) => {
            let mut warnings = r.warnings;
            if r.skipped_rows > 0 && !warnings.iter().any(|w| w.contains("skipped")) {
                warnings.push(format!("{}: {} row(s) skipped", path.display(), r.skipped_rows));
            }
            let mut run = LoadedRun::new(path, r.recording, warnings, mapped, state.trim);
            run.hidden = state.hidden;
            LoadOutcome::Loaded(Box::new(run))
        }
        Err(e) => LoadOutcome::Failed(e.to_string()),
    }
}

/// The test conditions a logger file lacks, typed in the mapping dialog.
pub fn apply_info(rec: &mut data::Recording, info: &MappedInfo) {
    use crate::data::schema::{META_CAR, META_CONE_DISTANCE_M, META_CONE_OFFSET_M};
    if !info.car.trim().is_empty() {
        rec.set_meta(META_CAR, info.car.trim());
    }
    if let Some(b) = info.cone_distance_m {
        rec.set_meta(META_CONE_DISTANCE_M, b);
    }
    rec.set_meta(META_CONE_OFFSET_M, info.cone_offset_m);
}

/// A logger file names no car; its folder usually does.
pub fn default_car(path: &Path) -> String {
    path.parent().and_then(Path::file_name).map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "unknown car".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::logger_tests::AIM;

    /// An AiM export whose channels are recognised but a sample is not a number: the dialog opens
    /// (the user may pick other columns) and says which line failed, instead of a bare question.
    #[test]
    fn an_aim_read_error_reaches_the_mapping_dialog() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("session.csv");
        std::fs::write(&path, AIM.replace("\"49.85\"", "\"fast\"")).unwrap();
        let state = RunState { path: path.clone(), ..RunState::default() };
        let LoadOutcome::NeedsMapping(n) = load_one(state, &BTreeMap::new()) else { panic!("expected the mapping dialog") };
        let reason = n.reason.clone().expect("a reason");
        assert!(reason.contains("session.csv") && reason.contains("fast"), "{reason}");
        let d = super::super::mapping::MappingDialog::for_file(*n, &BTreeMap::new());
        // Why it asked is the dialog's reason; its error is kept for a failed Load.
        assert_eq!(d.reason.as_deref(), Some(reason.as_str()));
        assert!(d.error.is_none());
        // The well-formed export loads without the dialog.
        std::fs::write(&path, AIM).unwrap();
        let state = RunState { path, ..RunState::default() };
        assert!(matches!(load_one(state, &BTreeMap::new()), LoadOutcome::Loaded(_)));
    }
}
