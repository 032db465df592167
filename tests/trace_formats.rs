//! A PCAN-View trace of the measured RAV4 minute reads to the same recording as its candump log
//! (issue 30). The traces are written here from the candump log as PCAN-View writes them (its
//! published trace format: version 1.1, `N) OFFSET_MS Rx ID DLC BYTES`, offsets to 0.1 ms; version
//! 2.1, the fields its `$COLUMNS` line names, offsets to 1 us), and imported with the same DBC.
//! Expected: the same span and, at the same instants, the same values: within a hundredth of
//! each signal's quantum for 2.1 (the log's microseconds kept), within one and a half for 1.1
//! (its 0.1 ms may choose another time base, read between the log's samples).

use std::path::{Path, PathBuf};

use steertune::data::import::{import_bytes, ImportOptions};
use steertune::data::Recording;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/measured/rav4-2017")
}

/// The candump log's frames: (time s, id hex, data hex).
fn frames() -> Vec<(f64, String, String)> {
    let text = std::fs::read_to_string(dir().join("rav4_2018-08-02_seg40.log")).expect("the RAV4 log");
    text.lines()
        .filter_map(|l| {
            let (t, rest) = l.strip_prefix('(')?.split_once(')')?;
            let frame = rest.split_whitespace().nth(1)?;
            let (id, data) = frame.split_once('#')?;
            Some((t.parse().ok()?, id.to_string(), data.to_string()))
        })
        .collect()
}

fn bytes(data: &str) -> String {
    (0..data.len() / 2).map(|i| &data[2 * i..2 * i + 2]).collect::<Vec<_>>().join(" ")
}

fn trace(version: &str) -> String {
    let f = frames();
    let t0 = f[0].0;
    let mut out = format!(";$FILEVERSION={version}\n;$STARTTIME=43314.53\n");
    if version.starts_with('2') {
        out.push_str(";$COLUMNS=N,O,T,B,I,d,R,L,D\n;\n");
    } else {
        out.push_str(
            ";   Message Number\n;   |         Time Offset (ms)\n;---+--   ----+----  --+--  ----+---  +  -+ -- -- -- -- -- -- --\n",
        );
    }
    for (n, (t, id, data)) in f.iter().enumerate() {
        let ms = (t - t0) * 1e3;
        let id = if id.len() > 3 { format!("{:0>8}", id) } else { format!("{:0>4}", id) };
        let len = data.len() / 2;
        if version.starts_with('2') {
            out.push_str(&format!("{:>7} {ms:13.3} DT 1 {id} Rx - {len}    {}\n", n + 1, bytes(data)));
        } else {
            out.push_str(&format!("{:>6}) {ms:11.1}  Rx     {id:>8}  {len}  {}\n", n + 1, bytes(data)));
        }
    }
    out
}

fn read(text: &[u8], name: &str) -> Recording {
    let opts = ImportOptions { dbc: Some(dir().join("toyota_2017.dbc")), fix_sign: true, ..ImportOptions::default() };
    import_bytes(text, name, &opts).unwrap_or_else(|e| panic!("{name}: {e}")).recording
}

fn at(x: &[f64], t: &[f64], when: f64) -> f64 {
    let k = t.partition_point(|&s| s <= when).clamp(1, t.len() - 1);
    let f = ((when - t[k - 1]) / (t[k] - t[k - 1])).clamp(0.0, 1.0);
    x[k - 1] + f * (x[k] - x[k - 1])
}

/// `a` (a trace) against `b` (the candump log), both on their recordings' times from the span's
/// start: the same duration and sample rate, and each channel of `a` against `b` at the same
/// instant within `share` of its quantum (RMS), `b` interpolated at `a`'s instants.
fn same(a: &Recording, b: &Recording, t_first: f64, share: f64, what: &str) {
    let span = |r: &Recording| r.time_s[r.len() - 1] - r.time_s[0];
    assert!((span(a) - span(b)).abs() < 0.05, "{what}: {} s against {} s", span(a), span(b));
    assert!(a.len().abs_diff(b.len()) <= b.len() / 100 + 2, "{what}: {} samples against {}", a.len(), b.len());
    // Tolerances: a fraction of each signal's quantum on this car's bus (speed 0.01 km/h, angle
    // 0.1 deg in its fine part, ACCEL_Y about 0.03 m/s^2, yaw rate 0.25 deg/s).
    let channels: [(&str, &[f64], &[f64], f64); 4] = [
        ("speed", &a.speed_mps, &b.speed_mps, 0.01 / 3.6),
        ("angle", &a.steer_angle_rad, &b.steer_angle_rad, 0.1f64.to_radians()),
        ("lateral acceleration", a.lat_acc_mps2.as_ref().unwrap(), b.lat_acc_mps2.as_ref().unwrap(), 0.03),
        ("yaw rate", a.yaw_rate_radps.as_ref().unwrap(), b.yaw_rate_radps.as_ref().unwrap(), 0.25f64.to_radians()),
    ];
    // Each recording's times count from its first sample (`time_origin_s` in its frames' clock):
    // the trace's clock starts at its first frame, the log's is the frames' own.
    let origin = |r: &Recording| r.meta("time_origin_s").and_then(|v| v.parse::<f64>().ok()).expect("time origin");
    let shift = origin(a) + t_first - origin(b);
    let tb_rel: Vec<f64> = b.time_s.iter().map(|t| t - shift).collect();
    let ta = 0.0;
    for (name, x, y, quantum) in channels {
        let d = (0..a.len()).map(|k| (x[k] - at(y, &tb_rel, a.time_s[k] - ta)).powi(2)).sum::<f64>() / a.len() as f64;
        eprintln!("{what}: {name} RMS difference {:.3} quanta", d.sqrt() / quantum);
        assert!(d.sqrt() <= share * quantum, "{what}: {name} differs by {} RMS, more than {share} of its quantum {quantum}", d.sqrt());
    }
}

#[test]
fn pcan_traces_1_1_and_2_1_read_as_the_candump_log() {
    let log = std::fs::read(dir().join("rav4_2018-08-02_seg40.log")).unwrap();
    let reference = read(&log, "seg40.log");
    for v in ["2.1", "1.1"] {
        let t = trace(v);
        // 2.1 keeps the log's microseconds: the same samples. 1.1's 0.1 ms may choose another
        // signal's frames as the time base, and the log is then read between its samples: a
        // jumpy signal (the accelerometer moves by quanta from frame to frame) differs by about
        // one quantum there.
        let share = if v == "2.1" { 0.01 } else { 1.5 };
        same(&read(t.as_bytes(), &format!("seg40_{v}.trc")), &reference, frames()[0].0, share, v);
    }
}
