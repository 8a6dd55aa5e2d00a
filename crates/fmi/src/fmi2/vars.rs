//! The per-model variable table: the single source of get/set dispatch, the generated
//! `modelDescription.xml`, its GUID and the FMU's HTML documentation.
//!
//! A value reference is the variable's index in its model's table (one space for all types),
//! so the table order *is* the interface. A model's table is its inputs and outputs, declared
//! with [`var_table!`](crate::var_table) (which also generates typed handles), followed by
//! the rows of its parameter tables ([`webtension::params`]), converted by [`param_rows`].

use serde::{Deserialize, Serialize};
use webtension::params::{ParamDef, Scalar, Tuning};

/// FMI 2.0 causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// `parameter`
    Parameter,
    /// `calculatedParameter`
    CalculatedParameter,
    /// `input`
    Input,
    /// `output`
    Output,
    /// `local`
    Local,
}

impl Causality {
    /// The attribute value.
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
    /// `constant`
    Constant,
    /// `fixed`
    Fixed,
    /// `tunable`
    Tunable,
    /// `discrete`
    Discrete,
    /// `continuous`
    Continuous,
}

impl Variability {
    /// The attribute value.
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
    /// `exact`
    Exact,
    /// `approx`
    Approx,
    /// `calculated`
    Calculated,
}

impl Initial {
    /// The attribute value.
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
    /// `Real`
    Real,
    /// `Integer`
    Integer,
    /// `Boolean`
    Boolean,
    /// `String`
    String,
}

impl VarType {
    /// The element name.
    pub fn as_str(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
        }
    }

    /// `self == other`, usable in `const` (the table's type checks).
    pub const fn same(self, other: VarType) -> bool {
        self as u8 == other as u8
    }
}

/// A start value as declared in the table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Start {
    /// No start value (outputs with `initial = calculated`).
    None,
    /// A Real start value.
    Real(f64),
    /// An Integer start value.
    Integer(i32),
    /// A Boolean start value.
    Boolean(bool),
    /// A String start value.
    String(&'static str),
}

/// One scalar variable of a model.
#[derive(Clone, Copy, Debug)]
pub struct VarDef {
    /// Name.
    pub name: &'static str,
    /// Base type.
    pub ty: VarType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// `initial`, if declared.
    pub initial: Option<Initial>,
    /// Start value.
    pub start: Start,
    /// Unit.
    pub unit: Option<&'static str>,
    /// Display unit.
    pub display_unit: Option<&'static str>,
    /// Lower bound.
    pub min: Option<f64>,
    /// Upper bound.
    pub max: Option<f64>,
    /// Description.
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

    /// A Real input with a start value.
    pub const fn real_input(
        name: &'static str,
        unit: &'static str,
        start: f64,
        variability: Variability,
        description: &'static str,
    ) -> VarDef {
        let mut v = VarDef::base(name, VarType::Real, description);
        v.causality = Causality::Input;
        v.variability = variability;
        v.start = Start::Real(start);
        v.unit = Some(unit);
        v
    }

    /// A Real output computed by the model (initial = calculated).
    pub const fn real_output(
        name: &'static str,
        unit: &'static str,
        variability: Variability,
        description: &'static str,
    ) -> VarDef {
        let mut v = VarDef::base(name, VarType::Real, description);
        v.causality = Causality::Output;
        v.variability = variability;
        v.initial = Some(Initial::Calculated);
        v.unit = Some(unit);
        v
    }

    /// The parameter variable of a parameter-table row (`initial = exact`).
    pub const fn parameter(p: &ParamDef) -> VarDef {
        let ty = match p.default {
            Scalar::Real(_) => VarType::Real,
            Scalar::Integer(_) => VarType::Integer,
            Scalar::Boolean(_) => VarType::Boolean,
        };
        let mut v = VarDef::base(p.name, ty, p.description);
        v.causality = Causality::Parameter;
        v.variability = match p.tuning {
            Tuning::Fixed => Variability::Fixed,
            Tuning::Tunable => Variability::Tunable,
        };
        v.initial = Some(Initial::Exact);
        v.start = match p.default {
            Scalar::Real(x) => Start::Real(x),
            Scalar::Integer(i) => Start::Integer(i),
            Scalar::Boolean(b) => Start::Boolean(b),
        };
        if !p.unit.is_empty() && !matches!(ty, VarType::Boolean) {
            v.unit = Some(p.unit);
        }
        v.display_unit = p.display_unit;
        if !matches!(ty, VarType::Boolean) {
            v.min = p.bound.min();
            v.max = p.bound.max();
        }
        v
    }

    /// With a lower bound.
    pub const fn min(mut self, min: f64) -> VarDef {
        self.min = Some(min);
        self
    }

    /// With an upper bound.
    pub const fn max(mut self, max: f64) -> VarDef {
        self.max = Some(max);
        self
    }

    /// With a display unit.
    pub const fn display(mut self, display_unit: &'static str) -> VarDef {
        self.display_unit = Some(display_unit);
        self
    }

    /// The inputs an output depends on directly.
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

/// The parameter variables of a parameter table, in table order.
pub const fn param_rows<const N: usize>(table: &[ParamDef; N]) -> [VarDef; N] {
    let mut out = [VarDef::base("", VarType::Real, ""); N];
    let mut i = 0;
    while i < N {
        out[i] = VarDef::parameter(&table[i]);
        i += 1;
    }
    out
}

/// `a` followed by `b` (a model's full table from its parts); `N` must be `A + B`.
pub const fn concat<const A: usize, const B: usize, const N: usize>(a: [VarDef; A], b: [VarDef; B]) -> [VarDef; N] {
    assert!(N == A + B, "concat: N must be A + B");
    let mut out = [VarDef::base("", VarType::Real, ""); N];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    while i < N {
        out[i] = b[i - A];
        i += 1;
    }
    out
}

/// The phases in which `fmi2Set*` is allowed at all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SetPhase {
    /// `Instantiated`
    BeforeInit,
    /// `InitializationMode`
    Init,
    /// `StepComplete`
    Stepping,
}

/// A current value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Value {
    /// Real
    Real(f64),
    /// Integer
    Integer(i32),
    /// Boolean
    Boolean(bool),
    /// String
    String(String),
}

impl Value {
    /// Its base type.
    pub fn ty(&self) -> VarType {
        match self {
            Value::Real(_) => VarType::Real,
            Value::Integer(_) => VarType::Integer,
            Value::Boolean(_) => VarType::Boolean,
            Value::String(_) => VarType::String,
        }
    }

    /// As a parameter value (None for a String).
    pub fn scalar(&self) -> Option<Scalar> {
        match self {
            Value::Real(x) => Some(Scalar::Real(*x)),
            Value::Integer(i) => Some(Scalar::Integer(*i)),
            Value::Boolean(b) => Some(Scalar::Boolean(*b)),
            Value::String(_) => None,
        }
    }
}

macro_rules! handle {
    ($(#[$m:meta])* $name:ident) => {
        $(#[$m])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub struct $name(usize);

        impl $name {
            /// The handle of value reference `vr` (the table's macro checks the type).
            #[doc(hidden)]
            pub const fn at(vr: usize) -> $name {
                $name(vr)
            }

            /// Its value reference.
            pub const fn vr(self) -> usize {
                self.0
            }
        }
    };
}

handle!(
    /// The value reference of a Real variable.
    Real
);
handle!(
    /// The value reference of an Integer variable.
    Integer
);
handle!(
    /// The value reference of a Boolean variable.
    Boolean
);

/// The current values of all variables of one instance, indexed by value reference.
///
/// Real, Integer and Boolean values are kept as doubles in one array, one slot per value
/// reference (an `i32` and a Boolean are exact as an `f64`), so that reading or writing one is
/// an index, the same for every type; String values (none of this project's models has one)
/// are kept apart. The type of a slot is its variable's, in the model's table: reads and
/// writes go through typed handles ([`Real`], [`Integer`], [`Boolean`]) that the table macros
/// generate and check against the table at compile time, and the export layer checks every
/// host write against the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Values {
    num: Vec<f64>,
    strings: Vec<(usize, String)>,
}

impl Values {
    /// Start values of a table (outputs without a start value read 0 / false / "").
    pub fn from_table(table: &[VarDef]) -> Values {
        let num = table
            .iter()
            .map(|v| match v.start {
                Start::Real(x) => x,
                Start::Integer(i) => f64::from(i),
                Start::Boolean(b) => f64::from(u8::from(b)),
                Start::String(_) | Start::None => 0.0,
            })
            .collect();
        let strings = table
            .iter()
            .enumerate()
            .filter(|(_, v)| v.ty == VarType::String)
            .map(|(i, v)| (i, if let Start::String(s) = v.start { s.to_owned() } else { String::new() }))
            .collect();
        Values { num, strings }
    }

    /// The Real behind `h`.
    #[inline]
    pub fn real(&self, h: Real) -> f64 {
        // unreachable fallback: handles are checked against the table at compile time
        self.num.get(h.0).copied().unwrap_or(f64::NAN)
    }

    /// The Integer behind `h`.
    #[inline]
    pub fn integer(&self, h: Integer) -> i32 {
        self.num.get(h.0).map_or(i32::MIN, |&x| x as i32)
    }

    /// The Boolean behind `h`.
    #[inline]
    pub fn boolean(&self, h: Boolean) -> bool {
        self.num.get(h.0).is_some_and(|&x| x != 0.0)
    }

    /// Writes the Real behind `h`.
    #[inline]
    pub fn set_real(&mut self, h: Real, x: f64) {
        if let Some(slot) = self.num.get_mut(h.0) {
            *slot = x;
        }
    }

    /// The values of `n` consecutive variables of `table` from `first` as parameter values
    /// (the input of a parameter set's `from_scalars`).
    pub fn scalars(&self, table: &[VarDef], first: usize, n: usize) -> Vec<Scalar> {
        (first..first + n).filter_map(|vr| self.get(table, vr)?.scalar()).collect()
    }

    /// The value at `vr` of `table`'s variable there, any type.
    pub fn get(&self, table: &[VarDef], vr: usize) -> Option<Value> {
        let x = *self.num.get(vr)?;
        Some(match table.get(vr)?.ty {
            VarType::Real => Value::Real(x),
            VarType::Integer => Value::Integer(x as i32),
            VarType::Boolean => Value::Boolean(x != 0.0),
            VarType::String => Value::String(self.string(vr).unwrap_or_default().to_owned()),
        })
    }

    /// The slot at `vr` (a Real, an Integer or a Boolean as a double).
    #[inline]
    pub(crate) fn num(&self, vr: usize) -> Option<f64> {
        self.num.get(vr).copied()
    }

    /// The `len` slots from `first` (a run of computed values; within the table).
    #[inline]
    pub(crate) fn nums(&self, first: usize, len: usize) -> &[f64] {
        &self.num[first..first + len]
    }

    /// The `len` slots from `first`, to write.
    #[inline]
    pub(crate) fn nums_mut(&mut self, first: usize, len: usize) -> &mut [f64] {
        &mut self.num[first..first + len]
    }

    /// The String at `vr`, if it is a String variable.
    pub(crate) fn string(&self, vr: usize) -> Option<&str> {
        self.strings.iter().find(|(i, _)| *i == vr).map(|(_, s)| s.as_str())
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.num.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.num.is_empty()
    }

    /// Overwrites the slot at `vr` (the export layer, after checking `value` against the table).
    #[inline]
    pub(crate) fn put(&mut self, vr: usize, value: Value) {
        match value {
            Value::Real(x) => self.put_num(vr, x),
            Value::Integer(i) => self.put_num(vr, f64::from(i)),
            Value::Boolean(b) => self.put_num(vr, f64::from(u8::from(b))),
            Value::String(s) => match self.strings.iter_mut().find(|(i, _)| *i == vr) {
                Some((_, slot)) => *slot = s,
                None => self.strings.push((vr, s)),
            },
        }
    }

    /// Overwrites the slot at `vr` with a number.
    #[inline]
    pub(crate) fn put_num(&mut self, vr: usize, x: f64) {
        if let Some(slot) = self.num.get_mut(vr) {
            *slot = x;
        }
    }

    /// Checks that the values have the shape of the table (used on deserialized states): one
    /// slot per variable, an integral `i32` in every Integer slot, 0 or 1 in every Boolean
    /// slot, a string for exactly the String variables. A description of the first misfit.
    pub fn check_shape(&self, table: &[VarDef]) -> Result<(), String> {
        if self.num.len() != table.len() {
            return Err(format!("{} values for {} variables", self.num.len(), table.len()));
        }
        for (d, &x) in table.iter().zip(&self.num) {
            let ok = match d.ty {
                VarType::Integer => x.fract() == 0.0 && x >= f64::from(i32::MIN) && x <= f64::from(i32::MAX),
                VarType::Boolean => x == 0.0 || x == 1.0,
                VarType::Real | VarType::String => true,
            };
            if !ok {
                return Err(format!("{} \"{}\" = {x} is not a value of its type", d.ty.as_str(), d.name));
            }
        }
        let mut strings: Vec<usize> = self.strings.iter().map(|(i, _)| *i).collect();
        strings.sort_unstable();
        let want: Vec<usize> = (0..table.len()).filter(|&i| table[i].ty == VarType::String).collect();
        if strings != want {
            return Err("the String values do not match the String variables".into());
        }
        Ok(())
    }
}

/// A value outside what the table allows for its variable: what [`check_bounds`] finds. It is
/// plain data, so a check that passes builds no message; [`BoundViolation::describe`] writes
/// one when the check failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum BoundViolation {
    /// NaN or infinite.
    NotFinite(f64),
    /// Below `min`.
    Below(f64, f64),
    /// Above `max`.
    Above(f64, f64),
}

impl BoundViolation {
    /// The message, naming the variable, the value and the bound with their unit.
    pub(crate) fn describe(self, v: &VarDef) -> String {
        let unit = v.unit.map(|u| format!(" {u}")).unwrap_or_default();
        match self {
            BoundViolation::NotFinite(x) => format!("\"{}\" = {x} is not a finite number", v.name),
            BoundViolation::Below(x, min) => format!("\"{}\" = {x}{unit} is below its minimum {min}{unit}", v.name),
            BoundViolation::Above(x, max) => format!("\"{}\" = {x}{unit} is above its maximum {max}{unit}", v.name),
        }
    }
}

/// Whether a value passes the bound check of its variable's row: finite and within `min`/`max`.
#[inline]
pub(crate) fn check_bounds(v: &VarDef, x: f64) -> Result<(), BoundViolation> {
    check_range(x, v.min.unwrap_or(f64::NEG_INFINITY), v.max.unwrap_or(f64::INFINITY))
}

/// [`check_bounds`] with the bounds taken out of the row beforehand (an absent bound is ±∞).
#[inline(always)]
pub(crate) fn check_range(x: f64, min: f64, max: f64) -> Result<(), BoundViolation> {
    if !x.is_finite() {
        Err(BoundViolation::NotFinite(x))
    } else if x < min {
        Err(BoundViolation::Below(x, min))
    } else if x > max {
        Err(BoundViolation::Above(x, max))
    } else {
        Ok(())
    }
}

/// The value reference of parameter `name` of a table whose rows start at value reference
/// `first` (for ModelStructure dependency lists, in `const`).
pub const fn param_vr(first: usize, table: &[ParamDef], name: &str) -> usize {
    first + webtension::params::position(table, name)
}

/// Declares the inputs and outputs of a model: a `const` array of [`VarDef`] rows (value
/// reference = index) and a struct of typed handles, one per variable, checked against the
/// rows' types at compile time.
///
/// ```ignore
/// var_table! {
///     /// Handles of the plant's inputs and outputs.
///     pub struct V => IO {
///         u_u: Real = real_input("V", 1.75, Variability::Continuous, "unwind drive voltage"),
///         tension: Real = real_output("N", Variability::Continuous, "web tension").min(0.0),
///     }
/// }
/// // V::u_u: fmi2::Real, V::COUNT == 2, IO: [VarDef; 2]
/// ```
///
/// `struct X => ROWS @ (OFFSET) { ... }` declares a table whose value references start at
/// `OFFSET`: variables appended after others (a model's parameters), so that a new version adds
/// variables without moving any value reference. Each table goes in a module of its own.
#[macro_export]
macro_rules! var_table {
    (
        $(#[$meta:meta])*
        $vis:vis struct $handles:ident => $rows:ident {
            $($body:tt)*
        }
    ) => {
        $crate::var_table! {
            $(#[$meta])*
            $vis struct $handles => $rows @ (0) { $($body)* }
        }
    };
    (
        $(#[$meta:meta])*
        $vis:vis struct $handles:ident => $rows:ident @ ($offset:expr) {
            $(
                $id:ident : $ty:ident = $ctor:ident ( $($arg:expr),* $(,)? ) $( . $m:ident ( $($marg:expr),* $(,)? ) )*
            ),* $(,)?
        }
    ) => {
        #[allow(non_camel_case_types, clippy::enum_variant_names)]
        #[repr(usize)]
        enum __VarIndex { $($id),* }

        $(#[$meta])*
        #[derive(Clone, Copy, Debug)]
        $vis struct $handles;

        #[allow(non_upper_case_globals)]
        impl $handles {
            /// Number of inputs and outputs.
            #[allow(dead_code)]
            pub const COUNT: usize = [$(stringify!($id)),*].len();
            $(
                #[doc = concat!("`", stringify!($id), "`")]
                pub const $id: $crate::fmi2::$ty = $crate::fmi2::$ty::at(__VarIndex::$id as usize + $offset);
            )*
        }

        /// The input and output rows (value reference = index + the table's offset).
        $vis const $rows: [$crate::fmi2::VarDef; [$(stringify!($id)),*].len()] = [
            $( $crate::fmi2::VarDef::$ctor(stringify!($id), $($arg),*) $( .$m($($marg),*) )* ),*
        ];

        const _: () = {
            $(
                assert!(
                    $crate::fmi2::VarType::$ty.same($rows[__VarIndex::$id as usize].ty),
                    concat!("the handle type of ", stringify!($id), " differs from its row")
                );
            )*
        };
    };
}
