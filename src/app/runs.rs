//! Loaded runs: a recording plus everything the views need from its measured side (metrics, loop
//! signals, the replay input), computed once at load or trim, never per frame.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::analysis::tune::{car_runs, CarRun};
use crate::data::schema::{META_WINDOW_END_S, META_WINDOW_START_S};
use crate::data::Recording;
use crate::metrics::{self, LoopSignals, Metrics};
use crate::sim::{replay::ANGLE_SMOOTHING_HZ, ReplayInput};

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

pub type RunId = u64;

/// One recorded run in the window.
#[derive(Clone, Debug)]
pub struct LoadedRun {
    pub id: RunId,
    pub path: PathBuf,
    /// As loaded (its own metric window, if any, untouched).
    pub original: Arc<Recording>,
    /// With the user's trim applied as the metric window; what metrics and replays use.
    pub rec: Arc<Recording>,
    pub trim: Option<(f64, f64)>,
    pub hidden: bool,
    pub metrics: Result<Metrics, String>,
    /// The run as the metric comparison sees it (`analysis::tune::car_runs`); None when it is
    /// left out (too slow, no cone distance), with the reason in `car_run_note`.
    pub car_run: Option<CarRun>,
    pub car_run_note: Option<String>,
    pub loops: Result<LoopSignals, String>,
    pub input: Result<Arc<ReplayInput>, String>,
    pub warnings: Vec<String>,
    pub mapped: Option<MappedInfo>,
    /// CAN log / MDF4: the DBC and signal mapping it was read with.
    pub signals: Option<SignalChoice>,
}

impl LoadedRun {
    /// Prepare a run (metrics, loops, replay input). Errors of one stage are kept as sentences so
    /// the run still shows with what works.
    pub fn new(path: PathBuf, rec: Recording, warnings: Vec<String>, mapped: Option<MappedInfo>, trim: Option<(f64, f64)>) -> Self {
        let original = Arc::new(rec);
        let original_for_input = original.clone();
        let mut run = LoadedRun {
            id: 0,
            path,
            rec: original.clone(),
            original,
            trim: None,
            hidden: false,
            metrics: Err(String::new()),
            car_run: None,
            car_run_note: None,
            loops: Err(String::new()),
            // The replay input depends only on angle and speed, not on the window: made once.
            input: ReplayInput::from_recording(&original_for_input, ANGLE_SMOOTHING_HZ).map(Arc::new).map_err(|e| e.to_string()),
            warnings,
            mapped,
            signals: None,
        };
        run.set_trim(trim);
        run
    }

    /// Restrict the metric window to [start, end] s (None restores the file's own window).
    pub fn set_trim(&mut self, trim: Option<(f64, f64)>) {
        let mut rec = (*self.original).clone();
        if let Some((a, b)) = trim {
            rec.set_meta(META_WINDOW_START_S, a);
            rec.set_meta(META_WINDOW_END_S, b);
        }
        self.trim = trim;
        self.metrics = metrics::of_recording(&rec).map_err(|e| e.to_string());
        self.loops = metrics::loops_of_recording(&rec).map_err(|e| e.to_string());
        (self.car_run, self.car_run_note) = match car_runs(std::slice::from_ref(&rec)) {
            Ok((mut runs, notes)) => (runs.pop(), notes.into_iter().next()),
            Err(e) => (None, Some(e)),
        };
        self.rec = Arc::new(rec);
    }

    /// The metric window in use, s.
    pub fn window(&self) -> (f64, f64) {
        let t = &self.rec.time_s;
        self.rec.metric_window().unwrap_or((t.first().copied().unwrap_or(0.0), t.last().copied().unwrap_or(0.0)))
    }

    pub fn car(&self) -> String {
        self.rec.car().filter(|c| !c.trim().is_empty()).map(str::to_string).unwrap_or_else(|| "unknown car".into())
    }

    pub fn cone_distance(&self) -> Option<f64> {
        self.rec.cone_distance_m()
    }

    pub fn has_torque(&self) -> bool {
        self.rec.steer_torque_nm.is_some()
    }

    /// "run1/synth_b35_v25": the file with its folder, enough to tell the demo's repeats apart.
    pub fn label(&self) -> String {
        let name = self.path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        match self.path.parent().and_then(Path::file_name) {
            Some(dir) => format!("{}/{name}", dir.to_string_lossy()),
            None => name,
        }
    }

    pub fn state(&self) -> RunState {
        RunState {
            path: self.path.clone(),
            hidden: self.hidden,
            trim: self.trim,
            mapped: self.mapped.clone(),
            signals: self.signals.clone(),
        }
    }
}

/// The loaded runs, in load order.
#[derive(Default)]
pub struct RunSet {
    pub runs: Vec<LoadedRun>,
    next_id: RunId,
}

/// Runs of one car at one cone distance.
pub struct ConeGroup<'a> {
    pub cone_distance: Option<f64>,
    pub runs: Vec<&'a LoadedRun>,
}

pub struct CarGroup<'a> {
    pub car: String,
    pub cones: Vec<ConeGroup<'a>>,
}

impl RunSet {
    /// Add a run; a file already loaded is replaced (reloading a file after editing it).
    pub fn add(&mut self, mut run: LoadedRun) -> RunId {
        self.next_id += 1;
        run.id = self.next_id;
        match self.runs.iter_mut().find(|r| r.path == run.path) {
            Some(old) => *old = run,
            None => self.runs.push(run),
        }
        self.next_id
    }

    pub fn get(&self, id: RunId) -> Option<&LoadedRun> {
        self.runs.iter().find(|r| r.id == id)
    }

    pub fn get_mut(&mut self, id: RunId) -> Option<&mut LoadedRun> {
        self.runs.iter_mut().find(|r| r.id == id)
    }

    pub fn remove(&mut self, id: RunId) {
        self.runs.retain(|r| r.id != id);
    }

    pub fn by_path(&self, path: &Path) -> Option<&LoadedRun> {
        self.runs.iter().find(|r| r.path == path)
    }

    /// Cars in first-load order.
    pub fn cars(&self) -> Vec<String> {
        let mut cars: Vec<String> = Vec::new();
        for r in &self.runs {
            let c = r.car();
            if !cars.contains(&c) {
                cars.push(c);
            }
        }
        cars
    }

    /// Visible runs of a car.
    pub fn visible_of<'a>(&'a self, car: &'a str) -> impl Iterator<Item = &'a LoadedRun> + 'a {
        self.runs.iter().filter(move |r| !r.hidden && r.car() == car)
    }

    /// Runs grouped by car, then cone distance (ascending, unknown last), then label.
    pub fn groups(&self) -> Vec<CarGroup<'_>> {
        self.cars()
            .into_iter()
            .map(|car| {
                let mut runs: Vec<&LoadedRun> = self.runs.iter().filter(|r| r.car() == car).collect();
                runs.sort_by(|a, b| {
                    let key = |r: &LoadedRun| r.cone_distance().unwrap_or(f64::INFINITY);
                    key(a).total_cmp(&key(b)).then_with(|| a.label().cmp(&b.label()))
                });
                let mut cones: Vec<ConeGroup> = Vec::new();
                for r in runs {
                    let b = r.cone_distance();
                    match cones.last_mut() {
                        Some(g) if g.cone_distance == b => g.runs.push(r),
                        _ => cones.push(ConeGroup { cone_distance: b, runs: vec![r] }),
                    }
                }
                CarGroup { car, cones }
            })
            .collect()
    }
}

// ----- runs that are events of a drive (the drive overview) ---------------------------------

/// The path an event's run is known by (the drive's path with `#eventN`).
pub fn event_path(drive: &Path, index: usize) -> PathBuf {
    PathBuf::from(format!("{}#event{index}", drive.display()))
}

/// The drive and event index of an event's path (`drive.csv#event3`), None for any other path.
pub fn event_of(path: &Path) -> Option<(PathBuf, usize)> {
    let text = path.to_str()?;
    let (drive, index) = text.rsplit_once("#event")?;
    Some((PathBuf::from(drive), index.parse().ok()?))
}

/// An event's recording as a run of the window: grouped under the drive by its car name.
pub fn event_recording(drive: &Path, mut rec: Recording) -> Recording {
    let name = drive.file_stem().map_or("drive".to_string(), |s| s.to_string_lossy().into_owned());
    let car = rec.car().unwrap_or("unknown car").to_string();
    rec.set_meta("car", format!("{car} · {name}"));
    rec
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_paths_name_the_drive_and_the_event() {
        assert_eq!(event_path(Path::new("/d/drive.csv"), 3), PathBuf::from("/d/drive.csv#event3"));
        assert_eq!(event_of(&event_path(Path::new("/d/drive.csv"), 12)), Some((PathBuf::from("/d/drive.csv"), 12)));
        assert_eq!(event_of(Path::new("/d/drive.csv")), None);
    }
}
