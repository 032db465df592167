//! Tests of the logger readers (layout sniffing, column mapping, AiM), shared with the property
//! tests in `data/mod.rs`.

use super::csv_format::parse_canonical;

use super::aim::read_aim;
use super::column_mapping::*;
use super::layout::*;
use super::read_recording;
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
    let r = read_aim(AIM.as_bytes(), "aim.csv", None).unwrap();
    let rec = &r.recording;
    assert_eq!(rec.time_s, [0.0, 0.05, 0.1, 0.15]);
    assert_eq!(rec.speed_mps[0], 49.8 / 3.6);
    assert_eq!(rec.steer_angle_rad[1], 1.5 * DEG);
    assert_eq!(rec.lat_acc_mps2.as_ref().unwrap()[2], 0.031 * 9.81, "IMU LateralAcc preferred over GPS LatAcc");
    assert_eq!(rec.yaw_rate_radps.as_ref().unwrap()[3], 2.3 * DEG);
    assert_eq!(rec.steer_torque_nm, None);
    let extra: Vec<&str> = rec.extra.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(extra, ["GPS Nsat", "GPS LatAcc"]);
    assert_eq!(rec.car(), Some("Toyota Avensis"));
    assert_eq!(rec.meta("aim_sample_rate"), Some("20"));
    assert_eq!(rec.meta("aim_comment"), Some("ISO 3888-2, 50 km/h"));
    assert_eq!(rec.meta("aim_championship"), Some(""));
    assert_eq!(rec.meta("aim_time"), Some("1:48 PM"));
    assert_eq!(
        r.warnings,
        ["ignored non-numeric column: column 8 (Lap Number) at line 18: the cell is empty; every sample needs a number"]
    );
    assert_eq!(r.skipped_rows, 0);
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
    let r = read_aim(text.as_bytes(), "eu.csv", None).unwrap();
    let rec = &r.recording;
    assert_eq!(rec.time_s, [0.0, 0.5]);
    assert_eq!(rec.speed_mps, [10.5 * 0.44704, 11.0 * 0.44704]);
    assert_eq!(rec.steer_angle_rad, [0.1, 0.2]);
    assert_eq!(rec.steer_torque_nm.as_deref(), Some(&[2.5, 3.0][..]));
    assert_eq!(rec.car(), None, "an empty Vehicle sets no car");
    assert_eq!(rec.meta("aim_venue"), Some("Test"));
    assert_eq!(r.skipped_rows, 1);
    assert_eq!(r.warnings, ["skipped 1 blank row (line 9)"]);
}

#[test]
fn aim_without_a_steering_channel_asks_for_a_mapping() {
    let text = AIM.replace("Steering Angle", "Brake");
    let msg = read_aim(text.as_bytes(), "aim.csv", None).unwrap_err().to_string();
    assert!(msg.starts_with("aim.csv: the AiM export has no recognisable steering angle channel (channels: Time, GPS Speed,"), "{msg}");
    assert!(msg.ends_with("choose the columns with a column mapping"));
}

/// A generic logger file: preamble, header, units row; speed in mph and
/// steering angle positive to the right.
pub(crate) const GENERIC: &str = "Logger XYZ export\ndate;2024-05-01\nt;v;delta;ay;comment\nms;mph;deg;m/s2;\n\
0;31,07;-2,0;0,5;ok\n100;31,10;-2,5;0,6;ok\n200;31,2;-3;0,7;late\n";

pub(crate) fn generic_mapping() -> ColumnMapping {
    ColumnMapping {
        time: ChannelMap::new("t", "ms"),
        speed: ChannelMap::new("v", ""),
        steer_angle: ChannelMap::new("delta", "deg").inverted(),
        lat_acc: Some(ChannelMap::new("ay", "m/s^2")),
        steer_torque: None,
        yaw_rate: None,
        delimiter: b';',
        header_line: 3,
        units_line: Some(4),
        first_data_line: 5,
    }
}

#[test]
fn mapped_log_with_inverted_angle_and_mph() {
    let r = read_mapped(GENERIC.as_bytes(), "log.csv", &generic_mapping()).unwrap();
    let rec = &r.recording;
    assert_eq!(rec.time_s, [0.0, 0.1, 0.2]);
    assert_eq!(rec.speed_mps, [31.07 * 0.44704, 31.10 * 0.44704, 31.2 * 0.44704]);
    assert_eq!(rec.steer_angle_rad, [2.0 * DEG, 2.5 * DEG, 3.0 * DEG]);
    assert_eq!(rec.lat_acc_mps2, Some(vec![0.5, 0.6, 0.7]));
    assert!(rec.extra.is_empty() && rec.metadata.is_empty());
    assert_eq!(r.warnings, ["ignored non-numeric column: column 5 (comment) at line 5: \"ok\" is not a number"]);
}

#[test]
fn sniffs_generic_layouts() {
    let l = sniff_layout(GENERIC.as_bytes(), "log.csv").unwrap();
    assert_eq!(l.kind, LayoutKind::Generic);
    assert_eq!((l.header_line, l.units_line, l.first_data_line, l.delimiter), (3, Some(4), 5, b';'));
    assert_eq!(l.columns, names(&["t", "v", "delta", "ay", "comment"]));
    assert_eq!(guess_mapping(&l), None, "names too terse to guess");

    let text = "Time [s]\tSpeed [km/h]\tSteering angle [deg]\tLat Acc (g)\n0\t50\t1\t0.1\n0.1\t50\t2\t0.2\n";
    let l = sniff_layout(text.as_bytes(), "tab.txt").unwrap();
    assert_eq!((l.header_line, l.units_line, l.first_data_line, l.delimiter), (1, None, 2, b'\t'));
    assert_eq!(l.units, names(&["s", "km/h", "deg", "g"]));
    let m = guess_mapping(&l).unwrap();
    assert_eq!(m.steer_angle, ChannelMap::new("Steering angle [deg]", "deg"));
    let r = read_mapped(text.as_bytes(), "tab.txt", &m).unwrap();
    assert_eq!(r.recording.lat_acc_mps2, Some(vec![0.1 * 9.81, 0.2 * 9.81]));

    // Leading `#` comments alone do not make a file canonical.
    let text = "# Logger v2.1\n# rate: 100 Hz\nTime,Speed,Steer Angle,LatAcc\n0,1,2,3\n1,1,2,3\n";
    let l = sniff_layout(text.as_bytes(), "c.csv").unwrap();
    assert_eq!((l.kind, l.header_line, l.first_data_line), (LayoutKind::Generic, 3, 4));

    let msg = sniff_layout(b"just some words\nand more\n", "x.txt").unwrap_err().to_string();
    assert_eq!(msg, "x.txt: no table found; expected a row of column names followed by rows of numbers");
}

#[test]
fn mapping_errors_name_column_unit_and_file() {
    let mut m = generic_mapping();
    m.speed.column = "speed".into();
    let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
    assert_eq!(msg, "log.csv: line 3: column \"speed\" is not in the header (mapped as speed; columns: t, v, delta, ay, comment)");

    let mut m = generic_mapping();
    m.speed.unit = "furlong/fortnight".into();
    let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
    assert_eq!(
        msg,
        "log.csv: unknown speed unit \"furlong/fortnight\" in the mapping for column \"v\"; accepted: km/h (kph, kmh), m/s (mps), mph (mi/h), kn (kt, kts, knots)"
    );

    let text = GENERIC.replace("ms;mph", "ms;fps");
    let msg = read_mapped(text.as_bytes(), "log.csv", &generic_mapping()).unwrap_err().to_string();
    assert!(msg.starts_with("log.csv: line 4, column 2 (v): unknown speed unit \"fps\"; accepted: km/h"), "{msg}");

    let mut m = generic_mapping();
    m.units_line = None;
    let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
    assert!(msg.starts_with("log.csv: no unit for the speed column \"v\"; give one in the mapping"), "{msg}");

    let mut m = generic_mapping();
    m.lat_acc = Some(ChannelMap::new("V", "g"));
    let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
    assert_eq!(msg, "log.csv: the mapping uses column 2 (v) for both speed and lateral acceleration");

    for (h, u, f, want) in [
        (0, None, 5, "the mapping's header line must be 1 or more"),
        (30, None, 40, "the mapping's header line 30 is past the end of the file (7 lines)"),
        (3, None, 3, "the mapping's first data line 3 must come after its header line 3"),
        (3, Some(9), 5, "the mapping's units line 9 must be in the file"),
    ] {
        let mut m = generic_mapping();
        (m.header_line, m.units_line, m.first_data_line) = (h, u, f);
        let msg = read_mapped(GENERIC.as_bytes(), "log.csv", &m).unwrap_err().to_string();
        assert!(msg.starts_with(&format!("log.csv: {want}")), "{msg}");
    }
    let mut m = generic_mapping();
    m.delimiter = b'"';
    assert!(read_mapped(GENERIC.as_bytes(), "log.csv", &m).is_err());
}

#[test]
fn mapped_rows_are_checked_like_canonical_ones() {
    let m = generic_mapping();
    let check = |text: String, want: &str| {
        let msg = read_mapped(text.as_bytes(), "log.csv", &m).unwrap_err().to_string();
        assert_eq!(msg, want);
    };
    check(
        GENERIC.replace("100;31,10", "0;31,10"),
        "log.csv: line 6: time 0 s is not after the previous sample (0 s); time must strictly increase",
    );
    check(GENERIC.replace("-2,5", "x"), "log.csv: line 6, column 3 (delta): \"x\" is not a number");
    check(GENERIC.replace("-2,5;", ""), "log.csv: line 6: 4 fields, header has 5");
    check(GENERIC.replace("-2,5", "nan"), "log.csv: line 6, column 3 (delta): \"nan\" is not a finite number");
    check("a;b\nb\nt;v;delta;ay;comment\nms;mph;deg;m/s2;\n".into(), "log.csv: header only, no data rows");
    check(GENERIC.replace("200;", ""), "log.csv: line 7: 4 fields, header has 5");
}

#[test]
fn extras_get_unique_names() {
    let text = "Time,Speed,Steer Angle,LatAcc,x,X,speed_kmh,\ns,km/h,deg,g,,,,\n0,1,2,3,4,5,6,7\n1,1,2,3,4,5,6,7\n";
    let l = sniff_layout(text.as_bytes(), "d.csv").unwrap();
    let m = guess_mapping(&l).unwrap();
    let r = read_mapped(text.as_bytes(), "d.csv", &m).unwrap();
    let extra: Vec<&str> = r.recording.extra.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(extra, ["x", "X (2)", "speed_kmh (2)", "column 8"]);
    assert_eq!(r.warnings.len(), 3, "{:?}", r.warnings);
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
    let r = read_mapped_file(&generic, &generic_mapping()).unwrap();
    assert_eq!(r.recording.len(), 3);

    let missing = dir.path().join("nope.csv");
    let msg = read_recording(&missing).unwrap_err().to_string();
    assert!(msg.starts_with(&format!("{}: cannot read the file: ", missing.display())), "{msg}");
}

#[test]
fn mapping_serialises_with_defaults() {
    let m = generic_mapping();
    let json = serde_json::to_string(&m).unwrap();
    assert_eq!(serde_json::from_str::<ColumnMapping>(&json).unwrap(), m);
    let minimal = r#"{"time":{"column":"t"},"speed":{"column":"v","unit":"mph"},
        "steer_angle":{"column":"d","unit":"deg","invert":true},"lat_acc":{"column":"a","unit":"g"},
        "header_line":1,"first_data_line":2}"#;
    let m: ColumnMapping = serde_json::from_str(minimal).unwrap();
    assert_eq!((m.delimiter, m.units_line, m.steer_torque), (b',', None, None));
    assert!(m.steer_angle.invert && !m.speed.invert);
}

#[test]
fn default_mapping_names() {
    let m = aim_default_mapping(
        &names(&["Time", "Vehicle Speed", "SteerAngle", "GPS LatAcc", "Steering Torque"]),
        &names(&["s", "km/h", "deg", "g", "Nm"]),
    )
    .unwrap();
    assert_eq!(m.speed.column, "Vehicle Speed");
    assert_eq!(m.lat_acc, Some(ChannelMap::new("GPS LatAcc", "g")));
    assert_eq!(m.steer_torque, Some(ChannelMap::new("Steering Torque", "Nm")));
    assert_eq!(m.header_line, 0);
    assert!(aim_default_mapping(&names(&["Time", "Speed"]), &[]).is_none());
    assert_eq!(normalize_name(" GPS_Speed [km/h]"), "gpsspeed");
    assert_eq!(unit_in_name("Acc (m/s^2)"), Some("m/s^2"));
    assert_eq!(layout_key(&names(&[" Time", "GPS Speed "])), "time|gps speed");
}
