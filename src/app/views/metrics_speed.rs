//! Metrics vs speed (paper Fig. 4/11): steering sensitivity, torque gradient and lateral
//! acceleration range against mean speed for the active car. Recorded runs are markers (filled
//! b = 35 m, hollow b = 55 m), with the paper's robust quadratic / linear fits over speed
//! (dashed); the model's closed-loop curves are solid lines per cone distance, and the model at
//! the car's own mean speeds gives the RMS errors (paper section 5.1).

use eframe::egui::{self, RichText};
use egui_plot::{LineStyle, MarkerShape, Plot, Points};

use crate::analysis::evaluate::CourseResult;
use crate::analysis::tune::{speed_fits, CarRun};
use crate::metrics::Metrics;
use crate::signal::robust::poly_eval;

use super::super::plots::{self, line, markers};
use super::super::App;

#[derive(Clone, Copy)]
enum Metric {
    Sensitivity,
    TorqueGradient,
    Range,
}

impl Metric {
    fn title(self) -> &'static str {
        match self {
            Metric::Sensitivity => "steering sensitivity (g/100°)",
            Metric::TorqueGradient => "steering torque gradient (Nm/g)",
            Metric::Range => "lateral acceleration range (g)",
        }
    }
    fn of(self, m: &Metrics) -> Option<f64> {
        match self {
            Metric::Sensitivity => Some(m.steering_sensitivity_g_per_100deg),
            Metric::TorqueGradient => m.torque_gradient_nm_per_g,
            Metric::Range => Some(m.lat_acc_range_g),
        }
    }
}

pub fn ui(ui: &mut egui::Ui, app: &mut App) {
    let app: &App = app;
    let Some(car) = app.active_car() else {
        plots::placeholder(ui, "Load a car's recordings to compare its metrics with the model over speed.", 200.0);
        return;
    };
    // The car's visible runs with metrics (slow runs are drawn but not fitted, as in the paper).
    let runs: Vec<(f64, Metrics, bool)> = app
        .runs
        .visible_of(&car)
        .filter_map(|r| Some((r.cone_distance().unwrap_or(f64::NAN), r.metrics.as_ref().ok()?.clone(), r.has_torque())))
        .collect();
    let car_runs: Vec<CarRun> = app.runs.visible_of(&car).filter_map(|r| r.car_run.clone()).collect();
    let curves: &[CourseResult] = match &app.sim.curves {
        Some(Ok(c)) => c,
        _ => &[],
    };
    let comparison = match &app.sim.comparison {
        Some(Ok(c)) => Some(c),
        _ => None,
    };
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new(&car).strong());
        ui.label(format!("{} run(s)", runs.len()));
        ui.label(
            RichText::new(
                "recorded: filled markers b = 35 m, hollow b = 55 m; dashed: fit of the recorded runs; solid: model (closed loop)",
            )
            .weak(),
        );
        if app.sim.course_updating() {
            ui.spinner();
            ui.label(RichText::new("updating…").color(plots::WARN));
        }
    });
    if let Some(Err(e)) = &app.sim.curves {
        ui.label(RichText::new(format!("model curves failed: {e}")).color(plots::ERROR));
    }
    if let Some(Err(e)) = &app.sim.comparison {
        ui.label(RichText::new(format!("comparison failed: {e}")).color(plots::ERROR));
    }
    let mut bs: Vec<f64> = runs.iter().map(|r| r.0).filter(|b| b.is_finite()).chain(curves.iter().map(|c| c.cone_distance_m)).collect();
    bs.sort_by(f64::total_cmp);
    bs.dedup_by(|a, b| (*a - *b).abs() < 0.5);
    let h = ((ui.available_height() - 3.0 * 30.0) / 3.0).max(110.0);
    let group = egui::Id::unique("metrics_speed_x");
    for metric in [Metric::Sensitivity, Metric::TorqueGradient, Metric::Range] {
        let rms = comparison.map(|c| match metric {
            Metric::Sensitivity => format!("RMS error {:.4} g/100°", c.rms.steering_sensitivity),
            Metric::TorqueGradient => {
                if c.rms.torque_gradient.is_empty() {
                    "RMS error —".to_string()
                } else {
                    c.rms.torque_gradient.iter().map(|(b, v)| format!("RMS error (b = {b} m) {v:.3} Nm/g")).collect::<Vec<_>>().join(", ")
                }
            }
            Metric::Range => format!("RMS error {:.4} g", c.rms.lat_acc_range),
        });
        ui.horizontal_wrapped(|ui| {
            ui.label(RichText::new(metric.title()).strong());
            if let Some(r) = rms {
                ui.label(RichText::new(r).color(plots::SIMULATED));
            }
        });
        if matches!(metric, Metric::TorqueGradient) {
            let without = runs.iter().filter(|r| !r.2).count();
            if without == runs.len() && !runs.is_empty() {
                plots::no_torque_note(ui, "no recorded torque gradient for this car; the model's curves only");
            } else if without > 0 {
                plots::no_torque_note(ui, &format!("{without} run(s) without torque are not shown"));
            }
        }
        // One legend (on the first plot, where the curves rise to the right and leave the top
        // left free) serves all three.
        let mut plot = Plot::new(("metric_speed", metric.title())).height(h);
        if matches!(metric, Metric::Sensitivity) {
            plot = plot.legend(plots::legend().position(egui_plot::Corner::LeftTop));
        }
        plot.link_axis(group, [true, false]).x_axis_label("mean speed (km/h)").include_y(0.0).show(ui, |p| {
            for &b in &bs {
                let c = plots::cone_colour(b);
                // Recorded markers: filled for b = 35 m, hollow otherwise (Fig. 4's convention).
                let pts: Vec<[f64; 2]> =
                    runs.iter().filter(|r| (r.0 - b).abs() < 0.5).filter_map(|(_, m, _)| Some([m.mean_speed_kmh, metric.of(m)?])).collect();
                if !pts.is_empty() {
                    p.points(markers(format!("recorded, b = {b} m"), pts, c, (b - 35.0).abs() < 0.5));
                }
                // The model's closed-loop curve at this b.
                let sim: Vec<[f64; 2]> = curves
                    .iter()
                    .filter(|r| (r.cone_distance_m - b).abs() < 0.5)
                    .filter_map(|r| Some([r.speed_kmh, metric.of(&r.metrics)?]))
                    .collect();
                if sim.len() > 1 {
                    p.line(line(format!("model, b = {b} m"), sim.into(), c).width(2.0));
                }
                // Fit of the recorded runs at this b over speed (the paper's robust quadratic for
                // SS and range, linear for TG; the library drops the degree to what the number of
                // distinct speeds supports), drawn over the recorded speed range.
                let at_b: Vec<CarRun> = car_runs.iter().filter(|r| (r.cone_distance_m - b).abs() < 0.5).cloned().collect();
                let fits = speed_fits(&at_b);
                let key = b.round() as u32;
                let coeffs = match metric {
                    Metric::Sensitivity => fits.steering_sensitivity.get(&key),
                    Metric::Range => fits.lat_acc_range.get(&key),
                    Metric::TorqueGradient => fits.torque_gradient.get(&key),
                }
                .cloned()
                .flatten();
                if let Some(k) = coeffs {
                    let (lo, hi) = at_b
                        .iter()
                        .map(|r| r.metrics.mean_speed_kmh)
                        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
                    if lo < hi {
                        let pts: Vec<[f64; 2]> =
                            (0..=40).map(|i| lo + (hi - lo) * i as f64 / 40.0).map(|v| [v, poly_eval(&k, v)]).collect();
                        p.line(line(format!("fit of recorded, b = {b} m"), pts.into(), c).style(LineStyle::dashed_loose()));
                    }
                }
            }
            // The model at the car's own mean speeds (what the RMS errors compare).
            if let Some(cmp) = comparison {
                let pts: Vec<[f64; 2]> =
                    cmp.runs.iter().filter_map(|r| Some([r.run.metrics.mean_speed_kmh, metric.of(&r.simulated.metrics)?])).collect();
                p.points(Points::new("model at recorded speeds", pts).shape(MarkerShape::Cross).radius(5.0).color(plots::SIMULATED));
            }
        });
    }
}
