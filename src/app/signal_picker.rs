//! The signal picker for CAN logs (with their DBC) and MDF4 files: the library's proposed mapping
//! per channel (expression, unit, sign, how sure and why), a searchable list of every signal with
//! its unit, rate and a sparkline, and the plausibility warnings with one-click fixes. *Check*
//! and *Load* run the import on a worker thread (a log can hold millions of frames).

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::mpsc::{channel, Receiver};

use eframe::egui::{self, Color32, RichText, Sense, Stroke};

use crate::data::import::{import, ImportOptions, Imported};
use crate::data::plausibility::Fix;
use crate::data::signal_map::{channel_role, role_by_name, MappedChannel, SignalMapping};
use crate::data::Quantity;
use crate::data::SignalSet;

use super::jobs::Waker;
use super::loading::{finish_import, LoadOutcome, NeedsSignals};
use super::plots;
use super::runs::{RunState, SignalChoice};

pub struct SignalPicker {
    pub path: PathBuf,
    pub dbc_text: String,
    pub mapping: SignalMapping,
    pub car: String,
    /// Every signal of the file (CAN: a preview decode), for the list.
    pub signals: Option<SignalSet>,
    pub warnings: Vec<crate::data::plausibility::Warning>,
    pub error: Option<String>,
    pub search: String,
    /// The channel a click in the list assigns.
    pub target: Quantity,
    state: RunState,
    job: Option<(bool, Receiver<Result<Imported, String>>)>,
}

impl SignalPicker {
    pub fn new(n: NeedsSignals) -> Self {
        let mut p = SignalPicker {
            path: n.path,
            dbc_text: n.dbc.map(|d| d.display().to_string()).unwrap_or_default(),
            mapping: SignalMapping::default(),
            car: String::new(),
            signals: None,
            warnings: Vec::new(),
            error: None,
            search: String::new(),
            target: Quantity::SteerAngle,
            state: n.state,
            job: None,
        };
        p.take(n.preview);
        p
    }

    fn take(&mut self, result: Result<Imported, String>) {
        match result {
            Ok(imp) => {
                self.mapping = imp.mapping;
                self.signals = imp.signals;
                self.warnings = imp.warnings;
                self.error = None;
            }
            Err(e) => self.error = Some(e),
        }
    }

    fn options(&self) -> ImportOptions {
        let dbc = self.dbc_text.trim();
        ImportOptions {
            dbc: (!dbc.is_empty()).then(|| PathBuf::from(dbc)),
            mapping: (!self.mapping.channels.is_empty()).then(|| self.mapping.clone()),
            car: Some(self.car.trim().to_string()).filter(|c| !c.is_empty()),
            ..ImportOptions::default()
        }
    }

    /// Import in the background; `load`: add the run when it succeeds.
    pub fn start(&mut self, load: bool, wake: impl Fn() + Send + 'static) {
        let (tx, rx) = channel();
        let (path, opts) = (self.path.clone(), self.options());
        let started = std::thread::Builder::new().name("steertune-import".into()).spawn(move || {
            let _ = tx.send(import(&path, &opts).map_err(|e| e.to_string()));
            wake();
        });
        match started {
            Ok(_) => self.job = Some((load, rx)),
            Err(e) => self.error = Some(format!("cannot start the import: the system refused a thread ({e})")),
        }
    }

    pub fn busy(&self) -> bool {
        self.job.is_some()
    }

    fn choice(&self) -> SignalChoice {
        let dbc = self.dbc_text.trim();
        SignalChoice { dbc: (!dbc.is_empty()).then(|| PathBuf::from(dbc)), mapping: self.mapping.clone(), car: self.car.trim().to_string() }
    }
}

fn sparkline(ui: &mut egui::Ui, v: &[f64]) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(90.0, 16.0), Sense::hover());
    if v.len() < 2 {
        return;
    }
    let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let span = if hi > lo { hi - lo } else { 1.0 };
    // At most one point per pixel column: the signal is decimated by stride.
    let stride = (v.len() / 90).max(1);
    let pts: Vec<egui::Pos2> = v
        .iter()
        .step_by(stride)
        .enumerate()
        .map(|(i, &x)| {
            egui::pos2(
                rect.left() + i as f32 * rect.width() / (v.len() / stride).max(1) as f32,
                rect.bottom() - ((x - lo) / span) as f32 * rect.height(),
            )
        })
        .collect();
    ui.painter().add(egui::Shape::line(pts, Stroke::new(1.0, Color32::from_rgb(90, 140, 200))));
}

fn role_row(ui: &mut egui::Ui, p: &mut SignalPicker, role: Quantity) {
    let key = p.mapping.get(role).map(|(k, _)| k.to_string());
    ui.radio_value(&mut p.target, role, role.label());
    match key {
        Some(k) => {
            let e = p.mapping.channels.get_mut(&k).expect("found");
            let id = ui.label(RichText::new(&k).monospace()).id;
            // Fixed sizes: a grid cell would otherwise shrink the fields to their first letters.
            ui.add_sized([430.0, 20.0], egui::TextEdit::singleline(&mut e.source)).labelled_by(id);
            ui.add_sized([60.0, 20.0], egui::TextEdit::singleline(&mut e.unit).hint_text("unit"));
            ui.checkbox(&mut e.inverted, "invert");
            ui.label(RichText::new(format!("{:.0} %", e.confidence * 100.0)).weak()).on_hover_text(&e.reason);
            if ui.small_button("remove").on_hover_text("Leave this channel out").clicked() {
                p.mapping.channels.remove(&k);
            }
        }
        None => {
            ui.label(RichText::new(role.canonical_channel()).monospace().weak());
            ui.label(RichText::new("not mapped: pick a signal in the list").weak());
            ui.label("");
            ui.label("");
            ui.label("");
            ui.label("");
        }
    }
    ui.end_row();
}

/// Assign signal `name` (unit `unit`) to the picker's target channel.
fn assign(p: &mut SignalPicker, name: &str, unit: &str) {
    let role = p.target;
    let channel = if role == Quantity::SteerTorque && crate::data::signal_map::unit_is_unknown(unit) {
        crate::data::signal_map::RAW_TORQUE.to_string()
    } else {
        role.canonical_channel().to_string()
    };
    let source = if name.chars().all(|c| c.is_alphanumeric() || matches!(c, '_' | '.')) { name.to_string() } else { format!("{name:?}") };
    let entry =
        MappedChannel { source, unit: unit.to_string(), inverted: false, confidence: 1.0, reason: "chosen in the signal picker".into() };
    let _ = p.mapping.set(&channel, entry);
}

/// Show the first queued picker; a file whose import finished comes back as its outcome (loaded,
/// or failed with its sentence). `waker` wakes the window when a background import ends.
pub fn show(ctx: &egui::Context, queue: &mut VecDeque<SignalPicker>, waker: &Waker) -> Option<LoadOutcome> {
    let waker = waker.clone();
    let p = queue.front_mut()?;
    // A finished background import.
    let mut loaded: Option<LoadOutcome> = None;
    if let Some((load, rx)) = &p.job {
        if let Ok(result) = rx.try_recv() {
            let load = *load;
            p.job = None;
            match result {
                Ok(imp) if load => {
                    let mut state = p.state.clone();
                    state.signals = Some(p.choice());
                    loaded = Some(finish_import(p.path.clone(), imp, &state));
                }
                other => p.take(other),
            }
        }
    }
    if let Some(outcome) = loaded {
        queue.pop_front();
        return Some(outcome);
    }
    let mut skip = false;
    let mut start: Option<bool> = None;
    egui::Window::new("Choose signals").collapsible(false).resizable(true).default_width(1000.0).min_width(900.0).show(ctx, |ui| {
        ui.label(RichText::new(p.path.display().to_string()).strong());
        ui.horizontal(|ui| {
            let l = ui.label("DBC").id;
            ui.add(egui::TextEdit::singleline(&mut p.dbc_text).desired_width(500.0).hint_text("the car's .dbc (CAN logs only)")).labelled_by(l);
            let l = ui.label("car").id;
            ui.text_edit_singleline(&mut p.car).labelled_by(l);
        });
        ui.label(RichText::new("Proposed from signal names, units and values; edit an expression (sums such as A + B, -A, 0.5*A), or pick the channel on the left and click a signal in the list.").weak().small());
        egui::Grid::new("signal_roles").num_columns(7).striped(true).show(ui, |ui| {
            for role in [Quantity::Speed, Quantity::SteerAngle, Quantity::LatAcc, Quantity::YawRate, Quantity::SteerTorque] {
                role_row(ui, p, role);
            }
        });
        ui.separator();
        for w in p.warnings.clone() {
            // The fix button first: a wrapping label would push it out of the window.
            ui.horizontal(|ui| {
                if let Some(Fix::Invert(stem)) = &w.fix {
                    if ui.button(format!("Invert {stem}")).clicked() {
                        if let Some(role) = role_by_name(stem) {
                            if let Some((k, _)) = p.mapping.get(role).map(|(k, v)| (k.to_string(), v.clone())) {
                                let e = p.mapping.channels.get_mut(&k).expect("found");
                                e.inverted = !e.inverted;
                                p.warnings.retain(|x| x != &w);
                            }
                        }
                    }
                }
                if let Some(Fix::Unit { channel, unit }) = &w.fix {
                    if ui.button(format!("Read {channel} as {unit}")).clicked() {
                        if let Some((role, _)) = channel_role(channel) {
                            if let Some((k, _)) = p.mapping.get(role).map(|(k, v)| (k.to_string(), v.clone())) {
                                p.mapping.channels.get_mut(&k).expect("found").unit = unit.clone();
                                p.warnings.retain(|x| x != &w);
                            }
                        }
                    }
                }
                ui.add(egui::Label::new(RichText::new(&w.message).color(plots::WARN)).wrap());
            });
        }
        if let Some(e) = &p.error {
            ui.add(egui::Label::new(RichText::new(e).color(plots::ERROR)).wrap());
        }
        ui.horizontal(|ui| {
            if p.busy() {
                ui.spinner();
                ui.label("reading…");
            } else {
                if ui.button("Check").on_hover_text("Import with this mapping and run the plausibility checks").clicked() {
                    start = Some(false);
                }
                if ui.button("Load").clicked() {
                    start = Some(true);
                }
            }
            if ui.button("Skip this file").clicked() {
                skip = true;
            }
        });
        ui.separator();
        ui.horizontal(|ui| {
            let l = ui.label("search").id;
            ui.text_edit_singleline(&mut p.search).labelled_by(l);
            ui.label(RichText::new(format!("click a signal to use it as the {}", p.target.label())).weak());
        });
        let needle = p.search.to_lowercase();
        let mut clicked: Option<(String, String)> = None;
        egui::ScrollArea::vertical().max_height(260.0).show(ui, |ui| {
            egui::Grid::new("signal_list").num_columns(4).striped(true).show(ui, |ui| {
                if let Some(set) = &p.signals {
                    for s in set.signals.iter().filter(|s| needle.is_empty() || s.qualified_name().to_lowercase().contains(&needle)).take(300) {
                        let q = s.qualified_name();
                        if ui.link(&q).clicked() {
                            clicked = Some((q.clone(), s.unit.clone()));
                        }
                        ui.label(if s.unit.is_empty() { "-".to_string() } else { s.unit.clone() });
                        ui.label(format!("{:.0} Hz", crate::data::time_base::sample_rate(&s.time_s)));
                        sparkline(ui, &s.values);
                        ui.end_row();
                    }
                }
            });
        });
        if let Some((name, unit)) = clicked {
            assign(p, &name, &unit);
        }
    });
    if let Some(load) = start {
        p.start(load, move || {
            if let Ok(g) = waker.lock() {
                if let Some(f) = g.as_ref() {
                    f();
                }
            }
        });
    }
    if skip {
        queue.pop_front();
    }
    None
}
