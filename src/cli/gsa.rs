//! `steertune gsa`: global sensitivity (Morris screening, Sobol indices) of the steering metrics
//! over chosen parameters and ranges, on one machine or split into shards for a cluster's array
//! jobs (`--shard K/N` writes raw outputs, `--merge` combines them). A thin shell over
//! `analysis::gsa::study`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Once;
use std::time::Instant;

use clap::Args;
use serde_json::{json, Map, Value};

use super::args::{build_params, ModelArgs};
use super::out::print_json;
use super::values;
use crate::analysis::gsa::study::{self, default_factors, Indices, Method, Shard, StudyResult, StudySpec};
use crate::data;
use crate::model::{P, TABLE5};

#[derive(Args, Debug)]
pub struct GsaArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// morris (elementary effects, r (k + 1) runs per case) or sobol (first-order and total
    /// indices, N (k + 2) runs per case).
    #[arg(long, default_value = "sobol")]
    pub method: String,
    /// Parameters to vary (comma separated); default the twelve of Table 5.
    #[arg(long, value_delimiter = ',')]
    pub params: Vec<String>,
    /// Vary every parameter by +-this % of its preset value (default: Table 5's ranges, +-35 %,
    /// the tyre +-15 %).
    #[arg(long, value_parser = values::percent)]
    pub range_pct: Option<f64>,
    /// Sobol: base samples N (default 1024, at most 65536); Morris: trajectories r (default 20,
    /// at most 400).
    #[arg(long, value_parser = values::samples)]
    pub samples: Option<usize>,
    /// Morris grid levels (even, 2-100).
    #[arg(long, default_value_t = 4, value_parser = values::levels)]
    pub levels: usize,
    /// Test speeds, km/h (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "50", value_parser = values::speed_kmh)]
    pub speeds: Vec<f64>,
    /// Cone distances b, m (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "35", value_parser = values::cone_distance_m)]
    pub cone_distance: Vec<f64>,
    /// Cone offset a, m (0-20).
    #[arg(long, default_value_t = 3.0, value_parser = values::cone_offset_m)]
    pub cone_offset: f64,
    /// Seed of the design and the bootstrap: the same seed gives the same numbers.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Bootstrap resamples for the 95 % intervals (10-100000).
    #[arg(long, default_value_t = 1000, value_parser = values::bootstrap)]
    pub bootstrap: usize,
    /// Run only part K of N (1 <= K <= N) and write its raw outputs to --out (JSON).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Combine shard files written by --shard into the study's result. The study is the one the
    /// parts name: a flag that would define another (--method, --params, --samples, --seed, …)
    /// is refused beside it.
    #[arg(long, num_args = 1.., value_name = "PARTS", conflicts_with_all = [
        "method", "params", "range_pct", "samples", "levels", "speeds", "cone_distance", "cone_offset", "seed", "bootstrap",
        "shard", "preset", "effects", "sets",
    ])]
    pub merge: Vec<PathBuf>,
    /// Write the indices as a CSV table (with --shard: the shard's raw outputs, JSON).
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub json: bool,
}

/// Most Morris trajectories: the design picks them among at most this many candidates.
pub const MAX_MORRIS_TRAJECTORIES: usize = 400;

/// Set by Ctrl-C; the running study polls it and stops cleanly.
static CANCEL: AtomicBool = AtomicBool::new(false);
static HANDLER: Once = Once::new();

fn install_ctrl_c() {
    HANDLER.call_once(|| {
        // If another handler owns the signal, Ctrl-C keeps its default (immediate exit).
        let _ = ctrlc::set_handler(|| CANCEL.store(true, Ordering::Relaxed));
    });
    CANCEL.store(false, Ordering::Relaxed);
}

/// Parse `K/N`.
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--shard {s}: expected K/N with 1 <= K <= N, e.g. 3/8");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if k == 0 || n == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

fn build_spec(a: &GsaArgs) -> Result<StudySpec, String> {
    let (_, base) = build_params(&a.model)?;
    let method = match a.method.as_str() {
        "sobol" => Method::Sobol { samples: a.samples.unwrap_or(1024) },
        "morris" => {
            let r = a.samples.unwrap_or(20);
            if r > MAX_MORRIS_TRAJECTORIES {
                return Err(format!("--samples {r}: Morris takes at most {MAX_MORRIS_TRAJECTORIES} trajectories"));
            }
            Method::Morris { trajectories: r, levels: a.levels, candidates: (10 * r).clamp(r, MAX_MORRIS_TRAJECTORIES) }
        }
        m => return Err(format!("--method {m}: expected morris or sobol")),
    };
    let ids: Vec<P> = if a.params.is_empty() {
        TABLE5.to_vec()
    } else {
        a.params
            .iter()
            .map(|n| P::from_name(n.trim()).ok_or_else(|| format!("--params: unknown parameter '{}'", n.trim())))
            .collect::<Result<_, _>>()?
    };
    if let Some(r) = a.range_pct {
        if !(r.is_finite() && r > 0.0 && r < 100.0) {
            return Err(format!("--range-pct {r}: expected a percentage between 0 and 100"));
        }
    }
    if a.bootstrap < 10 {
        return Err(format!("--bootstrap {}: use at least 10 resamples", a.bootstrap));
    }
    let mut spec = StudySpec::new(&base, method, a.speeds.clone(), a.seed);
    spec.factors = default_factors(&base, &ids, a.range_pct);
    spec.cone_distances_m = a.cone_distance.clone();
    spec.cone_offset_m = a.cone_offset;
    spec.bootstrap = a.bootstrap;
    spec.validate()?;
    Ok(spec)
}

pub fn cmd_gsa(a: GsaArgs) -> Result<(), String> {
    if !a.merge.is_empty() {
        if a.shard.is_some() {
            return Err("--merge and --shard exclude each other: merge the shards after all have run".into());
        }
        let shards: Vec<Shard> = a
            .merge
            .iter()
            .map(|p| {
                let text = data::bounded::read_bounded_text(p, data::bounded::MAX_SHARD_BYTES, "a gsa shard file")
                    .map_err(|e| format!("{}: cannot read: {e}", p.display()))?;
                serde_json::from_str(&text).map_err(|e| format!("{}: not a steertune gsa shard file: {e}", p.display()))
            })
            .collect::<Result<_, String>>()?;
        let result = study::merge(&shards).map_err(|e| e.to_string())?;
        return report(&a, &result);
    }
    let spec = build_spec(&a)?;
    let (k, n) = match &a.shard {
        Some(s) => parse_shard(s)?,
        None => (1, 1),
    };
    if a.shard.is_some() && a.out.is_none() {
        return Err("--shard needs --out FILE.json for the shard's raw outputs".into());
    }
    install_ctrl_c();
    let t0 = Instant::now();
    let last = AtomicUsize::new(usize::MAX);
    let progress = |done: usize, total: usize| {
        // Every whole percent, from whichever worker gets there.
        let pct = done * 100 / total.max(1);
        if last.swap(pct, Ordering::Relaxed) != pct {
            eprint!("\rgsa: {done}/{total} closed-loop runs ({pct} %), {:.1} s", t0.elapsed().as_secs_f64());
        }
    };
    let total_runs = spec.runs()?;
    {
        eprintln!(
            "gsa: {} with {} parameters, {} design points x {} cases = {total_runs} runs{}",
            spec.method.name(),
            spec.factors.len(),
            spec.design()?.len(),
            spec.cases().len(),
            if n > 1 { format!(" (shard {k}/{n})") } else { String::new() }
        );
    }
    let shard = study::run_shard(&spec, k, n, &progress, &CANCEL);
    eprintln!();
    let shard = shard.map_err(|e| match e {
        study::GsaError::Cancelled => "stopped by Ctrl-C; nothing written".to_string(),
        e => e.to_string(),
    })?;
    if a.shard.is_some() {
        let out = a.out.as_ref().expect("checked above");
        let text = serde_json::to_string(&shard).map_err(|e| e.to_string())?;
        data::atomic::atomic_write(out, text.as_bytes()).map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
        if a.json {
            print_json(&json!({"shard": shard.shard, "points": [shard.start, shard.end], "runs": shard.outputs.len() * spec.cases().len(),
                "failed_runs": shard.failed_runs, "elapsed_s": shard.elapsed_s, "out": out.display().to_string()}));
        } else {
            println!("shard {k}/{n}: design points {}..{} written to {} ({:.1} s)", shard.start, shard.end, out.display(), shard.elapsed_s);
        }
        return Ok(());
    }
    let result = study::merge(&[shard]).map_err(|e| e.to_string())?;
    report(&a, &result)
}

fn report(a: &GsaArgs, r: &StudyResult) -> Result<(), String> {
    if let Some(out) = &a.out {
        data::atomic::atomic_write(out, r.to_csv().as_bytes()).map_err(|e| format!("{}: cannot write: {e}", out.display()))?;
    }
    if a.json {
        print_json(&to_json(r));
        return Ok(());
    }
    let names: Vec<&str> = r.spec.factors.iter().map(|f| f.parameter.as_str()).collect();
    println!("{} study: {} closed-loop runs in {:.1} s, {} failed", r.spec.method.name(), r.runs, r.elapsed_s, r.failed_runs);
    for f in &r.failures {
        println!("  failed: {f}");
    }
    for c in &r.results {
        println!("\n{} at {} km/h, b = {} m", c.metric, c.speed_kmh, c.cone_distance_m);
        match &c.indices {
            Indices::Sobol(x) => {
                println!("  {:24} {:>22} {:>22} {:>12}", "parameter", "first order [95 %]", "total [95 %]", "interaction");
                let mut order: Vec<usize> = (0..names.len()).collect();
                order.sort_by(|&i, &j| x.total[j].total_cmp(&x.total[i]));
                for i in order {
                    println!(
                        "  {:24} {:>6.3} [{:>6.3}, {:>6.3}] {:>6.3} [{:>6.3}, {:>6.3}] {:>12.3}",
                        names[i],
                        x.first_order[i],
                        x.first_order_ci[i][0],
                        x.first_order_ci[i][1],
                        x.total[i],
                        x.total_ci[i][0],
                        x.total_ci[i][1],
                        x.total[i] - x.first_order[i]
                    );
                }
                println!(
                    "  sum of first order {:.3} [{:.3}, {:.3}], {} rows",
                    x.first_order_sum, x.first_order_sum_ci[0], x.first_order_sum_ci[1], x.rows_used
                );
            }
            Indices::Morris(x) => {
                println!("  {:24} {:>28} {:>11} {:>11}", "parameter", "mu* [95 %]", "mu", "sigma");
                let mut order: Vec<usize> = (0..names.len()).collect();
                order.sort_by(|&i, &j| x.mu_star[j].total_cmp(&x.mu_star[i]));
                for i in order {
                    println!(
                        "  {:24} {:>9.3e} [{:>8.2e}, {:>8.2e}] {:>11.3e} {:>11.3e}",
                        names[i], x.mu_star[i], x.mu_star_ci[i][0], x.mu_star_ci[i][1], x.mu[i], x.sigma[i]
                    );
                }
            }
        }
    }
    Ok(())
}

/// The `--json` document.
pub fn to_json(r: &StudyResult) -> Value {
    let names: Vec<&str> = r.spec.factors.iter().map(|f| f.parameter.as_str()).collect();
    let by_name = |v: &[f64]| Value::Object(names.iter().zip(v).map(|(n, x)| (n.to_string(), json!(x))).collect::<Map<_, _>>());
    let ci_by_name = |v: &[[f64; 2]]| Value::Object(names.iter().zip(v).map(|(n, x)| (n.to_string(), json!(x))).collect::<Map<_, _>>());
    let results: Vec<Value> = r
        .results
        .iter()
        .map(|c| {
            let mut o = json!({"metric": c.metric, "speed_kmh": c.speed_kmh, "cone_distance_m": c.cone_distance_m});
            let m = o.as_object_mut().expect("object");
            match &c.indices {
                Indices::Sobol(x) => {
                    m.insert("first_order".into(), by_name(&x.first_order));
                    m.insert("total".into(), by_name(&x.total));
                    m.insert("first_order_ci".into(), ci_by_name(&x.first_order_ci));
                    m.insert("total_ci".into(), ci_by_name(&x.total_ci));
                    m.insert("first_order_sum".into(), json!(x.first_order_sum));
                    m.insert("first_order_sum_ci".into(), json!(x.first_order_sum_ci));
                    m.insert("rows_used".into(), json!(x.rows_used));
                }
                Indices::Morris(x) => {
                    m.insert("mu_star".into(), by_name(&x.mu_star));
                    m.insert("mu_star_ci".into(), ci_by_name(&x.mu_star_ci));
                    m.insert("mu".into(), by_name(&x.mu));
                    m.insert("sigma".into(), by_name(&x.sigma));
                    m.insert("trajectories_used".into(), json!(x.trajectories_used));
                }
            }
            o
        })
        .collect();
    let ranges: Map<String, Value> = r.spec.factors.iter().map(|f| (f.parameter.clone(), json!([f.low, f.high]))).collect();
    json!({
        "method": r.spec.method.name(),
        "runs": r.runs,
        "failed_runs": r.failed_runs,
        "elapsed_s": r.elapsed_s,
        "seed": r.spec.seed,
        "parameters": names,
        "ranges": ranges,
        "results": results,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_argument() {
        assert_eq!(parse_shard("3/8"), Ok((3, 8)));
        for bad in ["0/4", "5/4", "4", "a/b", "1/0"] {
            assert!(parse_shard(bad).unwrap_err().contains("expected K/N"), "{bad}");
        }
    }
}
