//! `steertune synth`: synthetic recordings with hidden effects, the test data of fit and diagnose
//! (`synth::write_dataset`; with `--drive`, one stitched drive from `synth::drive`).

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::args::{build_params, ModelArgs};
use super::out::print_json;
use crate::model::Params;
use crate::synth::{self, NoiseModel, SynthConfig};

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// The true car: --preset, --effect NAME:PARAM=VALUE (the hidden effects), --set PARAM=VALUE.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Nominal test speeds, km/h, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "20,30,40,50", value_parser = super::values::speed_kmh)]
    pub speeds: Vec<f64>,
    /// Cone distances b, m, comma separated.
    #[arg(long = "cone-distances", value_delimiter = ',', default_value = "35,55", value_parser = super::values::cone_distance_m)]
    pub cone_distances: Vec<f64>,
    /// Cone offset a, m.
    #[arg(long, default_value_t = 3.0, value_parser = super::values::cone_offset_m)]
    pub cone_offset: f64,
    /// Seed of the noise and of the driver's remnant (same seed, same files).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Measurement artefacts: realistic (0.5 deg encoder, 0.05 Nm, 0.01 g, 10 Hz GPS, remnant) or none.
    #[arg(long, default_value = "realistic")]
    pub noise: String,
    /// Start each recording where the car passes this X, m (0: the whole course).
    #[arg(long, default_value_t = 0.0)]
    pub start_x: f64,
    /// Output directory (created if missing): one CSV per run and TRUTH.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Write one ordinary drive instead: eight double lane changes (20-50 km/h, b = 35 and 55 m)
    /// stitched with straights, speed ramps, a stop and a slow turn, as drive.csv, with the same
    /// lane changes as separate files and DRIVE_TRUTH.json (where each manoeuvre is).
    #[arg(long)]
    pub drive: bool,
    #[arg(long)]
    pub json: bool,
}

fn parse_noise(name: &str) -> Result<NoiseModel, String> {
    NoiseModel::by_name(name)
}

pub fn cmd_synth(a: SynthArgs) -> Result<(), String> {
    let (preset, params) = build_params(&a.model)?;
    let mut cfg = SynthConfig::new(params, &preset.name);
    cfg.speeds_kmh = a.speeds.clone();
    cfg.cone_distances_m = a.cone_distances.clone();
    cfg.cone_offset_m = a.cone_offset;
    cfg.seed = a.seed;
    cfg.noise = parse_noise(&a.noise)?;
    cfg.start_x_m = a.start_x;
    if a.drive {
        return write_drive(&a, &preset.name, params);
    }
    let files = synth::write_dataset(&cfg, &preset.name, &a.out)?;
    let truth = a.out.join(synth::TRUTH_FILE);
    let hidden = crate::model::effects::active_effects(&params);
    if a.json {
        print_json(&json!({
            "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
            "truth": truth.display().to_string(),
            "hidden_effects": hidden,
            "seed": a.seed,
            "noise": a.noise,
        }));
    } else {
        println!("{} synthetic recordings of {} in {} (seed {}, noise {})", files.len(), preset.name, a.out.display(), a.seed, a.noise);
        for f in &files {
            println!("  {}", f.display());
        }
        let list = if hidden.is_empty() { "none".to_string() } else { hidden.join(", ") };
        println!("hidden effects: {list}; the truth is in {}", truth.display());
    }
    Ok(())
}

/// `synth --drive`: the standard stitched drive, its lane changes as separate runs, and the truth.
fn write_drive(a: &SynthArgs, car: &str, params: Params) -> Result<(), String> {
    let mut cfg = synth::drive::DriveConfig::standard(params, car);
    cfg.seed = a.seed;
    cfg.cone_offset_m = a.cone_offset;
    cfg.noise = NoiseModel { speed_spread: 0.0, ..parse_noise(&a.noise)? };
    let d = synth::drive::generate_drive(&cfg)?;
    let truth = json!({"drive": "drive.csv", "events": d.truth, "pieces": cfg.pieces, "hidden_effects": crate::model::effects::active_effects(&params), "seed": a.seed});
    let text = serde_json::to_string_pretty(&truth).map_err(|e| e.to_string())? + "\n";
    // One complete set or nothing, as `synth` without --drive.
    crate::data::atomic::replace_folder(&a.out, synth::is_synth_output, |dir| {
        crate::data::write_recording(&d.recording, &dir.join("drive.csv")).map_err(|e| e.to_string())?;
        for r in &d.runs {
            crate::data::write_recording(r, &dir.join(&r.source)).map_err(|e| e.to_string())?;
        }
        let tpath = dir.join("DRIVE_TRUTH.json");
        crate::data::atomic_write(&tpath, text.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", tpath.display()))
    })?;
    let mut files = vec![a.out.join("drive.csv").display().to_string()];
    files.extend(d.runs.iter().map(|r| a.out.join(&r.source).display().to_string()));
    let tpath = a.out.join("DRIVE_TRUTH.json");
    if a.json {
        print_json(&json!({"files": files, "truth": tpath.display().to_string()}));
    } else {
        let secs = d.recording.time_s[d.recording.len() - 1];
        println!(
            "a {secs:.0} s drive of {car} with {} manoeuvres in {} ({} separate runs beside it)",
            d.truth.len(),
            a.out.display(),
            d.runs.len()
        );
    }
    Ok(())
}
