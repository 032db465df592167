//! What the workbench writes: presets (JSON and the flat table), the FMU, a plot export and the
//! HTML report. Every write is atomic (`data::atomic_write`); the outcome is a notice.

use std::path::Path;

use crate::report::{self, ReportOptions};

use super::super::dialogs::Purpose;
use super::super::export::ExportRequest;
use super::super::history::History;
use super::super::jobs::Task;
use super::super::presets::{self, PresetSource};
use super::{Workbench, Written};

impl Workbench {
    /// Sources of the active car's visible runs (preset provenance).
    pub(in crate::app) fn source_runs(&self) -> Vec<String> {
        let Some(car) = self.active_car() else { return Vec::new() };
        self.runs.visible_of(&car).map(|r| r.path.display().to_string()).collect()
    }

    /// Save the current parameters as a preset file (atomic).
    pub fn save_preset_to(&mut self, path: &Path, make_current: bool) {
        let path = presets::with_extension(path.to_path_buf(), "json");
        let preset = presets::build(&presets::name_for(&path), &self.params, &self.base, &self.source_runs(), self.fit_origin.as_ref());
        match preset.save(&path) {
            Ok(()) => {
                self.notify(format!("preset saved to {}", path.display()), false);
                self.wrote.push((Written::Preset, path.clone()));
                if make_current {
                    self.base = PresetSource { preset, path: Some(path) };
                    self.history = History::new(self.params);
                }
            }
            Err(e) => self.notify(e.to_string(), true),
        }
    }

    /// Save to the current file, or ask where when the preset is bundled.
    pub fn save_preset(&mut self) {
        match self.base.path.clone() {
            Some(p) => self.save_preset_to(&p, true),
            None => self.dialogs.request(Purpose::SavePresetAs, &format!("{}-edited.json", self.base.preset.name)),
        }
    }

    pub fn export_flat_to(&mut self, path: &Path) {
        let path = presets::with_extension(path.to_path_buf(), "csv");
        let preset = presets::build(&presets::name_for(&path), &self.params, &self.base, &self.source_runs(), self.fit_origin.as_ref());
        match presets::export_flat(&preset, &path) {
            Ok(()) => {
                self.notify(format!("parameter table exported to {}", path.display()), false);
                self.wrote.push((Written::Table, path.clone()));
            }
            Err(e) => self.notify(e, true),
        }
    }

    pub fn open_preset(&mut self, path: &Path) {
        match PresetSource::open(path) {
            Ok((src, w)) => self.use_preset(src, w),
            Err(e) => self.notify(e, true),
        }
    }

    /// Write an FMU of the model with the current parameters (`export::fmu`, this platform's model
    /// library, built in or from next to the executable); well under a second in a release build.
    pub fn export_fmu_to(&mut self, path: &Path) {
        use crate::export::fmu::{export_fmu, find_model_library, Platform};
        let path = presets::with_extension(path.to_path_buf(), "fmu");
        let preset = presets::build(&presets::name_for(&path), &self.params, &self.base, &self.source_runs(), self.fit_origin.as_ref());
        let result = Platform::native()
            .ok_or_else(|| "this platform has no FMI 2.0 binary folder; use `steertune export-fmu --binary`".to_string())
            .and_then(|platform| Ok((platform, find_model_library()?)))
            .and_then(|lib| export_fmu(&preset, &preset.params, &[lib], &path));
        match result {
            Ok(r) => {
                let platforms: Vec<&str> = r.platforms.iter().map(|p| p.folder()).collect();
                self.notify(format!("FMU exported to {} (binaries for {})", path.display(), platforms.join(", ")), false);
                self.wrote.push((Written::Fmu, path.clone()));
            }
            Err(e) => self.notify(e, true),
        }
    }

    /// Ask for the file of a plot export (the dialog, or the path field in headless sessions).
    pub fn request_export(&mut self, req: ExportRequest) {
        let (purpose, name) = (req.purpose(), req.suggested_name());
        self.export = Some(req);
        self.dialogs.request(purpose, &name);
    }

    /// Write the pending plot export to `path`.
    pub fn export_to(&mut self, path: &Path) {
        let Some(req) = self.export.take() else { return };
        match req.bytes().and_then(|b| crate::data::atomic_write(path, &b).map_err(|e| format!("{}: cannot write: {e}", path.display()))) {
            Ok(()) => self.notify(format!("saved {}", path.display()), false),
            Err(e) => self.notify(e, true),
        }
    }

    /// *Export → Report…*: the HTML report of the active car with the current parameters, built
    /// from its loaded runs (other loaded cars side by side), on a worker thread; [`poll_report`]
    /// says when it is written.
    ///
    /// [`poll_report`]: Workbench::poll_report
    pub fn report_to(&mut self, path: &Path, diagnosis: Option<crate::analysis::diagnose::Diagnosis>) {
        let Some(car) = self.active_car() else {
            return self.notify("load a car's recordings before exporting a report", true);
        };
        let load = |c: &str| -> Vec<crate::data::LoadReport> {
            self.runs
                .visible_of(c)
                .map(|r| crate::data::LoadReport { recording: (*r.rec).clone(), warnings: r.warnings.clone(), skipped_rows: 0 })
                .collect()
        };
        let mine = load(&car);
        let others: Vec<(String, Vec<crate::data::LoadReport>)> =
            self.runs.cars().into_iter().filter(|c| *c != car).map(|c| (c.clone(), load(&c))).filter(|(_, v)| !v.is_empty()).collect();
        let (preset, params, out) = (self.base.preset.clone(), self.params, path.to_path_buf());
        // The fitted car's fit is the report's too (what leaves the window says what was done).
        let opts = ReportOptions { fit: self.fit_origin.as_ref().map(|f| f.record.clone()), diagnosis, ..ReportOptions::default() };
        let task = Task::spawn("report", self.threads(), move |_| {
            let r = report::build(&preset, &params, mine, others, &opts)?;
            let html = report::html::render(&r);
            crate::data::atomic_write(&out, html.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
            Ok(html.len())
        });
        self.notify(format!("writing the report of {car} to {}…", path.display()), false);
        self.report_task = Some((path.to_path_buf(), task));
    }

    /// A finished report job: say so in the status bar.
    pub(in crate::app) fn poll_report(&mut self) {
        let Some((path, task)) = &self.report_task else { return };
        let Some(result) = task.poll() else { return };
        let path = path.clone();
        self.report_task = None;
        match result {
            Ok(bytes) => {
                self.notify(format!("report saved to {} ({:.0} kB)", path.display(), bytes as f64 / 1024.0), false);
                self.wrote.push((Written::Report, path));
            }
            Err(e) => self.notify(format!("the report was not written: {e}"), true),
        }
    }
}
