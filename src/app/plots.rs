//! Shared plot conventions: one colour for the measured car, one for the model, and helpers that
//! every view uses so they read alike; [`show`] draws one axes of the library's plot description
//! (`crate::plot`, the same one the SVG export and the report draw) with a context menu to save
//! it as SVG or PNG or its visible data as CSV.

use eframe::egui::{self, Color32, RichText};
use egui_plot::Legend;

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

pub fn legend() -> Legend {
    Legend::default().position(egui_plot::Corner::RightTop).background_alpha(0.6)
}

/// A plot's note in place of its missing data (`plot::Axes::note`: "no torque channel: …", "torque
/// in raw counts only …: …"), as the library words it (`Recording::torque_in_words`).
pub fn no_torque_note(ui: &mut egui::Ui, note: &str) {
    ui.label(RichText::new(note).color(WARN));
}

/// A centred sentence in place of a plot.
pub fn placeholder(ui: &mut egui::Ui, text: &str, height: f32) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(ui.available_width(), height.max(24.0)), egui::Sense::hover());
    ui.put(rect, egui::Label::new(RichText::new(text).weak()).wrap());
}

/// `value` with its unit, or "—" when missing.
/// A run's file name and its folder: the full path does not fit and says nothing more.
pub fn short_source(src: &str) -> String {
    let p = std::path::Path::new(src);
    let file = p.file_name().map_or(src.to_string(), |f| f.to_string_lossy().into_owned());
    match p.parent().and_then(|d| d.file_name()) {
        Some(d) => format!("{}/{file}", d.to_string_lossy()),
        None => file,
    }
}

pub fn fmt_opt(v: Option<f64>, decimals: usize, unit: &str) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$} {unit}"),
        _ => "—".into(),
    }
}

/// A y axis with `nice_grid` lines and labels with as many decimals as their step needs (egui's
/// default rounds a 0.5 step to whole numbers).
pub fn nice_y(plot: egui_plot::Plot<'_>) -> egui_plot::Plot<'_> {
    plot.y_grid_spacer(nice_grid).y_axis_formatter(nice_label)
}

/// The same for the x axis, whose labels egui spaces at least 60 points apart.
pub fn nice_x(plot: egui_plot::Plot<'_>) -> egui_plot::Plot<'_> {
    plot.x_grid_spacer(|input| nice_marks(input, 70.0)).x_axis_formatter(nice_label)
}

fn nice_label(m: egui_plot::GridMark, _range: &std::ops::RangeInclusive<f64>) -> String {
    crate::plot::grid_label(m.value, m.step_size)
}

/// Grid lines at 1-2-5 steps (0.1, 0.2, 0.5, 1, ...) instead of egui_plot's powers of ten, so a
/// short plot of a signal spanning ±0.7 still gets labels at ±0.5 rather than only at 0: the
/// labelled level is the finest 1-2-5 step at least 25 points apart (egui labels a y level from
/// 20 points), the thin lines the finest one at least 8 points apart (`base_step_size`).
pub fn nice_grid(input: egui_plot::GridInput) -> Vec<egui_plot::GridMark> {
    nice_marks(input, 25.0)
}

/// `nice_grid` with the labelled level at least `label_points` apart: the library's 1-2-5 rule
/// (`plot::grid_marks`, also what the SVG export draws); `base_step_size` is the span of 8 points.
fn nice_marks(input: egui_plot::GridInput, label_points: f64) -> Vec<egui_plot::GridMark> {
    let (lo, hi) = input.bounds;
    crate::plot::grid_marks(lo, hi, input.base_step_size / 8.0, label_points)
        .into_iter()
        .map(|m| egui_plot::GridMark { value: m.value, step_size: m.step })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_labelled_grid_level_is_a_one_two_five_step_at_least_25_points_apart() {
        // A plot 115 points tall spanning ±0.75 g: 8 points are 0.104 g.
        let base = 1.5 / 115.0 * 8.0;
        let marks = nice_grid(egui_plot::GridInput { bounds: (-0.75, 0.75), base_step_size: base });
        let at = |v: f64| marks.iter().find(|m| (m.value - v).abs() < 1e-9).map(|m| m.step_size);
        // Thin lines every 0.2 g; labels every 0.5 g (38 points); thick lines every 2 g.
        assert_eq!(at(0.2), Some(0.2));
        assert_eq!(at(0.5), Some(0.5));
        assert_eq!(at(-0.5), Some(0.5));
        assert_eq!(at(0.0), Some(2.0));
        assert_eq!(at(0.3), None);
        let values: Vec<f64> = marks.iter().map(|m| m.value).collect();
        assert!(values.windows(2).all(|w| w[1] > w[0]), "one mark per value, in order: {values:?}");
    }
}
