//! `steertune export-fmu` (an FMI 2.0 co-simulation FMU of the model with a preset) and
//! `steertune export --format simulink|json|table` (parameter files for another simulator).

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::args::{build_params, ModelArgs};
use crate::data::atomic::atomic_write;
use crate::export::fmu::{export_fmu, find_model_library, Platform};
use crate::export::simulink::simulink_script;
use crate::preset::Preset;

#[derive(Args, Debug)]
pub struct ExportFmuArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// The FMU to write (NAME.fmu).
    #[arg(long)]
    pub out: PathBuf,
    /// Model library of a platform, built there with `cargo build --release -p steertune-fmu`:
    /// PLATFORM=PATH with PLATFORM linux64, win64 or darwin64. Repeatable. Without it, this
    /// platform's library next to the steertune executable is packed.
    #[arg(long = "binary", value_name = "PLATFORM=PATH")]
    pub binaries: Vec<String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// MATLAB / Simulink parameter script (.m).
    Simulink,
    /// SteerTune preset JSON.
    Json,
    /// Flat table: parameter, symbol, value, unit, meaning (CSV).
    Table,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[arg(long, value_enum)]
    pub format: Format,
    #[arg(long)]
    pub out: PathBuf,
}

/// The preset with the command's overrides; an error names the preset.
fn preset_with_overrides(a: &ModelArgs) -> Result<Preset, String> {
    let (preset, params) = build_params(a).map_err(|e| if e.contains(&a.preset) { e } else { format!("preset {}: {e}", a.preset) })?;
    Ok(Preset { params, ..preset })
}

pub fn cmd_export_fmu(a: ExportFmuArgs) -> Result<(), String> {
    if a.out.extension().is_none_or(|e| e != "fmu") {
        return Err(format!("--out {}: an FMU file name ends in .fmu", a.out.display()));
    }
    let preset = preset_with_overrides(&a.model)?;
    let mut binaries = Vec::new();
    for spec in &a.binaries {
        let (name, path) = spec.split_once('=').ok_or_else(|| format!("--binary {spec}: expected PLATFORM=PATH"))?;
        let platform = Platform::parse(name.trim())
            .ok_or_else(|| format!("--binary {spec}: unknown platform '{}' (linux64, win64 or darwin64)", name.trim()))?;
        binaries.push((platform, PathBuf::from(path).into()));
    }
    if binaries.is_empty() {
        let native =
            Platform::native().ok_or("this platform has no FMI 2.0 binary folder; give the libraries with --binary PLATFORM=PATH")?;
        binaries.push((native, find_model_library()?));
    }
    let report = export_fmu(&preset, &preset.params, &binaries, &a.out)?;
    let platforms: Vec<&str> = report.platforms.iter().map(|p| p.folder()).collect();
    let missing: Vec<&str> = Platform::ALL.iter().filter(|p| !report.platforms.contains(p)).map(|p| p.folder()).collect();
    println!(
        "wrote {} ({} kB): FMI 2.0 co-simulation, modelIdentifier {}, GUID {}",
        a.out.display(),
        report.bytes / 1024,
        report.model_identifier,
        report.guid
    );
    println!("  binaries for: {}", platforms.join(", "));
    if !missing.is_empty() {
        println!(
            "  not for: {} (build `cargo build --release -p steertune-fmu` there and add --binary PLATFORM=PATH; see README)",
            missing.join(", ")
        );
    }
    Ok(())
}

pub fn cmd_export(a: ExportArgs) -> Result<(), String> {
    let preset = preset_with_overrides(&a.model)?;
    let text = match a.format {
        Format::Simulink => simulink_script(&preset, &preset.params)?,
        Format::Json => serde_json::to_string_pretty(&preset.to_json()).expect("JSON of numbers and strings") + "\n",
        Format::Table => preset.flat_table_csv(),
    };
    atomic_write(&a.out, text.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", a.out.display()))
}
