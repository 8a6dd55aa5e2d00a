//! The export layer's state machine with a toy model: every FMI function in every state is
//! either allowed or refused with `fmi2Error` and a message naming the function and the state.

use super::abi;
use super::testutil::{my_log, TestHost, ERROR, OK};
use super::{instance_magic, Events, Model, ModelError, ModelInfo, Phase, Values, VarDef, Variability};
use fmi_sys::fmi2 as sys;

crate::var_table! {
    /// Handles of the toy model.
    pub struct V => VARS {
        x: Real = real_input("m", 0.0, Variability::Continuous, "input; doStep fails below 0, panics above 1"),
        y: Real = real_output("m", Variability::Continuous, "2 x"),
    }
}

static INFO: ModelInfo = ModelInfo {
    model_identifier: "Toy",
    description: "a toy model for the state machine",
    version: "0",
    default_start: 0.0,
    default_stop: 1.0,
    default_step: 0.1,
    documentation: "",
};

#[derive(Clone)]
struct Toy;

impl Model for Toy {
    type State = ();
    const MAGIC: u64 = instance_magic(&INFO, &VARS);
    fn info() -> &'static ModelInfo {
        &INFO
    }
    fn variables() -> &'static [VarDef] {
        &VARS
    }
    fn setup(_: &Values, _: f64) -> Result<Self, ModelError> {
        Ok(Toy)
    }
    fn outputs(&self, v: &mut Values, _: f64) -> Result<(), ModelError> {
        let x = v.real(V::x);
        v.set_real(V::y, 2.0 * x);
        Ok(())
    }
    fn do_step(&mut self, v: &Values, _: f64, _: f64, _: &mut Events<'_>) -> Result<(), ModelError> {
        let x = v.real(V::x);
        if x > 1.0 {
            panic!("x > 1");
        }
        if x < 0.0 {
            return Err(ModelError::error("x < 0"));
        }
        Ok(())
    }
    fn state(&self) {}
    fn restore(_: &Values, _: f64, _: f64, _: ()) -> Result<Self, ModelError> {
        Ok(Toy)
    }
}

const STATES: [Phase; 6] = [
    Phase::Instantiated,
    Phase::InitializationMode,
    Phase::StepComplete,
    Phase::Terminated,
    Phase::Error,
    Phase::Fatal,
];

/// A toy instance in a given state of the state machine.
struct Host(TestHost<Toy>);

impl std::ops::Deref for Host {
    type Target = TestHost<Toy>;
    fn deref(&self) -> &TestHost<Toy> {
        &self.0
    }
}

impl Host {
    /// A toy instance brought into `state` through the calls a master makes.
    fn new(state: Phase) -> Host {
        if state == Phase::Instantiated {
            return Host(TestHost::new());
        }
        if state == Phase::InitializationMode {
            let h = TestHost::<Toy>::new();
            // SAFETY: a live toy instance; FMI 2.0 calling sequence.
            unsafe {
                assert_eq!(abi::setup_experiment::<Toy>(h.c, 0, 0.0, 0.0, 0, 0.0), OK);
                assert_eq!(abi::enter_initialization_mode::<Toy>(h.c), OK);
            }
            return Host(h);
        }
        let h = Host(TestHost::initialized());
        match state {
            // SAFETY: a live toy instance.
            Phase::Terminated => assert_eq!(unsafe { abi::terminate::<Toy>(h.c) }, OK),
            Phase::Error => {
                h.set_x(-1.0);
                assert_eq!(h.do_step(0.0, 0.1), ERROR);
            }
            Phase::Fatal => {
                h.set_x(2.0);
                assert_eq!(h.do_step(0.0, 0.1), sys::fmi2Status_fmi2Fatal);
            }
            _ => {}
        }
        h
    }

    fn set_x(&self, x: f64) -> sys::fmi2Status {
        self.set_real(&["x"], &[x])
    }
}

type Call = fn(&Host) -> sys::fmi2Status;

/// The functions with their FMI names and the states in which they are allowed.
#[allow(clippy::undocumented_unsafe_blocks)] // one SAFETY comment for all closures, below
fn calls() -> Vec<(&'static str, Call, &'static [Phase])> {
    use Phase::*;
    const ALL_BUT_FATAL: &[Phase] = &[Instantiated, InitializationMode, StepComplete, Terminated, Error];
    // SAFETY (every closure): `h.c` is a live toy instance and every pointer argument points to
    // a local array of the length passed.
    vec![
        (
            "fmi2SetDebugLogging",
            |h| unsafe { abi::set_debug_logging::<Toy>(h.c, 1, 0, std::ptr::null()) },
            ALL_BUT_FATAL,
        ),
        ("fmi2SetupExperiment", |h| unsafe { abi::setup_experiment::<Toy>(h.c, 0, 0.0, 0.0, 0, 0.0) }, &[Instantiated]),
        ("fmi2EnterInitializationMode", |h| unsafe { abi::enter_initialization_mode::<Toy>(h.c) }, &[Instantiated]),
        ("fmi2ExitInitializationMode", |h| unsafe { abi::exit_initialization_mode::<Toy>(h.c) }, &[InitializationMode]),
        ("fmi2Terminate", |h| unsafe { abi::terminate::<Toy>(h.c) }, &[StepComplete]),
        ("fmi2Reset", |h| unsafe { abi::reset::<Toy>(h.c) }, ALL_BUT_FATAL),
        (
            "fmi2GetReal",
            |h| unsafe {
                let mut y = [0.0];
                abi::get_real::<Toy>(h.c, [V::y.vr() as u32].as_ptr(), 1, y.as_mut_ptr())
            },
            &[InitializationMode, StepComplete, Terminated, Error],
        ),
        ("fmi2SetReal", |h| h.set_x(0.5), &[Instantiated, InitializationMode, StepComplete]),
        ("fmi2DoStep", |h| unsafe { abi::do_step::<Toy>(h.c, 0.0, 0.1, 1) }, &[StepComplete]),
        (
            "fmi2GetFMUstate",
            |h| unsafe {
                let mut s: sys::fmi2FMUstate = std::ptr::null_mut();
                let r = abi::get_fmu_state::<Toy>(h.c, &mut s);
                if r == OK {
                    assert_eq!(abi::free_fmu_state::<Toy>(h.c, &mut s), OK);
                }
                r
            },
            ALL_BUT_FATAL,
        ),
        (
            "fmi2GetRealStatus",
            |h| unsafe {
                let mut t = 0.0;
                abi::get_real_status::<Toy>(h.c, sys::fmi2StatusKind_fmi2LastSuccessfulTime, &mut t)
            },
            &[StepComplete, Terminated],
        ),
        (
            "fmi2GetBooleanStatus",
            |h| unsafe {
                let mut b = 0;
                abi::get_boolean_status::<Toy>(h.c, sys::fmi2StatusKind_fmi2Terminated, &mut b)
            },
            &[StepComplete, Terminated],
        ),
        ("fmi2CancelStep", |h| unsafe { abi::unsupported::<Toy>(h.c, "fmi2CancelStep", "no async") }, &[]),
    ]
}

#[test]
fn every_function_in_every_state_is_allowed_or_refused_with_its_message() {
    for (name, call, allowed) in calls() {
        for state in STATES {
            let host = Host::new(state);
            let before = my_log().len();
            let s = call(&host);
            let new: Vec<String> = my_log()[before..].to_vec();
            if allowed.contains(&state) {
                assert_eq!(s, OK, "{name} in {state:?} must be allowed; log: {new:?}");
            } else {
                assert_eq!(s, ERROR, "{name} in {state:?} must be refused");
                let why = if state == Phase::Fatal {
                    "state Fatal".to_string()
                } else if allowed.is_empty() {
                    "not supported".to_string()
                } else {
                    format!("not allowed in state {state:?}")
                };
                assert!(
                    new.iter().any(|m| m.contains(name) && m.contains(&why)),
                    "{name} in {state:?}: expected a message with {why:?}, got {new:?}"
                );
            }
        }
    }
}

#[test]
fn a_handle_of_another_model_or_no_instance_is_refused_without_use() {
    let host = Host::new(Phase::StepComplete);
    // a buffer that is not an instance (its first word is not the magic)
    let mut junk = [0u64; 64];
    let bogus = junk.as_mut_ptr() as sys::fmi2Component;
    // SAFETY: `bogus` points to 512 readable bytes; only the first word is read.
    unsafe {
        assert_eq!(abi::do_step::<Toy>(bogus, 0.0, 0.1, 1), ERROR);
        assert_eq!(abi::do_step::<Toy>(std::ptr::null_mut(), 0.0, 0.1, 1), ERROR);
        // misaligned
        let odd = (junk.as_mut_ptr() as *mut u8).add(1) as sys::fmi2Component;
        assert_eq!(abi::reset::<Toy>(odd), ERROR);
        // the toy's handle given to WebPlant's functions
        assert_eq!(abi::do_step::<crate::models::plant::WebPlant>(host.c, 0.0, 0.1, 1), ERROR);
        assert_eq!(abi::do_step::<Toy>(host.c, 0.0, 0.1, 1), OK);
    }
    assert!(junk.iter().all(|&w| w == 0), "nothing was written through a bad handle");
}

#[test]
fn rejected_sets_change_nothing() {
    let host = Host::new(Phase::StepComplete);
    assert_eq!(host.set_x(0.25), OK);
    let vr = [V::x.vr() as u32, 99];
    // SAFETY: arrays of two elements.
    let s = unsafe { abi::set_real::<Toy>(host.c, vr.as_ptr(), 2, [0.75, 1.0].as_ptr()) };
    assert_eq!(s, ERROR);
    assert!(my_log().iter().any(|m| m.contains("unknown value reference 99")));
    let mut y = [0.0];
    // SAFETY: arrays of one element.
    unsafe { abi::get_real::<Toy>(host.c, [V::y.vr() as u32].as_ptr(), 1, y.as_mut_ptr()) };
    assert_eq!(y[0], 0.5, "x kept its value 0.25 (y = 2 x)");
}

#[test]
fn time_checks_are_tied_to_the_step_and_the_resolution_of_the_time() {
    let host = Host::new(Phase::Instantiated);
    // SAFETY: a live toy instance; FMI 2.0 calling sequence.
    unsafe {
        assert_eq!(abi::setup_experiment::<Toy>(host.c, 0, 0.0, 1e17, 0, 0.0), OK);
        assert_eq!(abi::enter_initialization_mode::<Toy>(host.c), OK);
        assert_eq!(abi::exit_initialization_mode::<Toy>(host.c), OK);
        // 1 ms cannot advance a double at 1e17 s (its resolution there is 16 s)
        assert_eq!(abi::do_step::<Toy>(host.c, 1e17, 1e-3, 1), ERROR);
        assert!(my_log().iter().any(|m| m.contains("does not advance the time")));
        assert_eq!(abi::do_step::<Toy>(host.c, 1e17, 64.0, 1), OK);
    }
    let host = Host::new(Phase::Instantiated);
    // SAFETY: as above.
    unsafe {
        assert_eq!(abi::setup_experiment::<Toy>(host.c, 0, 0.0, 1e6, 0, 0.0), OK);
        assert_eq!(abi::enter_initialization_mode::<Toy>(host.c), OK);
        assert_eq!(abi::exit_initialization_mode::<Toy>(host.c), OK);
        // 0.9 ms away from the instance's time: refused at 1e6 s as anywhere else
        assert_eq!(abi::do_step::<Toy>(host.c, 1e6 + 9e-4, 1e-3, 1), ERROR);
        assert!(my_log().iter().any(|m| m.contains("does not match the instance's time")));
        // a few ulps away (a master that sums its steps): accepted
        let t = 1e6 + 2.0 * (f64::from_bits(1e6f64.to_bits() + 1) - 1e6);
        assert_eq!(abi::do_step::<Toy>(host.c, t, 1e-3, 1), OK);
    }
}

/// A panic inside a model becomes fmi2Fatal with a log line naming the function and the panic;
/// the instance then refuses everything but fmi2FreeInstance.
#[test]
fn a_panic_becomes_fmi2fatal_and_the_instance_is_dead() {
    let h = Host::new(Phase::StepComplete);
    assert_eq!(h.set_x(2.0), OK);
    assert_eq!(h.do_step(0.0, 0.1), sys::fmi2Status_fmi2Fatal);
    assert!(my_log().iter().any(|m| m.contains("fmi2DoStep") && m.contains("x > 1")));
    let (s, _) = h.get_real(&["y"]);
    assert_eq!(s, ERROR);
    // SAFETY: a live toy instance.
    assert_eq!(unsafe { abi::reset::<Toy>(h.c) }, ERROR);
    assert!(my_log().iter().any(|m| m.contains("state Fatal")));
}

/// Run in a child process (so its stderr can be read): the FMU's panic leaves stderr silent,
/// while a panic outside an FMU call still reaches the previous (default) hook.
#[test]
fn panics_inside_fmu_calls_never_reach_stderr() {
    const NAME: &str = "fmi2::tests::panics_inside_fmu_calls_never_reach_stderr";
    if std::env::var("PANIC_CHILD").is_ok() {
        let h = Host::new(Phase::StepComplete);
        h.set_x(2.0);
        assert_eq!(h.do_step(0.0, 0.1), sys::fmi2Status_fmi2Fatal);
        let _ = std::panic::catch_unwind(|| panic!("a panic outside the FMU"));
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", NAME, "--nocapture", "--test-threads=1"])
        .env("PANIC_CHILD", "1")
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "child failed: {stderr}");
    assert!(!stderr.contains("x > 1"), "the FMU's panic reached stderr:\n{stderr}");
    assert!(stderr.contains("a panic outside the FMU"), "the previous hook no longer reports panics:\n{stderr}");
}

#[test]
fn a_defined_tolerance_of_zero_is_accepted_and_a_negative_or_nan_one_refused() {
    // OMSimulator's API passes toleranceDefined = fmi2True with 0 when a system sets no tolerance.
    for (tolerance, status) in [(0.0, OK), (1e-4, OK), (-1e-4, ERROR), (f64::NAN, ERROR), (f64::INFINITY, ERROR)] {
        let host = Host::new(Phase::Instantiated);
        // SAFETY: a live toy instance; FMI 2.0 calling sequence.
        let got = unsafe { abi::setup_experiment::<Toy>(host.c, 1, tolerance, 0.0, 0, 0.0) };
        assert_eq!(got, status, "tolerance = {tolerance}");
        if status == ERROR {
            assert!(my_log().iter().any(|m| m.contains("tolerance") && m.contains("must be finite and >= 0")));
        }
    }
}

/// Found by fuzzing (calls_*, docs/fuzzing.md): outputs a model computed were returned with
/// fmi2OK without a check; an infinite output (y = 2 x with x = 1e308) is now an fmi2Error
/// naming it, and a later valid input gives valid outputs again.
#[test]
fn an_output_that_is_not_finite_is_refused_not_returned_with_ok() {
    let h = Host::new(Phase::StepComplete);
    assert_eq!(h.set_x(1e308), OK);
    let before = my_log().len();
    let (s, _) = h.get_real(&["y"]);
    assert_eq!(s, ERROR);
    let log = my_log()[before..].join("\n");
    assert!(log.contains("invalid output") && log.contains("\"y\""), "{log}");
    assert_eq!(h.set_x(0.25), OK);
    assert_eq!(h.get_real(&["y"]), (OK, vec![0.5]));
}

/// Found by fuzzing: a communication point a little before the instance's time (within the
/// tolerance) with a step shorter than the difference was accepted, and the time went back.
#[test]
fn a_step_that_does_not_end_after_the_instance_time_is_refused() {
    let h = Host::new(Phase::StepComplete);
    assert_eq!(h.do_step(0.0, 1.0), OK);
    let ulp = f64::from_bits(1f64.to_bits() + 1) - 1.0;
    let before = my_log().len();
    // 3 ulp before t = 1 s (within the 4 ulp tolerance), 2 ulp long: it would end before 1 s
    assert_eq!(h.do_step(1.0 - 3.0 * ulp, 2.0 * ulp), ERROR);
    assert!(my_log()[before..].iter().any(|m| m.contains("does not advance the time of the instance")));
    let mut t = 0.0;
    // SAFETY: a live toy instance and a variable of ours.
    let s = unsafe { abi::get_real_status::<Toy>(h.c, sys::fmi2StatusKind_fmi2LastSuccessfulTime, &mut t) };
    assert_eq!((s, t), (OK, 1.0));
    assert_eq!(h.do_step(1.0 - 3.0 * ulp, 1e-3), OK);
}

/// Found by fuzzing: a step may end a little past stopTime (within its tolerance), but the
/// state there was refused by fmi2DeSerializeFMUstate; a state the FMU reaches restores.
#[test]
fn a_state_a_little_past_stop_time_that_a_step_reached_restores() {
    let h = Host::new(Phase::Instantiated);
    // SAFETY: a live toy instance; FMI 2.0 calling sequence.
    unsafe {
        assert_eq!(abi::setup_experiment::<Toy>(h.c, 0, 0.0, 0.0, 1, 1.0), OK);
        assert_eq!(abi::enter_initialization_mode::<Toy>(h.c), OK);
        assert_eq!(abi::exit_initialization_mode::<Toy>(h.c), OK);
    }
    // 0.5e-6 of the step past stopTime = 1 s: within the tolerance
    assert_eq!(h.do_step(0.0, 1.0 + 0.5e-6), OK);
    let bytes = h.serialize();
    assert_eq!(h.restore(&bytes), OK, "{:?}", my_log());
    // restored at 1 s + 0.5 us, the instance refuses any further step past stopTime
    assert_eq!(h.do_step(1.0 + 0.5e-6, 1e-3), ERROR);
    assert!(my_log().iter().any(|m| m.contains("goes past stopTime")));
}

/// FMI 2.0 §2.1.5: `fmi2SetDebugLogging(fmi2True, n > 0, categories)` logs only those
/// categories (the masters switch on only the categories of failures: a run that goes well
/// logs nothing); with all categories on, the initialization event is logged.
#[test]
fn debug_logging_with_categories_logs_only_those_categories() {
    let initialized = |restrict: bool| {
        let h = TestHost::<Toy>::new();
        // SAFETY: a live toy instance; `cats` outlives the call.
        unsafe {
            assert_eq!(abi::set_debug_logging::<Toy>(h.c, 1, 0, std::ptr::null()), OK);
            if restrict {
                let names = [
                    std::ffi::CString::new("logStatusWarning").unwrap(),
                    std::ffi::CString::new("logStatusError").unwrap(),
                ];
                let cats: Vec<*const std::ffi::c_char> = names.iter().map(|c| c.as_ptr()).collect();
                assert_eq!(abi::set_debug_logging::<Toy>(h.c, 1, cats.len(), cats.as_ptr()), OK);
            }
            let before = my_log().len();
            abi::setup_experiment::<Toy>(h.c, 0, 0.0, 0.0, 0, 0.0);
            abi::enter_initialization_mode::<Toy>(h.c);
            abi::exit_initialization_mode::<Toy>(h.c);
            my_log()[before..].to_vec()
        }
    };
    assert!(initialized(false).iter().any(|l| l.contains("initialized at t = 0 s")), "{:?}", initialized(false));
    assert_eq!(initialized(true), Vec::<String>::new());
}
