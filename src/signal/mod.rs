//! Signal processing for measured and simulated steering channels.
//!
//! Three self-contained pieces reproduce the MATLAB routines the metric
//! definitions were written against, so results agree with the reference
//! tooling sample for sample:
//!
//! * [`butterworth`]: `butter(2, Wn)` coefficients and `filtfilt` zero-phase
//!   filtering (odd reflection of 6 samples, steady-state initial conditions).
//! * [`resample`]: uniform-grid checks and linear interpolation (`interp1`
//!   with clamped ends), so non-uniform logs can be filtered.
//! * [`robust`]: `robustfit` (IRLS, Tukey bisquare, MAD scale with leverage
//!   adjustment) plus Pearson correlation and polynomial helpers.
//!
//! The module depends only on `std` and `thiserror`; every failure on user
//! data is reported as a [`SignalError`], never a panic.

pub mod butterworth;
pub mod decimate;
pub mod resample;
pub mod robust;

pub use butterworth::{butter_lowpass2, filtfilt, filtfilt_into, lowpass_zero_phase, Biquad};
pub use resample::{interp_linear, interp_linear_many, is_uniform, median_step, resample_uniform, uniform_grid, uniform_grid_checked};
pub use robust::{ols_fit, pearson, poly_eval, robust_line, robust_poly, robustfit, LineFit, RobustFit};

/// Errors from the signal-processing routines; each message is one sentence.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SignalError {
    /// The zero-phase filter needs more samples than the padding length.
    #[error("signal has {len} samples; the zero-phase filter needs at least {min}")]
    SignalTooShort { len: usize, min: usize },

    /// Sample rate is zero, negative or not finite.
    #[error("sample rate {sample_rate_hz} Hz must be finite and positive")]
    InvalidSampleRate { sample_rate_hz: f64 },

    /// Cutoff is outside the open interval (0, Nyquist).
    #[error("cutoff frequency {cutoff_hz} Hz must be finite and strictly between 0 and the Nyquist frequency {nyquist_hz} Hz")]
    InvalidCutoff { cutoff_hz: f64, nyquist_hz: f64 },

    /// Filter coefficients cannot be used (non-finite, a[0] = 0, or a pole at DC).
    #[error("filter coefficients are unusable because {reason}")]
    InvalidFilter { reason: &'static str },

    /// A NaN or infinity was found in the named input.
    #[error("{what} has a non-finite value at index {index}")]
    NonFinite { what: &'static str, index: usize },

    /// Two inputs that must be paired have different lengths.
    #[error("{what} has {found} samples but {expected} were expected")]
    LengthMismatch { what: &'static str, expected: usize, found: usize },

    /// Time stamps are not strictly increasing.
    #[error("time stamps must strictly increase, but t[{index}] is not greater than the sample before it")]
    NonMonotonicTime { index: usize },

    /// Too few samples to define a time series.
    #[error("time series has {len} samples; resampling needs at least {min}")]
    TooFewSamples { len: usize, min: usize },

    /// The requested grid would be unreasonably large.
    #[error("resampling grid would have {points} points, more than the limit of {limit} (64 MB per channel): the time stamps have a gap of hours or more, or are in the wrong unit")]
    GridTooLarge { points: f64, limit: usize },

    /// Resampling step is zero, negative or not finite.
    #[error("resampling step {dt} s must be finite and positive")]
    InvalidStep { dt: f64 },

    /// Too few samples for the number of regression coefficients.
    #[error("regression has {n} samples; fitting {coefficients} coefficients needs at least {needed}")]
    NotEnoughData { n: usize, coefficients: usize, needed: usize },

    /// The design matrix does not determine the coefficients uniquely.
    #[error("regression design is rank deficient (for example all x values are equal), so the coefficients are not unique")]
    RankDeficient,

    /// Robust weights removed so many samples that the weighted fit is singular.
    #[error("robust weights left too few effective samples at iteration {iteration} to determine the coefficients")]
    WeightedRankDeficient { iteration: usize },

    /// Correlation is undefined for a constant input.
    #[error("{what} is constant, so the correlation is undefined")]
    ZeroVariance { what: &'static str },
}

/// Index of the first non-finite value, if any.
fn first_non_finite(x: &[f64]) -> Option<usize> {
    x.iter().position(|v| !v.is_finite())
}

/// `Err(NonFinite)` naming `what` and the first bad index.
fn check_finite(what: &'static str, x: &[f64]) -> Result<(), SignalError> {
    match first_non_finite(x) {
        Some(index) => Err(SignalError::NonFinite { what, index }),
        None => Ok(()),
    }
}
