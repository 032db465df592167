//! The CLI on files in a temp dir: exact subcommand names and JSON keys other tools depend on,
//! and one-sentence errors with a non-zero exit.

use std::path::Path;
use std::process::Command;

use serde_json::Value;

fn steertune(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_steertune")).args(args).output().expect("run steertune");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn json(s: &str) -> Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("not JSON ({e}): {s}"))
}

fn p(dir: &Path, f: &str) -> String {
    dir.join(f).display().to_string()
}

#[test]
fn simulate_replay_and_metrics_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let run = p(dir.path(), "run.csv");
    let (code, out, err) =
        steertune(&["simulate", "--preset", "paper-nominal", "--speed", "50", "--cone-distance", "35", "--out", &run, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    for k in [
        "steering_sensitivity_g_per_100deg",
        "torque_gradient_nm_per_g",
        "lat_acc_range_g",
        "mean_speed_kmh",
        "max_driver_torque_nm",
        "max_path_error_m",
    ] {
        assert!(v[k].is_number(), "missing {k}: {out}");
    }
    assert!((v["mean_speed_kmh"].as_f64().unwrap() - 50.0).abs() < 1e-6);
    assert!(v["max_path_error_m"].as_f64().unwrap() <= 0.6);

    // The written run is a canonical recording with the course columns.
    let text = std::fs::read_to_string(&run).unwrap();
    assert!(text.starts_with("# steertune-recording: 1"));
    let header = text.lines().find(|l| !l.starts_with('#')).unwrap();
    for c in ["time_s", "x_m", "y_m", "y_desired_m", "wheel_angle_deg"] {
        assert!(header.split(',').any(|h| h == c), "column {c} missing in {header}");
    }

    // metrics on the written file reproduces the simulation's metrics (same window, same filter).
    let (code, out, err) = steertune(&["metrics", &run, "--json"]);
    assert_eq!(code, 0, "{err}");
    let m = json(&out);
    let m0 = &m[0];
    assert_eq!(m0["file"].as_str().unwrap(), run);
    for k in ["sensitivity_correlation", "torque_correlation", "mean_speed_kmh"] {
        assert!(m0[k].is_number(), "{k}");
    }
    let rel = |k: &str| (m0[k].as_f64().unwrap() / v[k].as_f64().unwrap() - 1.0).abs();
    assert!(rel("steering_sensitivity_g_per_100deg") < 1e-3, "{out}");
    assert!(rel("torque_gradient_nm_per_g") < 1e-3, "{out}");

    // Replay of the simulated run with the same car reproduces its lateral acceleration.
    let sim = p(dir.path(), "sim.csv");
    let (code, _, err) = steertune(&["replay", "--preset", "paper-nominal", &run, "--out", &sim]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&sim).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), "time_s,lat_acc_g,steer_torque_nm,wheel_angle_deg,yaw_rate_dps");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let peak = rows.iter().map(|r| r[1].abs()).fold(0.0, f64::max);
    assert!(peak > 0.25 && peak < 0.45, "replayed peak lateral acceleration {peak} g");
    // The model's yaw rate: at 50 km/h, ay ≈ v r (the vy' share is small), so the peaks agree.
    let peak_r = rows.iter().map(|r| r[4].abs()).fold(0.0, f64::max).to_radians();
    let ratio = peak * 9.81 / (50.0 / 3.6 * peak_r);
    assert!((ratio - 1.0).abs() < 0.25, "peak ay / (v peak r) = {ratio}");
}

#[test]
fn effects_and_overrides_change_the_result() {
    let base = json(&steertune(&["simulate", "--speed", "30", "--cone-distance", "35", "--json"]).1);
    let (code, out, err) = steertune(&["simulate", "--speed", "30", "--cone-distance", "35", "--json", "--set", "pinion_radius=0.0121"]);
    assert_eq!(code, 0, "{err}");
    let faster = json(&out);
    let ratio = faster["steering_sensitivity_g_per_100deg"].as_f64().unwrap() / base["steering_sensitivity_g_per_100deg"].as_f64().unwrap();
    assert!((ratio - 1.1).abs() < 0.02, "Rs +10 % should raise sensitivity ~10 %: {ratio}");
    let (code, out, err) =
        steertune(&["simulate", "--speed", "30", "--cone-distance", "35", "--json", "--effect", "column_friction:friction_torque=0.5"]);
    assert_eq!(code, 0, "{err}");
    let fr = json(&out);
    assert!(fr["hysteresis_width_nm"].as_f64().unwrap() > base["hysteresis_width_nm"].as_f64().unwrap() + 0.5);
}

#[test]
fn errors_are_one_sentence_and_exit_non_zero() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "simulate".into(),
                "--preset".into(),
                "no-such".into(),
                "--speed".into(),
                "50".into(),
                "--cone-distance".into(),
                "35".into(),
            ],
            "no preset named 'no-such'",
        ),
        (
            vec![
                "simulate".into(),
                "--speed".into(),
                "50".into(),
                "--cone-distance".into(),
                "35".into(),
                "--effect".into(),
                "warp_drive=1".into(),
            ],
            "unknown effect 'warp_drive'",
        ),
        (
            vec!["simulate".into(), "--speed".into(), "50".into(), "--cone-distance".into(), "35".into(), "--set".into(), "mass=-3".into()],
            "mass",
        ),
        (vec!["metrics".into(), p(dir.path(), "missing.csv")], "missing.csv"),
    ];
    for (args, needle) in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = steertune(&a);
        assert_ne!(code, 0, "{a:?}");
        assert!(err.contains(needle), "{a:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{a:?}: more than one line: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // A preset with an unknown parameter and one with a negative mass.
    let bad = p(dir.path(), "bad.json");
    std::fs::write(&bad, r#"{"format":"steertune-preset","version":1,"name":"x","parameters":{"mass":1300,"flux":2}}"#).unwrap();
    let (code, _, err) = steertune(&["simulate", "--preset", &bad, "--speed", "50", "--cone-distance", "35"]);
    assert_ne!(code, 0);
    assert!(err.contains("bad.json") && err.contains("unknown parameter 'flux'"), "{err}");
    std::fs::write(&bad, r#"{"format":"steertune-preset","version":1,"name":"x","parameters":{"mass":-1300}}"#).unwrap();
    let (code, _, err) = steertune(&["simulate", "--preset", &bad, "--speed", "50", "--cone-distance", "35"]);
    assert_ne!(code, 0);
    assert!(err.contains("bad.json") && err.contains("mass = -1300"), "{err}");
}

#[test]
fn sensitivity_json_has_the_documented_shape() {
    let (code, out, err) = steertune(&["sensitivity", "--preset", "paper-sim-b", "--cone-distance", "35", "--speeds", "20,50", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["nominal"].as_array().unwrap().len(), 2);
    for k in [
        "speed_kmh",
        "cone_distance_m",
        "steering_sensitivity_g_per_100deg",
        "torque_gradient_nm_per_g",
        "lat_acc_range_g",
        "max_driver_torque_nm",
    ] {
        assert!(!v["nominal"][0][k].is_null(), "nominal.{k}");
    }
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 12 * 6 * 2);
    for k in ["parameter", "change_pct", "speed_kmh", "cone_distance_m", "steering_sensitivity", "torque_gradient", "lat_acc_range"] {
        assert!(!rows[0][k].is_null(), "rows.{k}");
    }
    assert!(v["elapsed_s"].as_f64().unwrap() > 0.0);
    // From Sim B (Rs = 0.010), Rs +10 % still moves sensitivity ~ +10 %.
    let r = rows.iter().find(|r| r["parameter"] == "pinion_radius" && r["change_pct"] == 10.0 && r["speed_kmh"] == 50.0).unwrap();
    assert!((r["steering_sensitivity"].as_f64().unwrap() - 0.10).abs() < 0.02);
}

#[test]
fn preset_save_and_reload_is_lossless() {
    use steertune::preset::Preset;
    let dir = tempfile::tempdir().unwrap();
    let (mut pr, _) = Preset::resolve("paper-sim-b").unwrap();
    pr.params[steertune::model::P::FrictionTorque] = 0.3;
    let f = dir.path().join("b.json");
    pr.save(&f).unwrap();
    let (back, warnings) = Preset::load(&f).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(back.params, pr.params);
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.contains("\"column_friction\""));
    // Missing parameters take nominal values and are listed.
    std::fs::write(&f, r#"{"format":"steertune-preset","version":1,"name":"m","parameters":{"mass":1400}}"#).unwrap();
    let (m, w) = Preset::load(&f).unwrap();
    assert_eq!(m.params[steertune::model::P::Mass], 1400.0);
    assert!(w.len() == 1 && w[0].contains("yaw_inertia"), "{w:?}");
}
