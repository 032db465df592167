//! `steertune synth`, `fit` and `diagnose` end to end on files in a temporary directory: the flags
//! and JSON keys of `fit` and `diagnose`, the text output, and one-sentence errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use steertune::preset::Preset;

fn steertune(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_steertune")).args(args).output().expect("run steertune")
}

fn ok_json(args: &[&str]) -> Value {
    let out = steertune(args);
    assert!(out.status.success(), "steertune {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("steertune {args:?}: not JSON ({e}): {}", String::from_utf8_lossy(&out.stdout)))
}

fn has_keys(v: &Value, keys: &[&str], what: &str) {
    for k in keys {
        assert!(v.get(k).is_some(), "{what} lacks \"{k}\": {v}");
    }
}

/// Four short synthetic runs with column friction hidden; returns the CSV paths.
fn synth_set(dir: &Path, effect: Option<&str>, seed: &str) -> Vec<PathBuf> {
    let out = dir.to_str().expect("utf-8 temp path");
    let mut args = vec![
        "synth",
        "--preset",
        "paper-nominal",
        "--speeds",
        "20,50",
        "--cone-distances",
        "35,55",
        "--seed",
        seed,
        "--start-x",
        "20",
        "--out",
        out,
        "--json",
    ];
    if let Some(e) = effect {
        args.extend(["--effect", e]);
    }
    let v = ok_json(&args);
    has_keys(&v, &["files", "truth", "hidden_effects"], "synth");
    let files: Vec<PathBuf> = v["files"].as_array().expect("files").iter().map(|f| PathBuf::from(f.as_str().expect("path"))).collect();
    assert_eq!(files.len(), 4);
    files
}

fn strs(files: &[PathBuf]) -> Vec<&str> {
    files.iter().map(|f| f.to_str().expect("utf-8")).collect()
}

#[test]
fn synth_fit_diagnose_on_a_hidden_friction() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let files = synth_set(tmp.path(), Some("column_friction:friction_torque=0.3"), "5");

    // synth: canonical files marked synthetic, and the truth beside them.
    let text = std::fs::read_to_string(&files[0]).expect("recording");
    assert!(text.starts_with("# steertune-recording: 1"));
    assert!(text.contains("# synthetic: true"));
    let truth: Value = serde_json::from_str(&std::fs::read_to_string(tmp.path().join("TRUTH.json")).expect("TRUTH.json")).expect("JSON");
    assert_eq!(truth["effects"]["column_friction"]["friction_torque"], 0.3);
    assert_eq!(truth["seed"], 5);
    assert_eq!(truth["preset"]["format"], "steertune-preset");
    has_keys(&truth, &["noise", "runs", "base_preset"], "TRUTH.json");

    // Same seed, same files.
    let again = tempfile::tempdir().expect("temp dir");
    let files2 = synth_set(again.path(), Some("column_friction:friction_torque=0.3"), "5");
    assert_eq!(std::fs::read(&files[1]).expect("a"), std::fs::read(&files2[1]).expect("b"));

    // fit with the effect: the JSON of the issue, the error falling, a preset written.
    let fitted = tmp.path().join("fitted.json");
    let mut args = vec!["fit", "--preset", "paper-nominal"];
    args.extend(strs(&files));
    // Started far from the truth (0.05 against 0.3 Nm).
    args.extend(["--effect", "column_friction:friction_torque=0.05", "--json", "--out", fitted.to_str().expect("utf-8")]);
    let v = ok_json(&args);
    has_keys(&v, &["parameters", "effects", "rms_before", "rms_after", "history", "confidence", "warnings"], "fit");
    for k in ["rms_before", "rms_after"] {
        has_keys(&v[k], &["lat_acc_g", "torque_nm"], k);
    }
    let h = v["history"].as_array().expect("history");
    assert!(h.len() >= 2);
    for item in h {
        has_keys(item, &["iteration", "rms_lat_acc_g", "rms_torque_nm"], "history item");
    }
    assert_eq!(h[0]["iteration"], 0);
    let before = v["rms_before"]["torque_nm"].as_f64().expect("number");
    let after = v["rms_after"]["torque_nm"].as_f64().expect("number");
    assert!(after < 0.3 * before, "torque RMS {before} -> {after}");
    let tc = v["effects"]["column_friction"]["friction_torque"].as_f64().expect("fitted friction");
    assert!((tc - 0.3).abs() < 0.06, "friction {tc}");
    assert!(v["parameters"].get("pinion_radius").is_some(), "default free set: {}", v["parameters"]);
    let ci = v["confidence"]["friction_torque"].as_array().expect("interval");
    assert!(ci[0].as_f64().expect("lo") < tc && tc < ci[1].as_f64().expect("hi"));
    let (p, _) = Preset::load(&fitted).expect("fitted preset loads");
    assert!((p.params[steertune::model::P::FrictionTorque] - tc).abs() < 1e-12);

    // diagnose from the preset alone: names the friction, with the keys.
    let mut args = vec!["diagnose", "--preset", "paper-nominal"];
    args.extend(strs(&files));
    args.push("--json");
    let d = ok_json(&args);
    has_keys(&d, &["baseline", "candidates", "verdict"], "diagnose");
    has_keys(&d["baseline"]["rms"], &["lat_acc_g", "torque_nm"], "baseline.rms");
    let cands = d["candidates"].as_array().expect("candidates");
    assert_eq!(cands.len(), steertune::model::EFFECTS.len());
    for c in cands {
        has_keys(c, &["effect", "explained_fraction", "significant", "rms_after", "parameters", "evidence"], "candidate");
    }
    let fr: Vec<f64> = cands.iter().map(|c| c["explained_fraction"].as_f64().expect("fraction")).collect();
    assert!(fr.windows(2).all(|w| w[0] >= w[1]), "not sorted best first: {fr:?}");
    assert_eq!(d["verdict"], "column_friction");
    assert_eq!(cands[0]["effect"], "column_friction");
    // The floor, and where the base model misses most: a friction the model lacks shows in the torque.
    has_keys(&d["measurement_floor"], &["lat_acc_g", "torque_nm"], "measurement_floor");
    let floor = d["measurement_floor"]["torque_nm"].as_f64().expect("floor");
    let base = d["baseline"]["rms"]["torque_nm"].as_f64().expect("baseline torque RMS");
    assert!(base > 3.0 * floor, "the base model's torque error {base} is well above the floor {floor}");
    let misfits = d["largest_misfits"].as_array().expect("misfits");
    let td: Vec<f64> = misfits.iter().filter(|m| m["channel"] == "torque").map(|m| m["value"].as_f64().expect("value").abs()).collect();
    assert!(!td.is_empty() && td.windows(2).all(|w| w[0] >= w[1]), "torque misfits, largest first: {td:?}");
    assert!(td[0] > 0.2, "a 0.3 Nm friction leaves torque misfits of that size: {td:?}");

    // The text output says it in words.
    let mut args = vec!["diagnose"];
    args.extend(strs(&files));
    let out = steertune(&args);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("verdict: column_friction"), "{text}");
    assert!(text.contains("friction above the torque sensor"), "{text}");
    assert!(text.contains("largest misfits of the base model"), "{text}");
}

#[test]
fn diagnose_on_a_control_set_says_it_looks_like_noise() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let files = synth_set(tmp.path(), None, "6");
    let mut args = vec!["diagnose", "--preset", "paper-nominal"];
    args.extend(strs(&files));
    let json_args: Vec<&str> = args.iter().copied().chain(["--json"]).collect();
    let d = ok_json(&json_args);
    assert!(d["verdict"].is_null(), "verdict {}", d["verdict"]);
    let out = steertune(&args);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("verdict: none") && text.contains("nothing in the library explains what is left; the residual looks like noise"),
        "{text}"
    );
}

#[test]
fn fit_two_step_and_text_output() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let files = synth_set(tmp.path(), None, "7");
    // An effect by name alone starts at its typical size and is fitted in its step (B: torque).
    let mut args = vec!["fit", "--two-step", "--free", "pinion_radius,yaw_inertia,assist_gain,steer_trail", "--effect", "wheel_inertia"];
    args.extend(strs(&files));
    let json_args: Vec<&str> = args.iter().copied().chain(["--json"]).collect();
    let v = ok_json(&json_args);
    let steps: Vec<&str> = v["history"].as_array().expect("history").iter().map(|h| h["step"].as_str().expect("step")).collect();
    assert!(steps.contains(&"A") && steps.contains(&"B"), "{steps:?}");
    assert_eq!(v["mode"], "two-step");
    assert!(
        v["effects"]["wheel_inertia"]["steering_wheel_inertia"].as_f64().expect("fitted inertia") < 0.02,
        "no inertia was hidden: {}",
        v["effects"]
    );
    let out = steertune(&args);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("pinion_radius") && text.contains("95 % interval"), "{text}");
}

#[test]
fn errors_are_one_sentence_naming_the_culprit() {
    let tmp = tempfile::tempdir().expect("temp dir");
    let bad = |args: &[&str], needle: &str| {
        let out = steertune(args);
        assert_eq!(out.status.code(), Some(1), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.starts_with("error: ") && err.contains(needle), "{args:?}: {err}");
    };
    let out = tmp.path().to_str().expect("utf-8");
    bad(&["synth", "--noise", "loud", "--out", out], "--noise loud");
    bad(&["synth", "--effect", "magic=1", "--out", out], "unknown effect 'magic'");
    // A value out of its range is refused where it is parsed (exit 2, like every command's).
    let out500 = steertune(&["synth", "--speeds", "500", "--out", out]);
    assert_eq!(out500.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out500.stderr);
    assert!(err.starts_with("error: ") && err.contains("500 km/h") && err.lines().count() == 1, "{err}");
    let missing = tmp.path().join("missing.csv");
    bad(&["fit", missing.to_str().expect("utf-8")], "missing.csv");
    let files = synth_set(tmp.path(), None, "8");
    let mut args = vec!["fit", "--free", "pinion_radius,warp_factor"];
    args.extend(strs(&files));
    bad(&args, "unknown parameter 'warp_factor'");
    let mut args = vec!["diagnose", "--effect", "unobtainium"];
    args.extend(strs(&files));
    bad(&args, "unknown effect");
}
