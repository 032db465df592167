//! Hostile inputs: each case that once crashed, hung, exhausted memory, touched what it
//! should not or was accepted silently, rebuilt by a small generator. Every command ends with exit
//! 0 or a one-sentence error, within 20 s, under a 1 GB address-space limit, with no panic; device
//! nodes and symlink targets stay intact.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use steertune::data::import::{import_bytes, ImportOptions};
use steertune::data::Dbc;

/// Address-space limit of the child processes, KiB (1 GiB).
const MEMORY_LIMIT_KIB: u64 = 1 << 20;

struct Run {
    code: Option<i32>,
    stderr: String,
    stdout: String,
    elapsed: Duration,
}

/// Runs steertune with `args` under the memory limit (`ulimit -v` through sh).
fn steertune(args: &[&str]) -> Run {
    let t = Instant::now();
    let out = Command::new("sh")
        .arg("-c")
        // On Linux the limit must hold; elsewhere, where `ulimit -v` may be unsupported, the
        // command runs without it.
        .arg(format!("ulimit -v {MEMORY_LIMIT_KIB} {} exec \"$0\" \"$@\"", if cfg!(target_os = "linux") { "&&" } else { "2>/dev/null;" }))
        .arg(env!("CARGO_BIN_EXE_steertune"))
        .args(args)
        .output()
        .expect("run steertune");
    Run {
        code: out.status.code(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        elapsed: t.elapsed(),
    }
}

/// Exit 1 or 2 with one error line, no panic, no allocation failure, within 20 s.
fn refused(args: &[&str]) -> String {
    let r = steertune(args);
    let what = format!("steertune {}: exit {:?}, {:.1} s\n{}", args.join(" "), r.code, r.elapsed.as_secs_f64(), r.stderr);
    assert!(matches!(r.code, Some(1) | Some(2)), "{what}");
    assert!(!r.stderr.contains("panicked") && !r.stderr.contains("memory allocation"), "{what}");
    assert!(r.elapsed < Duration::from_secs(20), "{what}");
    let line = r.stderr.lines().find(|l| l.starts_with("error")).unwrap_or_else(|| panic!("an error line: {what}")).to_string();
    line
}

fn ok(args: &[&str]) -> Run {
    let r = steertune(args);
    assert_eq!(r.code, Some(0), "steertune {}: {}", args.join(" "), r.stderr);
    assert!(r.elapsed < Duration::from_secs(20));
    r
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rav4() -> PathBuf {
    root().join("assets/measured/rav4-2017")
}

fn demo_run() -> PathBuf {
    root().join("assets/demo/demo-hatch-1330/run1/synth_b35_v25.csv")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

// ---- output paths ----------------------------------------------------------------------------

#[cfg(unix)]
#[test]
fn a_device_node_as_out_is_refused_and_stays_a_device() {
    use std::os::unix::fs::FileTypeExt;
    let dev = Path::new("/dev/null");
    for args in [
        vec!["simulate", "--speed", "30", "--cone-distance", "35", "--out", "/dev/null"],
        vec!["export", "--format", "json", "--out", "/dev/null"],
    ] {
        let e = refused(&args);
        assert!(e.contains("/dev/null") && e.contains("character device"), "{e}");
        assert!(std::fs::metadata(dev).unwrap().file_type().is_char_device(), "/dev/null is still a device");
    }
}

#[cfg(unix)]
#[test]
fn a_symlink_as_out_is_kept_and_its_target_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("target.json");
    std::fs::write(&target, "old").unwrap();
    let link = dir.path().join("link.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    ok(&["export", "--format", "json", "--out", s(&link)]);
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link stays a link");
    let text = std::fs::read_to_string(&target).unwrap();
    assert!(text.contains("steertune-preset"), "the target holds the new preset: {text}");
    let mut names: Vec<String> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    names.sort();
    assert_eq!(names, ["link.json", "target.json"], "no temp file is left");
}

// ---- values ------------------------------------------------------------------------------------

/// The part of a clap error after the option: the same for every command refusing the same value.
fn reason(e: &str) -> String {
    e.rsplit(": ").next().unwrap().to_string()
}

#[test]
fn values_are_refused_where_they_are_parsed_with_ranges_and_units() {
    let e = refused(&["simulate", "--speed", "0.001", "--cone-distance", "35"]);
    assert!(e.contains("km/h") && e.contains("[1, 360]"), "{e}");
    let e = refused(&["gsa", "--method", "morris", "--samples", "401"]);
    assert!(e.contains("at most 400"), "{e}");
    let e = refused(&["gsa", "--bootstrap", "10000000"]);
    assert!(e.contains("100000"), "{e}");
    let e = refused(&["plot", "--view", "course", "--width", "1000000", "--out", "x.png"]);
    assert!(e.contains("px"), "{e}");
    for v in ["-1", "NaN"] {
        let e = refused(&["replay", s(&demo_run()), "--out", "x.csv", &format!("--smoothing-hz={v}")]);
        assert!(e.contains("Hz") || e.contains("not a finite number"), "{e}");
    }
    // The same value, refused the same way by every command that takes it.
    let a = refused(&["simulate", "--speed", "30", "--cone-distance", "35", "--cone-offset=-3"]);
    let b = refused(&["gsa", "--cone-offset=-3"]);
    assert_eq!(reason(&a), reason(&b), "{a}\n{b}");
    assert!(a.contains("(0, 20] m"), "{a}");
    let a = refused(&["events", s(&demo_run()), "--min-speed=-10"]);
    let b = refused(&["metrics", s(&demo_run()), "--min-speed=-10"]);
    assert_eq!(reason(&a), reason(&b), "{a}\n{b}");
    assert!(a.contains("km/h"), "{a}");
}

#[test]
fn a_bound_outside_the_physical_range_names_the_range() {
    let e = refused(&["fit", s(&demo_run()), "--bound", "pinion_radius=1:2"]);
    assert!(e.contains("pinion_radius") && e.contains("physical range ["), "{e}");
}

#[test]
fn a_speed_cannot_be_inverted() {
    let e = refused(&["metrics", s(&demo_run()), "--invert", "speed"]);
    assert!(e.contains("never negative"), "{e}");
}

// ---- bounded reading ---------------------------------------------------------------------------

#[cfg(unix)]
#[test]
fn endless_files_are_refused_at_a_stated_limit() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("drive.log");
    std::fs::write(&log, "(1.000000) can0 0B4#0000000000000000\n").unwrap();
    let fmu = dir.path().join("x.fmu");
    for (args, limit) in [
        (vec!["metrics", "/dev/zero"], "512 MB"),
        (vec!["simulate", "--speed", "30", "--cone-distance", "35", "--preset", "/dev/zero"], "16 MB"),
        (vec!["metrics", s(&log), "--dbc", "/dev/zero"], "16 MB"),
        (vec!["metrics", s(&demo_run()), "--mapping", "/dev/zero"], "16 MB"),
        (vec!["gsa", "--merge", "/dev/zero"], "64 MB"),
        (vec!["export-fmu", "--binary", "linux64=/dev/zero", "--out", s(&fmu)], "64 MB"),
    ] {
        let e = refused(&args);
        assert!(e.contains("larger than") && e.contains(limit), "{}: {e}", args.join(" "));
    }
    assert!(!fmu.exists());
}

#[test]
fn a_program_is_not_packed_as_the_model_library() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("x.fmu");
    let ls = if Path::new("/bin/ls").exists() { PathBuf::from("/bin/ls") } else { demo_run() };
    let e = refused(&["export-fmu", "--binary", &format!("linux64={}", ls.display()), "--out", s(&fmu)]);
    assert!(e.contains("not an FMI model library"), "{e}");
    assert!(!fmu.exists());
}

#[test]
fn a_sparse_2_gb_csv_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.csv");
    std::fs::File::create(&big).unwrap().set_len(2 << 30).unwrap();
    let e = refused(&["metrics", s(&big)]);
    assert!(e.contains("larger than 512 MB"), "{e}");
}

// ---- time stamps -------------------------------------------------------------------------------

/// A canonical recording of `n` rows at 100 Hz, then one row at `last_t` s.
fn stray_row_csv(n: usize, last_t: f64) -> String {
    let mut t = String::from("# steertune-recording: 1\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g,steer_torque_nm\n");
    for i in 0..n {
        let x = i as f64 * 0.01;
        t.push_str(&format!("{x},50,{},{},{}\n", 10.0 * (3.0 * x).sin(), 0.1 * (3.0 * x).sin(), (3.0 * x).sin()));
    }
    t.push_str(&format!("{last_t},50,0,0,0\n"));
    t
}

#[test]
fn a_stamp_days_ahead_is_a_gap_refused_in_a_sentence_not_gigabytes() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("stray.csv");
    std::fs::write(&p, stray_row_csv(20, 2.5e6)).unwrap();
    // A stamp days ahead is a gap no grid spans (issue 34): the run's metrics need one stretch.
    let e = refused(&["metrics", s(&p)]);
    assert!(e.contains("stray.csv") && e.contains("gap of 2499999.8 s"), "metrics: {e}");
}

/// The first `n` lines of the RAV4 candump log.
fn rav4_head(n: usize) -> Vec<String> {
    let text = std::fs::read_to_string(rav4().join("rav4_2018-08-02_seg40.log")).unwrap();
    text.lines().take(n).map(str::to_string).collect()
}

#[test]
fn a_candump_frame_a_million_seconds_ahead_is_dropped_not_the_frames_after_it() {
    let mut lines = rav4_head(20_000);
    // Move one speed frame (0x0B4) in the middle 1e6 s ahead.
    let k = lines.iter().enumerate().skip(10_000).find(|(_, l)| l.contains(" 0B4#")).unwrap().0;
    let close = lines[k].find(')').unwrap();
    let t: f64 = lines[k][1..close].parse().unwrap();
    lines[k] = format!("({:.6}{}", t + 1e6, &lines[k][close..]);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("ahead.log");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let dbc = rav4().join("toyota_2017.dbc");
    let r = steertune(&["metrics", s(&p), "--dbc", s(&dbc)]);
    assert!(!r.stderr.contains("panicked") && !r.stderr.contains("memory allocation"), "{}", r.stderr);
    assert!(r.elapsed < Duration::from_secs(20));
    // The stray frame is dropped with a note; the frames after it are kept, so the drive reads.
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    assert!(r.stderr.contains("SPEED.SPEED are stamped more than 60 s ahead") && !r.stderr.contains("do not advance"), "{}", r.stderr);
    assert!(r.stdout.contains("ahead.log"), "{}", r.stdout);
}

fn opts() -> ImportOptions {
    ImportOptions { dbc: Some(rav4().join("toyota_2017.dbc")), ..ImportOptions::default() }
}

#[test]
fn reversed_or_zero_candump_stamps_are_named_as_time_stamps() {
    let lines = rav4_head(5000);
    let reversed: Vec<String> = {
        let mut times: Vec<String> = lines.iter().map(|l| l[..l.find(')').unwrap() + 1].to_string()).collect();
        times.reverse();
        lines.iter().zip(&times).map(|(l, t)| format!("{t}{}", &l[l.find(')').unwrap() + 1..])).collect()
    };
    let zero: Vec<String> = lines.iter().map(|l| format!("(0.000000){}", &l[l.find(')').unwrap() + 1..])).collect();
    for (name, log) in [("reversed", reversed), ("zero", zero)] {
        let text = log.join("\n") + "\n";
        let e = import_bytes(text.as_bytes(), "drive.log", &opts()).unwrap_err().to_string();
        assert!(e.contains("time stamps") && !e.contains("channel is mapped"), "{name}: {e}");
    }
}

// ---- CSV ---------------------------------------------------------------------------------------

#[test]
fn a_header_of_250000_columns_imports_fast() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wide.csv");
    let n = 250_000;
    let mut text = String::from("# steertune-recording: 1\ntime_s,speed_kmh,steer_angle_deg,lat_acc_g");
    for i in 0..n {
        text.push_str(&format!(",c{i}"));
    }
    text.push('\n');
    for r in 0..3 {
        text.push_str(&format!("{},50,{r},0.0{r}", r as f64 * 0.01));
        text.push_str(&",0".repeat(n));
        text.push('\n');
    }
    std::fs::write(&p, text).unwrap();
    let out = dir.path().join("out.csv");
    let r = steertune(&["import", s(&p), "--out", s(&out)]);
    assert!(r.elapsed < Duration::from_secs(20), "{:.1} s", r.elapsed.as_secs_f64());
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    // The canonical reader checks the same header, and still finds a repeated column, at once.
    let text = std::fs::read_to_string(&p).unwrap();
    let t = Instant::now();
    assert!(steertune::data::parse_canonical(text.as_bytes(), "wide.csv").is_ok());
    let dup = text.replacen(",c249999", ",C7", 1);
    let e = steertune::data::parse_canonical(dup.as_bytes(), "wide.csv").map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("repeats column 12"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(10), "{:.1} s", t.elapsed().as_secs_f64());
}

// ---- plausibility ------------------------------------------------------------------------------

#[test]
fn a_checksum_is_never_taken_as_the_steering_angle() {
    let dbc = std::fs::read_to_string(rav4().join("toyota_2017.dbc")).unwrap();
    // The DBC without any STEER_ANGLE signal.
    let without: String = dbc.lines().filter(|l| !l.trim_start().starts_with("SG_ STEER_ANGLE ")).map(|l| format!("{l}\n")).collect();
    assert!(!without.contains("SG_ STEER_ANGLE "));
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("no_angle.dbc");
    std::fs::write(&p, without).unwrap();
    let log = rav4_head(20_000).join("\n") + "\n";
    let o = ImportOptions { dbc: Some(p), ..ImportOptions::default() };
    match import_bytes(log.as_bytes(), "drive.log", &o) {
        Err(e) => assert!(e.to_string().contains("steer"), "{e}"),
        Ok(imp) => {
            for (ch, m) in &imp.mapping.channels {
                let up = m.source.to_ascii_uppercase();
                assert!(!up.contains("CHECKSUM") && !up.contains("COUNTER"), "{ch} <- {}", m.source);
            }
        }
    }
}

#[test]
fn a_lone_raw_byte_is_not_99_percent_sure() {
    use steertune::data::propose::propose;
    use steertune::data::{Signal, SignalSet};
    let mut set = SignalSet::new("t");
    let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.01).collect();
    set.signals.push(Signal {
        name: "STEER_POS".into(),
        group: "STEERING".into(),
        unit: "deg".into(),
        comment: String::new(),
        time_s: t.clone(),
        values: (0..200).map(|i| (i * 37 % 256) as f64).collect(),
        resolution: Some(1.0),
    });
    let m = propose(&set);
    let c = m.channels.values().next().expect("proposed");
    assert!(c.confidence <= 0.3 + 1e-12, "{} {}", c.confidence, c.reason);
    assert!(c.reason.contains("0-255"), "{}", c.reason);
}

#[test]
fn a_dbc_signal_outside_its_message_is_an_error_naming_it() {
    let dbc = "VERSION \"\"\n\nBU_: A\n\nBO_ 37 ANGLE: 8 A\n SG_ WIDE : 64|8@1+ (1,0) [0|0] \"deg\" A\n";
    let e = Dbc::parse(dbc, "t.dbc").map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("ANGLE.WIDE") && e.contains("does not fit"), "{e}");
    // Motorola: start bit 7 is the first bit; 64 bits from there fit, 65 do not.
    let ok = "VERSION \"\"\n\nBU_: A\n\nBO_ 37 M: 8 A\n SG_ S : 7|64@0+ (1,0) [0|0] \"\" A\n";
    assert!(Dbc::parse(ok, "t.dbc").is_ok());
    let ok = "VERSION \"\"\n\nBU_: A\n\nBO_ 37 M: 8 A\n SG_ S : 0|16@0+ (1,0) [0|0] \"\" A\n";
    assert!(Dbc::parse(ok, "t.dbc").is_ok(), "Motorola from bit 0 runs into bytes 1 and 2");
    // Motorola from bit 56 (byte 7, bit 0) runs on past byte 7.
    let bad = "VERSION \"\"\n\nBU_: A\n\nBO_ 37 M: 8 A\n SG_ S : 56|16@0+ (1,0) [0|0] \"\" A\n";
    let e = Dbc::parse(bad, "t.dbc").map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("M.S") && e.contains("Motorola"), "{e}");
    // The real DBC still reads.
    let real = std::fs::read_to_string(rav4().join("toyota_2017.dbc")).unwrap();
    assert!(Dbc::parse(&real, "toyota_2017.dbc").is_ok());
}

// ---- FMU ---------------------------------------------------------------------------------------

#[test]
fn the_fmu_refuses_a_huge_step_at_once_and_names_an_out_of_range_input() {
    use steertune::export::interface::VR_VEHICLE_SPEED;
    use steertune::export::slave::Slave;
    let mut sl = Slave::new(steertune::model::Params::nominal()).unwrap();
    sl.enter_initialization().unwrap();
    let e = sl.set_real(&[VR_VEHICLE_SPEED], &[1000.0]).unwrap_err();
    assert!(e.error && e.message.contains("input vehicle_speed") && !e.message.contains("unstable"), "{}", e.message);
    sl.set_real(&[VR_VEHICLE_SPEED], &[20.0]).unwrap();
    sl.exit_initialization().unwrap();
    for h in [1e6, 1e9, 1e300] {
        let t = Instant::now();
        let e = sl.do_step(0.0, h).unwrap_err();
        assert!(t.elapsed() < Duration::from_millis(100));
        assert!(e.error && e.message.contains("largest step"), "{}", e.message);
    }
    // The instance is intact: an ordinary step still works.
    sl.do_step(0.0, 0.01).unwrap();
}

// ---- MDF4 ----------------------------------------------------------------------------------------

/// The deflate fixture with its first data group's data replaced by a DZ block that declares
/// `org_len` inflated bytes over `comp_len` bytes of stream (zeros: it is refused before any of it
/// is inflated).
fn mdf4_with_big_dz(org_len: u64, comp_len: usize) -> Vec<u8> {
    let mut b = std::fs::read(root().join("tests/fixtures/mdf4/deflate.mf4")).unwrap();
    let dz = b.windows(4).enumerate().find(|(i, w)| i % 8 == 0 && *w == b"##DZ").unwrap().0 as u64;
    let dg = (0..b.len() - 48)
        .step_by(8)
        .find(|&i| &b[i..i + 4] == b"##DG" && u64::from_le_bytes(b[i + 40..i + 48].try_into().unwrap()) == dz)
        .expect("a data group linking the DZ block");
    while !b.len().is_multiple_of(8) {
        b.push(0);
    }
    let at = b.len() as u64;
    b.extend_from_slice(b"##DZ\0\0\0\0");
    b.extend_from_slice(&(48 + comp_len as u64).to_le_bytes());
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(b"DT\0\0");
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&org_len.to_le_bytes());
    b.extend_from_slice(&(comp_len as u64).to_le_bytes());
    b.resize(b.len() + comp_len, 0);
    b[dg + 40..dg + 48].copy_from_slice(&at.to_le_bytes());
    b
}

#[test]
fn a_dz_block_inflating_beyond_the_budget_is_refused_before_it_allocates() {
    // 1.6 GB declared over 1.6 MB of stream: within deflate's 1032:1, beyond the 256 MB budget.
    let b = mdf4_with_big_dz(1_600_000_000, 1_600_000);
    let t = Instant::now();
    let e = steertune::data::read_mdf4(&b, "bomb.mf4").map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("bomb.mf4") && e.contains("##DZ") && e.contains("256 MB"), "{e}");
    assert!(t.elapsed() < Duration::from_secs(1));
    // The same through the command, under the memory limit.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bomb.mf4");
    std::fs::write(&p, &b).unwrap();
    let e = refused(&["metrics", s(&p)]);
    assert!(e.contains("256 MB"), "{e}");
}

/// The multi-rate fixture with its algebraic conversion's formula replaced by `formula`.
fn mdf4_with_formula(formula: &str) -> Vec<u8> {
    let mut b = std::fs::read(root().join("tests/fixtures/mdf4/multi_rate.mf4")).unwrap();
    let u64_at = |b: &[u8], i: usize| u64::from_le_bytes(b[i..i + 8].try_into().unwrap());
    let cc = (0..b.len() - 32)
        .step_by(8)
        .find(|&i| {
            &b[i..i + 4] == b"##CC" && {
                let links = u64_at(&b, i + 16) as usize;
                links >= 5 && b.get(i + 24 + 8 * links) == Some(&3)
            }
        })
        .expect("an algebraic conversion");
    while !b.len().is_multiple_of(8) {
        b.push(0);
    }
    let at = b.len() as u64;
    let mut text = formula.as_bytes().to_vec();
    text.push(0);
    while !text.len().is_multiple_of(8) {
        text.push(0);
    }
    b.extend_from_slice(b"##TX\0\0\0\0");
    b.extend_from_slice(&(24 + text.len() as u64).to_le_bytes());
    b.extend_from_slice(&0u64.to_le_bytes());
    b.extend_from_slice(&text);
    b[cc + 24 + 32..cc + 24 + 40].copy_from_slice(&at.to_le_bytes());
    b
}

#[test]
fn deep_and_long_formulas_neither_overflow_the_stack_nor_load() {
    for f in [format!("{}X", "-".repeat(30_000)), format!("X{}", "^X".repeat(30_000)), format!("X{}", "+X".repeat(1_000_000))] {
        let b = mdf4_with_formula(&f);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("formula.mf4");
        std::fs::write(&p, &b).unwrap();
        // In a child process: a stack overflow would abort it, not this test.
        let r = steertune(&["import", s(&p), "--out", s(&dir.path().join("out.csv"))]);
        assert!(!r.stderr.contains("overflow") && !r.stderr.contains("panicked"), "{}", r.stderr);
        assert!(matches!(r.code, Some(0) | Some(1)), "{:?}: {}", r.code, r.stderr);
        assert!(r.elapsed < Duration::from_secs(20));
        // In-process: the channel is skipped with a warning that quotes only the formula's start.
        let set = steertune::data::read_mdf4(&b, "formula.mf4").unwrap();
        let w = set.warnings.join("\n");
        assert!(w.contains("cannot be read") && w.len() < 10_000, "{}", &w[..w.len().min(300)]);
    }
    // A sane formula in the same place still converts.
    assert!(steertune::data::read_mdf4(&mdf4_with_formula("X * 2 + 1"), "ok.mf4").is_ok());
}

/// The same width in a logger export (no canonical header): every column is a signal, the
/// proposal scores each, and the complete ones are kept as extras with unique names, in linear
/// time.
#[test]
fn a_logger_csv_of_250000_columns_imports_fast() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wide_logger.csv");
    let n = 250_000;
    let mut text = String::from("Time,Vehicle Speed,Steering Angle,Lateral Acc");
    for i in 0..n {
        // Every tenth name repeats an earlier one in another case, so unique names must be made.
        text.push_str(&if i % 10 == 0 { format!(",C{}", i / 10) } else { format!(",c{i}") });
    }
    text.push_str("\ns,km/h,deg,g");
    text.push_str(&",".repeat(n));
    text.push('\n');
    for r in 0..3 {
        text.push_str(&format!("{},50,{},0.0{}", r as f64 * 0.01, r as f64 * 0.7 - 0.4, r + 1));
        text.push_str(&",0".repeat(n));
        text.push('\n');
    }
    std::fs::write(&p, text).unwrap();
    let out = dir.path().join("out.csv");
    let r = steertune(&["import", s(&p), "--out", s(&out)]);
    assert!(r.elapsed < Duration::from_secs(30), "{:.1} s", r.elapsed.as_secs_f64());
    assert_eq!(r.code, Some(0), "{}", r.stderr);
}
