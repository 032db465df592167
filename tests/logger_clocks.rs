//! A logger's own CSV, read with no flag (issue 30, MODEL.md §13.1): a Tesla Track Mode style
//! export of a generated drive, written as the car writes it:
//! - its own header (`Lap, Elapsed Time (ms), Speed (MPH), …, Yaw Rate (rad/s)`);
//! - a clock that restarts at 0 at each lap-line crossing (the `Lap` column counts them);
//! - rows about every 24 ms, irregularly, stamped to the millisecond, 1 % of them repeated and 1 %
//!   stamped a millisecond before the row above;
//! - the steering angle positive to the right, the speed in whole mph.
//!
//! The import (as the command line and the window read it) must find every column by its name and
//! unit, stitch the laps into one time line, merge and order the stamps with a note for each
//! repair, flip the angle's sign by physics, and give back the drive: the speed within half a mph,
//! the angle and the lateral acceleration following the truth.
//!
//! Expected values are the generator's: its truth, its lap times and its repairs.

use std::path::Path;

use steertune::data::import::{import_bytes, ImportOptions};
use steertune::data::open::{open, Opened};
use steertune::data::Recording;
use steertune::model::Params;
use steertune::stats::Rng;
use steertune::synth::drive::{generate_drive, DriveConfig};

const MPH: f64 = 0.44704;
/// Where the laps start, s of the drive.
const LAPS: [f64; 3] = [0.0, 70.0, 150.0];

struct Export {
    csv: String,
    truth: Recording,
    repeated: usize,
    stepped_back: usize,
}

fn at(x: &[f64], t: &[f64], when: f64) -> f64 {
    let k = t.partition_point(|&s| s <= when).clamp(1, t.len() - 1);
    let f = ((when - t[k - 1]) / (t[k] - t[k - 1])).clamp(0.0, 1.0);
    x[k - 1] + f * (x[k] - x[k - 1])
}

fn tesla_export() -> Export {
    let truth = generate_drive(&DriveConfig::standard(Params::nominal(), "tesla")).expect("drive").recording;
    let t = &truth.time_s;
    let ay = truth.lat_acc_mps2.as_ref().expect("ay");
    let yaw = truth.yaw_rate_radps.as_ref().expect("yaw rate");
    let mut rng = Rng::new(30);
    let mut csv = String::from(
        "Lap,Elapsed Time (ms),Speed (MPH),Latitude (decimal),Longitude (decimal),Lateral Acceleration (m/s^2),Longitudinal Acceleration (m/s^2),Steering Angle (deg),Steering Angle Rate (deg/s),Yaw Rate (rad/s)\n",
    );
    let (mut repeated, mut stepped_back) = (0, 0);
    let mut now = 0.0;
    let mut prev_ms: Option<i64> = None;
    let end = t[t.len() - 1] - 0.1;
    while now < end {
        let lap = LAPS.iter().filter(|&&l| now >= l).count() - 1;
        let mut ms = ((now - LAPS[lap]) * 1e3).round() as i64;
        if let Some(p) = prev_ms.filter(|&p| rng.uniform() < 0.01 && p > ms - 30 && p >= 1) {
            ms = p - 1;
            stepped_back += 1;
        }
        let theta = at(&truth.steer_angle_rad, t, now).to_degrees();
        let row = format!(
            "{lap},{ms},{},{:.6},{:.6},{:.3},0.00,{:.1},0.0,{:.4}\n",
            (at(&truth.speed_mps, t, now) / MPH).round(),
            37.4 + 1e-6 * now,
            -122.1,
            at(ay, t, now),
            -theta,
            at(yaw, t, now)
        );
        csv.push_str(&row);
        if rng.uniform() < 0.01 {
            csv.push_str(&row);
            repeated += 1;
        }
        prev_ms = Some(ms);
        now += 0.024 + 0.008 * (rng.uniform() - 0.5);
    }
    Export { csv, truth, repeated, stepped_back }
}

fn check(rec: &Recording, notes: &[String], e: &Export) {
    let all = notes.join("\n");
    assert!(all.contains("restarted 2 time(s) at the lap column's changes"), "{all}");
    assert!(all.contains("repeated a time stamp"), "{all}");
    assert!(all.contains("put in time order"), "{all}");
    assert!(all.contains("sign of the steering angle was inverted"), "{all}");
    assert!(e.repeated > 10 && e.stepped_back > 10, "the generator made too few repairs to test");
    assert!(rec.time_s.windows(2).all(|w| w[1] > w[0]));
    // One time line as long as the drive: each restart is stitched one typical step (24 ms) on.
    let (t, tt) = (&rec.time_s, &e.truth.time_s);
    let span = t[t.len() - 1] - t[0];
    let true_span = tt[tt.len() - 1] - tt[0];
    assert!((span - true_span).abs() < 0.5, "{span} s against {true_span} s");
    // Values against the truth at the same instant (the stitching moves a lap by < 10 ms).
    let mut worst_speed: f64 = 0.0;
    let (mut sq, mut n) = (0.0, 0.0);
    let ay = rec.lat_acc_mps2.as_ref().expect("lateral acceleration");
    for k in (0..rec.len()).step_by(7) {
        worst_speed = worst_speed.max((rec.speed_mps[k] - at(&e.truth.speed_mps, tt, t[k])).abs());
        let d = rec.steer_angle_rad[k] - at(&e.truth.steer_angle_rad, tt, t[k]);
        sq += d * d;
        n += 1.0;
        assert!((ay[k] - at(e.truth.lat_acc_mps2.as_ref().unwrap(), tt, t[k])).abs() < 0.5, "ay at {} s", t[k]);
    }
    // Whole mph round by half a mph; a row stamped a step early carries values one step (up to
    // 50 ms with the jitter) later, worth the drive's largest acceleration times that.
    let v = &e.truth.speed_mps;
    let a_max = (1..v.len()).map(|k| ((v[k] - v[k - 1]) / (tt[k] - tt[k - 1])).abs()).fold(0.0, f64::max);
    assert!(worst_speed <= 0.5 * MPH + 0.05 * a_max, "speed off by {worst_speed} m/s (largest acceleration {a_max} m/s^2)");
    // Sign flipped to ISO (positive left); 0.1 deg rounding and the jitter leave well under a degree.
    let rms_deg = (sq / n).sqrt().to_degrees();
    assert!(rms_deg < 1.0, "steering angle RMS error {rms_deg} deg");
}

#[test]
fn a_tesla_export_imports_with_no_flag_on_the_command_line() {
    let e = tesla_export();
    // The command line's default: flip a sign the physics is sure of.
    let imp = import_bytes(e.csv.as_bytes(), "tesla.csv", &ImportOptions { fix_sign: true, ..ImportOptions::default() }).expect("import");
    let names: Vec<(String, String)> =
        imp.mapping.channels.iter().map(|(k, v)| (k.clone(), v.source.trim_matches('"').to_string())).collect();
    for (ch, col) in [
        ("speed_kmh", "Speed (MPH)"),
        ("steer_angle_deg", "Steering Angle (deg)"),
        ("lat_acc_g", "Lateral Acceleration (m/s^2)"),
        ("yaw_rate_dps", "Yaw Rate (rad/s)"),
    ] {
        assert!(names.iter().any(|(k, v)| k == ch && v == col), "{ch} <- {col}: {names:?}");
    }
    // The clock is the column its words name (the repairs' notes name it).
    assert!(imp.notes.iter().any(|n| n.contains("column 2 (Elapsed Time (ms))")), "{:?}", imp.notes);
    check(&imp.recording, &imp.notes, &e);
}

#[test]
fn the_window_opens_it_without_asking() {
    let e = tesla_export();
    match open(e.csv.as_bytes(), Path::new("tesla.csv"), None, &|_| None).expect("open") {
        Opened::Recording { report, .. } => check(&report.recording, &report.warnings, &e),
        Opened::NeedsMapping(q) => panic!("asked for the mapping: {:?}", q.reason),
        _ => panic!("not read as a table"),
    }
}

#[test]
fn without_a_lap_column_a_restart_is_stitched_and_a_far_step_back_splits_the_fit() {
    let e = tesla_export();
    // Drop the Lap column; the third lap's clock starts at 30 s instead of 0 (a step back that is
    // not a restart: the logger appended a stretch stamped on another clock).
    let mut csv = String::new();
    for (i, line) in e.csv.lines().enumerate() {
        let (lap, rest) = line.split_once(',').expect("a field");
        if i == 0 || lap != "2" {
            csv.push_str(rest);
        } else {
            let (ms, tail) = rest.split_once(',').expect("the clock");
            csv.push_str(&format!("{},{tail}", ms.parse::<i64>().expect("ms") + 30_000));
        }
        csv.push('\n');
    }
    let imp = import_bytes(csv.as_bytes(), "tesla.csv", &ImportOptions { fix_sign: true, ..ImportOptions::default() }).expect("import");
    let all = imp.notes.join("\n");
    assert!(all.contains("restarted 1 time(s) back to its start"), "{all}");
    assert!(all.contains("stepped back 1 time(s) without restarting"), "{all}");
    let data = steertune::analysis::fit::FitData::new(std::slice::from_ref(&imp.recording)).expect("fit data");
    assert_eq!(data.runs.len(), 2, "the fit replays the two stretches apart");
    assert!(data.notes.iter().any(|n| n.contains("2 stretch(es) replayed apart")), "{:?}", data.notes);
}

/// The same drive under German, French and English headers with their units: every column is
/// found by its name and unit.
#[test]
fn headers_in_other_languages_name_their_columns() {
    let truth = generate_drive(&DriveConfig::standard(Params::nominal(), "lang")).expect("drive").recording;
    let headers = [
        ["Zeit [s]", "Geschwindigkeit [km/h]", "Lenkwinkel [deg]", "Querbeschleunigung [m/s^2]", "Gierrate [deg/s]"],
        ["Temps (s)", "Vitesse (km/h)", "Angle volant (deg)", "Accélération latérale (m/s^2)", "Vitesse de lacet (deg/s)"],
        ["Time [s]", "Vehicle Speed [km/h]", "Steering Wheel Angle [deg]", "Lateral Acceleration [m/s^2]", "Yaw Rate [deg/s]"],
    ];
    for h in headers {
        let mut csv = format!("{}\n", h.join(";"));
        let ay = truth.lat_acc_mps2.as_ref().unwrap();
        let r = truth.yaw_rate_radps.as_ref().unwrap();
        for k in (0..truth.len()).step_by(2) {
            csv.push_str(&format!(
                "{:.2};{:.2};{:.2};{:.3};{:.3}\n",
                truth.time_s[k],
                truth.speed_mps[k] * 3.6,
                truth.steer_angle_rad[k].to_degrees(),
                ay[k],
                r[k].to_degrees()
            ));
        }
        let imp = import_bytes(csv.as_bytes(), "lang.csv", &ImportOptions::default()).unwrap_or_else(|e| panic!("{h:?}: {e}"));
        let source = |ch: &str| imp.mapping.channels.get(ch).map(|c| c.source.trim_matches('"').to_string());
        for (ch, col) in [("speed_kmh", h[1]), ("steer_angle_deg", h[2]), ("lat_acc_g", h[3]), ("yaw_rate_dps", h[4])] {
            assert_eq!(source(ch).as_deref(), Some(col), "{h:?}: {:?}", imp.mapping.channels.keys().collect::<Vec<_>>());
        }
        let v = &imp.recording.speed_mps;
        assert!((v[v.len() / 2] - truth.speed_mps[truth.len() / 2 / 2 * 2]).abs() < 0.5, "{h:?}: speed in km/h");
    }
}

/// The same drive as a Racelogic VBOX file (`[header]`, `[channel units]`, `[column names]`,
/// `[data]`, UTC `HHMMSS.SS` times crossing midnight) and as a CSV of the same columns: both read
/// to the same recording, within the VBOX file's written resolution.
#[test]
fn a_vbox_file_reads_as_its_csv() {
    let truth = generate_drive(&DriveConfig::standard(Params::nominal(), "vbox")).expect("drive").recording;
    let ay = truth.lat_acc_mps2.as_ref().unwrap();
    let r = truth.yaw_rate_radps.as_ref().unwrap();
    let names = "sats time lat long velocity heading height vert-vel Steering_Angle Lat_Acc Yaw_Rate";
    let mut vbo = format!(
        "File created on 24/12/2026 at 23:58:00\r\n\r\n[header]\r\nsatellites\r\ntime\r\nlatitude\r\nlongitude\r\nvelocity kmh\r\nheading\r\nheight\r\nvertical velocity kmh\r\nSteering_Angle\r\nLat_Acc\r\nYaw_Rate\r\n\r\n[channel units]\r\n- s min min km/h deg m km/h deg g deg/s\r\n\r\n[comments]\r\nGenerated by tests/logger_clocks.rs\r\n\r\n[column names]\r\n{names}\r\n\r\n[data]\r\n"
    );
    let mut csv = format!("{}\n,s,min,min,km/h,deg,m,km/h,deg,g,deg/s\n", names.replace(' ', ","));
    let start = 23.0 * 3600.0 + 58.0 * 60.0;
    for k in (0..truth.len()).step_by(2) {
        let t = start + truth.time_s[k];
        let tod = t % 86_400.0;
        let hhmmss = (tod / 3600.0).floor() * 10_000.0 + ((tod % 3600.0) / 60.0).floor() * 100.0 + tod % 60.0;
        let fields = [
            format!("{:.3}", truth.speed_mps[k] * 3.6),
            "090.00".to_string(),
            "+00012.00".to_string(),
            "+000.000".to_string(),
            format!("{:+.2}", truth.steer_angle_rad[k].to_degrees()),
            format!("{:+.4}", ay[k] / 9.80665),
            format!("{:+.3}", r[k].to_degrees()),
        ];
        vbo.push_str(&format!("009 {hhmmss:09.2} +02252.12345 -00007.54321 {}\r\n", fields.join(" ")));
        csv.push_str(&format!("9,{t:.2},2252.12345,-7.54321,{}\n", fields.join(",")));
    }
    let opts = ImportOptions { fix_sign: true, ..ImportOptions::default() };
    let a = import_bytes(vbo.as_bytes(), "drive.vbo", &opts).expect("vbo");
    let b = import_bytes(csv.as_bytes(), "drive.csv", &opts).expect("csv");
    assert_eq!(a.kind, steertune::data::import::InputKind::Vbo);
    let (ra, rb) = (&a.recording, &b.recording);
    assert_eq!(ra.len(), rb.len());
    assert_eq!(ra.len(), truth.len().div_ceil(2), "every row one sample, across midnight");
    for k in 0..ra.len() {
        // The VBOX clock restarts its day at midnight; the CSV's runs on.
        let (ta, tb) = (ra.time_s[k] - ra.time_s[0], rb.time_s[k] - rb.time_s[0]);
        assert!((ta - tb).abs() < 1e-6, "time {ta} against {tb}");
        assert!((ra.speed_mps[k] - rb.speed_mps[k]).abs() < 1e-9);
        assert!((ra.steer_angle_rad[k] - rb.steer_angle_rad[k]).abs() < 1e-9);
        assert!((ra.steer_angle_rad[k] - truth.steer_angle_rad[2 * k]).abs() < 0.006f64.to_radians());
    }
    for (x, y) in [(&ra.lat_acc_mps2, &rb.lat_acc_mps2), (&ra.yaw_rate_radps, &rb.yaw_rate_radps)] {
        let (x, y) = (x.as_ref().expect("mapped"), y.as_ref().expect("mapped"));
        assert!(x.iter().zip(y).all(|(p, q)| (p - q).abs() < 1e-9));
    }
}
