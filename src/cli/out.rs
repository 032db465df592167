//! Output shared by the commands: the one `print_json`, JSON numbers (null for NaN and absent
//! values), the flat metrics object and the RMS errors of fits (`analysis::fit::Rms`).

use std::path::{Path, PathBuf};

use serde_json::{json, Map, Value};

use crate::analysis::fit::{FitResult, Rms};
use crate::metrics::{Metric, Metrics};
use crate::model::P;

/// Pretty JSON on stdout.
pub fn print_json(v: &Value) {
    match serde_json::to_string_pretty(v) {
        Ok(s) => println!("{s}"),
        Err(e) => eprintln!("error: cannot format the result as JSON: {e}"),
    }
}

/// A finite number, or null (JSON has no NaN).
pub fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// An optional number, null when absent.
pub fn opt(v: Option<f64>) -> Value {
    v.map_or(Value::Null, num)
}

/// The metrics of `simulate --json` and `metrics --json`: flat, the torque loop as two keys.
/// Written out because `Metrics`'s serde form nests the loop and adds `samples`.
/// `which` metrics of a run as JSON fields by their keys in `metrics::METRICS` (null when the run
/// has none).
pub fn metric_fields(m: &Metrics, which: &[Metric]) -> Map<String, Value> {
    which.iter().map(|k| (k.def().key.to_string(), k.of(m).filter(|v| v.is_finite()).map_or(Value::Null, |v| json!(v)))).collect()
}

/// Every metric of a run (`Metrics`' serde form: the whole metric table, then the sample count and
/// whether the run counts in fits over speed).
pub fn metrics_json(m: &Metrics) -> Map<String, Value> {
    match serde_json::to_value(m) {
        Ok(Value::Object(o)) => o,
        _ => unreachable!("Metrics serialises as a map of numbers"),
    }
}

/// RMS errors of a fit; `yaw_rate_dps` only when the runs have a yaw rate.
pub fn rms_json(r: &Rms) -> Value {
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

pub fn fmt_rms(r: &Rms) -> String {
    r.short()
}

/// The parameters a fit held and why, and the priors from the straights (text output).
pub fn print_held(res: &FitResult) {
    for h in &res.held {
        let unit = P::from_name(h.name).map_or("", |p| p.def().unit);
        // The command line's own advice; the library's reason is worded for every front end.
        let advice = if h.reason.starts_with("held at the data-sheet value") { " (free it by name with --free to fit it)" } else { "" };
        println!("  {:24} {:>12.6} {unit:8} {}{advice}", h.name, h.value, h.reason);
    }
    for q in &res.priors {
        println!("  prior: {} = {:.6} +- {:.6} (its reading while driving straight)", q.name, q.mean, q.sd);
    }
}

/// One output stem per input, distinct: the file's stem (`log`), and where two inputs share it the
/// folders above it joined in (`day1_log`, `day2_log`), then a counter, so no output of one
/// command overwrites another's (`import a/x.csv b/x.csv --out DIR`, `x.csv` beside `x.txt`).
pub fn distinct_stems(paths: &[PathBuf]) -> Vec<String> {
    let part = |p: &Path, depth: usize| -> String {
        let mut names: Vec<String> = p.file_stem().map(|s| s.to_string_lossy().into_owned()).into_iter().collect();
        let mut up = p.parent();
        for _ in 0..depth {
            let Some(d) = up else { break };
            if let Some(n) = d.file_name() {
                names.insert(0, n.to_string_lossy().into_owned());
            }
            up = d.parent();
        }
        let joined = names.join("_");
        if joined.is_empty() {
            "recording".into()
        } else {
            joined
        }
    };
    let mut stems: Vec<String> = paths.iter().map(|p| part(p, 0)).collect();
    for depth in 1..=4 {
        let clashing: Vec<usize> = (0..stems.len()).filter(|&i| stems.iter().filter(|s| **s == stems[i]).count() > 1).collect();
        if clashing.is_empty() {
            return stems;
        }
        for i in clashing {
            stems[i] = part(&paths[i], depth);
        }
    }
    // Still equal (the same names all the way up, or x.csv beside x.txt): number them.
    let mut seen: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for s in &mut stems {
        let n = seen.entry(s.clone()).or_insert(0);
        *n += 1;
        if *n > 1 {
            *s = format!("{s}_{n}");
        }
    }
    stems
}
