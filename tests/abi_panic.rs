//! The export layer with a model that panics: the panic must not cross the C ABI; the call
//! returns fmi2Fatal with a log line, and the instance then refuses everything but
//! fmi2FreeInstance. Drives the generic ABI functions directly, as `export_fmi2!` does.

use fmi_sys::fmi2 as sys;
use serde::{Deserialize, Serialize};
use std::ffi::CString;
use std::sync::Mutex;
use webtension::fmi2::{abi, modeldesc, Model, ModelInfo, VarDef, Values, Variability};

webtension::var_table!(VARS, V {
    x = VarDef::real_input("x", "m", 0.0, Variability::Continuous, "an input"),
    y = VarDef::real_output("y", "m", Variability::Continuous, "an output"),
});

static INFO: ModelInfo = ModelInfo {
    model_identifier: "Panicky",
    description: "panics in doStep when x > 1",
    version: "0",
    default_start: 0.0,
    default_stop: 1.0,
    default_step: 0.1,
    documentation: "",
};

#[derive(Clone, Serialize, Deserialize)]
struct Panicky;

impl Model for Panicky {
    fn info() -> &'static ModelInfo {
        &INFO
    }
    fn variables() -> &'static [VarDef] {
        VARS
    }
    fn setup(_: &Values, _: f64) -> Result<Self, String> {
        Ok(Panicky)
    }
    fn outputs(&self, v: &mut Values, _: f64) -> Result<(), String> {
        let x = v.real(V::x);
        v.set_real(V::y, 2.0 * x);
        Ok(())
    }
    fn do_step(&mut self, v: &Values, _: f64, _: f64, _: &mut Vec<String>) -> Result<(), String> {
        if v.real(V::x) > 1.0 {
            panic!("x is too large");
        }
        Ok(())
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

#[test]
fn a_panic_becomes_fmi2fatal_and_the_instance_is_dead() {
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
    let guid = CString::new(modeldesc::guid(&INFO, VARS).unwrap()).unwrap();
    unsafe {
        let c = abi::instantiate::<Panicky>(name.as_ptr(), sys::fmi2Type_fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), &cb, 0, 0);
        assert!(!c.is_null());
        assert_eq!(abi::setup_experiment::<Panicky>(c, 0, 0.0, 0.0, 0, 0.0), sys::fmi2Status_fmi2OK);
        assert_eq!(abi::enter_initialization_mode::<Panicky>(c), sys::fmi2Status_fmi2OK);
        assert_eq!(abi::exit_initialization_mode::<Panicky>(c), sys::fmi2Status_fmi2OK);
        let vr = [V::x as u32, V::y as u32];
        assert_eq!(abi::set_real::<Panicky>(c, vr.as_ptr(), 1, [0.5].as_ptr()), sys::fmi2Status_fmi2OK);
        assert_eq!(abi::do_step::<Panicky>(c, 0.0, 0.1, 1), sys::fmi2Status_fmi2OK);
        let mut y = [0.0];
        assert_eq!(abi::get_real::<Panicky>(c, vr[1..].as_ptr(), 1, y.as_mut_ptr()), sys::fmi2Status_fmi2OK);
        assert_eq!(y[0], 1.0);

        assert_eq!(abi::set_real::<Panicky>(c, vr.as_ptr(), 1, [2.0].as_ptr()), sys::fmi2Status_fmi2OK);
        let prev = std::panic::take_hook();
        std::panic::set_hook(Box::new(|_| {})); // keep the test output clean
        let s = abi::do_step::<Panicky>(c, 0.1, 0.1, 1);
        std::panic::set_hook(prev);
        assert_eq!(s, sys::fmi2Status_fmi2Fatal);
        assert!(LOG.lock().unwrap().iter().any(|m| m.contains("fmi2DoStep") && m.contains("x is too large")));

        // Fatal: everything but fmi2FreeInstance is refused.
        assert_eq!(abi::get_real::<Panicky>(c, vr[1..].as_ptr(), 1, y.as_mut_ptr()), sys::fmi2Status_fmi2Error);
        assert_eq!(abi::reset::<Panicky>(c), sys::fmi2Status_fmi2Error);
        assert!(LOG.lock().unwrap().iter().any(|m| m.contains("state Fatal")));
        abi::free_instance::<Panicky>(c);
    }
}
