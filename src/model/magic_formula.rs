//! The Magic Formula friction coefficient (paper eq. 4, MODEL.md §3), on its own so that the tyre
//! (`tyre.rs`) and the `tyre_saturation` effect both use it without importing each other.

/// Magic Formula friction coefficient mu(alpha) = D sin(C atan(B alpha)) (eq. 4).
#[inline]
pub fn mu(b: f64, c: f64, d: f64, alpha: f64) -> f64 {
    d * (c * (b * alpha).atan()).sin()
}

/// The stiffness factor B (within 0.1-100) at which the Magic Formula of peak `d` and shape `cpac`
/// has the secant `c` (1/rad per N of load) at `alpha_ref`; None when no B gives it (the secant
/// rises with B until C atan(B alpha_ref) = pi/2).
pub fn stiffness_factor_for(c: f64, d: f64, cpac: f64, alpha_ref: f64) -> Option<f64> {
    let secant = |b: f64| mu(b, cpac, d, alpha_ref) / alpha_ref;
    let top = if cpac > 1.0 { ((std::f64::consts::FRAC_PI_2 / cpac).tan() / alpha_ref).min(100.0) } else { 100.0 };
    let (mut lo, mut hi) = (0.1, top);
    if !(secant(lo) <= c && secant(hi) >= c) {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if secant(mid) < c {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    #[test]
    fn nominal_mu_at_reference_slip() {
        // Independent hand calculation: atan(0.69) = 0.60425, x1.7 = 1.02723, sin = 0.85570, x0.9.
        let m = super::mu(6.9, 1.7, 0.9, 0.1);
        assert!((m - 0.77013).abs() < 1e-4, "{m}");
    }
}
