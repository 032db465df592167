//! Diagnosis of ordinary drives: the valid events of a stitched drive name a hidden effect as the
//! separate runs do, a drive without one gets no verdict, and speed-dependent evidence uses the
//! speeds within a recording.

use std::sync::atomic::AtomicBool;

use steertune::analysis::diagnose::{diagnose, Conclusion, DiagnoseConfig, Diagnosis};
use steertune::analysis::events::Thresholds;
use steertune::analysis::fit::FitData;
use steertune::analysis::segments::{select, Selection};
use steertune::data::Recording;
use steertune::model::{Params, P};
use steertune::synth::drive::{generate_drive, DriveConfig};

/// The true car: the base parameters moved 3-12 % from the start (as in tests/hidden_effect.rs).
fn truth(effects: &[(P, f64)]) -> Params {
    let mut t = Params::nominal();
    for (p, f) in [(P::PinionRadius, 1.08), (P::YawInertia, 0.90), (P::AssistTMin, 1.12), (P::AssistGain, 0.92), (P::SteerTrail, 1.10)] {
        t[p] *= f;
    }
    for &(p, v) in effects {
        t[p] = v;
    }
    t
}

fn run(recs: &[Recording]) -> Diagnosis {
    let data = FitData::new(recs).unwrap();
    diagnose(&data, &Params::nominal(), &DiagnoseConfig::default(), &mut |_| {}, &AtomicBool::new(false)).unwrap()
}

fn ranking(d: &Diagnosis) -> String {
    d.candidates.iter().map(|c| format!("{} {:.3} p={:.1e}", c.effect, c.explained_fraction, c.p_value)).collect::<Vec<_>>().join(", ")
}

/// The speeds a sentence names ("... at 21 km/h and ... at 49 km/h").
fn speeds_in(text: &str) -> Vec<f64> {
    text.split(" km/h").filter_map(|s| s.rsplit(' ').next()?.parse().ok()).collect()
}

#[test]
fn a_drive_with_a_hidden_speed_dependent_assist_is_diagnosed_as_its_separate_runs() {
    let d = generate_drive(&DriveConfig::standard(truth(&[(P::AssistSpeedFactor, 0.045)]), "speed-assist car")).unwrap();
    let separate = run(&d.runs);
    assert_eq!(separate.verdict, Some("speed_assist"), "separate runs: {}", ranking(&separate));
    let events = select(std::slice::from_ref(&d.recording), Selection::ValidEvents, &Thresholds::default()).unwrap();
    assert_eq!(events.recordings.len(), 8);
    let drive = run(&events.recordings);
    assert_eq!(drive.verdict, Some("speed_assist"), "drive events: {}", ranking(&drive));
    assert_eq!(drive.conclusion, Conclusion::Found);
    let c = drive.candidates.iter().find(|c| c.effect == "speed_assist").unwrap();
    let v = speeds_in(&c.evidence);
    assert!(v.len() == 2 && (v[0] - 20.0).abs() < 2.0 && (v[1] - 50.0).abs() < 2.0, "{}", c.evidence);

    // One recording holding 20 and 30 km/h (the first 110 s, one moving stretch): the evidence
    // compares the speeds inside it, not the recording's single mean.
    let part = select(std::slice::from_ref(&d.recording), Selection::TimeRange(0.0, 107.0), &Thresholds::default()).unwrap();
    assert_eq!(part.recordings.len(), 1);
    let one = run(&part.recordings);
    let c = one.candidates.iter().find(|c| c.effect == "speed_assist").unwrap();
    let v = speeds_in(&c.evidence);
    assert!(v.len() == 2 && (v[0] - 20.0).abs() < 2.0 && (v[1] - 30.0).abs() < 2.0, "{}", c.evidence);
}

#[test]
fn a_drive_without_a_hidden_effect_gets_no_verdict() {
    let d = generate_drive(&DriveConfig::standard(truth(&[]), "plain car")).unwrap();
    let events = select(std::slice::from_ref(&d.recording), Selection::ValidEvents, &Thresholds::default()).unwrap();
    let drive = run(&events.recordings);
    assert_eq!(drive.verdict, None, "{}", ranking(&drive));
    assert_ne!(drive.conclusion, Conclusion::Found, "{}", drive.summary);
}
