//! Sobol indices by the Saltelli (2010) design and estimators.
//!
//! Design: an Owen-scrambled Sobol sequence of dimension 2k (`sobol_burley`, Burley 2020 hash-based
//! Owen scrambling on the Joe-Kuo direction numbers) gives the base matrices A (first k
//! coordinates) and B (last k); AB_i is A with column i taken from B. Row j contributes the
//! k + 2 points A_j, B_j, AB_1j, ..., AB_kj, stored in that order, so design point p is row
//! p / (k + 2), column p % (k + 2).
//!
//! Estimators (Saltelli et al. 2010, "Variance based sensitivity analysis of model output", Table 2,
//! items (b) and (f)), with V the variance of all f(A) and f(B):
//! - first order: S_i = mean_j f(B)_j (f(AB_i)_j - f(A)_j) / V
//! - total (Jansen 1999): ST_i = mean_j (f(A)_j - f(AB_i)_j)^2 / (2 V)
//!
//! The outputs are centred on their mean first: that leaves the expectation of both estimators
//! unchanged and removes the variance a large mean adds to the first-order one. Intervals are
//! percentile bootstraps over the rows j. The bootstrap treats the rows as independent draws, so
//! for the (better than random) scrambled Sobol rows they are conservative.

use serde::{Deserialize, Serialize};

use super::{percentile_interval, SplitMix64};

/// Longest Sobol sequence the generator serves (sobol_burley's limit).
pub const MAX_ROWS: usize = 1 << 16;
/// Most factors: the sequence has 256 dimensions and the design uses 2k of them.
pub const MAX_FACTORS: usize = 128;

/// The Saltelli design: N rows of k factors, seeded scramble.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SobolDesign {
    pub factors: usize,
    pub rows: usize,
    pub seed: u32,
}

impl SobolDesign {
    pub fn new(factors: usize, rows: usize, seed: u32) -> Result<Self, String> {
        if factors == 0 || factors > MAX_FACTORS {
            return Err(format!("a Sobol study takes 1 to {MAX_FACTORS} parameters, not {factors}"));
        }
        if !(2..=MAX_ROWS).contains(&rows) {
            return Err(format!("the number of Sobol samples must be between 2 and {MAX_ROWS}, not {rows}"));
        }
        Ok(SobolDesign { factors, rows, seed })
    }

    /// Model evaluations per output: N (k + 2).
    pub fn len(&self) -> usize {
        self.rows * (self.factors + 2)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Design point `p` in the unit cube, written to `out` (length k).
    pub fn point(&self, p: usize, out: &mut [f64]) {
        let k = self.factors;
        let (j, c) = (p / (k + 2), p % (k + 2));
        for (i, o) in out.iter_mut().enumerate().take(k) {
            let from_b = c == 1 || (c >= 2 && c - 2 == i);
            let dim = if from_b { k + i } else { i };
            *o = sobol_burley::sample(j as u32, dim as u32, self.seed) as f64;
        }
    }
}

/// First-order and total indices of one output, with percentile-bootstrap intervals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SobolIndices {
    pub first_order: Vec<f64>,
    pub total: Vec<f64>,
    pub first_order_ci: Vec<[f64; 2]>,
    pub total_ci: Vec<[f64; 2]>,
    /// Sum of the first-order indices (at most 1 for any model) and its interval.
    pub first_order_sum: f64,
    pub first_order_sum_ci: [f64; 2],
    /// Variance of the output over A and B.
    pub variance: f64,
    /// Rows used: rows with a failed evaluation (NaN anywhere in the row) are left out whole.
    pub rows_used: usize,
}

/// Indices from the outputs `y` of one scalar output at every design point (length N (k + 2)).
pub fn estimate(y: &[f64], factors: usize, bootstrap: usize, level: f64, seed: u64) -> SobolIndices {
    let k = factors;
    let w = k + 2;
    let rows: Vec<usize> = (0..y.len() / w).filter(|&j| y[j * w..(j + 1) * w].iter().all(|v| v.is_finite())).collect();
    let mean = if rows.is_empty() { 0.0 } else { rows.iter().map(|&j| y[j * w] + y[j * w + 1]).sum::<f64>() / (2 * rows.len()) as f64 };
    let mut s1 = vec![0.0; k];
    let mut st = vec![0.0; k];
    let variance = indices_of(&rows, y, k, mean, &mut s1, &mut st);
    let mut boot_s1 = vec![Vec::with_capacity(bootstrap); k];
    let mut boot_st = vec![Vec::with_capacity(bootstrap); k];
    let mut boot_sum = Vec::with_capacity(bootstrap);
    if !rows.is_empty() {
        let mut rng = SplitMix64::new(seed);
        let mut draw = vec![0usize; rows.len()];
        let (mut b1, mut bt) = (vec![0.0; k], vec![0.0; k]);
        for _ in 0..bootstrap {
            for d in draw.iter_mut() {
                *d = rows[rng.below(rows.len())];
            }
            indices_of(&draw, y, k, mean, &mut b1, &mut bt);
            for i in 0..k {
                boot_s1[i].push(b1[i]);
                boot_st[i].push(bt[i]);
            }
            boot_sum.push(b1.iter().sum());
        }
    }
    SobolIndices {
        first_order_sum: s1.iter().sum(),
        first_order: s1,
        total: st,
        first_order_ci: boot_s1.iter_mut().map(|v| percentile_interval(v, level)).collect(),
        total_ci: boot_st.iter_mut().map(|v| percentile_interval(v, level)).collect(),
        first_order_sum_ci: percentile_interval(&mut boot_sum, level),
        variance,
        rows_used: rows.len(),
    }
}

/// The two estimators over the given rows (repeats allowed, for the bootstrap); returns V.
fn indices_of(rows: &[usize], y: &[f64], k: usize, mean: f64, s1: &mut [f64], st: &mut [f64]) -> f64 {
    let w = k + 2;
    s1.fill(0.0);
    st.fill(0.0);
    if rows.is_empty() {
        s1.fill(f64::NAN);
        st.fill(f64::NAN);
        return f64::NAN;
    }
    let (mut sum, mut sum_sq) = (0.0, 0.0);
    for &j in rows {
        let row = &y[j * w..(j + 1) * w];
        let (a, b) = (row[0] - mean, row[1] - mean);
        sum += a + b;
        sum_sq += a * a + b * b;
        for i in 0..k {
            let ab = row[2 + i] - mean;
            s1[i] += b * (ab - a);
            st[i] += (a - ab) * (a - ab);
        }
    }
    let n = rows.len() as f64;
    let m = sum / (2.0 * n);
    let v = sum_sq / (2.0 * n) - m * m;
    for i in 0..k {
        s1[i] /= n * v;
        st[i] /= 2.0 * n * v;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn design_rows_share_a_and_b_columns() {
        let d = SobolDesign::new(3, 8, 1).unwrap();
        let (mut a, mut b, mut ab) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        for j in 0..8 {
            d.point(j * 5, &mut a);
            d.point(j * 5 + 1, &mut b);
            for i in 0..3 {
                d.point(j * 5 + 2 + i, &mut ab);
                for z in 0..3 {
                    assert_eq!(ab[z], if z == i { b[z] } else { a[z] });
                }
            }
            assert!(a.iter().chain(&b).all(|v| (0.0..1.0).contains(v)));
        }
        assert!(SobolDesign::new(3, 1 << 17, 0).is_err());
        assert!(SobolDesign::new(0, 8, 0).is_err());
    }

    #[test]
    fn additive_function_has_exact_shares() {
        // f = x1 + 2 x2 on U(0,1)^2 (x3 inert): S = ST = (1/5, 4/5, 0).
        let d = SobolDesign::new(3, 4096, 3).unwrap();
        let mut x = [0.0; 3];
        let y: Vec<f64> = (0..d.len())
            .map(|p| {
                d.point(p, &mut x);
                x[0] + 2.0 * x[1]
            })
            .collect();
        let r = estimate(&y, 3, 200, 0.95, 9);
        for (i, want) in [0.2, 0.8, 0.0].into_iter().enumerate() {
            assert!((r.first_order[i] - want).abs() < 5e-3, "S{i} {}", r.first_order[i]);
            assert!((r.total[i] - want).abs() < 5e-3, "ST{i} {}", r.total[i]);
        }
        assert_eq!(r.rows_used, 4096);
    }

    #[test]
    fn rows_with_a_failed_run_are_left_out() {
        let d = SobolDesign::new(2, 64, 3).unwrap();
        let mut x = [0.0; 2];
        let mut y: Vec<f64> = (0..d.len())
            .map(|p| {
                d.point(p, &mut x);
                x[0]
            })
            .collect();
        y[4 * 3 + 2] = f64::NAN;
        let r = estimate(&y, 2, 50, 0.95, 1);
        assert_eq!(r.rows_used, 63);
        assert!(r.first_order.iter().all(|v| v.is_finite()));
    }
}
