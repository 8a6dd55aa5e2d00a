//! The plant contract: what a roll model must offer to take WebPlant's place, and its checker
//! (docs/plant-contract.md is the reference for people who write roll models).
//!
//! This module is the contract as data ([`CONTRACT`], [`CONNECTED`], [`INPUTS`]) and the
//! check that `webtension check-plant` and `webtension-cosim check-plant` print and that
//! every run and study with a third-party plant makes before it starts:
//!
//! ```no_run
//! # use std::path::Path;
//! use webtension_core::contract::{check_plant, couple};
//! let report = check_plant(Path::new("VendorRoll.fmu"), Some(Path::new("vendor_roll.map.toml")), false)?;
//! print!("{}", report.text()); // per contract variable: found / mapped / missing, ...
//! let coupling = report.coupling.as_ref(); // None when report.problems is not empty
//! let (coupling, report) = couple(Path::new("VendorRoll.fmu"), Some(Path::new("vendor_roll.map.toml")), false)?;
//! # Ok::<(), webtension_core::contract::ContractError>(())
//! ```
//!
//! A [`Coupling`] says, for each contract variable the plant offers, which of the model's
//! variables it is and the linear conversion of its value to the contract's SI unit
//! (`SI = factor * value + offset`, FMI 2.0's `<BaseUnit>` rule). The master applies the
//! aliases that rename or convert ([`Coupling::nontrivial`], an [`Aliases`] map) to the
//! connections, the recorded outputs and the start values ([`super::system::Component`]);
//! studies see the plant through [`view`]: contract names, SI units.
//!
//! Every text (the report, its problems, warnings and notes) is byte for byte what the Python
//! package's `contract.py` printed for the same FMU and mapping file ([`super::pytext`] holds
//! Python's formatting rules), so that Python can print the core's report in its place.

use super::mapping::{load_mapping, Entry, Mapping};
use super::md::{ModelDescription, VarType, Variable};
use super::pytext::{fill, get_close_matches, py_float, py_path, py_repr_str};
use super::units::{self, describe_dims, Dims, Unit};
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

// ------------------------------------------------------------------------------ the contract

/// What a contract variable is to the plant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// An output of the plant.
    Output,
    /// An input of the plant.
    Input,
    /// A parameter of the plant.
    Parameter,
}

impl Role {
    /// "output", "input" or "parameter" (the FMI causality).
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Output => "output",
            Role::Input => "input",
            Role::Parameter => "parameter",
        }
    }
    /// The variabilities a variable of this role may have.
    pub fn variabilities(self) -> &'static [&'static str] {
        match self {
            Role::Output | Role::Input => &["continuous", "discrete"],
            Role::Parameter => &["fixed", "tunable"],
        }
    }
}

impl std::fmt::Display for Role {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One contract variable: its name, role, unit (a units.toml name) and meaning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Term {
    /// The contract's name.
    pub name: &'static str,
    /// Output, input or parameter of the plant.
    pub role: Role,
    /// Whether every plant must offer it.
    pub required: bool,
    /// Its unit, a units.toml name.
    pub unit: &'static str,
    /// What it means, with its sign convention.
    pub meaning: &'static str,
    /// What the package does without it (optional variables; "" for required ones).
    pub if_missing: &'static str,
}

const fn term(
    name: &'static str,
    role: Role,
    required: bool,
    unit: &'static str,
    meaning: &'static str,
    if_missing: &'static str,
) -> Term {
    Term { name, role, required, unit, meaning, if_missing }
}

/// The plant contract (docs/plant-contract.md §1), in its order: required, then optional.
pub const CONTRACT: [Term; 16] = [
    term("tension", Role::Output, true, "N", "web tension as the load cell reads it; >= 0, a slack web reads 0", ""),
    term("omega_u", Role::Output, true, "rad/s", "unwind roll speed; > 0 pays web out", ""),
    term("omega_r", Role::Output, true, "rad/s", "rewind roll speed; > 0 winds web on", ""),
    term("theta_u", Role::Output, true, "rad", "unwind roll angle, 0 at the start, counting with omega_u", ""),
    term("theta_r", Role::Output, true, "rad", "rewind roll angle, 0 at the start, counting with omega_r", ""),
    term("u_u", Role::Input, true, "V", "unwind drive voltage; > 0 brakes the unwind roll (more tension)", ""),
    term("u_r", Role::Input, true, "V", "rewind drive voltage; > 0 drives the rewind roll forward", ""),
    term("v_u", Role::Output, false, "m/s", "unwind surface speed R_u omega_u", "not recorded"),
    term(
        "v_r",
        Role::Output,
        false,
        "m/s",
        "rewind surface speed R_r omega_r",
        "not recorded (no speed-tracking plot)",
    ),
    term("R_u", Role::Output, false, "m", "unwind roll radius", "not recorded"),
    term("R_r", Role::Output, false, "m", "rewind roll radius", "not recorded"),
    term(
        "tension_0",
        Role::Parameter,
        false,
        "N",
        "initial web tension, rolls at rest",
        "the run starts from the model's own initial tension",
    ),
    term(
        "R_u0",
        Role::Parameter,
        false,
        "m",
        "initial unwind radius",
        "the initial tension is computed with the controller's R_u0",
    ),
    term(
        "C_su",
        Role::Parameter,
        false,
        "N.m",
        "unwind static friction",
        "the initial tension is computed with the controller's C_hat as the static friction",
    ),
    term(
        "C_u",
        Role::Parameter,
        false,
        "N.m",
        "unwind Coulomb friction (the cases' C_hat = C)",
        "the cases' C_hat = C is the controller's own default C_hat",
    ),
    term(
        "b_u",
        Role::Parameter,
        false,
        "N.m.s/rad",
        "unwind bearing friction (the cases' b_hat = b)",
        "the cases' b_hat = b is the controller's own default b_hat",
    ),
];

/// The plant outputs the controller reads (the plant's side of the connections): they must
/// not feed through.
pub const CONNECTED: [&str; 5] = ["tension", "omega_u", "omega_r", "theta_u", "theta_r"];

/// The plant inputs the controller sets.
pub const INPUTS: [&str; 2] = ["u_u", "u_r"];

/// The contract variable `name`, if it is one.
pub fn contract_term(name: &str) -> Option<&'static Term> {
    CONTRACT.iter().find(|t| t.name == name)
}

fn unit_of(t: &Term) -> &'static Unit {
    units::unit(t.unit).expect("contract units are in units.toml")
}

fn term_of(name: &str) -> &'static Term {
    contract_term(name).expect("a contract name")
}

// ------------------------------------------------------------------------------ errors

/// Where the unit of a model's variable came from (for the message of a unit of another
/// dimension).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum UnitSource {
    /// The model's `<UnitDefinitions>` define it.
    Declared(String),
    /// The mapping file's `factor`/`offset`.
    MappingConversion,
    /// A units.toml unit the mapping file names.
    MappingUnit(String),
}

impl std::fmt::Display for UnitSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            UnitSource::Declared(u) => write!(f, "{} (<UnitDefinitions>)", py_repr_str(u)),
            UnitSource::MappingConversion => f.write_str("factor/offset of the mapping"),
            UnitSource::MappingUnit(u) => write!(f, "{} (units.toml, named by the mapping)", py_repr_str(u)),
        }
    }
}

/// Everything that makes a plant miss the contract (a problem of the [`Report`]), and the
/// files that cannot be read at all (returned as errors): each variant carries the names and
/// values it is about; its text is the one the Python package printed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ContractError {
    // ---------------------------------------------------------------- files
    /// The FMU does not exist (or is not a file).
    #[error("{path}: no such file")]
    NoSuchFile {
        /// The FMU, as given.
        path: String,
    },
    /// A file (the mapping file) cannot be read; `message` is the text of Python's exception.
    #[error("{message}")]
    Unreadable {
        /// The file.
        path: String,
        /// "[Errno 2] No such file or directory: 'x.toml'".
        message: String,
    },

    // ---------------------------------------------------------------- the mapping file
    /// The mapping file is not TOML.
    #[error("{file}: not TOML: {message}")]
    NotToml {
        /// The mapping file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A top-level key other than `format` and `variables`.
    #[error("{file}: unknown key {} (known: format, [variables])", py_repr_str(key))]
    UnknownKey {
        /// The mapping file.
        file: String,
        /// The key.
        key: String,
    },
    /// A `format` other than 1.
    #[error("{file}: format {format}: this version reads format 1")]
    UnknownFormat {
        /// The mapping file.
        file: String,
        /// The value, as Python's repr shows it.
        format: String,
    },
    /// No `[variables]` table.
    #[error("{file}: no [variables] table")]
    NoVariables {
        /// The mapping file.
        file: String,
    },
    /// `variables` is not a table.
    #[error("{file}: variables must be a table, [variables]")]
    VariablesNotATable {
        /// The mapping file.
        file: String,
    },
    /// A `[variables]` key that is no contract name.
    #[error(
        "{file}: [variables] {entry}: not a contract variable{}; the contract's are: {}",
        did_you_mean(hint),
        contract_names()
    )]
    NotAContractVariable {
        /// The mapping file.
        file: String,
        /// The key.
        entry: String,
        /// The contract name closest to it (difflib's), if any is close.
        hint: Option<String>,
    },
    /// An entry that is neither a name nor a table.
    #[error("{file}: [variables] {entry}: give the model's name (\"name\") or a table {{ name = ..., unit = ... }}")]
    EntryNotANameOrTable {
        /// The mapping file.
        file: String,
        /// The contract name.
        entry: String,
    },
    /// An entry's table with keys other than name, unit, factor, offset.
    #[error("{file}: [variables] {entry}: unknown key(s) {} (known: name, unit, factor, offset)", keys.join(", "))]
    EntryUnknownKeys {
        /// The mapping file.
        file: String,
        /// The contract name.
        entry: String,
        /// The unknown keys, sorted.
        keys: Vec<String>,
    },
    /// An entry without a (non-empty, text) name.
    #[error("{file}: [variables] {entry}: no name (the model's variable, e.g. name = \"web_force\")")]
    EntryWithoutName {
        /// The mapping file.
        file: String,
        /// The contract name.
        entry: String,
    },
    /// An entry whose unit is not text.
    #[error("{file}: [variables] {entry}: unit must be text, e.g. unit = \"kN\"")]
    EntryUnitNotText {
        /// The mapping file.
        file: String,
        /// The contract name.
        entry: String,
    },
    /// An entry whose unit is not in units.toml.
    #[error("{file}: [variables] {entry}: {}", unknown_unit(unit))]
    EntryUnknownUnit {
        /// The mapping file.
        file: String,
        /// The contract name.
        entry: String,
        /// The unit.
        unit: String,
    },
    /// A factor or offset that is not a finite number.
    #[error("{file}: [variables] {entry}: {key} must be a finite number, got {value}")]
    EntryNotANumber {
        /// The mapping file.
        file: String,
        /// The contract name.
        entry: String,
        /// "factor" or "offset".
        key: &'static str,
        /// The value, as Python's repr shows it.
        value: String,
    },
    /// `factor = 0`.
    #[error("{file}: [variables] {entry}: factor 0 would lose the value")]
    EntryFactorZero {
        /// The mapping file.
        file: String,
        /// The contract name.
        entry: String,
    },
    /// Both a unit and a factor/offset.
    #[error("{file}: [variables] {entry}: give either unit or factor/offset, not both")]
    EntryUnitAndConversion {
        /// The mapping file.
        file: String,
        /// The contract name.
        entry: String,
    },
    /// One model variable mapped to two contract names.
    #[error("{file}: [variables] {entry}: {} is mapped twice (also to {other})", py_repr_str(name))]
    MappedTwice {
        /// The mapping file.
        file: String,
        /// The contract name.
        entry: String,
        /// The model's variable.
        name: String,
        /// The contract name it was mapped to before.
        other: String,
    },

    // ---------------------------------------------------------------- the model description
    /// Not a zip with an FMI 2.0 Co-Simulation model description.
    #[error("{fmu}: not an FMI 2.0 Co-Simulation FMU ({reason})")]
    NotAnFmu {
        /// The FMU.
        fmu: String,
        /// Why (the reader's message).
        reason: String,
    },
    /// An fmiVersion other than 2.0.
    #[error("fmiVersion {}: the master couples FMI 2.0 FMUs", py_repr_str(version))]
    FmiVersion {
        /// The version.
        version: String,
    },
    /// No binary for the platform the checker runs on.
    #[error("the FMU has no binary for this platform ({binary}): it cannot run here")]
    NoBinary {
        /// The entry looked for, `binaries/linux64/<modelIdentifier>.so`.
        binary: String,
    },
    /// The mapping names a variable the model does not have.
    #[error(
        "{contract}: the mapping names {n}, but {model} has no variable {n}{}",
        did_you_mean(hint),
        n = py_repr_str(name)
    )]
    MappedVariableMissing {
        /// The contract name.
        contract: &'static str,
        /// The model's name the mapping gives.
        name: String,
        /// The model's name (`modelName`).
        model: String,
        /// The model's variable closest to it, if any is close.
        hint: Option<String>,
    },
    /// A required contract variable the model does not have.
    #[error("{}", missing(contract, model, hint, candidates))]
    Missing {
        /// The contract name.
        contract: &'static str,
        /// `modelName`.
        model: String,
        /// The model's variable closest to the contract name, if any is close.
        hint: Option<String>,
        /// The model's variables that could be it by causality and unit ("n [unit]"; none
        /// when there are none or more than six).
        candidates: Vec<String>,
    },
    /// The model's variable is not Real.
    #[error("{}: is {ty}, expected Real", label(contract, name))]
    NotReal {
        /// The contract name.
        contract: &'static str,
        /// The model's variable.
        name: String,
        /// Its type.
        ty: String,
    },
    /// The model's variable has another causality or variability.
    #[error("{}: {}", label(contract, name), wrong_causality(contract, causality, variability))]
    WrongCausality {
        /// The contract name.
        contract: &'static str,
        /// The model's variable.
        name: String,
        /// Its causality.
        causality: String,
        /// Its variability.
        variability: String,
    },
    /// The mapping gives a unit or conversion for a variable whose unit the model defines.
    #[error(
        "{}: the model declares unit {}; the mapping's {} is for a variable that declares no unit: remove it",
        label(contract, name),
        py_repr_str(declared),
        if *mapping_unit { "unit" } else { "factor/offset" }
    )]
    UnitOverDeclared {
        /// The contract name.
        contract: &'static str,
        /// The model's variable.
        name: String,
        /// The unit it declares.
        declared: String,
        /// The mapping gives a unit (else a factor/offset).
        mapping_unit: bool,
    },
    /// A unit the variable names but the model description does not define.
    #[error("{}", undefined_unit(contract, name, unit))]
    UndefinedUnit {
        /// The contract name.
        contract: &'static str,
        /// The model's variable.
        name: String,
        /// The unit it names.
        unit: String,
    },
    /// A unit of another dimension than the contract's.
    #[error(
        "{}: unit {source_of} is {}, expected {u} ({}): not the same quantity ({})",
        label(contract, name),
        describe_dims(dims),
        describe_dims(&unit_of(term_of(contract)).dims),
        term_of(contract).meaning,
        u = term_of(contract).unit
    )]
    WrongDimension {
        /// The contract name.
        contract: &'static str,
        /// The model's variable.
        name: String,
        /// Where its unit came from.
        source_of: UnitSource,
        /// The unit's dimension.
        dims: Dims,
    },
    /// A connected output that depends directly on inputs of the model.
    #[error(
        "{}: depends directly on {} ({}): an algebraic loop with the controller",
        label(contract, name),
        inputs.join(", "),
        if *by_default { "no dependencies attribute, FMI 2.0's default" } else { "declared" }
    )]
    AlgebraicLoop {
        /// The contract name.
        contract: &'static str,
        /// The model's variable.
        name: String,
        /// The inputs it depends on.
        inputs: Vec<String>,
        /// Through FMI 2.0's default (no `dependencies` attribute), else declared.
        by_default: bool,
    },

    // ---------------------------------------------------------------- the trial ([`super::trial`])
    /// A ratio of the trial (measured over expected) that lies near a unit factor: a variable in
    /// another unit than the contract's.
    #[error(
        "trial: {check} is {} of the expected: {looks_like}; declare its unit (or a factor) in the \
         mapping file",
        py_g(*ratio, 4, false)
    )]
    ScaleError {
        /// The check.
        check: &'static str,
        /// The variable most likely at fault.
        variable: &'static str,
        /// The ratio found.
        ratio: f64,
        /// The unit factor it lies near.
        factor: f64,
        /// The unit it looks like ("omega_u looks like rpm: ×0.1047").
        looks_like: String,
    },
    /// The model failed in the trial (an FMI call, the master's set-up).
    #[error("trial: the model failed: {message}")]
    TrialFailed {
        /// The master's message.
        message: String,
    },
    /// An angle that does not read 0 at the start.
    #[error(
        "{angle}: reads {} rad at the start; the controller's online radius assumes the encoder angles start at 0",
        py_float(*value)
    )]
    AngleAtStart {
        /// "theta_u" or "theta_r".
        angle: &'static str,
        /// What it reads.
        value: f64,
    },
    /// A tension at the start other than the tension_0 the run set.
    #[error(
        "tension: reads {} N at the start although the run set tension_0 = {} N: the model must start from tension_0",
        py_float(*value),
        py_float(*tension_0)
    )]
    TensionAtStart {
        /// What it reads.
        value: f64,
        /// What the run set.
        tension_0: f64,
    },
    /// A speed of the wrong sign with both drives off.
    #[error("{}", speed_sign(speed, value))]
    SpeedSign {
        /// "omega_u" or "omega_r".
        speed: &'static str,
        /// Its largest value (signed).
        value: f64,
    },
    /// An angle that does not count with its speed.
    #[error(
        "{angle}: {} rad after {speed} = {} rad/s: the angle must count with the speed",
        py_g(*angle_value, 3, true),
        py_g(*speed_value, 4, true)
    )]
    AngleAgainstSpeed {
        /// "theta_u" or "theta_r".
        angle: &'static str,
        /// Its last value.
        angle_value: f64,
        /// "omega_u" or "omega_r".
        speed: &'static str,
        /// Its largest value (signed).
        speed_value: f64,
    },
    /// The tension rose while both rolls let web go.
    #[error(
        "tension: rose from {} to {} N while both rolls let web go (drives off): the tension's sign or the web's equation is the other way round",
        py_g(*from, 4, false),
        py_g(*to, 4, false)
    )]
    TensionRose {
        /// At the start.
        from: f64,
        /// After the trial's 20 ms.
        to: f64,
    },
    /// A positive u_u that does not brake the unwind roll.
    #[error(
        "u_u: a positive u_u must brake the unwind roll, but with u_u = {} V omega_u is {} rad/s against {} with 0 V: does u_u act the other way?",
        py_g(*voltage, 4, false),
        py_g(*speed, 4, true),
        py_g(*speed_off, 4, true)
    )]
    UuDoesNotBrake {
        /// The voltage held.
        voltage: f64,
        /// omega_u's largest value with it.
        speed: f64,
        /// omega_u's largest value with 0 V.
        speed_off: f64,
    },
    /// A positive u_r that does not drive the rewind roll forward.
    #[error(
        "u_r: a positive u_r must drive the rewind roll forward, but with u_r = {} V omega_r is {} rad/s against {} with 0 V: does u_r act the other way?",
        py_g(*voltage, 4, false),
        py_g(*speed, 4, true),
        py_g(*speed_off, 4, true)
    )]
    UrDoesNotDrive {
        /// The voltage held.
        voltage: f64,
        /// omega_r's largest value with it.
        speed: f64,
        /// omega_r's largest value with 0 V.
        speed_off: f64,
    },

    // ---------------------------------------------------------------- refused
    /// A plant that does not meet the contract ([`couple`]): every problem, and how to fix it.
    #[error("{}", refused(fmu, problems, hints))]
    Refused {
        /// The FMU, as given.
        fmu: String,
        /// Every problem.
        problems: Vec<ContractError>,
        /// The report's "how to fix" hints.
        hints: Vec<String>,
    },
}

use super::pytext::py_g;

impl ContractError {
    /// A file that could not be read, as Python's `OSError` names it
    /// ("[Errno 2] No such file or directory: 'x.toml'").
    pub fn unreadable(path: &Path, e: &std::io::Error) -> Self {
        let shown = py_path(path);
        let message = match e.raw_os_error() {
            Some(code) => {
                let text = e.to_string();
                let strerror = text.strip_suffix(&format!(" (os error {code})")).unwrap_or(&text).to_string();
                format!("[Errno {code}] {strerror}: {}", py_repr_str(&shown))
            }
            None => format!("{shown}: {e}"),
        };
        ContractError::Unreadable { path: shown, message }
    }

    /// The contract variable the problem is about, if it is about one.
    pub fn contract(&self) -> Option<&'static str> {
        use ContractError::*;
        match self {
            MappedVariableMissing { contract, .. }
            | Missing { contract, .. }
            | NotReal { contract, .. }
            | WrongCausality { contract, .. }
            | UnitOverDeclared { contract, .. }
            | UndefinedUnit { contract, .. }
            | WrongDimension { contract, .. }
            | AlgebraicLoop { contract, .. } => Some(contract),
            AngleAtStart { angle, .. } | AngleAgainstSpeed { angle, .. } => Some(angle),
            SpeedSign { speed, .. } => Some(speed),
            TensionAtStart { .. } | TensionRose { .. } => Some("tension"),
            UuDoesNotBrake { .. } => Some("u_u"),
            ScaleError { variable, .. } => Some(variable),
            UrDoesNotDrive { .. } => Some("u_r"),
            _ => None,
        }
    }
}

fn did_you_mean(hint: &Option<String>) -> String {
    hint.as_ref().map(|h| format!(" (did you mean {}?)", py_repr_str(h))).unwrap_or_default()
}

fn contract_names() -> String {
    CONTRACT.iter().map(|t| t.name).collect::<Vec<_>>().join(", ")
}

fn unknown_unit(unit: &str) -> String {
    units::unit(unit).err().map(|e| e.to_string()).unwrap_or_else(|| format!("unknown unit {}", py_repr_str(unit)))
}

/// "tension" or, when the model's name differs, "tension (web_force)".
fn label(contract: &str, name: &str) -> String {
    if contract == name {
        contract.to_string()
    } else {
        format!("{contract} ({name})")
    }
}

fn missing(contract: &str, model: &str, hint: &Option<String>, candidates: &[String]) -> String {
    let t = term_of(contract);
    let among = if candidates.is_empty() {
        String::new()
    } else {
        format!(" (its {}s in a unit of this kind: {})", t.role, candidates.join(", "))
    };
    format!(
        "{c}: missing: {model} has no variable {}{} (a Real {} in {}: {}). If it has one under another name{among}, map it: {c} = \"<its name>\" in the [variables] of a mapping file (--map)",
        py_repr_str(contract),
        did_you_mean(hint),
        t.role,
        t.unit,
        t.meaning,
        c = contract
    )
}

fn wrong_causality(contract: &str, causality: &str, variability: &str) -> String {
    let t = term_of(contract);
    format!(
        "is a {variability} {causality}, expected {} {} ({})",
        t.role.variabilities().join(" or "),
        t.role,
        t.meaning
    )
}

fn undefined_unit(contract: &str, name: &str, unit: &str) -> String {
    let known = units::table().contains_key(unit);
    let define = if known { format!(" ({})", base_unit_xml(unit)) } else { String::new() };
    format!(
        "{}: unit {} is not defined in the model description (no <Unit name=\"{unit}\"> in <UnitDefinitions>): define it there{define}, or say what it is in the mapping: {contract} = {{ name = \"{name}\", unit = \"{}\" }}",
        label(contract, name),
        py_repr_str(unit),
        if known { unit } else { "<unit>" }
    )
}

fn speed_sign(speed: &str, value: &f64) -> String {
    let (roll, what) =
        if speed == "omega_u" { ("unwind", "forward (omega_u > 0)") } else { ("rewind", "back (omega_r < 0)") };
    format!(
        "{speed}: with both drives off the web's tension pulls the {roll} roll {what}, but {speed} = {} rad/s: does it count the other way? (map it with factor = -1 if so)",
        py_g(*value, 4, true)
    )
}

fn refused(fmu: &str, problems: &[ContractError], hints: &[String]) -> String {
    let mut lines: Vec<String> = problems.iter().map(|p| format!("plant {fmu}: {p}")).collect();
    if !hints.is_empty() {
        lines.push(format!("plant {fmu}: how to fix: {}", hints.join("; ")));
    }
    lines.join("\n")
}

/// The `<Unit>` element that defines units.toml's `name` in a model description.
fn base_unit_xml(name: &str) -> String {
    let u = &units::table()[name];
    let attrs: Vec<String> =
        units::BASE.iter().zip(u.dims).filter(|(_, e)| *e != 0).map(|(b, e)| format!("{b}=\"{e}\"")).collect();
    let factor = if u.factor != 1.0 { format!(" factor=\"{}\"", py_float(u.factor)) } else { String::new() };
    format!("<Unit name=\"{name}\"><BaseUnit {}{factor}/></Unit>", attrs.join(" "))
}

// ------------------------------------------------------------------------------ coupling

/// The model's variable behind a contract name and its value in SI: `factor * value + offset`.
#[derive(Clone, Debug)]
pub struct Alias {
    /// The model's variable.
    pub name: String,
    /// SI = factor * value + offset.
    pub factor: f64,
    /// See `factor`.
    pub offset: f64,
    /// The contract unit (the dimension of the value through the alias).
    pub unit: &'static str,
    /// Where the conversion comes from, for people: the model's declared unit, the mapping's
    /// unit, "factor/offset", or "" (contract.py's `Alias.unit`; not compared).
    pub shown_unit: String,
}

impl PartialEq for Alias {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name && self.factor == other.factor && self.offset == other.offset && self.unit == other.unit
    }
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

/// What the master applies to a coupled plant: contract name -> alias, for the contract
/// variables that the model offers under another name or in another unit
/// ([`Coupling::nontrivial`]; empty for WebPlant).
pub type Aliases = BTreeMap<String, Alias>;

/// How the master couples a plant: contract name -> alias for each contract variable it
/// offers, in the contract's order, and whether its outputs are taken as free of its inputs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Coupling {
    /// (contract name, alias), in the order of [`CONTRACT`].
    pub aliases: Vec<(String, Alias)>,
    /// `--assume-no-feedthrough`: the plant's outputs taken as free of its inputs.
    pub no_feedthrough: bool,
}

impl Coupling {
    /// The alias of the contract variable `contract`, if the plant offers it.
    pub fn get(&self, contract: &str) -> Option<&Alias> {
        self.aliases.iter().find(|(c, _)| c == contract).map(|(_, a)| a)
    }
    /// The aliases that rename or convert, in the contract's order (the others are the
    /// model's variable as it is).
    pub fn nontrivial(&self) -> Vec<(&str, &Alias)> {
        self.aliases.iter().filter(|(c, a)| a.name != *c || a.converts()).map(|(c, a)| (c.as_str(), a)).collect()
    }
    /// What the master applies ([`super::system::Component::aliases`]).
    pub fn master_aliases(&self) -> Aliases {
        self.nontrivial().into_iter().map(|(c, a)| (c.to_string(), a.clone())).collect()
    }
    /// The plant's entry of a run document's `coupling` (docs/studies.md, "Run ids").
    pub fn canonical(&self) -> String {
        canonical(&self.master_aliases())
    }
    /// The model description as the package sees the plant ([`view`]).
    pub fn view(&self, md: &ModelDescription) -> ModelDescription {
        view(md, &self.master_aliases())
    }
}

/// The model description as a study sees a mapped plant (contract.py's `Coupling.view`): the
/// aliased variables by contract name (after the others, in the contract's order), in the
/// contract's SI units, their start, min and max converted (`x * factor + offset`); the
/// model's own names of them hidden.
pub fn view(md: &ModelDescription, aliases: &Aliases) -> ModelDescription {
    if aliases.is_empty() {
        return md.clone();
    }
    let mut out = md.clone();
    let hidden: Vec<&str> = aliases.values().map(|a| a.name.as_str()).collect();
    out.variables.retain(|v| !hidden.contains(&v.name.as_str()));
    for t in &CONTRACT {
        let Some(a) = aliases.get(t.name) else { continue };
        let Some(v) = md.variable(&a.name) else { continue };
        let si = |x: f64| x * a.factor + a.offset;
        let (lo, hi) = if a.factor > 0.0 { (v.min.map(si), v.max.map(si)) } else { (v.max.map(si), v.min.map(si)) };
        let start = v.start.as_ref().map(|s| match s.trim().parse::<f64>() {
            Ok(x) => format!("{:?}", si(x)),
            Err(_) => s.clone(),
        });
        let mut w = v.clone();
        w.name = t.name.to_string();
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
pub fn canonical(aliases: &Aliases) -> String {
    let hex = |x: f64| format!("{:016x}", x.to_bits());
    let json = |s: &str| serde_json::to_string(s).expect("a string serialises");
    let items: Vec<String> = aliases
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

// ------------------------------------------------------------------------------ the report

/// What the model offers for a contract variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Under the contract name.
    Found,
    /// Under the name the mapping file gives.
    Mapped,
    /// Not in the model.
    Missing,
    /// In the model, but of the wrong type, causality or variability.
    Unusable,
}

impl Status {
    /// "found", "mapped", "missing", "unusable".
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Found => "found",
            Status::Mapped => "mapped",
            Status::Missing => "missing",
            Status::Unusable => "unusable",
        }
    }
}

/// One line of the report: a contract variable and what the model offers for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The contract variable (name, role, required, unit, meaning).
    pub term: &'static Term,
    /// Found, mapped, missing, unusable.
    pub status: Status,
    /// The model's variable ("web_forse?" for a mapped name the model does not have).
    pub name: Option<String>,
    /// Its causality ("" when missing).
    pub causality: String,
    /// Its variability.
    pub variability: String,
    /// Its declared unit ("-" for none).
    pub unit: String,
    /// The conversion to the contract's unit as the table shows it ("x 1000.0 = N", "= N",
    /// "taken as N"; "" when there is none).
    pub conversion: String,
    /// The conversion's factor and offset (SI = factor * value + offset), when there is one.
    pub factor: Option<f64>,
    /// See `factor`.
    pub offset: Option<f64>,
    /// For outputs: the inputs it depends on directly ("nothing", "u_u u_r (FMI 2.0
    /// default)", "none (assumed)", "(not connected)", ...).
    pub depends: String,
}

/// The contract check of one plant: every row, problem, warning and note.
#[derive(Clone, Debug)]
pub struct Report {
    /// The FMU, as Python's `str(Path(...))` shows it.
    pub fmu: String,
    /// Its model description, when it could be read.
    pub model: Option<ModelDescription>,
    /// One per contract variable, in the contract's order.
    pub rows: Vec<Row>,
    /// What makes a run impossible or wrong (empty: the plant meets the contract).
    pub problems: Vec<ContractError>,
    /// What works but may not be what the author means.
    pub warnings: Vec<String>,
    /// What the package does instead of what is missing, and other remarks.
    pub notes: Vec<String>,
    /// How to fix the problems (shown with them).
    pub hints: Vec<String>,
    /// The lines of the trial ([`super::trial`]), if it ran.
    pub trial: Vec<String>,
    /// The coupling, when there are no problems.
    pub coupling: Option<Coupling>,
}

fn wrap(text: &str) -> String {
    fill(text, 100, "  ", "    ")
}

impl Report {
    /// An empty report of `fmu` (shown as given).
    pub fn new(fmu: impl Into<String>) -> Self {
        Report {
            fmu: fmu.into(),
            model: None,
            rows: Vec::new(),
            problems: Vec::new(),
            warnings: Vec::new(),
            notes: Vec::new(),
            hints: Vec::new(),
            trial: Vec::new(),
            coupling: None,
        }
    }

    /// Whether the plant meets the contract (no problems).
    pub fn ok(&self) -> bool {
        self.problems.is_empty()
    }

    /// The problems' texts.
    pub fn problem_texts(&self) -> Vec<String> {
        self.problems.iter().map(|p| p.to_string()).collect()
    }

    /// The report as check-plant prints it.
    pub fn text(&self) -> String {
        let mut out: Vec<String> = Vec::new();
        if let Some(md) = &self.model {
            let tool = match md.generation_tool.as_deref() {
                Some(t) if !t.is_empty() => format!(", made by {t}"),
                _ => String::new(),
            };
            out.push(format!(
                "{}: {}, FMI {} Co-Simulation, guid {}{tool}",
                self.fmu, md.model_name, md.fmi_version, md.guid
            ));
            out.push(String::new());
            out.push(table(&self.rows));
        }
        if let Some((first, rest)) = self.trial.split_first() {
            out.push(String::new());
            out.push(format!("trial: {first}"));
            out.extend(rest.iter().cloned());
        }
        let problems = self.problem_texts();
        for (title, items) in [("problems", &problems), ("warnings", &self.warnings), ("notes", &self.notes)] {
            if !items.is_empty() {
                out.push(String::new());
                out.push(format!("{title} ({}):", items.len()));
                out.extend(items.iter().map(|x| wrap(x)));
            }
        }
        if !self.hints.is_empty() && !self.problems.is_empty() {
            out.push(String::new());
            out.push("how to fix:".into());
            out.extend(self.hints.iter().map(|x| wrap(x)));
        }
        out.push(String::new());
        if self.problems.is_empty() {
            out.push(format!("{} meets the plant contract (docs/plant-contract.md)", self.fmu));
        } else {
            out.push(format!(
                "{} does not meet the plant contract: {} problem(s); a run is refused",
                self.fmu,
                self.problems.len()
            ));
        }
        out.join("\n")
    }

    /// What a run prints before it starts with a plant other than WebPlant ("" if nothing to
    /// say).
    pub fn summary(&self) -> String {
        let conv = self.coupling.as_ref().map(|c| c.nontrivial()).unwrap_or_default();
        if conv.is_empty() && self.warnings.is_empty() && self.notes.is_empty() {
            return String::new();
        }
        let mut lines = vec![format!(
            "plant {}: meets the plant contract (webtension-cosim check-plant for the details)",
            self.fmu
        )];
        if !conv.is_empty() {
            let pairs: Vec<String> = conv
                .iter()
                .map(|(c, a)| {
                    let unit = if a.converts() { format!(" [{}]", a.shown_unit) } else { String::new() };
                    format!("{c} = {}{unit}", a.name)
                })
                .collect();
            lines.push(wrap(&format!("coupled as: {}", pairs.join(", "))));
        }
        lines.extend(self.warnings.iter().map(|w| wrap(&format!("warning: {w}"))));
        lines.extend(self.notes.iter().map(|n| wrap(&format!("note: {n}"))));
        lines.join("\n")
    }
}

fn table(rows: &[Row]) -> String {
    let head = ["contract", "model's variable", "status", "causality", "variability", "unit", "to ours", "depends on"];
    let mut cells: Vec<Vec<String>> = Vec::new();
    for (group, wanted) in [("required", true), ("optional", false)] {
        cells.push(vec![group.to_string()]);
        for r in rows.iter().filter(|r| r.term.required == wanted) {
            cells.push(vec![
                format!("  {}", r.term.name),
                r.name.clone().unwrap_or_else(|| "-".into()),
                r.status.as_str().into(),
                r.causality.clone(),
                r.variability.clone(),
                r.unit.clone(),
                r.conversion.clone(),
                r.depends.clone(),
            ]);
        }
    }
    let len = |s: &str| s.chars().count();
    let widths: Vec<usize> = (0..head.len())
        .map(|i| cells.iter().filter(|c| c.len() > 1).map(|c| len(&c[i])).fold(len(head[i]), usize::max))
        .collect();
    let line = |items: &mut dyn Iterator<Item = &str>| -> String {
        let padded: Vec<String> =
            items.zip(&widths).map(|(x, w)| format!("{x}{}", " ".repeat(w.saturating_sub(len(x))))).collect();
        padded.join("  ").trim_end().to_string()
    };
    let mut lines = vec![line(&mut head.iter().copied())];
    for c in &cells {
        lines.push(if c.len() == 1 { c[0].clone() } else { line(&mut c.iter().map(|s| s.as_str())) });
    }
    lines.join("\n")
}

// ------------------------------------------------------------------------------ the check

struct Checker<'a> {
    r: &'a mut Report,
    md: &'a ModelDescription,
    mapping: Option<&'a Mapping>,
    assume: bool,
    no_unit: Vec<String>,
    looped: Vec<&'static str>,
}

impl Checker<'_> {
    fn term(&mut self, t: &'static Term) -> Option<Alias> {
        let entry = self.mapping.and_then(|m| m.get(t.name));
        let mut row = Row {
            term: t,
            status: if entry.is_some() { Status::Mapped } else { Status::Found },
            name: None,
            causality: String::new(),
            variability: String::new(),
            unit: String::new(),
            conversion: String::new(),
            factor: None,
            offset: None,
            depends: String::new(),
        };
        let alias = self.term_row(t, entry, &mut row);
        self.r.rows.push(row);
        alias
    }

    fn term_row(&mut self, t: &'static Term, entry: Option<&Entry>, row: &mut Row) -> Option<Alias> {
        let md = self.md;
        let name = entry.map(|e| e.name.as_str()).unwrap_or(t.name);
        let Some(v) = md.variable(name) else {
            row.status = Status::Missing;
            let names: Vec<&str> = md.variables.iter().map(|v| v.name.as_str()).collect();
            let hint = get_close_matches(name, &names, 1, 0.6).first().map(|s| s.to_string());
            if entry.is_some() {
                row.name = Some(format!("{name}?"));
                self.r.problems.push(ContractError::MappedVariableMissing {
                    contract: t.name,
                    name: name.to_string(),
                    model: md.model_name.clone(),
                    hint,
                });
            } else if t.required {
                let candidates = self.candidates(t);
                self.r.problems.push(ContractError::Missing {
                    contract: t.name,
                    model: md.model_name.clone(),
                    hint,
                    candidates,
                });
            } else {
                self.r.notes.push(format!("{}: not in the model: {}", t.name, t.if_missing));
            }
            return None;
        };
        row.name = Some(name.to_string());
        row.causality = v.causality.clone();
        row.variability = v.variability.clone();
        row.unit = v.unit.clone().unwrap_or_else(|| "-".into());
        let mut bad = Vec::new();
        if v.ty != VarType::Real {
            bad.push(ContractError::NotReal { contract: t.name, name: name.into(), ty: v.ty.name().into() });
        }
        if v.causality != t.role.as_str() || !t.role.variabilities().contains(&v.variability.as_str()) {
            bad.push(ContractError::WrongCausality {
                contract: t.name,
                name: name.into(),
                causality: v.causality.clone(),
                variability: v.variability.clone(),
            });
        }
        if !bad.is_empty() {
            row.status = Status::Unusable;
            if t.required || entry.is_some() {
                self.r.problems.extend(bad);
            } else {
                // "omega_u is a fixed parameter, expected ... and ...": the problems' texts
                // without their "label: "
                let lab = label(t.name, name);
                let what: Vec<String> = bad
                    .iter()
                    .map(|b| b.to_string().strip_prefix(&format!("{lab}: ")).unwrap_or_default().to_string())
                    .collect();
                self.r.warnings.push(format!(
                    "{lab} {}: not used as the contract's {}; {}",
                    what.join(" and "),
                    t.name,
                    t.if_missing
                ));
            }
            return None;
        }
        let (factor, offset) = self.conversion(t, v, entry, row)?;
        row.factor = Some(factor);
        row.offset = Some(offset);
        let shown_unit = match (&v.unit, entry) {
            (Some(_), _) => row.unit.clone(),
            (None, Some(e)) => e.unit.clone().unwrap_or_else(|| "factor/offset".into()),
            (None, None) => String::new(),
        };
        let alias = Alias { name: name.to_string(), factor, offset, unit: t.unit, shown_unit };
        if CONNECTED.contains(&t.name) {
            row.depends = self.dependencies(t, name);
        } else if t.role == Role::Output {
            row.depends = "(not connected)".into();
        }
        Some(alias)
    }

    /// The model's variables that could be `t` by causality and unit (none if none or too many).
    fn candidates(&self, t: &Term) -> Vec<String> {
        let dims = unit_of(t).dims;
        let mapped: Vec<&str> =
            self.mapping.map(|m| m.entries.iter().map(|(_, e)| e.name.as_str()).collect()).unwrap_or_default();
        let found: Vec<String> = self
            .md
            .variables
            .iter()
            .filter(|v| {
                v.causality == t.role.as_str()
                    && v.ty == VarType::Real
                    && !mapped.contains(&v.name.as_str())
                    && contract_term(&v.name).is_none()
            })
            .filter(|v| self.md.declared_unit(v).is_some_and(|u| u.dims == dims))
            .map(|v| format!("{} [{}]", v.name, v.unit.as_deref().unwrap_or_default()))
            .collect();
        if found.len() <= 6 {
            found
        } else {
            Vec::new()
        }
    }

    /// (factor, offset) of the model's value to SI, None (with a problem noted) if there is none.
    fn conversion(
        &mut self,
        t: &'static Term,
        v: &Variable,
        entry: Option<&Entry>,
        row: &mut Row,
    ) -> Option<(f64, f64)> {
        let ours = unit_of(t);
        let declared = v.unit.as_deref();
        let given = entry.and_then(|e| e.unit.as_deref());
        let conv = entry.and_then(|e| e.conversion());
        let from_mapping = |c: (f64, f64)| Unit { name: "mapping".into(), factor: c.0, offset: c.1, dims: ours.dims };
        let table = units::table();
        let (u, source) = match declared {
            Some(d) if self.md.units.contains_key(d) => {
                if given.is_some_and(|g| g != d) || conv.is_some() {
                    self.r.problems.push(ContractError::UnitOverDeclared {
                        contract: t.name,
                        name: v.name.clone(),
                        declared: d.to_string(),
                        mapping_unit: given.is_some(),
                    });
                    return None;
                }
                (self.md.units[d].clone(), UnitSource::Declared(d.to_string()))
            }
            Some(d) => match (conv, given) {
                (Some(c), _) => (from_mapping(c), UnitSource::MappingConversion),
                (None, Some(g)) if g == d && table.contains_key(g) => {
                    (table[g].clone(), UnitSource::MappingUnit(g.to_string()))
                }
                _ => {
                    self.r.problems.push(ContractError::UndefinedUnit {
                        contract: t.name,
                        name: v.name.clone(),
                        unit: d.to_string(),
                    });
                    return None;
                }
            },
            None => match (conv, given) {
                (Some(c), _) => (from_mapping(c), UnitSource::MappingConversion),
                (None, Some(g)) if table.contains_key(g) => (table[g].clone(), UnitSource::MappingUnit(g.to_string())),
                _ => {
                    self.no_unit.push(format!("{} [{}]", t.name, t.unit));
                    row.conversion = format!("taken as {}", t.unit);
                    return Some((1.0, 0.0));
                }
            },
        };
        if u.dims != ours.dims {
            self.r.problems.push(ContractError::WrongDimension {
                contract: t.name,
                name: v.name.clone(),
                source_of: source,
                dims: u.dims,
            });
            return None;
        }
        row.conversion = if u.factor == 1.0 && u.offset == 0.0 {
            format!("= {}", t.unit)
        } else {
            let off = if u.offset != 0.0 { format!(" + {}", py_float(u.offset)) } else { String::new() };
            format!("x {}{off} = {}", py_float(u.factor), t.unit)
        };
        Some((u.factor, u.offset))
    }

    fn dependencies(&mut self, t: &'static Term, name: &str) -> String {
        let lab = label(t.name, name);
        let inputs: Vec<&str> =
            self.md.variables.iter().filter(|v| v.causality == "input").map(|v| v.name.as_str()).collect();
        let Some((_, declared)) = self.md.declared_dependencies.iter().rev().find(|(o, _)| o == name) else {
            self.r.warnings.push(format!(
                "{lab}: not listed in <ModelStructure><Outputs> (FMI 2.0 lists every output there); taken as depending on no input"
            ));
            return "? (not listed)".into();
        };
        let on: Vec<String> = match declared {
            None => inputs.iter().map(|s| s.to_string()).collect(),
            Some(d) => d.iter().filter(|x| inputs.contains(&x.as_str())).cloned().collect(),
        };
        if on.is_empty() {
            return "nothing".into();
        }
        let text = format!("{} ({})", on.join(" "), if declared.is_none() { "FMI 2.0 default" } else { "declared" });
        if self.assume {
            if declared.is_some() {
                self.r.warnings.push(format!(
                    "{lab}: declares a direct dependency on {}; --assume-no-feedthrough overrides it, so its value at a communication point is read before that point's inputs are set",
                    on.join(", ")
                ));
            }
            return "none (assumed)".into();
        }
        self.looped.push(t.name);
        self.r.problems.push(ContractError::AlgebraicLoop {
            contract: t.name,
            name: name.to_string(),
            inputs: on,
            by_default: declared.is_none(),
        });
        text
    }

    fn finish(&mut self, aliases: &[(String, Alias)]) {
        let (r, md) = (&mut *self.r, self.md);
        if !self.no_unit.is_empty() {
            r.warnings.push(format!(
                "declare no unit, taken as the contract's: {}; if one is in another unit, say so in a mapping file (e.g. omega_u = {{ name = \"omega_u\", unit = \"rpm\" }})",
                self.no_unit.join(", ")
            ));
        }
        if !self.looped.is_empty() {
            r.hints.push(
                "the controller's outputs depend directly on its inputs, so a plant output that depends directly \
                 on u_u or u_r closes an algebraic loop, which the master refuses. \
                 If the outputs depend on the model's state only (it integrates in doStep and its outputs \
                 return the state), declare that: dependencies=\"\" on their <Unknown> in <ModelStructure><Outputs> \
                 (pythonfmu: see examples/third_party_plants/vendor_roll.py); or run with --assume-no-feedthrough"
                    .into(),
            );
        }
        let has = |c: &str| aliases.iter().any(|(n, _)| n == c);
        if self.assume {
            let said: Vec<&str> = CONNECTED.iter().copied().filter(|c| has(c)).collect();
            r.notes.push(format!(
                "--assume-no-feedthrough: {} are taken as depending on no input of the model",
                said.join(", ")
            ));
        }
        let connected: Vec<&str> =
            aliases.iter().filter(|(c, _)| INPUTS.contains(&c.as_str())).map(|(_, a)| a.name.as_str()).collect();
        for v in md.variables.iter().filter(|v| v.causality == "input") {
            if !connected.contains(&v.name.as_str()) {
                r.notes.push(format!(
                    "input {n} is not connected: it keeps its start value (a study may set it: plant.{n})",
                    n = v.name
                ));
            }
        }
        if let Some(m) = self.mapping {
            for (c, e) in &m.entries {
                if md.variable(c).is_some() && e.name != *c {
                    r.notes.push(format!(
                        "the model's own {} is hidden: through the mapping, plant.{c} is {}",
                        py_repr_str(c),
                        e.name
                    ));
                }
            }
        }
        if md.needs_execution_tool {
            r.notes.push("needsExecutionTool: the model needs a tool in the host process (pythonfmu: Python)".into());
        }
        if !md.can_vary_step {
            r.notes.push(
                "canHandleVariableCommunicationStepSize is false: use one step size (a stop time on its grid)".into(),
            );
        }
    }
}

/// fmpy's platform name and shared-library extension of the platform the checker runs on.
const PLATFORM: (&str, &str) = if cfg!(target_os = "windows") {
    (if cfg!(target_pointer_width = "64") { "win64" } else { "win32" }, ".dll")
} else if cfg!(target_os = "macos") {
    ("darwin64", ".dylib")
} else {
    (if cfg!(target_pointer_width = "64") { "linux64" } else { "linux32" }, ".so")
};

/// The model description of the FMU `fmu` and the names of its entries; the reason (as
/// Python's readers word it) when it is not an FMU.
pub fn read_fmu(fmu: &Path) -> Result<(ModelDescription, Vec<String>), String> {
    let file = std::fs::File::open(fmu).map_err(|e| e.to_string())?;
    let mut zip = zip::ZipArchive::new(file).map_err(|_| "File is not a zip file".to_string())?;
    let names: Vec<String> = zip.file_names().map(str::to_string).collect();
    let mut xml = String::new();
    zip.by_name("modelDescription.xml")
        .map_err(|_| "\"There is no item named 'modelDescription.xml' in the archive\"".to_string())?
        .read_to_string(&mut xml)
        .map_err(|e| format!("modelDescription.xml: {e}"))?;
    let md = ModelDescription::parse(&xml)?;
    if !md.co_simulation {
        return Err(format!("{}: not a Co-Simulation FMU (no <CoSimulation>)", py_path(fmu)));
    }
    Ok((md, names))
}

/// The contract check of the plant FMU `fmu`, with an optional mapping file (contract.py's
/// `check_plant`). Reads the model description only. Every problem the model has is in
/// `report.problems`, and `report.coupling` is set when there are none; an error is returned
/// only for an FMU that does not exist ([`ContractError::NoSuchFile`]) and a mapping file that
/// cannot be read ([`ContractError::Unreadable`]).
pub fn check_plant(fmu: &Path, mapping: Option<&Path>, assume_no_feedthrough: bool) -> Result<Report, ContractError> {
    if !fmu.is_file() {
        return Err(ContractError::NoSuchFile { path: py_path(fmu) });
    }
    let mut report = Report::new(py_path(fmu));
    let mapping = match mapping.map(load_mapping) {
        None => None,
        Some(Ok(m)) => Some(m),
        Some(Err(problems)) => {
            if let Some(e) = problems.iter().find(|p| matches!(p, ContractError::Unreadable { .. })) {
                return Err(e.clone());
            }
            report.problems.extend(problems);
            None
        }
    };
    check_into(&mut report, fmu, mapping.as_ref(), assume_no_feedthrough);
    Ok(report)
}

/// [`check_plant`] with a mapping already read ([`super::mapping::parse_mapping`]).
pub fn check_plant_mapped(
    fmu: &Path,
    mapping: Option<&Mapping>,
    assume_no_feedthrough: bool,
) -> Result<Report, ContractError> {
    if !fmu.is_file() {
        return Err(ContractError::NoSuchFile { path: py_path(fmu) });
    }
    let mut report = Report::new(py_path(fmu));
    check_into(&mut report, fmu, mapping, assume_no_feedthrough);
    Ok(report)
}

fn check_into(report: &mut Report, fmu: &Path, mapping: Option<&Mapping>, assume: bool) {
    let (md, names) = match read_fmu(fmu) {
        Ok(x) => x,
        Err(reason) => {
            report.problems.push(ContractError::NotAnFmu { fmu: py_path(fmu), reason });
            return;
        }
    };
    if md.fmi_version != "2.0" {
        report.problems.push(ContractError::FmiVersion { version: md.fmi_version.clone() });
    }
    let binary = format!("binaries/{}/{}{}", PLATFORM.0, md.model_identifier, PLATFORM.1);
    if !names.contains(&binary) {
        report.problems.push(ContractError::NoBinary { binary });
    }
    let mut checker = Checker { r: report, md: &md, mapping, assume, no_unit: Vec::new(), looped: Vec::new() };
    let mut aliases = Vec::new();
    for t in &CONTRACT {
        if let Some(a) = checker.term(t) {
            aliases.push((t.name.to_string(), a));
        }
    }
    checker.finish(&aliases);
    if report.problems.is_empty() {
        report.coupling = Some(Coupling { aliases, no_feedthrough: assume });
    }
    report.model = Some(md);
}

/// The coupling and report of the plant `fmu` (contract.py's `couple`);
/// [`ContractError::Refused`] with every problem if it does not meet the contract.
pub fn couple(
    fmu: &Path,
    mapping: Option<&Path>,
    assume_no_feedthrough: bool,
) -> Result<(Coupling, Report), ContractError> {
    let report = check_plant(fmu, mapping, assume_no_feedthrough)?;
    match &report.coupling {
        Some(c) if report.problems.is_empty() => Ok((c.clone(), report)),
        _ => Err(ContractError::Refused {
            fmu: fmu.display().to_string(),
            problems: report.problems,
            hints: report.hints,
        }),
    }
}
