//! Morris elementary effects (Morris 1991) with trajectories optimised for spread (Campolongo,
//! Cariboni and Saltelli 2007, "An effective screening design for sensitivity analysis of large
//! models", eq. 3).
//!
//! A trajectory starts at a point of the p-level grid {0, 1/(p-1), ..., 1} and moves each factor
//! once, in random order, by Delta = p / (2 (p - 1)) up or down; the elementary effect of factor i
//! is EE_i = (f(after) - f(before)) / (+-Delta), in output units per full range of the factor.
//! Many candidate trajectories are drawn and r of them kept, greedily maximising the sum of
//! squared Campolongo distances d_ml = sum over point pairs of their Euclidean distance, so the
//! kept ones cover the space instead of clustering. Reported per factor: mu* = mean |EE| (the
//! importance), mu = mean EE (sign, cancellation when mu* >> |mu|), sigma = standard deviation of
//! EE (non-linearity or interactions), and a percentile-bootstrap interval of mu* over the
//! trajectories.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{percentile_interval, SplitMix64};

/// The trajectories of a Morris study: `points` holds r (k + 1) points of k coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct MorrisPlan {
    pub factors: usize,
    pub trajectories: usize,
    /// Flattened points, trajectory major.
    pub points: Vec<f64>,
    /// For each trajectory, the factor moved at each of its k steps and the signed step.
    pub moves: Vec<Vec<(usize, f64)>>,
}

impl MorrisPlan {
    /// Draw `candidates` trajectories on a `levels`-level grid and keep the `trajectories` most
    /// spread. Deterministic in `seed`.
    pub fn new(factors: usize, trajectories: usize, levels: usize, candidates: usize, seed: u64) -> Result<Self, String> {
        let k = factors;
        if k == 0 {
            return Err("a Morris study needs at least one parameter".into());
        }
        if trajectories < 2 {
            return Err(format!("a Morris study needs at least 2 trajectories, not {trajectories}"));
        }
        if levels < 2 || !levels.is_multiple_of(2) {
            return Err(format!("the number of Morris levels must be even and at least 2, not {levels}"));
        }
        let m = candidates.max(trajectories);
        let delta = levels as f64 / (2.0 * (levels - 1) as f64);
        let mut rng = SplitMix64::new(seed);
        let cands: Vec<Candidate> = (0..m).map(|_| trajectory(k, levels, delta, &mut rng)).collect();
        let chosen = if m == trajectories { (0..m).collect() } else { most_spread(&cands, k, trajectories) };
        let mut points = Vec::with_capacity(trajectories * (k + 1) * k);
        let mut moves = Vec::with_capacity(trajectories);
        for c in chosen {
            points.extend_from_slice(&cands[c].0);
            moves.push(cands[c].1.clone());
        }
        Ok(MorrisPlan { factors: k, trajectories, points, moves })
    }

    /// Model evaluations per output: r (k + 1).
    pub fn len(&self) -> usize {
        self.trajectories * (self.factors + 1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn point(&self, p: usize) -> &[f64] {
        &self.points[p * self.factors..(p + 1) * self.factors]
    }

    /// Sum over pairs of kept trajectories of the squared Campolongo distance (what the
    /// selection maximises).
    pub fn spread(&self) -> f64 {
        let k = self.factors;
        let w = (k + 1) * k;
        let t = |m: usize| &self.points[m * w..(m + 1) * w];
        let mut s = 0.0;
        for a in 0..self.trajectories {
            for b in a + 1..self.trajectories {
                s += distance(t(a), t(b), k).powi(2);
            }
        }
        s
    }
}

/// A trajectory's k + 1 points (flattened) and its moves (factor, signed step).
type Candidate = (Vec<f64>, Vec<(usize, f64)>);

/// One random trajectory: its k + 1 points and its moves. Coordinates are computed from integer
/// grid levels, so every point lies exactly on the grid in [0, 1].
fn trajectory(k: usize, levels: usize, delta: f64, rng: &mut SplitMix64) -> (Vec<f64>, Vec<(usize, f64)>) {
    let jump = levels / 2;
    let at = |l: usize| l as f64 / (levels - 1) as f64;
    // Start levels below the top jump so that +Delta stays in the grid; a downward move starts
    // one jump higher.
    let mut lv: Vec<usize> = (0..k).map(|_| rng.below(jump)).collect();
    let mut order: Vec<usize> = (0..k).collect();
    for i in (1..k).rev() {
        order.swap(i, rng.below(i + 1));
    }
    let mut moves = Vec::with_capacity(k);
    for &i in &order {
        let up = rng.next_u64() & 1 == 0;
        if !up {
            lv[i] += jump;
        }
        moves.push((i, if up { delta } else { -delta }));
    }
    let mut pts = Vec::with_capacity((k + 1) * k);
    pts.extend(lv.iter().map(|&l| at(l)));
    for &(i, d) in &moves {
        lv[i] = if d > 0.0 { lv[i] + jump } else { lv[i] - jump };
        pts.extend(lv.iter().map(|&l| at(l)));
    }
    (pts, moves)
}

/// Campolongo et al. 2007 eq. 3: sum over all point pairs of two trajectories of their distance.
fn distance(a: &[f64], b: &[f64], k: usize) -> f64 {
    let mut d = 0.0;
    for p in a.chunks_exact(k) {
        for q in b.chunks_exact(k) {
            d += p.iter().zip(q).map(|(u, v)| (u - v) * (u - v)).sum::<f64>().sqrt();
        }
    }
    d
}

/// Greedy choice of `r` candidates: the farthest pair first, then each time the candidate whose
/// squared distances to those already kept sum highest.
fn most_spread(cands: &[Candidate], k: usize, r: usize) -> Vec<usize> {
    let m = cands.len();
    let d2: Vec<Vec<f64>> = (0..m)
        .into_par_iter()
        .map(|a| (0..m).map(|b| if a == b { 0.0 } else { distance(&cands[a].0, &cands[b].0, k).powi(2) }).collect())
        .collect();
    let (mut best, mut pair) = (-1.0, (0, 1));
    for (a, row) in d2.iter().enumerate() {
        for (b, &d) in row.iter().enumerate().skip(a + 1) {
            if d > best {
                best = d;
                pair = (a, b);
            }
        }
    }
    let mut chosen = vec![pair.0, pair.1];
    let mut score: Vec<f64> = (0..m).map(|c| d2[c][pair.0] + d2[c][pair.1]).collect();
    while chosen.len() < r {
        let next =
            (0..m).filter(|c| !chosen.contains(c)).max_by(|&a, &b| score[a].total_cmp(&score[b]).then(b.cmp(&a))).expect("candidates left");
        chosen.push(next);
        for (c, s) in score.iter_mut().enumerate() {
            *s += d2[c][next];
        }
    }
    chosen
}

/// Morris statistics of one output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MorrisIndices {
    pub mu_star: Vec<f64>,
    pub mu: Vec<f64>,
    pub sigma: Vec<f64>,
    pub mu_star_ci: Vec<[f64; 2]>,
    /// Trajectories used: a trajectory with a failed evaluation is left out whole.
    pub trajectories_used: usize,
}

/// Statistics from the outputs `y` of one scalar output at every plan point.
pub fn estimate(plan: &MorrisPlan, y: &[f64], bootstrap: usize, level: f64, seed: u64) -> MorrisIndices {
    let k = plan.factors;
    // ee[t][i]: the elementary effect of factor i on trajectory t.
    let ee: Vec<Vec<f64>> = (0..plan.trajectories)
        .filter_map(|t| {
            let ys = &y[t * (k + 1)..(t + 1) * (k + 1)];
            if !ys.iter().all(|v| v.is_finite()) {
                return None;
            }
            let mut e = vec![0.0; k];
            for (s, &(i, d)) in plan.moves[t].iter().enumerate() {
                e[i] = (ys[s + 1] - ys[s]) / d;
            }
            Some(e)
        })
        .collect();
    let n = ee.len();
    let col = |i: usize| ee.iter().map(move |e| e[i]);
    let mean = |v: &mut dyn Iterator<Item = f64>| v.sum::<f64>() / n as f64;
    let mu: Vec<f64> = (0..k).map(|i| mean(&mut col(i))).collect();
    let mu_star: Vec<f64> = (0..k).map(|i| mean(&mut col(i).map(f64::abs))).collect();
    let sigma: Vec<f64> = (0..k).map(|i| (col(i).map(|e| (e - mu[i]).powi(2)).sum::<f64>() / (n as f64 - 1.0)).sqrt()).collect();
    let mut rng = SplitMix64::new(seed);
    let mut boot = vec![Vec::with_capacity(bootstrap); k];
    if n > 0 {
        let mut draw = vec![0usize; n];
        for _ in 0..bootstrap {
            for d in draw.iter_mut() {
                *d = rng.below(n);
            }
            for (i, b) in boot.iter_mut().enumerate() {
                b.push(draw.iter().map(|&t| ee[t][i].abs()).sum::<f64>() / n as f64);
            }
        }
    }
    MorrisIndices { mu_star, mu, sigma, mu_star_ci: boot.iter_mut().map(|v| percentile_interval(v, level)).collect(), trajectories_used: n }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectories_move_one_factor_at_a_time_on_the_grid() {
        let plan = MorrisPlan::new(5, 10, 4, 40, 11).unwrap();
        assert_eq!(plan.len(), 60);
        for t in 0..10 {
            let mut moved = [false; 5];
            for s in 0..5 {
                let (a, b) = (plan.point(t * 6 + s), plan.point(t * 6 + s + 1));
                let diff: Vec<usize> = (0..5).filter(|&z| a[z] != b[z]).collect();
                assert_eq!(diff.len(), 1);
                let i = diff[0];
                assert!(!moved[i], "factor {i} moved twice");
                moved[i] = true;
                assert!((b[i] - a[i] - plan.moves[t][s].1).abs() < 1e-15 && ((b[i] - a[i]).abs() - 2.0 / 3.0).abs() < 1e-15);
                assert!(b.iter().all(|v| (0.0..=1.0).contains(v)));
            }
        }
    }

    #[test]
    fn optimised_trajectories_spread_more_than_random_ones() {
        let opt = MorrisPlan::new(6, 8, 4, 80, 5).unwrap();
        let random = MorrisPlan::new(6, 8, 4, 8, 5).unwrap();
        assert!(opt.spread() > 1.1 * random.spread(), "{} vs {}", opt.spread(), random.spread());
    }
}
