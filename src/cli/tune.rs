//! `steertune tune`: guided tuning against a car's recordings, proposing and applying up to N
//! steps (`analysis::tune::auto_tune`); the last step can be saved as a preset.

use std::path::PathBuf;

use clap::Args;
use serde_json::{json, Value};

use super::args::{build_params, ModelArgs};
use super::out::print_json;
use super::{events, inputs, values};
use crate::data::Recording;
use crate::preset::Preset;
use crate::sim::SimConfig;

#[derive(Args, Debug)]
pub struct TuneArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Recordings of one car.
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    #[command(flatten)]
    pub input: inputs::InputArgs,
    /// Proposed steps to apply (at most 100).
    #[arg(long, default_value_t = 2, value_parser = values::tune_steps)]
    pub steps: usize,
    /// Write the final step as a preset.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub select: events::SelectionArgs,
}

pub fn cmd_tune(a: TuneArgs) -> Result<(), String> {
    use crate::analysis::tune::{auto_tune, car_runs};
    let (preset, p) = build_params(&a.model)?;
    let mut recs: Vec<Recording> = inputs::load_recordings(&a.recordings, &a.input)?;
    if a.select.is_set() {
        recs = a.select.apply_noted(recs)?;
    }
    let (runs, notes) = car_runs(&recs)?;
    for n in notes {
        eprintln!("note: {n}");
    }
    let tuned = auto_tune(&p, &runs, a.steps, &SimConfig::default())?;
    let steps = &tuned.steps;
    let last = steps.last().expect("at least the start step");
    if let Some(out) = &a.out {
        let mut pr = Preset::new(
            &format!("{}-tuned", preset.name),
            &format!("{} tuned in {} step(s) against {} run(s)", preset.name, steps.len() - 1, runs.len()),
            last.params,
        );
        pr.provenance.insert("tuned_from".into(), json!(preset.name));
        pr.provenance.insert("recordings".into(), json!(runs.iter().map(|r| r.source.clone()).collect::<Vec<_>>()));
        pr.provenance
            .insert("steps".into(), json!(steps.iter().map(|s| json!({"name": s.name, "changes": s.changes})).collect::<Vec<_>>()));
        pr.save(out).map_err(|e| e.to_string())?;
    }
    if a.json {
        let v: Vec<Value> =
            steps.iter().map(|s| json!({"name": s.name, "changes": s.changes, "rms": s.rms.named(), "reasons": s.reasons})).collect();
        print_json(&json!({"steps": v, "stopped": tuned.stopped}));
    } else {
        for s in steps {
            let rms: Vec<String> = s.rms.named().iter().map(|(k, v)| format!("{k} {v:.4}")).collect();
            println!("{}: RMS {}", s.name, rms.join(", "));
            for r in &s.reasons {
                println!("    {r}");
            }
        }
        if let Some(why) = &tuned.stopped {
            println!("{why}");
        }
    }
    Ok(())
}
