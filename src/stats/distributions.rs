//! The F and t distributions through the regularised incomplete beta function (the diagnosis's
//! nested-model F test, docs/MODEL.md §19).

/// ln Gamma(x), Lanczos approximation (g = 7, 9 terms), |error| < 1e-13 for x > 0.
pub fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + 7.5;
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Continued fraction of the incomplete beta (modified Lentz).
fn beta_cf(a: f64, b: f64, x: f64) -> f64 {
    let tiny = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < tiny {
        d = tiny;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..500 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < tiny { tiny } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < tiny { tiny } else { c };
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < tiny { tiny } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < tiny { tiny } else { c };
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-15 {
            break;
        }
    }
    h
}

/// Regularised incomplete beta I_x(a, b).
pub fn inc_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        ln_front.exp() * beta_cf(a, b, x) / a
    } else {
        1.0 - ln_front.exp() * beta_cf(b, a, 1.0 - x) / b
    }
}

/// P(F > f) for F ~ F(d1, d2).
pub fn f_survival(f: f64, d1: f64, d2: f64) -> f64 {
    if f.is_nan() || f <= 0.0 {
        return 1.0;
    }
    if !f.is_finite() {
        return 0.0;
    }
    inc_beta(d2 / 2.0, d1 / 2.0, d2 / (d2 + d1 * f)).clamp(0.0, 1.0)
}

/// P(|T| > t) for T ~ t(nu), the two-sided tail: I_{nu/(nu+t^2)}(nu/2, 1/2).
pub fn t_two_sided(t: f64, nu: f64) -> f64 {
    if t.is_nan() {
        return 1.0;
    }
    if !t.is_finite() {
        return 0.0;
    }
    inc_beta(nu / 2.0, 0.5, nu / (nu + t * t)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values: mpmath 1.3.0 at 30 digits (`betainc(a, b, 0, x, regularized=True)`,
    /// `loggamma`), computed by hand for these tests; the tables are Abramowitz & Stegun 26.6, 26.7.
    fn close(got: f64, want: f64, tol: f64) {
        assert!((got - want).abs() <= tol, "{got} vs {want}");
    }

    #[test]
    fn f_distribution_matches_tables() {
        // F(1, inf) is chi^2_1: P(F > 3.841) = 0.05. F(2, 20): 3.49 at 5 %, 5.85 at 1 %.
        assert!((f_survival(3.841, 1.0, 1e7) - 0.05).abs() < 1e-3);
        assert!((f_survival(3.4928, 2.0, 20.0) - 0.05).abs() < 1e-4);
        assert!((f_survival(5.8489, 2.0, 20.0) - 0.01).abs() < 1e-4);
        assert_eq!(f_survival(0.0, 1.0, 10.0), 1.0);
        assert!(f_survival(1e6, 1.0, 1000.0) < 1e-12);
    }

    #[test]
    fn f_distribution_matches_mpmath() {
        close(f_survival(3.4928, 2.0, 20.0), 0.050_001_055_266_738_11, 1e-12);
        close(f_survival(2.5, 4.0, 30.0), 0.063_476_439_798_250_8, 1e-12);
        close(f_survival(1.2, 10.0, 1000.0), 0.286_653_164_470_962_05, 1e-12);
        close(f_survival(40.0, 3.0, 12.0), 1.589_553_175_596_412e-6, 1e-15);
    }

    #[test]
    fn t_distribution_matches_tables_and_mpmath() {
        // Two-sided 5 % points: t(10) 2.228139, t(1) 12.706205 (tables); mpmath for the rest.
        close(t_two_sided(2.228_138_851_986_274, 10.0), 0.05, 1e-12);
        close(t_two_sided(12.706_204_736_174_705, 1.0), 0.05, 1e-12);
        close(t_two_sided(1.5, 5.0), 0.193_903_680_242_473_47, 1e-12);
        close(t_two_sided(3.0, 50.0), 0.004_201_703_187_068_242, 1e-13);
        close(t_two_sided(-0.3, 2.0), 0.792_485_660_840_177_9, 1e-12);
        assert_eq!(t_two_sided(0.0, 7.0), 1.0);
        assert_eq!(t_two_sided(f64::INFINITY, 7.0), 0.0);
    }

    #[test]
    fn incomplete_beta_matches_closed_forms_and_mpmath() {
        // I_x(1, b) = 1 - (1 - x)^b, I_x(a, 1) = x^a, I_x(a, b) = 1 - I_{1-x}(b, a).
        close(inc_beta(1.0, 3.0, 0.2), 1.0 - 0.8f64.powi(3), 1e-14);
        close(inc_beta(2.5, 1.0, 0.7), 0.7f64.powf(2.5), 1e-14);
        close(inc_beta(4.0, 7.0, 0.3) + inc_beta(7.0, 4.0, 0.7), 1.0, 1e-14);
        close(inc_beta(2.5, 3.5, 0.3), 0.296_752_989_295_666_4, 1e-13);
        close(inc_beta(0.5, 0.5, 0.2), 0.295_167_235_300_866_6, 1e-13);
        close(inc_beta(30.0, 40.0, 0.45), 0.644_748_008_558_568_1, 1e-12);
        close(inc_beta(200.0, 3.0, 0.99), 0.671_238_171_038_388_9, 1e-11);
        assert_eq!((inc_beta(2.0, 3.0, 0.0), inc_beta(2.0, 3.0, 1.0)), (0.0, 1.0));
    }

    #[test]
    fn ln_gamma_is_right() {
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-12);
        close(ln_gamma(1.0 / 3.0), 0.985_420_646_927_767_1, 1e-13);
        close(ln_gamma(0.1), 2.252_712_651_734_206, 1e-13);
        close(ln_gamma(2.5), 0.284_682_870_472_919_2, 1e-13);
        close(ln_gamma(100.0), 359.134_205_369_575_4, 1e-10);
        close(ln_gamma(1e-3), 6.907_178_885_383_854, 1e-12);
    }
}
