//! Global sensitivity analysis of the steering metrics (docs/MODEL.md §10 extended): which
//! parameters, over their whole plausible range, drive steering sensitivity, torque gradient,
//! lateral-acceleration range and the maximum driver torque, alone and through interactions.
//!
//! Two methods over the unit hypercube of the chosen factors (each factor mapped linearly onto its
//! range):
//! - [`morris`]: elementary effects (Morris 1991) on trajectories chosen for spread (Campolongo,
//!   Cariboni and Saltelli 2007), reporting mu* (mean |EE|), mu and sigma: a cheap screening,
//!   r (k + 1) runs.
//! - [`saltelli`]: Sobol first-order and total indices from the Saltelli (2010) design A, B, AB_i
//!   on an Owen-scrambled Sobol sequence, with the Saltelli (2010) first-order and Jansen (1999)
//!   total estimators and percentile-bootstrap intervals: N (k + 2) runs.
//!
//! [`study`] ties them to the closed-loop lane change: a study is fully determined by its
//! [`study::StudySpec`] (seed included), its design points are numbered, and any contiguous range
//! of them (a shard) can be run on another machine; merging the shards' raw outputs gives the same
//! result, bit for bit, as one run, because every estimate is computed from the complete output
//! array in point order.

pub mod morris;
pub mod saltelli;
pub mod study;

/// Deterministic random numbers for designs and bootstrap resampling (SplitMix64, Steele, Lea and
/// Flood 2014): tiny, fast and identical on every platform, which is what a study that must be
/// reproducible from its seed needs.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform integer in 0..n (n > 0), by Lemire's multiply-shift (bias below 2^-32 for the sizes here).
    pub fn below(&mut self, n: usize) -> usize {
        (((self.next_u64() >> 32) * n as u64) >> 32) as usize
    }
}

/// Percentile interval of a sample (sorted in place), e.g. `level` = 0.95 for [2.5 %, 97.5 %].
/// Empty or all-NaN samples give NaN bounds.
pub fn percentile_interval(values: &mut [f64], level: f64) -> [f64; 2] {
    let mut n = values.len();
    values.sort_by(|a, b| a.total_cmp(b));
    // total_cmp sorts NaN (positive) last: drop them.
    while n > 0 && values[n - 1].is_nan() {
        n -= 1;
    }
    if n == 0 {
        return [f64::NAN, f64::NAN];
    }
    let q = |p: f64| {
        let pos = p * (n - 1) as f64;
        let (i, f) = (pos.floor() as usize, pos - pos.floor());
        if i + 1 < n {
            values[i] + f * (values[i + 1] - values[i])
        } else {
            values[n - 1]
        }
    };
    let tail = 0.5 * (1.0 - level);
    [q(tail), q(1.0 - tail)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_is_reproducible_and_uniform() {
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        let mut counts = [0usize; 10];
        for _ in 0..100_000 {
            let x = a.below(10);
            assert_eq!(x, b.below(10));
            counts[x] += 1;
        }
        // Each bin 10 000 +- 5 sigma (sigma = 95).
        assert!(counts.iter().all(|&c| (c as f64 - 10_000.0).abs() < 475.0), "{counts:?}");
    }

    #[test]
    fn percentiles_interpolate_and_skip_nan() {
        let mut v: Vec<f64> = (0..=100).map(|i| i as f64).rev().collect();
        v.push(f64::NAN);
        let [lo, hi] = percentile_interval(&mut v, 0.9);
        assert!((lo - 5.0).abs() < 1e-12 && (hi - 95.0).abs() < 1e-12, "{lo} {hi}");
        assert!(percentile_interval(&mut [f64::NAN], 0.9)[0].is_nan());
    }
}
