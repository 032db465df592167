//! Output shared by the commands: the one `print_json`, JSON numbers (null for NaN and absent
//! values), the flat metrics object and the RMS errors of fits (`analysis::fit::Rms`).

use serde_json::{json, Map, Value};

use crate::analysis::fit::{FitResult, Rms};
use crate::metrics::Metrics;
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
pub fn metrics_json(m: &Metrics) -> Map<String, Value> {
    let mut o = Map::new();
    o.insert("steering_sensitivity_g_per_100deg".into(), json!(m.steering_sensitivity_g_per_100deg));
    o.insert("torque_gradient_nm_per_g".into(), opt(m.torque_gradient_nm_per_g));
    o.insert("lat_acc_range_g".into(), json!(m.lat_acc_range_g));
    o.insert("mean_speed_kmh".into(), json!(m.mean_speed_kmh));
    o.insert("max_driver_torque_nm".into(), opt(m.max_driver_torque_nm));
    o.insert("sensitivity_correlation".into(), json!(m.sensitivity_correlation));
    o.insert("torque_correlation".into(), opt(m.torque_correlation));
    o.insert("hysteresis_area_nm_g".into(), opt(m.hysteresis.map(|h| h.area_nm_g)));
    o.insert("hysteresis_width_nm".into(), opt(m.hysteresis.map(|h| h.width_at_zero_ay_nm)));
    o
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
