//! The complete model: single-track vehicle + EPS steering + candidate effects, as one ODE.
//!
//! `Model::derivatives` is the hot loop of every simulation (RK4 calls it four times a step, tens
//! of thousands of steps a run): it takes and returns fixed-size arrays and allocates nothing.
//!
//! State vector (index constants in [`ix`]):
//! vy, r, psi, X, Y (vehicle, eqs. 9-15); xr, xr' (rack, eqs. 19-20); alpha_f,eff, alpha_r,eff
//! (`tyre_relaxation`, unused when sigma = 0); phi, phi' (`body_roll`); cos(psi) - 1 and sin(psi)
//! (the heading as a unit vector, integrated with c' = -s r, s' = c r, so the kinematics of eq. 15
//! need no trigonometric call in the hot loop; offset by 1 so that the zero state is "straight").

pub mod derived;
pub mod effects;
pub mod magic_formula;
mod param_def;
pub mod params;
pub mod steering;
pub mod tyre;
pub mod vehicle;

use effects::body_roll::roll_accel;
use effects::tyre_relaxation::decay_rate;
pub use effects::{EffectDef, SensorModel, EFFECTS, REGISTRY};
pub use params::{Group, ParamDef, ParamError, Params, G, N_PARAMS, P, PARAMS, TABLE5};
use steering::Steering;
use vehicle::Vehicle;

/// |lambda_max| h of the rack mode the closed loop's local step allows (`Model::local_max_step`):
/// below RK4's stability limit (2.8) with margin; chosen by the Table 8 accuracy test
/// (`tests/integrator_accuracy.rs`: every metric within 0.2 % of a 0.25 ms reference).
pub const RACK_STEP_FACTOR: f64 = 1.75;

/// Length of the state vector.
pub const NX: usize = 13;
pub type State = [f64; NX];

/// State indices.
pub mod ix {
    pub const VY: usize = 0;
    pub const R: usize = 1;
    pub const PSI: usize = 2;
    pub const X: usize = 3;
    pub const Y: usize = 4;
    pub const XR: usize = 5;
    pub const XR_DOT: usize = 6;
    pub const ALPHA_F: usize = 7;
    pub const ALPHA_R: usize = 8;
    pub const PHI: usize = 9;
    pub const PHI_DOT: usize = 10;
    pub const COS_PSI_M1: usize = 11;
    pub const SIN_PSI: usize = 12;
}

/// How the steering wheel angle reaches the road wheels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SteeringMode {
    /// The paper's compliant EPS (torsion bar + rack dynamics, eqs. 16-23).
    #[default]
    Compliant,
    /// MODEL.md §11 step A: the limit ks -> infinity, taken exactly: delta = theta Rs / Larm, the
    /// rack states are unused and Ts follows from the rack equation (see `Steering::rigid_torsion`).
    Kinematic,
}

/// Where the recorded steering torque is measured (MODEL.md §5.1): the model's torque output is
/// what that sensor reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TorqueSensor {
    /// A measurement steering wheel (the paper's): the driver's torque Td = Ts + Js theta'' plus the
    /// friction above the torsion bar.
    #[default]
    Wheel,
    /// The EPS's torsion-bar sensor (a car's own torque on its bus): Ts, which sees neither the
    /// wheel's inertia nor the column's friction above the bar.
    TorsionBar,
}

impl TorqueSensor {
    /// The metadata value (`torque_sensor: wheel|torsion_bar`).
    pub fn name(self) -> &'static str {
        match self {
            TorqueSensor::Wheel => "wheel",
            TorqueSensor::TorsionBar => "torsion_bar",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        match s.trim() {
            "wheel" => Some(TorqueSensor::Wheel),
            "torsion_bar" => Some(TorqueSensor::TorsionBar),
            _ => None,
        }
    }
}

/// Inputs at one instant: the *true* steering wheel angle and its derivatives, forward speed and
/// its derivative (the longitudinal acceleration, used only by `long_load_transfer`; 0 at a
/// constant speed).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Input {
    pub theta: f64,
    pub theta_dot: f64,
    pub theta_ddot: f64,
    pub vx: f64,
    /// The longitudinal specific force (a logged accelerometer's, else dvx/dt), m/s^2.
    pub ax: f64,
    /// Gravity's component along the road's lateral axis, g sin(bank), m/s^2, positive where the
    /// road falls to the left (MODEL.md §4.2, `road_bank`): it accelerates the car sideways, and a
    /// body-fixed accelerometer, which reads the tyres' forces, does not see it.
    pub bank_accel: f64,
}

/// Everything observable at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Outputs {
    /// Lateral acceleration at the CG, m/s^2 (eq. 12).
    pub ay: f64,
    /// What the accelerometer reads (accel offset, roll, sensor offset and gain), m/s^2.
    pub ay_measured: f64,
    /// Torsion-bar torque Ts, Nm (eq. 17).
    pub torsion: f64,
    /// Assist torque, Nm (eq. 18).
    pub assist: f64,
    /// Steering torque as the sensor reads it: at a measurement wheel the driver torque (eq. 16 +
    /// friction above the bar), on the torsion bar Ts; plus the sensor's offset, times its gain.
    pub torque_measured: f64,
    /// Road-wheel angle delta, rad (eq. 20).
    pub delta: f64,
    /// Steering wheel angle as the sensor reads it, rad.
    pub theta_measured: f64,
    /// Yaw rate as the gyro reads it (with its bias), rad/s.
    pub yaw_rate: f64,
    pub yaw_accel: f64,
    pub front_force: f64,
    pub rear_force: f64,
    /// Aligning moment about the steer axes Talign (eqs. 22-23 with `pneumatic_trail`), N m.
    pub aligning: f64,
}

/// A parameter set compiled for simulation.
#[derive(Clone, Copy, Debug)]
pub struct Model {
    pub params: Params,
    pub vehicle: Vehicle,
    pub steering: Steering,
    pub mode: SteeringMode,
    /// The sensor terms of the effects that are on (MODEL.md §12).
    sensors: SensorModel,
    /// What the angle sensor reads at a true angle of 0.
    angle_offset: f64,
    relax: bool,
    roll: bool,
    /// `pneumatic_trail` is on: the trail falls with the front tyres' sliding.
    trail_falls: bool,
    /// `body_roll` gradient kphi, rad/(m/s^2).
    kphi: f64,
    /// Where the torque output is measured.
    pub torque_sensor: TorqueSensor,
}

impl Model {
    pub fn new(params: &Params) -> Result<Self, ParamError> {
        params.validate()?;
        let sensors = SensorModel::new(params);
        Ok(Model {
            params: *params,
            vehicle: Vehicle::new(params),
            steering: Steering::new(params),
            mode: SteeringMode::Compliant,
            sensors,
            angle_offset: sensors.measure(params, &effects::Truth { torque_at_wheel: true, ..effects::Truth::default() }, 0.0).theta,
            relax: params[P::RelaxationLength] > 0.0,
            trail_falls: params[P::PneumaticTrail] != 0.0,
            roll: params[P::RollGradient] != 0.0,
            kphi: params[P::RollGradient],
            torque_sensor: TorqueSensor::Wheel,
        })
    }

    /// Largest stable-and-accurate RK4 step for this parameter set, s: 1.5 / |lambda_max| of the
    /// rack mode at the steepest assist (RK4's stability limit is 2.8; at 1.5 an undamped mode
    /// loses 1.4 % of its phase and 6 % of its amplitude per step: `sim::integrator` tests it).
    /// The replay, the FMU and the fit step at this bound; the closed loop has its own
    /// (`local_max_step` and the ROS2 step, docs/MODEL.md §5.5).
    pub fn max_step(&self) -> f64 {
        match self.mode {
            SteeringMode::Compliant => 1.5 / self.steering.rack_mode_rate().max(1e-9),
            SteeringMode::Kinematic => f64::INFINITY,
        }
    }

    /// `max_step`, and with `tyre_relaxation` on also 0.5 sigma / vx at the fastest speed driven:
    /// the relaxed slip decays at the rate vx/sigma, and at half RK4's step bound its error per
    /// step is below 3e-4 (a 0.05 m relaxation length at 50 km/h asks for 1.8 ms, a 0.01 m one for
    /// 0.36 ms; `Params::validate` refuses non-zero lengths below 1 mm).
    pub fn max_step_at(&self, vx_max: f64) -> f64 {
        let rack = self.max_step();
        if self.relax && vx_max > 0.0 {
            rack.min(0.5 * self.vehicle.sigma / vx_max)
        } else {
            rack
        }
    }

    /// The closed loop's step bound for the next driver period, s, while |Ts| stays within
    /// [ts_lo, ts_hi]: `RACK_STEP_FACTOR` / |lambda_max| of the rack mode at the steepest assist
    /// slope of that band (RK4's stability limit on the rack's lightly damped mode is about 2.8),
    /// and the relaxed tyre's bound of `max_step_at`. Below Tmin the rack mode is four times
    /// slower than at the steepest assist, so most of a slow lane change takes one or two steps
    /// per 10 ms instead of five.
    pub fn local_max_step(&self, ts_lo: f64, ts_hi: f64, vx: f64) -> f64 {
        let rack = match self.mode {
            SteeringMode::Compliant => RACK_STEP_FACTOR / self.steering.rack_mode_rate_between(ts_lo, ts_hi).max(1e-9),
            SteeringMode::Kinematic => f64::INFINITY,
        };
        rack.min(self.tyre_max_step(vx))
    }

    /// With `tyre_relaxation` on, 0.5 sigma / vx: the relaxed slip decays at the rate vx/sigma,
    /// and at half an explicit step's bound its error per step is below 3e-4; infinite otherwise.
    pub fn tyre_max_step(&self, vx: f64) -> f64 {
        if self.relax && vx > 0.0 {
            0.5 * self.vehicle.sigma / vx
        } else {
            f64::INFINITY
        }
    }

    pub fn with_mode(mut self, mode: SteeringMode) -> Self {
        self.mode = mode;
        self
    }

    /// The same model with its torque output read where `sensor` sits.
    pub fn with_torque_sensor(mut self, sensor: TorqueSensor) -> Self {
        self.torque_sensor = sensor;
        self
    }

    /// Zero offset of the angle sensor (what it reads at a true 0): true angle = measured - offset.
    pub fn angle_offset(&self) -> f64 {
        self.angle_offset
    }

    /// Road-wheel angle for a state and input.
    #[inline]
    fn delta(&self, x: &State, u: &Input) -> f64 {
        match self.mode {
            SteeringMode::Compliant => self.steering.wheel_angle(x[ix::XR]),
            SteeringMode::Kinematic => u.theta * self.steering.rs / self.steering.larm,
        }
    }

    /// The share of the pneumatic trail left at the front slip `af` (1 without `pneumatic_trail`).
    #[inline]
    fn trail_share(&self, af: f64, ax: f64) -> f64 {
        if self.trail_falls {
            effects::pneumatic_trail::remaining(self.vehicle.front_sliding(af, ax))
        } else {
            1.0
        }
    }

    /// Slip angles the tyre forces use (relaxed when `tyre_relaxation` is on).
    #[inline]
    fn force_slips(&self, x: &State, delta: f64, vx: f64) -> ((f64, f64), (f64, f64)) {
        let raw = self.vehicle.slip_angles(delta, x[ix::VY], x[ix::R], vx);
        let eff = if self.relax { (x[ix::ALPHA_F], x[ix::ALPHA_R]) } else { raw };
        (raw, eff)
    }

    /// dx/dt. Allocation-free; the caller integrates. Inlined into the integrator's stages so the
    /// state never round-trips through memory between them.
    #[inline(always)]
    pub fn derivatives(&self, x: &State, u: &Input) -> State {
        let veh = &self.vehicle;
        let st = &self.steering;
        let delta = self.delta(x, u);
        let (raw, (af, ar)) = self.force_slips(x, delta, u.vx);
        let (ffy, fry, ffz) = veh.forces(af, ar, u.ax);
        let (ay, r_dot) = veh.accelerations(ffy, fry);
        let (vy, r) = (x[ix::VY], x[ix::R]);
        let (c, s) = (1.0 + x[ix::COS_PSI_M1], x[ix::SIN_PSI]);

        let mut d = [0.0; NX];
        d[ix::VY] = ay + u.bank_accel - u.vx * r;
        d[ix::R] = r_dot;
        d[ix::PSI] = r;
        d[ix::X] = u.vx * c - vy * s;
        d[ix::Y] = u.vx * s + vy * c;
        d[ix::COS_PSI_M1] = -s * r;
        d[ix::SIN_PSI] = c * r;
        if self.mode == SteeringMode::Compliant {
            let (xr, xr_dot) = (x[ix::XR], x[ix::XR_DOT]);
            let ts = st.torsion(u.theta, u.theta_dot, xr, xr_dot);
            let ta = st.assist(ts, u.vx);
            d[ix::XR] = xr_dot;
            d[ix::XR_DOT] = st.rack_accel(ts, ta, xr_dot, ffy, ffz, delta, self.trail_share(af, u.ax), u.theta_dot);
        }
        if self.relax {
            let rate = decay_rate(u.vx, veh.sigma);
            d[ix::ALPHA_F] = rate * (raw.0 - x[ix::ALPHA_F]);
            d[ix::ALPHA_R] = rate * (raw.1 - x[ix::ALPHA_R]);
        }
        if self.roll {
            d[ix::PHI] = x[ix::PHI_DOT];
            d[ix::PHI_DOT] = roll_accel(self.kphi, ay, x[ix::PHI], x[ix::PHI_DOT]);
        }
        d
    }

    /// Observable outputs at a state (what the sensors of a recording would read).
    pub fn outputs(&self, x: &State, u: &Input) -> Outputs {
        let veh = &self.vehicle;
        let st = &self.steering;
        let delta = self.delta(x, u);
        let (_, (af, ar)) = self.force_slips(x, delta, u.vx);
        let (ffy, fry, ffz) = veh.forces(af, ar, u.ax);
        let (ay, r_dot) = veh.accelerations(ffy, fry);
        let aligning = st.aligning_moment(ffy, ffz, delta, self.trail_share(af, u.ax));
        let fr = aligning / st.larm;
        let ts = match self.mode {
            SteeringMode::Compliant => st.torsion(u.theta, u.theta_dot, x[ix::XR], x[ix::XR_DOT]),
            SteeringMode::Kinematic => {
                // xr = Rs theta, so xr' = Rs theta' and xr'' = Rs theta''.
                let required =
                    st.rs * (st.mr * st.rs * u.theta_ddot + st.br * st.rs * u.theta_dot + fr + st.rack_friction_force(u.theta_dot));
                st.rigid_torsion(required, u.vx)
            }
        };
        let at_wheel = self.torque_sensor == TorqueSensor::Wheel;
        let truth = effects::Truth {
            ay,
            yaw_accel: r_dot,
            roll: if self.roll { x[ix::PHI] } else { 0.0 },
            roll_accel: if self.roll { roll_accel(self.kphi, ay, x[ix::PHI], x[ix::PHI_DOT]) } else { 0.0 },
            theta: u.theta,
            theta_dot: u.theta_dot,
            yaw_rate: x[ix::R],
            torque_at_wheel: at_wheel,
        };
        // The sensor's torque: the driver's at a measurement wheel (eq. 16), the bar's on an EPS.
        let torque = if at_wheel { st.driver_torque(ts, u.theta_ddot) } else { ts };
        let m = self.sensors.measure(&self.params, &truth, torque);
        Outputs {
            ay,
            ay_measured: m.lat_acc,
            torsion: ts,
            assist: st.assist(ts, u.vx),
            torque_measured: m.torque,
            delta,
            theta_measured: m.theta,
            yaw_rate: m.yaw_rate,
            yaw_accel: r_dot,
            front_force: ffy,
            rear_force: fry,
            aligning,
        }
    }

    /// Static equilibrium for a constant input (MODEL.md §5: the initial state): all derivatives of the
    /// dynamic states zero. Solved by Newton's method with a numerical Jacobian; a straight start
    /// (theta = 0) is exactly the zero state.
    pub fn equilibrium(&self, u: &Input) -> State {
        let mut x = [0.0; NX];
        if u.theta == 0.0 && u.bank_accel == 0.0 {
            return x;
        }
        let u = Input { theta_dot: 0.0, theta_ddot: 0.0, ..*u };
        // Unknown states and the derivative that must vanish for each (position-like states pair
        // with their velocity's derivative).
        let mut unknowns: Vec<(usize, usize)> = vec![(ix::VY, ix::VY), (ix::R, ix::R)];
        if self.mode == SteeringMode::Compliant {
            unknowns.push((ix::XR, ix::XR_DOT));
            // First guess: the kinematic wheel angle.
            x[ix::XR] = u.theta * self.steering.rs;
        }
        if self.relax {
            unknowns.push((ix::ALPHA_F, ix::ALPHA_F));
            unknowns.push((ix::ALPHA_R, ix::ALPHA_R));
        }
        if self.roll {
            unknowns.push((ix::PHI, ix::PHI_DOT));
        }
        let n = unknowns.len();
        for _ in 0..30 {
            let f0 = self.derivatives(&x, &u);
            let res = nalgebra::DVector::from_iterator(n, unknowns.iter().map(|&(_, e)| f0[e]));
            if res.amax() < 1e-13 {
                break;
            }
            let mut jac = nalgebra::DMatrix::zeros(n, n);
            for (j, &(s, _)) in unknowns.iter().enumerate() {
                let h = 1e-7 * (1.0 + x[s].abs());
                let mut xp = x;
                xp[s] += h;
                let fp = self.derivatives(&xp, &u);
                for (i, &(_, e)) in unknowns.iter().enumerate() {
                    jac[(i, j)] = (fp[e] - f0[e]) / h;
                }
            }
            let Some(step) = jac.lu().solve(&res) else { break };
            for (j, &(s, _)) in unknowns.iter().enumerate() {
                x[s] -= step[j];
            }
        }
        x
    }
}
