//! What the diagnosis shows each effect's signature (MODEL.md §12): the baseline's residual and
//! simulated signals per recording, as plain data (built by `analysis::diagnose`), and the
//! regressions the signatures share.

/// Per-recording signals of the baseline fit, on the recording's samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Evidence {
    /// Recorded - simulated, per run: ay (m/s^2) and Td (Nm, None without a torque channel).
    pub ay_res: Vec<Vec<f64>>,
    pub td_res: Vec<Option<Vec<f64>>>,
    /// Recorded - simulated yaw rate, rad/s (None without a gyro).
    pub yr_res: Vec<Option<Vec<f64>>>,
    /// Simulated ay (m/s^2) and Td (Nm).
    pub ay_sim: Vec<Vec<f64>>,
    pub td_sim: Vec<Vec<f64>>,
    /// Time derivative of the simulated ay, m/s^3.
    pub ay_sim_rate: Vec<Vec<f64>>,
    /// Simulated yaw acceleration, rad/s^2.
    pub yaw_acc: Vec<Vec<f64>>,
    /// Steering-wheel angle (rad), rate (rad/s) and acceleration (rad/s^2) the replay used.
    pub angle: Vec<Vec<f64>>,
    pub rate: Vec<Vec<f64>>,
    pub accel: Vec<Vec<f64>>,
    /// Speed of every sample, km/h: speed-dependent signatures use the speed within recordings
    /// (a drive holds many speeds), binned into bands of `SPEED_BAND_KMH`.
    pub speed: Vec<Vec<f64>>,
    pub band: Vec<Vec<i64>>,
    /// Samples driven straight (no manoeuvre).
    pub straight: Vec<Vec<bool>>,
    /// Sample step, s.
    pub dt: Vec<f64>,
}

/// What the data say about one effect: the sentence when the effect is there, the sentence when
/// it is not, and whether the statistic points the effect's way (a test of the statistic that can
/// come out either way on data without the effect).
#[derive(Clone, Debug, PartialEq)]
pub struct Signature {
    pub present: String,
    pub absent: String,
    pub agrees: bool,
}

/// Width of the speed bands the speed-dependent signatures compare, km/h.
pub const SPEED_BAND_KMH: f64 = 10.0;
/// A band takes part when it holds this many samples ...
const MIN_BAND_SAMPLES: usize = 300;
/// ... and this share of the largest band's manoeuvring (sum of the model's ay^2), so a band of
/// straight driving does not stand for its speed.
const MIN_BAND_EXCITATION: f64 = 0.05;

/// Smallest |correlation| of a residual with an effect's regressor for the regressor to describe
/// the residual: it then carries at least a tenth of the residual's variance. Noise and the
/// replay's own small mismatch stay far below it.
pub const MIN_CORRELATION: f64 = 0.3;

/// Batch length of the batch-means standard error, s: residual structure shorter than this
/// averages out within a batch, so the batch means are close to independent.
const BATCH_S: f64 = 1.0;

impl Evidence {
    pub fn has_torque(&self) -> bool {
        self.td_res.iter().any(Option::is_some)
    }

    /// Torque residuals where there are any, as `Option` slices per run.
    pub fn td_res_slices(&self) -> Vec<Option<&[f64]>> {
        self.td_res.iter().map(|r| r.as_deref()).collect()
    }

    /// Lateral-acceleration residuals as `Option` slices per run (every run has one).
    pub fn ay_res_slices(&self) -> Vec<Option<&[f64]>> {
        self.ay_res.iter().map(|r| Some(r.as_slice())).collect()
    }

    /// Pooled least squares through the origin of the torque residual on `x`: (coefficient,
    /// correlation), over the runs with a torque channel.
    pub fn regress_td(&self, x: &[Vec<f64>]) -> (f64, f64) {
        regress(x.iter().zip(&self.td_res).filter_map(|(a, r)| r.as_ref().map(|r| (a.as_slice(), r.as_slice()))))
    }

    /// The torque residual on two regressors at once (least squares through the origin, pooled):
    /// (coefficient of `x1`, coefficient of `x2`, partial correlation of the residual with `x1`
    /// once `x2` is accounted for). Tells a Coulomb friction (the rate's sign) from damping (the
    /// rate itself), which the sign alone would also follow.
    pub fn regress_td2(&self, x1: &[Vec<f64>], x2: &[Vec<f64>]) -> (f64, f64, f64) {
        let (mut s11, mut s22, mut s12, mut s1y, mut s2y, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for ((a, b), r) in x1.iter().zip(x2).zip(&self.td_res) {
            let Some(r) = r else { continue };
            for ((&u, &v), &y) in a.iter().zip(b).zip(r) {
                s11 += u * u;
                s22 += v * v;
                s12 += u * v;
                s1y += u * y;
                s2y += v * y;
                syy += y * y;
            }
        }
        let det = s11 * s22 - s12 * s12;
        if !(det > 0.0 && s22 > 0.0 && syy > 0.0) {
            return (0.0, 0.0, 0.0);
        }
        let c1 = (s22 * s1y - s12 * s2y) / det;
        let c2 = (s11 * s2y - s12 * s1y) / det;
        // Partial correlation: x1 and y each with their projection on x2 removed.
        let (e11, e1y, eyy) = (s11 - s12 * s12 / s22, s1y - s12 * s2y / s22, syy - s2y * s2y / s22);
        let partial = if e11 > 0.0 && eyy > 0.0 { e1y / (e11 * eyy).sqrt() } else { 0.0 };
        (c1, c2, partial)
    }

    /// Pooled least squares through the origin of the ay residual on `x`: (coefficient, correlation).
    pub fn regress_ay(&self, x: &[Vec<f64>]) -> (f64, f64) {
        regress(x.iter().zip(&self.ay_res).map(|(a, b)| (a.as_slice(), b.as_slice())))
    }

    /// The slowest and fastest speed bands with enough manoeuvring: (band, mean speed km/h) each.
    pub fn speed_extremes(&self) -> ((i64, f64), (i64, f64)) {
        let mut bands: std::collections::BTreeMap<i64, (usize, f64, f64)> = Default::default();
        for k in 0..self.band.len() {
            for (i, &b) in self.band[k].iter().enumerate() {
                let e = bands.entry(b).or_insert((0, 0.0, 0.0));
                e.0 += 1;
                e.1 += self.speed[k][i];
                e.2 += self.ay_sim[k][i] * self.ay_sim[k][i];
            }
        }
        let most = bands.values().map(|e| e.2).fold(0.0, f64::max);
        let ok: Vec<(i64, f64)> = bands
            .iter()
            .filter(|(_, e)| e.0 >= MIN_BAND_SAMPLES && e.2 >= MIN_BAND_EXCITATION * most)
            .map(|(&b, e)| (b, e.1 / e.0 as f64))
            .collect();
        match (ok.first(), ok.last()) {
            (Some(&lo), Some(&hi)) => (lo, hi),
            // Too little data in every band: use all samples as one band.
            _ => {
                let (n, sum) = self.speed.iter().flatten().fold((0usize, 0.0), |(n, s), v| (n + 1, s + v));
                let b = (i64::MIN, sum / n.max(1) as f64);
                (b, b)
            }
        }
    }

    /// Least squares through the origin of y on x over the samples of one speed band (`i64::MIN`:
    /// every sample).
    pub fn regress_band(&self, band: i64, x: &[Vec<f64>], y: &[Option<&[f64]>]) -> f64 {
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for k in 0..x.len() {
            let Some(yk) = y[k] else { continue };
            for i in 0..x[k].len().min(yk.len()) {
                if band == i64::MIN || self.band[k][i] == band {
                    sxy += x[k][i] * yk[i];
                    sxx += x[k][i] * x[k][i];
                }
            }
        }
        if sxx > 0.0 {
            sxy / sxx
        } else {
            0.0
        }
    }

    /// Mean of a residual over the straights (all samples of a run without any) in each speed band,
    /// with its t statistic from batch means (batches of `BATCH_S` within a run, so slow residual
    /// structure does not pass for many independent samples): (mean speed km/h, mean, t) per band
    /// with at least two batches, slowest first.
    pub fn straight_means(&self, y: &[Option<&[f64]>]) -> Vec<(f64, f64, f64)> {
        // band -> (batch means, sum of speeds, sum of values, samples)
        let mut bands: std::collections::BTreeMap<i64, (Vec<f64>, f64, f64, usize)> = Default::default();
        for (k, yk) in y.iter().enumerate() {
            let Some(yk) = yk else { continue };
            let any = self.straight[k].iter().any(|&m| m);
            let len = ((BATCH_S / self.dt[k]).round() as usize).max(1);
            let mut open: std::collections::BTreeMap<i64, (f64, usize)> = Default::default();
            for (i, v) in yk.iter().enumerate() {
                if any && !self.straight[k].get(i).copied().unwrap_or(false) {
                    continue;
                }
                let b = self.band[k][i];
                let e = bands.entry(b).or_default();
                e.1 += self.speed[k][i];
                e.2 += v;
                e.3 += 1;
                let o = open.entry(b).or_default();
                o.0 += v;
                o.1 += 1;
                if o.1 == len {
                    e.0.push(o.0 / len as f64);
                    *o = (0.0, 0);
                }
            }
        }
        bands
            .values()
            .filter(|e| e.0.len() >= 2)
            .map(|(batches, sv, sy, n)| {
                let nb = batches.len();
                let bm = batches.iter().sum::<f64>() / nb as f64;
                let var = batches.iter().map(|b| (b - bm) * (b - bm)).sum::<f64>() / (nb - 1) as f64;
                let se = (var / nb as f64).sqrt();
                (sv / *n as f64, sy / *n as f64, if se > 0.0 { bm / se } else { 0.0 })
            })
            .collect()
    }
}

/// Least squares through the origin of y on x, pooled: (coefficient, correlation).
pub fn regress<'a>(pairs: impl Iterator<Item = (&'a [f64], &'a [f64])>) -> (f64, f64) {
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in pairs {
        for (a, b) in x.iter().zip(y) {
            sxy += a * b;
            sxx += a * a;
            syy += b * b;
        }
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return (0.0, 0.0);
    }
    (sxy / sxx, sxy / (sxx * syy).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_through_the_origin_recovers_a_slope() {
        let x = [vec![1.0, 2.0, -3.0, 4.0]];
        let y: Vec<Vec<f64>> = x.iter().map(|v| v.iter().map(|a| 2.5 * a).collect()).collect();
        let (c, r) = regress(x.iter().zip(&y).map(|(a, b)| (a.as_slice(), b.as_slice())));
        assert!((c - 2.5).abs() < 1e-12 && (r - 1.0).abs() < 1e-12);
    }

    #[test]
    fn straight_mean_tells_an_offset_from_slow_noise() {
        // 20 s at 100 Hz, all straight: fast alternation plus a slow wave of four whole periods
        // (mean 0), against the same plus 0.5.
        let n = 2000;
        let noise: Vec<f64> =
            (0..n).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 } + 0.3 * (2.0 * std::f64::consts::PI * i as f64 / 500.0).sin()).collect();
        let ev = Evidence {
            straight: vec![vec![true; n]],
            dt: vec![0.01],
            speed: vec![vec![50.0; n]],
            band: vec![vec![5; n]],
            ..Default::default()
        };
        let [(v0, m0, t0)] = ev.straight_means(&[Some(&noise)])[..] else { panic!("one band") };
        let shifted: Vec<f64> = noise.iter().map(|v| v + 0.5).collect();
        let [(_, m1, t1)] = ev.straight_means(&[Some(&shifted)])[..] else { panic!("one band") };
        assert_eq!(v0, 50.0);
        assert!(m0.abs() < 1e-3 && t0.abs() < 1.0, "{m0} {t0}");
        // Batch means spread by the slow wave (sd 0.3/sqrt 2 over 20 batches): t near 10.
        assert!((m1 - 0.5).abs() < 1e-3 && t1 > 5.0, "{m1} {t1}");
    }
}
