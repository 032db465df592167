//! The six findings of the paper's sensitivity analysis (section 4.3, Table 6; MODEL.md §10),
//! reproduced in direction and rough size. Thresholds come from the paper's text, not from our
//! output: "approximately 1:1", "about 5 % at +-35 %", "barely", "strongly", "hardly".

use std::sync::atomic::AtomicBool;
use std::sync::OnceLock;

use steertune::analysis::sensitivity::{run_sweep, SensitivityTable, SweepConfig};
use steertune::model::{Params, P, TABLE5};

fn table() -> &'static SensitivityTable {
    static T: OnceLock<SensitivityTable> = OnceLock::new();
    T.get_or_init(|| {
        let cfg = SweepConfig { cone_distances_m: vec![35.0], ..SweepConfig::default() };
        run_sweep(&Params::nominal(), &cfg, &|_, _| {}, &AtomicBool::new(false)).expect("sweep")
    })
}

fn ss(p: P, pct: f64, v: f64) -> f64 {
    table().row(p, pct, v, 35.0).expect("row").steering_sensitivity
}
fn tg(p: P, pct: f64, v: f64) -> f64 {
    table().row(p, pct, v, 35.0).expect("row").torque_gradient
}

#[test]
fn finding_1_steering_sensitivity_follows_rs_one_to_one_and_larm_inversely() {
    for v in [10.0, 50.0] {
        for pct in [-35.0, -20.0, -10.0, 10.0, 20.0, 35.0] {
            let k = pct / 100.0;
            // Rs: 1:1 within 15 % of the change itself.
            let got = ss(P::PinionRadius, pct, v);
            assert!((got - k).abs() < 0.15 * k.abs(), "Rs {pct}% at {v}: {got}");
            // Larm: the steering ratio scales with Larm, so sensitivity with 1/(1+k).
            let expect = 1.0 / (1.0 + k) - 1.0;
            let got = ss(P::SteeringArm, pct, v);
            assert!((got - expect).abs() < 0.15 * expect.abs(), "Larm {pct}% at {v}: {got} vs {expect}");
        }
    }
}

#[test]
fn finding_2_mass_and_inertia_move_steering_sensitivity_by_about_five_percent() {
    for p in [P::Mass, P::YawInertia] {
        let worst = [-35.0, 35.0].iter().map(|&l| ss(p, l, 50.0).abs()).fold(0.0, f64::max);
        assert!(worst > 0.02 && worst < 0.12, "{} at +-35 %, 50 km/h: {worst}", p.name());
        // Far less than the steering-ratio parameters.
        assert!(worst < 0.4 * ss(P::PinionRadius, 35.0, 50.0).abs());
    }
}

#[test]
fn finding_3_assist_and_trail_barely_move_steering_sensitivity() {
    for p in [P::AssistTMin, P::AssistTMax, P::AssistGain, P::SteerTrail, P::LiftLever] {
        for v in [10.0, 20.0, 30.0, 40.0, 50.0] {
            for l in [-35.0, 35.0] {
                let s = ss(p, l, v);
                assert!(s.abs() < 0.02, "{} {l}% at {v} km/h moves SS by {s}", p.name());
            }
        }
    }
}

#[test]
fn finding_4_assist_parameters_move_the_torque_gradient_strongly_with_speed_dependence() {
    // Strongly: at least 5 % at +-35 % at one of the speeds, for each of the three.
    for p in [P::AssistTMin, P::AssistTMax, P::AssistGain] {
        let m = [10.0, 50.0].iter().map(|&v| tg(p, -35.0, v).abs().max(tg(p, 35.0, v).abs())).fold(0.0, f64::max);
        assert!(m > 0.05, "{}: {m}", p.name());
    }
    let size = |p: P, v: f64| tg(p, -35.0, v).abs() + tg(p, 35.0, v).abs();
    // Tmin most at 10 km/h and less at 50 km/h.
    assert!(size(P::AssistTMin, 10.0) > size(P::AssistTMin, 50.0));
    assert!(size(P::AssistTMin, 10.0) > size(P::AssistTMax, 10.0) && size(P::AssistTMin, 10.0) > size(P::AssistGain, 10.0));
    // Tmax and Tgain more at higher speed.
    assert!(size(P::AssistTMax, 50.0) > size(P::AssistTMax, 10.0));
    assert!(size(P::AssistGain, 50.0) > size(P::AssistGain, 10.0));
    // Directions: more threshold or map range -> heavier; more gain -> lighter.
    assert!(tg(P::AssistTMin, 35.0, 10.0) > 0.0 && tg(P::AssistTMax, 35.0, 50.0) > 0.0 && tg(P::AssistGain, 35.0, 50.0) < 0.0);
}

#[test]
fn finding_5_more_trail_gives_a_larger_torque_gradient() {
    for v in [10.0, 20.0, 30.0, 40.0, 50.0] {
        assert!(tg(P::SteerTrail, 10.0, v) > 0.0 && tg(P::SteerTrail, 35.0, v) > tg(P::SteerTrail, 10.0, v));
        assert!(tg(P::SteerTrail, -35.0, v) < 0.0);
    }
}

#[test]
fn finding_6_lateral_acceleration_range_hardly_moves() {
    // The driver follows the same path whatever the car: the range stays within 5 % for every
    // parameter and level of Table 5, the tyre's Magic Formula factors at +-35 % included.
    for r in &table().rows {
        assert!(r.lat_acc_range.abs() < 0.05, "{} {}% at {} km/h: {}", r.parameter, r.change_pct, r.speed_kmh, r.lat_acc_range);
    }
    assert_eq!(table().rows.len(), TABLE5.len() * 6 * 5);
}

#[test]
fn the_sweep_can_be_cancelled_and_reports_progress() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let cancel = AtomicBool::new(false);
    let seen = AtomicUsize::new(0);
    let cfg = SweepConfig { cone_distances_m: vec![35.0], speeds_kmh: vec![30.0], ..SweepConfig::default() };
    let r = run_sweep(
        &Params::nominal(),
        &cfg,
        &|done, _| {
            seen.fetch_max(done, Ordering::Relaxed);
            if done >= 5 {
                cancel.store(true, Ordering::Relaxed);
            }
        },
        &cancel,
    );
    assert!(r.is_err(), "cancelled sweep returned a table");
    assert!(seen.load(Ordering::Relaxed) >= 5 && seen.load(Ordering::Relaxed) < 73);
}
