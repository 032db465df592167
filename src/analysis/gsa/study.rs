//! A global sensitivity study of the closed-loop lane change: factors (parameters and ranges),
//! method, speeds and cone distances, seed. Its design points are numbered; [`run_shard`] runs
//! a contiguous part of them and returns the raw outputs, [`merge`] combines parts into the
//! result. [`run`] is one shard of one merged, so a study split over a cluster's array jobs gives
//! the same numbers, bit for bit, as one run.
//!
//! Outputs per design point and (cone distance, speed) case: the three metrics of the paper
//! (eqs. 1-3) and the maximum driver torque, as in the sensitivity table (docs/MODEL.md §9-10).
//! A run that fails (an unstable parameter corner) gives NaN there; the estimators leave its row
//! (Sobol) or trajectory (Morris) out and the result counts the failures.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use crate::metrics::Metric;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::morris::{self, MorrisIndices, MorrisPlan};
use super::saltelli::{self, SobolDesign, SobolIndices};
use crate::analysis::evaluate::{evaluate_some, pairwise};
use crate::analysis::sensitivity::levels;
use crate::model::{Params, P, PARAMS, TABLE5};
use crate::sim::{Course, SimConfig};

/// Most bootstrap resamples of a study (each output keeps its resampled indices).
pub const MAX_BOOTSTRAP: usize = 100_000;

/// The outputs of every run, in this order (named in results by `Metric::name`).
pub const METRICS: [Metric; 4] = Metric::RESPONSES;

/// Format tag of a shard file.
pub const SHARD_FORMAT: &str = "steertune-gsa-shard";

/// One parameter varied over [low, high] (SI units), sampled uniformly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Factor {
    pub parameter: String,
    pub low: f64,
    pub high: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "name", rename_all = "lowercase")]
pub enum Method {
    /// r trajectories on a p-level grid, chosen from `candidates` for spread.
    Morris { trajectories: usize, levels: usize, candidates: usize },
    /// N base samples of the Saltelli design (N (k + 2) points).
    Sobol { samples: usize },
}

impl Method {
    pub fn name(&self) -> &'static str {
        match self {
            Method::Morris { .. } => "morris",
            Method::Sobol { .. } => "sobol",
        }
    }
}

/// Everything that determines a study's numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudySpec {
    /// The parameter set around which the factors vary (all parameters, by name).
    pub base: Vec<(String, f64)>,
    pub factors: Vec<Factor>,
    pub method: Method,
    pub speeds_kmh: Vec<f64>,
    pub cone_distances_m: Vec<f64>,
    pub cone_offset_m: f64,
    pub seed: u64,
    /// Bootstrap resamples for the intervals.
    pub bootstrap: usize,
    /// Coverage of the intervals (0.95: 2.5 % to 97.5 %).
    pub confidence: f64,
}

/// The Table 5 parameters over the Table 5 ranges (+-35 %, the tyre +-15 %), or all over
/// +-`range_pct` %, around `base`.
pub fn default_factors(base: &Params, params: &[P], range_pct: Option<f64>) -> Vec<Factor> {
    params
        .iter()
        .map(|&p| {
            let l = levels(p);
            let (lo, hi) = range_pct.map_or((l[0], l[l.len() - 1]), |r| (-r, r));
            let v = base[p];
            let (a, b) = (v * (1.0 + lo / 100.0), v * (1.0 + hi / 100.0));
            Factor { parameter: p.name().to_string(), low: a.min(b), high: a.max(b) }
        })
        .collect()
}

impl StudySpec {
    /// A study around `base` with defaults: Table 5 factors, b = 35 m, a = 3 m, 95 % intervals
    /// from 1000 resamples.
    pub fn new(base: &Params, method: Method, speeds_kmh: Vec<f64>, seed: u64) -> Self {
        StudySpec {
            base: PARAMS.iter().map(|d| (d.name.to_string(), base[d.id])).collect(),
            factors: default_factors(base, &TABLE5, None),
            method,
            speeds_kmh,
            cone_distances_m: vec![35.0],
            cone_offset_m: 3.0,
            seed,
            bootstrap: 1000,
            confidence: 0.95,
        }
    }

    pub fn base_params(&self) -> Result<Params, String> {
        let mut p = Params::nominal();
        for (name, v) in &self.base {
            let id = P::from_name(name).ok_or_else(|| format!("unknown base parameter '{name}'"))?;
            p[id] = *v;
        }
        Ok(p)
    }

    fn factor_ids(&self) -> Result<Vec<P>, String> {
        self.factors
            .iter()
            .map(|f| {
                let id = P::from_name(&f.parameter).ok_or_else(|| format!("unknown parameter '{}'", f.parameter))?;
                if !(f.low.is_finite() && f.high.is_finite() && f.low < f.high) {
                    return Err(format!("parameter '{}': range [{}, {}] must be finite with low < high", f.parameter, f.low, f.high));
                }
                let d = id.def();
                if f.low < d.min || f.high > d.max {
                    return Err(format!(
                        "parameter '{}': range [{}, {}] leaves its valid range [{}, {}]",
                        f.parameter, f.low, f.high, d.min, d.max
                    ));
                }
                Ok(id)
            })
            .collect()
    }

    /// Check everything a run needs; one sentence per problem.
    pub fn validate(&self) -> Result<(), String> {
        self.base_params()?.validate().map_err(|e| e.to_string())?;
        let ids = self.factor_ids()?;
        if ids.is_empty() {
            return Err("a sensitivity study needs at least one parameter".into());
        }
        for (i, a) in ids.iter().enumerate() {
            if ids[..i].contains(a) {
                return Err(format!("parameter '{}' is listed twice", a.name()));
            }
        }
        use crate::sim::closed_loop::{MAX_SPEED_KMH, MIN_SPEED_KMH};
        if self.speeds_kmh.is_empty() || self.speeds_kmh.iter().any(|v| !(v.is_finite() && (MIN_SPEED_KMH..=MAX_SPEED_KMH).contains(v))) {
            return Err(format!(
                "speeds {:?} km/h: give one or more in the range [{MIN_SPEED_KMH}, {MAX_SPEED_KMH}] km/h",
                self.speeds_kmh
            ));
        }
        if self.cone_distances_m.is_empty() || self.cone_distances_m.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(format!("cone distances {:?} m: give one or more positive values", self.cone_distances_m));
        }
        // The course as every run builds it: a bad cone offset would make each run fail and be left out.
        for &b in &self.cone_distances_m {
            Course::new(self.cone_offset_m, b).validate()?;
        }
        if !(10..=MAX_BOOTSTRAP).contains(&self.bootstrap) {
            return Err(format!("{} bootstrap resamples: use 10 to {MAX_BOOTSTRAP}", self.bootstrap));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(format!("confidence {} must be between 0 and 1", self.confidence));
        }
        self.design().map(|_| ())
    }

    pub fn design(&self) -> Result<Design, String> {
        let k = self.factors.len();
        match self.method {
            Method::Sobol { samples } => SobolDesign::new(k, samples, self.seed as u32 ^ (self.seed >> 32) as u32).map(Design::Sobol),
            Method::Morris { trajectories, levels, candidates } => {
                MorrisPlan::new(k, trajectories, levels, candidates, self.seed).map(Design::Morris)
            }
        }
    }

    /// (cone distance, speed) cases, cone distance major.
    pub fn cases(&self) -> Vec<(f64, f64)> {
        self.cone_distances_m.iter().flat_map(|&b| self.speeds_kmh.iter().map(move |&v| (b, v))).collect()
    }

    /// Closed-loop runs of the whole study.
    pub fn runs(&self) -> Result<usize, String> {
        Ok(self.design()?.len() * self.cases().len())
    }

    /// The parameter set at a unit-cube point.
    pub fn params_at(&self, base: &Params, ids: &[P], unit: &[f64]) -> Params {
        let mut p = *base;
        for ((f, &id), &u) in self.factors.iter().zip(ids).zip(unit) {
            p[id] = f.low + u * (f.high - f.low);
        }
        p
    }
}

/// A study's design points.
#[derive(Clone, Debug)]
pub enum Design {
    Sobol(SobolDesign),
    Morris(MorrisPlan),
}

impl Design {
    pub fn len(&self) -> usize {
        match self {
            Design::Sobol(d) => d.len(),
            Design::Morris(m) => m.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    fn point(&self, p: usize, out: &mut [f64]) {
        match self {
            Design::Sobol(d) => d.point(p, out),
            Design::Morris(m) => out.copy_from_slice(m.point(p)),
        }
    }
}

/// Raw outputs of design points start..end: `outputs[p - start][case * 4 + metric]`, None for a
/// failed run. What a cluster job writes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shard {
    pub format: String,
    pub version: u32,
    pub spec: StudySpec,
    /// K of N, counted from 1.
    pub shard: [usize; 2],
    pub start: usize,
    pub end: usize,
    pub outputs: Vec<Vec<Option<f64>>>,
    /// One sentence per failed run (the first few).
    pub failures: Vec<String>,
    pub failed_runs: usize,
    pub elapsed_s: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GsaError {
    #[error("the sensitivity study was cancelled")]
    Cancelled,
    #[error("{0}")]
    Invalid(String),
}

/// Design points of shard `k` (1-based) of `n`.
pub fn shard_range(points: usize, k: usize, n: usize) -> std::ops::Range<usize> {
    ((k - 1) * points / n)..(k * points / n)
}

/// Run shard `k` of `n` (1-based; `run_shard(spec, 1, 1, ..)` is the whole study).
/// `progress(done, total)` counts closed-loop runs and may be called from any worker thread.
pub fn run_shard(
    spec: &StudySpec,
    k: usize,
    n: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<Shard, GsaError> {
    let t0 = Instant::now();
    spec.validate().map_err(GsaError::Invalid)?;
    if n == 0 || k == 0 || k > n {
        return Err(GsaError::Invalid(format!("shard {k}/{n}: K must be between 1 and N")));
    }
    let design = spec.design().map_err(GsaError::Invalid)?;
    let range = shard_range(design.len(), k, n);
    let base = spec.base_params().map_err(GsaError::Invalid)?;
    let ids = spec.factor_ids().map_err(GsaError::Invalid)?;
    let cases = spec.cases();
    let nc = cases.len();
    let jobs: Vec<(usize, usize)> = range.clone().flat_map(|p| (0..nc).map(move |c| (p, c))).collect();
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    let sim = SimConfig::default();
    // Two runs per task, of one case (course and speed), simulated side by side (`evaluate_pair`).
    let results: Vec<Result<[f64; 4], String>> = pairwise(
        &jobs,
        |&(p, c)| (c, p),
        |pair| {
            if cancel.load(Ordering::Relaxed) {
                return vec![Err(String::new()); pair.len()];
            }
            let runs: Vec<(Params, Course, f64)> = pair
                .iter()
                .map(|&&(p, c)| {
                    let mut u = vec![0.0; ids.len()];
                    design.point(p, &mut u);
                    let (b, v) = cases[c];
                    (spec.params_at(&base, &ids, &u), Course::new(spec.cone_offset_m, b), v)
                })
                .collect();
            evaluate_some(&runs, &sim)
                .into_iter()
                .zip(pair)
                .map(|(r, &&(p, c))| {
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                    let (b, v) = cases[c];
                    r.map(|r| METRICS.map(|k| k.of(&r.metrics).unwrap_or(f64::NAN)))
                        .map_err(|e| format!("design point {p} at {v} km/h, b = {b} m: {e}"))
                })
                .collect()
        },
    );
    if cancel.load(Ordering::Relaxed) {
        return Err(GsaError::Cancelled);
    }
    let mut outputs = vec![Vec::with_capacity(nc * METRICS.len()); range.len()];
    let (mut failures, mut failed_runs) = (Vec::new(), 0);
    for (&(p, _), r) in jobs.iter().zip(results) {
        let row = &mut outputs[p - range.start];
        match r {
            Ok(m) => row.extend(m.iter().map(|v| v.is_finite().then_some(*v))),
            Err(e) => {
                failed_runs += 1;
                if failures.len() < 5 {
                    failures.push(e);
                }
                row.extend([None; 4]);
            }
        }
    }
    Ok(Shard {
        format: SHARD_FORMAT.into(),
        version: 1,
        spec: spec.clone(),
        shard: [k, n],
        start: range.start,
        end: range.end,
        outputs,
        failures,
        failed_runs,
        elapsed_s: t0.elapsed().as_secs_f64(),
    })
}

/// Indices of one output at one case.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CaseIndices {
    pub metric: &'static str,
    pub speed_kmh: f64,
    pub cone_distance_m: f64,
    pub indices: Indices,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Indices {
    Sobol(SobolIndices),
    Morris(MorrisIndices),
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StudyResult {
    pub spec: StudySpec,
    pub runs: usize,
    pub failed_runs: usize,
    pub failures: Vec<String>,
    /// Wall time of the runs (summed over shards when merged), s.
    pub elapsed_s: f64,
    pub results: Vec<CaseIndices>,
}

/// The whole study on this machine.
pub fn run(spec: &StudySpec, progress: &(dyn Fn(usize, usize) + Sync), cancel: &AtomicBool) -> Result<StudyResult, GsaError> {
    let shard = run_shard(spec, 1, 1, progress, cancel)?;
    merge(&[shard])
}

/// Combine the shards of one study (any order) into its result. Refuses shards of different
/// studies, duplicates and gaps, naming the shard.
/// The values a run's output can take: magnitudes no car reaches are damage, and a sensitivity,
/// range or peak torque is never negative.
fn output_range(m: Metric) -> (f64, f64) {
    const BIG: f64 = 1e6;
    match m {
        Metric::TorqueGradient => (-BIG, BIG),
        _ => (0.0, BIG),
    }
}

pub fn merge(shards: &[Shard]) -> Result<StudyResult, GsaError> {
    let bad = |s: String| Err(GsaError::Invalid(s));
    let Some(first) = shards.first() else { return bad("no shards to merge".into()) };
    let spec = &first.spec;
    let design = spec.design().map_err(GsaError::Invalid)?;
    let n = first.shard[1];
    let mut order: Vec<&Shard> = shards.iter().collect();
    order.sort_by_key(|s| s.shard[0]);
    for s in &order {
        if s.format != SHARD_FORMAT || s.version != 1 {
            return bad(format!("shard {}/{} is not a version 1 {SHARD_FORMAT} file", s.shard[0], s.shard[1]));
        }
        if s.spec != *spec {
            return bad(format!(
                "shard {}/{} belongs to a different study (its specification differs from shard {}/{})",
                s.shard[0], s.shard[1], first.shard[0], n
            ));
        }
        if s.shard[1] != n {
            return bad(format!(
                "shard {}/{} was split into {} parts, shard {}/{n} into {n}",
                s.shard[0], s.shard[1], s.shard[1], first.shard[0]
            ));
        }
        let want = shard_range(design.len(), s.shard[0], n);
        if s.start != want.start || s.end != want.end || s.outputs.len() != want.len() {
            return bad(format!(
                "shard {}/{n} holds points {}..{} ({} rows), expected {}..{}",
                s.shard[0],
                s.start,
                s.end,
                s.outputs.len(),
                want.start,
                want.end
            ));
        }
    }
    for (i, s) in order.iter().enumerate() {
        if s.shard[0] != i + 1 {
            let missing = (1..=n).find(|k| !order.iter().any(|s| s.shard[0] == *k)).unwrap_or(s.shard[0]);
            let what = if order.iter().filter(|t| t.shard[0] == s.shard[0]).count() > 1 {
                format!("shard {}/{n} is given twice", s.shard[0])
            } else {
                format!("shard {missing}/{n} is missing")
            };
            return bad(what);
        }
    }
    if order.len() != n {
        return bad(format!("shard {}/{n} is missing", order.len() + 1));
    }
    let cases = spec.cases();
    let width = cases.len() * METRICS.len();
    let rows: Vec<&Vec<Option<f64>>> = order.iter().flat_map(|s| s.outputs.iter()).collect();
    if let Some(p) = rows.iter().position(|r| r.len() != width) {
        return bad(format!("design point {p} has {} outputs, expected {width}", rows[p].len()));
    }
    // Each part's outputs are checked, not trusted: a value no run can give is refused, and a run
    // whose every output is missing counts as failed whatever the part's own count says.
    let mut failed_runs = 0;
    for (p, row) in rows.iter().enumerate() {
        for (c, run) in row.chunks(METRICS.len()).enumerate() {
            if run.iter().all(Option::is_none) {
                failed_runs += 1;
            }
            for (m, v) in run.iter().enumerate() {
                let Some(v) = *v else { continue };
                let (lo, hi) = output_range(METRICS[m]);
                if !(lo..=hi).contains(&v) {
                    return bad(format!(
                        "design point {p}, {} km/h, b = {} m: {} = {v} is outside what a run can give ({lo} to {hi}); the part was edited or damaged",
                        cases[c].1,
                        cases[c].0,
                        METRICS[m].name()
                    ));
                }
            }
        }
    }
    let columns: Vec<(usize, usize)> = (0..cases.len()).flat_map(|c| (0..METRICS.len()).map(move |m| (c, m))).collect();
    let k = spec.factors.len();
    let results: Vec<CaseIndices> = columns
        .par_iter()
        .enumerate()
        .map(|(col, &(c, m))| {
            let y: Vec<f64> = rows.iter().map(|r| r[col].unwrap_or(f64::NAN)).collect();
            // Each output gets its own bootstrap stream, derived from the seed.
            let seed = spec.seed ^ (0xA076_1D64_78BD_642F_u64.wrapping_mul(col as u64 + 1));
            let indices = match &design {
                Design::Sobol(_) => Indices::Sobol(saltelli::estimate(&y, k, spec.bootstrap, spec.confidence, seed)),
                Design::Morris(plan) => Indices::Morris(morris::estimate(plan, &y, spec.bootstrap, spec.confidence, seed)),
            };
            CaseIndices { metric: METRICS[m].name(), speed_kmh: cases[c].1, cone_distance_m: cases[c].0, indices }
        })
        .collect();
    Ok(StudyResult {
        spec: spec.clone(),
        runs: design.len() * cases.len(),
        failed_runs: failed_runs.max(order.iter().map(|s| s.failed_runs).sum()),
        failures: order.iter().flat_map(|s| s.failures.iter().cloned()).take(5).collect(),
        elapsed_s: order.iter().map(|s| s.elapsed_s).sum(),
        results,
    })
}

impl StudyResult {
    /// One row per (metric, case, parameter): the table `--out` writes.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        let sobol = matches!(self.spec.method, Method::Sobol { .. });
        s.push_str(if sobol {
            "metric,speed_kmh,cone_distance_m,parameter,first_order,first_order_lo,first_order_hi,total,total_lo,total_hi\n"
        } else {
            "metric,speed_kmh,cone_distance_m,parameter,mu_star,mu_star_lo,mu_star_hi,mu,sigma\n"
        });
        for r in &self.results {
            for (i, f) in self.spec.factors.iter().enumerate() {
                let pre = format!("{},{},{},{}", r.metric, r.speed_kmh, r.cone_distance_m, f.parameter);
                match &r.indices {
                    Indices::Sobol(x) => s.push_str(&format!(
                        "{pre},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}\n",
                        x.first_order[i], x.first_order_ci[i][0], x.first_order_ci[i][1], x.total[i], x.total_ci[i][0], x.total_ci[i][1]
                    )),
                    Indices::Morris(x) => s.push_str(&format!(
                        "{pre},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e}\n",
                        x.mu_star[i], x.mu_star_ci[i][0], x.mu_star_ci[i][1], x.mu[i], x.sigma[i]
                    )),
                }
            }
        }
        s
    }

    pub fn case(&self, metric: &str, speed_kmh: f64, cone_distance_m: f64) -> Option<&CaseIndices> {
        self.results.iter().find(|r| r.metric == metric && r.speed_kmh == speed_kmh && r.cone_distance_m == cone_distance_m)
    }
}
