//! Packing an FMI 2.0 co-simulation FMU: `modelDescription.xml`, the generic model library for each
//! platform (`binaries/<platform>/<modelIdentifier>.<ext>`, built once with the project from
//! `fmu/`, never compiled at export time) and `resources/steertune-fmu.json` (the preset the
//! library reads at `fmi2Instantiate`, and the GUID it checks).

use std::io::{Cursor, Write};
use std::path::{Path, PathBuf};

use serde_json::json;

use crate::data::atomic::atomic_write;
use crate::export::interface as iface;
use crate::export::model_description::{model_description, DescriptionInfo};
use crate::export::slave::Slave;
use crate::model::Params;
use crate::preset::Preset;

/// File of the resources the model library reads.
pub const RESOURCE_FILE: &str = "steertune-fmu.json";
/// Format tag of that file.
pub const RESOURCE_FORMAT: &str = "steertune-fmu";

/// An FMI 2.0 platform folder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Platform {
    Linux64,
    Win64,
    Darwin64,
}

impl Platform {
    pub const ALL: [Platform; 3] = [Platform::Linux64, Platform::Win64, Platform::Darwin64];

    /// Folder under `binaries/`.
    pub fn folder(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
            Platform::Darwin64 => "darwin64",
        }
    }

    pub fn extension(self) -> &'static str {
        match self {
            Platform::Linux64 => "so",
            Platform::Win64 => "dll",
            Platform::Darwin64 => "dylib",
        }
    }

    /// File name cargo gives the model library on this platform.
    pub fn built_library_name(self) -> &'static str {
        match self {
            Platform::Linux64 => "libsteertune_fmu.so",
            Platform::Win64 => "steertune_fmu.dll",
            Platform::Darwin64 => "libsteertune_fmu.dylib",
        }
    }

    pub fn parse(s: &str) -> Option<Platform> {
        Platform::ALL.into_iter().find(|p| p.folder() == s)
    }

    /// The platform this program runs on, when FMI 2.0 names it.
    pub fn native() -> Option<Platform> {
        if cfg!(target_pointer_width = "64") {
            if cfg!(target_os = "linux") {
                return Some(Platform::Linux64);
            } else if cfg!(target_os = "windows") {
                return Some(Platform::Win64);
            } else if cfg!(target_os = "macos") {
                return Some(Platform::Darwin64);
            }
        }
        None
    }
}

/// This platform's model library as built with a release `steertune` (build.rs), empty in debug
/// and test builds and in builds without the `embed-fmu` feature.
static EMBEDDED_LIBRARY: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/fmu_model_library.bin"));

/// Where a model library's bytes come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ModelLibrary {
    /// A built library on disk (`--binary`, `$STEERTUNE_FMU_LIBRARY`, beside the executable).
    File(PathBuf),
    /// The copy built into this executable.
    Embedded(&'static [u8]),
}

impl From<PathBuf> for ModelLibrary {
    fn from(p: PathBuf) -> Self {
        ModelLibrary::File(p)
    }
}

impl ModelLibrary {
    /// For messages: the file, or "the library built into steertune".
    pub fn describe(&self) -> String {
        match self {
            ModelLibrary::File(p) => p.display().to_string(),
            ModelLibrary::Embedded(_) => "the model library built into steertune".to_string(),
        }
    }

    fn bytes(&self) -> Result<std::borrow::Cow<'static, [u8]>, String> {
        match self {
            ModelLibrary::File(path) => {
                crate::data::bounded::read_bounded(path, crate::data::bounded::MAX_LIBRARY_BYTES, "a model library")
                    .map(std::borrow::Cow::Owned)
                    .map_err(|e| format!("{}: cannot read the model library: {e}", path.display()))
            }
            ModelLibrary::Embedded(b) => Ok(std::borrow::Cow::Borrowed(b)),
        }
    }
}

/// The model library carried by this executable, if it was built with one (release builds).
pub fn embedded_model_library() -> Option<&'static [u8]> {
    (!EMBEDDED_LIBRARY.is_empty()).then_some(EMBEDDED_LIBRARY)
}

/// This platform's model library: `$STEERTUNE_FMU_LIBRARY`, else the one built into a release
/// executable, else next to the running executable, else in its parent folder (where cargo puts it
/// for a test executable in `deps/`).
pub fn find_model_library() -> Result<ModelLibrary, String> {
    let native =
        Platform::native().ok_or("this platform has no FMI 2.0 binary folder; give the model library with --binary PLATFORM=PATH")?;
    // Set but empty is unset (`STEERTUNE_FMU_LIBRARY= steertune ...`).
    if let Some(p) = std::env::var_os("STEERTUNE_FMU_LIBRARY").filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        return if p.is_file() { Ok(ModelLibrary::File(p)) } else { Err(format!("STEERTUNE_FMU_LIBRARY = {} is not a file", p.display())) };
    }
    if let Some(bytes) = embedded_model_library() {
        return Ok(ModelLibrary::Embedded(bytes));
    }
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the running executable: {e}"))?;
    let dir = exe.parent().map(Path::to_path_buf).unwrap_or_default();
    let candidates: Vec<PathBuf> = [Some(dir.clone()), dir.parent().map(Path::to_path_buf)]
        .into_iter()
        .flatten()
        .map(|d| d.join(native.built_library_name()))
        .collect();
    candidates.iter().find(|p| p.is_file()).cloned().map(ModelLibrary::File).ok_or_else(|| {
        format!(
            "the FMU model library {} is not built into {} (a debug build) nor next to it; build with `cargo build --release` (or give it with --binary {}=PATH)",
            native.built_library_name(),
            exe.display(),
            native.folder()
        )
    })
}

/// C identifier for the FMU's `modelIdentifier` (also its library's file name).
pub fn model_identifier(preset_name: &str) -> String {
    let tail: String = preset_name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
    format!("steertune_{tail}")
}

/// 128-bit FNV-1a over the parts (each length-prefixed), as a GUID in braces.
pub fn content_guid(parts: &[&[u8]]) -> String {
    const PRIME: u128 = 0x0000000001000000000000000000013B;
    let mut h: u128 = 0x6c62272e07bb014262b821756295c58d;
    for part in parts {
        for &b in (part.len() as u64).to_le_bytes().iter().chain(part.iter()) {
            h ^= b as u128;
            h = h.wrapping_mul(PRIME);
        }
    }
    let x = format!("{h:032x}");
    format!("{{{}-{}-{}-{}-{}}}", &x[0..8], &x[8..12], &x[12..16], &x[16..20], &x[20..32])
}

/// 64-bit tag of a GUID (serialised FMU states carry it).
pub fn guid_tag(guid: &str) -> u64 {
    let g = content_guid(&[guid.as_bytes()]);
    u64::from_str_radix(&g[1..9], 16).unwrap_or(0) << 32 | u64::from_str_radix(&g[10..14], 16).unwrap_or(0)
}

/// The resources file: the preset with the exported parameters, and the GUID.
fn resource_json(preset: &Preset, params: &Params, guid: &str, model_identifier: &str) -> String {
    let p = Preset { params: *params, ..preset.clone() };
    let v = json!({"format": RESOURCE_FORMAT, "version": 1, "guid": guid, "model_identifier": model_identifier, "preset": p.to_json()});
    serde_json::to_string_pretty(&v).expect("JSON of numbers and strings") + "\n"
}

/// Refuse a parameter set a simulator could not run: it must be admissible and the model must stay
/// bounded over a steering sine at 10 and 100 km/h, stepped as the FMU steps it (1 ms).
pub fn check_exportable(preset_name: &str, params: &Params) -> Result<(), String> {
    params.validate().map_err(|e| format!("preset {preset_name} cannot be exported: {e}"))?;
    for kmh in [10.0, 100.0] {
        let mut s = Slave::new(*params).map_err(|f| format!("preset {preset_name} cannot be exported: {}", f.message))?;
        let run = (|| {
            s.enter_initialization()?;
            s.set_real(&[iface::VR_VEHICLE_SPEED], &[kmh / 3.6])?;
            s.exit_initialization()?;
            for k in 0..3000 {
                let t = k as f64 * 1e-3;
                s.set_real(&[iface::VR_STEERING_WHEEL_ANGLE], &[0.3 * (2.0 * std::f64::consts::PI * 0.5 * t).sin()])?;
                s.do_step(t, 1e-3)?;
            }
            Ok::<(), crate::export::slave::Fail>(())
        })();
        if let Err(f) = run {
            return Err(format!(
                "preset {preset_name} cannot be exported: at {kmh} km/h {} (a simulator could not run it)",
                f.message.trim_start_matches("fmi2DoStep: ")
            ));
        }
    }
    Ok(())
}

/// A cheap check that `bytes` is a shared library of `platform` that exports the FMI entry points:
/// the executable format's magic number (an ELF shared object, a PE/COFF DLL, a Mach-O image) and
/// the name `fmi2Instantiate` in its symbol table. `/bin/ls` or a text file is refused.
pub fn check_model_library(platform: Platform, bytes: &[u8]) -> Result<(), String> {
    let format_ok = match platform {
        // ELF, with e_type ET_DYN (3) in either byte order.
        Platform::Linux64 => {
            bytes.len() >= 18
                && bytes.starts_with(b"\x7fELF")
                && match bytes[5] {
                    1 => u16::from_le_bytes([bytes[16], bytes[17]]) == 3,
                    2 => u16::from_be_bytes([bytes[16], bytes[17]]) == 3,
                    _ => false,
                }
        }
        Platform::Win64 => bytes.starts_with(b"MZ"),
        Platform::Darwin64 => {
            const MAGICS: [[u8; 4]; 4] =
                [[0xcf, 0xfa, 0xed, 0xfe], [0xfe, 0xed, 0xfa, 0xcf], [0xca, 0xfe, 0xba, 0xbe], [0xbe, 0xba, 0xfe, 0xca]];
            MAGICS.iter().any(|m| bytes.starts_with(m))
        }
    };
    let kind = match platform {
        Platform::Linux64 => "an ELF shared library (.so)",
        Platform::Win64 => "a Windows DLL",
        Platform::Darwin64 => "a Mach-O dynamic library (.dylib)",
    };
    if !format_ok {
        return Err(format!("it is not {kind} for {}", platform.folder()));
    }
    const SYMBOL: &[u8] = b"fmi2Instantiate";
    if !bytes.windows(SYMBOL.len()).any(|w| w == SYMBOL) {
        return Err(format!("it is {kind} but exports no fmi2Instantiate"));
    }
    Ok(())
}

/// What was written.
#[derive(Clone, Debug, PartialEq)]
pub struct FmuReport {
    pub guid: String,
    pub model_identifier: String,
    pub platforms: Vec<Platform>,
    pub bytes: usize,
}

/// Write the FMU of a preset with the parameter set `params` (the preset's, or with overrides) and
/// the model library of each given platform.
pub fn export_fmu(preset: &Preset, params: &Params, binaries: &[(Platform, ModelLibrary)], out: &Path) -> Result<FmuReport, String> {
    check_exportable(&preset.name, params)?;
    if binaries.is_empty() {
        return Err("an FMU needs the model library of at least one platform".into());
    }
    let mut libs = Vec::new();
    for (platform, library) in binaries {
        if libs.iter().any(|(p, _)| p == platform) {
            return Err(format!("two model libraries given for {}", platform.folder()));
        }
        let bytes = library.bytes()?;
        check_model_library(*platform, &bytes).map_err(|e| format!("{}: not an FMI model library: {e}", library.describe()))?;
        libs.push((*platform, bytes));
    }
    libs.sort_by_key(|(p, _)| *p);
    let id = model_identifier(&preset.name);
    let description = if preset.description.is_empty() {
        format!("SteerTune steering model (Katzourakis et al. 2012), preset {}", preset.name)
    } else {
        format!("SteerTune steering model (Katzourakis et al. 2012), preset {}: {}", preset.name, preset.description)
    };
    let info = |guid| DescriptionInfo { model_name: &preset.name, description: &description, model_identifier: &id, guid };
    // The GUID hashes everything the FMU is made of, with a placeholder where the GUID goes.
    let draft_xml = model_description(&info(""), params);
    let draft_res = resource_json(preset, params, "", &id);
    let mut parts: Vec<&[u8]> = vec![draft_xml.as_bytes(), draft_res.as_bytes()];
    parts.extend(libs.iter().map(|(_, b)| b.as_ref()));
    let guid = content_guid(&parts);
    let xml = model_description(&info(&guid), params);
    let res = resource_json(preset, params, &guid, &id);

    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let mut add = |name: &str, bytes: &[u8]| -> Result<(), String> {
        zip.start_file(name, opts).map_err(|e| format!("{}: cannot pack {name}: {e}", out.display()))?;
        zip.write_all(bytes).map_err(|e| format!("{}: cannot pack {name}: {e}", out.display()))
    };
    add("modelDescription.xml", xml.as_bytes())?;
    for (platform, bytes) in &libs {
        add(&format!("binaries/{}/{id}.{}", platform.folder(), platform.extension()), bytes)?;
    }
    add(&format!("resources/{RESOURCE_FILE}"), res.as_bytes())?;
    let bytes = zip.finish().map_err(|e| format!("{}: cannot finish the archive: {e}", out.display()))?.into_inner();
    atomic_write(out, &bytes).map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
    Ok(FmuReport { guid, model_identifier: id, platforms: libs.iter().map(|(p, _)| *p).collect(), bytes: bytes.len() })
}

/// Parse the resources file the model library reads: (GUID, parameters).
pub fn read_resource(text: &str, file: &str) -> Result<(String, Params), String> {
    let v: serde_json::Value = serde_json::from_str(text).map_err(|e| format!("{file}: not valid JSON ({e})"))?;
    if v.get("format").and_then(|f| f.as_str()) != Some(RESOURCE_FORMAT) {
        return Err(format!("{file}: \"format\" must be \"{RESOURCE_FORMAT}\""));
    }
    let guid = v.get("guid").and_then(|g| g.as_str()).ok_or_else(|| format!("{file}: no \"guid\""))?.to_string();
    let preset = v.get("preset").ok_or_else(|| format!("{file}: no \"preset\""))?;
    let (p, _) = Preset::parse(&preset.to_string(), file).map_err(|e| e.to_string())?;
    Ok((guid, p.params))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guid_changes_with_any_part_and_is_braced_hex() {
        let a = content_guid(&[b"abc", b"def"]);
        assert_eq!(a.len(), 38);
        assert!(a.starts_with('{') && a.ends_with('}'));
        assert_ne!(a, content_guid(&[b"abc", b"deg"]));
        // Length prefixes: moving a byte between parts changes the GUID.
        assert_ne!(a, content_guid(&[b"abcd", b"ef"]));
        assert_eq!(a, content_guid(&[b"abc", b"def"]));
    }

    #[test]
    fn model_identifier_is_a_c_identifier() {
        assert_eq!(model_identifier("paper-sim-a"), "steertune_paper_sim_a");
        assert_eq!(model_identifier("my car (v2)"), "steertune_my_car__v2_");
    }
}
