//! File dialogs (rfd, on a background thread so the window keeps drawing) with a typed-path
//! fallback when no dialog service is available, saying why.
//!
//! On Linux rfd talks to the xdg-desktop-portal over the D-Bus session bus and falls back to
//! `zenity`; with neither, it silently returns "cancelled". So availability is checked up front
//! and the path field is offered instead, with the reason.

use std::path::PathBuf;
use std::sync::mpsc::{channel, Receiver, TryRecvError};

/// What a chosen path is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    OpenRecordings,
    OpenFolder,
    OpenPreset,
    SavePresetAs,
    ExportPresetJson,
    ExportFlatTable,
    /// The sensitivity table (Table 8 rows) as CSV.
    ExportSensitivityCsv,
    /// The chosen tuning step as a preset.
    ExportStepPreset,
    /// An FMI 2.0 co-simulation FMU of the model with the current parameters.
    ExportFmu,
    /// One plot as SVG, PNG or its visible data as CSV.
    ExportPlotSvg,
    ExportPlotPng,
    ExportPlotCsv,
    /// The HTML report of the active car.
    ExportReport,
}

impl Purpose {
    pub fn title(self) -> &'static str {
        match self {
            Purpose::OpenRecordings => "Open recordings",
            Purpose::OpenFolder => "Open a folder of recordings",
            Purpose::OpenPreset => "Open preset",
            Purpose::SavePresetAs => "Save preset as",
            Purpose::ExportPresetJson => "Export preset (JSON)",
            Purpose::ExportFlatTable => "Export flat parameter table (CSV)",
            Purpose::ExportSensitivityCsv => "Export the sensitivity table (CSV)",
            Purpose::ExportStepPreset => "Export the tuning step as a preset",
            Purpose::ExportFmu => "Export an FMU (FMI 2.0 co-simulation)",
            Purpose::ExportPlotSvg => "Save the plot as SVG",
            Purpose::ExportPlotPng => "Save the plot as PNG",
            Purpose::ExportPlotCsv => "Export the visible data as CSV",
            Purpose::ExportReport => "Export the report (HTML)",
        }
    }

    pub fn action(self) -> &'static str {
        match self {
            Purpose::OpenRecordings | Purpose::OpenFolder | Purpose::OpenPreset => "Open path",
            Purpose::SavePresetAs => "Save to path",
            Purpose::ExportPresetJson
            | Purpose::ExportFlatTable
            | Purpose::ExportSensitivityCsv
            | Purpose::ExportStepPreset
            | Purpose::ExportFmu => "Export to path",
            Purpose::ExportPlotSvg | Purpose::ExportPlotPng | Purpose::ExportPlotCsv | Purpose::ExportReport => "Export to path",
        }
    }

    fn saves(self) -> bool {
        !matches!(self, Purpose::OpenRecordings | Purpose::OpenFolder | Purpose::OpenPreset)
    }
}

/// The typed-path bar shown instead of (or besides) a dialog.
pub struct PathField {
    pub purpose: Purpose,
    pub text: String,
    /// Why the native dialog is not used, if that is the reason the field is shown.
    pub reason: Option<String>,
}

pub struct Dialogs {
    /// Ok when native dialogs can be used, else the sentence why not.
    pub availability: Result<(), String>,
    pending: Option<(Purpose, Receiver<Vec<PathBuf>>)>,
    pub field: Option<PathField>,
    /// Folder the last dialog or typed path was in.
    pub last_dir: Option<PathBuf>,
}

impl Dialogs {
    pub fn new(native_allowed: bool) -> Self {
        let availability = if native_allowed { native_availability() } else { Err("native file dialogs are off in this session".into()) };
        Dialogs { availability, pending: None, field: None, last_dir: None }
    }

    pub fn busy(&self) -> bool {
        self.pending.is_some()
    }

    /// Ask for a path: a native dialog if possible, else the path field with the reason.
    pub fn request(&mut self, purpose: Purpose, suggested_name: &str) {
        if self.pending.is_some() {
            return;
        }
        match &self.availability {
            Ok(()) => self.spawn_native(purpose, suggested_name),
            Err(why) => self.show_field(purpose, suggested_name, Some(why.clone())),
        }
    }

    /// The path field (also reachable on purpose with "type a path").
    pub fn show_field(&mut self, purpose: Purpose, suggested_name: &str, reason: Option<String>) {
        let text = match (&self.last_dir, purpose.saves()) {
            (Some(d), true) => d.join(suggested_name).display().to_string(),
            (Some(d), false) => format!("{}/", d.display()),
            (None, true) => suggested_name.to_string(),
            (None, false) => String::new(),
        };
        self.field = Some(PathField { purpose, text, reason });
    }

    fn spawn_native(&mut self, purpose: Purpose, suggested_name: &str) {
        let (tx, rx) = channel();
        let dir = self.last_dir.clone();
        let name = suggested_name.to_string();
        let started = std::thread::Builder::new().name("steertune-dialog".into()).spawn(move || {
            let mut d = rfd::FileDialog::new().set_title(purpose.title());
            if let Some(dir) = dir {
                d = d.set_directory(dir);
            }
            let picked: Vec<PathBuf> = match purpose {
                Purpose::OpenRecordings => d
                    .add_filter("recordings", &crate::data::files::RECORDING_EXTENSIONS)
                    .add_filter("all files", &["*"])
                    .pick_files()
                    .unwrap_or_default(),
                Purpose::OpenFolder => d.pick_folders().unwrap_or_default(),
                Purpose::OpenPreset => d.add_filter("SteerTune preset", &["json"]).pick_file().into_iter().collect(),
                Purpose::SavePresetAs | Purpose::ExportPresetJson | Purpose::ExportStepPreset => {
                    d.add_filter("SteerTune preset", &["json"]).set_file_name(name).save_file().into_iter().collect()
                }
                Purpose::ExportPlotSvg => d.add_filter("SVG", &["svg"]).set_file_name(name).save_file().into_iter().collect(),
                Purpose::ExportPlotPng => d.add_filter("PNG", &["png"]).set_file_name(name).save_file().into_iter().collect(),
                Purpose::ExportReport => d.add_filter("HTML", &["html"]).set_file_name(name).save_file().into_iter().collect(),
                Purpose::ExportFlatTable | Purpose::ExportSensitivityCsv | Purpose::ExportPlotCsv => {
                    d.add_filter("CSV", &["csv"]).set_file_name(name).save_file().into_iter().collect()
                }
                Purpose::ExportFmu => d.add_filter("FMU", &["fmu"]).set_file_name(name).save_file().into_iter().collect(),
            };
            let _ = tx.send(picked);
        });
        match started {
            Ok(_) => self.pending = Some((purpose, rx)),
            // The typed-path field instead, saying why.
            Err(e) => self.show_field(purpose, suggested_name, Some(format!("no file dialog: the system refused a thread ({e})"))),
        }
    }

    /// A finished native dialog: (purpose, chosen paths; empty = cancelled).
    pub fn poll(&mut self) -> Option<(Purpose, Vec<PathBuf>)> {
        let (purpose, rx) = self.pending.as_ref()?;
        let purpose = *purpose;
        match rx.try_recv() {
            Ok(paths) => {
                self.pending = None;
                self.remember_dir(&paths);
                Some((purpose, paths))
            }
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => {
                self.pending = None;
                None
            }
        }
    }

    pub fn remember_dir(&mut self, paths: &[PathBuf]) {
        if let Some(p) = paths.first() {
            self.last_dir = if p.is_dir() { Some(p.clone()) } else { p.parent().map(PathBuf::from) };
        }
    }
}

/// Whether a native dialog can appear, or why not.
fn native_availability() -> Result<(), String> {
    if !cfg!(target_os = "linux") {
        return Ok(());
    }
    let bus = std::env::var_os("DBUS_SESSION_BUS_ADDRESS").is_some_and(|v| !v.is_empty())
        || std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| PathBuf::from(d).join("bus").exists());
    let zenity = std::env::var_os("PATH").is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("zenity").is_file()));
    if bus || zenity {
        Ok(())
    } else {
        Err("no file dialog service was found (no D-Bus session bus for the desktop portal, and no zenity); type a path instead".into())
    }
}
