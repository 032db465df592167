//! `steertune synth`, `steertune fit` and `steertune diagnose`: thin shells over
//! `synth`, `analysis::fit` and `analysis::diagnose`. JSON with `--json`, plain text otherwise.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use clap::Args;
use serde_json::{json, Map, Value};

use super::{apply_effect, build_params, ModelArgs};
use crate::analysis::diagnose::{self, Conclusion, DiagnoseConfig, Diagnosis};
use crate::analysis::fit::{self, FitConfig, FitData, FitMode, FitResult, Rms, DEFAULT_FREE};
use crate::analysis::residual;

use crate::model::{EffectDef, Params, EFFECTS, P};
use crate::preset::Preset;
use crate::synth::{self, NoiseModel, SynthConfig};

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// The true car: --preset, --effect NAME:PARAM=VALUE (the hidden effects), --set PARAM=VALUE.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Nominal test speeds, km/h, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "20,30,40,50", value_parser = super::values::speed_kmh)]
    pub speeds: Vec<f64>,
    /// Cone distances b, m, comma separated.
    #[arg(long = "cone-distances", value_delimiter = ',', default_value = "35,55", value_parser = super::values::cone_distance_m)]
    pub cone_distances: Vec<f64>,
    /// Cone offset a, m.
    #[arg(long, default_value_t = 3.0, value_parser = super::values::cone_offset_m)]
    pub cone_offset: f64,
    /// Seed of the noise and of the driver's remnant (same seed, same files).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Measurement artefacts: realistic (0.5 deg encoder, 0.05 Nm, 0.01 g, 10 Hz GPS, remnant) or none.
    #[arg(long, default_value = "realistic")]
    pub noise: String,
    /// Start each recording where the car passes this X, m (0: the whole course).
    #[arg(long, default_value_t = 0.0)]
    pub start_x: f64,
    /// Output directory (created if missing): one CSV per run and TRUTH.json.
    #[arg(long)]
    pub out: PathBuf,
    /// Write one ordinary drive instead: eight double lane changes (20-50 km/h, b = 35 and 55 m)
    /// stitched with straights, speed ramps, a stop and a slow turn, as drive.csv, with the same
    /// lane changes as separate files and DRIVE_TRUTH.json (where each manoeuvre is).
    #[arg(long)]
    pub drive: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct FitArgs {
    /// Starting preset (name or path).
    #[arg(long, default_value = "paper-nominal")]
    pub preset: String,
    /// Recordings (canonical CSV or a supported logger export).
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    #[command(flatten)]
    pub input: super::inputs::InputArgs,
    /// Free parameters, comma separated (default: pinion_radius, yaw_inertia, pacejka_d,
    /// assist_t_min, assist_gain, steer_trail, lift_lever).
    #[arg(long, value_delimiter = ',')]
    pub free: Vec<String>,
    /// Add an effect to the fit: NAME (starts at its typical size) or NAME:PARAM=VALUE. Repeatable.
    #[arg(long = "effect", value_name = "NAME[:PARAM=VALUE]")]
    pub effects: Vec<String>,
    /// Override a starting value: PARAM=VALUE (SI units). Repeatable.
    #[arg(long = "set", value_name = "PARAM=VALUE")]
    pub sets: Vec<String>,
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

#[derive(Args, Debug)]
pub struct DiagnoseArgs {
    /// Starting preset (name or path).
    #[arg(long, default_value = "paper-nominal")]
    pub preset: String,
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    #[command(flatten)]
    pub input: super::inputs::InputArgs,
    /// Base parameters of the baseline fit, comma separated (default as for `fit`).
    #[arg(long, value_delimiter = ',')]
    pub free: Vec<String>,
    /// An effect already known to be present: part of the baseline, not a candidate. NAME or
    /// NAME:PARAM=VALUE. Repeatable.
    #[arg(long = "effect", value_name = "NAME[:PARAM=VALUE]")]
    pub effects: Vec<String>,
    #[arg(long = "set", value_name = "PARAM=VALUE")]
    pub sets: Vec<String>,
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

fn parse_noise(name: &str) -> Result<NoiseModel, String> {
    NoiseModel::by_name(name)
}

pub fn cmd_synth(a: SynthArgs) -> Result<(), String> {
    let (preset, params) = build_params(&a.model)?;
    let mut cfg = SynthConfig::new(params, &preset.name);
    cfg.speeds_kmh = a.speeds.clone();
    cfg.cone_distances_m = a.cone_distances.clone();
    cfg.cone_offset_m = a.cone_offset;
    cfg.seed = a.seed;
    cfg.noise = parse_noise(&a.noise)?;
    cfg.start_x_m = a.start_x;
    if a.drive {
        return write_drive(&a, &preset.name, params);
    }
    let files = synth::write_dataset(&cfg, &preset.name, &a.out)?;
    let truth = a.out.join(synth::TRUTH_FILE);
    let hidden = crate::model::effects::active_effects(&params);
    if a.json {
        print_json(&json!({
            "files": files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
            "truth": truth.display().to_string(),
            "hidden_effects": hidden,
            "seed": a.seed,
            "noise": a.noise,
        }));
    } else {
        println!("{} synthetic recordings of {} in {} (seed {}, noise {})", files.len(), preset.name, a.out.display(), a.seed, a.noise);
        for f in &files {
            println!("  {}", f.display());
        }
        let list = if hidden.is_empty() { "none".to_string() } else { hidden.join(", ") };
        println!("hidden effects: {list}; the truth is in {}", truth.display());
    }
    Ok(())
}

/// `synth --drive`: the standard stitched drive, its lane changes as separate runs, and the truth.
fn write_drive(a: &SynthArgs, car: &str, params: Params) -> Result<(), String> {
    let mut cfg = synth::drive::DriveConfig::standard(params, car);
    cfg.seed = a.seed;
    cfg.cone_offset_m = a.cone_offset;
    cfg.noise = NoiseModel { speed_spread: 0.0, ..parse_noise(&a.noise)? };
    let d = synth::drive::generate_drive(&cfg)?;
    std::fs::create_dir_all(&a.out).map_err(|e| format!("{}: cannot create the output directory: {e}", a.out.display()))?;
    let path = a.out.join("drive.csv");
    crate::data::write_recording(&d.recording, &path).map_err(|e| e.to_string())?;
    let mut files = vec![path.display().to_string()];
    for r in &d.runs {
        let p = a.out.join(&r.source);
        crate::data::write_recording(r, &p).map_err(|e| e.to_string())?;
        files.push(p.display().to_string());
    }
    let truth = json!({"drive": "drive.csv", "events": d.truth, "pieces": cfg.pieces, "hidden_effects": crate::model::effects::active_effects(&params), "seed": a.seed});
    let tpath = a.out.join("DRIVE_TRUTH.json");
    let text = serde_json::to_string_pretty(&truth).map_err(|e| e.to_string())? + "\n";
    crate::data::atomic_write(&tpath, text.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", tpath.display()))?;
    if a.json {
        print_json(&json!({"files": files, "truth": tpath.display().to_string()}));
    } else {
        let secs = d.recording.time_s[d.recording.len() - 1];
        println!(
            "a {secs:.0} s drive of {car} with {} manoeuvres in {} ({} separate runs beside it)",
            d.truth.len(),
            a.out.display(),
            d.runs.len()
        );
    }
    Ok(())
}

/// Start parameters: preset, `--set`, and `--effect NAME` (typical size) or `NAME:PARAM=VALUE`.
fn start_params(preset: &str, effects: &[String], sets: &[String]) -> Result<(Preset, Params), String> {
    let value_specs: Vec<String> = effects.iter().filter(|s| s.contains('=')).cloned().collect();
    let (preset, mut p) = build_params(&ModelArgs { preset: preset.to_string(), effects: value_specs, sets: sets.to_vec() })?;
    for spec in effects.iter().filter(|s| !s.contains('=')) {
        let name = spec.trim();
        let e = EffectDef::by_name(name).ok_or_else(|| {
            format!("--effect {name}: unknown effect (known: {})", EFFECTS.iter().map(|e| e.name).collect::<Vec<_>>().join(", "))
        })?;
        if !e.is_on(&p) {
            for (&q, &t) in e.params.iter().zip(e.typical) {
                apply_effect(&mut p, &format!("{}:{}={}", e.name, q.name(), t))?;
            }
        }
    }
    p.validate().map_err(|e| e.to_string())?;
    Ok((preset, p))
}

fn free_set(names: &[String]) -> Result<Vec<P>, String> {
    if names.is_empty() {
        return Ok(DEFAULT_FREE.to_vec());
    }
    names
        .iter()
        .map(|n| {
            let n = n.trim();
            P::from_name(n).ok_or_else(|| format!("--free: unknown parameter '{n}' (see the parameter names of MODEL.md §2 and §12)"))
        })
        .collect()
}

fn rms_json(r: &Rms) -> Value {
    let mut m = Map::new();
    m.insert("lat_acc_g".into(), r.lat_acc_g.map_or(Value::Null, num));
    m.insert("torque_nm".into(), r.torque_nm.map_or(Value::Null, num));
    if let Some(y) = r.yaw_rate_dps {
        m.insert("yaw_rate_dps".into(), num(y));
    }
    m.insert("raw_lat_acc_g".into(), r.raw_lat_acc_g.map_or(Value::Null, num));
    m.insert("raw_torque_nm".into(), r.raw_torque_nm.map_or(Value::Null, num));
    Value::Object(m)
}

/// A finite number, or null (JSON has no NaN).
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

fn print_json(v: &Value) {
    match serde_json::to_string_pretty(v) {
        Ok(s) => println!("{s}"),
        Err(e) => eprintln!("error: cannot format the result as JSON: {e}"),
    }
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

fn fmt_rms(r: &Rms) -> String {
    r.short()
}

pub fn cmd_fit(a: FitArgs) -> Result<(), String> {
    let (preset, start) = start_params(&a.preset, &a.effects, &a.sets)?;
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
    if a.json {
        let mut v = fit_json(&res);
        v["measurement_floor"] = rms_json(&floor);
        v["data_notes"] = json!(data_notes);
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

/// The parameters held and why, and the priors from the straights (text output).
fn print_held(res: &FitResult) {
    for h in &res.held {
        let unit = P::from_name(h.name).map_or("", |p| p.def().unit);
        println!("  {:24} {:>12.6} {unit:8} {}", h.name, h.value, h.reason);
    }
    for q in &res.priors {
        println!("  prior: {} = {:.6} +- {:.6} (its reading while driving straight)", q.name, q.mean, q.sd);
    }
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
        "conclusion": match d.conclusion { Conclusion::Found => "found", Conclusion::Noise => "noise", Conclusion::Unexplained => "unexplained" },
        "summary": d.summary,
        "cancelled": d.cancelled,
    })
}

pub fn cmd_diagnose(a: DiagnoseArgs) -> Result<(), String> {
    let (preset, start) = start_params(&a.preset, &a.effects, &a.sets)?;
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
    if a.json {
        let mut v = diagnosis_json(&d);
        v["data_notes"] = json!(data_notes);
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
    match d.verdict {
        Some(v) => println!("verdict: {v}: {}", d.summary),
        None => println!("verdict: none: {}", d.summary),
    }
    for w in &b.warnings {
        println!("warning: {w}");
    }
    for n in &data_notes {
        println!("data: {n}");
    }
    Ok(())
}

/// Speed figures for `steertune bench`: one fit iteration and a whole diagnosis on eight
/// synthetic runs (20-50 km/h, b = 35 and 55 m, about 20 s each, column friction hidden and the
/// base parameters moved a few percent from the start).
pub fn bench_figures() -> Result<Map<String, Value>, String> {
    use std::time::Instant;
    let mut truth = Params::nominal();
    for (p, f) in [(P::PinionRadius, 1.05), (P::YawInertia, 0.93), (P::AssistGain, 0.95), (P::SteerTrail, 1.08)] {
        truth[p] *= f;
    }
    truth[P::FrictionTorque] = 0.3;
    let recs = synth::generate(&SynthConfig::new(truth, "bench"))?;
    let seconds: f64 = recs.iter().map(|r| r.time_s[r.len() - 1] - r.time_s[0]).sum();
    let data = FitData::new(&recs).map_err(|e| e.to_string())?;
    let never = AtomicBool::new(false);
    let mut stamps = Vec::new();
    let res = fit::fit(&data, &Params::nominal(), &FitConfig::default(), &mut |_| stamps.push(Instant::now()), &never)
        .map_err(|e| e.to_string())?;
    let per_iteration = match (stamps.first(), stamps.last()) {
        (Some(a), Some(b)) if stamps.len() > 1 => (*b - *a).as_secs_f64() / (stamps.len() - 1) as f64,
        _ => f64::NAN,
    };
    let t0 = Instant::now();
    let d = diagnose::diagnose(&data, &Params::nominal(), &DiagnoseConfig::default(), &mut |_| {}, &never).map_err(|e| e.to_string())?;
    let diag = t0.elapsed().as_secs_f64();
    let (real_2, real_2_s, real_2_verdict) = real_car_diagnosis(2.0)?;
    let (real_10, real_10_s, _) = real_car_diagnosis(10.0)?;
    let mut m = Map::new();
    m.insert("diagnose_limit_no_torque_data_s".into(), num(real_2));
    m.insert("diagnose_limit_no_torque_s".into(), num(real_2_s));
    m.insert("diagnose_limit_no_torque_verdict".into(), json!(real_2_verdict));
    m.insert("diagnose_limit_no_torque_long_data_s".into(), num(real_10));
    m.insert("diagnose_limit_no_torque_long_s".into(), num(real_10_s));
    m.insert("fit_runs".into(), json!(recs.len()));
    m.insert("fit_data_s".into(), num(seconds));
    m.insert("fit_iteration_s".into(), num(per_iteration));
    m.insert("fit_iterations".into(), json!(res.history.len().saturating_sub(1)));
    m.insert("diagnose_s".into(), num(diag));
    m.insert("diagnose_verdict".into(), json!(d.verdict));
    Ok(m)
}

/// The default diagnosis of a car at the limit without a torque channel, as a new user runs it
/// (`synth::limit`: saturation 0.7, b = 25-35 m), on about `minutes` of 100 Hz data. Returns the
/// seconds of data, the diagnosis's wall time and its verdict.
fn real_car_diagnosis(minutes: f64) -> Result<(f64, f64, Option<&'static str>), String> {
    use crate::synth::limit;
    use std::time::Instant;
    let car = limit::data_sheet();
    let sheet = car.preset.params;
    let truth = limit::truth(&sheet, 0.7);
    let mut recs: Vec<crate::data::Recording> = Vec::new();
    let mut seconds = 0.0;
    let mut seed = 1;
    'fill: loop {
        for r in limit::logged(&truth, &[25.0, 30.0, 35.0], seed)? {
            if seconds >= 60.0 * minutes {
                break 'fill;
            }
            seconds += r.time_s[r.len() - 1] - r.time_s[0];
            recs.push(r);
        }
        seed += 1;
    }
    let t0 = Instant::now();
    let data = FitData::new(&recs).map_err(|e| e.to_string())?;
    let cfg = DiagnoseConfig {
        fit: FitConfig { free: Vec::new(), ..FitConfig::default() },
        given: Some(car.given()),
        ..DiagnoseConfig::default()
    };
    let d = diagnose::diagnose(&data, &sheet, &cfg, &mut |_| {}, &AtomicBool::new(false)).map_err(|e| e.to_string())?;
    Ok((seconds, t0.elapsed().as_secs_f64(), d.verdict))
}
