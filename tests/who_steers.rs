//! Who steers (issue 29, MODEL.md §15.8): only the driver's own torque is compared. On a generated
//! EPS log in which an assistance system steers all but one override window (a double lane change
//! the driver steers through), with the driver's hands resting on the wheel elsewhere:
//! - with the system's request logged, the torque comparisons leave out exactly its stretches
//!   (within 0.5 s), the raw torque's counts per Nm come back within 5 % and the torque gradient
//!   within 10 % of the truth;
//! - without the request, the stretches inferred from the torque cover at least 90 % of the
//!   system's;
//! - the bundled RAV4 minute read with the frames openpilot sent: the STEER_REQUEST stretches are
//!   left out of the torque and its first 9 s are used.
//!
//! Expected values are the generator's truth (its scale, its stretches) and the true car's own
//! derived torque gradient.

use std::sync::atomic::AtomicBool;

use steertune::analysis::fit::{self, FitConfig, FitData};
use steertune::analysis::who_steers::system_stretches;
use steertune::car::{CarSpec, CgSpec, EpsClass, TyreClass, TyreSpec};
use steertune::model::{Params, P};
use steertune::synth::assisted::system_steers;

/// The true car: a data-sheet SUV (the RAV4's figures), its yaw inertia 8 % off the sheet's rule.
fn car() -> (steertune::car::Car, Params) {
    let car = CarSpec {
        name: "assisted-suv".into(),
        mass_kg: 1791.6,
        wheelbase_m: 2.65,
        cg: CgSpec::FrontLoadPct(56.0),
        steering_ratio: 16.88,
        yaw_inertia: None,
        tyre: Some(TyreSpec::Class(TyreClass::Suv)),
        eps: Some(EpsClass::Rack),
    }
    .build()
    .expect("data sheet");
    let mut truth = car.preset.params;
    truth[P::YawInertia] *= 1.08;
    (car, truth)
}

const COUNTS_PER_NM: f64 = 45.0;

/// Seconds of `a` covered by `b`.
fn covered(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    a.iter().map(|&(a0, a1)| b.iter().map(|&(b0, b1)| (a1.min(b1) - a0.max(b0)).max(0.0)).sum::<f64>()).sum()
}

#[test]
fn a_logged_request_leaves_the_system_s_stretches_out_and_the_driver_s_torque_is_fitted() {
    let (car, truth) = car();
    let log = system_steers(&truth, COUNTS_PER_NM, true, 3).expect("generated log");
    let rec = &log.recording;
    let stretches = system_stretches(rec);
    let found: Vec<(f64, f64)> = stretches.iter().map(|s| (s.start_s, s.end_s)).collect();
    eprintln!("system {:?}, found {:?}, override {:?}", log.system_s, found, log.override_s);
    assert!(stretches.iter().all(|s| !s.inferred));
    // Each edge within 0.5 s of the truth's.
    assert_eq!(found.len(), log.system_s.len(), "{found:?}");
    for (f, t) in found.iter().zip(&log.system_s) {
        assert!((f.0 - t.0).abs() <= 0.5 + 1e-9 && (f.1 - t.1).abs() <= 0.5 + 1e-9, "{f:?} against {t:?}");
    }
    let data = FitData::new(std::slice::from_ref(rec)).expect("prepared");
    assert_eq!(data.torque_excluded.len(), log.system_s.len());
    // Only the override window keeps its torque; the lateral response counts everywhere.
    let with_torque: Vec<&str> = data.runs.iter().filter(|r| r.torque.is_some()).map(|r| r.source.as_str()).collect();
    assert_eq!(with_torque.len(), 1, "{with_torque:?}");
    let samples: usize = data.runs.iter().map(|r| r.len()).sum();
    assert!(samples + 20 >= rec.len(), "{samples} of {}", rec.len());

    // The default fit from the data sheet: the raw torque's scale and the torque gradient.
    let (res, _) = fit::fit_default(
        &data,
        &car.preset.params,
        &car.given(),
        &FitConfig { free: Vec::new(), ..FitConfig::default() },
        &mut |_| {},
        &AtomicBool::new(false),
    )
    .expect("fit");
    for f in &res.free {
        eprintln!("  {} {} -> {} {:?}", f.name, f.start, f.value, f.ci95);
    }
    for h in &res.held {
        eprintln!("  held {}: {}", h.name, h.reason);
    }
    let feel = fit::feel::steering_feel(&data, &res).expect("a torque to read");
    eprintln!("{}", feel.sentence);
    let counts = feel.counts_per_nm.expect("the scale is fitted");
    assert!((counts.value / COUNTS_PER_NM - 1.0).abs() < 0.05, "counts per Nm {} against {COUNTS_PER_NM}", counts.value);
    let tg = feel.torque_gradient.expect("the torque gradient");
    let true_tg = steertune::model::derived::derive(&truth, &[tg.speed_kmh]).at_speeds[0].torque_gradient_nm_per_g;
    assert!((tg.value / true_tg - 1.0).abs() < 0.10, "torque gradient {} against {true_tg} Nm/g", tg.value);
    assert!(tg.ci95[0] < tg.value && tg.value < tg.ci95[1], "{tg:?}");
}

#[test]
fn without_the_request_the_torque_s_evidence_marks_the_system_s_stretches() {
    let (_, truth) = car();
    let log = system_steers(&truth, COUNTS_PER_NM, false, 4).expect("generated log");
    let stretches = system_stretches(&log.recording);
    assert!(!stretches.is_empty() && stretches.iter().all(|s| s.inferred && s.reason.starts_with("inferred")), "{stretches:?}");
    let found: Vec<(f64, f64)> = stretches.iter().map(|s| (s.start_s, s.end_s)).collect();
    let system: f64 = log.system_s.iter().map(|s| s.1 - s.0).sum();
    let hit = covered(&log.system_s, &found);
    eprintln!("inferred {found:?} against {:?}: {:.1} of {system:.1} s", log.system_s, hit);
    assert!(hit >= 0.9 * system, "{hit:.1} of {system:.1} s");
    // And they leave the driver's window mostly alone.
    let window = [log.override_s];
    assert!(covered(&window, &found) < 0.2 * (log.override_s.1 - log.override_s.0), "{found:?}");
}

#[test]
fn the_rav4_minute_with_the_frames_openpilot_sent_compares_only_its_first_nine_seconds_of_torque() {
    use steertune::data::import::{drives, import_drive, ImportOptions};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/measured/rav4-2017");
    let logs = vec![dir.join("rav4_2018-08-02_seg40.log"), dir.join("rav4_2018-08-02_seg40_openpilot_sent.log")];
    // The two logs are one drive on one clock.
    let groups = drives(&logs);
    assert_eq!(groups.len(), 1, "{groups:?}");
    let dbcs = steertune::data::import::dbcs_next_to(&logs[0]);
    assert_eq!(dbcs.len(), 2, "{dbcs:?}");
    let opts = ImportOptions { dbc: Some(dbcs[0].clone()), more_dbc: dbcs[1..].to_vec(), fix_sign: true, ..ImportOptions::default() };
    let imp = import_drive(&groups[0], &opts).expect("one recording");
    assert_eq!(
        imp.mapping.channels.get("system_steering").map(|m| m.source.as_str()),
        Some("STEERING_LKA.STEER_REQUEST"),
        "{:?}",
        imp.mapping.channels.keys()
    );
    let rec = imp.recording;
    let stretches = system_stretches(&rec);
    assert!(!stretches.is_empty() && stretches.iter().all(|s| !s.inferred));
    // openpilot starts steering at about 9 s and steers to the end (its brief drops merge within
    // the hand-over margin).
    let first = &stretches[0];
    assert!((8.0..9.1).contains(&first.start_s), "{stretches:?}");
    let end = rec.time_s[rec.len() - 1];
    assert!(stretches.last().unwrap().end_s > end - 1.0, "{stretches:?}");
    let data = FitData::new(std::slice::from_ref(&rec)).expect("prepared");
    let driver: Vec<(f64, f64)> =
        data.runs.iter().filter(|r| r.torque.is_some()).map(|r| (r.input.t_recorded[0], *r.input.t_recorded.last().unwrap())).collect();
    assert_eq!(driver.len(), 1, "{driver:?}");
    assert!(driver[0].0 < 0.1 && (8.0..9.1).contains(&driver[0].1), "{driver:?}");
    assert_eq!(data.torque_excluded.len(), stretches.len());
    assert!(data.notes.iter().any(|n| n.contains("left out of the torque comparison")), "{:?}", data.notes);
}
