//! The fit searches each parameter's physical range, not a box around the start; positive
//! quantities get intervals on the log scale; what the data cannot determine says so.

use std::sync::atomic::AtomicBool;

use steertune::analysis::fit::{self, FitConfig, FitData};
use steertune::model::{Params, P};
use steertune::synth::{generate, SynthConfig};

fn truth() -> Params {
    let mut t = Params::nominal();
    for (p, f) in [
        (P::PinionRadius, 1.08),
        (P::YawInertia, 0.90),
        (P::PacejkaD, 1.05),
        (P::AssistTMin, 1.12),
        (P::AssistGain, 0.92),
        (P::SteerTrail, 1.10),
        (P::LiftLever, 0.93),
    ] {
        t[p] *= f;
    }
    t
}

fn recordings(seed: u64) -> Vec<steertune::data::Recording> {
    let mut cfg = SynthConfig::new(truth(), "bounds test car");
    cfg.speeds_kmh = vec![20.0, 40.0, 60.0];
    cfg.cone_distances_m = vec![35.0, 55.0];
    cfg.start_x_m = 20.0;
    cfg.seed = seed;
    generate(&cfg).expect("synthetic recordings")
}

#[test]
fn a_start_far_from_the_truth_reaches_it() {
    let data = FitData::new(&recordings(40)).unwrap();
    let t = truth();
    // Steering ratio 70 % too high (ratio = Larm/Rs), yaw inertia 80 % too high: both outside the
    // old +-50 % box around the start.
    let start = t.with(P::PinionRadius, t[P::PinionRadius] / 1.7).with(P::YawInertia, 1.8 * t[P::YawInertia]);
    let old_box_top = 1.5 * start[P::PinionRadius];
    assert!(old_box_top < t[P::PinionRadius], "the case must be out of the old box's reach");
    let res = fit::fit(&data, &start, &FitConfig::default(), &mut |_| {}, &AtomicBool::new(false)).expect("fit");
    let rel = |p: P| res.params[p] / t[p] - 1.0;
    eprintln!("ratio {:+.4}, yaw inertia {:+.4}, status {:?}", -rel(P::PinionRadius), rel(P::YawInertia), res.status);
    assert!(rel(P::PinionRadius).abs() < 0.02, "pinion radius off by {:.3}", rel(P::PinionRadius));
    assert!(rel(P::YawInertia).abs() < 0.05, "yaw inertia off by {:.3}", rel(P::YawInertia));
    // The search ranges are the physical ones and the intervals of positive quantities are positive.
    for f in &res.free {
        let p = P::from_name(f.name).unwrap();
        if let Some((lo, hi)) = p.def().search {
            assert!((f.bounds[0] / lo - 1.0).abs() < 1e-9 && (f.bounds[1] / hi - 1.0).abs() < 1e-9, "{}: {:?}", f.name, f.bounds);
        }
        if f.log_scale {
            let [a, b] = f.ci95.expect("determined on this data");
            assert!(a > 0.0 && a <= f.value && f.value <= b, "{}: [{a}, {b}] around {}", f.name, f.value);
        }
    }
    assert!(res.free.iter().all(|f| !f.at_bound), "{:?}", res.warnings);
}

#[test]
fn a_parameter_the_data_cannot_see_is_not_determined() {
    // Lateral acceleration only (no torque channel, no gyro): the torsion bar's damping barely
    // moves the wheel angle, so nothing in ay determines it within its range.
    let mut recs = recordings(41);
    for r in &mut recs {
        r.steer_torque_nm = None;
        r.yaw_rate_radps = None;
    }
    let data = FitData::new(&recs).unwrap();
    let cfg = FitConfig { free: vec![P::PinionRadius, P::YawInertia, P::TorsionBarDamping], ..FitConfig::default() };
    let res = fit::fit(&data, &truth(), &cfg, &mut |_| {}, &AtomicBool::new(false)).expect("fit");
    let get = |n: &str| res.free.iter().find(|f| f.name == n).unwrap();
    let d = get("torsion_bar_damping");
    eprintln!("torsion_bar_damping: {:?} std {:?} bounds {:?}", d.ci95, d.std, d.bounds);
    assert!(!d.determined && d.ci95.is_none(), "{d:?}");
    assert!(get("pinion_radius").determined && get("yaw_inertia").determined);
    for f in &res.free {
        if let Some([a, _]) = f.ci95 {
            assert!(a > 0.0, "{} interval starts at {a}", f.name);
        }
    }
}
