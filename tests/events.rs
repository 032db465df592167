//! Ordinary drives: the manoeuvres of a stitched synthetic drive found against the generator's
//! truth, their per-event metrics against the same runs as separate files, validity reasons,
//! sensor offsets from the straights, and the runs a fit is given.

use std::sync::OnceLock;

use steertune::analysis::events::{find_events, EventKind, Thresholds};
use steertune::analysis::segments::{analyse, select, Selection};
use steertune::metrics;
use steertune::model::{Params, P};
use steertune::synth::drive::{generate_drive, Drive, DriveConfig};

fn drive() -> &'static Drive {
    static D: OnceLock<Drive> = OnceLock::new();
    D.get_or_init(|| generate_drive(&DriveConfig::standard(Params::nominal(), "car")).unwrap())
}

#[test]
fn every_manoeuvre_of_a_stitched_drive_is_found_once_and_nothing_else() {
    let d = drive();
    let found = find_events(&d.recording, &Thresholds::default()).unwrap();
    assert_eq!(found.events.len(), d.truth.len(), "{:#?}", found.events);
    for (truth, ev) in d.truth.iter().zip(&found.events) {
        assert!((ev.start_s - truth.start_s).abs() < 0.5, "start {} vs truth {}", ev.start_s, truth.start_s);
        assert!((ev.end_s - truth.end_s).abs() < 0.5, "end {} vs truth {}", ev.end_s, truth.end_s);
        assert_eq!(ev.kind.name(), truth.kind);
        assert!((ev.mean_speed_kmh - truth.speed_kmh).abs() < 0.5, "{} vs {}", ev.mean_speed_kmh, truth.speed_kmh);
        if truth.kind == "double_lane_change" {
            assert!(ev.valid, "{:?}", ev.invalid_reasons);
            // The cone distance from the path: the driver follows the course within 0.5 m.
            let b = truth.cone_distance_m.unwrap();
            let est = ev.cone_distance_estimate_m.unwrap();
            assert!((est - b).abs() < 0.1 * b, "b {est} vs {b}");
        } else {
            // The 8 km/h turn: found, but below the speed floor.
            assert_eq!(ev.kind, EventKind::SteadyTurn);
            assert!(!ev.valid);
            assert!(ev.invalid_reason().unwrap().contains("below the 10 km/h floor"), "{:?}", ev.invalid_reasons);
        }
    }
    // The stop is a standstill of 8 s (0.5 km/h or less, GPS noise included) with no event.
    assert!((found.standstill_s - 8.0).abs() < 1.0, "standstill {} s", found.standstill_s);
}

#[test]
fn per_event_metrics_agree_with_the_separate_runs() {
    let d = drive();
    let an = analyse(&d.recording, &Thresholds::default()).unwrap();
    let mut compared = 0;
    for (truth, run) in d.truth.iter().zip(&an.runs) {
        let Some(k) = truth.run else { continue };
        let ev = run.metrics.as_ref().expect("a valid event has metrics");
        let sep = metrics::of_recording(&d.runs[k]).unwrap();
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        assert!(rel(ev.steering_sensitivity_g_per_100deg, sep.steering_sensitivity_g_per_100deg) < 0.03, "{ev:?} vs {sep:?}");
        assert!(rel(ev.torque_gradient_nm_per_g.unwrap(), sep.torque_gradient_nm_per_g.unwrap()) < 0.03, "{ev:?} vs {sep:?}");
        assert!(rel(ev.lat_acc_range_g, sep.lat_acc_range_g) < 0.03, "{ev:?} vs {sep:?}");
        // The event's run carries its window and its speed for the comparisons.
        let rec = &run.recording;
        assert_eq!(rec.metric_window(), Some((run.event.start_s, run.event.end_s)));
        assert!((rec.test_speed_kmh().unwrap() - truth.speed_kmh).abs() < 0.5);
        assert!(rec.cone_distance_m().is_some());
        compared += 1;
    }
    assert_eq!(compared, 8);
}

#[test]
fn speed_changes_gaps_and_small_steering_make_an_event_invalid_with_the_reason() {
    let d = drive();
    let th = Thresholds::default();
    let base = find_events(&d.recording, &th).unwrap();
    let ev = &base.events[2];
    let (a, b) = (d.recording.time_s.partition_point(|&t| t < ev.start_s), d.recording.time_s.partition_point(|&t| t <= ev.end_s));

    // Speed ramping +-20 % through the manoeuvre.
    let mut rec = d.recording.clone();
    let v0 = ev.mean_speed_kmh / 3.6;
    for i in a..b {
        rec.speed_mps[i] = v0 * (0.8 + 0.4 * (i - a) as f64 / (b - a) as f64);
    }
    let got = find_events(&rec, &th).unwrap();
    let e = got.events.iter().find(|e| (e.start_s - ev.start_s).abs() < 1.0).unwrap();
    let why = e.invalid_reason().unwrap();
    assert!(why.contains("speed varies by 20 %"), "{why}");
    assert!(why.contains("longitudinal acceleration"), "{why}");

    // A logger drop-out of 0.5 s in the middle.
    let mut rec = d.recording.clone();
    let mid = (a + b) / 2;
    for v in [&mut rec.time_s, &mut rec.speed_mps, &mut rec.steer_angle_rad] {
        v.drain(mid..mid + 50);
    }
    for v in [rec.lat_acc_mps2.as_mut().unwrap(), rec.steer_torque_nm.as_mut().unwrap(), rec.yaw_rate_radps.as_mut().unwrap()] {
        v.drain(mid..mid + 50);
    }
    let got = find_events(&rec, &th).unwrap();
    let e = got.events.iter().find(|e| (e.start_s - ev.start_s).abs() < 1.0).unwrap();
    assert!(e.invalid_reason().unwrap().contains("gap of 0.51 s"), "{:?}", e.invalid_reasons);

    // The same manoeuvre needs more lateral acceleration when the limit is raised.
    let strict = Thresholds { min_lat_acc_range_g: 1.0, ..th };
    let got = find_events(&d.recording, &strict).unwrap();
    assert!(got.events[2].invalid_reason().unwrap().contains("below the 1.000 g a slope needs"), "{:?}", got.events[2]);
}

#[test]
fn straights_give_the_sensor_offsets() {
    let mut p = Params::nominal();
    p[P::AngleOffset] = 2f64.to_radians();
    p[P::LatAccOffset] = 0.15;
    p[P::TorqueOffset] = 0.3;
    let d = generate_drive(&DriveConfig::standard(p, "offsets")).unwrap();
    let found = find_events(&d.recording, &Thresholds::default()).unwrap();
    assert_eq!(found.events.len(), d.truth.len());
    for r in [found.offsets.driving_straight, found.offsets.at_rest] {
        // The angle is quantised to 0.5 deg: 2 deg is a step; noise averages out in the median.
        assert!((r.angle_deg.unwrap() - 2.0).abs() < 0.26, "{r:?}");
        assert!((r.lat_acc_g.unwrap() - 0.15 / 9.81).abs() < 0.002, "{r:?}");
        assert!((r.torque_nm.unwrap() - 0.3).abs() < 0.02, "{r:?}");
        assert!(r.samples > 500);
    }
}

#[test]
fn fits_get_moving_stretches_valid_events_or_a_time_range() {
    let d = drive();
    let th = Thresholds::default();
    let recs = [d.recording.clone()];
    // Whole: everything at or above 10 km/h. Below it, from the generator's speed profile: the
    // ramp 30 -> 0 km/h over 6 s (2 s), the 8 s stop, 0 -> 8 km/h over 3 s, the 12 s turn at 8 km/h
    // and the first 0.6 s of 8 -> 40 km/h over 10 s: 25.6 s.
    let whole = select(&recs, Selection::Whole, &th).unwrap();
    assert_eq!(whole.recordings.len(), 2);
    assert!(whole.recordings.iter().all(|r| r.speed_mps.iter().all(|&v| v >= 10.0 / 3.6)));
    let kept: f64 = whole.recordings.iter().map(|r| r.time_s[r.len() - 1] - r.time_s[0]).sum();
    let total = d.recording.time_s[d.recording.len() - 1];
    assert!((total - kept - 25.6).abs() < 0.5, "excluded {}", total - kept);
    assert!(whole.notes[0].contains("below 10 km/h (standstill or too slow for the single-track model) excluded"), "{:?}", whole.notes);

    let events = select(&recs, Selection::ValidEvents, &th).unwrap();
    assert_eq!(events.recordings.len(), 8);
    assert!(events.notes[0].contains("8 of 9 manoeuvre(s) valid"), "{:?}", events.notes);

    let range = select(&recs, Selection::TimeRange(100.0, 160.0), &th).unwrap();
    assert_eq!(range.recordings.len(), 2, "the stop splits the range");
    assert!(range.recordings[0].time_s[0] >= 100.0 && range.recordings[1].time_s.last().unwrap() <= &160.0);
    let err = select(&recs, Selection::TimeRange(500.0, 600.0), &th).unwrap_err();
    assert!(err.contains("holds no samples"), "{err}");
}

/// Every start and end within 1.5 s of the generator's truth, whatever the car: the standard drive
/// driven by the paper's nominal car, by cars 3-12 % off it with a hidden effect (the drives the
/// diagnosis tests use), with saturating tyres, and by the paper's Sim B.
#[test]
fn event_boundaries_hold_for_other_cars_and_hidden_effects() {
    let shifted = |effects: &[(P, f64)]| {
        let mut t = Params::nominal();
        for (p, f) in [(P::PinionRadius, 1.08), (P::YawInertia, 0.90), (P::AssistTMin, 1.12), (P::AssistGain, 0.92), (P::SteerTrail, 1.10)]
        {
            t[p] *= f;
        }
        for &(p, v) in effects {
            t[p] = v;
        }
        t
    };
    let sim_b = steertune::preset::Preset::parse(include_str!("../presets/paper-sim-b.json"), "paper-sim-b").unwrap().0.params;
    let cars = [
        ("speed-assist car", shifted(&[(P::AssistSpeedFactor, 0.045)])),
        ("plain car", shifted(&[])),
        ("saturating car", shifted(&[(P::Saturation, 0.7)])),
        ("Sim B", sim_b),
    ];
    for (name, params) in cars {
        let d = generate_drive(&DriveConfig::standard(params, name)).unwrap();
        let found = find_events(&d.recording, &Thresholds::default()).unwrap();
        let overlaps =
            |e: &steertune::analysis::events::Event, t: &steertune::synth::drive::TruthEvent| e.start_s < t.end_s && t.start_s < e.end_s;
        for truth in &d.truth {
            let hits: Vec<_> = found.events.iter().filter(|e| overlaps(e, truth)).collect();
            assert_eq!(hits.len(), 1, "{name}: {truth:?} is found once: {hits:#?}");
            let ev = hits[0];
            assert_eq!(ev.kind.name(), truth.kind, "{name}");
            let (ds, de) = (ev.start_s - truth.start_s, ev.end_s - truth.end_s);
            eprintln!("{name}: {} at {:.0} km/h: start {ds:+.2} s, end {de:+.2} s", truth.kind, truth.speed_kmh);
            assert!(ds.abs() <= 1.5 && de.abs() <= 1.5, "{name}: {ev:?} against {truth:?}");
        }
        // Anything else is a driver's small correction on a straight, never a valid run.
        for e in found.events.iter().filter(|e| !d.truth.iter().any(|t| overlaps(e, t))) {
            eprintln!("{name}: also {:?} at {:.2}-{:.2} s", e.kind, e.start_s, e.end_s);
            assert!(e.kind == EventKind::Correction && !e.valid, "{name}: {e:?}");
        }
    }
}
