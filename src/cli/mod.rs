//! Command-line interface: every subcommand is a thin shell over a library call, so everything the
//! window does can be scripted and tested headless. Errors print one sentence to stderr and exit 1.

pub mod args;
pub mod bench;
pub mod car;
pub mod diagnose;
pub mod events;
pub mod export;
pub mod fit;
pub mod gsa;
pub mod gui;
pub mod import;
pub mod inputs;
pub mod metrics;
pub mod out;
pub mod paper;
pub mod presets;
pub mod replay;
pub mod report;
pub mod sensitivity;
pub mod simulate;
pub mod synth;
pub mod tune;
pub mod values;

use std::ffi::OsString;

use clap::{Parser, Subcommand};

use args::ModelArgs;
use gui::GuiArgs;
use paper::PaperArgs;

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
    Simulate(simulate::SimulateArgs),
    /// Open-loop replay of a recording: the recorded angle and speed drive the model.
    Replay(replay::ReplayArgs),
    /// Steering metrics of recordings.
    Metrics(metrics::MetricsArgs),
    /// The nominal metrics table at 10-50 km/h for b = 35 and 55 m (the default job).
    Paper(PaperArgs),
    /// Sensitivity table (paper Tables 6 and 8, eq. 24) from any starting preset.
    Sensitivity(sensitivity::SensitivityArgs),
    /// Guided tuning against a car's recordings: propose and apply up to N steps (Sim A, Sim B, ...).
    Tune(tune::TuneArgs),
    /// List the bundled presets.
    Presets,
    /// Benchmarks of the hot paths; prints figures.
    Bench(bench::BenchArgs),
    /// Synthetic recordings with hidden effects (test data for fit and diagnose).
    Synth(synth::SynthArgs),
    /// Time-domain fit of the model to recordings (MODEL.md §11), with confidence intervals.
    Fit(fit::FitArgs),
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
        Command::Gui(a) => gui::cmd_gui(a),
        Command::Simulate(a) => simulate::cmd_simulate(a),
        Command::Replay(a) => replay::cmd_replay(a),
        Command::Metrics(a) => metrics::cmd_metrics(a),
        Command::Paper(a) => paper::cmd_paper(a),
        Command::Presets => presets::cmd_presets(),
        Command::Sensitivity(a) => sensitivity::cmd_sensitivity(a),
        Command::Tune(a) => tune::cmd_tune(a),
        Command::Bench(a) => bench::cmd_bench(a),
        Command::Synth(a) => synth::cmd_synth(a),
        Command::Fit(a) => fit::cmd_fit(a),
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
