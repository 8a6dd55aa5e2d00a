//! One definition per parameter: the [`param_table!`](crate::param_table) macro.
//!
//! A parameter set (the plant's, the controller's) is declared once, as a table of rows
//! `name: type = default, "unit", bound, variability, "description"`. From that one table
//! come the parameter struct with its field docs, its `Default`, the metadata rows
//! ([`ParamDef`]: unit, bound, default, whether it may change during a run) from which the
//! FMU variables and the model description are generated, the conversion from and to the
//! FMU's values ([`Scalar`]s), the bound checks with their messages, and lookup by name
//! (used by the friction identification and the study tools). Adding a parameter is one row.
//!
//! Checks that involve more than one parameter (`R_u0 > R_core`, a stable discretisation)
//! stay hand-written next to the table; the bound of a single parameter is table data.
//!
//! The table knows nothing of FMI: it is plain data, so the plant and the controller stay
//! plain Rust. The export layer turns [`ParamDef`]s into variable rows.

use std::fmt;

/// A parameter value as it is stored in an FMU's variables.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scalar {
    /// A Real (f64).
    Real(f64),
    /// An Integer (i32; also enumerations such as `Feedback`).
    Integer(i32),
    /// A Boolean.
    Boolean(bool),
}

impl fmt::Display for Scalar {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Scalar::Real(x) => write!(f, "{x}"),
            Scalar::Integer(i) => write!(f, "{i}"),
            Scalar::Boolean(b) => write!(f, "{b}"),
        }
    }
}

/// The admissible values of one parameter (checked when the parameters are validated;
/// the lower and upper ends also become the variable's `min`/`max` in the model description).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// Any finite value.
    Any,
    /// `>= 0`.
    NonNegative,
    /// `> 0` (the model description can only say `min = 0`).
    Positive,
    /// `>= x`.
    AtLeast(f64),
    /// `lo <= value <= hi`.
    Range(f64, f64),
}

impl Bound {
    /// Whether `x` (finite) satisfies the bound.
    pub fn admits(self, x: f64) -> bool {
        match self {
            Bound::Any => true,
            Bound::NonNegative => x >= 0.0,
            Bound::Positive => x > 0.0,
            Bound::AtLeast(lo) => x >= lo,
            Bound::Range(lo, hi) => x >= lo && x <= hi,
        }
    }

    /// The inclusive lower end (the model description's `min`).
    pub const fn min(self) -> Option<f64> {
        match self {
            Bound::Any => None,
            Bound::NonNegative | Bound::Positive => Some(0.0),
            Bound::AtLeast(lo) | Bound::Range(lo, _) => Some(lo),
        }
    }

    /// The inclusive upper end (the model description's `max`).
    pub const fn max(self) -> Option<f64> {
        match self {
            Bound::Range(_, hi) => Some(hi),
            _ => None,
        }
    }

    /// The bound as text after "must be", with `unit`.
    pub fn describe(self, unit: &str) -> String {
        let u = if unit.is_empty() || unit == "1" { String::new() } else { format!(" {unit}") };
        match self {
            Bound::Any => "finite".into(),
            Bound::NonNegative => format!(">= 0{u}"),
            Bound::Positive => format!("> 0{u}"),
            Bound::AtLeast(lo) => format!(">= {lo}{u}"),
            Bound::Range(lo, hi) => format!("in [{lo}, {hi}]{u}"),
        }
    }
}

/// When a parameter may change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tuning {
    /// Set before the run (FMI `fixed`: before and during initialization only).
    Fixed,
    /// May also change between steps of a running simulation (FMI `tunable`).
    Tunable,
}

/// One row of a parameter table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamDef {
    /// The parameter's name (the struct field and the FMU variable).
    pub name: &'static str,
    /// SI unit as written in the model description (`""`: none).
    pub unit: &'static str,
    /// Display unit (for example `kgf` for a tension in N).
    pub display_unit: Option<&'static str>,
    /// One line for people.
    pub description: &'static str,
    /// The default value.
    pub default: Scalar,
    /// Admissible values.
    pub bound: Bound,
    /// Fixed or tunable.
    pub tuning: Tuning,
}

impl ParamDef {
    /// Checks one value of this parameter; the message names the parameter, value and bound.
    pub fn check(&self, value: Scalar) -> Result<(), String> {
        let x = match value {
            Scalar::Real(x) => x,
            Scalar::Integer(i) => i as f64,
            Scalar::Boolean(_) => return Ok(()),
        };
        let u = if self.unit.is_empty() || self.unit == "1" { String::new() } else { format!(" {}", self.unit) };
        if !x.is_finite() {
            Err(format!("{} = {x}{u} must be finite", self.name))
        } else if !self.bound.admits(x) {
            Err(format!("{} = {x}{u} must be {}", self.name, self.bound.describe(self.unit)))
        } else {
            Ok(())
        }
    }
}

/// A Rust type a parameter can have, and how it maps onto a [`Scalar`].
pub trait ParamType: Sized {
    /// The value as stored in the FMU.
    fn to_scalar(&self) -> Scalar;
    /// The value from the FMU's store; an error names the parameter.
    fn from_scalar(value: Scalar, name: &str) -> Result<Self, String>;
}

impl ParamType for f64 {
    fn to_scalar(&self) -> Scalar {
        Scalar::Real(*self)
    }
    fn from_scalar(value: Scalar, name: &str) -> Result<Self, String> {
        match value {
            Scalar::Real(x) => Ok(x),
            other => Err(format!("{name} is a Real parameter, got {other}")),
        }
    }
}

impl ParamType for i32 {
    fn to_scalar(&self) -> Scalar {
        Scalar::Integer(*self)
    }
    fn from_scalar(value: Scalar, name: &str) -> Result<Self, String> {
        match value {
            Scalar::Integer(i) => Ok(i),
            other => Err(format!("{name} is an Integer parameter, got {other}")),
        }
    }
}

impl ParamType for bool {
    fn to_scalar(&self) -> Scalar {
        Scalar::Boolean(*self)
    }
    fn from_scalar(value: Scalar, name: &str) -> Result<Self, String> {
        match value {
            Scalar::Boolean(b) => Ok(b),
            other => Err(format!("{name} is a Boolean parameter, got {other}")),
        }
    }
}

/// What a parameter struct declared with [`param_table!`](crate::param_table) offers.
pub trait ParamSet: Sized + Clone + PartialEq + Default {
    /// The rows, in declaration order (the FMU's value-reference order).
    fn table() -> &'static [ParamDef];
    /// The values in table order.
    fn to_scalars(&self) -> Vec<Scalar>;
    /// Builds the set from values in table order (types checked, bounds not).
    fn from_scalars(values: &[Scalar]) -> Result<Self, String>;

    /// Every single-parameter bound violated (empty: all within their bounds).
    fn bound_errors(&self) -> Vec<String> {
        Self::table().iter().zip(self.to_scalars()).filter_map(|(d, v)| d.check(v).err()).collect()
    }

    /// `Ok` if `new` differs from `self` in tunable parameters only; otherwise the error names
    /// the first fixed parameter that changed.
    fn check_only_tunables_differ(&self, new: &Self) -> Result<(), String> {
        for (d, (a, b)) in Self::table().iter().zip(self.to_scalars().into_iter().zip(new.to_scalars())) {
            if d.tuning == Tuning::Fixed && a != b {
                return Err(format!("{} is fixed: it cannot change during a run ({a} -> {b})", d.name));
            }
        }
        Ok(())
    }

    /// The value of the parameter `name`, if the set has it.
    fn get(&self, name: &str) -> Option<Scalar> {
        let i = Self::table().iter().position(|d| d.name == name)?;
        self.to_scalars().get(i).copied()
    }

    /// Sets the parameter `name` (type checked; bounds are checked by validation).
    fn set(&mut self, name: &str, value: Scalar) -> Result<(), String> {
        let i =
            Self::table().iter().position(|d| d.name == name).ok_or_else(|| format!("no parameter named {name:?}"))?;
        let mut all = self.to_scalars();
        all[i] = value;
        *self = Self::from_scalars(&all)?;
        Ok(())
    }
}

/// Declares a parameter set: the struct, its `Default`, its [`ParamDef`] table and the
/// [`ParamSet`] conversions, from one row per parameter.
///
/// ```
/// use webtension::param_table;
/// use webtension::params::{Bound::*, ParamSet};
///
/// param_table! {
///     /// A tiny example.
///     pub struct Example {
///         length: f64 = 0.3, "m", Positive, Fixed, "Length of the web between the rolls";
///         mode: i32 = 1, "", Range(1.0, 3.0), Fixed, "Operating mode";
///         enabled: bool = true, "", Any, Tunable, "Whether the thing is on";
///     }
/// }
///
/// let e = Example::default();
/// assert_eq!(e.length, 0.3);
/// assert_eq!(Example::table()[1].name, "mode");
/// let bad = Example { length: 0.0, ..Example::default() };
/// assert_eq!(bad.bound_errors(), vec!["length = 0 m must be > 0 m".to_string()]);
/// ```
///
/// A field's type is `f64`, `i32`, `bool` or a fieldless enum with `#[repr(i32)]`-like
/// discriminants that implements [`ParamType`] (stored as an Integer).
#[macro_export]
macro_rules! param_table {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $(
                $field:ident : $ty:ident = $default:expr , $unit:literal , $bound:expr , $tuning:ident ,
                $desc:literal $(, display $du:literal)? ;
            )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        #[allow(non_snake_case)]
        $vis struct $name {
            $(
                #[doc = $desc]
                #[doc = ""]
                #[doc = concat!("Unit: `", $unit, "`.")]
                pub $field: $ty,
            )*
        }

        impl Default for $name {
            fn default() -> Self {
                $name { $($field: $default,)* }
            }
        }

        impl $name {
            /// Number of parameters.
            pub const COUNT: usize = [$(stringify!($field)),*].len();
            /// The rows, in declaration order.
            pub const TABLE: [$crate::params::ParamDef; [$(stringify!($field)),*].len()] = [
                $(
                    $crate::params::ParamDef {
                        name: stringify!($field),
                        unit: $unit,
                        display_unit: $crate::__param_display!($($du)?),
                        description: $desc,
                        default: $crate::__param_scalar!($ty, $default),
                        bound: $bound,
                        tuning: $crate::params::Tuning::$tuning,
                    },
                )*
            ];
        }

        impl $crate::params::ParamSet for $name {
            fn table() -> &'static [$crate::params::ParamDef] {
                &Self::TABLE
            }
            fn to_scalars(&self) -> Vec<$crate::params::Scalar> {
                vec![$($crate::params::ParamType::to_scalar(&self.$field)),*]
            }
            fn from_scalars(values: &[$crate::params::Scalar]) -> Result<Self, String> {
                if values.len() != Self::COUNT {
                    return Err(format!(
                        "{} needs {} values, got {}", stringify!($name), Self::COUNT, values.len()
                    ));
                }
                let mut it = values.iter().copied();
                Ok($name {
                    $(
                        $field: $crate::params::ParamType::from_scalar(
                            it.next().unwrap_or($crate::params::Scalar::Boolean(false)),
                            stringify!($field),
                        )?,
                    )*
                })
            }
        }
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __param_display {
    () => {
        None
    };
    ($du:literal) => {
        Some($du)
    };
}

#[doc(hidden)]
#[macro_export]
macro_rules! __param_scalar {
    (f64, $e:expr) => {
        $crate::params::Scalar::Real($e)
    };
    (i32, $e:expr) => {
        $crate::params::Scalar::Integer($e)
    };
    (bool, $e:expr) => {
        $crate::params::Scalar::Boolean($e)
    };
    ($other:ident, $e:expr) => {
        $crate::params::Scalar::Integer($e as i32)
    };
}

/// Position of the parameter `name` in `table`, in a `const` context (panics at compile
/// time when used in a `const` with a name the table does not have).
pub const fn position(table: &[ParamDef], name: &str) -> usize {
    let mut i = 0;
    while i < table.len() {
        if str_eq(table[i].name, name) {
            return i;
        }
        i += 1;
    }
    panic!("no parameter of that name in the table")
}

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::Bound::*;
    use super::*;

    crate::param_table! {
        /// Test set.
        pub struct Demo {
            a: f64 = 1.5, "m", Positive, Fixed, "A length";
            n: i32 = 2, "", Range(1.0, 3.0), Tunable, "A mode";
            on: bool = false, "", Any, Fixed, "A switch";
            t: f64 = 4.9, "N", NonNegative, Tunable, "A tension", display "kgf";
        }
    }

    #[test]
    fn the_table_carries_every_row() {
        assert_eq!(Demo::COUNT, 4);
        let t = Demo::table();
        assert_eq!(t[0].name, "a");
        assert_eq!(t[0].default, Scalar::Real(1.5));
        assert_eq!(t[1].default, Scalar::Integer(2));
        assert_eq!(t[1].bound.max(), Some(3.0));
        assert_eq!(t[3].display_unit, Some("kgf"));
        assert_eq!(t[3].tuning, Tuning::Tunable);
        assert_eq!(position(t, "on"), 2);
    }

    #[test]
    fn round_trip_and_lookup() {
        let d = Demo::default();
        assert_eq!(Demo::from_scalars(&d.to_scalars()).unwrap(), d);
        let mut e = d.clone();
        e.set("t", Scalar::Real(2.0)).unwrap();
        assert_eq!(e.t, 2.0);
        assert_eq!(e.get("n"), Some(Scalar::Integer(2)));
        assert!(e.set("t", Scalar::Integer(2)).unwrap_err().contains("Real"));
        assert!(e.set("nope", Scalar::Real(0.0)).is_err());
    }

    #[test]
    fn bounds_name_the_parameter_and_the_bound() {
        let bad = Demo { a: 0.0, n: 7, on: true, t: f64::NAN };
        assert_eq!(
            bad.bound_errors(),
            vec!["a = 0 m must be > 0 m", "n = 7 must be in [1, 3]", "t = NaN N must be finite"]
        );
        assert!(Demo::default().bound_errors().is_empty());
    }
}
