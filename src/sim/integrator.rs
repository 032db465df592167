//! Fixed-step classical Runge-Kutta (RK4).
//!
//! Why RK4 with a small fixed step rather than an implicit scheme: the only stiff mode is the rack
//! (about 100 Hz with the assist slope, SPEC §5). The simulations take the default 2 ms step or
//! the model's own bound `Model::max_step_at` = 1.5 / |lambda_max| of the rack mode (and half the
//! relaxed tyre's sigma / vx when `tyre_relaxation` is on), whichever is smaller (2 ms for the
//! nominal car, 1.4 ms at the -35 % pinion radius), so w dt <= 1.5 always, well inside RK4's
//! stability limit (2.8); each step costs four allocation-free derivative calls. Against a 0.25 ms
//! reference over the Table 8 grid the metrics differ by < 7e-4 relative and the loop area by
//! < 2e-3; halving the step is tested in `tests/conformance.rs` (limit 1 %, SPEC §5).

/// Default (largest) integration step, s.
pub const DEFAULT_DT: f64 = 2e-3;

/// Smallest step the automatic step choice goes down to, s. A parameter set stiffer than this
/// resolves (rack mode above ~10 kHz) is not a steering system; it is run at this step and, being
/// unstable there, reported as diverged instead of stalling the program.
pub const MIN_DT: f64 = 20e-6;

/// One RK4 step of length `dt`. `f(tau, x)` returns dx/dt at `tau` in [0, dt] after the start of
/// the step (so the caller can interpolate its inputs).
#[inline(always)]
pub fn rk4_step<const N: usize>(x: &[f64; N], dt: f64, mut f: impl FnMut(f64, &[f64; N]) -> [f64; N]) -> [f64; N] {
    let k1 = f(0.0, x);
    let k2 = f(0.5 * dt, &axpy(x, 0.5 * dt, &k1));
    let k3 = f(0.5 * dt, &axpy(x, 0.5 * dt, &k2));
    let k4 = f(dt, &axpy(x, dt, &k3));
    let mut out = *x;
    for i in 0..N {
        out[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    out
}

#[inline(always)]
fn axpy<const N: usize>(x: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
    let mut out = *x;
    for i in 0..N {
        out[i] += a * k[i];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fourth_order_on_an_oscillator() {
        // x'' = -x from (1, 0): exact cos t. Halving the step must cut the error ~16x.
        let run = |dt: f64| {
            let n = (1.0 / dt).round() as usize;
            let mut x = [1.0, 0.0];
            for _ in 0..n {
                x = rk4_step(&x, dt, |_, s| [s[1], -s[0]]);
            }
            (x[0] - 1f64.cos()).abs()
        };
        let (e1, e2) = (run(0.1), run(0.05));
        assert!(e1 / e2 > 14.0 && e1 / e2 < 18.0, "ratio {}", e1 / e2);
    }
}
