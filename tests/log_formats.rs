//! Vector BLF and MATLAB MAT-files (issue 30), read against files other implementations wrote
//! (`tools/make_blf_mat_fixtures.py`: python-can's BLF writer, SciPy's `savemat`):
//! - a BLF file of one of each object kind reads frame for frame as python-can reads it;
//! - the RAV4's first 4 s as BLF, in plain and in zlib-compressed containers, read to the same
//!   recording as the candump log they were written from (the same frames; BLF's nanosecond
//!   stamps against the log's microseconds, so the same samples within a millionth of each signal's
//!   range);
//! - one drive as three MAT layouts (variables, a struct with units in its field names, Simulink's
//!   structure with time) reads to the recording of its CSV, to rounding.

use std::path::PathBuf;

use steertune::data::import::{import_bytes, ImportOptions, InputKind};
use steertune::data::Recording;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn fixture(rel: &str) -> Vec<u8> {
    std::fs::read(root().join("tests/fixtures").join(rel)).expect("fixture")
}

/// 2018-08-02 00:00 UTC, the day the candump clock counts seconds of (as the script).
const DAY: f64 = 1_533_168_000.0;

#[test]
fn a_blf_file_reads_frame_for_frame_as_python_can_reads_it() {
    let bytes = fixture("blf/mixed.blf");
    let json: serde_json::Value = serde_json::from_slice(&fixture("blf/mixed.json")).unwrap();
    let mut got = Vec::new();
    let stats = steertune::data::for_each_frame(&bytes, "mixed.blf", |f| {
        got.push((f.time_s, f.iface.to_string(), f.id, f.extended, f.data.to_vec()));
        true
    })
    .expect("a BLF file");
    let want = json["frames"].as_array().unwrap();
    assert_eq!(got.len(), want.len(), "{stats:?}");
    for (g, w) in got.iter().zip(want) {
        assert!((g.0 - w["time_s"].as_f64().unwrap()).abs() < 1e-6, "time {} against {}", g.0, w["time_s"]);
        assert_eq!(g.1, w["channel"].as_u64().unwrap().to_string());
        assert_eq!(u64::from(g.2), w["id"].as_u64().unwrap());
        assert_eq!(g.3, w["extended"].as_bool().unwrap());
        let data: Vec<u8> = w["data"].as_array().unwrap().iter().map(|b| b.as_u64().unwrap() as u8).collect();
        assert_eq!(g.4, data);
    }
    assert_eq!(stats.non_data as u64, json["non_data"].as_u64().unwrap(), "the remote and the error frame");
    assert_eq!(stats.skipped_lines, 0);
}

fn rav4_dir() -> PathBuf {
    root().join("assets/measured/rav4-2017")
}

/// The candump log's first 4 s on the drive's date, as the script wrote them to BLF.
fn rav4_first_seconds() -> String {
    let text = std::fs::read_to_string(rav4_dir().join("rav4_2018-08-02_seg40.log")).unwrap();
    let mut t0 = None;
    let mut out = String::new();
    for line in text.lines() {
        let (t, rest) = line.strip_prefix('(').and_then(|l| l.split_once(')')).expect("a candump line");
        let t: f64 = t.parse().unwrap();
        if t - *t0.get_or_insert(t) >= 4.0 {
            break;
        }
        out.push_str(&format!("({:.6}){rest}\n", t + DAY));
    }
    out
}

fn read(bytes: &[u8], name: &str) -> (Recording, InputKind) {
    let opts = ImportOptions { dbc: Some(rav4_dir().join("toyota_2017.dbc")), fix_sign: true, ..ImportOptions::default() };
    let imp = import_bytes(bytes, name, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    (imp.recording, imp.kind)
}

fn channels(r: &Recording) -> Vec<(&'static str, Vec<f64>)> {
    let mut c = vec![("time", r.time_s.clone()), ("speed", r.speed_mps.clone()), ("angle", r.steer_angle_rad.clone())];
    for (name, v) in [("lat_acc", &r.lat_acc_mps2), ("yaw_rate", &r.yaw_rate_radps)] {
        c.push((name, v.clone().unwrap_or_else(|| panic!("{name} mapped"))));
    }
    // The RAV4's torque is in raw counts, the generated drive's in Nm.
    let raw = r.extra.iter().find(|(n, _)| n == "steer_torque_raw").map(|(_, v)| v);
    let torque = r.steer_torque_nm.as_ref().or(raw).expect("a torque");
    c.push(("torque", torque.clone()));
    c
}

#[test]
fn the_rav4_seconds_as_blf_read_to_their_candump_recording() {
    let (want, _) = read(rav4_first_seconds().as_bytes(), "rav4.log");
    let span = want.time_s[want.len() - 1] - want.time_s[0];
    assert!(span > 3.9, "4 s of the drive: {span}");
    for name in ["rav4_4s_plain.blf", "rav4_4s_zlib.blf"] {
        let (got, kind) = read(&fixture(&format!("blf/{name}")), name);
        assert_eq!(kind, InputKind::CanLog);
        assert_eq!(got.len(), want.len(), "{name}");
        for ((n, g), (_, w)) in channels(&got).into_iter().zip(channels(&want)) {
            let range = w.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-9);
            let worst = g.iter().zip(&w).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(worst <= 1e-6 * range, "{name}: {n} differs by {worst} (range {range})");
        }
        assert!((got.time_s[0] - want.time_s[0]).abs() < 1e-5, "{name}: the start on the drive's date");
    }
}

/// The drive's CSV and each MAT layout of it.
#[test]
fn one_drive_as_three_mat_layouts_reads_to_its_csv() {
    let opts = ImportOptions { fix_sign: true, ..ImportOptions::default() };
    let csv = import_bytes(&fixture("mat/drive.csv"), "drive.csv", &opts).expect("the csv");
    let want = csv.recording;
    assert_eq!(want.len(), 1000, "20 s at 50 Hz");
    for name in ["drive_vectors.mat", "drive_struct.mat", "drive_signals.mat"] {
        let imp = import_bytes(&fixture(&format!("mat/{name}")), name, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(imp.kind, InputKind::Mat);
        let got = imp.recording;
        assert!(imp.mapping.channels.len() == 5, "{name}: every channel proposed by its name: {:?}", imp.mapping.channels.keys());
        // The Simulink file's angle at 100 Hz may give a finer time base: compare at the CSV's times.
        let at = |x: &[f64], t: &[f64], when: f64| -> f64 {
            let k = t.partition_point(|&v| v < when - 1e-9).min(t.len() - 1);
            x[k]
        };
        for ((n, g), (_, w)) in channels(&got).into_iter().zip(channels(&want)) {
            let range = w.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-9);
            let worst = want.time_s.iter().zip(&w).map(|(&t, &v)| (at(&g, &got.time_s, t) - v).abs()).fold(0.0, f64::max);
            assert!(worst <= 1e-9 * range.max(1.0), "{name}: {n} differs by {worst} (range {range})");
        }
    }
}

#[test]
fn a_mat_file_names_what_it_leaves_out() {
    let opts = ImportOptions::default();
    let imp = import_bytes(&fixture("mat/drive_vectors.mat"), "d.mat", &opts).unwrap();
    assert!(imp.notes.iter().all(|n| !n.contains("car")), "a text variable is no signal and no problem: {:?}", imp.notes);
    let mut v73 = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Fri Dec 25 12:00:00 2026 HDF5 schema 1.00 .".to_vec();
    v73.resize(600, 0);
    let e = import_bytes(&v73, "new.mat", &opts).unwrap_err().to_string();
    assert!(e.starts_with("new.mat: a MAT-file of version 7.3 is an HDF5 file") && e.contains("-v7"), "{e}");
}

#[path = "shared/format_folder.rs"]
mod format_folder;

/// `report DIR` on a folder of every format reads each recording once (the window's test reads
/// the same folder, `tests/gui/files.rs`).
#[test]
fn report_reads_a_folder_of_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let files = format_folder::write(dir.path());
    let listing = steertune::data::files::expand(&[dir.path().to_path_buf()]);
    assert!(listing.problems.is_empty(), "{listing:?}");
    let paths = listing.files;
    let mut names: Vec<String> = paths.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    names.sort();
    let mut want: Vec<String> = format_folder::FILES.iter().map(|s| s.to_string()).collect();
    want.sort();
    assert_eq!(names, want, "the walk lists every recording and nothing else");
    let out = dir.path().join("report.html");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_steertune"))
        .args(["report", dir.path().to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
    assert!(run.status.success(), "{stderr}");
    assert!(stdout.contains("7 recording(s)"), "{stdout}");
    let html = std::fs::read_to_string(&out).unwrap();
    for f in &files {
        let name = f.file_name().unwrap().to_string_lossy();
        assert!(html.contains(name.as_ref()), "the report names {name}");
    }
}
