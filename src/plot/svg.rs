//! The SVG renderer of a [`Figure`]: pure text, no dependencies. Every series is exactly one
//! `<path class="series">` (lines, bands, vertical lines, and all markers of a point series), so a
//! reader or a test can count them; the grid follows [`grid_marks`] as in the window (labels at
//! least 25 px apart on y, 70 px on x).

use std::fmt::Write;

use super::{grid_label, grid_marks, label_step, Axes, Corner, Dash, Figure, Kind, Marker, Rgb, Series};

/// Size of the drawing and a prefix for the ids of clip paths (unique per figure in one HTML page).
#[derive(Clone, Debug)]
pub struct SvgOptions {
    pub width: f64,
    /// Height of one panel (plot area plus its title and axis labels).
    pub panel_height: f64,
    pub id_prefix: String,
    /// At most this many points per line (a 100 Hz run of 30 s has 3000; a report needs fewer).
    pub max_points: usize,
}

impl Default for SvgOptions {
    fn default() -> Self {
        SvgOptions { width: 760.0, panel_height: 230.0, id_prefix: "f".into(), max_points: 1500 }
    }
}

const FONT: &str = "DejaVu Sans, Helvetica, Arial, sans-serif";
const LEFT: f64 = 58.0;
const RIGHT: f64 = 12.0;
const TOP: f64 = 22.0;
const BOTTOM: f64 = 36.0;

/// The figure as a standalone SVG document (no XML prolog, so it can also be inlined in HTML).
pub fn render(fig: &Figure, opt: &SvgOptions) -> String {
    let cols = fig.columns.clamp(1, fig.panels.len().max(1));
    let rows = fig.panels.len().div_ceil(cols).max(1);
    let cell_w = opt.width / cols as f64;
    let height = rows as f64 * opt.panel_height;
    let mut s = String::with_capacity(64 * 1024);
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="{FONT}" font-size="11" data-figure="{n}"><title>{t}</title><rect width="{w}" height="{h}" fill="white"/>"#,
        w = opt.width,
        h = height,
        n = esc(&fig.number),
        t = esc(&format!("{} {}", fig.number, fig.title)),
    );
    for (i, a) in fig.panels.iter().enumerate() {
        let (r, c) = (i / cols, i % cols);
        let x = c as f64 * cell_w;
        let y = r as f64 * opt.panel_height;
        // With a shared x axis only the bottom panel needs the x label, but each keeps its tick
        // labels (a printed page has no linked zoom to rely on).
        let show_x_label = !fig.shared_x || i + cols >= fig.panels.len();
        panel(&mut s, a, (x, y, cell_w, opt.panel_height), &format!("{}-{i}", opt.id_prefix), show_x_label, opt.max_points);
    }
    s.push_str("</svg>");
    s
}

fn panel(s: &mut String, a: &Axes, (ox, oy, w, h): (f64, f64, f64, f64), id: &str, show_x_label: bool, max_points: usize) {
    let (px0, py0) = (ox + LEFT, oy + TOP);
    let (pw, ph) = ((w - LEFT - RIGHT).max(10.0), (h - TOP - BOTTOM).max(10.0));
    let (x0, x1, y0, y1) = a.bounds();
    let sx = |x: f64| px0 + (x - x0) / (x1 - x0) * pw;
    let sy = |y: f64| py0 + ph - (y - y0) / (y1 - y0) * ph;
    let _ = write!(s, r#"<g class="axes" data-title="{}">"#, esc(&a.title));
    let _ = write!(s, r#"<text x="{:.1}" y="{:.1}" font-weight="bold">{}</text>"#, px0, oy + 14.0, esc(&a.title));
    let _ = write!(
        s,
        r##"<rect x="{px0:.1}" y="{py0:.1}" width="{pw:.1}" height="{ph:.1}" fill="#fcfcfc" stroke="#999" stroke-width="0.8"/>"##
    );
    // Grid: thin lines, labelled lines, thick lines; labels on the labelled and thick ones.
    let gx = grid_marks(x0, x1, (x1 - x0) / pw, 70.0);
    let gy = grid_marks(y0, y1, (y1 - y0) / ph, 25.0);
    let (lx, ly) = (label_step((x1 - x0) / pw, 70.0), label_step((y1 - y0) / ph, 25.0));
    let mut thin = String::new();
    let mut bold = String::new();
    // Categories replace the numeric x grid (bar charts).
    let gx = if a.categories.is_empty() { gx } else { Vec::new() };
    for m in &gx {
        let xx = sx(m.value);
        let d = if m.step >= lx { &mut bold } else { &mut thin };
        let _ = write!(d, "M{xx:.1} {py0:.1}V{:.1}", py0 + ph);
    }
    for m in &gy {
        let yy = sy(m.value);
        let d = if m.step >= ly { &mut bold } else { &mut thin };
        let _ = write!(d, "M{px0:.1} {yy:.1}H{:.1}", px0 + pw);
    }
    let _ = write!(s, r##"<path class="grid" d="{thin}" stroke="#ececec" stroke-width="0.6" fill="none"/>"##);
    let _ = write!(s, r##"<path class="grid" d="{bold}" stroke="#d4d4d4" stroke-width="0.9" fill="none"/>"##);
    for m in gx.iter().filter(|m| m.step >= lx) {
        let _ =
            write!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#, sx(m.value), py0 + ph + 13.0, grid_label(m.value, lx));
    }
    for (x, name) in a.categories.iter().filter(|(x, _)| x.is_finite() && *x >= x0 && *x <= x1) {
        let _ = write!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#, sx(*x), py0 + ph + 13.0, esc(name));
    }
    for m in gy.iter().filter(|m| m.step >= ly) {
        let _ =
            write!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#, px0 - 4.0, sy(m.value) + 3.5, grid_label(m.value, ly));
    }
    if show_x_label {
        let _ =
            write!(s, r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#, px0 + pw / 2.0, py0 + ph + 28.0, esc(&a.x.label()));
    }
    let (yl_x, yl_y) = (ox + 12.0, py0 + ph / 2.0);
    let _ = write!(
        s,
        r#"<text x="{yl_x:.1}" y="{yl_y:.1}" text-anchor="middle" transform="rotate(-90 {yl_x:.1} {yl_y:.1})">{}</text>"#,
        esc(&a.y.label())
    );
    // Series, clipped to the plot area.
    let _ = write!(
        s,
        r#"<clipPath id="{id}"><rect x="{px0:.1}" y="{py0:.1}" width="{pw:.1}" height="{ph:.1}"/></clipPath><g clip-path="url(#{id})">"#
    );
    for ser in &a.series {
        series(s, ser, &sx, &sy, (py0, py0 + ph), max_points);
    }
    s.push_str("</g>");
    if let Some(note) = &a.note {
        let _ = write!(
            s,
            r##"<text x="{:.1}" y="{:.1}" text-anchor="middle" fill="#b07a00">{}</text>"##,
            px0 + pw / 2.0,
            py0 + 16.0,
            esc(note)
        );
    }
    if let Some(corner) = a.legend {
        legend(s, a, corner, (px0, py0, pw, ph));
    }
    s.push_str("</g>");
}

fn rgb(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Indices of at most `max` points, evenly thinned (the window thins the same way).
fn thinned(n: usize, max: usize) -> impl Iterator<Item = usize> {
    let step = n.div_ceil(max.max(1)).max(1);
    (0..n).step_by(step).chain(if n > 0 && !(n - 1).is_multiple_of(step) { Some(n - 1) } else { None })
}

fn series(s: &mut String, ser: &Series, sx: &dyn Fn(f64) -> f64, sy: &dyn Fn(f64) -> f64, (top, bottom): (f64, f64), max: usize) {
    let c = rgb(ser.colour);
    let name = esc(&ser.name);
    let n = ser.x.len().min(ser.y.len());
    let mut d = String::new();
    match &ser.kind {
        Kind::Line { width, dash } => {
            // A NaN breaks the line (a gap, not a jump to zero).
            let mut pen_down = false;
            for i in thinned(n, max) {
                let (x, y) = (ser.x[i], ser.y[i]);
                if !(x.is_finite() && y.is_finite()) {
                    pen_down = false;
                    continue;
                }
                let _ = write!(d, "{}{:.1} {:.1}", if pen_down { "L" } else { "M" }, sx(x), sy(y));
                pen_down = true;
            }
            let dash = if *dash == Dash::Dashed { r#" stroke-dasharray="6 4""# } else { "" };
            let _ = write!(
                s,
                r#"<path class="series" data-series="{name}" d="{d}" fill="none" stroke="{c}" stroke-width="{width}" stroke-linejoin="round"{dash}/>"#
            );
        }
        Kind::Points { marker, filled, radius } => {
            let r = *radius * 0.8;
            for i in 0..n {
                let (x, y) = (ser.x[i], ser.y[i]);
                if !(x.is_finite() && y.is_finite()) {
                    continue;
                }
                let (xx, yy) = (sx(x), sy(y));
                match marker {
                    Marker::Circle => {
                        let _ =
                            write!(d, "M{:.1} {yy:.1}a{r:.1} {r:.1} 0 1 0 {:.1} 0a{r:.1} {r:.1} 0 1 0 {:.1} 0Z", xx - r, 2.0 * r, -2.0 * r);
                    }
                    Marker::Cross => {
                        let _ = write!(
                            d,
                            "M{:.1} {:.1}L{:.1} {:.1}M{:.1} {:.1}L{:.1} {:.1}",
                            xx - r,
                            yy - r,
                            xx + r,
                            yy + r,
                            xx - r,
                            yy + r,
                            xx + r,
                            yy - r
                        );
                    }
                    Marker::Triangle => {
                        let _ = write!(d, "M{xx:.1} {:.1}L{:.1} {:.1}L{:.1} {:.1}Z", yy - r, xx + r, yy + 0.8 * r, xx - r, yy + 0.8 * r);
                    }
                }
            }
            let fill = if *filled && *marker != Marker::Cross { c.clone() } else { "none".into() };
            let _ = write!(s, r#"<path class="series" data-series="{name}" d="{d}" fill="{fill}" stroke="{c}" stroke-width="1.5"/>"#);
        }
        Kind::Band { lower } => {
            let idx: Vec<usize> = thinned(n.min(lower.len()), max)
                .filter(|&i| ser.x[i].is_finite() && ser.y[i].is_finite() && lower[i].is_finite())
                .collect();
            for (k, &i) in idx.iter().enumerate() {
                let _ = write!(d, "{}{:.1} {:.1}", if k == 0 { "M" } else { "L" }, sx(ser.x[i]), sy(ser.y[i]));
            }
            for &i in idx.iter().rev() {
                let _ = write!(d, "L{:.1} {:.1}", sx(ser.x[i]), sy(lower[i]));
            }
            if !idx.is_empty() {
                d.push('Z');
            }
            let _ = write!(s, r#"<path class="series" data-series="{name}" d="{d}" fill="{c}" fill-opacity="0.2" stroke="none"/>"#);
        }
        Kind::Spans { ends, opacity } => {
            for (&a, &b) in ser.x.iter().zip(ends).filter(|(a, b)| a.is_finite() && b.is_finite()) {
                let (l, r) = (sx(a.min(b)), sx(a.max(b)));
                let _ = write!(d, "M{l:.1} {top:.1}H{r:.1}V{bottom:.1}H{l:.1}Z");
            }
            let _ =
                write!(s, r#"<path class="series" data-series="{name}" d="{d}" fill="{c}" fill-opacity="{opacity:.2}" stroke="none"/>"#);
        }
        Kind::VLines { width } => {
            for &x in ser.x.iter().filter(|v| v.is_finite()) {
                let _ = write!(d, "M{:.1} {top:.1}V{bottom:.1}", sx(x));
            }
            let _ = write!(s, r#"<path class="series" data-series="{name}" d="{d}" fill="none" stroke="{c}" stroke-width="{width}"/>"#);
        }
        Kind::Bars { width, offset, interval } => {
            let mut whiskers = String::new();
            for i in (0..n).filter(|&i| ser.x[i].is_finite() && ser.y[i].is_finite()) {
                let (l, r) = (sx(ser.x[i] + offset - 0.5 * width), sx(ser.x[i] + offset + 0.5 * width));
                let (y0, y1) = (sy(0.0).min(sy(ser.y[i])), sy(0.0).max(sy(ser.y[i])));
                let _ = write!(d, "M{l:.1} {y0:.1}H{r:.1}V{y1:.1}H{l:.1}Z");
                if let Some([lo, hi]) = interval.as_ref().and_then(|iv| iv.get(i)).filter(|c| c[0].is_finite() && c[1].is_finite()) {
                    let (xm, cap) = (0.5 * (l + r), 0.25 * (r - l));
                    let _ = write!(
                        whiskers,
                        "M{xm:.1} {:.1}V{:.1}M{:.1} {:.1}H{:.1}M{:.1} {:.1}H{:.1}",
                        sy(*lo),
                        sy(*hi),
                        xm - cap,
                        sy(*lo),
                        xm + cap,
                        xm - cap,
                        sy(*hi),
                        xm + cap
                    );
                }
            }
            let _ = write!(s, r#"<path class="series" data-series="{name}" d="{d}" fill="{c}" stroke="{c}" stroke-width="0.6"/>"#);
            if !whiskers.is_empty() {
                let _ = write!(s, r##"<path class="whiskers" d="{whiskers}" fill="none" stroke="#333" stroke-width="1"/>"##);
            }
        }
    }
}

fn legend(s: &mut String, a: &Axes, corner: Corner, (px0, py0, pw, ph): (f64, f64, f64, f64)) {
    let entries: Vec<&Series> = a.series.iter().filter(|x| x.legend && !x.name.is_empty()).collect();
    if entries.is_empty() {
        return;
    }
    // Text width estimated at 6 px per character of 11 px DejaVu Sans (no font metrics here).
    let text_w = entries.iter().map(|e| e.name.chars().count()).max().unwrap_or(0) as f64 * 6.0;
    let (bw, bh) = (text_w + 34.0, entries.len() as f64 * 14.0 + 6.0);
    let bx = match corner {
        Corner::LeftTop | Corner::LeftBottom => px0 + 6.0,
        _ => px0 + pw - bw - 6.0,
    };
    let by = match corner {
        Corner::LeftTop | Corner::RightTop => py0 + 6.0,
        _ => py0 + ph - bh - 6.0,
    };
    let _ = write!(
        s,
        r##"<g class="legend"><rect x="{bx:.1}" y="{by:.1}" width="{bw:.1}" height="{bh:.1}" fill="white" fill-opacity="0.8" stroke="#bbb" stroke-width="0.6"/>"##
    );
    for (i, e) in entries.iter().enumerate() {
        let y = by + 12.0 + i as f64 * 14.0;
        let c = rgb(e.colour);
        let (x0, x1) = (bx + 5.0, bx + 25.0);
        match &e.kind {
            Kind::Line { width, dash } => {
                let dash = if *dash == Dash::Dashed { r#" stroke-dasharray="6 4""# } else { "" };
                let _ = write!(s, r#"<path d="M{x0:.1} {:.1}H{x1:.1}" stroke="{c}" stroke-width="{width}"{dash}/>"#, y - 3.5);
            }
            Kind::Points { marker, filled, .. } => {
                let fill = if *filled && *marker != Marker::Cross { c.clone() } else { "none".into() };
                let (xx, yy) = ((x0 + x1) / 2.0, y - 3.5);
                let d = match marker {
                    Marker::Cross => format!("M{:.1} {:.1}l7 7m0 -7l-7 7", xx - 3.5, yy - 3.5),
                    Marker::Triangle => format!("M{xx:.1} {:.1}l4 7h-8Z", yy - 4.0),
                    Marker::Circle => format!("M{:.1} {yy:.1}a3.6 3.6 0 1 0 7.2 0a3.6 3.6 0 1 0 -7.2 0Z", xx - 3.6),
                };
                let _ = write!(s, r#"<path d="{d}" fill="{fill}" stroke="{c}" stroke-width="1.5"/>"#);
            }
            Kind::Bars { .. } => {
                let _ = write!(s, r#"<rect x="{x0:.1}" y="{:.1}" width="20" height="7" fill="{c}"/>"#, y - 7.0);
            }
            Kind::Band { .. } | Kind::VLines { .. } | Kind::Spans { .. } => {
                let _ = write!(s, r#"<rect x="{x0:.1}" y="{:.1}" width="20" height="7" fill="{c}" fill-opacity="0.3"/>"#, y - 7.0);
            }
        }
        let _ = write!(s, r#"<text x="{:.1}" y="{y:.1}">{}</text>"#, x1 + 4.0, esc(&e.name));
    }
    s.push_str("</g>");
}

/// XML text escaping.
pub fn esc(t: &str) -> String {
    let mut o = String::with_capacity(t.len());
    for ch in t.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

#[cfg(test)]
mod tests {
    use super::super::{colour, Quantity};
    use super::*;

    #[test]
    fn a_line_with_a_nan_is_one_path_with_a_gap_and_names_are_escaped() {
        let mut a = Axes::new("a <b>", Quantity::new("x", "m"), Quantity::new("y", "g"));
        a.push(Series::line("car & model", vec![0.0, 1.0, 2.0, 3.0], vec![0.0, f64::NAN, 1.0, 2.0], colour::RECORDED));
        let mut f = Figure::new("Fig. 0", "test");
        f.panels.push(a);
        let svg = render(&f, &SvgOptions::default());
        assert_eq!(svg.matches(r#"class="series""#).count(), 1);
        assert!(svg.contains("car &amp; model") && svg.contains("a &lt;b&gt;"));
        let d = svg.split(r#"data-series="car &amp; model" d=""#).nth(1).unwrap().split('"').next().unwrap();
        // Two moves: the first point, then the restart after the NaN.
        assert_eq!(d.matches('M').count(), 2, "{d}");
    }
}
