//! The export layer with a model that panics: the panic must not cross the C ABI; the call
//! returns fmi2Fatal with a log line, nothing reaches the host's stderr, and the instance then
//! refuses everything but fmi2FreeInstance. Drives the generic ABI functions directly, as
//! `export_fmi2!` does.

use fmi_sys::fmi2 as sys;
use std::ffi::CString;
use std::process::Command;
use std::sync::Mutex;
use webtension::fmi2::{abi, modeldesc, Model, ModelError, ModelInfo, Values, VarDef, Variability};

webtension::var_table! {
    /// Handles.
    pub struct V => VARS {
        x: Real = real_input("m", 0.0, Variability::Continuous, "an input"),
        y: Real = real_output("m", Variability::Continuous, "an output"),
    }
}

static INFO: ModelInfo = ModelInfo {
    model_identifier: "Panicky",
    description: "panics in doStep when x > 1",
    version: "0",
    default_start: 0.0,
    default_stop: 1.0,
    default_step: 0.1,
    documentation: "",
};

#[derive(Clone)]
struct Panicky;

impl Model for Panicky {
    type State = ();
    const MAGIC: u64 = webtension::fmi2::instance_magic(&INFO, &VARS);
    fn info() -> &'static ModelInfo {
        &INFO
    }
    fn variables() -> &'static [VarDef] {
        &VARS
    }
    fn setup(_: &Values, _: f64) -> Result<Self, ModelError> {
        Ok(Panicky)
    }
    fn outputs(&self, v: &mut Values, _: f64) -> Result<(), ModelError> {
        let x = v.real(V::x);
        v.set_real(V::y, 2.0 * x);
        Ok(())
    }
    fn do_step(&mut self, v: &Values, _: f64, _: f64, _: &mut Vec<String>) -> Result<(), ModelError> {
        if v.real(V::x) > 1.0 {
            panic!("x is too large");
        }
        Ok(())
    }
    fn state(&self) {}
    fn restore(_: &Values, _: f64, _: f64, _: ()) -> Result<Self, ModelError> {
        Ok(Panicky)
    }
}

/// Messages received through fmi-sys's C logger shim (which forwards to the `log` crate).
static LOG: Mutex<Vec<String>> = Mutex::new(Vec::new());
struct Capture;
impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, r: &log::Record) {
        LOG.lock().unwrap().push(format!("{}", r.args()));
    }
    fn flush(&self) {}
}
static CAPTURE: Capture = Capture;

fn run_panicking_instance() {
    let _ = log::set_logger(&CAPTURE);
    log::set_max_level(log::LevelFilter::Trace);
    let cb = sys::fmi2CallbackFunctions {
        logger: Some(fmi_sys::fmi2::logger::callback_logger_handler),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let name = CString::new("p").unwrap();
    let guid = CString::new(modeldesc::guid(&INFO, &VARS).unwrap()).unwrap();
    let ok = sys::fmi2Status_fmi2OK;
    // SAFETY: valid strings, callbacks and arrays; `c` is used only until it is freed.
    unsafe {
        let c = abi::instantiate::<Panicky>(
            name.as_ptr(),
            sys::fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            std::ptr::null(),
            &cb,
            0,
            0,
        );
        assert!(!c.is_null());
        assert_eq!(abi::setup_experiment::<Panicky>(c, 0, 0.0, 0.0, 0, 0.0), ok);
        assert_eq!(abi::enter_initialization_mode::<Panicky>(c), ok);
        assert_eq!(abi::exit_initialization_mode::<Panicky>(c), ok);
        let vr = [V::x.vr() as u32, V::y.vr() as u32];
        assert_eq!(abi::set_real::<Panicky>(c, vr.as_ptr(), 1, [0.5].as_ptr()), ok);
        assert_eq!(abi::do_step::<Panicky>(c, 0.0, 0.1, 1), ok);
        let mut y = [0.0];
        assert_eq!(abi::get_real::<Panicky>(c, vr[1..].as_ptr(), 1, y.as_mut_ptr()), ok);
        assert_eq!(y[0], 1.0);

        assert_eq!(abi::set_real::<Panicky>(c, vr.as_ptr(), 1, [2.0].as_ptr()), ok);
        assert_eq!(abi::do_step::<Panicky>(c, 0.1, 0.1, 1), sys::fmi2Status_fmi2Fatal);
        assert!(LOG.lock().unwrap().iter().any(|m| m.contains("fmi2DoStep") && m.contains("x is too large")));

        // Fatal: everything but fmi2FreeInstance is refused.
        assert_eq!(abi::get_real::<Panicky>(c, vr[1..].as_ptr(), 1, y.as_mut_ptr()), sys::fmi2Status_fmi2Error);
        assert_eq!(abi::reset::<Panicky>(c), sys::fmi2Status_fmi2Error);
        assert!(LOG.lock().unwrap().iter().any(|m| m.contains("state Fatal")));
        abi::free_instance::<Panicky>(c);
    }
}

#[test]
fn a_panic_becomes_fmi2fatal_and_the_instance_is_dead() {
    run_panicking_instance();
}

/// Run in a child process (so its stderr can be read): the FMU's panic leaves stderr silent,
/// while a panic outside an FMU call still reaches the previous (default) hook.
#[test]
fn panics_inside_fmu_calls_never_reach_stderr() {
    if std::env::var("PANIC_CHILD").is_ok() {
        run_panicking_instance();
        let _ = std::panic::catch_unwind(|| panic!("a panic outside the FMU"));
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let out = Command::new(exe)
        .args(["--exact", "panics_inside_fmu_calls_never_reach_stderr", "--nocapture", "--test-threads=1"])
        .env("PANIC_CHILD", "1")
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "child failed: {stderr}");
    assert!(!stderr.contains("x is too large"), "the FMU's panic reached stderr:\n{stderr}");
    assert!(stderr.contains("a panic outside the FMU"), "the previous hook no longer reports panics:\n{stderr}");
}
