//! The report as one self-contained HTML file: inline CSS and SVG, no scripts, fonts or images
//! from elsewhere, so it opens offline and prints from a browser (A4 and Letter: the page box is
//! left to the printer, figures scale to the text width and are kept whole on a page).
//!
//! Every number cell carries its full-precision value in `data-value` (and what it is in
//! `data-key`), so a reader or a test can check it against the library result it came from.

use std::fmt::Write;

use crate::analysis::diagnose;
use crate::analysis::fit::Rms;
use crate::metrics::Metric;
use crate::model::{tyre, EFFECTS, PARAMS};
use crate::plot::svg::{self, esc, SvgOptions};

use super::Report;

const CSS: &str = r#"
body{font-family:"DejaVu Sans",Helvetica,Arial,sans-serif;font-size:10.5pt;color:#222;max-width:190mm;margin:12px auto;padding:0 8px;line-height:1.35}
h1{font-size:17pt;margin:0 0 4px}h2{font-size:13pt;border-bottom:1px solid #bbb;margin-top:22px;padding-bottom:2px}h3{font-size:11pt;margin:14px 0 4px}
.meta{color:#555;margin:0 0 10px}table{border-collapse:collapse;margin:6px 0;font-size:9pt;width:100%}
th,td{border:1px solid #ccc;padding:2px 5px;text-align:left;vertical-align:top}td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
th{background:#f0f0f0}tr{break-inside:avoid}figure{margin:10px 0 16px;break-inside:avoid;page-break-inside:avoid}
figure svg{width:100%;height:auto;display:block}figcaption{font-size:9pt;color:#444;margin-top:3px}
.warn{color:#a06000}.bad{color:#b02020}.good{color:#2a7a2a}.small{font-size:8.5pt;color:#555}
section{break-before:auto}h2{break-after:avoid}
@page{margin:14mm 12mm}
@media print{body{max-width:none;margin:0;padding:0}a{color:inherit;text-decoration:none}}
"#;

/// A number cell with its full value.
fn num(key: &str, v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!(r#"<td class="n" data-key="{}" data-value="{v}">{v:.decimals$}</td>"#, esc(key))
    } else {
        r#"<td class="n">—</td>"#.into()
    }
}

fn opt_num(key: &str, v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| r#"<td class="n">—</td>"#.into(), |v| num(key, v, decimals))
}

fn text(t: &str) -> String {
    format!("<td>{}</td>", esc(t))
}

/// The whole document.
pub fn render(r: &Report) -> String {
    let mut h = String::with_capacity(1 << 20);
    let _ = write!(
        h,
        r#"<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"/><meta name="viewport" content="width=device-width, initial-scale=1"/><meta name="generator" content="SteerTune {v}"/><title>{t}</title><style>{CSS}</style></head><body>"#,
        v = env!("CARGO_PKG_VERSION"),
        t = esc(&r.title)
    );
    let _ = write!(
        h,
        r#"<h1>{}</h1><p class="meta">SteerTune {} · car <b>{}</b> · preset <b>{}</b> · {} recording(s) · the method of Katzourakis et al. (2012): single-track vehicle + EPS model, preview driver, the paper's steering metrics.</p>"#,
        esc(&r.title),
        env!("CARGO_PKG_VERSION"),
        esc(&r.car),
        esc(&r.preset.name),
        r.recordings.len()
    );
    car_section(&mut h, r);
    recordings_section(&mut h, r);
    if let Some(f) = &r.fit {
        fit_section(&mut h, f);
    }
    figures_section(
        &mut h,
        r,
        &["time-series", "residuals", "loops", "metrics-vs-speed", "assist-map", "course"],
        "section-figures",
        "The paper's figures for this car against the model",
    );
    h.push_str("</section>");
    rms_section(&mut h, r);
    if let Some(d) = &r.diagnosis {
        diagnosis_section(&mut h, d);
    }
    if let Some(t) = &r.tuning {
        tuning_section(&mut h, t);
    }
    if r.compare.len() > 1 {
        compare_section(&mut h, r);
    }
    h.push_str("</body></html>\n");
    h
}

/// A JSON value as HTML: text as it is, objects as key/value tables, lists one per line; deeper
/// than four levels as compact JSON.
fn value_html(v: &serde_json::Value, depth: usize) -> String {
    use serde_json::Value;
    match v {
        Value::String(s) => esc(s),
        Value::Null => "—".into(),
        Value::Object(m) if depth < 4 && !m.is_empty() => {
            let rows: String =
                m.iter().map(|(k, v)| format!("<tr><td>{}</td><td>{}</td></tr>", esc(k), value_html(v, depth + 1))).collect();
            format!("<table>{rows}</table>")
        }
        Value::Array(a) if depth < 4 && !a.is_empty() => a.iter().map(|v| value_html(v, depth + 1)).collect::<Vec<_>>().join("<br/>"),
        other => esc(&other.to_string()),
    }
}

/// The fit with validation, as the car flow ran it: the split, training and validation errors of
/// every signal (the yaw rate among them), the fitted parameters with their intervals, the held
/// ones with why, and the sensors' zero points.
fn fit_section(h: &mut String, f: &serde_json::Value) {
    let s = |v: &serde_json::Value| v.as_str().unwrap_or("").to_string();
    let _ = write!(h, r#"<section id="section-fit"><h2>Fit with validation</h2><p>{}.</p>"#, esc(&s(&f["what"])));
    h.push_str(r#"<table id="fit-rms"><tr><th>signal (2 Hz)</th><th>training RMS</th><th>validation RMS</th><th>unit</th></tr>"#);
    for (name, key, unit, d) in
        [("lateral acceleration", "lat_acc_g", "g", 4), ("driver torque", "torque_nm", "Nm", 3), ("yaw rate", "yaw_rate_dps", "deg/s", 3)]
    {
        let cell = |set: &str| match f[set][key].as_f64() {
            Some(v) => format!("<td>{v:.d$}</td>"),
            None => "<td>— not measured</td>".into(),
        };
        let _ = write!(h, "<tr><td>{name}</td>{}{}<td>{unit}</td></tr>", cell("training_rms"), cell("validation_rms"));
    }
    h.push_str("</table>");
    let params = |h: &mut String, title: &str, id: &str, list: &serde_json::Value| {
        let Some(items) = list.as_array().filter(|a| !a.is_empty()) else { return };
        let _ =
            write!(h, r#"<h3>{title}</h3><table id="{id}"><tr><th>parameter</th><th>start</th><th>fitted</th><th>95 % interval</th></tr>"#);
        for p in items {
            let ci = p["ci95"].as_array().map_or("— not determined by these data".to_string(), |c| {
                format!("{:.5} to {:.5}", c[0].as_f64().unwrap_or(f64::NAN), c[1].as_f64().unwrap_or(f64::NAN))
            });
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{:.5}</td><td>{:.5}</td><td>{ci}</td></tr>",
                esc(&s(&p["name"])),
                p["start"].as_f64().unwrap_or(f64::NAN),
                p["value"].as_f64().unwrap_or(f64::NAN)
            );
        }
        h.push_str("</table>");
    };
    params(h, "Fitted parameters", "fit-params", &f["fitted"]);
    params(h, "Zero points (sensor calibration)", "fit-zero-points", &f["zero_points"]);
    if let Some(held) = f["held"].as_array().filter(|a| !a.is_empty()) {
        h.push_str(r#"<h3>Held, and why</h3><table id="fit-held"><tr><th>parameter</th><th>value</th><th>why</th></tr>"#);
        for p in held {
            let _ = write!(
                h,
                "<tr><td>{}</td><td>{:.5}</td><td>{}</td></tr>",
                esc(&s(&p["name"])),
                p["value"].as_f64().unwrap_or(f64::NAN),
                esc(&s(&p["reason"]))
            );
        }
        h.push_str("</table>");
    }
    h.push_str("</section>");
}

fn car_section(h: &mut String, r: &Report) {
    let p = &r.params;
    let _ = write!(
        h,
        r#"<section id="section-car"><h2>Car and preset</h2><p><b>{}</b>: {}</p>"#,
        esc(&r.preset.name),
        esc(&r.preset.description)
    );
    if !r.preset.provenance.is_empty() {
        h.push_str("<h3>Provenance</h3><table><tr><th>key</th><th>value</th></tr>");
        // Nested provenance (a data sheet's reasons, a fit's record) as nested tables, not JSON.
        for (k, v) in &r.preset.provenance {
            let _ = write!(h, "<tr>{}<td>{}</td></tr>", text(k), value_html(v, 0));
        }
        h.push_str("</table>");
    }
    // Derived quantities of eqs. 6-8 (axle loads, cornering stiffness), from the model's own functions.
    let (fzf, fzr) = tyre::axle_loads(p);
    let (cf, cr) = tyre::cornering_stiffness(p);
    let (cfe, cre) = tyre::effective_cornering_stiffness(p);
    h.push_str(r#"<h3>Derived quantities</h3><table id="derived"><tr><th>quantity</th><th>front</th><th>rear</th><th>unit</th></tr>"#);
    let _ = write!(
        h,
        "<tr><td>static axle load (eqs. 6-7)</td>{}{}<td>N</td></tr>",
        num("axle_load_front", fzf, 0),
        num("axle_load_rear", fzr, 0)
    );
    let _ = write!(
        h,
        "<tr><td>cornering stiffness (eq. 8)</td>{}{}<td>N/rad</td></tr>",
        num("cornering_stiffness_front", cf, 0),
        num("cornering_stiffness_rear", cr, 0)
    );
    let _ = write!(
        h,
        "<tr><td>cornering stiffness with axle balance</td>{}{}<td>N/rad</td></tr></table>",
        num("effective_cornering_stiffness_front", cfe, 0),
        num("effective_cornering_stiffness_rear", cre, 0)
    );
    h.push_str(r#"<h3>Parameters</h3><table id="parameters"><tr><th>group</th><th>parameter</th><th>symbol</th><th>value</th><th>unit</th><th>preset</th><th>meaning</th></tr>"#);
    for d in PARAMS {
        let v = p[d.id];
        let base = r.preset.params[d.id];
        // Effect parameters at zero are off: listed under Effects instead of filling the table.
        if EFFECTS.iter().any(|e| e.params.contains(&d.id)) && v == 0.0 && base == 0.0 {
            continue;
        }
        let changed = if v != base { " class=\"warn\"" } else { "" };
        let _ = write!(
            h,
            "<tr{changed}>{}{}{}{}{}{}{}</tr>",
            text(d.group.label()),
            text(d.name),
            text(d.symbol),
            num(&format!("param.{}", d.name), v, 4),
            text(d.unit),
            num(&format!("preset.{}", d.name), base, 4),
            text(d.meaning)
        );
    }
    h.push_str("</table>");
    let on: Vec<&str> = EFFECTS.iter().filter(|e| e.is_on(p)).map(|e| e.name).collect();
    let _ = write!(
        h,
        "<p>Effects beyond the paper's model switched on: <b>{}</b>.</p></section>",
        if on.is_empty() { "none".to_string() } else { esc(&on.join(", ")) }
    );
}

fn recordings_section(h: &mut String, r: &Report) {
    h.push_str(r#"<section id="section-recordings"><h2>Recordings used</h2><table id="recordings"><tr><th>file</th><th>b (m)</th><th>mean speed (km/h)</th><th>samples in window</th><th>SS (g/100°)</th><th>TG (Nm/g)</th><th>ay range (g)</th><th>validity</th></tr>"#);
    for (i, e) in r.recordings.iter().enumerate() {
        let k = |what: &str| format!("rec{i}.{what}");
        let validity = match (&e.metrics, e.used) {
            (Err(err), _) => format!(r#"<span class="bad">no metrics: {}</span>"#, esc(err)),
            (Ok(_), true) => r#"<span class="good">used</span>"#.to_string(),
            (Ok(_), false) => r#"<span class="warn">not used for the fits (see notes)</span>"#.to_string(),
        };
        let torque = e.rec.torque_in_words().map_or(String::new(), |w| format!(r#"<br/><span class="warn">{w}</span>"#));
        let _ = write!(h, "<tr>{}{}", text(&e.rec.source), opt_num(&k("cone_distance_m"), e.rec.cone_distance_m(), 0));
        match &e.metrics {
            Ok(m) => {
                let _ = write!(
                    h,
                    "{}{}{}{}{}",
                    num(&k("mean_speed_kmh"), m.mean_speed_kmh, 1),
                    num(&k("samples"), m.samples as f64, 0),
                    num(&k(Metric::Sensitivity.name()), m.steering_sensitivity_g_per_100deg, 4),
                    opt_num(&k(Metric::TorqueGradient.name()), m.torque_gradient_nm_per_g, 2),
                    num(&k(Metric::Range.name()), m.lat_acc_range_g, 4)
                );
            }
            Err(_) => h.push_str(&"<td class=\"n\">—</td>".repeat(5)),
        }
        let _ = write!(h, "<td>{validity}{torque}</td></tr>");
        // Metadata (car, course, logger mapping) and load warnings, one line under the run.
        let meta: Vec<String> = e.rec.metadata.iter().map(|(k, v)| format!("{k}: {v}")).collect();
        let mut extra = format!(r#"<span class="small">{}</span>"#, esc(&meta.join(" · ")));
        for w in &e.warnings {
            let _ = write!(extra, r#"<br/><span class="warn">warning: {}</span>"#, esc(w));
        }
        let _ = write!(h, r#"<tr><td colspan="8">{extra}</td></tr>"#);
    }
    h.push_str("</table>");
    for n in &r.notes {
        let _ = write!(h, r#"<p class="warn">note: {}</p>"#, esc(n));
    }
    h.push_str("</section>");
}

fn figures_section(h: &mut String, r: &Report, kinds: &[&str], id: &str, title: &str) {
    let _ = write!(h, r#"<section id="{id}"><h2>{}</h2>"#, esc(title));
    for (i, (kind, f)) in r.figures.iter().enumerate().filter(|(_, (k, _))| kinds.contains(k)) {
        let panel_height = match *kind {
            "time-series" | "residuals" => 190.0,
            "loops" => 320.0,
            "course" => 260.0,
            _ => 230.0,
        };
        let opt = SvgOptions { id_prefix: format!("f{i}"), panel_height, max_points: 900, ..SvgOptions::default() };
        let _ = write!(
            h,
            r#"<figure class="figure" data-kind="{kind}">{}<figcaption><b>{} {}.</b> {}</figcaption></figure>"#,
            svg::render(f, &opt),
            esc(&f.number),
            esc(&f.title),
            esc(&f.caption)
        );
    }
}

fn rms_section(h: &mut String, r: &Report) {
    h.push_str(r#"<section id="section-rms"><h2>RMS errors</h2>"#);
    match (&r.comparison, &r.comparison_error) {
        // A comparison of no run has no error to show: a dash with the reason, never 0.0000.
        (Some(c), _) if c.runs.is_empty() => {
            h.push_str(r#"<p class="warn">— no run of this car is a double lane change with a cone distance, so the paper's metrics are not compared (the fit's errors are in the time domain)</p>"#);
        }
        (Some(c), _) => {
            h.push_str(r#"<h3>Metrics, model at the car's own speeds (paper section 5.1)</h3><table id="rms-metrics"><tr><th>metric</th><th>RMS error</th><th>unit</th></tr>"#);
            let _ = write!(
                h,
                "<tr><td>steering sensitivity</td>{}<td>g/100°</td></tr>",
                num("rms.steering_sensitivity", c.rms.steering_sensitivity, 4)
            );
            for (b, v) in &c.rms.torque_gradient {
                let _ = write!(
                    h,
                    "<tr><td>torque gradient, b = {b} m</td>{}<td>Nm/g</td></tr>",
                    num(&format!("rms.torque_gradient_b{b}"), *v, 3)
                );
            }
            let _ = write!(
                h,
                "<tr><td>lateral acceleration range</td>{}<td>g</td></tr></table>",
                num("rms.lat_acc_range", c.rms.lat_acc_range, 4)
            );
            h.push_str(r#"<table id="runs-vs-model"><tr><th>run</th><th>b (m)</th><th>speed (km/h)</th><th>SS car</th><th>SS model</th><th>TG car</th><th>TG model</th><th>range car</th><th>range model</th></tr>"#);
            for (i, rc) in c.runs.iter().enumerate() {
                let (a, s) = (&rc.run.metrics, &rc.simulated.metrics);
                let k = |w: &str| format!("cmp{i}.{w}");
                let _ = write!(
                    h,
                    "<tr>{}{}{}{}{}{}{}{}{}</tr>",
                    text(&rc.run.source),
                    num(&k("b"), rc.run.cone_distance_m, 0),
                    num(&k("speed"), a.mean_speed_kmh, 1),
                    num(&k("ss_car"), a.steering_sensitivity_g_per_100deg, 4),
                    num(&k("ss_model"), s.steering_sensitivity_g_per_100deg, 4),
                    opt_num(&k("tg_car"), a.torque_gradient_nm_per_g, 2),
                    opt_num(&k("tg_model"), s.torque_gradient_nm_per_g, 2),
                    num(&k("range_car"), a.lat_acc_range_g, 4),
                    num(&k("range_model"), s.lat_acc_range_g, 4)
                );
            }
            h.push_str("</table>");
        }
        (None, Some(e)) => {
            let _ = write!(h, r#"<p class="bad">The comparison with the model failed: {}</p>"#, esc(e));
        }
        _ => {}
    }
    h.push_str(r#"<h3>Time domain, open-loop replay (recorded − simulated)</h3><table id="rms-time"><tr><th>run</th><th>ay raw (g)</th><th>ay 2 Hz (g)</th><th>Td raw (Nm)</th><th>Td 2 Hz (Nm)</th></tr>"#);
    for (i, e) in r.recordings.iter().enumerate() {
        let Some(x) = &e.rms else { continue };
        let k = |w: &str| format!("res{i}.{w}");
        let _ = write!(
            h,
            "<tr>{}{}{}{}{}</tr>",
            text(&e.rec.source),
            num(&k("ay"), x.lat_acc_g, 4),
            num(&k("ay_filtered"), x.lat_acc_filtered_g, 4),
            opt_num(&k("td"), x.torque_nm, 3),
            opt_num(&k("td_filtered"), x.torque_filtered_nm, 3)
        );
    }
    h.push_str("</table></section>");
}

fn rms_cells(key: &str, r: &Rms) -> String {
    format!("{}{}", opt_num(&format!("{key}.ay"), r.lat_acc_g, 4), opt_num(&format!("{key}.td"), r.torque_nm, 3))
}

fn diagnosis_section(h: &mut String, d: &Result<diagnose::Diagnosis, String>) {
    h.push_str(r#"<section id="section-diagnosis"><h2>Which physical effect is missing?</h2>"#);
    let d = match d {
        Ok(d) => d,
        Err(e) => {
            let _ = write!(h, r#"<p class="bad">The diagnosis failed: {}</p></section>"#, esc(e));
            return;
        }
    };
    let verdict = d.verdict.unwrap_or("none");
    let _ = write!(h, r#"<p>Verdict: <b data-key="verdict">{}</b>. {}</p>"#, esc(verdict), esc(&d.summary));
    h.push_str(r#"<table id="diagnosis-rms"><tr><th>model</th><th>ay RMS (g, 2 Hz)</th><th>Td RMS (Nm, 2 Hz)</th></tr>"#);
    let _ = write!(h, "<tr><td>preset, before the fit</td>{}</tr>", rms_cells("diag.before", &d.baseline.rms_before));
    let _ = write!(h, "<tr><td>base model fitted</td>{}</tr>", rms_cells("diag.baseline", &d.baseline.rms_after));
    let _ = write!(h, "<tr><td>measurement floor (a model identical to the car)</td>{}</tr></table>", rms_cells("diag.floor", &d.floor));
    h.push_str(r#"<table id="candidates"><tr><th>rank</th><th>effect</th><th>explains (%)</th><th>test</th><th>ay after (g, 2 Hz)</th><th>Td after (Nm, 2 Hz)</th><th>parameters</th><th>evidence</th></tr>"#);
    for (i, c) in d.candidates.iter().enumerate() {
        let test = if c.significant {
            format!(r#"<span class="good">significant ({})</span>"#, diagnose::fmt_p(c.p_value))
        } else {
            format!("not significant ({})", diagnose::fmt_p(c.p_value))
        };
        let after = c.rms_after.as_ref().map_or("<td>—</td><td></td>".to_string(), |r| rms_cells(&format!("cand{i}.after"), r));
        let params: Vec<String> = c.parameters.iter().map(|(k, v)| format!("{k} = {v:.4}")).collect();
        let _ = write!(
            h,
            r#"<tr><td class="n">{}</td>{}{}<td>{test}</td>{after}{}{}</tr>"#,
            i + 1,
            text(c.effect),
            num(&format!("cand{i}.explained_pct"), 100.0 * c.explained_fraction, 1),
            text(&params.join(", ")),
            text(&c.evidence)
        );
    }
    h.push_str("</table></section>");
}

fn tuning_section(h: &mut String, t: &Result<crate::analysis::tune::TuningRun, String>) {
    h.push_str(r#"<section id="section-tuning"><h2>Tuning steps</h2>"#);
    let t = match t {
        Ok(t) => t,
        Err(e) => {
            let _ = write!(h, r#"<p class="bad">Tuning failed: {}</p></section>"#, esc(e));
            return;
        }
    };
    let keys: Vec<String> = t.steps.first().map(|s| s.rms.named().keys().cloned().collect()).unwrap_or_default();
    h.push_str(r#"<table id="tuning"><tr><th>step</th><th>changes</th>"#);
    for k in &keys {
        let _ = write!(h, "<th>RMS {}</th>", esc(&k.replace('_', " ")));
    }
    h.push_str("<th>why</th></tr>");
    for (i, s) in t.steps.iter().enumerate() {
        let changes: Vec<String> = s.changes.iter().map(|(k, v)| format!("{k} {v:+.1} %")).collect();
        let _ = write!(h, "<tr>{}{}", text(&s.name), text(&if changes.is_empty() { "—".into() } else { changes.join(", ") }));
        let named = s.rms.named();
        for k in &keys {
            h.push_str(&opt_num(&format!("step{i}.{k}"), named.get(k).copied(), 4));
        }
        let _ = write!(h, "{}</tr>", text(&s.reasons.join(" ")));
    }
    h.push_str("</table>");
    if let Some(why) = &t.stopped {
        let _ = write!(h, "<p>{}</p>", esc(why));
    }
    h.push_str("</section>");
}

fn compare_section(h: &mut String, r: &Report) {
    figures_section(h, r, &["compare"], "section-compare", "Cars side by side (paper Fig. 4)");
    h.push_str(r#"<table id="compare"><tr><th>car</th><th>b (m)</th><th>speed (km/h)</th><th>SS (g/100°)</th><th>TG (Nm/g)</th><th>ay range (g)</th></tr>"#);
    for (i, row) in r.compare_table.iter().enumerate() {
        let k = |w: &str| format!("cmp.{i}.{w}");
        let _ = write!(
            h,
            "<tr>{}{}{}{}{}{}</tr>",
            text(&row.car),
            num(&k("b"), row.cone_distance_m as f64, 0),
            num(&k("speed"), row.speed_kmh, 0),
            opt_num(&k("ss"), row.metrics.steering_sensitivity, 4),
            opt_num(&k("tg"), row.metrics.torque_gradient, 2),
            opt_num(&k("range"), row.metrics.lat_acc_range, 4)
        );
    }
    h.push_str(r#"</table><p class="small">Each car's robust fits over speed read at the speeds all cars were driven at (never extrapolated beyond 2 km/h of a car's runs; "—" where a car has no fit).</p></section>"#);
}
