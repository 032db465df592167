//! A folder holding one recording in each format the readers take (issue 30): the generated drive
//! as CSV, VBOX and MAT-file, the measured RAV4's first seconds as candump, BLF (python-can's) and
//! PCAN trace with their DBC beside, and an MDF4 file asammdf wrote. Shared by the command-line
//! test (`tests/log_formats.rs`) and the window's (`tests/gui/files.rs`).

use std::path::{Path, PathBuf};

/// The file names, one per format.
pub const FILES: [&str; 7] = ["drive.csv", "drive.vbo", "drive.mat", "rav4.log", "rav4.blf", "rav4.trc", "rav4.mf4"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The drive's CSV as a VBOX file: UTC `HHMMSS.SS` times from 10:00, the CSV's columns by name.
fn vbo_of(csv: &str) -> String {
    let mut out = String::from(
        "File created on 25/12/2026 at 10:00:00\r\n\r\n[header]\r\nsatellites\r\ntime\r\nvelocity kmh\r\nSteering_Angle\r\nLat_Acc\r\nYaw_Rate\r\n\r\n\
         [channel units]\r\n- s km/h deg m/s^2 deg/s\r\n\r\n[column names]\r\nsats time velocity Steering_Angle Lat_Acc Yaw_Rate\r\n\r\n[data]\r\n",
    );
    for line in csv.lines().skip(1) {
        let f: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        let t = 36_000.0 + f[0];
        let hhmmss = (t / 3600.0).floor() * 10_000.0 + ((t % 3600.0) / 60.0).floor() * 100.0 + t % 60.0;
        out.push_str(&format!("009 {hhmmss:09.2} {:.3} {:+.3} {:+.4} {:+.3}\r\n", f[1], f[2], f[3], f[4]));
    }
    out
}

/// Candump lines as a PCAN-View trace, version 2.1 (offsets in ms from the first frame).
fn trc_of(candump: &str) -> String {
    let mut out = String::from(";$FILEVERSION=2.1\n;$STARTTIME=43314.53\n;$COLUMNS=N,O,T,B,I,d,R,L,D\n;\n");
    let mut t0 = None;
    for (n, l) in candump.lines().enumerate() {
        let (t, rest) = l.strip_prefix('(').and_then(|l| l.split_once(')')).unwrap();
        let t: f64 = t.parse().unwrap();
        let ms = (t - *t0.get_or_insert(t)) * 1e3;
        let (id, data) = rest.split_whitespace().nth(1).unwrap().split_once('#').unwrap();
        let bytes: Vec<&str> = (0..data.len() / 2).map(|i| &data[2 * i..2 * i + 2]).collect();
        let id = if id.len() > 3 { format!("{id:0>8}") } else { format!("{id:0>4}") };
        out.push_str(&format!("{:>7} {ms:13.3} DT 1 {id} Rx - {}    {}\n", n + 1, bytes.len(), bytes.join(" ")));
    }
    out
}

/// Writes the folder into `dir` and returns the paths of its recordings.
pub fn write(dir: &Path) -> Vec<PathBuf> {
    let fixtures = root().join("tests/fixtures");
    let rav4 = root().join("assets/measured/rav4-2017");
    let csv = std::fs::read_to_string(fixtures.join("mat/drive.csv")).unwrap();
    let log = std::fs::read_to_string(rav4.join("rav4_2018-08-02_seg40.log")).unwrap();
    // The RAV4's first 4 s, as in the BLF fixture.
    let t0: f64 = log[1..log.find(')').unwrap()].parse().unwrap();
    let head: String =
        log.lines().take_while(|l| l[1..l.find(')').unwrap()].parse::<f64>().unwrap() - t0 < 4.0).map(|l| format!("{l}\n")).collect();
    std::fs::write(dir.join("drive.csv"), &csv).unwrap();
    std::fs::write(dir.join("drive.vbo"), vbo_of(&csv)).unwrap();
    std::fs::copy(fixtures.join("mat/drive_struct.mat"), dir.join("drive.mat")).unwrap();
    std::fs::write(dir.join("rav4.log"), &head).unwrap();
    std::fs::copy(fixtures.join("blf/rav4_4s_zlib.blf"), dir.join("rav4.blf")).unwrap();
    std::fs::write(dir.join("rav4.trc"), trc_of(&head)).unwrap();
    std::fs::copy(fixtures.join("mdf4/rav4_decoded.mf4"), dir.join("rav4.mf4")).unwrap();
    std::fs::copy(rav4.join("toyota_2017.dbc"), dir.join("toyota_2017.dbc")).unwrap();
    std::fs::write(dir.join("README.md"), "not a recording").unwrap();
    FILES.iter().map(|f| dir.join(f)).collect()
}
