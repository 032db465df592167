//! `steertune report` (one self-contained HTML review document of a car) and `steertune plot`
//! (one view's figure as SVG, PNG or CSV, for scripts).

use std::path::{Path, PathBuf};

use clap::Args;

use crate::data::{self, LoadReport, Recording};

use crate::plot::svg::{self, SvgOptions};
use crate::report::{self, PlotView, ReportOptions};

use super::args::{build_params, ModelArgs};

#[derive(Args, Debug)]
pub struct ReportArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Recordings of the car: files, or folders searched for every recording format (CSV, CAN
    /// logs with their DBC beside, BLF, PCAN trace, MDF4, VBOX, MAT).
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    /// Other cars' recordings (files or folders) to compare side by side (paper Fig. 4); cars are
    /// told apart by their `car` metadata. Recordings of several cars in REC also compare.
    #[arg(long, num_args = 1.., value_name = "REC")]
    pub compare: Vec<PathBuf>,
    /// The car the report is about when REC holds several (default: the first recording's).
    #[arg(long)]
    pub main_car: Option<String>,
    #[command(flatten)]
    pub input: super::inputs::InputArgs,
    #[command(flatten)]
    pub selection: super::events::SelectionArgs,
    /// Add the diagnosis: which physical effect the model is missing (takes a while).
    #[arg(long)]
    pub diagnose: bool,
    /// Add N guided tuning steps (Sim nominal -> A -> B ...) with their RMS errors (at most 100).
    #[arg(long, default_value_t = 0, value_parser = super::values::tune_steps)]
    pub tune_steps: usize,
    /// Add the fit with validation the window's car flow runs (the data sheet's figures held,
    /// zero points found), validated on the part held out: its errors and parameters.
    #[arg(long)]
    pub fit: bool,
    /// With --fit: the share of each recording held out for validation, % (default 30, as the window).
    #[arg(long, default_value_t = 30.0, value_parser = super::values::percent, requires = "fit")]
    pub holdout_pct: f64,
    #[arg(long)]
    pub title: Option<String>,
    /// The run the time series and loops show (part of its file name).
    #[arg(long)]
    pub run: Option<String>,
    /// The HTML file to write.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// time-series, loops, metrics-vs-speed, assist-map or course.
    #[arg(long)]
    pub view: String,
    #[command(flatten)]
    pub model: ModelArgs,
    /// Recordings (files or folders); several cars side by side in metrics-vs-speed.
    pub recordings: Vec<PathBuf>,
    #[command(flatten)]
    pub input: super::inputs::InputArgs,
    #[command(flatten)]
    pub selection: super::events::SelectionArgs,
    /// The run time-series, loops and course show (part of its file name).
    #[arg(long)]
    pub run: Option<String>,
    /// Output: .svg, .png (2x the SVG's size unless --scale) or .csv (the plotted data).
    #[arg(long)]
    pub out: PathBuf,
    /// PNG scale factor.
    #[arg(long, default_value_t = 2.0)]
    pub scale: f32,
    /// Width of the drawing, px (100-10000).
    #[arg(long, default_value_t = 900.0, value_parser = super::values::width_px)]
    pub width: f64,
}

/// Every recording of `paths` through the shared importer (`--dbc/--map/--mapping/--invert`),
/// with its notes and plausibility warnings kept for the report.
fn load_all(paths: &[PathBuf], input: &super::inputs::InputArgs) -> Result<Vec<LoadReport>, String> {
    super::inputs::expand(paths)?
        .iter()
        .map(|p| {
            let imp = super::inputs::import_one(p, input)?;
            let warnings = imp.notes.iter().cloned().chain(imp.warnings.iter().map(|w| w.message.clone())).collect();
            Ok(LoadReport { recording: imp.recording, warnings, skipped_rows: 0 })
        })
        .collect()
}

/// `load_all`, then the `--events` / `--time-range` selection: each input becomes its runs (valid
/// manoeuvres or the chosen time range), each run keeping its input's warnings plus the notes on
/// what was left out.
fn load_selected(
    paths: &[PathBuf],
    input: &super::inputs::InputArgs,
    sel: &super::events::SelectionArgs,
) -> Result<Vec<LoadReport>, String> {
    let loaded = load_all(paths, input)?;
    if !sel.is_set() || loaded.is_empty() {
        return Ok(loaded);
    }
    let mut out = Vec::new();
    for l in loaded {
        let (runs, notes) = sel.apply(vec![l.recording])?;
        for r in runs {
            let warnings = l.warnings.iter().chain(&notes).cloned().collect();
            out.push(LoadReport { recording: r, warnings, skipped_rows: l.skipped_rows });
        }
    }
    if out.is_empty() {
        return Err("no run left after the selection (--events: no valid manoeuvre; --time-range: outside every recording)".into());
    }
    Ok(out)
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    data::atomic_write(path, bytes).map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

pub fn cmd_report(a: ReportArgs) -> Result<(), String> {
    let (preset, params) = build_params(&a.model)?;
    let mut cars = report::by_car(load_selected(&a.recordings, &a.input, &a.selection)?);
    let main = match &a.main_car {
        Some(name) => cars.iter().position(|(c, _)| c == name).ok_or_else(|| {
            format!(
                "--main-car {name}: no recording of that car (have: {})",
                cars.iter().map(|c| c.0.as_str()).collect::<Vec<_>>().join(", ")
            )
        })?,
        None => 0,
    };
    let (_, car_recs) = cars.remove(main);
    let mut others = cars;
    for (car, recs) in report::by_car(load_selected(&a.compare, &a.input, &a.selection)?) {
        match others.iter_mut().find(|(c, _)| *c == car) {
            Some((_, v)) => v.extend(recs),
            None => others.push((car, recs)),
        }
    }
    // `--fit`: the car flow's fit with validation on the car's recordings, its own section.
    let fit = match a.fit {
        false => None,
        true => {
            let recs: Vec<Recording> = car_recs.iter().map(|l| l.recording.clone()).collect();
            let f = crate::analysis::fit::validate::fit_with_holdout(
                &recs,
                &params,
                &preset.given(),
                a.holdout_pct,
                &mut |_| {},
                &std::sync::atomic::AtomicBool::new(false),
            )
            .map_err(|e| e.to_string())?;
            Some(f.provenance(&recs.iter().map(|r| r.source.clone()).collect::<Vec<_>>()))
        }
    };
    let opt = ReportOptions { title: a.title, diagnose: a.diagnose, tune_steps: a.tune_steps, run: a.run, fit, diagnosis: None };
    let r = report::build(&preset, &params, car_recs, others, &opt)?;
    let html = report::html::render(&r);
    write(&a.out, html.as_bytes())?;
    println!(
        "wrote {} ({:.0} kB): {} recording(s) of {}, {} figure(s){}{}{}",
        a.out.display(),
        html.len() as f64 / 1024.0,
        r.recordings.len(),
        r.car,
        r.figures.len(),
        if r.diagnosis.is_some() { ", diagnosis" } else { "" },
        if r.tuning.is_some() { ", tuning steps" } else { "" },
        if r.compare.len() > 1 { format!(", {} cars side by side", r.compare.len()) } else { String::new() },
    );
    Ok(())
}

pub fn cmd_plot(a: PlotArgs) -> Result<(), String> {
    let view = PlotView::parse(&a.view)?;
    let (preset, params) = build_params(&a.model)?;
    let recs: Vec<Recording> = load_selected(&a.recordings, &a.input, &a.selection)?.into_iter().map(|l| l.recording).collect();
    let fig = report::view_figure(view, &preset, &params, &recs, a.run.as_deref())?;
    let ext = a.out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
    let panel_height = match view {
        PlotView::TimeSeries => 170.0,
        PlotView::Loops => 380.0,
        _ => 260.0,
    };
    let svg_text = || svg::render(&fig, &SvgOptions { width: a.width, panel_height, ..SvgOptions::default() });
    match ext.as_str() {
        "svg" => write(&a.out, svg_text().as_bytes())?,
        "csv" => write(&a.out, fig.csv().as_bytes())?,
        "png" => write(&a.out, &png(&svg_text(), a.scale)?)?,
        _ => return Err(format!("--out {}: the file must end in .svg, .png or .csv", a.out.display())),
    }
    println!("wrote {} ({} {}, {} panel(s))", a.out.display(), fig.number, fig.title, fig.panels.len());
    Ok(())
}

#[cfg(feature = "png")]
fn png(svg: &str, scale: f32) -> Result<Vec<u8>, String> {
    if !(scale.is_finite() && scale > 0.0 && scale <= 8.0) {
        return Err(format!("--scale {scale}: must be above 0 and at most 8"));
    }
    crate::plot::png::render(svg, scale)
}

#[cfg(not(feature = "png"))]
fn png(_: &str, _: f32) -> Result<Vec<u8>, String> {
    Err("this steertune was built without PNG export (cargo feature `png`); write .svg, or rebuild with default features".into())
}
