//! `steertune diagnose`: which physical effect is the model missing? Ranks the candidates of
//! MODEL.md §12 after a baseline fit (`analysis::diagnose::diagnose`).

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use clap::Args;
use serde_json::{json, Map, Value};

use super::args::{free_set, start_params, ModelArgs};
use super::out::{fmt_rms, num, print_held, print_json, rms_json};
use crate::analysis::diagnose::{self, Conclusion, DiagnoseConfig, Diagnosis};
use crate::analysis::fit::{FitConfig, FitData};
use crate::analysis::residual;

#[derive(Args, Debug)]
pub struct DiagnoseArgs {
    /// Preset, effects (`NAME` alone starts one at its typical size) and overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    #[command(flatten)]
    pub input: super::inputs::InputArgs,
    /// Base parameters of the baseline fit, comma separated (default as for `fit`).
    #[arg(long, value_delimiter = ',')]
    pub free: Vec<String>,
    /// Significance level of each candidate's test, in (0, 1).
    #[arg(long, default_value_t = 1e-3, value_parser = significance)]
    pub alpha: f64,
    /// Refit every candidate to convergence (default: the three best-scored and any already significant).
    #[arg(long)]
    pub refit_all: bool,
    /// Ignore a recorded yaw rate.
    #[arg(long)]
    pub no_yaw_rate: bool,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub select: super::events::SelectionArgs,
}

/// A significance level strictly between 0 and 1.
fn significance(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v < 1.0 => Ok(v),
        _ => Err(format!("'{}' is not a significance level in (0, 1)", s.trim())),
    }
}

pub fn diagnosis_json(d: &Diagnosis) -> Value {
    let cands: Vec<Value> = d
        .candidates
        .iter()
        .map(|c| {
            json!({
                "effect": c.effect,
                "explained_fraction": num(c.explained_fraction),
                "significant": c.significant,
                "p_value": num(c.p_value),
                "refitted": c.refitted,
                "rms_after": c.rms_after.as_ref().map_or(Value::Null, rms_json),
                "parameters": c.parameters.iter().map(|(k, v)| (k.to_string(), num(*v))).collect::<Map<_, _>>(),
                "evidence": c.evidence,
            })
        })
        .collect();
    let base_params: Map<String, Value> = d.baseline.free.iter().map(|f| (f.name.to_string(), num(f.value))).collect();
    json!({
        "baseline": {"rms": rms_json(&d.baseline.rms_after), "rms_start": rms_json(&d.baseline.rms_before), "parameters": base_params, "held": d.baseline.held, "priors": d.baseline.priors, "calibration": d.baseline.calibration, "warnings": d.baseline.warnings, "structured": d.baseline_residual.structured},
        "measurement_floor": rms_json(&d.floor),
        "largest_misfits": d.baseline_residual.largest_misfits(residual::MISFIT_MARKS),
        "candidates": cands,
        "verdict": d.verdict,
        "weak_lead": d.weak_lead(),
        "conclusion": match d.conclusion { Conclusion::Found => "found", Conclusion::Noise => "noise", Conclusion::Unexplained => "unexplained", Conclusion::Ambiguous => "ambiguous" },
        "ambiguous": d.ambiguous,
        "road": d.road,
        "summary": d.summary,
        "cancelled": d.cancelled,
    })
}

pub fn cmd_diagnose(a: DiagnoseArgs) -> Result<(), String> {
    let (preset, start) = start_params(&a.model)?;
    let (recs, data_notes) = a.select.apply(super::inputs::load_recordings(&a.recordings, &a.input)?)?;
    let data = FitData::new(&recs).map_err(|e| e.to_string())?;
    // No --free: the default base fit from what the preset gives and what the data can see.
    let auto = a.free.is_empty();
    let cfg = DiagnoseConfig {
        fit: FitConfig { free: if auto { Vec::new() } else { free_set(&a.free)? }, use_yaw_rate: !a.no_yaw_rate, ..FitConfig::default() },
        given: auto.then(|| preset.given()),
        alpha: a.alpha,
        refit_top: if a.refit_all { usize::MAX } else { DiagnoseConfig::default().refit_top },
        ..DiagnoseConfig::default()
    };
    let quiet = a.json;
    let d = diagnose::diagnose(
        &data,
        &start,
        &cfg,
        &mut |p| {
            if quiet {
                return;
            }
            match p {
                diagnose::Progress::Screened { candidates, refits } => {
                    eprintln!("  scored {candidates} candidates; refitting the {refits} most promising")
                }
                diagnose::Progress::CandidateDone { effect, explained_fraction, .. } => {
                    eprintln!("  {effect}: explains {:.1} %", 100.0 * explained_fraction)
                }
                _ => {}
            }
        },
        &AtomicBool::new(false),
    )
    .map_err(|e| e.to_string())?;
    let data_notes: Vec<String> = data_notes.into_iter().chain(data.notes.iter().cloned()).collect();
    let feel = crate::analysis::fit::feel::steering_feel(&data, &d.baseline);
    if a.json {
        let mut v = diagnosis_json(&d);
        v["data_notes"] = json!(data_notes);
        v["torque_excluded"] = json!(data.torque_excluded);
        v["steering_feel"] = json!(feel);
        print_json(&v);
        return Ok(());
    }
    let b = &d.baseline;
    println!("diagnosis of {} recording(s) from {}", recs.len(), preset.name);
    println!(
        "baseline fit ({} parameters, {} iterations): RMS {}  (2 Hz filtered; start {})",
        b.free.len(),
        b.history.len().saturating_sub(1),
        fmt_rms(&b.rms_after),
        fmt_rms(&b.rms_before)
    );
    println!("measurement floor: {}  (what a model identical to the car would leave)", fmt_rms(&d.floor));
    print_held(b);
    for g in &d.baseline_residual.by_phase {
        let parts: Vec<String> =
            g.lat_acc_rms_g.map(|a| format!("{a:.4} g")).into_iter().chain(g.torque_rms_nm.map(|t| format!("{t:.3} Nm"))).collect();
        println!("  residual during {:28} {} (raw, {} samples)", g.group, parts.join(", "), g.samples);
    }
    println!("largest misfits of the base model (2 Hz filtered residual, recorded - simulated):");
    for m in d.baseline_residual.largest_misfits(residual::MISFIT_MARKS) {
        let (what, unit) = match m.channel {
            residual::Channel::LatAcc => ("ay", "g"),
            residual::Channel::Torque => ("Td", "Nm"),
        };
        println!("  {what} {:+.4} {unit} at {:.2} s in {} ({})", m.value, m.t, m.source, m.phase.label());
    }
    println!("candidates, best first:");
    for (i, c) in d.candidates.iter().enumerate() {
        let sig = if c.significant {
            format!("significant ({})", diagnose::fmt_p(c.p_value))
        } else if c.refitted && c.p_value < cfg.alpha {
            format!("too small to matter ({}, below {:.0} % of the residual)", diagnose::fmt_p(c.p_value), 100.0 * cfg.min_explained)
        } else if c.refitted {
            format!("not significant ({})", diagnose::fmt_p(c.p_value))
        } else {
            "not significant (linearised)".to_string()
        };
        let after = c.rms_after.as_ref().map_or(String::new(), |r| format!(" -> {}", fmt_rms(r)));
        let params: Vec<String> = c.parameters.iter().map(|(k, v)| format!("{k} = {v:.4}")).collect();
        println!("  {}. {:16} explains {:5.1} %  {sig}{after}  [{}]", i + 1, c.effect, 100.0 * c.explained_fraction, params.join(", "));
        println!("     {}", c.evidence);
    }
    match (&d.ambiguous, d.verdict) {
        (Some(a), _) => println!("verdict: either {} or {}: {}", a.parameters.join(", "), a.effects.join(" or "), d.summary),
        (None, Some(v)) => println!("verdict: {v}: {}", d.summary),
        (None, None) => println!("verdict: none: {}", d.summary),
    }
    for w in &b.warnings {
        println!("warning: {w}");
    }
    if let Some(f) = &feel {
        println!("steering feel: {}", f.sentence);
    }
    for n in &data_notes {
        println!("data: {n}");
    }
    Ok(())
}
