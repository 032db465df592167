//! Where the model fails: the residual recorded - simulated of lateral acceleration and torque
//! (MODEL.md §11 replay), summarised by manoeuvre phase and by speed, and the checks of system
//! identification that tell structure from noise (the `resid` idea: the residual's
//! autocorrelation, and its cross-correlation with the input, inside +-1.96/sqrt(N) when the model
//! has captured everything the input explains). Plain data, serialisable, for the workbench plots.
//!
//! Manoeuvre phases are defined on the *recorded* lateral acceleration, low-pass filtered at 2 Hz
//! (MODEL.md §8), so the same definition applies to any recording and any model:
//! - `straight`: before the first and after the last sample where |ay| exceeds 10 % of the run's
//!   maximum (lead-in and run-out);
//! - the manoeuvre in between splits into lobes, the intervals of one sign of ay; within a lobe of
//!   maximum M, `peak` is |ay| >= 75 % of M, `build_up` the samples before the lobe's maximum and
//!   `reversal` those after it (|ay| falling towards the next zero crossing while the steering
//!   unwinds or reverses). Lobes below 10 % of the run's maximum count as `reversal`.

use serde::Serialize;

use rayon::prelude::*;

use super::fit::{rms_of_simulation, simulate, FitData, FitError, FitRun, Rms, Simulation};
use crate::metrics::METRIC_FILTER_HZ;
use crate::model::{Model, Params, SteeringMode, G};
use crate::signal::butterworth;
use crate::sim::integrator::DEFAULT_DT;
use crate::sim::replay::{replay_with_step, ANGLE_SMOOTHING_HZ};
use crate::stats::KAPPA_MAX_LAG;
use crate::stats::{autocorrelation, cross_correlation, long_run_variance_factor, quantisation_step, white_noise_level, Rng};
/// Lags shown in the correlograms (0.5 s at 100 Hz).
pub const PLOT_MAX_LAG: usize = 50;
/// Above this long-run variance factor a residual counts as structured rather than noise.
pub const KAPPA_STRUCTURED: f64 = 2.0;

const ACTIVE_FRACTION: f64 = 0.10;
const PEAK_FRACTION: f64 = 0.75;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Straight,
    BuildUp,
    Peak,
    Reversal,
}

impl Phase {
    pub const ALL: [Phase; 4] = [Phase::Straight, Phase::BuildUp, Phase::Peak, Phase::Reversal];
    pub fn label(self) -> &'static str {
        match self {
            Phase::Straight => "straight",
            Phase::BuildUp => "build-up",
            Phase::Peak => "peak lateral acceleration",
            Phase::Reversal => "steering reversal",
        }
    }
}

/// Phase of every sample from a (filtered) lateral acceleration; see the module notes.
pub fn phases(ay_filtered: &[f64]) -> Vec<Phase> {
    let n = ay_filtered.len();
    let amax = ay_filtered.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut out = vec![Phase::Straight; n];
    if amax == 0.0 {
        return out;
    }
    let active = |v: f64| v.abs() >= ACTIVE_FRACTION * amax;
    let (Some(first), Some(last)) = (ay_filtered.iter().position(|&v| active(v)), ay_filtered.iter().rposition(|&v| active(v))) else {
        return out;
    };
    let mut k = first;
    while k <= last {
        // One lobe: samples of the same sign (zero joins the current lobe).
        let sign = ay_filtered[k] >= 0.0;
        let mut end = k;
        while end < last && (ay_filtered[end + 1] >= 0.0) == sign {
            end += 1;
        }
        let (kmax, m) = (k..=end).map(|i| (i, ay_filtered[i].abs())).fold((k, 0.0), |b, c| if c.1 > b.1 { c } else { b });
        for i in k..=end {
            out[i] = if m < ACTIVE_FRACTION * amax {
                Phase::Reversal
            } else if ay_filtered[i].abs() >= PEAK_FRACTION * m {
                Phase::Peak
            } else if i < kmax {
                Phase::BuildUp
            } else {
                Phase::Reversal
            };
        }
        k = end + 1;
    }
    out
}

/// A correlogram with its 95 % band for a white residual.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Correlogram {
    pub lags: Vec<i64>,
    pub values: Vec<f64>,
    /// +-1.96/sqrt(N).
    pub band: f64,
    /// Fraction of lags (lag 0 of an autocorrelation excluded) outside the band.
    pub outside_fraction: f64,
}

fn correlogram(lags: Vec<i64>, values: Vec<f64>, n: usize, skip_zero: bool) -> Correlogram {
    let band = 1.96 / (n.max(1) as f64).sqrt();
    let counted: Vec<f64> = lags.iter().zip(&values).filter(|(l, _)| !(skip_zero && **l == 0)).map(|(_, v)| *v).collect();
    let outside = counted.iter().filter(|v| v.abs() > band).count() as f64 / counted.len().max(1) as f64;
    Correlogram { lags, values, band, outside_fraction: outside }
}

fn demeaned(x: &[f64]) -> Vec<f64> {
    let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
    x.iter().map(|v| v - m).collect()
}

/// The structure checks of one signal's residual.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SignalChecks {
    /// Autocorrelation of the (per-run demeaned) residual, lags 0..=50.
    pub whiteness: Correlogram,
    /// Cross-correlation with the steering angle, lags -50..=50.
    pub vs_angle: Correlogram,
    /// Cross-correlation with the steering rate.
    pub vs_rate: Correlogram,
    /// Long-run variance factor (1 for white noise).
    pub kappa: f64,
    /// True when kappa exceeds `KAPPA_STRUCTURED`.
    pub structured: bool,
}

fn checks(res: &[Vec<f64>], angle: &[Vec<f64>], rate: &[Vec<f64>]) -> SignalChecks {
    let n: usize = res.iter().map(Vec::len).sum();
    let segs: Vec<&[f64]> = res.iter().map(Vec::as_slice).collect();
    let kappa = long_run_variance_factor(&segs, KAPPA_MAX_LAG);
    let dm: Vec<Vec<f64>> = res.iter().map(|r| demeaned(r)).collect();
    let dms: Vec<&[f64]> = dm.iter().map(Vec::as_slice).collect();
    let ac = autocorrelation(&dms, PLOT_MAX_LAG);
    let l = PLOT_MAX_LAG as i64;
    let angle_dm: Vec<Vec<f64>> = angle.iter().map(|a| demeaned(a)).collect();
    SignalChecks {
        whiteness: correlogram((0..=l).collect(), ac, n, true),
        vs_angle: correlogram((-l..=l).collect(), cross_correlation(&dm, &angle_dm, PLOT_MAX_LAG), n, false),
        vs_rate: correlogram((-l..=l).collect(), cross_correlation(&dm, rate, PLOT_MAX_LAG), n, false),
        kappa,
        structured: kappa > KAPPA_STRUCTURED,
    }
}

/// Residual statistics of one group of samples.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupSummary {
    /// Phase label or speed, as text.
    pub group: String,
    pub samples: usize,
    pub runs: usize,
    /// None when no run of the group has a lateral-acceleration channel.
    pub lat_acc_rms_g: Option<f64>,
    pub lat_acc_mean_g: Option<f64>,
    pub torque_rms_nm: Option<f64>,
    pub torque_mean_nm: Option<f64>,
}

/// One run's residual, for plotting against time.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunResidual {
    pub source: String,
    pub speed_kmh: f64,
    pub t: Vec<f64>,
    /// Recorded - simulated lateral acceleration, g (None: no accelerometer).
    pub lat_acc_g: Option<Vec<f64>>,
    /// Recorded - simulated torque, Nm.
    pub torque_nm: Option<Vec<f64>>,
    pub phase: Vec<Phase>,
}

/// Everything about the residual of a parameter set on a set of recordings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ResidualReport {
    pub rms: Rms,
    pub runs: Vec<RunResidual>,
    pub by_phase: Vec<GroupSummary>,
    pub by_speed: Vec<GroupSummary>,
    /// None when no run has a lateral-acceleration channel.
    pub lat_acc: Option<SignalChecks>,
    pub torque: Option<SignalChecks>,
    /// True when either signal's residual is structured (not noise).
    pub structured: bool,
}

/// Replay `params` on the recordings (compliant steering) and analyse the residual.
pub fn analyse(data: &FitData, params: &Params) -> Result<ResidualReport, FitError> {
    let sim = simulate(data, params, SteeringMode::Compliant, DEFAULT_DT)?;
    analyse_simulation(data, &sim)
}

/// Analyse the residual of an existing simulation of `data`.
pub fn analyse_simulation(data: &FitData, sim: &Simulation) -> Result<ResidualReport, FitError> {
    let mut runs = Vec::with_capacity(data.runs.len());
    for (k, run) in data.runs.iter().enumerate() {
        let fs = 1.0 / ((run.input.t[run.input.t.len() - 1] - run.input.t[0]) / (run.input.t.len() - 1) as f64);
        // Phases from the lateral response: measured, else v r (MODEL.md §15.7), else the model's.
        let ay = run.lateral_response().map_or_else(|| sim.lat_acc[k].clone(), |a| a.into_owned());
        let ay_f =
            butterworth::lowpass_zero_phase(&ay, fs, METRIC_FILTER_HZ).map_err(|e| FitError::Input(format!("{}: {e}", run.source)))?;
        runs.push(RunResidual {
            source: run.source.clone(),
            speed_kmh: run.speed_kmh(),
            t: run.input.t_recorded.clone(),
            lat_acc_g: run.lat_acc.as_ref().map(|a| a.iter().zip(&sim.lat_acc[k]).map(|(m, y)| (m - y) / G).collect()),
            // A torque in raw counts is no residual in Nm: it is left out, never shown as one.
            torque_nm: run
                .torque
                .as_ref()
                .filter(|_| run.torque_unit_known)
                .map(|td| td.iter().zip(&sim.torque[k]).map(|(m, y)| m - y).collect()),
            phase: phases(&ay_f),
        });
    }
    let by_phase =
        Phase::ALL.iter().map(|&ph| summarise(ph.label().to_string(), &runs, |_, p| p == ph)).filter(|g| g.samples > 0).collect();
    let mut speeds: Vec<f64> = runs.iter().map(|r| r.speed_kmh.round()).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    let by_speed = speeds.iter().map(|&v| summarise(format!("{v} km/h"), &runs, |r, _| r.speed_kmh.round() == v)).collect();
    // Inputs on the recorded grid (the replay input is uniform; interpolate when it was resampled).
    let inputs: Vec<(Vec<f64>, Vec<f64>)> = data
        .runs
        .iter()
        .map(|r| {
            if r.input.resampled {
                let f = |v: &[f64]| crate::signal::interp_linear_many(&r.input.t, v, &r.input.t_recorded);
                (f(&r.input.theta), f(&r.input.theta_dot))
            } else {
                (r.input.theta.clone(), r.input.theta_dot.clone())
            }
        })
        .collect();
    let angle: Vec<Vec<f64>> = inputs.iter().map(|i| i.0.clone()).collect();
    let rate: Vec<Vec<f64>> = inputs.iter().map(|i| i.1.clone()).collect();
    // Each signal's checks over the runs that recorded it (None when none did).
    let checks_of = |pick: fn(&RunResidual) -> Option<&Vec<f64>>| {
        let with: Vec<usize> = (0..runs.len()).filter(|&k| pick(&runs[k]).is_some()).collect();
        (!with.is_empty()).then(|| {
            let res: Vec<Vec<f64>> = with.iter().filter_map(|&k| pick(&runs[k]).cloned()).collect();
            let a: Vec<Vec<f64>> = with.iter().map(|&k| angle[k].clone()).collect();
            let r: Vec<Vec<f64>> = with.iter().map(|&k| rate[k].clone()).collect();
            checks(&res, &a, &r)
        })
    };
    let lat_acc = checks_of(|r| r.lat_acc_g.as_ref());
    let torque = checks_of(|r| r.torque_nm.as_ref());
    let structured = lat_acc.as_ref().is_some_and(|t| t.structured) || torque.as_ref().is_some_and(|t| t.structured);
    Ok(ResidualReport { rms: rms_of_simulation(data, sim), runs, by_phase, by_speed, lat_acc, torque, structured })
}

fn summarise(group: String, runs: &[RunResidual], pick: impl Fn(&RunResidual, Phase) -> bool) -> GroupSummary {
    let (mut n, mut nruns, mut nay, mut say, mut say2) = (0usize, 0usize, 0usize, 0.0, 0.0);
    let (mut ntd, mut std, mut std2) = (0usize, 0.0, 0.0);
    for r in runs {
        let mut used = false;
        for i in 0..r.phase.len() {
            if !pick(r, r.phase[i]) {
                continue;
            }
            used = true;
            n += 1;
            if let Some(ay) = &r.lat_acc_g {
                nay += 1;
                say += ay[i];
                say2 += ay[i].powi(2);
            }
            if let Some(td) = &r.torque_nm {
                ntd += 1;
                std += td[i];
                std2 += td[i].powi(2);
            }
        }
        nruns += used as usize;
    }
    let nf = nay.max(1) as f64;
    let ntf = ntd.max(1) as f64;
    GroupSummary {
        group,
        samples: n,
        runs: nruns,
        lat_acc_rms_g: (nay > 0).then(|| (say2 / nf).sqrt()),
        lat_acc_mean_g: (nay > 0).then(|| say / nf),
        torque_rms_nm: (ntd > 0).then(|| (std2 / ntf).sqrt()),
        torque_mean_nm: (ntd > 0).then(|| std / ntf),
    }
}

/// Largest misfits marked or reported per signal (per run in a plot of one run), docs/window.md.
pub const MISFIT_MARKS: usize = 3;

/// Indices of the `n` largest |r|, at least `min_gap` apart in `x` (one per misfit, not a cluster
/// of neighbouring samples), largest first. Non-finite samples are skipped.
pub fn largest(x: &[f64], r: &[f64], n: usize, min_gap: f64) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..x.len().min(r.len())).filter(|&i| r[i].is_finite()).collect();
    idx.sort_by(|&a, &b| r[b].abs().total_cmp(&r[a].abs()));
    let mut out: Vec<usize> = Vec::new();
    for i in idx {
        if out.len() >= n {
            break;
        }
        if out.iter().all(|&j| (x[j] - x[i]).abs() > min_gap) {
            out.push(i);
        }
    }
    out
}

/// Which signal a misfit is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    LatAcc,
    Torque,
}

/// One place where the model misses the recording most.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Misfit {
    pub channel: Channel,
    /// Index into `ResidualReport::runs`.
    pub run: usize,
    pub source: String,
    pub t: f64,
    /// 2 Hz filtered residual there (recorded - simulated): g for ay, Nm for Td.
    pub value: f64,
    pub phase: Phase,
}

impl ResidualReport {
    /// The `n` largest misfits of each signal over all runs, at least a second apart within a
    /// run, on the residual filtered at 2 Hz as the RMS errors are (the raw residual's peaks are
    /// sensor noise). Largest first per signal.
    pub fn largest_misfits(&self, n: usize) -> Vec<Misfit> {
        let mut out = Vec::new();
        for channel in [Channel::LatAcc, Channel::Torque] {
            let mut all: Vec<Misfit> = Vec::new();
            for (k, run) in self.runs.iter().enumerate() {
                let Some(r) = (match channel {
                    Channel::LatAcc => run.lat_acc_g.as_ref(),
                    Channel::Torque => run.torque_nm.as_ref(),
                }) else {
                    continue;
                };
                let t = &run.t;
                let fs = 1.0 / crate::signal::median_step(t).unwrap_or(0.01);
                let f = butterworth::lowpass_zero_phase(r, fs, METRIC_FILTER_HZ).unwrap_or_else(|_| r.clone());
                for i in largest(t, &f, n, 1.0) {
                    all.push(Misfit { channel, run: k, source: run.source.clone(), t: t[i], value: f[i], phase: run.phase[i] });
                }
            }
            all.sort_by(|a, b| b.value.abs().total_cmp(&a.value.abs()));
            all.truncate(n);
            out.extend(all);
        }
        out
    }
}

/// White-noise level of a run's recorded steering angle, rad: q/sqrt(12) for a quantised angle
/// (the classic model of rounding error), else the second-difference estimate used for the outputs
/// (`stats::white_noise_level`).
pub fn angle_noise_rad(run: &FitRun) -> f64 {
    if let Some(q) = quantisation_step(&run.angle) {
        return q / 12f64.sqrt();
    }
    white_noise_level(&[&run.angle]).unwrap_or(0.0)
}

/// The output noise levels the floor adds: for each signal the larger of the fit's (white) level and
/// the equivalent white level of the residual at `model` (`stats::equivalent_white_level`), which
/// a logger's low-pass filter does not hide: band-limited sensor noise keeps its low-frequency
/// power, the part the 2 Hz filtered RMS sees.
fn floor_noise(data: &FitData, model: &Model) -> Result<crate::analysis::fit::NoiseLevels, FitError> {
    let sims: Vec<_> = data
        .runs
        .par_iter()
        .map(|r| replay_with_step(model, &r.input, DEFAULT_DT).map_err(|e| FitError::Simulation(format!("{}: {e}", r.source))))
        .collect::<Result<_, _>>()?;
    let diff = |m: &[f64], y: &[f64]| m.iter().zip(y).map(|(a, b)| a - b).collect::<Vec<f64>>();
    let mut per: [Vec<(Vec<f64>, f64)>; 3] = Default::default();
    for (run, sim) in data.runs.iter().zip(&sims) {
        if let Some(a) = &run.lat_acc {
            per[0].push((diff(a, &sim.lat_acc), run.sample_rate_hz));
        }
        if let Some(t) = &run.torque {
            per[1].push((diff(t, &sim.torque), run.sample_rate_hz));
        }
        if let Some(y) = &run.yaw_rate {
            per[2].push((diff(y, &sim.yaw_rate), run.sample_rate_hz));
        }
    }
    let level = |k: usize, white: f64| {
        let s: Vec<(&[f64], f64)> = per[k].iter().map(|(x, fs)| (x.as_slice(), *fs)).collect();
        crate::stats::equivalent_white_level(&s).map_or(white, |e| e.max(white))
    };
    let n = data.noise;
    Ok(crate::analysis::fit::NoiseLevels {
        lat_acc_mps2: level(0, n.lat_acc_mps2),
        torque_nm: level(1, n.torque_nm),
        yaw_rate_radps: level(2, n.yaw_rate_radps),
        estimated: n.estimated,
    })
}

/// The measurement floor: the RMS error (2 Hz filtered, as every `Rms`) that a model identical
/// to the car would still leave on these recordings, because the replay is driven by a measured
/// angle and compared with measured outputs.
///
/// Simulated, not assumed: each run is replayed with `params` twice, once from its input and once
/// with a white angle error of the run's estimated angle noise (`angle_noise_rad`) added before the
/// input smoothing; the difference of the two, plus white sensor noise of the estimated output
/// levels (`floor_noise`: band-limited noise counts by its low-frequency power), is the residual a
/// perfect model would show. Fixed seeds: the same
/// data give the same floor. An error well above it is structure a model can still explain.
pub fn measurement_floor(data: &FitData, params: &Params) -> Result<Rms, FitError> {
    let model = Model::new(params).map_err(|e| FitError::Input(e.to_string()))?.with_mode(SteeringMode::Compliant);
    let n = floor_noise(data, &model)?;
    let sim_err = |r: &FitRun, e: crate::sim::SimError| FitError::Simulation(format!("{}: {e}", r.source));
    let pairs: Vec<(FitRun, [Vec<f64>; 3])> = data
        .runs
        .par_iter()
        .enumerate()
        .map(|(k, run)| {
            let mut rng = Rng::new(0xF100_0000 + k as u64);
            let sigma = angle_noise_rad(run);
            let e: Vec<f64> = (0..run.input.t.len()).map(|_| sigma * rng.normal()).collect();
            let perturbed = run.input.with_angle_error(&e, ANGLE_SMOOTHING_HZ).map_err(|e| sim_err(run, e))?;
            let clean = replay_with_step(&model, &run.input, DEFAULT_DT).map_err(|e| sim_err(run, e))?;
            let noisy = replay_with_step(&model, &perturbed, DEFAULT_DT).map_err(|e| sim_err(run, e))?;
            // A run as a perfect model's car would have recorded it.
            let mut with_noise = |x: &[f64], std: f64| x.iter().map(|v| v + std * rng.normal()).collect::<Vec<f64>>();
            let mut fake = run.clone();
            fake.lat_acc = run.lat_acc.as_ref().map(|_| with_noise(&noisy.lat_acc, n.lat_acc_mps2));
            fake.torque = run.torque.as_ref().map(|_| with_noise(&noisy.torque, n.torque_nm));
            fake.yaw_rate = run.yaw_rate.as_ref().map(|_| with_noise(&noisy.yaw_rate, n.yaw_rate_radps));
            Ok((fake, [clean.lat_acc, clean.torque, clean.yaw_rate]))
        })
        .collect::<Result<_, FitError>>()?;
    let (runs, outs): (Vec<FitRun>, Vec<[Vec<f64>; 3]>) = pairs.into_iter().unzip();
    let mut sim = Simulation { lat_acc: Vec::new(), torque: Vec::new(), yaw_rate: Vec::new() };
    for [a, t, y] in outs {
        sim.lat_acc.push(a);
        sim.torque.push(t);
        sim.yaw_rate.push(y);
    }
    Ok(rms_of_simulation(&FitData { runs, noise: n, torque_excluded: Vec::new(), notes: Vec::new() }, &sim))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_misfits_are_distinct_peaks_largest_first() {
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        // Two bumps, at 2 s (height 1) and 7 s (height -3), on a flat residual.
        let r: Vec<f64> = t.iter().map(|&x| (-(x - 2.0f64).powi(2) / 0.02).exp() - 3.0 * (-(x - 7.0f64).powi(2) / 0.02).exp()).collect();
        let got = largest(&t, &r, 3, 1.0);
        assert_eq!(got.len(), 3);
        assert!((t[got[0]] - 7.0).abs() < 1e-9 && (t[got[1]] - 2.0).abs() < 1e-9, "{got:?}");
        assert!((t[got[2]] - 7.0).abs() > 1.0 && (t[got[2]] - 2.0).abs() > 1.0, "the third mark is away from both peaks");
    }

    #[test]
    fn white_noise_passes_the_structure_checks() {
        let mut rng = Rng::new(3);
        let w: Vec<f64> = (0..20_000).map(|_| rng.normal()).collect();
        let one = std::slice::from_ref(&w);
        let c = checks(one, one, one);
        assert!(c.whiteness.outside_fraction < 0.15 && !c.structured);
        let s: Vec<Vec<f64>> = vec![(0..20_000).map(|i| (i as f64 * 0.01).sin() + 0.3 * w[i]).collect()];
        assert!(checks(&s, &s, &s).structured, "a sine in the residual is structure");
    }

    #[test]
    fn phases_of_a_double_lane_change_shape() {
        // Straight, a positive lobe, a negative lobe, straight.
        let mut ay = vec![0.0; 100];
        ay.extend((0..200).map(|i| (std::f64::consts::PI * i as f64 / 200.0).sin()));
        ay.extend((0..200).map(|i| -(std::f64::consts::PI * i as f64 / 200.0).sin()));
        ay.extend(vec![0.0; 100]);
        let ph = phases(&ay);
        assert_eq!(ph[50], Phase::Straight);
        assert_eq!(ph[120], Phase::BuildUp);
        assert_eq!(ph[200], Phase::Peak);
        assert_eq!(ph[280], Phase::Reversal);
        assert_eq!(ph[400], Phase::Peak);
        assert_eq!(ph[550], Phase::Straight);
    }
}
