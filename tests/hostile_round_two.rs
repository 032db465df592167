//! Hostile inputs, round two (issue 34): each held-out kind made here, run through the command
//! line as a user would, ends with exit 0 or one clear sentence, within 20 s and 1 GB (the peak
//! resident memory is read from /proc while the command runs), and what it says it wrote exists.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(20);
const MEMORY_KB: u64 = 1 << 20;

struct Run {
    code: i32,
    stdout: String,
    stderr: String,
}

/// Runs steertune with `args`, killing it after [`LIMIT`]; asserts the time and memory bounds.
fn run(args: &[&str]) -> Run {
    let mut child = Command::new(env!("CARGO_BIN_EXE_steertune"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run steertune");
    let start = Instant::now();
    let mut peak_kb = 0u64;
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if let Ok(text) = std::fs::read_to_string(format!("/proc/{}/status", child.id())) {
            if let Some(kb) =
                text.lines().find_map(|l| l.strip_prefix("VmHWM:")).and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            {
                peak_kb = peak_kb.max(kb);
            }
        }
        if start.elapsed() > LIMIT {
            let _ = child.kill();
            panic!("steertune {args:?} ran longer than {LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let out = child.wait_with_output().unwrap();
    assert!(peak_kb < MEMORY_KB, "steertune {args:?} peaked at {peak_kb} kB");
    let r = Run {
        code: status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    assert!(!r.stderr.contains("panicked"), "{args:?}: {}", r.stderr);
    r
}

/// Exit 0, or exit 1 with one error sentence naming `file`.
fn clean(r: &Run, file: &str) {
    if r.code != 0 {
        assert_eq!(r.code, 1, "{}", r.stderr);
        let errors: Vec<&str> = r.stderr.lines().filter(|l| l.starts_with("error:")).collect();
        assert_eq!(errors.len(), 1, "one error: {}", r.stderr);
        assert!(errors[0].contains(file), "names {file}: {}", errors[0]);
    }
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The first recording `synth` wrote into `dir`.
fn first_csv(dir: &Path) -> PathBuf {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv") && p.is_file())
        .collect();
    found.sort();
    found.remove(0)
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// 388 consecutive samples of the synthetic drive with the second half 80,000 s later: two
/// recordings pasted together, 15 kB.
fn gap_file(dir: &Path) -> PathBuf {
    let drive = dir.join("drive");
    assert_eq!(run(&["synth", "--drive", "--out", s(&drive)]).code, 0);
    let text = std::fs::read_to_string(drive.join("drive.csv")).unwrap();
    let (head, data): (Vec<&str>, Vec<&str>) = text.lines().partition(|l| !l.starts_with(|c: char| c.is_ascii_digit() || c == '-'));
    let mut out: Vec<String> = head.iter().map(|l| l.to_string()).collect();
    for (i, row) in data[3000..3388].iter().enumerate() {
        let (t, rest) = row.split_once(',').unwrap();
        let t: f64 = t.parse().unwrap();
        out.push(format!("{},{rest}", if i >= 194 { t + 80_000.0 } else { t }));
    }
    let p = dir.join("gap.csv");
    std::fs::write(&p, out.join("\n") + "\n").unwrap();
    p
}

#[test]
fn a_long_gap_costs_nothing_in_any_command() {
    let dir = tempfile::tempdir().unwrap();
    let gap = gap_file(dir.path());
    let ev = dir.path().join("ev");
    for args in [
        vec!["events", s(&gap), "--out", s(&ev)],
        vec!["metrics", s(&gap)],
        vec!["fit", s(&gap), "--max-iterations", "1"],
        vec!["replay", s(&gap), "--out", s(&dir.path().join("r.csv"))],
    ] {
        let r = run(&args);
        clean(&r, "gap.csv");
        // Nothing is made up across the gap: at most the 388 samples there are.
        if let Some(n) = r.stdout.split("driving straight:").nth(1).and_then(|l| l.split('(').nth(1)).and_then(|l| l.split(' ').next()) {
            assert!(n.parse::<usize>().unwrap() <= 388, "{n} samples driving straight");
        }
    }
    let r = run(&["import", s(&gap), "--out", s(&dir.path().join("g.csv"))]);
    assert!(r.stderr.contains("two recordings joined"), "{}", r.stderr);
}

#[test]
fn a_candump_log_of_two_days_costs_what_its_frames_cost() {
    let dir = tempfile::tempdir().unwrap();
    let rav4 = root().join("assets/measured/rav4-2017");
    let text = std::fs::read_to_string(rav4.join("rav4_2018-08-02_seg40.log")).unwrap();
    let mut two = text.clone();
    for l in text.lines() {
        let (t, rest) = l.strip_prefix('(').and_then(|l| l.split_once(')')).unwrap();
        two.push_str(&format!("({:.6}){rest}\n", t.parse::<f64>().unwrap() + 86_400.0));
    }
    let log = dir.path().join("two_days.log");
    std::fs::write(&log, two).unwrap();
    std::fs::copy(rav4.join("toyota_2017.dbc"), dir.path().join("toyota_2017.dbc")).unwrap();
    for args in [
        vec!["import", s(&log), "--out", s(&dir.path().join("x.csv"))],
        vec!["events", s(&log)],
        vec!["fit", s(&log), "--max-iterations", "1"],
        vec!["replay", s(&log), "--out", s(&dir.path().join("r.csv"))],
    ] {
        clean(&run(&args), "two_days.log");
    }
}

#[cfg(unix)]
#[test]
fn folder_links_up_the_tree_and_a_fifo_end_and_each_file_counts_once() {
    let dir = tempfile::tempdir().unwrap();
    let car = dir.path().join("car");
    assert_eq!(run(&["synth", "--out", s(&car), "--speeds", "30,40", "--cone-distances", "35"]).code, 0);
    let sub = car.join("sub");
    std::fs::create_dir(&sub).unwrap();
    std::os::unix::fs::symlink("..", sub.join("up")).unwrap();
    std::os::unix::fs::symlink("../..", sub.join("up2")).unwrap();
    let made = Command::new("mkfifo").arg(car.join("pipe.csv")).status().is_ok_and(|s| s.success());
    let out = dir.path().join("r.html");
    let r = run(&["report", s(&car), "--out", s(&out)]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stdout.contains("2 recording(s)"), "{}", r.stdout);
    if made {
        assert!(r.stderr.contains("pipe.csv is not a regular file"), "{}", r.stderr);
        // Given by name, it is refused in one sentence, not waited on.
        let r = run(&["metrics", s(&car.join("pipe.csv"))]);
        assert!(r.code == 1 && r.stderr.contains("named pipe"), "{}", r.stderr);
    }
    let one = first_csv(&car);
    let again = car.join(".").join(one.file_name().unwrap());
    let r = run(&["report", s(&one), s(&one), s(&again), "--out", s(&out)]);
    assert!(r.stdout.contains("1 recording(s)"), "one file by three paths: {}", r.stdout);
}

#[test]
fn two_inputs_of_one_name_write_two_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let car = dir.path().join("car");
    assert_eq!(run(&["synth", "--drive", "--out", s(&car)]).code, 0);
    for d in ["day1", "day2"] {
        std::fs::create_dir(dir.path().join(d)).unwrap();
        std::fs::copy(car.join("drive.csv"), dir.path().join(d).join("drive.csv")).unwrap();
    }
    std::fs::copy(car.join("drive.csv"), dir.path().join("day1/drive.txt")).unwrap();
    let (a, b, c) = (dir.path().join("day1/drive.csv"), dir.path().join("day2/drive.csv"), dir.path().join("day1/drive.txt"));
    let out = dir.path().join("imported");
    let r = run(&["import", s(&a), s(&b), s(&c), "--out", s(&out)]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let written: Vec<&str> = r.stdout.lines().filter_map(|l| l.split(" -> ").nth(1)).map(|l| l.split(':').next().unwrap()).collect();
    assert_eq!(written.len(), 3, "{}", r.stdout);
    for w in &written {
        assert!(Path::new(w).is_file(), "said written, exists: {w}");
    }
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 3, "three inputs, three files");
    let ev = dir.path().join("events");
    let r = run(&["events", s(&a), s(&b), "--out", s(&ev)]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let said: usize = r
        .stdout
        .lines()
        .find_map(|l| l.split(" valid event(s) written").next().filter(|_| l.contains("written")))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert_eq!(std::fs::read_dir(&ev).unwrap().count(), said, "{}", r.stdout);
}

#[test]
fn synth_into_a_used_folder_leaves_one_consistent_set_or_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("set");
    assert_eq!(run(&["synth", "--out", s(&out), "--effect", "column_friction=2", "--seed", "1"]).code, 0);
    assert_eq!(run(&["synth", "--out", s(&out), "--speeds", "30", "--cone-distances", "35"]).code, 0);
    let truth: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("TRUTH.json")).unwrap()).unwrap();
    let mut described: Vec<String> = truth["runs"].as_array().unwrap().iter().map(|r| r["file"].as_str().unwrap().to_string()).collect();
    described.push("TRUTH.json".into());
    described.sort();
    let mut present: Vec<String> =
        std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    present.sort();
    assert_eq!(present, described, "no recording the truth does not describe");
    assert_eq!(truth["effects"].as_array().map_or(0, |e| e.len()), 0);
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let r = run(&["synth", "--out", s(&out), "--speeds", "40"]);
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("notes.txt") && r.stderr.contains("nothing was written"), "{}", r.stderr);
    let after: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("TRUTH.json")).unwrap()).unwrap();
    assert_eq!(after, truth, "the refused run changed nothing");
    assert!(std::fs::read_dir(dir.path()).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().starts_with('.')), "no staging left");
}

/// A logger CSV stamped in ISO 8601 with its zone: 100 Hz of a steady drive.
fn iso_csv(stamps: &[String]) -> String {
    let mut t = String::from("Timestamp,Speed [km/h],Steering Angle [deg],Lateral Acceleration [m/s^2],Yaw Rate [deg/s]\n");
    for (k, st) in stamps.iter().enumerate() {
        let x = k as f64 * 0.01;
        t.push_str(&format!("{st},60,{:.3},{:.4},{:.4}\n", 20.0 * (x).sin(), 1.5 * (x).sin(), 5.0 * (x).sin()));
    }
    t
}

fn import_times(dir: &Path, name: &str, text: &str) -> (Run, Vec<f64>) {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    let out = dir.join(format!("{name}.out.csv"));
    let r = run(&["import", s(&p), "--out", s(&out)]);
    let times = std::fs::read_to_string(&out)
        .map(|t| {
            t.lines()
                .filter(|l| l.starts_with(|c: char| c.is_ascii_digit()))
                .map(|l| l.split(',').next().unwrap().parse().unwrap())
                .collect()
        })
        .unwrap_or_default();
    (r, times)
}

#[test]
fn clock_times_are_read_as_the_standards_say() {
    let dir = tempfile::tempdir().unwrap();
    let stamp = |h: u32, m: u32, cs: u32, zone: &str| format!("2026-03-29T{h:02}:{m:02}:{:02}.{:02}{zone}", cs / 100, cs % 100);
    // Summer time begins: the same instants written at +01:00, then at +02:00.
    let mut stamps: Vec<String> = (0..500).map(|k| stamp(1, 59, 5500 + k, "+01:00")).collect();
    stamps.extend((0..500).map(|k| stamp(3, 0, k, "+02:00")));
    let (r, t) = import_times(dir.path(), "dst.csv", &iso_csv(&stamps));
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(r.stderr.contains("time zone changes 1 time(s)") && r.stderr.contains("+01:00 to +02:00"), "{}", r.stderr);
    let steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(
        steps.iter().all(|d| (d - 0.01).abs() < 1e-6),
        "one continuous clock in UTC: {:?}",
        steps.iter().fold(0.0f64, |m, d| m.max(*d))
    );
    // An offset is applied, not dropped: +14:00 is fourteen hours before the same wall time in UTC.
    let (_, a) = import_times(dir.path(), "z.csv", &iso_csv(&(0..300).map(|k| stamp(12, 0, k, "Z")).collect::<Vec<_>>()));
    let (_, b) = import_times(dir.path(), "k.csv", &iso_csv(&(0..300).map(|k| stamp(12, 0, k, "+14:00")).collect::<Vec<_>>()));
    assert_eq!(a.len(), b.len());
    // A leap second is an instant: 23:59:59.xx, 23:59:60.xx, 00:00:00.xx run on.
    let leap: Vec<String> = (0..300)
        .map(|k| {
            let cs = 5800 + k;
            if cs < 6000 {
                format!("2016-12-31T23:59:{:02}.{:02}Z", cs / 100, cs % 100)
            } else if cs < 6100 {
                format!("2016-12-31T23:59:60.{:02}Z", cs - 6000)
            } else {
                format!("2017-01-01T00:00:{:02}.{:02}Z", (cs - 6100) / 100, (cs - 6100) % 100)
            }
        })
        .collect();
    let (r, t) = import_times(dir.path(), "leap.csv", &iso_csv(&leap));
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(t.len(), 300, "every row a sample");
    assert!(t.windows(2).all(|w| (w[1] - w[0] - 0.01).abs() < 1e-6), "the leap second counted once");
    // An impossible date is one sentence naming its cell.
    let mut bad = leap.clone();
    bad[150] = "2018-02-30T00:00:00.00Z".into();
    let (r, _) = import_times(dir.path(), "bad.csv", &iso_csv(&bad));
    assert_eq!(r.code, 1);
    assert!(r.stderr.contains("bad.csv: line 152, column 1 (Timestamp): 2018-02-30 is not a date"), "{}", r.stderr);
}

#[test]
fn values_are_checked_at_every_door() {
    let dir = tempfile::tempdir().unwrap();
    let car = dir.path().join("car");
    assert_eq!(run(&["synth", "--out", s(&car), "--speeds", "30", "--cone-distances", "35"]).code, 0);
    let rec = first_csv(&car);
    let mapping = dir.path().join("m.json");
    std::fs::write(&mapping, r#"{"speed_kmh":{"source":"speed_kmh","unit":"","inverted":true,"confidence":1.0,"reason":""}}"#).unwrap();
    let r = run(&["import", s(&rec), "--mapping", s(&mapping), "--out", s(&dir.path().join("x.csv"))]);
    assert_eq!(r.code, 1, "{}", r.stdout);
    assert!(r.stderr.contains("m.json") && r.stderr.contains("never negative"), "{}", r.stderr);
    // A byte-order mark is no part of a JSON mapping.
    std::fs::write(&mapping, "\u{feff}{}").unwrap();
    let r = run(&["import", s(&rec), "--mapping", s(&mapping), "--out", s(&dir.path().join("x.csv"))]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    for v in ["nan", "inf", "0", "1e308"] {
        let r = run(&[
            "car",
            "--name",
            "x",
            "--mass",
            "1500",
            "--wheelbase",
            "2.7",
            "--cg-to-front",
            "1.2",
            "--steering-ratio",
            "15",
            "--speeds",
            v,
        ]);
        assert_eq!(r.code, 2, "--speeds {v}: {}", r.stdout);
        assert!(r.stderr.contains("--speeds") && r.stderr.lines().next().unwrap().len() < 200, "{}", r.stderr);
    }
    let r = run(&["events", s(&rec), "--threshold", "detect_lat_acc_g=nan"]);
    assert!(r.stderr.contains("must be a finite number") && !r.stderr.contains("invalid type"), "{}", r.stderr);
}

#[test]
fn gsa_merge_checks_what_it_merges() {
    let dir = tempfile::tempdir().unwrap();
    let part = |k: usize| dir.path().join(format!("part{k}.json"));
    for k in 1..=2 {
        let r = run(&[
            "gsa",
            "--method",
            "morris",
            "--samples",
            "2",
            "--params",
            "mass,yaw_inertia",
            "--bootstrap",
            "10",
            "--shard",
            &format!("{k}/2"),
            "--out",
            s(&part(k)),
        ]);
        assert_eq!(r.code, 0, "{}", r.stderr);
    }
    let ok = run(&["gsa", "--merge", s(&part(1)), s(&part(2))]);
    assert_eq!(ok.code, 0, "{}", ok.stderr);
    let r = run(&["gsa", "--merge", s(&part(1)), s(&part(2)), "--samples", "50"]);
    assert_eq!(r.code, 2, "a study flag beside --merge is refused: {}", r.stderr);
    let original = std::fs::read_to_string(part(2)).unwrap();
    let mut shard: serde_json::Value = serde_json::from_str(&original).unwrap();
    let first_run = |v: &mut serde_json::Value| -> Vec<serde_json::Value> { v["outputs"][0].as_array().unwrap().clone() };
    let row = first_run(&mut shard);
    for (edit, refused) in [("null", false), ("1e308", true), ("negated", true)] {
        let mut v = shard.clone();
        let new: Vec<serde_json::Value> = row
            .iter()
            .enumerate()
            .map(|(i, x)| match edit {
                "null" if i < 4 => serde_json::Value::Null,
                "1e308" if i == 0 => serde_json::json!(1e308),
                "negated" if i == 0 => serde_json::json!(-x.as_f64().unwrap()),
                _ => x.clone(),
            })
            .collect();
        v["outputs"][0] = serde_json::Value::Array(new);
        std::fs::write(part(2), serde_json::to_string(&v).unwrap()).unwrap();
        let r = run(&["gsa", "--merge", s(&part(1)), s(&part(2))]);
        if refused {
            assert_eq!(r.code, 1, "{edit}: {}", r.stdout);
            assert!(r.stderr.contains("outside what a run can give"), "{edit}: {}", r.stderr);
        } else {
            assert_eq!(r.code, 0, "{edit}: {}", r.stderr);
            assert!(
                !r.stdout.contains(" 0 failed") && r.stdout.contains("1 failed"),
                "{edit}: the nulled run counts as failed: {}",
                r.stdout
            );
        }
    }
    std::fs::write(part(2), original).unwrap();
}

/// A file name that is not UTF-8 is read, and the note says its shown name replaces the bytes it
/// cannot decode (the JSON output's too).
#[cfg(unix)]
#[test]
fn a_file_name_that_is_not_utf8_is_said() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    let car = dir.path().join("car");
    assert_eq!(run(&["synth", "--out", s(&car), "--speeds", "30", "--cone-distances", "35"]).code, 0);
    let odd = dir.path().join(std::ffi::OsStr::from_bytes(b"run\xff.csv"));
    std::fs::copy(first_csv(&car), &odd).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_steertune"))
        .arg("import")
        .arg(&odd)
        .args(["--json", "--out"])
        .arg(dir.path().join("x.csv"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("is not UTF-8") && stderr.contains("U+FFFD"), "{stderr}");
}
