//! `steertune fit`: time-domain fit of the model to recordings with confidence intervals, held
//! parameters, calibration terms and validation (`analysis::fit::fit` / `fit_default`).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use clap::Args;
use serde_json::{json, Map, Value};

use super::args::{free_set, start_params, ModelArgs};
use super::out::{fmt_rms, num, print_held, print_json, rms_json};
use crate::analysis::fit::{self, FitConfig, FitData, FitMode, FitResult};
use crate::model::P;
use crate::preset::Preset;

#[derive(Args, Debug)]
pub struct FitArgs {
    /// Preset, effects (`NAME` alone starts one at its typical size) and overrides.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Recordings (canonical CSV or a supported logger export).
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    #[command(flatten)]
    pub input: super::inputs::InputArgs,
    /// Free parameters, comma separated (default: pinion_radius, yaw_inertia, pacejka_d,
    /// assist_t_min, assist_gain, steer_trail, lift_lever).
    #[arg(long, value_delimiter = ',')]
    pub free: Vec<String>,
    /// The paper's two steps: lateral parameters on ay with kinematic steering, then steering on Td.
    #[arg(long)]
    pub two_step: bool,
    /// Ignore a recorded yaw rate (fit on ay and Td only, as the paper).
    #[arg(long)]
    pub no_yaw_rate: bool,
    #[arg(long, default_value_t = 40, value_parser = max_iterations)]
    pub max_iterations: usize,
    #[arg(long)]
    pub json: bool,
    /// Write the fitted parameters as a preset.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub select: super::events::SelectionArgs,
    /// Sensor calibration terms to fit, comma separated: torque_scale, torque_offset,
    /// lat_acc_scale, lat_acc_offset, yaw_rate_bias, angle_offset (a torque channel in raw counts
    /// always gets torque_scale).
    #[arg(long, value_delimiter = ',')]
    pub calibrate: Vec<String>,
    /// Tighten a parameter's search range (default: its physical range): PARAM=LO:HI, SI units.
    /// Repeatable.
    #[arg(long = "bound", value_name = "PARAM=LO:HI")]
    pub bounds: Vec<String>,
    /// Validation recordings: the fitted model's errors on them are reported beside the training
    /// errors; they are never fitted.
    #[arg(long, num_args = 1.., value_name = "REC")]
    pub validate: Vec<PathBuf>,
    /// Hold out the last P % of each recording for validation instead.
    #[arg(long, conflicts_with = "validate", value_parser = super::values::percent)]
    pub holdout_pct: Option<f64>,
    /// Speeds of the derived quantities, km/h (comma separated).
    #[arg(long, value_delimiter = ',', value_parser = super::values::speed_kmh)]
    pub speeds: Option<Vec<f64>>,
    /// Ignore the torque (fit the lateral response alone: angle to lateral acceleration and yaw rate).
    #[arg(long)]
    pub no_torque: bool,
}

/// Fit iterations: at least one, at most 1000 (each replays every run once per free parameter).
fn max_iterations(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(v) if (1..=1000).contains(&v) => Ok(v),
        _ => Err(format!("'{}' iterations is outside the range [1, 1000]", s.trim())),
    }
}

/// `PARAM=LO:HI` search ranges.
fn parse_bounds(items: &[String]) -> Result<Vec<(P, f64, f64)>, String> {
    items
        .iter()
        .map(|it| {
            let bad = || format!("--bound {it}: expected PARAM=LO:HI with LO < HI in SI units (e.g. yaw_inertia=1500:4000)");
            let (name, range) = it.split_once('=').ok_or_else(bad)?;
            let p = P::from_name(name.trim()).ok_or_else(|| format!("--bound {it}: unknown parameter '{}'", name.trim()))?;
            let (lo, hi) = range.split_once(':').ok_or_else(bad)?;
            let (lo, hi): (f64, f64) = (lo.trim().parse().map_err(|_| bad())?, hi.trim().parse().map_err(|_| bad())?);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(bad());
            }
            let d = p.def();
            if lo < d.min || hi > d.max {
                return Err(format!("--bound {it}: {} must stay within its physical range [{}, {}] {}", d.name, d.min, d.max, d.unit));
            }
            Ok((p, lo, hi))
        })
        .collect()
}

/// The fit as the JSON: parameters, effects, rms_before/after, history, confidence, warnings.
pub fn fit_json(res: &FitResult) -> Value {
    let mut params = Map::new();
    let mut effects: Map<String, Value> = Map::new();
    let mut conf = Map::new();
    for f in &res.free {
        match f.effect {
            Some(e) => {
                let entry = effects.entry(e.to_string()).or_insert_with(|| Value::Object(Map::new()));
                if let Value::Object(m) = entry {
                    m.insert(f.name.into(), num(f.value));
                }
            }
            None => {
                params.insert(f.name.into(), num(f.value));
            }
        }
        conf.insert(f.name.into(), f.ci95.map_or(json!("not determined"), |[lo, hi]| json!([num(lo), num(hi)])));
    }
    let history: Vec<Value> = res
        .history
        .iter()
        .map(|h| {
            json!({"iteration": h.iteration, "step": h.step, "rms_lat_acc_g": num(h.rms_lat_acc_g),
                   "rms_torque_nm": h.rms_torque_nm.map_or(Value::Null, num), "cost": num(h.cost)})
        })
        .collect();
    json!({
        "parameters": params,
        "effects": effects,
        "rms_before": rms_json(&res.rms_before),
        "rms_after": rms_json(&res.rms_after),
        "history": history,
        "confidence": conf,
        "warnings": res.warnings,
        "status": format!("{:?}", res.status).to_lowercase(),
        "mode": if res.mode == FitMode::TwoStep { "two-step" } else { "joint" },
        "noise": {"lat_acc_g": num(res.noise.lat_acc_mps2 / crate::model::G), "torque_nm": num(res.noise.torque_nm), "estimated": res.noise.estimated},
        "cost_per_residual": num(res.cost / res.residuals.max(1) as f64),
    })
}

pub fn cmd_fit(a: FitArgs) -> Result<(), String> {
    let (preset, start) = start_params(&a.model)?;
    // Standstill and below-floor samples never enter the cost (the model is singular there).
    let (all, data_notes) = a.select.apply(super::inputs::load_recordings(&a.recordings, &a.input)?)?;
    let (recs, valid_recs) = match a.holdout_pct {
        Some(pct) => fit::validate::holdout(&all, pct).map_err(|e| e.to_string())?,
        None => (all, super::inputs::load_recordings(&a.validate, &a.input)?),
    };
    let data = FitData::new(&recs).map_err(|e| e.to_string())?;
    // No --free: the default free set from what the preset gives and what the data can see.
    let auto = a.free.is_empty();
    let mut free = if auto { Vec::new() } else { free_set(&a.free)? };
    for p in fit::calibration::parse_terms(&a.calibrate)? {
        if !free.contains(&p) {
            free.push(p);
        }
    }
    let base = FitConfig {
        free,
        bounds: parse_bounds(&a.bounds)?,
        mode: if a.two_step { FitMode::TwoStep } else { FitMode::Joint },
        max_iterations: a.max_iterations,
        use_yaw_rate: !a.no_yaw_rate,
        use_torque: !a.no_torque,
        ..FitConfig::default()
    };
    let quiet = a.json;
    let mut observer = |it: &fit::Iteration| {
        if !quiet {
            let td = it.rms_torque_nm.map_or(String::new(), |t| format!(", {t:.4} Nm"));
            eprintln!("  iteration {:3} ({}): {:.5} g{td}", it.iteration, it.step, it.rms_lat_acc_g);
        }
    };
    let never = AtomicBool::new(false);
    let (res, cfg) = if auto {
        fit::fit_default(&data, &start, &preset.given(), &base, &mut observer, &never)
    } else {
        fit::fit(&data, &start, &base, &mut observer, &never).map(|r| (r, base))
    }
    .map_err(|e| e.to_string())?;
    if let Some(out) = &a.out {
        save_fitted(out, &preset, &res, &a.recordings)?;
    }
    let floor = crate::analysis::residual::measurement_floor(&data, &res.params).map_err(|e| e.to_string())?;
    let speeds = a.speeds.clone().unwrap_or_else(|| crate::model::derived::DEFAULT_SPEEDS_KMH.to_vec());
    let derived = crate::model::derived::derive(&res.params, &speeds);
    let validation = if valid_recs.is_empty() {
        None
    } else {
        let vdata = FitData::new(&valid_recs).map_err(|e| e.to_string())?;
        Some(fit::validate::validate(&data, &vdata, &res.params, cfg.dt.min(fit::FIT_MAX_DT)).map_err(|e| e.to_string())?)
    };
    let data_notes: Vec<String> = data_notes.into_iter().chain(data.notes.iter().cloned()).collect();
    let feel = fit::feel::steering_feel(&data, &res);
    if a.json {
        let mut v = fit_json(&res);
        v["measurement_floor"] = rms_json(&floor);
        v["data_notes"] = json!(data_notes);
        v["torque_excluded"] = json!(data.torque_excluded);
        v["steering_feel"] = json!(feel);
        v["derived"] = json!(derived);
        v["calibration"] = json!(res.calibration);
        v["held"] = json!(res.held);
        v["priors"] = json!(res.priors);
        v["validation"] = validation.as_ref().map_or(
            Value::Null,
            |val| json!({"training": rms_json(&val.training), "validation": rms_json(&val.validation), "samples": val.samples}),
        );
        print_json(&v);
        return Ok(());
    }
    println!(
        "fit of {} to {} recording(s), {} ({:?}, {} iterations)",
        preset.name,
        recs.len(),
        if a.two_step { "two steps" } else { "joint" },
        res.status,
        res.history.len().saturating_sub(1)
    );
    println!("  RMS before {}  after {}   (2 Hz filtered, MODEL.md §8)", fmt_rms(&res.rms_before), fmt_rms(&res.rms_after));
    println!(
        "  measurement floor {}   (what a model identical to the car would leave: sensor noise and angle resolution)",
        fmt_rms(&floor)
    );
    println!("  {:24} {:>12} {:>12} {:>27}", "parameter", "start", "fitted", "95 % interval");
    for f in &res.free {
        let ci = f.ci95.map_or("not determined".to_string(), |[lo, hi]| format!("[{lo:.5}, {hi:.5}]"));
        println!("  {:24} {:>12.6} {:>12.6} {:>27} {}", f.name, f.start, f.value, ci, P::from_name(f.name).map_or("", |p| p.def().unit));
    }
    print_held(&res);
    if let Some(val) = &validation {
        println!("  training   {}", fmt_rms(&val.training));
        println!("  validation {}   ({} samples the fit has not seen)", fmt_rms(&val.validation), val.samples);
    }
    for c in &res.calibration {
        println!("  calibration: {c}");
    }
    println!("  derived quantities of the fitted car:");
    for l in derived.lines() {
        println!("    {l}");
    }
    if let Some(f) = &feel {
        println!("steering feel: {}", f.sentence);
    }
    for w in &res.warnings {
        println!("warning: {w}");
    }
    for n in &data_notes {
        println!("data: {n}");
    }
    if let Some(out) = &a.out {
        println!("fitted preset written to {}", out.display());
    }
    Ok(())
}

fn save_fitted(out: &Path, preset: &Preset, res: &FitResult, files: &[PathBuf]) -> Result<(), String> {
    let name = format!("{}-fitted", preset.name);
    let mut p = Preset::new(&name, &format!("{} fitted to {} recording(s) by steertune fit", preset.name, files.len()), res.params);
    p.provenance.insert("start_preset".into(), json!(preset.name));
    p.provenance.insert("recordings".into(), json!(files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>()));
    p.provenance.insert("free".into(), json!(res.free.iter().map(|f| f.name).collect::<Vec<_>>()));
    p.provenance.insert("rms_after".into(), rms_json(&res.rms_after));
    p.save(out).map_err(|e| e.to_string())
}
