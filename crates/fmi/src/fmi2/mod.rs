//! The FMI 2.0 Co-Simulation export layer.
//!
//! A model implements [`Model`] (plain Rust: set up from parameters, compute outputs, advance
//! in time, hand out and take back its dynamic state) and declares its variables in one table
//! ([`var_table!`](crate::var_table) for inputs and outputs, [`param_rows`] for its parameter
//! tables). Everything FMI-specific lives here once: the C ABI (`abi`, instantiated per FMU
//! crate by [`export_fmi2!`](crate::export_fmi2)), the state machine, argument and value
//! checks, logging, FMU-state handling (`instance`), and the generated model description
//! ([`modeldesc`]). A model author never touches the ABI; the ABI never touches physics.

#[doc(hidden)]
pub mod abi;
mod instance;
pub mod modeldesc;
#[cfg(test)]
mod tests;
#[cfg(test)]
pub(crate) mod testutil;
mod vars;

#[cfg(test)]
pub(crate) use instance::craft_state;
pub use instance::Phase;
pub use modeldesc::ModelInfo;
pub use vars::{
    concat, param_rows, param_vr, Boolean, Causality, Initial, Integer, Real, SetPhase, Start, Value, Values, VarDef,
    VarType, Variability,
};

use fmi_sys::fmi2 as sys;
use serde::{de::DeserializeOwned, Serialize};
use std::fmt;

/// fmi2Status, as a Rust enum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u32)]
pub enum Status {
    /// fmi2OK
    Ok = sys::fmi2Status_fmi2OK,
    /// fmi2Warning
    Warning = sys::fmi2Status_fmi2Warning,
    /// fmi2Discard
    Discard = sys::fmi2Status_fmi2Discard,
    /// fmi2Error
    Error = sys::fmi2Status_fmi2Error,
    /// fmi2Fatal
    Fatal = sys::fmi2Status_fmi2Fatal,
}

/// A model's refusal, with the FMI status it maps to.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelError {
    /// `Discard`, `Error` or `Fatal`.
    pub status: Status,
    /// What went wrong, naming the variable or parameter and the bound.
    pub message: String,
}

impl ModelError {
    /// An `fmi2Error`: the call is refused (the instance stays usable unless it was a step).
    pub fn error(message: impl Into<String>) -> ModelError {
        ModelError { status: Status::Error, message: message.into() }
    }

    /// An `fmi2Discard`: the step could not be completed, the master may retry a shorter one.
    pub fn discard(message: impl Into<String>) -> ModelError {
        ModelError { status: Status::Discard, message: message.into() }
    }

    /// An `fmi2Fatal`: the instance is broken for good.
    pub fn fatal(message: impl Into<String>) -> ModelError {
        ModelError { status: Status::Fatal, message: message.into() }
    }

    /// The same error with `context: ` in front of its message.
    pub fn context(self, context: &str) -> ModelError {
        ModelError { status: self.status, message: format!("{context}: {}", self.message) }
    }
}

impl From<String> for ModelError {
    fn from(message: String) -> ModelError {
        ModelError::error(message)
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// Where a model message goes: the categories of `LogCategories`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    /// `logEvents`: initialization, state changes of the model.
    Events,
    /// `logStatusWarning`
    Warning,
    /// `logStatusError`
    Error,
    /// `logStatusFatal`
    Fatal,
    /// `logAll`: every call.
    All,
}

impl Category {
    /// All categories, in `LogCategories` order.
    pub const ALL: [Category; 5] =
        [Category::Events, Category::Warning, Category::Error, Category::Fatal, Category::All];

    /// The category's name in the model description.
    pub fn name(self) -> &'static str {
        match self {
            Category::Events => "logEvents",
            Category::Warning => "logStatusWarning",
            Category::Error => "logStatusError",
            Category::Fatal => "logStatusFatal",
            Category::All => "logAll",
        }
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// Where a model's event messages go (the `logEvents` category): the host's logger, when the
/// host enabled that category, or a list (tests), or nowhere. A message is formatted only
/// when it goes somewhere, so a step with logging off formats and allocates nothing:
///
/// ```
/// use webtension_fmi::fmi2::Events;
/// let mut seen = Vec::new();
/// let mut events = Events::collect(&mut seen);
/// let t = 2.25;
/// events.log(format_args!("t = {t:.6} s: unwind roll breaks away"));
/// assert_eq!(seen, ["t = 2.250000 s: unwind roll breaks away"]);
/// assert!(!Events::off().enabled());
/// ```
pub struct Events<'a> {
    sink: Sink<'a>,
}

enum Sink<'a> {
    Off,
    Logger(&'a instance::Logger),
    Collect(&'a mut Vec<String>),
}

impl<'a> Events<'a> {
    /// Messages go nowhere.
    pub fn off() -> Events<'static> {
        Events { sink: Sink::Off }
    }

    /// Messages are kept in `into`.
    pub fn collect(into: &'a mut Vec<String>) -> Events<'a> {
        Events { sink: Sink::Collect(into) }
    }

    /// Messages go to the host's logger if it enabled `logEvents`, else nowhere.
    pub(crate) fn to(logger: &'a instance::Logger) -> Events<'a> {
        if logger.wants(Category::Events) {
            Events { sink: Sink::Logger(logger) }
        } else {
            Events::off()
        }
    }

    /// Whether a message would go anywhere (to skip work that only a message needs).
    pub fn enabled(&self) -> bool {
        !matches!(self.sink, Sink::Off)
    }

    /// Sends one message, formatting it only if it goes somewhere.
    pub fn log(&mut self, message: fmt::Arguments<'_>) {
        match &mut self.sink {
            Sink::Off => {}
            Sink::Logger(l) => l.log(Status::Ok, Category::Events, &message.to_string()),
            Sink::Collect(v) => v.push(message.to_string()),
        }
    }
}

/// A model that can be exported as an FMI 2.0 Co-Simulation FMU.
///
/// The export layer owns the [`Values`] (parameters and inputs as set by the host, outputs as
/// last computed); the model owns its internal state. `fmi2GetFMUstate` clones the model;
/// `fmi2SerializeFMUstate` stores the values and [`Model::state`] only, and
/// `fmi2DeSerializeFMUstate` rebuilds the model with [`Model::restore`] from the (checked)
/// values, so a restored model cannot disagree with its parameters.
pub trait Model: Clone + Send + 'static {
    /// The model's dynamic state: what a serialized FMU state holds beyond the variables.
    type State: Serialize + DeserializeOwned;

    /// A number that marks this model's instances (see [`instance_magic`]): a handle of
    /// another FMU, or of no instance at all, is refused before it is used.
    const MAGIC: u64;

    /// Name, description, default experiment, documentation.
    fn info() -> &'static ModelInfo;

    /// The variable table; value reference = index.
    fn variables() -> &'static [VarDef];

    /// Builds the model from the parameters and the inputs currently in `values` (called in
    /// initialization mode whenever outputs are needed, and at `fmi2ExitInitializationMode`).
    /// An invalid parameter is an error naming it and its bound.
    fn setup(values: &Values, start_time: f64) -> Result<Self, ModelError>;

    /// Writes the outputs into `values`, from the model state and the inputs currently in
    /// `values`, at communication point `time`.
    fn outputs(&self, values: &mut Values, time: f64) -> Result<(), ModelError>;

    /// Checks a step before it is taken: a step the model refuses (too much work for one
    /// call) is an `fmi2Error` that leaves the instance unchanged.
    fn check_step(&self, _values: &Values, _time: f64, _h: f64) -> Result<(), ModelError> {
        Ok(())
    }

    /// Advances from `time` to `time + h` with the inputs in `values` held. Messages for the
    /// `logEvents` category go to `events` (formatted only if someone listens).
    fn do_step(&mut self, values: &Values, time: f64, h: f64, events: &mut Events<'_>) -> Result<(), ModelError>;

    /// The dynamic state (for `fmi2SerializeFMUstate`).
    fn state(&self) -> Self::State;

    /// The model of `values` (parameters checked as at initialization) in the dynamic state
    /// `state`, at `time` of an experiment that started at `start_time`. Every field of
    /// `state` is checked: a state the model could not have reached is an error naming it.
    fn restore(values: &Values, start_time: f64, time: f64, state: Self::State) -> Result<Self, ModelError>;

    /// Takes tunable parameters that the host changed between steps (`values` holds the new
    /// ones): validated like at initialization; on error the model is unchanged and the
    /// host's change is refused.
    fn retune(&mut self, _values: &Values) -> Result<(), ModelError> {
        Err(ModelError::error("this model has no tunable parameters"))
    }
}

/// The magic number of a model's instances: FNV-1a over its model identifier, version and
/// variable names and types, so two different FMUs (or two versions of one) never share it.
pub const fn instance_magic(info: &ModelInfo, vars: &[VarDef]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    h = fnv(h, info.model_identifier.as_bytes());
    h = fnv(h, info.version.as_bytes());
    let mut i = 0;
    while i < vars.len() {
        h = fnv(h, vars[i].name.as_bytes());
        h = fnv(h, &[vars[i].ty as u8]);
        i += 1;
    }
    h
}

const fn fnv(mut h: u64, bytes: &[u8]) -> u64 {
    let mut i = 0;
    while i < bytes.len() {
        h ^= bytes[i] as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    h
}
