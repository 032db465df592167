//! The co-simulation slave behind the FMU: the FMI 2.0 life cycle (instantiated → initialisation
//! mode → step complete → terminated), inputs, parameters and `do_step`, in safe Rust. The FMU's
//! model library (`fmu/`) is a thin C shim over it, and `steertune bench` times it directly.
//!
//! Stepping (docs/MODEL.md §5): the model advances over a communication step with the library's
//! own open-loop stepper (`sim::stepper`: RK4, sub-steps bounded by 2 ms and `Model::max_step_at`),
//! the same code the replay of a recording runs. Over a step the steering wheel angle follows the
//! line through its value at the step's start with the steering rate (given, or the second-order
//! backward difference of the angle at the last three communication points: a first-order hold
//! that, unlike a zero-order hold, adds no half-step delay to the torsion torque); the angular
//! acceleration (wheel inertia) is the difference of successive rates; the speed is held. The initial
//! state is the static equilibrium at the inputs (as the replay's). `do_step` allocates nothing.

use crate::export::interface::{self as iface, Var, INPUTS, INPUT_START, OUTPUTS};
use crate::model::{ix, Input, Model, Params, State, NX, PARAMS};
use crate::sim::integrator::DEFAULT_DT;
use crate::sim::{check_state, stepper};

/// Where the slave is in the FMI 2.0 co-simulation life cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Instantiated = 0,
    Initialization = 1,
    StepComplete = 2,
    Terminated = 3,
    /// After a failed step: only reset (or freeing the instance) continue.
    Error = 4,
}

impl Phase {
    pub fn from_code(c: u64) -> Option<Phase> {
        Some(match c {
            0 => Phase::Instantiated,
            1 => Phase::Initialization,
            2 => Phase::StepComplete,
            3 => Phase::Terminated,
            4 => Phase::Error,
            _ => return None,
        })
    }
    fn label(self) -> &'static str {
        match self {
            Phase::Instantiated => "instantiated",
            Phase::Initialization => "initialization mode",
            Phase::StepComplete => "step complete",
            Phase::Terminated => "terminated",
            Phase::Error => "error",
        }
    }
}

/// Everything that evolves in a run: what an FMU state (`fmi2GetFMUstate`) captures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamic {
    pub phase: Phase,
    pub params: Params,
    pub x: State,
    /// Current communication point, s.
    pub t: f64,
    pub start_time: f64,
    /// `f64::INFINITY` when no stop time was given.
    pub stop_time: f64,
    /// Input values as last set, in the order of [`INPUTS`].
    pub inputs: [f64; 4],
    /// True once `steering_wheel_rate` has been set: from then on it is the rate.
    pub rate_given: bool,
    /// The angle now: the last value set, or the first-order hold's value at this point.
    pub angle: f64,
    /// Whether `prev_*` hold the start of a previous step.
    pub has_prev: bool,
    /// Whether `prev_rate` was a rate (given, or a difference of two angles) rather than the
    /// zero a run starts with: only then is the acceleration a difference of rates.
    pub prev_rate_valid: bool,
    pub prev_t: f64,
    pub prev_angle: f64,
    /// The start of the step before that (the three-point rate needs it).
    pub has_prev2: bool,
    pub prev2_t: f64,
    pub prev2_angle: f64,
    pub prev_rate: f64,
    /// Rate and angular acceleration of the last step.
    pub rate: f64,
    pub accel: f64,
}

impl Dynamic {
    fn fresh(params: Params) -> Self {
        Dynamic {
            phase: Phase::Instantiated,
            params,
            x: [0.0; NX],
            t: 0.0,
            start_time: 0.0,
            stop_time: f64::INFINITY,
            inputs: INPUT_START,
            rate_given: false,
            angle: INPUT_START[0],
            has_prev: false,
            prev_rate_valid: false,
            prev_t: 0.0,
            prev_angle: 0.0,
            has_prev2: false,
            prev2_t: 0.0,
            prev2_angle: 0.0,
            prev_rate: 0.0,
            rate: 0.0,
            accel: 0.0,
        }
    }
}

/// Longest communication step `fmi2DoStep` takes, s: the cost of a step is linear in its length
/// (the model's own step is at most a few ms), so a longer step is refused at once with `fmi2Error`
/// instead of running for hours (1e300 s asked for `usize::MAX` sub-steps).
pub const MAX_COMMUNICATION_STEP_S: f64 = 10.0;

/// Largest |vehicle_speed| the FMU takes, m/s (360 km/h, the range of the closed-loop runs).
pub const MAX_VEHICLE_SPEED_MPS: f64 = crate::sim::closed_loop::MAX_SPEED_KMH / 3.6;

/// Outcome of a call that did not succeed: the FMI status to return and the sentence to log.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fail {
    /// True for `fmi2Error`; false for `fmi2Discard` (the call was refused, the instance is intact).
    pub error: bool,
    pub message: String,
}

fn err<T>(message: String) -> Result<T, Fail> {
    Err(Fail { error: true, message })
}

/// One co-simulation instance.
#[derive(Clone, Debug)]
pub struct Slave {
    /// Parameters from the FMU's resources (what `reset` returns to).
    pub defaults: Params,
    pub d: Dynamic,
    model: Model,
}

impl Slave {
    /// A new instance with the FMU's parameter set (validated by the caller's preset parser).
    pub fn new(defaults: Params) -> Result<Self, Fail> {
        let model = Model::new(&defaults).map_err(|e| Fail { error: true, message: e.to_string() })?;
        Ok(Slave { defaults, d: Dynamic::fresh(defaults), model })
    }

    pub fn phase(&self) -> Phase {
        self.d.phase
    }

    fn expect(&self, fname: &str, allowed: &[Phase]) -> Result<(), Fail> {
        if allowed.contains(&self.d.phase) {
            return Ok(());
        }
        let hint = match self.d.phase {
            Phase::Instantiated => "; call fmi2EnterInitializationMode and fmi2ExitInitializationMode first",
            Phase::Initialization => "; call fmi2ExitInitializationMode first",
            Phase::Error => "; only fmi2Reset or fmi2FreeInstance can follow a failed step",
            _ => "",
        };
        err(format!("{fname} is not allowed in the {} state{hint}", self.d.phase.label()))
    }

    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Result<(), Fail> {
        self.expect("fmi2SetupExperiment", &[Phase::Instantiated])?;
        let _ = tolerance; // fixed-step RK4: the step bound, not a tolerance, sets the accuracy
        if !start.is_finite() {
            return err(format!("fmi2SetupExperiment: startTime = {start} is not a finite number"));
        }
        let stop = stop.unwrap_or(f64::INFINITY);
        if stop.is_nan() || stop < start {
            return err(format!("fmi2SetupExperiment: stopTime = {stop} s is before startTime = {start} s"));
        }
        self.d.start_time = start;
        self.d.t = start;
        self.d.stop_time = stop;
        Ok(())
    }

    pub fn enter_initialization(&mut self) -> Result<(), Fail> {
        self.expect("fmi2EnterInitializationMode", &[Phase::Instantiated])?;
        self.d.phase = Phase::Initialization;
        Ok(())
    }

    pub fn exit_initialization(&mut self) -> Result<(), Fail> {
        self.expect("fmi2ExitInitializationMode", &[Phase::Initialization])?;
        self.model = Model::new(&self.d.params).map_err(|e| Fail { error: true, message: format!("fmi2ExitInitializationMode: {e}") })?;
        self.d.x = self.model.equilibrium(&self.input_now());
        self.d.t = self.d.start_time;
        self.d.has_prev = false;
        self.d.has_prev2 = false;
        self.d.prev_rate_valid = false;
        self.d.rate = if self.d.rate_given { self.d.inputs[2] } else { 0.0 };
        self.d.accel = 0.0;
        self.d.phase = Phase::StepComplete;
        Ok(())
    }

    pub fn terminate(&mut self) -> Result<(), Fail> {
        self.expect("fmi2Terminate", &[Phase::StepComplete, Phase::Initialization])?;
        self.d.phase = Phase::Terminated;
        Ok(())
    }

    pub fn reset(&mut self) {
        self.d = Dynamic::fresh(self.defaults);
        self.model = Model::new(&self.defaults).expect("defaults were validated at instantiation");
    }

    /// Set Real variables; all or nothing (on a failure nothing is changed).
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), Fail> {
        self.expect("fmi2SetReal", &[Phase::Instantiated, Phase::Initialization, Phase::StepComplete])?;
        let before = self.d;
        let result = self.set_real_inner(vrs, values);
        if result.is_err() {
            self.d = before;
        }
        result
    }

    fn set_real_inner(&mut self, vrs: &[u32], values: &[f64]) -> Result<(), Fail> {
        let running = self.d.phase == Phase::StepComplete;
        let mut params_changed = false;
        for (&vr, &v) in vrs.iter().zip(values) {
            let Some(var) = iface::var_of_vr(vr) else {
                return err(format!("fmi2SetReal: no Real variable has the value reference {vr}"));
            };
            let name = iface::vr_name(vr).unwrap_or("?");
            if !v.is_finite() {
                return err(format!("fmi2SetReal: {name} = {v} is not a finite number"));
            }
            match var {
                Var::Input(i) => {
                    if INPUTS[i].vr == iface::VR_VEHICLE_SPEED && v.abs() > MAX_VEHICLE_SPEED_MPS {
                        return err(format!(
                            "fmi2SetReal: input vehicle_speed = {v} m/s is outside its range [-{MAX_VEHICLE_SPEED_MPS}, {MAX_VEHICLE_SPEED_MPS}] m/s"
                        ));
                    }
                    if INPUTS[i].vr == iface::VR_ROAD_BANK_ANGLE && v.abs() > iface::MAX_ROAD_BANK_RAD {
                        return err(format!(
                            "fmi2SetReal: input road_bank_angle = {v} rad is outside its range [-{0}, {0}] rad",
                            iface::MAX_ROAD_BANK_RAD
                        ));
                    }
                    self.d.inputs[i] = v;
                    match INPUTS[i].vr {
                        iface::VR_STEERING_WHEEL_ANGLE => self.d.angle = v,
                        iface::VR_STEERING_WHEEL_RATE => self.d.rate_given = true,
                        _ => {}
                    }
                }
                Var::Output(_) => return err(format!("fmi2SetReal: {name} is an output; it cannot be set")),
                Var::Param(p) => {
                    if running && !iface::is_tunable(p) {
                        return err(format!(
                            "fmi2SetReal: {name} is a fixed parameter; it can be set only before fmi2ExitInitializationMode (the tunable ones are the assist, damping, trail, lift, friction, speed-assist, wheel-inertia and torque-offset parameters)"
                        ));
                    }
                    let def = p.def();
                    if v < def.min || v > def.max {
                        return err(format!(
                            "fmi2SetReal: parameter {name} = {v} {} is outside its admissible range [{}, {}]",
                            def.unit, def.min, def.max
                        ));
                    }
                    self.d.params[p] = v;
                    params_changed = true;
                }
            }
        }
        if running && params_changed {
            // Tunable parameters change the model now (the state keeps its meaning).
            self.model = Model::new(&self.d.params).map_err(|e| Fail { error: true, message: format!("fmi2SetReal: {e}") })?;
        }
        Ok(())
    }

    /// Get Real variables into `out` (same length as `vrs`).
    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> Result<(), Fail> {
        self.expect("fmi2GetReal", &[Phase::Initialization, Phase::StepComplete, Phase::Terminated, Phase::Error])?;
        // In initialisation mode the outputs are those of the initial state the inputs give.
        let (model, x) = if self.d.phase == Phase::Initialization {
            let m = Model::new(&self.d.params).map_err(|e| Fail { error: true, message: format!("fmi2GetReal: {e}") })?;
            let x = m.equilibrium(&self.input_now_for(&m));
            (m, x)
        } else {
            (self.model, self.d.x)
        };
        let u = self.input_now_for(&model);
        let mut outputs = None;
        for (&vr, o) in vrs.iter().zip(out.iter_mut()) {
            *o = match iface::var_of_vr(vr) {
                None => return err(format!("fmi2GetReal: no Real variable has the value reference {vr}")),
                Some(Var::Input(i)) => self.d.inputs[i],
                Some(Var::Param(p)) => self.d.params[p],
                Some(Var::Output(i)) => {
                    let o = *outputs.get_or_insert_with(|| model.outputs(&x, &u));
                    match OUTPUTS[i].vr {
                        iface::VR_STEERING_WHEEL_TORQUE => o.torque_measured,
                        iface::VR_ROAD_WHEEL_ANGLE => o.delta,
                        iface::VR_RACK_POSITION => x[ix::XR],
                        iface::VR_LATERAL_ACCELERATION => o.ay_measured,
                        _ => o.yaw_rate,
                    }
                }
            };
        }
        Ok(())
    }

    /// The steering rate now: given, or the slope at this point of the parabola through the angle
    /// here and at the last two steps' starts (second order, so without the half-step lag of a
    /// two-point difference); the two-point difference while only one earlier angle is known.
    fn rate_now(&self) -> f64 {
        let d = &self.d;
        if d.rate_given {
            return d.inputs[2];
        }
        if !(d.has_prev && d.t > d.prev_t) {
            return d.rate;
        }
        let h2 = d.t - d.prev_t;
        if d.has_prev2 && d.prev_t > d.prev2_t {
            let h1 = d.prev_t - d.prev2_t;
            d.prev2_angle * h2 / (h1 * (h1 + h2)) - d.prev_angle * (h1 + h2) / (h1 * h2) + d.angle * (h1 + 2.0 * h2) / (h2 * (h1 + h2))
        } else {
            (d.angle - d.prev_angle) / h2
        }
    }

    fn accel_now(&self, rate: f64) -> f64 {
        let d = &self.d;
        if d.has_prev && d.prev_rate_valid && d.t > d.prev_t {
            (rate - d.prev_rate) / (d.t - d.prev_t)
        } else {
            d.accel
        }
    }

    /// Gravity's lateral component on the banked road, m/s^2 (`Input::bank_accel`).
    fn bank_accel(&self) -> f64 {
        crate::model::G * self.d.inputs[3].sin()
    }

    fn input_now_for(&self, model: &Model) -> Input {
        let w = self.rate_now();
        // The FMU has no longitudinal-acceleration input: ax = 0 (`long_load_transfer` is inert).
        Input {
            theta: self.d.angle - model.angle_offset(),
            theta_dot: w,
            theta_ddot: self.accel_now(w),
            vx: self.d.inputs[1],
            ax: 0.0,
            bank_accel: self.bank_accel(),
        }
    }

    fn input_now(&self) -> Input {
        self.input_now_for(&self.model)
    }

    /// Advance from `t` by `h` (fmi2DoStep). Allocation-free on success.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), Fail> {
        self.expect("fmi2DoStep", &[Phase::StepComplete])?;
        let d = &self.d;
        if !(h > 0.0 && h.is_finite()) {
            return err(format!("fmi2DoStep: communicationStepSize = {h} s must be a positive number"));
        }
        if !t.is_finite() || (t - d.t).abs() > 1e-9 * d.t.abs().max(1.0) {
            return err(format!("fmi2DoStep: currentCommunicationPoint = {t} s, but the FMU is at {} s", d.t));
        }
        if t + h > d.stop_time + 1e-9 * d.stop_time.abs().max(1.0) {
            return err(format!("fmi2DoStep: a step to {} s goes past the experiment's stopTime = {} s", t + h, d.stop_time));
        }
        if h > MAX_COMMUNICATION_STEP_S {
            return err(format!(
                "fmi2DoStep: communicationStepSize = {h} s is longer than the largest step of {MAX_COMMUNICATION_STEP_S} s; take several shorter steps"
            ));
        }
        let w = self.rate_now();
        let a = self.accel_now(w);
        let vx = self.d.inputs[1];
        let bank_accel = self.bank_accel();
        let theta0 = self.d.angle - self.model.angle_offset();
        let model = &self.model;
        let sub = stepper::substeps(model, h, DEFAULT_DT, vx.abs());
        let x = stepper::advance(model, &self.d.x, h, sub, |f| Input {
            theta: theta0 + w * (f * h),
            theta_dot: w,
            theta_ddot: a,
            vx,
            ax: 0.0,
            bank_accel,
        });
        if let Err(e) = check_state(&x, t + h) {
            self.d.phase = Phase::Error;
            return err(format!("fmi2DoStep: {e}"));
        }
        let d = &mut self.d;
        d.x = x;
        d.prev_rate_valid = d.rate_given || d.has_prev;
        d.has_prev2 = d.has_prev;
        d.prev2_t = d.prev_t;
        d.prev2_angle = d.prev_angle;
        d.has_prev = true;
        d.prev_t = t;
        d.prev_angle = d.angle;
        d.prev_rate = w;
        d.rate = w;
        d.accel = a;
        d.angle += w * h;
        d.t = t + h;
        Ok(())
    }

    /// Restore a captured state (fmi2SetFMUstate).
    pub fn restore(&mut self, d: Dynamic) -> Result<(), Fail> {
        let model = Model::new(&d.params).map_err(|e| Fail { error: true, message: format!("fmi2SetFMUstate: {e}") })?;
        self.model = model;
        self.d = d;
        Ok(())
    }
}

/// Serialised FMU state: a magic, the FMU's tag, the sizes, then little-endian words (the phase,
/// the flags, two reserved, fourteen reals, the state vector, the parameters).
const MAGIC: &[u8; 8] = b"STFMUST1";
const WORDS: usize = 4 + 14 + NX + crate::model::N_PARAMS;

/// Bytes of a serialised state.
pub const SERIALIZED_SIZE: usize = 24 + 8 * WORDS;

fn sizes_word() -> u64 {
    NX as u64 | ((crate::model::N_PARAMS as u64) << 32)
}

/// Serialise a state; `tag` identifies the FMU (a hash of its GUID) so another FMU's state is refused.
pub fn serialize(d: &Dynamic, tag: u64) -> Vec<u8> {
    let mut b = Vec::with_capacity(SERIALIZED_SIZE);
    b.extend_from_slice(MAGIC);
    let flags = d.rate_given as u64 | (d.has_prev as u64) << 1 | (d.prev_rate_valid as u64) << 2 | (d.has_prev2 as u64) << 3;
    // Word 4 holds the road bank input (added after the layout was fixed; 0 = a level road).
    for w in [tag, sizes_word(), d.phase as u64, flags, d.inputs[3].to_bits(), 0] {
        b.extend_from_slice(&w.to_le_bytes());
    }
    let reals = [
        d.t,
        d.start_time,
        d.stop_time,
        d.inputs[0],
        d.inputs[1],
        d.inputs[2],
        d.angle,
        d.prev_t,
        d.prev_angle,
        d.prev2_t,
        d.prev2_angle,
        d.prev_rate,
        d.rate,
        d.accel,
    ];
    for r in reals.iter().chain(&d.x).chain(&d.params.values) {
        b.extend_from_slice(&r.to_le_bytes());
    }
    debug_assert_eq!(b.len(), SERIALIZED_SIZE);
    b
}

/// Read a serialised state back, checking it belongs to this FMU and holds admissible values.
pub fn deserialize(b: &[u8], tag: u64) -> Result<Dynamic, String> {
    if b.len() != SERIALIZED_SIZE || &b[..8] != MAGIC {
        return Err(format!(
            "fmi2DeSerializeFMUstate: {} bytes that are not a serialised SteerTune FMU state ({SERIALIZED_SIZE} bytes)",
            b.len()
        ));
    }
    let word = |i: usize| u64::from_le_bytes(b[8 + 8 * i..16 + 8 * i].try_into().expect("8 bytes"));
    if word(0) != tag {
        return Err("fmi2DeSerializeFMUstate: the state was serialised by another FMU (its GUID differs)".into());
    }
    if word(1) != sizes_word() {
        return Err("fmi2DeSerializeFMUstate: the state was serialised by another version of the model".into());
    }
    let phase = Phase::from_code(word(2)).ok_or("fmi2DeSerializeFMUstate: unknown phase code")?;
    let real = |i: usize| f64::from_bits(word(6 + i));
    let mut d = Dynamic::fresh(crate::model::Params::nominal());
    d.phase = phase;
    let flags = word(3);
    d.rate_given = flags & 1 != 0;
    d.has_prev = flags & 2 != 0;
    d.prev_rate_valid = flags & 4 != 0;
    d.has_prev2 = flags & 8 != 0;
    d.t = real(0);
    d.start_time = real(1);
    d.stop_time = real(2);
    let bank = f64::from_bits(word(4));
    if !(bank.is_finite() && bank.abs() <= iface::MAX_ROAD_BANK_RAD) {
        return Err("fmi2DeSerializeFMUstate: the road bank in the state is outside its range".into());
    }
    d.inputs = [real(3), real(4), real(5), bank];
    d.angle = real(6);
    d.prev_t = real(7);
    d.prev_angle = real(8);
    d.prev2_t = real(9);
    d.prev2_angle = real(10);
    d.prev_rate = real(11);
    d.rate = real(12);
    d.accel = real(13);
    for i in 0..NX {
        d.x[i] = real(14 + i);
    }
    for (i, def) in PARAMS.iter().enumerate() {
        let v = real(14 + NX + i);
        if !v.is_finite() || v < def.min || v > def.max {
            return Err(format!("fmi2DeSerializeFMUstate: parameter {} = {v} in the state is outside its admissible range", def.name));
        }
        d.params.values[i] = v;
    }
    Ok(d)
}
