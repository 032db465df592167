//! Time series (paper Fig. 8): the selected run's recorded lateral acceleration, driver torque,
//! steering angle and speed against the open-loop replay of the same run, with the residuals
//! (car - model, the part a missing effect has to explain) below, with the largest misfits
//! (of the 2 Hz filtered residual, what the RMS errors measure) marked on signals and residuals. All plots share the x axis (zoom/pan one, the others follow).

use eframe::egui::{self, RichText};
use egui_plot::{Plot, PlotPoints, VLine};

use crate::model::G;

use super::super::plots::{self, line, xy};
use super::super::App;

/// Points per line: about two per pixel of a full-width plot; more only costs tessellation.
const MAX_POINTS: usize = 1200;

pub fn ui(ui: &mut egui::Ui, app: &mut App) {
    let app: &App = app;
    let Some(run) = app.selected_run() else {
        plots::placeholder(ui, "Select a run in the runs panel (or load recordings) to see it against the model.", 200.0);
        return;
    };
    let rec = run.rec.clone();
    let (w0, w1) = run.window();
    let sim = app.sim_of(run.id);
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
    let t = &rec.time_s;
    let group = egui::Id::unique("time_series_x");
    // Four signal plots and two residual plots at 3/4 height, each with a one-line title.
    let h = ((ui.available_height() - 8.0 * 22.0 - 56.0) / 5.5).max(60.0);
    let window_lines = |p: &mut egui_plot::PlotUi| {
        // Unnamed: the window edges stay out of the legend.
        p.vline(VLine::new("", w0).color(plots::FIT).width(0.8));
        p.vline(VLine::new("", w1).color(plots::FIT).width(0.8));
    };
    // Shared x axis: only the bottom plot shows its labels, the others save the room.
    let plot = |id: &str| {
        plots::nice_y(Plot::new(id))
            .height(h)
            .link_axis(group, [true, false])
            .link_cursor(group, [true, false])
            .show_axes([false, true])
            .y_axis_min_width(44.0)
    };
    let rms = |a: &[f64], b: &[f64]| (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len().max(1) as f64).sqrt();

    // Lateral acceleration.
    let ay_rec: Vec<f64> = rec.lat_acc_mps2.iter().map(|a| a / G).collect();
    let ay_sim: Option<Vec<f64>> = sim.as_ref().map(|s| s.replay.lat_acc.iter().map(|a| a / G).collect());
    // Residuals, car - model (the replay is on the recorded time grid).
    let res_ay: Option<Vec<f64>> = ay_sim.as_ref().map(|y| ay_rec.iter().zip(y).map(|(r, s)| r - s).collect());
    let res_td: Option<Vec<f64>> = match (&sim, &rec.steer_torque_nm) {
        (Some(s), Some(td)) => Some(td.iter().zip(&s.replay.torque).map(|(r, s)| r - s).collect()),
        _ => None,
    };
    // Filtered residual and its largest misfits, from the replay worker.
    let filt = sim.as_ref().map(|s| &s.residual);
    let (filt_ay, filt_td) = (filt.map(|f| &f.lat_acc_g), filt.and_then(|f| f.torque_nm.as_ref()));
    let (worst_ay, worst_td): (&[usize], &[usize]) = filt.map_or((&[], &[]), |f| (&f.worst_lat_acc, &f.worst_torque));
    let at = |idx: &[usize], y: &[f64]| -> Vec<[f64; 2]> { idx.iter().filter(|&&i| i < y.len()).map(|&i| [t[i], y[i]]).collect() };
    ui.label("lateral acceleration (g)");
    plot("ts_ay").legend(plots::legend()).show(ui, |p| {
        p.line(line("recorded", xy(t, &ay_rec, MAX_POINTS), plots::RECORDED));
        if let (Some(s), Some(y)) = (&sim, &ay_sim) {
            p.line(line("simulated", xy(&s.replay.t, y, MAX_POINTS), plots::SIMULATED));
        }
        if !worst_ay.is_empty() {
            p.points(plots::misfit_marks(at(worst_ay, &ay_rec)));
        }
        window_lines(p);
    });

    // Driver torque.
    match &rec.steer_torque_nm {
        Some(_) => ui.label("steering torque (Nm)"),
        None => ui.label(RichText::new(format!("steering torque (Nm) — {}: model only", plots::NO_TORQUE)).color(plots::WARN)),
    };
    plot("ts_td").show(ui, |p| {
        if let Some(td) = &rec.steer_torque_nm {
            p.line(line("recorded", xy(t, td, MAX_POINTS), plots::RECORDED));
        }
        if let Some(s) = &sim {
            p.line(line("simulated", xy(&s.replay.t, &s.replay.torque, MAX_POINTS), plots::SIMULATED));
        }
        if let (Some(td), false) = (&rec.steer_torque_nm, worst_td.is_empty()) {
            p.points(plots::misfit_marks(at(worst_td, td)));
        }
        window_lines(p);
    });

    // Steering angle: recorded, and the smoothed angle the model was driven with.
    ui.label("steering wheel angle (deg)");
    let ang: Vec<f64> = rec.steer_angle_rad.iter().map(|a| a.to_degrees()).collect();
    let input = run_input(app);
    plot("ts_angle").legend(plots::legend()).show(ui, |p| {
        p.line(line("recorded", xy(t, &ang, MAX_POINTS), plots::RECORDED));
        if let Some((ti, th)) = &input {
            p.line(line("model input (smoothed 5 Hz)", xy(ti, th, MAX_POINTS), plots::SIMULATED));
        }
        window_lines(p);
    });

    ui.label("speed (km/h)");
    let v: Vec<f64> = rec.speed_mps.iter().map(|v| v * 3.6).collect();
    // A 10 Hz GPS speed is noisy; show at least +-5 km/h so the noise does not fill the plot.
    let v_mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
    plot("ts_speed").include_y(v_mean - 5.0).include_y(v_mean + 5.0).show(ui, |p| {
        p.line(line("recorded (drives the model)", xy(t, &v, MAX_POINTS), plots::RECORDED));
        window_lines(p);
    });

    ui.label("residuals, recorded − simulated (thin: raw, bold: 2 Hz filtered; crosses: largest misfits): ay (g) above, Td (Nm) below");
    let h2 = h * 0.75;
    let res_rms = |r: &Option<Vec<f64>>| r.as_ref().map(|r| rms(r, &vec![0.0; r.len()]));
    ui.horizontal(|ui| {
        ui.label(RichText::new(format!("ay: RMS {}", plots::fmt_opt(res_rms(&res_ay), 4, "g"))).color(plots::RESIDUAL));
        if rec.steer_torque_nm.is_some() {
            ui.label(RichText::new(format!("Td: RMS {}", plots::fmt_opt(res_rms(&res_td), 3, "Nm"))).color(plots::RESIDUAL));
        } else {
            plots::no_torque_note(ui, "no torque residual");
        }
    });
    plots::nice_y(Plot::new("ts_res_ay"))
        .height(h2)
        .link_axis(group, [true, false])
        .link_cursor(group, [true, false])
        .show_axes([false, true])
        .y_axis_min_width(44.0)
        .show(ui, |p| {
            if let (Some(r), Some(f)) = (&res_ay, &filt_ay) {
                p.line(line("ay residual (g)", xy(t, r, MAX_POINTS), plots::RESIDUAL.gamma_multiply(0.45)).width(1.0));
                p.line(line("filtered", xy(t, f, MAX_POINTS), plots::RESIDUAL).width(2.0));
                p.points(plots::misfit_marks(at(worst_ay, f)));
            }
            window_lines(p);
        });
    // The bottom plot also carries the time axis.
    plots::nice_y(Plot::new("ts_res_td"))
        .height(h2 + 28.0)
        .link_axis(group, [true, false])
        .link_cursor(group, [true, false])
        .y_axis_min_width(44.0)
        .x_axis_label("time (s)")
        .show(ui, |p| {
            if let (Some(r), Some(f)) = (&res_td, &filt_td) {
                p.line(line("Td residual (Nm)", xy(t, r, MAX_POINTS), plots::RESIDUAL.gamma_multiply(0.45)).width(1.0));
                p.line(line("filtered", xy(t, f, MAX_POINTS), plots::RESIDUAL).width(2.0));
                p.points(plots::misfit_marks(at(worst_td, f)));
            } else {
                p.line(line(plots::NO_TORQUE, PlotPoints::default(), plots::FIT));
            }
            window_lines(p);
        });
}

/// The replay input of the selected run, in degrees.
fn run_input(app: &App) -> Option<(Vec<f64>, Vec<f64>)> {
    let run = app.selected_run()?;
    let input = run.input.as_ref().ok()?;
    Some((input.t.clone(), input.theta.iter().map(|a| a.to_degrees()).collect()))
}
