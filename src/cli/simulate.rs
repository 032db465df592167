//! `steertune simulate`: one closed-loop double lane change with the preview driver and its
//! metrics (`analysis::evaluate::evaluate_course`), optionally written as a recording.

use std::path::PathBuf;

use clap::Args;
use serde_json::{json, Value};

use super::args::{build_params, ModelArgs};
use super::out::{metrics_json, print_json};
use super::values;
use crate::analysis::evaluate::evaluate_course;
use crate::data;
use crate::sim::{Course, SimConfig};

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Test speed, km/h (1-360).
    #[arg(long, value_parser = values::speed_kmh)]
    pub speed: f64,
    /// Cone distance b, m (5-500).
    #[arg(long, value_parser = values::cone_distance_m)]
    pub cone_distance: f64,
    /// Cone offset a, m (0-20).
    #[arg(long, default_value_t = 3.0, value_parser = values::cone_offset_m)]
    pub cone_offset: f64,
    /// Write the run as a canonical recording with the course columns.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Largest integration step, s (1e-5 to 1).
    #[arg(long, default_value_t = SimConfig::default().dt, value_parser = values::step_s)]
    pub dt: f64,
    #[arg(long)]
    pub json: bool,
}

pub fn cmd_simulate(a: SimulateArgs) -> Result<(), String> {
    let (preset, p) = build_params(&a.model)?;
    let course = Course::new(a.cone_offset, a.cone_distance);
    let cfg = SimConfig { dt: a.dt };
    let (r, run) = evaluate_course(&p, &course, a.speed, &cfg)?;
    if let Some(out) = &a.out {
        let rec = run.to_recording(&preset.name);
        data::write_recording(&rec, out).map_err(|e| e.to_string())?;
    }
    let m = &r.metrics;
    if a.json {
        let mut v = metrics_json(m);
        v.insert("max_path_error_m".into(), json!(r.max_path_error_m));
        v.insert("max_steer_rate_dps".into(), json!(r.max_steer_rate_dps));
        print_json(&Value::Object(v));
    } else {
        println!("{} at {} km/h, a = {} m, b = {} m", preset.name, a.speed, a.cone_offset, a.cone_distance);
        println!("  steering sensitivity  {:8.4} g/100deg  (r = {:.3})", m.steering_sensitivity_g_per_100deg, m.sensitivity_correlation);
        if let (Some(g), Some(c)) = (m.torque_gradient_nm_per_g, m.torque_correlation) {
            println!("  torque gradient       {g:8.3} Nm/g      (r = {c:.3})");
        }
        println!("  lat. acc. range       {:8.4} g", m.lat_acc_range_g);
        if let Some(t) = m.max_driver_torque_nm {
            println!("  max driver torque     {t:8.3} Nm");
        }
        if let Some(h) = m.hysteresis {
            println!("  torque loop           area {:.3} Nm g, width at ay = 0 {:.3} Nm", h.area_nm_g, h.width_at_zero_ay_nm);
        }
        println!("  max path error        {:8.3} m, max steering rate {:.0} deg/s", r.max_path_error_m, r.max_steer_rate_dps);
    }
    Ok(())
}
