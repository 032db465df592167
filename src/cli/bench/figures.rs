//! `steertune bench` figures of the analysis commands: fit and diagnosis (`analysis::fit`,
//! `analysis::diagnose`), the Sobol study (`analysis::gsa::study`), event segmentation
//! (`analysis::segments`), the report (`report::build`) and the FMU's `doStep` (`export::slave`).

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use serde_json::{json, Map, Value};

use crate::analysis::diagnose::{self, DiagnoseConfig};
use crate::analysis::events::{self, Thresholds};
use crate::analysis::fit::{self, FitConfig, FitData};
use crate::analysis::gsa::study::{self, Method, StudySpec};
use crate::analysis::segments;
use crate::cli::out::num;
use crate::data::{LoadReport, Recording};
use crate::export::interface::{VR_STEERING_WHEEL_ANGLE, VR_STEERING_WHEEL_TORQUE, VR_VEHICLE_SPEED};
use crate::export::slave::{Fail, Slave};
use crate::model::{Params, P};
use crate::plot::svg::{self, SvgOptions};
use crate::preset::Preset;
use crate::report::{self, ReportOptions};
use crate::synth::{self, SynthConfig};

/// One fit iteration and a whole diagnosis on eight synthetic runs (20-50 km/h, b = 35 and 55 m,
/// about 20 s each, column friction hidden and the base parameters moved a few percent from the
/// start).
pub fn fit_and_diagnose() -> Result<Map<String, Value>, String> {
    let mut truth = Params::nominal();
    for (p, f) in [(P::PinionRadius, 1.05), (P::YawInertia, 0.93), (P::AssistGain, 0.95), (P::SteerTrail, 1.08)] {
        truth[p] *= f;
    }
    truth[P::FrictionTorque] = 0.3;
    let recs = synth::generate(&SynthConfig::new(truth, "bench"))?;
    let seconds: f64 = recs.iter().map(|r| r.time_s[r.len() - 1] - r.time_s[0]).sum();
    let data = FitData::new(&recs).map_err(|e| e.to_string())?;
    let never = AtomicBool::new(false);
    let mut stamps = Vec::new();
    let res = fit::fit(&data, &Params::nominal(), &FitConfig::default(), &mut |_| stamps.push(Instant::now()), &never)
        .map_err(|e| e.to_string())?;
    let per_iteration = match (stamps.first(), stamps.last()) {
        (Some(a), Some(b)) if stamps.len() > 1 => (*b - *a).as_secs_f64() / (stamps.len() - 1) as f64,
        _ => f64::NAN,
    };
    let t0 = Instant::now();
    let d = diagnose::diagnose(&data, &Params::nominal(), &DiagnoseConfig::default(), &mut |_| {}, &never).map_err(|e| e.to_string())?;
    let diag = t0.elapsed().as_secs_f64();
    let (real_2, real_2_s, real_2_verdict) = real_car_diagnosis(2.0)?;
    let (real_10, real_10_s, _) = real_car_diagnosis(10.0)?;
    let mut m = highway_hour()?;
    m.insert("diagnose_limit_no_torque_data_s".into(), num(real_2));
    m.insert("diagnose_limit_no_torque_s".into(), num(real_2_s));
    m.insert("diagnose_limit_no_torque_verdict".into(), json!(real_2_verdict));
    m.insert("diagnose_limit_no_torque_long_data_s".into(), num(real_10));
    m.insert("diagnose_limit_no_torque_long_s".into(), num(real_10_s));
    m.insert("fit_runs".into(), json!(recs.len()));
    m.insert("fit_data_s".into(), num(seconds));
    m.insert("fit_iteration_s".into(), num(per_iteration));
    m.insert("fit_iterations".into(), json!(res.history.len().saturating_sub(1)));
    m.insert("diagnose_s".into(), num(diag));
    m.insert("diagnose_verdict".into(), json!(d.verdict));
    Ok(m)
}

/// The default diagnosis of a car at the limit without a torque channel, as a new user runs it
/// (`synth::limit`: saturation 0.7, b = 25-35 m), on about `minutes` of 100 Hz data. Returns the
/// seconds of data, the diagnosis's wall time and its verdict.
fn real_car_diagnosis(minutes: f64) -> Result<(f64, f64, Option<&'static str>), String> {
    let car = synth::limit::data_sheet();
    let sheet = car.preset.params;
    let truth = synth::limit::truth(&sheet, 0.7);
    let mut recs: Vec<Recording> = Vec::new();
    let mut seconds = 0.0;
    let mut seed = 1;
    'fill: loop {
        for r in synth::limit::logged(&truth, &[25.0, 30.0, 35.0], seed)? {
            if seconds >= 60.0 * minutes {
                break 'fill;
            }
            seconds += r.time_s[r.len() - 1] - r.time_s[0];
            recs.push(r);
        }
        seed += 1;
    }
    let t0 = Instant::now();
    let data = FitData::new(&recs).map_err(|e| e.to_string())?;
    let cfg = DiagnoseConfig {
        fit: FitConfig { free: Vec::new(), ..FitConfig::default() },
        given: Some(car.given()),
        ..DiagnoseConfig::default()
    };
    let d = diagnose::diagnose(&data, &sheet, &cfg, &mut |_| {}, &AtomicBool::new(false)).map_err(|e| e.to_string())?;
    Ok((seconds, t0.elapsed().as_secs_f64(), d.verdict))
}

/// The Sobol study on the paper car (12 Table 5 parameters, N = 1024, 50 km/h, b = 35 m:
/// 14,336 closed-loop runs) on all threads.
pub fn gsa() -> Result<Map<String, Value>, String> {
    let base = Params::nominal();
    let spec = StudySpec::new(&base, Method::Sobol { samples: 1024 }, vec![50.0], 1);
    let t0 = Instant::now();
    let r = study::run(&spec, &|_, _| {}, &AtomicBool::new(false)).map_err(|e| e.to_string())?;
    let mut m = Map::new();
    m.insert("gsa_sobol_paper_50kmh_runs".into(), json!(r.runs));
    m.insert("gsa_sobol_paper_50kmh_s".into(), json!(t0.elapsed().as_secs_f64()));
    Ok(m)
}

/// One hour of driving (the standard stitched drive repeated) segmented into events with their
/// validity, and each valid event's metrics (also `steertune events --bench`).
pub fn drive_events() -> Result<Map<String, Value>, String> {
    let d = synth::drive::generate_drive(&synth::drive::DriveConfig::standard(Params::nominal(), "bench"))?;
    let hour = synth::drive::repeat_to(&d.recording, 3600.0);
    let th = Thresholds::default();
    let mut best = (f64::INFINITY, f64::INFINITY, 0, 0);
    for _ in 0..3 {
        let t0 = Instant::now();
        let found = events::find_events(&hour, &th)?;
        let find = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let an = segments::analyse(&hour, &th)?;
        let all = t0.elapsed().as_secs_f64();
        best = (best.0.min(find), best.1.min(all), found.events.len(), an.valid_recordings().len());
    }
    let mut m = Map::new();
    m.insert("events_hour_samples".into(), json!(hour.len()));
    m.insert("events_hour_find_ms".into(), num(1e3 * best.0));
    m.insert("events_hour_find_and_metrics_ms".into(), num(1e3 * best.1));
    m.insert("events_hour_events".into(), json!(best.2));
    m.insert("events_hour_valid".into(), json!(best.3));
    Ok(m)
}

/// One hour of highway driving as its owner logs it (`synth::road::highway`: a 7.2 km loop of
/// sweeping banked curves driven at 105-130 km/h, 100 Hz, gyro and accelerometers): its events
/// found, the default fit and the default diagnosis, each timed from the recording in memory.
pub fn highway_hour() -> Result<Map<String, Value>, String> {
    let truth = Params::nominal();
    let course = synth::road::highway();
    let speeds: Vec<f64> = (0..19).map(|i| [110.0, 120.0, 115.0, 105.0, 130.0, 125.0][i % 6]).collect();
    let (rec, _, _) = synth::road::drive(&truth, &course, &speeds, 7)?;
    let seconds = rec.time_s[rec.len() - 1] - rec.time_s[0];
    let never = AtomicBool::new(false);
    let t0 = Instant::now();
    let found = events::find_events(&rec, &Thresholds::default())?;
    let t_events = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let data = FitData::new(std::slice::from_ref(&rec)).map_err(|e| e.to_string())?;
    let res = fit::fit(&data, &Params::nominal(), &FitConfig::default(), &mut |_| {}, &never).map_err(|e| e.to_string())?;
    let t_fit = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let d = diagnose::diagnose(&data, &Params::nominal(), &DiagnoseConfig::default(), &mut |_| {}, &never).map_err(|e| e.to_string())?;
    let t_diag = t0.elapsed().as_secs_f64();
    let mut m = Map::new();
    m.insert("highway_hour_data_s".into(), num(seconds));
    m.insert("highway_hour_events".into(), json!(found.events.len()));
    m.insert("highway_hour_events_s".into(), num(t_events));
    m.insert("highway_hour_fit_s".into(), num(t_fit));
    m.insert("highway_hour_fit_iterations".into(), json!(res.history.len().saturating_sub(1)));
    m.insert("highway_hour_diagnose_s".into(), num(t_diag));
    m.insert("highway_hour_verdict".into(), json!(d.verdict));
    m.insert("highway_hour_total_s".into(), num(t_events + t_fit + t_diag));
    Ok(m)
}

/// The report of eight synthetic runs of the nominal car (replays, comparison, model curves,
/// figures) and the SVG of its time-series figure.
pub fn report() -> Result<Map<String, Value>, String> {
    let p = Params::nominal();
    let recs = synth::generate(&SynthConfig::new(p, "bench"))?;
    let loaded: Vec<LoadReport> = recs.into_iter().map(|r| LoadReport { recording: r, warnings: Vec::new(), skipped_rows: 0 }).collect();
    let preset = Preset::new("nominal", "bench", p);
    let t0 = Instant::now();
    let r = report::build(&preset, &p, loaded, Vec::new(), &ReportOptions::default())?;
    let build = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let html = report::html::render(&r);
    let render = t1.elapsed().as_secs_f64();
    let ts = &r.figures[0].1;
    let reps = 20;
    let t2 = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(svg::render(ts, &SvgOptions::default()));
    }
    let svg_ms = t2.elapsed().as_secs_f64() / reps as f64 * 1e3;
    let mut m = Map::new();
    m.insert("report_build_s".into(), json!(build));
    m.insert("report_html_ms".into(), json!(render * 1e3));
    m.insert("report_html_kb".into(), json!(html.len() as f64 / 1024.0));
    m.insert("svg_time_series_ms".into(), json!(svg_ms));
    Ok(m)
}

/// One `doStep` of the FMU's slave at a 1 kHz and a 100 Hz communication step (the nominal car at
/// 50 km/h on a 0.5 Hz steering sine), as the model library runs it minus the C call.
pub fn fmu(reps: usize) -> Result<Map<String, Value>, String> {
    let mut m = Map::new();
    for (h, key) in [(1e-3, "fmu_do_step_1khz_us"), (1e-2, "fmu_do_step_100hz_us")] {
        let steps = (20.0 / h) as usize;
        let mut per_step: Vec<f64> = (0..reps.clamp(1, 5))
            .map(|_| -> Result<f64, String> {
                let mut s = Slave::new(Params::nominal()).map_err(|f| f.message)?;
                let fail = |f: Fail| f.message;
                s.enter_initialization().map_err(fail)?;
                s.set_real(&[VR_VEHICLE_SPEED], &[50.0 / 3.6]).map_err(fail)?;
                s.exit_initialization().map_err(fail)?;
                let mut torque = [0.0];
                let t0 = Instant::now();
                for k in 0..steps {
                    let t = k as f64 * h;
                    s.set_real(&[VR_STEERING_WHEEL_ANGLE], &[0.5 * (std::f64::consts::PI * t).sin()]).map_err(fail)?;
                    s.do_step(t, h).map_err(fail)?;
                    s.get_real(&[VR_STEERING_WHEEL_TORQUE], &mut torque).map_err(fail)?;
                }
                std::hint::black_box(torque);
                Ok(t0.elapsed().as_secs_f64() / steps as f64)
            })
            .collect::<Result<_, _>>()?;
        per_step.sort_by(f64::total_cmp);
        let med = per_step[per_step.len() / 2];
        m.insert(key.into(), json!(med * 1e6));
        if h == 1e-3 {
            m.insert("fmu_do_step_1khz_real_time_percent".into(), json!(100.0 * med / h));
        }
    }
    Ok(m)
}
