//! Plant mapping files (docs/plant-contract.md, "The mapping file"): how a third-party
//! plant's variables meet the plant contract.
//!
//! ```toml
//! format = 1                                  # optional; 1 is the only format
//! [variables]
//! tension = "web_force"                       # contract name = the model's name
//! omega_u = { name = "unwind_speed" }         # the same, as a table
//! u_u = { name = "unwind_cmd", unit = "V" }   # a unit (units.toml) for a model that declares none
//! R_u = { name = "r_unwind", factor = 0.001, offset = 0.0 }   # or the conversion itself
//! ```
//!
//! This module reads and checks the file's form only (every problem found, each naming the
//! entry, in the order of the file); whether the named variables exist and what their units
//! are is the contract check's business ([`super::contract`]).

use super::contract::{ContractError, CONTRACT};
use super::pytext::{get_close_matches, py_path, py_repr_toml};
use super::units;
use std::path::Path;

/// One `[variables]` entry: the contract variable is the model's `name`, with an optional
/// units.toml `unit` or `factor`/`offset` for a model variable that declares no unit.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// The model's variable.
    pub name: String,
    /// A units.toml unit.
    pub unit: Option<String>,
    /// SI = factor * value + offset.
    pub factor: Option<f64>,
    /// See `factor`.
    pub offset: Option<f64>,
}

impl Entry {
    /// (factor, offset) given in the file, None if it gives neither.
    pub fn conversion(&self) -> Option<(f64, f64)> {
        if self.factor.is_none() && self.offset.is_none() {
            return None;
        }
        Some((self.factor.unwrap_or(1.0), self.offset.unwrap_or(0.0)))
    }
}

/// A mapping file: contract name -> entry, in the file's order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mapping {
    /// The file, as Python's `str(Path(...))` shows it (for messages).
    pub source: String,
    /// (contract name, entry), in the order of the file.
    pub entries: Vec<(String, Entry)>,
}

impl Mapping {
    /// The entry of the contract variable `contract`, if the file has one.
    pub fn get(&self, contract: &str) -> Option<&Entry> {
        self.entries.iter().find(|(c, _)| c == contract).map(|(_, e)| e)
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(x) => Some(*x),
        _ => None,
    }
}

/// Whether a TOML value equals Python's `1` (`1`, `1.0` and `true` do).
fn is_one(v: &toml::Value) -> bool {
    matches!(v, toml::Value::Integer(1) | toml::Value::Boolean(true)) || v.as_float() == Some(1.0)
}

/// A TOML parse error on one line: its message and where ("(at line 3, column 11)").
fn toml_error(text: &str, e: &toml::de::Error) -> String {
    let message = e.message().trim().replace('\n', "; ");
    match e.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
            format!("{message} (at line {line}, column {column})")
        }
        None => message,
    }
}

/// The keys of the table at `path` of the document `text`, in the file's order (toml's own
/// tables are sorted).
fn key_order(doc: &toml_edit::DocumentMut, path: &[&str]) -> Vec<String> {
    let mut table: &dyn toml_edit::TableLike = doc.as_table();
    for p in path {
        match table.get(p).and_then(|i| i.as_table_like()) {
            Some(t) => table = t,
            None => return Vec::new(),
        }
    }
    table.iter().map(|(k, _)| k.to_string()).collect()
}

/// `table`'s entries in the order of `order` (any left out, in table order, after them).
fn in_order<'a>(table: &'a toml::Table, order: &[String]) -> Vec<(&'a String, &'a toml::Value)> {
    let mut out: Vec<(&String, &toml::Value)> = order.iter().filter_map(|k| table.get_key_value(k.as_str())).collect();
    out.extend(table.iter().filter(|(k, _)| !order.contains(k)));
    out
}

/// The mapping of the TOML `text` (from `source`, as messages name it); every problem found,
/// each naming the entry, in the order of the file (mapping.py's `parse_mapping`).
pub fn parse_mapping(text: &str, source: &str) -> Result<Mapping, Vec<ContractError>> {
    let file = source.to_string();
    let data: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        vec![ContractError::NotToml { file: file.clone(), message: toml_error(text, &e) }]
    })?;
    let doc: Option<toml_edit::DocumentMut> = text.parse().ok();
    let order = |path: &[&str]| doc.as_ref().map(|d| key_order(d, path)).unwrap_or_default();
    let mut problems = Vec::new();
    for (key, _) in in_order(&data, &order(&[])) {
        if key != "format" && key != "variables" {
            problems.push(ContractError::UnknownKey { file: file.clone(), key: key.clone() });
        }
    }
    if let Some(f) = data.get("format") {
        if !is_one(f) {
            problems.push(ContractError::UnknownFormat { file: file.clone(), format: py_repr_toml(f) });
        }
    }
    let empty = toml::Table::new();
    let variables = match data.get("variables") {
        None => {
            problems.push(ContractError::NoVariables { file: file.clone() });
            &empty
        }
        Some(toml::Value::Table(t)) => t,
        Some(_) => {
            problems.push(ContractError::VariablesNotATable { file: file.clone() });
            &empty
        }
    };
    let known: Vec<&str> = CONTRACT.iter().map(|t| t.name).collect();
    let mut entries: Vec<(String, Entry)> = Vec::new();
    let mut used: Vec<(String, String)> = Vec::new();
    for (contract, value) in in_order(variables, &order(&["variables"])) {
        let entry = contract.clone();
        if !known.contains(&contract.as_str()) {
            let hint = get_close_matches(contract, &known, 1, 0.6).first().map(|s| s.to_string());
            problems.push(ContractError::NotAContractVariable { file: file.clone(), entry, hint });
            continue;
        }
        let one;
        let table = match value {
            toml::Value::String(s) => {
                let mut t = toml::Table::new();
                t.insert("name".into(), toml::Value::String(s.clone()));
                one = t;
                &one
            }
            toml::Value::Table(t) => t,
            _ => {
                problems.push(ContractError::EntryNotANameOrTable { file: file.clone(), entry });
                continue;
            }
        };
        let extra: Vec<String> =
            table.keys().filter(|k| !["name", "unit", "factor", "offset"].contains(&k.as_str())).cloned().collect();
        if !extra.is_empty() {
            problems.push(ContractError::EntryUnknownKeys { file: file.clone(), entry: entry.clone(), keys: extra });
        }
        let name = match table.get("name").and_then(|n| n.as_str()) {
            Some(n) if !n.is_empty() => n.to_string(),
            _ => {
                problems.push(ContractError::EntryWithoutName { file: file.clone(), entry });
                continue;
            }
        };
        let mut unit = None;
        if let Some(u) = table.get("unit") {
            match u.as_str() {
                Some(u) => {
                    if units::unit(u).is_err() {
                        problems.push(ContractError::EntryUnknownUnit {
                            file: file.clone(),
                            entry: entry.clone(),
                            unit: u.to_string(),
                        });
                    }
                    unit = Some(u.to_string());
                }
                None => problems.push(ContractError::EntryUnitNotText { file: file.clone(), entry: entry.clone() }),
            }
        }
        let mut nums: [Option<f64>; 2] = [None, None];
        for (i, key) in ["factor", "offset"].into_iter().enumerate() {
            if let Some(v) = table.get(key) {
                match number(v) {
                    Some(x) if x.is_finite() => nums[i] = Some(x),
                    _ => problems.push(ContractError::EntryNotANumber {
                        file: file.clone(),
                        entry: entry.clone(),
                        key,
                        value: py_repr_toml(v),
                    }),
                }
            }
        }
        if nums[0] == Some(0.0) {
            problems.push(ContractError::EntryFactorZero { file: file.clone(), entry: entry.clone() });
        }
        if unit.is_some() && (table.contains_key("factor") || table.contains_key("offset")) {
            problems.push(ContractError::EntryUnitAndConversion { file: file.clone(), entry: entry.clone() });
        }
        match used.iter_mut().find(|(n, _)| *n == name) {
            Some(slot) => {
                problems.push(ContractError::MappedTwice {
                    file: file.clone(),
                    entry: entry.clone(),
                    name: name.clone(),
                    other: slot.1.clone(),
                });
                slot.1 = contract.clone();
            }
            None => used.push((name.clone(), contract.clone())),
        }
        entries.push((contract.clone(), Entry { name, unit, factor: nums[0], offset: nums[1] }));
    }
    if problems.is_empty() {
        Ok(Mapping { source: file, entries })
    } else {
        Err(problems)
    }
}

/// The mapping file at `path` (its messages name it as Python's `str(Path(path))`); a file
/// that cannot be read is the one problem [`ContractError::Unreadable`].
pub fn load_mapping(path: &Path) -> Result<Mapping, Vec<ContractError>> {
    let text = std::fs::read_to_string(path).map_err(|e| vec![ContractError::unreadable(path, &e)])?;
    parse_mapping(&text, &py_path(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_forms_of_an_entry_are_read_and_bad_ones_named_in_file_order() {
        let m = parse_mapping(
            "format = 1\n[variables]\ntension = \"web_force\"\nu_u = { name = \"cmd\", unit = \"mV\" }\nR_u = { name = \"r\", factor = 0.001 }\n",
            "m.toml",
        )
        .unwrap();
        assert_eq!(m.get("tension").unwrap().name, "web_force");
        assert_eq!(m.get("u_u").unwrap().unit.as_deref(), Some("mV"));
        assert_eq!(m.get("R_u").unwrap().conversion(), Some((0.001, 0.0)));
        let order: Vec<&str> = m.entries.iter().map(|(c, _)| c.as_str()).collect();
        assert_eq!(order, ["tension", "u_u", "R_u"]);
        let e = parse_mapping("[variables]\ntensoin = \"x\"\nu_u = { name = \"a\", unit = \"furlong\" }\nR_u = { name = \"b\", factor = 0 }\n", "m.toml")
            .unwrap_err();
        assert!(
            matches!(&e[..], [
                ContractError::NotAContractVariable { entry, hint: Some(h), .. },
                ContractError::EntryUnknownUnit { unit, .. },
                ContractError::EntryFactorZero { entry: r, .. },
            ] if entry == "tensoin" && h == "tension" && unit == "furlong" && r == "R_u"),
            "{e:?}"
        );
        assert!(
            e[1].to_string().starts_with("m.toml: [variables] u_u: unknown unit 'furlong' (known: 1, %, N, kN,"),
            "{}",
            e[1]
        );
    }

    #[test]
    fn format_is_compared_as_python_compares_it() {
        for ok in ["format = 1", "format = 1.0", "format = true"] {
            assert!(parse_mapping(&format!("{ok}\n[variables]\n"), "m").is_ok(), "{ok}");
        }
        let e = parse_mapping("format = \"1\"\n[variables]\n", "m").unwrap_err();
        assert!(matches!(&e[..], [ContractError::UnknownFormat { format, .. }] if format == "'1'"), "{e:?}");
        assert_eq!(e[0].to_string(), "m: format '1': this version reads format 1");
        let e = parse_mapping("[variables\n", "x.toml").unwrap_err();
        assert!(
            matches!(&e[..], [ContractError::NotToml { .. }]) && e[0].to_string().starts_with("x.toml: not TOML: "),
            "{e:?}"
        );
    }
}
