//! "From log to simulator": one panel that walks a new user through a real car in order, each
//! step with its result, what is wrong with it and the next step: the measured data, the car (data
//! sheet or preset), the drive's manoeuvres, the fit with validation on an unseen part, what is
//! missing, the report and the export.
//!
//! Every step is a library call (`analysis::events`, `fit::validate::fit_with_holdout`, the
//! diagnosis); the other views hold the details.

mod state;

use eframe::egui::{self, Color32, RichText};

use crate::analysis::diagnose::Conclusion;

use super::super::dialogs::Purpose;
use super::super::plots;
use super::super::workbench::{Workbench, Written};
use super::diagnose;

pub use state::{apply as apply_flow, change, Action as FlowAction, Errors, Fitted, State, UnseenPart, DEFAULT_HOLDOUT_PCT};

/// What the panel asks for: its own actions, or a step carried out by another part of the window.
#[derive(Clone, Debug)]
pub enum Action {
    Flow(FlowAction),
    /// A plot's export (SVG, PNG, CSV) from its context menu.
    ExportPlot(Box<super::super::export::ExportRequest>),
    OpenRecordings,
    LoadMeasuredExample,
    NewCar,
    Diagnose(diagnose::Action),
    Export(Purpose, String),
}

/// The car flow draws its own state and, in its "what is missing" step, the diagnosis's (`diag`).
pub fn ui(ui: &mut egui::Ui, state: &mut State, diag: &mut diagnose::State, wb: &mut Workbench) {
    let actions = draw(ui, state, diag, wb);
    super::apply_after_drawing(ui, actions, |a| apply(state, diag, wb, a));
}

pub fn apply(state: &mut State, diag: &mut diagnose::State, wb: &mut Workbench, action: Action) {
    match action {
        Action::Flow(a) => state::apply(state, wb, a),
        Action::OpenRecordings => wb.dialogs.request(Purpose::OpenRecordings, ""),
        Action::LoadMeasuredExample => wb.load_measured_example(),
        // The form opens on the loaded car's sheet, not a default car.
        Action::NewCar => {
            wb.new_car = super::super::new_car::NewCarForm::from_preset(&wb.base.preset);
            wb.new_car.open = true;
        }
        Action::Diagnose(a) => diagnose::apply(diag, wb, a),
        Action::Export(p, name) => wb.dialogs.request(p, &name),
        Action::ExportPlot(req) => wb.request_export(*req),
    }
}

fn step(ui: &mut egui::Ui, n: usize, title: &str, done: bool) {
    ui.add_space(6.0);
    let (mark, colour) = if done { ("done", plots::GOOD) } else { ("to do", plots::WARN) };
    ui.horizontal(|ui| {
        ui.label(RichText::new(mark).color(colour).strong());
        ui.label(RichText::new(format!("{n}. {title}")).strong().size(15.0));
    });
}

/// `v` to four significant figures, without an exponent for everyday magnitudes.
fn sig4(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let digits = (3 - v.abs().log10().floor() as i32).max(0) as usize;
    if v.abs() >= 1e-3 && v.abs() < 1e6 {
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}

fn note(ui: &mut egui::Ui, text: impl Into<String>, colour: Color32) {
    ui.label(RichText::new(text.into()).color(colour));
}

/// The panel from the window's state; what the user asked for comes back as actions.
pub fn draw(ui: &mut egui::Ui, state: &State, diag: &diagnose::State, wb: &Workbench) -> Vec<Action> {
    let mut out = Vec::new();
    let width = ui.available_width();
    egui::ScrollArea::vertical().id_salt("car_flow_scroll").show(ui, |ui| {
        ui.set_max_width(width);
        let car = wb.active_car();
        data_step(ui, wb, car.as_deref(), &mut out);
        let Some(car) = car else { return };
        car_step(ui, wb, &mut out);
        manoeuvres_step(ui, state, wb);
        fit_step(ui, state, wb, &car, &mut out);
        missing_step(ui, diag, &car, &mut out);
        report_step(ui, wb, &export_stem(wb, &car), &mut out);
        export_step(ui, wb, &export_stem(wb, &car), &mut out);
    });
    out
}

fn data_step(ui: &mut egui::Ui, wb: &Workbench, car: Option<&str>, out: &mut Vec<Action>) {
    step(ui, 1, "Measured data", car.is_some());
    ui.horizontal_wrapped(|ui| {
        if ui
            .button("Open a log…")
            .on_hover_text(
                "CSV of any logger, CAN log with its DBC (candump, ASC, BLF, PCAN trace), MDF4, VBOX or MATLAB; or drop it on the window",
            )
            .clicked()
        {
            out.push(Action::OpenRecordings);
        }
        if ui.button("Try the measured example").on_hover_text("one minute of a real 2017 Toyota RAV4, raw CAN + DBC").clicked() {
            out.push(Action::LoadMeasuredExample);
        }
    });
    let Some(car) = car else {
        note(
            ui,
            "Next: open a log of the car (a test-track run or an ordinary drive). The signal picker asks what it cannot tell.",
            plots::WARN,
        );
        return;
    };
    let runs: Vec<_> = wb.runs.visible_of(car).collect();
    let secs: f64 = runs.iter().map(|r| r.rec.time_s.last().unwrap_or(&0.0) - r.rec.time_s.first().unwrap_or(&0.0)).sum();
    let first = runs.first().map(|r| r.rec.clone());
    let channels = first.as_ref().map_or(String::new(), |r| {
        let raw = r.extra.iter().any(|(k, _)| k == crate::data::signal_map::RAW_TORQUE);
        let mut c = vec!["speed", "steering angle"];
        if r.lat_acc_mps2.is_some() {
            c.push("lateral acceleration");
        }
        if r.yaw_rate_radps.is_some() {
            c.push("yaw rate");
        }
        if r.steer_torque_nm.is_some() {
            c.push("torque (Nm)");
        } else if raw {
            c.push("torque in raw counts only (its scale to Nm unknown)");
        }
        c.join(", ")
    });
    let measured = runs.iter().any(|r| !r.rec.synthetic());
    ui.label(format!(
        "{car}: {} run(s), {secs:.0} s, {}; channels: {channels}",
        runs.len(),
        if measured { "measured" } else { "synthetic" }
    ));
    if let Some(r) = wb.selected_run().filter(|r| r.car() == car) {
        if !r.warnings.is_empty() {
            egui::CollapsingHeader::new(RichText::new(format!("{} note(s) from reading the log", r.warnings.len())).color(plots::WARN))
                .id_salt("car_flow_load_notes")
                .show(ui, |ui| {
                    for w in &r.warnings {
                        note(ui, w, plots::WARN);
                    }
                });
        }
    }
}

fn car_step(ui: &mut egui::Ui, wb: &Workbench, out: &mut Vec<Action>) {
    let preset = &wb.base.preset;
    let given = preset.given();
    let paper = preset.name.starts_with("paper-");
    let measured = wb.selected_run().is_some_and(|r| !r.rec.synthetic());
    step(ui, 2, "The car", !(paper && measured));
    let names: Vec<&str> = given.iter().map(|p| p.name()).collect();
    ui.label(format!(
        "preset {}{}; given by the data sheet (held unless freed): {}",
        preset.name,
        if wb.modified() { " (modified)" } else { "" },
        if names.is_empty() { "nothing".to_string() } else { names.join(", ") }
    ));
    ui.horizontal_wrapped(|ui| {
        if ui.button("Enter the data sheet…").on_hover_text("mass, wheelbase, CG, steering ratio: the figures a data sheet gives").clicked()
        {
            out.push(Action::NewCar);
        }
    });
    if paper && measured {
        note(
            ui,
            "The paper's car is not this car: enter its data sheet or open its preset (Presets menu), so what the data sheet says is kept.",
            plots::WARN,
        );
    }
}

fn manoeuvres_step(ui: &mut egui::Ui, state: &State, wb: &Workbench) {
    let Some(run) = wb.selected_run() else { return };
    let Some((_, found)) = state.events.as_ref().filter(|(s, _)| *s == run.rec.source) else {
        step(ui, 3, "The drive's manoeuvres", false);
        ui.horizontal(|ui| {
            ui.spinner();
            ui.label("finding the manoeuvres");
        });
        return;
    };
    match found {
        Ok(ev) => {
            let valid = ev.valid().count();
            // Done once they are found; how many are valid is said below.
            step(ui, 3, "The drive's manoeuvres", true);
            ui.label(format!(
                "{}: {} manoeuvre(s) found, {valid} valid for the paper's metrics{}",
                plots::short_source(&run.rec.source),
                ev.events.len(),
                if ev.lat_acc_estimated { " (found from v r: no lateral acceleration channel)" } else { "" }
            ));
            let invalid: Vec<_> = ev.events.iter().filter(|e| !e.valid).collect();
            if !invalid.is_empty() {
                egui::CollapsingHeader::new(format!("why {} of them are not valid", invalid.len())).id_salt("car_flow_invalid").show(
                    ui,
                    |ui| {
                        for e in invalid {
                            let why = e.invalid_reason().unwrap_or_default();
                            note(ui, format!("event {} ({:.1}-{:.1} s): {why}", e.index, e.start_s, e.end_s), plots::FIT);
                        }
                    },
                );
            }
            if valid == 0 {
                note(ui, "No manoeuvre is valid for the paper's metrics; the fit below uses the whole recording all the same.", plots::FIT);
            }
        }
        Err(e) => {
            step(ui, 3, "The drive's manoeuvres", false);
            note(ui, e, plots::WARN);
        }
    }
}

fn fit_step(ui: &mut egui::Ui, state: &State, wb: &Workbench, car: &str, out: &mut Vec<Action>) {
    let s = &state;
    let fitted = s.fitted.as_ref().filter(|f| f.car == car);
    step(ui, 4, "Fit with validation", fitted.is_some());
    ui.horizontal_wrapped(|ui| {
        let mut pct = s.holdout_pct;
        let l = ui.label("hold out the last").id;
        if ui.add(egui::Slider::new(&mut pct, 10.0..=70.0).suffix(" %").integer().step_by(5.0)).labelled_by(l).changed() {
            out.push(Action::Flow(FlowAction::SetHoldout(pct)));
        }
        ui.label("of each run, unseen by the fit");
        if ui.add_enabled(!s.fitting(), egui::Button::new("Fit and validate")).clicked() {
            out.push(Action::Flow(FlowAction::Fit(car.to_string())));
        }
        if let Some((done, total)) = s.progress() {
            ui.spinner();
            if ui.button("Cancel").clicked() {
                out.push(Action::Flow(FlowAction::Cancel));
            }
            ui.label(format!("iteration {done} of at most {total}"));
        }
    });
    if let Some(e) = &s.error {
        note(ui, e, plots::ERROR);
    }
    let Some(f) = fitted else {
        note(
            ui,
            "Next: fit. What the data sheet gives stays; only what the data can see is fitted; the sensors' zero points are found.",
            plots::FIT,
        );
        return;
    };
    let r = &f.fit.result;
    let v = &f.fit.validation;
    ui.label(RichText::new(format!("split: {}", f.fit.split)).weak());
    let current = s.current.as_ref();
    egui::Grid::new("car_flow_rms").striped(true).spacing([16.0, 2.0]).show(ui, |ui| {
        ui.strong("RMS error (2 Hz filtered)");
        ui.strong("training");
        ui.strong(format!("validation ({:.0} % unseen)", f.pct));
        if current.is_some() {
            ui.strong("training now");
            ui.strong("validation now");
            ui.strong("change (validation)");
        }
        ui.end_row();
        let now_t = current.map(|c| state::rows(&c.validation.training));
        let now_v = current.map(|c| state::rows(&c.validation.validation));
        for (i, ((name, t, d), (_, val, _))) in state::rows(&v.training).into_iter().zip(state::rows(&v.validation)).enumerate() {
            if t.is_none() && val.is_none() {
                continue;
            }
            ui.label(name);
            ui.label(plots::fmt_opt(t, d, ""));
            ui.label(plots::fmt_opt(val, d, ""));
            if let (Some(nt), Some(nv)) = (&now_t, &now_v) {
                ui.label(plots::fmt_opt(nt[i].1, d, ""));
                ui.label(plots::fmt_opt(nv[i].1, d, ""));
                ui.label(change(val, nv[i].1));
            }
            ui.end_row();
        }
    });
    // Four significant figures, the unit, and the 95 % interval where the data give one.
    let unit = |name: &str| crate::model::P::from_name(name).map_or("", |p| p.def().unit);
    let free: Vec<String> = r
        .free
        .iter()
        .map(|p| {
            let u = unit(p.name);
            let ci = p.ci95.map_or(" (not determined)".to_string(), |[lo, hi]| format!(" [{} to {}]", sig4(lo), sig4(hi)));
            format!("{} = {} {u}{ci}", p.name, sig4(p.value))
        })
        .collect();
    ui.add(egui::Label::new(format!("fitted, with 95 % intervals: {}", free.join("; "))).wrap());
    egui::CollapsingHeader::new(format!("held: {} parameter(s), and why", r.held.len())).id_salt("car_flow_held").show(ui, |ui| {
        for h in &r.held {
            ui.label(format!("{} = {} {}: {}", h.name, sig4(h.value), unit(h.name), h.reason));
        }
    });
    for w in r.warnings.iter().chain(&r.calibration).take(6) {
        note(ui, w, plots::WARN);
    }
    if let Some(req) = unseen_plots(ui, &f.unseen) {
        out.push(Action::ExportPlot(Box::new(req)));
    }
    let using = wb.params == r.params;
    ui.horizontal_wrapped(|ui| {
        if ui
            .add_enabled(!using, egui::Button::new("Use the fitted car"))
            .on_hover_text("the fitted parameters become the window's (Undo goes back)")
            .clicked()
        {
            out.push(Action::Flow(FlowAction::UseFitted));
        }
        if using {
            note(ui, "the window shows the fitted car", plots::GOOD);
        } else if current.is_none() {
            note(ui, "Next: use the fitted car, then ask what is missing.", plots::FIT);
        }
    });
}

/// The first unseen part: recorded against the fitted car, the lateral response on two axes,
/// drawn from the library's plot description so it exports like every plot (right-click).
fn unseen_plots(ui: &mut egui::Ui, parts: &[UnseenPart]) -> Option<super::super::export::ExportRequest> {
    use crate::plot::{colour, Axes, Figure, Quantity, Series};
    let p = parts.first()?;
    ui.label(
        RichText::new(format!(
            "unseen part of {}: recorded (blue) against the fitted car (orange), 2 Hz filtered",
            plots::short_source(&p.source)
        ))
        .weak(),
    );
    let mut fig = Figure::new("", format!("the unseen part of {} against the fitted car", p.source));
    fig.shared_x = true;
    for (title, name, unit, rec, model) in [
        ("lateral acceleration", "ay", "g", &p.lat_acc_recorded, &p.lat_acc_model),
        ("yaw rate", "yaw rate", "deg/s", &p.yaw_rate_recorded, &p.yaw_rate_model),
    ] {
        let Some(rec) = rec else { continue };
        let mut a = Axes::new(title, Quantity::new("time", "s"), Quantity::new(name, unit));
        a.push(Series::line("recorded", p.t.clone(), rec.clone(), colour::RECORDED));
        a.push(Series::line("fitted car", p.t.clone(), model.clone(), colour::SIMULATED));
        a.legend = Some(crate::plot::Corner::RightTop);
        fig.panels.push(a);
    }
    super::super::render::show_column(ui, "car_flow_unseen", &fig, 120.0)
}

fn missing_step(ui: &mut egui::Ui, d: &diagnose::State, car: &str, out: &mut Vec<Action>) {
    let found = d.found.as_ref().filter(|_| d.car.as_deref() == Some(car));
    let added = d.added.as_ref().filter(|_| found.is_some());
    // Done once the diagnosis has answered for this car, whatever it concluded.
    step(ui, 5, "What is missing?", found.is_some());
    ui.horizontal_wrapped(|ui| {
        if ui
            .add_enabled(!d.running(), egui::Button::new("Diagnose this car"))
            .on_hover_text("the default base fit, then every effect of the library tried")
            .clicked()
        {
            out.push(Action::Diagnose(diagnose::Action::Diagnose(car.to_string())));
        }
        if let Some(p) = d.progress() {
            ui.spinner();
            ui.label(p.stage());
        }
    });
    let Some(f) = found else { return };
    let dg = &f.diagnosis;
    match (dg.conclusion, dg.verdict) {
        (Conclusion::Found, Some(v)) => {
            if dg.weak_lead() {
                note(ui, format!("a weak lead: {v} (its signature is not in the data)"), plots::WARN);
            } else {
                note(ui, format!("missing: {v}"), plots::GOOD);
            }
            if let Some(c) = dg.candidate(v) {
                ui.label(RichText::new(&c.evidence).weak());
            }
            if added.is_none() && !d.fitting() && ui.button(format!("Add {v}")).clicked() {
                out.push(Action::Diagnose(diagnose::Action::AddEffect(v)));
            }
            if d.fitting() {
                ui.spinner();
            }
        }
        _ => {
            ui.label(&dg.summary);
        }
    }
    if let Some(a) = added {
        note(
            ui,
            format!("{} added and fitted: the table of step 4 shows the errors with it, training and validation", a.effect),
            plots::GOOD,
        );
    }
}

/// What the flow's exports are named after: the car and its state (`rav4-2017-fitted-2026-12-25`
/// once the fitted car is the window's, else the preset's name, `-edited` after hand edits).
fn export_stem(wb: &Workbench, car: &str) -> String {
    let safe = |s: &str| s.chars().map(|c| if c.is_alphanumeric() || c == '-' || c == '_' { c } else { '-' }).collect::<String>();
    if wb.fit_origin.is_some() {
        format!("{}-fitted-{}", safe(car).to_lowercase(), crate::app::presets::today())
    } else if wb.modified() {
        format!("{}-edited", safe(&wb.base.preset.name))
    } else {
        safe(&wb.base.preset.name)
    }
}

/// The files of `kinds` the window wrote, as one line under their step.
fn written(ui: &mut egui::Ui, wb: &Workbench, kinds: &[Written]) -> bool {
    let files: Vec<String> = wb.wrote.iter().filter(|(k, _)| kinds.contains(k)).map(|(_, p)| p.display().to_string()).collect();
    if !files.is_empty() {
        note(ui, format!("written: {}", files.join(", ")), plots::GOOD);
    }
    !files.is_empty()
}

fn report_step(ui: &mut egui::Ui, wb: &Workbench, car: &str, out: &mut Vec<Action>) {
    let done = wb.wrote.iter().any(|(k, _)| *k == Written::Report);
    step(ui, 6, "The report", done);
    written(ui, wb, &[Written::Report]);
    if ui.button("Write the report…").on_hover_text("one HTML file: the car against the model, every figure, the RMS tables").clicked() {
        out.push(Action::Export(Purpose::ExportReport, format!("{car}-report.html")));
    }
}

fn export_step(ui: &mut egui::Ui, wb: &Workbench, name: &str, out: &mut Vec<Action>) {
    let kinds = [Written::Preset, Written::Table, Written::Fmu];
    step(ui, 7, "Export for the simulator", wb.wrote.iter().any(|(k, _)| kinds.contains(k)));
    written(ui, wb, &kinds);
    ui.horizontal_wrapped(|ui| {
        if ui.button("Preset JSON…").clicked() {
            out.push(Action::Export(Purpose::ExportPresetJson, format!("{name}.json")));
        }
        if ui.button("Flat parameter table…").clicked() {
            out.push(Action::Export(Purpose::ExportFlatTable, format!("{name}-table.csv")));
        }
        if ui.button("FMU…").on_hover_text("FMI 2.0 co-simulation FMU of the model with these parameters").clicked() {
            out.push(Action::Export(Purpose::ExportFmu, format!("{name}.fmu")));
        }
    });
    ui.label(RichText::new("A Simulink script: steertune export --format simulink (the command line).").weak());
}
