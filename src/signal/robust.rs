//! Robust linear regression, reproducing MATLAB `robustfit` with its defaults.
//!
//! The metric spec asks for "iteratively reweighted least squares with Tukey's
//! bisquare weights, tuning constant 4.685, scale = MAD/0.6745 of the residuals
//! with leverage adjustment (MATLAB robustfit defaults), at most 50
//! iterations", reporting slope, intercept and Pearson correlation. Metric-vs-
//! speed fits see occasional gross outliers (a failed manoeuvre, a sensor
//! spike), which plain least squares would follow.
//!
//! [`robustfit`] follows MATLAB `statrobustfit` step by step:
//! 1. `X = [1, x1..xk]`; ordinary least squares by pivoted QR; error when the
//!    rank (MATLAB tolerance `max(n,p)*eps*|R11|`) is below `p`.
//! 2. Leverage `h = min(0.9999, diag(hat))`, `adj = 1/sqrt(1-h)`.
//! 3. `tiny_s = 1e-6*std(y)` (or 1 when that is 0) floors the scale so an
//!    almost exact fit does not flag every sample as an outlier.
//! 4. Repeat at most 50 times until every `|b - b0| <= sqrt(eps)*max(|b|,|b0|)`:
//!    `radj = (y - Xb).*adj`; `s = madsigma(radj, p)` (median of `|radj|` after
//!    dropping the `p-1` smallest, divided by 0.6745);
//!    `u = radj/(max(s,tiny_s)*4.685)`; `w = (|u|<1).*(1-u.^2).^2`; weighted
//!    least squares with `w`.
//!
//! MATLAB would continue with a singular weighted fit (warning, Inf/NaN); here
//! that is an error. The systems are tiny (p <= 3 in practice), so the QR is
//! written out here rather than pulling in a linear-algebra crate.

use super::{check_finite, SignalError};

/// Tukey bisquare tuning constant (95 % efficiency at the normal), MATLAB default.
pub const BISQUARE_TUNE: f64 = 4.685;
/// MAD of a standard normal: `MAD / 0.6745` estimates sigma.
pub const MAD_NORMALIZER: f64 = 0.6745;
/// MATLAB `iterlim`.
pub const MAX_ITERATIONS: usize = 50;
/// Leverage clamp, so `1/sqrt(1-h)` stays finite.
const MAX_LEVERAGE: f64 = 0.9999;

/// Result of [`robustfit`].
#[derive(Clone, Debug, PartialEq)]
pub struct RobustFit {
    /// Intercept first, then one coefficient per predictor column.
    pub coefficients: Vec<f64>,
    /// Final bisquare weights in `[0, 1]` (MATLAB `stats.w`); 0 marks a rejected outlier.
    pub weights: Vec<f64>,
    /// Weighted least-squares fits performed (at most [`MAX_ITERATIONS`]).
    pub iterations: usize,
    /// False when the iteration limit was reached before the coefficients settled.
    pub converged: bool,
    /// Robust residual scale: MAD/0.6745 of the leverage-adjusted final residuals (MATLAB `stats.mad_s`).
    pub scale: f64,
}

/// Robust straight line `y = intercept + slope * x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineFit {
    pub slope: f64,
    pub intercept: f64,
    /// Plain Pearson correlation of `x` and `y` (0 when `y` is constant).
    pub correlation: f64,
    /// Number of samples.
    pub n: usize,
}

/// MATLAB `robustfit(X, y)` with default bisquare weights; `columns` are the
/// predictors `x1..xk` (the intercept is added). Needs `n >= k + 2` samples.
pub fn robustfit(columns: &[&[f64]], y: &[f64]) -> Result<RobustFit, SignalError> {
    irls(columns, y, true)
}

/// [`robustfit`]; without `with_scale` the final scale (one more residual pass and selection) is
/// not computed and is NaN.
fn irls(columns: &[&[f64]], y: &[f64], with_scale: bool) -> Result<RobustFit, SignalError> {
    let x = design(columns, y)?;
    let (n, p) = (y.len(), x.len());

    let (mut b, leverage) = if let [_, x1] = x.as_slice() {
        // A line: least squares and leverage in closed form (h = 1/n + (x - xm)^2 / Sxx), the
        // values the QR gives up to rounding, with the QR's rank test.
        let b = weighted_line(x1, y, &vec![1.0; n]).ok_or(SignalError::RankDeficient)?;
        let xm = x1.iter().sum::<f64>() / n as f64;
        let sxx: f64 = x1.iter().map(|v| (v - xm) * (v - xm)).sum();
        (b, x1.iter().map(|v| 1.0 / n as f64 + (v - xm) * (v - xm) / sxx).collect())
    } else {
        let qr = Qr::new(x.clone());
        if qr.rank() < p {
            return Err(SignalError::RankDeficient);
        }
        (qr.solve(y), qr.leverage())
    };
    let adj: Vec<f64> = leverage.into_iter().map(|h| 1.0 / (1.0 - h.min(MAX_LEVERAGE)).sqrt()).collect();

    let tiny_s = match 1e-6 * sample_std(y) {
        0.0 => 1.0,
        s => s,
    };
    let tol = f64::EPSILON.sqrt();

    let mut b0 = vec![0.0; p];
    let mut w = vec![1.0; n];
    let mut radj = vec![0.0; n];
    let mut scratch: Vec<u64> = Vec::with_capacity(n);
    let mut prev_s = f64::NAN;
    let mut iterations = 0;
    let converged = loop {
        if iterations > 0 && b.iter().zip(&b0).all(|(bj, b0j)| (bj - b0j).abs() <= tol * bj.abs().max(b0j.abs())) {
            break true;
        }
        if iterations == MAX_ITERATIONS {
            break false;
        }
        iterations += 1;

        adjusted_residuals(&x, y, &b, &adj, &mut radj);
        let s = madsigma_near(&radj, p, &mut scratch, (iterations > 1).then_some(prev_s * MAD_NORMALIZER));
        prev_s = s;
        let inv_denom = 1.0 / (s.max(tiny_s) * BISQUARE_TUNE);
        if let [_, x1] = x.as_slice() {
            // A line: the weights and the weighted sums in one pass, shifted by the last fit's
            // point on the line (any shift gives the same sums up to rounding).
            let shift = (x1[n / 2], b[0] + b[1] * x1[n / 2]);
            b0 = b;
            b = weights_and_line(x1, y, &radj, inv_denom, &mut w, shift)
                .ok_or(SignalError::WeightedRankDeficient { iteration: iterations })?;
            continue;
        }
        for (wi, ri) in w.iter_mut().zip(&radj) {
            let u = ri * inv_denom;
            *wi = if u.abs() < 1.0 {
                let t = 1.0 - u * u;
                t * t
            } else {
                0.0
            };
        }
        b0 = b;
        b = weighted_fit(&x, y, &w).ok_or(SignalError::WeightedRankDeficient { iteration: iterations })?;
    };

    let scale = if with_scale {
        adjusted_residuals(&x, y, &b, &adj, &mut radj);
        madsigma_near(&radj, p, &mut scratch, Some(prev_s * MAD_NORMALIZER))
    } else {
        f64::NAN
    };
    Ok(RobustFit { coefficients: b, weights: w, iterations, converged, scale })
}

/// Ordinary least squares with an intercept (the starting point of [`robustfit`]).
/// Coefficients are intercept first. Same input requirements as [`robustfit`].
pub fn ols_fit(columns: &[&[f64]], y: &[f64]) -> Result<Vec<f64>, SignalError> {
    let x = design(columns, y)?;
    let p = x.len();
    let qr = Qr::new(x);
    if qr.rank() < p {
        return Err(SignalError::RankDeficient);
    }
    Ok(qr.solve(y))
}

/// Robust line fit (MATLAB `robustfit(x, y)`) plus the Pearson correlation.
pub fn robust_line(x: &[f64], y: &[f64]) -> Result<LineFit, SignalError> {
    let fit = irls(&[x], y, false)?;
    // x varies (else the fit was rank deficient); a constant y has no
    // measurable association, reported as 0 rather than NaN.
    let correlation = match pearson(x, y) {
        Ok(r) => r,
        Err(SignalError::ZeroVariance { .. }) => 0.0,
        Err(e) => return Err(e),
    };
    Ok(LineFit { slope: fit.coefficients[1], intercept: fit.coefficients[0], correlation, n: y.len() })
}

/// Robust polynomial fit `c0 + c1 x + ... + c_d x^d` (predictors `x, x^2, ...`
/// passed to [`robustfit`]). Returns `c` in increasing power, for [`poly_eval`].
pub fn robust_poly(x: &[f64], y: &[f64], degree: usize) -> Result<Vec<f64>, SignalError> {
    if x.len() != y.len() {
        return Err(SignalError::LengthMismatch { what: "x", expected: y.len(), found: x.len() });
    }
    // Checked before the power columns are built, so a huge degree cannot allocate.
    let coefficients = degree.saturating_add(1);
    if y.len() <= coefficients {
        return Err(SignalError::NotEnoughData { n: y.len(), coefficients, needed: coefficients.saturating_add(1) });
    }
    check_finite("x", x)?;
    let powers: Vec<Vec<f64>> = (1..=degree)
        .map(|k| {
            let k = i32::try_from(k).unwrap_or(i32::MAX);
            x.iter().map(|v| v.powi(k)).collect()
        })
        .collect();
    let columns: Vec<&[f64]> = powers.iter().map(Vec::as_slice).collect();
    Ok(robustfit(&columns, y)?.coefficients)
}

/// Evaluate `c[0] + c[1] x + c[2] x^2 + ...` (Horner). Empty `c` gives 0.
pub fn poly_eval(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, ci| acc * x + ci)
}

/// Pearson correlation coefficient of `x` and `y` (two-pass, clamped to [-1, 1]).
pub fn pearson(x: &[f64], y: &[f64]) -> Result<f64, SignalError> {
    if x.len() != y.len() {
        return Err(SignalError::LengthMismatch { what: "y", expected: x.len(), found: y.len() });
    }
    let n = x.len();
    if n < 2 {
        return Err(SignalError::NotEnoughData { n, coefficients: 2, needed: 2 });
    }
    check_finite("x", x)?;
    check_finite("y", y)?;
    let mx = mean(x);
    let my = mean(y);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (xi, yi) in x.iter().zip(y) {
        let (dx, dy) = (xi - mx, yi - my);
        sxy += dx * dy;
        sxx += dx * dx;
        syy += dy * dy;
    }
    if sxx == 0.0 {
        return Err(SignalError::ZeroVariance { what: "x" });
    }
    if syy == 0.0 {
        return Err(SignalError::ZeroVariance { what: "y" });
    }
    Ok((sxy / (sxx.sqrt() * syy.sqrt())).clamp(-1.0, 1.0))
}

// ---------------------------------------------------------------------------
// Internals

/// Validate inputs and build the design matrix as columns, intercept first.
fn design(columns: &[&[f64]], y: &[f64]) -> Result<Vec<Vec<f64>>, SignalError> {
    let n = y.len();
    for c in columns {
        if c.len() != n {
            return Err(SignalError::LengthMismatch { what: "x", expected: n, found: c.len() });
        }
    }
    let p = columns.len() + 1;
    if n < p + 1 {
        return Err(SignalError::NotEnoughData { n, coefficients: p, needed: p + 1 });
    }
    for c in columns {
        check_finite("x", c)?;
    }
    check_finite("y", y)?;
    let mut x = Vec::with_capacity(p);
    x.push(vec![1.0; n]);
    x.extend(columns.iter().map(|c| c.to_vec()));
    Ok(x)
}

/// `radj = (y - X b) .* adj`.
fn adjusted_residuals(x: &[Vec<f64>], y: &[f64], b: &[f64], adj: &[f64], radj: &mut [f64]) {
    // A line, every metric's fit: without the loop over columns (this runs once per iteration).
    if let ([_, x1], [b0, b1]) = (x, b) {
        for (((ri, yi), ai), xi) in radj.iter_mut().zip(y).zip(adj).zip(x1) {
            *ri = (yi - (b0 + xi * b1)) * ai;
        }
        return;
    }
    for (i, (ri, (yi, ai))) in radj.iter_mut().zip(y.iter().zip(adj)).enumerate() {
        let fit: f64 = x.iter().zip(b).map(|(col, bj)| col[i] * bj).sum();
        *ri = (yi - fit) * ai;
    }
}

/// MATLAB `madsigma`: median of `|r|` without its `p-1` smallest values, over 0.6745.
/// `scratch` is reused between the iterations of one fit.
///
/// With a guess of that median (the previous IRLS iteration's), one pass
/// counts the values below a band around the guess and keeps those inside it, and the median is
/// selected among the kept ones (about a tenth of them) when it lies in the band; otherwise, or
/// without a guess, among all. The same value either way.
fn madsigma_near(r: &[f64], p: usize, scratch: &mut Vec<u64>, guess: Option<f64>) -> f64 {
    // Non-negative finite doubles order as their bit patterns do, so selections compare integers.
    let drop = p.max(1) - 1;
    let m = r.len().saturating_sub(drop);
    if m == 0 {
        return f64::NAN;
    }
    // Rank of the (upper) median in the whole sorted |r|, and whether the rank below is needed.
    let k = drop + m / 2;
    let even = m.is_multiple_of(2);
    let med = |hi: u64, below: u64| {
        let hi = f64::from_bits(hi);
        (if even { 0.5 * (f64::from_bits(below) + hi) } else { hi }) / MAD_NORMALIZER
    };
    if let Some(g) = guess.filter(|g| g.is_finite() && *g > 0.0) {
        let (lo, hi) = ((0.9 * g).to_bits(), (1.1 * g).to_bits());
        scratch.clear();
        let (mut below, mut max_below) = (0usize, 0u64);
        for v in r {
            let b = v.abs().to_bits();
            if b < lo {
                below += 1;
                max_below = max_below.max(b);
            } else if b <= hi {
                scratch.push(b);
            }
        }
        if below <= k && k < below + scratch.len() {
            let (lower, at, _) = scratch.select_nth_unstable(k - below);
            let at = *at;
            let under = if k > below { lower.iter().copied().max().unwrap_or(0) } else { max_below };
            return med(at, under);
        }
    }
    scratch.clear();
    scratch.extend(r.iter().map(|v| v.abs().to_bits()));
    let (lower, at, _) = scratch.select_nth_unstable(k);
    let at = *at;
    med(at, lower.iter().copied().max().unwrap_or(0))
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sample standard deviation (`n-1`), as MATLAB `std`.
fn sample_std(v: &[f64]) -> f64 {
    let m = mean(v);
    let ss: f64 = v.iter().map(|x| (x - m) * (x - m)).sum();
    (ss / (v.len() as f64 - 1.0)).sqrt()
}

/// Weighted least squares (MATLAB `wfit`): QR of `sqrt(w).*X`; `None` if rank deficient.
fn weighted_fit(x: &[Vec<f64>], y: &[f64], w: &[f64]) -> Option<Vec<f64>> {
    // A line (intercept + one predictor), every metric's fit: closed form, no QR per iteration.
    if x.len() == 2 {
        return weighted_line(&x[1], y, w);
    }
    let sw: Vec<f64> = w.iter().map(|v| v.sqrt()).collect();
    let xw: Vec<Vec<f64>> = x.iter().map(|col| col.iter().zip(&sw).map(|(a, s)| a * s).collect()).collect();
    let yw: Vec<f64> = y.iter().zip(&sw).map(|(a, s)| a * s).collect();
    let p = xw.len();
    let qr = Qr::new(xw);
    (qr.rank() == p).then(|| qr.solve(&yw))
}

/// Weighted least squares of y = b0 + b1 x in closed form from centred sums (two passes, no
/// allocation but the result): the solution the QR of sqrt(w) [1 x] gives, with the same rank
/// test. For two columns with Gram matrix G, pivoted QR has |r00| = the larger column norm and
/// |r11| = sqrt(det G) / |r00|, with det G = (sum w) (sum w (x - xm)^2); rank 2 needs |r11| above
/// n eps |r00|.
fn weighted_line(x: &[f64], y: &[f64], w: &[f64]) -> Option<Vec<f64>> {
    // The sums run in four interleaved partial sums (samples i mod 4) added at the end: one
    // running sum is a chain of dependent additions, four run side by side. Only rounding differs.
    let lanes = |f: &dyn Fn(f64, f64, f64) -> [f64; 2]| -> [f64; 2] {
        let mut acc = [[0.0; 2]; 4];
        let (xc, yc, wc) = (x.chunks_exact(4), y.chunks_exact(4), w.chunks_exact(4));
        let tail = xc.remainder().iter().zip(yc.remainder()).zip(wc.remainder());
        for ((xs, ys), ws) in xc.zip(yc).zip(wc) {
            for l in 0..4 {
                let v = f(xs[l], ys[l], ws[l]);
                acc[l][0] += v[0];
                acc[l][1] += v[1];
            }
        }
        for ((&xi, &yi), &wi) in tail {
            let v = f(xi, yi, wi);
            acc[0][0] += v[0];
            acc[0][1] += v[1];
        }
        [(acc[0][0] + acc[1][0]) + (acc[2][0] + acc[3][0]), (acc[0][1] + acc[1][1]) + (acc[2][1] + acc[3][1])]
    };
    let [sw, swx] = lanes(&|xi, _, wi| [wi, wi * xi]);
    let [swy, swxx] = lanes(&|xi, yi, wi| [wi * yi, wi * xi * xi]);
    // (Weights are finite and non-negative, so sum w is a number.)
    if sw <= 0.0 {
        return None;
    }
    let (xm, ym) = (swx / sw, swy / sw);
    let [sxx, sxy] = lanes(&|xi, yi, wi| {
        let dx = xi - xm;
        [wi * dx * dx, wi * dx * (yi - ym)]
    });
    let r00_sq = sw.max(swxx);
    let tol = x.len().max(2) as f64 * f64::EPSILON;
    let r11_r00 = (sw * sxx).sqrt();
    if r11_r00.is_nan() || r11_r00 <= tol * r00_sq {
        return None;
    }
    let b1 = sxy / sxx;
    Some(vec![ym - b1 * xm, b1])
}

/// The bisquare weights of the adjusted residuals `radj` (scale folded into `inv_denom`), written
/// to `w`, and the weighted line fit with them: [`weighted_line`] in one pass, its sums taken
/// about `shift` (a point near the weighted means) and corrected, sum w (x - xm)^2 =
/// sum w (x - c)^2 - (sum w (x - c))^2 / sum w, in four interleaved partial sums.
fn weights_and_line(x: &[f64], y: &[f64], radj: &[f64], inv_denom: f64, w: &mut [f64], shift: (f64, f64)) -> Option<Vec<f64>> {
    let (c, d) = shift;
    let mut acc = [[0.0; 5]; 4];
    let n = x.len().min(y.len()).min(radj.len()).min(w.len());
    let (x, y, radj, w) = (&x[..n], &y[..n], &radj[..n], &mut w[..n]);
    for i in 0..n {
        let u = radj[i] * inv_denom;
        let t = 1.0 - u * u;
        let wi = if u.abs() < 1.0 { t * t } else { 0.0 };
        w[i] = wi;
        let (dx, dy) = (x[i] - c, y[i] - d);
        let a = &mut acc[i % 4];
        a[0] += wi;
        a[1] += wi * dx;
        a[2] += wi * dy;
        a[3] += wi * dx * dx;
        a[4] += wi * dx * dy;
    }
    let t = |k: usize| (acc[0][k] + acc[1][k]) + (acc[2][k] + acc[3][k]);
    let (sw, sx, sy, sxx_c, sxy_c) = (t(0), t(1), t(2), t(3), t(4));
    if sw <= 0.0 {
        return None;
    }
    let (xm, ym) = (c + sx / sw, d + sy / sw);
    let sxx = sxx_c - sx * sx / sw;
    let sxy = sxy_c - sx * sy / sw;
    // The rank test of `weighted_line`: sum w x^2 from the shifted sums.
    let swxx = sxx_c + 2.0 * c * sx + c * c * sw;
    let r00_sq = sw.max(swxx);
    let tol = n.max(2) as f64 * f64::EPSILON;
    let r11_r00 = (sw * sxx.max(0.0)).sqrt();
    if r11_r00.is_nan() || r11_r00 <= tol * r00_sq {
        return None;
    }
    let b1 = sxy / sxx;
    Some(vec![ym - b1 * xm, b1])
}

/// Householder QR with column pivoting, `X P = Q R`, for a tall `n x p` matrix
/// stored as `p` columns of length `n`.
struct Qr {
    n: usize,
    /// Householder vector of step k (length `n - k`) and its factor `2/|v|^2`.
    v: Vec<Vec<f64>>,
    tau: Vec<f64>,
    /// Upper-triangular `R`, row-major `p x p`.
    r: Vec<Vec<f64>>,
    /// `perm[k]` = original column in position k.
    perm: Vec<usize>,
}

impl Qr {
    fn new(mut cols: Vec<Vec<f64>>) -> Qr {
        let p = cols.len();
        let n = cols.first().map_or(0, Vec::len);
        let mut perm: Vec<usize> = (0..p).collect();
        let mut v = Vec::with_capacity(p);
        let mut tau = Vec::with_capacity(p);
        for k in 0..p.min(n) {
            // Pivot: largest remaining column norm (first on ties, like LAPACK).
            let norm2 = |c: &[f64]| c[k..].iter().map(|a| a * a).sum::<f64>();
            let mut jmax = k;
            let mut best = norm2(&cols[k]);
            for (j, col) in cols.iter().enumerate().skip(k + 1) {
                let nj = norm2(col);
                if nj > best {
                    best = nj;
                    jmax = j;
                }
            }
            cols.swap(k, jmax);
            perm.swap(k, jmax);

            let norm = best.sqrt();
            let mut vk = cols[k][k..].to_vec();
            let (alpha, t) = if norm == 0.0 {
                (0.0, 0.0)
            } else {
                let alpha = if vk[0] >= 0.0 { -norm } else { norm };
                vk[0] -= alpha;
                let vn2: f64 = vk.iter().map(|a| a * a).sum();
                (alpha, if vn2 == 0.0 { 0.0 } else { 2.0 / vn2 })
            };
            for col in cols.iter_mut().skip(k + 1) {
                reflect(&vk, t, &mut col[k..]);
            }
            cols[k][k] = alpha;
            v.push(vk);
            tau.push(t);
        }
        let r = (0..v.len()).map(|i| (0..p).map(|j| if j >= i { cols[j][i] } else { 0.0 }).collect()).collect();
        Qr { n, v, tau, r, perm }
    }

    /// Numerical rank with MATLAB's tolerance `max(n,p) * eps * |R(1,1)|`.
    fn rank(&self) -> usize {
        let Some(r00) = self.r.first().and_then(|row| row.first()) else {
            return 0;
        };
        let tol = self.n.max(self.perm.len()) as f64 * f64::EPSILON * r00.abs();
        (0..self.r.len()).filter(|&k| self.r[k][k].abs() > tol).count()
    }

    /// Least-squares solution `R \ (Q' y)` in the original column order (full rank assumed).
    fn solve(&self, y: &[f64]) -> Vec<f64> {
        let mut z = y.to_vec();
        for (k, (vk, &t)) in self.v.iter().zip(&self.tau).enumerate() {
            reflect(vk, t, &mut z[k..]);
        }
        let p = self.r.len();
        let mut c = vec![0.0; p];
        for i in (0..p).rev() {
            let s: f64 = (i + 1..p).map(|j| self.r[i][j] * c[j]).sum();
            c[i] = (z[i] - s) / self.r[i][i];
        }
        let mut b = vec![0.0; self.perm.len()];
        for (k, &orig) in self.perm.iter().enumerate() {
            b[orig] = c[k];
        }
        b
    }

    /// Hat-matrix diagonal: squared row norms of the thin `Q` (= `X(:,perm)/R`).
    fn leverage(&self) -> Vec<f64> {
        let mut h = vec![0.0; self.n];
        let mut e = vec![0.0; self.n];
        for j in 0..self.v.len() {
            e.iter_mut().for_each(|x| *x = 0.0);
            e[j] = 1.0;
            for (k, (vk, &t)) in self.v.iter().zip(&self.tau).enumerate().rev() {
                reflect(vk, t, &mut e[k..]);
            }
            h.iter_mut().zip(&e).for_each(|(hi, qi)| *hi += qi * qi);
        }
        h
    }
}

/// Apply `I - t v v'` to `a` in place.
#[inline]
fn reflect(v: &[f64], t: f64, a: &mut [f64]) {
    let s = t * v.iter().zip(a.iter()).map(|(vi, ai)| vi * ai).sum::<f64>();
    a.iter_mut().zip(v).for_each(|(ai, vi)| *ai -= s * vi);
}

#[cfg(test)]
#[path = "robust_tests.rs"]
mod tests;
