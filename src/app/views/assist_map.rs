//! Assist map (paper Fig. 7, eq. 18): assist torque against torsion-bar torque for the current
//! parameters, beside the loaded preset's; with speed-dependent assist on, one curve per speed.

use eframe::egui::{self, RichText};
use egui_plot::{LineStyle, Plot, VLine};

use crate::model::steering::Steering;
use crate::model::{Params, P};

use super::super::plots::{self, line};
use super::super::App;

/// Speeds drawn when the assist depends on speed, km/h (the paper's Table 2 speeds).
const SPEEDS_KMH: [f64; 2] = [25.0, 50.0];

fn curve(p: &Params, vx: f64, ts_max: f64) -> Vec<[f64; 2]> {
    let s = Steering::new(p);
    (0..=400).map(|i| -ts_max + 2.0 * ts_max * i as f64 / 400.0).map(|ts| [ts, s.assist(ts, vx)]).collect()
}

pub fn ui(ui: &mut egui::Ui, app: &mut App) {
    let app: &App = app;
    let cur = app.params;
    let base = app.base.preset.params;
    ui.horizontal_wrapped(|ui| {
        ui.label(RichText::new("power-assist map").strong());
        ui.label(format!(
            "Tmin {} Nm, Tmax {} Nm (vertical lines), gain {} (current) — dashed: preset {}",
            cur[P::AssistTMin],
            cur[P::AssistTMax],
            cur[P::AssistGain],
            app.base.preset.name
        ));
    });
    if let Some(e) = &app.sim.invalid {
        ui.label(RichText::new(e).color(plots::ERROR));
        return;
    }
    let speed_dependent = cur[P::AssistSpeedFactor] != 0.0 || base[P::AssistSpeedFactor] != 0.0;
    let ts_max = 1.25 * cur[P::AssistTMax].max(base[P::AssistTMax]);
    let h = (ui.available_height() - 10.0).max(150.0);
    Plot::new("assist_map")
        .height(h)
        .legend(plots::legend())
        .x_axis_label("torsion-bar torque Ts (Nm)")
        .y_axis_label("assist torque (Nm)")
        .show(ui, |p| {
            let speeds: Vec<f64> = if speed_dependent { SPEEDS_KMH.to_vec() } else { vec![0.0] };
            for v in speeds {
                let tag = if speed_dependent { format!(" at {v} km/h") } else { String::new() };
                p.line(line(format!("current{tag}"), curve(&cur, v / 3.6, ts_max).into(), plots::SIMULATED).width(2.0));
                if base != cur {
                    p.line(line(format!("preset{tag}"), curve(&base, v / 3.6, ts_max).into(), plots::FIT).style(LineStyle::dashed_loose()));
                }
            }
            for x in [cur[P::AssistTMin], cur[P::AssistTMax]] {
                p.vline(VLine::new("", x).color(plots::FIT).width(0.8));
                p.vline(VLine::new("", -x).color(plots::FIT).width(0.8));
            }
        });
}
