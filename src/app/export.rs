//! The exports of every plot: *Save as SVG*, *Save as PNG* (2x the plot's size on screen) and
//! *Export visible data as CSV* (the series within the current zoom), from the plot's context
//! menu or the small ⤓ button beside its title, and the report. Files are written atomically. The
//! plots themselves are drawn by `render.rs`.

use std::path::Path;

use eframe::egui;
use egui_plot::PlotResponse;

use crate::plot::{self, Axes, Figure};
use crate::report::{self, ReportOptions};

use super::dialogs::Purpose;
use super::App;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Svg,
    Png,
    Csv,
}

/// A plot waiting for its file name.
#[derive(Clone, Debug, PartialEq)]
pub struct ExportRequest {
    pub format: Format,
    /// What is saved: the plot as seen (its axes fixed to the visible range).
    pub figure: Figure,
    /// For CSV: the visible data, taken when asked.
    pub csv: String,
    /// The plot's size on screen in pixels (points x pixels per point), for the PNG.
    pub width_px: f32,
    pub height_px: f32,
}

impl ExportRequest {
    fn purpose(&self) -> Purpose {
        match self.format {
            Format::Svg => Purpose::ExportPlotSvg,
            Format::Png => Purpose::ExportPlotPng,
            Format::Csv => Purpose::ExportPlotCsv,
        }
    }
    fn suggested_name(&self) -> String {
        let stem: String = self.figure.title.chars().map(|c| if c.is_alphanumeric() { c } else { '-' }).collect();
        let stem = stem.split('-').filter(|s| !s.is_empty()).collect::<Vec<_>>().join("-");
        let ext = match self.format {
            Format::Svg => "svg",
            Format::Png => "png",
            Format::Csv => "csv",
        };
        format!("{stem}.{ext}")
    }

    /// The file's bytes.
    pub fn bytes(&self) -> Result<Vec<u8>, String> {
        let svg = || {
            let opt = plot::svg::SvgOptions {
                width: (self.width_px as f64 / 2.0).max(200.0),
                panel_height: (self.height_px as f64 / 2.0).max(120.0),
                ..Default::default()
            };
            plot::svg::render(&self.figure, &opt)
        };
        match self.format {
            Format::Csv => Ok(self.csv.clone().into_bytes()),
            Format::Svg => Ok(svg().into_bytes()),
            #[cfg(feature = "png")]
            Format::Png => plot::png::render(&svg(), 2.0),
            #[cfg(not(feature = "png"))]
            Format::Png => Err("this build has no PNG export (cargo feature `png`); save as SVG".into()),
        }
    }
}

/// The three export entries for the plot of `resp` showing `a`.
pub fn export_menu<R>(ui: &mut egui::Ui, a: &Axes, resp: &PlotResponse<R>) -> Option<ExportRequest> {
    let b = resp.transform.bounds();
    let ([x0, y0], [x1, y1]) = (b.min(), b.max());
    let ppp = ui.ctx().pixels_per_point();
    let size = resp.response.rect.size() * ppp;
    let make = |format| {
        let mut seen = a.clone();
        seen.view = Some([x0, x1, y0, y1]);
        let csv = if format == Format::Csv { a.visible_csv(x0, x1, y0, y1) } else { String::new() };
        ExportRequest { format, figure: seen.alone(""), csv, width_px: 2.0 * size.x, height_px: 2.0 * size.y }
    };
    let mut out = None;
    if ui.button("Save as SVG…").clicked() {
        out = Some(make(Format::Svg));
    }
    if ui.add_enabled(cfg!(feature = "png"), egui::Button::new("Save as PNG (2×)…")).clicked() {
        out = Some(make(Format::Png));
    }
    if ui
        .button("Export visible data as CSV…")
        .on_hover_text("the series within the current zoom, one column per series, with units")
        .clicked()
    {
        out = Some(make(Format::Csv));
    }
    if out.is_some() {
        ui.close();
    }
    out
}

/// Ask for the file of an export (the dialog, or the path field in headless sessions).
pub fn request(app: &mut App, req: ExportRequest) {
    let (purpose, name) = (req.purpose(), req.suggested_name());
    app.export = Some(req);
    app.dialogs.request(purpose, &name);
}

/// Write the pending export to `path`.
pub fn export_to(app: &mut App, path: &Path) {
    let Some(req) = app.export.take() else { return };
    match req.bytes().and_then(|b| crate::data::atomic_write(path, &b).map_err(|e| format!("{}: cannot write: {e}", path.display()))) {
        Ok(()) => app.notify(format!("saved {}", path.display()), false),
        Err(e) => app.notify(e, true),
    }
}

/// *Export → Report…*: the HTML report of the active car with the current parameters, built from
/// its loaded runs (other loaded cars side by side), on a worker thread; [`poll_report`] says
/// when it is written.
pub fn report_to(app: &mut App, path: &Path) {
    let Some(car) = app.active_car() else {
        return app.notify("load a car's recordings before exporting a report", true);
    };
    let load = |c: &str| -> Vec<crate::data::LoadReport> {
        app.runs
            .visible_of(c)
            .map(|r| crate::data::LoadReport { recording: (*r.rec).clone(), warnings: r.warnings.clone(), skipped_rows: 0 })
            .collect()
    };
    let mine = load(&car);
    let others: Vec<(String, Vec<crate::data::LoadReport>)> =
        app.runs.cars().into_iter().filter(|c| *c != car).map(|c| (c.clone(), load(&c))).filter(|(_, v)| !v.is_empty()).collect();
    let (preset, params, out) = (app.base.preset.clone(), app.params, path.to_path_buf());
    let task = super::jobs::Task::spawn("report", app.threads(), move |_| {
        let r = report::build(&preset, &params, mine, others, &ReportOptions::default())?;
        let html = report::html::render(&r);
        crate::data::atomic_write(&out, html.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
        Ok(html.len())
    });
    app.notify(format!("writing the report of {car} to {}…", path.display()), false);
    app.report_task = Some((path.to_path_buf(), task));
}

/// A finished report job: say so in the status bar.
pub fn poll_report(app: &mut App) {
    let Some((path, task)) = &app.report_task else { return };
    let Some(result) = task.poll() else { return };
    let path = path.clone();
    app.report_task = None;
    match result {
        Ok(bytes) => app.notify(format!("report saved to {} ({:.0} kB)", path.display(), bytes as f64 / 1024.0), false),
        Err(e) => app.notify(format!("the report was not written: {e}"), true),
    }
}
