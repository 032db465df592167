//! The canonical reader's and writer's tests; `GOOD` and `assert_close` serve the importers' tests.

use super::*;
use crate::data::csv_text::{parse_number, split_fields, split_lines};
use crate::data::recording::Recording;
use crate::data::schema::FORMAT_KEY;

pub(crate) const GOOD: &str = "# steertune-recording: 1\n# car: Toyota Avensis\n# cone_offset_m: 3\n# cone_distance_m: 35\n\
# test_speed_kmh: 50\n# synthetic: false\ntime_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g\n\
0.00,49.8,0.4,0.03,0.002\n0.01,49.9,0.5,0.04,0.003\n0.02,50.0,0.6,0.05,0.004\n";

fn err(text: &str) -> String {
    parse_canonical(text.as_bytes(), "run.csv").unwrap_err().to_string()
}

fn assert_err(text: &str, want: &str) {
    let msg = err(text);
    assert_eq!(msg, want);
}

#[test]
fn reads_the_spec_example_in_si() {
    let r = parse_canonical(GOOD.as_bytes(), "run.csv").unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    let rec = r.recording;
    assert_eq!(rec.len(), 3);
    assert_eq!(rec.car(), Some("Toyota Avensis"));
    assert_eq!(rec.cone_offset_m(), Some(3.0));
    assert_eq!(rec.cone_distance_m(), Some(35.0));
    assert_eq!(rec.test_speed_kmh(), Some(50.0));
    assert!(!rec.synthetic());
    assert_eq!(rec.speed_mps[0], 49.8 / 3.6);
    assert_eq!(rec.steer_angle_rad[1], 0.5 * (std::f64::consts::PI / 180.0));
    assert_eq!(rec.lat_acc_mps2.as_ref().unwrap()[2], 0.004 * 9.81);
    assert_eq!(rec.steer_torque_nm.as_deref(), Some(&[0.03, 0.04, 0.05][..]));
    assert_eq!(rec.yaw_rate_radps, None);
    assert_eq!(rec.meta(FORMAT_KEY), None, "the format line is not metadata");
}

#[test]
fn keeps_unknown_metadata_extras_and_reads_alternate_units() {
    let text = "\u{feff}# steertune-recording: 1\r\n# driver: Ann\r\n# metric_window_start_s: 0.5\r\n\
# metric_window_end_s: 2\r\n# tyre: winter: studded\r\n\
time_s,speed_mps,steer_angle_rad,lat_acc_mps2,yaw_rate_radps,\"body roll, deg\"\r\n0,10,0.1,1,0.2,1.5\r\n1,11,0.2,2,0.3,2.5\r\n\r\n\r\n";
    let r = parse_canonical(text.as_bytes(), "run.csv").unwrap();
    let rec = &r.recording;
    let keys: Vec<&str> = rec.metadata.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(keys, ["driver", "metric_window_start_s", "metric_window_end_s", "tyre"]);
    assert_eq!(rec.meta("tyre"), Some("winter: studded"));
    assert_eq!(rec.metric_window(), Some((0.5, 2.0)));
    assert_eq!(rec.speed_mps, [10.0, 11.0]);
    assert_eq!(rec.yaw_rate_radps.as_deref(), Some(&[0.2, 0.3][..]));
    assert_eq!(rec.extra, [("body roll, deg".to_string(), vec![1.5, 2.5])]);
    assert_eq!(r.skipped_rows, 2);
    assert_eq!(r.warnings, ["skipped 2 blank rows (line 9, 10)"]);
}

#[test]
fn round_trip_is_exact_up_to_unit_conversion() {
    let mut rec = Recording::new("rt.csv");
    rec.set_meta("car", "Test car");
    rec.set_meta("empty", "");
    rec.set_meta("cone_offset_m", 3.5);
    rec.time_s = vec![0.0, 0.1, 0.30000000000000004, 1e-3 + 1.0];
    rec.speed_mps = vec![13.9, 14.0, -0.0, 1.0 / 3.0];
    rec.steer_angle_rad = vec![0.1, -0.2, 1e-9, std::f64::consts::PI];
    rec.lat_acc_mps2 = Some(vec![9.81, -4.2, 0.0, 1e-300]);
    rec.steer_torque_nm = Some(vec![1.0, 2.0, 3.0, 4.0]);
    rec.yaw_rate_radps = Some(vec![0.01, 0.02, -0.03, 0.04]);
    rec.extra = vec![("brake, \"bar\"".into(), vec![1.0, 2.0, 3.0, 5.5])];
    let text = recording_to_csv_string(&rec);
    assert!(text.starts_with("# steertune-recording: 1\n# car: Test car\n# empty:\n# cone_offset_m: 3.5\n"));
    assert!(text.contains("time_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g,yaw_rate_dps,\"brake, \"\"bar\"\"\"\n"));
    let back = parse_canonical(text.as_bytes(), "rt.csv").unwrap();
    assert!(back.warnings.is_empty());
    assert_close(&rec, &back.recording);
}

pub(crate) fn assert_close(a: &Recording, b: &Recording) {
    assert_eq!(a.metadata, b.metadata);
    assert_eq!(a.source, b.source);
    let (ca, cb): (Vec<_>, Vec<_>) = (a.channels().collect(), b.channels().collect());
    assert_eq!(ca.len(), cb.len());
    for ((na, va), (nb, vb)) in ca.iter().zip(&cb) {
        assert_eq!(na, nb);
        assert_eq!(va.len(), vb.len());
        for (x, y) in va.iter().zip(vb.iter()) {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(y.abs()), "{na}: {x} vs {y}");
        }
    }
}

#[test]
fn write_recording_is_atomic_and_validates() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.csv");
    let mut rec = parse_canonical(GOOD.as_bytes(), "run.csv").unwrap().recording;
    write_recording(&rec, &path).unwrap();
    let back = parse_canonical(&std::fs::read(&path).unwrap(), "run.csv").unwrap();
    assert_close(&rec, &back.recording);
    rec.speed_mps[0] = f64::MAX;
    let msg = write_recording(&rec, &path).unwrap_err().to_string();
    assert_eq!(msg, "run.csv: sample 1 of speed_mps is too large to store");
    rec.speed_mps[0] = f64::NAN;
    assert!(write_recording(&rec, &path).unwrap_err().to_string().contains("values must be finite"));
    let io = write_recording(&back.recording, &dir.path().join("missing/out.csv")).unwrap_err().to_string();
    assert!(io.contains("missing/out.csv: cannot write the file: "), "{io}");
}

#[test]
fn empty_file() {
    assert_err("", "run.csv: the file is empty");
    assert_err(" \n\r\n", "run.csv: the file is empty");
}

#[test]
fn header_only() {
    assert_err("# car: x\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n", "run.csv: header only, no data rows");
    assert_err("# car: x\n", "run.csv: no column header row after the metadata lines");
}

#[test]
fn missing_required_column() {
    assert_err(
        "# steertune-recording: 1\ntime_s,speed_kmh,lat_acc_g\n0,1,0\n1,1,0\n",
        "run.csv: line 2: no steering angle column: expected steer_angle_deg or steer_angle_rad",
    );
}

#[test]
fn unknown_unit() {
    assert_err(
        "time_s,speed_mph,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,0,0\n",
        "run.csv: line 1: no speed column: expected speed_kmh or speed_mps (found speed_mph: unknown unit 'mph')",
    );
    let msg = err("time_ms,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n");
    assert!(msg.contains("no time column: expected time_s (found time_ms: unknown unit 'ms')"), "{msg}");
    // An optional channel with an unknown unit is kept, with a warning.
    let r = parse_canonical(b"time_s,speed_kmh,steer_angle_deg,lat_acc_g,steer_torque_kgm\n0,1,0,0,1\n1,1,0,0,2\n", "run.csv").unwrap();
    assert_eq!(r.recording.extra[0].0, "steer_torque_kgm");
    assert!(r.warnings[0].contains("unknown unit 'kgm'"), "{:?}", r.warnings);
}

#[test]
fn text_in_a_number() {
    let mut text = String::from("time_s,speed_kmh,steer_angle_deg,lat_acc_g\n");
    for i in 0..15 {
        text.push_str(&format!("{i},50,0,0\n"));
    }
    text.push_str("15,50,abc,0\n");
    assert_err(&text, "run.csv: line 17, column 3 (steer_angle_deg): \"abc\" is not a number");
    assert_err(
        "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,50,,0\n",
        "run.csv: line 2, column 3 (steer_angle_deg): the cell is empty; every sample needs a number",
    );
}

#[test]
fn nan_and_inf() {
    assert_err(
        "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,NaN,0,0\n1,1,0,0\n",
        "run.csv: line 2, column 2 (speed_kmh): \"NaN\" is not a finite number",
    );
    assert_err(
        "time_s,speed_kmh,steer_angle_deg,lat_acc_g,x\n0,1,0,0,1\n1,1,0,0,-inf\n",
        "run.csv: line 3, column 5 (x): \"-inf\" is not a finite number",
    );
    assert_err(
        "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,1e309\n",
        "run.csv: line 2, column 4 (lat_acc_g): \"1e309\" is not a finite number",
    );
}

#[test]
fn time_not_increasing_and_duplicated() {
    assert_err(
        "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n2,1,0,0\n1,1,0,0\n",
        "run.csv: line 4: time 1 s is not after the previous sample (2 s); time must strictly increase",
    );
    let mut text = String::from("# a: b\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n");
    for t in ["1.2", "1.21", "1.22", "1.225", "1.229", "1.23", "1.23"] {
        text.push_str(&format!("{t},1,0,0\n"));
    }
    assert_err(&text, "run.csv: line 9: time 1.23 s is not after the previous sample (1.23 s); time must strictly increase");
}

#[test]
fn one_row() {
    assert_err("time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n\n", "run.csv: 1 data row; a recording needs at least 2");
}

#[test]
fn ragged_row() {
    assert_err(
        "# a: 1\n# b: 2\ntime_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g\n0,1,0,0,0\n1,1,0,0\n",
        "run.csv: line 5: 4 fields, header has 5",
    );
    assert_err("time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0,\n", "run.csv: line 2: 5 fields, header has 4");
}

#[test]
fn invalid_utf8_names_the_line() {
    let mut bytes = b"# car: x\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,".to_vec();
    bytes.extend_from_slice(b"\xff\xfe,0\n");
    let msg = parse_canonical(&bytes, "run.csv").unwrap_err().to_string();
    assert_eq!(msg, "run.csv: line 4: not valid UTF-8 text (byte 5 of the line); save the file as UTF-8");
    let msg = parse_canonical(b"# car: \xc3\n", "run.csv").unwrap_err().to_string();
    assert!(msg.starts_with("run.csv: line 1: not valid UTF-8"), "{msg}");
}

#[test]
fn bad_numeric_metadata_names_line_and_key() {
    assert_err(
        "# steertune-recording: 1\n# car: x\n# cone_offset_m: three\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,0,0\n",
        "run.csv: line 3: metadata cone_offset_m \"three\" is not a number",
    );
    assert_err(
        "# metric_window_start_s: 5\n# metric_window_end_s: 2\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,0,0\n",
        "run.csv: line 2: the metric window starts at 5 s but does not end after it (2 s)",
    );
    assert_err(
        "# steertune-recording: 2\ntime_s\n",
        "run.csv: line 1: unsupported steertune-recording version \"2\"; this build reads version 1",
    );
}

#[test]
fn header_problems() {
    assert_err(
        "time_s,speed_kmh,speed_mps,steer_angle_deg,lat_acc_g\n",
        "run.csv: line 1, column 3 (speed_mps): a second speed column (column 2 is speed_kmh); keep only one",
    );
    assert_err("time_s,x,steer_angle_deg,x,lat_acc_g\n", "run.csv: line 1, column 4 (x): repeats column 2");
    assert_err("time_s,,x\n", "run.csv: line 1: column 2 has no name");
    assert_err("time_s,\"speed_kmh\" x,steer_angle_deg\n", "run.csv: line 1: unexpected 'x' after the closing quote of field 2");
}

#[test]
fn tokenizer_handles_quotes_and_tabs() {
    assert_eq!(split_fields(" a , \"b,\"\"c\"\" \" ,", ',').unwrap(), ["a", "b,\"c\"", ""]);
    assert_eq!(split_fields("1\t 2\t", '\t').unwrap(), ["1", "2", ""]);
    assert!(split_fields("\"open", ',').is_err());
    assert_eq!(parse_number("1,5", true), Ok(1.5));
    assert_eq!(parse_number("1,5", false), Err(super::super::csv_text::NumberProblem::NotANumber));
    assert_eq!(parse_number(" inf", false), Err(super::super::csv_text::NumberProblem::NotFinite));
    assert_eq!(split_lines(b"a\r\nb\n\nc"), [&b"a"[..], b"b", b"", b"c"]);
}
