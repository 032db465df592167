//! One description of a plot, drawn by two renderers: [`svg`] here (reports, `steertune plot`,
//! the window's *Save as SVG/PNG*) and egui in `app/plots.rs` (the window). A [`Figure`] is a
//! column of [`Axes`]; an axes holds [`Series`] with their names, units and colours. The grid
//! rule ([`grid_marks`]: 1-2-5 steps) and the visible-range CSV export ([`Axes::visible_csv`])
//! live here so the window and the report agree.
//!
//! The builders for the paper's figures (time series, loops, metrics vs speed, assist map,
//! course) are in [`figures`].

pub mod charts;
pub mod figures;
#[cfg(feature = "png")]
pub mod png;
pub mod svg;

/// sRGB colour.
pub type Rgb = [u8; 3];

/// The colours every plot uses (the window's conventions).
pub mod colour {
    use super::Rgb;
    /// The measured car.
    pub const RECORDED: Rgb = [70, 140, 230];
    /// The model (replay or closed loop).
    pub const SIMULATED: Rgb = [235, 120, 40];
    /// Fits and reference lines.
    pub const FIT: Rgb = [150, 150, 150];
    pub const RESIDUAL: Rgb = [200, 70, 160];
    pub const GOOD: Rgb = [80, 180, 90];
    pub const WARN: Rgb = [230, 170, 40];
    pub const ERROR: Rgb = [230, 80, 80];

    /// Colour of a cone distance (b = 35 and 55 m in the paper; others share a third).
    pub fn cone(b: f64) -> Rgb {
        match b.round() as i64 {
            35 => [70, 140, 230],
            55 => [60, 180, 120],
            _ => [180, 120, 220],
        }
    }

    /// Colour of the i-th car when several are compared (distinct on white and on dark grey).
    pub fn car(i: usize) -> Rgb {
        const CARS: [Rgb; 8] =
            [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75], [227, 119, 194], [23, 190, 207]];
        CARS[i % CARS.len()]
    }

    /// `c` mixed towards white by `f` (0 = c, 1 = white): the raw trace under a filtered one.
    pub fn faded(c: Rgb, f: f64) -> Rgb {
        let m = |v: u8| (v as f64 + (255.0 - v as f64) * f.clamp(0.0, 1.0)).round() as u8;
        [m(c[0]), m(c[1]), m(c[2])]
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dash {
    Solid,
    Dashed,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Cross,
    Triangle,
}

/// How a series is drawn.
#[derive(Clone, Debug, PartialEq)]
pub enum Kind {
    Line {
        width: f64,
        dash: Dash,
    },
    Points {
        marker: Marker,
        filled: bool,
        radius: f64,
    },
    /// The area between `lower` and the series' y (same x).
    Band {
        lower: Vec<f64>,
    },
    /// Vertical lines at each x (the series' y is unused).
    VLines {
        width: f64,
    },
    /// Shaded x ranges over the whole height, from each x to its `ends` entry (a drive's
    /// manoeuvres; the series' y is unused).
    Spans {
        ends: Vec<f64>,
        /// Fill opacity, 0-1 (faint spans are the ones that count less).
        opacity: f64,
    },
    /// Bars from 0 to y, `width` wide, centred `offset` right of x (two series side by side at one
    /// category), with whiskers over the interval of each bar where given.
    Bars {
        width: f64,
        offset: f64,
        interval: Option<Vec<[f64; 2]>>,
    },
}

/// One named series of an axes. `x` and `y` have the same length (except for `VLines` and `Spans`).
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub colour: Rgb,
    pub kind: Kind,
    /// Listed in the legend (unnamed helpers such as window edges are not).
    pub legend: bool,
}

impl Series {
    pub fn line(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>, colour: Rgb) -> Self {
        let name = name.into();
        let legend = !name.is_empty();
        Series { name, x, y, colour, kind: Kind::Line { width: 1.5, dash: Dash::Solid }, legend }
    }
    pub fn points(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>, colour: Rgb, marker: Marker, filled: bool) -> Self {
        let name = name.into();
        let legend = !name.is_empty();
        Series { name, x, y, colour, kind: Kind::Points { marker, filled, radius: 4.5 }, legend }
    }
    pub fn band(name: impl Into<String>, x: Vec<f64>, lower: Vec<f64>, upper: Vec<f64>, colour: Rgb) -> Self {
        let name = name.into();
        let legend = !name.is_empty();
        Series { name, x, y: upper, colour, kind: Kind::Band { lower }, legend }
    }
    /// Unnamed vertical lines (metric window edges, assist thresholds).
    /// Shaded ranges `starts[i]..ends[i]` at fill `opacity`; a named series is listed in the legend.
    pub fn spans(name: impl Into<String>, starts: Vec<f64>, ends: Vec<f64>, colour: Rgb, opacity: f64) -> Self {
        let name = name.into();
        let legend = !name.is_empty();
        Series { name, x: starts, y: Vec::new(), colour, kind: Kind::Spans { ends, opacity }, legend }
    }

    pub fn vlines(x: Vec<f64>, colour: Rgb) -> Self {
        Series { name: String::new(), x, y: Vec::new(), colour, kind: Kind::VLines { width: 0.8 }, legend: false }
    }
    /// Bars at the category positions `x` (see [`Axes::categories`]); NaN leaves a gap.
    pub fn bars(name: impl Into<String>, x: Vec<f64>, y: Vec<f64>, colour: Rgb, width: f64, offset: f64) -> Self {
        let name = name.into();
        let legend = !name.is_empty();
        Series { name, x, y, colour, kind: Kind::Bars { width, offset, interval: None }, legend }
    }
    /// Whiskers `[lo, hi]` per bar (a bootstrap interval).
    pub fn with_interval(mut self, iv: Vec<[f64; 2]>) -> Self {
        if let Kind::Bars { interval, .. } = &mut self.kind {
            *interval = Some(iv);
        }
        self
    }
    pub fn dashed(mut self) -> Self {
        if let Kind::Line { dash, .. } = &mut self.kind {
            *dash = Dash::Dashed;
        }
        self
    }
    pub fn width(mut self, w: f64) -> Self {
        if let Kind::Line { width, .. } = &mut self.kind {
            *width = w;
        }
        self
    }
    pub fn radius(mut self, r: f64) -> Self {
        if let Kind::Points { radius, .. } = &mut self.kind {
            *radius = r;
        }
        self
    }
    /// The (x, y) points a data export holds (vertical lines hold none).
    pub fn has_data(&self) -> bool {
        !matches!(self.kind, Kind::VLines { .. } | Kind::Spans { .. })
    }
}

/// A quantity on an axis: its name and unit, shown as "name (unit)".
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Quantity {
    pub name: String,
    pub unit: String,
}

impl Quantity {
    pub fn new(name: &str, unit: &str) -> Self {
        Quantity { name: name.into(), unit: unit.into() }
    }
    pub fn label(&self) -> String {
        if self.unit.is_empty() {
            self.name.clone()
        } else {
            format!("{} ({})", self.name, self.unit)
        }
    }
}

/// Where the legend sits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corner {
    LeftTop,
    RightTop,
    LeftBottom,
    RightBottom,
}

/// One plot: axes with labels and units, series, legend.
#[derive(Clone, Debug, PartialEq)]
pub struct Axes {
    pub title: String,
    pub x: Quantity,
    pub y: Quantity,
    pub series: Vec<Series>,
    /// Values the y range must include (e.g. 0 for metrics).
    pub include_y: Vec<f64>,
    /// None: no legend.
    pub legend: Option<Corner>,
    /// A sentence shown in place of missing data ("no torque channel: ...").
    pub note: Option<String>,
    /// Fixed `[x0, x1, y0, y1]` instead of the data bounds (a zoomed plot saved as it is seen).
    pub view: Option<[f64; 4]>,
    /// Named positions on x (bar charts: phases, parameters) shown instead of a numeric grid.
    pub categories: Vec<(f64, String)>,
}

impl Axes {
    pub fn new(title: impl Into<String>, x: Quantity, y: Quantity) -> Self {
        Axes {
            title: title.into(),
            x,
            y,
            series: Vec::new(),
            include_y: Vec::new(),
            legend: Some(Corner::RightTop),
            note: None,
            view: None,
            categories: Vec::new(),
        }
    }

    /// The name of the category at `x`, if this axes has categories.
    pub fn category_at(&self, x: f64) -> Option<&str> {
        self.categories.iter().find(|(c, _)| (c - x).abs() < 1e-9).map(|(_, n)| n.as_str())
    }

    pub fn push(&mut self, s: Series) {
        self.series.push(s);
    }

    /// Data bounds `(x0, x1, y0, y1)` over every series and `include_y`, widened where empty so
    /// a renderer never divides by zero; 5 % margins on y.
    pub fn bounds(&self) -> (f64, f64, f64, f64) {
        if let Some([x0, x1, y0, y1]) = self.view.filter(|v| v.iter().all(|x| x.is_finite()) && v[1] > v[0] && v[3] > v[2]) {
            return (x0, x1, y0, y1);
        }
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for s in &self.series {
            let ends: &[f64] = match &s.kind {
                Kind::Spans { ends, .. } => ends,
                _ => &[],
            };
            for &x in s.x.iter().chain(ends).filter(|v| v.is_finite()) {
                x0 = x0.min(x);
                x1 = x1.max(x);
            }
            let lower: &[f64] = match &s.kind {
                Kind::Band { lower } => lower,
                _ => &[],
            };
            for &y in s.y.iter().chain(lower).filter(|v| v.is_finite()) {
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
            if let Kind::Bars { width, offset, interval } = &s.kind {
                // Bars stand on 0 and are as wide as drawn; whiskers may reach past them.
                y0 = y0.min(0.0);
                y1 = y1.max(0.0);
                for &x in s.x.iter().filter(|v| v.is_finite()) {
                    x0 = x0.min(x + offset - 0.5 * width - 0.1);
                    x1 = x1.max(x + offset + 0.5 * width + 0.1);
                }
                for &v in interval.iter().flatten().flatten().filter(|v| v.is_finite()) {
                    y0 = y0.min(v);
                    y1 = y1.max(v);
                }
            }
        }
        for &y in &self.include_y {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let widen = |lo: f64, hi: f64| -> (f64, f64) {
            if !(lo.is_finite() && hi.is_finite()) {
                (0.0, 1.0)
            } else if hi - lo <= 1e-12 * (1.0 + lo.abs()) {
                (lo - 0.5 * (1.0 + lo.abs() * 0.1), hi + 0.5 * (1.0 + hi.abs() * 0.1))
            } else {
                (lo, hi)
            }
        };
        let (x0, x1) = widen(x0, x1);
        let (y0, y1) = widen(y0, y1);
        let m = 0.05 * (y1 - y0);
        (x0, x1, y0 - m, y1 + m)
    }

    /// The data inside the rectangle `x0..=x1, y0..=y1` (what a zoomed plot shows) as CSV: a
    /// header of "series: quantity (unit)" names; series sharing the first series' x share one x
    /// column, each other series brings its own; one row per kept sample, empty cells where a
    /// series has no visible sample on that row. Outside the rectangle nothing is written.
    pub fn visible_csv(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> String {
        let inside = |x: f64, y: f64| x >= x0 && x <= x1 && y >= y0 && y <= y1;
        // Key series (legend entries without points) hold no data.
        let data: Vec<&Series> = self.series.iter().filter(|s| s.has_data() && !s.x.is_empty()).collect();
        let shared_x = data.first().map(|s| &s.x);
        // Columns: (header, values). Shared-x series are cut by x alone (rows are samples of
        // the shared grid); a value outside the y range is left empty.
        let mut cols: Vec<(String, Vec<Option<f64>>)> = Vec::new();
        let shared: Vec<&&Series> = data.iter().filter(|s| Some(&s.x) == shared_x && s.x.len() == s.y.len()).collect();
        let mut names: Vec<String> = Vec::new();
        if let Some(x) = shared_x.filter(|_| !shared.is_empty()) {
            let keep: Vec<usize> = (0..x.len()).filter(|&i| x[i] >= x0 && x[i] <= x1).collect();
            if !self.categories.is_empty() {
                names = keep.iter().map(|&i| self.category_at(x[i]).unwrap_or("").to_string()).collect();
            }
            cols.push((self.x.label(), keep.iter().map(|&i| Some(x[i])).collect()));
            for s in &shared {
                let v = keep.iter().map(|&i| Some(s.y[i]).filter(|&y| inside(x[i], y))).collect();
                cols.push((format!("{}: {}", s.name_or("series"), self.y.label()), v));
                if let Kind::Bars { interval: Some(iv), .. } = &s.kind {
                    for (end, k) in [("lower", 0), ("upper", 1)] {
                        let v = keep.iter().map(|&i| iv.get(i).map(|c| c[k])).collect();
                        cols.push((format!("{} {end}: {}", s.name_or("series"), self.y.label()), v));
                    }
                }
            }
        }
        for s in data.iter().filter(|s| Some(&s.x) != shared_x || s.x.len() != s.y.len()) {
            let keep: Vec<usize> = (0..s.x.len().min(s.y.len())).filter(|&i| inside(s.x[i], s.y[i])).collect();
            cols.push((format!("{}: {}", s.name_or("series"), self.x.label()), keep.iter().map(|&i| Some(s.x[i])).collect()));
            cols.push((format!("{}: {}", s.name_or("series"), self.y.label()), keep.iter().map(|&i| Some(s.y[i])).collect()));
        }
        let rows = cols.iter().map(|c| c.1.len()).max().unwrap_or(0);
        let mut out = String::new();
        // A bar chart's rows start with their category's name.
        let category_header = (!names.is_empty()).then(|| "category".to_string());
        out.push_str(&category_header.iter().chain(cols.iter().map(|c| &c.0)).map(|h| csv_field(h)).collect::<Vec<_>>().join(","));
        out.push('\n');
        for r in 0..rows {
            let name = (!names.is_empty()).then(|| csv_field(names.get(r).map_or("", String::as_str)));
            let cells: Vec<String> = name
                .into_iter()
                .chain(
                    cols.iter().map(|c| c.1.get(r).copied().flatten().filter(|v| v.is_finite()).map_or(String::new(), |v| format!("{v}"))),
                )
                .collect();
            out.push_str(&cells.join(","));
            out.push('\n');
        }
        out
    }

    /// A figure of this axes alone (one plot of the window saved on its own).
    pub fn alone(&self, number: &str) -> Figure {
        let mut f = Figure::new(number, self.title.clone());
        f.panels.push(self.clone());
        f
    }

    /// Number of data series (what a legend or an export counts).
    pub fn data_series(&self) -> usize {
        self.series.iter().filter(|s| s.has_data()).count()
    }
}

impl Series {
    fn name_or<'a>(&'a self, fallback: &'a str) -> &'a str {
        if self.name.is_empty() {
            fallback
        } else {
            &self.name
        }
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A figure of the paper: a title, a caption, panels stacked in a column (time series share
/// their x axis: `shared_x`), or side by side (`columns` > 1, the loops).
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// e.g. "Fig. 8".
    pub number: String,
    pub title: String,
    pub caption: String,
    pub panels: Vec<Axes>,
    pub columns: usize,
    pub shared_x: bool,
}

impl Figure {
    pub fn new(number: &str, title: impl Into<String>) -> Self {
        Figure { number: number.into(), title: title.into(), caption: String::new(), panels: Vec::new(), columns: 1, shared_x: false }
    }

    /// CSV of every panel's data (the full range), panels one after another under a
    /// `# panel title` line.
    pub fn csv(&self) -> String {
        let mut out = String::new();
        for a in &self.panels {
            out.push_str(&format!("# {}\n", a.title));
            let (x0, x1, y0, y1) = (f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
            out.push_str(&a.visible_csv(x0, x1, y0, y1));
        }
        out
    }
}

/// One grid line: its value and the largest 1-2-5 step it lies on (which decides whether it is
/// labelled and how thick it is drawn).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridMark {
    pub value: f64,
    pub step: f64,
}

/// The smallest number of the 1-2-5 sequence (…, 0.1, 0.2, 0.5, 1, 2, 5, 10, …) at or above `x`.
pub fn nice_step(x: f64) -> f64 {
    let decade = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * decade).find(|v| *v >= x * (1.0 - 1e-9)).unwrap_or(10.0 * decade)
}

/// Grid lines at 1-2-5 steps over `lo..=hi` (instead of powers of ten, so a short plot of a
/// signal spanning ±0.7 still gets labels at ±0.5 rather than only at 0). `per_unit` is the
/// span in value of one screen unit (point or pixel): thin lines are the finest step at least
/// 8 units apart, the labelled level the finest at least `label_units` apart, thick lines four
/// labels apart. One mark per value, in order, with the largest step it belongs to.
pub fn grid_marks(lo: f64, hi: f64, per_unit: f64, label_units: f64) -> Vec<GridMark> {
    let base = 8.0 * per_unit.abs();
    if !(base.is_finite() && base > 0.0 && lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let fine = nice_step(base);
    let label = nice_step(base * label_units / 8.0);
    let coarse = nice_step(label * 4.0);
    if (hi - lo) / fine > 10_000.0 {
        return Vec::new();
    }
    let mut marks: Vec<GridMark> = Vec::new();
    for step in [fine, label, coarse] {
        let (first, last) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
        marks.extend((first..=last).map(|i| GridMark { value: i as f64 * step, step }));
    }
    marks.sort_by(|a, b| a.value.total_cmp(&b.value).then(b.step.total_cmp(&a.step)));
    marks.dedup_by(|later, kept| (later.value - kept.value).abs() < 0.1 * fine);
    marks
}

/// The labelled step of a grid from [`grid_marks`] with the same arguments.
pub fn label_step(per_unit: f64, label_units: f64) -> f64 {
    nice_step(8.0 * per_unit.abs() * label_units / 8.0)
}

/// A grid value printed with as many decimals as its step needs (a 0.5 step keeps its 0.5).
pub fn grid_label(value: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let s = format!("{:.*}", decimals, value);
    // "-0.0" reads as a different value than the 0 it is.
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_labelled_grid_level_is_a_one_two_five_step_at_least_25_units_apart() {
        // A plot 115 units tall spanning ±0.75 g.
        let per = 1.5 / 115.0;
        let marks = grid_marks(-0.75, 0.75, per, 25.0);
        let at = |v: f64| marks.iter().find(|m| (m.value - v).abs() < 1e-9).map(|m| m.step);
        // Thin lines every 0.2 g (8 units = 0.104 g); labels every 0.5 g (38 units); thick every 2 g.
        assert_eq!(at(0.2), Some(0.2));
        assert_eq!(at(0.5), Some(0.5));
        assert_eq!(at(-0.5), Some(0.5));
        assert_eq!(at(0.0), Some(2.0));
        assert_eq!(at(0.3), None);
        assert_eq!(label_step(per, 25.0), 0.5);
        let values: Vec<f64> = marks.iter().map(|m| m.value).collect();
        assert!(values.windows(2).all(|w| w[1] > w[0]), "one mark per value, in order: {values:?}");
    }

    #[test]
    fn grid_labels_keep_the_decimals_of_their_step() {
        assert_eq!(grid_label(0.5, 0.5), "0.5");
        assert_eq!(grid_label(-0.0, 0.5), "0.0");
        assert_eq!(grid_label(-1e-17, 1.0), "0");
        assert_eq!(grid_label(20.0, 10.0), "20");
        assert_eq!(grid_label(0.25, 0.05), "0.25");
        assert_eq!(nice_step(0.104), 0.2);
        assert_eq!(nice_step(3.0), 5.0);
        assert_eq!(nice_step(7.0), 10.0);
    }

    #[test]
    fn visible_csv_holds_only_the_rectangle() {
        let x: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = x.iter().map(|t| t.sin()).collect();
        let mut a = Axes::new("t", Quantity::new("time", "s"), Quantity::new("ay", "g"));
        a.push(Series::line("recorded", x.clone(), y.clone(), colour::RECORDED));
        a.push(Series::points("marks", vec![1.0, 5.0], vec![0.0, 0.0], colour::ERROR, Marker::Cross, false));
        a.push(Series::vlines(vec![2.0], colour::FIT));
        let csv = a.visible_csv(2.0, 3.0, -2.0, 2.0);
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some("time (s),recorded: ay (g),marks: time (s),marks: ay (g)"));
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        // Samples 2.0..=3.0 s at 0.1 s (11, up to rounding of i*0.1), no mark inside.
        let times: Vec<f64> = rows.iter().map(|r| r[0].parse().unwrap()).collect();
        assert!(times.iter().all(|t| (2.0..=3.0).contains(t)), "{times:?}");
        assert!((10..=11).contains(&times.len()));
        assert!(rows.iter().all(|r| r[2].is_empty() && r[3].is_empty()));
    }
}
