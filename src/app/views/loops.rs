//! Hysteresis loops (paper Fig. 3/9): steering angle and driver torque against lateral
//! acceleration over the metric window (2 Hz zero-phase filtered, as the metrics see them), car
//! and model, with the robust-fit lines whose slopes are the steering sensitivity and the torque
//! gradient (in the legend). The largest misfits (where car and model differ most at the same
//! instant) are marked on the car's loop and joined to the model's point by a red segment.

use eframe::egui::{self, RichText};
use egui_plot::{LineStyle, Plot};

use crate::metrics::LoopSignals;
use crate::signal::robust::LineFit;

use super::super::plots::{self, line, xy};
use super::super::App;

const MAX_POINTS: usize = 600;

pub fn ui(ui: &mut egui::Ui, app: &mut App) {
    let app: &App = app;
    let Some(run) = app.selected_run() else {
        plots::placeholder(ui, "Select a run in the runs panel to see its hysteresis loops.", 200.0);
        return;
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
    let sim = match app.sim_of(run.id) {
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
    let h = (ui.available_height() - 60.0).max(150.0);
    let w = ((ui.available_width() - 16.0) / 2.0).max(200.0);
    ui.horizontal_top(|ui| {
        ui.vertical(|ui| {
            ui.set_width(w);
            ui.label("steering wheel angle (deg) vs lateral acceleration (g)");
            plots::nice_x(Plot::new("loop_angle"))
                .height(h)
                .width(w)
                .legend(plots::legend())
                .x_axis_label("ay (g)")
                .y_axis_label("angle (deg)")
                .show(ui, |p| {
                    for (name, l, c) in [("recorded", rec, plots::RECORDED), ("simulated", sim, plots::SIMULATED)] {
                        let Some(l) = l else { continue };
                        p.line(line(name, xy(&l.ay_g, &l.theta_deg, MAX_POINTS), c));
                        if let Some(pts) = sensitivity_line(l) {
                            let s = 100.0 * l.sensitivity_fit.slope;
                            p.line(line(format!("{name} fit: {s:.3} g/100°"), pts.into(), c).style(LineStyle::dashed_loose()).width(2.0));
                        }
                    }
                    if let (Some(r), Some(s)) = (rec, sim) {
                        misfits(p, (&r.ay_g, Some(&r.theta_deg)), (&s.ay_g, Some(&s.theta_deg)));
                    }
                });
        });
        ui.vertical(|ui| {
            ui.set_width(w);
            let rec_has_torque = rec.is_some_and(|l| l.torque_nm.is_some());
            if run.has_torque() {
                ui.label("steering torque (Nm) vs lateral acceleration (g)");
            } else {
                plots::no_torque_note(ui, "the recording has no torque; the model's loop only");
            }
            plots::nice_x(Plot::new("loop_torque"))
                .height(h)
                .width(w)
                .legend(plots::legend())
                .x_axis_label("ay (g)")
                .y_axis_label("torque (Nm)")
                .show(ui, |p| {
                    for (name, l, c) in
                        [("recorded", rec.filter(|_| rec_has_torque), plots::RECORDED), ("simulated", sim, plots::SIMULATED)]
                    {
                        let Some(l) = l else { continue };
                        let (Some(td), Some(fit)) = (&l.torque_nm, &l.torque_fit) else { continue };
                        p.line(line(name, xy(&l.ay_g, td, MAX_POINTS), c));
                        p.line(
                            line(format!("{name} fit: {:.2} Nm/g", fit.slope), fit_line(fit, &l.ay_g).into(), c)
                                .style(LineStyle::dashed_loose())
                                .width(2.0),
                        );
                    }
                    if let (Some(r), Some(s)) = (rec.filter(|_| rec_has_torque), sim) {
                        misfits(p, (&r.ay_g, r.torque_nm.as_deref()), (&s.ay_g, s.torque_nm.as_deref()));
                    }
                });
        });
    });
}

/// Mark where the car's loop (x, y) and the model's differ most at the same instant: the distance
/// in units of each loop's own span, so ay and the other axis weigh alike. Needs both loops on the
/// same samples (a replay of the run always is).
fn misfits(p: &mut egui_plot::PlotUi, rec: (&[f64], Option<&[f64]>), sim: (&[f64], Option<&[f64]>)) {
    let ((rx, Some(ry)), (sx, Some(sy))) = (rec, sim) else { return };
    let n = rx.len();
    if n == 0 || sx.len() != n || ry.len() != n || sy.len() != n {
        return;
    }
    let span = |v: &[f64]| {
        let (lo, hi) = range(v);
        (hi - lo).max(1e-9)
    };
    let (kx, ky) = (span(rx), span(ry));
    let d: Vec<f64> = (0..n).map(|i| ((rx[i] - sx[i]) / kx).hypot((ry[i] - sy[i]) / ky)).collect();
    // Samples are one per time step: a gap of 50 keeps the marks on different parts of the loop.
    let idx: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let worst = plots::worst(&idx, &d, 3, 50.0);
    for &i in &worst {
        p.line(egui_plot::Line::new("", vec![[rx[i], ry[i]], [sx[i], sy[i]]]).color(plots::ERROR).width(1.5));
    }
    p.points(plots::misfit_marks(worst.iter().map(|&i| [rx[i], ry[i]]).collect()));
}

/// The sensitivity fit (ay = a + s theta) drawn in the loop's axes (ay across, angle up).
fn sensitivity_line(l: &LoopSignals) -> Option<Vec<[f64; 2]>> {
    let f = &l.sensitivity_fit;
    if f.slope.abs() < 1e-12 {
        return None;
    }
    let (lo, hi) = range(&l.ay_g);
    Some(vec![[lo, (lo - f.intercept) / f.slope], [hi, (hi - f.intercept) / f.slope]])
}

/// A fit y = a + s x across the range of x.
fn fit_line(f: &LineFit, x: &[f64]) -> Vec<[f64; 2]> {
    let (lo, hi) = range(x);
    vec![[lo, f.intercept + f.slope * lo], [hi, f.intercept + f.slope * hi]]
}

fn range(x: &[f64]) -> (f64, f64) {
    x.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
}
