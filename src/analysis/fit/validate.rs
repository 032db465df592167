//! Validation on data the fit has not seen: a hold-out split of recordings (the last P % of each)
//! or separate validation recordings, and the RMS errors of a fitted set on both (docs/MODEL.md §11).

use serde::Serialize;

use super::{rms, FitData, FitError, Rms};
use crate::data::Recording;
use crate::model::Params;

/// Shortest part of a recording a split may leave, s (the replay and the 2 Hz filter need a few
/// seconds to say anything).
pub const MIN_PART_S: f64 = 3.0;

/// Samples `range` of a recording: every channel and extra column cut alike, metadata kept, time
/// kept as recorded (the replay starts from the state at the part's first sample).
pub fn slice(rec: &Recording, range: std::ops::Range<usize>, label: &str) -> Recording {
    crate::analysis::segments::slice(rec, range.start, range.end, format!("{} ({label})", rec.source))
}

/// Split each recording at (100 - pct) % of its duration: (training parts, validation parts).
pub fn holdout(recs: &[Recording], pct: f64) -> Result<(Vec<Recording>, Vec<Recording>), FitError> {
    if !(pct > 0.0 && pct < 100.0) {
        return Err(FitError::Input(format!("--holdout-pct {pct} must be between 0 and 100 (exclusive)")));
    }
    let mut train = Vec::with_capacity(recs.len());
    let mut valid = Vec::with_capacity(recs.len());
    for r in recs {
        let (t0, t1) = match (r.time_s.first(), r.time_s.last()) {
            (Some(&a), Some(&b)) => (a, b),
            _ => return Err(FitError::Input(format!("{}: the recording is empty", r.source))),
        };
        let cut_t = t1 - (t1 - t0) * pct / 100.0;
        let k = r.time_s.partition_point(|&t| t < cut_t);
        let (a, b) = (r.time_s[k.saturating_sub(1)] - t0, t1 - r.time_s[k.min(r.len() - 1)]);
        if k < 2 || r.len() - k < 2 || a < MIN_PART_S || b < MIN_PART_S {
            return Err(FitError::Input(format!(
                "{}: holding out the last {pct} % leaves {a:.1} s to fit and {b:.1} s to validate; each part needs at least {MIN_PART_S} s",
                r.source
            )));
        }
        train.push(slice(r, 0..k, &format!("first {} %", 100.0 - pct)));
        valid.push(slice(r, k..r.len(), &format!("last {pct} %")));
    }
    Ok((train, valid))
}

/// RMS errors of one parameter set on the training and the validation data.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Validation {
    pub training: Rms,
    pub validation: Rms,
    /// Validation samples.
    pub samples: usize,
}

/// The fitted set's errors on both data sets (replay step `dt`).
pub fn validate(train: &FitData, valid: &FitData, params: &Params, dt: f64) -> Result<Validation, FitError> {
    Ok(Validation { training: rms(train, params, dt)?, validation: rms(valid, params, dt)?, samples: valid.samples() })
}

/// A default fit validated on the unseen last `pct` % of each recording, as `steertune fit
/// --holdout-pct` does: the window's car flow calls this.
pub struct HoldoutFit {
    pub result: super::FitResult,
    /// The settings the default path chose (fitted, held and why).
    pub config: super::FitConfig,
    pub validation: Validation,
    pub train: FitData,
    pub valid: FitData,
    /// How the recordings were split, in words.
    pub split: String,
}

/// Whole recordings held out: the last `pct` % of them (at least one, and one left to fit), for
/// runs too short to split each (a test track's lane changes).
pub fn holdout_runs(recs: &[Recording], pct: f64) -> Result<(Vec<Recording>, Vec<Recording>), FitError> {
    if recs.len() < 2 {
        return Err(FitError::Input("holding out whole recordings needs at least two".into()));
    }
    let k = ((recs.len() as f64 * pct / 100.0).round() as usize).clamp(1, recs.len() - 1);
    let (a, b) = recs.split_at(recs.len() - k);
    Ok((a.to_vec(), b.to_vec()))
}

/// Split `recs` (the last `pct` % of each is held out), fit the training part on the default path
/// (`free_set::fit_default`: `given` held, only what the data can see fitted, zero points found)
/// and validate on the held-out part.
pub fn fit_with_holdout(
    recs: &[Recording],
    start: &Params,
    given: &[crate::model::P],
    pct: f64,
    observer: super::Observer,
    cancel: &std::sync::atomic::AtomicBool,
) -> Result<HoldoutFit, FitError> {
    // Each recording split where each part is long enough, else whole recordings held out.
    let ((train_recs, valid_recs), split) = match holdout(recs, pct) {
        Ok(s) => (s, format!("the last {pct:.0} % of each recording held out")),
        Err(e) if recs.len() < 2 => return Err(e),
        Err(_) => {
            let s = holdout_runs(recs, pct)?;
            let names: Vec<&str> = s.1.iter().map(|r| r.source.as_str()).collect();
            let split = format!(
                "the runs are too short to split each, so {} of {} are held out whole: {}",
                s.1.len(),
                recs.len(),
                names.join(", ")
            );
            (s, split)
        }
    };
    let train = FitData::new(&train_recs)?;
    let valid = FitData::new(&valid_recs)?;
    let base = super::FitConfig { free: Vec::new(), ..super::FitConfig::default() };
    let (result, config) = super::fit_default(&train, start, given, &base, observer, cancel)?;
    let validation = validate(&train, &valid, &result.params, config.dt)?;
    Ok(HoldoutFit { result, config, validation, train, valid, split })
}

impl HoldoutFit {
    /// What this fit did, as a preset's provenance records it (the window's car flow, and what
    /// leaves it: the preset, the FMU's description, the flat table): the runs, the split, the
    /// fitted parameters with their start, value and 95 % interval, the held ones with why, the
    /// zero points (sensor calibration terms), and the training and validation RMS errors.
    pub fn provenance(&self, runs: &[String]) -> serde_json::Value {
        use serde_json::json;
        let zero: Vec<&str> = super::calibration::calibration_terms().iter().map(|(n, _)| *n).collect();
        let param =
            |f: &super::FittedParam| json!({"name": f.name, "start": f.start, "value": f.value, "ci95": f.ci95, "effect": f.effect});
        let (zero_points, fitted): (Vec<_>, Vec<_>) = self.result.free.iter().partition(|f| zero.contains(&f.name));
        json!({
            "what": format!("fitted to {} run(s), validated on the part held out ({})", runs.len(), self.split),
            "runs": runs,
            "split": self.split,
            "fitted": fitted.into_iter().map(param).collect::<Vec<_>>(),
            "held": self.result.held.iter().map(|h| json!({"name": h.name, "value": h.value, "reason": h.reason})).collect::<Vec<_>>(),
            "zero_points": zero_points.into_iter().map(param).collect::<Vec<_>>(),
            "effects": crate::model::effects::active_effects(&self.result.params),
            "training_rms": self.validation.training,
            "validation_rms": self.validation.validation,
            "validation_samples": self.validation.samples,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(n: usize, dt: f64) -> Recording {
        let mut r = Recording::new("r.csv");
        r.time_s = (0..n).map(|k| 5.0 + k as f64 * dt).collect();
        r.speed_mps = vec![20.0; n];
        r.steer_angle_rad = (0..n).map(|k| k as f64).collect();
        r.lat_acc_mps2 = Some(vec![0.0; n]);
        r.yaw_rate_radps = Some((0..n).map(|k| -(k as f64)).collect());
        r.extra = vec![("x".into(), (0..n).map(|k| 2.0 * k as f64).collect())];
        r
    }

    #[test]
    fn the_last_part_is_held_out_and_nothing_is_lost() {
        let r = rec(1001, 0.01); // 10 s
        let (t, v) = holdout(std::slice::from_ref(&r), 30.0).unwrap();
        let (t, v) = (&t[0], &v[0]);
        assert_eq!(t.len() + v.len(), r.len());
        // The split is at 7 s after the start: the first validation sample is at t0 + 7 s.
        assert!((v.time_s[0] - 12.0).abs() < 1e-9, "{}", v.time_s[0]);
        assert!((t.time_s[t.len() - 1] - 11.99).abs() < 1e-9);
        // Every channel is cut at the same sample.
        assert_eq!(v.steer_angle_rad[0], 700.0);
        assert_eq!(v.yaw_rate_radps.as_ref().unwrap()[0], -700.0);
        assert_eq!(v.extra[0].1[0], 1400.0);
        assert!(v.source.contains("last 30 %") && t.source.contains("first 70 %"));
    }

    #[test]
    fn bad_splits_are_refused_with_the_reason() {
        let r = rec(1001, 0.01);
        assert!(holdout(std::slice::from_ref(&r), 0.0).unwrap_err().to_string().contains("between 0 and 100"));
        let e = holdout(std::slice::from_ref(&r), 99.0).unwrap_err().to_string();
        assert!(e.contains("r.csv") && e.contains("at least 3 s"), "{e}");
    }
}
