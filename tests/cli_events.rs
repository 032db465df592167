//! `steertune events` and `--events` from the command line: the JSON the issue specifies, the
//! written event runs, per-event metrics, and one-sentence errors.

use std::process::Command;

use serde_json::Value;

fn steertune(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_steertune")).args(args).output().expect("run steertune");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn events_json_out_dir_and_metrics_with_events() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display().to_string();
    let (code, _, err) = steertune(&["synth", "--drive", "--out", &d]);
    assert_eq!(code, 0, "{err}");
    let drive = dir.path().join("drive.csv").display().to_string();
    let out = dir.path().join("events").display().to_string();

    let (code, text, err) = steertune(&["events", &drive, "--json", "--out", &out]);
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&text).unwrap();
    let events = v["events"].as_array().unwrap();
    assert_eq!(events.len(), 9);
    for e in events {
        for key in [
            "file",
            "index",
            "kind",
            "start_s",
            "end_s",
            "mean_speed_kmh",
            "speed_variation_pct",
            "peak_lat_acc_g",
            "valid",
            "invalid_reason",
            "metrics",
        ] {
            assert!(e.get(key).is_some(), "{key} missing in {e}");
        }
        if e["valid"].as_bool().unwrap() {
            assert!(e["invalid_reason"].is_null());
            for key in ["steering_sensitivity_g_per_100deg", "torque_gradient_nm_per_g", "lat_acc_range_g"] {
                assert!(e["metrics"][key].as_f64().is_some(), "{key} in {e}");
            }
        } else {
            assert!(e["metrics"].is_null());
            assert!(e["invalid_reason"].as_str().unwrap().contains("below the 10 km/h floor"), "{e}");
        }
    }
    assert!(v["offsets"][&drive]["driving_straight"]["angle_deg"].as_f64().is_some(), "{}", v["offsets"]);
    // Each valid event written as a canonical recording whose metrics are the event's.
    let written: Vec<String> = v["written"].as_array().unwrap().iter().map(|w| w.as_str().unwrap().to_string()).collect();
    assert_eq!(written.len(), 8);
    let (code, text, err) = steertune(&["metrics", "--json", &written[2]]);
    assert_eq!(code, 0, "{err}");
    let m: Value = serde_json::from_str(&text).unwrap();
    let ss = m[0]["steering_sensitivity_g_per_100deg"].as_f64().unwrap();
    let want = events[2]["metrics"]["steering_sensitivity_g_per_100deg"].as_f64().unwrap();
    assert!((ss - want).abs() < 1e-6 * want.abs(), "{ss} vs {want}");

    // metrics --events: one row per valid event, and the note on what was left out.
    let (code, text, err) = steertune(&["metrics", "--json", "--events", &drive]);
    assert_eq!(code, 0, "{err}");
    let rows: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(rows.as_array().unwrap().len(), 8);
    assert!(err.contains("8 of 9 manoeuvre(s) valid"), "{err}");

    // Thresholds are named in errors.
    let (code, _, err) = steertune(&["events", &drive, "--threshold", "no_such=1"]);
    assert_eq!(code, 1);
    assert!(err.contains("unknown event threshold 'no_such'"), "{err}");
    // Refused where clap parses it (a usage error, exit 2), with the range and unit.
    let (code, _, err) = steertune(&["events", &drive, "--min-speed=-3"]);
    assert_eq!(code, 2);
    assert!(err.contains("km/h"), "{err}");
    assert!(err.contains("--min-speed"), "{err}");
}

#[test]
fn report_and_plot_take_the_valid_events_as_runs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().display().to_string();
    let (code, _, err) = steertune(&["synth", "--drive", "--out", &d]);
    assert_eq!(code, 0, "{err}");
    let drive = dir.path().join("drive.csv").display().to_string();
    let html = dir.path().join("r.html").display().to_string();
    // The whole drive is one recording; with --events it is its 8 valid manoeuvres.
    let (code, text, err) = steertune(&["report", "--preset", "paper-nominal", &drive, "--out", &html]);
    assert_eq!(code, 0, "{err}");
    assert!(text.contains(": 1 recording(s)"), "{text}");
    let (code, text, err) = steertune(&["report", "--preset", "paper-nominal", "--events", &drive, "--out", &html]);
    assert_eq!(code, 0, "{err}");
    assert!(text.contains(": 8 recording(s)"), "{text}");
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("8 of 9 manoeuvre(s) valid"), "the selection's note is in the report");
    // plot: the metrics-vs-speed CSV has one measured point per valid event (4 at b = 35 m and 4 at
    // 55 m: the drive's eight lane changes), where the whole drive gave none.
    let csv = dir.path().join("m.csv").display().to_string();
    let points = |args: &[&str]| {
        let mut a = vec!["plot", "--view", "metrics-vs-speed", "--preset", "paper-nominal"];
        a.extend_from_slice(args);
        a.extend_from_slice(&[&drive, "--out", &csv]);
        let (code, _, err) = steertune(&a);
        assert_eq!(code, 0, "{err}");
        let text = std::fs::read_to_string(&csv).unwrap();
        // First panel: rows until the next "# " heading; a measured point fills the first column pair.
        let panel: Vec<&str> = text.lines().skip(2).take_while(|l| !l.starts_with('#')).collect();
        panel.iter().filter(|l| l.split(',').nth(1).is_some_and(|c| !c.trim().is_empty())).count()
    };
    let (with_events, whole) = (points(&["--events"]), points(&[]));
    assert!(with_events >= 4 && with_events > whole, "{with_events} measured points with --events, {whole} without");
    // A time range outside the drive leaves nothing, and says so.
    let (code, _, err) = steertune(&["report", "--preset", "paper-nominal", "--time-range", "1e6,2e6", &drive, "--out", &html]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("drive.csv") && err.contains("time range") && err.contains("holds no samples"), "{err}");
}
