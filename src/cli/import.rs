//! `steertune import`: measured data in any supported form → canonical recordings, with the
//! mapping chosen (and how sure), the frames ignored and the plausibility warnings.

use std::path::PathBuf;

use clap::Args;
use serde_json::{json, Value};

use super::inputs::{import_drive, InputArgs};
use crate::data;

#[derive(Args, Debug)]
pub struct ImportArgs {
    /// Input files: CAN logs (.log candump -l, .asc Vector) with --dbc, MDF4 (.mf4), CSV.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    #[command(flatten)]
    pub input: InputArgs,
    /// Output: a .csv (one input) or a folder (one canonical CSV per input).
    #[arg(long)]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
}

pub fn cmd_import(a: ImportArgs) -> Result<(), String> {
    let groups = crate::data::import::drives(&a.inputs);
    let to_dir = groups.len() > 1 || a.out.is_dir() || a.out.extension().is_none_or(|e| !e.eq_ignore_ascii_case("csv"));
    if to_dir {
        std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: cannot create the folder: {e}", a.out.display()))?;
    }
    let mut inputs = Vec::new();
    let mut mapping = Value::Null;
    let (mut rows, mut ignored) = (0usize, 0usize);
    let mut warnings = Vec::new();
    // Distinct names: two inputs called log.csv in two folders never write one file.
    let stems = super::out::distinct_stems(&groups.iter().map(|g| g[0].clone()).collect::<Vec<_>>());
    for (group, stem) in groups.into_iter().zip(stems) {
        let path = &group[0];
        let imp = import_drive(&group, &a.input)?;
        let out = if to_dir { a.out.join(format!("{stem}.csv")) } else { a.out.clone() };
        data::write_recording(&imp.recording, &out).map_err(|e| e.to_string())?;
        rows += imp.recording.len();
        ignored += imp.ignored_frames;
        // One mapping for all inputs when they agree; the last one otherwise (each is printed).
        mapping = serde_json::to_value(&imp.mapping).expect("serialisable");
        for w in &imp.warnings {
            warnings.push(
                json!({"input": path.display().to_string(), "channel": w.channel, "kind": w.kind, "message": w.message, "fix": w.fix}),
            );
        }
        if !a.json {
            println!("{} ({:?}) -> {}: {} samples", imp.recording.source, imp.kind, out.display(), imp.recording.len());
            for (ch, m) in &imp.mapping.channels {
                println!(
                    "  {ch:16} <- {}{}  [{}{:.0} % sure] {}",
                    m.source,
                    if m.inverted { " (inverted)" } else { "" },
                    if m.unit.is_empty() { String::new() } else { format!("{}, ", m.unit) },
                    m.confidence * 100.0,
                    m.reason
                );
            }
        }
        inputs.push(json!({
            "file": group.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(" + "),
            "kind": imp.kind,
            "out": out.display().to_string(),
            "rows": imp.recording.len(),
            "ignored_frames": imp.ignored_frames,
            "notes": imp.notes,
            "channels": imp.facts,
        }));
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "inputs": inputs,
                "mapping": mapping,
                "rows": rows,
                "ignored_frames": ignored,
                "warnings": warnings,
            }))
            .expect("serialisable")
        );
    }
    Ok(())
}
