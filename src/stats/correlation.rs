//! Autocorrelation, cross-correlation and the long-run variance factor of residuals
//! (docs/MODEL.md §17.3, §18).

/// Lags of the long-run variance factor (2 s at 100 Hz): long enough for the slow structure an
/// unmodelled effect leaves in a double lane change.
pub const KAPPA_MAX_LAG: usize = 200;

/// Pooled autocorrelation of several segments at lags 0..=max_lag (each segment's lag products
/// stay within it). Not demeaned: a constant offset is structure too.
pub fn autocorrelation(segments: &[&[f64]], max_lag: usize) -> Vec<f64> {
    let r0: f64 = segments.iter().map(|s| s.iter().map(|v| v * v).sum::<f64>()).sum();
    (0..=max_lag)
        .map(|k| {
            if r0 == 0.0 {
                return if k == 0 { 1.0 } else { 0.0 };
            }
            let c: f64 =
                segments.iter().filter(|s| s.len() > k).map(|s| s[k..].iter().zip(s.iter()).map(|(a, b)| a * b).sum::<f64>()).sum();
            c / r0
        })
        .collect()
}

/// Long-run variance factor kappa = 1 + 2 sum_k (1 - k/(K+1)) rho_k (Bartlett weights), at least 1:
/// how many times larger the variance of a sum of residual samples is than for white noise of the
/// same variance. A smooth regressor fitted to such a residual picks up about kappa times the
/// energy it would from white noise, so significance tests divide by it.
pub fn long_run_variance_factor(segments: &[&[f64]], max_lag: usize) -> f64 {
    let rho = autocorrelation(segments, max_lag);
    let k1 = (max_lag + 1) as f64;
    let s: f64 = rho.iter().enumerate().skip(1).map(|(k, r)| (1.0 - k as f64 / k1) * r).sum();
    (1.0 + 2.0 * s).max(1.0)
}

/// Cross-correlation of segments r with segments u (paired), lags -L..=L (positive: u leads),
/// normalised by the pooled energies of both.
pub fn cross_correlation(r: &[Vec<f64>], u: &[Vec<f64>], max_lag: usize) -> Vec<f64> {
    let rr: f64 = r.iter().flat_map(|s| s.iter()).map(|v| v * v).sum();
    let uu: f64 = u.iter().flat_map(|s| s.iter()).map(|v| v * v).sum();
    let norm = (rr * uu).sqrt();
    let l = max_lag as i64;
    (-l..=l)
        .map(|k| {
            if norm == 0.0 {
                return 0.0;
            }
            let mut c = 0.0;
            for (rs, us) in r.iter().zip(u) {
                let n = rs.len().min(us.len()) as i64;
                for t in 0.max(k)..n.min(n + k) {
                    c += rs[t as usize] * us[(t - k) as usize];
                }
            }
            c / norm
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::Rng;

    #[test]
    fn white_noise_is_white_and_a_sine_is_not() {
        let mut rng = Rng::new(3);
        let w: Vec<f64> = (0..20_000).map(|_| rng.normal()).collect();
        let k = long_run_variance_factor(&[&w], KAPPA_MAX_LAG);
        assert!(k < 1.4, "white kappa {k}");
        let s: Vec<f64> = (0..20_000).map(|i| (i as f64 * 0.01).sin() + 0.3 * w[i]).collect();
        assert!(long_run_variance_factor(&[&s], KAPPA_MAX_LAG) > 20.0);
    }

    #[test]
    fn an_ar1_series_has_its_textbook_autocorrelation_and_long_run_variance() {
        // x[k] = a x[k-1] + e[k]: rho_k = a^k, and the long-run variance factor tends to
        // (1 + a) / (1 - a) (= 3 for a = 0.5); Bartlett weights over K lags lower it by
        // 2 sum_k (k/(K+1)) a^k = 2 a / ((K+1)(1-a)^2) = 0.08 for K = 49.
        let a = 0.5;
        let mut rng = Rng::new(21);
        let mut x = vec![0.0; 200_000];
        for k in 1..x.len() {
            x[k] = a * x[k - 1] + rng.normal();
        }
        let rho = autocorrelation(&[&x], 3);
        for (k, r) in rho.iter().enumerate() {
            assert!((r - a.powi(k as i32)).abs() < 0.01, "rho_{k} = {r}");
        }
        let kappa = long_run_variance_factor(&[&x], 49);
        assert!((kappa - (3.0 - 0.08)).abs() < 0.15, "kappa {kappa}");
    }

    #[test]
    fn segments_are_pooled_without_products_across_their_ends() {
        // Two constant segments of opposite sign: a product across the joint would be negative.
        let (p, m) = (vec![1.0; 10], vec![-1.0; 10]);
        let rho = autocorrelation(&[&p, &m], 2);
        assert_eq!(rho, vec![1.0, 18.0 / 20.0, 16.0 / 20.0]);
        assert_eq!(autocorrelation(&[&[0.0, 0.0]], 1), vec![1.0, 0.0], "a zero series counts as white");
    }

    #[test]
    fn cross_correlation_finds_a_delay() {
        let mut rng = Rng::new(5);
        let u: Vec<f64> = (0..5000).map(|_| rng.normal()).collect();
        let r: Vec<f64> = (0..5000).map(|t| if t >= 3 { u[t - 3] } else { 0.0 }).collect();
        let c = cross_correlation(&[r], &[u], 10);
        let best = (0..c.len()).max_by(|&a, &b| c[a].total_cmp(&c[b])).unwrap();
        assert_eq!(best as i64 - 10, 3);
    }
}
