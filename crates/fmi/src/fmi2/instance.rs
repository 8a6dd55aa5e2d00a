//! One FMU instance: the FMI 2.0 Co-Simulation state machine, checked get/set, logging
//! through the host's callback, and FMU-state save/restore/serialization.
//!
//! Everything here is safe Rust on an `Instance<M>`; the C ABI in [`super::abi`] only
//! converts pointers and catches panics.

use super::modeldesc;
use super::vars::{check_bounds, check_range, Causality, SetPhase, Value, Values, VarDef, VarType};
use super::{Category, Events, Model, ModelError, Status};
use fmi_sys::fmi2 as sys;
use serde::{Deserialize, Serialize};
use std::ffi::CString;

/// The states of the FMI 2.0 Co-Simulation state machine (FMI 2.0 §4.2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode,
    /// Ready for `fmi2DoStep`.
    StepComplete,
    /// After `fmi2Terminate`.
    Terminated,
    /// After a failed `fmi2DoStep`: values may be read, the instance reset or freed.
    Error,
    /// After an internal error: only `fmi2FreeInstance` is allowed.
    Fatal,
}

impl Phase {
    /// The state's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Instantiated => "Instantiated",
            Phase::InitializationMode => "InitializationMode",
            Phase::StepComplete => "StepComplete",
            Phase::Terminated => "Terminated",
            Phase::Error => "Error",
            Phase::Fatal => "Fatal",
        }
    }
}

/// The host's logger and the enabled categories.
pub(crate) struct Logger {
    callback: sys::fmi2CallbackLogger,
    env: sys::fmi2ComponentEnvironment,
    instance_name: CString,
    logging_on: bool,
    enabled: [bool; 5],
}

impl Logger {
    /// The logger of `fmi2Instantiate`'s arguments.
    pub(crate) fn new(
        callback: sys::fmi2CallbackLogger,
        env: sys::fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Logger {
        Logger {
            callback,
            env,
            instance_name: CString::new(instance_name.replace('\0', " ")).unwrap_or_default(),
            logging_on,
            enabled: [logging_on; 5],
        }
    }

    /// Sends one message. Errors, fatal errors and warnings are always reported (a host that
    /// sees `fmi2Error` must be able to learn why); events and call traces only when
    /// `loggingOn` and their category is enabled.
    pub(crate) fn log(&self, status: Status, cat: Category, msg: &str) {
        let always = matches!(cat, Category::Error | Category::Fatal | Category::Warning);
        if !(always || self.wants(cat)) {
            return;
        }
        let Some(cb) = self.callback else { return };
        // The message is passed as the printf format (hosts such as FMPy do not expand the
        // varargs), so a literal '%' must be doubled; NULs cannot cross a C string.
        let text = msg.replace('%', "%%").replace('\0', " ");
        let (Ok(cmsg), Ok(ccat)) = (CString::new(text), CString::new(cat.name())) else { return };
        // SAFETY: the callback is the host's fmi2CallbackLogger, called with valid C strings
        // that outlive the call, as FMI 2.0 §2.1.5 specifies.
        unsafe { cb(self.env, self.instance_name.as_ptr(), status as sys::fmi2Status, ccat.as_ptr(), cmsg.as_ptr()) };
    }

    /// Whether messages of `cat` reach the host (errors and warnings always do).
    pub(crate) fn wants(&self, cat: Category) -> bool {
        self.logging_on && self.enabled[cat.index()]
    }
}

/// An instance's data: everything `fmi2GetFMUstate` captures (all but the host's callbacks).
#[derive(Clone, Debug)]
pub(crate) struct InstanceData<M: Model> {
    phase: Phase,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    values: Values,
    model: Option<M>,
    outputs_stale: bool,
}

impl<M: Model> InstanceData<M> {
    /// The data of a freshly instantiated (or reset) instance: start values, default start time.
    fn fresh() -> Self {
        let info = M::info();
        InstanceData {
            phase: Phase::Instantiated,
            time: info.default_start,
            start_time: info.default_start,
            stop_time: None,
            values: Values::from_table(M::variables()),
            model: None,
            outputs_stale: true,
        }
    }
}

/// What `fmi2SerializeFMUstate` writes: the instance data with the model's dynamic state in
/// place of the model (which is rebuilt, checked, from the values).
#[derive(Serialize, Deserialize)]
#[serde(bound = "M: Model")]
struct Serialized<M: Model> {
    phase: Phase,
    time: f64,
    start_time: f64,
    stop_time: Option<f64>,
    values: Values,
    model: Option<M::State>,
}

const STATE_MAGIC: &[u8; 8] = b"WEBTFMU\x03";

/// Relative tolerance (of the step) for comparing the host's communication point with the
/// instance's time; the absolute floor is a few units in the last place of the time.
pub(crate) const TIME_STEP_RTOL: f64 = 1e-6;
/// Units in the last place of the time that a communication point may differ by.
pub(crate) const TIME_ULPS: f64 = 4.0;

/// What the checks of each call need to know of one variable, taken out of the table once,
/// when the instance is made (a compact row per value reference).
#[derive(Clone, Copy, Debug)]
struct VarInfo {
    ty: VarType,
    /// Whether the host may set it before, during and after initialization ([`SetPhase`]).
    settable: [bool; 3],
    /// A parameter: a change between steps retunes the model.
    parameter: bool,
    /// An output or calculated parameter: computed by the model, checked after each
    /// computation (so that a NaN, an infinity or a negative tension never reaches the host
    /// with `fmi2OK`).
    computed: bool,
    /// The bounds (an absent one is ±∞).
    min: f64,
    max: f64,
}

impl VarInfo {
    fn of(d: &VarDef) -> VarInfo {
        VarInfo {
            ty: d.ty,
            settable: [SetPhase::BeforeInit, SetPhase::Init, SetPhase::Stepping].map(|p| d.settable(p)),
            parameter: d.causality == Causality::Parameter,
            computed: matches!(d.causality, Causality::Output | Causality::CalculatedParameter),
            min: d.min.unwrap_or(f64::NEG_INFINITY),
            max: d.max.unwrap_or(f64::INFINITY),
        }
    }
}

fn phase_index(p: SetPhase) -> usize {
    match p {
        SetPhase::BeforeInit => 0,
        SetPhase::Init => 1,
        SetPhase::Stepping => 2,
    }
}

/// The distance between `t` and the next larger double.
fn ulp(t: f64) -> f64 {
    let a = t.abs();
    if a == 0.0 {
        f64::MIN_POSITIVE
    } else {
        f64::from_bits(a.to_bits() + 1) - a
    }
}

/// A serialized FMU state: magic, GUID length (u32 LE), GUID, payload length (u64 LE), CRC-32 of
/// the payload (u32 LE), payload (postcard).
pub(crate) fn frame_state(guid: &str, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(payload.len() + 64);
    out.extend_from_slice(STATE_MAGIC);
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// A serialized state of `M` with any content but a valid frame (tests of hostile states).
#[cfg(test)]
pub(crate) fn craft_state<M: Model>(
    phase: Phase,
    time: f64,
    start_time: f64,
    values: Values,
    model: Option<M::State>,
) -> Vec<u8> {
    let ser = Serialized::<M> { phase, time, start_time, stop_time: None, values, model };
    let guid = modeldesc::guid(M::info(), M::variables()).expect("a valid table");
    frame_state(&guid, &postcard::to_stdvec(&ser).expect("encodable"))
}

/// One instance of model `M`. `#[repr(C)]` with the magic first, so the ABI can check a
/// handle by reading one `u64` before it uses the rest.
#[repr(C)]
pub struct Instance<M: Model> {
    magic: u64,
    logger: Logger,
    live: InstanceData<M>,
    /// FMU states handed out to the host and not yet freed; the host's handle is the address
    /// of the boxed data, compared (never dereferenced) to find it.
    saved: Vec<Box<InstanceData<M>>>,
    guid: String,
    /// One row per value reference: what the checks need, prepared once.
    info: Box<[VarInfo]>,
    /// The values the model computes (outputs, calculated parameters; not Strings), as runs
    /// of consecutive value references `(first, len)`.
    computed: Box<[(usize, usize)]>,
    /// Their bounds, one after the other in the order of `computed`.
    lo: Box<[f64]>,
    hi: Box<[f64]>,
    /// The computed values an output refresh replaces (in the order of `computed`), kept so
    /// that outputs that fail their check are never shown; allocated once, reused every step.
    backup: Box<[f64]>,
}

/// An FMU-state handle as the host holds it.
pub(crate) type StateHandle = sys::fmi2FMUstate;

impl<M: Model> Instance<M> {
    /// `fmi2Instantiate` minus the pointer handling: checks the GUID and the FMU type.
    pub(crate) fn new(logger: Logger, fmu_type: sys::fmi2Type, guid: &str) -> Result<Self, (Logger, String)> {
        let info = M::info();
        let own = match modeldesc::guid(info, M::variables()) {
            Ok(g) => g,
            Err(e) => return Err((logger, format!("fmi2Instantiate: invalid variable table: {e}"))),
        };
        if fmu_type != sys::fmi2Type_fmi2CoSimulation {
            return Err((
                logger,
                format!(
                    "fmi2Instantiate: {} supports only fmi2CoSimulation (fmuType {fmu_type} requested)",
                    info.model_identifier
                ),
            ));
        }
        if guid != own {
            return Err((
                logger,
                format!(
                    "fmi2Instantiate: GUID {guid} does not match {own} of this {} binary (modelDescription.xml from another build?)",
                    info.model_identifier
                ),
            ));
        }
        let info: Box<[VarInfo]> = M::variables().iter().map(VarInfo::of).collect();
        let mut computed: Vec<(usize, usize)> = Vec::new();
        for (vr, _) in info.iter().enumerate().filter(|(_, i)| i.computed && i.ty != VarType::String) {
            match computed.last_mut() {
                Some((first, len)) if *first + *len == vr => *len += 1,
                _ => computed.push((vr, 1)),
            }
        }
        let each = || computed.iter().flat_map(|&(first, len)| first..first + len);
        let lo = each().map(|vr| info[vr].min).collect();
        let hi = each().map(|vr| info[vr].max).collect();
        let backup = vec![0.0; each().count()].into_boxed_slice();
        Ok(Instance {
            magic: M::MAGIC,
            logger,
            live: InstanceData::fresh(),
            saved: Vec::new(),
            guid: own,
            info,
            computed: computed.into_boxed_slice(),
            lo,
            hi,
            backup,
        })
    }

    /// Marks the instance as dead (just before it is freed), so a stale handle to memory that
    /// was not reused is refused.
    pub(crate) fn invalidate(&mut self) {
        self.magic = 0;
    }

    pub(crate) fn phase(&self) -> Phase {
        self.live.phase
    }

    pub(crate) fn logger(&self) -> &Logger {
        &self.logger
    }

    /// Marks the instance unusable after an internal error.
    pub(crate) fn set_fatal(&mut self) {
        self.live.phase = Phase::Fatal;
    }

    fn vars() -> &'static [VarDef] {
        M::variables()
    }

    /// Logs an error and returns `Status::Error`.
    pub(crate) fn error(&self, msg: impl AsRef<str>) -> Status {
        self.logger.log(Status::Error, Category::Error, msg.as_ref());
        Status::Error
    }

    /// Logs a model's refusal with its status and returns that status.
    fn refuse(&self, e: &ModelError, context: &str) -> Status {
        let cat = match e.status {
            Status::Fatal => Category::Fatal,
            Status::Discard | Status::Warning => Category::Warning,
            _ => Category::Error,
        };
        self.logger.log(e.status, cat, &format!("{context}: {}", e.message));
        e.status
    }

    /// Logs the call under `logAll`.
    pub(crate) fn trace(&self, f: impl FnOnce() -> String) {
        if self.logger.wants(Category::All) {
            self.logger.log(Status::Ok, Category::All, &f());
        }
    }

    /// Returns `Err(Status::Error)` (logged) unless the instance is in one of `allowed`.
    #[inline]
    pub(crate) fn require(&self, func: &str, allowed: &[Phase]) -> Result<(), Status> {
        if allowed.contains(&self.live.phase) {
            Ok(())
        } else {
            Err(self.not_allowed(func, allowed))
        }
    }

    #[cold]
    fn not_allowed(&self, func: &str, allowed: &[Phase]) -> Status {
        let names: Vec<&str> = allowed.iter().map(|p| p.name()).collect();
        self.error(format!(
            "{func}: not allowed in state {} (allowed in: {})",
            self.live.phase.name(),
            names.join(", ")
        ))
    }

    pub(crate) fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        if categories.is_empty() {
            self.logger.enabled = [on; 5];
        } else {
            // FMI 2.0 §2.1.5: with loggingOn and categories, only those categories are logged;
            // with loggingOff, those are switched off
            let mut enabled = if on { [false; 5] } else { self.logger.enabled };
            for c in categories {
                match Category::ALL.iter().find(|k| k.name() == c) {
                    Some(k) => enabled[k.index()] = on,
                    None => {
                        let names: Vec<&str> = Category::ALL.iter().map(|k| k.name()).collect();
                        return self.error(format!(
                            "fmi2SetDebugLogging: unknown log category \"{c}\" (known: {})",
                            names.join(", ")
                        ));
                    }
                }
            }
            self.logger.enabled = enabled;
        }
        self.logger.logging_on = on || self.logger.enabled.iter().any(|&e| e);
        Status::Ok
    }

    pub(crate) fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        if let Err(s) = self.require("fmi2SetupExperiment", &[Phase::Instantiated]) {
            return s;
        }
        if !start.is_finite() {
            return self.error(format!("fmi2SetupExperiment: startTime = {start} is not finite"));
        }
        // Both models integrate with fixed steps and use no tolerance. A defined tolerance of 0 is
        // accepted: OMSimulator passes toleranceDefined = fmi2True with 0 when a system sets none.
        if let Some(t) = tolerance {
            if !(t.is_finite() && t >= 0.0) {
                return self.error(format!("fmi2SetupExperiment: tolerance = {t} must be finite and >= 0"));
            }
        }
        if let Some(s) = stop {
            if !s.is_finite() || s < start {
                return self
                    .error(format!("fmi2SetupExperiment: stopTime = {s} must be finite and >= startTime = {start}"));
            }
        }
        self.live.start_time = start;
        self.live.time = start;
        self.live.stop_time = stop;
        Status::Ok
    }

    pub(crate) fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.require("fmi2EnterInitializationMode", &[Phase::Instantiated]) {
            return s;
        }
        self.live.phase = Phase::InitializationMode;
        self.live.outputs_stale = true;
        Status::Ok
    }

    pub(crate) fn exit_initialization_mode(&mut self) -> Status {
        const FUNC: &str = "fmi2ExitInitializationMode";
        if let Err(s) = self.require(FUNC, &[Phase::InitializationMode]) {
            return s;
        }
        match M::setup(&self.live.values, self.live.start_time) {
            Ok(m) => {
                self.live.model = Some(m);
                self.live.phase = Phase::StepComplete;
                self.live.time = self.live.start_time;
                self.live.outputs_stale = true;
                if let Err(e) = self.refresh_outputs() {
                    self.live.model = None;
                    self.live.phase = Phase::InitializationMode;
                    return self.refuse(&e, FUNC);
                }
                let name = M::info().model_identifier;
                self.logger.log(
                    Status::Ok,
                    Category::Events,
                    &format!("{name} initialized at t = {} s", self.live.time),
                );
                Status::Ok
            }
            Err(e) => self.refuse(&e, FUNC),
        }
    }

    pub(crate) fn terminate(&mut self) -> Status {
        if let Err(s) = self.require("fmi2Terminate", &[Phase::StepComplete]) {
            return s;
        }
        self.live.phase = Phase::Terminated;
        Status::Ok
    }

    pub(crate) fn reset(&mut self) -> Status {
        if let Err(s) = self.require(
            "fmi2Reset",
            &[Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete, Phase::Terminated, Phase::Error],
        ) {
            return s;
        }
        self.live = InstanceData::fresh();
        Status::Ok
    }

    /// Recomputes the outputs if inputs or parameters changed since they were computed.
    #[inline]
    fn refresh_outputs(&mut self) -> Result<(), ModelError> {
        if self.live.outputs_stale {
            self.recompute_outputs()
        } else {
            Ok(())
        }
    }

    #[inline(never)]
    fn recompute_outputs(&mut self) -> Result<(), ModelError> {
        let d = &mut self.live;
        // Computed in place, with the values they replace kept aside (no allocation per step):
        // outputs that fail their check are put back, so they are never shown (nor end up in a
        // saved state).
        let mut at = 0;
        for &(first, len) in self.computed.iter() {
            self.backup[at..at + len].copy_from_slice(d.values.nums(first, len));
            at += len;
        }
        let computed = match d.phase {
            // Outputs during initialization: from a model set up with the current values.
            Phase::InitializationMode => {
                M::setup(&d.values, d.start_time).and_then(|m| m.outputs(&mut d.values, d.start_time))
            }
            _ => match d.model.as_ref() {
                Some(m) => m.outputs(&mut d.values, d.time),
                None => Ok(()),
            },
        };
        let mut bad = None;
        if computed.is_ok() {
            let mut at = 0;
            for &(first, len) in self.computed.iter() {
                let xs = d.values.nums(first, len);
                let (lo, hi) = (&self.lo[at..at + len], &self.hi[at..at + len]);
                // every value finite and within its bounds (NaN fails each comparison)
                let fine = xs
                    .iter()
                    .zip(lo.iter().zip(hi))
                    .fold(true, |ok, (&x, (&l, &h))| ok & (x.is_finite() & (x >= l) & (x <= h)));
                if !fine {
                    bad = Some((first, len));
                    break;
                }
                at += len;
            }
            if bad.is_none() {
                d.outputs_stale = false;
                return Ok(());
            }
        }
        let e = match (computed, bad) {
            (Err(e), _) => e,
            (Ok(()), Some((first, len))) => Self::invalid_output(&d.values, first, len),
            (Ok(()), None) => unreachable!("returned above"),
        };
        let mut at = 0;
        for &(first, len) in self.computed.iter() {
            d.values.nums_mut(first, len).copy_from_slice(&self.backup[at..at + len]);
            at += len;
        }
        Err(e)
    }

    /// The error of a computed value out of its bounds in the run `(first, len)`.
    #[cold]
    fn invalid_output(values: &Values, first: usize, len: usize) -> ModelError {
        for vr in first..first + len {
            let d = &Self::vars()[vr];
            if let Err(e) = check_bounds(d, values.num(vr).unwrap_or(f64::NAN)) {
                return ModelError::error(format!("the model computed an invalid output: {}", e.describe(d)));
            }
        }
        ModelError::error("the model computed an invalid output")
    }

    /// The index of `vr` if it is a variable of type `ty`; else `fmi2Error`, logged.
    #[inline]
    fn check_vr(&self, func: &str, vr: u32, ty: VarType) -> Result<usize, Status> {
        match self.info.get(vr as usize) {
            Some(i) if i.ty == ty => Ok(vr as usize),
            _ => Err(self.vr_error(func, vr, ty)),
        }
    }

    #[cold]
    fn vr_error(&self, func: &str, vr: u32, ty: VarType) -> Status {
        let vars = Self::vars();
        let model = M::info().model_identifier;
        match vars.get(vr as usize) {
            None => self.error(format!("{func}: unknown value reference {vr} ({model} has 0..{})", vars.len() - 1)),
            Some(v) => self.error(format!(
                "{func}: value reference {vr} is the {} variable \"{}\", not a {} variable",
                v.ty.as_str(),
                v.name,
                ty.as_str()
            )),
        }
    }

    /// `fmi2Get{Real,Integer,Boolean,String}`: reads `vrs` into `out` via `read` (of the
    /// value's slot, [`Values`]).
    pub(crate) fn get<T>(
        &mut self,
        func: &str,
        ty: VarType,
        vrs: &[u32],
        out: &mut [T],
        read: impl Fn(f64) -> T,
    ) -> Status {
        if let Err(s) =
            self.require(func, &[Phase::InitializationMode, Phase::StepComplete, Phase::Terminated, Phase::Error])
        {
            return s;
        }
        // one pass: check, bring the outputs up to date when the first one is asked for, read
        // (on an error the host's array is left undefined, as FMI 2.0 §2.1.7 allows)
        for (o, &vr) in out.iter_mut().zip(vrs) {
            let i = match self.check_vr(func, vr, ty) {
                Ok(i) => i,
                Err(s) => return s,
            };
            if self.info[i].computed && self.live.outputs_stale {
                if let Err(e) = self.recompute_outputs() {
                    return self.refuse(&e, &format!("{func}: cannot compute the outputs"));
                }
            }
            // the host's arrays hold as many elements as value references (FMI 2.0 §2.1.7)
            if let Some(x) = self.live.values.num(i) {
                *o = read(x);
            }
        }
        Status::Ok
    }

    /// `fmi2Set{Real,Integer,Boolean,String}`: all values are checked before any is written,
    /// so a rejected call changes nothing. Tunable parameters set between steps are handed to
    /// the model ([`Model::retune`]) before they are kept. `wrap` turns a host value into a
    /// [`Value`]; nothing is allocated unless the call fails or retunes the model.
    pub(crate) fn set<T>(
        &mut self,
        func: &str,
        ty: VarType,
        vrs: &[u32],
        vals: &[T],
        wrap: impl Fn(&T) -> Value,
    ) -> Status {
        let phase = match self.live.phase {
            Phase::Instantiated => SetPhase::BeforeInit,
            Phase::InitializationMode => SetPhase::Init,
            Phase::StepComplete => SetPhase::Stepping,
            _ => {
                let _ = self.require(func, &[Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete]);
                return Status::Error;
            }
        };
        let mut retune = false;
        for (&vr, val) in vrs.iter().zip(vals) {
            let i = match self.check_vr(func, vr, ty) {
                Ok(i) => i,
                Err(s) => return s,
            };
            let info = self.info[i];
            if !info.settable[phase_index(phase)] {
                let v = &Self::vars()[i];
                return self.error(format!(
                    "{func}: \"{}\" (causality {}, variability {}) cannot be set in state {}",
                    v.name,
                    v.causality.as_str(),
                    v.variability.as_str(),
                    self.live.phase.name()
                ));
            }
            let x = match wrap(val) {
                Value::Real(x) => Some(x),
                Value::Integer(i) => Some(f64::from(i)),
                _ => None,
            };
            if let Some(x) = x {
                if let Err(e) = check_range(x, info.min, info.max) {
                    return self.error(format!("{func}: {}", e.describe(&Self::vars()[i])));
                }
            }
            retune |= phase == SetPhase::Stepping && info.parameter;
        }
        // every value reference was checked above
        if retune {
            let mut values = self.live.values.clone();
            for (&vr, val) in vrs.iter().zip(vals) {
                values.put(vr as usize, wrap(val));
            }
            // (a retune is an occasional call: the copy is fine there)
            let Some(model) = self.live.model.as_ref() else {
                return self.error(format!("{func}: the model was not initialized"));
            };
            let mut model = model.clone();
            if let Err(e) = model.retune(&values) {
                return self.refuse(&e, &format!("{func}: refused"));
            }
            self.live.model = Some(model);
            self.live.values = values;
        } else {
            for (&vr, val) in vrs.iter().zip(vals) {
                match wrap(val) {
                    Value::Real(x) => self.live.values.put_num(vr as usize, x),
                    Value::Integer(i) => self.live.values.put_num(vr as usize, f64::from(i)),
                    Value::Boolean(b) => self.live.values.put_num(vr as usize, f64::from(u8::from(b))),
                    v @ Value::String(_) => self.live.values.put(vr as usize, v),
                }
            }
        }
        self.live.outputs_stale = true;
        Status::Ok
    }

    pub(crate) fn do_step(&mut self, t: f64, h: f64) -> Status {
        const FUNC: &str = "fmi2DoStep";
        if let Err(s) = self.require(FUNC, &[Phase::StepComplete]) {
            return s;
        }
        if !(h.is_finite() && h > 0.0) {
            return self.error(format!("{FUNC}: communicationStepSize = {h} s must be finite and > 0"));
        }
        let now = self.live.time;
        // (a master that sums its steps as the FMU does meets its time exactly)
        if t != now {
            let tol = (TIME_STEP_RTOL * h).max(TIME_ULPS * ulp(now.abs().max(t.abs())));
            if !t.is_finite() || (t - now).abs() > tol {
                return self.error(format!(
                    "{FUNC}: currentCommunicationPoint = {t} s does not match the instance's time {now} s \
                     (tolerance {tol:.3e} s: 1e-6 of the step or 4 ulp of the time)"
                ));
            }
        }
        let end = t + h;
        // after the instance's time, not only after the host's point (which may be a little
        // before it, within the tolerance): the time never stands still or goes back
        if end <= t || end <= now {
            return self.error(format!(
                "{FUNC}: communicationStepSize = {h} s from t = {t} s does not advance the time of the instance, \
                 {now} s (below the resolution {:.3e} s of a double there, or within the tolerance of the \
                 communication point)",
                ulp(t)
            ));
        }
        if let Some(stop) = self.live.stop_time {
            if end > stop + (TIME_STEP_RTOL * h).max(TIME_ULPS * ulp(stop)) {
                return self.error(format!("{FUNC}: step to {end} s goes past stopTime = {stop} s"));
            }
        }
        let d = &mut self.live;
        let Some(model) = d.model.as_mut() else {
            return self.error(format!("{FUNC}: the model was not initialized"));
        };
        if let Err(e) = model.check_step(&d.values, t, h) {
            return self.refuse(&e, &format!("{FUNC} from t = {t} s by {h} s"));
        }
        let r = model.do_step(&d.values, t, h, &mut Events::to(&self.logger));
        match r {
            Ok(()) => {
                // The outputs are computed (and checked) when they are next read, as in the
                // Reference FMUs: a master sets new inputs before it reads a direct-feedthrough
                // output, so outputs computed here would often be computed twice.
                self.live.time = end;
                self.live.outputs_stale = true;
                Status::Ok
            }
            Err(e) => {
                self.live.phase = Phase::Error;
                self.refuse(&e, &format!("{FUNC} from t = {t} s to {end} s"))
            }
        }
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)` and `fmi2GetBooleanStatus(fmi2Terminated)`:
    /// allowed where FMI 2.0's state table allows the status functions (after a step, and
    /// after termination).
    pub(crate) fn status_time(&self, func: &str) -> Result<f64, Status> {
        self.require(func, &[Phase::StepComplete, Phase::Terminated])?;
        Ok(self.live.time)
    }

    // ---- FMU states --------------------------------------------------------------------

    const STATE_PHASES: [Phase; 5] =
        [Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete, Phase::Terminated, Phase::Error];

    /// Index in `saved` of the state behind the host's handle (compared by address only).
    fn find(&self, handle: StateHandle) -> Option<usize> {
        self.saved.iter().position(|b| std::ptr::eq(&**b as *const InstanceData<M>, handle as *const InstanceData<M>))
    }

    fn handle_of(b: &InstanceData<M>) -> StateHandle {
        b as *const InstanceData<M> as StateHandle
    }

    /// `fmi2GetFMUstate`: `current` is the host's `*FMUstate` (NULL: a new state).
    pub(crate) fn get_state(&mut self, current: StateHandle) -> Result<StateHandle, Status> {
        self.require("fmi2GetFMUstate", &Self::STATE_PHASES)?;
        if current.is_null() {
            let b = Box::new(self.live.clone());
            let h = Self::handle_of(&b);
            self.saved.push(b);
            Ok(h)
        } else if let Some(i) = self.find(current) {
            *self.saved[i] = self.live.clone();
            Ok(current)
        } else {
            Err(self.error("fmi2GetFMUstate: *FMUstate is neither NULL nor a state of this instance"))
        }
    }

    pub(crate) fn set_state(&mut self, state: StateHandle) -> Status {
        if let Err(s) = self.require("fmi2SetFMUstate", &Self::STATE_PHASES) {
            return s;
        }
        match self.find(state) {
            Some(i) => {
                self.live = (*self.saved[i]).clone();
                Status::Ok
            }
            None => self.error(
                "fmi2SetFMUstate: FMUstate is not a state of this instance (NULL, freed, or from another instance)",
            ),
        }
    }

    pub(crate) fn free_state(&mut self, state: StateHandle) -> Status {
        if state.is_null() {
            return Status::Ok;
        }
        match self.find(state) {
            Some(i) => {
                drop(self.saved.swap_remove(i));
                Status::Ok
            }
            None => self.error("fmi2FreeFMUstate: FMUstate is not a state of this instance"),
        }
    }

    fn encode(&self, s: &InstanceData<M>) -> Result<Vec<u8>, String> {
        let ser = Serialized::<M> {
            phase: s.phase,
            time: s.time,
            start_time: s.start_time,
            stop_time: s.stop_time,
            values: s.values.clone(),
            model: s.model.as_ref().map(|m| m.state()),
        };
        let payload = postcard::to_stdvec(&ser).map_err(|e| format!("cannot encode the state: {e}"))?;
        Ok(frame_state(&self.guid, &payload))
    }

    fn decode(&self, buf: &[u8]) -> Result<InstanceData<M>, String> {
        let mut rest = buf;
        let mut take = |n: usize, what: &str| -> Result<&[u8], String> {
            if rest.len() < n {
                return Err(format!("truncated ({what} missing; {} bytes in all)", buf.len()));
            }
            let (a, b) = rest.split_at(n);
            rest = b;
            Ok(a)
        };
        if take(8, "header")? != STATE_MAGIC {
            return Err("not a serialized state of this project's FMUs (bad magic)".into());
        }
        let gl = u32::from_le_bytes(take(4, "GUID length")?.try_into().unwrap_or_default()) as usize;
        let guid = take(gl.min(1024), "GUID")?;
        if guid != self.guid.as_bytes() {
            return Err(format!(
                "the state belongs to another FMU (GUID {}, this is {})",
                String::from_utf8_lossy(guid),
                self.guid
            ));
        }
        let len = u64::from_le_bytes(take(8, "length")?.try_into().unwrap_or_default());
        let crc = u32::from_le_bytes(take(4, "checksum")?.try_into().unwrap_or_default());
        let payload = take(usize::try_from(len).unwrap_or(usize::MAX), "payload")?;
        if !rest.is_empty() {
            return Err(format!("{} trailing bytes after the state", rest.len()));
        }
        if crc32fast::hash(payload) != crc {
            return Err("checksum mismatch: the state is corrupt".into());
        }
        let s: Serialized<M> = postcard::from_bytes(payload).map_err(|e| format!("cannot decode the state: {e}"))?;
        if let Err(e) = s.values.check_shape(Self::vars()) {
            return Err(format!("the state's variables do not match this model ({e})"));
        }
        if !s.time.is_finite() || !s.start_time.is_finite() || s.stop_time.is_some_and(|t| !t.is_finite()) {
            return Err("the state's time is not finite".into());
        }
        // a step may end a little past stopTime (within the tolerance of `do_step`, at most
        // TIME_STEP_RTOL of the step, which is no longer than time - start): such a state is
        // one the FMU reaches, so it is accepted
        let past_stop = |stop: f64| (2.0 * TIME_STEP_RTOL * (s.time - s.start_time)).max(TIME_ULPS * ulp(stop));
        if s.time < s.start_time || s.stop_time.is_some_and(|t| t < s.start_time || s.time > t + past_stop(t)) {
            return Err(format!(
                "the state's time {} s is not within its experiment (start {} s, stop {:?} s)",
                s.time, s.start_time, s.stop_time
            ));
        }
        for (vr, d) in Self::vars().iter().enumerate() {
            if matches!(d.ty, VarType::Real | VarType::Integer) {
                let x = s.values.num(vr).unwrap_or(f64::NAN);
                check_bounds(d, x).map_err(|e| format!("the state's value of {}", e.describe(d)))?;
            }
        }
        let model = match (s.phase, s.model) {
            (Phase::Fatal, _) => return Err("the state is of an instance in state Fatal".into()),
            (Phase::StepComplete | Phase::Terminated | Phase::Error, None) => {
                return Err(format!("the state says {} but holds no initialized model", s.phase.name()))
            }
            (Phase::Instantiated | Phase::InitializationMode, Some(_)) => {
                return Err(format!("the state says {} but holds an initialized model", s.phase.name()))
            }
            (_, Some(st)) => Some(
                M::restore(&s.values, s.start_time, s.time, st)
                    .map_err(|e| format!("the state's model is invalid: {}", e.message))?,
            ),
            (_, None) => None,
        };
        Ok(InstanceData {
            phase: s.phase,
            time: s.time,
            start_time: s.start_time,
            stop_time: s.stop_time,
            values: s.values,
            model,
            outputs_stale: true,
        })
    }

    pub(crate) fn serialized_size(&self, state: StateHandle) -> Result<usize, Status> {
        self.require("fmi2SerializedFMUstateSize", &Self::STATE_PHASES)?;
        let Some(i) = self.find(state) else {
            return Err(self.error("fmi2SerializedFMUstateSize: FMUstate is not a state of this instance"));
        };
        self.encode(&self.saved[i]).map(|v| v.len()).map_err(|e| self.error(format!("fmi2SerializedFMUstateSize: {e}")))
    }

    pub(crate) fn serialize(&self, state: StateHandle, out: &mut [u8]) -> Status {
        if let Err(s) = self.require("fmi2SerializeFMUstate", &Self::STATE_PHASES) {
            return s;
        }
        let Some(i) = self.find(state) else {
            return self.error("fmi2SerializeFMUstate: FMUstate is not a state of this instance");
        };
        match self.encode(&self.saved[i]) {
            Ok(bytes) if bytes.len() == out.len() => {
                out.copy_from_slice(&bytes);
                Status::Ok
            }
            Ok(bytes) => self.error(format!(
                "fmi2SerializeFMUstate: buffer has {} bytes, the state needs exactly {}",
                out.len(),
                bytes.len()
            )),
            Err(e) => self.error(format!("fmi2SerializeFMUstate: {e}")),
        }
    }

    pub(crate) fn deserialize(&mut self, buf: &[u8]) -> Result<StateHandle, Status> {
        self.require("fmi2DeSerializeFMUstate", &Self::STATE_PHASES)?;
        match self.decode(buf) {
            Ok(s) => {
                let b = Box::new(s);
                let h = Self::handle_of(&b);
                self.saved.push(b);
                Ok(h)
            }
            Err(e) => Err(self.error(format!("fmi2DeSerializeFMUstate: rejected: {e}"))),
        }
    }
}
