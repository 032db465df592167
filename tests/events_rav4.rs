//! The real RAV4 minute (assets/measured/rav4-2017, comma2k19, MIT) through the project's CAN
//! importer and the event finder: a highway minute of lane-keeping corrections while the speed
//! rises from 30 to 73 km/h, falls and rises again.

use std::path::{Path, PathBuf};

use steertune::analysis::events::{find_events, EventKind, Thresholds};
use steertune::data::import::{import, ImportOptions};
use steertune::data::Recording;

fn rav4() -> Recording {
    let dir: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/measured/rav4-2017");
    let opts = ImportOptions { dbc: Some(dir.join("toyota_2017.dbc")), ..ImportOptions::default() };
    import(&dir.join("rav4_2018-08-02_seg40.log"), &opts).unwrap().recording
}

/// Samples of the recording inside [t0, t1].
fn within<'a>(rec: &'a Recording, x: &'a [f64], t0: f64, t1: f64) -> impl Iterator<Item = f64> + 'a {
    rec.time_s.iter().zip(x).filter(move |(t, _)| **t >= t0 && **t <= t1).map(|(_, v)| *v)
}

#[test]
fn the_corrections_of_the_rav4_minute_are_found_and_the_speed_varying_ones_refused() {
    let rec = rav4();
    let found = find_events(&rec, &Thresholds::default()).unwrap();
    // Highway lane keeping: small corrections only (within -5..+3 deg of steering).
    assert!(found.events.len() >= 5, "{:#?}", found.events);
    assert!(found.events.iter().all(|e| e.kind == EventKind::Correction && e.peak_angle_deg < 6.0), "{:#?}", found.events);
    // The larger S-shaped correction at about 9-13 s (the data's README) is one of them.
    assert!(found.events.iter().any(|e| e.start_s < 9.5 && e.end_s > 10.0 && e.peak_angle_deg > 3.0), "{:#?}", found.events);
    let mut speed_varying = 0;
    for e in &found.events {
        // Independently of the finder: the speed's spread and its mean slope over the event.
        let v: Vec<f64> = within(&rec, &rec.speed_mps, e.start_s, e.end_s).collect();
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let spread = v.iter().map(|x| (x - mean).abs()).fold(0.0, f64::max) / mean;
        let slope = (v[v.len() - 1] - v[0]) / (e.end_s - e.start_s);
        if spread > 0.10 || slope.abs() > 0.5 {
            speed_varying += 1;
            let why = e.invalid_reason().expect("a speed-varying event is invalid");
            assert!(why.contains("speed varies") || why.contains("longitudinal acceleration"), "{why}");
        }
        if spread > 0.105 {
            assert!(e.invalid_reason().unwrap().contains(&format!("speed varies by {:.0} %", 100.0 * spread)), "{:?}", e.invalid_reasons);
        }
    }
    assert!(speed_varying >= 2, "{:#?}", found.events);
}

#[test]
fn the_rav4_straights_give_the_sensor_offsets() {
    let rec = rav4();
    let found = find_events(&rec, &Thresholds::default()).unwrap();
    let o = found.offsets;
    // The car never stops in this minute.
    assert_eq!(o.at_rest.samples, 0);
    assert!(o.at_rest.angle_deg.is_none());
    // Outside the events: the medians of the raw samples, recomputed here.
    let outside = |x: &[f64]| {
        let mut v: Vec<f64> = rec
            .time_s
            .iter()
            .zip(x)
            .filter(|(t, _)| !found.events.iter().any(|e| **t >= e.start_s && **t <= e.end_s))
            .map(|(_, v)| *v)
            .collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let s = o.driving_straight;
    assert!(s.samples > rec.len() / 2, "{s:?}");
    assert!((s.angle_deg.unwrap() - outside(&rec.steer_angle_rad).to_degrees()).abs() < 0.11, "{s:?}");
    assert!((s.lat_acc_g.unwrap() - outside(rec.lat_acc_mps2.as_ref().unwrap()) / 9.81).abs() < 0.004, "{s:?}");
    // The torque sensor has no scale: its straight-ahead reading is given in counts.
    assert!(s.torque_nm.is_none());
    let raw = &rec.extra.iter().find(|(k, _)| k == "steer_torque_raw").unwrap().1;
    assert!((s.torque_raw.unwrap() - outside(raw)).abs() < 1.0, "{s:?}");
    // A gyro bias (or a gentle curve): the yaw rate reads about -0.45 deg/s going straight.
    assert!((s.yaw_rate_dps.unwrap() + 0.45).abs() < 0.15, "{s:?}");
}
