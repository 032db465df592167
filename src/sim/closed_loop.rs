//! Closed-loop double lane change (MODEL.md §6-7): the preview driver steers the model along the course
//! at constant speed; the run is sampled at 100 Hz like a data logger.

use serde::Serialize;

use super::course::Course;
use super::driver::{PreviewDriver, LAG, UPDATE_PERIOD};
use super::integrator::{rk4_step, MIN_DT};
use super::{check_state, SimError};
use crate::data::schema::{
    META_CAR, META_CONE_DISTANCE_M, META_CONE_OFFSET_M, META_SYNTHETIC, META_TEST_SPEED_KMH, META_WINDOW_END_S, META_WINDOW_START_S,
};
use crate::model::{ix, Input, Model, Params, NX};

/// Slowest test speed a run accepts, km/h: slower, the course takes hours and its samples use
/// memory in proportion (0.01 km/h asked for 825 MB).
pub const MIN_SPEED_KMH: f64 = 1.0;
/// Fastest test speed a run accepts, km/h.
pub const MAX_SPEED_KMH: f64 = 360.0;

/// Integration and sampling settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SimConfig {
    /// Largest integration step, s (default: the driver's 10 ms period). The step used in each
    /// period is the largest that divides it and is no larger than this nor than the model's own
    /// bound for the torsion torque band of that period (`Model::local_max_step`), so a very stiff
    /// steering is integrated with a finer step instead of being reported as diverged.
    pub dt: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig { dt: UPDATE_PERIOD }
    }
}

/// A simulated run, sampled at the driver's 10 ms period (100 Hz). Signals are what sensors
/// would read (effects on sensors included); SI units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CourseRun {
    pub speed_mps: f64,
    pub course: Option<Course>,
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub y_desired: Vec<f64>,
    /// Steering wheel angle as measured, rad.
    pub theta: Vec<f64>,
    /// Steering wheel rate, rad/s.
    pub theta_dot: Vec<f64>,
    /// Driver torque as measured, Nm.
    pub torque: Vec<f64>,
    /// Lateral acceleration as measured, m/s^2.
    pub lat_acc: Vec<f64>,
    /// Road-wheel angle, rad.
    pub wheel_angle: Vec<f64>,
    pub yaw_rate: Vec<f64>,
    /// Sample index range of the metric window X in [X1 - 10, X3 + 20].
    pub window: (usize, usize),
}

impl CourseRun {
    /// max |Y - Yd| over the whole course, m.
    pub fn max_path_error(&self) -> f64 {
        self.y.iter().zip(&self.y_desired).map(|(y, yd)| (y - yd).abs()).fold(0.0, f64::max)
    }
    /// max |dtheta/dt|, rad/s.
    pub fn max_steer_rate(&self) -> f64 {
        self.theta_dot.iter().map(|v| v.abs()).fold(0.0, f64::max)
    }
    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// Drive the course at a constant speed (m/s) with the preview driver.
pub fn simulate_course(params: &Params, course: &Course, speed_mps: f64, cfg: &SimConfig) -> Result<CourseRun, SimError> {
    simulate_course_with_remnant(params, course, speed_mps, cfg, &[])
}

/// As [`simulate_course`], with a human steering remnant: `remnant[k]` (rad at the steering wheel)
/// is added to the driver's command at the k-th 10 ms decision (missing entries are zero). The
/// synthetic-data generator uses it so recordings carry the small unmodelled corrections of a
/// real driver.
pub fn simulate_course_with_remnant(
    params: &Params,
    course: &Course,
    speed_mps: f64,
    cfg: &SimConfig,
    remnant: &[f64],
) -> Result<CourseRun, SimError> {
    Runner::new(params, course, speed_mps, cfg, remnant)?.run_alone()
}

/// Two runs at once, each exactly as [`simulate_course`] gives it. Their RK4 steps are taken side
/// by side in one instruction stream: one run is a chain of dependent operations through the rack,
/// and two independent chains fill the processor's units that one leaves idle (about 1.4x the runs
/// per second on this machine). For sweeps and studies with many runs per thread.
pub fn simulate_course_pair(runs: [(&Params, &Course, f64); 2], cfg: &SimConfig) -> [Result<CourseRun, SimError>; 2] {
    let start = |(p, c, v): (&Params, &Course, f64)| Runner::new(p, c, v, cfg, &[]);
    let (mut a, mut b) = match (start(runs[0]), start(runs[1])) {
        (Ok(a), Ok(b)) => (a, b),
        (ra, rb) => {
            // A run that cannot start is its own error; the other runs alone.
            let alone = |r: Result<Runner, SimError>| r.and_then(Runner::run_alone);
            return [alone(ra), alone(rb)];
        }
    };
    loop {
        let (pa, pb) = (a.begin_period(), b.begin_period());
        match (pa, pb) {
            (Ok(Some(pa)), Ok(Some(pb))) => {
                let both = pa.steps.min(pb.steps);
                for _ in 0..both {
                    (a.s, b.s) = rk4_step_pair(
                        &a.s,
                        pa.dt,
                        #[inline(always)]
                        |st| a.rates(st, pa.theta_c),
                        &b.s,
                        pb.dt,
                        #[inline(always)]
                        |st| b.rates(st, pb.theta_c),
                    );
                }
                a.steps(&pa, both);
                b.steps(&pb, both);
            }
            // One run has ended (or failed): the other goes on alone from this period.
            (ra, rb) => {
                let rest = |mut r: Runner, p: Result<Option<Period>, SimError>| -> Result<CourseRun, SimError> {
                    match p? {
                        Some(p) => {
                            r.steps(&p, 0);
                            r.run_alone()
                        }
                        None => Ok(r.finish()),
                    }
                };
                return [rest(a, ra), rest(b, rb)];
            }
        }
    }
}

/// Two RK4 steps of independent systems, their stages interleaved (see [`simulate_course_pair`]);
/// each lane's arithmetic is exactly `rk4_step`'s.
#[inline(always)]
fn rk4_step_pair<const N: usize>(
    xa: &[f64; N],
    ha: f64,
    fa: impl Fn(&[f64; N]) -> [f64; N],
    xb: &[f64; N],
    hb: f64,
    fb: impl Fn(&[f64; N]) -> [f64; N],
) -> ([f64; N], [f64; N]) {
    let axpy = |x: &[f64; N], a: f64, k: &[f64; N]| {
        let mut out = *x;
        for i in 0..N {
            out[i] += a * k[i];
        }
        out
    };
    let (a1, b1) = (fa(xa), fb(xb));
    let (a2, b2) = (fa(&axpy(xa, 0.5 * ha, &a1)), fb(&axpy(xb, 0.5 * hb, &b1)));
    let (a3, b3) = (fa(&axpy(xa, 0.5 * ha, &a2)), fb(&axpy(xb, 0.5 * hb, &b2)));
    let (a4, b4) = (fa(&axpy(xa, ha, &a3)), fb(&axpy(xb, hb, &b3)));
    let (mut oa, mut ob) = (*xa, *xb);
    for i in 0..N {
        oa[i] += ha / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        ob[i] += hb / 6.0 * (b1[i] + 2.0 * b2[i] + 2.0 * b3[i] + b4[i]);
    }
    (oa, ob)
}

/// One driver period's integration: the command held over it and its RK4 sub-steps.
#[derive(Clone, Copy, Debug)]
struct Period {
    theta_c: f64,
    steps: usize,
    dt: f64,
}

/// A closed-loop run between driver periods: everything the loop carries from one to the next.
struct Runner<'a> {
    model: Model,
    driver: PreviewDriver,
    course: Course,
    params: Params,
    remnant: &'a [f64],
    max_dt: f64,
    vx: f64,
    end_x: f64,
    t_max: f64,
    straight_is_fixed: bool,
    /// Augmented state: the model's states and the steering wheel angle theta (last slot).
    s: [f64; NX + 1],
    ts_prev: f64,
    k: usize,
    run: CourseRun,
}

impl<'a> Runner<'a> {
    fn new(params: &Params, course: &Course, speed_mps: f64, cfg: &SimConfig, remnant: &'a [f64]) -> Result<Self, SimError> {
        course.validate().map_err(SimError::Input)?;
        let kmh = speed_mps * 3.6;
        if !(kmh.is_finite() && (MIN_SPEED_KMH..=MAX_SPEED_KMH).contains(&kmh)) {
            return Err(SimError::Input(format!("speed {kmh} km/h is outside the range [{MIN_SPEED_KMH}, {MAX_SPEED_KMH}] km/h")));
        }
        if !(cfg.dt.is_finite() && cfg.dt > 0.0) {
            return Err(SimError::Input(format!("integration step {} s must be positive", cfg.dt)));
        }
        let model = Model::new(params)?;
        let vx = speed_mps;
        let end_x = course.end_x();
        // The heading and the run-out make the car take a little longer than end_x / vx.
        let n_est = (1.1 * end_x / vx / UPDATE_PERIOD) as usize + 16;
        let mut run = CourseRun { speed_mps, course: Some(*course), ..Default::default() };
        for v in [
            &mut run.t,
            &mut run.x,
            &mut run.y,
            &mut run.y_desired,
            &mut run.theta,
            &mut run.theta_dot,
            &mut run.torque,
            &mut run.lat_acc,
            &mut run.wheel_angle,
            &mut run.yaw_rate,
        ] {
            v.reserve(n_est);
        }
        // Until the driver's preview reaches the first cone, the car goes straight from the zero
        // state: if that state is a fixed point of the model (every derivative but X' = vx
        // exactly zero, which holds unless an effect moves a straight car), those periods only
        // advance X, and they are advanced with exactly the arithmetic the RK4 step would do.
        // Bit-identical runs, a quarter fewer steps at 10 km/h.
        let straight_is_fixed = {
            let d = model.derivatives(&[0.0; NX], &Input { vx, ..Input::default() });
            d.iter().enumerate().all(|(i, &v)| if i == ix::X { v == vx } else { v == 0.0 })
        };
        Ok(Runner {
            model,
            driver: PreviewDriver::new(params, speed_mps, course),
            course: *course,
            params: *params,
            remnant,
            max_dt: cfg.dt,
            vx,
            end_x,
            t_max: 2.0 * end_x / vx + 10.0,
            straight_is_fixed,
            s: [0.0; NX + 1],
            ts_prev: 0.0,
            k: 0,
            run,
        })
    }

    /// The model's inputs at an augmented state under the command `theta_c`.
    #[inline(always)]
    fn input(&self, s: &[f64; NX + 1], theta_c: f64) -> Input {
        let theta = s[NX];
        // A product, not a division: this is on every RK4 stage's chain of dependent operations.
        let theta_dot = (theta_c - theta) * (1.0 / LAG);
        // Constant speed: ax = 0 (`long_load_transfer` is inert in the closed loop).
        Input { theta, theta_dot, theta_ddot: -theta_dot * (1.0 / LAG), vx: self.vx, ax: 0.0, bank_accel: 0.0 }
    }

    /// d/dt of the augmented state.
    #[inline(always)]
    fn rates(&self, st: &[f64; NX + 1], theta_c: f64) -> [f64; NX + 1] {
        let u = self.input(st, theta_c);
        let xs: &[f64; NX] = st[..NX].try_into().expect("slice of NX");
        let d = self.model.derivatives(xs, &u);
        let mut out = [0.0; NX + 1];
        out[..NX].copy_from_slice(&d);
        out[NX] = u.theta_dot;
        out
    }

    /// Sample the state at the start of the next driver period, then return that period's
    /// integration, or None when the course is done. Straight lead-in periods are advanced here
    /// and come back with no steps.
    fn begin_period(&mut self) -> Result<Option<Period>, SimError> {
        let t = self.k as f64 * UPDATE_PERIOD;
        self.k += 1;
        // States decaying after the lane change would reach subnormal numbers, whose arithmetic is
        // tens of times slower; below 1e-200 of their units they are zero for every output.
        for v in self.s.iter_mut() {
            if f64::abs(*v) < 1e-200 {
                *v = 0.0;
            }
        }
        let s = self.s;
        let x: [f64; NX] = s[..NX].try_into().expect("slice of NX");
        check_state(&x, t)?;
        let theta_c = self.driver.command(&x, s[NX]) + self.remnant.get(self.run.t.len()).copied().unwrap_or(0.0);
        // The inertia term Js theta'' is added from the sampled angle after the run (`finish`).
        let u = Input { theta_ddot: 0.0, ..self.input(&s, theta_c) };
        let o = self.model.outputs(&x, &u);
        let run = &mut self.run;
        run.t.push(t);
        run.x.push(x[ix::X]);
        run.y.push(x[ix::Y]);
        run.y_desired.push(self.course.desired_y(x[ix::X]));
        run.theta.push(o.theta_measured);
        run.theta_dot.push(u.theta_dot);
        run.torque.push(o.torque_measured);
        run.lat_acc.push(o.ay_measured);
        run.wheel_angle.push(o.delta);
        run.yaw_rate.push(o.yaw_rate);
        if x[ix::X] >= self.end_x || t > self.t_max {
            return Ok(None);
        }
        // Step for this period from the torsion torque band it can reach (docs/MODEL.md §5): the
        // torque now, widened by twice its last change and a quarter newton metre.
        let ts = o.torsion.abs();
        let margin = 0.25 + 2.0 * (ts - self.ts_prev).abs();
        self.ts_prev = ts;
        let h = self.max_dt.min(self.model.local_max_step((ts - margin).max(0.0), ts + margin, self.vx)).max(MIN_DT);
        let steps = (UPDATE_PERIOD / h - 1e-9).ceil().max(1.0) as usize;
        let dt = UPDATE_PERIOD / steps as f64;
        if self.straight_is_fixed && theta_c == 0.0 && s.iter().enumerate().all(|(i, &v)| i == ix::X || v == 0.0) {
            let vx = self.vx;
            for _ in 0..steps {
                self.s[ix::X] += dt / 6.0 * (vx + 2.0 * vx + 2.0 * vx + vx);
            }
            return Ok(Some(Period { theta_c, steps: 0, dt }));
        }
        Ok(Some(Period { theta_c, steps, dt }))
    }

    /// The rest of the run on its own.
    fn run_alone(mut self) -> Result<CourseRun, SimError> {
        while let Some(p) = self.begin_period()? {
            self.steps(&p, 0);
        }
        Ok(self.finish())
    }

    /// The period's RK4 sub-steps from the `from`-th on.
    #[inline]
    fn steps(&mut self, p: &Period, from: usize) {
        for _ in from..p.steps {
            self.s = rk4_step(
                &self.s,
                p.dt,
                #[inline(always)]
                |_, st| self.rates(st, p.theta_c),
            );
        }
    }

    /// The sampled run, with the steering-wheel inertia torque and the metric window.
    fn finish(self) -> CourseRun {
        let mut run = self.run;
        // Steering-wheel inertia (eq. 16, Td = Ts + Js theta''): the driver commands a new rate
        // every 10 ms, so theta' jumps at each decision and the instantaneous theta'' between
        // decisions (-theta'/LAG) misses the jumps; alone it would act as a negative damping.
        // What a torque sensor averaging over one logger sample reads is Js times the mean
        // acceleration over the sample: the three-point second difference of the sampled angle
        // (jumps included). The replay differs on purpose (docs/MODEL.md §5.3: central difference
        // of the central difference of the smoothed angle, five samples): a recorded angle is
        // quantised and noisy, this one is exact, and the three-point stencil makes the inertia's
        // net work and impulse exact (test below).
        let js = self.params[crate::model::P::SteeringWheelInertia];
        if js != 0.0 {
            let (th, n) = (&run.theta, run.theta.len());
            for k in 1..n.saturating_sub(1) {
                run.torque[k] += js * (th[k + 1] - 2.0 * th[k] + th[k - 1]) / (UPDATE_PERIOD * UPDATE_PERIOD);
            }
        }
        let (w0, w1) = self.course.metric_window();
        let first = run.x.iter().position(|&x| x >= w0).unwrap_or(0);
        let last = run.x.iter().rposition(|&x| x <= w1).map_or(run.len(), |i| i + 1);
        run.window = (first, last.max(first));
        run
    }
}

impl CourseRun {
    /// The run as a canonical recording (what a logger on the simulated car would have written),
    /// plus the course columns x_m, y_m, y_desired_m and wheel_angle_deg. The metric window is
    /// stored as metadata so `metrics` on the file reproduces the simulation's metrics.
    pub fn to_recording(&self, car: &str) -> crate::data::Recording {
        let course = self.course.unwrap_or(Course::paper(35.0));
        let n = self.len();
        let (w0, w1) = self.window;
        let mut metadata = vec![
            (META_CAR.to_string(), car.to_string()),
            (META_CONE_OFFSET_M.to_string(), course.cone_offset.to_string()),
            (META_CONE_DISTANCE_M.to_string(), course.cone_distance.to_string()),
            (META_TEST_SPEED_KMH.to_string(), format!("{}", (self.speed_mps * 3.6 * 1e6).round() / 1e6)),
            (META_SYNTHETIC.to_string(), "true".to_string()),
        ];
        if w1 > w0 {
            metadata.push((META_WINDOW_START_S.to_string(), self.t[w0].to_string()));
            metadata.push((META_WINDOW_END_S.to_string(), self.t[w1 - 1].to_string()));
        }
        crate::data::Recording {
            source: format!("simulation of {car}"),
            metadata,
            time_s: self.t.clone(),
            speed_mps: vec![self.speed_mps; n],
            steer_angle_rad: self.theta.clone(),
            lat_acc_mps2: Some(self.lat_acc.clone()),
            steer_torque_nm: Some(self.torque.clone()),
            yaw_rate_radps: Some(self.yaw_rate.clone()),
            extra: vec![
                ("x_m".to_string(), self.x.clone()),
                ("y_m".to_string(), self.y.clone()),
                ("y_desired_m".to_string(), self.y_desired.clone()),
                ("wheel_angle_deg".to_string(), self.wheel_angle.iter().map(|d| d.to_degrees()).collect()),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::P;

    /// A pair is exactly its two runs, whether they last equally long or not, and a run that
    /// cannot start or diverges is its own error while the other completes.
    #[test]
    fn a_pair_is_exactly_its_two_runs() {
        let cfg = SimConfig::default();
        let (p, q) = (Params::nominal(), Params::nominal().with(P::Mass, 1500.0).with(P::SteeringWheelInertia, 0.03));
        let (c35, c55) = (Course::paper(35.0), Course::paper(55.0));
        for (a, b) in [((&p, &c35, 30.0 / 3.6), (&q, &c35, 30.0 / 3.6)), ((&p, &c35, 50.0 / 3.6), (&q, &c55, 20.0 / 3.6))] {
            let [x, y] = simulate_course_pair([a, b], &cfg);
            assert_eq!(x.unwrap(), simulate_course(a.0, a.1, a.2, &cfg).unwrap());
            assert_eq!(y.unwrap(), simulate_course(b.0, b.1, b.2, &cfg).unwrap());
        }
        let [x, y] = simulate_course_pair([(&p, &c35, -1.0), (&q, &c55, 40.0 / 3.6)], &cfg);
        assert!(matches!(x, Err(SimError::Input(_))));
        assert_eq!(y.unwrap(), simulate_course(&q, &c55, 40.0 / 3.6, &cfg).unwrap());
        // A rack mass this small with this much assist diverges (tests/conformance.rs).
        let wild = Params::nominal().with(P::RackMass, 1e-4).with(P::AssistGain, 5000.0).with(P::TorsionBarStiffness, 1e6);
        let [x, y] = simulate_course_pair([(&p, &c35, 50.0 / 3.6), (&wild, &c35, 50.0 / 3.6)], &cfg);
        assert_eq!(x.unwrap(), simulate_course(&p, &c35, 50.0 / 3.6, &cfg).unwrap());
        assert_eq!(y.unwrap_err(), simulate_course(&wild, &c35, 50.0 / 3.6, &cfg).unwrap_err());
    }

    /// Inertia stores and returns energy: over a lane change that starts and ends with the wheel
    /// (nearly) at rest, the work of the inertia torque on the wheel, integral of (Td - Td without inertia)
    /// theta' dt = Js [theta'^2 / 2], is zero, and the torque's time integral is the change of angular momentum, Js [theta'].
    /// Taking theta'' as -theta'/LAG (no jumps) would give a negative work of Js / LAG times the
    /// integral of theta'^2.
    #[test]
    fn steering_wheel_inertia_does_no_net_work_over_a_lane_change() {
        let js = 0.05;
        let course = Course::paper(35.0);
        let v = 50.0 / 3.6;
        let base = Params::nominal();
        let a = simulate_course(&base, &course, v, &SimConfig::default()).unwrap();
        let b = simulate_course(&base.with(P::SteeringWheelInertia, js), &course, v, &SimConfig::default()).unwrap();
        assert_eq!(a.theta, b.theta, "inertia changes the torque only (theta is the driver's input)");
        let h = UPDATE_PERIOD;
        let rate: Vec<f64> = (1..a.len() - 1).map(|k| (a.theta[k + 1] - a.theta[k - 1]) / (2.0 * h)).collect();
        let extra: Vec<f64> = (1..a.len() - 1).map(|k| b.torque[k] - a.torque[k]).collect();
        let work: f64 = extra.iter().zip(&rate).map(|(t, w)| t * w * h).sum();
        let damping_like: f64 = js / LAG * rate.iter().map(|w| w * w * h).sum::<f64>();
        let impulse: f64 = extra.iter().map(|t| t * h).sum();
        assert!(damping_like > 0.01, "the lane change moves the wheel ({damping_like} J)");
        assert!(work.abs() < 0.02 * damping_like, "net work {work} J against {damping_like} J of a damping-like term");
        // Angular impulse = change of the wheel's angular momentum, Js (theta'_end - theta'_start).
        let n = a.len();
        let momentum = js * ((a.theta[n - 1] - a.theta[n - 2]) - (a.theta[1] - a.theta[0])) / h;
        assert!((impulse - momentum).abs() < 1e-9, "net angular impulse {impulse} N m s against {momentum}");
    }
}
