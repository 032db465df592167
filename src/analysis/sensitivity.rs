//! Sensitivity analysis (paper section 4.2, eq. 24; MODEL.md §10): each Table 5 parameter changed
//! alone by each level from a base preset, closed-loop course at each speed and cone distance,
//! sensitivity = (metric_modified - metric_base) / metric_base.
//!
//! The sweep is embarrassingly parallel (rayon over every run), reports progress through a callback
//! that worker threads may call, and stops early when its cancel flag is set.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use serde::Serialize;

use super::evaluate::{evaluate_some, pairwise, CourseResult};
use crate::metrics::Metric;
use crate::model::{Params, P, TABLE5};
use crate::sim::{Course, SimConfig};

/// Levels of the paper in percent: +-35/20/10 for most parameters, +-15/10/5 for the tyre.
pub fn levels(p: P) -> &'static [f64] {
    match p {
        P::PacejkaB | P::PacejkaC | P::PacejkaD => &[-15.0, -10.0, -5.0, 5.0, 10.0, 15.0],
        _ => &[-35.0, -20.0, -10.0, 10.0, 20.0, 35.0],
    }
}

/// Table 6's subset: 10 and 50 km/h at -35/-10/+10/+35 % (tyre: -15/-5/+5/+15 %).
pub fn table6_levels(p: P) -> [f64; 4] {
    let l = levels(p);
    [l[0], l[2], l[3], l[5]]
}

#[derive(Clone, Debug, PartialEq)]
pub struct SweepConfig {
    pub speeds_kmh: Vec<f64>,
    pub cone_distances_m: Vec<f64>,
    pub cone_offset_m: f64,
    pub parameters: Vec<P>,
    pub sim: SimConfig,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            speeds_kmh: vec![10.0, 20.0, 30.0, 40.0, 50.0],
            cone_distances_m: vec![35.0, 55.0],
            cone_offset_m: 3.0,
            parameters: TABLE5.to_vec(),
            sim: SimConfig::default(),
        }
    }
}

/// One modified run: the relative changes of eq. 24 and the absolute metrics behind them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensitivityRow {
    pub parameter: &'static str,
    pub change_pct: f64,
    pub speed_kmh: f64,
    pub cone_distance_m: f64,
    pub steering_sensitivity: f64,
    pub torque_gradient: f64,
    pub lat_acc_range: f64,
    /// The modified run itself (for metric-vs-speed curves per level, Fig. 10).
    #[serde(skip)]
    pub result: CourseResult,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensitivityTable {
    #[serde(skip)]
    pub base: Params,
    pub nominal: Vec<CourseResult>,
    pub rows: Vec<SensitivityRow>,
    pub elapsed_s: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    #[error("the sensitivity sweep was cancelled")]
    Cancelled,
    #[error("sensitivity run failed: {0}")]
    Run(String),
}

/// Relative change, eq. 24.
pub fn relative(modified: f64, base: f64) -> f64 {
    (modified - base) / base
}

impl SensitivityRow {
    /// The relative change of `metric` (fraction; None: the sweep does not record it).
    pub fn change(&self, metric: Metric) -> Option<f64> {
        match metric {
            Metric::Sensitivity => Some(self.steering_sensitivity),
            Metric::TorqueGradient => Some(self.torque_gradient),
            Metric::Range => Some(self.lat_acc_range),
            _ => None,
        }
    }
}

impl SensitivityTable {
    pub fn nominal_at(&self, speed_kmh: f64, cone_distance_m: f64) -> Option<&CourseResult> {
        self.nominal.iter().find(|r| r.speed_kmh == speed_kmh && r.cone_distance_m == cone_distance_m)
    }

    pub fn row(&self, p: P, change_pct: f64, speed_kmh: f64, cone_distance_m: f64) -> Option<&SensitivityRow> {
        self.rows.iter().find(|r| {
            r.parameter == p.name() && r.change_pct == change_pct && r.speed_kmh == speed_kmh && r.cone_distance_m == cone_distance_m
        })
    }

    /// Table 8 as CSV (every row), relative changes in percent.
    pub fn to_csv(&self) -> String {
        let mut s =
            String::from("parameter,change_pct,speed_kmh,cone_distance_m,steering_sensitivity_pct,torque_gradient_pct,lat_acc_range_pct\n");
        for r in &self.rows {
            s.push_str(&format!(
                "{},{},{},{},{:.3},{:.3},{:.3}\n",
                r.parameter,
                r.change_pct,
                r.speed_kmh,
                r.cone_distance_m,
                100.0 * r.steering_sensitivity,
                100.0 * r.torque_gradient,
                100.0 * r.lat_acc_range
            ));
        }
        s
    }

    /// Table 6 layout (markdown): rows parameter x level, columns steering sensitivity and torque
    /// gradient at 10 and 50 km/h, in percent.
    pub fn table6_markdown(&self, cone_distance_m: f64) -> String {
        let mut s = format!("Sensitivity (%) for b = {cone_distance_m} m\n\n| parameter | change | SS 10 km/h | SS 50 km/h | TG 10 km/h | TG 50 km/h |\n|---|---|---|---|---|---|\n");
        let params: Vec<P> = TABLE5.iter().copied().filter(|p| self.rows.iter().any(|r| r.parameter == p.name())).collect();
        for p in params {
            for l in table6_levels(p) {
                let cell = |v: f64, f: fn(&SensitivityRow) -> f64| {
                    self.row(p, l, v, cone_distance_m).map_or("-".into(), |r| format!("{:+.1}", 100.0 * f(r)))
                };
                s.push_str(&format!(
                    "| {} | {:+}% | {} | {} | {} | {} |\n",
                    p.name(),
                    l,
                    cell(10.0, |r| r.steering_sensitivity),
                    cell(50.0, |r| r.steering_sensitivity),
                    cell(10.0, |r| r.torque_gradient),
                    cell(50.0, |r| r.torque_gradient)
                ));
            }
        }
        s
    }
}

/// Run the sweep. `progress(done, total)` may be called from any worker thread.
pub fn run_sweep(
    base: &Params,
    cfg: &SweepConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
    cancel: &AtomicBool,
) -> Result<SensitivityTable, SweepError> {
    let t0 = Instant::now();
    // Job list: nominal runs first (None), then every (parameter, level).
    let mut variants: Vec<Option<(P, f64)>> = vec![None];
    for &p in &cfg.parameters {
        for &l in levels(p) {
            variants.push(Some((p, l)));
        }
    }
    let mut jobs = Vec::new();
    for v in &variants {
        for &b in &cfg.cone_distances_m {
            for &s in &cfg.speeds_kmh {
                jobs.push((*v, b, s));
            }
        }
    }
    let total = jobs.len();
    let done = AtomicUsize::new(0);
    // Two runs per task, of one course and speed, simulated side by side (`evaluate_pair`).
    let results: Vec<Result<CourseResult, SweepError>> = pairwise(
        &jobs,
        |&(_, b, speed)| (b, speed),
        |pair| {
            if cancel.load(Ordering::Relaxed) {
                return vec![Err(SweepError::Cancelled); pair.len()];
            }
            let runs: Vec<(Params, Course, f64)> = pair
                .iter()
                .map(|&&(v, b, speed)| {
                    let mut p = *base;
                    if let Some((id, l)) = v {
                        p[id] *= 1.0 + l / 100.0;
                    }
                    (p, Course::new(cfg.cone_offset_m, b), speed)
                })
                .collect();
            evaluate_some(&runs, &cfg.sim)
                .into_iter()
                .zip(pair)
                .map(|(r, &&(v, b, speed))| {
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                    r.map_err(|e| {
                        let what = v.map_or("base".to_string(), |(id, l)| format!("{} {l:+}%", id.name()));
                        SweepError::Run(format!("{what} at {speed} km/h, b = {b} m: {e}"))
                    })
                })
                .collect()
        },
    );
    if cancel.load(Ordering::Relaxed) {
        return Err(SweepError::Cancelled);
    }
    let results: Vec<CourseResult> = results.into_iter().collect::<Result<_, _>>()?;
    let n_grid = cfg.cone_distances_m.len() * cfg.speeds_kmh.len();
    let nominal: Vec<CourseResult> = results[..n_grid].to_vec();
    let mut rows = Vec::with_capacity(total - n_grid);
    for (k, r) in results.into_iter().enumerate().skip(n_grid) {
        let (v, _, _) = jobs[k];
        let (id, l) = v.expect("modified job");
        let base_r = &nominal[k % n_grid];
        let (m, m0) = (&r.metrics, &base_r.metrics);
        rows.push(SensitivityRow {
            parameter: id.name(),
            change_pct: l,
            speed_kmh: r.speed_kmh,
            cone_distance_m: r.cone_distance_m,
            steering_sensitivity: relative(m.steering_sensitivity_g_per_100deg, m0.steering_sensitivity_g_per_100deg),
            torque_gradient: relative(m.torque_gradient_nm_per_g.unwrap_or(f64::NAN), m0.torque_gradient_nm_per_g.unwrap_or(f64::NAN)),
            lat_acc_range: relative(m.lat_acc_range_g, m0.lat_acc_range_g),
            result: r,
        });
    }
    Ok(SensitivityTable { base: *base, nominal, rows, elapsed_s: t0.elapsed().as_secs_f64() })
}
