#![allow(clippy::needless_range_loop)] // estimators checked index by index
//! Global sensitivity: the estimators against analytic functions with known indices (Ishigami,
//! the Sobol g-function, a linear function for Morris), the steering study's physics (the ratio
//! Larm / Rs drives steering sensitivity, Table 6), and shards merging to one run bit for bit.

use std::f64::consts::PI;
use std::sync::atomic::AtomicBool;

use steertune::analysis::gsa::morris::{self, MorrisPlan};
use steertune::analysis::gsa::saltelli::{self, SobolDesign};
use steertune::analysis::gsa::study::{self, Indices, Method, Shard, StudySpec};
use steertune::model::{Params, P};

fn eval(d: &SobolDesign, f: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let mut x = vec![0.0; d.factors];
    (0..d.len())
        .map(|p| {
            d.point(p, &mut x);
            f(&x)
        })
        .collect()
}

/// Each estimate lies in its interval, the known value lies in the interval, and the estimate is
/// within `tol` of the known value.
fn check(name: &str, est: &[f64], ci: &[[f64; 2]], truth: &[f64], tol: f64) {
    for i in 0..truth.len() {
        let [lo, hi] = ci[i];
        assert!(lo <= est[i] && est[i] <= hi, "{name}[{i}] = {} outside its interval [{lo}, {hi}]", est[i]);
        assert!(
            lo <= truth[i] && truth[i] <= hi,
            "{name}[{i}]: known {} outside the interval [{lo}, {hi}] (estimate {})",
            truth[i],
            est[i]
        );
        assert!((est[i] - truth[i]).abs() < tol, "{name}[{i}] = {} against known {}", est[i], truth[i]);
    }
}

#[test]
fn ishigami_indices_are_reproduced_within_their_intervals() {
    // f = sin x1 + a sin^2 x2 + b x3^4 sin x1 on [-pi, pi]^3 (Ishigami and Homma 1990); the
    // partial variances in closed form (Sobol' and Levitan 1999).
    let (a, b) = (7.0, 0.1);
    let p4 = PI.powi(4);
    let p8 = PI.powi(8);
    let v1 = 0.5 + b * p4 / 5.0 + b * b * p8 / 50.0;
    let v2 = a * a / 8.0;
    let v13 = 8.0 * b * b * p8 / 225.0;
    let v = v1 + v2 + v13;
    let s = [v1 / v, v2 / v, 0.0];
    let st = [(v1 + v13) / v, v2 / v, v13 / v];
    assert!((s[0] - 0.3139).abs() < 1e-4 && (st[2] - 0.2437).abs() < 1e-4, "reference values");
    let d = SobolDesign::new(3, 8192, 42).unwrap();
    let y = eval(&d, |x| {
        let (x1, x2, x3) = (PI * (2.0 * x[0] - 1.0), PI * (2.0 * x[1] - 1.0), PI * (2.0 * x[2] - 1.0));
        x1.sin() + a * x2.sin().powi(2) + b * x3.powi(4) * x1.sin()
    });
    let r = saltelli::estimate(&y, 3, 500, 0.95, 7);
    check("Ishigami S", &r.first_order, &r.first_order_ci, &s, 0.02);
    check("Ishigami ST", &r.total, &r.total_ci, &st, 0.02);
    assert!((r.variance - v).abs() < 0.02 * v, "variance {} against {v}", r.variance);
}

/// Sobol' g-function, prod (|4x - 2| + a_i) / (1 + a_i): V_i = 1 / (3 (1 + a_i)^2).
fn g_function_truth(a: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let vi: Vec<f64> = a.iter().map(|a| 1.0 / (3.0 * (1.0 + a) * (1.0 + a))).collect();
    let v = vi.iter().map(|v| 1.0 + v).product::<f64>() - 1.0;
    let s = vi.iter().map(|x| x / v).collect();
    let st = (0..a.len()).map(|i| vi[i] * (0..a.len()).filter(|&j| j != i).map(|j| 1.0 + vi[j]).product::<f64>() / v).collect();
    (s, st)
}

fn g(a: &[f64], x: &[f64]) -> f64 {
    a.iter().zip(x).map(|(a, x)| ((4.0 * x - 2.0).abs() + a) / (1.0 + a)).product()
}

#[test]
fn sobol_g_function_indices_are_reproduced_within_their_intervals() {
    let a = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0, 99.0, 99.0];
    let (s, st) = g_function_truth(&a);
    let d = SobolDesign::new(8, 8192, 3).unwrap();
    let y = eval(&d, |x| g(&a, x));
    let r = saltelli::estimate(&y, 8, 500, 0.95, 11);
    check("g S", &r.first_order, &r.first_order_ci, &s, 0.02);
    check("g ST", &r.total, &r.total_ci, &st, 0.02);
    // The first-order indices sum below 1: the rest is interaction.
    let sum: f64 = s.iter().sum();
    assert!(r.first_order_sum_ci[0] <= sum && sum <= r.first_order_sum_ci[1], "sum {sum} outside {:?}", r.first_order_sum_ci);
}

#[test]
fn morris_of_a_linear_function_is_exact() {
    // EE_i = c_i for every step: mu* = |c_i|, mu = c_i, sigma = 0.
    let c = [3.0, -1.5, 0.0, 0.25];
    let plan = MorrisPlan::new(4, 12, 4, 60, 2).unwrap();
    let y: Vec<f64> = (0..plan.len()).map(|p| plan.point(p).iter().zip(&c).map(|(x, c)| x * c).sum()).collect();
    let r = morris::estimate(&plan, &y, 100, 0.95, 1);
    for i in 0..4 {
        assert!((r.mu_star[i] - c[i].abs()).abs() < 1e-12 && (r.mu[i] - c[i]).abs() < 1e-12, "factor {i}: {:?}", r);
        assert!(r.sigma[i] < 1e-12);
    }
}

#[test]
fn morris_ranks_the_g_function_factors_by_their_importance() {
    // Smaller a_i, more important; the a = 99 factors are nearly inert.
    let a = [0.0, 1.0, 4.5, 9.0, 99.0, 99.0];
    let plan = MorrisPlan::new(6, 40, 4, 200, 8).unwrap();
    let y: Vec<f64> = (0..plan.len()).map(|p| g(&a, plan.point(p))).collect();
    let r = morris::estimate(&plan, &y, 200, 0.95, 1);
    for i in 0..3 {
        assert!(r.mu_star_ci[i][0] > r.mu_star_ci[i + 1][1], "mu* of factor {i} not clearly above factor {}: {:?}", i + 1, r.mu_star_ci);
    }
    assert!(r.mu_star[4] < 0.02 * r.mu_star[0] && r.mu_star[5] < 0.02 * r.mu_star[0], "{:?}", r.mu_star);
    // The g-function is non-additive: the important factors show a spread of effects.
    assert!(r.sigma[0] > 0.1 * r.mu_star[0]);
}

fn paper_spec(method: Method) -> StudySpec {
    StudySpec { bootstrap: 300, ..StudySpec::new(&Params::nominal(), method, vec![50.0], 5) }
}

#[test]
fn paper_car_steering_sensitivity_is_carried_by_the_steering_ratio() {
    // Table 6: steering sensitivity follows Rs 1:1 and Larm inversely; nothing else moves it more
    // than a few percent. 256 rows x 14 = 3584 closed-loop runs at 50 km/h, b = 35 m.
    let spec = paper_spec(Method::Sobol { samples: 256 });
    let r = study::run(&spec, &|_, _| {}, &AtomicBool::new(false)).unwrap();
    assert_eq!(r.runs, 3584);
    assert_eq!(r.failed_runs, 0, "{:?}", r.failures);
    let names: Vec<&str> = spec.factors.iter().map(|f| f.parameter.as_str()).collect();
    for case in &r.results {
        let Indices::Sobol(x) = &case.indices else { panic!("Sobol indices") };
        for i in 0..names.len() {
            for (what, v, [lo, hi]) in [("S", x.first_order[i], x.first_order_ci[i]), ("ST", x.total[i], x.total_ci[i])] {
                assert!(lo <= 1.0 && hi >= 0.0, "{} {what}({}) interval [{lo}, {hi}] outside [0, 1]", case.metric, names[i]);
                assert!(v > -0.05 && v < 1.05, "{} {what}({}) = {v}", case.metric, names[i]);
            }
        }
        assert!(x.first_order_sum_ci[0] <= 1.0, "{}: first-order sum interval {:?} above 1", case.metric, x.first_order_sum_ci);
    }
    let ss = r.case("steering_sensitivity", 50.0, 35.0).unwrap();
    let Indices::Sobol(x) = &ss.indices else { panic!() };
    let mut order: Vec<usize> = (0..names.len()).collect();
    order.sort_by(|&a, &b| x.total[b].total_cmp(&x.total[a]));
    let top: Vec<&str> = order[..2].iter().map(|&i| names[i]).collect();
    assert!(top.contains(&"pinion_radius") && top.contains(&"steering_arm"), "largest total indices: {top:?} ({:?})", x.total);
    // Together they explain nearly all of it (the rest is mass and yaw inertia, ~5 % each way).
    let (rs, larm) = (names.iter().position(|n| *n == "pinion_radius").unwrap(), names.iter().position(|n| *n == "steering_arm").unwrap());
    assert!(x.first_order[rs] + x.first_order[larm] > 0.8, "{:?}", x.first_order);
}

fn through_json(s: &Shard) -> Shard {
    serde_json::from_str(&serde_json::to_string(s).unwrap()).unwrap()
}

#[test]
fn four_shards_merge_to_one_run_bit_for_bit() {
    let base = Params::nominal();
    for method in [Method::Sobol { samples: 16 }, Method::Morris { trajectories: 4, levels: 4, candidates: 12 }] {
        let mut spec = paper_spec(method);
        spec.factors = study::default_factors(&base, &[P::PinionRadius, P::AssistGain, P::Mass], None);
        spec.speeds_kmh = vec![30.0, 50.0];
        let cancel = AtomicBool::new(false);
        let one = study::run(&spec, &|_, _| {}, &cancel).unwrap();
        let mut shards: Vec<Shard> = (1..=4).map(|k| through_json(&study::run_shard(&spec, k, 4, &|_, _| {}, &cancel).unwrap())).collect();
        shards.reverse();
        let merged = study::merge(&shards).unwrap();
        assert_eq!(merged.runs, one.runs);
        assert_eq!(serde_json::to_string(&merged.results).unwrap(), serde_json::to_string(&one.results).unwrap());
        assert_eq!(merged.results, one.results, "{}", method.name());
        // Refusals: a missing shard, a duplicate, a shard of another study.
        let e = study::merge(&shards[1..]).unwrap_err().to_string();
        assert!(e.contains("shard 4/4 is missing"), "{e}");
        let mut dup = shards.clone();
        dup[0] = shards[1].clone();
        assert!(study::merge(&dup).unwrap_err().to_string().contains("given twice"));
        let mut other = shards.clone();
        other[2].spec.seed += 1;
        assert!(study::merge(&other).unwrap_err().to_string().contains("different study"));
    }
}

#[test]
fn a_study_refuses_bad_input_in_one_sentence() {
    let mut spec = paper_spec(Method::Sobol { samples: 16 });
    spec.factors[0].parameter = "wheel_colour".into();
    assert_eq!(spec.validate().unwrap_err(), "unknown parameter 'wheel_colour'");
    let mut spec = paper_spec(Method::Sobol { samples: 16 });
    spec.factors[0].low = spec.factors[0].high;
    assert!(spec.validate().unwrap_err().contains("low < high"));
    let spec = paper_spec(Method::Sobol { samples: 1 << 20 });
    assert!(spec.validate().unwrap_err().contains("Sobol samples"));
    let cancel = AtomicBool::new(true);
    let e = study::run(&paper_spec(Method::Sobol { samples: 16 }), &|_, _| {}, &cancel).unwrap_err();
    assert_eq!(e, study::GsaError::Cancelled);
}
