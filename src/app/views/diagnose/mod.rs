//! "What is the model missing?": fit the base model to the active car's runs,
//! show where the residual of ay and Td is largest (over time, by manoeuvre phase and speed), rank
//! the candidate effects of the library by how much of that residual each explains, and add the
//! named effect with one click — the fit runs off the UI thread with its RMS drawn falling
//! iteration by iteration. Plots here leave the mouse wheel to the view's scrolling (drag pans,
//! Ctrl+wheel zooms). When no candidate is significant the view says so instead of promoting
//! the least-bad one.
//!
//! `state.rs` holds the flow's state and jobs; this file draws from it and returns [`Action`]s,
//! which `state::apply` carries out after the frame's drawing; `plots.rs` holds the plots; what
//! the plots show is computed by the library (`analysis::gap`).

mod plots;
mod state;

use eframe::egui::{self, RichText};

use crate::analysis::diagnose::{at_floor, fmt_p, Conclusion, Diagnosis, AT_FLOOR};
use crate::analysis::fit::Rms;
use crate::model::EffectDef;

use super::super::plots as app_plots;
use super::super::workbench::Workbench;

pub use state::{apply, Action, Added, DiagnoseProgress, Found, Phase, State};

pub fn ui(ui: &mut egui::Ui, state: &mut State, wb: &mut Workbench) {
    let Some(car) = wb.active_car() else {
        app_plots::placeholder(ui, "Load a car's recordings to find what the model is missing.", 200.0);
        return;
    };
    let actions = draw(ui, state, wb, &car);
    super::apply_after_drawing(ui, actions, |a| apply(state, wb, a));
}

/// The view from the window's state; what the user asked for comes back as actions.
pub fn draw(ui: &mut egui::Ui, state: &State, wb: &Workbench, car: &str) -> Vec<Action> {
    let mut out = Vec::new();
    let s = &state;
    let n = wb.runs.visible_of(car).count();
    controls(ui, s, car, n, wb.sim.invalid.is_none(), &mut out);
    if let Some(e) = &s.error {
        ui.label(RichText::new(e).color(app_plots::ERROR));
    }
    let Some(found) = &s.found else {
        if !s.running() {
            app_plots::placeholder(
                ui,
                "Diagnose fits the paper's model to this car's runs, shows where it still fails, and tries every physical effect of the library to see which one explains the rest.",
                120.0,
            );
        }
        return out;
    };
    let width = ui.available_width();
    egui::ScrollArea::vertical().id_salt("diagnose_scroll").show(ui, |ui| {
        // Plots size themselves from the width: never wider than the view.
        ui.set_max_width(width);
        // The verdict and its one-click action first: the flow's answer, then its evidence.
        verdict(ui, &found.diagnosis);
        add_it(ui, s, found, wb.params == s.added.as_ref().map_or(wb.params, |a| a.result.params), &mut out);
        ui.separator();
        run_picker(ui, s, found, &mut out);
        if let Some(req) = plots::closing_the_gap(ui, s, found) {
            out.push(Action::ExportPlot(Box::new(req)));
        }
        ui.separator();
        candidates(ui, s, found, &mut out);
        ui.separator();
        if let Some(req) = plots::where_it_fails(ui, s, found) {
            out.push(Action::ExportPlot(Box::new(req)));
        }
    });
    out
}

fn controls(ui: &mut egui::Ui, s: &State, car: &str, n: usize, valid: bool, out: &mut Vec<Action>) {
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new(car).strong());
        ui.label(format!("{n} run(s)"));
        let can = !s.running() && n > 0 && valid;
        if ui
            .add_enabled(can, egui::Button::new("Diagnose"))
            .on_hover_text("fit the current parameters to this car's runs, then try every candidate effect")
            .clicked()
        {
            out.push(Action::Diagnose(car.to_string()));
        }
        if let (Some(t), Some(p)) = (&s.task, s.progress()) {
            ui.spinner();
            // Cancel and the bar first, at fixed places: the stage text after them changes width.
            if ui.add_enabled(!t.cancelling(), egui::Button::new("Cancel")).clicked() {
                out.push(Action::CancelDiagnosis);
            }
            let (frac, text) = p.bar();
            ui.add(egui::ProgressBar::new(frac).desired_width(200.0).text(text));
            ui.label(RichText::new(p.stage()).color(app_plots::WARN));
        }
    });
    // The baseline fit's error falling while it runs.
    if let Some(p) = s.progress().filter(|p| !p.baseline.is_empty()) {
        if let Some(req) = plots::rms_plot(ui, "diagnose_baseline_live", &p.baseline, None) {
            out.push(Action::ExportPlot(Box::new(req)));
        }
    }
}

fn fmt_rms(r: &Rms) -> String {
    format!("ay {}, Td {}", app_plots::fmt_opt(r.lat_acc_g, 4, "g"), app_plots::fmt_opt(r.torque_nm, 3, "Nm"))
}

/// The conclusion in plain words.
fn verdict(ui: &mut egui::Ui, d: &Diagnosis) {
    let (head, colour) = match (d.conclusion, d.verdict) {
        (Conclusion::Found, Some(v)) if d.weak_lead() => (format!("A weak lead: {v} (see the summary for why)"), app_plots::WARN),
        (Conclusion::Found, Some(v)) => (format!("Missing effect found: {v}"), app_plots::GOOD),
        (Conclusion::Noise, _) => ("Nothing is missing: what is left is measurement noise".to_string(), app_plots::FIT),
        (Conclusion::Ambiguous, _) => match &d.ambiguous {
            Some(a) => (format!("Either {} moved, or {} is missing", a.parameters.join(", "), a.effects.join(" or ")), app_plots::WARN),
            None => ("Two explanations fit alike".to_string(), app_plots::WARN),
        },
        _ => ("Nothing in the library explains the residual".to_string(), app_plots::WARN),
    };
    ui.label(RichText::new(head).strong().size(16.0).color(colour));
    ui.label(&d.summary);
    if d.cancelled {
        ui.label(RichText::new("the diagnosis was cancelled: only the candidates fitted so far are ranked").color(app_plots::WARN));
    }
    ui.label(
        RichText::new(format!(
            "base model fitted: {} before, {} after ({} iterations); measurement floor {} (what a model identical to the car would leave: sensor noise and angle resolution)",
            fmt_rms(&d.baseline.rms_before),
            fmt_rms(&d.baseline.rms_after),
            d.baseline.history.len(),
            fmt_rms(&d.floor),
        ))
        .weak(),
    );
    // What the base fit fitted and what it held, with the reasons (MODEL.md §11.9).
    let b = &d.baseline;
    egui::CollapsingHeader::new(format!("Base fit: {} fitted, {} held", b.free.len(), b.held.len())).id_salt("diagnose_free_held").show(
        ui,
        |ui| {
            for f in &b.free {
                let ci = f.ci95.map_or("not determined".to_string(), |[lo, hi]| format!("[{lo:.4}, {hi:.4}]"));
                ui.label(format!("fitted  {} = {:.5} {ci}", f.name, f.value));
            }
            for h in &b.held {
                ui.label(RichText::new(format!("held  {} = {:.5}: {}", h.name, h.value, h.reason)).weak());
            }
            for q in &b.priors {
                ui.label(
                    RichText::new(format!("prior  {} = {:.5} +- {:.5} (its reading while driving straight)", q.name, q.mean, q.sd)).weak(),
                );
            }
        },
    );
}

/// Which run the residual and gap plots show.
fn run_picker(ui: &mut egui::Ui, s: &State, f: &Found, out: &mut Vec<Action>) {
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new("Run").strong());
        let name =
            |k: usize| f.data.runs.get(k).map_or(String::new(), |r| format!("{} ({:.0} km/h)", plots::short(&r.source), r.speed_kmh()));
        egui::ComboBox::from_id_salt("diagnose_run").selected_text(name(s.run)).width(240.0).show_ui(ui, |ui| {
            for k in 0..f.data.runs.len() {
                if ui.selectable_label(s.run == k, name(k)).clicked() {
                    out.push(Action::PickRun(k));
                }
            }
        });
        let rep = &f.diagnosis.baseline_residual;
        if let Some(r) = rep.runs.get(s.run) {
            let rms = |x: &[f64]| (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt();
            ui.label(
                RichText::new(format!(
                    "raw residual of this run: ay {}, Td {}",
                    app_plots::fmt_opt(r.lat_acc_g.as_deref().map(rms), 4, "g"),
                    app_plots::fmt_opt(r.torque_nm.as_deref().map(rms), 3, "Nm")
                ))
                .weak(),
            );
        }
    });
}

/// The ranked candidates and the physics of the one shown.
fn candidates(ui: &mut egui::Ui, s: &State, f: &Found, out: &mut Vec<Action>) {
    let d = &f.diagnosis;
    ui.label(RichText::new("Which effect").strong());
    egui::Grid::new("diagnose_candidates").striped(true).spacing([12.0, 3.0]).show(ui, |ui| {
        // The threshold decides "significant": say it.
        let alpha = crate::analysis::diagnose::DiagnoseConfig::default().alpha;
        for h in ["effect".to_string(), "explains".to_string(), format!("significant (p < {alpha})"), "p".to_string()] {
            ui.strong(h);
        }
        ui.end_row();
        for c in &d.candidates {
            let shown = s.shown == Some(c.effect);
            if ui.selectable_label(shown, c.effect).on_hover_text("show its physics and signature").clicked() {
                out.push(Action::Show(c.effect));
            }
            ui.label(format!("{:.1} %{}", 100.0 * c.explained_fraction, if c.refitted { "" } else { " (linearised)" }));
            ui.label(if c.significant { RichText::new("yes").color(app_plots::GOOD) } else { RichText::new("no").weak() });
            ui.label(fmt_p(c.p_value));
            ui.end_row();
        }
    });
    if let Some(e) = s.shown.and_then(EffectDef::by_name) {
        ui.label(RichText::new(e.name).strong());
        // The evidence sits here, not in the table, so a long sentence wraps to the view's width.
        if let Some(c) = d.candidate(e.name) {
            ui.label(format!("evidence: {}", c.evidence));
        }
        ui.label(e.explanation);
        let touches: Vec<&str> = e
            .touches
            .iter()
            .map(|s| match s {
                crate::model::effects::Signal::LatAcc => "lateral acceleration",
                crate::model::effects::Signal::Torque => "steering torque",
                crate::model::effects::Signal::Angle => "steering angle",
            })
            .collect();
        ui.label(RichText::new(format!("model: {}; touches {}", e.physics, touches.join(", "))).weak());
        if !f.gap.signatures.iter().flatten().any(|g| g.effect == e.name) {
            ui.label(RichText::new("its signature is not drawn: it was only scored linearised, not refitted").weak());
        }
    }
}

/// One click adds the named effect, fits it with the base parameters (the RMS falls live and the
/// gap plots redraw at each iteration) and applies the result; "Remove it" goes back.
/// `current`: the fitted parameters are the window's current ones.
fn add_it(ui: &mut egui::Ui, s: &State, f: &Found, current: bool, out: &mut Vec<Action>) {
    let d = &f.diagnosis;
    ui.label(RichText::new("Add it").strong());
    let Some(effect) = d.verdict.and_then(EffectDef::by_name) else {
        ui.label("No candidate is significant, so there is nothing to add with confidence; adding the best-scoring one would fit noise or the wrong structure.");
        return;
    };
    ui.horizontal_wrapped(|ui| {
        if ui
            .add_enabled(!s.running(), egui::Button::new(format!("Add {} and fit", effect.name)))
            .on_hover_text("switch the effect on at its typical size and fit it together with the base parameters; the result becomes the current parameters (Undo or Remove it goes back)")
            .clicked()
        {
            out.push(Action::AddEffect(effect.name));
        }
        if let Some((_, _, t)) = &s.fit_task {
            ui.spinner();
            ui.label(RichText::new("fitting…").color(app_plots::WARN));
            // Iterations so far against the limit (a converging fit stops well before it).
            // Always drawn while running, so Cancel fit beside it stays where it is.
            let (done, limit) = t.progress();
            let frac = if limit > 0 { done as f32 / limit as f32 } else { 0.0 };
            ui.add(egui::ProgressBar::new(frac).desired_width(180.0).text(format!("iteration {done} (at most {limit})")));
            if ui.add_enabled(!t.cancelling(), egui::Button::new("Cancel fit")).clicked() {
                out.push(Action::CancelFit);
            }
        }
    });
    let its = s.fit_iterations();
    if !its.is_empty() {
        if let Some(req) = plots::rms_plot(ui, "diagnose_fit_live", &its, s.added.as_ref().map(|a| &a.floor)) {
            out.push(Action::ExportPlot(Box::new(req)));
        }
    }
    let Some(added) = &s.added else { return };
    let r = &added.result;
    let (b, a) = (&d.baseline.rms_after, &r.rms_after);
    egui::Grid::new("diagnose_before_after").striped(true).spacing([14.0, 2.0]).show(ui, |ui| {
        for h in ["RMS error (2 Hz filtered)", "ay (g)", "Td (Nm)", "yaw rate (deg/s)"] {
            ui.strong(h);
        }
        ui.end_row();
        ui.label("base model fitted");
        ui.label(app_plots::fmt_opt(b.lat_acc_g, 4, ""));
        ui.label(app_plots::fmt_opt(b.torque_nm, 3, ""));
        ui.label(app_plots::fmt_opt(b.yaw_rate_dps, 3, ""));
        ui.end_row();
        ui.label(RichText::new(format!("with {}", added.effect)).color(app_plots::SIMULATED));
        ui.label(app_plots::fmt_opt(a.lat_acc_g, 4, ""));
        ui.label(app_plots::fmt_opt(a.torque_nm, 3, ""));
        ui.label(app_plots::fmt_opt(a.yaw_rate_dps, 3, ""));
        ui.end_row();
        ui.label(RichText::new("measurement floor").weak()).on_hover_text(
            "what a model identical to the car would leave on these recordings: sensor noise and angle resolution replayed through the model with the effect",
        );
        ui.label(RichText::new(app_plots::fmt_opt(added.floor.lat_acc_g, 4, "")).weak());
        ui.label(RichText::new(app_plots::fmt_opt(added.floor.torque_nm, 3, "")).weak());
        ui.label(RichText::new(app_plots::fmt_opt(added.floor.yaw_rate_dps, 3, "")).weak());
        ui.end_row();
        let cut = |x: f64, y: f64| if x > 0.0 { format!("{:+.0} %", 100.0 * (y - x) / x) } else { "—".into() };
        ui.label("change");
        ui.label(b.lat_acc_g.zip(a.lat_acc_g).map_or("—".into(), |(x, y)| cut(x, y)));
        ui.label(b.torque_nm.zip(a.torque_nm).map_or("—".into(), |(x, y)| cut(x, y)));
        ui.label(b.yaw_rate_dps.zip(a.yaw_rate_dps).map_or("—".into(), |(x, y)| cut(x, y)));
        ui.end_row();
    });
    // Closed when every signal is down at what a perfect model would leave.
    let floor = &added.floor;
    if at_floor(a, floor) {
        ui.label(
            RichText::new(format!("the error is at the measurement floor (within {AT_FLOOR}x): the gap is closed")).color(app_plots::GOOD),
        );
    } else {
        let above: Vec<String> =
            [("ay", a.lat_acc_g, floor.lat_acc_g), ("Td", a.torque_nm, floor.torque_nm), ("yaw rate", a.yaw_rate_dps, floor.yaw_rate_dps)]
                .into_iter()
                .filter_map(|(n, e, f)| {
                    Some((n, e?, f?)).filter(|(_, e, f)| *e > AT_FLOOR * f).map(|(n, e, f)| format!("{n} {:.1}x", e / f))
                })
                .collect();
        ui.label(
            RichText::new(format!(
                "still above the measurement floor ({}): diagnose again from here to look for a second effect",
                above.join(", ")
            ))
            .color(app_plots::WARN),
        );
    }
    for p in r.free.iter().filter(|p| p.effect.is_some()) {
        ui.label(format!("{} = {:.4}{}", p.name, p.value, p.std.map_or(String::new(), |s| format!(" ± {:.4} (95 %)", 1.96 * s))));
    }
    for w in &r.warnings {
        ui.label(RichText::new(w).color(app_plots::WARN));
    }
    ui.horizontal(|ui| {
        if !current {
            if ui.button("Use the fitted parameters").on_hover_text("make them the current parameters again").clicked() {
                out.push(Action::UseFitted);
            }
        } else {
            ui.label(RichText::new("these are the current parameters").weak());
        }
        if ui.button("Remove it").on_hover_text("go back to the parameters before the effect was added").clicked() {
            out.push(Action::RemoveEffect);
        }
    });
}
