//! The diagnose view's plots: recorded against the base model and the model with the effect,
//! the residual with the shown candidate's signature, the residual by phase and speed, and the
//! fits' RMS per iteration. They draw from the state and change nothing.

use eframe::egui::{self, RichText};
use egui_plot::Plot;

use crate::analysis::fit::{Iteration, Rms};
use crate::analysis::gap::Traces;
use crate::analysis::residual::ResidualReport;

use super::super::super::export::ExportRequest;
use super::super::super::plots;
use super::super::super::render::{show, show_column};
use super::state::{Found, State};

pub(super) use super::super::super::plots::short_source as short;

/// Recorded against the base model and, once added, the model with the effect: ay and Td over
/// time and the torque loop, with the largest misfits of the base model marked. Drawn from the
/// library's plot description, so each plot exports (SVG, PNG, CSV) from its context menu.
pub(super) fn closing_the_gap(ui: &mut egui::Ui, s: &State, f: &Found) -> Option<ExportRequest> {
    use crate::plot::{colour, Axes, Figure, Marker, Quantity, Series};
    let k = s.run;
    let (Some(rec), Some(base), Some(run)) = (f.gap.recorded.get(k), f.gap.base.get(k), f.diagnosis.baseline_residual.runs.get(k)) else {
        return None;
    };
    // The model with the effect: the finished fit, else the running fit's latest iteration.
    let live = s.live_traces(k);
    let (with, label): (Option<Traces>, String) = match (&s.added, live) {
        (_, Some(t)) => (Some(t), "with the effect (fit running)".into()),
        (Some(a), None) => (a.traces.get(k).cloned(), format!("with {}", a.effect)),
        (None, None) => (None, String::new()),
    };
    ui.label(RichText::new(if with.is_some() { "Closing the gap" } else { "Recorded against the fitted base model" }).strong());
    ui.label(
        RichText::new("2 Hz filtered as the RMS errors are (MODEL.md §8); crosses: the base model's largest misfits, on the recording; right-click a plot to export it").weak(),
    );
    let t = &run.t;
    let gap = f.gap.gaps.get(k)?;
    let marks = |idx: &[usize], x: Option<&[f64]>, y: &[f64]| -> Series {
        let idx: Vec<usize> = idx.iter().copied().filter(|&i| i < y.len()).collect();
        let xs = idx.iter().map(|&i| x.map_or(t[i], |x| x[i])).collect();
        Series::points("largest misfit", xs, idx.iter().map(|&i| y[i]).collect(), colour::ERROR, Marker::Cross, false).radius(7.0)
    };
    let time = || Quantity::new("time", "s");
    let mut fig = Figure::new("", format!("{}: recorded against the fitted base model", run.source));
    fig.shared_x = true;
    // Without an accelerometer nothing recorded is drawn in ay: the models' lines still are.
    let mut ay = Axes::new("lateral acceleration", time(), Quantity::new("ay", "g"));
    if let Some(r) = &rec.lat_acc_g {
        ay.push(Series::line("recorded", t.clone(), r.clone(), colour::RECORDED));
        ay.push(marks(&gap.worst_lat_acc, None, r));
    } else {
        ay.note = Some("no lateral acceleration channel: the models' are simulated, not compared".into());
    }
    if let Some(b) = &base.lat_acc_g {
        ay.push(Series::line("base model", t.clone(), b.clone(), colour::FIT).dashed());
    }
    if let Some(w) = with.as_ref().and_then(|w| w.lat_acc_g.as_ref()) {
        ay.push(Series::line(label.clone(), t.clone(), w.clone(), colour::SIMULATED));
    }
    fig.panels.push(ay);
    // No torque in Nm (none recorded, or raw counts): no empty axes, a sentence after the plots.
    let torque = rec.torque_nm.as_ref().zip(base.torque_nm.as_ref());
    if let Some((rt, bt)) = torque {
        let mut td = Axes::new("steering torque", time(), Quantity::new("Td", "Nm"));
        td.push(Series::line("recorded", t.clone(), rt.clone(), colour::RECORDED));
        td.push(Series::line("base model", t.clone(), bt.clone(), colour::FIT).dashed());
        if let Some(w) = with.as_ref().and_then(|w| w.torque_nm.as_ref()) {
            td.push(Series::line(label.clone(), t.clone(), w.clone(), colour::SIMULATED));
        }
        td.push(marks(&gap.worst_torque, None, rt));
        td.legend = None;
        fig.panels.push(td);
    }
    let w = (ui.available_width() * 0.62).max(260.0);
    let mut req = None;
    ui.horizontal_top(|ui| {
        ui.vertical(|ui| {
            ui.set_width(w);
            req = show_column(ui, "diagnose_gap", &fig, 150.0);
            if torque.is_none() {
                plots::no_torque_note(ui, "no torque to compare in Nm");
            }
        });
        // The torque loop (Td against ay, paper Fig. 8): where the hysteresis differs.
        if let (Some((rt, bt)), Some(ra), Some(ba)) = (torque, &rec.lat_acc_g, &base.lat_acc_g) {
            let mut lp = Axes::new("torque loop", Quantity::new("ay", "g"), Quantity::new("Td", "Nm"));
            lp.push(Series::line("recorded", ra.clone(), rt.clone(), colour::RECORDED));
            lp.push(Series::line("base model", ba.clone(), bt.clone(), colour::FIT).dashed());
            if let Some((wa, wt)) = with.as_ref().and_then(|w| w.lat_acc_g.as_ref().zip(w.torque_nm.as_ref())) {
                lp.push(Series::line(label.clone(), wa.clone(), wt.clone(), colour::SIMULATED));
            }
            lp.push(marks(&gap.worst_torque, Some(ra), rt));
            lp.legend = None;
            let plot =
                egui_plot::Plot::new("diagnose_gap_loop").allow_scroll(false).height(306.0).width((ui.available_width() - 4.0).max(200.0));
            let (_, r) = show(ui, plot, &lp, true);
            req = req.take().or(r);
        }
    });
    req
}

/// Residual of ay and Td over time for the picked run with the shown candidate's signature drawn
/// over it, and the RMS by manoeuvre phase and by speed (before and, once added, after).
pub(super) fn where_it_fails(ui: &mut egui::Ui, s: &State, f: &Found) -> Option<ExportRequest> {
    let rep = &f.diagnosis.baseline_residual;
    ui.label(RichText::new("Where it fails").strong());
    let after = s.added.as_ref().map(|a| &a.residual);
    let req = by_group(ui, rep, after);
    let Some(run) = rep.runs.get(s.run) else { return req };
    ui.label(
        RichText::new(format!(
            "residual (recorded − fitted base model) of {} at {:.0} km/h; thin: raw, bold: 2 Hz filtered; crosses: the largest misfits; dashed: the shown candidate's predicted signature",
            short(&run.source),
            run.speed_kmh
        ))
        .weak(),
    );
    let sig = f.gap.signatures.get(s.run).and_then(|sigs| sigs.iter().find(|g| Some(g.effect) == s.shown));
    let gap = f.gap.gaps.get(s.run);
    // Drawn from the library's plot description: each residual plot exports (SVG, PNG, CSV).
    use crate::plot::{colour, Axes, Figure, Marker, Quantity, Series};
    let mut fig = Figure::new("", format!("residual of {}: recorded - fitted base model", run.source));
    fig.shared_x = true;
    let mut missing = Vec::new();
    for (title, name, unit, res, filt, sig) in [
        (
            "ay residual",
            "ay residual",
            "g",
            run.lat_acc_g.as_ref(),
            gap.and_then(|g| Some((g.lat_acc_g.as_ref()?, &g.worst_lat_acc))),
            sig.map(|g| &g.lat_acc_g),
        ),
        (
            "Td residual",
            "Td residual",
            "Nm",
            run.torque_nm.as_ref(),
            gap.and_then(|g| Some((g.torque_nm.as_ref()?, &g.worst_torque))),
            sig.and_then(|g| g.torque_nm.as_ref()),
        ),
    ] {
        let Some(res) = res else {
            missing.push(if unit == "g" { "no lateral acceleration residual" } else { "no torque residual" });
            continue;
        };
        let mut a = Axes::new(title, Quantity::new("time", "s"), Quantity::new(name, unit));
        a.push(Series::line("residual", run.t.clone(), res.clone(), colour::faded(colour::RESIDUAL, 0.55)).width(1.0));
        if let Some((fr, idx)) = filt {
            a.push(Series::line("filtered", run.t.clone(), fr.clone(), colour::RESIDUAL).width(2.0));
            let idx: Vec<usize> = idx.iter().copied().filter(|&i| i < fr.len()).collect();
            let (x, y) = idx.iter().map(|&i| (run.t[i], fr[i])).unzip();
            a.push(Series::points("largest misfit", x, y, colour::ERROR, Marker::Cross, false).radius(7.0));
        }
        if let Some(sig) = sig {
            a.push(Series::line(format!("{} signature", s.shown.unwrap_or("")), run.t.clone(), sig.clone(), colour::SIMULATED).dashed());
        }
        // One legend for both (the Td plot's lines are the same kinds).
        if !fig.panels.is_empty() {
            a.legend = None;
        }
        fig.panels.push(a);
    }
    let req = req.or(show_column(ui, "diagnose_residual", &fig, 140.0));
    for m in missing {
        plots::no_torque_note(ui, m);
    }
    req
}

/// RMS of the residual by manoeuvre phase and by speed as bars, base model against the model with
/// the added effect (`plot::charts::residual_by_group`, so each exports from its context menu);
/// the table below gives the numbers and the means (a mean off zero is a bias).
fn by_group(ui: &mut egui::Ui, before: &ResidualReport, after: Option<&ResidualReport>) -> Option<ExportRequest> {
    let fig = crate::plot::charts::residual_by_group(before, after);
    let w = ui.available_width().max(300.0);
    ui.label(
        RichText::new(if after.is_some() {
            "RMS of the residual by manoeuvre phase and by speed: grey the base model, orange with the effect"
        } else {
            "RMS of the residual by manoeuvre phase and by speed"
        })
        .weak(),
    );
    let mut req = None;
    ui.vertical(|ui| {
        for (i, a) in fig.panels.iter().enumerate() {
            ui.label(RichText::new(&a.title).small());
            if let Some(note) = &a.note {
                plots::no_torque_note(ui, note);
                continue;
            }
            let plot = Plot::new(("diagnose_groups", i)).allow_scroll(false).height(115.0).width(w);
            let (_, r) = show(ui, plot, a, false);
            req = req.take().or(r);
        }
    });
    egui::CollapsingHeader::new("residual by phase and speed (numbers)").id_salt("diagnose_groups_table").show(ui, |ui| {
        egui::Grid::new("diagnose_groups").striped(true).spacing([14.0, 2.0]).show(ui, |ui| {
            for h in ["group", "ay RMS (g)", "ay mean (g)", "Td RMS (Nm)", "Td mean (Nm)"] {
                ui.strong(h);
            }
            ui.end_row();
            for (kind, groups) in [("phase", &before.by_phase), ("speed", &before.by_speed)] {
                for g in groups.iter() {
                    ui.label(format!("{kind}: {}", g.group));
                    ui.label(plots::fmt_opt(g.lat_acc_rms_g, 4, ""));
                    ui.label(plots::fmt_opt(g.lat_acc_mean_g, 4, ""));
                    ui.label(plots::fmt_opt(g.torque_rms_nm, 3, ""));
                    ui.label(plots::fmt_opt(g.torque_mean_nm, 3, ""));
                    ui.end_row();
                }
            }
        });
    });
    req
}

/// The filtered RMS of ay and Td per fit iteration, with the measurement floor when known
/// (`plot::charts::fit_iterations`), side by side; returns an export asked for.
pub(super) fn rms_plot(ui: &mut egui::Ui, id: &str, its: &[Iteration], floor: Option<&Rms>) -> Option<ExportRequest> {
    let fig = crate::plot::charts::fit_iterations(its, floor);
    let mut req = None;
    ui.horizontal(|ui| {
        let w = (ui.available_width() / 2.0 - 8.0).max(150.0);
        for a in &fig.panels {
            ui.vertical(|ui| {
                ui.label(RichText::new(format!("{} per fit iteration", a.title)).small());
                let plot = Plot::new((id, a.title.as_str())).allow_scroll(false).height(120.0).width(w);
                let (_, r) = show(ui, plot, a, true);
                req = req.take().or(r);
            });
        }
    });
    req
}
