//! Open-loop replay of a recording (MODEL.md §5, §11, §13): the recorded steering wheel angle and speed
//! drive the model; the outputs are what the car's sensors would have read.
//!
//! The recorded angle is first smoothed with the zero-phase Butterworth filter at 5 Hz (MODEL.md §5
//! choice: an encoder quantised to 0.5 deg times ks = 170 Nm/rad would otherwise inject 1.5 Nm
//! steps into the torsion torque), and both theta and its derivatives come from the smoothed angle
//! (central differences). A sensor's zero offset (`sensor_offsets` effect) is removed from the input
//! and added to the outputs, so the model sees the true angle. The longitudinal acceleration (an
//! input of the `long_load_transfer` effect) is the derivative of the speed after a zero-phase
//! low-pass at 2 Hz (`long_load_transfer::longitudinal_accel`); vx itself is used as recorded.

use super::integrator::DEFAULT_DT;
use super::stepper;
use super::{check_state, SimError};
use crate::data::schema::META_TORQUE_SENSOR;
use crate::data::Recording;
use crate::model::effects::long_load_transfer::{longitudinal_accel, ACCEL_SMOOTHING_HZ};
use crate::model::{Input, Model, TorqueSensor};
use crate::signal::{butterworth, resample};

/// Default smoothing cut-off for the recorded angle, Hz.
pub const ANGLE_SMOOTHING_HZ: f64 = 5.0;

/// Inputs of a replay on a uniform grid, prepared once per recording (a fit replays it hundreds of
/// times).
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayInput {
    /// Uniform time grid, s.
    pub t: Vec<f64>,
    /// Smoothed measured angle, rad (the sensor offset is still in it).
    pub theta: Vec<f64>,
    pub theta_dot: Vec<f64>,
    pub theta_ddot: Vec<f64>,
    pub vx: Vec<f64>,
    /// Longitudinal acceleration, m/s^2: the logged accelerometer's, else from the speed (`longitudinal_accel`).
    pub ax: Vec<f64>,
    /// Sample times of the original recording (outputs are returned there).
    pub t_recorded: Vec<f64>,
    /// True when `ax` is a logged longitudinal accelerometer's (specific force), false when it is
    /// the speed's derivative.
    pub ax_measured: bool,
    /// The road's bank angle along the recording, rad on the grid `t` (empty: a level road):
    /// the `road_bank` profile a diagnosis estimated (`analysis::road`), applied scaled by the
    /// effect's parameter.
    pub bank: Vec<f64>,
    /// Where the recording's torque is measured (`torque_sensor` metadata): the replay's torque
    /// output is read there.
    pub torque_sensor: TorqueSensor,
    /// True when the recording was resampled to a uniform grid.
    pub resampled: bool,
}

impl ReplayInput {
    pub fn from_recording(rec: &Recording, smoothing_hz: f64) -> Result<Self, SimError> {
        let err = |m: String| SimError::Input(format!("{}: {m}", rec.source));
        if rec.len() < 7 {
            return Err(err(format!("{} samples; a replay needs at least 7", rec.len())));
        }
        // A negative or NaN cut-off used to act as 0 (no smoothing) without a word.
        if !(smoothing_hz.is_finite() && smoothing_hz >= 0.0) {
            return Err(err(format!("angle smoothing cut-off {smoothing_hz} Hz must be 0 (none) or a positive number")));
        }
        let uniform = resample::is_uniform(&rec.time_s, 1e-3);
        let (t, angle, speed) = if uniform {
            (rec.time_s.clone(), rec.steer_angle_rad.clone(), rec.speed_mps.clone())
        } else {
            let dt = resample::median_step(&rec.time_s).ok_or_else(|| err("cannot find a sample step".into()))?;
            // The integrator steps uniformly: a gap is never bridged (the fit and `replay` split there).
            if let Some((at, len)) = resample::longest_gap(&rec.time_s, dt) {
                return Err(err(format!(
                    "its clock has a gap of {len:.1} s at {at:.2} s; a replay runs on one stretch of samples, so replay the stretches apart"
                )));
            }
            let t = resample::uniform_grid_checked(rec.time_s[0], rec.time_s[rec.len() - 1], dt)
                .map_err(|e| err(format!("cannot resample onto a uniform {dt} s grid: {e}")))?;
            let a = resample::interp_linear_many(&rec.time_s, &rec.steer_angle_rad, &t);
            let v = resample::interp_linear_many(&rec.time_s, &rec.speed_mps, &t);
            (t, a, v)
        };
        let h = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
        let fs = 1.0 / h;
        let theta = if smoothing_hz > 0.0 {
            butterworth::lowpass_zero_phase(&angle, fs, smoothing_hz)
                .map_err(|e| err(format!("cannot smooth the steering angle at {smoothing_hz} Hz: {e}")))?
        } else {
            angle
        };
        let theta_dot = central_difference(&theta, h);
        let theta_ddot = central_difference(&theta_dot, h);
        // The load transfer follows the longitudinal specific force: the accelerometer's when one is
        // logged (a grade is in it, as in the tyres' forces), else the speed's derivative (MODEL.md §12.1).
        let ax_measured = rec.long_acc().is_some();
        let ax = match rec.long_acc() {
            Some(a) => {
                let a = if uniform { a.to_vec() } else { resample::interp_linear_many(&rec.time_s, a, &t) };
                if fs > 2.0 * ACCEL_SMOOTHING_HZ {
                    butterworth::lowpass_zero_phase(&a, fs, ACCEL_SMOOTHING_HZ)
                        .map_err(|e| err(format!("cannot smooth the longitudinal acceleration at {ACCEL_SMOOTHING_HZ} Hz: {e}")))?
                } else {
                    a
                }
            }
            None => longitudinal_accel(&speed, fs).map_err(err)?,
        };
        let torque_sensor = torque_sensor_of(rec);
        Ok(ReplayInput {
            t,
            theta,
            theta_dot,
            theta_ddot,
            vx: speed,
            ax,
            ax_measured,
            t_recorded: rec.time_s.clone(),
            resampled: !uniform,
            bank: Vec::new(),
            torque_sensor,
        })
    }

    /// The same input with an angle error `e` (rad, on the uniform grid `t`) added before the
    /// smoothing, as a sensor error would have been: what the measurement floor replays.
    pub fn with_angle_error(&self, e: &[f64], smoothing_hz: f64) -> Result<Self, SimError> {
        if e.len() != self.t.len() {
            return Err(SimError::Input(format!("an angle error of {} samples for an input of {}", e.len(), self.t.len())));
        }
        let h = (self.t[self.t.len() - 1] - self.t[0]) / (self.t.len() - 1) as f64;
        // The smoothing is linear: smooth(angle + e) = theta + smooth(e).
        let de = if smoothing_hz > 0.0 {
            butterworth::lowpass_zero_phase(e, 1.0 / h, smoothing_hz)
                .map_err(|m| SimError::Input(format!("cannot smooth the angle error: {m}")))?
        } else {
            e.to_vec()
        };
        let theta: Vec<f64> = self.theta.iter().zip(&de).map(|(a, b)| a + b).collect();
        let theta_dot = central_difference(&theta, h);
        let theta_ddot = central_difference(&theta_dot, h);
        Ok(ReplayInput { theta, theta_dot, theta_ddot, ..self.clone() })
    }

    /// The input at the fraction `frac` of sample interval `k`; the road bank scaled by
    /// `bank_gain` (the `road_bank` parameter; 0 leaves the road level).
    fn input_at(&self, k: usize, frac: f64, angle_offset: f64, bank_gain: f64) -> Input {
        let lerp = |v: &[f64]| {
            let a = v[k];
            let b = v[(k + 1).min(v.len() - 1)];
            a + frac * (b - a)
        };
        let bank_accel =
            if bank_gain != 0.0 && !self.bank.is_empty() { crate::model::G * (bank_gain * lerp(&self.bank)).sin() } else { 0.0 };
        Input {
            theta: lerp(&self.theta) - angle_offset,
            theta_dot: lerp(&self.theta_dot),
            theta_ddot: lerp(&self.theta_ddot),
            vx: lerp(&self.vx),
            ax: lerp(&self.ax),
            bank_accel,
        }
    }
}

/// Where a recording's torque channel is measured (`torque_sensor` metadata; a measurement wheel
/// when the key is absent or not understood).
pub fn torque_sensor_of(rec: &Recording) -> TorqueSensor {
    rec.meta(META_TORQUE_SENSOR).and_then(TorqueSensor::from_name).unwrap_or_default()
}

/// Central differences (one-sided at the ends).
pub fn central_difference(x: &[f64], h: f64) -> Vec<f64> {
    let n = x.len();
    let mut d = vec![0.0; n];
    if n < 2 {
        return d;
    }
    d[0] = (x[1] - x[0]) / h;
    d[n - 1] = (x[n - 1] - x[n - 2]) / h;
    for i in 1..n - 1 {
        d[i] = (x[i + 1] - x[i - 1]) / (2.0 * h);
    }
    d
}

/// Model outputs at the recording's sample times, SI units, as sensors would read them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayRun {
    pub t: Vec<f64>,
    pub lat_acc: Vec<f64>,
    pub torque: Vec<f64>,
    pub wheel_angle: Vec<f64>,
    pub yaw_rate: Vec<f64>,
}

/// Replay with the default integration step.
pub fn replay(model: &Model, input: &ReplayInput) -> Result<ReplayRun, SimError> {
    replay_with_step(model, input, DEFAULT_DT)
}

/// Replay with at most `dt_max` per integration step (each sample interval is split evenly).
pub fn replay_with_step(model: &Model, input: &ReplayInput, dt_max: f64) -> Result<ReplayRun, SimError> {
    let model = &model.with_torque_sensor(input.torque_sensor);
    let n = input.t.len();
    let off = model.angle_offset();
    let h = (input.t[n - 1] - input.t[0]) / (n - 1) as f64;
    let vx_max = input.vx.iter().copied().fold(0.0, f64::max);
    let sub = stepper::substeps(model, h, dt_max, vx_max);
    let wb = model.params[crate::model::P::RoadBank];
    let mut x = model.equilibrium(&input.input_at(0, 0.0, off, wb));
    let mut out = ReplayRun { t: input.t.clone(), ..Default::default() };
    for v in [&mut out.lat_acc, &mut out.torque, &mut out.wheel_angle, &mut out.yaw_rate] {
        v.reserve(n);
    }
    for k in 0..n {
        let t = input.t[k];
        check_state(&x, t)?;
        let o = model.outputs(&x, &input.input_at(k, 0.0, off, wb));
        out.lat_acc.push(o.ay_measured);
        out.torque.push(o.torque_measured);
        out.wheel_angle.push(o.delta);
        out.yaw_rate.push(o.yaw_rate);
        if k + 1 == n {
            break;
        }
        x = stepper::advance(model, &x, h, sub, |f| input.input_at(k, f, off, wb));
    }
    if input.resampled {
        let back = |v: &[f64]| resample::interp_linear_many(&input.t, v, &input.t_recorded);
        out = ReplayRun {
            t: input.t_recorded.clone(),
            lat_acc: back(&out.lat_acc),
            torque: back(&out.torque),
            wheel_angle: back(&out.wheel_angle),
            yaw_rate: back(&out.yaw_rate),
        };
    }
    Ok(out)
}
