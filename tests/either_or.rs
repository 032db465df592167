//! Two explanations that fit alike (MODEL.md §19.1, issue 29): a car with a body roll of
//! 0.01 rad/(m/s^2) (5.6 deg/g, a family car's), logged without a gyro, diagnosed from the
//! paper-nominal preset. The tilted accelerometer reads about a tenth more lateral acceleration
//! (g x 0.01 per m/s^2); a steering ratio a tenth quicker with a trail a fifth shorter gives the
//! same reading and the same torque, so the base fit reaches the floor without the roll. The
//! diagnosis must say "either ... or", name body_roll and the moved parameters, and point to the
//! gyro; with the gyro logged the same car is not ambiguous and body_roll is named.
//!
//! Expected values are physics: the truth is the nominal car plus the roll, so with the moved
//! parameters held at their start the roll is the only thing left to find, and its fitted value
//! must come back within 20 % of 0.01.

use std::sync::atomic::AtomicBool;

use steertune::analysis::diagnose::{diagnose, Conclusion, DiagnoseConfig, Diagnosis};
use steertune::analysis::fit::FitData;
use steertune::model::{Params, P};
use steertune::synth::{generate, SynthConfig};

const ROLL: f64 = 0.01;

fn diagnosed(gyro: bool) -> Diagnosis {
    let mut truth = Params::nominal();
    truth[P::RollGradient] = ROLL;
    let mut cfg = SynthConfig::new(truth, "body-roll confound");
    cfg.speeds_kmh = vec![20.0, 40.0, 60.0];
    cfg.cone_distances_m = vec![35.0, 55.0];
    cfg.start_x_m = 20.0;
    cfg.seed = 29;
    let mut recs = generate(&cfg).expect("synthetic recordings");
    if !gyro {
        for r in &mut recs {
            r.yaw_rate_radps = None;
        }
    }
    let data = FitData::new(&recs).expect("prepared recordings");
    diagnose(&data, &Params::nominal(), &DiagnoseConfig::default(), &mut |_| {}, &AtomicBool::new(false)).expect("diagnosis")
}

#[test]
fn without_a_gyro_the_roll_and_a_quicker_car_are_said_to_fit_alike() {
    let d = diagnosed(false);
    assert_eq!(d.conclusion, Conclusion::Ambiguous, "{}", d.summary);
    let a = d.ambiguous.as_ref().expect("ambiguous");
    assert!(a.effects.contains(&"body_roll"), "{:?}", a.effects);
    for p in ["pinion_radius", "steer_trail"] {
        assert!(a.parameters.contains(&p), "{p} not among the moved {:?}", a.parameters);
    }
    // The base fit moved them far (beyond FAR_MOVE) the way the roll's gain asks: a quicker
    // steering (larger pinion radius), a shorter trail to keep the torque per g.
    let m = |n: &str| a.moved.iter().find(|m| m.name == n).expect("moved").change;
    assert!(m("pinion_radius") > 0.05 && m("steer_trail") < -0.05, "{:?}", a.moved);
    let i = a.effects.iter().position(|&e| e == "body_roll").expect("body_roll");
    let roll = a.params[i][P::RollGradient];
    assert!((roll / ROLL - 1.0).abs() < 0.2, "roll gradient {roll} against {ROLL}");
    assert!(a.cost_ratio[i] <= 1.1, "{:?}", a.cost_ratio);
    assert!(a.separate_by.contains("gyro"), "{}", a.separate_by);
    assert!(d.summary.contains("either") && !d.summary.contains("noise"), "{}", d.summary);
    let v = steertune::cli::diagnose::diagnosis_json(&d);
    assert_eq!(v["conclusion"], "ambiguous");
    assert!(v["ambiguous"]["effects"].as_array().expect("effects").iter().any(|e| e == "body_roll"), "{}", v["ambiguous"]);
    assert!(v["ambiguous"]["separate_by"].as_str().is_some_and(|s| !s.is_empty()));
}

#[test]
fn with_a_gyro_the_same_car_names_body_roll() {
    let d = diagnosed(true);
    assert_eq!(d.conclusion, Conclusion::Found, "{}", d.summary);
    assert_eq!(d.verdict, Some("body_roll"), "{}", d.summary);
    assert!(d.ambiguous.is_none());
}
