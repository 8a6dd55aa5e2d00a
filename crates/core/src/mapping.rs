//! Plant mapping files (docs/plant-contract.md, "The mapping file") and the part of the
//! plant-contract check that decides how a mapped plant is coupled: the same rules as
//! `python/webtension_cosim/mapping.py` and `contract.py`, so that `webtension run --map`
//! couples a third-party roll model exactly as `webtension-cosim run --map` does.
//!
//! A [`Coupling`] gives, for each contract variable that the model offers under another name or
//! in another unit, the model's variable and the linear conversion of its value to the
//! contract's SI unit (`SI = factor * value + offset`). The master applies it wherever the
//! contract name is used: connections, recorded names, start values (`--set plant.tension_0`).
//! A mapping that names a variable the model does not have, a unit of another dimension or a
//! unit nobody defines is refused before any FMU runs, each problem naming the variable.

use super::md::{ModelDescription, VarType};
use super::units::{self, describe_dims, Unit};
use std::collections::BTreeMap;
use std::path::Path;

/// One contract variable: name, role, whether the plant must offer it, its unit (units.toml).
#[derive(Clone, Copy, Debug)]
pub struct Term {
    /// The contract's name.
    pub name: &'static str,
    /// "output", "input" or "parameter" (of the plant).
    pub kind: &'static str,
    /// Whether every plant must offer it.
    pub required: bool,
    /// Its unit, a units.toml name.
    pub unit: &'static str,
}

const fn term(name: &'static str, kind: &'static str, required: bool, unit: &'static str) -> Term {
    Term { name, kind, required, unit }
}

/// The plant contract (contract.py's CONTRACT), in its order.
pub const CONTRACT: [Term; 16] = [
    term("tension", "output", true, "N"),
    term("omega_u", "output", true, "rad/s"),
    term("omega_r", "output", true, "rad/s"),
    term("theta_u", "output", true, "rad"),
    term("theta_r", "output", true, "rad"),
    term("u_u", "input", true, "V"),
    term("u_r", "input", true, "V"),
    term("v_u", "output", false, "m/s"),
    term("v_r", "output", false, "m/s"),
    term("R_u", "output", false, "m"),
    term("R_r", "output", false, "m"),
    term("tension_0", "parameter", false, "N"),
    term("R_u0", "parameter", false, "m"),
    term("C_su", "parameter", false, "N.m"),
    term("C_u", "parameter", false, "N.m"),
    term("b_u", "parameter", false, "N.m.s/rad"),
];

/// The contract variable `name`, if it is one.
pub fn contract_term(name: &str) -> Option<&'static Term> {
    CONTRACT.iter().find(|t| t.name == name)
}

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

/// A mapping file: contract name -> entry.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mapping {
    /// The file, as given (for messages).
    pub source: String,
    /// Contract name -> entry.
    pub entries: BTreeMap<String, Entry>,
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(x) => Some(*x),
        _ => None,
    }
}

/// The mapping of the TOML `text` (from `source`); every problem found, each naming the entry.
pub fn parse_mapping(text: &str, source: &str) -> Result<Mapping, Vec<String>> {
    let data: toml::Table = text.parse().map_err(|e| vec![format!("{source}: not TOML: {e}")])?;
    let mut problems = Vec::new();
    for key in data.keys() {
        if key != "format" && key != "variables" {
            problems.push(format!("{source}: unknown key '{key}' (known: format, [variables])"));
        }
    }
    if let Some(f) = data.get("format") {
        if f.as_integer() != Some(1) {
            problems.push(format!("{source}: format {f}: this version reads format 1"));
        }
    }
    let empty = toml::Table::new();
    let variables = match data.get("variables") {
        None => {
            problems.push(format!("{source}: no [variables] table"));
            &empty
        }
        Some(toml::Value::Table(t)) => t,
        Some(_) => {
            problems.push(format!("{source}: variables must be a table, [variables]"));
            &empty
        }
    };
    let known: Vec<&str> = CONTRACT.iter().map(|t| t.name).collect();
    let mut entries = BTreeMap::new();
    let mut used: BTreeMap<String, String> = BTreeMap::new();
    for (contract, value) in variables {
        let label = format!("{source}: [variables] {contract}");
        if contract_term(contract).is_none() {
            problems.push(format!("{label}: not a contract variable; the contract's are: {}", known.join(", ")));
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
                problems
                    .push(format!("{label}: give the model's name (\"name\") or a table {{ name = ..., unit = ... }}"));
                continue;
            }
        };
        let extra: Vec<&str> =
            table.keys().map(|k| k.as_str()).filter(|k| !["name", "unit", "factor", "offset"].contains(k)).collect();
        if !extra.is_empty() {
            problems.push(format!("{label}: unknown key(s) {} (known: name, unit, factor, offset)", extra.join(", ")));
        }
        let name = match table.get("name").and_then(|n| n.as_str()) {
            Some(n) if !n.is_empty() => n.to_string(),
            _ => {
                problems.push(format!("{label}: no name (the model's variable, e.g. name = \"web_force\")"));
                continue;
            }
        };
        let mut unit = None;
        if let Some(u) = table.get("unit") {
            match u.as_str() {
                Some(u) => {
                    if let Err(e) = units::unit(u) {
                        problems.push(format!("{label}: {e}"));
                    }
                    unit = Some(u.to_string());
                }
                None => problems.push(format!("{label}: unit must be text, e.g. unit = \"kN\"")),
            }
        }
        let mut nums: [Option<f64>; 2] = [None, None];
        for (i, key) in ["factor", "offset"].iter().enumerate() {
            if let Some(v) = table.get(*key) {
                match number(v) {
                    Some(x) if x.is_finite() => nums[i] = Some(x),
                    _ => problems.push(format!("{label}: {key} must be a finite number, got {v}")),
                }
            }
        }
        if nums[0] == Some(0.0) {
            problems.push(format!("{label}: factor 0 would lose the value"));
        }
        if unit.is_some() && (table.contains_key("factor") || table.contains_key("offset")) {
            problems.push(format!("{label}: give either unit or factor/offset, not both"));
        }
        if let Some(other) = used.get(&name) {
            problems.push(format!("{label}: '{name}' is mapped twice (also to {other})"));
        }
        used.insert(name.clone(), contract.clone());
        entries.insert(contract.clone(), Entry { name, unit, factor: nums[0], offset: nums[1] });
    }
    if problems.is_empty() {
        Ok(Mapping { source: source.to_string(), entries })
    } else {
        Err(problems)
    }
}

/// The mapping file at `path`.
pub fn load_mapping(path: &Path) -> Result<Mapping, Vec<String>> {
    let text = std::fs::read_to_string(path).map_err(|e| vec![format!("{}: {e}", path.display())])?;
    parse_mapping(&text, &path.display().to_string())
}

/// The model's variable behind a contract name and its value in SI: `factor * value + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Alias {
    /// The model's variable.
    pub name: String,
    /// SI = factor * value + offset.
    pub factor: f64,
    /// See `factor`.
    pub offset: f64,
    /// The contract unit (the dimension of the value through the alias).
    pub unit: &'static str,
}

impl Alias {
    /// Whether the value is converted (not only renamed).
    pub fn converts(&self) -> bool {
        self.factor != 1.0 || self.offset != 0.0
    }
    /// The unit of the value seen through the alias, as a [`Unit`] of the model's values:
    /// `to_si` gives the contract's SI value, `from_si` the model's (master.py's conversions).
    pub fn as_unit(&self) -> Unit {
        let dims = units::unit(self.unit).expect("contract units are in units.toml").dims;
        Unit { name: self.unit.to_string(), factor: self.factor, offset: self.offset, dims }
    }
}

/// How the master couples a mapped plant: contract name -> alias, for the contract variables
/// that the model offers under another name or in another unit (contract.py's `nontrivial()`).
pub type Coupling = BTreeMap<String, Alias>;

fn base_unit_xml(name: &str) -> String {
    let u = &units::table()[name];
    let attrs: Vec<String> =
        units::BASE.iter().zip(u.dims).filter(|(_, e)| *e != 0).map(|(b, e)| format!("{b}=\"{e}\"")).collect();
    let factor = if u.factor != 1.0 { format!(" factor=\"{:?}\"", u.factor) } else { String::new() };
    format!("<Unit name=\"{name}\"><BaseUnit {}{factor}/></Unit>", attrs.join(" "))
}

/// The coupling of the plant with model description `md` through `mapping` (contract.py's
/// check, its refusals: a required variable missing, a mapped variable missing or of the wrong
/// kind, a unit undefined or of another dimension); every problem, each naming the variable.
pub fn couple(md: &ModelDescription, mapping: &Mapping) -> Result<Coupling, Vec<String>> {
    let mut problems = Vec::new();
    let mut coupling = Coupling::new();
    for t in &CONTRACT {
        let entry = mapping.entries.get(t.name);
        let name = entry.map(|e| e.name.as_str()).unwrap_or(t.name);
        let Some(v) = md.variable(name) else {
            if entry.is_some() {
                problems.push(format!(
                    "{}: the mapping names '{name}', but {} has no variable '{name}'",
                    t.name, md.model_name
                ));
            } else if t.required {
                problems.push(format!(
                    "{}: missing: {} has no variable '{}' (a Real {} in {}); if it has one under another name, map it: {} = \"<its name>\" in the [variables] of the mapping file",
                    t.name, md.model_name, t.name, t.kind, t.unit, t.name
                ));
            }
            continue;
        };
        let label = if name == t.name { t.name.to_string() } else { format!("{} ({name})", t.name) };
        let causalities: &[&str] =
            if t.kind == "parameter" { &["fixed", "tunable"] } else { &["continuous", "discrete"] };
        let mut bad = Vec::new();
        if v.ty != VarType::Real {
            bad.push(format!("is {}, expected Real", v.ty.name()));
        }
        if v.causality != t.kind || !causalities.contains(&v.variability.as_str()) {
            bad.push(format!(
                "is a {} {}, expected {} {}",
                v.variability,
                v.causality,
                causalities.join(" or "),
                t.kind
            ));
        }
        if !bad.is_empty() {
            if t.required || entry.is_some() {
                problems.extend(bad.into_iter().map(|b| format!("{label}: {b}")));
            }
            continue;
        }
        let ours = units::unit(t.unit).expect("contract units are in units.toml");
        let given = entry.and_then(|e| e.unit.as_deref());
        let conv = entry.and_then(|e| e.conversion());
        let from_mapping = |c: (f64, f64)| Unit { name: "mapping".into(), factor: c.0, offset: c.1, dims: ours.dims };
        let (u, source) = match (v.unit.as_deref(), conv, given) {
            (Some(declared), _, _) if md.units.contains_key(declared) => {
                if given.is_some_and(|g| g != declared) || conv.is_some() {
                    problems.push(format!(
                        "{label}: the model declares unit '{declared}'; the mapping's {} is for a variable that declares no unit: remove it",
                        if given.is_some() { "unit" } else { "factor/offset" }
                    ));
                    continue;
                }
                (md.units[declared].clone(), format!("'{declared}' (<UnitDefinitions>)"))
            }
            (Some(_), Some(c), _) | (None, Some(c), _) => (from_mapping(c), "factor/offset of the mapping".into()),
            (Some(declared), None, Some(g)) if g == declared => {
                (units::unit(g).expect("checked").clone(), format!("'{g}' (units.toml, named by the mapping)"))
            }
            (Some(declared), None, _) => {
                let known = units::table().contains_key(declared);
                let define = if known { format!(" ({})", base_unit_xml(declared)) } else { String::new() };
                problems.push(format!(
                    "{label}: unit '{declared}' is not defined in the model description (no <Unit name=\"{declared}\"> in <UnitDefinitions>): define it there{define}, or say what it is in the mapping: {} = {{ name = \"{}\", unit = \"{}\" }}",
                    t.name,
                    v.name,
                    if known { declared } else { "<unit>" }
                ));
                continue;
            }
            (None, None, Some(g)) => {
                (units::unit(g).expect("checked").clone(), format!("'{g}' (units.toml, named by the mapping)"))
            }
            (None, None, None) => {
                (Unit { name: t.unit.into(), factor: 1.0, offset: 0.0, dims: ours.dims }, String::new())
            }
        };
        if u.dims != ours.dims {
            problems.push(format!(
                "{label}: unit {source} is {}, expected {} ({}): not the same quantity",
                describe_dims(&u.dims),
                t.unit,
                describe_dims(&ours.dims)
            ));
            continue;
        }
        let alias = Alias { name: name.to_string(), factor: u.factor, offset: u.offset, unit: t.unit };
        if alias.name != t.name || alias.converts() {
            coupling.insert(t.name.to_string(), alias);
        }
    }
    if problems.is_empty() {
        Ok(coupling)
    } else {
        Err(problems)
    }
}

/// The model description as a study sees a mapped plant (contract.py's `Coupling.view`): the
/// aliased variables by contract name, in the contract's SI units, their start, min and max
/// converted (`x * factor + offset`); the model's own names of them hidden.
pub fn view(md: &ModelDescription, coupling: &Coupling) -> ModelDescription {
    if coupling.is_empty() {
        return md.clone();
    }
    let mut out = md.clone();
    let hidden: Vec<&str> = coupling.values().map(|a| a.name.as_str()).collect();
    out.variables.retain(|v| !hidden.contains(&v.name.as_str()));
    for (contract, a) in coupling {
        let Some(v) = md.variable(&a.name) else { continue };
        let si = |x: f64| x * a.factor + a.offset;
        let (lo, hi) = if a.factor > 0.0 { (v.min.map(si), v.max.map(si)) } else { (v.max.map(si), v.min.map(si)) };
        let start = v.start.as_ref().map(|s| match s.trim().parse::<f64>() {
            Ok(x) => format!("{:?}", si(x)),
            Err(_) => s.clone(),
        });
        let mut w = v.clone();
        w.name = contract.clone();
        w.unit = Some(a.unit.to_string());
        w.start = start;
        w.min = lo;
        w.max = hi;
        out.variables.push(w);
        out.units.insert(a.unit.to_string(), units::unit(a.unit).expect("contract units are in units.toml").clone());
    }
    out
}

/// The plant's entry of a run document's `coupling` (docs/studies.md, "Run ids"):
/// `{"<contract>":{"factor":"<hex>","name":"<model's>","offset":"<hex>"},...}`, keys sorted.
pub fn canonical(coupling: &Coupling) -> String {
    let hex = |x: f64| format!("{:016x}", x.to_bits());
    let json = |s: &str| serde_json::to_string(s).expect("a string serialises");
    let items: Vec<String> = coupling
        .iter()
        .map(|(c, a)| {
            format!(
                "{}:{{\"factor\":\"{}\",\"name\":{},\"offset\":\"{}\"}}",
                json(c),
                hex(a.factor),
                json(&a.name),
                hex(a.offset)
            )
        })
        .collect();
    format!("{{{}}}", items.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_forms_of_an_entry_are_read_and_bad_ones_named() {
        let m = parse_mapping(
            "format = 1\n[variables]\ntension = \"web_force\"\nu_u = { name = \"cmd\", unit = \"mV\" }\nR_u = { name = \"r\", factor = 0.001 }\n",
            "m.toml",
        )
        .unwrap();
        assert_eq!(m.entries["tension"].name, "web_force");
        assert_eq!(m.entries["u_u"].unit.as_deref(), Some("mV"));
        assert_eq!(m.entries["R_u"].conversion(), Some((0.001, 0.0)));
        let e = parse_mapping("[variables]\ntensoin = \"x\"\nu_u = { name = \"a\", unit = \"furlong\" }\nR_u = { name = \"b\", factor = 0 }\n", "m.toml")
            .unwrap_err();
        assert_eq!(e.len(), 3, "{e:?}");
        assert!(e[0].contains("R_u") && e[0].contains("factor 0"), "{e:?}");
        assert!(e[1].contains("tensoin") && e[1].contains("not a contract variable"), "{e:?}");
        assert!(e[2].contains("u_u") && e[2].contains("furlong"), "{e:?}");
    }
}
