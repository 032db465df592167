//! `steertune metrics`: the steering metrics of recordings (`metrics::of_recording`), one row or
//! JSON object per run.

use std::path::PathBuf;

use clap::Args;
use serde_json::{json, Value};

use super::out::{metrics_json, print_json};
use super::{events, inputs};
use crate::metrics;

#[derive(Args, Debug)]
pub struct MetricsArgs {
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub input: inputs::InputArgs,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub select: events::SelectionArgs,
}

pub fn cmd_metrics(a: MetricsArgs) -> Result<(), String> {
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    for f in &a.files {
        let runs =
            inputs::load_recording(f, &a.input)
                .and_then(|rec| if a.select.is_set() { a.select.apply_noted(vec![rec]) } else { Ok(vec![rec]) });
        match runs {
            Ok(runs) => {
                for rec in runs {
                    let label = if a.select.is_set() { rec.source.clone() } else { f.display().to_string() };
                    match metrics::of_recording(&rec) {
                        Ok(m) => rows.push((label, m)),
                        Err(e) => failures.push(e.to_string()),
                    }
                }
            }
            Err(e) => failures.push(e),
        }
    }
    if a.json {
        let arr: Vec<Value> = rows
            .iter()
            .map(|(f, m)| {
                let mut o = metrics_json(m);
                o.insert("file".into(), json!(f));
                o.insert("usable_for_fits".into(), json!(m.usable_for_fits));
                Value::Object(o)
            })
            .collect();
        print_json(&Value::Array(arr));
    } else {
        println!("{:40} {:>9} {:>9} {:>8} {:>8}", "file", "SS g/100", "TG Nm/g", "ay rng g", "v km/h");
        for (f, m) in &rows {
            let tg = m.torque_gradient_nm_per_g.map_or("no torque".to_string(), |g| format!("{g:.3}"));
            println!("{:40} {:9.4} {:>9} {:8.4} {:8.1}", f, m.steering_sensitivity_g_per_100deg, tg, m.lat_acc_range_g, m.mean_speed_kmh);
        }
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(failures.join("; "))
    }
}
