//! Time series (paper Fig. 8): the selected run's recorded lateral acceleration, driver torque,
//! steering angle and speed against the open-loop replay of the same run, with the residuals
//! (car - model, the part a missing effect has to explain) below, and the largest misfits (of the
//! 2 Hz filtered residual, what the RMS errors measure) marked on signals and residuals. The
//! figure is the library's (`plot::figures::time_series`, also in the report); all plots share
//! the x axis (zoom/pan one, the others follow); right-click a plot to export it.

use eframe::egui::{self, RichText};

use crate::plot::figures::{self, RunTrace};

use super::super::export::ExportRequest;
use super::super::plots;
use super::super::render;
use super::super::workbench::Workbench;

pub fn ui(ui: &mut egui::Ui, wb: &mut Workbench) {
    if let Some(req) = draw(ui, wb) {
        wb.request_export(req);
    }
}

fn draw(ui: &mut egui::Ui, wb: &Workbench) -> Option<ExportRequest> {
    let Some(run) = wb.selected_run() else {
        plots::placeholder(ui, "Select a run in the runs panel (or load recordings) to see it against the model.", 200.0);
        return None;
    };
    let (w0, w1) = run.window();
    let sim = wb.sim_of(run.id);
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new(run.label()).strong());
        ui.label(format!(
            "{} · b = {} · metric window {w0:.2}–{w1:.2} s",
            run.car(),
            run.cone_distance().map_or("?".into(), |b| format!("{b} m"))
        ));
        ui.label(RichText::new("recorded").color(plots::RECORDED));
        ui.label(RichText::new("simulated (open-loop replay: the recorded angle and speed drive the model)").color(plots::SIMULATED));
    });
    let sim = match sim {
        Some(Ok(s)) => Some(s),
        Some(Err(e)) => {
            ui.label(RichText::new(format!("replay failed: {e}")).color(plots::ERROR));
            None
        }
        None => {
            match &run.input {
                Err(e) => ui.label(RichText::new(format!("cannot replay this run: {e}")).color(plots::ERROR)),
                Ok(_) => ui.label(RichText::new("replaying…").color(plots::WARN)),
            };
            None
        }
    };
    let input = run.input.as_ref().ok().map(|i| i.as_ref());
    let fig = figures::time_series(&RunTrace { rec: &run.rec, replay: sim.map(|s| &s.replay), input, residual: sim.map(|s| &s.residual) });
    if let Some(s) = sim {
        let rms = |r: &[f64]| (r.iter().map(|x| x * x).sum::<f64>() / r.len().max(1) as f64).sqrt();
        ui.label(
            RichText::new(format!(
                "filtered residual RMS: ay {:.4} g{}",
                rms(&s.residual.lat_acc_g),
                s.residual.torque_nm.as_deref().map_or(String::new(), |t| format!(", Td {:.3} Nm", rms(t)))
            ))
            .color(plots::RESIDUAL),
        );
    }
    // Four signal plots and two residual plots, each with a one-line title.
    let n = fig.panels.len().max(1) as f32;
    let h = ((ui.available_height() - n * 24.0 - 40.0) / n).max(60.0);
    render::show_column(ui, "time_series", &fig, h)
}
