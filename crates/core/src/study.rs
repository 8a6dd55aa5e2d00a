//! A batch study as data, as docs/studies.md defines it (the reference both masters follow,
//! `python/webtension_cosim/spec.py` being the Python side): the study file (TOML) and the
//! inline form, the checks before any run, the runs in study order, Latin-hypercube and
//! Monte Carlo sampling (SplitMix64), and the run ids (SHA-256 of a canonical document).

use super::md::{ModelDescription, VarType, Variable};
use super::units;
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The result-table format of docs/studies.md.
pub const FORMAT: i64 = 1;
/// A value as a person typed it (TOML or the command line).
#[derive(Clone, Debug, PartialEq)]
pub enum Raw {
    /// true / false
    Bool(bool),
    /// a TOML integer
    Int(i64),
    /// a TOML float
    Float(f64),
    /// text: "0.5 kgf", "1.2x", "3", "true"
    Str(String),
}

impl Raw {
    fn from_toml(v: &toml::Value) -> Option<Raw> {
        Some(match v {
            toml::Value::Boolean(b) => Raw::Bool(*b),
            toml::Value::Integer(i) => Raw::Int(*i),
            toml::Value::Float(x) => Raw::Float(*x),
            toml::Value::String(s) => Raw::Str(s.clone()),
            _ => return None,
        })
    }
    /// As Python's repr() would show it.
    pub fn repr(&self) -> String {
        match self {
            Raw::Bool(b) => if *b { "True" } else { "False" }.into(),
            Raw::Int(i) => i.to_string(),
            Raw::Float(x) => py_float(*x),
            Raw::Str(s) => format!("'{s}'"),
        }
    }
}

pub use super::pytext::py_float;

/// Named values, in order.
pub type Values<T> = Vec<(String, T)>;

/// A typed SI value of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Val {
    /// Real (SI)
    Real(f64),
    /// Integer
    Int(i64),
    /// Boolean
    Bool(bool),
}

/// One swept variable: values (a grid axis) or bounds (a sampled axis).
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// `<instance>.<variable>`.
    pub name: String,
    /// Grid values.
    pub values: Vec<Raw>,
    /// Bounds of a sampled axis.
    pub range: Option<(Raw, Raw)>,
}

/// A study (the fields of spec.Study).
#[derive(Clone, Debug)]
pub struct Study {
    /// Base case.
    pub case: String,
    /// Axes in order.
    pub axes: Vec<Axis>,
    /// Explicit points.
    pub points: Vec<Vec<(String, Raw)>>,
    /// Fixed values.
    pub set: Vec<(String, Raw)>,
    /// .ssv files per instance.
    pub ssv: Vec<(String, PathBuf)>,
    /// Samples of the sampled axes.
    pub samples: i64,
    /// "lhs" or "mc".
    pub method: String,
    /// Seed of the samples.
    pub seed: u64,
    /// Stop time, s.
    pub stop_time: f64,
    /// Communication step, s.
    pub step_size: f64,
    /// Trajectories to keep.
    pub record: Vec<String>,
    /// Settling band, N.
    pub settle_band: f64,
    /// Name.
    pub name: String,
    /// FMU paths of the study file, if any.
    pub plant: Option<PathBuf>,
    /// See `plant`.
    pub controller: Option<PathBuf>,
    /// A mapping file: the plant coupled through it (docs/plant-contract.md).
    pub plant_map: Option<PathBuf>,
    /// Take the plant's outputs as free of its inputs.
    pub assume_no_feedthrough: bool,
}

impl Default for Study {
    fn default() -> Self {
        Study {
            case: "Case4".into(),
            axes: Vec::new(),
            points: Vec::new(),
            set: Vec::new(),
            ssv: Vec::new(),
            samples: 0,
            method: "lhs".into(),
            seed: 0,
            stop_time: 10.0,
            step_size: 1e-3,
            record: Vec::new(),
            settle_band: 0.3,
            name: "study".into(),
            plant: None,
            controller: None,
            plant_map: None,
            assume_no_feedthrough: false,
        }
    }
}

/// One problem of a study, naming the place (the axis, the key, the option) and the value at
/// fault. Its text is the line a person reads.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StudyProblem {
    /// The study file cannot be read or is not TOML.
    #[error("{}: {reason}", path.display())]
    File {
        /// The study file.
        path: PathBuf,
        /// The reader's or the parser's message.
        reason: String,
    },
    /// A table the study file does not have.
    #[error("unknown table [{table}] (known: {known})")]
    UnknownTable {
        /// The table.
        table: String,
        /// The known tables, comma-separated.
        known: String,
    },
    /// A key a table does not have.
    #[error("[{table}]: unknown key '{key}'{known}")]
    UnknownKey {
        /// The table.
        table: &'static str,
        /// The key.
        key: String,
        /// " (known: ...)", or "".
        known: String,
    },
    /// An `[[axis]]` without `name`.
    #[error("[[axis]] #{number}: no name")]
    AxisWithoutName {
        /// Its position in the file, from 1.
        number: usize,
    },
    /// An axis given wrongly (its keys, values, range, or twice).
    #[error("axis {axis}: {reason}")]
    Axis {
        /// The axis, `<instance>.<variable>`.
        axis: String,
        /// What is wrong.
        reason: String,
    },
    /// A setting of the study file with a wrong value.
    #[error("{setting}: {reason}")]
    Setting {
        /// `[table] key`.
        setting: String,
        /// What is wrong.
        reason: String,
    },
    /// A setting's value in the wrong unit or with an unknown one.
    #[error("{setting}: {source}")]
    SettingUnit {
        /// `[table] key`.
        setting: String,
        /// The unit problem.
        source: units::UnitError,
    },
    /// A command-line item of the inline form that does not parse.
    #[error("{option} '{item}': {reason}")]
    Argument {
        /// `--set` or `--sample`.
        option: &'static str,
        /// The item as given.
        item: String,
        /// What is wrong.
        reason: &'static str,
    },
    /// A case the core does not know.
    #[error("case '{case}': unknown; known: {known}")]
    UnknownCase {
        /// The case asked for.
        case: String,
        /// The known cases, comma-separated.
        known: String,
    },
    /// A name that is not `<plant|controller>.<variable>`.
    #[error("{place}: '{name}' is not '<plant|controller>.<variable>'")]
    NotAName {
        /// Where it was given ("set x", "axis x (value 2)", ...).
        place: String,
        /// The name.
        name: String,
    },
    /// A variable the FMU does not have.
    #[error("{place}: {model} has no variable '{variable}'{hint}")]
    NoVariable {
        /// Where it was given.
        place: String,
        /// The FMU's model name.
        model: String,
        /// The variable asked for.
        variable: String,
        /// " (did you mean ...?)", a mapping's renaming, or "".
        hint: String,
    },
    /// A variable that cannot be set (not a parameter or input, or constant).
    #[error("{place}: {name} is {variability} {causality}; only parameters and inputs can be set")]
    NotSettable {
        /// Where it was given.
        place: String,
        /// `<instance>.<variable>`.
        name: String,
        /// Its variability.
        variability: String,
        /// Its causality.
        causality: String,
    },
    /// An input that a connection sets.
    #[error("{place}: {name} is connected to {driver}, which sets it")]
    Connected {
        /// Where it was given.
        place: String,
        /// `<instance>.<variable>`.
        name: String,
        /// The output connected to it.
        driver: String,
    },
    /// A variable of a type that cannot be set.
    #[error("{place}: {name} is {ty}; only Real, Integer and Boolean can be set")]
    Type {
        /// Where it was given.
        place: String,
        /// `<instance>.<variable>`.
        name: String,
        /// Its type.
        ty: &'static str,
    },
    /// A value that does not fit its variable (a Boolean, an Integer, not finite).
    #[error("{place}: {value}: {reason}")]
    Value {
        /// Where it was given.
        place: String,
        /// The value as typed (Python's repr).
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// A value in a unit that does not fit, or an unknown unit.
    #[error("{place}: {value}: {source}")]
    Unit {
        /// Where it was given.
        place: String,
        /// The value as typed (Python's repr).
        value: String,
        /// The unit problem.
        source: units::UnitError,
    },
    /// A value outside the FMU's min or max.
    #[error("{place}: {value} is {shown}{unit}, {side} the FMU's {bound} {}{unit}", py_float(*limit))]
    Bound {
        /// Where it was given.
        place: String,
        /// The value as typed (Python's repr).
        value: String,
        /// The value in the FMU's unit.
        shown: String,
        /// `" <unit>"`, or `""`.
        unit: String,
        /// "below" or "above".
        side: &'static str,
        /// "min" or "max".
        bound: &'static str,
        /// The bound, in the FMU's unit.
        limit: f64,
    },
    /// A stop time or communication step that is not a positive number.
    #[error("{what} {} s: must be positive", py_float(*seconds))]
    NotPositive {
        /// "stop time" or "communication step".
        what: &'static str,
        /// The value, s.
        seconds: f64,
    },
    /// A stop time that is not a whole number of communication steps.
    #[error("stop time {} s is not a whole number of steps of {} s", py_float(*stop), py_float(*step))]
    NotWholeSteps {
        /// Stop time, s.
        stop: f64,
        /// Communication step, s.
        step: f64,
    },
    /// A name to record that is not a variable.
    #[error("record: '{name}'{reason}")]
    Record {
        /// The name.
        name: String,
        /// `": no such variable"`, or `" is not '<plant|controller>.<variable>'"`.
        reason: &'static str,
    },
    /// An `.ssv` file for an instance that is not plant or controller.
    #[error("ssv: unknown instance '{instance}' (plant or controller)")]
    SsvInstance {
        /// The instance given.
        instance: String,
    },
    /// An `.ssv` file that cannot be read.
    #[error("ssv {instance} = {}: {source}", path.display())]
    Ssv {
        /// The instance.
        instance: String,
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        source: super::ssp::SspError,
    },
    /// An explicit point given wrongly.
    #[error("point {point}: {reason}")]
    Point {
        /// The point (its name, or its values).
        point: String,
        /// What is wrong.
        reason: String,
    },
    /// Sampling settings that do not fit together.
    #[error("{0}")]
    Sampling(&'static str),
    /// A sampling method other than "lhs" and "mc".
    #[error("sampling method '{method}': use 'lhs' or 'mc'")]
    Method {
        /// The method given.
        method: String,
    },
    /// A time option (`--stop`, `--step`) that is not a time.
    #[error("{option} {reason}")]
    Seconds {
        /// The option.
        option: String,
        /// The value and what is wrong with it.
        reason: String,
    },
    /// A study whose plan has no run.
    #[error("the study has no runs")]
    NoRuns,
}

impl From<StudyProblem> for String {
    fn from(p: StudyProblem) -> String {
        p.to_string()
    }
}

/// Every problem of a study, found before any run.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyError {
    /// The problems, in the order they were found.
    pub problems: Vec<StudyProblem>,
}

impl StudyError {
    /// A study error of one problem.
    pub fn one(p: StudyProblem) -> Self {
        StudyError { problems: vec![p] }
    }
    /// Each problem's text.
    pub fn messages(&self) -> Vec<String> {
        self.problems.iter().map(|p| p.to_string()).collect()
    }
}

impl std::error::Error for StudyError {}

impl std::fmt::Display for StudyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.messages().join("\n"))
    }
}

/// A number in seconds (a bare number, or a quantity with a time unit).
fn time_value(v: &Raw, setting: &str) -> Result<f64, StudyProblem> {
    let unit = |source| StudyProblem::SettingUnit { setting: setting.into(), source };
    let q = match v {
        Raw::Int(i) => units::Quantity { number: *i as f64, unit: None, relative: false },
        Raw::Float(x) => units::Quantity { number: *x, unit: None, relative: false },
        Raw::Str(s) => units::parse(s).map_err(unit)?,
        Raw::Bool(_) => {
            return Err(StudyProblem::Setting {
                setting: setting.into(),
                reason: format!("{} is not a number", v.repr()),
            })
        }
    };
    if q.relative {
        return Err(StudyProblem::Setting {
            setting: setting.into(),
            reason: format!("{} cannot be a factor", v.repr()),
        });
    }
    units::si_value(&q, Some(units::unit("s").map_err(unit)?), None).map_err(unit)
}

/// A study from a TOML file (docs/studies.md, "The study file").
pub fn load_study(path: &Path) -> Result<Study, StudyError> {
    let file = |reason: String| StudyError::one(StudyProblem::File { path: path.into(), reason });
    let text = std::fs::read_to_string(path).map_err(|e| file(e.to_string()))?;
    let data: toml::Table = text.parse().map_err(|e: toml::de::Error| file(e.to_string()))?;
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("study");
    study_from_toml(&data, path.parent().unwrap_or(Path::new(".")), stem)
}

/// A study from a parsed TOML document; relative paths resolve against `base`.
pub fn study_from_toml(data: &toml::Table, base: &Path, name: &str) -> Result<Study, StudyError> {
    let mut problems = Vec::new();
    let known = ["study", "set", "axis", "point", "sampling", "fmus", "metrics", "ssv"];
    for key in data.keys() {
        if !known.contains(&key.as_str()) {
            let mut k = known.to_vec();
            k.sort();
            problems.push(StudyProblem::UnknownTable { table: key.clone(), known: k.join(", ") });
        }
    }
    let empty = toml::Table::new();
    let table = |k: &str| data.get(k).and_then(|v| v.as_table()).unwrap_or(&empty);
    let s = table("study");
    for key in s.keys() {
        if !["name", "case", "stop_time", "step_size", "record"].contains(&key.as_str()) {
            problems.push(StudyProblem::UnknownKey { table: "study", key: key.clone(), known: String::new() });
        }
    }
    let mut axes = Vec::new();
    for (i, a) in data.get("axis").and_then(|v| v.as_array()).map(|v| v.as_slice()).unwrap_or(&[]).iter().enumerate() {
        let Some(a) = a.as_table() else { continue };
        let Some(aname) = a.get("name").and_then(|v| v.as_str()) else {
            problems.push(StudyProblem::AxisWithoutName { number: i + 1 });
            continue;
        };
        let extra: Vec<&str> =
            a.keys().map(|k| k.as_str()).filter(|k| !["name", "values", "range"].contains(k)).collect();
        let axis = |reason: String| StudyProblem::Axis { axis: aname.into(), reason };
        if !extra.is_empty() {
            problems.push(axis(format!("unknown key(s) {}", extra.join(", "))));
        }
        match (a.get("values"), a.get("range")) {
            (Some(v), None) => match v.as_array() {
                Some(vs) if !vs.is_empty() => {
                    let values: Option<Vec<Raw>> = vs.iter().map(Raw::from_toml).collect();
                    match values {
                        Some(values) => axes.push(Axis { name: aname.into(), values, range: None }),
                        None => problems.push(axis("values must be numbers, strings or booleans".into())),
                    }
                }
                _ => problems.push(axis("values must be a non-empty list".into())),
            },
            (None, Some(r)) => match r
                .as_array()
                .filter(|r| r.len() == 2)
                .and_then(|r| Some((Raw::from_toml(&r[0])?, Raw::from_toml(&r[1])?)))
            {
                Some(range) => axes.push(Axis { name: aname.into(), values: Vec::new(), range: Some(range) }),
                None => problems.push(axis("range must be [low, high]".into())),
            },
            _ => problems.push(axis("give either values = [...] or range = [low, high]".into())),
        }
    }
    let sampling = table("sampling");
    for key in sampling.keys() {
        if !["method", "samples", "seed"].contains(&key.as_str()) {
            problems.push(StudyProblem::UnknownKey { table: "sampling", key: key.clone(), known: String::new() });
        }
    }
    let fmus = table("fmus");
    for key in fmus.keys() {
        if !["plant", "controller", "plant_map", "assume_no_feedthrough"].contains(&key.as_str()) {
            problems.push(StudyProblem::UnknownKey {
                table: "fmus",
                key: key.clone(),
                known: " (known: plant, controller, plant_map, assume_no_feedthrough)".into(),
            });
        }
    }
    let assume = match fmus.get("assume_no_feedthrough") {
        None => false,
        Some(toml::Value::Boolean(b)) => *b,
        Some(_) => {
            problems.push(StudyProblem::Setting {
                setting: "[fmus] assume_no_feedthrough".into(),
                reason: "give true or false".into(),
            });
            false
        }
    };
    let metrics = table("metrics");
    let mut band = 0.3;
    if let Some(v) = metrics.get("settle_band") {
        let setting = "[metrics] settle_band";
        let unit = |source| StudyProblem::SettingUnit { setting: setting.into(), source };
        let wrong = |reason: &str| StudyProblem::Setting { setting: setting.into(), reason: reason.into() };
        match Raw::from_toml(v).ok_or_else(|| wrong("not a value")).and_then(|r| {
            let q = match &r {
                Raw::Int(i) => units::Quantity { number: *i as f64, unit: None, relative: false },
                Raw::Float(x) => units::Quantity { number: *x, unit: None, relative: false },
                Raw::Str(s) => units::parse(s).map_err(unit)?,
                Raw::Bool(_) => return Err(wrong("not a number")),
            };
            units::si_value(&q, Some(units::unit("N").map_err(unit)?), None).map_err(unit)
        }) {
            Ok(b) => band = b,
            Err(e) => problems.push(e),
        }
    }
    let mut study = Study { name: name.into(), ..Default::default() };
    for key in ["stop_time", "step_size"] {
        if let Some(v) = s.get(key) {
            let setting = format!("[study] {key}");
            match Raw::from_toml(v)
                .ok_or_else(|| StudyProblem::Setting { setting: setting.clone(), reason: "not a value".into() })
                .and_then(|r| time_value(&r, &setting))
            {
                Ok(x) if key == "stop_time" => study.stop_time = x,
                Ok(x) => study.step_size = x,
                Err(e) => problems.push(e),
            }
        }
    }
    if !problems.is_empty() {
        return Err(StudyError { problems });
    }
    let rel = |v: Option<&toml::Value>| -> Option<PathBuf> {
        let p = PathBuf::from(v?.as_str()?);
        Some(if p.is_absolute() { p } else { base.join(p) })
    };
    let pairs = |t: &toml::Table| -> Vec<(String, Raw)> {
        t.iter().filter_map(|(k, v)| Some((k.clone(), Raw::from_toml(v)?))).collect()
    };
    study.case = s.get("case").and_then(|v| v.as_str()).unwrap_or("Case4").to_string();
    study.axes = axes;
    study.points = data
        .get("point")
        .and_then(|v| v.as_array())
        .map(|ps| ps.iter().filter_map(|p| p.as_table()).map(pairs).collect())
        .unwrap_or_default();
    study.set = pairs(table("set"));
    study.ssv = table("ssv").iter().filter_map(|(k, v)| Some((k.clone(), rel(Some(v))?))).collect();
    study.samples = sampling.get("samples").and_then(|v| v.as_integer()).unwrap_or(0);
    study.method = sampling.get("method").and_then(|v| v.as_str()).unwrap_or("lhs").to_string();
    study.seed = sampling.get("seed").and_then(|v| v.as_integer()).unwrap_or(0) as u64;
    study.record = s
        .get("record")
        .and_then(|v| v.as_array())
        .map(|r| r.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
        .unwrap_or_default();
    study.settle_band = band;
    if let Some(n) = s.get("name").and_then(|v| v.as_str()) {
        study.name = n.into();
    }
    study.plant = rel(fmus.get("plant"));
    study.controller = rel(fmus.get("controller"));
    study.plant_map = rel(fmus.get("plant_map"));
    study.assume_no_feedthrough = assume;
    Ok(study)
}

/// The inline form: `--set NAME=V` (fixed) or `NAME=V1,V2,...` (a grid axis), `--sample
/// NAME=LOW..HIGH` (a sampled axis). Returns (fixed values, axes).
pub fn inline(sets: &[String], samples: &[String]) -> Result<(Values<Raw>, Vec<Axis>), StudyError> {
    let mut fixed = Vec::new();
    let mut axes = Vec::new();
    let mut problems = Vec::new();
    for item in sets {
        let Some((name, text)) = item.split_once('=') else {
            problems.push(StudyProblem::Argument {
                option: "--set",
                item: item.clone(),
                reason: "expected NAME=VALUE[,VALUE...]",
            });
            continue;
        };
        let values: Vec<Raw> =
            text.split(',').map(str::trim).filter(|s| !s.is_empty()).map(|s| Raw::Str(s.into())).collect();
        match values.len() {
            0 => problems.push(StudyProblem::Argument { option: "--set", item: item.clone(), reason: "no value" }),
            1 => fixed.push((name.trim().to_string(), values.into_iter().next().expect("one"))),
            _ => axes.push(Axis { name: name.trim().into(), values, range: None }),
        }
    }
    for item in samples {
        let parsed = item.split_once('=').and_then(|(n, t)| t.split_once("..").map(|(lo, hi)| (n, lo, hi)));
        match parsed {
            Some((n, lo, hi)) => axes.push(Axis {
                name: n.trim().into(),
                values: Vec::new(),
                range: Some((Raw::Str(lo.trim().into()), Raw::Str(hi.trim().into()))),
            }),
            None => problems.push(StudyProblem::Argument {
                option: "--sample",
                item: item.clone(),
                reason: "expected NAME=LOW..HIGH",
            }),
        }
    }
    if problems.is_empty() {
        Ok((fixed, axes))
    } else {
        Err(StudyError { problems })
    }
}

// ---------------------------------------------------------------------------- sampling

/// The study's random numbers: SplitMix64, doubles in [0, 1).
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// Seeded.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// The next 64 bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// The next double in [0, 1).
    pub fn next_double(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9007199254740992.0)
    }
}

/// n points in [0, 1)^dims (rows: samples).
pub fn unit_samples(method: &str, n: usize, dims: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64::new(seed);
    if method == "mc" {
        return (0..n).map(|_| (0..dims).map(|_| rng.next_double()).collect()).collect();
    }
    let mut cols = Vec::new();
    for _ in 0..dims {
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            let k = (rng.next_double() * (i + 1) as f64) as usize;
            perm.swap(i, k);
        }
        let col: Vec<f64> = (0..n).map(|i| (perm[i] as f64 + rng.next_double()) / n as f64).collect();
        cols.push(col);
    }
    (0..n).map(|i| (0..dims).map(|j| cols[j][i]).collect()).collect()
}

// ---------------------------------------------------------------------------- resolving

/// The two FMUs of a study as the checks see them.
pub struct Infos<'a> {
    /// WebPlant (or a third-party plant).
    pub plant: &'a ModelDescription,
    /// TensionController.
    pub controller: &'a ModelDescription,
    /// The plant's coupling through a mapping file (empty: the plant as it is); run ids include it.
    pub coupling: &'a super::contract::Aliases,
}

impl Infos<'_> {
    fn get(&self, inst: &str) -> Option<&ModelDescription> {
        match inst {
            "plant" => Some(self.plant),
            "controller" => Some(self.controller),
            _ => None,
        }
    }
}

/// The SI value of an FMU's declared start (Real through its unit).
pub fn start_si(md: &ModelDescription, v: &Variable) -> Option<Val> {
    let s = v.start.as_ref()?.trim();
    Some(match v.ty {
        VarType::Real => {
            let x: f64 = s.parse().ok()?;
            Val::Real(md.declared_unit(v).map(|u| u.to_si(x)).unwrap_or(x))
        }
        VarType::Integer | VarType::Enumeration => Val::Int(s.parse().ok()?),
        VarType::Boolean => Val::Bool(s == "true" || s == "1"),
        VarType::String => return None,
    })
}

fn valid_name(name: &str) -> bool {
    let Some((inst, var)) = name.split_once('.') else { return false };
    let mut chars = var.chars();
    (inst == "plant" || inst == "controller")
        && chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

struct Resolver<'a> {
    infos: &'a Infos<'a>,
    problems: Vec<StudyProblem>,
    bad_names: BTreeSet<String>,
    case_si: BTreeMap<String, Val>,
}

impl<'a> Resolver<'a> {
    fn variable(&mut self, name: &str, where_: &str) -> Option<&'a Variable> {
        if self.bad_names.contains(name) {
            return None;
        }
        let before = self.problems.len();
        let v = self.variable_inner(name, where_.split(" (").next().unwrap_or(where_));
        if v.is_none() && self.problems.len() > before {
            self.bad_names.insert(name.into());
        }
        v
    }

    fn variable_inner(&mut self, name: &str, where_: &str) -> Option<&'a Variable> {
        if !valid_name(name) {
            self.problems.push(StudyProblem::NotAName { place: where_.into(), name: name.into() });
            return None;
        }
        let (inst, var) = name.split_once('.').expect("valid");
        let md = self.infos.get(inst).expect("plant or controller");
        let Some(v) = md.variable(var) else {
            let names: Vec<&str> = md.variables.iter().map(|v| v.name.as_str()).collect();
            let renamed = self.infos.coupling.iter().find(|(_, a)| a.name == var).filter(|_| inst == "plant");
            let hint = match (renamed, super::pytext::get_close_matches(var, &names, 1, 0.6).first()) {
                (Some((c, _)), _) => format!(" (the mapping file makes it the contract's '{c}': use {inst}.{c})"),
                (None, Some(close)) => format!(" (did you mean '{close}'?)"),
                (None, None) => String::new(),
            };
            self.problems.push(StudyProblem::NoVariable {
                place: where_.into(),
                model: md.model_name.clone(),
                variable: var.into(),
                hint,
            });
            return None;
        };
        if !(v.causality == "parameter" || v.causality == "input") || v.variability == "constant" {
            self.problems.push(StudyProblem::NotSettable {
                place: where_.into(),
                name: name.into(),
                variability: v.variability.clone(),
                causality: v.causality.clone(),
            });
            return None;
        }
        if let Some((src, _)) = crate::system_data::data().connections.iter().find(|(_, d)| d == name) {
            self.problems.push(StudyProblem::Connected {
                place: where_.into(),
                name: name.into(),
                driver: src.clone(),
            });
            return None;
        }
        if !matches!(v.ty, VarType::Real | VarType::Integer | VarType::Boolean) {
            self.problems.push(StudyProblem::Type { place: where_.into(), name: name.into(), ty: v.ty.name() });
            return None;
        }
        Some(v)
    }

    fn base_si(&self, name: &str, fixed: &[(String, Val)]) -> Option<f64> {
        let val = fixed
            .iter()
            .rev()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
            .or_else(|| self.case_si.get(name).copied())
            .or_else(|| {
                let (inst, var) = name.split_once('.')?;
                let md = self.infos.get(inst)?;
                start_si(md, md.variable(var)?)
            })?;
        match val {
            Val::Real(x) => Some(x),
            Val::Int(i) => Some(i as f64),
            Val::Bool(_) => None,
        }
    }

    fn value(&mut self, name: &str, text: &Raw, where_: &str, fixed: &[(String, Val)]) -> Option<Val> {
        let v = self.variable(name, where_)?;
        let (inst, _) = name.split_once('.').expect("valid");
        let md = self.infos.get(inst).expect("known");
        let value = text.repr();
        let wrong = |reason: String| StudyProblem::Value { place: where_.into(), value: value.clone(), reason };
        match v.ty {
            VarType::Boolean => match text {
                Raw::Bool(b) => Some(Val::Bool(*b)),
                Raw::Str(s) if s.trim().eq_ignore_ascii_case("true") || s.trim().eq_ignore_ascii_case("false") => {
                    Some(Val::Bool(s.trim().eq_ignore_ascii_case("true")))
                }
                _ => {
                    self.problems.push(wrong(format!("{name} is Boolean; give true or false")));
                    None
                }
            },
            VarType::Integer | VarType::Enumeration => {
                let i = match text {
                    Raw::Int(i) => Some(*i),
                    Raw::Str(s) => s.trim().parse::<i64>().ok(),
                    _ => None,
                };
                let Some(i) = i else {
                    self.problems.push(wrong(format!("{name} is Integer; give a whole number")));
                    return None;
                };
                self.check_bounds(where_, &value, v, &Val::Int(i), i as f64, "");
                Some(Val::Int(i))
            }
            _ => {
                let declared = md.declared_unit(v);
                let unit = |source| StudyProblem::Unit { place: where_.into(), value: value.clone(), source };
                let r = (|| -> Result<f64, StudyProblem> {
                    let q = match text {
                        Raw::Int(i) => units::Quantity { number: *i as f64, unit: None, relative: false },
                        Raw::Float(x) => units::Quantity { number: *x, unit: None, relative: false },
                        Raw::Str(s) => units::parse(s).map_err(unit)?,
                        Raw::Bool(b) => {
                            return Err(wrong(format!("{} is not a number", if *b { "True" } else { "False" })))
                        }
                    };
                    let base = if q.relative { self.base_si(name, fixed) } else { None };
                    units::si_value(&q, declared.as_ref(), base).map_err(unit)
                })();
                let x = match r {
                    Ok(x) => x,
                    Err(e) => {
                        self.problems.push(e);
                        return None;
                    }
                };
                if !x.is_finite() {
                    self.problems.push(wrong("not a finite number".into()));
                    return None;
                }
                let xd = declared.as_ref().map(|u| u.from_si(x)).unwrap_or(x);
                let unit = v.unit.as_deref().map(|u| format!(" {u}")).unwrap_or_default();
                self.check_bounds(where_, &value, v, &Val::Real(x), xd, &unit);
                Some(Val::Real(x))
            }
        }
    }

    fn check_bounds(&mut self, place: &str, value: &str, v: &Variable, si: &Val, declared: f64, unit: &str) {
        let shown = match si {
            Val::Real(x) => py_float(*x),
            Val::Int(i) => i.to_string(),
            Val::Bool(b) => b.to_string(),
        };
        let bound = |side, bound, limit| StudyProblem::Bound {
            place: place.into(),
            value: value.into(),
            shown: shown.clone(),
            unit: unit.into(),
            side,
            bound,
            limit,
        };
        if let Some(min) = v.min.filter(|m| declared < *m) {
            self.problems.push(bound("below", "min", min));
        }
        if let Some(max) = v.max.filter(|m| declared > *m) {
            self.problems.push(bound("above", "max", max));
        }
    }
}

/// One run of a study.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// Position in the study.
    pub index: usize,
    /// Its id.
    pub run_id: String,
    /// Every value it sets (fixed values, then its axis values), SI.
    pub values: Vec<(String, Val)>,
    /// Its axis values only.
    pub axes: Vec<(String, Val)>,
}

/// The parameters of an `.ssv` file as raw values ("<value> <unit>" for a Real with a unit).
fn ssv_values(path: &Path, instance: &str) -> Result<Vec<(String, Raw)>, super::ssp::SspError> {
    use super::ssp::ParamValue;
    Ok(super::ssp::read_ssv(path)?
        .into_iter()
        .filter_map(|(n, v)| {
            let raw = match v {
                ParamValue::Real(x, Some(u)) => Raw::Str(format!("{} {u}", py_float(x))),
                ParamValue::Real(x, None) => Raw::Str(py_float(x)),
                ParamValue::Integer(i) => Raw::Str(i.to_string()),
                ParamValue::Boolean(b) => Raw::Str(b.to_string()),
                ParamValue::String(_) => return None,
            };
            Some((format!("{instance}.{n}"), raw))
        })
        .collect())
}

/// The controller values of `case` (SI), its "C_hat = C" references resolved from the plant's
/// model description `plant` (a plant that does not declare the variable leaves the
/// controller's own default in place: the value is left out).
pub fn case_si(case: &crate::system_data::Case, plant: &ModelDescription) -> Values<Val> {
    use crate::system_data::CaseValue;
    let mut out = Vec::new();
    for (name, value) in &case.controller {
        let v = match value {
            CaseValue::Num(x) => Val::Real(*x),
            CaseValue::Int(i) => Val::Int(*i),
            CaseValue::Bool(b) => Val::Bool(*b),
            CaseValue::Nominal(var) => match plant.variable(var).and_then(|v| start_si(plant, v)) {
                Some(v) => v,
                None => continue,
            },
        };
        out.push((name.clone(), v));
    }
    out
}

/// Every run of `study`, in study order, with its id; every problem found, before any run.
pub fn plan(study: &Study, infos: &Infos) -> Result<Vec<Run>, StudyError> {
    let mut r = Resolver { infos, problems: Vec::new(), bad_names: BTreeSet::new(), case_si: BTreeMap::new() };
    let Some(case) = crate::system_data::case(&study.case) else {
        let known = crate::system_data::case_names().join(", ");
        return Err(StudyError::one(StudyProblem::UnknownCase { case: study.case.clone(), known }));
    };
    for (name, v) in case_si(case, infos.plant) {
        r.case_si.insert(format!("controller.{name}"), v);
    }
    if study.stop_time.is_nan() || study.stop_time <= 0.0 || !study.stop_time.is_finite() {
        r.problems.push(StudyProblem::NotPositive { what: "stop time", seconds: study.stop_time });
    }
    if study.step_size.is_nan() || study.step_size <= 0.0 || !study.step_size.is_finite() {
        r.problems.push(StudyProblem::NotPositive { what: "communication step", seconds: study.step_size });
    } else {
        let n = study.stop_time / study.step_size;
        if (n - n.round()).abs() > 1e-6 {
            r.problems.push(StudyProblem::NotWholeSteps { stop: study.stop_time, step: study.step_size });
        }
    }
    for name in &study.record {
        match name.split_once('.') {
            Some((inst, var)) if infos.get(inst).is_some() => {
                if infos.get(inst).and_then(|md| md.variable(var)).is_none() {
                    r.problems.push(StudyProblem::Record { name: name.clone(), reason: ": no such variable" });
                }
            }
            _ => r
                .problems
                .push(StudyProblem::Record { name: name.clone(), reason: " is not '<plant|controller>.<variable>'" }),
        }
    }
    // fixed values: the .ssv files, then [set] (which wins)
    let mut fixed_text: Vec<(String, Raw)> = Vec::new();
    let put = |list: &mut Vec<(String, Raw)>, k: String, v: Raw| match list.iter_mut().find(|(n, _)| *n == k) {
        Some(slot) => slot.1 = v,
        None => list.push((k, v)),
    };
    for (inst, path) in &study.ssv {
        if infos.get(inst).is_none() {
            r.problems.push(StudyProblem::SsvInstance { instance: inst.clone() });
            continue;
        }
        match ssv_values(path, inst) {
            Ok(vals) => vals.into_iter().for_each(|(k, v)| put(&mut fixed_text, k, v)),
            Err(source) => r.problems.push(StudyProblem::Ssv { instance: inst.clone(), path: path.clone(), source }),
        }
    }
    for (k, v) in &study.set {
        put(&mut fixed_text, k.clone(), v.clone());
    }
    let mut fixed: Vec<(String, Val)> = Vec::new();
    for (name, text) in &fixed_text {
        if let Some(x) = r.value(name, text, &format!("set {name}"), &fixed) {
            fixed.push((name.clone(), x));
        }
    }
    let grid_axes: Vec<&Axis> = study.axes.iter().filter(|a| a.range.is_none()).collect();
    let sampled_axes: Vec<&Axis> = study.axes.iter().filter(|a| a.range.is_some()).collect();
    let mut seen = BTreeSet::new();
    for a in &study.axes {
        if !seen.insert(a.name.clone()) {
            r.problems.push(StudyProblem::Axis { axis: a.name.clone(), reason: "given twice".into() });
        }
    }
    let mut point_names: Vec<String> = Vec::new();
    for p in &study.points {
        for (name, _) in p {
            if seen.contains(name) {
                r.problems.push(StudyProblem::Point { point: name.clone(), reason: "also an axis".into() });
            }
            if !point_names.contains(name) {
                point_names.push(name.clone());
            }
        }
    }
    for p in &study.points {
        let missing: Vec<&str> =
            point_names.iter().filter(|n| !p.iter().any(|(k, _)| k == *n)).map(|s| s.as_str()).collect();
        if !missing.is_empty() {
            r.problems.push(StudyProblem::Point {
                point: format!("{p:?}"),
                reason: format!("has no value for {} (every point sets the same names)", missing.join(", ")),
            });
        }
    }
    let mut grid_values: Vec<Vec<Option<Val>>> = Vec::new();
    for a in &grid_axes {
        let vals = a
            .values
            .iter()
            .enumerate()
            .map(|(i, t)| r.value(&a.name, t, &format!("axis {} (value {})", a.name, i + 1), &fixed))
            .collect();
        grid_values.push(vals);
    }
    let mut bounds = Vec::new();
    for a in &sampled_axes {
        let (lo_t, hi_t) = a.range.as_ref().expect("sampled");
        let lo = r.value(&a.name, lo_t, &format!("axis {} (low)", a.name), &fixed);
        let hi = r.value(&a.name, hi_t, &format!("axis {} (high)", a.name), &fixed);
        let v = a.name.split_once('.').and_then(|(i, n)| infos.get(i)?.variable(n));
        if let Some(v) = v.filter(|v| v.ty != VarType::Real) {
            r.problems.push(StudyProblem::Axis {
                axis: a.name.clone(),
                reason: format!("a range needs a Real variable, {} is {}", a.name, v.ty.name()),
            });
        } else if let (Some(Val::Real(l)), Some(Val::Real(h))) = (lo, hi) {
            if l.is_nan() || h.is_nan() || l >= h {
                r.problems.push(StudyProblem::Axis {
                    axis: a.name.clone(),
                    reason: format!("range low {} is not below high {}", py_float(l), py_float(h)),
                });
            }
        }
        bounds.push((lo, hi));
    }
    if !sampled_axes.is_empty() && study.samples <= 0 {
        r.problems
            .push(StudyProblem::Sampling("sampled axes need samples > 0 ([sampling] samples = N, or --samples N)"));
    }
    if study.samples > 0 && sampled_axes.is_empty() {
        r.problems.push(StudyProblem::Sampling("samples given but no axis has a range"));
    }
    if study.method != "lhs" && study.method != "mc" {
        r.problems.push(StudyProblem::Method { method: study.method.clone() });
    }
    let mut point_values: Vec<Vec<(String, Option<Val>)>> = Vec::new();
    for (j, p) in study.points.iter().enumerate() {
        let pv = p
            .iter()
            .map(|(name, text)| (name.clone(), r.value(name, text, &format!("point {} {name}", j + 1), &fixed)))
            .collect();
        point_values.push(pv);
    }
    for name in &point_names {
        if fixed.iter().any(|(n, _)| n == name) {
            r.problems.push(StudyProblem::Point { point: name.clone(), reason: "also a fixed value in [set]".into() });
        }
    }
    for a in &study.axes {
        if study.set.iter().any(|(n, _)| *n == a.name) {
            r.problems.push(StudyProblem::Axis { axis: a.name.clone(), reason: "also a fixed value in [set]".into() });
        }
    }
    if !r.problems.is_empty() {
        return Err(StudyError { problems: r.problems });
    }
    let some = |v: &Option<Val>| v.expect("checked: no problem left");
    let mut samples: Vec<Vec<(String, Val)>> = vec![Vec::new()];
    if !sampled_axes.is_empty() {
        samples = unit_samples(&study.method, study.samples as usize, sampled_axes.len(), study.seed)
            .into_iter()
            .map(|u| {
                sampled_axes
                    .iter()
                    .zip(&bounds)
                    .zip(u)
                    .map(|((a, (lo, hi)), x)| {
                        let (Val::Real(lo), Val::Real(hi)) = (some(lo), some(hi)) else { unreachable!("Real checked") };
                        (a.name.clone(), Val::Real(lo + (hi - lo) * x))
                    })
                    .collect()
            })
            .collect();
    }
    let mut grid: Vec<Vec<(String, Val)>> = vec![Vec::new()];
    for (a, vals) in grid_axes.iter().zip(&grid_values) {
        let mut next = Vec::new();
        for g in &grid {
            for v in vals {
                let mut row = g.clone();
                row.push((a.name.clone(), some(v)));
                next.push(row);
            }
        }
        grid = next;
    }
    let points: Vec<Vec<(String, Val)>> = if point_values.is_empty() {
        vec![Vec::new()]
    } else {
        point_values.iter().map(|p| p.iter().map(|(n, v)| (n.clone(), some(v))).collect()).collect()
    };
    let guids = [("controller", infos.controller.guid.as_str()), ("plant", infos.plant.guid.as_str())];
    let mut runs = Vec::new();
    let mut ids = BTreeSet::new();
    for p in &points {
        for g in &grid {
            for s in &samples {
                let mut axes: Vec<(String, Val)> = Vec::new();
                for (k, v) in p.iter().chain(g).chain(s) {
                    match axes.iter_mut().find(|(n, _)| n == k) {
                        Some(slot) => slot.1 = *v,
                        None => axes.push((k.clone(), *v)),
                    }
                }
                let mut values: Vec<(String, Val)> =
                    fixed.iter().filter(|(k, _)| !axes.iter().any(|(a, _)| a == k)).cloned().collect();
                values.extend(axes.iter().cloned());
                let rid = run_id(&study.case, &values, study.stop_time, study.step_size, &guids, infos.coupling);
                if !ids.insert(rid.clone()) {
                    continue;
                }
                runs.push(Run { index: runs.len(), run_id: rid, values, axes });
            }
        }
    }
    Ok(runs)
}

/// The axis columns of the result table, in study order (points, grid axes, sampled axes).
pub fn axis_names(study: &Study) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for p in &study.points {
        for (n, _) in p {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
    }
    for a in study.axes.iter().filter(|a| a.range.is_none()).chain(study.axes.iter().filter(|a| a.range.is_some())) {
        if !names.contains(&a.name) {
            names.push(a.name.clone());
        }
    }
    names
}

/// The 16 lowercase hex digits of x's binary64 bits.
pub fn real_hex(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

fn json_str(s: &str) -> String {
    serde_json::to_string(s).expect("a string serialises")
}

/// The canonical document a run id is the hash of (docs/studies.md, "Run ids"): compact JSON,
/// keys sorted, reals as the hex of their bits; `coupling`: the plant's renamings and
/// conversions through a mapping file (left out when there are none).
pub fn run_document(
    case: &str,
    values: &[(String, Val)],
    stop_time: f64,
    step_size: f64,
    guids: &[(&str, &str)],
    coupling: &super::contract::Aliases,
) -> String {
    let mut fm: Vec<&(&str, &str)> = guids.iter().collect();
    fm.sort();
    let fmus: Vec<String> = fm.iter().map(|(k, g)| format!("{}:{}", json_str(k), json_str(g))).collect();
    let mut vals: Vec<&(String, Val)> = values.iter().collect();
    vals.sort_by(|a, b| a.0.cmp(&b.0));
    let vals: Vec<String> = vals
        .iter()
        .map(|(k, v)| {
            let x = match v {
                Val::Real(x) => json_str(&real_hex(*x)),
                Val::Int(i) => i.to_string(),
                Val::Bool(b) => b.to_string(),
            };
            format!("{}:{x}", json_str(k))
        })
        .collect();
    let coupled = if coupling.is_empty() {
        String::new()
    } else {
        format!("\"coupling\":{{\"plant\":{}}},", super::contract::canonical(coupling))
    };
    format!(
        "{{\"case\":{},{coupled}\"fmus\":{{{}}},\"format\":{FORMAT},\"step_size\":\"{}\",\"stop_time\":\"{}\",\"values\":{{{}}}}}",
        json_str(case),
        fmus.join(","),
        real_hex(step_size),
        real_hex(stop_time),
        vals.join(",")
    )
}

/// The first 16 hex digits of the SHA-256 of the run's canonical document.
pub fn run_id(
    case: &str,
    values: &[(String, Val)],
    stop_time: f64,
    step_size: f64,
    guids: &[(&str, &str)],
    coupling: &super::contract::Aliases,
) -> String {
    let doc = run_document(case, values, stop_time, step_size, guids, coupling);
    let digest = Sha256::digest(doc.as_bytes());
    digest.iter().take(8).map(|b| format!("{b:02x}")).collect()
}

/// What identifies the study's table (kept with the results, checked on resume).
pub fn describe(study: &Study) -> serde_json::Value {
    serde_json::json!({
        "format": FORMAT,
        "name": study.name,
        "case": study.case,
        "axes": axis_names(study),
        "stop_time": study.stop_time,
        "step_size": study.step_size,
        "settle_band": study.settle_band,
        "record": study.record,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_and_run_documents_follow_the_reference() {
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xe220a8397b1dcdaf); // SplitMix64's first output for seed 0
        let doc = run_document(
            "Case4",
            &[("controller.C_hat".into(), Val::Real(0.5))],
            10.0,
            1e-3,
            &[("plant", "{a}"), ("controller", "{b}")],
            &Default::default(),
        );
        assert_eq!(
            doc,
            r#"{"case":"Case4","fmus":{"controller":"{b}","plant":"{a}"},"format":1,"step_size":"3f50624dd2f1a9fc","stop_time":"4024000000000000","values":{"controller.C_hat":"3fe0000000000000"}}"#
        );
        assert_eq!(py_float(10.0), "10.0");
        assert_eq!(py_float(1e-7), "1e-07");
        assert_eq!(py_float(0.001), "0.001");
    }

    #[test]
    fn problems_of_a_study_file_and_of_the_inline_form_are_typed() {
        let data: toml::Table = r#"
            [study]
            stop_time = "2 kg"
            colour = "red"
            [[axis]]
            values = [1]
            [[axis]]
            name = "controller.C_hat"
            range = [1]
            [wrong]
        "#
        .parse()
        .expect("TOML");
        let e = study_from_toml(&data, Path::new("."), "s").expect_err("four problems");
        let p = &e.problems;
        assert!(
            p.contains(&StudyProblem::UnknownTable {
                table: "wrong".into(),
                known: "axis, fmus, metrics, point, sampling, set, ssv, study".into()
            }),
            "{e}"
        );
        assert!(p.contains(&StudyProblem::UnknownKey { table: "study", key: "colour".into(), known: String::new() }));
        assert!(p.contains(&StudyProblem::AxisWithoutName { number: 1 }));
        assert!(p.contains(&StudyProblem::Axis {
            axis: "controller.C_hat".into(),
            reason: "range must be [low, high]".into()
        }));
        assert!(p.iter().any(|p| matches!(p, StudyProblem::SettingUnit { setting, source: units::UnitError::Dimension { .. } } if setting == "[study] stop_time")), "{e}");
        assert_eq!(e.messages().len(), 5);

        let e = inline(&["C_hat".into(), "controller.C_hat=".into()], &["x=1".into()]).expect_err("three");
        assert_eq!(
            e.problems,
            [
                StudyProblem::Argument {
                    option: "--set",
                    item: "C_hat".into(),
                    reason: "expected NAME=VALUE[,VALUE...]"
                },
                StudyProblem::Argument { option: "--set", item: "controller.C_hat=".into(), reason: "no value" },
                StudyProblem::Argument { option: "--sample", item: "x=1".into(), reason: "expected NAME=LOW..HIGH" },
            ]
        );
        assert_eq!(e.to_string().lines().next(), Some("--set 'C_hat': expected NAME=VALUE[,VALUE...]"));
    }
}
