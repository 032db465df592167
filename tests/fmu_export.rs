//! The FMU archive and its `modelDescription.xml` against the FMI 2.0 rules that matter to an
//! importing tool, the content-derived GUID, the exporter's refusals, and the `export-fmu` /
//! `export` commands. (The model library inside is exercised through its C API in
//! `fmu/tests/fmu_api.rs`.)

use std::collections::{BTreeSet, HashMap, HashSet};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::Command;

use steertune::export::fmu::{export_fmu, FmuReport, Platform};
use steertune::model::{Params, P, PARAMS};
use steertune::preset::Preset;

fn steertune(args: &[&str], envs: &[(&str, &str)]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_steertune")).args(args).envs(envs.iter().copied()).output().expect("run steertune");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A stand-in for the model library: the export checks only an ELF shared-object header and the
/// name `fmi2Instantiate`, then packs the bytes as they are.
fn fake_elf(tag: &[u8]) -> Vec<u8> {
    let mut b = b"\x7fELF\x02\x01\x01".to_vec();
    b.resize(16, 0);
    b.extend_from_slice(&3u16.to_le_bytes()); // e_type ET_DYN
    b.extend_from_slice(b"\0fmi2Instantiate\0");
    b.extend_from_slice(tag);
    b
}

fn fake_library(dir: &Path, bytes: &[u8]) -> PathBuf {
    let p = dir.join("libsteertune_fmu.so");
    std::fs::write(&p, fake_elf(bytes)).unwrap();
    p
}

fn export(dir: &Path, preset: &Preset, params: &Params, lib: &[u8]) -> (FmuReport, PathBuf) {
    let out = dir.join(format!("{}.fmu", preset.name));
    let lib = fake_library(dir, lib);
    let r = export_fmu(preset, params, &[(Platform::Linux64, lib.into())], &out).unwrap();
    (r, out)
}

fn entries(fmu: &Path) -> HashMap<String, Vec<u8>> {
    let mut z = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    (0..z.len())
        .map(|i| {
            let mut f = z.by_index(i).unwrap();
            let mut b = Vec::new();
            f.read_to_end(&mut b).unwrap();
            (f.name().unwrap().to_string(), b)
        })
        .collect()
}

/// FMI 2.0 (section 2.2.7) causality / variability combinations that are allowed.
fn combination_allowed(causality: &str, variability: &str) -> bool {
    matches!(
        (causality, variability),
        ("parameter", "fixed" | "tunable")
            | ("calculatedParameter", "fixed" | "tunable")
            | ("input", "discrete" | "continuous")
            | ("output", "constant" | "discrete" | "continuous")
            | ("local", _)
            | ("independent", "continuous")
    )
}

#[test]
fn the_model_description_keeps_the_fmi_2_0_rules() {
    let dir = tempfile::tempdir().unwrap();
    let (preset, _) = Preset::resolve("paper-sim-a").unwrap();
    let params = preset.params.with(P::FrictionTorque, 0.25);
    let (report, fmu) = export(dir.path(), &preset, &params, b"library bytes");
    let files = entries(&fmu);
    let names: BTreeSet<&str> = files.keys().map(String::as_str).collect();
    let so = format!("binaries/linux64/{}.so", report.model_identifier);
    assert_eq!(names, BTreeSet::from(["modelDescription.xml", so.as_str(), "resources/steertune-fmu.json"]));
    assert_eq!(files[&so], fake_elf(b"library bytes"));

    let xml = String::from_utf8(files["modelDescription.xml"].clone()).unwrap();
    let doc = roxmltree::Document::parse(&xml).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "fmiModelDescription");
    assert_eq!(root.attribute("fmiVersion"), Some("2.0"));
    assert_eq!(root.attribute("guid"), Some(report.guid.as_str()));
    assert_eq!(root.attribute("variableNamingConvention"), Some("flat"));
    let child = |name: &str| root.children().find(|n| n.has_tag_name(name)).unwrap_or_else(|| panic!("no <{name}>"));
    let cs = child("CoSimulation");
    assert_eq!(cs.attribute("modelIdentifier"), Some(report.model_identifier.as_str()));
    assert!(report.model_identifier.chars().all(|c| c.is_ascii_alphanumeric() || c == '_'));
    for (flag, value) in [
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
        ("canInterpolateInputs", "false"),
    ] {
        assert_eq!(cs.attribute(flag), Some(value), "{flag}");
    }
    assert!(root.children().all(|n| !n.has_tag_name("ModelExchange")), "co-simulation only");

    let units: HashSet<&str> =
        child("UnitDefinitions").children().filter(|n| n.has_tag_name("Unit")).map(|n| n.attribute("name").unwrap()).collect();
    let vars: Vec<roxmltree::Node> = child("ModelVariables").children().filter(|n| n.has_tag_name("ScalarVariable")).collect();
    let mut vrs = HashSet::new();
    let mut seen = HashSet::new();
    let mut outputs = Vec::new();
    let mut by_name = HashMap::new();
    for (i, v) in vars.iter().enumerate() {
        let name = v.attribute("name").unwrap();
        assert!(seen.insert(name), "duplicate name {name}");
        assert!(vrs.insert(v.attribute("valueReference").unwrap().parse::<u32>().unwrap()), "duplicate value reference at {name}");
        let causality = v.attribute("causality").unwrap_or("local");
        let variability = v.attribute("variability").unwrap_or("continuous");
        assert!(combination_allowed(causality, variability), "{name}: {causality}/{variability}");
        assert!(!v.attribute("description").unwrap_or("").is_empty(), "{name} has no description");
        let real = v.children().find(|n| n.has_tag_name("Real")).expect("Real");
        let unit = real.attribute("unit").unwrap_or_else(|| panic!("{name} has no unit"));
        assert!(units.contains(unit), "{name}: unit {unit} not declared");
        let start = real.attribute("start").map(|s| s.parse::<f64>().unwrap());
        match causality {
            "input" => {
                assert_eq!(v.attribute("initial"), None, "{name}: an input has no initial attribute");
                assert!(start.is_some(), "{name}: an input needs a start value");
            }
            "output" => {
                assert_eq!(v.attribute("initial"), Some("calculated"), "{name}");
                assert!(start.is_none(), "{name}: a calculated output has no start value");
                outputs.push(i + 1);
            }
            "parameter" => {
                assert!(matches!(v.attribute("initial"), None | Some("exact")), "{name}");
                let (lo, hi) =
                    (real.attribute("min").unwrap().parse::<f64>().unwrap(), real.attribute("max").unwrap().parse::<f64>().unwrap());
                let s = start.expect("a parameter needs a start value");
                assert!(lo <= s && s <= hi, "{name}: start {s} outside [{lo}, {hi}]");
            }
            other => panic!("{name}: unexpected causality {other}"),
        }
        by_name.insert(name, (causality, variability, start));
    }
    // The interface the issue names, and every parameter with the exported value.
    for n in ["steering_wheel_angle", "vehicle_speed", "steering_wheel_rate"] {
        assert_eq!(by_name[n].0, "input", "{n}");
    }
    for n in ["steering_wheel_torque", "road_wheel_angle", "rack_position", "lateral_acceleration", "yaw_rate"] {
        assert_eq!(by_name[n].0, "output", "{n}");
    }
    for d in PARAMS {
        let (c, _, start) = by_name[d.name];
        assert_eq!(c, "parameter", "{}", d.name);
        assert_eq!(start, Some(params[d.id]), "{}: the start value is the exported one, exactly", d.name);
    }
    assert_eq!(by_name["assist_gain"].1, "tunable");
    assert_eq!(by_name["friction_torque"].1, "tunable");
    assert_eq!(by_name["mass"].1, "fixed");
    assert_eq!(by_name["pinion_radius"].1, "fixed");

    // ModelStructure: every output, in order, in <Outputs> and <InitialUnknowns>.
    let ms = child("ModelStructure");
    for section in ["Outputs", "InitialUnknowns"] {
        let idx: Vec<usize> = ms
            .children()
            .find(|n| n.has_tag_name(section))
            .unwrap()
            .children()
            .filter(|n| n.has_tag_name("Unknown"))
            .map(|n| n.attribute("index").unwrap().parse().unwrap())
            .collect();
        assert_eq!(idx, outputs, "{section}");
    }
    // The resources carry the same GUID and the exported parameters.
    let res: serde_json::Value = serde_json::from_slice(&files["resources/steertune-fmu.json"]).unwrap();
    assert_eq!(res["guid"], report.guid.as_str());
    let (guid, back) = steertune::export::fmu::read_resource(&res.to_string(), "res").unwrap();
    assert_eq!(guid, report.guid);
    assert_eq!(back, params);
}

#[test]
fn the_guid_is_derived_from_the_content() {
    let dir = tempfile::tempdir().unwrap();
    let (preset, _) = Preset::resolve("paper-nominal").unwrap();
    let p = preset.params;
    let (a, fa) = export(dir.path(), &preset, &p, b"lib v1");
    let bytes_a = std::fs::read(&fa).unwrap();
    let (b, fb) = export(dir.path(), &preset, &p, b"lib v1");
    assert_eq!(a.guid, b.guid, "the same content gives the same GUID");
    assert_eq!(bytes_a, std::fs::read(fb).unwrap(), "and the same archive");
    let (c, _) = export(dir.path(), &preset, &p.with(P::AssistGain, 9.5), b"lib v1");
    assert_ne!(a.guid, c.guid, "a parameter changes it");
    let (d, _) = export(dir.path(), &preset, &p, b"lib v2");
    assert_ne!(a.guid, d.guid, "the library changes it");
}

#[test]
fn the_exporter_refuses_bad_parameter_sets_in_one_sentence() {
    let dir = tempfile::tempdir().unwrap();
    let (preset, _) = Preset::resolve("paper-nominal").unwrap();
    let lib = fake_library(dir.path(), b"x");
    let out = dir.path().join("bad.fmu");
    let try_export = |p: Params| export_fmu(&preset, &p, &[(Platform::Linux64, lib.clone().into())], &out).unwrap_err();
    let e = try_export(preset.params.with(P::AssistTMin, 9.0));
    assert_eq!(e, "preset paper-nominal cannot be exported: assist_t_max (8 Nm) must be larger than assist_t_min (9 Nm)");
    let e = try_export(preset.params.with(P::Mass, -3.0));
    assert!(e.starts_with("preset paper-nominal cannot be exported: parameter mass = -3 kg is outside"), "{e}");
    // Admissible one by one, but a rack this light on a bar this stiff cannot be integrated.
    let e = try_export(preset.params.with(P::RackMass, 1e-4).with(P::TorsionBarStiffness, 1e7));
    assert!(e.starts_with("preset paper-nominal cannot be exported: at 10 km/h the simulation diverged"), "{e}");
    assert!(!out.exists(), "nothing written");
    assert_eq!(e.matches(". ").count(), 0, "one sentence: {e}");
}

#[test]
fn export_fmu_command_packs_the_given_platforms_and_says_which() {
    let dir = tempfile::tempdir().unwrap();
    let lib = fake_library(dir.path(), b"a library");
    let out = dir.path().join("sim-b.fmu");
    let (code, stdout, stderr) = steertune(
        &[
            "export-fmu",
            "--preset",
            "paper-sim-b",
            "--effect",
            "column_friction:friction_torque=0.3",
            "--binary",
            &format!("linux64={}", lib.display()),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("binaries for: linux64") && stdout.contains("not for: win64, darwin64"), "{stdout}");
    let files = entries(&out);
    assert!(files.contains_key("binaries/linux64/steertune_paper_sim_b.so"));
    let xml = String::from_utf8(files["modelDescription.xml"].clone()).unwrap();
    assert!(xml.contains(r#"name="friction_torque""#) && xml.contains(r#"start="0.3"/>"#), "the effect is exported");

    // Bad invocations: one sentence each, exit code 1, nothing written.
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"{"format": "steertune-preset", "version": 1, "parameters": {"mass": -5}}"#).unwrap();
    let o = dir.path().join("x.fmu");
    type Case<'a> = (Vec<String>, Vec<(&'a str, &'a str)>, &'a str);
    let cases: Vec<Case> = vec![
        (vec!["--preset".into(), "paper-nominal".into(), "--set".into(), "assist_t_min=20".into()], vec![], "preset paper-nominal"),
        (vec!["--preset".into(), bad.display().to_string()], vec![], "parameter mass = -5 kg is outside"),
        (vec!["--binary".into(), "mars64=lib.so".into()], vec![], "unknown platform 'mars64'"),
        (vec!["--binary".into(), "linux64=/nonexistent/lib.so".into()], vec![], "/nonexistent/lib.so: cannot read the model library"),
        (
            vec![],
            vec![("STEERTUNE_FMU_LIBRARY", "/nonexistent/libsteertune_fmu.so")],
            "STEERTUNE_FMU_LIBRARY = /nonexistent/libsteertune_fmu.so is not a file",
        ),
    ];
    for (args, envs, needle) in cases {
        let mut a: Vec<&str> = vec!["export-fmu", "--out", o.to_str().unwrap()];
        a.extend(args.iter().map(String::as_str));
        let (code, _, stderr) = steertune(&a, &envs);
        assert_eq!(code, 1, "{a:?}: {stderr}");
        assert!(stderr.contains(needle), "{a:?}: {stderr}");
        assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
        assert!(!o.exists());
    }
    let (code, _, stderr) = steertune(&["export-fmu", "--out", "model.zip"], &[]);
    assert_eq!(code, 1);
    assert!(stderr.contains("an FMU file name ends in .fmu"), "{stderr}");
}

#[test]
fn export_command_writes_simulink_json_and_table() {
    let dir = tempfile::tempdir().unwrap();
    let (preset, _) = Preset::resolve("paper-x-car").unwrap();
    let run = |format: &str, file: &str| -> String {
        let out = dir.path().join(file);
        let (code, _, stderr) = steertune(&["export", "--format", format, "--preset", "paper-x-car", "--out", out.to_str().unwrap()], &[]);
        assert_eq!(code, 0, "{stderr}");
        std::fs::read_to_string(out).unwrap()
    };
    let m = run("simulink", "params.m");
    assert!(m.starts_with("% SteerTune parameters: preset paper-x-car"), "{m}");
    for d in PARAMS {
        let line = m.lines().find(|l| l.starts_with(&format!("{} = ", d.name))).unwrap_or_else(|| panic!("{} missing", d.name));
        let v: f64 = line[d.name.len() + 3..line.find(';').unwrap()].parse().unwrap();
        assert_eq!(v, preset.params[d.id], "{line}");
        assert!(line.contains(&format!("% {}", d.unit)), "{line}");
    }
    assert!(m.contains("% understeer gradient K ="), "derived quantities as comments");
    let j = run("json", "p.json");
    let (back, _) = Preset::parse(&j, "p.json").unwrap();
    assert_eq!(back.params, preset.params);
    let t = run("table", "t.csv");
    assert!(t.starts_with("parameter,symbol,value,unit,meaning\n"), "{t}");
    let (code, _, stderr) = steertune(&["export", "--format", "modelica", "--out", "x"], &[]);
    assert_eq!(code, 2, "{stderr}");
}
