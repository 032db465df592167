//! Output shared by the commands: the one `print_json`, JSON numbers (null for NaN and absent
//! values), the flat metrics object and the RMS errors of fits (`analysis::fit::Rms`).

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
        println!("  {:24} {:>12.6} {unit:8} {}", h.name, h.value, h.reason);
    }
    for q in &res.priors {
        println!("  prior: {} = {:.6} +- {:.6} (its reading while driving straight)", q.name, q.mean, q.sd);
    }
}
