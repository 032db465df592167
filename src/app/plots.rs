//! Shared plot conventions: one colour for the measured car, one for the model, and helpers that
//! every view uses so they read alike.

use eframe::egui::{self, Color32, RichText};
use egui_plot::{Legend, Line, PlotPoints, Points};

/// The measured car.
pub const RECORDED: Color32 = Color32::from_rgb(70, 140, 230);
/// The model (replay or closed loop).
pub const SIMULATED: Color32 = Color32::from_rgb(235, 120, 40);
/// Fits and reference lines.
pub const FIT: Color32 = Color32::from_rgb(150, 150, 150);
pub const RESIDUAL: Color32 = Color32::from_rgb(200, 70, 160);
/// A good outcome (an effect found, an error fallen).
pub const GOOD: Color32 = Color32::from_rgb(80, 180, 90);
pub const WARN: Color32 = Color32::from_rgb(230, 170, 40);
pub const ERROR: Color32 = Color32::from_rgb(230, 80, 80);

/// Colour of a cone distance (b = 35 and 55 m in the paper; others cycle).
pub fn cone_colour(b: f64) -> Color32 {
    match b.round() as i64 {
        35 => Color32::from_rgb(70, 140, 230),
        55 => Color32::from_rgb(60, 180, 120),
        _ => Color32::from_rgb(180, 120, 220),
    }
}

/// x/y pairs for a line, thinned to at most `max` points (a 100 Hz, 30 s run has 3000; plots
/// several times that per frame would cost frame time for no visible gain).
pub fn xy(x: &[f64], y: &[f64], max: usize) -> PlotPoints<'static> {
    let n = x.len().min(y.len());
    let step = n.div_ceil(max.max(1)).max(1);
    (0..n).step_by(step).map(|i| [x[i], y[i]]).collect()
}

pub fn line(name: impl Into<String>, pts: PlotPoints<'static>, colour: Color32) -> Line<'static> {
    Line::new(name, pts).color(colour).width(1.5)
}

pub fn markers(name: impl Into<String>, pts: Vec<[f64; 2]>, colour: Color32, filled: bool) -> Points<'static> {
    Points::new(name, pts).color(colour).filled(filled).radius(4.5).shape(egui_plot::MarkerShape::Circle)
}

pub fn legend() -> Legend {
    Legend::default().position(egui_plot::Corner::RightTop).background_alpha(0.6)
}

/// The sentence every torque plot shows for a run without a torque channel.
pub const NO_TORQUE: &str = "no torque channel";

pub fn no_torque_note(ui: &mut egui::Ui, what: &str) {
    ui.label(RichText::new(format!("{NO_TORQUE}: {what}")).color(WARN));
}

/// A centred sentence in place of a plot.
pub fn placeholder(ui: &mut egui::Ui, text: &str, height: f32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(ui.available_width(), height.max(24.0)), egui::Sense::hover());
    ui.put(rect, egui::Label::new(RichText::new(text).weak()).wrap());
}

/// `value` with its unit, or "—" when missing.
pub fn fmt_opt(v: Option<f64>, decimals: usize, unit: &str) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$} {unit}"),
        _ => "—".into(),
    }
}

/// Indices of the `n` largest |r|, at least `min_gap` apart in `x` (one mark per misfit, not a
/// cluster of neighbouring samples).
pub fn worst(x: &[f64], r: &[f64], n: usize, min_gap: f64) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..x.len().min(r.len())).filter(|&i| r[i].is_finite()).collect();
    idx.sort_by(|&a, &b| r[b].abs().total_cmp(&r[a].abs()));
    let mut out: Vec<usize> = Vec::new();
    for i in idx {
        if out.len() >= n {
            break;
        }
        if out.iter().all(|&j| (x[j] - x[i]).abs() > min_gap) {
            out.push(i);
        }
    }
    out
}

/// The crosses that mark the largest misfits, in every view alike.
pub fn misfit_marks(pts: Vec<[f64; 2]>) -> Points<'static> {
    Points::new("largest misfit", pts).shape(egui_plot::MarkerShape::Cross).radius(7.0).color(ERROR)
}
