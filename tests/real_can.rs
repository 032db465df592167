//! The real RAV4 minute (assets/measured/rav4-2017, MIT, measured by comma.ai) through the CAN
//! importer, checked against an independent decode written here from the DBC's bit layout by hand
//! (no DBC parser, no shared code with `data::can`).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use steertune::data::import::{import, ImportOptions};
use steertune::data::plausibility::{Fix, Kind};

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/measured/rav4-2017")
}

fn log() -> PathBuf {
    dir().join("rav4_2018-08-02_seg40.log")
}

fn opts() -> ImportOptions {
    ImportOptions { dbc: Some(dir().join("toyota_2017.dbc")), ..ImportOptions::default() }
}

/// Frames of `can0` per id: (time, 8 bytes), parsed with nothing but `split`.
fn frames() -> HashMap<u32, Vec<(f64, [u8; 8])>> {
    let text = std::fs::read_to_string(log()).unwrap();
    let mut out: HashMap<u32, Vec<(f64, [u8; 8])>> = HashMap::new();
    for line in text.lines() {
        let mut f = line.split_whitespace();
        let (t, iface, frame) = (f.next().unwrap(), f.next().unwrap(), f.next().unwrap());
        if iface != "can0" {
            continue;
        }
        let t: f64 = t.trim_matches(|c| c == '(' || c == ')').parse().unwrap();
        let (id, data) = frame.split_once('#').unwrap();
        let mut b = [0u8; 8];
        for (k, slot) in b.iter_mut().enumerate() {
            *slot = u8::from_str_radix(&data[2 * k..2 * k + 2], 16).unwrap();
        }
        out.entry(u32::from_str_radix(id, 16).unwrap()).or_default().push((t, b));
    }
    out
}

fn sext(v: u32, bits: u32) -> i32 {
    let shift = 32 - bits;
    ((v << shift) as i32) >> shift
}

/// The DBC lines, decoded by hand (Motorola: start bit = MSB, counted per byte from bit 0 = LSB):
/// `STEER_ANGLE : 3|12@0- (1.5,0)`: byte 0 bits 3..0 then byte 1;
/// `STEER_FRACTION : 39|4@0- (0.1,0)`: byte 4 bits 7..4;
/// `ACCEL_Y : 33|10@0+ (0.03589,-18.375)`: byte 4 bits 1..0 then byte 5;
/// `YAW_RATE : 1|10@0+ (0.244,-125)`: byte 0 bits 1..0 then byte 1;
/// `SPEED : 47|16@0+ (0.01,0)`: bytes 5 and 6.
fn angle_deg(b: &[u8; 8]) -> f64 {
    let coarse = sext((u32::from(b[0] & 0x0F) << 8) | u32::from(b[1]), 12) as f64 * 1.5;
    let fine = sext(u32::from(b[4] >> 4), 4) as f64 * 0.1;
    coarse + fine
}
fn accel_y(b: &[u8; 8]) -> f64 {
    ((u32::from(b[4] & 0x03) << 8) | u32::from(b[5])) as f64 * 0.03589 - 18.375
}
fn yaw_rate(b: &[u8; 8]) -> f64 {
    ((u32::from(b[0] & 0x03) << 8) | u32::from(b[1])) as f64 * 0.244 - 125.0
}
fn speed(b: &[u8; 8]) -> f64 {
    ((u32::from(b[5]) << 8) | u32::from(b[6])) as f64 * 0.01
}

fn interp(series: &[(f64, f64)], t: f64) -> f64 {
    let j = series.partition_point(|s| s.0 < t);
    if j == 0 {
        return series[0].1;
    }
    if j >= series.len() {
        return series[series.len() - 1].1;
    }
    let ((t0, v0), (t1, v1)) = (series[j - 1], series[j]);
    if t1 == t {
        return v1;
    }
    v0 + (t - t0) / (t1 - t0) * (v1 - v0)
}

#[test]
fn explicit_map_matches_a_hand_decode_to_one_lsb() {
    let mut o = opts();
    for m in [
        "steer_angle_deg=STEER_ANGLE_SENSOR.STEER_ANGLE+STEER_ANGLE_SENSOR.STEER_FRACTION",
        "lat_acc_mps2=-KINEMATICS.ACCEL_Y",
        "speed_kmh=SPEED.SPEED",
        "yaw_rate_dps=KINEMATICS.YAW_RATE",
    ] {
        o.maps.push(ImportOptions::parse_map(m).unwrap());
    }
    let imp = import(&log(), &o).unwrap();
    let rec = &imp.recording;
    let t0: f64 = rec.meta("time_origin_s").unwrap().parse().unwrap();
    let fr = frames();
    let series = |id: u32, f: fn(&[u8; 8]) -> f64| fr[&id].iter().map(|(t, b)| (*t, f(b))).collect::<Vec<_>>();
    let (ang, ay, yaw, v) = (series(0x25, angle_deg), series(0x24, accel_y), series(0x24, yaw_rate), series(0xB4, speed));
    assert!(rec.len() > 4900, "about 83 Hz for 60 s: {}", rec.len());
    let mut worst = [0.0f64; 4];
    for i in 0..rec.len() {
        let t = rec.time_s[i] + t0;
        let d = [
            (rec.steer_angle_rad[i].to_degrees() - interp(&ang, t)).abs() / 0.1,
            (rec.lat_acc_mps2.as_ref().unwrap()[i] + interp(&ay, t)).abs() / 0.03589,
            (rec.yaw_rate_radps.as_ref().unwrap()[i].to_degrees() - interp(&yaw, t)).abs() / 0.244,
            (rec.speed_mps[i] * 3.6 - interp(&v, t)).abs() / 0.01,
        ];
        for k in 0..4 {
            worst[k] = worst[k].max(d[k]);
        }
    }
    assert!(worst.iter().all(|w| *w <= 1.0), "worst differences in LSB (angle, ay, yaw, speed): {worst:?}");
    // Frames of can1 and of unneeded ids are counted, not silently dropped.
    assert!(imp.ignored_frames > 45_000, "{}", imp.ignored_frames);
    assert!(imp.notes.iter().any(|n| n.contains("ignored")), "{:?}", imp.notes);
}

#[test]
fn the_proposal_finds_the_signals_and_the_plausibility_check_the_inverted_accelerometer() {
    let imp = import(&log(), &opts()).unwrap();
    let src =
        |ch: &str| imp.mapping.channels.get(ch).map(|m| m.source.clone()).unwrap_or_else(|| panic!("{ch} not proposed: {:?}", imp.mapping));
    assert_eq!(src("steer_angle_deg"), "STEER_ANGLE_SENSOR.STEER_ANGLE + STEER_ANGLE_SENSOR.STEER_FRACTION");
    assert_eq!(src("speed_kmh"), "SPEED.SPEED");
    assert_eq!(src("lat_acc_g"), "KINEMATICS.ACCEL_Y");
    assert_eq!(src("yaw_rate_dps"), "KINEMATICS.YAW_RATE");
    assert_eq!(src("steer_torque_raw"), "STEER_TORQUE_SENSOR.STEER_TORQUE_DRIVER");
    assert!(imp.recording.steer_torque_nm.is_none(), "raw counts never pretend to be Nm");
    let sign: Vec<_> = imp.warnings.iter().filter(|w| w.kind == Kind::Sign).collect();
    assert_eq!(sign.len(), 1, "{:?}", imp.warnings);
    assert_eq!(sign[0].fix, Some(Fix::Invert("lat_acc".into())), "{}", sign[0].message);
    // Applying the fix removes the warning.
    let mut o = opts();
    o.invert.push("lat_acc".into());
    let fixed = import(&log(), &o).unwrap();
    assert!(fixed.warnings.iter().all(|w| w.kind != Kind::Sign), "{:?}", fixed.warnings);
    assert!(fixed.mapping.channels["lat_acc_g"].inverted);
}
