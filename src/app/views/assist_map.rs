//! Assist map (paper Fig. 7, eq. 18): assist torque against torsion-bar torque for the current
//! parameters, beside the loaded preset's; with speed-dependent assist on, one curve per speed.
//! The figure is the library's (`plot::figures::assist_map`); right-click to export it.

use eframe::egui::{self, RichText};
use egui_plot::Plot;

use crate::model::P;
use crate::plot::figures;

use super::super::plots;
use super::super::render;
use super::super::workbench::Workbench;

pub fn ui(ui: &mut egui::Ui, wb: &mut Workbench) {
    let cur = wb.params;
    let base = wb.base.preset.params;
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new("power-assist map").strong());
        ui.label(format!(
            "Tmin {} Nm, Tmax {} Nm (vertical lines), gain {} (current) — dashed: preset {}",
            cur[P::AssistTMin],
            cur[P::AssistTMax],
            cur[P::AssistGain],
            wb.base.preset.name
        ));
    });
    if let Some(e) = &wb.sim.invalid {
        ui.label(RichText::new(e).color(plots::ERROR));
        return;
    }
    let fig = figures::assist_map(&cur, Some((&format!("preset {}", wb.base.preset.name), &base)));
    let h = (ui.available_height() - 10.0).max(150.0);
    let (_, req) = render::show(ui, Plot::new("assist_map").height(h), &fig.panels[0], true);
    if let Some(req) = req {
        wb.request_export(req);
    }
}
