//! Uniform-grid checks and linear resampling of time series.
//!
//! The metric spec says "non-uniform sampling is resampled to a uniform grid
//! before filtering": the Butterworth design assumes one sample rate, so logs
//! with jitter or dropped samples are first mapped onto `t0 + k*dt`.
//!
//! Interpolation is MATLAB `interp1(t, x, tq, 'linear')` inside the data. Outside
//! it MATLAB returns NaN; here the end values are held instead (clamped), so a
//! grid that overshoots the last stamp by rounding never injects NaN into the
//! filter. Time stamps are assumed strictly increasing; [`resample_uniform`]
//! checks that, the lower-level functions do not.

use super::{check_finite, SignalError};

/// Largest grid [`resample_uniform`] builds: a memory budget of 64 MiB per resampled channel
/// (2^23 = 8,388,608 points of `f64`; 23 h at 100 Hz), so the handful of channels a metric or a
/// replay resamples stay well under 1 GB. A longer grid means a gap of hours or days in the time
/// stamps, or a time base read in the wrong unit.
pub const MAX_GRID_LEN: usize = 1 << 23;

/// Slack (in steps) so a span that is a whole number of steps up to rounding keeps its end point.
const GRID_SLACK: f64 = 1e-9;

/// True when every step `t[i+1] - t[i]` is positive and within `rel_tol` of the
/// median step (relative). Fewer than two finite stamps count as uniform;
/// any non-finite stamp makes the series non-uniform.
pub fn is_uniform(t: &[f64], rel_tol: f64) -> bool {
    if t.iter().any(|v| !v.is_finite()) {
        return false;
    }
    if t.len() < 2 {
        return true;
    }
    let Some(dt) = median_step(t) else {
        return false;
    };
    let tol = rel_tol.abs() * dt;
    t.windows(2).all(|w| {
        let step = w[1] - w[0];
        step > 0.0 && (step - dt).abs() <= tol
    })
}

/// Median of the steps `t[i+1] - t[i]` (mean of the two middle steps for an
/// even count, like MATLAB `median`). `None` for fewer than two stamps, a
/// non-finite step, or a median that is not positive.
pub fn median_step(t: &[f64]) -> Option<f64> {
    if t.len() < 2 {
        return None;
    }
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.iter().any(|v| !v.is_finite()) {
        return None;
    }
    steps.sort_unstable_by(f64::total_cmp);
    let m = steps.len() / 2;
    let med = if steps.len() % 2 == 1 { steps[m] } else { 0.5 * (steps[m - 1] + steps[m]) };
    (med > 0.0).then_some(med)
}

/// Linear interpolation of `(t, x)` at `tq`, holding the end values outside
/// `[t[0], t[last]]`. Binary search, O(log n).
///
/// Uses the common length of `t` and `x`; returns NaN when that is zero or `tq` is NaN.
pub fn interp_linear(t: &[f64], x: &[f64], tq: f64) -> f64 {
    let n = t.len().min(x.len());
    let (t, x) = (&t[..n], &x[..n]);
    match clamp_or_none(t, x, tq) {
        Some(v) => v,
        None => {
            let j = t.partition_point(|&v| v <= tq);
            lerp(t, x, j, tq)
        }
    }
}

/// [`interp_linear`] at every query. For non-decreasing `tq` this is a single
/// linear-time walk; a query that steps backwards falls back to binary search,
/// so any order gives correct results.
pub fn interp_linear_many(t: &[f64], x: &[f64], tq: &[f64]) -> Vec<f64> {
    let n = t.len().min(x.len());
    let (t, x) = (&t[..n], &x[..n]);
    let mut j = 1usize; // invariant for interior queries: t[j-1] <= q < t[j]
    tq.iter()
        .map(|&q| {
            if let Some(v) = clamp_or_none(t, x, q) {
                return v;
            }
            // Here t[0] < q < t[n-1], so the walk below stops before n-1.
            if t[j - 1] > q {
                j = t.partition_point(|&v| v <= q);
            }
            while t[j] <= q {
                j += 1;
            }
            lerp(t, x, j, q)
        })
        .collect()
}

/// End-value / NaN cases shared by the interpolators; `None` means `t[0] < q < t[n-1]`.
#[inline]
fn clamp_or_none(t: &[f64], x: &[f64], q: f64) -> Option<f64> {
    match (t.first(), t.last()) {
        _ if q.is_nan() => Some(f64::NAN),
        (None, _) | (_, None) => Some(f64::NAN),
        (Some(&t0), _) if q <= t0 => Some(x[0]),
        (_, Some(&tn)) if q >= tn => Some(x[x.len() - 1]),
        _ => None,
    }
}

/// Interpolate on `[t[j-1], t[j]]`, where `t[j-1] <= q < t[j]` (so no division by zero).
#[inline]
fn lerp(t: &[f64], x: &[f64], j: usize, q: f64) -> f64 {
    let (t0, t1, x0, x1) = (t[j - 1], t[j], x[j - 1], x[j]);
    x0 + (x1 - x0) * ((q - t0) / (t1 - t0))
}

/// Grid `t0 + k*dt` for `k = 0, 1, ...` up to `t1` (included when the span is a
/// whole number of steps, up to rounding). Computed by multiplication, so no
/// error accumulates. Empty when `dt <= 0`, `t1 < t0`, an input is not finite,
/// or the grid would exceed [`MAX_GRID_LEN`] points.
pub fn uniform_grid(t0: f64, t1: f64, dt: f64) -> Vec<f64> {
    match grid_len(t0, t1, dt) {
        Some(len) if len <= MAX_GRID_LEN => (0..len).map(|k| t0 + k as f64 * dt).collect(),
        _ => Vec::new(),
    }
}

/// [`uniform_grid`] for a recording's span: the error says why there is no grid (a step that is not
/// positive, or more than [`MAX_GRID_LEN`] points, e.g. a time base in microseconds read as seconds)
/// instead of an empty grid the caller would index.
pub fn uniform_grid_checked(t0: f64, t1: f64, dt: f64) -> Result<Vec<f64>, SignalError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SignalError::InvalidStep { dt });
    }
    let len = grid_len_f64(t0, t1, dt).ok_or(SignalError::TooFewSamples { len: 0, min: 2 })?;
    if len > MAX_GRID_LEN as f64 {
        return Err(SignalError::GridTooLarge { points: len, limit: MAX_GRID_LEN });
    }
    Ok(uniform_grid(t0, t1, dt))
}

/// Number of grid points, as f64 to survive absurd spans; `None` for invalid input.
fn grid_len_f64(t0: f64, t1: f64, dt: f64) -> Option<f64> {
    let ok = t0.is_finite() && t1.is_finite() && dt.is_finite() && dt > 0.0 && t1 >= t0;
    ok.then(|| ((t1 - t0) / dt + GRID_SLACK).floor() + 1.0)
}

fn grid_len(t0: f64, t1: f64, dt: f64) -> Option<usize> {
    grid_len_f64(t0, t1, dt).filter(|&n| n <= MAX_GRID_LEN as f64).map(|n| n as usize)
}

/// A recording's clock steps longer than this are gaps no grid spans: the data on either side
/// are stretches apart (a logger that stopped, two recordings joined), s.
pub const GRID_GAP_S: f64 = 1.0;

/// The grid a recording's samples are resampled onto: uniform at its median step `dt` within each
/// stretch, and jumping over every step longer than [`GRID_GAP_S`] (and than `10 dt`), so its
/// length follows the samples, not the clock (a day's gap between two stretches adds no point).
/// The error says why there is no grid (more than [`MAX_GRID_LEN`] points).
pub fn stretch_grid(t: &[f64], dt: f64) -> Result<Vec<f64>, SignalError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SignalError::InvalidStep { dt });
    }
    let gap = GRID_GAP_S.max(10.0 * dt);
    let mut grid = Vec::new();
    let mut start = 0;
    for k in 1..=t.len() {
        if k == t.len() || t[k] - t[k - 1] > gap {
            let len = grid_len_f64(t[start], t[k - 1], dt).ok_or(SignalError::TooFewSamples { len: 0, min: 2 })?;
            if grid.len() as f64 + len > MAX_GRID_LEN as f64 {
                return Err(SignalError::GridTooLarge { points: grid.len() as f64 + len, limit: MAX_GRID_LEN });
            }
            grid.extend(uniform_grid(t[start], t[k - 1], dt));
            start = k;
        }
    }
    Ok(grid)
}

/// The longest step of `t` that [`stretch_grid`] does not span, if any: (time before it, length).
pub fn longest_gap(t: &[f64], dt: f64) -> Option<(f64, f64)> {
    let gap = GRID_GAP_S.max(10.0 * dt);
    t.windows(2).filter(|w| w[1] - w[0] > gap).map(|w| (w[0], w[1] - w[0])).max_by(|a, b| a.1.total_cmp(&b.1))
}

/// Resample `(t, x)` onto the uniform grid `t[0] + k*dt` spanning the data.
/// Returns `(grid, values)`.
///
/// Checks what the lower-level functions assume: equal lengths, at least two
/// samples, finite values, strictly increasing stamps, and a usable `dt`.
pub fn resample_uniform(t: &[f64], x: &[f64], dt: f64) -> Result<(Vec<f64>, Vec<f64>), SignalError> {
    if x.len() != t.len() {
        return Err(SignalError::LengthMismatch { what: "values", expected: t.len(), found: x.len() });
    }
    if t.len() < 2 {
        return Err(SignalError::TooFewSamples { len: t.len(), min: 2 });
    }
    check_finite("time stamps", t)?;
    check_finite("values", x)?;
    if let Some(i) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(SignalError::NonMonotonicTime { index: i + 1 });
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SignalError::InvalidStep { dt });
    }
    let grid = uniform_grid_checked(t[0], t[t.len() - 1], dt)?;
    let values = interp_linear_many(t, x, &grid);
    Ok((grid, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniformity() {
        let t: Vec<f64> = (0..100).map(|i| 0.01 * i as f64).collect();
        assert!(is_uniform(&t, 1e-6));
        let mut j = t.clone();
        j[50] += 0.002; // 20 % jitter on two steps
        assert!(!is_uniform(&j, 0.1));
        assert!(is_uniform(&j, 0.25));
        let mut gap = t.clone();
        gap.remove(40); // dropped sample: one double step
        assert!(!is_uniform(&gap, 0.1));
        assert!(!is_uniform(&[0.0, 1.0, 1.0, 2.0], 0.5)); // repeated stamp
        assert!(!is_uniform(&[0.0, f64::NAN, 2.0], 0.5));
        assert!(is_uniform(&[], 0.0));
        assert!(is_uniform(&[3.0], 0.0));
        assert!(is_uniform(&[3.0, 4.0], 0.0));
        assert!(!is_uniform(&[4.0, 3.0], 0.0));
    }

    #[test]
    fn median_step_cases() {
        assert_eq!(median_step(&[]), None);
        assert_eq!(median_step(&[1.0]), None);
        assert_eq!(median_step(&[0.0, 0.5]), Some(0.5));
        // steps 0.1, 0.1, 0.5 -> median 0.1 (robust to the gap)
        assert_eq!(median_step(&[0.0, 0.1, 0.2, 0.7]).map(|v| (v * 1e9).round()), Some(1e8));
        // even count: steps 1, 2, 3, 4 -> 2.5
        assert_eq!(median_step(&[0.0, 1.0, 3.0, 6.0, 10.0]), Some(2.5));
        assert_eq!(median_step(&[0.0, f64::INFINITY]), None);
        assert_eq!(median_step(&[2.0, 1.0, 0.0]), None);
    }

    #[test]
    fn interp_single_point() {
        let t = [0.0, 1.0, 3.0];
        let x = [10.0, 20.0, 0.0];
        assert_eq!(interp_linear(&t, &x, 0.5), 15.0);
        assert_eq!(interp_linear(&t, &x, 1.0), 20.0);
        assert_eq!(interp_linear(&t, &x, 2.0), 10.0);
        assert_eq!(interp_linear(&t, &x, 0.0), 10.0);
        assert_eq!(interp_linear(&t, &x, 3.0), 0.0);
        assert_eq!(interp_linear(&t, &x, -5.0), 10.0); // clamped
        assert_eq!(interp_linear(&t, &x, 9.0), 0.0); // clamped
        assert!(interp_linear(&t, &x, f64::NAN).is_nan());
        assert!(interp_linear(&[], &[], 1.0).is_nan());
        assert_eq!(interp_linear(&[2.0], &[7.0], -1.0), 7.0);
        assert_eq!(interp_linear(&[2.0], &[7.0], 5.0), 7.0);
    }

    #[test]
    fn interp_many_matches_single() {
        let t: Vec<f64> = (0..50).map(|i| (i as f64).powf(1.3) * 0.01).collect();
        let x: Vec<f64> = t.iter().map(|v| (3.0 * v).sin()).collect();
        let sorted: Vec<f64> = (0..400).map(|k| -0.1 + 0.0035 * k as f64).collect();
        let many = interp_linear_many(&t, &x, &sorted);
        for (q, v) in sorted.iter().zip(&many) {
            assert_eq!(*v, interp_linear(&t, &x, *q));
        }
        // Unsorted queries are still correct.
        let shuffled = [0.9, 0.1, 0.5, 0.5, 0.05, 1.2, -1.0, 0.3];
        let many = interp_linear_many(&t, &x, &shuffled);
        for (q, v) in shuffled.iter().zip(&many) {
            assert_eq!(*v, interp_linear(&t, &x, *q));
        }
        assert!(interp_linear_many(&[], &[], &[1.0])[0].is_nan());
    }

    #[test]
    fn interp_reproduces_line_exactly_enough() {
        let t = [0.0, 0.013, 0.021, 0.037, 0.05];
        let x: Vec<f64> = t.iter().map(|v| 4.0 * v - 1.0).collect();
        let q: Vec<f64> = (0..=50).map(|k| 0.001 * k as f64).collect();
        for (qi, v) in q.iter().zip(interp_linear_many(&t, &x, &q)) {
            assert!((v - (4.0 * qi - 1.0)).abs() < 1e-14);
        }
    }

    #[test]
    fn grid() {
        let g = uniform_grid(0.0, 1.0, 0.1);
        assert_eq!(g.len(), 11);
        assert_eq!(g[0], 0.0);
        assert!((g[10] - 1.0).abs() < 1e-15);
        assert!((g[3] - 0.3).abs() < 1e-15); // multiplied, not accumulated
        assert_eq!(uniform_grid(0.0, 0.95, 0.1).len(), 10);
        assert_eq!(uniform_grid(2.0, 2.0, 0.1), vec![2.0]);
        assert!(uniform_grid(1.0, 0.0, 0.1).is_empty());
        assert!(uniform_grid(0.0, 1.0, 0.0).is_empty());
        assert!(uniform_grid(0.0, 1.0, -0.1).is_empty());
        assert!(uniform_grid(0.0, f64::NAN, 0.1).is_empty());
        assert!(uniform_grid(0.0, 1e30, 1e-3).is_empty());
    }

    #[test]
    fn resample_jittered_log() {
        // 0.01 s nominal with deterministic jitter and one dropped sample.
        let mut t: Vec<f64> = (0..200).map(|i| 0.01 * i as f64 + 0.002 * ((i * 7 % 5) as f64 - 2.0) / 2.0).collect();
        t[0] = 0.0;
        t.remove(120);
        let x: Vec<f64> = t.iter().map(|v| 2.0 * v + 0.5).collect();
        assert!(!is_uniform(&t, 0.05));
        let dt = median_step(&t).unwrap();
        let (g, v) = resample_uniform(&t, &x, 0.01).unwrap();
        assert!((dt - 0.01).abs() < 0.002);
        assert!(is_uniform(&g, 1e-9));
        assert_eq!(g.len(), v.len());
        assert!(*g.last().unwrap() <= t[t.len() - 1] + 1e-12);
        for (gi, vi) in g.iter().zip(&v) {
            assert!((vi - (2.0 * gi + 0.5)).abs() < 1e-12);
        }
    }

    #[test]
    fn resample_errors() {
        let t = [0.0, 0.1, 0.2];
        assert_eq!(resample_uniform(&t, &[1.0, 2.0], 0.1), Err(SignalError::LengthMismatch { what: "values", expected: 3, found: 2 }));
        assert_eq!(resample_uniform(&[0.0], &[1.0], 0.1), Err(SignalError::TooFewSamples { len: 1, min: 2 }));
        assert_eq!(resample_uniform(&[0.0, 0.1, 0.1], &[1.0; 3], 0.1), Err(SignalError::NonMonotonicTime { index: 2 }));
        assert_eq!(resample_uniform(&t, &[1.0, f64::NAN, 2.0], 0.1), Err(SignalError::NonFinite { what: "values", index: 1 }));
        assert_eq!(resample_uniform(&t, &[1.0; 3], 0.0), Err(SignalError::InvalidStep { dt: 0.0 }));
        assert!(matches!(resample_uniform(&[0.0, 1e30], &[1.0; 2], 1e-3), Err(SignalError::GridTooLarge { .. })));
    }
}
