//! The closed loop's step choice against a fine reference: every metric of the Table 8 grid
//! (nominal and the 72 one-at-a-time variations, 10-50 km/h, b = 35 and 55 m: 730 runs) within
//! 0.2 % of the same model integrated by RK4 at 0.25 ms, and the open-loop replay within 0.5 % RMS
//! of the same replay at 0.25 ms (the 2 ms bound it used before equals the nominal car's step, so
//! that comparison could not fail).

use rayon::prelude::*;
use steertune::analysis::evaluate::evaluate_course;
use steertune::analysis::sensitivity::levels;
use steertune::model::{Model, Params, TABLE5};
use steertune::sim::replay::replay_with_step;
use steertune::sim::{simulate_course, Course, ReplayInput, SimConfig};

fn metrics_of(p: &Params, v: f64, b: f64, cfg: &SimConfig) -> [f64; 4] {
    let (r, _) = evaluate_course(p, &Course::paper(b), v, cfg).unwrap_or_else(|e| panic!("{v} km/h, b = {b}: {e}"));
    let m = r.metrics;
    [m.steering_sensitivity_g_per_100deg, m.torque_gradient_nm_per_g.unwrap(), m.lat_acc_range_g, m.max_driver_torque_nm.unwrap()]
}

#[test]
fn every_metric_of_the_table8_grid_is_within_0_2_percent_of_a_quarter_millisecond_rk4_reference() {
    let mut sets = vec![("nominal".to_string(), Params::nominal())];
    for p in TABLE5 {
        for &l in levels(p) {
            let mut q = Params::nominal();
            q[p] *= 1.0 + l / 100.0;
            sets.push((format!("{} {l:+}%", p.name()), q));
        }
    }
    let mut jobs = Vec::new();
    for (name, p) in &sets {
        for b in [35.0, 55.0] {
            for v in [10.0, 20.0, 30.0, 40.0, 50.0] {
                jobs.push((name.clone(), *p, v, b));
            }
        }
    }
    assert_eq!(jobs.len(), 730);
    let reference = SimConfig { dt: 0.25e-3 };
    let worst: Vec<(f64, String)> = jobs
        .par_iter()
        .map(|(name, p, v, b)| {
            let a = metrics_of(p, *v, *b, &SimConfig::default());
            let r = metrics_of(p, *v, *b, &reference);
            let names = ["steering sensitivity", "torque gradient", "lat. acc. range", "max driver torque"];
            (0..4)
                .map(|i| (((a[i] - r[i]) / r[i]).abs(), format!("{name} at {v} km/h, b = {b}: {} {} vs {}", names[i], a[i], r[i])))
                .fold((0.0, String::new()), |m, x| if x.0 > m.0 { x } else { m })
        })
        .collect();
    let (e, what) = worst.into_iter().fold((0.0, String::new()), |m, x| if x.0 > m.0 { x } else { m });
    eprintln!("largest relative difference {e:.2e}: {what}");
    assert!(e < 2e-3, "relative difference {e:.2e} at {what}");
}

#[test]
fn replay_is_within_half_a_percent_rms_of_the_reference_integrator() {
    for (kmh, b) in [(10.0, 35.0), (50.0, 35.0), (30.0, 55.0)] {
        let p = Params::nominal();
        let rec = simulate_course(&p, &Course::paper(b), kmh / 3.6, &SimConfig::default()).unwrap().to_recording("car");
        let input = ReplayInput::from_recording(&rec, 5.0).unwrap();
        let model = Model::new(&p).unwrap();
        let ours = steertune::sim::replay(&model, &input).unwrap();
        let reference = replay_with_step(&model, &input, 0.25e-3).unwrap();
        let rms = |a: &[f64], b: &[f64]| (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
        for (name, a, r) in [("lat. acc.", &ours.lat_acc, &reference.lat_acc), ("torque", &ours.torque, &reference.torque)] {
            let e = rms(a, r) / rms(r, &vec![0.0; r.len()]);
            assert!(e < 5e-3, "{name} at {kmh} km/h: RMS difference {e:.2e} of the signal's RMS");
        }
    }
}
