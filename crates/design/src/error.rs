//! The design tool's failures, one enum: each variant names the parameter, the file, the loop
//! or the step at fault. Its text is what `webtension design` prints.

use std::path::PathBuf;

/// Why a design (or one of its steps) could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// The parameter file does not parse, or does not fit the parameters' schema.
    #[error("parameter file{}: {reason}", format.map(|f| format!(" ({f})")).unwrap_or_default())]
    ParameterFile {
        /// "JSON" or "TOML" when the parser failed, else None.
        format: Option<&'static str>,
        /// The parser's message.
        reason: String,
    },
    /// A key of the parameter file that is not a parameter.
    #[error("unknown parameter `{0}`")]
    UnknownParameter(String),
    /// A parameter outside the values a design can use.
    #[error("`{name}` {rule}")]
    Parameter {
        /// The parameter, dotted (`tension_loop.phase_margin_deg`).
        name: String,
        /// The rule it breaks, with the value given.
        rule: String,
    },
    /// A file or folder that cannot be read, created or written.
    #[error("cannot {action} {}: {reason}", path.display())]
    Io {
        /// "read", "create" or "write".
        action: &'static str,
        /// The path.
        path: PathBuf,
        /// The system's message.
        reason: String,
    },
    /// A value that cannot be written as TOML or JSON.
    #[error("{what}: {reason}")]
    Serialize {
        /// What was being written.
        what: &'static str,
        /// The serializer's message.
        reason: String,
    },
    /// A numerical step that failed: a singular matrix, polynomial roots that do not converge,
    /// dimensions that do not agree.
    #[error("{0}")]
    Numerics(String),
    /// The specification asks for something no design meets: no frequency with the phase
    /// asked for, an operating point outside the plant, too few samples for a fit.
    #[error("{subject}: {reason}")]
    Infeasible {
        /// The loop, observer or step.
        subject: String,
        /// Why.
        reason: String,
    },
    /// A simulation of the plant (and controller) the design needs failed.
    #[error("{what}: {reason}")]
    Simulation {
        /// The simulation.
        what: String,
        /// The model's message.
        reason: String,
    },
    /// WebPlant.fmu could not be used for friction identification.
    #[error("{}: {what}: {reason}", fmu.display())]
    Fmu {
        /// The FMU.
        fmu: PathBuf,
        /// The step that failed ("import", "set C_u", "do_step", ...).
        what: String,
        /// The importer's or the FMU's message.
        reason: String,
    },
    /// The designed controller parameters fail the controller's own checks.
    #[error("designed controller parameters are invalid: {0}")]
    InvalidController(String),
    /// A line of an `.ssv` that the small reader cannot read.
    #[error("{reason}: {line}")]
    SsvLine {
        /// The line.
        line: String,
        /// What is missing or wrong.
        reason: String,
    },
    /// A plot that cannot be drawn (or no font to draw it with).
    #[error("plot {title}: {reason}")]
    Plot {
        /// The plot's title.
        title: String,
        /// The plotting library's message.
        reason: String,
    },
    /// No usable font for the plots.
    #[error("{0}")]
    Font(String),
}

impl DesignError {
    /// The exit status of the project's rule (README, "Exit status"): 2 for a design refused
    /// before it started (the parameter file, a parameter, a file that cannot be read), 1 for a
    /// design that started and could not be finished.
    pub fn exit_status(&self) -> u8 {
        match self {
            DesignError::ParameterFile { .. } | DesignError::UnknownParameter(_) | DesignError::Parameter { .. } => 2,
            DesignError::Io { action: "read", .. } => 2,
            _ => 1,
        }
    }
    /// [`DesignError::Numerics`].
    pub(crate) fn numerics(reason: impl Into<String>) -> Self {
        DesignError::Numerics(reason.into())
    }
    /// [`DesignError::Infeasible`].
    pub(crate) fn infeasible(subject: impl Into<String>, reason: impl Into<String>) -> Self {
        DesignError::Infeasible { subject: subject.into(), reason: reason.into() }
    }
    /// A map from a model's error to [`DesignError::Simulation`] of `what`.
    pub(crate) fn simulation<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> Self + '_ {
        move |e| DesignError::Simulation { what: what.into(), reason: e.to_string() }
    }
    /// A map from an I/O error on `path` to [`DesignError::Io`].
    pub(crate) fn io(action: &'static str, path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.to_path_buf();
        move |e| DesignError::Io { action, path, reason: e.to_string() }
    }
    /// [`DesignError::Parameter`].
    pub(crate) fn parameter(name: impl Into<String>, rule: impl Into<String>) -> Self {
        DesignError::Parameter { name: name.into(), rule: rule.into() }
    }
}
