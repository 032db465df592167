//! Course (paper Fig. 1): the three cones, the desired path and the model's closed-loop path with
//! the preview driver, at the selected run's cone distance and mean speed; with the driver-model
//! checks of MODEL.md §7.

use eframe::egui::{self, RichText};
use egui_plot::Plot;

use crate::plot::figures;
use crate::sim::Course;

use super::super::plots;
use super::super::render;
use super::super::workbench::Workbench;

pub fn ui(ui: &mut egui::Ui, wb: &mut Workbench) {
    let (a, b, v, from) = match wb.selected_run() {
        Some(r) => (
            r.rec.cone_offset_m().unwrap_or(3.0),
            r.cone_distance().unwrap_or(35.0),
            r.metrics.as_ref().map(|m| m.mean_speed_kmh).unwrap_or(50.0),
            format!("conditions of {}", r.label()),
        ),
        None => (3.0, 35.0, 50.0, "no run selected: the paper's b = 35 m at 50 km/h".into()),
    };
    let course = Course::new(a, b);
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new(format!("double lane change, a = {a} m, b = {b} m, {v:.1} km/h")).strong());
        ui.label(RichText::new(format!("{from}; vertical lines: metric window")).weak());
        if wb.sim.course_updating() {
            ui.spinner();
            ui.label(RichText::new("updating…").color(plots::WARN));
        }
    });
    let fig = match &wb.sim.course {
        Some(Ok((res, run))) if run.course.is_some_and(|c| c == course) => {
            // A limit that is passed is marked, not only printed beside the value.
            let over = res.max_path_error_m > 0.6 || res.max_steer_rate_dps >= 800.0;
            let text = format!(
                "max path error {:.2} m (MODEL.md §7: ≤ 0.6 m{}) · max steering rate {:.0} deg/s (< 800) · max driver torque {} · SS {:.3} g/100° · TG {}",
                res.max_path_error_m,
                if res.max_path_error_m > 0.6 { ": EXCEEDED, the driver does not follow the course" } else { "" },
                res.max_steer_rate_dps,
                plots::fmt_opt(res.metrics.max_driver_torque_nm, 2, "Nm"),
                res.metrics.steering_sensitivity_g_per_100deg,
                plots::fmt_opt(res.metrics.torque_gradient_nm_per_g, 2, "Nm/g"),
            );
            ui.label(if over { RichText::new(text).color(plots::ERROR) } else { RichText::new(text) });
            figures::course(&course, Some((res, run)))
        }
        Some(Err(e)) => {
            ui.label(RichText::new(format!("closed-loop run failed: {e}")).color(plots::ERROR));
            figures::course(&course, None)
        }
        _ => figures::course(&course, None),
    };
    let h = (ui.available_height() - 10.0).max(150.0);
    let (_, req) = render::show(ui, Plot::new("course_plot").height(h), &fig.panels[0], true);
    if let Some(req) = req {
        wb.request_export(req);
    }
}
