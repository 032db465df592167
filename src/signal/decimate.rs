//! Min/max-per-pixel-column decimation for drawing long recordings: an hour at 100 Hz is 360,000
//! samples per channel, far more than a plot has pixels. Keeping the smallest and largest sample of
//! every column (in time order) draws the same envelope as all samples would, so no peak is lost,
//! with at most two points per column.

/// The points of `(t, y)` inside `[t0, t1]` reduced to at most two per column of `columns` equal
/// columns (the first and last sample of the range kept so the line reaches the edges). `t` must
/// increase. Writes into `out` (cleared first) so a redraw reuses its buffer.
pub fn min_max_into(t: &[f64], y: &[f64], t0: f64, t1: f64, columns: usize, out: &mut Vec<[f64; 2]>) {
    out.clear();
    let n = t.len().min(y.len());
    if n == 0 || columns == 0 || t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
        return;
    }
    // One sample either side of the range so the line enters and leaves the plot.
    let a = t[..n].partition_point(|&x| x < t0).saturating_sub(1);
    let b = (t[..n].partition_point(|&x| x <= t1) + 1).min(n);
    if b <= a {
        return;
    }
    if b - a <= 2 * columns {
        out.extend((a..b).map(|i| [t[i], y[i]]));
        return;
    }
    let width = (t1 - t0) / columns as f64;
    let column = |x: f64| (((x - t0) / width).floor().max(-1.0) as i64).min(columns as i64);
    let mut i = a;
    while i < b {
        let c = column(t[i]);
        let (mut lo, mut hi) = (i, i);
        let mut j = i + 1;
        while j < b && column(t[j]) == c {
            if y[j] < y[lo] {
                lo = j;
            }
            if y[j] > y[hi] {
                hi = j;
            }
            j += 1;
        }
        let (p, q) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push([t[p], y[p]]);
        if q != p {
            out.push([t[q], y[q]]);
        }
        i = j;
    }
}

/// As [`min_max_into`], returning a new vector.
pub fn min_max(t: &[f64], y: &[f64], t0: f64, t1: f64, columns: usize) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(2 * columns + 4);
    min_max_into(t, y, t0, t1, columns, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_every_columns_extremes_and_at_most_two_points_each() {
        let t: Vec<f64> = (0..100_000).map(|k| k as f64 * 0.01).collect();
        // A slow wave with single-sample spikes that a plain every-Nth decimation would miss.
        let mut y: Vec<f64> = t.iter().map(|x| (0.01 * x).sin()).collect();
        y[12_345] = 5.0;
        y[67_890] = -7.0;
        let out = min_max(&t, &y, 0.0, 1000.0, 400);
        assert!(out.len() <= 2 * 402, "{}", out.len());
        assert!(out.iter().any(|p| p[1] == 5.0) && out.iter().any(|p| p[1] == -7.0));
        assert!(out.windows(2).all(|w| w[1][0] > w[0][0]), "time order");
        // Each column's min and max over the raw samples are among the points.
        let width = 1000.0 / 400.0;
        for c in [0usize, 57, 123, 399] {
            let (a, b) = (c as f64 * width, (c + 1) as f64 * width);
            let raw: Vec<f64> = t.iter().zip(&y).filter(|(x, _)| **x >= a && **x < b).map(|(_, v)| *v).collect();
            let max = raw.iter().copied().fold(f64::MIN, f64::max);
            let min = raw.iter().copied().fold(f64::MAX, f64::min);
            let pts: Vec<f64> = out.iter().filter(|p| p[0] >= a && p[0] < b).map(|p| p[1]).collect();
            assert!(pts.contains(&max) && pts.contains(&min), "column {c}");
        }
    }

    #[test]
    fn a_zoomed_range_keeps_its_samples_and_its_neighbours() {
        let t: Vec<f64> = (0..1000).map(|k| k as f64).collect();
        let y = t.clone();
        let out = min_max(&t, &y, 100.0, 110.0, 400);
        assert_eq!(out.first(), Some(&[99.0, 99.0]));
        assert_eq!(out.last(), Some(&[111.0, 111.0]));
        assert_eq!(out.len(), 13);
        assert!(min_max(&t, &y, 5.0, 5.0, 10).is_empty());
    }
}
