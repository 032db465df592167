//! `steertune bench`: figures of the hot paths (closed loop, metrics, replay, CSV read, CAN
//! import, the Table 8 sweep, fit and diagnosis), printed, never asserted. The README's table
//! comes from a release build of this command.

pub mod figures;
pub mod mdf4;

use std::time::Instant;

use clap::Args;
use serde_json::{json, Value};

use super::out::print_json;
use crate::data;
use crate::metrics;
use crate::model::{Model, Params};
use crate::sim::{self, Course, ReplayInput, SimConfig};

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[arg(long)]
    pub json: bool,
    /// Repetitions of each timed run (the median is reported).
    #[arg(long, default_value_t = 15)]
    pub reps: usize,
    /// Only the CAN-import figure (an hour of candump log decoded with its DBC).
    #[arg(long)]
    pub can_only: bool,
    /// Only the closed-loop figures (one run at 10 and 50 km/h, the window's metrics-vs-speed
    /// refresh, the Table 8 sweep, the Sobol study), each the minimum over `reps` (the sweeps: over
    /// three; the study: one), for measuring on a shared machine.
    #[arg(long)]
    pub closed_loop_only: bool,
    /// Only the fit and diagnosis figures (synthetic torque runs, and a car at the limit without
    /// a torque channel through the default path, 2 and 10 minutes).
    #[arg(long)]
    pub diagnose_only: bool,
}

fn median_time(reps: usize, mut f: impl FnMut()) -> f64 {
    let mut ts: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    ts.sort_by(f64::total_cmp);
    ts[ts.len() / 2]
}

fn min_time(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps.max(1))
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The full Table 8 sweep (12 parameters x 6 levels x 5 speeds x 2 cone distances + nominals) on
/// `threads` threads: (seconds, runs).
fn sweep_time(p: &Params, threads: usize) -> Result<(f64, usize), String> {
    use crate::analysis::sensitivity::{run_sweep, SweepConfig};
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
    let t0 = Instant::now();
    let t = pool
        .install(|| run_sweep(p, &SweepConfig::default(), &|_, _| {}, &std::sync::atomic::AtomicBool::new(false)))
        .map_err(|e| e.to_string())?;
    Ok((t0.elapsed().as_secs_f64(), t.rows.len() + t.nominal.len()))
}

/// What the window's metrics-vs-speed view recomputes after a parameter change on the bundled
/// demo crossover (`app::jobs::run_course`, posted by `App::post_course` with the nominal
/// preset): the closed-loop curves at the car's cone distances and the view's speeds, the
/// comparison with the car's runs, and the course view's run, on the worker pool the window uses
/// (one thread short of the machine). Seconds, or None without the bundled demo.
fn metrics_speed_refresh(p: &Params, reps: usize) -> Result<Option<f64>, String> {
    use crate::analysis::{evaluate, tune};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/demo/demo-crossover-1730");
    let mut files: Vec<std::path::PathBuf> = Vec::new();
    for run in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
        for f in std::fs::read_dir(run.path()).into_iter().flatten().flatten() {
            if f.path().extension().is_some_and(|e| e == "csv") {
                files.push(f.path());
            }
        }
    }
    if files.is_empty() {
        return Ok(None);
    }
    files.sort();
    let recs: Vec<data::Recording> =
        files.iter().map(|f| data::read_recording(f).map(|r| r.recording).map_err(|e| e.to_string())).collect::<Result<_, _>>()?;
    let (runs, _) = tune::car_runs(&recs)?;
    let mut bs: Vec<f64> = runs.iter().map(|r| r.cone_distance_m).collect();
    bs.sort_by(f64::total_cmp);
    bs.dedup_by(|a, b| (*a - *b).abs() < 0.5);
    let (a0, b0, v0) = (runs[0].cone_offset_m, runs[0].cone_distance_m, runs[0].metrics.mean_speed_kmh.max(5.0));
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get()).saturating_sub(1).max(1);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| e.to_string())?;
    let cfg = SimConfig::default();
    let t = min_time(reps, || {
        pool.install(|| {
            evaluate::evaluate_grid(p, 3.0, &bs, &crate::plot::figures::CURVE_SPEEDS_KMH, &cfg).expect("curves");
            tune::compare(p, &runs, &cfg).expect("comparison");
            evaluate::evaluate_course(p, &Course::new(a0, b0), v0, &cfg).expect("course run");
        })
    });
    Ok(Some(t))
}

/// `--closed-loop-only`.
fn closed_loop_figures(reps: usize) -> Result<Value, String> {
    let p = Params::nominal();
    let (cfg, course) = (SimConfig::default(), Course::paper(35.0));
    let run50 = min_time(reps, || {
        sim::simulate_course(&p, &course, 50.0 / 3.6, &cfg).expect("nominal run");
    });
    let run10 = min_time(reps, || {
        sim::simulate_course(&p, &course, 10.0 / 3.6, &cfg).expect("nominal run");
    });
    let refresh = metrics_speed_refresh(&p, reps)?;
    let mut sweep_all = f64::INFINITY;
    let mut sweep_one = f64::INFINITY;
    let mut runs = 0;
    for _ in 0..3 {
        let (t, n) = sweep_time(&p, rayon::current_num_threads())?;
        sweep_all = sweep_all.min(t);
        runs = n;
        sweep_one = sweep_one.min(sweep_time(&p, 1)?.0);
    }
    let m = figures::gsa()?;
    let (sobol, sobol_runs) = (m["gsa_sobol_paper_50kmh_s"].clone(), m["gsa_sobol_paper_50kmh_runs"].clone());
    Ok(json!({
        "closed_loop_50kmh_b35_min_ms": run50 * 1e3,
        "closed_loop_10kmh_b35_min_ms": run10 * 1e3,
        "metrics_speed_refresh_demo_crossover_min_ms": refresh.map(|t| t * 1e3),
        "sweep_table8_runs": runs,
        "sweep_table8_all_threads_min_s": sweep_all,
        "sweep_table8_one_thread_min_s": sweep_one,
        "gsa_sobol_paper_50kmh_runs": sobol_runs,
        "gsa_sobol_paper_50kmh_s": sobol,
        "threads": rayon::current_num_threads(),
    }))
}

pub fn cmd_bench(a: BenchArgs) -> Result<(), String> {
    if a.closed_loop_only {
        print_figures(&closed_loop_figures(a.reps)?, a.json);
        return Ok(());
    }
    if a.diagnose_only {
        print_figures(&Value::Object(figures::fit_and_diagnose()?), a.json);
        return Ok(());
    }
    let can = can_import_figures()?;
    if a.can_only {
        print_figures(&can, a.json);
        return Ok(());
    }
    let p = Params::nominal();
    let cfg = SimConfig::default();
    let course = Course::paper(35.0);
    let run50 = median_time(a.reps, || {
        sim::simulate_course(&p, &course, 50.0 / 3.6, &cfg).expect("nominal run");
    });
    let run10 = median_time(a.reps, || {
        sim::simulate_course(&p, &course, 10.0 / 3.6, &cfg).expect("nominal run");
    });
    let metrics50 = median_time(a.reps, || {
        let run = sim::simulate_course(&p, &course, 50.0 / 3.6, &cfg).expect("nominal run");
        metrics::of_course_run(&run).expect("metrics");
    }) - run50;
    // A 20 s recording at 100 Hz: a closed-loop run resampled to the paper's logger.
    let mut rec = sim::simulate_course(&p, &course, 50.0 / 3.6, &cfg).map_err(|e| e.to_string())?.to_recording("bench");
    let n = 2001.min(rec.len());
    rec.time_s.truncate(n);
    for v in [&mut rec.speed_mps, &mut rec.steer_angle_rad].into_iter().chain(rec.lat_acc_mps2.as_mut()) {
        v.truncate(n);
    }
    rec.steer_torque_nm = rec.steer_torque_nm.map(|mut v| {
        v.truncate(n);
        v
    });
    rec.yaw_rate_radps = None;
    rec.extra.clear();
    rec.metadata.retain(|(k, _)| !k.starts_with("metric_window"));
    let model = Model::new(&p).map_err(|e| e.to_string())?;
    let input = ReplayInput::from_recording(&rec, sim::replay::ANGLE_SMOOTHING_HZ).map_err(|e| e.to_string())?;
    let replay = median_time(a.reps, || {
        sim::replay(&model, &input).expect("replay");
    });
    // Reading 1,000,000 rows.
    let dir = std::env::temp_dir().join(format!("steertune-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let big = dir.join("million.csv");
    {
        let mut s = String::with_capacity(40_000_000);
        s.push_str("# steertune-recording: 1\n# car: bench\ntime_s,speed_kmh,steer_angle_deg,steer_torque_nm,lat_acc_g\n");
        for i in 0..1_000_000u64 {
            let t = i as f64 * 0.01;
            s.push_str(&format!("{t:.2},50.0,{:.2},{:.3},{:.4}\n", 20.0 * (0.3 * t).sin(), 2.0 * (0.3 * t).sin(), 0.3 * (0.3 * t).sin()));
        }
        std::fs::write(&big, s).map_err(|e| e.to_string())?;
    }
    let read = median_time(3, || {
        data::read_recording(&big).expect("bench file");
    });
    let _ = std::fs::remove_dir_all(&dir);
    let (sweep_all, sweep_runs) = sweep_time(&p, rayon::current_num_threads())?;
    let (sweep_one, _) = sweep_time(&p, 1)?;
    let refresh = metrics_speed_refresh(&p, a.reps)?;
    let mut fig = json!({
        "sweep_table8_runs": sweep_runs,
        "sweep_table8_all_threads_s": sweep_all,
        "sweep_table8_one_thread_s": sweep_one,
        "closed_loop_50kmh_b35_ms": run50 * 1e3,
        "closed_loop_10kmh_b35_ms": run10 * 1e3,
        "metrics_of_one_run_ms": metrics50 * 1e3,
        "replay_20s_100hz_ms": replay * 1e3,
        "metrics_speed_refresh_demo_crossover_min_ms": refresh.map(|t| t * 1e3),
        "read_1m_rows_ms": read * 1e3,
        "threads": rayon::current_num_threads(),
    });
    // Fit and diagnosis, MDF4 reading, the Sobol study, the FMU, events, the report (figures.rs, mdf4.rs).
    if let Value::Object(m) = &mut fig {
        m.extend(figures::fit_and_diagnose()?);
        m.extend(mdf4::bench_figures()?);
        m.extend(figures::gsa()?);
        m.extend(figures::fmu(a.reps)?);
        m.extend(figures::drive_events()?);
        m.extend(figures::report()?);
        if let Value::Object(c) = can {
            m.extend(c);
        }
    }
    print_figures(&fig, a.json);
    Ok(())
}

fn print_figures(fig: &Value, json: bool) {
    if json {
        print_json(fig);
    } else {
        for (k, v) in fig.as_object().expect("object") {
            println!("{k:32} {v}");
        }
    }
}

/// One hour of CAN log: the bundled RAV4 minute repeated 60 times with shifted times (about 6
/// million frames), imported with its DBC and a proposed mapping.
fn can_import_figures() -> Result<Value, String> {
    let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/measured/rav4-2017");
    let (log, dbc) = (src.join("rav4_2018-08-02_seg40.log"), src.join("toyota_2017.dbc"));
    let Ok(minute) = std::fs::read_to_string(&log) else {
        return Ok(json!({ "can_import": "skipped: the bundled RAV4 log is not next to this build" }));
    };
    let mut hour = String::with_capacity(minute.len() * 61);
    for k in 0..60 {
        for line in minute.lines() {
            let Some((t, rest)) = line.strip_prefix('(').and_then(|l| l.split_once(')')) else { continue };
            let t: f64 = t.parse().map_err(|_| "bad bench line".to_string())?;
            hour.push_str(&format!("({:.6}){rest}\n", t + 60.0 * k as f64));
        }
    }
    let frames = hour.lines().count();
    let opts = data::import::ImportOptions { dbc: Some(dbc), ..Default::default() };
    let t0 = Instant::now();
    let imp = data::import::import_bytes(hour.as_bytes(), "hour.log", &opts).map_err(|e| e.to_string())?;
    let secs = t0.elapsed().as_secs_f64();
    Ok(json!({
        "can_import_1h_frames": frames,
        "can_import_1h_mb": hour.len() as f64 / 1e6,
        "can_import_1h_s": secs,
        "can_import_frames_per_s": frames as f64 / secs,
        "can_import_mb_per_s": hour.len() as f64 / 1e6 / secs,
        "can_import_1h_samples": imp.recording.len(),
    }))
}
