//! Hysteresis loops (paper Fig. 3/9): steering angle and driver torque against lateral
//! acceleration over the metric window (2 Hz zero-phase filtered, as the metrics see them), car
//! and model, with the robust-fit lines whose slopes are the steering sensitivity and the torque
//! gradient (in the legend), and the largest misfits marked. The figure is the library's
//! (`plot::figures::loops`, also in the report); right-click a plot to export it.

use eframe::egui::{self, RichText};
use egui_plot::Plot;

use crate::plot::figures;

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
        plots::placeholder(ui, "Select a run in the runs panel to see its hysteresis loops.", 200.0);
        return None;
    };
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new(run.label()).strong());
        ui.label(format!("{} · signals filtered at 2 Hz, cut to the metric window", run.car()));
    });
    let rec = match &run.loops {
        Ok(l) => Some(l),
        Err(e) => {
            ui.label(RichText::new(format!("recorded loops unavailable: {e}")).color(plots::ERROR));
            None
        }
    };
    let sim = match wb.sim_of(run.id) {
        Some(Ok(s)) => match &s.loops {
            Ok(l) => Some(l),
            Err(e) => {
                ui.label(RichText::new(format!("simulated loops unavailable: {e}")).color(plots::ERROR));
                None
            }
        },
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
    // Without a recorded torque the torque panel shows the model's loop only (said in its note).
    let fig = figures::loops(&run.label(), rec, sim, run.rec.torque_in_words());
    let h = (ui.available_height() - 60.0).max(150.0);
    let w = ((ui.available_width() - 16.0) / 2.0).max(200.0);
    let mut req = None;
    ui.horizontal_top(|ui| {
        for (i, a) in fig.panels.iter().enumerate() {
            ui.vertical(|ui| {
                ui.set_width(w);
                match &a.note {
                    Some(note) => plots::no_torque_note(ui, note),
                    None => {
                        ui.label(format!("{} ({}) vs lateral acceleration ({})", a.y.name, a.y.unit, a.x.unit));
                    }
                }
                let (_, r) = render::show(ui, Plot::new(("loop", i)).height(h).width(w), a, true);
                req = req.take().or(r);
            });
        }
    });
    req
}
