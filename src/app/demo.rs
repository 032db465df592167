//! Where the bundled demo data lives.
//!
//! The demo is ~3 MB of CSV, too much to compile into the binary, so it is found on disk: first
//! `$STEERTUNE_DEMO_DIR`, then `assets/demo` next to the executable or up to three levels above
//! it (covers `target/release/steertune` in a clone and an installed `bin/` + `share/` layout),
//! then the source tree the binary was built from.

use std::path::{Path, PathBuf};

/// Environment variable that points at another demo folder.
pub const DEMO_ENV: &str = "STEERTUNE_DEMO_DIR";

/// The demo folder, or a sentence saying where it was looked for.
pub fn demo_dir() -> Result<PathBuf, String> {
    let mut tried = Vec::new();
    if let Some(d) = std::env::var_os(DEMO_ENV) {
        let d = PathBuf::from(d);
        if is_demo(&d) {
            return Ok(d);
        }
        tried.push(d);
    }
    if let Ok(exe) = std::env::current_exe() {
        let mut dir = exe.parent().map(Path::to_path_buf);
        for _ in 0..4 {
            let Some(d) = dir else { break };
            for cand in [d.join("assets/demo"), d.join("share/steertune/demo")] {
                if is_demo(&cand) {
                    return Ok(cand);
                }
                tried.push(cand);
            }
            dir = d.parent().map(Path::to_path_buf);
        }
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo");
    if is_demo(&built) {
        return Ok(built);
    }
    tried.push(built);
    Err(format!(
        "the bundled demo data was not found (looked in {}); set {DEMO_ENV} to the assets/demo folder of a SteerTune checkout, or open your own recordings",
        tried.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    ))
}

/// A demo folder holds the car presets it was generated from.
fn is_demo(d: &Path) -> bool {
    d.join("cars").is_dir()
}

/// The demo cars' base presets (`assets/demo/cars/*.json`), for the preset menu.
pub fn demo_presets() -> Vec<PathBuf> {
    let Ok(dir) = demo_dir() else { return Vec::new() };
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("cars"))
        .map(|it| it.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|e| e == "json")).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Car name of the measured example (the recordings say "measured" in the runs panel).
pub const MEASURED_CAR: &str = "Toyota RAV4 2017 (MEASURED, comma2k19)";
/// The bundled preset of the measured example's car: its data sheet (`steertune car`).
pub const MEASURED_PRESET: &str = "rav4-2017-datasheet";

/// The bundled measured example: the RAV4 minute's log and DBC (`assets/measured/rav4-2017`),
/// found like the demo data.
pub fn measured_example() -> Result<(PathBuf, PathBuf), String> {
    let demo = demo_dir()?;
    let dir = demo.parent().map(|p| p.join("measured/rav4-2017")).unwrap_or_default();
    let (log, dbc) = (dir.join("rav4_2018-08-02_seg40.log"), dir.join("toyota_2017.dbc"));
    if log.is_file() && dbc.is_file() {
        Ok((log, dbc))
    } else {
        Err(format!("the measured example was not found in {}", dir.display()))
    }
}
