//! A recording whose time stamps span more samples than a uniform grid may hold (a stray stamp far
//! in the future) costs what its samples cost (issue 34): the stamp is a gap no grid spans, so
//! metrics and the replay input refuse in one sentence naming the file and the gap, and the event
//! finder reads the samples there are. Before, the empty grid was indexed and the command panicked,
//! and then a grid over the whole span was refused by its size.

use std::process::Command;

use steertune::analysis::events::{find_events, Thresholds};
use steertune::data::Recording;
use steertune::metrics;
use steertune::sim::ReplayInput;

/// Twenty samples 10 ms apart, then one stamp 3e7 s later: the median step is 10 ms, so the uniform
/// grid over the span would have 3e9 points, more than the 2^23 (8.4e6) limit.
fn stray_stamp() -> Recording {
    let mut r = Recording::new("stray.csv");
    let n = 21;
    r.time_s = (0..n).map(|i| if i + 1 < n { 0.01 * i as f64 } else { 3.0e7 }).collect();
    r.speed_mps = vec![10.0; n];
    r.steer_angle_rad = (0..n).map(|i| 0.01 * i as f64).collect();
    r.lat_acc_mps2 = Some((0..n).map(|i| 0.1 * i as f64).collect());
    r.steer_torque_nm = Some(vec![1.0; n]);
    r
}

fn says_why(e: &str) {
    assert!(e.contains("stray.csv"), "names the file: {e}");
    assert!(e.contains("gap of 29999999.8 s at 0.19 s"), "says where the gap is: {e}");
}

#[test]
fn metrics_and_replay_refuse_a_gap_and_events_read_the_samples() {
    let r = stray_stamp();
    says_why(&metrics::of_recording(&r).unwrap_err().to_string());
    says_why(&ReplayInput::from_recording(&r, 5.0).unwrap_err().to_string());
    let ev = find_events(&r, &Thresholds::default()).expect("the events of 21 samples");
    assert!(ev.duration_s < 1.0, "the time recorded, not the clock's span: {}", ev.duration_s);
}

#[test]
fn the_cli_says_so_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("stray.csv");
    steertune::data::write_recording(&stray_stamp(), &path).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_steertune")).arg("metrics").arg(&path).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains("gap of") && stderr.contains("stray.csv"), "{stderr}");
}
