//! The FMI 2.0 Co-Simulation export layer.
//!
//! A model implements [`Model`] (plain Rust: set up from parameters, compute outputs,
//! advance in time) and declares its variables in one table ([`var_table!`]). Everything
//! FMI-specific lives here once: the C ABI ([`abi`], instantiated per FMU crate by
//! [`export_fmi2!`]), the state machine, argument and value checks, logging, FMU-state
//! handling ([`instance`]), and the generated model description ([`modeldesc`]).
//! A model author never touches the ABI; the ABI never touches physics.

pub mod abi;
pub mod instance;
pub mod modeldesc;
pub mod vars;

pub use modeldesc::ModelInfo;
pub use vars::{Causality, Initial, SetPhase, Start, Value, Values, VarDef, VarType, Variability};

use serde::{de::DeserializeOwned, Serialize};

/// Where a model message goes: the categories of `LogCategories`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    Events,
    Warning,
    Error,
    Fatal,
    All,
}

impl Category {
    pub const ALL: [Category; 5] = [Category::Events, Category::Warning, Category::Error, Category::Fatal, Category::All];

    pub fn name(self) -> &'static str {
        match self {
            Category::Events => "logEvents",
            Category::Warning => "logStatusWarning",
            Category::Error => "logStatusError",
            Category::Fatal => "logStatusFatal",
            Category::All => "logAll",
        }
    }

    pub fn index(self) -> usize {
        self as usize
    }
}

/// A model that can be exported as an FMI 2.0 Co-Simulation FMU.
///
/// The export layer owns the [`Values`] (parameters and inputs as set by the host, outputs as
/// last computed); the model owns its internal state. The whole model value is cloned for
/// `fmi2GetFMUstate` and serialized (serde/postcard) for `fmi2SerializeFMUstate`.
pub trait Model: Clone + Send + Serialize + DeserializeOwned + 'static {
    /// Name, description, default experiment, documentation.
    fn info() -> &'static ModelInfo;

    /// The variable table; value reference = index.
    fn variables() -> &'static [VarDef];

    /// Builds the model from the parameters and the inputs currently in `values`
    /// (called in initialization mode whenever outputs are needed, and at
    /// `fmi2ExitInitializationMode`). An invalid parameter is an `Err` naming it and its bound.
    fn setup(values: &Values, start_time: f64) -> Result<Self, String>;

    /// Writes the outputs (and calculated parameters) into `values`, from the model state and
    /// the inputs currently in `values`, at communication point `time`.
    fn outputs(&self, values: &mut Values, time: f64) -> Result<(), String>;

    /// Checks a step before it is taken: a step the model refuses (misaligned with its sample
    /// grid, too much work for one call) is an `fmi2Error` that leaves the instance unchanged.
    fn check_step(&self, _values: &Values, _time: f64, _h: f64) -> Result<(), String> {
        Ok(())
    }

    /// Checks a model decoded from a serialized FMU state (`fmi2DeSerializeFMUstate`) against
    /// the values it came with: its parameters must be valid and be the ones in `values`, its
    /// state finite. A buffer is never trusted beyond what this accepts.
    fn check_restored(&self, _values: &Values) -> Result<(), String> {
        Ok(())
    }

    /// Advances from `time` to `time + h` with the inputs in `values` held.
    /// Messages for the `logEvents` category can be pushed to `events`.
    fn do_step(&mut self, values: &Values, time: f64, h: f64, events: &mut Vec<String>) -> Result<(), String>;
}
