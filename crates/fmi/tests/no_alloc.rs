//! The calls a master makes every step allocate nothing and format nothing unless they fail.
//!
//! A counting global allocator (per thread) watches both FMUs, driven through the export
//! layer's C ABI functions (what the exported `fmi2*` symbols call), with `loggingOn` false,
//! over whole Case 4 and Case 5 start-ups at 0.5 kgf after initialization, each followed by a
//! line stop: 0-10 s the start-up; at 10 s `v_final` is set to 0 (the line decelerates and
//! stands still from 15 s on); at 12 s `tension_ref` is set to 0 (the web goes slack, and taut
//! again when the rolls stop); on to 20 s. Counted, at every step of 1 ms: the
//! `fmi2GetReal` / `fmi2SetReal` of the coupling, `fmi2DoStep` of both, `fmi2GetInteger` /
//! `fmi2GetBoolean` of parameters and both status queries; before initialization, setting
//! Real, Integer and Boolean parameters. Not counted: the one `v_final` change, a tunable
//! parameter, validated like at initialization (eigenvalues of the observers), which allocates.
//!
//! The same runs with `loggingOn` true show that the steps were not quiet ones: every kind of
//! event the models log fired in them (the plant's break-away, stick, slack and taut events,
//! the friction estimator's), so the allocation-free runs went through the code that would
//! format those messages.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::ffi::CString;
use std::sync::Mutex;
use webtension_fmi::__fmi_sys::fmi2 as sys;
use webtension_fmi::fmi2::{abi, modeldesc, Model};
use webtension_fmi::models::{controller::TensionController, plant::WebPlant};

struct Counting;

thread_local! {
    static ARMED: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    let _ = ARMED.try_with(|a| {
        if a.get() {
            let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        }
    });
}

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's contract, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        count();
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Allocations (and frees) on this thread while `f` runs.
fn allocations_in<T>(f: impl FnOnce() -> T) -> (T, u64) {
    let before = ALLOCATIONS.with(Cell::get);
    ARMED.with(|a| a.set(true));
    let r = f();
    ARMED.with(|a| a.set(false));
    (r, ALLOCATIONS.with(Cell::get) - before)
}

/// Log lines of the instances whose name starts with the thread's run tag.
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

const OK: sys::fmi2Status = sys::fmi2Status_fmi2OK;

/// One instance of `M` through the ABI functions.
struct Inst<M: Model> {
    c: sys::fmi2Component,
    _cb: Box<sys::fmi2CallbackFunctions>,
    _m: std::marker::PhantomData<M>,
}

fn vr<M: Model>(name: &str) -> u32 {
    M::variables().iter().position(|v| v.name == name).unwrap_or_else(|| panic!("no {name}")) as u32
}

impl<M: Model> Inst<M> {
    fn new(name: &str, logging_on: bool) -> Self {
        let _ = log::set_logger(&CAPTURE);
        log::set_max_level(log::LevelFilter::Trace);
        let cb = Box::new(sys::fmi2CallbackFunctions {
            logger: Some(webtension_fmi::__fmi_sys::fmi2::logger::callback_logger_handler),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        });
        let name = CString::new(name).unwrap();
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
                logging_on as i32,
            )
        };
        assert!(!c.is_null());
        // SAFETY: a live instance.
        assert_eq!(unsafe { abi::setup_experiment::<M>(c, 0, 0.0, 0.0, 1, 20.0) }, OK);
        Inst { c, _cb: cb, _m: std::marker::PhantomData }
    }

    fn set_real(&self, vrs: &[u32], x: &[f64]) -> sys::fmi2Status {
        // SAFETY: arrays of equal length.
        unsafe { abi::set_real::<M>(self.c, vrs.as_ptr(), vrs.len(), x.as_ptr()) }
    }

    fn get_real(&self, vrs: &[u32], y: &mut [f64]) -> sys::fmi2Status {
        // SAFETY: arrays of equal length.
        unsafe { abi::get_real::<M>(self.c, vrs.as_ptr(), vrs.len(), y.as_mut_ptr()) }
    }
}

impl<M: Model> Drop for Inst<M> {
    fn drop(&mut self) {
        // SAFETY: a live instance, freed once.
        unsafe { abi::free_instance::<M>(self.c) }
    }
}

type P = WebPlant;
type C = TensionController;

/// Sets the parameters of a case (before initialization): Integer and Boolean through their
/// own calls, so their success paths are counted too. Returns the allocations they made.
fn set_case(plant: &Inst<P>, ctrl: &Inst<C>, case5: bool, t_ref: f64) -> u64 {
    let p = webtension::plant::PlantParams::default();
    // docs/model.md §5.2: the plant starts at t_ref + (C_su - C_hat)/R_u0 (C_hat = C_u in Case 4)
    let tension_0 = if case5 { t_ref + p.C_su / p.R_u0 } else { t_ref };
    let ((), n) = allocations_in(|| {
        assert_eq!(plant.set_real(&[vr::<P>("tension_0")], &[tension_0]), OK);
        let feedback = [1i32];
        let flags: [i32; 2] = [1, case5 as i32];
        let names = [vr::<C>("inertia_compensation"), vr::<C>("friction_adaptation")];
        // SAFETY: arrays of the stated lengths.
        unsafe {
            assert_eq!(abi::set_integer::<C>(ctrl.c, &vr::<C>("feedback"), 1, feedback.as_ptr()), OK);
            assert_eq!(abi::set_boolean::<C>(ctrl.c, names.as_ptr(), 2, flags.as_ptr()), OK);
        }
        if case5 {
            assert_eq!(ctrl.set_real(&[vr::<C>("b_hat"), vr::<C>("C_hat")], &[0.0, 0.0]), OK);
        }
    });
    n
}

/// A whole start-up (10 s at 1 ms) of Case 4 or Case 5 at 0.5 kgf and the line stop of the
/// module's text, coupled as a master couples the FMUs (docs/interface.md §4). Returns the
/// allocations of the steps after initialization, the allocations of the parameter calls
/// before it, and the tension at 9.9 s.
fn startup(case5: bool, logging_on: bool) -> (u64, u64, f64) {
    let t_ref = 0.5 * webtension::G0;
    let plant = Inst::<P>::new("plant", logging_on);
    let ctrl = Inst::<C>::new("controller", logging_on);
    let n_params = set_case(&plant, &ctrl, case5, t_ref);
    let p_out = ["omega_u", "omega_r", "theta_u", "theta_r", "tension"].map(vr::<P>);
    let c_in = ["omega_u", "omega_r", "theta_u", "theta_r", "tension_meas"].map(vr::<C>);
    let c_out = [vr::<C>("u_u"), vr::<C>("u_r")];
    let p_in = [vr::<P>("u_u"), vr::<P>("u_r")];
    let (mut y, mut u) = ([0.0; 5], [0.0; 2]);
    let exchange = |y: &mut [f64; 5], u: &mut [f64; 2]| {
        assert_eq!(plant.get_real(&p_out, y), OK);
        assert_eq!(ctrl.set_real(&c_in, y), OK);
        assert_eq!(ctrl.get_real(&c_out, u), OK);
        assert_eq!(plant.set_real(&p_in, u), OK);
    };
    // SAFETY: live instances; the FMI 2.0 calling sequence.
    unsafe {
        assert_eq!(abi::enter_initialization_mode::<P>(plant.c), OK);
        assert_eq!(abi::enter_initialization_mode::<C>(ctrl.c), OK);
        assert_eq!(ctrl.set_real(&[vr::<C>("tension_ref")], &[t_ref]), OK);
        exchange(&mut y, &mut u);
        assert_eq!(abi::exit_initialization_mode::<P>(plant.c), OK);
        assert_eq!(abi::exit_initialization_mode::<C>(ctrl.c), OK);
    }
    let (feedback, web) = (vr::<C>("feedback"), vr::<P>("web_attached"));
    let mut tension_9_9 = f64::NAN;
    let mut n_steps = 0;
    for k in 0..20_000u32 {
        if k == 10_000 {
            // a tunable parameter: validated like at initialization (with the observers'
            // eigenvalues), which allocates; an occasional call, not a per-step one
            assert_eq!(ctrl.set_real(&[vr::<C>("v_final")], &[0.0]), OK);
        }
        let ((), n) = allocations_in(|| {
            let t = f64::from(k) * 1e-3;
            if k == 12_000 {
                assert_eq!(ctrl.set_real(&[vr::<C>("tension_ref")], &[0.0]), OK);
            }
            exchange(&mut y, &mut u);
            if k == 9900 {
                tension_9_9 = y[4];
            }
            let (mut i, mut b, mut last, mut stop) = (0i32, 0i32, 0.0f64, 1i32);
            // SAFETY: live instances; one-element arrays; steps follow their time.
            unsafe {
                assert_eq!(abi::get_integer::<C>(ctrl.c, &feedback, 1, &mut i), OK);
                assert_eq!(abi::get_boolean::<P>(plant.c, &web, 1, &mut b), OK);
                assert_eq!(abi::do_step::<P>(plant.c, t, 1e-3, 1), OK);
                assert_eq!(abi::do_step::<C>(ctrl.c, t, 1e-3, 1), OK);
                assert_eq!(
                    abi::get_real_status::<P>(plant.c, sys::fmi2StatusKind_fmi2LastSuccessfulTime, &mut last),
                    OK
                );
                assert_eq!(abi::get_boolean_status::<C>(ctrl.c, sys::fmi2StatusKind_fmi2Terminated, &mut stop), OK);
            }
            assert_eq!((i, b, stop), (1, 1, 0));
            assert_eq!(last, t + 1e-3);
        });
        n_steps += n;
    }
    (n_steps, n_params, tension_9_9)
}

/// What the runs with logging on logged, by kind of event.
fn event_kinds(log: &[String]) -> Vec<&'static str> {
    let kinds = [
        ("roll breaks away", "break-away"),
        ("roll sticks", "stick"),
        ("web goes slack", "slack"),
        ("web taut again", "taut"),
        ("friction estimates in use", "estimates in use"),
        ("friction adaptation learns", "adaptation learns"),
        ("friction adaptation paused", "adaptation paused"),
    ];
    kinds.iter().filter(|(words, _)| log.iter().any(|l| l.contains(words))).map(|&(_, k)| k).collect()
}

// One test, so that the runs with logging on and off cannot interleave their log lines.
#[test]
fn per_step_calls_allocate_nothing_over_whole_startups() {
    let mut fired = Vec::new();
    for case5 in [false, true] {
        LOG.lock().unwrap().clear();
        let (_, _, t_on) = startup(case5, true);
        let log = LOG.lock().unwrap().clone();
        fired.extend(event_kinds(&log));
        let (n_steps, n_params, t_off) = startup(case5, false);
        let case = if case5 { "Case 5" } else { "Case 4" };
        assert_eq!(n_steps, 0, "{case}: {n_steps} allocations in 20 000 coupled steps with loggingOn false");
        assert_eq!(n_params, 0, "{case}: {n_params} allocations setting Real, Integer and Boolean parameters");
        // the same run either way, and the paper's value (docs/model.md §5.4: 0.509 kgf at 9.9 s)
        assert_eq!(t_on, t_off, "{case}: logging changed the result");
        let kgf = t_off / webtension::G0;
        assert!((kgf - 0.509).abs() < 0.002, "{case}: tension at 9.9 s = {kgf} kgf");
    }
    fired.sort_unstable();
    fired.dedup();
    let all = ["adaptation learns", "adaptation paused", "break-away", "estimates in use", "slack", "stick", "taut"];
    assert_eq!(fired, all, "event kinds that fired in the runs with logging on");
}
