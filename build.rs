//! Embeds the FMU model library (`fmu/`, crate `steertune-fmu`) in a release build of `steertune`,
//! so `cargo install --path .` and `cargo run --release` give a working `export-fmu` although cargo
//! installs binaries only (issue 23). The library is a `cdylib` of a crate that depends on this
//! one, so it cannot be an ordinary dependency: it is built here by a second cargo into its own
//! target folder (`<target>/fmu-embed`; a shared folder would deadlock on cargo's lock), with this
//! crate's default features off, which is also what stops the recursion (the feature
//! `embed-fmu` is off inside it).
//!
//! Debug and test builds embed nothing: they find the library cargo builds beside them
//! (`export::fmu::find_model_library`), and a second release build on every edit of `src/` would
//! double the edit-compile loop. `STEERTUNE_NO_EMBED_FMU=1` skips the embedding in a release build.

use std::env;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

/// What the library reads with `include_bytes!`: the model library, or nothing.
const EMBEDDED_FILE: &str = "fmu_model_library.bin";
/// Set for the nested build.
const NESTED: &str = "STEERTUNE_BUILDING_EMBEDDED_FMU";

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=STEERTUNE_NO_EMBED_FMU");
    let out_dir = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let dest = out_dir.join(EMBEDDED_FILE);
    match embedded_library(&out_dir) {
        Ok(Some(lib)) => {
            fs::copy(&lib, &dest).unwrap_or_else(|e| panic!("cannot copy {} to {}: {e}", lib.display(), dest.display()));
        }
        Ok(None) => fs::write(&dest, []).unwrap_or_else(|e| panic!("cannot write {}: {e}", dest.display())),
        Err(e) => panic!("{e}\n(set STEERTUNE_NO_EMBED_FMU=1 to build steertune without its FMU model library)"),
    }
}

/// The built model library to embed, or `None` where this build embeds nothing.
fn embedded_library(out_dir: &Path) -> Result<Option<PathBuf>, String> {
    // A build script inherits its parent's environment, so the nested build would see this
    // build's CARGO_FEATURE_EMBED_FMU too: the marker below stops the recursion for certain.
    let wanted = env::var_os("CARGO_FEATURE_EMBED_FMU").is_some()
        && env::var_os(NESTED).is_none()
        && env::var("PROFILE").as_deref() == Ok("release")
        && env::var_os("STEERTUNE_NO_EMBED_FMU").is_none_or(|v| v.is_empty() || v == "0");
    if !wanted {
        return Ok(None);
    }
    let root = PathBuf::from(env::var_os("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR"));
    let manifest = root.join("fmu").join("Cargo.toml");
    if !manifest.is_file() {
        // A packaged copy without the workspace: export-fmu then looks beside the executable.
        println!("cargo:warning=fmu/Cargo.toml is missing: steertune is built without its FMU model library");
        return Ok(None);
    }
    for watched in ["src", "fmu/src", "fmu/Cargo.toml", "Cargo.toml", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={}", root.join(watched).display());
    }
    let target = env::var("TARGET").unwrap_or_default();
    let host = env::var("HOST").unwrap_or_default();
    let file = if target.contains("windows") {
        "steertune_fmu.dll"
    } else if target.contains("apple") {
        "libsteertune_fmu.dylib"
    } else {
        "libsteertune_fmu.so"
    };
    // OUT_DIR is <target dir>[/<triple>]/release/build/steertune-<hash>/out.
    let target_dir = out_dir.ancestors().nth(4).unwrap_or(out_dir).join("fmu-embed");
    let cargo = env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut cmd = Command::new(cargo);
    cmd.arg("build").arg("--release").arg("--lib").arg("-p").arg("steertune-fmu");
    cmd.arg("--manifest-path").arg(&manifest).arg("--target-dir").arg(&target_dir);
    if root.join("Cargo.lock").is_file() {
        cmd.arg("--locked");
    }
    if !target.is_empty() && target != host {
        cmd.arg("--target").arg(&target);
    }
    // The FMU ships without debug info; clippy's wrapper (when this runs under `cargo clippy`) is
    // not wanted for a build whose output is embedded.
    cmd.env("CARGO_PROFILE_RELEASE_DEBUG", "0").env("CARGO_PROFILE_RELEASE_STRIP", "debuginfo");
    cmd.env_remove("RUSTC_WORKSPACE_WRAPPER").env_remove("CARGO_TARGET_DIR").env_remove("CARGO_BUILD_TARGET_DIR");
    for (k, _) in env::vars_os() {
        if k.to_str().is_some_and(|k| k.starts_with("CARGO_FEATURE_")) {
            cmd.env_remove(k);
        }
    }
    cmd.env(NESTED, "1");
    let status = cmd.status().map_err(|e| format!("cannot run cargo to build the FMU model library: {e}"))?;
    if !status.success() {
        return Err(format!("building the FMU model library ({}) failed: {status}", manifest.display()));
    }
    let mut built = target_dir;
    if !target.is_empty() && target != host {
        built.push(&target);
    }
    built.push("release");
    built.push(file);
    if built.is_file() {
        Ok(Some(built))
    } else {
        Err(format!("cargo built the FMU model library but {} is missing", built.display()))
    }
}
