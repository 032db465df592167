//! Command-line interface: every subcommand is a thin shell over a library call, so everything the
//! window does can be scripted and tested headless. Errors print one sentence to stderr and exit 1.

pub mod bench;
pub mod bench_mdf4;
pub mod car;
pub mod diagnose;
pub mod events;
pub mod export;
pub mod gsa;
pub mod import;
pub mod inputs;
pub mod report;
pub mod values;

use std::ffi::OsString;
use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use serde_json::{json, Value};

use crate::analysis::evaluate::{evaluate_course, evaluate_grid};
use crate::data::{self, Recording};
use crate::metrics;
use crate::model::{EffectDef, Model, Params, EFFECTS, P};
use crate::preset::{Preset, BUNDLED};
use crate::sim::{self, Course, ReplayInput, SimConfig};

#[derive(Parser, Debug)]
#[command(
    name = "steertune",
    version,
    about = "Steering-feel workbench: model, metrics, sensitivity, tuning and diagnosis for driving simulators (Katzourakis et al. 2012)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Closed-loop double lane change with the preview driver; prints the metrics.
    Simulate(SimulateArgs),
    /// Open-loop replay of a recording: the recorded angle and speed drive the model.
    Replay(ReplayArgs),
    /// Steering metrics of recordings.
    Metrics(MetricsArgs),
    /// The nominal metrics table at 10-50 km/h for b = 35 and 55 m (the default job).
    Paper(PaperArgs),
    /// Sensitivity table (paper Tables 6 and 8, eq. 24) from any starting preset.
    Sensitivity(SensitivityArgs),
    /// Guided tuning against a car's recordings: propose and apply up to N steps (Sim A, Sim B, ...).
    Tune(TuneArgs),
    /// List the bundled presets.
    Presets,
    /// Benchmarks of the hot paths; prints figures.
    Bench(bench::BenchArgs),
    /// Synthetic recordings with hidden effects (test data for fit and diagnose).
    Synth(diagnose::SynthArgs),
    /// Time-domain fit of the model to recordings (MODEL.md §11), with confidence intervals.
    Fit(diagnose::FitArgs),
    /// Which physical effect is the model missing? Ranks the candidates of MODEL.md §12.
    Diagnose(diagnose::DiagnoseArgs),
    /// Measured data (CAN log + DBC, MDF4, CSV) to canonical recordings, with the mapping proposed
    /// and checked against physics.
    Import(import::ImportArgs),
    /// Global sensitivity: Morris screening or Sobol indices of the metrics over parameter ranges (shardable).
    Gsa(gsa::GsaArgs),
    /// A preset from a car's data sheet: every parameter filled, with provenance and derived quantities.
    Car(car::CarArgs),
    /// One self-contained HTML report of a car against the model (figures, RMS tables, diagnosis, tuning, cars side by side).
    Report(report::ReportArgs),
    /// One view's figure as SVG, PNG or CSV (time-series, loops, metrics-vs-speed, assist-map, course).
    Plot(report::PlotArgs),
    /// Open the workbench window (the default without a subcommand, when built with `gui`).
    Gui(GuiArgs),
    /// Write an FMI 2.0 co-simulation FMU of the model with a preset (for a driving simulator).
    ExportFmu(export::ExportFmuArgs),
    /// Write the parameters for another tool: a Simulink script, preset JSON or a flat table.
    Export(export::ExportArgs),
    /// The steering manoeuvres of ordinary drives: kind, speed, validity, per-event metrics, offsets.
    Events(events::EventsArgs),
}

/// Parameter and effect overrides shared by every command that builds a model.
#[derive(Args, Debug, Clone, Default)]
pub struct ModelArgs {
    /// Preset name (see `steertune presets`) or path to a preset .json.
    #[arg(long, default_value = "paper-nominal")]
    pub preset: String,
    /// Switch an effect on: NAME:PARAM=VALUE (or NAME=VALUE for a one-parameter effect). Repeatable.
    #[arg(long = "effect", value_name = "NAME:PARAM=VALUE")]
    pub effects: Vec<String>,
    /// Override any parameter: PARAM=VALUE (SI units). Repeatable.
    #[arg(long = "set", value_name = "PARAM=VALUE")]
    pub sets: Vec<String>,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Test speed, km/h (1-360).
    #[arg(long, value_parser = values::speed_kmh)]
    pub speed: f64,
    /// Cone distance b, m (5-500).
    #[arg(long, value_parser = values::cone_distance_m)]
    pub cone_distance: f64,
    /// Cone offset a, m (0-20).
    #[arg(long, default_value_t = 3.0, value_parser = values::cone_offset_m)]
    pub cone_offset: f64,
    /// Write the run as a canonical recording with the course columns.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Largest integration step, s (1e-5 to 1).
    #[arg(long, default_value_t = SimConfig::default().dt, value_parser = values::step_s)]
    pub dt: f64,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ReplayArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    pub recording: PathBuf,
    #[command(flatten)]
    pub input: inputs::InputArgs,
    #[arg(long)]
    pub out: PathBuf,
    /// Cut-off of the zero-phase smoothing of the recorded angle, Hz (0 = none, at most 1000).
    #[arg(long, default_value_t = sim::replay::ANGLE_SMOOTHING_HZ, value_parser = values::smoothing_hz)]
    pub smoothing_hz: f64,
}

#[derive(Args, Debug)]
pub struct MetricsArgs {
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub input: inputs::InputArgs,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub select: events::SelectionArgs,
}

#[derive(Args, Debug)]
pub struct PaperArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct SensitivityArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Cone distances b, m (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "35,55", value_parser = values::cone_distance_m)]
    pub cone_distance: Vec<f64>,
    /// Test speeds, km/h (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "10,20,30,40,50", value_parser = values::speed_kmh)]
    pub speeds: Vec<f64>,
    /// Write Table 8 (every row) as CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct TuneArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Recordings of one car.
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    #[command(flatten)]
    pub input: inputs::InputArgs,
    /// Proposed steps to apply (at most 100).
    #[arg(long, default_value_t = 2, value_parser = values::tune_steps)]
    pub steps: usize,
    /// Write the final step as a preset.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub select: events::SelectionArgs,
}

#[derive(Args, Debug, Default)]
pub struct GuiArgs {
    /// Recordings or folders to open (instead of the last session's runs).
    pub files: Vec<PathBuf>,
    #[command(flatten)]
    pub input: inputs::InputArgs,
}

/// Entry point: returns the process exit code.
pub fn main_with_args<I, T>(args: I) -> i32
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            // A value refused by a range parser (`values`): its one sentence, without clap's
            // "For more information" footer.
            if e.kind() == clap::error::ErrorKind::ValueValidation {
                let text = e.render().to_string();
                eprintln!("{}", text.lines().next().unwrap_or("error: invalid value"));
                return 2;
            }
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match run(cli) {
        Ok(()) => 0,
        Err(msg) => {
            eprintln!("error: {msg}");
            1
        }
    }
}

pub fn run(cli: Cli) -> Result<(), String> {
    // No subcommand: the window when it is built in, else the paper's nominal table.
    let default = if cfg!(feature = "gui") {
        Command::Gui(GuiArgs::default())
    } else {
        Command::Paper(PaperArgs { model: ModelArgs { preset: "paper-nominal".into(), ..Default::default() }, json: false })
    };
    match cli.command.unwrap_or(default) {
        Command::Gui(a) => cmd_gui(a),
        Command::Simulate(a) => cmd_simulate(a),
        Command::Replay(a) => cmd_replay(a),
        Command::Metrics(a) => cmd_metrics(a),
        Command::Paper(a) => cmd_paper(a),
        Command::Presets => {
            for (name, text) in BUNDLED {
                let (p, _) = Preset::parse(text, name).map_err(|e| e.to_string())?;
                println!("{name:18} {}", p.description);
            }
            Ok(())
        }
        Command::Sensitivity(a) => cmd_sensitivity(a),
        Command::Tune(a) => cmd_tune(a),
        Command::Bench(a) => bench::cmd_bench(a),
        Command::Synth(a) => diagnose::cmd_synth(a),
        Command::Fit(a) => diagnose::cmd_fit(a),
        Command::Diagnose(a) => diagnose::cmd_diagnose(a),
        Command::Import(a) => import::cmd_import(a),
        Command::Gsa(a) => gsa::cmd_gsa(a),
        Command::ExportFmu(a) => export::cmd_export_fmu(a),
        Command::Export(a) => export::cmd_export(a),
        Command::Events(a) => events::cmd_events(a),
        Command::Car(a) => car::cmd_car(a),
        Command::Report(a) => report::cmd_report(a),
        Command::Plot(a) => report::cmd_plot(a),
    }
}

/// Resolve a preset and apply `--effect` and `--set` overrides; warnings go to stderr.
pub fn build_params(a: &ModelArgs) -> Result<(Preset, Params), String> {
    let (preset, warnings) = Preset::resolve(&a.preset).map_err(|e| e.to_string())?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    let mut p = preset.params;
    for spec in &a.effects {
        apply_effect(&mut p, spec)?;
    }
    for spec in &a.sets {
        let (name, value) = spec.split_once('=').ok_or_else(|| format!("--set {spec}: expected PARAM=VALUE"))?;
        let id = P::from_name(name.trim()).ok_or_else(|| format!("--set {spec}: unknown parameter '{}'", name.trim()))?;
        p[id] = parse_number(value, &format!("--set {spec}"))?;
    }
    p.validate().map_err(|e| e.to_string())?;
    Ok((preset, p))
}

/// `NAME:PARAM=VALUE` or `NAME=VALUE` (one-parameter effects).
pub fn apply_effect(p: &mut Params, spec: &str) -> Result<(), String> {
    let ctx = format!("--effect {spec}");
    let (lhs, value) = spec.split_once('=').ok_or_else(|| format!("{ctx}: expected NAME:PARAM=VALUE"))?;
    let (ename, pname) = match lhs.split_once(':') {
        Some((e, q)) => (e.trim(), Some(q.trim())),
        None => (lhs.trim(), None),
    };
    let e = EffectDef::by_name(ename).ok_or_else(|| {
        format!("{ctx}: unknown effect '{ename}' (known: {})", EFFECTS.iter().map(|e| e.name).collect::<Vec<_>>().join(", "))
    })?;
    let id = match pname {
        Some(q) => *e.params.iter().find(|p| p.name() == q).ok_or_else(|| {
            format!(
                "{ctx}: effect {ename} has no parameter '{q}' (it has: {})",
                e.params.iter().map(|p| p.name()).collect::<Vec<_>>().join(", ")
            )
        })?,
        None if e.params.len() == 1 => e.params[0],
        None => return Err(format!("{ctx}: effect {ename} has several parameters; name one as {ename}:PARAM=VALUE")),
    };
    p[id] = parse_number(value, &ctx)?;
    Ok(())
}

fn parse_number(s: &str, ctx: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("{ctx}: '{}' is not a finite number", s.trim())),
    }
}

fn print_json(v: &Value) {
    println!("{}", serde_json::to_string_pretty(v).expect("serialisable"));
}

fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, |x| json!(x))
}

fn cmd_simulate(a: SimulateArgs) -> Result<(), String> {
    let (preset, p) = build_params(&a.model)?;
    let course = Course::new(a.cone_offset, a.cone_distance);
    let cfg = SimConfig { dt: a.dt };
    let (r, run) = evaluate_course(&p, &course, a.speed, &cfg)?;
    if let Some(out) = &a.out {
        let rec = run.to_recording(&preset.name);
        data::write_recording(&rec, out).map_err(|e| e.to_string())?;
    }
    let m = &r.metrics;
    if a.json {
        print_json(&json!({
            "steering_sensitivity_g_per_100deg": m.steering_sensitivity_g_per_100deg,
            "torque_gradient_nm_per_g": opt(m.torque_gradient_nm_per_g),
            "lat_acc_range_g": m.lat_acc_range_g,
            "mean_speed_kmh": m.mean_speed_kmh,
            "max_driver_torque_nm": opt(m.max_driver_torque_nm),
            "max_path_error_m": r.max_path_error_m,
            "max_steer_rate_dps": r.max_steer_rate_dps,
            "sensitivity_correlation": m.sensitivity_correlation,
            "torque_correlation": opt(m.torque_correlation),
            "hysteresis_area_nm_g": opt(m.hysteresis.map(|h| h.area_nm_g)),
            "hysteresis_width_nm": opt(m.hysteresis.map(|h| h.width_at_zero_ay_nm)),
        }));
    } else {
        println!("{} at {} km/h, a = {} m, b = {} m", preset.name, a.speed, a.cone_offset, a.cone_distance);
        println!("  steering sensitivity  {:8.4} g/100deg  (r = {:.3})", m.steering_sensitivity_g_per_100deg, m.sensitivity_correlation);
        if let (Some(g), Some(c)) = (m.torque_gradient_nm_per_g, m.torque_correlation) {
            println!("  torque gradient       {g:8.3} Nm/g      (r = {c:.3})");
        }
        println!("  lat. acc. range       {:8.4} g", m.lat_acc_range_g);
        if let Some(t) = m.max_driver_torque_nm {
            println!("  max driver torque     {t:8.3} Nm");
        }
        if let Some(h) = m.hysteresis {
            println!("  torque loop           area {:.3} Nm g, width at ay = 0 {:.3} Nm", h.area_nm_g, h.width_at_zero_ay_nm);
        }
        println!("  max path error        {:8.3} m, max steering rate {:.0} deg/s", r.max_path_error_m, r.max_steer_rate_dps);
    }
    Ok(())
}

fn cmd_replay(a: ReplayArgs) -> Result<(), String> {
    let (_, p) = build_params(&a.model)?;
    let rec = inputs::load_recording(&a.recording, &a.input)?;
    let input = ReplayInput::from_recording(&rec, a.smoothing_hz).map_err(|e| e.to_string())?;
    if input.resampled {
        eprintln!("note: {} is not uniformly sampled; it was resampled to a uniform grid for the replay", rec.source);
    }
    let model = Model::new(&p).map_err(|e| e.to_string())?;
    let out = sim::replay(&model, &input).map_err(|e| format!("{}: {e}", rec.source))?;
    let mut s = String::from("time_s,lat_acc_g,steer_torque_nm,wheel_angle_deg,yaw_rate_dps\n");
    for i in 0..out.t.len() {
        s.push_str(&format!(
            "{},{},{},{},{}\n",
            out.t[i],
            out.lat_acc[i] / crate::model::G,
            out.torque[i],
            out.wheel_angle[i].to_degrees(),
            out.yaw_rate[i].to_degrees()
        ));
    }
    data::atomic::atomic_write(&a.out, s.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", a.out.display()))
}

fn cmd_metrics(a: MetricsArgs) -> Result<(), String> {
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    for f in &a.files {
        let runs =
            inputs::load_recording(f, &a.input)
                .and_then(|rec| if a.select.is_set() { a.select.apply_noted(vec![rec]) } else { Ok(vec![rec]) });
        match runs {
            Ok(runs) => {
                for rec in runs {
                    let label = if a.select.is_set() { rec.source.clone() } else { f.display().to_string() };
                    match metrics::of_recording(&rec) {
                        Ok(m) => rows.push((label, m)),
                        Err(e) => failures.push(e.to_string()),
                    }
                }
            }
            Err(e) => failures.push(e),
        }
    }
    if a.json {
        let arr: Vec<Value> = rows
            .iter()
            .map(|(f, m)| {
                json!({"file": f,
                    "steering_sensitivity_g_per_100deg": m.steering_sensitivity_g_per_100deg,
                    "torque_gradient_nm_per_g": opt(m.torque_gradient_nm_per_g),
                    "lat_acc_range_g": m.lat_acc_range_g,
                    "mean_speed_kmh": m.mean_speed_kmh,
                    "sensitivity_correlation": m.sensitivity_correlation,
                    "torque_correlation": opt(m.torque_correlation),
                    "max_driver_torque_nm": opt(m.max_driver_torque_nm),
                    "hysteresis_area_nm_g": opt(m.hysteresis.map(|h| h.area_nm_g)),
                    "hysteresis_width_nm": opt(m.hysteresis.map(|h| h.width_at_zero_ay_nm)),
                    "usable_for_fits": m.usable_for_fits})
            })
            .collect();
        print_json(&Value::Array(arr));
    } else {
        println!("{:40} {:>9} {:>9} {:>8} {:>8}", "file", "SS g/100", "TG Nm/g", "ay rng g", "v km/h");
        for (f, m) in &rows {
            let tg = m.torque_gradient_nm_per_g.map_or("no torque".to_string(), |g| format!("{g:.3}"));
            println!("{:40} {:9.4} {:>9} {:8.4} {:8.1}", f, m.steering_sensitivity_g_per_100deg, tg, m.lat_acc_range_g, m.mean_speed_kmh);
        }
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(failures.join("; "))
    }
}

/// Paper values beside ours: max driver torque at 10 and 50 km/h, b = 35 (section 4.2).
const PAPER_MAX_TORQUE: [(f64, f64); 2] = [(10.0, 1.35), (50.0, 2.96)];

fn cmd_paper(a: PaperArgs) -> Result<(), String> {
    let (preset, p) = build_params(&a.model)?;
    let speeds = [10.0, 20.0, 30.0, 40.0, 50.0];
    let rows = evaluate_grid(&p, 3.0, &[35.0, 55.0], &speeds, &SimConfig::default())?;
    if a.json {
        print_json(&serde_json::to_value(&rows).expect("serialisable"));
        return Ok(());
    }
    println!("{}: closed-loop double lane change, a = 3 m", preset.name);
    println!("| b (m) | speed (km/h) | steering sensitivity (g/100deg) | torque gradient (Nm/g) | lat. acc. range (g) | max driver torque (Nm) | paper max torque (Nm) | max path error (m) |");
    println!("|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let m = &r.metrics;
        let paper = PAPER_MAX_TORQUE
            .iter()
            .find(|(v, _)| *v == r.speed_kmh && r.cone_distance_m == 35.0)
            .map_or("".to_string(), |(_, t)| format!("{t:.2}"));
        println!(
            "| {} | {} | {:.4} | {:.3} | {:.4} | {:.3} | {} | {:.3} |",
            r.cone_distance_m,
            r.speed_kmh,
            m.steering_sensitivity_g_per_100deg,
            m.torque_gradient_nm_per_g.unwrap_or(f64::NAN),
            m.lat_acc_range_g,
            m.max_driver_torque_nm.unwrap_or(f64::NAN),
            paper,
            r.max_path_error_m
        );
    }
    Ok(())
}

fn cmd_sensitivity(a: SensitivityArgs) -> Result<(), String> {
    use crate::analysis::sensitivity::{run_sweep, SweepConfig};
    let (preset, p) = build_params(&a.model)?;
    let cfg = SweepConfig { speeds_kmh: a.speeds.clone(), cone_distances_m: a.cone_distance.clone(), ..SweepConfig::default() };
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let show = !a.json && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let table = run_sweep(
        &p,
        &cfg,
        &|done, total| {
            if show && (done % 20 == 0 || done == total) {
                eprint!("\r{done}/{total} runs");
            }
        },
        &cancel,
    )
    .map_err(|e| e.to_string())?;
    if show {
        eprintln!();
    }
    if let Some(out) = &a.out {
        data::atomic::atomic_write(out, table.to_csv().as_bytes()).map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
    }
    if a.json {
        let nominal: Vec<Value> = table
            .nominal
            .iter()
            .map(|r| {
                json!({"speed_kmh": r.speed_kmh, "cone_distance_m": r.cone_distance_m,
                "steering_sensitivity_g_per_100deg": r.metrics.steering_sensitivity_g_per_100deg,
                "torque_gradient_nm_per_g": opt(r.metrics.torque_gradient_nm_per_g),
                "lat_acc_range_g": r.metrics.lat_acc_range_g,
                "max_driver_torque_nm": opt(r.metrics.max_driver_torque_nm)})
            })
            .collect();
        print_json(&json!({"preset": preset.name, "nominal": nominal, "rows": table.rows, "elapsed_s": table.elapsed_s}));
    } else {
        println!("{}: {} runs in {:.2} s", preset.name, table.nominal.len() + table.rows.len(), table.elapsed_s);
        for &b in &a.cone_distance {
            println!("\n{}", table.table6_markdown(b));
        }
    }
    Ok(())
}

fn cmd_tune(a: TuneArgs) -> Result<(), String> {
    use crate::analysis::tune::{auto_tune, car_runs};
    let (preset, p) = build_params(&a.model)?;
    let mut recs: Vec<Recording> = inputs::load_recordings(&a.recordings, &a.input)?;
    if a.select.is_set() {
        recs = a.select.apply_noted(recs)?;
    }
    let (runs, notes) = car_runs(&recs)?;
    for n in notes {
        eprintln!("note: {n}");
    }
    let tuned = auto_tune(&p, &runs, a.steps, &SimConfig::default())?;
    let steps = &tuned.steps;
    let last = steps.last().expect("at least the start step");
    if let Some(out) = &a.out {
        let mut pr = Preset::new(
            &format!("{}-tuned", preset.name),
            &format!("{} tuned in {} step(s) against {} run(s)", preset.name, steps.len() - 1, runs.len()),
            last.params,
        );
        pr.provenance.insert("tuned_from".into(), json!(preset.name));
        pr.provenance.insert("recordings".into(), json!(runs.iter().map(|r| r.source.clone()).collect::<Vec<_>>()));
        pr.provenance
            .insert("steps".into(), json!(steps.iter().map(|s| json!({"name": s.name, "changes": s.changes})).collect::<Vec<_>>()));
        pr.save(out).map_err(|e| e.to_string())?;
    }
    if a.json {
        let v: Vec<Value> =
            steps.iter().map(|s| json!({"name": s.name, "changes": s.changes, "rms": s.rms.named(), "reasons": s.reasons})).collect();
        print_json(&json!({"steps": v, "stopped": tuned.stopped}));
    } else {
        for s in steps {
            let rms: Vec<String> = s.rms.named().iter().map(|(k, v)| format!("{k} {v:.4}")).collect();
            println!("{}: RMS {}", s.name, rms.join(", "));
            for r in &s.reasons {
                println!("    {r}");
            }
        }
        if let Some(why) = &tuned.stopped {
            println!("{why}");
        }
    }
    Ok(())
}

#[cfg(feature = "gui")]
fn cmd_gui(a: GuiArgs) -> Result<(), String> {
    crate::app::run(a.files)
}

#[cfg(not(feature = "gui"))]
fn cmd_gui(_: GuiArgs) -> Result<(), String> {
    Err("this steertune was built without the window (cargo feature `gui`); rebuild with default features, or use the subcommands (steertune --help)".into())
}
