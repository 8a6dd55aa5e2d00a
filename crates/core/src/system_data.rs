//! The plant and the controller as a system, as data (`crates/core/data/system.toml`): the
//! paper's cases, the connections of the two FMUs, what a start-up run records, the
//! reference table. Read once, checked, and shared by everything that runs the pair (the
//! Rust master and, through the Python module, the FMPy engine).

use std::sync::OnceLock;

const SYSTEM_TOML: &str = include_str!("../data/system.toml");

/// A controller value of a case: a number, or the plant's declared start of a variable.
#[derive(Clone, Debug, PartialEq)]
pub enum CaseValue {
    /// A Real (SI).
    Num(f64),
    /// An Integer.
    Int(i64),
    /// A Boolean.
    Bool(bool),
    /// "C_hat = C": the plant's declared start value of this variable.
    Nominal(String),
}

/// One of the paper's cases.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Its name (`Case4`).
    pub name: String,
    /// How it is shown to people.
    pub title: String,
    /// The controller values it sets, by name.
    pub controller: Vec<(String, CaseValue)>,
}

/// docs/model.md §5.4: tensions at fixed times of the start-up at 0.5 kgf.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// The times \[s\].
    pub times: Vec<f64>,
    /// Per case, the tension at each time \[kgf\].
    pub kgf: Vec<(String, Vec<f64>)>,
    /// How close a run must come \[kgf\].
    pub tolerance_kgf: f64,
}

/// The whole file.
#[derive(Clone, Debug)]
pub struct SystemData {
    /// The cases, in order.
    pub cases: Vec<Case>,
    /// `feedback` of load-cell feedback.
    pub load_cell_feedback: i64,
    /// (source output, destination input), `<instance>.<variable>`.
    pub connections: Vec<(String, String)>,
    /// What a start-up run records.
    pub record: Vec<String>,
    /// The log categories the masters switch on where an FMU declares them.
    pub status_log_categories: Vec<String>,
    /// The paper's set points \[kgf\].
    pub set_points_kgf: Vec<f64>,
    /// The reference table.
    pub reference: Reference,
}

/// The data, parsed on first use (the file is part of the binary; a malformed one is a bug
/// that the tests catch).
pub fn data() -> &'static SystemData {
    static DATA: OnceLock<SystemData> = OnceLock::new();
    DATA.get_or_init(|| parse(SYSTEM_TOML).unwrap_or_else(|e| panic!("crates/core/data/system.toml: {e}")))
}

/// The case `name`.
pub fn case(name: &str) -> Option<&'static Case> {
    data().cases.iter().find(|c| c.name == name)
}

/// The names of the cases, in order.
pub fn case_names() -> Vec<&'static str> {
    data().cases.iter().map(|c| c.name.as_str()).collect()
}

fn parse(text: &str) -> Result<SystemData, String> {
    let doc: toml::Table = text.parse().map_err(|e| format!("{e}"))?;
    let arr = |v: Option<&toml::Value>, what: &str| -> Result<Vec<toml::Value>, String> {
        v.and_then(|v| v.as_array()).cloned().ok_or_else(|| format!("no array `{what}`"))
    };
    let f64s = |v: &toml::Value, what: &str| -> Result<Vec<f64>, String> {
        v.as_array()
            .ok_or_else(|| format!("`{what}` is not an array"))?
            .iter()
            .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)).ok_or_else(|| format!("`{what}`: {x}")))
            .collect()
    };
    let mut cases = Vec::new();
    for c in arr(doc.get("case"), "case")? {
        let t = c.as_table().ok_or("a [[case]] that is not a table")?;
        let s = |k: &str| t.get(k).and_then(|v| v.as_str()).map(str::to_string).ok_or(format!("case without `{k}`"));
        let mut controller = Vec::new();
        for (k, v) in t.get("controller").and_then(|v| v.as_table()).ok_or("case without `controller`")? {
            let value = match v {
                toml::Value::Float(x) => CaseValue::Num(*x),
                toml::Value::Integer(i) => CaseValue::Int(*i),
                toml::Value::Boolean(b) => CaseValue::Bool(*b),
                toml::Value::String(s) => match s.strip_prefix("plant.") {
                    Some(var) => CaseValue::Nominal(var.to_string()),
                    None => return Err(format!("case value {k} = {s:?}: only \"plant.<variable>\" names a value")),
                },
                other => return Err(format!("case value {k} = {other}")),
            };
            controller.push((k.clone(), value));
        }
        cases.push(Case { name: s("name")?, title: s("title")?, controller });
    }
    let pair = |v: &toml::Value| -> Result<(String, String), String> {
        match v.as_array().map(|a| a.as_slice()) {
            Some([toml::Value::String(a), toml::Value::String(b)]) => Ok((a.clone(), b.clone())),
            _ => Err(format!("a connection that is not [source, destination]: {v}")),
        }
    };
    let strings = |v: Vec<toml::Value>| -> Result<Vec<String>, String> {
        v.into_iter().map(|x| x.as_str().map(str::to_string).ok_or(format!("not a name: {x}"))).collect()
    };
    let refs = doc.get("reference").and_then(|v| v.as_table()).ok_or("no [reference]")?;
    let mut kgf = Vec::new();
    for (k, v) in refs {
        if k != "times" && k != "tolerance_kgf" {
            kgf.push((k.clone(), f64s(v, k)?));
        }
    }
    let times = f64s(refs.get("times").ok_or("reference without times")?, "times")?;
    if kgf.iter().any(|(_, v)| v.len() != times.len()) {
        return Err("a reference row does not have one value per time".into());
    }
    Ok(SystemData {
        cases,
        load_cell_feedback: doc
            .get("load_cell_feedback")
            .and_then(|v| v.as_integer())
            .ok_or("no load_cell_feedback")?,
        connections: arr(doc.get("connections"), "connections")?.iter().map(pair).collect::<Result<_, _>>()?,
        record: strings(arr(doc.get("record"), "record")?)?,
        status_log_categories: strings(arr(doc.get("status_log_categories"), "status_log_categories")?)?,
        set_points_kgf: f64s(doc.get("set_points_kgf").ok_or("no set_points_kgf")?, "set_points_kgf")?,
        reference: Reference {
            times,
            kgf,
            tolerance_kgf: refs.get("tolerance_kgf").and_then(|v| v.as_float()).ok_or("no tolerance_kgf")?,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_holds_the_papers_cases_connections_and_reference() {
        let d = data();
        assert_eq!(case_names(), ["Case1", "Case2", "Case3", "Case4", "LC", "Case5"]);
        let c4 = case("Case4").unwrap();
        assert!(c4.controller.contains(&("feedback".into(), CaseValue::Int(1))));
        assert!(c4.controller.contains(&("C_hat".into(), CaseValue::Nominal("C_u".into()))));
        assert_eq!(d.connections.len(), 7);
        assert_eq!(d.connections[4], ("plant.tension".into(), "controller.tension_meas".into()));
        assert_eq!(d.record.len(), 16);
        assert_eq!(d.reference.times, [1.9, 4.5, 6.9, 9.9]);
        assert_eq!(d.reference.kgf.iter().find(|(k, _)| k == "Case4").unwrap().1[3], 0.509);
        assert_eq!(d.load_cell_feedback, 3);
    }

    #[test]
    fn a_malformed_file_is_refused_naming_the_part() {
        assert!(parse("load_cell_feedback = 3").unwrap_err().contains("case"));
        let bad = SYSTEM_TOML.replace("C_hat = \"plant.C_u\"", "C_hat = \"C_u\"");
        assert!(parse(&bad).unwrap_err().contains("plant.<variable>"));
    }
}
