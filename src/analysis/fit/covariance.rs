//! Normal equations, the pseudo-inverse, the residual's long-run variance factor and the
//! correlation warnings.

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::problem::{Problem, Scaled};
use super::CORRELATION_WARNING;
use crate::model::P;
use crate::stats::{long_run_variance_factor, KAPPA_MAX_LAG};

/// Long-run variance factor of a scaled residual, pooled over runs and signals.
pub(crate) fn residual_kappa(pb: &Problem, r: &[f64]) -> f64 {
    let segments: Vec<&[f64]> = pb.segments().into_iter().map(|(_, _, range)| &r[range]).collect();
    long_run_variance_factor(&segments, KAPPA_MAX_LAG)
}

/// J^T J and J^T r from Jacobian columns.
pub(crate) fn normal_equations(cols: &[Vec<f64>], r: &[f64]) -> (DMatrix<f64>, Vec<f64>) {
    let n = cols.len();
    let mut a = DMatrix::<f64>::zeros(n, n);
    let pairs: Vec<(usize, usize)> = (0..n).flat_map(|i| (i..n).map(move |j| (i, j))).collect();
    let dots: Vec<f64> = pairs.par_iter().map(|&(i, j)| cols[i].iter().zip(&cols[j]).map(|(x, y)| x * y).sum()).collect();
    for (&(i, j), d) in pairs.iter().zip(dots) {
        a[(i, j)] = d;
        a[(j, i)] = d;
    }
    let g: Vec<f64> = cols.par_iter().map(|c| c.iter().zip(r).map(|(x, y)| x * y).sum()).collect();
    (a, g)
}

/// Moore-Penrose inverse of a symmetric positive semi-definite matrix (directions the data do not
/// determine get zero weight instead of an overflow).
pub(crate) fn pseudo_inverse(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    if n == 0 {
        return DMatrix::zeros(0, 0);
    }
    // Equilibrate first so the cut-off is relative to each variable's own scale.
    let d: Vec<f64> = (0..n).map(|i| if a[(i, i)] > 0.0 { 1.0 / a[(i, i)].sqrt() } else { 0.0 }).collect();
    let mut b = a.clone();
    for i in 0..n {
        for j in 0..n {
            b[(i, j)] *= d[i] * d[j];
        }
    }
    // The eigen-solver's iteration is bounded: a non-finite matrix (it never converges) has no
    // inverse to report.
    let Some(eig) = (b.iter().all(|v| v.is_finite())).then(|| b.try_symmetric_eigen(f64::EPSILON, 10_000)).flatten() else {
        return DMatrix::from_element(n, n, f64::NAN);
    };
    let lmax = eig.eigenvalues.iter().fold(0.0f64, |m, &v| m.max(v));
    let mut inv = DMatrix::<f64>::zeros(n, n);
    for k in 0..n {
        let l = eig.eigenvalues[k];
        if l > 1e-12 * lmax {
            let v = eig.eigenvectors.column(k);
            inv += (v * v.transpose()) / l;
        }
    }
    for i in 0..n {
        for j in 0..n {
            inv[(i, j)] *= d[i] * d[j];
        }
    }
    inv
}

/// One warning per group of parameters whose estimates are correlated beyond 0.95, except groups
/// that lie within `explained` (already warned about).
pub(crate) fn correlation_warnings(vars: &[Scaled], corr: &[Vec<f64>], explained: &[P]) -> Vec<String> {
    let n = vars.len();
    let mut group: Vec<usize> = (0..n).collect();
    fn root(g: &mut [usize], i: usize) -> usize {
        let mut i = i;
        while g[i] != i {
            g[i] = g[g[i]];
            i = g[i];
        }
        i
    }
    for (i, row) in corr.iter().enumerate() {
        for (j, c) in row.iter().enumerate().skip(i + 1) {
            if c.abs() > CORRELATION_WARNING {
                let (a, b) = (root(&mut group, i), root(&mut group, j));
                group[a] = b;
            }
        }
    }
    let mut out = Vec::new();
    for g in 0..n {
        let members: Vec<usize> = (0..n).filter(|&i| root(&mut group, i) == g).collect();
        if members.len() < 2 || members.iter().all(|&i| explained.contains(&vars[i].p)) {
            continue;
        }
        let worst = members
            .iter()
            .flat_map(|&i| members.iter().map(move |&j| (i, j)))
            .filter(|(i, j)| i < j)
            .map(|(i, j)| corr[i][j].abs())
            .fold(0.0, f64::max);
        let list = members.iter().map(|&i| vars[i].p.name()).collect::<Vec<_>>().join(", ");
        out.push(format!(
            "the data cannot tell {list} apart (correlation {worst:.3}): only a combination of them is determined; fix all but one, or add runs that separate them (other speeds or cone distances)"
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pseudo_inverse_of_a_singular_matrix() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        let p = pseudo_inverse(&a);
        let back = &a * &p * &a;
        assert!((back - a).abs().max() < 1e-9);
    }
}
