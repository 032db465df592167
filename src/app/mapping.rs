//! The column-mapping dialog for logger CSVs: which column is time, speed, steering angle,
//! lateral acceleration (and optionally torque, yaw rate), in which unit, with which sign, plus
//! the test conditions the file does not carry. It edits the one mapping model every format uses
//! (`data::signal_map::SignalMapping`, one column per channel here), and the file is read as the
//! command line reads it (`data::open::read_mapped_csv`). The choice is remembered per file
//! layout (`data::layout_key`), so the next file from the same logger loads without asking.

use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;

use eframe::egui::{self, RichText};

use crate::data::signal_map::{channel_role, MappedChannel, SignalMapping};
use crate::data::{self, FileLayout, Quantity, Unit};

use super::loading::{apply_info, default_car};
use super::plots;
use super::runs::LoadedRun;
use super::runs::{MappedInfo, RunState};

/// The dialog's rows: the quantity, its label, and whether "(none)" is a choice.
const ROWS: [(Quantity, &str, bool); 6] = [
    (Quantity::Time, "time", false),
    (Quantity::Speed, "speed", false),
    (Quantity::SteerAngle, "steering angle", false),
    (Quantity::LatAcc, "lateral acceleration", true),
    (Quantity::SteerTorque, "steering torque", true),
    (Quantity::YawRate, "yaw rate", true),
];

/// The channel that keeps a torque of unknown scale (raw counts).
const RAW_TORQUE_CHANNEL: &str = "steer_torque_raw";

pub struct MappingDialog {
    pub path: PathBuf,
    bytes: Vec<u8>,
    pub layout: FileLayout,
    pub mapping: SignalMapping,
    pub info: MappedInfo,
    state: RunState,
    /// Why the loader asked (a reader's error, a disputed sign), as it was when the file opened.
    pub reason: Option<String>,
    /// Why the last *Load* failed (one sentence naming file and line).
    pub error: Option<String>,
    /// The first data lines, for orientation.
    preview: Vec<String>,
}

fn chosen(column: &str) -> MappedChannel {
    MappedChannel {
        source: column.to_string(),
        unit: String::new(),
        inverted: false,
        confidence: 1.0,
        reason: "chosen in the column-mapping dialog".into(),
    }
}

impl MappingDialog {
    pub fn new(
        path: PathBuf,
        bytes: Vec<u8>,
        layout: FileLayout,
        guess: Option<SignalMapping>,
        state: RunState,
        remembered: &BTreeMap<String, SignalMapping>,
    ) -> Self {
        let key = layout.key();
        // Remembered for this layout, else the library's proposal (by names, units and values);
        // what neither names stays "(none)" for the user to choose, never a column by position.
        // Only the time, when no column says so, starts from the first column: a table's clock
        // comes first, and the dialog says it was not named.
        let mut mapping = remembered.get(&key).cloned().or(guess).unwrap_or_default();
        if mapping.get(Quantity::Time).is_none() {
            if let Some(first) = layout.columns.first().filter(|c| !mapping.channels.values().any(|e| e.source == **c)) {
                let entry = MappedChannel { confidence: 0.3, reason: "the first column; no name says time".into(), ..chosen(first) };
                mapping.channels.insert(Quantity::Time.canonical_channel().to_string(), entry);
            }
        }
        let text = String::from_utf8_lossy(&bytes);
        let preview = text.lines().skip(layout.first_data_line.saturating_sub(1)).take(3).map(|l| l.chars().take(120).collect()).collect();
        let info = state.mapped.clone().unwrap_or_else(|| MappedInfo {
            layout_key: key,
            car: default_car(&path),
            cone_distance_m: None,
            cone_offset_m: 3.0,
        });
        MappingDialog { path, bytes, layout, mapping, info, state, reason: None, error: None, preview }
    }

    /// The dialog for a file the loader could not read alone, showing why.
    pub fn for_file(n: super::loading::NeedsMapping, remembered: &BTreeMap<String, SignalMapping>) -> Self {
        let mut d = Self::new(n.path, n.bytes, n.layout, n.guess, n.state, remembered);
        d.reason = n.reason;
        d
    }

    /// Read the file through the mapping.
    pub fn try_load(&self) -> Result<LoadedRun, String> {
        let source = self.path.display().to_string();
        let mut report = data::open::read_mapped_csv(&self.bytes, &source, &self.mapping).map_err(|e| e.to_string())?;
        apply_info(&mut report.recording, &self.info);
        Ok(LoadedRun::new(self.path.clone(), report.recording, report.warnings, Some(self.info.clone()), self.state.trim))
    }
}

enum Outcome {
    Load,
    Skip,
}

/// Show the first queued dialog. A loaded file comes back as its run, a skipped one as the
/// problem to list; a chosen mapping is remembered in `mappings` by its layout.
pub fn show(
    ctx: &egui::Context,
    queue: &mut VecDeque<MappingDialog>,
    mappings: &mut BTreeMap<String, SignalMapping>,
) -> Option<Result<LoadedRun, String>> {
    let waiting = queue.len().saturating_sub(1);
    let d = queue.front_mut()?;
    let mut outcome = None;
    egui::Window::new("Column mapping").collapsible(false).resizable(true).default_width(560.0).show(ctx, |ui| {
        ui.label(RichText::new(d.path.display().to_string()).strong());
        ui.label(format!(
            "Not a SteerTune recording: choose its columns. Header on line {}, {}data from line {}, delimiter '{}'.",
            d.layout.header_line,
            d.layout.units_line.map_or(String::new(), |u| format!("units on line {u}, ")),
            d.layout.first_data_line,
            (d.layout.delimiter as char).escape_default()
        ));
        for l in &d.preview {
            ui.label(RichText::new(l).monospace().small().weak());
        }
        ui.separator();
        egui::Grid::new("mapping_grid").num_columns(5).striped(true).show(ui, |ui| {
            ui.strong("channel");
            ui.strong("column");
            ui.strong("unit");
            ui.strong("sign");
            ui.strong("why");
            ui.end_row();
            for (q, label, optional) in ROWS {
                channel_row(ui, &d.layout, &mut d.mapping, q, label, optional);
            }
        });
        ui.label(
            RichText::new("Invert a channel whose positive direction is to the right (SteerTune: left positive, ISO 8855).").weak().small(),
        );
        ui.separator();
        ui.label("Test conditions (the file does not say):");
        ui.horizontal(|ui| {
            let l = ui.label("car").id;
            ui.text_edit_singleline(&mut d.info.car).labelled_by(l);
        });
        ui.horizontal(|ui| {
            let mut known = d.info.cone_distance_m.is_some();
            ui.checkbox(&mut known, "cone distance b");
            let mut b = d.info.cone_distance_m.unwrap_or(35.0);
            ui.add_enabled(known, egui::DragValue::new(&mut b).range(5.0..=500.0).suffix(" m"));
            d.info.cone_distance_m = known.then_some(b);
            ui.label("cone offset a");
            ui.add(egui::DragValue::new(&mut d.info.cone_offset_m).range(0.5..=20.0).speed(0.1).suffix(" m"));
        });
        // Why it asked stays as it was said when the file opened; only a failed Load is red.
        if let Some(r) = &d.reason {
            ui.add(egui::Label::new(RichText::new(format!("Asked because: {r}")).weak()).wrap());
        }
        if let Some(e) = &d.error {
            ui.add(egui::Label::new(RichText::new(e).color(plots::ERROR)).wrap());
        }
        ui.horizontal(|ui| {
            if ui.button("Load").clicked() {
                outcome = Some(Outcome::Load);
            }
            if ui.button("Skip this file").clicked() {
                outcome = Some(Outcome::Skip);
            }
            if waiting > 0 {
                ui.label(RichText::new(format!("{waiting} more file(s) waiting")).weak());
            }
        });
    });
    match outcome {
        Some(Outcome::Load) => {
            let result = queue.front().map(MappingDialog::try_load);
            match result {
                Some(Ok(run)) => {
                    if let Some(d) = queue.pop_front() {
                        mappings.insert(d.layout.key(), d.mapping.clone());
                        // Files of the same layout still waiting start from this choice.
                        for other in queue.iter_mut().filter(|o| o.layout.key() == d.layout.key()) {
                            other.mapping = d.mapping.clone();
                            other.info.car.clone_from(&d.info.car);
                            other.info.cone_offset_m = d.info.cone_offset_m;
                        }
                    }
                    Some(Ok(run))
                }
                Some(Err(e)) => {
                    if let Some(d) = queue.front_mut() {
                        d.error = Some(e);
                    }
                    None
                }
                None => None,
            }
        }
        Some(Outcome::Skip) => {
            queue.pop_front().map(|d| Err(format!("{}: skipped in the column-mapping dialog, so not loaded", d.path.display())))
        }
        None => None,
    }
}

/// The unit a column has by the file (its units row, or a unit in its name), if any.
fn file_unit<'a>(layout: &'a FileLayout, column: &str) -> Option<&'a str> {
    let i = layout.columns.iter().position(|c| c.trim() == column.trim())?;
    layout.units.get(i).map(|u| u.trim()).filter(|u| !u.is_empty())
}

/// One row of the grid: column, unit and sign of `q`'s channel in `m`.
fn channel_row(ui: &mut egui::Ui, layout: &FileLayout, m: &mut SignalMapping, q: Quantity, label: &str, optional: bool) {
    let l = ui.label(label).id;
    let key = m.get(q).map(|(k, _)| k.to_string());
    let none = "(none)".to_string();
    let mut current = key.as_ref().map_or(none.clone(), |k| m.channels[k].source.clone());
    egui::ComboBox::from_id_salt(("map_col", label))
        .selected_text(current.clone())
        .width(180.0)
        .show_ui(ui, |ui| {
            if optional {
                ui.selectable_value(&mut current, none.clone(), "(none)");
            }
            for c in &layout.columns {
                ui.selectable_value(&mut current, c.clone(), c);
            }
        })
        .response
        .labelled_by(l);
    let Some(key) = (current != none).then(|| key.unwrap_or_else(|| q.canonical_channel().to_string())) else {
        m.channels.retain(|k, _| channel_role(k).is_none_or(|(r, _)| r != q));
        ui.label("");
        ui.label("");
        ui.label(RichText::new("no column's name, unit or values say so").weak().small());
        ui.end_row();
        return;
    };
    let entry = m.channels.entry(key.clone()).or_insert_with(|| chosen(&current));
    if entry.source != current {
        *entry = chosen(&current);
    }
    let from_file = match file_unit(layout, &current) {
        Some(u) => format!("from file ({u})"),
        None => format!("from file (none: {})", channel_role(&key).map_or("", |(_, u)| u)),
    };
    let raw = key == RAW_TORQUE_CHANNEL;
    let mut unit = if raw { "raw".to_string() } else { entry.unit.clone() };
    let bad = !unit.is_empty() && !raw && Unit::parse(q, &unit).is_none();
    let shown = if unit.is_empty() { from_file.clone() } else { unit.clone() };
    egui::ComboBox::from_id_salt(("map_unit", label))
        .selected_text(if bad { format!("{shown} ?") } else { shown })
        .width(120.0)
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut unit, String::new(), from_file);
            for u in q.units() {
                ui.selectable_value(&mut unit, u.symbol().to_string(), u.symbol());
            }
            if q == Quantity::SteerTorque {
                ui.selectable_value(&mut unit, "raw".to_string(), "raw (scale unknown)");
            }
        })
        .response
        .labelled_by(l);
    let mut inverted = entry.inverted;
    // A time or a speed has no sign to choose.
    if matches!(q, Quantity::Time | Quantity::Speed) {
        ui.label("");
    } else {
        ui.checkbox(&mut inverted, "invert");
    }
    let want_raw = unit == "raw";
    let new_key = match (q, want_raw) {
        (Quantity::SteerTorque, true) => RAW_TORQUE_CHANNEL.to_string(),
        (Quantity::SteerTorque, false) if raw => q.canonical_channel().to_string(),
        _ => key.clone(),
    };
    let mut e = m.channels.remove(&key).unwrap_or_else(|| chosen(&current));
    e.unit = if want_raw { String::new() } else { unit };
    e.inverted = inverted;
    // What the proposal saw, with its confidence; a choice made here says so.
    ui.label(RichText::new(format!("{:.0} % sure: {}", e.confidence * 100.0, e.reason)).weak().small());
    m.channels.insert(new_key, e);
    ui.end_row();
}
