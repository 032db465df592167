//! Conformance to the model contract (docs/MODEL.md): presets, closed-form steady state, step halving, the driver requirements
//! of §7 over the sensitivity grid, divergence handling.

use rayon::prelude::*;
use steertune::analysis::evaluate::evaluate_course;
use steertune::model::tyre::cornering_stiffness;
use steertune::model::{Input, Model, Params, SteeringMode, P, TABLE5};
use steertune::preset::Preset;
use steertune::sim::integrator::rk4_step;
use steertune::sim::{simulate_course, Course, SimConfig};

fn preset(name: &str) -> Params {
    Preset::resolve(name).expect("bundled preset").0.params
}

#[test]
fn peugeot_cornering_stiffness_matches_table_3() {
    let (cf, cr) = cornering_stiffness(&preset("peugeot-3008-fit"));
    assert!((cf / 1e3 - 71.0).abs() < 0.5, "Cf = {cf}");
    assert!((cr / 1e3 - 47.0).abs() < 0.5, "Cr = {cr}");
}

#[test]
fn steering_ratios_match_the_paper() {
    assert!((preset("paper-nominal").steering_ratio() - 15.15).abs() < 0.01);
    assert!((preset("paper-sim-b").steering_ratio() - 16.7).abs() < 0.05);
}

#[test]
fn presets_carry_the_values_of_model_md_section_2() {
    let a = preset("paper-sim-a");
    assert_eq!(
        (a[P::AssistTMin], a[P::AssistTMax], a[P::LiftLever], a[P::SteerTrail], a[P::PinionRadius]),
        (0.35, 9.6, 0.025, 0.06, 0.010)
    );
    let b = preset("paper-sim-b");
    assert_eq!((b[P::YawInertia], b[P::AssistTMin], b[P::AssistGain], b[P::LiftLever]), (2470.0, 0.245, 8.1, 0.018));
    let x = preset("paper-x-car");
    assert_eq!((x[P::Mass], x[P::CgToFront], x[P::CgToRear], x[P::SteerTrail]), (1195.0, 0.91, 1.70, 0.06));
    let pg = preset("peugeot-3008-fit");
    assert_eq!((pg[P::Mass], pg[P::SteeringArm], pg[P::AssistTMin], pg[P::PacejkaD]), (1470.0, 0.18, 2.0, 0.96));
}

/// Hold a constant wheel angle until the yaw transient has died out; return ay / delta.
fn steady_gain(params: &Params, vx: f64, mode: SteeringMode) -> f64 {
    let model = Model::new(params).unwrap().with_mode(mode);
    let theta = 0.5f64.to_radians() * params.steering_ratio(); // a small angle: the linear range
    let u = Input { theta, vx, ..Input::default() };
    let mut x = [0.0; steertune::model::NX];
    for _ in 0..(20.0 / 0.5e-3) as usize {
        x = rk4_step(&x, 0.5e-3, |_, s| model.derivatives(s, &u));
    }
    let o = model.outputs(&x, &u);
    o.ay / o.delta
}

#[test]
fn steady_state_lateral_acceleration_matches_the_closed_form_single_track_formula() {
    for (label, p) in [("neutral (paper)", Params::nominal()), ("understeer k = 0.4", Params::nominal().with(P::RearStiffnessRatio, 0.4))] {
        let (cf, cr0) = cornering_stiffness(&p);
        let cr = cr0 * (1.0 + p[P::RearStiffnessRatio]);
        let (m, lf, lr) = (p[P::Mass], p[P::CgToFront], p[P::CgToRear]);
        let l = lf + lr;
        // Textbook: delta = L/R + K ay, K = m (lr Cr - lf Cf) / (L Cf Cr)  =>  ay/delta = v^2 / (L + K v^2).
        let k = m * (lr * cr - lf * cf) / (l * cf * cr);
        for kmh in [20.0, 50.0, 80.0] {
            let v = kmh / 3.6;
            let expected = v * v / (l + k * v * v);
            for mode in [SteeringMode::Kinematic, SteeringMode::Compliant] {
                let got = steady_gain(&p, v, mode);
                assert!((got / expected - 1.0).abs() < 0.01, "{label} {kmh} km/h {mode:?}: {got} vs {expected}");
            }
        }
    }
}

#[test]
fn halving_the_step_changes_every_metric_by_less_than_one_percent() {
    let cases: Vec<(Params, f64, f64)> = vec![
        (Params::nominal(), 10.0, 35.0),
        (Params::nominal(), 50.0, 35.0),
        (Params::nominal(), 30.0, 55.0),
        (Params::nominal().with(P::PinionRadius, 0.011 * 0.65), 50.0, 35.0),
        (Params::nominal().with(P::AssistGain, 9.0 * 1.35), 10.0, 35.0),
        (Params::nominal().with(P::RelaxationLength, 0.3), 30.0, 35.0),
    ];
    cases.par_iter().for_each(|(p, v, b)| {
        let course = Course::paper(*b);
        let (r1, _) = evaluate_course(p, &course, *v, &SimConfig::default()).unwrap();
        let (r2, _) = evaluate_course(p, &course, *v, &SimConfig { dt: SimConfig::default().dt / 2.0 }).unwrap();
        let (m1, m2) = (&r1.metrics, &r2.metrics);
        let pairs = [
            ("steering sensitivity", m1.steering_sensitivity_g_per_100deg, m2.steering_sensitivity_g_per_100deg),
            ("torque gradient", m1.torque_gradient_nm_per_g.unwrap(), m2.torque_gradient_nm_per_g.unwrap()),
            ("lat. acc. range", m1.lat_acc_range_g, m2.lat_acc_range_g),
            ("max driver torque", m1.max_driver_torque_nm.unwrap(), m2.max_driver_torque_nm.unwrap()),
        ];
        for (name, a, b2) in pairs {
            assert!(((a - b2) / b2).abs() < 0.01, "{name} at {v} km/h: {a} vs {b2}");
        }
    });
}

/// A very short relaxation length: the relaxed slip decays at vx/sigma = 2800 /s at 50 km/h, twice
/// RK4's stability bound at the default 2 ms step. `Model::max_step_at` shortens the step, so the
/// run is stable and agrees with one at a quarter of that step.
#[test]
fn a_short_relaxation_length_is_integrated_stably_and_accurately() {
    let sigma = 0.005;
    let p = Params::nominal().with(P::RelaxationLength, sigma);
    let (v, course) = (50.0, Course::paper(35.0));
    let (a, _) = evaluate_course(&p, &course, v, &SimConfig::default()).expect("stable at the default settings");
    let fine = 0.25 * 0.5 * sigma / (v / 3.6);
    let (b, _) = evaluate_course(&p, &course, v, &SimConfig { dt: fine }).unwrap();
    let (m1, m2) = (&a.metrics, &b.metrics);
    for (name, x, y) in [
        ("steering sensitivity", m1.steering_sensitivity_g_per_100deg, m2.steering_sensitivity_g_per_100deg),
        ("torque gradient", m1.torque_gradient_nm_per_g.unwrap(), m2.torque_gradient_nm_per_g.unwrap()),
        ("lat. acc. range", m1.lat_acc_range_g, m2.lat_acc_range_g),
    ] {
        assert!(((x - y) / y).abs() < 1e-3, "{name}: {x} at the default step vs {y} at {fine} s");
    }
}

/// MODEL.md §7 over the whole grid: speeds 10-50 km/h, b = 35 and 55 m, nominal and every Table 5
/// parameter at every level.
#[test]
fn driver_meets_model_md_section_7_over_the_sensitivity_grid() {
    let speeds = [10.0, 20.0, 30.0, 40.0, 50.0];
    let cfg = SimConfig::default();
    let mut sets = vec![("nominal".to_string(), Params::nominal())];
    for p in TABLE5 {
        let levels: &[f64] = if matches!(p, P::PacejkaB | P::PacejkaC | P::PacejkaD) {
            &[-15.0, -10.0, -5.0, 5.0, 10.0, 15.0]
        } else {
            &[-35.0, -20.0, -10.0, 10.0, 20.0, 35.0]
        };
        for &l in levels {
            let mut q = Params::nominal();
            q[p] *= 1.0 + l / 100.0;
            sets.push((format!("{} {l:+}%", p.name()), q));
        }
    }
    for b in [35.0, 55.0] {
        let course = Course::paper(b);
        for &v in &speeds {
            let nominal = simulate_course(&Params::nominal(), &course, v / 3.6, &cfg).unwrap();
            let worst: Vec<(String, f64, f64, f64)> = sets
                .par_iter()
                .map(|(name, p)| {
                    let run = simulate_course(p, &course, v / 3.6, &cfg).unwrap();
                    // Compare paths at equal X (runs share the time grid and speed, so X matches closely).
                    let n = run.len().min(nominal.len());
                    let dev = (0..n).map(|i| (run.y[i] - nominal.y[i]).abs()).fold(0.0, f64::max);
                    (name.clone(), run.max_path_error(), dev, run.max_steer_rate().to_degrees())
                })
                .collect();
            for (name, err, dev, rate) in worst {
                assert!(err <= 0.6, "b {b} {v} km/h {name}: max |Y - Yd| = {err:.3} m");
                assert!(dev < 0.1, "b {b} {v} km/h {name}: path differs from nominal by {dev:.3} m");
                assert!(rate < 800.0, "b {b} {v} km/h {name}: steering rate {rate:.0} deg/s");
            }
        }
    }
}

#[test]
fn diverging_parameters_end_with_an_error_naming_the_time() {
    let p = Params::nominal().with(P::RackMass, 1e-4).with(P::AssistGain, 5000.0).with(P::TorsionBarStiffness, 1e6);
    let err = simulate_course(&p, &Course::paper(35.0), 50.0 / 3.6, &SimConfig::default()).unwrap_err().to_string();
    assert!(err.contains("diverged at t = "), "{err}");
}

#[test]
fn a_straight_start_is_at_rest_and_stays_symmetric() {
    // Mirror symmetry: the equations are odd in (theta, vy, r, Y), so a mirrored input gives a
    // mirrored response. Check with the equilibrium solver on +/- angles.
    let m = Model::new(&Params::nominal()).unwrap();
    let u = Input { theta: 0.2, vx: 15.0, ..Input::default() };
    let a = m.equilibrium(&u);
    let b = m.equilibrium(&Input { theta: -0.2, ..u });
    for i in 0..a.len() {
        assert!((a[i] + b[i]).abs() < 1e-9 * (1.0 + a[i].abs()), "state {i}: {} vs {}", a[i], b[i]);
    }
    let d = m.derivatives(&a, &u);
    assert!(d[0].abs() < 1e-9 && d[1].abs() < 1e-9 && d[6].abs() < 1e-6, "not an equilibrium: {d:?}");
    assert_eq!(m.equilibrium(&Input { theta: 0.0, ..u }), [0.0; steertune::model::NX]);
}
