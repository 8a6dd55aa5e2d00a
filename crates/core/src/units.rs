//! Quantities a person types ("0.5 kgf", "4.9 N", "1.2x") as SI values, from the table of
//! units in `crates/core/data/units.toml` (compiled in). The Python package has no table of its
//! own: `webtension_cosim.units` asks this module, so the two faces cannot disagree about a factor.
//!
//! The rules (docs/studies.md): a bare number is SI in
//! the variable's dimension; `"<number> <unit>"` is `number * factor` and the unit must have
//! the variable's dimension; `"<number>x"` is a factor on a base value.

use std::collections::BTreeMap;
use std::sync::OnceLock;

/// The order of the exponents in a dimension (FMI 2.0 `<BaseUnit>` attributes).
pub const BASE: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

/// Exponents of the SI base units, in [`BASE`] order.
pub type Dims = [i32; 8];

/// One unit: `value_SI = factor * value + offset`, and its dimension.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    /// The unit's name as typed.
    pub name: String,
    /// SI value of 1 of this unit.
    pub factor: f64,
    /// Added after the factor (only units declared by an FMU or an SSD may have one).
    pub offset: f64,
    /// Exponents of the SI base units.
    pub dims: Dims,
}

impl Unit {
    /// Whether both units measure the same dimension.
    pub fn fits(&self, other: &Unit) -> bool {
        self.dims == other.dims
    }
    /// A value of this unit in SI.
    pub fn to_si(&self, x: f64) -> f64 {
        if self.factor == 1.0 && self.offset == 0.0 {
            x
        } else {
            x * self.factor + self.offset
        }
    }
    /// An SI value in this unit.
    pub fn from_si(&self, x: f64) -> f64 {
        if self.factor == 1.0 && self.offset == 0.0 {
            x
        } else {
            (x - self.offset) / self.factor
        }
    }
}

const UNITS_TOML: &str = include_str!("../data/units.toml");

/// A unit from XML: `name` and its `<BaseUnit>` element (FMI 2.0's, or SSP's `ssc:BaseUnit`:
/// the same attributes), absent: dimensionless, factor 1.
pub fn unit_from_xml(name: String, base: Option<roxmltree::Node>) -> Result<Unit, String> {
    let mut dims: Dims = [0; 8];
    let (mut factor, mut offset) = (1.0, 0.0);
    if let Some(b) = base {
        for (i, e) in BASE.iter().enumerate() {
            if let Some(x) = b.attribute(*e) {
                dims[i] = x.trim().parse().map_err(|_| format!("unit {name}: {e}={x:?} is not an integer"))?;
            }
        }
        let num = |a: &str, default: f64| -> Result<f64, String> {
            b.attribute(a).map_or(Ok(default), |x| {
                x.trim().parse().map_err(|_| format!("unit {name}: {a}={x:?} is not a number"))
            })
        };
        factor = num("factor", 1.0)?;
        offset = num("offset", 0.0)?;
    }
    Ok(Unit { name, factor, offset, dims })
}

/// Every unit of units.toml by name.
pub fn table() -> &'static BTreeMap<String, Unit> {
    static TABLE: OnceLock<BTreeMap<String, Unit>> = OnceLock::new();
    TABLE.get_or_init(|| parse_table(UNITS_TOML).expect("units.toml (compiled in) is valid"))
}

fn parse_table(text: &str) -> Result<BTreeMap<String, Unit>, String> {
    let doc: toml::Table = text.parse().map_err(|e| format!("units.toml: {e}"))?;
    if doc.get("format").and_then(|v| v.as_integer()) != Some(1) {
        return Err("units.toml: unsupported format".into());
    }
    let rows = doc.get("unit").and_then(|v| v.as_table()).ok_or("units.toml: no [unit] table")?;
    let mut out = BTreeMap::new();
    for (name, row) in rows {
        let row = row.as_table().ok_or_else(|| format!("units.toml: {name} is not a table"))?;
        let factor =
            row.get("factor").and_then(|v| v.as_float()).ok_or_else(|| format!("units.toml: {name}: no factor"))?;
        let mut dims = [0; 8];
        for (i, b) in BASE.iter().enumerate() {
            if let Some(e) = row.get(*b) {
                dims[i] = e.as_integer().ok_or_else(|| format!("units.toml: {name}.{b} is not an integer"))? as i32;
            }
        }
        out.insert(name.clone(), Unit { name: name.clone(), factor, offset: 0.0, dims });
    }
    Ok(out)
}

/// The names of the units of units.toml in the order of the file (the order in which the
/// Python package lists them).
pub fn names() -> &'static [String] {
    static NAMES: OnceLock<Vec<String>> = OnceLock::new();
    NAMES.get_or_init(|| {
        let doc: toml_edit::DocumentMut = UNITS_TOML.parse().expect("units.toml (compiled in) is valid");
        let rows = doc.get("unit").and_then(|u| u.as_table_like()).expect("units.toml has a [unit] table");
        rows.iter().map(|(k, _)| k.to_string()).collect()
    })
}

/// Why a quantity or a unit was refused: the names and values at fault. Its text (Display) is
/// the message a person reads.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum UnitError {
    /// A unit that units.toml does not have.
    #[error("unknown unit {} (known: {})", super::pytext::py_repr_str(.name), names().join(", "))]
    Unknown {
        /// The unit as given.
        name: String,
    },
    /// Text that is not `<number>`, `<number> <unit>` or `<number>x`.
    #[error("{text:?} is not a number with an optional unit (e.g. '0.5 kgf', '4.9 N', '1.2x')")]
    NotAQuantity {
        /// The text as given.
        text: String,
    },
    /// `"1.2x"` for a variable with no base value.
    #[error("{number}x: a factor needs a base value, and this variable has none")]
    FactorWithoutBase {
        /// The factor.
        number: f64,
    },
    /// A unit of another dimension than the variable's.
    #[error("{}", dimension_message(.unit, .unit_dims, .expected, .expected_dims))]
    Dimension {
        /// The unit given.
        unit: String,
        /// Its dimension.
        unit_dims: Dims,
        /// The variable's unit.
        expected: String,
        /// Its dimension.
        expected_dims: Dims,
    },
    /// A unit with a dimension for a variable that declares none.
    #[error("unit '{unit}' given for a variable without a unit")]
    UnitForUnitless {
        /// The unit given.
        unit: String,
    },
}

/// Callers that still report as text take a unit error's message.
impl From<UnitError> for String {
    fn from(e: UnitError) -> String {
        e.to_string()
    }
}

fn dimension_message(unit: &str, unit_dims: &Dims, expected: &str, expected_dims: &Dims) -> String {
    let mut msg = format!(
        "unit '{unit}' ({}) does not fit '{expected}' ({})",
        describe_dims(unit_dims),
        describe_dims(expected_dims)
    );
    let fitting = units_of_dimension(expected_dims);
    if !fitting.is_empty() {
        msg += &format!("; use one of: {}", fitting.join(", "));
    }
    msg
}

/// The unit `name` of units.toml, or [`UnitError::Unknown`].
pub fn unit(name: &str) -> Result<&'static Unit, UnitError> {
    table().get(name).ok_or_else(|| UnitError::Unknown { name: name.to_string() })
}

/// The names of the units of units.toml with dimension `dims`, in the file's order.
pub fn units_of_dimension(dims: &Dims) -> Vec<&'static str> {
    names().iter().filter(|n| &table()[n.as_str()].dims == dims).map(|n| n.as_str()).collect()
}

/// A dimension as text: "kg m s^-2", "dimensionless".
pub fn describe_dims(dims: &Dims) -> String {
    let parts: Vec<String> = BASE
        .iter()
        .zip(dims)
        .filter(|(_, e)| **e != 0)
        .map(|(b, e)| if *e == 1 { b.to_string() } else { format!("{b}^{e}") })
        .collect();
    if parts.is_empty() {
        "dimensionless".into()
    } else {
        parts.join(" ")
    }
}

/// What a person typed, parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    /// The number.
    pub number: f64,
    /// The unit's name, if one was given.
    pub unit: Option<String>,
    /// `"1.2x"`: a factor on a base value.
    pub relative: bool,
}

/// Length of the number at the start of `s` (the `_NUMBER` pattern of units.py), or None.
fn number_len(s: &str) -> Option<usize> {
    let b = s.as_bytes();
    let mut i = 0;
    if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let int_start = i;
    while i < b.len() && b[i].is_ascii_digit() {
        i += 1;
    }
    let int_digits = i - int_start;
    let mut frac_digits = 0;
    if i < b.len() && b[i] == b'.' {
        let j = i + 1;
        let mut k = j;
        while k < b.len() && b[k].is_ascii_digit() {
            k += 1;
        }
        frac_digits = k - j;
        if int_digits > 0 || frac_digits > 0 {
            i = k;
        }
    }
    if int_digits == 0 && frac_digits == 0 {
        return None;
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut k = i + 1;
        if k < b.len() && (b[k] == b'+' || b[k] == b'-') {
            k += 1;
        }
        let d = k;
        while k < b.len() && b[k].is_ascii_digit() {
            k += 1;
        }
        if k > d {
            i = k;
        }
    }
    Some(i)
}

/// Parses `"<number>"`, `"<number> <unit>"` or `"<number>x"`.
pub fn parse(text: &str) -> Result<Quantity, UnitError> {
    let s = text.trim();
    let bad = || UnitError::NotAQuantity { text: text.to_string() };
    let n = number_len(s).ok_or_else(bad)?;
    let number: f64 = s[..n].parse().map_err(|_| bad())?;
    let rest = s[n..].trim();
    match rest {
        "" => Ok(Quantity { number, unit: None, relative: false }),
        "x" => Ok(Quantity { number, unit: None, relative: true }),
        u => {
            unit(u)?;
            Ok(Quantity { number, unit: Some(u.to_string()), relative: false })
        }
    }
}

/// The SI value of `q` for a variable whose declared unit is `expected` (None: none);
/// `base` is the SI base value of a factor ("1.2x").
pub fn si_value(q: &Quantity, expected: Option<&Unit>, base: Option<f64>) -> Result<f64, UnitError> {
    if q.relative {
        let b = base.ok_or(UnitError::FactorWithoutBase { number: q.number })?;
        return Ok(q.number * b);
    }
    let Some(name) = &q.unit else { return Ok(q.number) };
    let u = unit(name)?;
    match expected {
        Some(e) if !u.fits(e) => Err(UnitError::Dimension {
            unit: name.clone(),
            unit_dims: u.dims,
            expected: e.name.clone(),
            expected_dims: e.dims,
        }),
        None if u.dims != [0; 8] => Err(UnitError::UnitForUnitless { unit: name.clone() }),
        _ => Ok(q.number * u.factor),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kgf_is_g0_newton() {
        let n = unit("N").unwrap();
        assert_eq!(si_value(&parse("0.5 kgf").unwrap(), Some(n), None).unwrap(), 4.903325);
        assert_eq!(si_value(&parse("0.5kgf").unwrap(), Some(n), None).unwrap(), 0.5 * webtension::G0);
        assert_eq!(si_value(&parse("4.9").unwrap(), Some(n), None).unwrap(), 4.9);
        assert_eq!(si_value(&parse("1.2x").unwrap(), Some(n), Some(2.0)).unwrap(), 1.2 * 2.0);
    }

    #[test]
    fn a_unit_of_another_dimension_is_refused_naming_both() {
        let e = si_value(&parse("0.5 kgf").unwrap(), Some(unit("V").unwrap()), None).unwrap_err();
        assert!(matches!(&e, UnitError::Dimension { unit, expected, .. } if unit == "kgf" && expected == "V"), "{e:?}");
        assert!(e.to_string().contains("use one of: V, mV"), "{e}"); // the message lists what fits
        assert_eq!(parse("3 furlong").unwrap_err(), UnitError::Unknown { name: "furlong".into() });
        for bad in ["abc", ".", "x"] {
            assert_eq!(parse(bad).unwrap_err(), UnitError::NotAQuantity { text: bad.into() });
        }
        // a number, then what is not a unit
        assert_eq!(parse("1.2.3").unwrap_err(), UnitError::Unknown { name: ".3".into() });
        assert_eq!(parse("-.5e-3 s").unwrap().number, -0.5e-3);
    }

    #[test]
    fn gram_force_factor_without_base_and_angular_units() {
        let n = unit("N").unwrap();
        assert_eq!(si_value(&parse("250 gf").unwrap(), Some(n), None).unwrap(), 250.0 * 0.00980665);
        let e = si_value(&parse("1.2x").unwrap(), Some(n), None).unwrap_err();
        assert_eq!(e, UnitError::FactorWithoutBase { number: 1.2 });
        let rad_s = unit("rad/s").unwrap();
        let w = si_value(&parse("60 rpm").unwrap(), Some(rad_s), None).unwrap();
        assert!((w - 2.0 * std::f64::consts::PI).abs() <= 1e-15 * w, "{w}");
        let a = si_value(&parse("180 deg").unwrap(), Some(unit("rad").unwrap()), None).unwrap();
        assert!((a - std::f64::consts::PI).abs() <= 1e-15 * a, "{a}");
        // rad/s is not 1/s: FMI counts rad as a base unit
        let e = si_value(&parse("1 rad/s").unwrap(), Some(unit("m/s").unwrap()), None).unwrap_err();
        assert!(matches!(e, UnitError::Dimension { .. }), "{e:?}");
        let e = si_value(&parse("1 N").unwrap(), None, None).unwrap_err();
        assert_eq!(e, UnitError::UnitForUnitless { unit: "N".into() });
    }
}
