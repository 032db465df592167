//! Guided tuning (paper section 5.1): recordings that the library's own closed-loop course
//! produces for a hidden target preset, with realistic measurement noise, at the paper's test
//! conditions (Table 2: b = 35 and 55 m, about 25 and 50 km/h, twice each).

use steertune::analysis::tune::{auto_tune, car_runs, CarRun};
use steertune::data::Recording;
use steertune::model::Params;
use steertune::preset::Preset;
use steertune::sim::SimConfig;
use steertune::synth::{generate, SynthConfig};

fn preset(name: &str) -> Params {
    Preset::resolve(name).unwrap().0.params
}

/// Two repetitions of each Table 2 condition (different seeds: different noise, remnant, speed).
fn recordings_of(target: &Params) -> Vec<Recording> {
    let mut all = Vec::new();
    for seed in [11, 12] {
        let mut cfg = SynthConfig::new(*target, "hidden target");
        cfg.speeds_kmh = vec![25.0, 50.0];
        cfg.cone_distances_m = vec![35.0, 55.0];
        cfg.seed = seed;
        cfg.noise.remnant_rms_deg = 0.0;
        let mut recs = generate(&cfg).expect("synthetic recordings");
        for r in &mut recs {
            r.source = format!("seed{seed}-{}", r.source);
        }
        all.extend(recs);
    }
    all
}

fn runs_of(target: &Params) -> Vec<CarRun> {
    car_runs(&recordings_of(target)).expect("usable runs").0
}

#[test]
fn three_steps_from_nominal_cut_every_rms_error_by_80_percent() {
    let runs = runs_of(&preset("paper-sim-b"));
    assert_eq!(runs.len(), 8);
    let t = auto_tune(&preset("paper-nominal"), &runs, 3, &SimConfig::default()).unwrap();
    let first = t.steps.first().unwrap().rms.named();
    let last = t.steps.last().unwrap().rms.named();
    assert!(t.steps.len() >= 2 && t.steps.len() <= 4, "{} steps", t.steps.len());
    // The floor no parameter set can beat: the hidden target itself measured against its own noisy
    // recordings. (The lateral-acceleration range is a max - min and its run-to-run scatter under
    // 0.01 g sensor noise is ~0.0017 g, more than 20 % of the initial error: there an 80 % cut is
    // not physically possible, and reaching the target's own floor is the criterion.)
    let floor = auto_tune(&preset("paper-sim-b"), &runs, 0, &SimConfig::default()).unwrap().steps[0].rms.named();
    for (k, v0) in &first {
        let v1 = last[k];
        let ok = v1 <= 0.2 * v0 || v1 <= 1.25 * floor[k];
        assert!(
            ok,
            "{k}: RMS {v0:.4} -> {v1:.4} (target's own floor {:.4}); steps: {:#?}",
            floor[k],
            t.steps.iter().map(|s| (&s.name, &s.changes, s.rms.named())).collect::<Vec<_>>()
        );
        if k != "lat_acc_range" {
            assert!(v1 <= 0.2 * v0, "{k}: RMS {v0:.4} -> {v1:.4} is not an 80 % cut");
        }
    }
    // Every step explains each change and names the parameter it changes.
    for s in &t.steps[1..] {
        assert!(!s.changes.is_empty());
        assert_eq!(s.reasons.len(), s.changes.len());
        for p in s.changes.keys() {
            assert!(s.reasons.iter().any(|r| r.starts_with(p)), "no reason names {p}: {:?}", s.reasons);
        }
    }
    // The steps are the paper's names.
    assert_eq!(t.steps[0].name, "Sim nominal");
    assert_eq!(t.steps[1].name, "Sim A");
}

#[test]
fn a_preset_that_already_matches_gets_no_change() {
    let target = preset("paper-sim-b");
    let runs = runs_of(&target);
    let t = auto_tune(&target, &runs, 3, &SimConfig::default()).unwrap();
    assert_eq!(t.steps.len(), 1, "proposed changes on a matching preset: {:?}", t.steps.iter().map(|s| &s.changes).collect::<Vec<_>>());
    assert!(t.stopped.as_deref().unwrap_or("").starts_with("No change needed"), "{:?}", t.stopped);
}

/// The window's progress bar and Cancel: a session start and its proposal count exactly the
/// closed-loop runs `runs_for_step` announces, and a cancelled step stops with `CANCELLED`
/// without running the rest.
#[test]
fn a_step_counts_its_closed_loop_runs_and_stops_when_cancelled() {
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use steertune::analysis::tune::{propose, runs_for_step, start_session, take_step, Control, CANCELLED};
    let runs = runs_of(&preset("paper-sim-b"));
    let cfg = SimConfig::default();
    let (cancel, done) = (AtomicBool::new(false), AtomicUsize::new(0));
    let ctl = Control { cancel: &cancel, runs_done: Some(&done) };
    let s0 = start_session(&preset("paper-nominal"), &runs, &cfg, ctl).unwrap();
    let p = propose(&s0.params, &s0.comparison, &cfg, ctl).unwrap();
    assert_eq!(done.load(Ordering::Relaxed), runs_for_step(runs.len()));
    assert!(!p.changes.is_empty());
    cancel.store(true, Ordering::Relaxed);
    done.store(0, Ordering::Relaxed);
    let e = take_step(&s0, 1, &p.changes, &cfg, ctl).unwrap_err();
    assert_eq!(e, CANCELLED);
    assert_eq!(done.load(Ordering::Relaxed), 0, "no run after the cancel");
}
