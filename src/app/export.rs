//! The egui renderer of the library's plot description (`crate::plot::Axes`) and the exports of
//! every plot: *Save as SVG*, *Save as PNG* (2x the plot's size on screen) and *Export visible
//! data as CSV* (the series within the current zoom), from the plot's context menu or the small
//! ⤓ button beside its title. Files are written atomically.

use std::path::Path;

use eframe::egui::{self, Color32};
use egui_plot::{FilledArea, Line, LineStyle, MarkerShape, Plot, PlotPoints, PlotResponse, Points, VLine};

use crate::plot::{self, Axes, Dash, Figure, Kind, Marker, Rgb};
use crate::report::{self, ReportOptions};

use super::dialogs::Purpose;
use super::App;

/// Points per line drawn on screen: about two per pixel of a wide plot.
const MAX_POINTS: usize = 1500;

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

fn colour(c: Rgb) -> Color32 {
    Color32::from_rgb(c[0], c[1], c[2])
}

fn thinned(x: &[f64], y: &[f64]) -> Vec<[f64; 2]> {
    let n = x.len().min(y.len());
    let step = n.div_ceil(MAX_POINTS).max(1);
    (0..n).step_by(step).map(|i| [x[i], y[i]]).collect()
}

/// Draw the series of `a` into a plot (a NaN splits a line; pieces share the legend entry).
pub fn draw(p: &mut egui_plot::PlotUi, a: &Axes) {
    for s in &a.series {
        let c = colour(s.colour);
        // Unnamed items stay out of egui's legend.
        let name = if s.legend { s.name.as_str() } else { "" };
        match &s.kind {
            Kind::Line { width, dash } => {
                let pts = thinned(&s.x, &s.y);
                if pts.is_empty() && s.legend {
                    // A key series (a legend entry only): egui lists no empty item, so it gets one
                    // point (no visible segment) on a point of the series it names.
                    let at = a
                        .series
                        .iter()
                        .filter(|o| o.colour == s.colour)
                        .flat_map(|o| o.x.iter().zip(&o.y))
                        .find(|(x, y)| x.is_finite() && y.is_finite());
                    if let Some((&x, &y)) = at {
                        p.line(Line::new(name, PlotPoints::from(vec![[x, y]])).color(c).width(*width as f32));
                    }
                }
                for piece in pts.split(|q| !(q[0].is_finite() && q[1].is_finite())).filter(|q| !q.is_empty()) {
                    let mut l = Line::new(name, PlotPoints::from(piece.to_vec())).color(c).width(*width as f32);
                    if *dash == Dash::Dashed {
                        l = l.style(LineStyle::dashed_loose());
                    }
                    p.line(l);
                }
            }
            Kind::Points { marker, filled, radius } => {
                let shape = match marker {
                    Marker::Circle => MarkerShape::Circle,
                    Marker::Cross => MarkerShape::Cross,
                    Marker::Triangle => MarkerShape::Up,
                };
                p.points(Points::new(name, thinned(&s.x, &s.y)).color(c).filled(*filled).radius(*radius as f32).shape(shape));
            }
            Kind::Band { lower } => {
                let n = s.x.len().min(s.y.len()).min(lower.len());
                p.add(FilledArea::new(name, &s.x[..n], &lower[..n], &s.y[..n]).fill_color(c.gamma_multiply(0.25)));
            }
            Kind::VLines { width } => {
                for &x in &s.x {
                    p.vline(VLine::new("", x).color(c).width(*width as f32));
                }
            }
        }
    }
}

/// Show one axes of the library description in `plot` (its id, size and links set by the view):
/// axis labels with units, the 1-2-5 grid, the legend where the axes has one; right-click for the
/// exports. Returns the plot's response and an export the user asked for.
pub fn show(ui: &mut egui::Ui, plot: Plot<'_>, a: &Axes, x_label: bool) -> (PlotResponse<()>, Option<ExportRequest>) {
    let mut plot = super::plots::nice_x(super::plots::nice_y(plot)).y_axis_label(a.y.label());
    if x_label {
        plot = plot.x_axis_label(a.x.label());
    }
    if let Some(corner) = a.legend {
        let c = match corner {
            plot::Corner::LeftTop => egui_plot::Corner::LeftTop,
            plot::Corner::RightTop => egui_plot::Corner::RightTop,
            plot::Corner::LeftBottom => egui_plot::Corner::LeftBottom,
            plot::Corner::RightBottom => egui_plot::Corner::RightBottom,
        };
        plot = plot.legend(super::plots::legend().position(c));
    }
    for &y in &a.include_y {
        plot = plot.include_y(y);
    }
    let resp = plot.show(ui, |p| draw(p, a));
    let mut req = None;
    resp.response.context_menu(|ui| {
        if let Some(r) = export_menu(ui, a, &resp) {
            req = Some(r);
        }
    });
    (resp, req)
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

/// A view's figure drawn panel by panel in a column with a shared, linked x axis (time series,
/// metrics vs speed): each panel titled, the x label on the last one. Returns an export asked for.
pub fn show_column(ui: &mut egui::Ui, id: &str, fig: &Figure, height: f32) -> Option<ExportRequest> {
    let group = egui::Id::unique(id).with("x");
    let mut req = None;
    // A panel with a note and no data ("no torque channel: ...") is its sentence, not empty axes;
    // the x axis goes on the last panel drawn.
    let drawn = |a: &Axes| a.note.is_none() || a.series.iter().any(|s| s.has_data() && !s.x.is_empty());
    let n = fig.panels.iter().rposition(drawn).map_or(0, |k| k + 1);
    for (i, a) in fig.panels.iter().enumerate() {
        let unit = if a.y.unit.is_empty() { String::new() } else { format!(" ({})", a.y.unit) };
        ui.label(egui::RichText::new(format!("{}{unit}", a.title)).strong());
        if let Some(note) = &a.note {
            super::plots::no_torque_note(ui, note.trim_start_matches(super::plots::NO_TORQUE).trim_start_matches(": "));
        }
        if !drawn(a) {
            continue;
        }
        let last = i + 1 == n;
        let plot = Plot::new((id, i))
            .height(if last { height + 28.0 } else { height })
            .link_axis(group, [true, false])
            .link_cursor(group, [true, false])
            .show_axes([last || !fig.shared_x, true])
            .y_axis_min_width(44.0);
        let (_, r) = show(ui, plot, a, last);
        req = req.or(r);
    }
    req
}
