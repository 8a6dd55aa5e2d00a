//! The FMI 2.0 C ABI, generic over the model. Each FMU crate instantiates it once with
//! [`export_fmi2!`](crate::export_fmi2), which defines the `#[no_mangle]` symbols and checks
//! at compile time that each has exactly the signature of the standard's header
//! (through the `fmi2*TYPE` aliases that `fmi-sys` generates from `fmi2FunctionTypes.h`).
//!
//! Every function: rejects NULL instances and arrays, catches panics (a panic becomes
//! `fmi2Fatal` with a log line, the instance is then only good for `fmi2FreeInstance`),
//! and never unwinds into the host.

use super::instance::{Instance, Logger, Phase, Snapshot, Status};
use super::vars::{Value, VarType};
use super::{modeldesc, Category, Model};
use fmi_sys::fmi2 as sys;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

const TYPES_PLATFORM: &CStr = c"default";
const VERSION: &CStr = c"2.0";

pub fn get_types_platform() -> *const c_char {
    TYPES_PLATFORM.as_ptr()
}

pub fn get_version() -> *const c_char {
    VERSION.as_ptr()
}

fn status(s: Status) -> sys::fmi2Status {
    s as sys::fmi2Status
}

/// Runs `f` on the instance behind `c`, catching panics.
///
/// # Safety
/// `c` must be NULL or a pointer returned by [`instantiate`] for the same `M` and not freed.
unsafe fn with<M: Model>(c: sys::fmi2Component, func: &str, f: impl FnOnce(&mut Instance<M>) -> Status) -> sys::fmi2Status {
    if c.is_null() {
        return status(Status::Error);
    }
    // SAFETY: per the function contract.
    let inst = unsafe { &mut *(c as *mut Instance<M>) };
    if !inst.is_valid() {
        return status(Status::Error);
    }
    if inst.data.phase == Phase::Fatal {
        inst.logger.log(Status::Fatal, Category::Fatal, &format!("{func}: the instance is in state Fatal; only fmi2FreeInstance is allowed"));
        return status(Status::Error);
    }
    inst.trace(|| func.to_string());
    match catch_unwind(AssertUnwindSafe(|| f(&mut *inst))) {
        Ok(s) => status(s),
        Err(p) => {
            let what = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            inst.data.phase = Phase::Fatal;
            inst.logger.log(Status::Fatal, Category::Fatal, &format!("{func}: internal error (panic: {what}); the instance is unusable"));
            status(Status::Fatal)
        }
    }
}

/// Borrows a C array as a slice; NULL is accepted only for n == 0.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: the host promises n valid elements (FMI 2.0 §2.1.7).
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: as above.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

unsafe fn cstr(p: sys::fmi2String) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: the host passes NUL-terminated strings.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

/// # Safety
/// Host-provided pointers must follow FMI 2.0.
pub unsafe fn instantiate<M: Model>(
    instance_name: sys::fmi2String,
    fmu_type: sys::fmi2Type,
    guid: sys::fmi2String,
    _resource_location: sys::fmi2String,
    functions: *const sys::fmi2CallbackFunctions,
    _visible: sys::fmi2Boolean,
    logging_on: sys::fmi2Boolean,
) -> sys::fmi2Component {
    let r = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-null host struct.
        let cb = unsafe { &*functions };
        let name = unsafe { cstr(instance_name) };
        let logger = Logger {
            callback: cb.logger,
            env: cb.componentEnvironment,
            instance_name: CString::new(name.clone().unwrap_or_else(|| "?".into()).replace('\0', " ")).unwrap_or_default(),
            logging_on: logging_on != 0,
            enabled: [logging_on != 0; 5],
        };
        let Some(name) = name.filter(|n| !n.is_empty()) else {
            logger.log(Status::Error, Category::Error, "fmi2Instantiate: instanceName must be a non-empty string");
            return std::ptr::null_mut();
        };
        let Some(guid) = (unsafe { cstr(guid) }) else {
            logger.log(Status::Error, Category::Error, "fmi2Instantiate: fmuGUID is NULL");
            return std::ptr::null_mut();
        };
        match Instance::<M>::new(logger, fmu_type, &guid) {
            Ok(inst) => {
                inst.logger.log(Status::Ok, Category::Events, &format!("fmi2Instantiate: {} instance \"{name}\" created", M::info().model_identifier));
                Box::into_raw(Box::new(inst)) as sys::fmi2Component
            }
            Err((logger, msg)) => {
                logger.log(Status::Error, Category::Error, &msg);
                std::ptr::null_mut()
            }
        }
    }));
    r.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `c` is NULL or from [`instantiate`]; it is invalid afterwards.
pub unsafe fn free_instance<M: Model>(c: sys::fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: created by Box::into_raw in instantiate.
        let inst = unsafe { &*(c as *mut Instance<M>) };
        if inst.is_valid() {
            drop(unsafe { Box::from_raw(c as *mut Instance<M>) });
        }
    }));
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn set_debug_logging<M: Model>(c: sys::fmi2Component, on: sys::fmi2Boolean, n: usize, cats: *const sys::fmi2String) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2SetDebugLogging", |i| {
            let Some(cats) = slice(cats, n) else { return i.error("fmi2SetDebugLogging: categories is NULL but nCategories > 0") };
            let mut names = Vec::with_capacity(n);
            for &p in cats {
                match cstr(p) {
                    Some(s) => names.push(s),
                    None => return i.error("fmi2SetDebugLogging: a category is NULL"),
                }
            }
            i.set_debug_logging(on != 0, &names)
        })
    }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn setup_experiment<M: Model>(
    c: sys::fmi2Component,
    tol_defined: sys::fmi2Boolean,
    tol: f64,
    start: f64,
    stop_defined: sys::fmi2Boolean,
    stop: f64,
) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2SetupExperiment", |i| {
            i.setup_experiment((tol_defined != 0).then_some(tol), start, (stop_defined != 0).then_some(stop))
        })
    }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn enter_initialization_mode<M: Model>(c: sys::fmi2Component) -> sys::fmi2Status {
    unsafe { with::<M>(c, "fmi2EnterInitializationMode", |i| i.enter_initialization_mode()) }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn exit_initialization_mode<M: Model>(c: sys::fmi2Component) -> sys::fmi2Status {
    unsafe { with::<M>(c, "fmi2ExitInitializationMode", |i| i.exit_initialization_mode()) }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn terminate<M: Model>(c: sys::fmi2Component) -> sys::fmi2Status {
    unsafe { with::<M>(c, "fmi2Terminate", |i| i.terminate()) }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn reset<M: Model>(c: sys::fmi2Component) -> sys::fmi2Status {
    unsafe { with::<M>(c, "fmi2Reset", |i| i.reset()) }
}

macro_rules! getter {
    ($fname:ident, $cname:literal, $cty:ty, $vt:expr, $read:expr) => {
        /// # Safety
        /// FMI 2.0 pointer rules.
        pub unsafe fn $fname<M: Model>(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, value: *mut $cty) -> sys::fmi2Status {
            unsafe {
                with::<M>(c, $cname, |i| {
                    let (Some(vrs), Some(out)) = (slice(vr, n), slice_mut(value, n)) else {
                        return i.error(concat!($cname, ": vr or value is NULL but nvr > 0"));
                    };
                    i.get($cname, $vt, vrs, out, $read)
                })
            }
        }
    };
}

getter!(get_real, "fmi2GetReal", f64, VarType::Real, |v| match v {
    Value::Real(x) => *x,
    _ => f64::NAN,
});
getter!(get_integer, "fmi2GetInteger", i32, VarType::Integer, |v| match v {
    Value::Integer(x) => *x,
    _ => 0,
});
getter!(get_boolean, "fmi2GetBoolean", sys::fmi2Boolean, VarType::Boolean, |v| match v {
    Value::Boolean(b) => *b as sys::fmi2Boolean,
    _ => 0,
});

/// String variables: none of this project's models has one, so every reference is rejected
/// by the table check; the function still follows the rules.
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_string<M: Model>(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, value: *mut sys::fmi2String) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetString", |i| {
            let (Some(vrs), Some(out)) = (slice(vr, n), slice_mut(value, n)) else {
                return i.error("fmi2GetString: vr or value is NULL but nvr > 0");
            };
            // Strings would need storage that outlives the call; the table has none, so any
            // vr fails the type check inside `get` before anything is written.
            let mut tmp = vec![(); n];
            let s = i.get("fmi2GetString", VarType::String, vrs, &mut tmp, |_| ());
            if s == Status::Ok {
                for o in out.iter_mut() {
                    *o = c"".as_ptr();
                }
            }
            s
        })
    }
}

macro_rules! setter {
    ($fname:ident, $cname:literal, $cty:ty, $vt:expr, $wrap:expr) => {
        /// # Safety
        /// FMI 2.0 pointer rules.
        pub unsafe fn $fname<M: Model>(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, value: *const $cty) -> sys::fmi2Status {
            unsafe {
                with::<M>(c, $cname, |i| {
                    let (Some(vrs), Some(vals)) = (slice(vr, n), slice(value, n)) else {
                        return i.error(concat!($cname, ": vr or value is NULL but nvr > 0"));
                    };
                    let wrap: fn(&$cty) -> Value = $wrap;
                    i.set($cname, $vt, vrs, vals.iter().map(wrap).collect())
                })
            }
        }
    };
}

setter!(set_real, "fmi2SetReal", f64, VarType::Real, |x| Value::Real(*x));
setter!(set_integer, "fmi2SetInteger", i32, VarType::Integer, |x| Value::Integer(*x));
setter!(set_boolean, "fmi2SetBoolean", sys::fmi2Boolean, VarType::Boolean, |x| Value::Boolean(*x != 0));

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn set_string<M: Model>(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, value: *const sys::fmi2String) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2SetString", |i| {
            let (Some(vrs), Some(vals)) = (slice(vr, n), slice(value, n)) else {
                return i.error("fmi2SetString: vr or value is NULL but nvr > 0");
            };
            let mut out = Vec::with_capacity(n);
            for &p in vals {
                match cstr(p) {
                    Some(s) => out.push(Value::String(s)),
                    None => return i.error("fmi2SetString: a value is NULL"),
                }
            }
            i.set("fmi2SetString", VarType::String, vrs, out)
        })
    }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_fmu_state<M: Model>(c: sys::fmi2Component, state: *mut sys::fmi2FMUstate) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetFMUstate", |i| {
            if state.is_null() {
                return i.error("fmi2GetFMUstate: FMUstate is NULL");
            }
            match i.get_state(*state as *mut Snapshot<M>) {
                Ok(p) => {
                    *state = p as sys::fmi2FMUstate;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn set_fmu_state<M: Model>(c: sys::fmi2Component, state: sys::fmi2FMUstate) -> sys::fmi2Status {
    unsafe { with::<M>(c, "fmi2SetFMUstate", |i| i.set_state(state as *mut Snapshot<M>)) }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn free_fmu_state<M: Model>(c: sys::fmi2Component, state: *mut sys::fmi2FMUstate) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2FreeFMUstate", |i| {
            if state.is_null() {
                return i.error("fmi2FreeFMUstate: FMUstate is NULL");
            }
            let s = i.free_state(*state as *mut Snapshot<M>);
            if s == Status::Ok {
                *state = std::ptr::null_mut();
            }
            s
        })
    }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn serialized_fmu_state_size<M: Model>(c: sys::fmi2Component, state: sys::fmi2FMUstate, size: *mut usize) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2SerializedFMUstateSize", |i| {
            if size.is_null() {
                return i.error("fmi2SerializedFMUstateSize: size is NULL");
            }
            match i.serialized_size(state as *mut Snapshot<M>) {
                Ok(n) => {
                    *size = n;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn serialize_fmu_state<M: Model>(c: sys::fmi2Component, state: sys::fmi2FMUstate, buf: *mut sys::fmi2Byte, size: usize) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2SerializeFMUstate", |i| {
            let Some(out) = slice_mut(buf as *mut u8, size) else { return i.error("fmi2SerializeFMUstate: serializedState is NULL") };
            i.serialize(state as *mut Snapshot<M>, out)
        })
    }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn deserialize_fmu_state<M: Model>(c: sys::fmi2Component, buf: *const sys::fmi2Byte, size: usize, state: *mut sys::fmi2FMUstate) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2DeSerializeFMUstate", |i| {
            if state.is_null() {
                return i.error("fmi2DeSerializeFMUstate: FMUstate is NULL");
            }
            let Some(bytes) = slice(buf as *const u8, size) else { return i.error("fmi2DeSerializeFMUstate: serializedState is NULL") };
            match i.deserialize(bytes) {
                Ok(p) => {
                    *state = p as sys::fmi2FMUstate;
                    Status::Ok
                }
                Err(s) => s,
            }
        })
    }
}

/// Functions this project's FMUs do not provide (their capability flags say so): they
/// return `fmi2Error` with a log line naming the function and the flag.
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn unsupported<M: Model>(c: sys::fmi2Component, func: &'static str, why: &'static str) -> sys::fmi2Status {
    unsafe { with::<M>(c, func, |i| i.error(format!("{func}: not supported by {} ({why})", M::info().model_identifier))) }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn do_step<M: Model>(c: sys::fmi2Component, t: f64, h: f64, _no_prior: sys::fmi2Boolean) -> sys::fmi2Status {
    unsafe { with::<M>(c, "fmi2DoStep", |i| i.do_step(t, h)) }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_real_status<M: Model>(c: sys::fmi2Component, kind: sys::fmi2StatusKind, value: *mut f64) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetRealStatus", |i| {
            if let Err(s) = i.require("fmi2GetRealStatus", &[Phase::StepComplete, Phase::Terminated, Phase::Error]) {
                return s;
            }
            if value.is_null() {
                return i.error("fmi2GetRealStatus: value is NULL");
            }
            if kind == sys::fmi2StatusKind_fmi2LastSuccessfulTime {
                *value = i.time();
                Status::Ok
            } else {
                i.error(format!("fmi2GetRealStatus: status kind {kind} is not a Real status (only fmi2LastSuccessfulTime is)"))
            }
        })
    }
}

/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_boolean_status<M: Model>(c: sys::fmi2Component, kind: sys::fmi2StatusKind, value: *mut sys::fmi2Boolean) -> sys::fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetBooleanStatus", |i| {
            if let Err(s) = i.require("fmi2GetBooleanStatus", &[Phase::StepComplete, Phase::Terminated, Phase::Error]) {
                return s;
            }
            if value.is_null() {
                return i.error("fmi2GetBooleanStatus: value is NULL");
            }
            if kind == sys::fmi2StatusKind_fmi2Terminated {
                *value = 0;
                Status::Ok
            } else {
                i.error(format!("fmi2GetBooleanStatus: status kind {kind} is not a Boolean status (only fmi2Terminated is)"))
            }
        })
    }
}

/// The model description as generated from the table (for the packager).
pub fn model_description<M: Model>() -> Result<String, String> {
    modeldesc::model_description(M::info(), M::variables())
}

/// The HTML documentation (for the packager).
pub fn documentation<M: Model>() -> Result<String, String> {
    modeldesc::documentation_html(M::info(), M::variables())
}

/// Defines all FMI 2.0 common and Co-Simulation functions of one FMU for model type `$m`,
/// Each symbol is checked against the standard's function type at compile time.
#[macro_export]
macro_rules! export_fmi2 {
    ($m:ty) => {
        mod __fmi2_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc)]
            use super::*;
            use $crate::fmi2::abi;
            use $crate::__fmi_sys::fmi2 as sys;
            use std::ffi::c_char;
            type M = $m;

            macro_rules! check { ($f:ident, $t:ident) => { const _: sys::$t = Some($f); }; }

            #[no_mangle] pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char { abi::get_types_platform() }
            check!(fmi2GetTypesPlatform, fmi2GetTypesPlatformTYPE);
            #[no_mangle] pub extern "C" fn fmi2GetVersion() -> *const c_char { abi::get_version() }
            check!(fmi2GetVersion, fmi2GetVersionTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SetDebugLogging(c: sys::fmi2Component, on: sys::fmi2Boolean, n: usize, cats: *const sys::fmi2String) -> sys::fmi2Status { unsafe { abi::set_debug_logging::<M>(c, on, n, cats) } }
            check!(fmi2SetDebugLogging, fmi2SetDebugLoggingTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2Instantiate(name: sys::fmi2String, ty: sys::fmi2Type, guid: sys::fmi2String, res: sys::fmi2String, f: *const sys::fmi2CallbackFunctions, vis: sys::fmi2Boolean, log: sys::fmi2Boolean) -> sys::fmi2Component { unsafe { abi::instantiate::<M>(name, ty, guid, res, f, vis, log) } }
            check!(fmi2Instantiate, fmi2InstantiateTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2FreeInstance(c: sys::fmi2Component) { unsafe { abi::free_instance::<M>(c) } }
            check!(fmi2FreeInstance, fmi2FreeInstanceTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SetupExperiment(c: sys::fmi2Component, td: sys::fmi2Boolean, tol: sys::fmi2Real, t0: sys::fmi2Real, sd: sys::fmi2Boolean, t1: sys::fmi2Real) -> sys::fmi2Status { unsafe { abi::setup_experiment::<M>(c, td, tol, t0, sd, t1) } }
            check!(fmi2SetupExperiment, fmi2SetupExperimentTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2EnterInitializationMode(c: sys::fmi2Component) -> sys::fmi2Status { unsafe { abi::enter_initialization_mode::<M>(c) } }
            check!(fmi2EnterInitializationMode, fmi2EnterInitializationModeTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2ExitInitializationMode(c: sys::fmi2Component) -> sys::fmi2Status { unsafe { abi::exit_initialization_mode::<M>(c) } }
            check!(fmi2ExitInitializationMode, fmi2ExitInitializationModeTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2Terminate(c: sys::fmi2Component) -> sys::fmi2Status { unsafe { abi::terminate::<M>(c) } }
            check!(fmi2Terminate, fmi2TerminateTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2Reset(c: sys::fmi2Component) -> sys::fmi2Status { unsafe { abi::reset::<M>(c) } }
            check!(fmi2Reset, fmi2ResetTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetReal(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, v: *mut sys::fmi2Real) -> sys::fmi2Status { unsafe { abi::get_real::<M>(c, vr, n, v) } }
            check!(fmi2GetReal, fmi2GetRealTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetInteger(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, v: *mut sys::fmi2Integer) -> sys::fmi2Status { unsafe { abi::get_integer::<M>(c, vr, n, v) } }
            check!(fmi2GetInteger, fmi2GetIntegerTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetBoolean(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, v: *mut sys::fmi2Boolean) -> sys::fmi2Status { unsafe { abi::get_boolean::<M>(c, vr, n, v) } }
            check!(fmi2GetBoolean, fmi2GetBooleanTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetString(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, v: *mut sys::fmi2String) -> sys::fmi2Status { unsafe { abi::get_string::<M>(c, vr, n, v) } }
            check!(fmi2GetString, fmi2GetStringTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SetReal(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, v: *const sys::fmi2Real) -> sys::fmi2Status { unsafe { abi::set_real::<M>(c, vr, n, v) } }
            check!(fmi2SetReal, fmi2SetRealTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SetInteger(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, v: *const sys::fmi2Integer) -> sys::fmi2Status { unsafe { abi::set_integer::<M>(c, vr, n, v) } }
            check!(fmi2SetInteger, fmi2SetIntegerTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SetBoolean(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, v: *const sys::fmi2Boolean) -> sys::fmi2Status { unsafe { abi::set_boolean::<M>(c, vr, n, v) } }
            check!(fmi2SetBoolean, fmi2SetBooleanTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SetString(c: sys::fmi2Component, vr: *const sys::fmi2ValueReference, n: usize, v: *const sys::fmi2String) -> sys::fmi2Status { unsafe { abi::set_string::<M>(c, vr, n, v) } }
            check!(fmi2SetString, fmi2SetStringTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetFMUstate(c: sys::fmi2Component, s: *mut sys::fmi2FMUstate) -> sys::fmi2Status { unsafe { abi::get_fmu_state::<M>(c, s) } }
            check!(fmi2GetFMUstate, fmi2GetFMUstateTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SetFMUstate(c: sys::fmi2Component, s: sys::fmi2FMUstate) -> sys::fmi2Status { unsafe { abi::set_fmu_state::<M>(c, s) } }
            check!(fmi2SetFMUstate, fmi2SetFMUstateTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2FreeFMUstate(c: sys::fmi2Component, s: *mut sys::fmi2FMUstate) -> sys::fmi2Status { unsafe { abi::free_fmu_state::<M>(c, s) } }
            check!(fmi2FreeFMUstate, fmi2FreeFMUstateTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: sys::fmi2Component, s: sys::fmi2FMUstate, n: *mut usize) -> sys::fmi2Status { unsafe { abi::serialized_fmu_state_size::<M>(c, s, n) } }
            check!(fmi2SerializedFMUstateSize, fmi2SerializedFMUstateSizeTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SerializeFMUstate(c: sys::fmi2Component, s: sys::fmi2FMUstate, b: *mut sys::fmi2Byte, n: usize) -> sys::fmi2Status { unsafe { abi::serialize_fmu_state::<M>(c, s, b, n) } }
            check!(fmi2SerializeFMUstate, fmi2SerializeFMUstateTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: sys::fmi2Component, b: *const sys::fmi2Byte, n: usize, s: *mut sys::fmi2FMUstate) -> sys::fmi2Status { unsafe { abi::deserialize_fmu_state::<M>(c, b, n, s) } }
            check!(fmi2DeSerializeFMUstate, fmi2DeSerializeFMUstateTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetDirectionalDerivative(c: sys::fmi2Component, _u: *const sys::fmi2ValueReference, _nu: usize, _z: *const sys::fmi2ValueReference, _nz: usize, _dv: *const sys::fmi2Real, _dz: *mut sys::fmi2Real) -> sys::fmi2Status { unsafe { abi::unsupported::<M>(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=false") } }
            check!(fmi2GetDirectionalDerivative, fmi2GetDirectionalDerivativeTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2SetRealInputDerivatives(c: sys::fmi2Component, _vr: *const sys::fmi2ValueReference, _n: usize, _o: *const sys::fmi2Integer, _v: *const sys::fmi2Real) -> sys::fmi2Status { unsafe { abi::unsupported::<M>(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs=false") } }
            check!(fmi2SetRealInputDerivatives, fmi2SetRealInputDerivativesTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(c: sys::fmi2Component, _vr: *const sys::fmi2ValueReference, _n: usize, _o: *const sys::fmi2Integer, _v: *mut sys::fmi2Real) -> sys::fmi2Status { unsafe { abi::unsupported::<M>(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=0") } }
            check!(fmi2GetRealOutputDerivatives, fmi2GetRealOutputDerivativesTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2DoStep(c: sys::fmi2Component, t: sys::fmi2Real, h: sys::fmi2Real, np: sys::fmi2Boolean) -> sys::fmi2Status { unsafe { abi::do_step::<M>(c, t, h, np) } }
            check!(fmi2DoStep, fmi2DoStepTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2CancelStep(c: sys::fmi2Component) -> sys::fmi2Status { unsafe { abi::unsupported::<M>(c, "fmi2CancelStep", "canRunAsynchronuously=false: doStep never returns fmi2Pending") } }
            check!(fmi2CancelStep, fmi2CancelStepTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetStatus(c: sys::fmi2Component, _k: sys::fmi2StatusKind, _v: *mut sys::fmi2Status) -> sys::fmi2Status { unsafe { abi::unsupported::<M>(c, "fmi2GetStatus", "doStep never returns fmi2Pending") } }
            check!(fmi2GetStatus, fmi2GetStatusTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetRealStatus(c: sys::fmi2Component, k: sys::fmi2StatusKind, v: *mut sys::fmi2Real) -> sys::fmi2Status { unsafe { abi::get_real_status::<M>(c, k, v) } }
            check!(fmi2GetRealStatus, fmi2GetRealStatusTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetIntegerStatus(c: sys::fmi2Component, _k: sys::fmi2StatusKind, _v: *mut sys::fmi2Integer) -> sys::fmi2Status { unsafe { abi::unsupported::<M>(c, "fmi2GetIntegerStatus", "no Integer status kinds exist") } }
            check!(fmi2GetIntegerStatus, fmi2GetIntegerStatusTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetBooleanStatus(c: sys::fmi2Component, k: sys::fmi2StatusKind, v: *mut sys::fmi2Boolean) -> sys::fmi2Status { unsafe { abi::get_boolean_status::<M>(c, k, v) } }
            check!(fmi2GetBooleanStatus, fmi2GetBooleanStatusTYPE);
            #[no_mangle] pub unsafe extern "C" fn fmi2GetStringStatus(c: sys::fmi2Component, _k: sys::fmi2StatusKind, _v: *mut sys::fmi2String) -> sys::fmi2Status { unsafe { abi::unsupported::<M>(c, "fmi2GetStringStatus", "doStep never returns fmi2Pending") } }
            check!(fmi2GetStringStatus, fmi2GetStringStatusTYPE);

        }
    };
}
