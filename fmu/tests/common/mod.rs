//! A minimal FMI 2.0 co-simulation master for the tests and the benchmark: exports an FMU with the
//! library's exporter, unpacks it, loads `binaries/linux64/<id>.so` with libloading and calls its C
//! functions as a simulator would (types declared here from the FMI 2.0 headers, independently of
//! the crate's own).
#![allow(dead_code, non_snake_case, non_camel_case_types)]

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use steertune::export::fmu::{export_fmu, find_model_library, Platform};
use steertune::model::Params;
use steertune::preset::Preset;

pub type Component = *mut c_void;
pub type Status = c_int;
pub const OK: Status = 0;
pub const ERROR: Status = 3;

/// Our logger, non-variadic: the FMU always calls it with the format "%s" and one string, which
/// the x86-64 System V convention passes in the same register either way.
pub type TestLogger = unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, *const c_char);

#[repr(C)]
pub struct Callbacks {
    pub logger: Option<TestLogger>,
    pub allocate: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    pub env: *mut c_void,
}

/// Messages an instance logged: (status, instance name, category, message).
pub type Log = Mutex<Vec<(Status, String, String, String)>>;

unsafe extern "C" fn test_logger(
    env: *mut c_void,
    name: *const c_char,
    status: Status,
    cat: *const c_char,
    fmt: *const c_char,
    arg: *const c_char,
) {
    let log = &*(env as *const Log);
    let s = |p: *const c_char| if p.is_null() { String::new() } else { CStr::from_ptr(p).to_string_lossy().into_owned() };
    assert_eq!(s(fmt), "%s", "the FMU must never pass a message as the format");
    log.lock().unwrap().push((status, s(name), s(cat), s(arg)));
}

macro_rules! api {
    ($($name:ident : fn($($arg:ty),*) -> $ret:ty;)*) => {
        /// The 34 functions, loaded.
        pub struct Api { $(pub $name: unsafe extern "C" fn($($arg),*) -> $ret,)* _lib: libloading::Library }
        impl Api {
            pub fn load(path: &Path) -> Api {
                unsafe {
                    let lib = libloading::Library::new(path).expect("load the FMU library");
                    $(let $name = *lib.get::<unsafe extern "C" fn($($arg),*) -> $ret>(concat!(stringify!($name), "\0").as_bytes())
                        .unwrap_or_else(|e| panic!("{} not exported: {e}", stringify!($name)));)*
                    Api { $($name,)* _lib: lib }
                }
            }
        }
    };
}

type VR = c_uint;
api! {
    fmi2GetTypesPlatform: fn() -> *const c_char;
    fmi2GetVersion: fn() -> *const c_char;
    fmi2SetDebugLogging: fn(Component, c_int, usize, *const *const c_char) -> Status;
    fmi2Instantiate: fn(*const c_char, c_int, *const c_char, *const c_char, *const Callbacks, c_int, c_int) -> Component;
    fmi2FreeInstance: fn(Component) -> ();
    fmi2SetupExperiment: fn(Component, c_int, f64, f64, c_int, f64) -> Status;
    fmi2EnterInitializationMode: fn(Component) -> Status;
    fmi2ExitInitializationMode: fn(Component) -> Status;
    fmi2Terminate: fn(Component) -> Status;
    fmi2Reset: fn(Component) -> Status;
    fmi2GetReal: fn(Component, *const VR, usize, *mut f64) -> Status;
    fmi2GetInteger: fn(Component, *const VR, usize, *mut c_int) -> Status;
    fmi2GetBoolean: fn(Component, *const VR, usize, *mut c_int) -> Status;
    fmi2GetString: fn(Component, *const VR, usize, *mut *const c_char) -> Status;
    fmi2SetReal: fn(Component, *const VR, usize, *const f64) -> Status;
    fmi2SetInteger: fn(Component, *const VR, usize, *const c_int) -> Status;
    fmi2SetBoolean: fn(Component, *const VR, usize, *const c_int) -> Status;
    fmi2SetString: fn(Component, *const VR, usize, *const *const c_char) -> Status;
    fmi2GetFMUstate: fn(Component, *mut *mut c_void) -> Status;
    fmi2SetFMUstate: fn(Component, *mut c_void) -> Status;
    fmi2FreeFMUstate: fn(Component, *mut *mut c_void) -> Status;
    fmi2SerializedFMUstateSize: fn(Component, *mut c_void, *mut usize) -> Status;
    fmi2SerializeFMUstate: fn(Component, *mut c_void, *mut c_char, usize) -> Status;
    fmi2DeSerializeFMUstate: fn(Component, *const c_char, usize, *mut *mut c_void) -> Status;
    fmi2GetDirectionalDerivative: fn(Component, *const VR, usize, *const VR, usize, *const f64, *mut f64) -> Status;
    fmi2SetRealInputDerivatives: fn(Component, *const VR, usize, *const c_int, *const f64) -> Status;
    fmi2GetRealOutputDerivatives: fn(Component, *const VR, usize, *const c_int, *mut f64) -> Status;
    fmi2DoStep: fn(Component, f64, f64, c_int) -> Status;
    fmi2CancelStep: fn(Component) -> Status;
    fmi2GetStatus: fn(Component, c_int, *mut Status) -> Status;
    fmi2GetRealStatus: fn(Component, c_int, *mut f64) -> Status;
    fmi2GetIntegerStatus: fn(Component, c_int, *mut c_int) -> Status;
    fmi2GetBooleanStatus: fn(Component, c_int, *mut c_int) -> Status;
    fmi2GetStringStatus: fn(Component, c_int, *mut *const c_char) -> Status;
}

/// An exported and unpacked FMU.
pub struct Unpacked {
    pub dir: tempfile::TempDir,
    pub guid: String,
    pub model_identifier: String,
    pub api: Api,
}

impl Unpacked {
    pub fn resources_uri(&self) -> String {
        format!("file://{}/fmu/resources", self.dir.path().display())
    }
    pub fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }
}

/// Export `params` as an FMU with the built model library, unpack it and load its library.
pub fn export_and_load(preset: &Preset, params: &Params) -> Unpacked {
    let lib = find_model_library().expect("the model library is built with this crate's tests");
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("model.fmu");
    let report = export_fmu(preset, params, &[(Platform::Linux64, lib)], &fmu).expect("export");
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&fmu).unwrap()).unwrap();
    zip.extract(dir.path().join("fmu")).unwrap();
    let so = dir.path().join(format!("fmu/binaries/linux64/{}.so", report.model_identifier));
    let api = Api::load(&so);
    Unpacked { dir, guid: report.guid, model_identifier: report.model_identifier, api }
}

/// One instance with its log.
pub struct Instance<'a> {
    pub api: &'a Api,
    pub c: Component,
    pub log: Box<Log>,
    _callbacks: Box<Callbacks>,
}

impl<'a> Instance<'a> {
    /// fmi2Instantiate with our logger; `None` when the FMU refused (its log is returned then).
    pub fn new(fmu: &'a Unpacked, name: &str, guid: &str, resources: Option<&str>) -> Result<Instance<'a>, Vec<String>> {
        let log: Box<Log> = Box::new(Mutex::new(Vec::new()));
        let callbacks = Box::new(Callbacks {
            logger: Some(test_logger),
            allocate: None,
            free: None,
            step_finished: None,
            env: &*log as *const Log as *mut c_void,
        });
        let name = CString::new(name).unwrap();
        let guid = CString::new(guid).unwrap();
        let res = resources.map(|r| CString::new(r).unwrap());
        let c = unsafe {
            (fmu.api.fmi2Instantiate)(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                res.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                &*callbacks,
                0,
                0,
            )
        };
        if c.is_null() {
            return Err(log.lock().unwrap().iter().map(|m| m.3.clone()).collect());
        }
        Ok(Instance { api: &fmu.api, c, log, _callbacks: callbacks })
    }

    /// The default instance of an unpacked FMU.
    pub fn of(fmu: &'a Unpacked) -> Instance<'a> {
        Instance::new(fmu, "car", &fmu.guid, Some(&fmu.resources_uri())).expect("instantiate")
    }

    pub fn messages(&self) -> Vec<String> {
        self.log.lock().unwrap().iter().map(|m| m.3.clone()).collect()
    }

    pub fn last_message(&self) -> String {
        self.messages().last().cloned().unwrap_or_default()
    }

    pub fn set(&self, vrs: &[u32], values: &[f64]) -> Status {
        assert_eq!(vrs.len(), values.len());
        unsafe { (self.api.fmi2SetReal)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub fn get(&self, vrs: &[u32]) -> Result<Vec<f64>, Status> {
        let mut v = vec![f64::NAN; vrs.len()];
        let s = unsafe { (self.api.fmi2GetReal)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) };
        if s == OK {
            Ok(v)
        } else {
            Err(s)
        }
    }

    pub fn setup(&self, start: f64, stop: Option<f64>) -> Status {
        unsafe { (self.api.fmi2SetupExperiment)(self.c, 0, 0.0, start, stop.is_some() as c_int, stop.unwrap_or(0.0)) }
    }

    pub fn enter(&self) -> Status {
        unsafe { (self.api.fmi2EnterInitializationMode)(self.c) }
    }

    pub fn exit(&self) -> Status {
        unsafe { (self.api.fmi2ExitInitializationMode)(self.c) }
    }

    pub fn step(&self, t: f64, h: f64) -> Status {
        unsafe { (self.api.fmi2DoStep)(self.c, t, h, 1) }
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        unsafe { (self.api.fmi2FreeInstance)(self.c) }
    }
}
