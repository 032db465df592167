//! The FMI 2.0 co-simulation model library of SteerTune: the 34 `fmi2*` C functions over the
//! library's co-simulation slave (`steertune::export::slave`, docs/MODEL.md §5). One generic
//! library serves every exported FMU: `fmi2Instantiate` reads the preset and the GUID from the
//! FMU's `resources/steertune-fmu.json`.
//!
//! Robustness for the host: every entry point checks its component against the live instances
//! (a freed or foreign pointer is refused, not dereferenced), checks its pointers, catches panics,
//! and reports a refused call as `fmi2Error` with one sentence through the logger callback.

#![allow(non_snake_case, non_camel_case_types, clippy::missing_safety_doc)]

mod ffi;

use std::ffi::{c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::Mutex;

use steertune::export::fmu::{guid_tag, read_resource, RESOURCE_FILE};
use steertune::export::slave::{self, Dynamic, Fail, Phase, Slave};

pub use ffi::*;

/// One instance: the slave plus what the C side needs.
struct Instance {
    slave: Slave,
    name: CString,
    tag: u64,
    logger: Logger,
    env: *mut c_void,
    /// `fmi2SetDebugLogging`: categories on (errors and warnings are always logged).
    log_calls: bool,
    /// FMU states handed out and not yet freed.
    states: Vec<*mut Dynamic>,
}

/// Addresses of the live instances.
static LIVE: Mutex<Vec<usize>> = Mutex::new(Vec::new());

fn live(c: fmi2Component) -> Option<*mut Instance> {
    if c.is_null() {
        return None;
    }
    let live = LIVE.lock().unwrap_or_else(|e| e.into_inner());
    live.contains(&(c as usize)).then_some(c as *mut Instance)
}

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).unwrap_or_default()
}

/// Call the host's logger with the message as a `%s` argument (never as the format).
unsafe fn log_to(logger: Logger, env: *mut c_void, name: &CStr, status: fmi2Status, category: &str, msg: &str) {
    let cat = cstring(category);
    let msg = cstring(msg);
    logger(env, name.as_ptr(), status, cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr());
}

impl Instance {
    fn log(&self, status: fmi2Status, category: &str, msg: &str) {
        unsafe { log_to(self.logger, self.env, &self.name, status, category, msg) }
    }
}

/// Run `f` on a live instance: a refused call is logged and returned as its status; a panic is
/// caught and reported as `fmi2Error`.
fn with(c: fmi2Component, fname: &str, f: impl FnOnce(&mut Instance) -> Result<(), Fail>) -> fmi2Status {
    let Some(p) = live(c) else {
        return fmi2Error;
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        let inst = unsafe { &mut *p };
        if inst.log_calls {
            inst.log(fmi2OK, "logCalls", fname);
        }
        f(inst)
    }));
    let inst = unsafe { &mut *p };
    match result {
        Ok(Ok(())) => fmi2OK,
        Ok(Err(fail)) => {
            let status = if fail.error { fmi2Error } else { fmi2Discard };
            inst.log(status, "logStatusError", &fail.message);
            status
        }
        Err(_) => {
            inst.log(fmi2Error, "logStatusError", &format!("{fname}: internal error (a panic was caught; please report it)"));
            fmi2Error
        }
    }
}

fn refuse(message: String) -> Result<(), Fail> {
    Err(Fail { error: true, message })
}

/// A slice from a C array, refusing a null pointer when `n > 0`.
unsafe fn slice<'a, T>(p: *const T, n: usize, fname: &str, what: &str) -> Result<&'a [T], Fail> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(Fail { error: true, message: format!("{fname}: {what} is a null pointer") });
    }
    Ok(std::slice::from_raw_parts(p, n))
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, fname: &str, what: &str) -> Result<&'a mut [T], Fail> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(Fail { error: true, message: format!("{fname}: {what} is a null pointer") });
    }
    Ok(std::slice::from_raw_parts_mut(p, n))
}

/// The folder a `fmuResourceLocation` URI names (file:///abs, file:/abs, file://localhost/abs, or
/// a plain path), percent-decoded.
pub fn resource_dir(uri: &str) -> Result<PathBuf, String> {
    let rest = if let Some(r) = uri.strip_prefix("file://localhost/") {
        format!("/{r}")
    } else if let Some(r) = uri.strip_prefix("file:///") {
        format!("/{r}")
    } else if let Some(r) = uri.strip_prefix("file:/") {
        format!("/{r}")
    } else if uri.contains("://") {
        return Err(format!("fmuResourceLocation '{uri}' is not a file URI"));
    } else {
        uri.to_string()
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let Ok(b) = u8::from_str_radix(std::str::from_utf8(&bytes[i + 1..i + 3]).unwrap_or("zz"), 16) {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    let s = String::from_utf8(out).map_err(|_| format!("fmuResourceLocation '{uri}' is not UTF-8 after decoding"))?;
    // On Windows a URI path is /C:/...; drop the leading slash there.
    let s = if cfg!(windows) && s.len() > 2 && s.as_bytes()[2] == b':' { s[1..].to_string() } else { s };
    Ok(PathBuf::from(s))
}

unsafe fn opt_str(p: fmi2String) -> Option<String> {
    (!p.is_null()).then(|| CStr::from_ptr(p).to_string_lossy().into_owned())
}

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> fmi2String {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> fmi2String {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: c_int,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    // Without a logger nothing could be reported: refuse.
    let Some(cb) = functions.as_ref() else { return std::ptr::null_mut() };
    let Some(logger) = cb.logger else { return std::ptr::null_mut() };
    let env = cb.componentEnvironment;
    let name = opt_str(instanceName).unwrap_or_default();
    let cname = cstring(if name.is_empty() { "?" } else { &name });
    let fail = |msg: String| {
        log_to(logger, env, &cname, fmi2Error, "logStatusError", &format!("fmi2Instantiate: {msg}"));
        std::ptr::null_mut()
    };
    let made = catch_unwind(AssertUnwindSafe(|| -> Result<Instance, String> {
        if name.is_empty() {
            return Err("instanceName is null or empty".into());
        }
        if fmuType != fmi2CoSimulation {
            return Err(format!("fmuType = {fmuType}: this FMU supports co-simulation only (fmi2CoSimulation = 1)"));
        }
        let guid = opt_str(fmuGUID).ok_or("fmuGUID is a null pointer")?;
        let uri = opt_str(fmuResourceLocation).ok_or("fmuResourceLocation is a null pointer; the FMU needs its resources folder")?;
        let file = resource_dir(&uri)?.join(RESOURCE_FILE);
        let text = std::fs::read_to_string(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
        let (own_guid, params) = read_resource(&text, &file.display().to_string())?;
        if guid != own_guid {
            return Err(format!(
                "fmuGUID {guid} does not match this FMU's {own_guid} (the model description and resources come from different exports)"
            ));
        }
        let slave = Slave::new(params).map_err(|f| format!("{}: {}", file.display(), f.message))?;
        Ok(Instance { slave, name: cname.clone(), tag: guid_tag(&guid), logger, env, log_calls: loggingOn != 0, states: Vec::new() })
    }));
    match made {
        Ok(Ok(inst)) => {
            let p = Box::into_raw(Box::new(inst));
            LIVE.lock().unwrap_or_else(|e| e.into_inner()).push(p as usize);
            p as fmi2Component
        }
        Ok(Err(msg)) => fail(msg),
        Err(_) => fail("internal error (a panic was caught)".into()),
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if live(c).is_none() {
        return;
    }
    LIVE.lock().unwrap_or_else(|e| e.into_inner()).retain(|&a| a != c as usize);
    let inst = Box::from_raw(c as *mut Instance);
    for s in &inst.states {
        drop(Box::from_raw(*s));
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with(c, "fmi2SetDebugLogging", |inst| {
        let cats = slice(categories, nCategories, "fmi2SetDebugLogging", "categories")?;
        let mut calls = nCategories == 0;
        for &p in cats {
            let Some(name) = opt_str(p) else { return refuse("fmi2SetDebugLogging: a category is a null pointer".into()) };
            match name.as_str() {
                "logCalls" => calls = true,
                "logStatusError" | "logStatusWarning" => {}
                other => {
                    return refuse(format!(
                        "fmi2SetDebugLogging: unknown log category '{other}' (known: logStatusError, logStatusWarning, logCalls)"
                    ))
                }
            }
        }
        inst.log_calls = loggingOn != 0 && calls;
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetupExperiment", |inst| {
        inst.slave.setup_experiment((toleranceDefined != 0).then_some(tolerance), startTime, (stopTimeDefined != 0).then_some(stopTime))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2EnterInitializationMode", |inst| inst.slave.enter_initialization())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2ExitInitializationMode", |inst| inst.slave.exit_initialization())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Terminate", |inst| inst.slave.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Reset", |inst| {
        inst.slave.reset();
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Real) -> fmi2Status {
    with(c, "fmi2GetReal", |inst| {
        let vrs = slice(vr, nvr, "fmi2GetReal", "the value reference array")?;
        let out = slice_mut(value, nvr, "fmi2GetReal", "the value array")?;
        inst.slave.get_real(vrs, out)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Real) -> fmi2Status {
    with(c, "fmi2SetReal", |inst| {
        let vrs = slice(vr, nvr, "fmi2SetReal", "the value reference array")?;
        let vals = slice(value, nvr, "fmi2SetReal", "the value array")?;
        inst.slave.set_real(vrs, vals)
    })
}

/// Integer, Boolean and String access: the FMU has no such variables.
unsafe fn no_variables(
    c: fmi2Component,
    fname: &str,
    kind: &str,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value_null: bool,
) -> fmi2Status {
    with(c, fname, |_| {
        let vrs = slice(vr, nvr, fname, "the value reference array")?;
        if nvr > 0 && value_null {
            return refuse(format!("{fname}: the value array is a null pointer"));
        }
        match vrs.first() {
            Some(v) => refuse(format!("{fname}: no {kind} variable has the value reference {v} (all variables of this FMU are Real)")),
            None => Ok(()),
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    no_variables(c, "fmi2GetInteger", "Integer", vr, nvr, value.is_null())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    no_variables(c, "fmi2GetBoolean", "Boolean", vr, nvr, value.is_null())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2String) -> fmi2Status {
    no_variables(c, "fmi2GetString", "String", vr, nvr, value.is_null())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    no_variables(c, "fmi2SetInteger", "Integer", vr, nvr, value.is_null())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    no_variables(c, "fmi2SetBoolean", "Boolean", vr, nvr, value.is_null())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    no_variables(c, "fmi2SetString", "String", vr, nvr, value.is_null())
}

/// The FMU state behind a pointer, if this instance handed it out.
fn own_state(inst: &Instance, s: fmi2FMUstate, fname: &str) -> Result<*mut Dynamic, Fail> {
    let p = s as *mut Dynamic;
    if s.is_null() {
        return Err(Fail { error: true, message: format!("{fname}: the FMU state is a null pointer") });
    }
    if !inst.states.contains(&p) {
        return Err(Fail { error: true, message: format!("{fname}: the FMU state was not made by this instance (or was freed)") });
    }
    Ok(p)
}

/// Store `d` in `*slot`: in the state already there (one of ours) or in a new one.
unsafe fn store_state(inst: &mut Instance, slot: *mut fmi2FMUstate, d: Dynamic, fname: &str) -> Result<(), Fail> {
    if slot.is_null() {
        return refuse(format!("{fname}: the FMU state pointer is null"));
    }
    if (*slot).is_null() {
        let p = Box::into_raw(Box::new(d));
        inst.states.push(p);
        *slot = p as fmi2FMUstate;
    } else {
        let p = own_state(inst, *slot, fname)?;
        *p = d;
    }
    Ok(())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2GetFMUstate", |inst| {
        let d = inst.slave.d;
        store_state(inst, FMUstate, d, "fmi2GetFMUstate")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2SetFMUstate", |inst| {
        let p = own_state(inst, FMUstate, "fmi2SetFMUstate")?;
        inst.slave.restore(*p)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2FreeFMUstate", |inst| {
        if FMUstate.is_null() || (*FMUstate).is_null() {
            return Ok(());
        }
        let p = own_state(inst, *FMUstate, "fmi2FreeFMUstate")?;
        inst.states.retain(|&q| q != p);
        drop(Box::from_raw(p));
        *FMUstate = std::ptr::null_mut();
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: fmi2Component, FMUstate: fmi2FMUstate, size: *mut usize) -> fmi2Status {
    with(c, "fmi2SerializedFMUstateSize", |inst| {
        own_state(inst, FMUstate, "fmi2SerializedFMUstateSize")?;
        if size.is_null() {
            return refuse("fmi2SerializedFMUstateSize: size is a null pointer".into());
        }
        *size = slave::SERIALIZED_SIZE;
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with(c, "fmi2SerializeFMUstate", |inst| {
        let p = own_state(inst, FMUstate, "fmi2SerializeFMUstate")?;
        if size < slave::SERIALIZED_SIZE {
            return refuse(format!("fmi2SerializeFMUstate: size = {size} bytes, the state needs {}", slave::SERIALIZED_SIZE));
        }
        let out = slice_mut(serializedState as *mut u8, slave::SERIALIZED_SIZE, "fmi2SerializeFMUstate", "serializedState")?;
        out.copy_from_slice(&slave::serialize(&*p, inst.tag));
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with(c, "fmi2DeSerializeFMUstate", |inst| {
        let bytes = slice(serializedState as *const u8, size, "fmi2DeSerializeFMUstate", "serializedState")?;
        let d = slave::deserialize(bytes, inst.tag).map_err(|message| Fail { error: true, message })?;
        store_state(inst, FMUstate, d, "fmi2DeSerializeFMUstate")
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    with(c, "fmi2GetDirectionalDerivative", |_| {
        refuse("fmi2GetDirectionalDerivative is not supported (providesDirectionalDerivative = false)".into())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    with(c, "fmi2SetRealInputDerivatives", |_| {
        refuse(
            "fmi2SetRealInputDerivatives is not supported (canInterpolateInputs = false); set the steering_wheel_rate input instead".into(),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    with(c, "fmi2GetRealOutputDerivatives", |_| {
        refuse("fmi2GetRealOutputDerivatives is not supported (maxOutputDerivativeOrder = 0)".into())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2DoStep", |inst| inst.slave.do_step(currentCommunicationPoint, communicationStepSize))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2CancelStep", |_| {
        refuse("fmi2CancelStep is not supported: fmi2DoStep always completes before it returns (canRunAsynchronuously = false)".into())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, _s: c_int, _value: *mut fmi2Status) -> fmi2Status {
    with(c, "fmi2GetStatus", |_| refuse("fmi2GetStatus is not supported: fmi2DoStep never returns fmi2Pending".into()))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, s: c_int, value: *mut fmi2Real) -> fmi2Status {
    with(c, "fmi2GetRealStatus", |inst| {
        if s != fmi2LastSuccessfulTime {
            return refuse(format!("fmi2GetRealStatus: status kind {s} is not available (only fmi2LastSuccessfulTime = 2)"));
        }
        if value.is_null() {
            return refuse("fmi2GetRealStatus: value is a null pointer".into());
        }
        *value = inst.slave.d.t;
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: fmi2Component, _s: c_int, _value: *mut fmi2Integer) -> fmi2Status {
    with(c, "fmi2GetIntegerStatus", |_| refuse("fmi2GetIntegerStatus: no Integer status is available".into()))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: fmi2Component, s: c_int, value: *mut fmi2Boolean) -> fmi2Status {
    with(c, "fmi2GetBooleanStatus", |inst| {
        if s != fmi2Terminated {
            return refuse(format!("fmi2GetBooleanStatus: status kind {s} is not available (only fmi2Terminated = 3)"));
        }
        if value.is_null() {
            return refuse("fmi2GetBooleanStatus: value is a null pointer".into());
        }
        *value = matches!(inst.slave.phase(), Phase::Terminated | Phase::Error) as fmi2Boolean;
        Ok(())
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: fmi2Component, _s: c_int, _value: *mut fmi2String) -> fmi2Status {
    with(c, "fmi2GetStringStatus", |_| refuse("fmi2GetStringStatus is not supported: fmi2DoStep never returns fmi2Pending".into()))
}
