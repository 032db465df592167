//! The road's bank and grade are taken out, not blamed on the car (issue 29, MODEL.md §12.2). On a
//! generated 3 deg banked curve and on a closed lap whose bank and grade change along it, driven
//! twice at two speeds, from a data-sheet car whose tyres and yaw inertia differ from the sheet:
//! - `diagnose` names `road_bank`;
//! - with it the lateral error falls to within 1.5x the measurement floor;
//! - the car's fitted lateral parameters (the tyres, yaw inertia, balance: what a bank could
//!   stand in for) stay within their 95 % intervals of the truth (the bank does not absorb them);
//! - the estimated bank is within 0.5 deg of the truth along the road, and on the lap the grade
//!   too (from the longitudinal accelerometer).
//!
//! Expected values are the generator's truth: the road it drove on and the car it drove.

use std::sync::atomic::AtomicBool;

use steertune::analysis::diagnose::{diagnose, DiagnoseConfig, Diagnosis};
use steertune::analysis::fit::{FitConfig, FitData};
use steertune::car::{Car, CarSpec, CgSpec};
use steertune::model::{Params, P};
use steertune::synth::road::{banked_curve, drive, lap, Course};

fn car() -> (Car, Params) {
    let car = CarSpec {
        name: "banked".into(),
        mass_kg: 1450.0,
        wheelbase_m: 2.7,
        cg: CgSpec::FrontLoadPct(58.0),
        steering_ratio: 15.5,
        yaw_inertia: None,
        tyre: None,
        eps: None,
    }
    .build()
    .expect("data sheet");
    let mut truth = car.preset.params;
    truth[P::PacejkaD] *= 1.06;
    truth[P::YawInertia] *= 0.92;
    (car, truth)
}

fn run(course: &Course, speeds: &[f64], seed: u64) -> (Diagnosis, Params, steertune::data::Recording, Vec<f64>, Vec<f64>) {
    let (car, truth) = car();
    let (rec, bank, grade) = drive(&truth, course, speeds, seed).expect("drive");
    let data = FitData::new(std::slice::from_ref(&rec)).expect("prepared");
    let cfg = DiagnoseConfig {
        fit: FitConfig { free: Vec::new(), ..FitConfig::default() },
        given: Some(car.given()),
        ..DiagnoseConfig::default()
    };
    let d = diagnose(&data, &car.preset.params, &cfg, &mut |_| {}, &AtomicBool::new(false)).expect("diagnosis");
    eprintln!("{:?}: {}", d.verdict, d.summary);
    for c in &d.candidates {
        eprintln!("  {} {:.3} {} {}", c.effect, c.explained_fraction, c.significant, c.evidence);
    }
    (d, truth, rec, bank, grade)
}

fn check(d: &Diagnosis, truth: &Params, rec: &steertune::data::Recording, bank: &[f64], grade: Option<&[f64]>) {
    assert_eq!(d.verdict, Some("road_bank"), "{}", d.summary);
    let c = d.candidate("road_bank").expect("candidate");
    let after = c.rms_after.as_ref().expect("refitted");
    let (a, f) = (after.lat_acc_g.unwrap(), d.floor.lat_acc_g.unwrap());
    eprintln!("lateral error {:.5} g -> {a:.5} g, floor {f:.5} g", d.baseline.rms_after.lat_acc_g.unwrap());
    let mut failures = Vec::new();
    if a > 1.5 * f {
        failures.push(format!("lateral error {a} against the floor {f}"));
    }
    // The car's lateral parameters (what a bank could absorb: the tyres, the yaw inertia, the
    // balance) within their intervals of the truth.
    let fit = c.fit.as_ref().expect("the refit");
    for p in &fit.free {
        let q = P::from_name(p.name).unwrap();
        if q == P::RoadBank || !steertune::analysis::fit::is_lateral(q) {
            continue;
        }
        let [lo, hi] = p.ci95.unwrap_or_else(|| panic!("{} undetermined", p.name));
        eprintln!("  {} {:.5} [{lo:.5}, {hi:.5}] truth {:.5}", p.name, p.value, truth[q]);
        if !(lo <= truth[q] && truth[q] <= hi) {
            failures.push(format!("{}: [{lo}, {hi}] misses the truth {}", p.name, truth[q]));
        }
    }
    // The bank along the road, where the estimate has data on both sides (20 m in from the ends).
    let road = d.road[0].as_ref().expect("a road estimate");
    let v = &rec.speed_mps;
    let mut s = 0.0;
    let end = {
        let mut e = 0.0;
        for k in 1..v.len() {
            e += 0.5 * (v[k] + v[k - 1]) * (rec.time_s[k] - rec.time_s[k - 1]);
        }
        e
    };
    let mut worst: (f64, f64) = (0.0, 0.0);
    let mut worst_grade: (f64, f64) = (0.0, 0.0);
    for k in 0..v.len() {
        if k > 0 {
            s += 0.5 * (v[k] + v[k - 1]) * (rec.time_s[k] - rec.time_s[k - 1]);
        }
        if s < 20.0 || s > end - 20.0 || k % 50 != 0 {
            continue;
        }
        let e = (road.bank.at(s) - bank[k]).abs();
        if e > worst.0 {
            worst = (e, s);
        }
        if let (Some(g), Some(p)) = (grade, &road.grade) {
            let e = (p.at(s) - g[k]).abs();
            if e > worst_grade.0 {
                worst_grade = (e, s);
            }
        }
    }
    eprintln!(
        "bank error at most {:.3} deg (at {:.0} m); grade {:.3} deg (at {:.0} m)",
        worst.0.to_degrees(),
        worst.1,
        worst_grade.0.to_degrees(),
        worst_grade.1
    );
    assert!(failures.is_empty(), "{failures:?}");
    assert!(worst.0 <= 0.5f64.to_radians(), "bank off by {:.3} deg at {:.0} m", worst.0.to_degrees(), worst.1);
    if grade.is_some() {
        assert!(road.grade.is_some(), "the accelerometer's grade");
        assert!(worst_grade.0 <= 0.5f64.to_radians(), "grade off by {:.3} deg at {:.0} m", worst_grade.0.to_degrees(), worst_grade.1);
    }
}

#[test]
fn a_banked_curve_is_the_road_s_not_the_car_s() {
    let (d, truth, rec, bank, _) = run(&banked_curve(), &[60.0], 41);
    check(&d, &truth, &rec, &bank, None);
}

#[test]
fn a_lap_driven_twice_gives_the_same_bank_at_the_same_place() {
    let (d, truth, rec, bank, grade) = run(&lap(), &[50.0, 70.0], 42);
    check(&d, &truth, &rec, &bank, Some(&grade));
}
