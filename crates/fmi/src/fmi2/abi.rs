//! The FMI 2.0 C ABI, generic over the model. Each FMU crate instantiates it once with
//! [`export_fmi2!`](crate::export_fmi2), which defines the `#[no_mangle]` symbols and checks at
//! compile time that each has exactly the signature of the standard's header (through the
//! `fmi2*TYPE` aliases that `fmi-sys` generates from `fmi2FunctionTypes.h`).
//!
//! Every function: refuses a handle that is NULL, misaligned or not an instance of this model
//! (its magic number, read before anything else), refuses NULL arrays, catches panics (a panic
//! becomes `fmi2Fatal` with a log line, the instance is then only good for
//! `fmi2FreeInstance`), and never unwinds into the host.
//!
//! What stays the host's responsibility (as in every FMU): a handle of an instance that was
//! freed, whose memory the allocator has since reused, cannot be told from a live one; passing
//! one is undefined behaviour, as FMI 2.0 §2.1.4 says.

use super::instance::{Instance, Logger, Phase, StateHandle};
use super::vars::{Value, VarType};
use super::{modeldesc, Category, Model, Status};
use fmi_sys::fmi2 as sys;
use std::cell::{Cell, RefCell};
use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe, PanicHookInfo};
use std::sync::{Once, OnceLock};

const TYPES_PLATFORM: &CStr = c"default";
const VERSION: &CStr = c"2.0";

/// `fmi2GetTypesPlatform`
pub fn get_types_platform() -> *const c_char {
    TYPES_PLATFORM.as_ptr()
}

/// `fmi2GetVersion`
pub fn get_version() -> *const c_char {
    VERSION.as_ptr()
}

fn status(s: Status) -> sys::fmi2Status {
    s as sys::fmi2Status
}

// ---- panics ------------------------------------------------------------------------------

thread_local! {
    /// How deep this thread is inside calls of an FMU function (a host may nest none, but a
    /// logger callback could call back in).
    static IN_CALL: Cell<u32> = const { Cell::new(0) };
    /// The message and location of a panic caught by the hook during an FMU call.
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

static HOOK: Once = Once::new();

/// A panic hook, as `std::panic::take_hook` returns it.
type PanicHook = Box<dyn Fn(&PanicHookInfo<'_>) + Sync + Send + 'static>;

/// The hook that was installed before ours (within an FMU binary: the runtime's default one).
static PREVIOUS: OnceLock<PanicHook> = OnceLock::new();

/// Installs, once per process (per copy of the Rust runtime: each FMU binary has its own), a
/// panic hook that stays silent for panics inside FMU calls (their message goes to the FMU's
/// logger instead of the host's stderr) and hands every other panic to the hook that was there
/// before, so a Rust program that links this crate keeps its own panic reporting. The hook is a
/// plain function (no captured data, so installing it allocates nothing that a host unloading
/// the FMU's library could see leak).
fn install_panic_hook() {
    HOOK.call_once(|| {
        let _ = PREVIOUS.set(std::panic::take_hook());
        std::panic::set_hook(Box::new(quiet_hook));
    });
}

fn quiet_hook(info: &PanicHookInfo<'_>) {
    if cfg!(webtension_fmu_binary) || IN_CALL.with(|c| c.get()) > 0 {
        let what = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("{what}{at}")));
    } else if let Some(previous) = PREVIOUS.get() {
        previous(info);
    }
}

/// Runs `f` with panics caught and silenced; `Err` carries the panic's message.
///
/// In an FMU binary (built by `fmus/exports/cross-build`, which sets
/// `--cfg webtension_fmu_binary`) the binary's copy of the Rust runtime runs nothing but FMU
/// calls, so its hook silences every panic and no call needs to mark itself (a thread-local
/// costs a function call per access in a shared library). Anywhere else (tests, a Rust program
/// that links this crate) a call marks itself in `IN_CALL`, so that the hook silences only the
/// panics inside FMU calls.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    install_panic_hook();
    let r = if cfg!(webtension_fmu_binary) {
        catch_unwind(AssertUnwindSafe(f))
    } else {
        // one look-up of the thread-local for both changes
        IN_CALL.with(|c| {
            c.set(c.get() + 1);
            let r = catch_unwind(AssertUnwindSafe(f));
            c.set(c.get().saturating_sub(1));
            r
        })
    };
    r.map_err(|_| LAST_PANIC.with(|p| p.borrow_mut().take()).unwrap_or_else(|| "unknown panic".into()))
}

// ---- handles -----------------------------------------------------------------------------

/// The instance behind the host's handle `c`, if it is one of `M`: not NULL, aligned, and
/// with `M`'s magic number in its first word.
///
/// # Safety
/// `c` must be NULL or point to at least 8 readable bytes (FMI 2.0: a value returned by this
/// FMU's `fmi2Instantiate` and not yet freed); nothing else is read unless the magic matches.
unsafe fn instance<'a, M: Model>(c: sys::fmi2Component) -> Option<&'a mut Instance<M>> {
    let p = c as *mut Instance<M>;
    if p.is_null() || !p.is_aligned() {
        return None;
    }
    // SAFETY: `Instance` is `#[repr(C)]` with the `u64` magic first; per this function's
    // contract the first 8 bytes behind `c` are readable.
    let magic = unsafe { std::ptr::read(p as *const u64) };
    if magic != M::MAGIC {
        return None;
    }
    // SAFETY: the magic says this is a live `Instance<M>` created by `instantiate`; the host
    // does not call into one instance from two threads at once (FMI 2.0 §2.1.4).
    Some(unsafe { &mut *p })
}

/// Runs `f` on the instance behind `c`, catching panics.
///
/// # Safety
/// As for [`instance`].
unsafe fn with<M: Model>(
    c: sys::fmi2Component,
    func: &str,
    f: impl FnOnce(&mut Instance<M>) -> Status,
) -> sys::fmi2Status {
    // SAFETY: per this function's contract.
    let Some(inst) = (unsafe { instance::<M>(c) }) else {
        return status(Status::Error);
    };
    if inst.phase() == Phase::Fatal {
        inst.logger().log(
            Status::Fatal,
            Category::Fatal,
            &format!("{func}: the instance is in state Fatal; only fmi2FreeInstance is allowed"),
        );
        return status(Status::Error);
    }
    inst.trace(|| func.to_string());
    match guarded(|| f(&mut *inst)) {
        Ok(s) => status(s),
        Err(what) => {
            inst.set_fatal();
            inst.logger().log(
                Status::Fatal,
                Category::Fatal,
                &format!("{func}: internal error (panic: {what}); the instance is unusable"),
            );
            status(Status::Fatal)
        }
    }
}

/// Borrows a C array as a slice; NULL is accepted only for `n == 0`.
///
/// # Safety
/// A non-NULL `p` points to `n` valid elements (FMI 2.0 §2.1.7).
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() || !p.is_aligned() {
        None
    } else {
        // SAFETY: per this function's contract.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// Borrows a C array as a mutable slice; NULL is accepted only for `n == 0`.
///
/// # Safety
/// A non-NULL `p` points to `n` writable elements not aliased during the call.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() || !p.is_aligned() {
        None
    } else {
        // SAFETY: per this function's contract.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

/// A host string, or None for NULL.
///
/// # Safety
/// A non-NULL `p` is a NUL-terminated string.
unsafe fn cstr(p: sys::fmi2String) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: per this function's contract.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

// ---- the functions -----------------------------------------------------------------------

/// `fmi2Instantiate`
///
/// # Safety
/// Host-provided pointers must follow FMI 2.0 (NULL or valid).
pub unsafe fn instantiate<M: Model>(
    instance_name: sys::fmi2String,
    fmu_type: sys::fmi2Type,
    guid: sys::fmi2String,
    _resource_location: sys::fmi2String,
    functions: *const sys::fmi2CallbackFunctions,
    _visible: sys::fmi2Boolean,
    logging_on: sys::fmi2Boolean,
) -> sys::fmi2Component {
    let r = guarded(|| {
        if functions.is_null() || !functions.is_aligned() {
            return std::ptr::null_mut();
        }
        // SAFETY: a non-NULL, aligned fmi2CallbackFunctions of the host.
        let cb = unsafe { &*functions };
        // SAFETY: the host passes NULL or a NUL-terminated string.
        let name = unsafe { cstr(instance_name) };
        let logger = Logger::new(cb.logger, cb.componentEnvironment, name.as_deref().unwrap_or("?"), logging_on != 0);
        let Some(name) = name.filter(|n| !n.is_empty()) else {
            logger.log(Status::Error, Category::Error, "fmi2Instantiate: instanceName must be a non-empty string");
            return std::ptr::null_mut();
        };
        // SAFETY: as above.
        let Some(guid) = (unsafe { cstr(guid) }) else {
            logger.log(Status::Error, Category::Error, "fmi2Instantiate: fmuGUID is NULL");
            return std::ptr::null_mut();
        };
        match Instance::<M>::new(logger, fmu_type, &guid) {
            Ok(inst) => {
                inst.logger().log(
                    Status::Ok,
                    Category::Events,
                    &format!("fmi2Instantiate: {} instance \"{name}\" created", M::info().model_identifier),
                );
                Box::into_raw(Box::new(inst)) as sys::fmi2Component
            }
            Err((logger, msg)) => {
                logger.log(Status::Error, Category::Error, &msg);
                std::ptr::null_mut()
            }
        }
    });
    r.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`
///
/// # Safety
/// `c` is NULL or from [`instantiate`]; it is invalid afterwards.
pub unsafe fn free_instance<M: Model>(c: sys::fmi2Component) {
    let _ = guarded(|| {
        // SAFETY: per this function's contract.
        if let Some(inst) = unsafe { instance::<M>(c) } {
            inst.invalidate();
            // SAFETY: `c` was created by `Box::into_raw` in `instantiate` and its magic was
            // intact, so it has not been freed; the magic is now 0, so a second free of the
            // same (not yet reused) memory is refused above.
            drop(unsafe { Box::from_raw(c as *mut Instance<M>) });
        }
    });
}

/// `fmi2SetDebugLogging`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn set_debug_logging<M: Model>(
    c: sys::fmi2Component,
    on: sys::fmi2Boolean,
    n: usize,
    cats: *const sys::fmi2String,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: the host passes `n` category strings (FMI 2.0 §2.1.5).
        let Some(cats) = (unsafe { slice(cats, n) }) else {
            return i.error("fmi2SetDebugLogging: categories is NULL but nCategories > 0");
        };
        let mut names = Vec::with_capacity(n);
        for &p in cats {
            // SAFETY: each category is NULL or a NUL-terminated string.
            match unsafe { cstr(p) } {
                Some(s) => names.push(s),
                None => return i.error("fmi2SetDebugLogging: a category is NULL"),
            }
        }
        i.set_debug_logging(on != 0, &names)
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2SetDebugLogging", body) }
}

/// `fmi2SetupExperiment`
///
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
    let tol = (tol_defined != 0).then_some(tol);
    let stop = (stop_defined != 0).then_some(stop);
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2SetupExperiment", |i| i.setup_experiment(tol, start, stop)) }
}

/// `fmi2EnterInitializationMode`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn enter_initialization_mode<M: Model>(c: sys::fmi2Component) -> sys::fmi2Status {
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2EnterInitializationMode", |i| i.enter_initialization_mode()) }
}

/// `fmi2ExitInitializationMode`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn exit_initialization_mode<M: Model>(c: sys::fmi2Component) -> sys::fmi2Status {
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2ExitInitializationMode", |i| i.exit_initialization_mode()) }
}

/// `fmi2Terminate`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn terminate<M: Model>(c: sys::fmi2Component) -> sys::fmi2Status {
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2Terminate", |i| i.terminate()) }
}

/// `fmi2Reset`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn reset<M: Model>(c: sys::fmi2Component) -> sys::fmi2Status {
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2Reset", |i| i.reset()) }
}

/// The common body of `fmi2GetReal/Integer/Boolean`.
///
/// # Safety
/// FMI 2.0 pointer rules: `vr` and `value` hold `n` elements.
unsafe fn get_values<M: Model, T: Copy>(
    c: sys::fmi2Component,
    func: &'static str,
    ty: VarType,
    vr: *const sys::fmi2ValueReference,
    n: usize,
    value: *mut T,
    read: fn(f64) -> T,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: the host passes `n` value references and room for `n` values.
        let (Some(vrs), Some(out)) = (unsafe { slice(vr, n) }, unsafe { slice_mut(value, n) }) else {
            return i.error(format!("{func}: vr or value is NULL but nvr > 0"));
        };
        // every vr is checked against the table before anything is written, so `read` only
        // sees slots of type `ty`
        i.get(func, ty, vrs, out, read)
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, func, body) }
}

/// `fmi2GetReal`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_real<M: Model>(c: sys::fmi2Component, vr: *const u32, n: usize, value: *mut f64) -> sys::fmi2Status {
    let read = |x: f64| x;
    // SAFETY: FMI 2.0 pointer rules, passed on.
    unsafe { get_values::<M, f64>(c, "fmi2GetReal", VarType::Real, vr, n, value, read) }
}

/// `fmi2GetInteger`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_integer<M: Model>(
    c: sys::fmi2Component,
    vr: *const u32,
    n: usize,
    value: *mut i32,
) -> sys::fmi2Status {
    // an Integer slot holds an integral i32 (checked when it is set or restored)
    let read = |x: f64| x as i32;
    // SAFETY: FMI 2.0 pointer rules, passed on.
    unsafe { get_values::<M, i32>(c, "fmi2GetInteger", VarType::Integer, vr, n, value, read) }
}

/// `fmi2GetBoolean`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_boolean<M: Model>(
    c: sys::fmi2Component,
    vr: *const u32,
    n: usize,
    value: *mut sys::fmi2Boolean,
) -> sys::fmi2Status {
    let read = |x: f64| sys::fmi2Boolean::from(x != 0.0);
    // SAFETY: FMI 2.0 pointer rules, passed on.
    unsafe { get_values::<M, sys::fmi2Boolean>(c, "fmi2GetBoolean", VarType::Boolean, vr, n, value, read) }
}

/// `fmi2GetString`: none of this project's models has a String variable, so every value
/// reference is refused by the table check, before anything is written.
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_string<M: Model>(
    c: sys::fmi2Component,
    vr: *const u32,
    n: usize,
    value: *mut sys::fmi2String,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: the host passes `n` value references and room for `n` values.
        let (Some(vrs), Some(out)) = (unsafe { slice(vr, n) }, unsafe { slice_mut(value, n) }) else {
            return i.error("fmi2GetString: vr or value is NULL but nvr > 0");
        };
        let mut tmp = vec![(); n];
        let s = i.get("fmi2GetString", VarType::String, vrs, &mut tmp, |_| ());
        if s == Status::Ok {
            for o in out.iter_mut() {
                *o = c"".as_ptr();
            }
        }
        s
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2GetString", body) }
}

/// The common body of `fmi2SetReal/Integer/Boolean`.
///
/// # Safety
/// FMI 2.0 pointer rules: `vr` and `value` hold `n` elements.
unsafe fn set_values<M: Model, T>(
    c: sys::fmi2Component,
    func: &'static str,
    ty: VarType,
    vr: *const sys::fmi2ValueReference,
    n: usize,
    value: *const T,
    wrap: fn(&T) -> Value,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: the host passes `n` value references and `n` values.
        let (Some(vrs), Some(vals)) = (unsafe { slice(vr, n) }, unsafe { slice(value, n) }) else {
            return i.error(format!("{func}: vr or value is NULL but nvr > 0"));
        };
        i.set(func, ty, vrs, vals, wrap)
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, func, body) }
}

/// `fmi2SetReal`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn set_real<M: Model>(
    c: sys::fmi2Component,
    vr: *const u32,
    n: usize,
    value: *const f64,
) -> sys::fmi2Status {
    // SAFETY: FMI 2.0 pointer rules, passed on.
    unsafe { set_values::<M, f64>(c, "fmi2SetReal", VarType::Real, vr, n, value, |x| Value::Real(*x)) }
}

/// `fmi2SetInteger`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn set_integer<M: Model>(
    c: sys::fmi2Component,
    vr: *const u32,
    n: usize,
    value: *const i32,
) -> sys::fmi2Status {
    // SAFETY: FMI 2.0 pointer rules, passed on.
    unsafe { set_values::<M, i32>(c, "fmi2SetInteger", VarType::Integer, vr, n, value, |x| Value::Integer(*x)) }
}

/// `fmi2SetBoolean`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn set_boolean<M: Model>(
    c: sys::fmi2Component,
    vr: *const u32,
    n: usize,
    value: *const sys::fmi2Boolean,
) -> sys::fmi2Status {
    let wrap = |x: &sys::fmi2Boolean| Value::Boolean(*x != 0);
    // SAFETY: FMI 2.0 pointer rules, passed on.
    unsafe { set_values::<M, sys::fmi2Boolean>(c, "fmi2SetBoolean", VarType::Boolean, vr, n, value, wrap) }
}

/// `fmi2SetString`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn set_string<M: Model>(
    c: sys::fmi2Component,
    vr: *const u32,
    n: usize,
    value: *const sys::fmi2String,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: the host passes `n` value references and `n` strings.
        let (Some(vrs), Some(vals)) = (unsafe { slice(vr, n) }, unsafe { slice(value, n) }) else {
            return i.error("fmi2SetString: vr or value is NULL but nvr > 0");
        };
        let mut out = Vec::with_capacity(n);
        for &p in vals {
            // SAFETY: each value is NULL or a NUL-terminated string.
            match unsafe { cstr(p) } {
                Some(s) => out.push(Value::String(s)),
                None => return i.error("fmi2SetString: a value is NULL"),
            }
        }
        i.set("fmi2SetString", VarType::String, vrs, &out, Value::clone)
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2SetString", body) }
}

/// `fmi2GetFMUstate`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_fmu_state<M: Model>(c: sys::fmi2Component, state: *mut sys::fmi2FMUstate) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        if state.is_null() || !state.is_aligned() {
            return i.error("fmi2GetFMUstate: FMUstate is NULL");
        }
        // SAFETY: a non-NULL, aligned pointer to the host's FMUstate variable.
        let current: StateHandle = unsafe { *state };
        match i.get_state(current) {
            Ok(p) => {
                // SAFETY: as above.
                unsafe { *state = p };
                Status::Ok
            }
            Err(s) => s,
        }
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2GetFMUstate", body) }
}

/// `fmi2SetFMUstate`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn set_fmu_state<M: Model>(c: sys::fmi2Component, state: sys::fmi2FMUstate) -> sys::fmi2Status {
    // SAFETY: FMI 2.0 handle rules (the state handle is only compared, never dereferenced).
    unsafe { with::<M>(c, "fmi2SetFMUstate", |i| i.set_state(state)) }
}

/// `fmi2FreeFMUstate`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn free_fmu_state<M: Model>(c: sys::fmi2Component, state: *mut sys::fmi2FMUstate) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        if state.is_null() || !state.is_aligned() {
            return i.error("fmi2FreeFMUstate: FMUstate is NULL");
        }
        // SAFETY: a non-NULL, aligned pointer to the host's FMUstate variable.
        let handle: StateHandle = unsafe { *state };
        let s = i.free_state(handle);
        if s == Status::Ok {
            // SAFETY: as above.
            unsafe { *state = std::ptr::null_mut() };
        }
        s
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2FreeFMUstate", body) }
}

/// `fmi2SerializedFMUstateSize`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: sys::fmi2Component,
    state: sys::fmi2FMUstate,
    size: *mut usize,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        if size.is_null() || !size.is_aligned() {
            return i.error("fmi2SerializedFMUstateSize: size is NULL");
        }
        match i.serialized_size(state) {
            Ok(n) => {
                // SAFETY: a non-NULL, aligned pointer to the host's size variable.
                unsafe { *size = n };
                Status::Ok
            }
            Err(s) => s,
        }
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2SerializedFMUstateSize", body) }
}

/// `fmi2SerializeFMUstate`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: sys::fmi2Component,
    state: sys::fmi2FMUstate,
    buf: *mut sys::fmi2Byte,
    size: usize,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        // SAFETY: the host passes a buffer of `size` bytes.
        let Some(out) = (unsafe { slice_mut(buf as *mut u8, size) }) else {
            return i.error("fmi2SerializeFMUstate: serializedState is NULL");
        };
        i.serialize(state, out)
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2SerializeFMUstate", body) }
}

/// `fmi2DeSerializeFMUstate`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: sys::fmi2Component,
    buf: *const sys::fmi2Byte,
    size: usize,
    state: *mut sys::fmi2FMUstate,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        if state.is_null() || !state.is_aligned() {
            return i.error("fmi2DeSerializeFMUstate: FMUstate is NULL");
        }
        // SAFETY: the host passes a buffer of `size` bytes.
        let Some(bytes) = (unsafe { slice(buf as *const u8, size) }) else {
            return i.error("fmi2DeSerializeFMUstate: serializedState is NULL");
        };
        match i.deserialize(bytes) {
            Ok(p) => {
                // SAFETY: a non-NULL, aligned pointer to the host's FMUstate variable.
                unsafe { *state = p };
                Status::Ok
            }
            Err(s) => s,
        }
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2DeSerializeFMUstate", body) }
}

/// Functions this project's FMUs do not provide (their capability flags say so): they return
/// `fmi2Error` with a log line naming the function and the flag.
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn unsupported<M: Model>(c: sys::fmi2Component, func: &'static str, why: &'static str) -> sys::fmi2Status {
    let body =
        |i: &mut Instance<M>| i.error(format!("{func}: not supported by {} ({why})", M::info().model_identifier));
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, func, body) }
}

/// `fmi2DoStep`
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn do_step<M: Model>(c: sys::fmi2Component, t: f64, h: f64, _no_prior: sys::fmi2Boolean) -> sys::fmi2Status {
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2DoStep", |i| i.do_step(t, h)) }
}

/// `fmi2GetRealStatus`: only `fmi2LastSuccessfulTime`.
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_real_status<M: Model>(
    c: sys::fmi2Component,
    kind: sys::fmi2StatusKind,
    value: *mut f64,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        let t = match i.status_time("fmi2GetRealStatus") {
            Ok(t) => t,
            Err(s) => return s,
        };
        if value.is_null() || !value.is_aligned() {
            return i.error("fmi2GetRealStatus: value is NULL");
        }
        if kind != sys::fmi2StatusKind_fmi2LastSuccessfulTime {
            return i.error(format!(
                "fmi2GetRealStatus: status kind {kind} is not a Real status (only fmi2LastSuccessfulTime is)"
            ));
        }
        // SAFETY: a non-NULL, aligned pointer to the host's variable.
        unsafe { *value = t };
        Status::Ok
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2GetRealStatus", body) }
}

/// `fmi2GetBooleanStatus`: only `fmi2Terminated` (always false: the FMUs never ask to stop).
///
/// # Safety
/// FMI 2.0 pointer rules.
pub unsafe fn get_boolean_status<M: Model>(
    c: sys::fmi2Component,
    kind: sys::fmi2StatusKind,
    value: *mut sys::fmi2Boolean,
) -> sys::fmi2Status {
    let body = |i: &mut Instance<M>| {
        if let Err(s) = i.status_time("fmi2GetBooleanStatus") {
            return s;
        }
        if value.is_null() || !value.is_aligned() {
            return i.error("fmi2GetBooleanStatus: value is NULL");
        }
        if kind != sys::fmi2StatusKind_fmi2Terminated {
            return i.error(format!(
                "fmi2GetBooleanStatus: status kind {kind} is not a Boolean status (only fmi2Terminated is)"
            ));
        }
        // SAFETY: a non-NULL, aligned pointer to the host's variable.
        unsafe { *value = 0 };
        Status::Ok
    };
    // SAFETY: FMI 2.0 handle rules.
    unsafe { with::<M>(c, "fmi2GetBooleanStatus", body) }
}

/// The model description as generated from the table (for the packager).
pub fn model_description<M: Model>() -> Result<String, String> {
    modeldesc::model_description(M::info(), M::variables())
}

/// The HTML documentation (for the packager).
pub fn documentation<M: Model>() -> Result<String, String> {
    modeldesc::documentation_html(M::info(), M::variables())
}

/// Defines all FMI 2.0 common and Co-Simulation functions of one FMU for the model type `$m`.
/// Each symbol is checked against the standard's function type at compile time.
#[macro_export]
macro_rules! export_fmi2 {
    ($m:ty) => {
        mod __fmi2_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc, clippy::undocumented_unsafe_blocks)]
            use super::*;
            use std::ffi::c_char;
            use $crate::__fmi_sys::fmi2 as sys;
            use $crate::fmi2::abi;
            type M = $m;

            macro_rules! check {
                ($f:ident, $t:ident) => {
                    const _: sys::$t = Some($f);
                };
            }

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                abi::get_types_platform()
            }
            check!(fmi2GetTypesPlatform, fmi2GetTypesPlatformTYPE);

            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                abi::get_version()
            }
            check!(fmi2GetVersion, fmi2GetVersionTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: sys::fmi2Component,
                on: sys::fmi2Boolean,
                n: usize,
                cats: *const sys::fmi2String,
            ) -> sys::fmi2Status {
                unsafe { abi::set_debug_logging::<M>(c, on, n, cats) }
            }
            check!(fmi2SetDebugLogging, fmi2SetDebugLoggingTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: sys::fmi2String,
                ty: sys::fmi2Type,
                guid: sys::fmi2String,
                resources: sys::fmi2String,
                functions: *const sys::fmi2CallbackFunctions,
                visible: sys::fmi2Boolean,
                logging_on: sys::fmi2Boolean,
            ) -> sys::fmi2Component {
                unsafe { abi::instantiate::<M>(name, ty, guid, resources, functions, visible, logging_on) }
            }
            check!(fmi2Instantiate, fmi2InstantiateTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: sys::fmi2Component) {
                unsafe { abi::free_instance::<M>(c) }
            }
            check!(fmi2FreeInstance, fmi2FreeInstanceTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: sys::fmi2Component,
                tol_defined: sys::fmi2Boolean,
                tol: sys::fmi2Real,
                start: sys::fmi2Real,
                stop_defined: sys::fmi2Boolean,
                stop: sys::fmi2Real,
            ) -> sys::fmi2Status {
                unsafe { abi::setup_experiment::<M>(c, tol_defined, tol, start, stop_defined, stop) }
            }
            check!(fmi2SetupExperiment, fmi2SetupExperimentTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: sys::fmi2Component) -> sys::fmi2Status {
                unsafe { abi::enter_initialization_mode::<M>(c) }
            }
            check!(fmi2EnterInitializationMode, fmi2EnterInitializationModeTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: sys::fmi2Component) -> sys::fmi2Status {
                unsafe { abi::exit_initialization_mode::<M>(c) }
            }
            check!(fmi2ExitInitializationMode, fmi2ExitInitializationModeTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: sys::fmi2Component) -> sys::fmi2Status {
                unsafe { abi::terminate::<M>(c) }
            }
            check!(fmi2Terminate, fmi2TerminateTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: sys::fmi2Component) -> sys::fmi2Status {
                unsafe { abi::reset::<M>(c) }
            }
            check!(fmi2Reset, fmi2ResetTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: sys::fmi2Component,
                vr: *const sys::fmi2ValueReference,
                n: usize,
                v: *mut sys::fmi2Real,
            ) -> sys::fmi2Status {
                unsafe { abi::get_real::<M>(c, vr, n, v) }
            }
            check!(fmi2GetReal, fmi2GetRealTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: sys::fmi2Component,
                vr: *const sys::fmi2ValueReference,
                n: usize,
                v: *mut sys::fmi2Integer,
            ) -> sys::fmi2Status {
                unsafe { abi::get_integer::<M>(c, vr, n, v) }
            }
            check!(fmi2GetInteger, fmi2GetIntegerTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: sys::fmi2Component,
                vr: *const sys::fmi2ValueReference,
                n: usize,
                v: *mut sys::fmi2Boolean,
            ) -> sys::fmi2Status {
                unsafe { abi::get_boolean::<M>(c, vr, n, v) }
            }
            check!(fmi2GetBoolean, fmi2GetBooleanTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: sys::fmi2Component,
                vr: *const sys::fmi2ValueReference,
                n: usize,
                v: *mut sys::fmi2String,
            ) -> sys::fmi2Status {
                unsafe { abi::get_string::<M>(c, vr, n, v) }
            }
            check!(fmi2GetString, fmi2GetStringTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: sys::fmi2Component,
                vr: *const sys::fmi2ValueReference,
                n: usize,
                v: *const sys::fmi2Real,
            ) -> sys::fmi2Status {
                unsafe { abi::set_real::<M>(c, vr, n, v) }
            }
            check!(fmi2SetReal, fmi2SetRealTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: sys::fmi2Component,
                vr: *const sys::fmi2ValueReference,
                n: usize,
                v: *const sys::fmi2Integer,
            ) -> sys::fmi2Status {
                unsafe { abi::set_integer::<M>(c, vr, n, v) }
            }
            check!(fmi2SetInteger, fmi2SetIntegerTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: sys::fmi2Component,
                vr: *const sys::fmi2ValueReference,
                n: usize,
                v: *const sys::fmi2Boolean,
            ) -> sys::fmi2Status {
                unsafe { abi::set_boolean::<M>(c, vr, n, v) }
            }
            check!(fmi2SetBoolean, fmi2SetBooleanTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: sys::fmi2Component,
                vr: *const sys::fmi2ValueReference,
                n: usize,
                v: *const sys::fmi2String,
            ) -> sys::fmi2Status {
                unsafe { abi::set_string::<M>(c, vr, n, v) }
            }
            check!(fmi2SetString, fmi2SetStringTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: sys::fmi2Component,
                s: *mut sys::fmi2FMUstate,
            ) -> sys::fmi2Status {
                unsafe { abi::get_fmu_state::<M>(c, s) }
            }
            check!(fmi2GetFMUstate, fmi2GetFMUstateTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: sys::fmi2Component, s: sys::fmi2FMUstate) -> sys::fmi2Status {
                unsafe { abi::set_fmu_state::<M>(c, s) }
            }
            check!(fmi2SetFMUstate, fmi2SetFMUstateTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: sys::fmi2Component,
                s: *mut sys::fmi2FMUstate,
            ) -> sys::fmi2Status {
                unsafe { abi::free_fmu_state::<M>(c, s) }
            }
            check!(fmi2FreeFMUstate, fmi2FreeFMUstateTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: sys::fmi2Component,
                s: sys::fmi2FMUstate,
                n: *mut usize,
            ) -> sys::fmi2Status {
                unsafe { abi::serialized_fmu_state_size::<M>(c, s, n) }
            }
            check!(fmi2SerializedFMUstateSize, fmi2SerializedFMUstateSizeTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: sys::fmi2Component,
                s: sys::fmi2FMUstate,
                b: *mut sys::fmi2Byte,
                n: usize,
            ) -> sys::fmi2Status {
                unsafe { abi::serialize_fmu_state::<M>(c, s, b, n) }
            }
            check!(fmi2SerializeFMUstate, fmi2SerializeFMUstateTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: sys::fmi2Component,
                b: *const sys::fmi2Byte,
                n: usize,
                s: *mut sys::fmi2FMUstate,
            ) -> sys::fmi2Status {
                unsafe { abi::deserialize_fmu_state::<M>(c, b, n, s) }
            }
            check!(fmi2DeSerializeFMUstate, fmi2DeSerializeFMUstateTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: sys::fmi2Component,
                _unknowns: *const sys::fmi2ValueReference,
                _n_unknowns: usize,
                _knowns: *const sys::fmi2ValueReference,
                _n_knowns: usize,
                _dv_known: *const sys::fmi2Real,
                _dv_unknown: *mut sys::fmi2Real,
            ) -> sys::fmi2Status {
                unsafe {
                    abi::unsupported::<M>(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative=false")
                }
            }
            check!(fmi2GetDirectionalDerivative, fmi2GetDirectionalDerivativeTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: sys::fmi2Component,
                _vr: *const sys::fmi2ValueReference,
                _n: usize,
                _order: *const sys::fmi2Integer,
                _value: *const sys::fmi2Real,
            ) -> sys::fmi2Status {
                unsafe { abi::unsupported::<M>(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs=false") }
            }
            check!(fmi2SetRealInputDerivatives, fmi2SetRealInputDerivativesTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: sys::fmi2Component,
                _vr: *const sys::fmi2ValueReference,
                _n: usize,
                _order: *const sys::fmi2Integer,
                _value: *mut sys::fmi2Real,
            ) -> sys::fmi2Status {
                unsafe { abi::unsupported::<M>(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder=0") }
            }
            check!(fmi2GetRealOutputDerivatives, fmi2GetRealOutputDerivativesTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: sys::fmi2Component,
                t: sys::fmi2Real,
                h: sys::fmi2Real,
                no_prior: sys::fmi2Boolean,
            ) -> sys::fmi2Status {
                unsafe { abi::do_step::<M>(c, t, h, no_prior) }
            }
            check!(fmi2DoStep, fmi2DoStepTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: sys::fmi2Component) -> sys::fmi2Status {
                unsafe {
                    abi::unsupported::<M>(
                        c,
                        "fmi2CancelStep",
                        "canRunAsynchronuously=false: doStep never returns fmi2Pending",
                    )
                }
            }
            check!(fmi2CancelStep, fmi2CancelStepTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: sys::fmi2Component,
                _kind: sys::fmi2StatusKind,
                _value: *mut sys::fmi2Status,
            ) -> sys::fmi2Status {
                unsafe { abi::unsupported::<M>(c, "fmi2GetStatus", "doStep never returns fmi2Pending") }
            }
            check!(fmi2GetStatus, fmi2GetStatusTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: sys::fmi2Component,
                kind: sys::fmi2StatusKind,
                value: *mut sys::fmi2Real,
            ) -> sys::fmi2Status {
                unsafe { abi::get_real_status::<M>(c, kind, value) }
            }
            check!(fmi2GetRealStatus, fmi2GetRealStatusTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: sys::fmi2Component,
                _kind: sys::fmi2StatusKind,
                _value: *mut sys::fmi2Integer,
            ) -> sys::fmi2Status {
                unsafe { abi::unsupported::<M>(c, "fmi2GetIntegerStatus", "no Integer status kinds exist") }
            }
            check!(fmi2GetIntegerStatus, fmi2GetIntegerStatusTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: sys::fmi2Component,
                kind: sys::fmi2StatusKind,
                value: *mut sys::fmi2Boolean,
            ) -> sys::fmi2Status {
                unsafe { abi::get_boolean_status::<M>(c, kind, value) }
            }
            check!(fmi2GetBooleanStatus, fmi2GetBooleanStatusTYPE);

            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: sys::fmi2Component,
                _kind: sys::fmi2StatusKind,
                _value: *mut sys::fmi2String,
            ) -> sys::fmi2Status {
                unsafe { abi::unsupported::<M>(c, "fmi2GetStringStatus", "doStep never returns fmi2Pending") }
            }
            check!(fmi2GetStringStatus, fmi2GetStringStatusTYPE);
        }
    };
}
