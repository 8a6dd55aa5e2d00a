//! The fuzz harness: a host that drives one model through the generic FMI 2.0 ABI functions
//! (exactly what the exported `fmi2*` symbols of WebPlant and TensionController call), the call
//! sequences the fuzzer decodes from its bytes, and the invariants every call is checked
//! against. A broken invariant panics, which libFuzzer reports as a crash.
//!
//! Shared by the fuzz targets (`fuzz/fuzz_targets/*.rs`, nightly, AddressSanitizer) and the
//! stable regression tests (`crates/fmi/tests/fuzz_regressions.rs` includes this file by path), so a
//! finding replays in `cargo test` through the same code. Only `webtension`, `arbitrary` and
//! `crc32fast` are used here.
//!
//! Invariants (docs/fuzzing.md):
//! * no call returns `fmi2Fatal` (the export layer turns a panic into `fmi2Fatal`: on the
//!   sequences of a host, valid or not, that is a finding), or a status outside
//!   OK/Warning/Discard/Error;
//! * every Real value `fmi2GetReal` returns with `fmi2OK` is finite and within its declared
//!   `min`/`max`;
//! * a state the FMU handed out (`fmi2GetFMUstate` + `fmi2SerializeFMUstate`) deserializes and
//!   sets again with `fmi2OK`, and then shows the same values bit for bit;
//! * a state that `fmi2DeSerializeFMUstate` accepted serializes to bytes that it accepts again;
//! * with a [`Clock`], no single call takes longer than [`Limits::call_limit`].

use arbitrary::Unstructured;
use std::ffi::{c_char, CString};
use std::marker::PhantomData;
use std::time::Duration;
use webtension_fmi::__fmi_sys::fmi2 as sys;
use webtension_fmi::fmi2::{abi, modeldesc, Model, Start, VarType};

/// A clock for the time limits (the fuzz targets measure the thread's CPU time).
pub type Clock = fn() -> Duration;

/// How long calls may take.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// Measures the calls; `None`: no time limit (the regression tests assert behaviour only).
    pub clock: Option<Clock>,
    /// The longest any single call may take (a host's watchdog must never fire).
    pub call_limit: Duration,
    /// After this much time in one input, the rest of its calls are skipped (so an input of
    /// many legitimately long steps stays within libFuzzer's per-input timeout).
    pub input_budget: Duration,
}

impl Limits {
    /// No time limits.
    pub const NONE: Limits = Limits { clock: None, call_limit: Duration::MAX, input_budget: Duration::MAX };
}

const OK: sys::fmi2Status = sys::fmi2Status_fmi2OK;
const FATAL: sys::fmi2Status = sys::fmi2Status_fmi2Fatal;

/// The most elements a get or set call passes (a "huge nvr" of this size uses real buffers).
pub const HUGE_NVR: usize = 1000;
/// The most operations decoded from one input.
pub const MAX_OPS: usize = 64;

/// One instance of `M` (or none, after [`Op::FreeAndInstantiate`] failed), with the state
/// handles it handed out and the time the host believes it is at.
pub struct Host<M: Model> {
    c: sys::fmi2Component,
    callbacks: Box<sys::fmi2CallbackFunctions>,
    guid: CString,
    limits: Limits,
    spent: Duration,
    /// The time of the last successful setup or step, for steps "at the current time".
    time: f64,
    /// FMU-state handles of the instance, NULL once freed.
    states: Vec<sys::fmi2FMUstate>,
    _m: PhantomData<M>,
}

/// A Real variable's declared bounds.
fn real_bounds<M: Model>() -> Vec<(u32, f64, f64)> {
    M::variables()
        .iter()
        .enumerate()
        .filter(|(_, v)| v.ty == VarType::Real)
        .map(|(i, v)| (i as u32, v.min.unwrap_or(f64::NEG_INFINITY), v.max.unwrap_or(f64::INFINITY)))
        .collect()
}

/// The start value of variable `vr` as a number (a base for values near the valid range).
fn start_of<M: Model>(vr: u32) -> f64 {
    match M::variables().get(vr as usize).map(|v| v.start) {
        Some(Start::Real(x)) => x,
        Some(Start::Integer(i)) => i as f64,
        Some(Start::Boolean(b)) => b as u8 as f64,
        _ => 1.0,
    }
}

impl<M: Model> Host<M> {
    /// A freshly instantiated instance with the right GUID and the C logger shim of fmi-sys
    /// (its messages are formatted by `vsnprintf`, so a stray `%` in a message would show).
    pub fn new(limits: Limits) -> Self {
        let callbacks = Box::new(sys::fmi2CallbackFunctions {
            logger: Some(sys::logger::callback_logger_handler),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        });
        let guid = CString::new(modeldesc::guid(M::info(), M::variables()).expect("a valid table")).expect("no NUL");
        let mut h = Host {
            c: std::ptr::null_mut(),
            callbacks,
            guid,
            limits,
            spent: Duration::ZERO,
            time: M::info().default_start,
            states: Vec::new(),
            _m: PhantomData,
        };
        h.instantiate(true);
        assert!(!h.c.is_null(), "fmi2Instantiate with the right GUID failed");
        h
    }

    /// An instance set up at `start` (with `stop`, if any) and initialized.
    pub fn initialized(limits: Limits, start: f64, stop: Option<f64>) -> Self {
        let mut h = Self::new(limits);
        // SAFETY: a live instance.
        let s = h.call("fmi2SetupExperiment", |c| unsafe {
            abi::setup_experiment::<M>(c, 0, 0.0, start, stop.is_some() as i32, stop.unwrap_or(0.0))
        });
        assert_eq!(s, OK, "fmi2SetupExperiment({start}, {stop:?})");
        h.time = start;
        // SAFETY: a live instance.
        assert_eq!(h.call("fmi2EnterInitializationMode", |c| unsafe { abi::enter_initialization_mode::<M>(c) }), OK);
        // SAFETY: a live instance.
        assert_eq!(h.call("fmi2ExitInitializationMode", |c| unsafe { abi::exit_initialization_mode::<M>(c) }), OK);
        h
    }

    /// Whether this input has used up its time budget.
    pub fn exhausted(&self) -> bool {
        self.spent > self.limits.input_budget
    }

    fn instantiate(&mut self, right_guid: bool) {
        let name = c"fuzz %s %n instance";
        let bad = c"{00000000-0000-0000-0000-000000000000}";
        let guid = if right_guid { self.guid.as_ptr() } else { bad.as_ptr() };
        let cb: *const sys::fmi2CallbackFunctions = &*self.callbacks;
        let t0 = self.now();
        // SAFETY: valid strings and callbacks that outlive the instance (they are ours).
        let c = unsafe {
            abi::instantiate::<M>(name.as_ptr(), sys::fmi2Type_fmi2CoSimulation, guid, std::ptr::null(), cb, 0, 1)
        };
        self.charge("fmi2Instantiate", t0);
        assert_eq!(
            c.is_null(),
            !right_guid,
            "fmi2Instantiate with the {} GUID",
            if right_guid { "right" } else { "wrong" }
        );
        if !c.is_null() {
            self.c = c;
        }
        self.time = M::info().default_start;
    }

    fn now(&self) -> Option<Duration> {
        self.limits.clock.map(|clock| clock())
    }

    fn charge(&mut self, what: &str, t0: Option<Duration>) {
        if let (Some(t0), Some(clock)) = (t0, self.limits.clock) {
            let d = clock().saturating_sub(t0);
            assert!(d <= self.limits.call_limit, "{what} took {d:?} (limit {:?})", self.limits.call_limit);
            self.spent += d;
        }
    }

    /// Runs one ABI call on the instance and checks its status.
    fn call(&mut self, what: &str, f: impl FnOnce(sys::fmi2Component) -> sys::fmi2Status) -> sys::fmi2Status {
        let t0 = self.now();
        let s = f(self.c);
        self.charge(what, t0);
        assert!(s != FATAL, "{what} returned fmi2Fatal");
        assert!(s <= sys::fmi2Status_fmi2Error, "{what} returned status {s}, not one of OK..Error");
        s
    }

    /// `fmi2GetReal` of `vrs`; with `fmi2OK`, every Real value is checked.
    fn get_reals(&mut self, vrs: &[u32]) -> (sys::fmi2Status, Vec<f64>) {
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: arrays of `vrs.len()` elements.
        let s =
            self.call("fmi2GetReal", |c| unsafe { abi::get_real::<M>(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) });
        if s == OK {
            let bounds = real_bounds::<M>();
            for (&vr, &x) in vrs.iter().zip(&out) {
                let Some(&(_, lo, hi)) = bounds.iter().find(|b| b.0 == vr) else { continue };
                let name = M::variables()[vr as usize].name;
                assert!(x.is_finite(), "fmi2GetReal returned fmi2OK with {name} = {x}");
                assert!(x >= lo && x <= hi, "fmi2GetReal returned fmi2OK with {name} = {x} outside [{lo}, {hi}]");
            }
        }
        (s, out)
    }

    /// Every Real value, checked when the status is OK.
    pub fn all_reals(&mut self) -> (sys::fmi2Status, Vec<f64>) {
        let vrs: Vec<u32> = real_bounds::<M>().into_iter().map(|b| b.0).collect();
        self.get_reals(&vrs)
    }

    /// The instance's `fmi2LastSuccessfulTime`, if it gives one in its state.
    pub fn status_time(&mut self) -> Option<f64> {
        let mut t = f64::NAN;
        // SAFETY: a live instance and a variable of ours.
        let s = self.call("fmi2GetRealStatus", |c| unsafe {
            abi::get_real_status::<M>(c, sys::fmi2StatusKind_fmi2LastSuccessfulTime, &mut t)
        });
        (s == OK).then_some(t)
    }

    /// `fmi2DoStep(t, h)`; after `fmi2OK` the values are checked.
    pub fn do_step(&mut self, t: f64, h: f64) -> sys::fmi2Status {
        // SAFETY: a live instance.
        let s = self.call("fmi2DoStep", |c| unsafe { abi::do_step::<M>(c, t, h, 1) });
        if s == OK {
            self.time = t + h;
            self.all_reals();
        }
        s
    }

    /// `fmi2GetFMUstate` into a new handle.
    fn get_state(&mut self) -> Option<sys::fmi2FMUstate> {
        let mut st: sys::fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a live instance and a handle variable of ours.
        let s = self.call("fmi2GetFMUstate", |c| unsafe { abi::get_fmu_state::<M>(c, &mut st) });
        (s == OK).then(|| {
            assert!(!st.is_null(), "fmi2GetFMUstate returned fmi2OK and a NULL state");
            st
        })
    }

    /// The serialized bytes of state handle `st`, if the instance gives them.
    fn serialize(&mut self, st: sys::fmi2FMUstate) -> Option<Vec<u8>> {
        let mut n = 0usize;
        // SAFETY: a live instance and a size variable of ours.
        let s =
            self.call("fmi2SerializedFMUstateSize", |c| unsafe { abi::serialized_fmu_state_size::<M>(c, st, &mut n) });
        if s != OK {
            return None;
        }
        assert!(n < 1 << 20, "a serialized state of {n} bytes");
        let mut buf = vec![0u8; n];
        // SAFETY: a buffer of `n` bytes.
        let s = self.call("fmi2SerializeFMUstate", |c| unsafe {
            abi::serialize_fmu_state::<M>(c, st, buf.as_mut_ptr() as *mut sys::fmi2Byte, n)
        });
        assert_eq!(s, OK, "fmi2SerializeFMUstate of a state whose size it gave");
        Some(buf)
    }

    /// `fmi2DeSerializeFMUstate` of `bytes`: the new handle, or the status of the refusal.
    fn deserialize(&mut self, bytes: &[u8]) -> Result<sys::fmi2FMUstate, sys::fmi2Status> {
        let mut st: sys::fmi2FMUstate = std::ptr::null_mut();
        // SAFETY: a buffer of `bytes.len()` bytes and a handle variable of ours.
        let s = self.call("fmi2DeSerializeFMUstate", |c| unsafe {
            abi::deserialize_fmu_state::<M>(c, bytes.as_ptr() as *const sys::fmi2Byte, bytes.len(), &mut st)
        });
        if s == OK {
            assert!(!st.is_null(), "fmi2DeSerializeFMUstate returned fmi2OK and a NULL state");
            Ok(st)
        } else {
            Err(s)
        }
    }

    fn set_state(&mut self, st: sys::fmi2FMUstate) -> sys::fmi2Status {
        // SAFETY: a live instance; the handle is only compared by the FMU.
        self.call("fmi2SetFMUstate", |c| unsafe { abi::set_fmu_state::<M>(c, st) })
    }

    fn free_state(&mut self, st: &mut sys::fmi2FMUstate) -> sys::fmi2Status {
        // SAFETY: a live instance and a handle variable of ours.
        self.call("fmi2FreeFMUstate", |c| unsafe { abi::free_fmu_state::<M>(c, st) })
    }

    /// Restores `bytes` (deserialize, set, free the handle): the first status that is not OK.
    /// An accepted state is checked: its values, and that it serializes to bytes that are
    /// accepted again.
    pub fn restore(&mut self, bytes: &[u8]) -> sys::fmi2Status {
        let mut st = match self.deserialize(bytes) {
            Ok(st) => st,
            Err(s) => return s,
        };
        let s = self.set_state(st);
        assert_eq!(s, OK, "fmi2SetFMUstate of a state that fmi2DeSerializeFMUstate accepted");
        self.all_reals();
        if let Some(again) = self.serialize(st) {
            let mut st2 = self
                .deserialize(&again)
                .unwrap_or_else(|s| panic!("a state that was accepted, serialized again, is refused (status {s})"));
            assert_eq!(self.free_state(&mut st2), OK);
        }
        assert_eq!(self.free_state(&mut st), OK);
        if let Some(t) = self.status_time() {
            self.time = t;
        }
        s
    }

    /// The serialized bytes of the instance's current state (None where it gives none).
    pub fn snapshot(&mut self) -> Option<Vec<u8>> {
        let mut st = self.get_state()?;
        let bytes = self.serialize(st);
        assert_eq!(self.free_state(&mut st), OK);
        bytes
    }

    /// Runs one operation.
    pub fn run(&mut self, op: &Op) {
        if self.c.is_null() && !matches!(op, Op::FreeAndInstantiate { .. }) {
            return;
        }
        match *op {
            Op::Setup { tolerance, start, stop } => {
                // SAFETY: a live instance.
                let s = self.call("fmi2SetupExperiment", |c| unsafe {
                    abi::setup_experiment::<M>(
                        c,
                        tolerance.is_some() as i32,
                        tolerance.unwrap_or(0.0),
                        start,
                        stop.is_some() as i32,
                        stop.unwrap_or(0.0),
                    )
                });
                if s == OK {
                    self.time = start;
                }
            }
            Op::EnterInit => {
                // SAFETY: a live instance.
                self.call("fmi2EnterInitializationMode", |c| unsafe { abi::enter_initialization_mode::<M>(c) });
            }
            Op::ExitInit => {
                // SAFETY: a live instance.
                if self.call("fmi2ExitInitializationMode", |c| unsafe { abi::exit_initialization_mode::<M>(c) }) == OK {
                    self.all_reals();
                }
            }
            Op::Terminate => {
                // SAFETY: a live instance.
                self.call("fmi2Terminate", |c| unsafe { abi::terminate::<M>(c) });
            }
            Op::Reset => {
                // SAFETY: a live instance.
                if self.call("fmi2Reset", |c| unsafe { abi::reset::<M>(c) }) == OK {
                    self.time = M::info().default_start;
                }
            }
            Op::Set { ty, ref vrs, ref values } => self.set(ty, vrs, values),
            Op::Get { ty, ref vrs } => self.get(ty, vrs),
            Op::NullArrays { n } => self.null_arrays(n),
            Op::DoStep { at, h } => {
                let now = self.status_time().unwrap_or(self.time);
                let t = match at {
                    At::Now => now,
                    At::NowPlus(d) => now + d,
                    At::Exactly(t) => t,
                };
                self.do_step(t, h);
            }
            Op::Status { kind } => {
                let mut x = 0.0f64;
                let mut b: sys::fmi2Boolean = 0;
                // SAFETY: a live instance and variables of ours.
                self.call("fmi2GetRealStatus", |c| unsafe { abi::get_real_status::<M>(c, kind as u32, &mut x) });
                // SAFETY: as above.
                self.call("fmi2GetBooleanStatus", |c| unsafe { abi::get_boolean_status::<M>(c, kind as u32, &mut b) });
                // SAFETY: NULL value pointers, which the FMU must refuse.
                self.call("fmi2GetRealStatus", |c| unsafe {
                    abi::get_real_status::<M>(c, kind as u32, std::ptr::null_mut())
                });
            }
            Op::DebugLogging { on, ref categories } => {
                let cs: Vec<CString> = categories.iter().map(|s| CString::new(s.as_str()).expect("no NUL")).collect();
                let ptrs: Vec<*const c_char> = cs.iter().map(|s| s.as_ptr()).collect();
                // SAFETY: `ptrs.len()` valid strings.
                self.call("fmi2SetDebugLogging", |c| unsafe {
                    abi::set_debug_logging::<M>(c, on as i32, ptrs.len(), ptrs.as_ptr())
                });
            }
            Op::SaveState => self.save_state(),
            Op::SetState { slot } => {
                if let Some(st) = self.slot(slot) {
                    if self.set_state(st) == OK {
                        self.all_reals();
                        if let Some(t) = self.status_time() {
                            self.time = t;
                        }
                    }
                }
            }
            Op::FreeState { slot } => {
                if let Some(i) = self.slot_index(slot) {
                    let mut st = self.states[i];
                    assert_eq!(self.free_state(&mut st), OK, "fmi2FreeFMUstate of a live handle");
                    assert!(st.is_null(), "fmi2FreeFMUstate left the handle non-NULL");
                    self.states.swap_remove(i);
                }
            }
            Op::Restore { slot, ref edits, reframe } => {
                let Some(st) = self.slot(slot) else { return };
                let Some(bytes) = self.serialize(st) else { return };
                let mut bytes = match (reframe, split_frame(&bytes)) {
                    (true, Some((head, payload))) => {
                        let mut p = payload.to_vec();
                        apply_edits(&mut p, edits);
                        frame(head, &p)
                    }
                    _ => {
                        let mut b = bytes;
                        apply_edits(&mut b, edits);
                        b
                    }
                };
                if bytes.is_empty() {
                    bytes.push(0);
                }
                self.restore(&bytes);
            }
            Op::FreeAndInstantiate { right_guid } => {
                self.free_all();
                self.instantiate(right_guid);
                if !right_guid {
                    // the refusal left no instance; carry on with a good one
                    self.instantiate(true);
                }
            }
        }
    }

    fn slot_index(&self, slot: u8) -> Option<usize> {
        (!self.states.is_empty()).then(|| slot as usize % self.states.len())
    }

    fn slot(&self, slot: u8) -> Option<sys::fmi2FMUstate> {
        self.slot_index(slot).map(|i| self.states[i])
    }

    /// `fmi2GetFMUstate`, and the round trip every state the FMU hands out must pass.
    fn save_state(&mut self) {
        let (before_s, before) = self.all_reals();
        let Some(st) = self.get_state() else { return };
        self.states.push(st);
        let Some(bytes) = self.serialize(st) else { return };
        let mut back = match self.deserialize(&bytes) {
            Ok(b) => b,
            Err(s) => panic!("a state this instance handed out is refused by fmi2DeSerializeFMUstate (status {s})"),
        };
        // set the restored copy: the instance must show the same values as before
        assert_eq!(self.set_state(back), OK, "fmi2SetFMUstate of a state it deserialized");
        let (after_s, after) = self.all_reals();
        assert_eq!(before_s, after_s, "fmi2GetReal status before saving and after restoring");
        if before_s == OK {
            for (i, (a, b)) in before.iter().zip(&after).enumerate() {
                assert!(
                    a.to_bits() == b.to_bits(),
                    "after a serialize/deserialize round trip, real #{i} is {b} instead of {a}"
                );
            }
        }
        assert_eq!(self.free_state(&mut back), OK);
    }

    fn set(&mut self, ty: VarType, vrs: &[u32], values: &[f64]) {
        let n = vrs.len();
        let status = match ty {
            VarType::Real => {
                // SAFETY: arrays of `n` elements.
                self.call("fmi2SetReal", |c| unsafe { abi::set_real::<M>(c, vrs.as_ptr(), n, values.as_ptr()) })
            }
            VarType::Integer => {
                let v: Vec<i32> = values.iter().map(|&x| x as i32).collect();
                // SAFETY: arrays of `n` elements.
                self.call("fmi2SetInteger", |c| unsafe { abi::set_integer::<M>(c, vrs.as_ptr(), n, v.as_ptr()) })
            }
            VarType::Boolean => {
                let v: Vec<sys::fmi2Boolean> = values.iter().map(|&x| x as i32).collect();
                // SAFETY: arrays of `n` elements.
                self.call("fmi2SetBoolean", |c| unsafe { abi::set_boolean::<M>(c, vrs.as_ptr(), n, v.as_ptr()) })
            }
            VarType::String => {
                let s: Vec<CString> =
                    values.iter().map(|x| CString::new(format!("{x} %s%n")).expect("no NUL")).collect();
                let p: Vec<*const c_char> = s.iter().map(|s| s.as_ptr()).collect();
                // SAFETY: arrays of `n` elements.
                self.call("fmi2SetString", |c| unsafe { abi::set_string::<M>(c, vrs.as_ptr(), n, p.as_ptr()) })
            }
        };
        if status == OK {
            self.all_reals();
        }
    }

    fn get(&mut self, ty: VarType, vrs: &[u32]) {
        let n = vrs.len();
        match ty {
            VarType::Real => {
                self.get_reals(vrs);
            }
            VarType::Integer => {
                let mut v = vec![0i32; n];
                // SAFETY: arrays of `n` elements.
                self.call("fmi2GetInteger", |c| unsafe { abi::get_integer::<M>(c, vrs.as_ptr(), n, v.as_mut_ptr()) });
            }
            VarType::Boolean => {
                let mut v: Vec<sys::fmi2Boolean> = vec![0; n];
                // SAFETY: arrays of `n` elements.
                self.call("fmi2GetBoolean", |c| unsafe { abi::get_boolean::<M>(c, vrs.as_ptr(), n, v.as_mut_ptr()) });
            }
            VarType::String => {
                let mut v: Vec<sys::fmi2String> = vec![std::ptr::null(); n];
                // SAFETY: arrays of `n` elements.
                self.call("fmi2GetString", |c| unsafe { abi::get_string::<M>(c, vrs.as_ptr(), n, v.as_mut_ptr()) });
            }
        }
    }

    /// Calls with NULL arrays (and `nvr = n > 0`), NULL state and size pointers: all must be
    /// refused (never read through).
    fn null_arrays(&mut self, n: usize) {
        let n = n.max(1);
        let vr = [0u32; 1];
        let null = std::ptr::null_mut::<f64>();
        let no_state = std::ptr::null_mut::<std::ffi::c_void>();
        // SAFETY: NULL arrays with n > 0 are refused before anything is read; `vr` is not
        // read beyond what n == 1 would (the FMU checks the value array first or together).
        unsafe {
            let refused = |s: sys::fmi2Status| s == sys::fmi2Status_fmi2Error;
            let s = self.call("fmi2GetReal(NULL)", |c| abi::get_real::<M>(c, std::ptr::null(), n, null));
            assert!(refused(s), "fmi2GetReal with NULL arrays: status {s}");
            let s = self.call("fmi2SetReal(NULL)", |c| abi::set_real::<M>(c, vr.as_ptr(), 1, std::ptr::null()));
            assert!(refused(s), "fmi2SetReal with a NULL value array: status {s}");
            let s = self.call("fmi2GetFMUstate(NULL)", |c| abi::get_fmu_state::<M>(c, std::ptr::null_mut()));
            assert!(refused(s), "fmi2GetFMUstate(NULL): status {s}");
            let s = self.call("fmi2SetFMUstate(NULL)", |c| abi::set_fmu_state::<M>(c, no_state));
            assert!(refused(s), "fmi2SetFMUstate(NULL): status {s}");
            let s = self.call("fmi2SerializedFMUstateSize(NULL)", |c| {
                abi::serialized_fmu_state_size::<M>(c, no_state, std::ptr::null_mut())
            });
            assert!(refused(s), "fmi2SerializedFMUstateSize(NULL): status {s}");
            let mut st: sys::fmi2FMUstate = no_state;
            let s = self.call("fmi2DeSerializeFMUstate(NULL)", |c| {
                abi::deserialize_fmu_state::<M>(c, std::ptr::null(), n, &mut st)
            });
            assert!(refused(s), "fmi2DeSerializeFMUstate(NULL, {n}): status {s}");
            // a NULL instance handle: refused without use
            let s = abi::do_step::<M>(std::ptr::null_mut(), 0.0, 1e-3, 1);
            assert!(refused(s), "fmi2DoStep(NULL): status {s}");
        }
    }

    fn free_all(&mut self) {
        for mut st in std::mem::take(&mut self.states) {
            assert_eq!(self.free_state(&mut st), OK, "fmi2FreeFMUstate of a live handle");
        }
        if !self.c.is_null() {
            let t0 = self.now();
            // SAFETY: our live instance, freed once.
            unsafe { abi::free_instance::<M>(self.c) };
            self.charge("fmi2FreeInstance", t0);
            self.c = std::ptr::null_mut();
        }
    }
}

impl<M: Model> Drop for Host<M> {
    fn drop(&mut self) {
        // the states are freed with the instance (a leak would show under LeakSanitizer)
        if !self.c.is_null() {
            // SAFETY: our live instance, freed once.
            unsafe { abi::free_instance::<M>(self.c) };
        }
    }
}

// ---- the serialized-state frame -----------------------------------------------------------

/// Splits a serialized state into its header (magic, GUID length, GUID) and its payload; the
/// payload length and CRC-32 in between are dropped (crates/fmi/src/fmi2/instance.rs, `frame_state`).
pub fn split_frame(bytes: &[u8]) -> Option<(&[u8], &[u8])> {
    let gl = u32::from_le_bytes(bytes.get(8..12)?.try_into().ok()?) as usize;
    let head = bytes.get(..12 + gl)?;
    let payload = bytes.get(12 + gl + 12..)?;
    Some((head, payload))
}

/// `head` (from [`split_frame`]) and `payload` framed with the right length and CRC-32.
pub fn frame(head: &[u8], payload: &[u8]) -> Vec<u8> {
    let mut out = head.to_vec();
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// Applies byte edits `(position, xor)` (positions wrap around the buffer).
fn apply_edits(b: &mut [u8], edits: &[(u16, u8)]) {
    if b.is_empty() {
        return;
    }
    let n = b.len();
    for &(pos, x) in edits {
        b[pos as usize % n] ^= x;
    }
}

// ---- operations ---------------------------------------------------------------------------

/// Where a step starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum At {
    /// At the instance's time (its `fmi2LastSuccessfulTime`, or the last setup or step).
    Now,
    /// That time plus an offset.
    NowPlus(f64),
    /// At this time.
    Exactly(f64),
}

/// One FMI call (or a short group of them) of a fuzzed host.
#[derive(Clone, Debug, PartialEq)]
pub enum Op {
    /// `fmi2SetupExperiment`
    Setup { tolerance: Option<f64>, start: f64, stop: Option<f64> },
    /// `fmi2EnterInitializationMode`
    EnterInit,
    /// `fmi2ExitInitializationMode`
    ExitInit,
    /// `fmi2Terminate`
    Terminate,
    /// `fmi2Reset`
    Reset,
    /// `fmi2Set{Real,Integer,Boolean,String}` (values converted to the type)
    Set { ty: VarType, vrs: Vec<u32>, values: Vec<f64> },
    /// `fmi2Get{Real,Integer,Boolean,String}`
    Get { ty: VarType, vrs: Vec<u32> },
    /// Calls with NULL arrays and `nvr = n`, which must be refused.
    NullArrays { n: usize },
    /// `fmi2DoStep`
    DoStep { at: At, h: f64 },
    /// `fmi2GetRealStatus` and `fmi2GetBooleanStatus` of a status kind.
    Status { kind: u8 },
    /// `fmi2SetDebugLogging`
    DebugLogging { on: bool, categories: Vec<String> },
    /// `fmi2GetFMUstate` into a new handle, with the round-trip check.
    SaveState,
    /// `fmi2SetFMUstate` of a handle.
    SetState { slot: u8 },
    /// `fmi2FreeFMUstate` of a handle.
    FreeState { slot: u8 },
    /// Serializes a handle, edits the bytes (within the payload, with the frame rebuilt, if
    /// `reframe`), and restores them.
    Restore { slot: u8, edits: Vec<(u16, u8)>, reframe: bool },
    /// `fmi2FreeInstance`, then `fmi2Instantiate` (with the wrong GUID first, if not `right_guid`).
    FreeAndInstantiate { right_guid: bool },
}

const N_OPS: u8 = 16;

/// Floats by tag: the values hosts get wrong.
const SPECIAL: [f64; 16] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    1e-300,
    1e17,
    18014398509481984.0, // 2^54
    -1.0,
    1e-3,
    0.5,
    1e6,
    2499.0,
];
/// Tags 16..128: 8 raw bytes follow; 128..=255: a multiple (tag - 128) / 32 of a base value.
const RAW: u8 = 16;

fn byte(u: &mut Unstructured) -> arbitrary::Result<u8> {
    Ok(u.bytes(1)?[0])
}

fn float(u: &mut Unstructured, base: f64) -> arbitrary::Result<f64> {
    let t = byte(u)?;
    Ok(match t {
        0..RAW => SPECIAL[t as usize],
        RAW..128 => f64::from_le_bytes(u.bytes(8)?.try_into().expect("8 bytes")),
        _ => base * (t - 128) as f64 / 32.0,
    })
}

fn put_float(out: &mut Vec<u8>, x: f64) {
    out.push(RAW);
    out.extend_from_slice(&x.to_le_bytes());
}

fn var_type(t: u8) -> VarType {
    [VarType::Real, VarType::Integer, VarType::Boolean, VarType::String][t as usize % 4]
}

fn type_tag(ty: VarType) -> u8 {
    match ty {
        VarType::Real => 0,
        VarType::Integer => 1,
        VarType::Boolean => 2,
        VarType::String => 3,
    }
}

/// A value reference: tags below the table size are that variable; others are unknown ones.
fn vr<M: Model>(u: &mut Unstructured) -> arbitrary::Result<u32> {
    let n = M::variables().len() as u32;
    let t = byte(u)? as u32;
    Ok(if t < n {
        t
    } else {
        match t % 4 {
            0 => n,
            1 => u32::MAX,
            2 => u32::from_le_bytes(u.bytes(4)?.try_into().expect("4 bytes")),
            _ => n + t,
        }
    })
}

/// The bytes [`vr`] reads back as `r`.
fn put_vr<M: Model>(out: &mut Vec<u8>, r: u32) {
    let n = M::variables().len() as u32;
    assert!(n < 252, "a table of fewer than 252 variables");
    // the smallest tag at or above n with the wanted remainder mod 4
    let tag = |rem: u32| (n..256).find(|t| t % 4 == rem).expect("a tag") as u8;
    if r < n {
        out.push(r as u8);
    } else if r == n {
        out.push(tag(0));
    } else if r == u32::MAX {
        out.push(tag(1));
    } else {
        out.push(tag(2));
        out.extend(r.to_le_bytes());
    }
}

fn vr_count(u: &mut Unstructured) -> arbitrary::Result<usize> {
    let t = byte(u)?;
    Ok(if t == 255 { HUGE_NVR } else { t as usize % 6 })
}

const CATEGORIES: [&str; 7] =
    ["logEvents", "logStatusWarning", "logStatusError", "logStatusFatal", "logAll", "", "%s%n%s"];

impl Op {
    /// The next operation decoded from `u`.
    pub fn decode<M: Model>(u: &mut Unstructured) -> arbitrary::Result<Op> {
        let tag = byte(u)? % N_OPS;
        Ok(match tag {
            0 => {
                let flags = byte(u)?;
                let tolerance = if flags & 1 != 0 { Some(float(u, 1e-6)?) } else { None };
                let start = float(u, 1.0)?;
                let stop = if flags & 2 != 0 { Some(float(u, 10.0)?) } else { None };
                Op::Setup { tolerance, start, stop }
            }
            1 => Op::EnterInit,
            2 => Op::ExitInit,
            3 => Op::Terminate,
            4 => Op::Reset,
            5 => {
                let ty = var_type(byte(u)?);
                let n = vr_count(u)?;
                let mut vrs = Vec::with_capacity(n);
                let mut values = Vec::with_capacity(n);
                for i in 0..n {
                    // a huge nvr repeats the first pair
                    if i < 6 {
                        let r = vr::<M>(u)?;
                        vrs.push(r);
                        values.push(float(u, start_of::<M>(r))?);
                    } else {
                        vrs.push(vrs[i % 6.min(vrs.len())]);
                        values.push(values[i % 6.min(values.len())]);
                    }
                }
                Op::Set { ty, vrs, values }
            }
            6 => {
                let ty = var_type(byte(u)?);
                let n = vr_count(u)?;
                let mut vrs = Vec::with_capacity(n);
                for i in 0..n {
                    let r = if i < 6 { vr::<M>(u)? } else { vrs[i % 6] };
                    vrs.push(r);
                }
                Op::Get { ty, vrs }
            }
            7 => Op::NullArrays { n: byte(u)? as usize },
            8 | 9 => {
                let at = match byte(u)? % 4 {
                    0 | 1 => At::Now,
                    2 => At::NowPlus(float(u, 1e-9)?),
                    _ => At::Exactly(float(u, 1.0)?),
                };
                Op::DoStep { at, h: float(u, 1e-3)? }
            }
            10 => Op::Status { kind: byte(u)? % 6 },
            11 => {
                let flags = byte(u)?;
                let n = (flags >> 1) as usize % 4;
                let mut categories = Vec::with_capacity(n);
                for _ in 0..n {
                    categories.push(CATEGORIES[byte(u)? as usize % CATEGORIES.len()].to_string());
                }
                Op::DebugLogging { on: flags & 1 != 0, categories }
            }
            12 => Op::SaveState,
            13 => {
                let s = byte(u)?;
                match s % 2 {
                    0 => Op::SetState { slot: s / 2 },
                    _ => Op::FreeState { slot: s / 2 },
                }
            }
            14 => {
                let flags = byte(u)?;
                let n = (flags >> 2) as usize % 8;
                let mut edits = Vec::with_capacity(n);
                for _ in 0..n {
                    let p = u.bytes(2)?;
                    edits.push((u16::from_le_bytes([p[0], p[1]]), byte(u)?));
                }
                Op::Restore { slot: flags & 3, edits, reframe: flags & 0x80 == 0 }
            }
            _ => Op::FreeAndInstantiate { right_guid: byte(u)? % 4 != 0 },
        })
    }

    /// The bytes [`Op::decode`] reads back as this operation (for the seed corpus).
    pub fn encode<M: Model>(&self, out: &mut Vec<u8>) {
        match self {
            Op::Setup { tolerance, start, stop } => {
                out.extend([0, tolerance.is_some() as u8 | (stop.is_some() as u8) << 1]);
                if let Some(t) = tolerance {
                    put_float(out, *t);
                }
                put_float(out, *start);
                if let Some(s) = stop {
                    put_float(out, *s);
                }
            }
            Op::EnterInit => out.push(1),
            Op::ExitInit => out.push(2),
            Op::Terminate => out.push(3),
            Op::Reset => out.push(4),
            Op::Set { ty, vrs, values } => {
                assert!(vrs.len() < 6 && vrs.len() == values.len(), "encodable sets have at most 5 values");
                out.extend([5, type_tag(*ty), vrs.len() as u8]);
                for (r, x) in vrs.iter().zip(values) {
                    put_vr::<M>(out, *r);
                    put_float(out, *x);
                }
            }
            Op::Get { ty, vrs } => {
                assert!(vrs.len() < 6, "encodable gets have at most 5 value references");
                out.extend([6, type_tag(*ty), vrs.len() as u8]);
                for r in vrs {
                    put_vr::<M>(out, *r);
                }
            }
            Op::NullArrays { n } => out.extend([7, *n as u8]),
            Op::DoStep { at, h } => {
                out.push(8);
                match at {
                    At::Now => out.push(0),
                    At::NowPlus(d) => {
                        out.push(2);
                        put_float(out, *d);
                    }
                    At::Exactly(t) => {
                        out.push(3);
                        put_float(out, *t);
                    }
                }
                put_float(out, *h);
            }
            Op::Status { kind } => out.extend([10, *kind]),
            Op::DebugLogging { on, categories } => {
                out.extend([11, *on as u8 | (categories.len() as u8) << 1]);
                for c in categories {
                    out.push(CATEGORIES.iter().position(|k| k == c).expect("a known category") as u8);
                }
            }
            Op::SaveState => out.push(12),
            Op::SetState { slot } => out.extend([13, slot * 2]),
            Op::FreeState { slot } => out.extend([13, slot * 2 + 1]),
            Op::Restore { slot, edits, reframe } => {
                out.extend([14, slot & 3 | (edits.len() as u8) << 2 | if *reframe { 0 } else { 0x80 }]);
                for (p, x) in edits {
                    out.extend(p.to_le_bytes());
                    out.push(*x);
                }
            }
            Op::FreeAndInstantiate { right_guid } => out.extend([15, if *right_guid { 1 } else { 0 }]),
        }
    }
}

/// The operations of one input (at most [`MAX_OPS`]; a truncated last one is dropped).
pub fn decode_ops<M: Model>(data: &[u8]) -> Vec<Op> {
    let mut u = Unstructured::new(data);
    let mut ops = Vec::new();
    while ops.len() < MAX_OPS && !u.is_empty() {
        match Op::decode::<M>(&mut u) {
            Ok(op) => ops.push(op),
            Err(_) => break,
        }
    }
    ops
}

/// The bytes of a call sequence.
pub fn encode_ops<M: Model>(ops: &[Op]) -> Vec<u8> {
    let mut out = Vec::new();
    for op in ops {
        op.encode::<M>(&mut out);
    }
    out
}

/// The `calls_*` targets: a fresh instance, then the decoded operations.
pub fn run_calls<M: Model>(data: &[u8], limits: Limits) {
    let mut host = Host::<M>::new(limits);
    for op in decode_ops::<M>(data) {
        if host.exhausted() {
            break;
        }
        host.run(&op);
    }
    host.free_all();
}

// ---- the deserialize target ---------------------------------------------------------------

/// Step sizes of the steps after a restored state.
const STEPS: [f64; 8] = [1e-3, 0.5e-3, 1.7e-3, 1e-2, 0.1, 1.0, 1e-6, 3.3];

/// Bytes of the deserialize target's input before the payload.
pub const STATE_HEAD: usize = 3;

/// The `deserialize_state` target for model `M`: `data` is `[steps, step size, flags]` and a
/// state payload; the payload is framed with this model's header, length and CRC-32 and
/// restored into an initialized instance (set up at t = 0, with stopTime 10 s if flags bit 0),
/// then up to 4 steps are taken and every value is checked.
pub fn run_deserialize<M: Model>(data: &[u8], limits: Limits) {
    if data.len() < STATE_HEAD {
        return;
    }
    let (ctl, payload) = data.split_at(STATE_HEAD);
    let stop = (ctl[2] & 1 != 0).then_some(M::info().default_stop);
    let mut host = Host::<M>::initialized(limits, M::info().default_start, stop);
    let Some(own) = host.snapshot() else { panic!("an initialized instance gives no state") };
    let (head, _) = split_frame(&own).expect("the FMU's own frame");
    let bytes = frame(head, payload);
    if host.restore(&bytes) != OK {
        // refused: the instance is unchanged and steps on
        assert_eq!(host.do_step(host.time, 1e-3), OK, "a step after a refused state");
        return;
    }
    let h = STEPS[ctl[1] as usize % STEPS.len()];
    for _ in 0..ctl[0] % 5 {
        if host.exhausted() {
            break;
        }
        let t = host.status_time().unwrap_or(host.time);
        if host.do_step(t, h) != OK {
            break;
        }
    }
    host.free_all();
}

/// A deserialize-target input from a real serialized state of `M`.
pub fn deserialize_input(steps: u8, step: u8, flags: u8, state: &[u8]) -> Vec<u8> {
    let (_, payload) = split_frame(state).expect("a serialized state");
    let mut v = vec![steps, step, flags];
    v.extend_from_slice(payload);
    v
}

// ---- the seed corpus ----------------------------------------------------------------------

/// The value reference of variable `name` of `M`.
pub fn vr_of<M: Model>(name: &str) -> u32 {
    M::variables().iter().position(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")) as u32
}

/// Real serialized states of `M`: initialization mode, after 0, 1, 10 and 300 steps of 1 ms
/// with `inputs` set (names and values), terminated, and with a stopTime.
fn real_states<M: Model>(inputs: &[(&str, f64)]) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let (vrs, vals): (Vec<u32>, Vec<f64>) = inputs.iter().map(|&(n, x)| (vr_of::<M>(n), x)).unzip();
    let mut h = Host::<M>::new(Limits::NONE);
    h.run(&Op::Setup { tolerance: None, start: 0.0, stop: None });
    h.run(&Op::EnterInit);
    h.run(&Op::Set { ty: VarType::Real, vrs: vrs.clone(), values: vals.clone() });
    out.push(("init".to_string(), h.snapshot().expect("a state in initialization mode")));
    h.run(&Op::ExitInit);
    let mut t = 0.0;
    for (n, name) in [(0, "step0"), (1, "step1"), (9, "step10"), (290, "step300")] {
        for _ in 0..n {
            assert_eq!(h.do_step(t, 1e-3), OK, "seed run at t = {t}");
            t += 1e-3;
        }
        out.push((name.to_string(), h.snapshot().expect("a state")));
    }
    h.run(&Op::Terminate);
    out.push(("terminated".to_string(), h.snapshot().expect("a state")));
    let mut h = Host::<M>::initialized(Limits::NONE, 0.0, Some(0.0105));
    h.run(&Op::Set { ty: VarType::Real, vrs, values: vals });
    for k in 0..10 {
        assert_eq!(h.do_step(k as f64 * 1e-3, 1e-3), OK);
    }
    assert_eq!(h.do_step(0.01, 0.5e-3), OK);
    out.push(("at_stop".to_string(), h.snapshot().expect("a state")));
    out
}

/// Call sequences of a host: a whole run with saved and restored states, retuning and
/// terminating; calls out of state and with bad arguments; an edited state.
fn sequences<M: Model>(input: &str, output: &str, param: &str) -> Vec<(String, Vec<u8>)> {
    let (i, o, p) = (vr_of::<M>(input), vr_of::<M>(output), vr_of::<M>(param));
    let start = start_of::<M>(i);
    let steps = |n: usize| vec![Op::DoStep { at: At::Now, h: 1e-3 }; n];
    let mut run = vec![
        Op::Setup { tolerance: None, start: 0.0, stop: Some(10.0) },
        Op::EnterInit,
        Op::Set { ty: VarType::Real, vrs: vec![i], values: vec![start * 1.01] },
        Op::Get { ty: VarType::Real, vrs: vec![o, i, p] },
        Op::ExitInit,
    ];
    run.extend(steps(5));
    run.extend([Op::SaveState, Op::Set { ty: VarType::Real, vrs: vec![i], values: vec![start * 0.9] }]);
    run.extend(steps(5));
    run.extend([
        Op::Get { ty: VarType::Real, vrs: vec![o] },
        Op::SetState { slot: 0 },
        Op::Restore { slot: 0, edits: vec![], reframe: true },
        Op::DoStep { at: At::Now, h: 0.5e-3 },
        Op::SaveState,
        Op::FreeState { slot: 0 },
        Op::Terminate,
        Op::Get { ty: VarType::Real, vrs: vec![o] },
        Op::Reset,
    ]);
    let mut bad = vec![
        Op::DoStep { at: At::Now, h: 1e-3 },
        Op::ExitInit,
        Op::Get { ty: VarType::Real, vrs: vec![o] },
        Op::Setup { tolerance: Some(f64::NAN), start: f64::INFINITY, stop: Some(-1.0) },
        Op::Setup { tolerance: Some(1e-6), start: 1e6, stop: None },
        Op::EnterInit,
        Op::Set { ty: VarType::Real, vrs: vec![p], values: vec![f64::NAN] },
        Op::Set { ty: VarType::Integer, vrs: vec![i, 9999], values: vec![1.0, 2.0] },
        Op::Set { ty: VarType::String, vrs: vec![0], values: vec![1.0] },
        Op::Get { ty: VarType::Boolean, vrs: vec![u32::MAX, 7] },
        Op::NullArrays { n: 3 },
        Op::ExitInit,
        Op::Status { kind: 0 },
        Op::Status { kind: 2 },
        Op::DoStep { at: At::NowPlus(1e-3), h: 1e-3 },
        Op::DoStep { at: At::Now, h: -1.0 },
        Op::DoStep { at: At::Now, h: 1e9 },
        Op::DoStep { at: At::Exactly(f64::NAN), h: 1e-3 },
        Op::DebugLogging { on: true, categories: vec!["logAll".into(), "%s%n%s".into()] },
        Op::DebugLogging { on: true, categories: vec!["logEvents".into()] },
        Op::DoStep { at: At::Now, h: 1e-3 },
        Op::SaveState,
        Op::Set { ty: VarType::Real, vrs: vec![p], values: vec![start_of::<M>(p) * 0.5] },
        Op::SaveState,
        Op::FreeAndInstantiate { right_guid: false },
        Op::SetState { slot: 0 },
    ];
    bad.extend(steps(2));
    let edited = vec![
        Op::Setup { tolerance: None, start: 0.0, stop: None },
        Op::EnterInit,
        Op::ExitInit,
        Op::DoStep { at: At::Now, h: 2e-3 },
        Op::SaveState,
        Op::Restore { slot: 0, edits: vec![(20, 0x40), (300, 1)], reframe: true },
        Op::Restore { slot: 0, edits: vec![(17, 0xff)], reframe: false },
        Op::DoStep { at: At::Now, h: 1e-3 },
    ];
    vec![
        ("run".into(), encode_ops::<M>(&run)),
        ("bad_calls".into(), encode_ops::<M>(&bad)),
        ("edited_state".into(), encode_ops::<M>(&edited)),
    ]
}

/// The seed corpus: `(target, name, input)`. Generated, not committed: `scripts/fuzz` writes
/// it through the regression test `seed_corpus_replays_clean` (crates/fmi/tests/fuzz_regressions.rs).
pub fn seeds() -> Vec<(&'static str, String, Vec<u8>)> {
    use webtension_fmi::models::controller::TensionController;
    use webtension_fmi::models::plant::WebPlant;
    let mut out = Vec::new();
    let plant = real_states::<WebPlant>(&[("u_u", 2.0), ("u_r", 0.7)]);
    let ctrl = real_states::<TensionController>(&[("omega_u", 5.0), ("omega_r", 14.0), ("theta_u", -20.0)]);
    for (sel, states) in [(0u8, plant), (1u8, ctrl)] {
        let model = ["plant", "controller"][sel as usize];
        for (name, state) in states {
            let mut input = vec![sel];
            input.extend(deserialize_input(3, 0, (name == "at_stop") as u8, &state));
            out.push(("deserialize_state", format!("{model}_{name}"), input));
        }
    }
    for (name, input) in sequences::<WebPlant>("u_u", "tension", "b_u") {
        out.push(("calls_plant", name, input));
    }
    for (name, input) in sequences::<TensionController>("tension_meas", "u_u", "u_max") {
        out.push(("calls_controller", name, input));
    }
    out
}
