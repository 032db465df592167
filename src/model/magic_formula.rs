//! The Magic Formula friction coefficient (paper eq. 4, MODEL.md §3), on its own so that the tyre
//! (`tyre.rs`) and the `tyre_saturation` effect both use it without importing each other.

/// Magic Formula friction coefficient mu(alpha) = D sin(C atan(B alpha)) (eq. 4).
#[inline]
pub fn mu(b: f64, c: f64, d: f64, alpha: f64) -> f64 {
    d * (c * (b * alpha).atan()).sin()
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
