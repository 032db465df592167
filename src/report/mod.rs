//! The review document of a car: [`build`] runs the library calls (metrics, replays, the
//! comparison at the car's speeds, the model's curves over speed, optionally the diagnosis and
//! tuning steps, other cars side by side) and keeps their results in a [`Report`];
//! [`html::render`] writes them as one self-contained HTML file with inline SVG figures. Every
//! number in the document is read from a field of [`Report`], never typed twice.

pub mod html;

use std::sync::atomic::AtomicBool;

use rayon::prelude::*;

use crate::analysis::compare::{self, CarFits, CompareRow};
use crate::analysis::diagnose::{self, DiagnoseConfig, Diagnosis};
use crate::analysis::evaluate::{evaluate_course, evaluate_grid, CourseResult};
use crate::analysis::fit::FitData;
use crate::analysis::tune::{self, Comparison, TuningRun};
use crate::data::{LoadReport, Recording};
use crate::metrics::{self, LoopSignals, Metrics};
use crate::model::{Model, Params};
use crate::plot::figures::{self, CarMetrics, FilteredResidual, RunTrace, CURVE_SPEEDS_KMH};
use crate::plot::Figure;
use crate::preset::Preset;
use crate::sim::{self, Course, ReplayInput, ReplayRun, SimConfig};

/// What to put in the report.
#[derive(Clone, Debug, Default)]
pub struct ReportOptions {
    pub title: Option<String>,
    /// Run the diagnosis (which effect is missing).
    pub diagnose: bool,
    /// Tuning steps to take (0: none).
    pub tune_steps: usize,
    /// Which run the time series and loops show (a part of its file name); default: the fastest
    /// run at the shortest cone distance, where the steering works hardest.
    pub run: Option<String>,
    /// What a fit with validation did (`HoldoutFit::provenance`: the window's fitted car, or
    /// `report --fit`): its own section, in the flow's order.
    pub fit: Option<serde_json::Value>,
    /// A diagnosis already made (the window's "What is missing?"): reported as it is, not run again.
    pub diagnosis: Option<Diagnosis>,
}

/// One recording as loaded, with what was said about it.
#[derive(Clone, Debug)]
pub struct RecordingEntry {
    pub rec: Recording,
    pub warnings: Vec<String>,
    pub metrics: Result<Metrics, String>,
    /// Replay residual RMS (recorded − simulated): raw and 2 Hz filtered; ay in g, Td in Nm.
    pub rms: Option<ResidualRms>,
    /// Used for the comparison and the fits over speed.
    pub used: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResidualRms {
    pub lat_acc_g: f64,
    pub lat_acc_filtered_g: f64,
    pub torque_nm: Option<f64>,
    pub torque_filtered_nm: Option<f64>,
}

/// Everything the document shows, as library results.
pub struct Report {
    pub title: String,
    pub car: String,
    pub preset: Preset,
    /// The parameters the model ran with (the preset with `--set`/`--effect` applied).
    pub params: Params,
    pub recordings: Vec<RecordingEntry>,
    /// Notes of the comparison (runs left out and why).
    pub notes: Vec<String>,
    /// Index into `recordings` of the run the time series and loops show.
    pub shown: usize,
    pub comparison: Option<Comparison>,
    pub comparison_error: Option<String>,
    pub curves: Vec<CourseResult>,
    pub course: Option<CourseResult>,
    pub diagnosis: Option<Result<Diagnosis, String>>,
    pub tuning: Option<Result<TuningRun, String>>,
    /// Cars side by side (this car first) when other cars' runs were given.
    pub compare: Vec<CarFits>,
    pub compare_table: Vec<CompareRow>,
    /// The figures in document order, each with its kind (`time-series`, `residuals`, `loops`,
    /// `metrics-vs-speed`, `assist-map`, `course`, `compare`).
    pub figures: Vec<(&'static str, Figure)>,
    /// `ReportOptions::fit`.
    pub fit: Option<serde_json::Value>,
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// A replayed run: what the figures and the RMS table need.
struct Replayed {
    input: ReplayInput,
    run: ReplayRun,
    residual: FilteredResidual,
}

fn replay(model: &Model, rec: &Recording) -> Result<Replayed, String> {
    let input = ReplayInput::from_recording(rec, sim::replay::ANGLE_SMOOTHING_HZ).map_err(|e| format!("{}: {e}", rec.source))?;
    let run = sim::replay(model, &input).map_err(|e| format!("{}: {e}", rec.source))?;
    let residual = FilteredResidual::of(rec, &run);
    Ok(Replayed { input, run, residual })
}

fn residual_rms(rec: &Recording, r: &Replayed) -> ResidualRms {
    let raw_ay: Vec<f64> = rec.lat_acc_mps2.iter().flatten().zip(&r.run.lat_acc).map(|(a, b)| (a - b) / crate::model::G).collect();
    let raw_td: Option<Vec<f64>> = rec.steer_torque_nm.as_ref().map(|td| td.iter().zip(&r.run.torque).map(|(a, b)| a - b).collect());
    ResidualRms {
        lat_acc_g: rms(&raw_ay),
        lat_acc_filtered_g: rms(&r.residual.lat_acc_g),
        torque_nm: raw_td.as_deref().map(rms),
        torque_filtered_nm: r.residual.torque_nm.as_deref().map(rms),
    }
}

/// The car a recording belongs to ("unknown car" without the metadata).
pub fn car_of(rec: &Recording) -> String {
    rec.car().map(str::to_string).unwrap_or_else(|| "unknown car".into())
}

/// Recordings grouped by car, in order of first appearance.
pub fn by_car(recs: Vec<LoadReport>) -> Vec<(String, Vec<LoadReport>)> {
    let mut out: Vec<(String, Vec<LoadReport>)> = Vec::new();
    for r in recs {
        let car = car_of(&r.recording);
        match out.iter_mut().find(|(c, _)| *c == car) {
            Some((_, v)) => v.push(r),
            None => out.push((car, vec![r])),
        }
    }
    out
}

/// Metrics-vs-speed input of one car's recordings.
pub fn car_metrics(car: &str, recs: &[Recording]) -> (CarMetrics, Vec<String>) {
    let points = recs.iter().filter_map(|r| Some((r.cone_distance_m().unwrap_or(f64::NAN), metrics::of_recording(r).ok()?))).collect();
    let (runs, notes) = match tune::car_runs(recs) {
        Ok(x) => x,
        Err(e) => (Vec::new(), vec![e]),
    };
    (CarMetrics { car: car.to_string(), points, runs }, notes)
}

/// Run the library over one car's recordings (and other cars' for the side-by-side section).
pub fn build(
    preset: &Preset,
    params: &Params,
    car_recs: Vec<LoadReport>,
    others: Vec<(String, Vec<LoadReport>)>,
    opt: &ReportOptions,
) -> Result<Report, String> {
    if car_recs.is_empty() {
        return Err("the report needs at least one recording of the car".into());
    }
    let model = Model::new(params).map_err(|e| e.to_string())?;
    let car = car_of(&car_recs[0].recording);
    let recs: Vec<Recording> = car_recs.iter().map(|r| r.recording.clone()).collect();
    let replays: Vec<Result<Replayed, String>> = recs.par_iter().map(|r| replay(&model, r)).collect();
    let (cm, notes) = car_metrics(&car, &recs);
    let used: Vec<&str> = cm.runs.iter().map(|r| r.source.as_str()).collect();
    let recordings: Vec<RecordingEntry> = car_recs
        .iter()
        .zip(&replays)
        .map(|(l, r)| RecordingEntry {
            rec: l.recording.clone(),
            warnings: l.warnings.clone(),
            metrics: metrics::of_recording(&l.recording).map_err(|e| e.to_string()),
            rms: r.as_ref().ok().map(|r| residual_rms(&l.recording, r)),
            used: used.contains(&l.recording.source.as_str()),
        })
        .collect();
    let shown = pick_run(&recordings, opt.run.as_deref())?;
    let cfg = SimConfig::default();

    // The model: curves over speed at every cone distance driven, the comparison at the car's speeds.
    let mut bs: Vec<f64> = recs.iter().filter_map(|r| r.cone_distance_m()).collect();
    bs.sort_by(f64::total_cmp);
    bs.dedup_by(|a, b| (*a - *b).abs() < 0.5);
    let offset = recs[shown].cone_offset_m().unwrap_or(3.0);
    let curves = evaluate_grid(params, offset, &bs, &CURVE_SPEEDS_KMH, &cfg)?;
    let (comparison, comparison_error) = match tune::compare(params, &cm.runs, &cfg) {
        Ok(c) => (Some(c), None),
        Err(e) => (None, Some(e)),
    };
    let shown_rec = &recs[shown];
    let course = Course::new(offset, shown_rec.cone_distance_m().unwrap_or(35.0));
    let speed = recordings[shown].metrics.as_ref().map(|m| m.mean_speed_kmh).unwrap_or(50.0);
    let course_run = evaluate_course(params, &course, speed, &cfg).ok();

    let diagnosis = opt.diagnosis.clone().map(Ok).or_else(|| {
        opt.diagnose.then(|| {
            let data = FitData::new(&recs).map_err(|e| e.to_string())?;
            diagnose::diagnose(&data, params, &DiagnoseConfig::default(), &mut |_| {}, &AtomicBool::new(false)).map_err(|e| e.to_string())
        })
    });
    let tuning = (opt.tune_steps > 0).then(|| tune::auto_tune(params, &cm.runs, opt.tune_steps, &cfg));

    // Cars side by side.
    let mut compare_cars: Vec<CarMetrics> = Vec::new();
    let mut compare: Vec<CarFits> = Vec::new();
    if !others.is_empty() {
        compare_cars.push(cm.clone());
        for (name, loaded) in &others {
            let recs: Vec<Recording> = loaded.iter().map(|l| l.recording.clone()).collect();
            let (m, n) = car_metrics(name, &recs);
            if m.runs.is_empty() {
                return Err(format!("car {name}: {}", n.join("; ")));
            }
            compare_cars.push(m);
        }
        compare = compare_cars.iter().map(|c| CarFits::new(c.car.clone(), c.runs.clone())).collect();
    }
    let compare_table = compare::table(&compare);

    // Figures, from the same builders the window uses.
    let mut figs: Vec<(&'static str, Figure)> = Vec::new();
    let r = replays[shown].as_ref().ok();
    let trace = RunTrace { rec: shown_rec, replay: r.map(|r| &r.run), input: r.map(|r| &r.input), residual: r.map(|r| &r.residual) };
    let mut ts = figures::time_series(&trace);
    let residuals = ts.panels.split_off(4.min(ts.panels.len()));
    figs.push(("time-series", ts));
    if !residuals.is_empty() {
        let mut f = Figure::new("Fig. 8", format!("residuals of {}: recorded − simulated", shown_rec.source));
        f.caption = "Raw residual (pale), 2 Hz filtered as the RMS errors are (strong), crosses at the largest misfits; vertical lines: metric window.".into();
        f.shared_x = true;
        f.panels = residuals;
        figs.push(("residuals", f));
    }
    let rec_loops: Option<LoopSignals> = metrics::loops_of_recording(shown_rec).ok();
    let sim_loops: Option<LoopSignals> = r.and_then(|r| metrics::loops_of_replay(shown_rec, &r.run).ok());
    figs.push(("loops", figures::loops(&shown_rec.source, rec_loops.as_ref(), sim_loops.as_ref(), shown_rec.torque_in_words())));
    figs.push(("metrics-vs-speed", figures::metrics_vs_speed_figure(std::slice::from_ref(&cm), &curves, comparison.as_ref())));
    figs.push(("assist-map", figures::assist_map(params, Some((&format!("preset {}", preset.name), &preset.params)))));
    let course_pair = course_run.as_ref().map(|(res, run)| (res, run));
    figs.push(("course", figures::course(&course, course_pair)));
    if compare_cars.len() > 1 {
        figs.push(("compare", figures::metrics_vs_speed_figure(&compare_cars, &curves, None)));
    }

    Ok(Report {
        title: opt.title.clone().unwrap_or_else(|| format!("{car}: steering against the model ({})", preset.name)),
        car,
        preset: preset.clone(),
        params: *params,
        recordings,
        notes,
        shown,
        comparison,
        comparison_error,
        curves,
        course: course_run.map(|(r, _)| r),
        diagnosis,
        tuning,
        compare,
        compare_table,
        figures: figs,
        fit: opt.fit.clone(),
    })
}

fn pick_run(recs: &[RecordingEntry], wanted: Option<&str>) -> Result<usize, String> {
    if let Some(w) = wanted {
        return recs.iter().position(|r| r.rec.source.contains(w)).ok_or_else(|| {
            format!(
                "--run {w}: no recording of the car has that in its name (have: {})",
                recs.iter().map(|r| r.rec.source.as_str()).collect::<Vec<_>>().join(", ")
            )
        });
    }
    // Shortest cone distance, then highest mean speed.
    let key = |r: &RecordingEntry| {
        (r.rec.cone_distance_m().unwrap_or(f64::INFINITY), -r.metrics.as_ref().map_or(f64::NEG_INFINITY, |m| m.mean_speed_kmh))
    };
    Ok((0..recs.len()).min_by(|&a, &b| key(&recs[a]).partial_cmp(&key(&recs[b])).unwrap_or(std::cmp::Ordering::Equal)).unwrap_or(0))
}

/// The views `steertune plot` draws (the window's plot views).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotView {
    TimeSeries,
    Loops,
    MetricsVsSpeed,
    AssistMap,
    Course,
}

impl PlotView {
    pub const ALL: [PlotView; 5] = [PlotView::TimeSeries, PlotView::Loops, PlotView::MetricsVsSpeed, PlotView::AssistMap, PlotView::Course];
    pub fn name(self) -> &'static str {
        match self {
            PlotView::TimeSeries => "time-series",
            PlotView::Loops => "loops",
            PlotView::MetricsVsSpeed => "metrics-vs-speed",
            PlotView::AssistMap => "assist-map",
            PlotView::Course => "course",
        }
    }
    pub fn parse(s: &str) -> Result<PlotView, String> {
        PlotView::ALL
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| format!("--view {s}: unknown view (known: {})", PlotView::ALL.map(|v| v.name()).join(", ")))
    }
}

/// One view's figure for `params` and recordings (several cars side by side in metrics vs speed),
/// computing only what that view needs. `run` picks the run as [`ReportOptions::run`] does.
pub fn view_figure(view: PlotView, preset: &Preset, params: &Params, recs: &[Recording], run: Option<&str>) -> Result<Figure, String> {
    let model = Model::new(params).map_err(|e| e.to_string())?;
    let cfg = SimConfig::default();
    let needs_runs = !matches!(view, PlotView::AssistMap);
    if needs_runs && recs.is_empty() {
        return Err(format!("--view {} needs recordings", view.name()));
    }
    let entries: Vec<RecordingEntry> = recs
        .iter()
        .map(|r| RecordingEntry {
            rec: r.clone(),
            warnings: Vec::new(),
            metrics: metrics::of_recording(r).map_err(|e| e.to_string()),
            rms: None,
            used: true,
        })
        .collect();
    let shown = if recs.is_empty() { 0 } else { pick_run(&entries, run)? };
    Ok(match view {
        PlotView::AssistMap => figures::assist_map(params, Some((&format!("preset {}", preset.name), &preset.params))),
        PlotView::TimeSeries | PlotView::Loops => {
            let rec = &recs[shown];
            let r = replay(&model, rec)?;
            if view == PlotView::TimeSeries {
                figures::time_series(&RunTrace { rec, replay: Some(&r.run), input: Some(&r.input), residual: Some(&r.residual) })
            } else {
                let rl = metrics::loops_of_recording(rec).ok();
                let sl = metrics::loops_of_replay(rec, &r.run).ok();
                figures::loops(&rec.source, rl.as_ref(), sl.as_ref(), rec.torque_in_words())
            }
        }
        PlotView::Course => {
            let rec = &recs[shown];
            let course = Course::new(rec.cone_offset_m().unwrap_or(3.0), rec.cone_distance_m().unwrap_or(35.0));
            let speed = entries[shown].metrics.as_ref().map(|m| m.mean_speed_kmh).map_err(|e| e.clone())?;
            let (res, run) = evaluate_course(params, &course, speed, &cfg)?;
            figures::course(&course, Some((&res, &run)))
        }
        PlotView::MetricsVsSpeed => {
            let loaded: Vec<LoadReport> =
                recs.iter().map(|r| LoadReport { recording: r.clone(), warnings: Vec::new(), skipped_rows: 0 }).collect();
            let cars: Vec<CarMetrics> = by_car(loaded)
                .into_iter()
                .map(|(car, l)| car_metrics(&car, &l.into_iter().map(|l| l.recording).collect::<Vec<_>>()).0)
                .collect();
            let mut bs: Vec<f64> = recs.iter().filter_map(|r| r.cone_distance_m()).collect();
            bs.sort_by(f64::total_cmp);
            bs.dedup_by(|a, b| (*a - *b).abs() < 0.5);
            let curves = evaluate_grid(params, 3.0, &bs, &CURVE_SPEEDS_KMH, &cfg)?;
            let comparison = if cars.len() == 1 { tune::compare(params, &cars[0].runs, &cfg).ok() } else { None };
            figures::metrics_vs_speed_figure(&cars, &curves, comparison.as_ref())
        }
    })
}
