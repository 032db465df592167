//! The column-mapping dialog for logger CSVs: which column is time, speed, steering angle,
//! lateral acceleration (and optionally torque, yaw rate), in which unit, with which sign, plus
//! the test conditions the file does not carry. The choice is remembered per file layout
//! (`data::layout_key`), so the next file from the same logger loads without asking.

use std::collections::{BTreeMap, VecDeque};
use std::path::PathBuf;

use eframe::egui::{self, RichText};

use crate::data::{self, ChannelMap, ColumnMapping, FileLayout, Quantity, Unit};

use super::loading::{apply_info, default_car};
use super::plots;
use super::runs::LoadedRun;
use super::runs::{MappedInfo, RunState};

pub struct MappingDialog {
    pub path: PathBuf,
    bytes: Vec<u8>,
    pub layout: FileLayout,
    pub mapping: ColumnMapping,
    pub info: MappedInfo,
    state: RunState,
    /// Why the last attempt failed (one sentence naming file and line).
    pub error: Option<String>,
    /// The first data lines, for orientation.
    preview: Vec<String>,
}

impl MappingDialog {
    pub fn new(
        path: PathBuf,
        bytes: Vec<u8>,
        layout: FileLayout,
        guess: Option<ColumnMapping>,
        state: RunState,
        remembered: &BTreeMap<String, ColumnMapping>,
    ) -> Self {
        let key = layout.key();
        let col = |i: usize| layout.columns.get(i).cloned().unwrap_or_default();
        let unit = |i: usize| layout.units.get(i).cloned().unwrap_or_default();
        // Remembered for this layout, else the library's guess, else the first four columns.
        let mapping = remembered.get(&key).cloned().or(guess).unwrap_or_else(|| ColumnMapping {
            time: ChannelMap::new(col(0), unit(0)),
            speed: ChannelMap::new(col(1), unit(1)),
            steer_angle: ChannelMap::new(col(2), unit(2)),
            lat_acc: Some(ChannelMap::new(col(3), unit(3))),
            steer_torque: None,
            yaw_rate: None,
            delimiter: layout.delimiter,
            header_line: layout.header_line,
            units_line: layout.units_line,
            first_data_line: layout.first_data_line,
        });
        let text = String::from_utf8_lossy(&bytes);
        let preview = text.lines().skip(layout.first_data_line.saturating_sub(1)).take(3).map(|l| l.chars().take(120).collect()).collect();
        let info = state.mapped.clone().unwrap_or_else(|| MappedInfo {
            layout_key: key,
            car: default_car(&path),
            cone_distance_m: None,
            cone_offset_m: 3.0,
        });
        MappingDialog { path, bytes, layout, mapping, info, state, error: None, preview }
    }

    /// The dialog for a file the loader could not read alone, showing why.
    pub fn for_file(n: super::loading::NeedsMapping, remembered: &BTreeMap<String, ColumnMapping>) -> Self {
        let mut d = Self::new(n.path, n.bytes, n.layout, n.guess, n.state, remembered);
        d.error = n.reason;
        d
    }

    /// Read the file through the mapping.
    pub fn try_load(&self) -> Result<LoadedRun, String> {
        let source = self.path.display().to_string();
        let mut report = data::read_mapped(&self.bytes, &source, &self.mapping).map_err(|e| e.to_string())?;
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
    mappings: &mut BTreeMap<String, ColumnMapping>,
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
        let cols = d.layout.columns.clone();
        egui::Grid::new("mapping_grid").num_columns(4).striped(true).show(ui, |ui| {
            ui.strong("channel");
            ui.strong("column");
            ui.strong("unit");
            ui.strong("sign");
            ui.end_row();
            channel_row(ui, "time", Quantity::Time, &cols, &mut d.mapping.time);
            channel_row(ui, "speed", Quantity::Speed, &cols, &mut d.mapping.speed);
            channel_row(ui, "steering angle", Quantity::SteerAngle, &cols, &mut d.mapping.steer_angle);
            optional_row(ui, "lateral acceleration", Quantity::LatAcc, &cols, &mut d.mapping.lat_acc);
            optional_row(ui, "steering torque", Quantity::SteerTorque, &cols, &mut d.mapping.steer_torque);
            optional_row(ui, "yaw rate", Quantity::YawRate, &cols, &mut d.mapping.yaw_rate);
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
        Some(Outcome::Skip) => queue.pop_front().map(|d| Err(format!("{}: skipped (no column mapping chosen)", d.path.display()))),
        None => None,
    }
}

fn column_combo(ui: &mut egui::Ui, id: &str, cols: &[String], current: &mut String, label: egui::Id) {
    egui::ComboBox::from_id_salt(("map_col", id))
        .selected_text(current.clone())
        .width(180.0)
        .show_ui(ui, |ui| {
            for c in cols {
                ui.selectable_value(current, c.clone(), c);
            }
        })
        .response
        .labelled_by(label);
}

fn unit_combo(ui: &mut egui::Ui, id: &str, q: Quantity, unit: &mut String, label: egui::Id) {
    let shown = if unit.is_empty() { "from file".to_string() } else { unit.clone() };
    let bad = !unit.is_empty() && Unit::parse(q, unit).is_none();
    egui::ComboBox::from_id_salt(("map_unit", id))
        .selected_text(if bad { format!("{shown} ?") } else { shown })
        .width(90.0)
        .show_ui(ui, |ui| {
            ui.selectable_value(unit, String::new(), "from file");
            for u in q.units() {
                ui.selectable_value(unit, u.symbol().to_string(), u.symbol());
            }
        })
        .response
        .labelled_by(label);
}

fn channel_row(ui: &mut egui::Ui, label: &str, q: Quantity, cols: &[String], m: &mut ChannelMap) {
    let l = ui.label(label).id;
    column_combo(ui, label, cols, &mut m.column, l);
    unit_combo(ui, label, q, &mut m.unit, l);
    ui.checkbox(&mut m.invert, "invert");
    ui.end_row();
}

fn optional_row(ui: &mut egui::Ui, label: &str, q: Quantity, cols: &[String], m: &mut Option<ChannelMap>) {
    let l = ui.label(label).id;
    let mut current = m.as_ref().map_or("(none)".to_string(), |c| c.column.clone());
    egui::ComboBox::from_id_salt(("map_col", label))
        .selected_text(current.clone())
        .width(180.0)
        .show_ui(ui, |ui| {
            ui.selectable_value(&mut current, "(none)".to_string(), "(none)");
            for c in cols {
                ui.selectable_value(&mut current, c.clone(), c);
            }
        })
        .response
        .labelled_by(l);
    if current == "(none)" {
        *m = None;
        ui.label("");
        ui.label("");
    } else {
        let c = m.get_or_insert_with(|| ChannelMap::new(current.clone(), ""));
        c.column = current;
        unit_combo(ui, label, q, &mut c.unit, l);
        ui.checkbox(&mut c.invert, "invert");
    }
    ui.end_row();
}
