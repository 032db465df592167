//! Statistics the analysis shares, one home each: noise levels (white and equivalent white,
//! docs/MODEL.md §17.1-17.2), autocorrelation and the long-run variance factor (§17.3), the F and
//! t distributions through the regularised incomplete beta function (§19), and the deterministic
//! random generator every simulated measurement draws from (§21).
//!
//! Depends only on `signal` (the band filters of the noise estimates): fit, residual, tune,
//! diagnose, events and synth use it, never the other way round.

pub mod correlation;
pub mod distributions;
pub mod noise;
pub mod rng;

pub use correlation::{autocorrelation, cross_correlation, long_run_variance_factor, KAPPA_MAX_LAG};
pub use distributions::{f_survival, inc_beta, ln_gamma, t_two_sided};
pub use noise::{equivalent_white_level, filtered_noise_gain, quantisation_step, white_noise_level};
pub use rng::Rng;
