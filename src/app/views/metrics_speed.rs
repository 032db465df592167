//! Metrics vs speed (paper Fig. 4/11): steering sensitivity, torque gradient and lateral
//! acceleration range against mean speed. One car: recorded runs are markers (filled b = 35 m,
//! hollow b = 55 m) with the paper's robust fits over speed (dashed), the model's closed-loop
//! curves solid per cone distance, and the model at the car's own mean speeds gives the RMS
//! errors (paper section 5.1). *All loaded cars side by side* (the paper's Fig. 4 compares five):
//! one colour per car with its fits, and a table of the metrics per car at common speeds read
//! from the fits (`analysis::compare`). The figure is the library's
//! (`plot::figures::metrics_vs_speed`, also in the report); right-click a plot to export it.

use eframe::egui::{self, RichText};
use egui_plot::Plot;

use crate::analysis::compare::{self, CarFits};
use crate::analysis::evaluate::CourseResult;
use crate::plot::figures::{self, CarMetrics, Metric};

use super::super::export::ExportRequest;
use super::super::plots;
use super::super::render;
use super::super::workbench::Workbench;

/// The label of the side-by-side switch (also what tests click).
pub const ALL_CARS: &str = "All loaded cars side by side";

pub fn ui(ui: &mut egui::Ui, wb: &mut Workbench) {
    if let Some(req) = draw(ui, wb) {
        wb.request_export(req);
    }
}

fn car_metrics(wb: &Workbench, car: &str) -> CarMetrics {
    CarMetrics {
        car: car.to_string(),
        // Slow runs are drawn but not fitted, as in the paper (they have no `car_run`).
        points: wb
            .runs
            .visible_of(car)
            .filter_map(|r| Some((r.cone_distance().unwrap_or(f64::NAN), r.metrics.as_ref().ok()?.clone())))
            .collect(),
        runs: wb.runs.visible_of(car).filter_map(|r| r.car_run.clone()).collect(),
    }
}

fn draw(ui: &mut egui::Ui, wb: &Workbench) -> Option<ExportRequest> {
    let Some(car) = wb.active_car() else {
        plots::placeholder(ui, "Load a car's recordings to compare its metrics with the model over speed.", 200.0);
        return None;
    };
    let switch = egui::Id::unique("metrics_speed_all_cars");
    let mut all = ui.data_mut(|d| *d.get_persisted_mut_or_default::<bool>(switch));
    let names = wb.runs.cars();
    let cars: Vec<CarMetrics> = if all && names.len() > 1 {
        // The active car first, so it keeps the first colour.
        std::iter::once(car.clone()).chain(names.into_iter().filter(|c| *c != car)).map(|c| car_metrics(wb, &c)).collect()
    } else {
        vec![car_metrics(wb, &car)]
    };
    let several = cars.len() > 1;
    let curves: &[CourseResult] = match &wb.sim.curves {
        Some(Ok(c)) => c,
        _ => &[],
    };
    let comparison = match &wb.sim.comparison {
        Some(Ok(c)) if !several => Some(c),
        _ => None,
    };
    ui.horizontal_wrapped(|ui| {
        if ui.checkbox(&mut all, ALL_CARS).on_hover_text("the paper's Fig. 4: every loaded car, each its colour and fits").changed() {
            ui.data_mut(|d| d.insert_persisted(switch, all));
        }
        if several {
            ui.label(RichText::new(format!("{} cars", cars.len())).strong());
            ui.label(
                RichText::new("filled markers and solid fits b = 35 m, hollow and dashed b = 55 m; grey: model (current parameters)")
                    .weak(),
            );
        } else {
            ui.label(RichText::new(&car).strong());
            ui.label(format!("{} run(s)", cars[0].points.len()));
            ui.label(
                RichText::new(
                    "recorded: filled markers b = 35 m, hollow b = 55 m; dashed: fit of the recorded runs; solid: model (closed loop)",
                )
                .weak(),
            );
        }
        if wb.sim.course_updating() {
            ui.spinner();
            ui.label(RichText::new("updating…").color(plots::WARN));
        }
    });
    if let Some(Err(e)) = &wb.sim.curves {
        ui.label(RichText::new(format!("model curves failed: {e}")).color(plots::ERROR));
    }
    if let Some(Err(e)) = &wb.sim.comparison {
        ui.label(RichText::new(format!("comparison failed: {e}")).color(plots::ERROR));
    }
    let panels = figures::metrics_vs_speed(&cars, curves, comparison);
    let table_h = if several { 150.0 } else { 0.0 };
    let h = ((ui.available_height() - table_h - 3.0 * 30.0) / 3.0).max(110.0);
    let group = egui::Id::unique("metrics_speed_x");
    let mut req = None;
    for (metric, a) in Metric::PAPER.into_iter().zip(&panels) {
        let rms = comparison.and_then(|c| match metric {
            Metric::Sensitivity => Some(format!("RMS error {:.4} g/100°", c.rms.steering_sensitivity)),
            Metric::TorqueGradient if c.rms.torque_gradient.is_empty() => Some("RMS error —".to_string()),
            Metric::TorqueGradient => {
                Some(c.rms.torque_gradient.iter().map(|(b, v)| format!("RMS error (b = {b} m) {v:.3} Nm/g")).collect::<Vec<_>>().join(", "))
            }
            Metric::Range => Some(format!("RMS error {:.4} g", c.rms.lat_acc_range)),
            _ => None,
        });
        ui.horizontal_wrapped(|ui| {
            ui.label(RichText::new(format!("{} ({})", metric.title(), metric.unit())).strong());
            if let Some(r) = rms {
                ui.label(RichText::new(r).color(plots::SIMULATED));
            }
        });
        if metric == Metric::TorqueGradient {
            let runs: Vec<_> = cars.iter().flat_map(|c| &c.points).collect();
            let without = runs.iter().filter(|(_, m)| m.torque_gradient_nm_per_g.is_none()).count();
            if without == runs.len() && !runs.is_empty() {
                plots::no_torque_note(ui, "no recorded torque gradient for this car; the model's curves only");
            } else if without > 0 {
                plots::no_torque_note(ui, &format!("{without} run(s) without torque are not shown"));
            }
        }
        let plot = Plot::new(("metric_speed", metric.title())).height(h).link_axis(group, [true, false]);
        let (_, r) = render::show(ui, plot, a, true);
        req = req.or(r);
    }
    if several {
        table(ui, &cars);
    }
    req
}

/// The metrics per car at the speeds all cars were driven at, from each car's fits.
fn table(ui: &mut egui::Ui, cars: &[CarMetrics]) {
    let fits: Vec<CarFits> = cars.iter().map(|c| CarFits::new(c.car.clone(), c.runs.clone())).collect();
    let rows = compare::table(&fits);
    ui.label(RichText::new("metrics at common speeds, from each car's fits (never extrapolated)").strong());
    if rows.is_empty() {
        ui.label(RichText::new("the cars share no speed at any cone distance").weak());
        return;
    }
    let cell = |v: Option<f64>, d: usize| v.map_or("—".to_string(), |x| format!("{x:.d$}"));
    egui::ScrollArea::vertical().id_salt("compare_table").max_height(130.0).show(ui, |ui| {
        egui::Grid::new("compare_grid").striped(true).num_columns(6).show(ui, |ui| {
            for hdr in ["car", "b (m)", "speed (km/h)", "SS (g/100°)", "TG (Nm/g)", "ay range (g)"] {
                ui.label(RichText::new(hdr).strong());
            }
            ui.end_row();
            for r in &rows {
                let i = fits.iter().position(|f| f.car == r.car).unwrap_or(0);
                let [cr, cg, cb] = crate::plot::colour::car(i);
                ui.label(RichText::new(&r.car).color(egui::Color32::from_rgb(cr, cg, cb)));
                ui.label(r.cone_distance_m.to_string());
                ui.label(format!("{:.0}", r.speed_kmh));
                ui.label(cell(r.metrics.steering_sensitivity, 4));
                ui.label(cell(r.metrics.torque_gradient, 2));
                ui.label(cell(r.metrics.lat_acc_range, 4));
                ui.end_row();
            }
        });
    });
}
