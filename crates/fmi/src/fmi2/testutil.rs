//! A host for the export layer's tests: drives any model through the generic ABI functions
//! (what the exported `fmi2*` symbols call) with the logger of fmi-sys's C shim, and keeps each
//! test thread's log lines apart.

use super::{abi, modeldesc, Model};
use fmi_sys::fmi2 as sys;
use std::ffi::CString;
use std::marker::PhantomData;
use std::sync::Mutex;

/// Log lines per thread (tests run in parallel; each reads its own).
static LOG: Mutex<Vec<(std::thread::ThreadId, String)>> = Mutex::new(Vec::new());
struct Capture;
impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, r: &log::Record) {
        LOG.lock().unwrap().push((std::thread::current().id(), format!("{}", r.args())));
    }
    fn flush(&self) {}
}
static CAPTURE: Capture = Capture;

/// This thread's log lines so far.
pub(crate) fn my_log() -> Vec<String> {
    let me = std::thread::current().id();
    LOG.lock().unwrap().iter().filter(|(t, _)| *t == me).map(|(_, m)| m.clone()).collect()
}

pub(crate) const OK: sys::fmi2Status = sys::fmi2Status_fmi2OK;
pub(crate) const ERROR: sys::fmi2Status = sys::fmi2Status_fmi2Error;

/// One instance of `M`, freed on drop.
pub(crate) struct TestHost<M: Model> {
    pub(crate) c: sys::fmi2Component,
    _cb: Box<sys::fmi2CallbackFunctions>,
    _m: PhantomData<M>,
}

impl<M: Model> TestHost<M> {
    /// A freshly instantiated instance.
    pub(crate) fn new() -> Self {
        let _ = log::set_logger(&CAPTURE);
        log::set_max_level(log::LevelFilter::Trace);
        let cb = Box::new(sys::fmi2CallbackFunctions {
            logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        });
        let name = CString::new("test").unwrap();
        let guid = CString::new(modeldesc::guid(M::info(), M::variables()).unwrap()).unwrap();
        // SAFETY: valid strings and callbacks that outlive the instance.
        let c = unsafe {
            abi::instantiate::<M>(
                name.as_ptr(),
                sys::fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                std::ptr::null(),
                &*cb,
                0,
                0,
            )
        };
        assert!(!c.is_null(), "instantiate failed: {:?}", my_log());
        TestHost { c, _cb: cb, _m: PhantomData }
    }

    /// An instance through setup, initialization mode and exit at t = 0.
    pub(crate) fn initialized() -> Self {
        let h = Self::new();
        // SAFETY: a live instance; the FMI 2.0 calling sequence.
        unsafe {
            assert_eq!(abi::setup_experiment::<M>(h.c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(abi::enter_initialization_mode::<M>(h.c), OK);
            assert_eq!(abi::exit_initialization_mode::<M>(h.c), OK, "{:?}", my_log());
        }
        h
    }

    /// The value reference of `name`.
    pub(crate) fn vr(name: &str) -> u32 {
        M::variables().iter().position(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")) as u32
    }

    pub(crate) fn set_real(&self, names: &[&str], values: &[f64]) -> sys::fmi2Status {
        assert_eq!(names.len(), values.len());
        let vrs: Vec<u32> = names.iter().map(|n| Self::vr(n)).collect();
        // SAFETY: arrays of `names.len()` elements.
        unsafe { abi::set_real::<M>(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }

    pub(crate) fn get_real(&self, names: &[&str]) -> (sys::fmi2Status, Vec<f64>) {
        let vrs: Vec<u32> = names.iter().map(|n| Self::vr(n)).collect();
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: arrays of `names.len()` elements.
        let s = unsafe { abi::get_real::<M>(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }

    pub(crate) fn do_step(&self, t: f64, h: f64) -> sys::fmi2Status {
        // SAFETY: a live instance.
        unsafe { abi::do_step::<M>(self.c, t, h, 1) }
    }

    /// The serialized bytes of the instance's current state.
    pub(crate) fn serialize(&self) -> Vec<u8> {
        let mut s: sys::fmi2FMUstate = std::ptr::null_mut();
        let mut n = 0usize;
        // SAFETY: a live instance; the state handle and buffer are ours and of the stated size.
        unsafe {
            assert_eq!(abi::get_fmu_state::<M>(self.c, &mut s), OK);
            assert_eq!(abi::serialized_fmu_state_size::<M>(self.c, s, &mut n), OK);
            let mut buf = vec![0u8; n];
            assert_eq!(abi::serialize_fmu_state::<M>(self.c, s, buf.as_mut_ptr() as *mut _, n), OK);
            assert_eq!(abi::free_fmu_state::<M>(self.c, &mut s), OK);
            buf
        }
    }

    /// `fmi2DeSerializeFMUstate` then `fmi2SetFMUstate`; the status of the first that fails.
    pub(crate) fn restore(&self, bytes: &[u8]) -> sys::fmi2Status {
        let mut s: sys::fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a live instance; `bytes` holds `bytes.len()` bytes.
        unsafe {
            let r = abi::deserialize_fmu_state::<M>(self.c, bytes.as_ptr() as *const _, bytes.len(), &mut s);
            if r != OK {
                return r;
            }
            let r = abi::set_fmu_state::<M>(self.c, s);
            abi::free_fmu_state::<M>(self.c, &mut s);
            r
        }
    }
}

impl<M: Model> Drop for TestHost<M> {
    fn drop(&mut self) {
        // SAFETY: `c` is a live instance, freed once.
        unsafe { abi::free_instance::<M>(self.c) }
    }
}
