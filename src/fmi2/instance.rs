//! One FMU instance: the FMI 2.0 Co-Simulation state machine, checked get/set,
//! logging through the host's callback, and FMU-state save/restore/serialization.
//!
//! Everything here is plain safe Rust on an `Instance<M>`; the raw C ABI in
//! [`super::abi`] only converts pointers and catches panics.

use super::modeldesc;
use super::vars::{Causality, SetPhase, Value, Values, VarDef, VarType};
use super::{Category, Model};
use fmi_sys::fmi2 as sys;
use serde::{Deserialize, Serialize};
use std::ffi::CString;

/// fmi2Status, as a Rust enum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u32)]
pub enum Status {
    Ok = sys::fmi2Status_fmi2OK,
    Warning = sys::fmi2Status_fmi2Warning,
    Discard = sys::fmi2Status_fmi2Discard,
    Error = sys::fmi2Status_fmi2Error,
    Fatal = sys::fmi2Status_fmi2Fatal,
}

/// The states of the FMI 2.0 Co-Simulation state machine (FMI 2.0 §4.2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
    Error,
    Fatal,
}

impl Phase {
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
pub struct Logger {
    pub callback: sys::fmi2CallbackLogger,
    pub env: sys::fmi2ComponentEnvironment,
    pub instance_name: CString,
    pub logging_on: bool,
    pub enabled: [bool; 5],
}

impl Logger {
    /// Sends one message. Errors, fatal errors and warnings are always reported (a host
    /// that sees `fmi2Error` must be able to learn why); events and call traces only when
    /// `loggingOn` and their category is enabled.
    pub fn log(&self, status: Status, cat: Category, msg: &str) {
        let always = matches!(cat, Category::Error | Category::Fatal | Category::Warning);
        if !(always || self.logging_on && self.enabled[cat.index()]) {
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
}

/// What `fmi2GetFMUstate` captures: everything but the host's callbacks.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "M: Model")]
pub struct Snapshot<M: Model> {
    pub phase: Phase,
    pub time: f64,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub values: Values,
    pub model: Option<M>,
    pub outputs_stale: bool,
}

impl<M: Model> Snapshot<M> {
    /// The data of a freshly instantiated (or reset) instance: start values, default start time.
    fn fresh() -> Self {
        let info = M::info();
        Snapshot {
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

const INSTANCE_MAGIC: u64 = 0x5745_4254_454e_5331; // "WEBTENS1"
const STATE_MAGIC: &[u8; 8] = b"WEBTFMU\x01";

/// One instance of model `M`.
pub struct Instance<M: Model> {
    magic: u64,
    pub logger: Logger,
    pub data: Snapshot<M>,
    /// FMU states handed out to the host and not yet freed (addresses of `Box<Snapshot<M>>`).
    saved: Vec<*mut Snapshot<M>>,
    events: Vec<String>,
    guid: String,
}

/// Relative tolerance for comparing the host's communication point with the instance's time.
const TIME_RTOL: f64 = 1e-9;

impl<M: Model> Instance<M> {
    /// `fmi2Instantiate` minus the pointer handling: checks the GUID and the FMU type.
    pub fn new(logger: Logger, fmu_type: sys::fmi2Type, guid: &str) -> Result<Self, (Logger, String)> {
        let info = M::info();
        let own = match modeldesc::guid(info, M::variables()) {
            Ok(g) => g,
            Err(e) => return Err((logger, format!("fmi2Instantiate: invalid variable table: {e}"))),
        };
        if fmu_type != sys::fmi2Type_fmi2CoSimulation {
            return Err((logger, format!("fmi2Instantiate: {} supports only fmi2CoSimulation (fmuType {fmu_type} requested)", info.model_identifier)));
        }
        if guid != own {
            return Err((logger, format!("fmi2Instantiate: GUID {guid} does not match {own} of this {} binary (modelDescription.xml from another build?)", info.model_identifier)));
        }
        Ok(Instance {
            magic: INSTANCE_MAGIC,
            logger,
            data: Snapshot::fresh(),
            saved: Vec::new(),
            events: Vec::new(),
            guid: own,
        })
    }

    pub fn is_valid(&self) -> bool {
        self.magic == INSTANCE_MAGIC
    }

    fn vars() -> &'static [VarDef] {
        M::variables()
    }

    /// Logs an error and returns `Status::Error`.
    pub fn error(&self, msg: impl AsRef<str>) -> Status {
        self.logger.log(Status::Error, Category::Error, msg.as_ref());
        Status::Error
    }

    /// Logs the call under `logAll`.
    pub fn trace(&self, f: impl FnOnce() -> String) {
        if self.logger.logging_on && self.logger.enabled[Category::All.index()] {
            self.logger.log(Status::Ok, Category::All, &f());
        }
    }

    /// Returns `Err(Status::Error)` (logged) unless the instance is in one of `allowed`.
    pub fn require(&self, func: &str, allowed: &[Phase]) -> Result<(), Status> {
        if allowed.contains(&self.data.phase) {
            Ok(())
        } else {
            let names: Vec<&str> = allowed.iter().map(|p| p.name()).collect();
            Err(self.error(format!(
                "{func}: not allowed in state {} (allowed in: {})",
                self.data.phase.name(),
                names.join(", ")
            )))
        }
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        if categories.is_empty() {
            self.logger.enabled = [on; 5];
        } else {
            for c in categories {
                match Category::ALL.iter().find(|k| k.name() == c) {
                    Some(k) => self.logger.enabled[k.index()] = on,
                    None => {
                        let names: Vec<&str> = Category::ALL.iter().map(|k| k.name()).collect();
                        return self.error(format!("fmi2SetDebugLogging: unknown log category \"{c}\" (known: {})", names.join(", ")));
                    }
                }
            }
        }
        self.logger.logging_on = on || self.logger.enabled.iter().any(|&e| e);
        Status::Ok
    }

    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        if let Err(s) = self.require("fmi2SetupExperiment", &[Phase::Instantiated]) {
            return s;
        }
        if !start.is_finite() {
            return self.error(format!("fmi2SetupExperiment: startTime = {start} is not finite"));
        }
        if let Some(t) = tolerance {
            if !(t.is_finite() && t > 0.0) {
                return self.error(format!("fmi2SetupExperiment: tolerance = {t} must be finite and > 0"));
            }
        }
        if let Some(s) = stop {
            if !s.is_finite() || s < start {
                return self.error(format!("fmi2SetupExperiment: stopTime = {s} must be finite and >= startTime = {start}"));
            }
        }
        self.data.start_time = start;
        self.data.time = start;
        self.data.stop_time = stop;
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.require("fmi2EnterInitializationMode", &[Phase::Instantiated]) {
            return s;
        }
        self.data.phase = Phase::InitializationMode;
        self.data.outputs_stale = true;
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.require("fmi2ExitInitializationMode", &[Phase::InitializationMode]) {
            return s;
        }
        match M::setup(&self.data.values, self.data.start_time) {
            Ok(m) => {
                self.data.model = Some(m);
                self.data.outputs_stale = true;
                if let Err(e) = self.refresh_outputs() {
                    self.data.model = None;
                    return self.error(format!("fmi2ExitInitializationMode: {e}"));
                }
                self.data.phase = Phase::StepComplete;
                self.data.time = self.data.start_time;
                let name = M::info().model_identifier;
                self.logger.log(Status::Ok, Category::Events, &format!("{name} initialized at t = {} s", self.data.time));
                Status::Ok
            }
            Err(e) => self.error(format!("fmi2ExitInitializationMode: {e}")),
        }
    }

    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.require("fmi2Terminate", &[Phase::StepComplete]) {
            return s;
        }
        self.data.phase = Phase::Terminated;
        Status::Ok
    }

    pub fn reset(&mut self) -> Status {
        if let Err(s) = self.require(
            "fmi2Reset",
            &[Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete, Phase::Terminated, Phase::Error],
        ) {
            return s;
        }
        self.data = Snapshot::fresh();
        Status::Ok
    }

    /// Recomputes the outputs if inputs or parameters changed since they were computed.
    fn refresh_outputs(&mut self) -> Result<(), String> {
        if !self.data.outputs_stale {
            return Ok(());
        }
        let d = &mut self.data;
        match d.phase {
            Phase::InitializationMode => {
                // Outputs during initialization: from a model set up with the current values.
                let m = M::setup(&d.values, d.start_time)?;
                m.outputs(&mut d.values, d.start_time)?;
            }
            _ => {
                if let Some(m) = d.model.as_ref() {
                    m.outputs(&mut d.values, d.time)?;
                }
            }
        }
        d.outputs_stale = false;
        Ok(())
    }

    fn check_vr(&self, func: &str, vr: u32, ty: VarType) -> Result<usize, Status> {
        let vars = Self::vars();
        let model = M::info().model_identifier;
        match vars.get(vr as usize) {
            None => Err(self.error(format!("{func}: unknown value reference {vr} ({model} has 0..{})", vars.len() - 1))),
            Some(v) if v.ty != ty => Err(self.error(format!(
                "{func}: value reference {vr} is the {} variable \"{}\", not a {} variable",
                v.ty.as_str(),
                v.name,
                ty.as_str()
            ))),
            Some(_) => Ok(vr as usize),
        }
    }

    /// `fmi2Get{Real,Integer,Boolean,String}`: reads `vrs` into `out` via `read`.
    pub fn get<T>(&mut self, func: &str, ty: VarType, vrs: &[u32], out: &mut [T], read: impl Fn(&Value) -> T) -> Status {
        if let Err(s) = self.require(func, &[Phase::InitializationMode, Phase::StepComplete, Phase::Terminated, Phase::Error]) {
            return s;
        }
        let mut idx = Vec::with_capacity(vrs.len());
        for &vr in vrs {
            match self.check_vr(func, vr, ty) {
                Ok(i) => idx.push(i),
                Err(s) => return s,
            }
        }
        let vars = Self::vars();
        let needs_outputs = idx.iter().any(|&i| matches!(vars[i].causality, Causality::Output | Causality::CalculatedParameter));
        if needs_outputs {
            if let Err(e) = self.refresh_outputs() {
                return self.error(format!("{func}: cannot compute the outputs: {e}"));
            }
        }
        for (o, &i) in out.iter_mut().zip(&idx) {
            *o = read(&self.data.values.0[i]);
        }
        Status::Ok
    }

    /// `fmi2Set{Real,Integer,Boolean,String}`: all values are checked before any is written,
    /// so a rejected call changes nothing.
    pub fn set(&mut self, func: &str, ty: VarType, vrs: &[u32], vals: Vec<Value>) -> Status {
        let phase = match self.data.phase {
            Phase::Instantiated => SetPhase::BeforeInit,
            Phase::InitializationMode => SetPhase::Init,
            Phase::StepComplete => SetPhase::Stepping,
            _ => {
                let _ = self.require(func, &[Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete]);
                return Status::Error;
            }
        };
        let vars = Self::vars();
        let mut idx = Vec::with_capacity(vrs.len());
        for (&vr, val) in vrs.iter().zip(&vals) {
            let i = match self.check_vr(func, vr, ty) {
                Ok(i) => i,
                Err(s) => return s,
            };
            let v = &vars[i];
            if !v.settable(phase) {
                return self.error(format!(
                    "{func}: \"{}\" (causality {}, variability {}) cannot be set in state {}",
                    v.name,
                    v.causality.as_str(),
                    v.variability.as_str(),
                    self.data.phase.name()
                ));
            }
            let x = match val {
                Value::Real(x) => Some(*x),
                Value::Integer(i) => Some(*i as f64),
                _ => None,
            };
            if let Some(x) = x {
                if !x.is_finite() {
                    return self.error(format!("{func}: \"{}\" = {x} is not a finite number", v.name));
                }
                let unit = v.unit.map(|u| format!(" {u}")).unwrap_or_default();
                if let Some(min) = v.min {
                    if x < min {
                        return self.error(format!("{func}: \"{}\" = {x}{unit} is below its minimum {min}{unit}", v.name));
                    }
                }
                if let Some(max) = v.max {
                    if x > max {
                        return self.error(format!("{func}: \"{}\" = {x}{unit} is above its maximum {max}{unit}", v.name));
                    }
                }
            }
            idx.push(i);
        }
        for (i, val) in idx.into_iter().zip(vals) {
            self.data.values.0[i] = val;
        }
        self.data.outputs_stale = true;
        Status::Ok
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if let Err(s) = self.require("fmi2DoStep", &[Phase::StepComplete]) {
            return s;
        }
        if !(h.is_finite() && h > 0.0) {
            return self.error(format!("fmi2DoStep: communicationStepSize = {h} s must be finite and > 0"));
        }
        let now = self.data.time;
        if !t.is_finite() || (t - now).abs() > TIME_RTOL * now.abs().max(1.0) {
            return self.error(format!("fmi2DoStep: currentCommunicationPoint = {t} s does not match the instance's time {now} s"));
        }
        if let Some(stop) = self.data.stop_time {
            if t + h > stop + TIME_RTOL * stop.abs().max(1.0) {
                return self.error(format!("fmi2DoStep: step to {} s goes past stopTime = {stop} s", t + h));
            }
        }
        let d = &mut self.data;
        let Some(model) = d.model.as_mut() else {
            return self.error("fmi2DoStep: the model was not initialized");
        };
        if let Err(e) = model.check_step(&d.values, t, h) {
            return self.error(format!("fmi2DoStep from t = {t} s by {h} s: {e}"));
        }
        self.events.clear();
        let r = model.do_step(&d.values, t, h, &mut self.events);
        for e in &self.events {
            self.logger.log(Status::Ok, Category::Events, e);
        }
        match r {
            Ok(()) => {
                d.time = t + h;
                d.outputs_stale = true;
                match self.refresh_outputs() {
                    Ok(()) => Status::Ok,
                    Err(e) => {
                        self.data.phase = Phase::Error;
                        self.error(format!("fmi2DoStep at t = {t} s: {e}"))
                    }
                }
            }
            Err(e) => {
                d.phase = Phase::Error;
                self.error(format!("fmi2DoStep from t = {t} s to {} s: {e}", t + h))
            }
        }
    }

    pub fn time(&self) -> f64 {
        self.data.time
    }

    // ---- FMU states --------------------------------------------------------------------

    const STATE_PHASES: [Phase; 5] = [Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete, Phase::Terminated, Phase::Error];

    fn owns(&self, p: *mut Snapshot<M>) -> Option<usize> {
        self.saved.iter().position(|&q| q == p)
    }

    /// The live snapshot behind the host's handle `p`, if `p` is one this instance handed out.
    /// Only our own stored pointers are dereferenced, never the host's argument.
    fn snapshot(&self, p: *mut Snapshot<M>) -> Option<&Snapshot<M>> {
        // SAFETY: every pointer in `saved` is a live Box created by this instance.
        self.owns(p).map(|i| unsafe { &*self.saved[i] })
    }

    fn snapshot_mut(&mut self, p: *mut Snapshot<M>) -> Option<&mut Snapshot<M>> {
        // SAFETY: as above; `&mut self` makes the borrow exclusive.
        self.owns(p).map(|i| unsafe { &mut *self.saved[i] })
    }

    /// `fmi2GetFMUstate`: `current` is the host's `*FMUstate` (NULL: allocate a new state).
    pub fn get_state(&mut self, current: *mut Snapshot<M>) -> Result<*mut Snapshot<M>, Status> {
        self.require("fmi2GetFMUstate", &Self::STATE_PHASES)?;
        if current.is_null() {
            let p = Box::into_raw(Box::new(self.data.clone()));
            self.saved.push(p);
            Ok(p)
        } else if self.owns(current).is_some() {
            let data = self.data.clone();
            if let Some(slot) = self.snapshot_mut(current) {
                *slot = data;
            }
            Ok(current)
        } else {
            Err(self.error("fmi2GetFMUstate: *FMUstate is neither NULL nor a state of this instance"))
        }
    }

    pub fn set_state(&mut self, state: *mut Snapshot<M>) -> Status {
        if let Err(s) = self.require("fmi2SetFMUstate", &Self::STATE_PHASES) {
            return s;
        }
        match self.snapshot(state).cloned() {
            Some(s) => {
                self.data = s;
                Status::Ok
            }
            None => self.error("fmi2SetFMUstate: FMUstate is not a state of this instance (NULL, freed, or from another instance)"),
        }
    }

    pub fn free_state(&mut self, state: *mut Snapshot<M>) -> Status {
        if state.is_null() {
            return Status::Ok;
        }
        match self.owns(state) {
            Some(i) => {
                let p = self.saved.swap_remove(i);
                // SAFETY: our own pointer, created by Box::into_raw in get_state/deserialize and
                // removed from `saved` just now, so it is freed exactly once.
                drop(unsafe { Box::from_raw(p) });
                Status::Ok
            }
            None => self.error("fmi2FreeFMUstate: FMUstate is not a state of this instance"),
        }
    }

    fn encode(&self, s: &Snapshot<M>) -> Result<Vec<u8>, String> {
        let payload = postcard::to_stdvec(s).map_err(|e| format!("cannot encode the state: {e}"))?;
        let mut out = Vec::with_capacity(payload.len() + 64);
        out.extend_from_slice(STATE_MAGIC);
        out.extend_from_slice(&(self.guid.len() as u32).to_le_bytes());
        out.extend_from_slice(self.guid.as_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        Ok(out)
    }

    fn decode(&self, buf: &[u8]) -> Result<Snapshot<M>, String> {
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
        let len = u64::from_le_bytes(take(8, "length")?.try_into().unwrap_or_default()) as usize;
        let crc = u32::from_le_bytes(take(4, "checksum")?.try_into().unwrap_or_default());
        let payload = take(len, "payload")?;
        if !rest.is_empty() {
            return Err(format!("{} trailing bytes after the state", rest.len()));
        }
        if crc32fast::hash(payload) != crc {
            return Err("checksum mismatch: the state is corrupt".into());
        }
        let s: Snapshot<M> = postcard::from_bytes(payload).map_err(|e| format!("cannot decode the state: {e}"))?;
        if !s.values.matches(Self::vars()) {
            return Err("the state's variables do not match this model".into());
        }
        if !s.time.is_finite() || !s.start_time.is_finite() || s.stop_time.is_some_and(|t| !t.is_finite()) {
            return Err("the state's time is not finite".into());
        }
        for (v, d) in s.values.0.iter().zip(Self::vars()) {
            let x = match v {
                Value::Real(x) => *x,
                Value::Integer(i) => *i as f64,
                _ => continue,
            };
            if !x.is_finite() || d.min.is_some_and(|m| x < m) || d.max.is_some_and(|m| x > m) {
                return Err(format!("the state's value of \"{}\" = {x} is not finite or out of its bounds", d.name));
            }
        }
        match (s.phase, &s.model) {
            (Phase::Fatal, _) => return Err("the state is of an instance in state Fatal".into()),
            (Phase::StepComplete | Phase::Terminated, None) => {
                return Err(format!("the state says {} but holds no initialized model", s.phase.name()))
            }
            (_, Some(m)) => m.check_restored(&s.values).map_err(|e| format!("the state's model is invalid: {e}"))?,
            _ => {}
        }
        Ok(s)
    }

    pub fn serialized_size(&self, state: *mut Snapshot<M>) -> Result<usize, Status> {
        self.require("fmi2SerializedFMUstateSize", &Self::STATE_PHASES)?;
        let Some(snap) = self.snapshot(state) else {
            return Err(self.error("fmi2SerializedFMUstateSize: FMUstate is not a state of this instance"));
        };
        self.encode(snap).map(|v| v.len()).map_err(|e| self.error(format!("fmi2SerializedFMUstateSize: {e}")))
    }

    pub fn serialize(&self, state: *mut Snapshot<M>, out: &mut [u8]) -> Status {
        if let Err(s) = self.require("fmi2SerializeFMUstate", &Self::STATE_PHASES) {
            return s;
        }
        let Some(snap) = self.snapshot(state) else {
            return self.error("fmi2SerializeFMUstate: FMUstate is not a state of this instance");
        };
        match self.encode(snap) {
            Ok(bytes) if bytes.len() == out.len() => {
                out.copy_from_slice(&bytes);
                Status::Ok
            }
            Ok(bytes) => self.error(format!("fmi2SerializeFMUstate: buffer has {} bytes, the state needs exactly {}", out.len(), bytes.len())),
            Err(e) => self.error(format!("fmi2SerializeFMUstate: {e}")),
        }
    }

    pub fn deserialize(&mut self, buf: &[u8]) -> Result<*mut Snapshot<M>, Status> {
        self.require("fmi2DeSerializeFMUstate", &Self::STATE_PHASES)?;
        match self.decode(buf) {
            Ok(s) => {
                let p = Box::into_raw(Box::new(s));
                self.saved.push(p);
                Ok(p)
            }
            Err(e) => Err(self.error(format!("fmi2DeSerializeFMUstate: rejected: {e}"))),
        }
    }
}

impl<M: Model> Drop for Instance<M> {
    fn drop(&mut self) {
        for p in self.saved.drain(..) {
            // SAFETY: every pointer in `saved` is a live Box created by this instance.
            drop(unsafe { Box::from_raw(p) });
        }
        self.magic = 0;
    }
}
