//! The gap between a model and the recordings, as the diagnosis draws it: each run's recorded and
//! simulated lateral acceleration and torque filtered as the RMS errors are (MODEL.md §8), the
//! filtered residual with its largest misfits, each refitted candidate's predicted signature, and
//! the residual and measurement floor once an effect is added. Computed once on a worker, never
//! per frame; nothing here depends on the window.

use crate::analysis::diagnose::Diagnosis;
use crate::analysis::fit::{simulate, FitData, FitResult, FitRun, Rms, Simulation};
use crate::analysis::residual::{self, largest, ResidualReport, MISFIT_MARKS};
use crate::metrics::METRIC_FILTER_HZ;
use crate::model::{Params, SteeringMode, G};
use crate::sim::integrator::DEFAULT_DT;

/// A candidate's predicted signature on one run: sim(with effect) - sim(baseline), the shape its
/// share of the residual should have.
#[derive(Clone, Debug)]
pub struct Signature {
    pub effect: &'static str,
    pub lat_acc_g: Vec<f64>,
    pub torque_nm: Option<Vec<f64>>,
}

/// One run's lateral acceleration (g) and torque (Nm) on its recorded time grid, filtered at the
/// RMS filter's cut-off.
#[derive(Clone, Debug, Default)]
pub struct Traces {
    /// None for a recording without a lateral accelerometer.
    pub lat_acc_g: Option<Vec<f64>>,
    pub torque_nm: Option<Vec<f64>>,
}

impl Traces {
    /// The recorded signals of `run`.
    pub fn recorded(run: &FitRun) -> Traces {
        let fs = run.sample_rate_hz;
        Traces {
            lat_acc_g: run.lat_acc.as_deref().map(|a| smooth(a, fs, 1.0 / G)),
            // A torque in raw counts is no torque in Nm: left out, never drawn on an Nm axis.
            torque_nm: run.torque.as_deref().filter(|_| run.torque_unit_known).map(|x| smooth(x, fs, 1.0)),
        }
    }

    /// Run `k` of a simulation of the data set.
    pub fn simulated(data: &FitData, sim: &Simulation, k: usize) -> Traces {
        let (run, fs) = (&data.runs[k], data.runs[k].sample_rate_hz);
        Traces {
            lat_acc_g: Some(smooth(&sim.lat_acc[k], fs, 1.0 / G)),
            torque_nm: run
                .torque
                .as_ref()
                .filter(|_| run.torque_unit_known)
                .and(sim.torque.get(k))
                .filter(|t| !t.is_empty())
                .map(|x| smooth(x, fs, 1.0)),
        }
    }

    /// Replay run `k` alone with `params` (a fit's live redraw, one replay per iteration).
    pub fn replay(data: &FitData, k: usize, params: &Params) -> Option<Traces> {
        let sub = FitData { runs: vec![data.runs.get(k)?.clone()], noise: data.noise, torque_excluded: Vec::new(), notes: Vec::new() };
        let sim = simulate(&sub, params, SteeringMode::Compliant, DEFAULT_DT).ok()?;
        Some(Traces::simulated(&sub, &sim, 0))
    }
}

/// `x * scale`, low-pass filtered at the RMS filter's cut-off (unfiltered when the run is too short).
fn smooth(x: &[f64], fs: f64, scale: f64) -> Vec<f64> {
    let f = crate::signal::lowpass_zero_phase(x, fs, METRIC_FILTER_HZ).unwrap_or_else(|_| x.to_vec());
    f.into_iter().map(|v| v * scale).collect()
}

/// The filtered residual (recorded - model) on one run and where it is largest.
#[derive(Clone, Debug)]
pub struct Gap {
    /// None for a recording without a lateral accelerometer.
    pub lat_acc_g: Option<Vec<f64>>,
    pub torque_nm: Option<Vec<f64>>,
    pub worst_lat_acc: Vec<usize>,
    pub worst_torque: Vec<usize>,
}

impl Gap {
    pub fn of(t: &[f64], rec: &Traces, model: &Traces) -> Gap {
        let diff = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<f64>>();
        let lat_acc_g = rec.lat_acc_g.as_deref().zip(model.lat_acc_g.as_deref()).map(|(a, b)| diff(a, b));
        let torque_nm = rec.torque_nm.as_deref().zip(model.torque_nm.as_deref()).map(|(a, b)| diff(a, b));
        Gap {
            worst_lat_acc: lat_acc_g.as_deref().map(|r| largest(t, r, MISFIT_MARKS, 1.0)).unwrap_or_default(),
            worst_torque: torque_nm.as_deref().map(|r| largest(t, r, MISFIT_MARKS, 1.0)).unwrap_or_default(),
            lat_acc_g,
            torque_nm,
        }
    }
}

/// What a diagnosis shows per run beside its ranking.
#[derive(Clone, Debug)]
pub struct DiagnosisGap {
    /// Per run: the refitted candidates' signatures (the others have no converged set).
    pub signatures: Vec<Vec<Signature>>,
    pub recorded: Vec<Traces>,
    /// The fitted base model.
    pub base: Vec<Traces>,
    /// Per run: recorded - base model (both filtered) and its largest misfits.
    pub gaps: Vec<Gap>,
}

impl DiagnosisGap {
    /// Replay the fitted base model and every refitted candidate over `data`.
    pub fn of(data: &FitData, d: &Diagnosis) -> Result<DiagnosisGap, String> {
        let base = simulate(data, &d.baseline.params, SteeringMode::Compliant, DEFAULT_DT).map_err(|e| e.to_string())?;
        let signatures = signatures(data, d, &base);
        let recorded: Vec<Traces> = data.runs.iter().map(Traces::recorded).collect();
        let base: Vec<Traces> = (0..data.runs.len()).map(|k| Traces::simulated(data, &base, k)).collect();
        let gaps = (0..data.runs.len()).map(|k| Gap::of(&data.runs[k].input.t_recorded, &recorded[k], &base[k])).collect();
        Ok(DiagnosisGap { signatures, recorded, base, gaps })
    }
}

fn signatures(data: &FitData, d: &Diagnosis, base: &Simulation) -> Vec<Vec<Signature>> {
    let sims: Vec<(&'static str, Simulation)> = d
        .candidates
        .iter()
        .filter(|c| c.refitted)
        .filter_map(|c| Some((c.effect, simulate(data, &c.params, SteeringMode::Compliant, DEFAULT_DT).ok()?)))
        .collect();
    let diff = |a: &[f64], b: &[f64], scale: f64| a.iter().zip(b).map(|(x, y)| (x - y) * scale).collect::<Vec<f64>>();
    (0..data.runs.len())
        .map(|k| {
            sims.iter()
                .map(|(effect, s)| Signature {
                    effect,
                    lat_acc_g: diff(&s.lat_acc[k], &base.lat_acc[k], 1.0 / G),
                    torque_nm: (data.runs[k].torque.is_some() && data.runs[k].torque_unit_known && !s.torque[k].is_empty())
                        .then(|| diff(&s.torque[k], &base.torque[k], 1.0)),
                })
                .collect()
        })
        .collect()
}

/// The model with an added effect over the same data: its residual (for the before/after bars by
/// phase and speed), its traces per run and its measurement floor (which depends on the model:
/// column friction, for one, turns the angle sensor's noise into torque steps).
#[derive(Clone, Debug)]
pub struct WithEffect {
    pub residual: ResidualReport,
    pub traces: Vec<Traces>,
    pub floor: Rms,
}

impl WithEffect {
    pub fn of(data: &FitData, result: &FitResult) -> Result<WithEffect, String> {
        let all = simulate(data, &result.params, SteeringMode::Compliant, DEFAULT_DT).map_err(|e| e.to_string())?;
        let residual = residual::analyse_simulation(data, &all).map_err(|e| e.to_string())?;
        let traces = (0..data.runs.len()).map(|k| Traces::simulated(data, &all, k)).collect();
        let floor = residual::measurement_floor(data, &result.params).map_err(|e| e.to_string())?;
        Ok(WithEffect { residual, traces, floor })
    }
}
