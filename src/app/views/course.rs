//! Course (paper Fig. 1): the three cones, the desired path and the model's closed-loop path with
//! the preview driver, at the selected run's cone distance and mean speed; with the driver-model
//! checks of SPEC §7.

use eframe::egui::{self, RichText};
use egui_plot::{LineStyle, MarkerShape, Plot, Points};

use crate::sim::Course;

use super::super::plots::{self, line, xy};
use super::super::App;

pub fn ui(ui: &mut egui::Ui, app: &mut App) {
    let app: &App = app;
    let (a, b, v, from) = match app.selected_run() {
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
        if app.sim.course_updating() {
            ui.spinner();
            ui.label(RichText::new("updating…").color(plots::WARN));
        }
    });
    let run = match &app.sim.course {
        Some(Ok((res, run))) if run.course.is_some_and(|c| c == course) => {
            ui.label(format!(
                "max path error {:.2} m (SPEC §7: ≤ 0.6 m) · max steering rate {:.0} deg/s (< 800) · max driver torque {} · SS {:.3} g/100° · TG {}",
                res.max_path_error_m,
                res.max_steer_rate_dps,
                plots::fmt_opt(res.metrics.max_driver_torque_nm, 2, "Nm"),
                res.metrics.steering_sensitivity_g_per_100deg,
                plots::fmt_opt(res.metrics.torque_gradient_nm_per_g, 2, "Nm/g"),
            ));
            Some(run)
        }
        Some(Err(e)) => {
            ui.label(RichText::new(format!("closed-loop run failed: {e}")).color(plots::ERROR));
            None
        }
        _ => None,
    };
    let end = course.end_x();
    let desired: Vec<[f64; 2]> = (0..=400).map(|i| end * i as f64 / 400.0).map(|x| [x, course.desired_y(x)]).collect();
    let cones: Vec<[f64; 2]> = course.cones().iter().map(|&x| [x, course.cone_y()]).collect();
    let h = (ui.available_height() - 10.0).max(150.0);
    Plot::new("course_plot")
        .height(h)
        .legend(plots::legend())
        .x_axis_label("X (m)")
        .y_axis_label("Y (m)")
        .include_y(1.5)
        .include_y(-2.0 * a - 1.5)
        .show(ui, |p| {
            p.points(Points::new("cones", cones).shape(MarkerShape::Up).radius(7.0).filled(true).color(plots::WARN));
            p.line(line("desired path", desired.into(), plots::FIT).style(LineStyle::dashed_loose()));
            if let Some(run) = run {
                p.line(line("simulated path (closed loop)", xy(&run.x, &run.y, 3000), plots::SIMULATED).width(2.0));
            }
            let (w0, w1) = course.metric_window();
            p.vline(egui_plot::VLine::new("", w0).color(plots::FIT).width(0.8));
            p.vline(egui_plot::VLine::new("", w1).color(plots::FIT).width(0.8));
        });
}
