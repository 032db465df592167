//! CSVs that map themselves: a logger export of 19 columns whose names carry quantity, unit and
//! sign, generated from a closed-loop lane change so every value is known; the same file with its
//! lateral acceleration inverted; dialects (semicolons with decimal commas, units in a second row).

use steertune::analysis::evaluate::evaluate_course;
use steertune::data::import::{import_bytes, ImportOptions, InputKind};
use steertune::data::plausibility::{Fix, Kind};
use steertune::data::Recording;
use steertune::model::Params;
use steertune::sim::{Course, SimConfig};

fn lane_change() -> Recording {
    let (_, run) = evaluate_course(&Params::nominal(), &Course::paper(35.0), 50.0, &SimConfig::default()).unwrap();
    run.to_recording("test")
}

/// Columns in an order where the first wheel speed comes before the steering angle (a mapping by
/// column order would take it for the angle).
const HEADER: [&str; 19] = [
    "time_s",
    "gps_lat_deg",
    "gps_lon_deg",
    "wheel_speed_fl_kph",
    "wheel_speed_fr_kph",
    "wheel_speed_rl_kph",
    "wheel_speed_rr_kph",
    "steer_rate_dps",
    "lat_accel_mps2_left_pos",
    "long_accel_mps2",
    "steer_angle_deg",
    "yaw_rate_deg_s",
    "Speed (MPH)",
    "brake_pressure_bar",
    "throttle_pct",
    "gear",
    "engine_rpm",
    "steer_torque_nm",
    "roll_rate_dps",
];

fn export(rec: &Recording, sep: char, ay_sign: f64, header: &[&str]) -> String {
    let mut s = header.join(&sep.to_string());
    s.push('\n');
    let yaw = rec.yaw_rate_radps.as_ref().unwrap();
    let torque = rec.steer_torque_nm.as_ref().unwrap();
    for i in 0..rec.len() {
        let v_kph = rec.speed_mps[i] * 3.6;
        let rate = if i > 0 {
            (rec.steer_angle_rad[i] - rec.steer_angle_rad[i - 1]).to_degrees() / (rec.time_s[i] - rec.time_s[i - 1])
        } else {
            0.0
        };
        let row = [
            rec.time_s[i],
            52.0 + 1e-6 * i as f64,
            4.37,
            v_kph * 1.002,
            v_kph * 0.998,
            v_kph * 1.001,
            v_kph * 0.999,
            rate,
            ay_sign * rec.lat_acc_mps2.as_ref().unwrap()[i],
            0.01,
            rec.steer_angle_rad[i].to_degrees(),
            yaw[i].to_degrees(),
            rec.speed_mps[i] / 0.44704,
            0.0,
            12.0,
            3.0,
            1800.0 + i as f64 % 7.0,
            torque[i],
            0.1 * yaw[i].to_degrees(),
        ];
        let cells: Vec<String> = row.iter().map(|v| if sep == ';' { format!("{v}").replace('.', ",") } else { format!("{v}") }).collect();
        s.push_str(&cells.join(&sep.to_string()));
        s.push('\n');
    }
    s
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
}

#[test]
fn names_with_units_and_sign_hints_map_themselves() {
    let rec = lane_change();
    let text = export(&rec, ',', 1.0, &HEADER);
    let imp = import_bytes(text.as_bytes(), "logger.csv", &ImportOptions::default()).unwrap();
    assert_eq!(imp.kind, InputKind::Csv);
    let m = &imp.mapping.channels;
    assert_eq!(m["steer_angle_deg"].source, "steer_angle_deg");
    assert_eq!(m["lat_acc_g"].source, "lat_accel_mps2_left_pos");
    assert_eq!(m["lat_acc_g"].unit, "m/s^2");
    assert!(!m["lat_acc_g"].inverted);
    assert_eq!(m["speed_kmh"].source, "\"Speed (MPH)\"");
    assert_eq!(m["speed_kmh"].unit, "mph");
    assert_eq!(m["yaw_rate_dps"].source, "yaw_rate_deg_s");
    assert_eq!(m["steer_torque_nm"].source, "steer_torque_nm");
    for (k, v) in m {
        assert!(v.confidence >= 0.6, "{k}: {v:?}");
    }
    let r = &imp.recording;
    assert!(close(&r.steer_angle_rad, &rec.steer_angle_rad, 1e-12));
    assert!(close(r.lat_acc_mps2.as_ref().unwrap(), rec.lat_acc_mps2.as_ref().unwrap(), 1e-12));
    assert!(close(&r.speed_mps, &rec.speed_mps, 1e-12));
    assert!(imp.warnings.iter().all(|w| w.kind != Kind::Sign && w.kind != Kind::Unit), "{:?}", imp.warnings);
}

#[test]
fn a_right_positive_hint_inverts_and_an_unhinted_inverted_column_gets_the_sign_warning() {
    let rec = lane_change();
    let mut header = HEADER;
    header[8] = "lat_accel_mps2_right_pos";
    let imp = import_bytes(export(&rec, ',', -1.0, &header).as_bytes(), "right.csv", &ImportOptions::default()).unwrap();
    assert!(imp.mapping.channels["lat_acc_g"].inverted);
    assert!(close(imp.recording.lat_acc_mps2.as_ref().unwrap(), rec.lat_acc_mps2.as_ref().unwrap(), 1e-12));
    assert!(imp.warnings.iter().all(|w| w.kind != Kind::Sign), "{:?}", imp.warnings);

    header[8] = "lat_accel_mps2";
    let imp = import_bytes(export(&rec, ',', -1.0, &header).as_bytes(), "inverted.csv", &ImportOptions::default()).unwrap();
    let sign: Vec<_> = imp.warnings.iter().filter(|w| w.kind == Kind::Sign).collect();
    assert_eq!(sign.len(), 1, "{:?}", imp.warnings);
    assert!(sign[0].message.contains("lateral acceleration correlates -"), "{}", sign[0].message);
    assert_eq!(sign[0].fix, Some(Fix::Invert("lat_acc".into())));
}

#[test]
#[allow(clippy::needless_range_loop)] // one row of several channels per index
fn semicolons_decimal_commas_and_a_units_row() {
    let rec = lane_change();
    let header = ["Time", "Vehicle Speed", "Steering Wheel Angle", "Lateral Acceleration", "Yaw Rate", "Steering Torque", "Wheel Speed FL"];
    let mut s = header.join(";") + "\ns;km/h;rad;g;deg/s;Nm;km/h\n";
    let yaw = rec.yaw_rate_radps.as_ref().unwrap();
    for i in 0..rec.len() {
        let row = [
            rec.time_s[i],
            rec.speed_mps[i] * 3.6,
            rec.steer_angle_rad[i],
            rec.lat_acc_mps2.as_ref().unwrap()[i] / 9.81,
            yaw[i].to_degrees(),
            0.0,
            rec.speed_mps[i] * 3.6,
        ];
        s.push_str(&row.iter().map(|v| format!("{v}").replace('.', ",")).collect::<Vec<_>>().join(";"));
        s.push('\n');
    }
    let imp = import_bytes(s.as_bytes(), "eu.csv", &ImportOptions::default()).unwrap();
    let m = &imp.mapping.channels;
    assert_eq!(m["steer_angle_deg"].unit, "rad");
    assert_eq!(m["speed_kmh"].source, "\"Vehicle Speed\"");
    assert_eq!(m["lat_acc_g"].unit, "g");
    assert!(close(imp.recording.lat_acc_mps2.as_ref().unwrap(), rec.lat_acc_mps2.as_ref().unwrap(), 1e-9));
    assert!(close(&imp.recording.steer_angle_rad, &rec.steer_angle_rad, 1e-12));
}

#[test]
fn a_mapping_saved_as_json_reproduces_the_import() {
    let rec = lane_change();
    let text = export(&rec, ',', 1.0, &HEADER);
    let first = import_bytes(text.as_bytes(), "logger.csv", &ImportOptions::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mapping.json");
    std::fs::write(&path, serde_json::to_string(&first.mapping).unwrap()).unwrap();
    let saved = steertune::data::signal_map::SignalMapping::load(&path).unwrap();
    let again = import_bytes(text.as_bytes(), "logger.csv", &ImportOptions { mapping: Some(saved), ..ImportOptions::default() }).unwrap();
    assert_eq!(again.recording.lat_acc_mps2, first.recording.lat_acc_mps2);
    assert_eq!(again.mapping.channels.keys().collect::<Vec<_>>(), first.mapping.channels.keys().collect::<Vec<_>>());
}

/// The window's way in (`data::open`) decides as the library's proposal does: a logger CSV it is
/// sure of loads with a note saying how sure; the same file with an unhinted inverted ay loads with
/// the sign flipped by physics and a note saying why; a remembered mapping for its layout loads it without asking;
/// a raw CAN log without its signals chosen comes back as the signal question.
#[test]
fn opening_a_file_loads_what_the_library_is_sure_of_and_asks_about_the_rest() {
    use steertune::data::open::{open, Opened};
    let rec = lane_change();
    let dir = tempfile::tempdir().unwrap();
    let sure = dir.path().join("logger.csv");
    let text = export(&rec, ',', 1.0, &HEADER);
    let none = |_: &str| None;
    match open(text.as_bytes(), &sure, None, &none).unwrap() {
        Opened::Recording { report, mapped: Some(m) } => {
            assert!(!m.remembered);
            assert!(report.warnings.iter().any(|w| w.contains("columns chosen from their names and units")), "{:?}", report.warnings);
            assert!(close(&report.recording.steer_angle_rad, &rec.steer_angle_rad, 1e-12));
        }
        other => panic!("a sure CSV loads: {other:?}"),
    }
    let mut header = HEADER;
    header[8] = "lat_accel_mps2";
    let inverted = export(&rec, ',', -1.0, &header);
    // A sign the physics is sure of is flipped with a note, as on the command line (issue 30).
    let key = match open(inverted.as_bytes(), &dir.path().join("inverted.csv"), None, &none).unwrap() {
        Opened::Recording { report, mapped: Some(m) } => {
            assert!(
                report.warnings.iter().any(|w| w.contains("lateral acceleration correlates -") && w.contains("flipped")),
                "{:?}",
                report.warnings
            );
            assert!(close(report.recording.lat_acc_mps2.as_ref().unwrap(), rec.lat_acc_mps2.as_ref().unwrap(), 1e-9));
            m.layout_key
        }
        other => panic!("a sure inversion is flipped: {other:?}"),
    };
    let guess = import_bytes(inverted.as_bytes(), "inverted.csv", &ImportOptions::default()).unwrap().mapping;
    let remembered = |k: &str| (k == key).then(|| guess.clone());
    match open(inverted.as_bytes(), &dir.path().join("inverted.csv"), None, &remembered).unwrap() {
        Opened::Recording { mapped: Some(m), .. } => assert!(m.remembered && m.layout_key == key),
        other => panic!("a remembered mapping loads: {other:?}"),
    }
    let can = b"(1600000000.000000) can0 123#0011223344556677\n(1600000000.010000) can0 123#0011223344556677\n";
    match open(can, &dir.path().join("drive.log"), None, &none).unwrap() {
        Opened::NeedsSignals(q) => {
            assert!(q.dbc.is_none());
            assert!(q.preview.as_ref().is_err_and(|e| e.contains("DBC")), "{:?}", q.preview.as_ref().err());
        }
        other => panic!("a CAN log asks for its signals: {other:?}"),
    }
}

/// A file that says it is canonical and does not parse is an error naming its line and column,
/// through both ways in, not a logger export with unmapped channels.
#[test]
fn a_broken_canonical_file_is_its_parse_error_in_the_cli_and_the_window() {
    let text = "# steertune-recording: 1\n# car: test car\ntime_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g\n0,50,1,0.5,0.01\n0.01,50,abc,0.5,0.01\n";
    let e = import_bytes(text.as_bytes(), "bad.csv", &ImportOptions::default()).unwrap_err().to_string();
    assert!(e.contains("bad.csv") && e.contains("line 5") && e.contains("\"abc\" is not a number"), "{e}");
    let e = steertune::data::open::open(text.as_bytes(), std::path::Path::new("bad.csv"), None, &|_| None).unwrap_err().to_string();
    assert!(e.contains("line 5") && e.contains("steer_angle_deg"), "{e}");
}

/// One reader for a logger CSV, whoever asks: a file whose time column is not named as one (a
/// logger's `Stamp`, in ms by its units row) is refused by the proposal with the reason, the
/// window's question says why, and the column the user then names, `--map time_s=Stamp` on the
/// command line or the dialog's time row, reads the same recording: the lane change's own times,
/// angle and lateral acceleration. A blank cell in the angle column is a gap the recording
/// interpolates across, with a note, in both.
#[test]
fn the_command_line_and_the_window_read_a_csv_through_the_same_mapping() {
    use steertune::data::open::{open, read_mapped_csv, Opened};
    use steertune::data::signal_map::{MappedChannel, SignalMapping};
    let rec = lane_change();
    let mut header = HEADER;
    header[0] = "Stamp";
    let mut text = export(&rec, ',', 1.0, &header);
    // A units row: the stamp is in ms. Times are rewritten in ms below.
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let units: Vec<&str> = header.iter().enumerate().map(|(i, _)| if i == 0 { "ms" } else { "" }).collect();
    lines.insert(1, units.join(","));
    for (k, line) in lines.iter_mut().skip(2).enumerate() {
        let (_, rest) = line.split_once(',').unwrap();
        *line = format!("{},{rest}", rec.time_s[k] * 1000.0);
    }
    // One blank angle cell (column 11) in the middle of the run.
    let mid = 2 + rec.len() / 2;
    let mut cells: Vec<&str> = lines[mid].split(',').collect();
    cells[10] = "";
    lines[mid] = cells.join(",");
    text = lines.join("\n") + "\n";

    let e = import_bytes(text.as_bytes(), "stamp.csv", &ImportOptions::default()).unwrap_err().to_string();
    assert!(e.contains("stamp.csv") && e.contains("no time column"), "{e}");
    let question = match open(text.as_bytes(), std::path::Path::new("stamp.csv"), None, &|_| None).unwrap() {
        Opened::NeedsMapping(q) => q,
        other => panic!("a file without a time column is asked about: {other:?}"),
    };
    assert!(question.reason.as_deref().is_some_and(|r| r.contains("no time column")), "{:?}", question.reason);

    let cli = import_bytes(
        text.as_bytes(),
        "stamp.csv",
        &ImportOptions { maps: vec![ImportOptions::parse_map("time_s=Stamp").unwrap()], ..ImportOptions::default() },
    )
    .unwrap();
    let mut chosen = SignalMapping::default();
    let pick =
        |s: &str, u: &str| MappedChannel { source: s.into(), unit: u.into(), inverted: false, confidence: 1.0, reason: String::new() };
    chosen.channels.insert("time_s".into(), pick("Stamp", ""));
    chosen.channels.insert("speed_kmh".into(), pick("Speed (MPH)", "mph"));
    chosen.channels.insert("steer_angle_deg".into(), pick("steer_angle_deg", ""));
    chosen.channels.insert("lat_acc_mps2".into(), pick("lat_accel_mps2_left_pos", ""));
    chosen.channels.insert("yaw_rate_dps".into(), pick("yaw_rate_deg_s", ""));
    chosen.channels.insert("steer_torque_nm".into(), pick("steer_torque_nm", ""));
    let window = read_mapped_csv(text.as_bytes(), "stamp.csv", &chosen).unwrap();
    for r in [&cli.recording, &window.recording] {
        assert!(close(&r.time_s, &rec.time_s, 1e-9), "times in ms by the units row");
        assert!(close(&r.steer_angle_rad, &rec.steer_angle_rad, 1e-3), "the angle, its gap interpolated");
        assert!(close(r.lat_acc_mps2.as_ref().unwrap(), rec.lat_acc_mps2.as_ref().unwrap(), 1e-9));
        assert!(close(&r.speed_mps, &rec.speed_mps, 1e-9));
    }
    for notes in [&cli.notes, &window.warnings] {
        assert!(notes.iter().any(|n| n.contains("signal steer_angle_deg has 1 gap")), "{notes:?}");
    }
    // The unmapped columns that are complete stay with the recording, as extras.
    assert!(window.recording.extra.iter().any(|(n, _)| n == "wheel_speed_fl_kph"), "{:?}", window.recording.extra.len());
}
