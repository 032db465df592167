//! Value parsers for clap: every number a command takes is checked where it is parsed, with its
//! range and unit in the message, so every command refuses the same value the same way (one
//! sentence, exit 2) before any work or allocation starts.

use crate::sim::closed_loop::{MAX_SPEED_KMH, MIN_SPEED_KMH};

/// Largest `--bootstrap` (resamples of the 95 % intervals).
pub const MAX_BOOTSTRAP: usize = crate::analysis::gsa::study::MAX_BOOTSTRAP;
/// Largest `gsa --samples` (Sobol base samples N; Morris trajectories are further limited to
/// [`crate::cli::gsa::MAX_MORRIS_TRAJECTORIES`]).
pub const MAX_SAMPLES: usize = 65_536;
/// Largest drawing width, px (`plot --width`).
pub const MAX_WIDTH_PX: f64 = 10_000.0;
/// Largest cut-off of a smoothing filter, Hz.
pub const MAX_SMOOTHING_HZ: f64 = 1000.0;

fn number(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("'{}' is not a finite number", s.trim())),
    }
}

fn in_range(s: &str, lo: f64, lo_open: bool, hi: f64, unit: &str) -> Result<f64, String> {
    let v = number(s)?;
    let ok_lo = if lo_open { v > lo } else { v >= lo };
    if ok_lo && v <= hi {
        Ok(v)
    } else {
        let open = if lo_open { "(" } else { "[" };
        // As typed: `1e308` stays short, never three hundred digits.
        Err(format!("{} {unit} is outside the range {open}{lo}, {hi}] {unit}", s.trim()))
    }
}

fn count(s: &str, lo: usize, hi: usize, what: &str) -> Result<usize, String> {
    let v: usize = s.trim().parse().map_err(|_| format!("'{}' is not a whole number", s.trim()))?;
    if (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!("{v} {what} is outside the range [{lo}, {hi}] {what}"))
    }
}

/// A vehicle speed, km/h: the physical range of the model and of the event finder.
pub fn speed_kmh(s: &str) -> Result<f64, String> {
    in_range(s, MIN_SPEED_KMH, false, MAX_SPEED_KMH, "km/h")
}

/// Cone offset a of the double lane change, m (as `Course::validate`).
pub fn cone_offset_m(s: &str) -> Result<f64, String> {
    in_range(s, 0.0, true, 20.0, "m")
}

/// Cone distance b of the double lane change, m (as `Course::validate`).
pub fn cone_distance_m(s: &str) -> Result<f64, String> {
    in_range(s, 5.0, false, 500.0, "m")
}

/// Largest integration step, s: from 10 us (a thousand sub-steps per driver period) up to 1 s.
pub fn step_s(s: &str) -> Result<f64, String> {
    in_range(s, 1e-5, false, 1.0, "s")
}

/// Cut-off of a zero-phase smoothing filter, Hz (0 = none).
pub fn smoothing_hz(s: &str) -> Result<f64, String> {
    in_range(s, 0.0, false, MAX_SMOOTHING_HZ, "Hz")
}

/// A longitudinal acceleration limit, m/s^2.
pub fn long_acc_mps2(s: &str) -> Result<f64, String> {
    in_range(s, 0.0, true, 20.0, "m/s^2")
}

/// A percentage strictly between 0 and 100.
pub fn percent(s: &str) -> Result<f64, String> {
    let v = number(s)?;
    if v > 0.0 && v < 100.0 {
        Ok(v)
    } else {
        Err(format!("{v} % is outside the range (0, 100) %"))
    }
}

/// Bootstrap resamples.
pub fn bootstrap(s: &str) -> Result<usize, String> {
    count(s, 10, MAX_BOOTSTRAP, "resamples")
}

/// Sample or trajectory counts of a study.
pub fn samples(s: &str) -> Result<usize, String> {
    count(s, 1, MAX_SAMPLES, "samples")
}

/// Morris grid levels (even, checked by the study).
pub fn levels(s: &str) -> Result<usize, String> {
    count(s, 2, 100, "levels")
}

/// Tuning steps.
pub fn tune_steps(s: &str) -> Result<usize, String> {
    count(s, 0, 100, "steps")
}

/// Drawing width, px.
pub fn width_px(s: &str) -> Result<f64, String> {
    in_range(s, 100.0, false, MAX_WIDTH_PX, "px")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_name_the_unit_and_refuse_nan_and_negatives() {
        assert_eq!(speed_kmh("50").unwrap(), 50.0);
        for bad in ["0.001", "-10", "NaN", "inf", "361", "fast"] {
            let e = speed_kmh(bad).unwrap_err();
            assert!(e.contains("km/h") || e.contains("not a finite number"), "{bad}: {e}");
        }
        assert!(smoothing_hz("-1").unwrap_err().contains("Hz"));
        assert!(smoothing_hz("NaN").is_err());
        assert_eq!(smoothing_hz("0").unwrap(), 0.0);
        assert!(cone_offset_m("-3").unwrap_err().contains("(0, 20] m"));
        assert!(bootstrap("10000000").unwrap_err().contains("100000"));
        assert!(samples("0").is_err());
        assert!(width_px("1000000").unwrap_err().contains("px"));
        assert!(step_s("1e-9").is_err());
    }
}
