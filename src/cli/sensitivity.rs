//! `steertune sensitivity`: the sensitivity table (paper Tables 6 and 8, eq. 24) from any starting
//! preset (`analysis::sensitivity::run_sweep`).

use std::path::PathBuf;

use clap::Args;
use serde_json::{json, Value};

use super::args::{build_params, ModelArgs};
use super::out::{metric_fields, print_json};
use super::values;
use crate::data;
use crate::metrics::Metric;

#[derive(Args, Debug)]
pub struct SensitivityArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Cone distances b, m (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "35,55", value_parser = values::cone_distance_m)]
    pub cone_distance: Vec<f64>,
    /// Test speeds, km/h (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "10,20,30,40,50", value_parser = values::speed_kmh)]
    pub speeds: Vec<f64>,
    /// Write Table 8 (every row) as CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

pub fn cmd_sensitivity(a: SensitivityArgs) -> Result<(), String> {
    use crate::analysis::sensitivity::{run_sweep, SweepConfig};
    let (preset, p) = build_params(&a.model)?;
    let cfg = SweepConfig { speeds_kmh: a.speeds.clone(), cone_distances_m: a.cone_distance.clone(), ..SweepConfig::default() };
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let show = !a.json && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let table = run_sweep(
        &p,
        &cfg,
        &|done, total| {
            if show && (done % 20 == 0 || done == total) {
                eprint!("\r{done}/{total} runs");
            }
        },
        &cancel,
    )
    .map_err(|e| e.to_string())?;
    if show {
        eprintln!();
    }
    if let Some(out) = &a.out {
        data::atomic::atomic_write(out, table.to_csv().as_bytes()).map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
    }
    if a.json {
        let nominal: Vec<Value> = table
            .nominal
            .iter()
            .map(|r| {
                let mut o = metric_fields(&r.metrics, &Metric::RESPONSES);
                o.insert("speed_kmh".into(), json!(r.speed_kmh));
                o.insert("cone_distance_m".into(), json!(r.cone_distance_m));
                Value::Object(o)
            })
            .collect();
        print_json(&json!({"preset": preset.name, "nominal": nominal, "rows": table.rows, "elapsed_s": table.elapsed_s}));
    } else {
        println!("{}: {} runs in {:.2} s", preset.name, table.nominal.len() + table.rows.len(), table.elapsed_s);
        for &b in &a.cone_distance {
            println!("\n{}", table.table6_markdown(b));
        }
    }
    Ok(())
}
