//! Second-order Butterworth low-pass and MATLAB-compatible zero-phase filtering.
//!
//! The metric spec says channels are "low-pass filtered at 2 Hz with a
//! second-order Butterworth filter run forward and backward (zero phase), with
//! MATLAB filtfilt's edge handling". This file reproduces exactly that:
//!
//! * [`butter_lowpass2`] equals MATLAB `[b,a] = butter(2, fc/(fs/2))`: analog
//!   prototype, frequency prewarping, bilinear transform. The -3 dB point is
//!   therefore exactly at `fc`.
//! * [`filtfilt`] equals MATLAB `filtfilt(b,a,x)` for one biquad:
//!   `nfact = 3*(nfilt-1) = 6` samples of odd reflection at each end
//!   (`2*x(1) - x(7:-1:2)`, `2*x(end) - x(end-1:-1:end-6)`), initial state
//!   `zi*y(1)` with `zi` the step-response steady state (MATLAB's sparse solve,
//!   scipy `lfilter_zi`), a forward pass, a pass over the reversed sequence with
//!   `zi` scaled by its first sample, then the padding is stripped.
//!
//! The effective response is `|H|^2` with zero phase, so the 2 Hz point sits at
//! -6.02 dB. Note that the `zi` is the steady state for a *constant* input: a
//! constant passes unchanged, but a ramp shows the same edge transients as in
//! MATLAB (it is reproduced only away from the ends).
//!
//! Filtering uses direct form II transposed, as MATLAB `filter` does.

use super::{check_finite, SignalError};

/// Samples of odd reflection at each end: MATLAB `nfact = 3*(nfilt-1)` for a biquad.
pub const FILTFILT_PAD: usize = 6;

/// One second-order section `H(z) = (b0 + b1 z^-1 + b2 z^-2) / (a0 + a1 z^-1 + a2 z^-2)`.
///
/// Filters built here have `a[0] = 1`; other values are normalised before use,
/// as MATLAB `filter` does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 3],
}

impl Biquad {
    /// Copy with `a[0] = 1`, after checking the coefficients are usable.
    fn normalized(&self) -> Result<Biquad, SignalError> {
        if self.b.iter().chain(self.a.iter()).any(|v| !v.is_finite()) {
            return Err(SignalError::InvalidFilter { reason: "a coefficient is not finite" });
        }
        let a0 = self.a[0];
        if a0 == 0.0 {
            return Err(SignalError::InvalidFilter { reason: "a[0] is zero" });
        }
        Ok(Biquad { b: self.b.map(|v| v / a0), a: self.a.map(|v| v / a0) })
    }

    /// Direct-form-II-transposed state after a unit step has settled
    /// (MATLAB filtfilt's `zi`, scipy `lfilter_zi`).
    ///
    /// Solves `[1+a1, -1; a2, 1] * zi = [b1 - b0*a1; b2 - b0*a2]`, the system
    /// MATLAB builds with `sparse(rows, cols, vals) \ rhs`.
    pub fn steady_state_zi(&self) -> Result<[f64; 2], SignalError> {
        let f = self.normalized()?;
        let [b0, b1, b2] = f.b;
        let [_, a1, a2] = f.a;
        let den = 1.0 + a1 + a2;
        if den == 0.0 || !den.is_finite() {
            return Err(SignalError::InvalidFilter { reason: "the filter has a pole at DC, so no steady state exists" });
        }
        let r1 = b1 - b0 * a1;
        let r2 = b2 - b0 * a2;
        let z1 = (r1 + r2) / den;
        Ok([z1, r2 - a2 * z1])
    }

    /// Magnitude of the single-pass response `|H(e^{jw})|` at `freq_hz`.
    pub fn magnitude_at(&self, freq_hz: f64, sample_rate_hz: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * freq_hz / sample_rate_hz;
        // Evaluate c0 + c1 e^{-jw} + c2 e^{-2jw} as (re, im).
        let poly = |c: &[f64; 3]| {
            let re = c[0] + c[1] * w.cos() + c[2] * (2.0 * w).cos();
            let im = -c[1] * w.sin() - c[2] * (2.0 * w).sin();
            re.hypot(im)
        };
        poly(&self.b) / poly(&self.a)
    }

    /// One causal pass in place (MATLAB `filter(b, a, x, zi)`); returns the final state.
    pub fn filter_in_place(&self, x: &mut [f64], zi: [f64; 2]) -> Result<[f64; 2], SignalError> {
        Ok(run_pass(&self.normalized()?, x.iter_mut(), zi))
    }
}

/// DF2T recursion over any sequence of mutable samples.
#[inline]
fn run_pass<'a>(f: &Biquad, samples: impl Iterator<Item = &'a mut f64>, zi: [f64; 2]) -> [f64; 2] {
    let [b0, b1, b2] = f.b;
    let [_, a1, a2] = f.a;
    let [mut z1, mut z2] = zi;
    for v in samples {
        let x = *v;
        let y = b0 * x + z1;
        z1 = b1 * x - a1 * y + z2;
        z2 = b2 * x - a2 * y;
        *v = y;
    }
    [z1, z2]
}

/// MATLAB `[b,a] = butter(2, cutoff_hz/(sample_rate_hz/2))`.
///
/// With `K = tan(pi*fc/fs)` (the prewarped analog cutoff) the bilinear
/// transform of `1/(s^2 + sqrt(2) s + 1)` gives
/// `b = K^2 [1 2 1] / d`, `a = [d, 2(K^2-1), 1 - sqrt(2) K + K^2] / d`,
/// `d = 1 + sqrt(2) K + K^2`.
pub fn butter_lowpass2(cutoff_hz: f64, sample_rate_hz: f64) -> Result<Biquad, SignalError> {
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
        return Err(SignalError::InvalidSampleRate { sample_rate_hz });
    }
    let nyquist_hz = 0.5 * sample_rate_hz;
    if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < nyquist_hz) {
        return Err(SignalError::InvalidCutoff { cutoff_hz, nyquist_hz });
    }
    let k = (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
    let k2 = k * k;
    let sqrt2k = std::f64::consts::SQRT_2 * k;
    let d = 1.0 + sqrt2k + k2;
    let b0 = k2 / d;
    Ok(Biquad { b: [b0, 2.0 * b0, b0], a: [1.0, 2.0 * (k2 - 1.0) / d, (1.0 - sqrt2k + k2) / d] })
}

/// MATLAB `filtfilt(f.b, f.a, x)`; see the module notes. Needs `x.len() > 6`.
pub fn filtfilt(f: &Biquad, x: &[f64]) -> Result<Vec<f64>, SignalError> {
    let mut scratch = Vec::new();
    let mut out = Vec::new();
    filtfilt_into(f, x, &mut scratch, &mut out)?;
    Ok(out)
}

/// [`filtfilt`] writing into `out` and using `scratch` for the padded signal.
///
/// Both buffers are cleared and reused, so a loop over many signals allocates
/// only when a signal is longer than any before it. On error `out` is left empty.
pub fn filtfilt_into(f: &Biquad, x: &[f64], scratch: &mut Vec<f64>, out: &mut Vec<f64>) -> Result<(), SignalError> {
    out.clear();
    let n = x.len();
    if n <= FILTFILT_PAD {
        return Err(SignalError::SignalTooShort { len: n, min: FILTFILT_PAD + 1 });
    }
    check_finite("signal", x)?;
    let f = f.normalized()?;
    let zi = f.steady_state_zi()?;

    // y = [2*x(1) - x(7:-1:2); x; 2*x(end) - x(end-1:-1:end-6)]
    let (first, last) = (x[0], x[n - 1]);
    scratch.clear();
    scratch.reserve(n + 2 * FILTFILT_PAD);
    scratch.extend((1..=FILTFILT_PAD).rev().map(|i| 2.0 * first - x[i]));
    scratch.extend_from_slice(x);
    scratch.extend((1..=FILTFILT_PAD).map(|i| 2.0 * last - x[n - 1 - i]));

    // Forward pass from zi * y(1).
    let s0 = scratch[0];
    run_pass(&f, scratch.iter_mut(), [zi[0] * s0, zi[1] * s0]);
    // Backward pass: walking the buffer in reverse is filtering the reversed
    // sequence and reversing the result back, without copies.
    let s1 = scratch[scratch.len() - 1];
    run_pass(&f, scratch.iter_mut().rev(), [zi[0] * s1, zi[1] * s1]);

    out.extend_from_slice(&scratch[FILTFILT_PAD..FILTFILT_PAD + n]);
    Ok(())
}

/// Two passes of the DF2T recursion side by side, over two buffers of one length walked in the
/// same direction: each is exactly [`run_pass`]; the two recursions are independent chains of
/// dependent operations, so together they take little longer than one.
#[inline]
fn run_pass_pair(f: &Biquad, a: &mut [f64], b: &mut [f64], zi: ([f64; 2], [f64; 2]), reverse: bool) {
    let [b0, b1, b2] = f.b;
    let [_, a1, a2] = f.a;
    let ([mut p1, mut p2], [mut q1, mut q2]) = zi;
    let n = a.len().min(b.len());
    for k in 0..n {
        let i = if reverse { n - 1 - k } else { k };
        let (x, w) = (a[i], b[i]);
        let (y, v) = (b0 * x + p1, b0 * w + q1);
        p1 = b1 * x - a1 * y + p2;
        q1 = b1 * w - a1 * v + q2;
        p2 = b2 * x - a2 * y;
        q2 = b2 * w - a2 * v;
        a[i] = y;
        b[i] = v;
    }
}

/// [`filtfilt`] of two signals of one length, each exactly as alone, filtered side by side.
pub fn filtfilt_pair(f: &Biquad, x: &[f64], y: &[f64]) -> Result<(Vec<f64>, Vec<f64>), SignalError> {
    let n = x.len();
    if y.len() != n {
        return Err(SignalError::LengthMismatch { what: "second signal", expected: n, found: y.len() });
    }
    if n <= FILTFILT_PAD {
        return Err(SignalError::SignalTooShort { len: n, min: FILTFILT_PAD + 1 });
    }
    check_finite("signal", x)?;
    check_finite("signal", y)?;
    let f = f.normalized()?;
    let zi = f.steady_state_zi()?;
    let pad = |x: &[f64]| {
        let (first, last) = (x[0], x[n - 1]);
        let mut v = Vec::with_capacity(n + 2 * FILTFILT_PAD);
        v.extend((1..=FILTFILT_PAD).rev().map(|i| 2.0 * first - x[i]));
        v.extend_from_slice(x);
        v.extend((1..=FILTFILT_PAD).map(|i| 2.0 * last - x[n - 1 - i]));
        v
    };
    let (mut a, mut b) = (pad(x), pad(y));
    let init = |v: &[f64], at: usize| [zi[0] * v[at], zi[1] * v[at]];
    let start = (init(&a, 0), init(&b, 0));
    run_pass_pair(&f, &mut a, &mut b, start, false);
    let end = a.len() - 1;
    let start = (init(&a, end), init(&b, end));
    run_pass_pair(&f, &mut a, &mut b, start, true);
    a.truncate(FILTFILT_PAD + n);
    a.drain(..FILTFILT_PAD);
    b.truncate(FILTFILT_PAD + n);
    b.drain(..FILTFILT_PAD);
    Ok((a, b))
}

/// Zero-phase second-order Butterworth low-pass: `filtfilt(butter(2, fc/(fs/2)), x)`.
pub fn lowpass_zero_phase(x: &[f64], sample_rate_hz: f64, cutoff_hz: f64) -> Result<Vec<f64>, SignalError> {
    let f = butter_lowpass2(cutoff_hz, sample_rate_hz)?;
    filtfilt(&f, x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn a_pair_filters_each_signal_exactly_as_alone() {
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        let x: Vec<f64> = (0..500).map(|i| (0.05 * i as f64).sin() + 0.3 * (1.7 * i as f64).cos()).collect();
        let y: Vec<f64> = (0..500).map(|i| 2.0 + (0.013 * i as f64).cos() * (i % 7) as f64).collect();
        let (a, b) = filtfilt_pair(&f, &x, &y).unwrap();
        assert_eq!(a, filtfilt(&f, &x).unwrap());
        assert_eq!(b, filtfilt(&f, &y).unwrap());
        assert!(filtfilt_pair(&f, &x, &y[..499]).is_err());
    }

    fn sine(freq_hz: f64, fs: f64, n: usize, amp: f64) -> Vec<f64> {
        (0..n).map(|i| amp * (2.0 * PI * freq_hz * i as f64 / fs).sin()).collect()
    }

    /// Least-squares amplitude of a `freq_hz` sinusoid over `x` (integer cycles).
    fn amplitude(x: &[f64], start: usize, freq_hz: f64, fs: f64) -> f64 {
        let (mut s, mut c) = (0.0, 0.0);
        for (k, v) in x.iter().enumerate() {
            let ph = 2.0 * PI * freq_hz * (start + k) as f64 / fs;
            s += v * ph.sin();
            c += v * ph.cos();
        }
        2.0 * s.hypot(c) / x.len() as f64
    }

    #[test]
    fn coefficients_match_scipy() {
        // python: scipy.signal.butter(2, 2/50) (scipy 1.17.1)
        let b = [0.0036216815149286417, 0.007243363029857283, 0.0036216815149286417];
        let a = [1.0, -1.822694925196308, 0.8371816512560226];
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        for k in 0..3 {
            assert!((f.b[k] - b[k]).abs() < 1e-15, "b[{k}] {} vs {}", f.b[k], b[k]);
            assert!((f.a[k] - a[k]).abs() < 1e-14, "a[{k}] {} vs {}", f.a[k], a[k]);
        }
    }

    #[test]
    fn single_pass_is_minus_3db_at_cutoff() {
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        assert!((f.magnitude_at(2.0, 100.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
        assert!((f.magnitude_at(0.0, 100.0) - 1.0).abs() < 1e-12);
        assert!(f.magnitude_at(20.0, 100.0) < 0.02);
    }

    #[test]
    fn filtfilt_is_minus_6db_at_cutoff() {
        let fs = 100.0;
        let x = sine(2.0, fs, 4000, 1.0);
        let y = lowpass_zero_phase(&x, fs, 2.0).unwrap();
        // Middle 20 s = 40 whole cycles, far from the edge transients.
        let amp = amplitude(&y[1000..3000], 1000, 2.0, fs);
        assert!((amp - 0.5).abs() < 1e-6, "amplitude {amp}");
        let db = 20.0 * amp.log10();
        assert!((db + 6.0206).abs() < 1e-3, "{db} dB");
    }

    #[test]
    fn filtfilt_has_zero_phase() {
        let fs = 100.0;
        let x = sine(0.5, fs, 2000, 1.0);
        let y = lowpass_zero_phase(&x, fs, 2.0).unwrap();
        let (lo, hi) = (400, 1600);
        let xcorr = |lag: isize| -> f64 { (lo..hi).map(|i| x[i] * y[(i as isize + lag) as usize]).sum() };
        let best = (-50..=50).max_by(|&p, &q| xcorr(p).total_cmp(&xcorr(q))).unwrap();
        assert_eq!(best, 0);
        // Peaks of the 0.5 Hz sine sit at i = 50 + 200 k.
        for peak in [450usize, 650, 850, 1050, 1250, 1450] {
            let win = &y[peak - 20..=peak + 20];
            let arg = win.iter().enumerate().max_by(|p, q| p.1.total_cmp(q.1)).unwrap().0;
            assert_eq!(peak - 20 + arg, peak);
        }
    }

    #[test]
    fn constant_passes_unchanged_including_edges() {
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        for c in [0.0, 1.0, -3.7, 250.0] {
            let x = vec![c; 57];
            let y = filtfilt(&f, &x).unwrap();
            let err = y.iter().map(|v| (v - c).abs()).fold(0.0, f64::max);
            assert!(err <= 1e-12 * c.abs().max(1.0), "c = {c}: err {err}");
        }
    }

    #[test]
    fn ramp_reproduced_away_from_edges() {
        // MATLAB's zi is the steady state of a constant, not of a ramp, so the
        // ends show a decaying transient (pinned by `ramp_matches_scipy`). The
        // odd reflection keeps the padded signal a straight line, so once the
        // transient has decayed (poles at radius 0.915) the line is exact.
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        let x: Vec<f64> = (0..1000).map(|i| 0.02 * i as f64 - 3.0).collect();
        let y = filtfilt(&f, &x).unwrap();
        for i in 300..700 {
            assert!((y[i] - x[i]).abs() < 1e-9, "i = {i}: {} vs {}", y[i], x[i]);
        }
    }

    // Expected values were computed with scipy 1.17.1 / numpy 2.4.6:
    //   import numpy as np, scipy.signal as ss
    //   b, a = ss.butter(2, 2/50)
    //   i = np.arange(40)
    //   x = np.sin(0.37*i) + 0.05*i + 0.3*np.cos(1.9*i)
    //   ss.filtfilt(b, a, x, padtype='odd', padlen=6)
    //   r = 0.25*np.arange(20) - 1.0
    //   ss.filtfilt(b, a, r, padtype='odd', padlen=6)
    #[rustfmt::skip]
    const SCIPY_MIXED: [f64; 40] = [
        0.05717081976717345, 0.11012881436078933, 0.1621443851621455, 0.21281211081373635,
        0.26186213618855647, 0.3092258463204505, 0.3550545327599853, 0.39970118902029134,
        0.443694942545613, 0.4876815665013854, 0.5323306190051086, 0.5782567706324574,
        0.6259509562042688, 0.6757054736577043, 0.7275745378241151, 0.7813805811608637,
        0.8367308881670232, 0.8930596874650396, 0.9497132826312741, 1.0060341955523726,
        1.0614305663872172, 1.1154553203448299, 1.1678646787599833, 1.2186267627649259,
        1.267912441791791, 1.3160692664993972, 1.3635487681723535, 1.4108186835577257,
        1.4582910336544883, 1.5062416340544882, 1.5547348924257303, 1.603596298897443,
        1.652412595350762, 1.700542876502786, 1.7471739379445146, 1.7914069900350182,
        1.8323332192110975, 1.869113987786318, 1.901069699425422, 1.927730806382906,
    ];
    #[rustfmt::skip]
    const SCIPY_RAMP: [f64; 20] = [
        -0.6643143570618154, -0.48072409972895946, -0.29345967517502963, -0.10383890771530159,
        0.08676830732941274, 0.27695531124052414, 0.4652937468340494, 0.650348731451483,
        0.8306944941688622, 1.004930834961356, 1.1717007611735473, 1.3297096500878876,
        1.477746275361267, 1.6147060192310885, 1.7396165712124225, 1.851666386971436,
        1.9502361475474774, 2.0349334184191528, 2.105630659321491, 2.162506678425772,
    ];

    fn assert_close(got: &[f64], want: &[f64], tol: f64) {
        assert_eq!(got.len(), want.len());
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!((g - w).abs() < tol, "i = {i}: {g} vs {w}");
        }
    }

    #[test]
    fn filtfilt_matches_scipy() {
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        let x: Vec<f64> = (0..40)
            .map(|i| {
                let t = i as f64;
                (0.37 * t).sin() + 0.05 * t + 0.3 * (1.9 * t).cos()
            })
            .collect();
        assert_close(&filtfilt(&f, &x).unwrap(), &SCIPY_MIXED, 1e-12);
    }

    #[test]
    fn ramp_matches_scipy() {
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        let r: Vec<f64> = (0..20).map(|i| 0.25 * i as f64 - 1.0).collect();
        assert_close(&filtfilt(&f, &r).unwrap(), &SCIPY_RAMP, 1e-12);
    }

    #[test]
    fn filtfilt_into_reuses_buffers() {
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        let (mut scratch, mut out) = (Vec::new(), Vec::new());
        for n in [200usize, 7, 50] {
            let x: Vec<f64> = (0..n).map(|i| (0.1 * i as f64).sin()).collect();
            filtfilt_into(&f, &x, &mut scratch, &mut out).unwrap();
            assert_eq!(out, filtfilt(&f, &x).unwrap());
        }
    }

    #[test]
    fn unnormalized_denominator_is_handled() {
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        let g = Biquad { b: f.b.map(|v| v * 4.0), a: f.a.map(|v| v * 4.0) };
        let x: Vec<f64> = (0..30).map(|i| (0.3 * i as f64).cos()).collect();
        assert_close(&filtfilt(&g, &x).unwrap(), &filtfilt(&f, &x).unwrap(), 1e-13);
    }

    #[test]
    fn errors() {
        let f = butter_lowpass2(2.0, 100.0).unwrap();
        let e = filtfilt(&f, &[1.0; 4]).unwrap_err();
        assert_eq!(e, SignalError::SignalTooShort { len: 4, min: 7 });
        assert_eq!(e.to_string(), "signal has 4 samples; the zero-phase filter needs at least 7");
        assert!(filtfilt(&f, &[1.0; 6]).is_err());
        assert!(filtfilt(&f, &[1.0; 7]).is_ok());

        let mut x = vec![0.0; 10];
        x[3] = f64::NAN;
        assert_eq!(filtfilt(&f, &x), Err(SignalError::NonFinite { what: "signal", index: 3 }));

        for fc in [0.0, -1.0, 50.0, 60.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(butter_lowpass2(fc, 100.0), Err(SignalError::InvalidCutoff { .. })));
        }
        for fs in [0.0, -100.0, f64::NAN] {
            assert!(matches!(butter_lowpass2(2.0, fs), Err(SignalError::InvalidSampleRate { .. })));
        }
        let bad = Biquad { b: [1.0, 0.0, 0.0], a: [1.0, -2.0, 1.0] };
        assert!(matches!(filtfilt(&bad, &[1.0; 10]), Err(SignalError::InvalidFilter { .. })));
        let zero = Biquad { b: [1.0, 0.0, 0.0], a: [0.0, 1.0, 0.0] };
        assert!(matches!(filtfilt(&zero, &[1.0; 10]), Err(SignalError::InvalidFilter { .. })));
    }
}
