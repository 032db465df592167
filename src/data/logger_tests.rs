//! Tests of the logger CSV path (layout sniffing, the reader, mapping a CSV, AiM exports), shared
//! with the property tests in `data/mod.rs`.

use super::csv_format::parse_canonical;
use super::import::{import_bytes, ImportOptions, Imported};
use super::layout::*;
use super::open::read_mapped_csv;
use super::read_recording;
use super::signal_map::{from_column_mapping_json, MappedChannel, SignalMapping};
use std::f64::consts::PI;

/// Shaped like a Race Studio 3 export: quoted cells, metadata block, blank
/// line, channel and units rows, blank line, samples.
pub(crate) const AIM: &str = "\"Format\",\"AiM CSV File\"\r
\"Session\",\"Lane change\"\r
\"Vehicle\",\"Toyota Avensis\"\r
\"Racer\",\"Test Driver\"\r
\"Championship\",\"\"\r
\"Comment\",\"ISO 3888-2, 50 km/h\"\r
\"Date\",\"Saturday, April 18, 2026\"\r
\"Time\",\"1:48 PM\"\r
\"Sample Rate\",\"20\"\r
\"Duration\",\"0.15\"\r
\"Segment\",\"Session\"\r
\"Beacon Markers\",\"0.15\"\r
\"Segment Times\",\"0:00.150\"\r
\r
\"Time\",\"GPS Speed\",\"GPS Nsat\",\"GPS LatAcc\",\"Steering Angle\",\"LateralAcc\",\"YawRate\",\"Lap Number\"\r
\"s\",\"km/h\",\"#\",\"g\",\"deg\",\"g\",\"deg/s\",\"\"\r
\r
\"0.000\",\"49.80\",\"12\",\"0.01\",\"0.4\",\"0.002\",\"0.1\",\"\"\r
\"0.050\",\"49.85\",\"12\",\"0.02\",\"1.5\",\"0.010\",\"0.6\",\"\"\r
\"0.100\",\"49.90\",\"11\",\"0.04\",\"3.0\",\"0.031\",\"1.4\",\"\"\r
\"0.150\",\"49.92\",\"11\",\"0.06\",\"4.1\",\"0.058\",\"2.3\",\"\"\r
";

const DEG: f64 = PI / 180.0;

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

fn import(text: &str, source: &str) -> Imported {
    import_bytes(text.as_bytes(), source, &ImportOptions::default()).unwrap()
}

fn entry(source: &str, unit: &str) -> MappedChannel {
    MappedChannel { source: source.into(), unit: unit.into(), inverted: false, confidence: 1.0, reason: String::new() }
}

#[test]
fn sniffs_the_aim_layout() {
    let l = sniff_layout(AIM.as_bytes(), "aim.csv").unwrap();
    assert_eq!(l.kind, LayoutKind::Aim);
    assert_eq!((l.header_line, l.units_line, l.first_data_line, l.delimiter), (15, Some(16), 18, b','));
    assert_eq!(l.columns[4], "Steering Angle");
    assert_eq!(l.units[4], "deg");
    assert_eq!(l.metadata[2], ("Vehicle".to_string(), "Toyota Avensis".to_string()));
    assert_eq!(l.key(), "time|gps speed|gps nsat|gps latacc|steering angle|lateralacc|yawrate|lap number");
}

#[test]
fn reads_an_aim_export() {
    let imp = import(AIM, "aim.csv");
    let rec = &imp.recording;
    assert_eq!(rec.time_s, [0.0, 0.05, 0.1, 0.15]);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(close(rec.speed_mps[0], 49.8 / 3.6));
    assert!(close(rec.steer_angle_rad[1], 1.5 * DEG));
    assert!(close(rec.lat_acc_mps2.as_ref().unwrap()[2], 0.031 * 9.81), "IMU LateralAcc preferred over GPS LatAcc");
    assert!(close(rec.yaw_rate_radps.as_ref().unwrap()[3], 2.3 * DEG));
    assert_eq!(rec.steer_torque_nm, None);
    let extra: Vec<&str> = rec.extra.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(extra, ["GPS Nsat", "GPS LatAcc"]);
    assert_eq!(rec.car(), Some("Toyota Avensis"));
    assert_eq!(rec.meta("aim_sample_rate"), Some("20"));
    assert_eq!(rec.meta("aim_comment"), Some("ISO 3888-2, 50 km/h"));
    assert_eq!(rec.meta("aim_championship"), Some(""));
    assert_eq!(rec.meta("aim_time"), Some("1:48 PM"));
    assert!(imp.notes.iter().any(|n| n.contains("Lap Number (column 8 has no numeric sample)")), "{:?}", imp.notes);
    // Survives a save and reload as a canonical file.
    let text = super::csv_format::recording_to_csv_string(rec);
    let back = parse_canonical(text.as_bytes(), "aim.csv").unwrap().recording;
    super::csv_format::tests::assert_close(rec, &back);
}

#[test]
fn reads_a_european_aim_export_without_blank_lines() {
    let text = "\"Format\";\"AIM CSV File\"\n\"Venue\";\"Test\"\n\"Vehicle\";\"\"\n\"Time\";\"10:03\"\n\
\"Time\";\"Speed\";\"SteerAngle\";\"Acc Lat\";\"Steer Torque\"\n\"sec\";\"mph\";\"rad\";\"m/s^2\";\"Nm\"\n\
\"0,0\";\"10,5\";\"0,1\";\"1,0\";\"2,5\"\n\"0,5\";\"11\";\"0,2\";\"2,0\";\"3\"\n\n";
    let l = sniff_layout(text.as_bytes(), "eu.csv").unwrap();
    assert_eq!((l.kind, l.header_line, l.units_line, l.first_data_line, l.delimiter), (LayoutKind::Aim, 5, Some(6), 7, b';'));
    let imp = import(text, "eu.csv");
    let rec = &imp.recording;
    assert_eq!(rec.time_s, [0.0, 0.5]);
    assert_eq!(rec.speed_mps, [10.5 * 0.44704, 11.0 * 0.44704]);
    assert_eq!(rec.steer_angle_rad, [0.1, 0.2]);
    assert_eq!(rec.steer_torque_nm.as_deref(), Some(&[2.5, 3.0][..]));
    assert_eq!(rec.car(), None, "an empty Vehicle sets no car");
    assert_eq!(rec.meta("aim_venue"), Some("Test"));
    assert!(imp.notes.iter().any(|n| n == "eu.csv: skipped 1 blank lines among the data"), "{:?}", imp.notes);
}

#[test]
fn aim_without_a_steering_channel_says_so() {
    let text = AIM.replace("Steering Angle", "Brake");
    let msg = import_bytes(text.as_bytes(), "aim.csv", &ImportOptions::default()).unwrap_err().to_string();
    assert!(msg.starts_with("aim.csv: no steering angle channel is mapped"), "{msg}");
}

/// A generic logger file: preamble, header, units row; speed in mph and
/// steering angle positive to the right.
pub(crate) const GENERIC: &str = "Logger XYZ export\ndate;2024-05-01\nt;v;delta;ay;comment\nms;mph;deg;m/s2;\n\
0;31,07;-2,0;0,5;ok\n100;31,10;-2,5;0,6;ok\n200;31,2;-3;0,7;late\n";

/// What a user chooses for [`GENERIC`] in the column-mapping dialog: time in ms, the speed in the
/// units row's unit (mph), the angle inverted.
pub(crate) fn generic_mapping() -> SignalMapping {
    let mut m = SignalMapping::default();
    m.channels.insert("time_s".into(), entry("t", "ms"));
    m.channels.insert("speed_kmh".into(), entry("v", ""));
    m.channels.insert("steer_angle_deg".into(), MappedChannel { inverted: true, ..entry("delta", "deg") });
    m.channels.insert("lat_acc_mps2".into(), entry("ay", "m/s^2"));
    m
}

#[test]
fn mapped_log_with_inverted_angle_and_mph() {
    let r = read_mapped_csv(GENERIC.as_bytes(), "log.csv", &generic_mapping()).unwrap();
    let rec = &r.recording;
    assert_eq!(rec.time_s, [0.0, 0.1, 0.2]);
    assert_eq!(rec.speed_mps, [31.07 * 0.44704, 31.10 * 0.44704, 31.2 * 0.44704]);
    assert_eq!(rec.steer_angle_rad, [2.0 * DEG, 2.5 * DEG, 3.0 * DEG]);
    assert_eq!(rec.lat_acc_mps2, Some(vec![0.5, 0.6, 0.7]));
    assert!(rec.extra.is_empty());
    assert!(r.warnings.iter().any(|w| w.contains("comment (line 5, column 5: \"ok\" is not a number)")), "{:?}", r.warnings);
    // Exactly as chosen: no yaw rate or torque is proposed for what the user left out.
    assert!(rec.yaw_rate_radps.is_none() && rec.steer_torque_nm.is_none());
}

#[test]
fn sniffs_generic_layouts() {
    let l = sniff_layout(GENERIC.as_bytes(), "log.csv").unwrap();
    assert_eq!(l.kind, LayoutKind::Generic);
    assert_eq!((l.header_line, l.units_line, l.first_data_line, l.delimiter), (3, Some(4), 5, b';'));
    assert_eq!(l.columns, names(&["t", "v", "delta", "ay", "comment"]));

    let text = "Time [s]\tSpeed [km/h]\tSteering angle [deg]\tLat Acc (g)\n0\t50\t1\t0.1\n0.1\t50\t2\t0.2\n";
    let l = sniff_layout(text.as_bytes(), "tab.txt").unwrap();
    assert_eq!((l.header_line, l.units_line, l.first_data_line, l.delimiter), (1, None, 2, b'\t'));
    assert_eq!(l.units, names(&["s", "km/h", "deg", "g"]));
    let imp = import(text, "tab.txt");
    assert!(imp.mapping.channels["steer_angle_deg"].source.contains("Steering angle [deg]"));
    assert_eq!(imp.recording.lat_acc_mps2, Some(vec![0.1 * 9.81, 0.2 * 9.81]));

    // Leading `#` comments alone do not make a file canonical.
    let text = "# Logger v2.1\n# rate: 100 Hz\nTime,Speed,Steer Angle,LatAcc\n0,1,2,3\n1,1,2,3\n";
    let l = sniff_layout(text.as_bytes(), "c.csv").unwrap();
    assert_eq!((l.kind, l.header_line, l.first_data_line), (LayoutKind::Generic, 3, 4));

    let msg = sniff_layout(b"just some words\nand more\n", "x.txt").unwrap_err().to_string();
    assert_eq!(msg, "x.txt: no table found; expected a row of column names followed by rows of numbers");
}

#[test]
fn mapping_errors_name_column_unit_and_file() {
    let read = |m: &SignalMapping, text: &str| read_mapped_csv(text.as_bytes(), "log.csv", m).unwrap_err().to_string();
    let mut m = generic_mapping();
    m.channels.insert("speed_kmh".into(), entry("speed", ""));
    let msg = read(&m, GENERIC);
    assert!(msg.starts_with("log.csv: channel speed_kmh: signal \"speed\" is not in log.csv (signals: v, delta, ay"), "{msg}");

    let mut m = generic_mapping();
    m.channels.insert("speed_kmh".into(), entry("v", "furlong/fortnight"));
    assert_eq!(read(&m, GENERIC), "log.csv: channel speed_kmh: \"furlong/fortnight\" is not a unit of speed");

    let msg = read(&generic_mapping(), &GENERIC.replace("ms;mph", "ms;fps"));
    assert_eq!(
        msg,
        "log.csv: channel speed_kmh: signal v is in \"fps\" by its source, which is not a unit of speed; give the unit in the mapping"
    );

    let mut m = generic_mapping();
    m.channels.insert("lat_acc_g".into(), entry("V", "g"));
    m.channels.remove("lat_acc_mps2");
    let msg = read(&m, GENERIC);
    assert!(msg.contains("signal v feeds both the lateral acceleration (lat_acc_g) and the speed (speed_kmh)"), "{msg}");

    let mut m = generic_mapping();
    m.channels.insert("time_s".into(), entry("delta", "h"));
    let msg = read(&m, GENERIC);
    assert!(msg.starts_with("log.csv: line 4, column 3 (delta): unknown time unit \"h\""), "{msg}");
}

#[test]
fn mapped_rows_are_checked_like_canonical_ones() {
    let m = generic_mapping();
    let check = |text: String, want: &str| {
        let msg = read_mapped_csv(text.as_bytes(), "log.csv", &m).unwrap_err().to_string();
        assert_eq!(msg, want);
    };
    // A repeated stamp is merged (MODEL.md §13.1), a clock that never moves is refused.
    let rep = read_mapped_csv(GENERIC.replace("100;31,10", "0;31,10").as_bytes(), "log.csv", &m).expect("repaired");
    assert_eq!(rep.recording.len(), 2);
    assert!(rep.warnings.iter().any(|w| w.contains("1 row(s) repeated a time stamp")), "{:?}", rep.warnings);
    check(
        GENERIC.replace("100;31,10", "0;31,10").replace("200;31,2", "0;31,2"),
        "log.csv: line 5, column 1 (t): the time never moves forward from one row to the next (the first row is stamped 0 s)",
    );
    check(
        GENERIC.replace("-2,5", "x"),
        "log.csv: channel steer_angle_deg: \"delta\" was left out of log.csv: line 6, column 3: \"x\" is not a number",
    );
    check(
        "a;b\nb\nt;v;delta;ay;comment\nms;mph;deg;m/s2;\n".into(),
        "log.csv: no table found; expected a row of column names followed by rows of numbers",
    );
    // A missing value is a gap in its column, which the recording interpolates across, and says so.
    let mut long = String::from("t;v;delta;ay;comment\nms;mph;deg;m/s2;\n");
    for i in 0..20 {
        long.push_str(&format!("{};31;{};0,{};ok\n", i * 100, -(i as f64) / 2.0, i % 10).replace('.', ","));
    }
    for gap in [long.replace(";-2,5;", ";nan;"), long.replace(";-2,5;", ";;"), long.replace(";-2,5;0,5;ok", "")] {
        let r = read_mapped_csv(gap.as_bytes(), "log.csv", &m).unwrap();
        assert!((r.recording.steer_angle_rad[5] - 2.5 * DEG).abs() < 1e-12, "{:?}", r.recording.steer_angle_rad);
        assert!(r.warnings.iter().any(|w| w.contains("signal delta has 1 gap")), "{:?}", r.warnings);
    }
}

#[test]
fn extras_get_unique_names() {
    let text = "Time,Speed,Steer Angle,LatAcc,x,X,speed_kmh,\ns,km/h,deg,g,,,,\n0,1,2,0.3,4,5,6,7\n1,1,2.5,0.4,4,5,6,7\n";
    let imp = import(text, "d.csv");
    let extra: Vec<&str> = imp.recording.extra.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(extra, ["x", "X (2)", "extra speed_kmh", "column 8"]);
    let renamed: Vec<&String> = imp.notes.iter().filter(|n| n.contains("stored under other names")).collect();
    assert!(renamed.len() == 1 && renamed[0].ends_with(": \"X\" as \"X (2)\", \"speed_kmh\" as \"extra speed_kmh\""), "{renamed:?}");
}

/// A column named like a canonical channel that the mapping leaves out (a `lat_acc_g` beside a
/// gyro-only mapping, a `yaw_rate_dps` in an unknown unit) stays an extra under a name the
/// canonical reader does not take for a channel, so the saved recording reloads.
#[test]
fn extras_named_like_channels_save_and_reload() {
    let text = "Time,Speed,Steer Angle,Yaw Rate,lat_acc_g,speed_mph,time_ms\ns,km/h,deg,deg/s,g,mph,ms\n0,50,2,1,0.3,31,0\n1,50,2.5,2,0.4,31,1000\n";
    let mut m = SignalMapping::default();
    m.channels.insert("time_s".into(), entry("Time", ""));
    m.channels.insert("speed_kmh".into(), entry("Speed", ""));
    m.channels.insert("steer_angle_deg".into(), entry("Steer Angle", ""));
    m.channels.insert("yaw_rate_dps".into(), entry("Yaw Rate", ""));
    let rec = read_mapped_csv(text.as_bytes(), "x.csv", &m).unwrap().recording;
    assert!(rec.lat_acc_mps2.is_none(), "the mapping left the accelerometer out");
    let names: Vec<&str> = rec.extra.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["extra lat_acc_g", "extra speed_mph", "extra time_ms"]);
    let saved = super::csv_format::recording_to_csv_string(&rec);
    let back = parse_canonical(saved.as_bytes(), "x.csv").unwrap().recording;
    super::csv_format::tests::assert_close(&rec, &back);
}

#[test]
fn read_recording_dispatches_on_layout() {
    let dir = tempfile::tempdir().unwrap();
    let aim = dir.path().join("aim.csv");
    std::fs::write(&aim, AIM).unwrap();
    assert_eq!(read_recording(&aim).unwrap().recording.len(), 4);

    let canon = dir.path().join("run.csv");
    std::fs::write(&canon, "time_s,speed_kmh,steer_angle_deg,lat_acc_g\n0,1,0,0\n1,1,0,0\n").unwrap();
    let r = read_recording(&canon).unwrap();
    assert_eq!(r.recording.source, canon.display().to_string());

    let generic = dir.path().join("log.csv");
    std::fs::write(&generic, GENERIC).unwrap();
    let msg = read_recording(&generic).unwrap_err().to_string();
    assert!(msg.contains("not a SteerTune recording or an AiM export; map its time"), "{msg}");
    assert!(msg.ends_with("(columns on line 3: t, v, delta, ay, comment)"), "{msg}");

    let missing = dir.path().join("nope.csv");
    let msg = read_recording(&missing).unwrap_err().to_string();
    assert!(msg.starts_with(&format!("{}: cannot read the file: ", missing.display())), "{msg}");
}

/// A column mapping saved by an older SteerTune (a session's remembered mapping) reads as the
/// same choice: the same recording as the mapping a user would pick today.
#[test]
fn an_old_column_mapping_reads_as_the_same_choice() {
    let old = serde_json::json!({"time":{"column":"t","unit":"ms","invert":false},"speed":{"column":"v","unit":"","invert":false},
        "steer_angle":{"column":"delta","unit":"deg","invert":true},"lat_acc":{"column":"ay","unit":"m/s^2","invert":false},
        "steer_torque":null,"yaw_rate":null,"delimiter":59,"header_line":3,"units_line":4,"first_data_line":5});
    let m = from_column_mapping_json(&old).expect("an old mapping");
    let a = read_mapped_csv(GENERIC.as_bytes(), "log.csv", &m).unwrap().recording;
    let b = read_mapped_csv(GENERIC.as_bytes(), "log.csv", &generic_mapping()).unwrap().recording;
    assert_eq!((a.time_s, a.speed_mps, a.steer_angle_rad, a.lat_acc_mps2), (b.time_s, b.speed_mps, b.steer_angle_rad, b.lat_acc_mps2));
    // A mapping of today, or anything else, is not an old one.
    assert!(from_column_mapping_json(&serde_json::to_value(generic_mapping()).unwrap()).is_none());
    assert!(from_column_mapping_json(&serde_json::json!({"header_line": 1})).is_none());
}

#[test]
fn layout_names() {
    assert_eq!(unit_in_name("Acc (m/s^2)"), Some("m/s^2"));
    assert_eq!(layout_key(&names(&[" Time", "GPS Speed "])), "time|gps speed");
}
