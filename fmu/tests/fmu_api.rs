//! The exported FMU through its C API, loaded as a simulator loads it: the replay comparison on
//! recorded manoeuvres, every kind of bad call, FMU states and logging.
#![cfg(all(target_os = "linux", target_arch = "x86_64"))]

mod common;

use std::ffi::{c_char, c_int, c_void, CStr, CString};

use common::{export_and_load, Instance, ERROR, OK};
use steertune::export::interface::*;
use steertune::model::{Model, Params, P};
use steertune::preset::Preset;
use steertune::signal::resample::interp_linear_many;
use steertune::sim::{self, ReplayInput, ReplayRun};
use steertune::synth::{generate, NoiseModel, SynthConfig};

/// A tuned preset with an effect on (the friction and inertia enter the rendered torque).
fn tuned() -> (Preset, Params) {
    let (preset, _) = Preset::resolve("paper-sim-b").unwrap();
    let p = preset.params.with(P::FrictionTorque, 0.3).with(P::SteeringWheelInertia, 0.03);
    (preset, p)
}

/// A recording of a double lane change at `kmh`, b = 35 m, with the given measurement noise.
fn recording(p: &Params, kmh: f64, noise: NoiseModel) -> steertune::data::Recording {
    let mut cfg = SynthConfig::new(*p, "fmu-test");
    cfg.speeds_kmh = vec![kmh];
    cfg.cone_distances_m = vec![35.0];
    cfg.noise = noise;
    cfg.seed = 7;
    cfg.start_x_m = 30.0;
    generate(&cfg).unwrap().remove(0)
}

/// The recording resampled to 1 kHz (linear interpolation), the rate of a simulator's
/// force-feedback loop: the replay of it and the FMU then see the same samples.
fn at_1khz(rec: &steertune::data::Recording) -> steertune::data::Recording {
    let (t0, t1) = (rec.time_s[0], rec.time_s[rec.len() - 1]);
    let t: Vec<f64> = (0..=((t1 - t0) * 1000.0).round() as usize).map(|k| t0 + k as f64 * 1e-3).collect();
    let mut out = rec.clone();
    out.speed_mps = interp_linear_many(&rec.time_s, &rec.speed_mps, &t);
    out.steer_angle_rad = interp_linear_many(&rec.time_s, &rec.steer_angle_rad, &t);
    out.lat_acc_mps2 = rec.lat_acc_mps2.as_ref().map(|a| interp_linear_many(&rec.time_s, a, &t));
    out.steer_torque_nm = None;
    out.yaw_rate_radps = None;
    out.extra.clear();
    out.time_s = t;
    out
}

struct Drive {
    torque: Vec<f64>,
    ay: Vec<f64>,
    delta: Vec<f64>,
    r: Vec<f64>,
}

/// Run an instance through the samples of a uniform grid `t` with one `fmi2DoStep` per sample
/// interval: at each sample the inputs are set, the outputs read, and the step taken.
fn drive(inst: &Instance, t: &[f64], angle: &[f64], speed: &[f64], rate: Option<&[f64]>) -> Drive {
    let h = (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64;
    let set = |k: usize| {
        assert_eq!(inst.set(&[VR_STEERING_WHEEL_ANGLE, VR_VEHICLE_SPEED], &[angle[k], speed[k]]), OK, "{}", inst.last_message());
        if let Some(w) = rate {
            assert_eq!(inst.set(&[VR_STEERING_WHEEL_RATE], &[w[k]]), OK);
        }
    };
    assert_eq!(inst.setup(t[0], Some(t[t.len() - 1])), OK);
    assert_eq!(inst.enter(), OK);
    set(0);
    assert_eq!(inst.exit(), OK, "{}", inst.last_message());
    let mut d = Drive { torque: vec![], ay: vec![], delta: vec![], r: vec![] };
    let outs = [VR_STEERING_WHEEL_TORQUE, VR_LATERAL_ACCELERATION, VR_ROAD_WHEEL_ANGLE, VR_YAW_RATE];
    for k in 0..t.len() {
        set(k);
        let o = inst.get(&outs).unwrap();
        d.torque.push(o[0]);
        d.ay.push(o[1]);
        d.delta.push(o[2]);
        d.r.push(o[3]);
        if k + 1 < t.len() {
            assert_eq!(inst.step(t[0] + k as f64 * h, h), OK, "{}", inst.last_message());
        }
    }
    d
}

/// RMS of the difference relative to the RMS of the reference.
fn rel_rms(a: &[f64], reference: &[f64]) -> f64 {
    assert_eq!(a.len(), reference.len());
    let e: f64 = a.iter().zip(reference).map(|(x, y)| (x - y).powi(2)).sum();
    let r: f64 = reference.iter().map(|y| y * y).sum();
    (e / r).sqrt()
}

fn compare(d: &Drive, rep: &ReplayRun, what: &str) -> [f64; 4] {
    let e =
        [rel_rms(&d.torque, &rep.torque), rel_rms(&d.ay, &rep.lat_acc), rel_rms(&d.delta, &rep.wheel_angle), rel_rms(&d.r, &rep.yaw_rate)];
    eprintln!(
        "{what}: relative RMS difference torque {:.4} %, lat. acc. {:.4} %, wheel angle {:.4} %, yaw rate {:.4} %",
        100.0 * e[0],
        100.0 * e[1],
        100.0 * e[2],
        100.0 * e[3]
    );
    e
}

#[test]
fn fmu_driven_with_a_recorded_manoeuvre_matches_the_replay_within_one_percent() {
    let (preset, p) = tuned();
    let fmu = export_and_load(&preset, &p);
    let model = Model::new(&p).unwrap();
    for (kmh, seed_noise) in [(50.0, NoiseModel::realistic()), (20.0, NoiseModel::realistic())] {
        // A logger with realistic measurement (0.5 deg encoder, GPS speed at 10 Hz), at the
        // simulator's 1 kHz. The replay smooths the recorded angle at 5 Hz (docs/MODEL.md §5);
        // a simulator's encoder needs no smoothing, so the FMU gets the angle the replay's model
        // sees, and the recorded speed.
        let rec = at_1khz(&recording(&p, kmh, seed_noise));
        let input = ReplayInput::from_recording(&rec, sim::replay::ANGLE_SMOOTHING_HZ).unwrap();
        assert!(!input.resampled);
        let rep = sim::replay(&model, &input).unwrap();
        let d = drive(&Instance::of(&fmu), &input.t, &input.theta, &rec.speed_mps, None);
        let e = compare(&d, &rep, &format!("{kmh} km/h, rate derived by the FMU"));
        assert!(e.iter().all(|&x| x < 0.01), "{e:?}");

        // The same with the rate input connected (the replay's rate).
        let d = drive(&Instance::of(&fmu), &input.t, &input.theta, &rec.speed_mps, Some(&input.theta_dot));
        let e = compare(&d, &rep, &format!("{kmh} km/h, rate given"));
        assert!(e.iter().all(|&x| x < 0.01), "{e:?}");
    }
}

#[test]
fn at_the_loggers_100_hz_the_fmu_still_follows_the_replay() {
    // A master at 100 Hz (one doStep per logger sample, five RK4 sub-steps each): the first-order
    // hold extrapolates the angle over 10 ms where the replay interpolates it.
    let (preset, p) = tuned();
    let fmu = export_and_load(&preset, &p);
    let rec = recording(&p, 50.0, NoiseModel::realistic());
    let input = ReplayInput::from_recording(&rec, sim::replay::ANGLE_SMOOTHING_HZ).unwrap();
    let rep = sim::replay(&Model::new(&p).unwrap(), &input).unwrap();
    let d = drive(&Instance::of(&fmu), &input.t, &input.theta, &rec.speed_mps, None);
    let e = compare(&d, &rep, "50 km/h at 100 Hz, rate derived");
    let d = drive(&Instance::of(&fmu), &input.t, &input.theta, &rec.speed_mps, Some(&input.theta_dot));
    let g = compare(&d, &rep, "50 km/h at 100 Hz, rate given");
    assert!(e[1] < 0.01 && g[1] < 0.01, "{e:?} {g:?}");
    assert!(e[0] < 0.06 && g[0] < 0.02, "{e:?} {g:?}");
}

#[test]
fn a_changed_parameter_changes_the_fmu_as_it_changes_the_library() {
    // The FMU's start values come from the exported parameter set: a lighter assist gain exported
    // gives the library's replay with that gain, not the bundled preset's.
    let (preset, p) = tuned();
    let p2 = p.with(P::AssistGain, p[P::AssistGain] * 0.6);
    let fmu = export_and_load(&preset, &p2);
    let rec = at_1khz(&recording(&p, 40.0, NoiseModel::none()));
    let input = ReplayInput::from_recording(&rec, sim::replay::ANGLE_SMOOTHING_HZ).unwrap();
    let rep2 = sim::replay(&Model::new(&p2).unwrap(), &input).unwrap();
    let rep1 = sim::replay(&Model::new(&p).unwrap(), &input).unwrap();
    let d = drive(&Instance::of(&fmu), &input.t, &input.theta, &rec.speed_mps, None);
    let e = compare(&d, &rep2, "40 km/h, assist gain -40 %");
    assert!(e[0] < 0.01, "{e:?}");
    assert!(rel_rms(&rep1.torque, &rep2.torque) > 0.1, "the change must matter for the test to mean anything");
}

fn cstr(p: *const c_char) -> String {
    unsafe { CStr::from_ptr(p).to_string_lossy().into_owned() }
}

#[test]
fn platform_version_and_instantiation_errors() {
    let (preset, p) = tuned();
    let fmu = export_and_load(&preset, &p);
    unsafe {
        assert_eq!(cstr((fmu.api.fmi2GetTypesPlatform)()), "default");
        assert_eq!(cstr((fmu.api.fmi2GetVersion)()), "2.0");
    }
    let uri = fmu.resources_uri();
    let refused =
        |name: &str, guid: &str, res: Option<&str>| Instance::new(&fmu, name, guid, res).err().expect("must be refused").join(" | ");
    let m = refused("car", "{00000000-0000-0000-0000-000000000000}", Some(&uri));
    assert!(m.contains("does not match") && m.contains(&fmu.guid), "{m}");
    let m = refused("car", &fmu.guid, None);
    assert!(m.contains("fmuResourceLocation is a null pointer"), "{m}");
    let m = refused("car", &fmu.guid, Some("file:///nonexistent/resources"));
    assert!(m.contains("cannot read /nonexistent/resources/steertune-fmu.json"), "{m}");
    let m = refused("", &fmu.guid, Some(&uri));
    assert!(m.contains("instanceName"), "{m}");
    // A resource folder given as file:/ and as a plain path both work; %20 is decoded.
    assert!(Instance::new(&fmu, "a", &fmu.guid, Some(&uri.replacen("file://", "file:", 1))).is_ok());
    assert!(Instance::new(&fmu, "b", &fmu.guid, Some(uri.trim_start_matches("file://"))).is_ok());
    let spaced = fmu.path("with space");
    std::fs::create_dir_all(&spaced).unwrap();
    std::fs::copy(fmu.path("fmu/resources/steertune-fmu.json"), spaced.join("steertune-fmu.json")).unwrap();
    assert!(Instance::new(&fmu, "c", &fmu.guid, Some(&format!("file://{}", spaced.display()).replace(' ', "%20"))).is_ok());

    // Model exchange, and no callbacks at all: refused without a crash.
    let name = CString::new("me").unwrap();
    let guid = CString::new(fmu.guid.clone()).unwrap();
    let res = CString::new(uri.clone()).unwrap();
    let log: common::Log = std::sync::Mutex::new(Vec::new());
    let cb = common::Callbacks { logger: None, allocate: None, free: None, step_finished: None, env: &log as *const _ as *mut c_void };
    unsafe {
        assert!((fmu.api.fmi2Instantiate)(name.as_ptr(), 1, guid.as_ptr(), res.as_ptr(), std::ptr::null(), 0, 0).is_null());
        assert!((fmu.api.fmi2Instantiate)(name.as_ptr(), 1, guid.as_ptr(), res.as_ptr(), &cb, 0, 0).is_null());
    }
    let inst = Instance::of(&fmu);
    let cb = common::Callbacks { logger: Some(log_into), ..cb };
    unsafe {
        assert!((fmu.api.fmi2Instantiate)(name.as_ptr(), 0, guid.as_ptr(), res.as_ptr(), &cb, 0, 0).is_null());
    }
    let m = log.lock().unwrap().last().unwrap().clone();
    assert!(m.1 == "me" && m.3.contains("co-simulation only"), "{m:?}");
    drop(inst);
}

unsafe extern "C" fn log_into(
    env: *mut c_void,
    name: *const c_char,
    status: c_int,
    cat: *const c_char,
    _fmt: *const c_char,
    arg: *const c_char,
) {
    let log = &*(env as *const common::Log);
    log.lock().unwrap().push((status, cstr(name), cstr(cat), cstr(arg)));
}

/// Assert a call failed with fmi2Error and logged a message containing `needle`.
fn refused(inst: &Instance, status: c_int, needle: &str) {
    assert_eq!(status, ERROR, "expected fmi2Error; log: {:?}", inst.messages());
    let (st, name, cat, msg) = inst.log.lock().unwrap().last().cloned().expect("a logged message");
    assert_eq!(st, ERROR);
    assert_eq!(name, "car", "the instance name reaches the logger");
    assert_eq!(cat, "logStatusError");
    assert!(msg.contains(needle), "'{msg}' should contain '{needle}'");
}

#[test]
fn bad_calls_return_fmi2_error_with_a_logged_message() {
    let (preset, p) = tuned();
    let fmu = export_and_load(&preset, &p);
    let api = &fmu.api;
    let inst = Instance::of(&fmu);
    // Wrong order.
    refused(&inst, inst.step(0.0, 1e-3), "fmi2DoStep is not allowed in the instantiated state; call fmi2EnterInitializationMode");
    refused(&inst, inst.get(&[VR_YAW_RATE]).unwrap_err(), "fmi2GetReal is not allowed in the instantiated state");
    refused(&inst, inst.exit(), "fmi2ExitInitializationMode is not allowed in the instantiated state");
    assert_eq!(inst.setup(0.0, Some(10.0)), OK);
    assert_eq!(inst.enter(), OK);
    refused(&inst, inst.setup(0.0, None), "fmi2SetupExperiment is not allowed in the initialization mode state");
    refused(&inst, inst.step(0.0, 1e-3), "call fmi2ExitInitializationMode first");
    // Outputs are available in initialisation mode (InitialUnknowns): the equilibrium's.
    assert_eq!(inst.set(&[VR_STEERING_WHEEL_ANGLE], &[0.1]), OK);
    let o = inst.get(&[VR_ROAD_WHEEL_ANGLE, VR_STEERING_WHEEL_TORQUE]).unwrap();
    assert!(o[0] > 0.0 && o[0] < 0.1 / 10.0 && o[1] > 0.0, "{o:?}");
    assert_eq!(inst.exit(), OK);

    // Null pointers and unknown value references.
    unsafe {
        let v = [0.0];
        refused(&inst, (api.fmi2SetReal)(inst.c, std::ptr::null(), 1, v.as_ptr()), "the value reference array is a null pointer");
        let vr = [VR_YAW_RATE];
        refused(&inst, (api.fmi2GetReal)(inst.c, vr.as_ptr(), 1, std::ptr::null_mut()), "the value array is a null pointer");
        assert_eq!((api.fmi2GetReal)(inst.c, std::ptr::null(), 0, std::ptr::null_mut()), OK, "nvr = 0 needs no arrays");
        assert_eq!((api.fmi2DoStep)(std::ptr::null_mut(), 0.0, 1e-3, 0), ERROR);
        let mut junk = [0u64; 64];
        assert_eq!((api.fmi2DoStep)(junk.as_mut_ptr() as *mut c_void, 0.0, 1e-3, 0), ERROR, "a foreign pointer is refused, not used");
    }
    refused(&inst, inst.set(&[9999], &[1.0]), "no Real variable has the value reference 9999");
    refused(&inst, inst.get(&[VR_YAW_RATE, 5]).unwrap_err(), "no Real variable has the value reference 5");
    refused(&inst, inst.set(&[VR_YAW_RATE], &[1.0]), "yaw_rate is an output; it cannot be set");
    refused(&inst, inst.set(&[VR_STEERING_WHEEL_ANGLE], &[f64::NAN]), "steering_wheel_angle = NaN is not a finite number");
    // An input out of range is named as an input, not blamed on the parameters.
    refused(&inst, inst.set(&[VR_VEHICLE_SPEED], &[1000.0]), "input vehicle_speed = 1000 m/s is outside its range [-100, 100] m/s");
    refused(&inst, inst.set(&[4], &[0.9]), "input road_bank_angle = 0.9 rad is outside its range [-0.5, 0.5] rad");

    // Parameters: fixed ones only before the run; tunable ones within their range; a refused
    // call changes nothing.
    refused(&inst, inst.set(&[param_vr(P::Mass)], &[1500.0]), "mass is a fixed parameter");
    refused(
        &inst,
        inst.set(&[param_vr(P::AssistGain)], &[-1.0]),
        "parameter assist_gain = -1 - is outside its admissible range [0, 10000]",
    );
    let gain = inst.get(&[param_vr(P::AssistGain)]).unwrap()[0];
    refused(&inst, inst.set(&[param_vr(P::AssistGain), param_vr(P::AssistTMin)], &[5.0, 49.0]), "must be larger than assist_t_min");
    assert_eq!(inst.get(&[param_vr(P::AssistGain), param_vr(P::AssistTMin)]).unwrap(), vec![gain, p[P::AssistTMin]], "all or nothing");
    assert_eq!(inst.set(&[param_vr(P::AssistGain)], &[gain * 0.5]), OK);

    // Time: wrong communication point, non-positive step, past the stop time.
    refused(&inst, inst.step(0.5, 1e-3), "currentCommunicationPoint = 0.5 s, but the FMU is at 0 s");
    refused(&inst, inst.step(0.0, 0.0), "communicationStepSize = 0 s must be a positive number");
    refused(&inst, inst.step(0.0, -1e-3), "must be a positive number");
    refused(&inst, inst.step(0.0, 11.0), "goes past the experiment's stopTime = 10 s");
    assert_eq!(inst.step(0.0, 1e-3), OK);

    // Unsupported functions and variable types.
    let vr = [1u32];
    let order = [1 as c_int];
    let mut x = [0.0f64];
    let mut i = [0 as c_int];
    let mut s: *const c_char = std::ptr::null();
    let mut st = 0;
    unsafe {
        refused(
            &inst,
            (api.fmi2GetDirectionalDerivative)(inst.c, vr.as_ptr(), 1, vr.as_ptr(), 1, x.as_ptr(), x.as_mut_ptr()),
            "providesDirectionalDerivative = false",
        );
        refused(
            &inst,
            (api.fmi2SetRealInputDerivatives)(inst.c, vr.as_ptr(), 1, order.as_ptr(), x.as_ptr()),
            "canInterpolateInputs = false",
        );
        refused(
            &inst,
            (api.fmi2GetRealOutputDerivatives)(inst.c, vr.as_ptr(), 1, order.as_ptr(), x.as_mut_ptr()),
            "maxOutputDerivativeOrder = 0",
        );
        refused(&inst, (api.fmi2CancelStep)(inst.c), "canRunAsynchronuously = false");
        refused(&inst, (api.fmi2GetStatus)(inst.c, 0, &mut st), "never returns fmi2Pending");
        refused(&inst, (api.fmi2GetIntegerStatus)(inst.c, 0, i.as_mut_ptr()), "no Integer status");
        refused(&inst, (api.fmi2GetStringStatus)(inst.c, 1, &mut s), "never returns fmi2Pending");
        refused(&inst, (api.fmi2GetRealStatus)(inst.c, 0, x.as_mut_ptr()), "only fmi2LastSuccessfulTime");
        refused(&inst, (api.fmi2GetInteger)(inst.c, vr.as_ptr(), 1, i.as_mut_ptr()), "no Integer variable has the value reference 1");
        refused(&inst, (api.fmi2SetBoolean)(inst.c, vr.as_ptr(), 1, i.as_ptr()), "no Boolean variable");
        refused(&inst, (api.fmi2GetString)(inst.c, vr.as_ptr(), 1, &mut s), "no String variable");
        refused(&inst, (api.fmi2SetInteger)(inst.c, vr.as_ptr(), 1, i.as_ptr()), "no Integer variable");
        refused(&inst, (api.fmi2GetBoolean)(inst.c, vr.as_ptr(), 1, i.as_mut_ptr()), "no Boolean variable");
        refused(&inst, (api.fmi2SetString)(inst.c, vr.as_ptr(), 1, &s), "no String variable");
        assert_eq!((api.fmi2GetRealStatus)(inst.c, 2, x.as_mut_ptr()), OK);
        assert_eq!(x[0], 1e-3, "last successful time");
        assert_eq!((api.fmi2GetBooleanStatus)(inst.c, 3, i.as_mut_ptr()), OK);
        assert_eq!(i[0], 0, "not terminated");
        let bad = CString::new("logEverything").unwrap();
        let cats = [bad.as_ptr()];
        refused(&inst, (api.fmi2SetDebugLogging)(inst.c, 1, 1, cats.as_ptr()), "unknown log category 'logEverything'");
    }
    // Terminate, then no more steps; reset starts over with the exported parameters.
    unsafe {
        assert_eq!((api.fmi2Terminate)(inst.c), OK);
        refused(&inst, inst.step(1e-3, 1e-3), "fmi2DoStep is not allowed in the terminated state");
        assert_eq!((api.fmi2Reset)(inst.c), OK);
    }
    refused(&inst, inst.step(0.0, 1e-3), "in the instantiated state");
    assert_eq!(inst.setup(0.0, None), OK);
    assert_eq!(inst.enter(), OK);
    assert_eq!(inst.get(&[param_vr(P::AssistGain)]).unwrap()[0], p[P::AssistGain], "reset restores the exported parameters");

    // A freed instance is refused (not used after free).
    let other = Instance::of(&fmu);
    let c = other.c;
    drop(other);
    unsafe {
        assert_eq!((api.fmi2DoStep)(c, 0.0, 1e-3, 0), ERROR);
        (api.fmi2FreeInstance)(c); // a second free is ignored
    }
}

#[test]
fn a_diverging_step_is_an_error_and_only_reset_continues() {
    // The exporter refuses a parameter set that diverges, so drive an exported car into one
    // through tunable parameters: the largest assist gain with the largest column damping puts
    // the rack mode beyond what the smallest integration step resolves.
    let (preset, p) = tuned();
    let fmu = export_and_load(&preset, &p);
    let inst = Instance::of(&fmu);
    assert_eq!(inst.setup(0.0, None), OK);
    assert_eq!(inst.enter(), OK);
    assert_eq!(inst.exit(), OK);
    assert_eq!(inst.set(&[param_vr(P::AssistGain), param_vr(P::TorsionBarDamping)], &[10_000.0, 1000.0]), OK);
    let mut status = OK;
    let mut k = 0;
    while status == OK && k < 5000 {
        inst.set(&[VR_STEERING_WHEEL_ANGLE], &[0.3 * (k as f64 * 1e-2).sin()]);
        status = inst.step(k as f64 * 0.05, 0.05);
        k += 1;
    }
    refused(&inst, status, "diverged");
    refused(&inst, inst.step(k as f64 * 0.05, 0.05), "only fmi2Reset or fmi2FreeInstance can follow a failed step");
    unsafe { assert_eq!((fmu.api.fmi2Reset)(inst.c), OK) };
}

fn run(inst: &Instance, t0: f64, n: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for k in 0..n {
        let t = t0 + k as f64 * 1e-3;
        assert_eq!(inst.set(&[VR_STEERING_WHEEL_ANGLE], &[0.2 * (2.0 * t).sin()]), OK);
        assert_eq!(inst.step(t, 1e-3), OK, "{}", inst.last_message());
        out.extend(inst.get(&[VR_STEERING_WHEEL_TORQUE, VR_LATERAL_ACCELERATION]).unwrap());
    }
    out
}

#[test]
fn fmu_states_round_trip_through_get_set_and_serialisation() {
    let (preset, p) = tuned();
    let fmu = export_and_load(&preset, &p);
    let api = &fmu.api;
    let inst = Instance::of(&fmu);
    assert_eq!(inst.setup(0.0, None), OK);
    assert_eq!(inst.enter(), OK);
    assert_eq!(inst.exit(), OK);
    run(&inst, 0.0, 500);
    let mut state: *mut c_void = std::ptr::null_mut();
    unsafe { assert_eq!((api.fmi2GetFMUstate)(inst.c, &mut state), OK) };
    let first = run(&inst, 0.5, 500);
    unsafe { assert_eq!((api.fmi2SetFMUstate)(inst.c, state), OK) };
    assert_eq!(run(&inst, 0.5, 500), first, "restoring the state repeats the run exactly");

    // Serialise, restore into a fresh state of another instance of the same FMU.
    let mut size = 0usize;
    unsafe { assert_eq!((api.fmi2SerializedFMUstateSize)(inst.c, state, &mut size), OK) };
    let mut bytes = vec![0 as c_char; size];
    unsafe {
        refused(&inst, (api.fmi2SerializeFMUstate)(inst.c, state, bytes.as_mut_ptr(), size - 1), "the state needs");
        assert_eq!((api.fmi2SerializeFMUstate)(inst.c, state, bytes.as_mut_ptr(), size), OK);
    }
    let other = Instance::of(&fmu);
    let mut restored: *mut c_void = std::ptr::null_mut();
    unsafe {
        assert_eq!((api.fmi2DeSerializeFMUstate)(other.c, bytes.as_ptr(), size, &mut restored), OK);
        assert_eq!((api.fmi2SetFMUstate)(other.c, restored), OK);
    }
    assert_eq!(run(&other, 0.5, 500), first, "a deserialised state in another instance repeats the run");

    // Bad states: another instance's, a freed one, corrupted bytes.
    unsafe {
        refused(&inst, (api.fmi2SetFMUstate)(inst.c, restored), "not made by this instance");
        let mut junk = bytes.clone();
        junk[3] ^= 0x55;
        let mut s2: *mut c_void = std::ptr::null_mut();
        refused(&inst, (api.fmi2DeSerializeFMUstate)(inst.c, junk.as_ptr(), size, &mut s2), "not a serialised SteerTune FMU state");
        refused(&inst, (api.fmi2DeSerializeFMUstate)(inst.c, bytes.as_ptr(), size - 8, &mut s2), "not a serialised SteerTune FMU state");
        let mut copy = state;
        assert_eq!((api.fmi2FreeFMUstate)(inst.c, &mut copy), OK);
        assert!(copy.is_null());
        refused(&inst, (api.fmi2SetFMUstate)(inst.c, state), "not made by this instance (or was freed)");
    }
}

#[test]
fn instances_are_independent_and_debug_logging_follows_the_categories() {
    let (preset, p) = tuned();
    let fmu = export_and_load(&preset, &p);
    let a = Instance::of(&fmu);
    let b = Instance::of(&fmu);
    for inst in [&a, &b] {
        assert_eq!(inst.setup(0.0, None), OK);
        assert_eq!(inst.enter(), OK);
        assert_eq!(inst.exit(), OK);
    }
    assert_eq!(b.set(&[param_vr(P::FrictionTorque)], &[2.0]), OK);
    let (ra, rb) = (run(&a, 0.0, 300), run(&b, 0.0, 300));
    assert_ne!(ra, rb);
    let c = Instance::of(&fmu);
    assert_eq!(c.setup(0.0, None), OK);
    assert_eq!(c.enter(), OK);
    assert_eq!(c.exit(), OK);
    assert_eq!(run(&c, 0.0, 300), ra, "b's tuning did not leak into other instances");

    // Debug logging: logCalls traces each call; off again, nothing but errors.
    let calls = CString::new("logCalls").unwrap();
    unsafe { assert_eq!((fmu.api.fmi2SetDebugLogging)(c.c, 1, 1, [calls.as_ptr()].as_ptr()), OK) };
    let before = c.messages().len();
    assert_eq!(c.step(0.3, 1e-3), OK);
    let log = c.log.lock().unwrap().clone();
    assert!(log[before..].iter().any(|m| m.2 == "logCalls" && m.3 == "fmi2DoStep"), "{log:?}");
    unsafe { assert_eq!((fmu.api.fmi2SetDebugLogging)(c.c, 0, 0, std::ptr::null()), OK) };
    let before = c.messages().len();
    assert_eq!(c.step(0.301, 1e-3), OK);
    assert_eq!(c.messages().len(), before);
}
