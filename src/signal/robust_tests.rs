//! Unit tests of robust fits (`robust.rs`), kept apart so the module stays short.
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
