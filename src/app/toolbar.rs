//! The window's chrome around the views: the top bar (files, presets, undo/redo), the typed-path
//! bar that stands in for the file dialog, the view tabs and the status bar (messages and the
//! frame-time overlay).

use std::path::PathBuf;
use std::time::Duration;

use eframe::egui::{self, Key, RichText};

use super::dialogs::Purpose;
use super::plots;
use super::presets::{self, PresetSource};
use super::views::VIEWS;
use super::{demo, App};

impl App {
    pub(super) fn top_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("SteerTune");
            ui.separator();
            if ui
                .button("Open recordings…")
                .on_hover_text("Any recording (Ctrl+O): CSV of any logger, CAN logs with their DBC (candump, ASC, BLF, PCAN trace), MDF4, VBOX, MATLAB; or drop files and folders on the window")
                .clicked()
            {
                self.wb.dialogs.request(Purpose::OpenRecordings, "");
            }
            if ui.button("Open folder…").clicked() {
                self.wb.dialogs.request(Purpose::OpenFolder, "");
            }
            if ui.button("Load demo").on_hover_text("The bundled synthetic demo: five cars modelled on the paper's Table 1").clicked() {
                self.wb.load_demo();
            }
            if ui
                .button("Load measured example")
                .on_hover_text("MEASURED data: one minute of a real 2017 Toyota RAV4 on a highway (raw CAN log + DBC, comma2k19, MIT)")
                .clicked()
            {
                self.wb.load_measured_example();
                // A measured car is worked in the flow "From log to simulator".
                self.view = super::View::CarFlow;
            }
            ui.separator();
            let name = &self.wb.base.preset.name;
            let label = if self.wb.modified() { format!("Preset: {name} (modified)") } else { format!("Preset: {name}") };
            ui.label(RichText::new(label).strong()).on_hover_text(if self.wb.base.description().is_empty() {
                "no description"
            } else {
                self.wb.base.description()
            });
            ui.menu_button("Presets", |ui| {
                if ui.button("Open preset file…").clicked() {
                    self.wb.dialogs.request(Purpose::OpenPreset, "");
                    ui.close();
                }
                if ui.button("New car from its data sheet…").clicked() {
                    self.wb.new_car.open = true;
                    ui.close();
                }
                ui.separator();
                ui.label(RichText::new("bundled").weak());
                for (name, _) in crate::preset::BUNDLED {
                    if ui.button(*name).clicked() {
                        match PresetSource::bundled(name) {
                            Ok((src, w)) => self.wb.use_preset(src, w),
                            Err(e) => self.wb.notify(e, true),
                        }
                        ui.close();
                    }
                }
                let demo = demo::demo_presets();
                if !demo.is_empty() {
                    ui.separator();
                    ui.label(RichText::new("demo cars (base presets, no hidden effect)").weak());
                    for p in demo {
                        if ui.button(presets::name_for(&p)).clicked() {
                            self.wb.open_preset(&p);
                            ui.close();
                        }
                    }
                }
            });
            if ui.button("Save").on_hover_text("Save to the preset's file (Ctrl+S); a bundled preset asks for a new file").clicked() {
                self.wb.save_preset();
            }
            if ui.button("Save as…").clicked() {
                self.wb.dialogs.request(Purpose::SavePresetAs, &format!("{}.json", self.wb.base.preset.name));
            }
            ui.menu_button("Export", |ui| {
                if ui.button("Preset JSON (MODEL.md §14)…").clicked() {
                    self.wb.dialogs.request(Purpose::ExportPresetJson, &format!("{}-export.json", self.wb.base.preset.name));
                    ui.close();
                }
                if ui
                    .button("Flat parameter table (CSV)…")
                    .on_hover_text("parameter, symbol, value, unit: for porting to another simulator (the paper's X-Car column)")
                    .clicked()
                {
                    self.wb.dialogs.request(Purpose::ExportFlatTable, &format!("{}-table.csv", self.wb.base.preset.name));
                    ui.close();
                }
                if ui
                    .button("FMU…")
                    .on_hover_text(
                        "FMI 2.0 co-simulation FMU of the model with these parameters, for a driving simulator (fmpy, Simulink, CarMaker)",
                    )
                    .clicked()
                {
                    self.wb.dialogs.request(Purpose::ExportFmu, &format!("{}.fmu", self.wb.base.preset.name));
                    ui.close();
                }
                if ui.button("Report…").on_hover_text("one self-contained HTML file: the active car against the model, every figure, the RMS tables, other loaded cars side by side").clicked() {
                    let car = self.wb.active_car().unwrap_or_else(|| "report".into());
                    self.wb.dialogs.request(Purpose::ExportReport, &format!("{car}-report.html"));
                    ui.close();
                }
            });
            ui.separator();
            if ui.add_enabled(self.wb.history.can_undo(), egui::Button::new("Undo")).on_hover_text("Ctrl+Z").clicked() {
                if let Some(p) = self.wb.history.undo(self.wb.params) {
                    self.wb.params = p;
                }
            }
            if ui.add_enabled(self.wb.history.can_redo(), egui::Button::new("Redo")).on_hover_text("Ctrl+Shift+Z").clicked() {
                if let Some(p) = self.wb.history.redo(self.wb.params) {
                    self.wb.params = p;
                }
            }
            if self.wb.dialogs.availability.is_ok()
                && ui.small_button("type a path").on_hover_text("Open or save by typing a path instead of using the file dialog").clicked()
            {
                self.wb.dialogs.show_field(Purpose::OpenRecordings, "", None);
            }
        });
        self.path_field(ui);
    }

    /// The typed-path bar (fallback for the file dialog).
    fn path_field(&mut self, ui: &mut egui::Ui) {
        let Some(field) = self.wb.dialogs.field.as_mut() else { return };
        let mut chosen = None;
        let mut close = false;
        ui.horizontal_wrapped(|ui| {
            if let Some(why) = &field.reason {
                ui.label(RichText::new(why).color(plots::WARN));
            }
            ui.label(RichText::new(field.purpose.title()).strong());
            let label = ui.label("path");
            let edit = ui
                .add(egui::TextEdit::singleline(&mut field.text).desired_width(420.0).hint_text("path to a file or folder"))
                .labelled_by(label.id);
            let enter = edit.lost_focus() && ui.input(|i| i.key_pressed(Key::Enter));
            if ui.button(field.purpose.action()).clicked() || enter {
                let t = field.text.trim();
                if !t.is_empty() {
                    chosen = Some((field.purpose, PathBuf::from(expand_home(t))));
                }
            }
            if ui.button("Cancel").clicked() {
                close = true;
            }
        });
        if let Some((purpose, path)) = chosen {
            self.wb.dialogs.field = None;
            self.path_chosen(purpose, vec![path]);
        } else if close {
            self.wb.dialogs.field = None;
        }
    }

    pub(super) fn view_tabs(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            for d in &VIEWS {
                ui.selectable_value(&mut self.view, d.view, d.label).on_hover_text(format!("paper {}", d.figure));
            }
            if self.wb.sim.replay_updating() || (self.view.needs_course_runs() && self.wb.sim.course_updating()) || self.wb.loading() {
                ui.separator();
                ui.spinner();
                ui.label(RichText::new(if self.wb.loading() { "loading…" } else { "updating…" }).color(plots::WARN));
            }
            if let Some(e) = &self.wb.sim.invalid {
                ui.separator();
                ui.label(RichText::new(format!("not simulated: {e}")).color(plots::ERROR));
            }
        });
    }

    pub(super) fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let (last, med, max) = self.frame.summary();
            ui.label(RichText::new(format!("frame {last:.1} ms (median {med:.1}, max {max:.1} over 2 s)")).monospace().small())
                .on_hover_text("Time to build the frame's UI on the UI thread (rendering excluded). Simulations run on worker threads.");
            if let Some(iv) = self.frame.interval() {
                ui.label(RichText::new(format!("· frame interval {iv:.1} ms")).monospace().small()).on_hover_text(
                    "Median time between consecutive frames while the window redraws continuously (drags, updates), rendering included.",
                );
            }
            ui.label(
                RichText::new(format!("· replays {:.0} ms · closed loop {:.0} ms", self.wb.sim.replay_ms, self.wb.sim.course_ms))
                    .monospace()
                    .small(),
            );
            ui.separator();
            self.wb.notices.retain(|n| n.at.elapsed() < Duration::from_secs(if n.error { 30 } else { 8 }));
            if let Some(n) = self.wb.notices.last() {
                let c = if n.error { plots::ERROR } else { ui.visuals().text_color() };
                ui.label(RichText::new(&n.text).color(c));
            }
        });
    }
}

impl PresetSource {
    fn description(&self) -> &str {
        &self.preset.description
    }
}

fn expand_home(t: &str) -> String {
    match (t.strip_prefix("~/"), std::env::var("HOME")) {
        (Some(rest), Ok(home)) => format!("{home}/{rest}"),
        _ => t.to_string(),
    }
}
