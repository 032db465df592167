//! Unit tests of the event finder (`events.rs`), kept apart so the module stays short.
use super::*;

#[test]
fn kinds_follow_lobes_heading_and_offset() {
    assert_eq!(classify(1, 90.0, 0.0, 20.0), EventKind::SteadyTurn);
    assert_eq!(classify(1, 3.0, 0.2, 0.3), EventKind::Correction);
    assert_eq!(classify(2, 1.0, 3.5, 3.5), EventKind::LaneChange);
    assert_eq!(classify(2, 1.0, 0.4, 0.5), EventKind::Correction);
    assert_eq!(classify(3, 1.0, 0.3, 6.0), EventKind::DoubleLaneChange);
    // Three small lane-keeping corrections in a row are not a double lane change.
    assert_eq!(classify(3, 1.0, 0.3, 0.6), EventKind::Correction);
    assert_eq!(classify(5, 0.0, 0.0, 2.5), EventKind::Weave);
}

#[test]
fn lobes_of_a_double_lane_change_angle() {
    // -, +, - with the middle lobe twice as long; a small overshoot at the end is not a lobe.
    let mut x: Vec<f64> = (0..100).map(|i| -(std::f64::consts::PI * i as f64 / 100.0).sin()).collect();
    x.extend((0..200).map(|i| (std::f64::consts::PI * i as f64 / 200.0).sin()));
    x.extend((0..100).map(|i| -(std::f64::consts::PI * i as f64 / 100.0).sin()));
    x.extend((0..50).map(|i| 0.1 * (std::f64::consts::PI * i as f64 / 50.0).sin()));
    assert_eq!(lobe_peaks(&x), vec![50, 200, 350]);
}

#[test]
fn spans_merge_across_short_quiet_and_drop_blips() {
    let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
    let mut e = vec![0.0; 1000];
    e[100..200].iter_mut().for_each(|v| *v = 2.0);
    e[230..330].iter_mut().for_each(|v| *v = 2.0); // 0.3 s of quiet: the same manoeuvre
    e[400..500].iter_mut().for_each(|v| *v = 2.0); // 0.7 s: longer than 0.5 s and 35 % of 1 s
    e[600..620].iter_mut().for_each(|v| *v = 2.0); // 0.2 s: a blip
    e[800..900].iter_mut().for_each(|v| *v = 2.0);
    let spans = find_spans(&e, &t, &Thresholds::default());
    assert_eq!(spans, vec![(100, 330), (400, 500), (800, 900)]);
}

#[test]
fn bad_thresholds_are_refused_by_name() {
    let th = Thresholds { max_long_acc_mps2: -1.0, ..Thresholds::default() };
    assert!(th.validate().unwrap_err().contains("max_long_acc_mps2"));
}
