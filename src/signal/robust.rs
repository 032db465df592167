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
mod tests {
    use super::*;

    fn assert_rel(got: f64, want: f64, rel: f64) {
        assert!((got - want).abs() <= rel * want.abs().max(1e-300), "{got} vs {want}");
    }

    /// The banded selection returns what the full one does, whether the median is in the band,
    /// below it, above it or at its edge, for odd and even counts and p = 1..3.
    #[test]
    fn madsigma_with_a_guess_equals_without_one() {
        let mut scratch = Vec::new();
        let mut state = 12345u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for n in [3usize, 4, 5, 10, 11, 200, 201] {
            let r: Vec<f64> = (0..n).map(|_| next()).collect();
            for p in 1..=3 {
                if n <= p {
                    continue;
                }
                let want = madsigma_near(&r, p, &mut scratch, None);
                let exact = want * MAD_NORMALIZER;
                let mut abs: Vec<f64> = r.iter().map(|v| v.abs()).collect();
                abs.sort_by(f64::total_cmp);
                for guess in [exact, 0.5 * exact, 2.0 * exact, exact / 0.9, exact / 1.1, abs[0], abs[n - 1], 1e-300, 0.0, f64::NAN] {
                    assert_eq!(madsigma_near(&r, p, &mut scratch, Some(guess)), want, "n {n} p {p} guess {guess}");
                }
            }
        }
    }

    #[test]
    fn rejects_gross_outliers() {
        // 10 % gross outliers (every 10th point) that grow with x, so they tilt
        // the least-squares line instead of only shifting it.
        let x: Vec<f64> = (0..100).map(|i| 0.1 * i as f64).collect();
        let y: Vec<f64> = x
            .iter()
            .enumerate()
            .map(|(i, xi)| {
                let noise = 0.05 * (1.3 * i as f64).sin();
                let outlier = if i % 10 == 5 { 20.0 + 10.0 * xi } else { 0.0 };
                2.5 * xi + 1.0 + noise + outlier
            })
            .collect();
        let fit = robust_line(&x, &y).unwrap();
        assert!((fit.slope - 2.5).abs() < 0.02 * 2.5, "slope {}", fit.slope);
        assert!((fit.intercept - 1.0).abs() < 0.1, "intercept {}", fit.intercept);
        assert_eq!(fit.n, 100);
        let r = robustfit(&[&x], &y).unwrap();
        assert!(r.converged);
        for i in (5..100).step_by(10) {
            assert_eq!(r.weights[i], 0.0, "outlier {i} kept");
        }
        let ols = ols_fit(&[&x], &y).unwrap();
        assert!((ols[1] - 2.5).abs() > 0.25, "OLS slope {}", ols[1]);
    }

    #[test]
    fn exact_line_recovered() {
        let x: Vec<f64> = (0..20).map(|i| i as f64 * 0.7 - 3.0).collect();
        let y: Vec<f64> = x.iter().map(|v| -1.75 * v + 4.2).collect();
        let r = robustfit(&[&x], &y).unwrap();
        assert!(r.converged);
        assert!(r.iterations <= 3, "{} iterations", r.iterations);
        assert!((r.coefficients[0] - 4.2).abs() < 1e-9);
        assert!((r.coefficients[1] + 1.75).abs() < 1e-9);
        let l = robust_line(&x, &y).unwrap();
        assert!((l.correlation + 1.0).abs() < 1e-12);
    }

    // Reference values from an independent numpy transcription of MATLAB
    // statrobustfit (numpy 2.4.6), the whole script below (not MATLAB output: MATLAB is not here):
    //
    //   def madsigma(r, p):
    //       rs = np.sort(np.abs(r)); return np.median(rs[max(1, p) - 1:]) / 0.6745
    //   def robustfit(X, y, tune=4.685):
    //       n = len(y); X = np.column_stack([np.ones(n), X]); p = X.shape[1]
    //       Q, R = np.linalg.qr(X); b = np.linalg.solve(R, Q.T @ y)
    //       E = X @ np.linalg.inv(R); h = np.minimum(0.9999, np.sum(E * E, axis=1))
    //       adj = 1 / np.sqrt(1 - h)
    //       tiny_s = 1e-6 * np.std(y, ddof=1); tiny_s = 1.0 if tiny_s == 0 else tiny_s
    //       D = np.sqrt(np.finfo(float).eps); b0 = np.zeros(p); it = 0
    //       while it == 0 or np.any(np.abs(b - b0) > D * np.maximum(np.abs(b), np.abs(b0))):
    //           it += 1
    //           if it > 50: break
    //           radj = (y - X @ b) * adj; s = madsigma(radj, p)
    //           u = radj / (max(s, tiny_s) * tune); w = (np.abs(u) < 1) * (1 - u**2) ** 2
    //           b0 = b; sw = np.sqrt(w)
    //           Qw, Rw = np.linalg.qr(X * sw[:, None]); b = np.linalg.solve(Rw, Qw.T @ (y * sw))
    //       return b, w, min(it, 50), madsigma((y - X @ b) * adj, p)
    //
    //   i = np.arange(25.0); x = 0.4 * i
    //   y = 1.3 * x + 0.5 + 0.8 * np.sin(1.7 * i); y[3] += 15.0; y[11] -= 12.0; y[19] += 20.0
    //   robustfit(x, y)
    //   yq = 2.0 - 0.7 * x + 0.15 * x**2 + 0.3 * np.cos(2.3 * i); yq[5] += 6.0; yq[17] -= 9.0
    //   robustfit(np.column_stack([x, x**2]), yq)
    fn reference_data() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = (0..25).map(|i| 0.4 * i as f64).collect();
        let mut y: Vec<f64> = x.iter().enumerate().map(|(i, xi)| 1.3 * xi + 0.5 + 0.8 * (1.7 * i as f64).sin()).collect();
        y[3] += 15.0;
        y[11] -= 12.0;
        y[19] += 20.0;
        let mut yq: Vec<f64> = x.iter().enumerate().map(|(i, xi)| 2.0 - 0.7 * xi + 0.15 * xi * xi + 0.3 * (2.3 * i as f64).cos()).collect();
        yq[5] += 6.0;
        yq[17] -= 9.0;
        (x, y, yq)
    }

    #[test]
    fn matches_an_independent_numpy_transcription_of_matlab_robustfit_line() {
        let (x, y, _) = reference_data();
        let r = robustfit(&[&x], &y).unwrap();
        assert_rel(r.coefficients[0], 0.6619216257181957, 1e-10);
        assert_rel(r.coefficients[1], 1.2756646538565959, 1e-10);
        assert_eq!(r.iterations, 8);
        assert!(r.converged);
        assert_rel(r.scale, 0.9089958641906698, 1e-9);
        let w = [0.996598259548162, 0.0, 0.0, 0.0, 0.99858915506603];
        for (k, i) in [0usize, 3, 11, 19, 24].into_iter().enumerate() {
            assert!((r.weights[i] - w[k]).abs() < 1e-9, "w[{i}]");
        }
    }

    #[test]
    fn matches_an_independent_numpy_transcription_of_matlab_robustfit_quadratic() {
        let (x, _, yq) = reference_data();
        let x2: Vec<f64> = x.iter().map(|v| v * v).collect();
        let r = robustfit(&[&x, &x2], &yq).unwrap();
        let want = [2.0379450374289023, -0.7209052767483218, 0.15184467714300176];
        for (g, w) in r.coefficients.iter().zip(want) {
            assert_rel(*g, w, 1e-9);
        }
        assert_eq!(r.iterations, 8);
        assert_rel(r.scale, 0.3860784443067361, 1e-9);
        // robust_poly builds the same design.
        let c = robust_poly(&x, &yq, 2).unwrap();
        assert_eq!(c, r.coefficients);
    }

    #[test]
    fn quadratic_recovered() {
        let x: Vec<f64> = (0..30).map(|i| 5.0 + 2.0 * i as f64).collect(); // speeds 5..63
        let truth = [0.8, -0.02, 0.0004];
        let mut y: Vec<f64> = x.iter().map(|&v| poly_eval(&truth, v)).collect();
        y[7] += 3.0; // one gross outlier
        let c = robust_poly(&x, &y, 2).unwrap();
        for (g, w) in c.iter().zip(truth) {
            assert!((g - w).abs() < 1e-9 * w.abs().max(1.0), "{g} vs {w}");
        }
        let line = robust_poly(&x, &y, 1).unwrap();
        assert_eq!(line.len(), 2);
    }

    #[test]
    fn errors() {
        assert_eq!(robust_line(&[], &[]), Err(SignalError::NotEnoughData { n: 0, coefficients: 2, needed: 3 }));
        assert!(matches!(robust_line(&[1.0, 2.0], &[1.0, 2.0]), Err(SignalError::NotEnoughData { .. })));
        assert_eq!(robust_line(&[3.0; 10], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]), Err(SignalError::RankDeficient));
        // Large constant x: still detected thanks to pivoting.
        assert_eq!(robust_line(&[1e6; 10], &[0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0]), Err(SignalError::RankDeficient));
        let mut y: Vec<f64> = (0..10).map(f64::from).collect();
        let x = y.clone();
        y[4] = f64::NAN;
        let e = robust_line(&x, &y).unwrap_err();
        assert_eq!(e, SignalError::NonFinite { what: "y", index: 4 });
        assert_eq!(e.to_string(), "y has a non-finite value at index 4");
        let mut xb = x.clone();
        xb[6] = f64::INFINITY;
        assert_eq!(robust_line(&xb, &x), Err(SignalError::NonFinite { what: "x", index: 6 }));
        assert!(matches!(robust_line(&x[..5], &x), Err(SignalError::LengthMismatch { .. })));
        assert!(matches!(robust_poly(&x[..5], &x, 2), Err(SignalError::LengthMismatch { .. })));
        assert!(matches!(robust_poly(&x, &x, usize::MAX), Err(SignalError::NotEnoughData { .. })));
        assert_eq!(pearson(&x, &[2.0; 10]), Err(SignalError::ZeroVariance { what: "y" }));
        assert!(pearson(&[1.0], &[1.0]).is_err());
    }

    #[test]
    fn constant_y_gives_flat_line() {
        let x: Vec<f64> = (0..8).map(f64::from).collect();
        let l = robust_line(&x, &[3.0; 8]).unwrap();
        assert!(l.slope.abs() < 1e-12);
        assert!((l.intercept - 3.0).abs() < 1e-12);
        assert_eq!(l.correlation, 0.0);
    }

    #[test]
    fn pearson_values() {
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert!((pearson(&x, &[2.0, 4.0, 6.0, 8.0, 10.0]).unwrap() - 1.0).abs() < 1e-15);
        assert!((pearson(&x, &[5.0, 4.0, 3.0, 2.0, 1.0]).unwrap() + 1.0).abs() < 1e-15);
        // numpy.corrcoef([1,2,3,4,5], [2,1,4,3,5])[0,1] = 0.8
        assert!((pearson(&x, &[2.0, 1.0, 4.0, 3.0, 5.0]).unwrap() - 0.8).abs() < 1e-15);
    }

    #[test]
    fn poly_eval_horner() {
        assert_eq!(poly_eval(&[], 2.0), 0.0);
        assert_eq!(poly_eval(&[1.0, 2.0, 3.0], 2.0), 17.0);
    }

    #[test]
    fn intercept_only() {
        let y = [1.0, 1.1, 0.9, 1.05, 30.0, 0.95];
        let c = robust_poly(&[0.0; 6], &y, 0).unwrap();
        assert_eq!(c.len(), 1);
        assert!((c[0] - 1.0).abs() < 0.06);
    }
}
