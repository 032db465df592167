//! Drives on a road that is not level (MODEL.md §12.2): a course of curves and straights given by
//! its curvature along the distance, with a bank and a grade that change along it, driven lap
//! after lap at the speeds given. The steering angle is the steady state of each curve (the true
//! car's own, `model::derived::steady_state`, for the lateral acceleration the tyres must give on
//! the banked road) eased in and out, plus a driver's small remnant; the true car is replayed on
//! the bank at the distance it has driven, and measured as a logger would (`synth::measure`), with
//! a longitudinal accelerometer that reads the grade.

use super::{measure, run_rng, NoiseModel, LOGGER_DT};
use crate::data::schema::META_SYNTHETIC;
use crate::data::Recording;
use crate::model::derived::steady_state;
use crate::model::{Model, Params, G, P};
use crate::signal::butterworth;
use crate::sim::replay::{replay_with_step, ReplayInput};

/// A course: segments of constant curvature (length m, curvature 1/m, positive to the left), and
/// the road's bank and grade along the distance (rad, functions of the distance into the lap).
pub struct Course {
    pub segments: Vec<(f64, f64)>,
    pub bank: fn(f64) -> f64,
    pub grade: fn(f64) -> f64,
}

impl Course {
    /// The lap's length, m.
    pub fn length(&self) -> f64 {
        self.segments.iter().map(|s| s.0).sum()
    }

    /// The curvature at distance `s` into the lap, eased over 30 m at each change (a clothoid's
    /// smoothness, as a road's transition curves have).
    pub fn curvature(&self, s: f64) -> f64 {
        const EASE_M: f64 = 30.0;
        let s = s.rem_euclid(self.length());
        let raw = |x: f64| {
            let mut at = 0.0;
            for &(len, k) in &self.segments {
                if x < at + len {
                    return k;
                }
                at += len;
            }
            self.segments.last().map_or(0.0, |s| s.1)
        };
        // The mean over the easing window: a linear ramp across each change.
        let n = 16;
        (0..n).map(|i| raw((s - EASE_M * 0.5 + EASE_M * (i as f64 + 0.5) / n as f64).rem_euclid(self.length()))).sum::<f64>() / n as f64
    }
}

/// One banked curve on an ordinary road: a level S-bend (radius 150 m each way), a 200 m left curve
/// of radius 120 m banked at 3 deg (the bank rising and falling over 60 m about the curve's ends,
/// as a road's superelevation runs off along its transition curve), and a level S-bend after it. The level bends show the car's own yaw response, which a bank that
/// changes just where a curve begins could otherwise stand in for.
pub fn banked_curve() -> Course {
    Course {
        segments: vec![
            (80.0, 0.0),
            (60.0, 1.0 / 150.0),
            (60.0, -1.0 / 150.0),
            (80.0, 0.0),
            (200.0, 1.0 / 120.0),
            (100.0, 0.0),
            (60.0, -1.0 / 150.0),
            (60.0, 1.0 / 150.0),
            (100.0, 0.0),
        ],
        bank: |s| {
            let up = ((s - 250.0) / 60.0).clamp(0.0, 1.0);
            let down = ((530.0 - s) / 60.0).clamp(0.0, 1.0);
            3f64.to_radians() * up.min(down)
        },
        grade: |_| 0.0,
    }
}

/// A closed lap of about 1.3 km: two left curves and a right one, each banked differently, a crest
/// and a dip in the grade.
pub fn lap() -> Course {
    Course {
        segments: vec![
            (120.0, 0.0),
            (180.0, 1.0 / 100.0),
            (200.0, 0.0),
            (150.0, -1.0 / 90.0),
            (250.0, 0.0),
            (220.0, 1.0 / 70.0),
            (180.0, 0.0),
        ],
        bank: |s| {
            let bump = |c: f64, w: f64, a: f64| a * (-((s - c) / w).powi(2)).exp();
            (bump(210.0, 70.0, 4.0) + bump(575.0, 60.0, -2.5) + bump(1010.0, 80.0, 3.0)).to_radians()
        },
        grade: |s| (2.0 * (2.0 * std::f64::consts::PI * s / 1300.0).sin()).to_radians(),
    }
}

/// A highway loop of about 7.2 km: straights of 0.6-1.5 km and sweeping curves of radius 600-1500 m
/// both ways (0.07-0.2 g at 110-130 km/h), each curve banked into itself by a highway's
/// superelevation (1.5-3 deg, run off over 80 m), a long gentle grade of up to 2 %.
pub fn highway() -> Course {
    Course {
        segments: vec![
            (1200.0, 0.0),
            (500.0, 1.0 / 800.0),
            (900.0, 0.0),
            (400.0, -1.0 / 600.0),
            (1500.0, 0.0),
            (700.0, 1.0 / 1500.0),
            (600.0, 0.0),
            (450.0, -1.0 / 1000.0),
            (950.0, 0.0),
        ],
        bank: |s| {
            let curve = |a: f64, b: f64, deg: f64| {
                let up = ((s - a + 40.0) / 80.0).clamp(0.0, 1.0);
                let down = ((b + 40.0 - s) / 80.0).clamp(0.0, 1.0);
                deg * up.min(down)
            };
            (curve(1200.0, 1700.0, 2.5) + curve(2600.0, 3000.0, -3.0) + curve(4500.0, 5200.0, 1.5) + curve(5800.0, 6250.0, -2.0))
                .to_radians()
        },
        grade: |s| (1.1 * (2.0 * std::f64::consts::PI * s / 7200.0).sin()).to_radians(),
    }
}

/// The drive: `laps` laps of `course` at the speeds given (km/h, one per lap; the speed changes
/// at the start line over 3 s), from the true car `truth` (its `road_bank` set to 1: the bank
/// acts in full), with realistic noise. Returns the recording and the true bank at each sample.
pub fn drive(truth: &Params, course: &Course, speeds_kmh: &[f64], seed: u64) -> Result<(Recording, Vec<f64>, Vec<f64>), String> {
    let truth = truth.with(P::RoadBank, 1.0);
    let lap = course.length();
    let mut t = Vec::new();
    let (mut v, mut s) = (Vec::new(), Vec::new());
    let mut dist = 0.0;
    let mut time = 0.0;
    for (i, &kmh) in speeds_kmh.iter().enumerate() {
        let target = kmh / 3.6;
        let from = if i == 0 { target } else { speeds_kmh[i - 1] / 3.6 };
        let end = lap * (i + 1) as f64;
        while dist < end {
            let since = dist - lap * i as f64;
            let speed = from + (target - from) * (since / (3.0 * target)).clamp(0.0, 1.0);
            t.push(time);
            v.push(speed);
            s.push(dist);
            dist += speed * LOGGER_DT;
            time += LOGGER_DT;
        }
    }
    let n = t.len();
    // The steady-state angle for each curve on the banked road, then the remnant.
    let mut theta = Vec::with_capacity(n);
    for k in 0..n {
        let (kappa, bank) = (course.curvature(s[k]), (course.bank)(s[k].rem_euclid(lap)));
        let ay_tyres = v[k] * v[k] * kappa - G * bank.sin();
        let ss = steady_state(&truth, v[k], ay_tyres).ok_or("a curve beyond the tyres' grip")?;
        theta.push(if ay_tyres.abs() < 1e-9 { 0.0 } else { ss.theta });
    }
    // A driver's hands are slower than a curvature map: the command through a 1 Hz zero-phase
    // low-pass (the replay smooths a recorded angle at 5 Hz, which must not change it).
    let mut theta = butterworth::lowpass_zero_phase(&theta, 1.0 / LOGGER_DT, 1.0).map_err(|e| e.to_string())?;
    let mut rng = run_rng(seed, 0);
    let white: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let remnant = butterworth::lowpass_zero_phase(&white, 1.0 / LOGGER_DT, 0.5).map_err(|e| e.to_string())?;
    let rms = (remnant.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt().max(1e-12);
    for (a, r) in theta.iter_mut().zip(&remnant) {
        *a += 0.4f64.to_radians() * r / rms;
    }
    let mut rec = Recording::new("road");
    rec.time_s = t;
    rec.steer_angle_rad = theta;
    rec.speed_mps = v.clone();
    rec.lat_acc_mps2 = Some(vec![0.0; n]);
    let mut input = ReplayInput::from_recording(&rec, 0.0).map_err(|e| e.to_string())?;
    let bank: Vec<f64> = s.iter().map(|x| (course.bank)(x.rem_euclid(lap))).collect();
    input.bank = bank.clone();
    let model = Model::new(&truth).map_err(|e| e.to_string())?;
    let out = replay_with_step(&model, &input, 1e-3).map_err(|e| e.to_string())?;
    rec.lat_acc_mps2 = Some(out.lat_acc);
    rec.steer_torque_nm = Some(out.torque);
    rec.yaw_rate_radps = Some(out.yaw_rate);
    // A longitudinal accelerometer reads dv/dt and the grade's g sin.
    let grade: Vec<f64> = s.iter().map(|x| (course.grade)(x.rem_euclid(lap))).collect();
    let dvdt = crate::sim::replay::central_difference(&v, LOGGER_DT);
    let mut ax: Vec<f64> = dvdt.iter().zip(&grade).map(|(a, g)| a + G * g.sin()).collect();
    let nz = NoiseModel::realistic();
    ax.iter_mut().for_each(|a| *a += nz.lat_acc_std_g * G * rng.normal());
    measure(&mut rec, &nz, &mut rng, &v);
    rec.extra.push(("long_acc_mps2".into(), ax));
    rec.metadata.retain(|(k, _)| k != META_SYNTHETIC);
    rec.set_meta(META_SYNTHETIC, "true");
    Ok((rec, bank, grade))
}
