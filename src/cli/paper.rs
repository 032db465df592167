//! `steertune paper`: the nominal metrics table at 10-50 km/h for b = 35 and 55 m beside the
//! paper's values (`analysis::evaluate::evaluate_grid`); the default job without the window.

use clap::Args;

use super::args::{build_params, ModelArgs};
use super::out::print_json;
use crate::analysis::evaluate::evaluate_grid;
use crate::sim::SimConfig;

#[derive(Args, Debug)]
pub struct PaperArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[arg(long)]
    pub json: bool,
}

/// Paper values beside ours: max driver torque at 10 and 50 km/h, b = 35 (section 4.2).
const PAPER_MAX_TORQUE: [(f64, f64); 2] = [(10.0, 1.35), (50.0, 2.96)];

pub fn cmd_paper(a: PaperArgs) -> Result<(), String> {
    let (preset, p) = build_params(&a.model)?;
    let speeds = [10.0, 20.0, 30.0, 40.0, 50.0];
    let rows = evaluate_grid(&p, 3.0, &[35.0, 55.0], &speeds, &SimConfig::default())?;
    if a.json {
        print_json(&serde_json::to_value(&rows).expect("serialisable"));
        return Ok(());
    }
    println!("{}: closed-loop double lane change, a = 3 m", preset.name);
    println!("| b (m) | speed (km/h) | steering sensitivity (g/100deg) | torque gradient (Nm/g) | lat. acc. range (g) | max driver torque (Nm) | paper max torque (Nm) | max path error (m) |");
    println!("|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let m = &r.metrics;
        let paper = PAPER_MAX_TORQUE
            .iter()
            .find(|(v, _)| *v == r.speed_kmh && r.cone_distance_m == 35.0)
            .map_or("".to_string(), |(_, t)| format!("{t:.2}"));
        println!(
            "| {} | {} | {:.4} | {:.3} | {:.4} | {:.3} | {} | {:.3} |",
            r.cone_distance_m,
            r.speed_kmh,
            m.steering_sensitivity_g_per_100deg,
            m.torque_gradient_nm_per_g.unwrap_or(f64::NAN),
            m.lat_acc_range_g,
            m.max_driver_torque_nm.unwrap_or(f64::NAN),
            paper,
            r.max_path_error_m
        );
    }
    Ok(())
}
