//! `steertune events`: the manoeuvres of ordinary drives, their validity and per-event metrics,
//! the sensor offsets of the straights; and the `--events` / `--time-range` selection the
//! reading commands share (a thin shell over `analysis::events` and `analysis::segments`).

use std::path::PathBuf;

use clap::Args;
use serde_json::{json, Map, Value};

use super::out::{metric_fields, num, opt, print_json};

use crate::analysis::events::{Event, SensorReadings, Thresholds};
use crate::analysis::segments::{self, Selection};
use crate::data::{self, Recording};
use crate::metrics::Metric;

/// The event thresholds a user is most likely to change.
#[derive(Args, Debug, Clone, Default)]
pub struct ThresholdArgs {
    /// Speed floor, km/h (default 10, 1-360): slower samples are not valid and not fitted.
    #[arg(long, value_name = "KMH", value_parser = super::values::speed_kmh)]
    pub min_speed: Option<f64>,
    /// Largest |longitudinal acceleration| of a valid event, m/s^2 (default 0.5).
    #[arg(long, value_name = "MPS2", value_parser = super::values::long_acc_mps2)]
    pub max_long_acc: Option<f64>,
    /// Any other event threshold: NAME=VALUE (e.g. detect_lat_acc_g=0.02). Repeatable.
    #[arg(long = "threshold", value_name = "NAME=VALUE")]
    pub overrides: Vec<String>,
}

impl ThresholdArgs {
    pub fn thresholds(&self) -> Result<Thresholds, String> {
        let mut th = Thresholds::default();
        if let Some(v) = self.min_speed {
            th.min_speed_kmh = v;
        }
        if let Some(v) = self.max_long_acc {
            th.max_long_acc_mps2 = v;
        }
        th.validate().map_err(|e| {
            e.replace("event threshold min_speed_kmh", "--min-speed").replace("event threshold max_long_acc_mps2", "--max-long-acc")
        })?;
        for spec in &self.overrides {
            let (name, value) = spec.split_once('=').ok_or_else(|| format!("--threshold {spec}: expected NAME=VALUE"))?;
            let v: f64 = value.trim().parse().map_err(|_| format!("--threshold {spec}: '{}' is not a number", value.trim()))?;
            th.set(name.trim(), v).map_err(|e| format!("--threshold {spec}: {e}"))?;
        }
        Ok(th)
    }
}

/// Which part of each recording a command uses.
#[derive(Args, Debug, Clone, Default)]
pub struct SelectionArgs {
    /// Use the valid manoeuvres of each recording as runs (an ordinary drive as a test session).
    #[arg(long)]
    pub events: bool,
    /// Use only START,END seconds of each recording.
    #[arg(long, value_delimiter = ',', value_name = "START,END", conflicts_with = "events")]
    pub time_range: Vec<f64>,
    #[command(flatten)]
    pub thresholds: ThresholdArgs,
}

impl SelectionArgs {
    pub fn selection(&self) -> Result<Selection, String> {
        if self.events {
            return Ok(Selection::ValidEvents);
        }
        match self.time_range.as_slice() {
            [] => Ok(Selection::Whole),
            [a, b] if a.is_finite() && b.is_finite() && a < b => Ok(Selection::TimeRange(*a, *b)),
            other => Err(format!("--time-range {other:?}: expected START,END in seconds with START < END")),
        }
    }

    /// True when the user asked for a part of the recordings.
    pub fn is_set(&self) -> bool {
        self.events || !self.time_range.is_empty()
    }

    /// The runs to use and one note per input on what was excluded and why.
    pub fn apply(&self, recs: Vec<Recording>) -> Result<(Vec<Recording>, Vec<String>), String> {
        let seg = segments::select(&recs, self.selection()?, &self.thresholds.thresholds()?)?;
        Ok((seg.recordings, seg.notes))
    }

    /// As [`Self::apply`], the notes printed to stderr.
    pub fn apply_noted(&self, recs: Vec<Recording>) -> Result<Vec<Recording>, String> {
        let (recs, notes) = self.apply(recs)?;
        for n in notes {
            eprintln!("note: {n}");
        }
        Ok(recs)
    }
}

#[derive(Args, Debug)]
pub struct EventsArgs {
    /// Recordings (canonical CSV or a supported logger export).
    #[arg(required_unless_present = "bench")]
    pub recordings: Vec<PathBuf>,
    #[command(flatten)]
    pub input: super::inputs::InputArgs,
    #[arg(long)]
    pub json: bool,
    /// Write each valid event as a canonical recording with its metric window into DIR.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub thresholds: ThresholdArgs,
    /// Instead of reading recordings: time the segmentation of one hour of driving (the figures
    /// `steertune bench` reports) and print them.
    #[arg(long, exclusive = true)]
    pub bench: bool,
}

fn readings_json(r: &SensorReadings) -> Value {
    json!({"angle_deg": opt(r.angle_deg), "lat_acc_g": opt(r.lat_acc_g), "torque_nm": opt(r.torque_nm), "torque_raw": opt(r.torque_raw), "yaw_rate_dps": opt(r.yaw_rate_dps), "samples": r.samples})
}

fn event_json(file: &str, e: &Event, m: Option<&crate::metrics::Metrics>, metrics_error: Option<&str>) -> Value {
    json!({
        "file": file,
        "index": e.index,
        "kind": e.kind.name(),
        "start_s": e.start_s,
        "end_s": e.end_s,
        "mean_speed_kmh": num(e.mean_speed_kmh),
        "min_speed_kmh": num(e.min_speed_kmh),
        "speed_variation_pct": num(e.speed_variation_pct),
        "max_long_acc_mps2": num(e.max_long_acc_mps2),
        "peak_lat_acc_g": num(e.peak_lat_acc_g),
        "lat_acc_range_g": num(e.lat_acc_range_g),
        "peak_angle_deg": num(e.peak_angle_deg),
        "peak_rate_dps": num(e.peak_rate_dps),
        "heading_change_deg": num(e.heading_change_deg),
        "lateral_offset_m": num(e.lateral_offset_m),
        "cone_distance_estimate_m": opt(e.cone_distance_estimate_m),
        "valid": e.valid && m.is_some(),
        "invalid_reason": e.invalid_reason().or_else(|| metrics_error.map(|s| format!("metrics failed: {s}"))),
        "metrics": m.map_or(Value::Null, |m| {
            Value::Object(metric_fields(m, &[Metric::Sensitivity, Metric::TorqueGradient, Metric::Range, Metric::MeanSpeed]))
        }),
    })
}

fn event_file_name(stem: &str, e: &Event) -> String {
    format!("{stem}_event{:02}_{}.csv", e.index, e.kind.name())
}

pub fn cmd_events(a: EventsArgs) -> Result<(), String> {
    if a.bench {
        for (k, v) in super::bench::figures::drive_events()? {
            println!("{k:34} {v}");
        }
        return Ok(());
    }
    let th = a.thresholds.thresholds()?;
    let mut events = Vec::new();
    let mut offsets = Map::new();
    let mut written = Vec::new();
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the output directory: {e}", dir.display()))?;
    }
    // Distinct names: the events of two drives called drive.csv never overwrite each other.
    let stems = super::out::distinct_stems(&a.recordings);
    for (path, stem) in a.recordings.iter().zip(&stems) {
        let rec = super::inputs::load_recording(path, &a.input)?;
        let file = path.display().to_string();
        let an = segments::analyse(&rec, &th)?;
        if !a.json {
            let d = &an.drive;
            println!(
                "{file}: {:.1} s, {:.1} s at or above {} km/h, {:.1} s standing; {} manoeuvre(s), {} valid",
                d.duration_s,
                d.moving_s,
                th.min_speed_kmh,
                d.standstill_s,
                d.events.len(),
                an.runs.iter().filter(|r| r.usable()).count()
            );
            if d.lat_acc_estimated {
                println!("  no lateral acceleration channel: the manoeuvres are found from v r (speed x yaw rate), and the steering sensitivity and torque gradient are unavailable");
            }
            println!(
                "  {:>3} {:19} {:>8} {:>8} {:>7} {:>6} {:>7} {:>7} {:>9} {:>8}  validity",
                "#", "kind", "start s", "end s", "v km/h", "dv %", "ay g", "deg", "SS g/100", "TG Nm/g"
            );
        }
        for r in &an.runs {
            let e = &r.event;
            if let (Some(dir), Some(_)) = (&a.out, &r.metrics) {
                let out = dir.join(event_file_name(stem, e));
                data::write_recording(&r.recording, &out).map_err(|e| e.to_string())?;
                written.push(out.display().to_string());
            }
            if a.json {
                events.push(event_json(&file, e, r.metrics.as_ref(), r.metrics_error.as_deref()));
            } else {
                let (ss, tg) = r.metrics.as_ref().map_or(("-".to_string(), "-".to_string()), |m| {
                    (
                        format!("{:.4}", m.steering_sensitivity_g_per_100deg),
                        m.torque_gradient_nm_per_g.map_or("-".into(), |g| format!("{g:.3}")),
                    )
                });
                let why = e.invalid_reason().or_else(|| r.metrics_error.clone()).unwrap_or_else(|| "valid".into());
                println!(
                    "  {:>3} {:19} {:8.2} {:8.2} {:7.1} {:6.1} {:7.3} {:7.1} {:>9} {:>8}  {why}",
                    e.index,
                    e.kind.name(),
                    e.start_s,
                    e.end_s,
                    e.mean_speed_kmh,
                    e.speed_variation_pct,
                    e.peak_lat_acc_g,
                    e.peak_angle_deg,
                    ss,
                    tg
                );
            }
        }
        let o = &an.drive.offsets;
        if !a.json {
            let fmt = |r: &SensorReadings| match (r.angle_deg, r.lat_acc_g) {
                (Some(th), Some(ay)) => {
                    let td = match (r.torque_nm, r.torque_raw) {
                        (Some(t), _) => format!(", torque {t:+.3} Nm"),
                        (None, Some(t)) => format!(", torque {t:+.1} (raw counts)"),
                        _ => String::new(),
                    };
                    let yr = r.yaw_rate_dps.map_or(String::new(), |y| format!(", yaw rate {y:+.3} deg/s"));
                    format!("angle {th:+.2} deg, ay {ay:+.4} g{td}{yr} ({} samples)", r.samples)
                }
                _ => "no samples".into(),
            };
            println!("  sensor readings at rest:          {}", fmt(&o.at_rest));
            println!("  sensor readings driving straight: {}", fmt(&o.driving_straight));
        }
        offsets.insert(file, json!({"at_rest": readings_json(&o.at_rest), "driving_straight": readings_json(&o.driving_straight)}));
    }
    if a.json {
        let v = json!({"events": events, "offsets": offsets, "written": written, "thresholds": th});
        print_json(&v);
    } else if !written.is_empty() {
        println!("{} valid event(s) written to {}", written.len(), a.out.as_ref().map_or(String::new(), |d| d.display().to_string()));
    }
    Ok(())
}
