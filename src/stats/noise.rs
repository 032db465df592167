//! Measurement-noise levels as real sensors and loggers deliver them (docs/MODEL.md §17).
//!
//! Two estimates; the measurement floor uses the larger (`residual::floor_noise`, §17.4):
//! - **White**: the second difference x[k+1] - 2 x[k] + x[k-1] removes a smooth signal and leaves
//!   white noise of variance 6 s^2; its median absolute value / 0.6745 ignores the few quick
//!   reversals. Low-pass filtered noise (a logger's anti-aliasing, a CAN sensor's internal filter)
//!   has little power at the high frequencies a second difference sees, so this estimate is low.
//! - **Equivalent white** (the long-run variance): what matters downstream (the 2 Hz filtered RMS,
//!   the measurement floor, the fit's weights) is the noise's power spectral density S0 at the low
//!   frequencies where the model's signal lives. White noise of variance sigma_eq^2 = S0 fs/2 has
//!   the same low-frequency PSD, so it stands in for the coloured noise there. S0 is read in the
//!   band [`BAND_LO_HZ`, `BAND_HI_HZ`] above a vehicle's response (its yaw mode and steering inputs
//!   lie below about 2 Hz), assuming the noise's spectrum is flat below its cut-off (true of white
//!   noise through a low-pass filter with a cut-off above the band's top). The band's variance is
//!   taken robustly (median absolute value) and calibrated by the same band filter applied to
//!   white noise of known variance, so the filter's exact shape does not enter.

use super::Rng;
use crate::signal::lowpass_zero_phase;

/// Band in which the noise's spectral level is read, Hz.
pub const BAND_LO_HZ: f64 = 4.0;
pub const BAND_HI_HZ: f64 = 9.0;

/// Median absolute value / 0.6745: the standard deviation of a normal sample, robust to outliers.
fn robust_std(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    for x in v.iter_mut() {
        *x = x.abs();
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*m / 0.6745)
}

/// White-noise level of one or more series pooled, from their second differences (docs/MODEL.md
/// §17.1): at 100 Hz a manoeuvre's curvature contributes ~1e-4 of its amplitude to them. None
/// when no series has three samples.
pub fn white_noise_level(series: &[&[f64]]) -> Option<f64> {
    let d: Vec<f64> = series.iter().flat_map(|x| x.windows(3).map(|w| w[2] - 2.0 * w[1] + w[0])).collect();
    robust_std(d).map(|s| s / 6f64.sqrt())
}

/// Resolution of a quantised signal: its smallest non-zero step between samples, when at least
/// 90 % of the non-zero steps are whole multiples of it (an encoder, or a logger's fixed decimals);
/// None for a signal that is not quantised (docs/MODEL.md §17.4).
pub fn quantisation_step(x: &[f64]) -> Option<f64> {
    let steps: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).filter(|d| *d > 1e-12).collect();
    let q = steps.iter().copied().fold(f64::INFINITY, f64::min);
    if steps.len() < 20 || !q.is_finite() {
        return None;
    }
    let whole = steps.iter().filter(|d| ((*d / q) - (*d / q).round()).abs() < 0.02).count();
    (whole as f64 >= 0.9 * steps.len() as f64).then_some(q)
}

/// Standard deviation of white noise of unit variance after `filtfilt` at `fc` Hz (sampled at `fs`):
/// the root sum of squares of the zero-phase filter's impulse response. 1 when the filter cannot
/// be built at that rate.
pub fn filtered_noise_gain(fs: f64, fc: f64) -> f64 {
    let n = (20.0 * fs / fc) as usize + 64;
    let mut imp = vec![0.0; n];
    imp[n / 2] = 1.0;
    lowpass_zero_phase(&imp, fs, fc).map_or(1.0, |h| h.iter().map(|x| x * x).sum::<f64>().sqrt())
}

/// The band-passed series (low-pass at the top minus low-pass at the bottom), or None when the
/// series is too short or its sample rate too low for the band.
fn band(x: &[f64], fs: f64) -> Option<Vec<f64>> {
    let hi = BAND_HI_HZ.min(0.4 * fs);
    if hi < 1.5 * BAND_LO_HZ {
        return None;
    }
    let a = lowpass_zero_phase(x, fs, hi).ok()?;
    let b = lowpass_zero_phase(x, fs, BAND_LO_HZ).ok()?;
    // Leave out the edges, where filtfilt's start-up transients live.
    let edge = ((fs / BAND_LO_HZ) as usize * 2).min(x.len() / 4);
    Some(a[edge..a.len() - edge].iter().zip(&b[edge..b.len() - edge]).map(|(p, q)| p - q).collect())
}

/// Equivalent white-noise level (standard deviation per sample at that sample rate) of series
/// sampled at `fs` Hz each, pooled over series by their length. None when no series can be used.
pub fn equivalent_white_level(series: &[(&[f64], f64)]) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (k, &(x, fs)) in series.iter().enumerate() {
        let Some(bx) = band(x, fs) else { continue };
        let Some(s) = robust_std(bx) else { continue };
        // The same band of unit white noise: its robust std is the filter's gain for white noise.
        let mut rng = Rng::new(0x5EED_0000 + k as u64);
        let white: Vec<f64> = (0..x.len()).map(|_| rng.normal()).collect();
        let Some(g) = band(&white, fs).and_then(robust_std) else { continue };
        if g > 0.0 {
            sum += (s / g).powi(2) * x.len() as f64;
            n += x.len();
        }
    }
    (n > 0).then(|| (sum / n as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::signal::butter_lowpass2;

    fn white(n: usize, seed: u64) -> Vec<f64> {
        let mut r = Rng::new(seed);
        (0..n).map(|_| r.normal()).collect()
    }

    #[test]
    fn white_noise_gets_its_own_level_from_both_estimates() {
        let x: Vec<f64> = white(20_000, 1).iter().map(|v| 0.3 * v).collect();
        let w = white_noise_level(&[&x]).unwrap();
        let e = equivalent_white_level(&[(&x, 100.0)]).unwrap();
        assert!((w / 0.3 - 1.0).abs() < 0.05, "{w}");
        assert!((e / 0.3 - 1.0).abs() < 0.08, "{e}");
    }

    #[test]
    fn low_pass_filtered_noise_is_seen_by_its_low_frequency_level() {
        // White noise of std 1 through a one-way 2nd-order Butterworth at 10 Hz (fs 100 Hz): its
        // PSD at low frequency stays that of the white input, so the equivalent white level is 1,
        // while the second differences see almost nothing.
        let fs = 100.0;
        let x = white(40_000, 2);
        let f = butter_lowpass2(10.0, fs).unwrap();
        let mut y = x.clone();
        f.filter_in_place(&mut y, [0.0, 0.0]).unwrap();
        let w = white_noise_level(&[&y]).unwrap();
        let e = equivalent_white_level(&[(&y, fs)]).unwrap();
        assert!(w < 0.2, "second differences: {w}");
        assert!((0.8..1.1).contains(&e), "equivalent white level {e}");
        // Plus a slow signal (a manoeuvre below 1 Hz) does not change it.
        let z: Vec<f64> = y.iter().enumerate().map(|(k, v)| v + 5.0 * (k as f64 / fs * 0.7).sin()).collect();
        let e2 = equivalent_white_level(&[(&z, fs)]).unwrap();
        assert!((e2 / e - 1.0).abs() < 0.03, "{e2} vs {e}");
    }

    #[test]
    fn second_differences_of_white_noise_give_its_level_and_ignore_a_slow_signal() {
        // Var(x[k+1] - 2x[k] + x[k-1]) = (1 + 4 + 1) s^2 for white x; the 0.5 Hz sine at 100 Hz adds
        // at most A (2 pi 0.5 / 100)^2 = 1e-3 A to each difference.
        let x: Vec<f64> =
            white(50_000, 11).iter().enumerate().map(|(k, v)| 0.05 * v + 2.0 * (k as f64 * 0.01 * std::f64::consts::PI).sin()).collect();
        let w = white_noise_level(&[&x[..25_000], &x[25_000..]]).unwrap();
        assert!((w / 0.05 - 1.0).abs() < 0.04, "{w}");
        assert_eq!(white_noise_level(&[&[1.0, 2.0]]), None, "two samples have no second difference");
    }

    #[test]
    fn quantised_signals_are_recognised_with_their_step() {
        let q = 0.5f64.to_radians();
        let x: Vec<f64> = (0..2000).map(|i| ((0.3 * (i as f64 * 0.01).sin()) / q).round() * q).collect();
        let got = quantisation_step(&x).expect("quantised");
        assert!((got - q).abs() < 1e-9, "{got} vs {q}");
        let mut rng = Rng::new(5);
        let y: Vec<f64> = (0..2000).map(|i| 0.3 * (i as f64 * 0.01).sin() + 1e-4 * rng.normal()).collect();
        assert_eq!(quantisation_step(&y), None, "a continuous signal has no step");
    }

    #[test]
    fn filtered_noise_gain_matches_the_filter_bandwidth() {
        // filtfilt of the 2nd-order Butterworth has the power response 1 / (1 + (f/fc)^4)^2, whose
        // integral over f is fc (3/4) (pi / (2 sqrt 2)) = 0.833 fc; white noise spread over
        // [0, fs/2] keeps the share 0.833 fc / (fs/2) of its variance.
        let want = (0.75 * std::f64::consts::PI / (2.0 * 2f64.sqrt()) * 2.0 / 50.0f64).sqrt();
        let got = filtered_noise_gain(100.0, 2.0);
        assert!((got - want).abs() / want < 0.02, "{got} vs {want}");
    }

    #[test]
    fn too_slow_a_sample_rate_has_no_band() {
        let x = white(1000, 3);
        assert!(equivalent_white_level(&[(&x, 12.0)]).is_none());
        assert!(white_noise_level(&[&x]).is_some(), "the white level needs no band");
    }
}
