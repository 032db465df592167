//! The road under the car, estimated from the recording itself (MODEL.md §12.2): its bank (the
//! `road_bank` effect's input) and its grade, each a smooth function of the distance driven with
//! a 95 % interval.
//!
//! - Bank: the accelerometer reads the tyres' forces, ay = v r + dvy/dt - g sin(bank), while the
//!   gyro sees the turn, so (v r - ay)/g is the bank's sine plus dvy/dt/g. What the base model
//!   leaves of that combination, (v r_res - ay_res)/g, is fitted as a piecewise-linear function of
//!   the distance with knots every [`KNOT_SPACING_M`] (tens of metres: longer than the car travels
//!   in a period of its own yaw or roll mode, so the bank cannot absorb the car's dynamics), with a
//!   small penalty on its curvature ([`SMOOTHING`]), each sample weighed by how steady the car is
//!   ([`STEADY_YAW_ACC`]: in a curve's entry the car's own yaw dynamics speak through the same
//!   combination); the car replayed on that bank leaves a new
//!   residual, whose fit is added, [`ITERATIONS`] times (dvy/dt is the model's own then).
//! - Grade: where a longitudinal accelerometer is logged, it reads dv/dt + g sin(grade), so the
//!   slow part of (ax - dv/dt)/g is the grade's sine, fitted the same way.
//!
//! The constant part of the bank on straights is the accelerometer's zero point (a road's
//! drainage crossfall reads as one), which the fit's zero points hold: the bank is what the road
//! adds to it.

use rayon::prelude::*;
use serde::Serialize;

use super::fit::{simulate, FitData, FitError, FitRun};
use crate::model::{Params, SteeringMode, G, P};
use crate::sim::integrator::DEFAULT_DT;

/// Distance between the knots of a profile, m.
pub const KNOT_SPACING_M: f64 = 32.0;
/// Curvature penalty of a profile, relative to its data's weight per knot.
pub const SMOOTHING: f64 = 0.1;
/// Yaw acceleration that makes a sample transient for the bank estimate, rad/s^2: a sample's
/// weight is exp(-(r'/this)^2), so a curve's entry and exit (0.05-0.1 rad/s^2) count little.
pub const STEADY_YAW_ACC: f64 = 0.03;
/// Fixed-point passes of the bank estimate (replay on the bank so far, fit what it leaves).
pub const ITERATIONS: usize = 3;

/// A smooth function of the distance driven, with its pointwise 95 % interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Profile {
    /// Knots, m from the recording's start.
    pub distance_m: Vec<f64>,
    /// Values at the knots, rad.
    pub value_rad: Vec<f64>,
    /// Their 95 % half-widths, rad.
    pub ci95_rad: Vec<f64>,
}

impl Profile {
    /// The value at distance `s` (linear between knots, held beyond them).
    pub fn at(&self, s: f64) -> f64 {
        let k = &self.distance_m;
        match k.iter().position(|&x| x > s) {
            Some(0) => self.value_rad[0],
            Some(j) => {
                let w = (s - k[j - 1]) / (k[j] - k[j - 1]);
                self.value_rad[j - 1] + w * (self.value_rad[j] - self.value_rad[j - 1])
            }
            None => *self.value_rad.last().unwrap_or(&0.0),
        }
    }
}

/// The road of one recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Road {
    pub source: String,
    pub bank: Profile,
    /// None without a longitudinal accelerometer.
    pub grade: Option<Profile>,
}

/// Distance driven at each of `t` (the recorded samples), m, from the speed on the replay grid.
fn distance(run: &FitRun) -> Vec<f64> {
    let v = run.speed_at_samples();
    let t = &run.input.t_recorded;
    let mut s = vec![0.0; t.len()];
    for i in 1..t.len() {
        s[i] = s[i - 1] + 0.5 * (v[i] + v[i - 1]).abs() * (t[i] - t[i - 1]);
    }
    s
}

/// Fits `y` (per sample, at distances `s`) as a piecewise-linear function of the distance with
/// knots every [`KNOT_SPACING_M`], its curvature penalised; `sigma` is the noise of one sample and
/// `kappa` the residual's long-run variance factor (the samples are not independent).
pub fn fit_profile(s: &[f64], y: &[f64], sigma: f64, kappa: f64) -> Profile {
    fit_profile_weighted(s, y, &[], sigma, kappa)
}

/// [`fit_profile`] with a weight per sample (empty: all 1).
pub fn fit_profile_weighted(s: &[f64], y: &[f64], weight: &[f64], sigma: f64, kappa: f64) -> Profile {
    let end = s.last().copied().unwrap_or(0.0);
    let m = ((end / KNOT_SPACING_M).ceil() as usize + 1).max(2);
    let h = (end / (m - 1) as f64).max(1e-9);
    let knots: Vec<f64> = (0..m).map(|j| j as f64 * h).collect();
    // Normal equations of the hat-function basis: tridiagonal, plus the second-difference
    // penalty: five diagonals. Stored as bands a[j][d] = A[j][j+d], d = 0..2.
    let mut a = vec![[0.0f64; 3]; m];
    let mut b = vec![0.0; m];
    let mut total_weight = 0.0;
    for (i, (&si, &yi)) in s.iter().zip(y).enumerate() {
        let c = weight.get(i).copied().unwrap_or(1.0);
        if !yi.is_finite() || c.is_nan() || c <= 0.0 {
            continue;
        }
        total_weight += c;
        let j = ((si / h).floor() as usize).min(m - 2);
        let w = (si / h - j as f64).clamp(0.0, 1.0);
        let (p, q) = (1.0 - w, w);
        a[j][0] += c * p * p;
        a[j][1] += c * p * q;
        a[j + 1][0] += c * q * q;
        b[j] += c * p * yi;
        b[j + 1] += c * q * yi;
    }
    let per_knot = total_weight / m as f64;
    let lam = SMOOTHING * per_knot;
    for j in 1..m - 1 {
        // (b[j-1] - 2 b[j] + b[j+1])^2: outer product of (1, -2, 1) at j-1, j, j+1.
        let c = [(j - 1, 1.0), (j, -2.0), (j + 1, 1.0)];
        for &(r, cr) in &c {
            for &(q, cq) in &c {
                if q >= r {
                    a[r][q - r] += lam * cr * cq;
                }
            }
        }
    }
    // A knot no sample reaches keeps its neighbours' value through the penalty; a tiny ridge
    // keeps the matrix positive definite at the ends.
    for row in a.iter_mut() {
        row[0] += 1e-9 * per_knot.max(1.0);
    }
    let l = cholesky_band(&a);
    let value = solve_band(&l, &b);
    // Variance of each knot's value: sigma^2 kappa (A^-1)_jj (the penalty's shrinkage ignored in
    // the sandwich: a slight overstatement of the interval).
    let var0 = sigma * sigma * kappa.max(1.0);
    let ci = (0..m)
        .map(|j| {
            let mut e = vec![0.0; m];
            e[j] = 1.0;
            let x = solve_band(&l, &e);
            1.96 * (var0 * x[j].max(0.0)).sqrt()
        })
        .collect();
    Profile { distance_m: knots, value_rad: value, ci95_rad: ci }
}

/// Cholesky factor of a symmetric positive definite matrix of bandwidth 2 (stored as its upper
/// bands): the lower factor's bands l[j][d] = L[j][j-d].
fn cholesky_band(a: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let m = a.len();
    let mut l = vec![[0.0f64; 3]; m];
    for j in 0..m {
        // L[j][j-2], L[j][j-1], L[j][j].
        let l2 = if j >= 2 { a[j - 2][2] / l[j - 2][0] } else { 0.0 };
        let l1 = if j >= 1 {
            let prev = if j >= 2 { l[j - 1][1] * l2 } else { 0.0 };
            (a[j - 1][1] - prev) / l[j - 1][0]
        } else {
            0.0
        };
        let d = (a[j][0] - l1 * l1 - l2 * l2).max(1e-300).sqrt();
        l[j] = [d, l1, l2];
    }
    l
}

/// Solves L L' x = b with the banded factor of [`cholesky_band`].
fn solve_band(l: &[[f64; 3]], b: &[f64]) -> Vec<f64> {
    let m = l.len();
    let mut z = vec![0.0; m];
    for j in 0..m {
        let mut v = b[j];
        if j >= 1 {
            v -= l[j][1] * z[j - 1];
        }
        if j >= 2 {
            v -= l[j][2] * z[j - 2];
        }
        z[j] = v / l[j][0];
    }
    let mut x = vec![0.0; m];
    for j in (0..m).rev() {
        let mut v = z[j];
        if j + 1 < m {
            v -= l[j + 1][1] * x[j + 1];
        }
        if j + 2 < m {
            v -= l[j + 2][2] * x[j + 2];
        }
        x[j] = v / l[j][0];
    }
    x
}

/// The roads of `data`'s runs at the parameters `params` (their zero points and sensor terms
/// included): None for a run without both an accelerometer and a gyro.
pub fn estimate(data: &FitData, params: &Params) -> Result<Vec<Option<Road>>, FitError> {
    let usable: Vec<bool> = data.runs.iter().map(|r| r.lat_acc.is_some() && r.yaw_rate.is_some()).collect();
    if !usable.iter().any(|&u| u) {
        return Ok(vec![None; data.runs.len()]);
    }
    let dist: Vec<Vec<f64>> = data.runs.iter().map(distance).collect();
    let mut bank: Vec<Option<Profile>> = vec![None; data.runs.len()];
    let with = params.with(P::RoadBank, 1.0);
    let sigma = (data.noise.yaw_rate_radps * 20.0).hypot(data.noise.lat_acc_mps2) / G;
    for _ in 0..ITERATIONS {
        let current = with_bank(data, &bank_roads(data, &bank));
        let sim = simulate(&current, &with, SteeringMode::Compliant, DEFAULT_DT)?;
        let updates: Vec<Option<Profile>> = (0..data.runs.len())
            .into_par_iter()
            .map(|k| {
                if !usable[k] {
                    return None;
                }
                let run = &data.runs[k];
                let (ay, r) = (run.lat_acc.as_ref()?, run.yaw_rate.as_ref()?);
                let v = run.speed_at_samples();
                let y: Vec<f64> = (0..run.len()).map(|i| (v[i] * (r[i] - sim.yaw_rate[k][i]) - (ay[i] - sim.lat_acc[k][i])) / G).collect();
                // Where the car's yaw changes, its own dynamics speak through the same combination
                // (dvy/dt): the bank is read where the car is steady, and the smoother carries it
                // across the transitions.
                let h = (run.input.t_recorded[run.len() - 1] - run.input.t_recorded[0]) / (run.len() - 1).max(1) as f64;
                let yaw_acc = crate::sim::replay::central_difference(&sim.yaw_rate[k], h);
                let w: Vec<f64> = yaw_acc.iter().map(|a| (-(a / STEADY_YAW_ACC).powi(2)).exp()).collect();
                Some(fit_profile_weighted(&dist[k], &y, &w, sigma, 1.0))
            })
            .collect();
        for (b, u) in bank.iter_mut().zip(updates) {
            *b = match (b.take(), u) {
                (Some(old), Some(du)) => Some(Profile {
                    value_rad: old.value_rad.iter().zip(&du.value_rad).map(|(a, d)| a + d).collect(),
                    ci95_rad: du.ci95_rad,
                    ..old
                }),
                (None, u) => u,
                (old, None) => old,
            };
        }
    }
    Ok(data
        .runs
        .iter()
        .zip(bank)
        .zip(&dist)
        .map(|((run, b), s)| {
            let bank = b?;
            Some(Road { source: run.source.clone(), bank, grade: grade(run, s, data) })
        })
        .collect())
}

fn bank_roads(data: &FitData, bank: &[Option<Profile>]) -> Vec<Option<Road>> {
    data.runs.iter().zip(bank).map(|(r, b)| b.clone().map(|bank| Road { source: r.source.clone(), bank, grade: None })).collect()
}

/// The grade where a longitudinal accelerometer is logged: (ax - dv/dt)/g by distance.
fn grade(run: &FitRun, s: &[f64], data: &FitData) -> Option<Profile> {
    if !run.input.ax_measured {
        return None;
    }
    let fs = 1.0 / crate::signal::median_step(&run.input.t).unwrap_or(0.01);
    let dvdt = crate::model::effects::long_load_transfer::longitudinal_accel(&run.input.vx, fs).ok()?;
    let y_grid: Vec<f64> = run.input.ax.iter().zip(&dvdt).map(|(a, d)| (a - d) / G).collect();
    let y = if run.input.resampled { crate::signal::interp_linear_many(&run.input.t, &y_grid, &run.input.t_recorded) } else { y_grid };
    let _ = data;
    Some(fit_profile(s, &y, 0.01, 1.0))
}

/// `data` with each run's bank profile as the replay's input (on its grid); runs without one
/// drive on a level road.
pub fn with_bank(data: &FitData, roads: &[Option<Road>]) -> FitData {
    let mut out = data.clone();
    for (run, road) in out.runs.iter_mut().zip(roads) {
        run.input.bank = match road {
            Some(r) => {
                let v = &run.input.vx;
                let t = &run.input.t;
                let mut s = 0.0;
                let mut bank = Vec::with_capacity(t.len());
                for i in 0..t.len() {
                    if i > 0 {
                        s += 0.5 * (v[i] + v[i - 1]).abs() * (t[i] - t[i - 1]);
                    }
                    bank.push(r.bank.at(s));
                }
                bank
            }
            None => Vec::new(),
        };
    }
    out
}

/// Degrees of freedom the roads' bank profiles take from the data (one per knot).
pub fn degrees_of_freedom(roads: &[Option<Road>]) -> usize {
    roads.iter().flatten().map(|r| r.bank.distance_m.len()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_profile_follows_a_slow_function_of_distance_and_not_the_noise() {
        // 2 km sampled every 0.25 m: a bank rising to 3 deg over 300 m and back, plus white noise
        // of 0.02 rad per sample.
        let n = 8000;
        let s: Vec<f64> = (0..n).map(|i| i as f64 * 0.25).collect();
        let truth = |x: f64| 3f64.to_radians() * (-(((x - 1000.0) / 300.0).powi(2))).exp();
        let mut rng = crate::stats::Rng::new(5);
        let y: Vec<f64> = s.iter().map(|&x| truth(x) + 0.02 * rng.normal()).collect();
        let p = fit_profile(&s, &y, 0.02, 1.0);
        for x in [200.0, 700.0, 1000.0, 1300.0, 1800.0] {
            assert!((p.at(x) - truth(x)).abs() < 0.15f64.to_radians(), "{x} m: {} against {}", p.at(x), truth(x));
        }
        // The interval: 0.02 rad over the ~160 samples of a knot's reach, about 0.003 rad.
        let mid = p.ci95_rad[p.ci95_rad.len() / 2];
        assert!((0.001..0.01).contains(&mid), "{mid}");
    }

    #[test]
    fn the_banded_solver_solves() {
        // A = tridiagonal + second-difference penalty, against a dense solve.
        let m = 7;
        let mut a = vec![[0.0f64; 3]; m];
        for (j, row) in a.iter_mut().enumerate() {
            row[0] = 4.0 + j as f64;
            if j + 1 < m {
                row[1] = -1.0;
            }
            if j + 2 < m {
                row[2] = 0.5;
            }
        }
        let b: Vec<f64> = (0..m).map(|j| (j as f64).sin()).collect();
        let x = solve_band(&cholesky_band(&a), &b);
        let dense = nalgebra::DMatrix::from_fn(m, m, |i, j| {
            let (r, c) = (i.min(j), i.max(j));
            if c - r <= 2 {
                a[r][c - r]
            } else {
                0.0
            }
        });
        let xd = dense.lu().solve(&nalgebra::DVector::from_vec(b)).unwrap();
        for j in 0..m {
            assert!((x[j] - xd[j]).abs() < 1e-12, "{j}");
        }
    }
}
