//! The exports of every plot: *Save as SVG*, *Save as PNG* (2x the plot's size on screen) and
//! *Export visible data as CSV* (the series within the current zoom), from the plot's context
//! menu or the small ⤓ button beside its title, and the report. Files are written atomically. The
//! plots themselves are drawn by `render.rs`.

use eframe::egui;
use egui_plot::PlotResponse;

use crate::plot::{self, Axes, Figure};

use super::dialogs::Purpose;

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
    pub(super) fn purpose(&self) -> Purpose {
        match self.format {
            Format::Svg => Purpose::ExportPlotSvg,
            Format::Png => Purpose::ExportPlotPng,
            Format::Csv => Purpose::ExportPlotCsv,
        }
    }
    pub(super) fn suggested_name(&self) -> String {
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
