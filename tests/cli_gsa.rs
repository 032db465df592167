//! `steertune gsa` end to end: the JSON keys of the issue, two shards merged by `--merge` giving
//! the single run's indices exactly, the CSV table, and one-sentence refusals.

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

const STUDY: [&str; 10] =
    ["gsa", "--preset", "paper-nominal", "--params", "pinion_radius,assist_gain", "--samples", "8", "--speeds", "50", "--seed"];

#[test]
fn sobol_json_shards_and_merge() {
    let dir = tempfile::tempdir().unwrap();
    let table = p(dir.path(), "t.csv");
    let mut one = STUDY.to_vec();
    one.extend(["3", "--json", "--out", &table]);
    let (code, out, err) = steertune(&one);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("closed-loop runs (100 %)"), "progress on stderr: {err}");
    let v = json(&out);
    assert_eq!(v["method"], "sobol");
    assert_eq!(v["runs"], 8 * 4);
    assert!(v["elapsed_s"].as_f64().unwrap() > 0.0);
    assert_eq!(v["parameters"], serde_json::json!(["pinion_radius", "assist_gain"]));
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 4, "three metrics and the max driver torque at one case");
    for r in results {
        for k in ["metric", "speed_kmh", "cone_distance_m", "first_order", "total", "first_order_ci", "total_ci"] {
            assert!(!r[k].is_null(), "missing {k}: {r}");
        }
        assert_eq!(r["total_ci"]["pinion_radius"].as_array().unwrap().len(), 2);
    }
    let csv = std::fs::read_to_string(&table).unwrap();
    assert!(csv.starts_with("metric,speed_kmh,cone_distance_m,parameter,first_order,"));
    assert_eq!(csv.lines().count(), 1 + 4 * 2);

    let mut parts = Vec::new();
    for k in ["1/2", "2/2"] {
        let part = p(dir.path(), &format!("part{}.json", &k[..1]));
        let mut a = STUDY.to_vec();
        a.extend(["3", "--shard", k, "--out", &part]);
        let (code, _, err) = steertune(&a);
        assert_eq!(code, 0, "{err}");
        parts.push(part);
    }
    let (code, out, err) = steertune(&["gsa", "--merge", &parts[1], &parts[0], "--json"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(json(&out)["results"], v["results"], "merged shards give the single run's indices exactly");
    // One part alone is refused in one sentence.
    let (code, _, err) = steertune(&["gsa", "--merge", &parts[0]]);
    assert_eq!(code, 1);
    assert!(err.contains("shard 2/2 is missing"), "{err}");
}

#[test]
fn morris_json_and_refusals() {
    let (code, out, err) =
        steertune(&["gsa", "--method", "morris", "--params", "pinion_radius,mass", "--samples", "3", "--speeds", "50", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v = json(&out);
    assert_eq!(v["method"], "morris");
    assert_eq!(v["runs"], 3 * 3);
    assert!(v["results"][0]["mu_star"]["pinion_radius"].as_f64().unwrap() > 0.0);
    assert!(!v["results"][0]["sigma"]["mass"].is_null());
    for (args, want, exit) in [
        (vec!["gsa", "--method", "fast"], "--method fast: expected morris or sobol", 1),
        (vec!["gsa", "--params", "wheel_colour"], "unknown parameter 'wheel_colour'", 1),
        (vec!["gsa", "--shard", "5/4", "--out", "x.json"], "expected K/N", 1),
        (vec!["gsa", "--shard", "1/4"], "--shard needs --out", 1),
        // Numbers are checked where clap parses them: a usage error (exit 2), still one line.
        (vec!["gsa", "--range-pct", "140"], "'140' for '--range-pct <RANGE_PCT>': 140 % is outside the range (0, 100) %", 2),
    ] {
        let (code, _, err) = steertune(&args);
        assert_eq!(code, exit, "{args:?}");
        assert!(err.contains(want) && err.trim().lines().count() == 1, "{args:?}: {err}");
    }
}
