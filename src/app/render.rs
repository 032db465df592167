//! The egui renderer of the library's plot description (`crate::plot::Axes`, `Figure`): the
//! window's second renderer beside `plot::svg`, so every plot on screen is the one its *Save as
//! SVG/PNG/CSV* writes (the export entries are in `export.rs`). Category axes (bar charts) get one
//! labelled mark per category; every other axis the library's 1-2-5 grid.

use eframe::egui::{self, Color32};
use egui_plot::{Bar, BarChart, FilledArea, Line, LineStyle, MarkerShape, Plot, PlotPoints, PlotResponse, Points, Span, VLine};

use crate::plot::{self, Axes, Dash, Figure, Kind, Marker, Rgb};

use super::export::{export_menu, ExportRequest};

/// Points per line drawn on screen: about two per pixel of a wide plot.
const MAX_POINTS: usize = 1500;

fn colour(c: Rgb) -> Color32 {
    Color32::from_rgb(c[0], c[1], c[2])
}

fn thinned(x: &[f64], y: &[f64]) -> Vec<[f64; 2]> {
    let n = x.len().min(y.len());
    let step = n.div_ceil(MAX_POINTS).max(1);
    (0..n).step_by(step).map(|i| [x[i], y[i]]).collect()
}

/// The points of a line to draw: a long line over a rising x (a signal over time: an hour of a
/// drive) as the min and max of each of `MAX_POINTS / 2` columns of the range on screen, so no
/// peak is lost and zooming in shows every sample; any other line thinned evenly. The series' first
/// and last samples are always kept (off screen when zoomed in, where their segments draw nothing),
/// so a plot fitting its bounds to the data still sees all of it.
fn line_points(x: &[f64], y: &[f64], shown: Option<(f64, f64)>) -> Vec<[f64; 2]> {
    let n = x.len().min(y.len());
    let rising = || x[..n].windows(2).all(|w| w[0] <= w[1]) && y[..n].iter().all(|v| v.is_finite());
    match shown {
        Some((x0, x1)) if n > MAX_POINTS && x1 > x0 && rising() => {
            let mut out = Vec::with_capacity(MAX_POINTS + 4);
            crate::signal::decimate::min_max_into(&x[..n], &y[..n], x0, x1, MAX_POINTS / 2, &mut out);
            let (first, last) = ([x[0], y[0]], [x[n - 1], y[n - 1]]);
            if out.first() != Some(&first) {
                out.insert(0, first);
            }
            if out.last() != Some(&last) {
                out.push(last);
            }
            out
        }
        _ => thinned(x, y),
    }
}

/// Draw the series of `a` into a plot (a NaN splits a line; pieces share the legend entry).
pub fn draw(p: &mut egui_plot::PlotUi, a: &Axes) {
    let b = p.plot_bounds();
    let shown = Some((b.min()[0], b.max()[0])).filter(|(x0, x1)| x0.is_finite() && x1.is_finite());
    for s in &a.series {
        let c = colour(s.colour);
        // Unnamed items stay out of egui's legend.
        let name = if s.legend { s.name.as_str() } else { "" };
        match &s.kind {
            Kind::Line { width, dash } => {
                let pts = line_points(&s.x, &s.y, shown);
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
            Kind::Spans { ends, opacity } => {
                // Unnamed: egui would write the name inside every span.
                for (&x0, &x1) in s.x.iter().zip(ends).filter(|(a, b)| a.is_finite() && b.is_finite()) {
                    p.span(Span::new("", x0.min(x1)..=x0.max(x1)).fill(c.gamma_multiply(*opacity as f32)).border_width(0.0));
                }
                // The legend entry: one invisible point on the data at the first span's start.
                let data = a.series.iter().find(|o| o.has_data() && o.x.len() == o.y.len() && !o.x.is_empty());
                if let (true, Some(d), Some(&x0)) = (s.legend, data, s.x.first()) {
                    let i = d.x.partition_point(|&x| x < x0).min(d.x.len() - 1);
                    if d.x[i].is_finite() && d.y[i].is_finite() {
                        p.points(
                            Points::new(name, PlotPoints::from(vec![[d.x[i], d.y[i]]]))
                                .color(c.gamma_multiply(*opacity as f32))
                                .radius(0.0),
                        );
                    }
                }
            }
            Kind::VLines { width } => {
                for &x in &s.x {
                    p.vline(VLine::new("", x).color(c).width(*width as f32));
                }
            }
            Kind::Bars { width, offset, interval } => {
                let n = s.x.len().min(s.y.len());
                let bars: Vec<Bar> = (0..n)
                    .filter(|&i| s.x[i].is_finite() && s.y[i].is_finite())
                    .map(|i| {
                        let b = Bar::new(s.x[i] + offset, s.y[i]).width(*width).fill(c);
                        match a.category_at(s.x[i]) {
                            Some(cat) => b.name(cat),
                            None => b,
                        }
                    })
                    .collect();
                p.bar_chart(BarChart::new(name, bars).color(c));
                let ink = Color32::GRAY;
                for (i, iv) in interval.iter().flatten().enumerate().take(n) {
                    if !(s.x[i].is_finite() && iv[0].is_finite() && iv[1].is_finite()) {
                        continue;
                    }
                    let (xm, cap) = (s.x[i] + offset, 0.25 * width);
                    for seg in [[[xm, iv[0]], [xm, iv[1]]], [[xm - cap, iv[0]], [xm + cap, iv[0]]], [[xm - cap, iv[1]], [xm + cap, iv[1]]]]
                    {
                        p.line(Line::new("", PlotPoints::from(seg.to_vec())).color(ink).width(1.0));
                    }
                }
            }
        }
    }
}

/// Show one axes of the library description in `plot` (its id, size and links set by the view):
/// axis labels with units, the 1-2-5 grid, the legend where the axes has one; right-click for the
/// exports. Returns the plot's response and an export the user asked for.
pub fn show(ui: &mut egui::Ui, plot: Plot<'_>, a: &Axes, x_label: bool) -> (PlotResponse<()>, Option<ExportRequest>) {
    let mut plot = super::plots::nice_y(plot).y_axis_label(a.y.label());
    if a.categories.is_empty() {
        plot = super::plots::nice_x(plot);
    } else {
        // One mark per category, labelled with its name (names need less room than numbers).
        let (marks, names) = (a.categories.clone(), a.categories.clone());
        let axis = egui_plot::AxisHints::new_x()
            .label_spacing(30.0..=40.0)
            .formatter(move |m, _| names.iter().find(|(x, _)| (x - m.value).abs() < 1e-6).map(|(_, n)| n.clone()).unwrap_or_default());
        plot = plot
            .custom_x_axes(vec![axis])
            .show_grid([false, true])
            .x_grid_spacer(move |_| marks.iter().map(|&(x, _)| egui_plot::GridMark { value: x, step_size: 1.0 }).collect());
    }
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
    if !a.categories.is_empty() {
        let (x0, x1, _, _) = a.bounds();
        plot = plot.include_x(x0).include_x(x1);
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
            super::plots::no_torque_note(ui, note);
        }
        if !drawn(a) {
            continue;
        }
        let last = i + 1 == n;
        // The wheel is the page's (these columns sit in scrolling views): drag pans, Ctrl+wheel
        // zooms (docs/window.md).
        let plot = Plot::new((id, i))
            .allow_scroll(false)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_signal_keeps_its_peaks_its_ends_and_every_sample_when_zoomed() {
        // An hour at 100 Hz with one 1-sample spike.
        let n = 360_000;
        let x: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let mut y: Vec<f64> = x.iter().map(|t| (0.1 * t).sin()).collect();
        y[123_457] = 5.0;
        let all = line_points(&x, &y, Some((0.0, x[n - 1])));
        assert!(all.len() <= MAX_POINTS + 4, "{} points", all.len());
        assert!(all.iter().any(|p| p[1] == 5.0), "the spike survives");
        assert_eq!((all[0], all[all.len() - 1]), ([x[0], y[0]], [x[n - 1], y[n - 1]]));
        // Zoomed to 5 s: every sample there, plus the two ends of the drive.
        let z = line_points(&x, &y, Some((1234.0, 1239.0)));
        let inside = z.iter().filter(|p| p[0] >= 1234.0 && p[0] <= 1239.0).count();
        assert_eq!(inside, 501);
        assert!(z.contains(&[x[0], y[0]]) && z.contains(&[x[n - 1], y[n - 1]]));
        // A loop (x goes back and forth) is thinned evenly, never cut to a range.
        let lx: Vec<f64> = (0..5000).map(|i| (i as f64 * 0.01).sin()).collect();
        assert_eq!(line_points(&lx, &lx, Some((0.0, 0.1))).len(), thinned(&lx, &lx).len());
    }
}
