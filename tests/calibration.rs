//! Sensor calibration as fitted quantities: a torque channel in raw counts, a lateral
//! accelerometer's gain, a gyro's bias; and the flag for an offset too large to be calibration.

use std::sync::atomic::AtomicBool;

use steertune::analysis::fit::{self, FitConfig, FitData, FitResult};
use steertune::data::signal_map::RAW_TORQUE;
use steertune::data::Recording;
use steertune::model::{Params, P};
use steertune::synth::{generate, NoiseModel, SynthConfig};

fn recs(truth: &Params) -> Vec<Recording> {
    let mut cfg = SynthConfig::new(*truth, "calibration test car");
    cfg.speeds_kmh = vec![30.0, 50.0];
    cfg.cone_distances_m = vec![35.0];
    cfg.start_x_m = 20.0;
    cfg.seed = 50;
    cfg.noise = NoiseModel::realistic();
    generate(&cfg).expect("synthetic recordings")
}

fn run(recs: &[Recording], free: Vec<P>) -> FitResult {
    let data = FitData::new(recs).unwrap();
    let cfg = FitConfig { free, ..FitConfig::default() };
    fit::fit(&data, &Params::nominal(), &cfg, &mut |_| {}, &AtomicBool::new(false)).expect("fit")
}

#[test]
fn a_torque_channel_in_raw_counts_gets_its_scale() {
    // 40 counts per Nm, in the channel the importer uses for a torque of unknown unit.
    let mut rs = recs(&Params::nominal());
    for r in &mut rs {
        let t = r.steer_torque_nm.take().unwrap();
        r.extra.push((RAW_TORQUE.into(), t.iter().map(|v| 40.0 * v).collect()));
    }
    // No calibration term asked for: the unknown unit asks for the scale itself.
    let res = run(&rs, vec![P::AssistGain]);
    let g = res.params[P::TorqueGainLog].exp();
    assert!((g / 40.0 - 1.0).abs() < 0.02, "scale {g}");
    assert!(res.calibration.iter().any(|c| c.contains("counts per Nm")), "{:?}", res.calibration);
    // The torque error is reported in Nm (the sensor's 0.05 Nm noise, 2 Hz filtered: far below 1).
    let td = res.rms_after.torque_nm.expect("torque in Nm");
    assert!(td < 0.05, "{td}");
}

#[test]
fn an_accelerometer_gain_and_a_gyro_bias_are_found_when_asked() {
    let mut rs = recs(&Params::nominal());
    for r in &mut rs {
        r.lat_acc_mps2.iter_mut().flatten().for_each(|v| *v *= 1.04);
        r.yaw_rate_radps.as_mut().unwrap().iter_mut().for_each(|v| *v += 0.01);
    }
    let res = run(&rs, vec![P::LatAccGainLog, P::YawRateBias]);
    let g = res.params[P::LatAccGainLog].exp();
    assert!((g - 1.04).abs() < 0.004, "gain {g}");
    assert!((res.params[P::YawRateBias] - 0.01).abs() < 5e-4, "bias {}", res.params[P::YawRateBias]);
    // Without the terms they are not fitted.
    let plain = run(&rs, vec![P::PinionRadius]);
    assert_eq!(plain.params[P::LatAccGainLog], 0.0);
    assert!(plain.free.iter().all(|f| f.name != "yaw_rate_bias"));
}

#[test]
fn an_angle_offset_far_beyond_the_sensor_resolution_is_flagged() {
    let flagged = |offset_deg: f64| {
        let rs = recs(&Params::nominal().with(P::AngleOffset, offset_deg.to_radians()));
        let res = run(&rs, vec![P::AngleOffset]);
        let found = res.params[P::AngleOffset].to_degrees();
        assert!((found - offset_deg).abs() < 0.1, "found {found} deg for {offset_deg}");
        res.warnings.iter().any(|w| w.contains("steering-angle offset") && w.contains("stands in"))
    };
    // The synthetic encoder's resolution is 0.5 deg: 5 steps is 2.5 deg.
    assert!(flagged(4.0));
    assert!(!flagged(1.0));
}
