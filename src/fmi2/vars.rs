//! The per-model variable table: the single source of truth for get/set dispatch,
//! the generated `modelDescription.xml`, its GUID and the FMU's HTML documentation.
//!
//! A value reference is the variable's index in its model's table (one space for all
//! types), so the table order *is* the interface: [`var_table!`] generates an index
//! enum next to the table so code and table cannot drift apart.

use serde::{Deserialize, Serialize};

/// FMI 2.0 causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
}

impl Causality {
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
        }
    }
}

/// FMI 2.0 variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

impl Variability {
    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// FMI 2.0 `initial` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
}

impl Initial {
    pub fn as_str(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// The FMI base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    Boolean,
    String,
}

impl VarType {
    pub fn as_str(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        }
    }
}

/// A start value as declared in the table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    None,
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(&'static str),
}

/// One scalar variable of a model.
#[derive(Clone, Copy, Debug)]
pub struct VarDef {
    pub name: &'static str,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub start: Start,
    pub unit: Option<&'static str>,
    pub display_unit: Option<&'static str>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: &'static str,
    /// For outputs: the value references of the inputs this output depends on directly
    /// (ModelStructure/Outputs). Empty: depends on no input.
    pub depends_on: &'static [usize],
    /// For outputs: the value references (inputs and exact parameters) their *initial* value
    /// depends on (ModelStructure/InitialUnknowns). `None`: on all of them.
    pub init_depends: Option<&'static [usize]>,
}

impl VarDef {
    const fn base(name: &'static str, ty: VarType, description: &'static str) -> VarDef {
        VarDef {
            name,
            ty,
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial: None,
            start: Start::None,
            unit: None,
            display_unit: None,
            min: None,
            max: None,
            description,
            depends_on: &[],
            init_depends: None,
        }
    }

    /// A fixed Real parameter with an exact start value.
    pub const fn real_param(name: &'static str, unit: &'static str, start: f64, description: &'static str) -> VarDef {
        let mut v = VarDef::base(name, VarType::Real, description);
        v.causality = Causality::Parameter;
        v.variability = Variability::Fixed;
        v.initial = Some(Initial::Exact);
        v.start = Start::Real(start);
        v.unit = Some(unit);
        v
    }

    /// A fixed Integer parameter.
    pub const fn int_param(name: &'static str, start: i32, min: i32, max: i32, description: &'static str) -> VarDef {
        let mut v = VarDef::base(name, VarType::Integer, description);
        v.causality = Causality::Parameter;
        v.variability = Variability::Fixed;
        v.initial = Some(Initial::Exact);
        v.start = Start::Integer(start);
        v.min = Some(min as f64);
        v.max = Some(max as f64);
        v
    }

    /// A fixed Boolean parameter.
    pub const fn bool_param(name: &'static str, start: bool, description: &'static str) -> VarDef {
        let mut v = VarDef::base(name, VarType::Boolean, description);
        v.causality = Causality::Parameter;
        v.variability = Variability::Fixed;
        v.initial = Some(Initial::Exact);
        v.start = Start::Boolean(start);
        v
    }

    /// A Real input with a start value.
    pub const fn real_input(name: &'static str, unit: &'static str, start: f64, variability: Variability, description: &'static str) -> VarDef {
        let mut v = VarDef::base(name, VarType::Real, description);
        v.causality = Causality::Input;
        v.variability = variability;
        v.start = Start::Real(start);
        v.unit = Some(unit);
        v
    }

    /// A Real output computed by the model (initial = calculated).
    pub const fn real_output(name: &'static str, unit: &'static str, variability: Variability, description: &'static str) -> VarDef {
        let mut v = VarDef::base(name, VarType::Real, description);
        v.causality = Causality::Output;
        v.variability = variability;
        v.initial = Some(Initial::Calculated);
        v.unit = Some(unit);
        v
    }

    pub const fn min(mut self, min: f64) -> VarDef {
        self.min = Some(min);
        self
    }

    pub const fn max(mut self, max: f64) -> VarDef {
        self.max = Some(max);
        self
    }

    pub const fn display(mut self, display_unit: &'static str) -> VarDef {
        self.display_unit = Some(display_unit);
        self
    }

    pub const fn depends(mut self, inputs: &'static [usize]) -> VarDef {
        self.depends_on = inputs;
        self
    }

    /// The knowns (inputs, exact parameters) the output's initial value depends on.
    pub const fn init_depends(mut self, knowns: &'static [usize]) -> VarDef {
        self.init_depends = Some(knowns);
        self
    }

    /// Whether the host may set this variable in the given phase (FMI 2.0 CS, section 4.2.4).
    pub fn settable(&self, phase: SetPhase) -> bool {
        match (self.causality, phase) {
            (Causality::Input, _) => true,
            (Causality::Parameter, SetPhase::BeforeInit | SetPhase::Init) => self.variability != Variability::Constant,
            (Causality::Parameter, SetPhase::Stepping) => self.variability == Variability::Tunable,
            _ => false,
        }
    }
}

/// The phases in which `fmi2Set*` is allowed at all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SetPhase {
    BeforeInit,
    Init,
    Stepping,
}

/// A current value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    pub fn ty(&self) -> VarType {
        match self {
            Value::Real(_) => VarType::Real,
            Value::Integer(_) => VarType::Integer,
            Value::Boolean(_) => VarType::Boolean,
            Value::String(_) => VarType::String,
        }
    }
}

/// The current values of all variables of one instance, indexed by value reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Values(pub Vec<Value>);

impl Values {
    /// Start values of a table (outputs without a start value read 0 / false / "").
    pub fn from_table(table: &[VarDef]) -> Values {
        Values(
            table
                .iter()
                .map(|v| match (v.ty, v.start) {
                    (_, Start::Real(x)) => Value::Real(x),
                    (_, Start::Integer(i)) => Value::Integer(i),
                    (_, Start::Boolean(b)) => Value::Boolean(b),
                    (_, Start::String(s)) => Value::String(s.to_owned()),
                    (VarType::Real, Start::None) => Value::Real(0.0),
                    (VarType::Integer, Start::None) => Value::Integer(0),
                    (VarType::Boolean, Start::None) => Value::Boolean(false),
                    (VarType::String, Start::None) => Value::String(String::new()),
                })
                .collect(),
        )
    }

    /// The Real at `vr` (0.0 if the slot holds another type, which the table rules out).
    #[inline]
    pub fn real(&self, vr: impl Into<usize>) -> f64 {
        match self.0.get(vr.into()) {
            Some(Value::Real(x)) => *x,
            _ => 0.0,
        }
    }

    #[inline]
    pub fn integer(&self, vr: impl Into<usize>) -> i32 {
        match self.0.get(vr.into()) {
            Some(Value::Integer(x)) => *x,
            _ => 0,
        }
    }

    #[inline]
    pub fn boolean(&self, vr: impl Into<usize>) -> bool {
        matches!(self.0.get(vr.into()), Some(Value::Boolean(true)))
    }

    #[inline]
    pub fn set_real(&mut self, vr: impl Into<usize>, x: f64) {
        if let Some(slot @ Value::Real(_)) = self.0.get_mut(vr.into()) {
            *slot = Value::Real(x);
        }
    }

    /// Checks that the values have the shape of the table (used on deserialized states).
    pub fn matches(&self, table: &[VarDef]) -> bool {
        self.0.len() == table.len() && self.0.iter().zip(table).all(|(v, d)| v.ty() == d.ty)
    }
}

/// Declares a model's variable table and an index enum whose discriminants are the
/// value references, in one place:
///
/// ```ignore
/// var_table!(VARS, V {
///     u_u = VarDef::real_input("u_u", "V", 0.0, Variability::Continuous, "unwind drive voltage"),
/// });
/// ```
#[macro_export]
macro_rules! var_table {
    ($table:ident, $idx:ident { $($id:ident = $def:expr),* $(,)? }) => {
        /// Value references of this model (index into its variable table).
        #[allow(non_camel_case_types, dead_code)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[repr(usize)]
        pub enum $idx { $($id),* }
        impl From<$idx> for usize {
            #[inline]
            fn from(v: $idx) -> usize { v as usize }
        }
        /// The variable table (index = value reference).
        pub static $table: &[$crate::fmi2::VarDef] = &[$($def),*];
    };
}
