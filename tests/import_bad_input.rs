//! Bad measured input: each problem is one sentence naming the file and the place, never a panic,
//! nothing silently dropped; and arbitrary or mutated bytes never panic the CAN, DBC and
//! expression parsers or the importer.

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use steertune::data::import::{import, import_bytes, ImportOptions};
use steertune::data::signal_map::Expr;
use steertune::data::{for_each_frame, Dbc};

fn rav4() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/measured/rav4-2017")
}

fn dbc_opts() -> ImportOptions {
    ImportOptions { dbc: Some(rav4().join("toyota_2017.dbc")), ..ImportOptions::default() }
}

/// The first `n` lines of the RAV4 log.
fn head(n: usize) -> String {
    let text = std::fs::read_to_string(rav4().join("rav4_2018-08-02_seg40.log")).unwrap();
    text.lines().take(n).map(|l| format!("{l}\n")).collect()
}

fn err(bytes: &str, opts: &ImportOptions) -> String {
    import_bytes(bytes.as_bytes(), "drive.log", opts).unwrap_err().to_string()
}

fn with_map(maps: &[&str]) -> ImportOptions {
    let mut o = dbc_opts();
    o.maps = maps.iter().map(|m| ImportOptions::parse_map(m).unwrap()).collect();
    o
}

#[test]
fn a_can_log_without_a_dbc_says_what_is_missing() {
    let e = err(&head(50), &ImportOptions::default());
    assert!(e.starts_with("drive.log: ") && e.contains("--dbc"), "{e}");
}

#[test]
fn a_dbc_that_does_not_parse_names_its_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.dbc");
    std::fs::write(
        &bad,
        "VERSION \"\"\n\nBU_: A\n\nBO_ 37 X: 8 A\n SG_ A : 3|12@0- (1.5,0) [-500|500] \"deg\" A\n SG_ B 39|4@0- (0.1,0)\n",
    )
    .unwrap();
    let e = err(&head(50), &ImportOptions { dbc: Some(bad.clone()), ..ImportOptions::default() });
    assert!(e.starts_with(&format!("{}: line 7: column", bad.display())), "{e}");
}

#[test]
fn unknown_and_ambiguous_signal_names_list_the_candidates() {
    let e = err(&head(2000), &with_map(&["steer_angle_deg=STEER_ANGEL"]));
    assert!(e.contains("\"STEER_ANGEL\" is not in") && e.contains("STEER_ANGLE_SENSOR.STEER_ANGLE"), "{e}");
    let e = err(&head(2000), &with_map(&["steer_angle_deg=STEER_ANGLE"]));
    assert!(e.contains("STEER_ANGLE_SENSOR.STEER_ANGLE") && e.contains("STEER_TORQUE_SENSOR.STEER_ANGLE"), "{e}");
    let e = err(&head(2000), &with_map(&["lat_acc_mps2=KINEMATICS.ACCEL_Y*KINEMATICS.YAW_RATE"]));
    assert!(e.contains("multiplies two signals"), "{e}");
}

#[test]
fn a_signal_without_frames_in_the_log_is_named() {
    // LKAS_HUD is in the DBC but this car's powertrain bus does not carry it.
    let e = err(&head(2000), &with_map(&["yaw_rate_dps=LKAS_HUD.BARRIERS"]));
    assert!(e.contains("LKAS_HUD.BARRIERS") && e.contains("no frames"), "{e}");
}

#[test]
fn lines_that_are_not_frames_are_counted_and_the_rest_loads() {
    let mut log = head(3000);
    log.insert_str(log.find('\n').unwrap() + 1, "this is not a frame\n");
    let imp = import_bytes(log.as_bytes(), "drive.log", &dbc_opts()).unwrap();
    let note = imp.notes.iter().find(|n| n.contains("not CAN frames")).expect("a note on the skipped line");
    assert!(note.contains("skipped 1 line") && note.contains("line 2"), "{note}");
    assert!(imp.recording.len() > 100);
}

#[test]
fn short_frames_and_time_going_backwards_are_reported_with_their_line() {
    let lines: Vec<String> = head(3000).lines().map(str::to_string).collect();
    let mut out = Vec::new();
    let mut shortened = 0;
    for (i, l) in lines.iter().enumerate() {
        // Every tenth angle frame cut to 4 bytes (conflicts with the DBC's 8).
        if l.contains(" 025#") && i % 10 == 0 {
            out.push(l[..l.len() - 8].to_string());
            shortened += 1;
        } else {
            out.push(l.clone());
        }
    }
    // A KINEMATICS frame repeated with an earlier time at the end.
    let k = lines.iter().find(|l| l.contains(" 024#")).unwrap().clone();
    out.push(k);
    let text = out.join("\n") + "\n";
    let opts = with_map(&["steer_angle_deg=STEER_ANGLE_SENSOR.STEER_ANGLE+STEER_ANGLE_SENSOR.STEER_FRACTION"]);
    let imp = import_bytes(text.as_bytes(), "drive.log", &opts).unwrap();
    let all = imp.notes.join("\n");
    assert!(shortened > 0);
    assert!(all.contains(&format!("{shortened} frames of STEER_ANGLE_SENSOR (0x25) have 4 bytes where the DBC says 8")), "{all}");
    assert!(all.contains("too short"), "{all}");
    assert!(all.contains("do not advance in time") && all.contains(&format!("line {}", out.len())), "{all}");
}

#[test]
fn mapping_files_and_map_flags_are_checked() {
    assert!(ImportOptions::parse_map("steer_angle=X").unwrap_err().contains("unknown channel \"steer_angle\""));
    assert!(ImportOptions::parse_map("nonsense").unwrap_err().contains("CHANNEL=EXPR"));
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("m.json");
    std::fs::write(&f, "{\"lat_acc_g\": {\"source\": \"A\"},\n \"speedo\": {\"source\": \"B\"}}").unwrap();
    let e = steertune::data::signal_map::SignalMapping::load(&f).unwrap_err().to_string();
    assert!(e.contains("m.json") && e.contains("\"speedo\""), "{e}");
    std::fs::write(&f, "{\"lat_acc_g\": {\"source\": \"A\",\n}").unwrap();
    let e = steertune::data::signal_map::SignalMapping::load(&f).unwrap_err().to_string();
    assert!(e.contains("m.json: line 2"), "{e}");
    let mut o = dbc_opts();
    o.invert.push("rudder".into());
    assert!(import(&rav4().join("rav4_2018-08-02_seg40.log"), &o).unwrap_err().to_string().contains("--invert \"rudder\""));
}

fn mutate(base: &[u8], edits: &[(usize, u8)]) -> Vec<u8> {
    let mut b = base.to_vec();
    for &(p, c) in edits {
        if b.is_empty() {
            break;
        }
        let i = p % b.len();
        if c % 3 == 0 {
            b.remove(i);
        } else {
            b[i] = c;
        }
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic_the_parsers(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let _ = for_each_frame(&bytes, "f.log", |_| true);
        let text = String::from_utf8_lossy(&bytes);
        let _ = Dbc::parse(&text, "f.dbc");
        let _ = Expr::parse(&text, &[]);
        let _ = import_bytes(&bytes, "f.bin", &ImportOptions::default());
    }

    #[test]
    fn mutated_logs_dbcs_and_csvs_never_panic(edits in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..12), which in 0usize..6) {
        match which {
            0 => {
                let log = mutate(head(400).as_bytes(), &edits);
                let _ = import_bytes(&log, "m.log", &dbc_opts());
            }
            1 => {
                let dbc = std::fs::read(rav4().join("toyota_2017.dbc")).unwrap();
                let _ = Dbc::parse(&String::from_utf8_lossy(&mutate(&dbc, &edits)), "m.dbc");
            }
            // A PCAN trace 2.1 with its columns line.
            4 => {
                let trc = ";$FILEVERSION=2.1\n;$STARTTIME=43314.5\n;$COLUMNS=N,O,T,B,I,d,R,L,D\n      1       0.100 DT 1 0260 Rx - 8    08 FF FB 00 00 00 18 84\n      2       0.200 FD 1 0260 Rx - 9    08 FF FB 00 00 00 18 84 00 00 00 00\n      3       0.300 ER 1 - Rx - 5    00 00 08 00 00\n";
                let _ = import_bytes(&mutate(trc.as_bytes(), &edits), "m.trc", &dbc_opts());
            }
            // A VBOX file (its sections, a clock past midnight).
            2 => {
                let vbo = "File created on 24/12/2026 at 23:59:59\n\n[header]\nsatellites\ntime\nvelocity kmh\n\n[channel units]\n- s km/h deg g\n[column names]\nsats time velocity Steering_Angle Lat_Acc\n[data]\n008 235959.90 050.00 +001.5 0.10\n008 000000.00 050.10 +001.6 0.11\n008 000000.00 050.20 +002.0 0.12\n008 000000.10 050.20 +002.0 0.12\n";
                let _ = import_bytes(&mutate(vbo.as_bytes(), &edits), "m.vbo", &ImportOptions { fix_sign: true, ..ImportOptions::default() });
            }
            // A logger's clock: laps that restart it, a repeated and a backward stamp.
            3 => {
                let csv = "Lap,Elapsed Time (ms),Speed (MPH),Steering Angle (deg),Lateral Acceleration (m/s^2),Yaw Rate (rad/s)\n0,0,30,1,0.1,0.01\n0,24,30,1.1,0.2,0.012\n0,24,30,1.1,0.2,0.012\n0,23,30,1.2,0.25,0.013\n1,0,30,1.3,0.3,0.014\n1,25,31,1.4,0.3,0.015\n";
                let _ = import_bytes(&mutate(csv.as_bytes(), &edits), "m.csv", &ImportOptions { fix_sign: true, ..ImportOptions::default() });
            }
            _ => {
                let csv = "time_s,steer_angle_deg,lat_accel_mps2_left_pos,Speed (MPH),yaw_rate_deg_s\n0,1,0.1,30,1\n0.01,1.1,0.2,30,1.2\n0.02,1.2,0.25,30,1.3\n";
                let _ = import_bytes(&mutate(csv.as_bytes(), &edits), "m.csv", &ImportOptions::default());
            }
        }
    }
}
