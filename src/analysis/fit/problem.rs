//! The fit problem: free parameters in scaled form, the weighted residual over runs and channels,
//! its Jacobian by finite differences, and the RMS errors engineers read.

use rayon::prelude::*;
use serde::Serialize;

use super::bounds::{is_log_scale, search_range};
use super::{FitData, FitError, FitRun, NoiseLevels, FD_STEP};
use crate::metrics::METRIC_FILTER_HZ;
use crate::model::{EffectDef, Group, Model, Params, SteeringMode, G, P};
use crate::sim::replay::replay_with_step;

/// Which signals enter the cost (each only where a run recorded it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Signals {
    pub lat_acc: bool,
    pub torque: bool,
    pub yaw_rate: bool,
}

impl Signals {
    pub const ALL: Signals = Signals { lat_acc: true, torque: true, yaw_rate: true };
    /// Step A of the two-step mode: the lateral response.
    pub const LATERAL: Signals = Signals { lat_acc: true, torque: false, yaw_rate: true };
    /// Step B: the steering.
    pub const STEERING: Signals = Signals { lat_acc: false, torque: true, yaw_rate: false };

    pub(crate) fn without_yaw_rate(self, drop: bool) -> Self {
        Signals { yaw_rate: self.yaw_rate && !drop, ..self }
    }
}

/// A measured channel of the cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Channel {
    LatAcc,
    Torque,
    YawRate,
}

impl Channel {
    pub(crate) fn recorded(self, run: &FitRun) -> Option<&[f64]> {
        match self {
            Channel::LatAcc => run.lat_acc.as_deref(),
            Channel::Torque => run.torque.as_deref(),
            Channel::YawRate => run.yaw_rate.as_deref(),
        }
    }
    pub(crate) fn noise(self, n: &NoiseLevels) -> f64 {
        match self {
            Channel::LatAcc => n.lat_acc_mps2,
            Channel::Torque => n.torque_nm,
            Channel::YawRate => n.yaw_rate_radps,
        }
    }
}

/// The channels of one run that enter the cost, in the residual's layout order.
pub(crate) fn channels(signals: Signals, run: &FitRun) -> Vec<Channel> {
    let mut c = Vec::with_capacity(3);
    if signals.lat_acc && run.lat_acc.is_some() {
        c.push(Channel::LatAcc);
    }
    if signals.torque && run.torque.is_some() {
        c.push(Channel::Torque);
    }
    if signals.yaw_rate && run.yaw_rate.is_some() {
        c.push(Channel::YawRate);
    }
    c
}

/// RMS of the residual (recorded - simulated) in the units engineers read: g and Nm.
///
/// `lat_acc_g` and `torque_nm` are taken after the 2 Hz zero-phase filter of MODEL.md §8, applied to
/// the residual of each run (the same as filtering both signals, the filter being linear), as the
/// paper's RMS errors were (0.052 g and 0.973 Nm on filtered signals): this is the error a plot of
/// recorded against simulated shows, and what an effect can explain. The raw values include the
/// sensors' white noise, which no model explains, and are reported beside them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Rms {
    /// None when no run has a lateral-acceleration channel.
    pub lat_acc_g: Option<f64>,
    /// None when no run has a torque channel.
    pub torque_nm: Option<f64>,
    /// None when no run has a yaw-rate channel.
    pub yaw_rate_dps: Option<f64>,
    pub raw_lat_acc_g: Option<f64>,
    pub raw_torque_nm: Option<f64>,
    pub raw_yaw_rate_dps: Option<f64>,
}

impl Rms {
    pub const NONE: Rms =
        Rms { lat_acc_g: None, torque_nm: None, yaw_rate_dps: None, raw_lat_acc_g: None, raw_torque_nm: None, raw_yaw_rate_dps: None };

    /// "0.0123 g, 0.456 Nm, 0.789 deg/s": the filtered errors of the compared signals only.
    pub fn short(&self) -> String {
        let mut s: Vec<String> = Vec::new();
        if let Some(a) = self.lat_acc_g {
            s.push(format!("{a:.4} g"));
        }
        if let Some(t) = self.torque_nm {
            s.push(format!("{t:.3} Nm"));
        }
        if let Some(y) = self.yaw_rate_dps {
            s.push(format!("{y:.3} deg/s"));
        }
        s.join(", ")
    }
}

/// Accumulates squared residuals, raw and filtered, over runs.
#[derive(Default)]
pub(crate) struct RmsAcc {
    /// Raw and filtered sums of squares and the sample count per channel (ay, Td, r).
    sums: [[f64; 2]; 3],
    counts: [usize; 3],
}

impl RmsAcc {
    pub(crate) fn sums(x: &[f64], fs: f64) -> [f64; 2] {
        let raw = x.iter().map(|v| v * v).sum();
        // Filtered as the metrics are (MODEL.md §8.3); runs too short for the filter count raw.
        let filt = crate::signal::lowpass_zero_phase(x, fs, METRIC_FILTER_HZ).map(|f| f.iter().map(|v| v * v).sum()).unwrap_or(raw);
        [raw, filt]
    }
    pub(crate) fn add(&mut self, ch: Channel, x: &[f64], fs: f64) {
        let s = Self::sums(x, fs);
        let i = ch as usize;
        self.sums[i][0] += s[0];
        self.sums[i][1] += s[1];
        self.counts[i] += x.len();
    }
    pub(crate) fn finish(&self) -> Rms {
        let get = |i: usize, k: usize, unit: f64| (self.counts[i] > 0).then(|| (self.sums[i][k] / self.counts[i] as f64).sqrt() / unit);
        let deg = std::f64::consts::PI / 180.0;
        Rms {
            lat_acc_g: get(0, 1, G),
            torque_nm: get(1, 1, 1.0),
            yaw_rate_dps: get(2, 1, deg),
            raw_lat_acc_g: get(0, 0, G),
            raw_torque_nm: get(1, 0, 1.0),
            raw_yaw_rate_dps: get(2, 0, deg),
        }
    }
}

/// A free parameter's scaling: p = reference + scale z (linear) or p = reference exp(z) (log scale,
/// `bounds::is_log_scale`), z in [lo, hi].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Scaled {
    pub(crate) p: P,
    pub(crate) reference: f64,
    pub(crate) scale: f64,
    pub(crate) lo: f64,
    pub(crate) hi: f64,
    pub(crate) log: bool,
}

impl Scaled {
    /// Base parameters search their physical range (or the user's, `user`); effect parameters
    /// [0, 10 typical] (+-10 typical for signed ones); calibration terms their declared range.
    pub(crate) fn new(p: P, start: f64, user: &[(P, f64, f64)]) -> Self {
        let d = p.def();
        let (mut lo, mut hi, scale);
        let owner = EffectDef::owning(p).filter(|_| d.group == Group::Effect);
        match owner {
            Some(e) => {
                let typ = e.typical_of(p).max(1e-9);
                scale = typ;
                if let Some(range) = d.search {
                    // The effect declares where its parameter is physical.
                    (lo, hi) = range;
                } else if e.is_calibration() {
                    (lo, hi) = (d.min, d.max);
                } else {
                    lo = if d.min < 0.0 { -10.0 * typ } else { 0.0 };
                    hi = 10.0 * typ;
                }
                if let Some(m) = d.fit_min {
                    lo = m;
                }
                if let Some(&(_, a, b)) = user.iter().find(|(q, ..)| *q == p) {
                    (lo, hi) = (a, b);
                }
            }
            None => {
                scale = if start != 0.0 { start.abs() } else { d.nominal.abs().max(1e-6) };
                (lo, hi) = search_range(p, user);
            }
        }
        lo = lo.max(d.min);
        hi = hi.min(d.max);
        // An effect started beyond its usual box (a user's large value) widens the box; a start
        // below the lower bound is clamped (a relaxation length of 0 means "off": start at the floor).
        if start > hi && owner.is_some() {
            hi = (2.0 * start).min(d.max).max(start);
        }
        let reference = start.clamp(lo, hi);
        if owner.is_none() && is_log_scale(p) && lo > 0.0 {
            return Scaled { p, reference, scale: 1.0, lo: (lo / reference).ln(), hi: (hi / reference).ln(), log: true };
        }
        Scaled { p, reference, scale, lo: (lo - reference) / scale, hi: (hi - reference) / scale, log: false }
    }

    pub(crate) fn value(&self, z: f64) -> f64 {
        if self.log {
            self.reference * z.exp()
        } else {
            self.reference + self.scale * z
        }
    }

    /// Standard deviation in SI units from that of z (the delta method on the log scale).
    pub(crate) fn sd(&self, z: f64, sd_z: f64) -> f64 {
        if self.log {
            self.value(z) * sd_z
        } else {
            self.scale * sd_z
        }
    }

    /// 95 % interval from the standard deviation of z: p exp(+-1.96 sd_z) on the log scale, never
    /// below zero; a linear one is cut at the admissible range (an effect's "off" side).
    pub(crate) fn ci95(&self, z: f64, sd_z: f64) -> [f64; 2] {
        let w = 1.96 * sd_z;
        if self.log {
            [self.value(z - w), self.value(z + w)]
        } else {
            let d = self.p.def();
            [self.value(z - w).max(d.min), self.value(z + w).min(d.max)]
        }
    }

    /// Does the 95 % interval say anything the search range does not? Not when it is wider than the
    /// range, in the parameter's units or in z (on the log scale: as a factor).
    pub(crate) fn determined(&self, z: f64, sd_z: f64) -> bool {
        if !(sd_z.is_finite() && 2.0 * 1.96 * sd_z < self.hi - self.lo) {
            return false;
        }
        let w = 1.96 * sd_z;
        (self.value(z + w) - self.value(z - w)).abs() < self.value(self.hi) - self.value(self.lo)
    }
}

/// The replay step for a fit: `FitConfig::dt`, smaller when the start set's rack mode or the
/// relaxed tyre's rate vx/sigma needs it (`Model::max_step` only knows the rack). Fixed for the whole
/// fit, so that finite differences never straddle a change in the number of sub-steps.
pub(crate) fn integration_step(start: &Params, free: &[Scaled], dt: f64, vmax: f64) -> Result<f64, FitError> {
    let model = Model::new(start).map_err(|e| FitError::Input(format!("start parameters: {e}")))?;
    // 0.75: perturbed parameters (a stiffer rack) must not cross the bound, which would change the
    // number of sub-steps between two finite-difference points.
    let mut h = dt.min(0.75 * model.max_step());
    let sigma_lo = free.iter().find(|s| s.p == P::RelaxationLength).map(|s| s.value(s.lo));
    let sigma = match (sigma_lo, start[P::RelaxationLength]) {
        (Some(lo), _) => Some(lo),
        (None, s) if s > 0.0 => Some(s),
        _ => None,
    };
    if let Some(s) = sigma {
        // vx/sigma * h <= 0.5: RK4's error on that decay is then below 3e-4 per step.
        h = h.min(0.5 * s / vmax);
    }
    Ok(h)
}

/// Simulated outputs of every run for one parameter set.
pub struct Simulation {
    pub lat_acc: Vec<Vec<f64>>,
    pub torque: Vec<Vec<f64>>,
    pub yaw_rate: Vec<Vec<f64>>,
}

/// Replay every run (in parallel).
pub fn simulate(data: &FitData, params: &Params, mode: SteeringMode, dt: f64) -> Result<Simulation, FitError> {
    let model = Model::new(params).map_err(|e| FitError::Input(e.to_string()))?.with_mode(mode);
    let runs: Vec<_> = data
        .runs
        .par_iter()
        .map(|r| replay_with_step(&model, &r.input, dt).map_err(|e| FitError::Simulation(format!("{}: {e}", r.source))))
        .collect::<Result<_, _>>()?;
    let mut sim = Simulation { lat_acc: Vec::new(), torque: Vec::new(), yaw_rate: Vec::new() };
    for r in runs {
        sim.lat_acc.push(r.lat_acc);
        sim.torque.push(r.torque);
        sim.yaw_rate.push(r.yaw_rate);
    }
    Ok(sim)
}

/// The problem in scaled variables.
pub(crate) struct Problem<'a> {
    pub(crate) data: &'a FitData,
    pub(crate) base: Params,
    pub(crate) vars: Vec<Scaled>,
    pub(crate) mode: SteeringMode,
    pub(crate) signals: Signals,
    pub(crate) dt: f64,
    /// Keep lf + lr fixed when only one of them is free (MODEL.md §11).
    pub(crate) wheelbase: Option<(P, P, f64)>,
    /// Prior rows appended after the samples (`zero_points`): not part of any RMS or segment.
    pub(crate) priors: Vec<super::zero_points::Prior>,
    /// What each signal's residual is divided by: the data's noise levels, or the levels a
    /// default fit weighs a signal the model cannot follow by (`FitConfig::weights`).
    pub(crate) noise: NoiseLevels,
}

impl Problem<'_> {
    pub(crate) fn params(&self, z: &[f64]) -> Params {
        let mut p = self.base;
        for (v, &zi) in self.vars.iter().zip(z) {
            p[v.p] = v.value(zi);
        }
        if let Some((free, other, l)) = self.wheelbase {
            p[other] = l - p[free];
        }
        p
    }

    /// Scaled residual of one run ((recorded - simulated)/noise), channels in `channels` order.
    pub(crate) fn run_residual(&self, model: &Model, k: usize) -> Result<Vec<f64>, FitError> {
        let run = &self.data.runs[k];
        let out = replay_with_step(model, &run.input, self.dt).map_err(|e| FitError::Simulation(format!("{}: {e}", run.source)))?;
        let chans = channels(self.signals, run);
        let mut r = Vec::with_capacity(chans.len() * run.len());
        for ch in chans {
            let s = 1.0 / ch.noise(&self.noise);
            let sim = match ch {
                Channel::LatAcc => &out.lat_acc,
                Channel::Torque => &out.torque,
                Channel::YawRate => &out.yaw_rate,
            };
            if let Some(m) = ch.recorded(run) {
                r.extend(m.iter().zip(sim).map(|(m, y)| (m - y) * s));
            }
        }
        Ok(r)
    }

    /// The residual's segments: (run, channel, range).
    pub(crate) fn segments(&self) -> Vec<(usize, Channel, std::ops::Range<usize>)> {
        let mut out = Vec::new();
        let mut i = 0;
        for (k, run) in self.data.runs.iter().enumerate() {
            for ch in channels(self.signals, run) {
                out.push((k, ch, i..i + run.len()));
                i += run.len();
            }
        }
        out
    }

    /// Residuals for several parameter sets at once, in parallel over (set, run).
    pub(crate) fn residuals(&self, sets: &[Params]) -> Vec<Result<Vec<f64>, FitError>> {
        let models: Vec<Result<Model, FitError>> =
            sets.iter().map(|p| Model::new(p).map(|m| m.with_mode(self.mode)).map_err(|e| FitError::Input(e.to_string()))).collect();
        let nr = self.data.runs.len();
        let parts: Vec<Result<Vec<f64>, FitError>> = (0..sets.len() * nr)
            .into_par_iter()
            .map(|i| match &models[i / nr] {
                Ok(m) => self.run_residual(m, i % nr),
                Err(e) => Err(e.clone()),
            })
            .collect();
        let mut out = Vec::with_capacity(sets.len());
        let mut it = parts.into_iter();
        for _ in 0..sets.len() {
            let mut all = Vec::new();
            let mut err = None;
            for part in it.by_ref().take(nr) {
                match part {
                    Ok(v) => all.extend(v),
                    Err(e) => err = err.or(Some(e)),
                }
            }
            out.push(match err {
                Some(e) => Err(e),
                None => {
                    all.extend(self.priors.iter().map(|q| q.residual(sets[out.len()][q.param])));
                    Ok(all)
                }
            });
        }
        out
    }

    pub(crate) fn residual(&self, z: &[f64]) -> Result<Vec<f64>, FitError> {
        self.residuals(&[self.params(z)]).pop().unwrap_or_else(|| Err(FitError::Simulation("no runs".into())))
    }

    /// Jacobian columns d r / d z_j by forward differences (backward at an upper bound or when the
    /// forward point cannot be simulated).
    pub(crate) fn jacobian(&self, z: &[f64], r0: &[f64]) -> Vec<Vec<f64>> {
        let n = z.len();
        let steps: Vec<f64> = (0..n).map(|j| if z[j] + FD_STEP > self.vars[j].hi { -FD_STEP } else { FD_STEP }).collect();
        let sets: Vec<Params> = (0..n)
            .map(|j| {
                let mut zz = z.to_vec();
                zz[j] += steps[j];
                self.params(&zz)
            })
            .collect();
        let res = self.residuals(&sets);
        res.into_iter()
            .enumerate()
            .map(|(j, rj)| {
                let h = steps[j];
                let forward = match rj {
                    Ok(v) if v.len() == r0.len() => Some(v.iter().zip(r0).map(|(a, b)| (a - b) / h).collect()),
                    _ => None,
                };
                forward
                    .or_else(|| {
                        let mut zz = z.to_vec();
                        zz[j] -= h;
                        match self.residual(&zz) {
                            Ok(v) if v.len() == r0.len() => Some(v.iter().zip(r0).map(|(a, b)| (b - a) / h).collect()),
                            _ => None,
                        }
                    })
                    // Neither side can be simulated: the column is zero and the parameter is held.
                    .unwrap_or_else(|| vec![0.0; r0.len()])
            })
            .collect()
    }
}

pub(crate) fn cost(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// RMS in g and Nm of a scaled residual laid out as `Problem::run_residual` does.
pub(crate) fn rms_of(pb: &Problem, r: &[f64]) -> Rms {
    let mut acc = RmsAcc::default();
    for (k, ch, range) in pb.segments() {
        let s = ch.noise(&pb.noise);
        acc.add(ch, &r[range].iter().map(|v| v * s).collect::<Vec<_>>(), pb.data.runs[k].sample_rate_hz);
    }
    acc.finish()
}

/// RMS of both signals of a parameter set with the compliant model (what `rms_before`/`rms_after`
/// report whatever the mode).
pub fn rms(data: &FitData, params: &Params, dt: f64) -> Result<Rms, FitError> {
    let sim = simulate(data, params, SteeringMode::Compliant, dt)?;
    let g = params[P::TorqueGainLog];
    Ok(rms_of_simulation_in_nm(data, &sim, (g != 0.0).then(|| g.exp())))
}

/// RMS of recorded - simulated, pooled over runs. A torque channel in unknown units counts only
/// through [`rms_of_simulation_in_nm`] with its fitted scale.
pub fn rms_of_simulation(data: &FitData, sim: &Simulation) -> Rms {
    rms_of_simulation_in_nm(data, sim, None)
}

/// As [`rms_of_simulation`], with the residual of a torque channel in unknown units divided by
/// its scale (counts per Nm), so the error is in Nm; without a scale those runs' torque is left out.
pub fn rms_of_simulation_in_nm(data: &FitData, sim: &Simulation, torque_scale: Option<f64>) -> Rms {
    let mut acc = RmsAcc::default();
    for (k, run) in data.runs.iter().enumerate() {
        let diff = |m: &[f64], y: &[f64]| m.iter().zip(y).map(|(m, y)| m - y).collect::<Vec<_>>();
        if let Some(a) = &run.lat_acc {
            acc.add(Channel::LatAcc, &diff(a, &sim.lat_acc[k]), run.sample_rate_hz);
        }
        match (&run.torque, run.torque_unit_known, torque_scale) {
            (Some(td), true, _) => acc.add(Channel::Torque, &diff(td, &sim.torque[k]), run.sample_rate_hz),
            (Some(td), false, Some(g)) => {
                acc.add(Channel::Torque, &diff(td, &sim.torque[k]).iter().map(|v| v / g).collect::<Vec<_>>(), run.sample_rate_hz)
            }
            _ => {}
        }
        if let Some(yr) = &run.yaw_rate {
            acc.add(Channel::YawRate, &diff(yr, &sim.yaw_rate[k]), run.sample_rate_hz);
        }
    }
    acc.finish()
}
