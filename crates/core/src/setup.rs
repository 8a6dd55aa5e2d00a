//! From an SSP (or FMUs given with `--fmu`) and the command line's overrides to a checked
//! [`System`] with its start values: every problem is found here, before any FMU runs.

use super::md::{ModelDescription, VarType, Variable};
use super::ssp::{Archive, ParamValue, SspError, SystemStructure, Transformation};
use super::system::{Component, Conversion, Link, RunError, System, Value};
use super::units::{self, Unit, UnitError};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Why the system of a run cannot be set up from its SSP and options: each variant names the
/// option, component, variable or connection at fault.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SetupError {
    /// The SSP archive or one of its files.
    #[error(transparent)]
    Ssp(#[from] SspError),
    /// An FMU that cannot be opened, a variable it does not have, a wiring the system refuses.
    #[error(transparent)]
    Run(#[from] RunError),
    /// The plant does not meet the contract through its mapping file.
    #[error(transparent)]
    Contract(#[from] super::contract::ContractError),
    /// A time option that is not a time.
    #[error(transparent)]
    Time(#[from] super::study::StudyProblem),
    /// An option with a value the command cannot use.
    #[error("{option} {value}: {reason}")]
    BadOption {
        /// The option.
        option: &'static str,
        /// Its value as given.
        value: String,
        /// What is wrong.
        reason: String,
    },
    /// Something the command needs that neither the options nor the SSP give.
    #[error("{0}")]
    Missing(&'static str),
    /// A library given with `--preload` that cannot be loaded.
    #[error("{0}")]
    Preload(String),
    /// A problem at one place: a connection, an option's item, a component's parameter.
    #[error("{place}: {source}")]
    At {
        /// "connection a.x -> b.y", "--set plant.C_u", "plant: parameter", ...
        place: String,
        /// The problem there.
        source: Box<SetupError>,
    },
    /// An option's item that is not `NAME=VALUE`.
    #[error("{option} {item:?}: expected NAME=VALUE")]
    NotAPair {
        /// The option.
        option: &'static str,
        /// The item as given.
        item: String,
    },
    /// `--variant` without an SSP.
    #[error("--variant needs an SSP")]
    VariantWithoutSsp,
    /// `--fmu NAME=...` for a component the SSP does not have.
    #[error("--fmu {name}=...: the SSP has no component '{name}' (components: {known})")]
    NoComponent {
        /// The name given.
        name: String,
        /// The SSP's components, comma-separated.
        known: String,
    },
    /// Neither an SSP nor `--fmu`.
    #[error("no FMUs: give an SSP or --fmu NAME=PATH")]
    NoFmus,
    /// An FMU file that does not exist.
    #[error("{instance}: {} does not exist", path.display())]
    NoFile {
        /// The instance.
        instance: String,
        /// The path given.
        path: PathBuf,
    },
    /// `--map` without an instance `plant`.
    #[error("--map {}: the mapping file is for the instance 'plant', and there is none (instances: {known})", path.display())]
    MapWithoutPlant {
        /// The mapping file.
        path: PathBuf,
        /// The instances, comma-separated.
        known: String,
    },
    /// An instance the system does not have.
    #[error("no FMU instance '{0}'")]
    NoInstance(String),
    /// A name that is not `<instance>.<variable>`.
    #[error("{0:?} is not <instance>.<variable>")]
    NotAName(String),
    /// A variable that cannot be set.
    #[error("{name} is {variability} {causality}; only parameters and inputs can be set")]
    NotSettable {
        /// `<instance>.<variable>`.
        name: String,
        /// Its variability.
        variability: String,
        /// Its causality.
        causality: String,
    },
    /// An input that a connection sets.
    #[error("{0} is a connected input; the connection sets it")]
    Connected(String),
    /// A value that does not fit the variable's type.
    #[error("{text:?}: {name} is {ty}; {hint}")]
    Type {
        /// The value as given.
        text: String,
        /// `<instance>.<variable>`.
        name: String,
        /// "Boolean" or "Integer".
        ty: &'static str,
        /// What to give instead.
        hint: &'static str,
    },
    /// A value with an unknown unit or one that does not fit.
    #[error("{text:?}: {source}")]
    Unit {
        /// The value as given.
        text: String,
        /// The unit problem.
        source: UnitError,
    },
    /// A value that is not a finite number.
    #[error("{0:?}: not a finite number")]
    NotFinite(String),
    /// A value outside the FMU's min or max.
    #[error("{text:?} is {si:?}{unit}, {side} the FMU's {bound} {limit:?}{unit}")]
    Bound {
        /// The value as given.
        text: String,
        /// Its SI value.
        si: f64,
        /// `" <unit>"`, or `""`.
        unit: String,
        /// "below" or "above".
        side: &'static str,
        /// "min" or "max".
        bound: &'static str,
        /// The bound, in the FMU's unit.
        limit: f64,
    },
    /// A parameter binding of another type than the variable's.
    #[error("{name} = {value}: {instance}.{name} is {ty}")]
    ParameterType {
        /// The parameter.
        name: String,
        /// Its value in the SSP.
        value: String,
        /// The instance.
        instance: String,
        /// The variable's type.
        ty: &'static str,
    },
    /// A parameter binding's unit that no unit table has.
    #[error("{name}: unknown unit {unit:?}")]
    ParameterUnit {
        /// The parameter.
        name: String,
        /// The unit.
        unit: String,
    },
    /// A parameter binding's unit that does not fit the FMU's.
    #[error("{name}: unit {unit:?} does not fit the FMU's {declared:?}")]
    ParameterDimension {
        /// The parameter.
        name: String,
        /// The binding's unit.
        unit: String,
        /// The FMU's unit.
        declared: String,
    },
    /// An Integer binding outside 32 bits.
    #[error("{name} = {value}: out of range")]
    OutOfRange {
        /// The parameter.
        name: String,
        /// Its value.
        value: i64,
    },
    /// A linear transformation that is no conversion.
    #[error("ssc:LinearTransformation factor {factor}, offset {offset}")]
    Transformation {
        /// Its factor.
        factor: f64,
        /// Its offset.
        offset: f64,
    },
    /// Connector units that cannot be converted into each other.
    #[error("incompatible units: '{from}' ({from_dims}) cannot be converted to '{to}' ({to_dims})")]
    Incompatible {
        /// The source's unit.
        from: String,
        /// Its dimension.
        from_dims: String,
        /// The destination's unit.
        to: String,
        /// Its dimension.
        to_dims: String,
    },
    /// A connector's unit that no unit table has.
    #[error("unknown unit '{0}' (not in the SSD's ssd:Units, the FMU's UnitDefinitions or units.toml)")]
    ConnectorUnit(String),
    /// Connector units converted on a variable that the plant's mapping converts too.
    #[error(
        "a unit conversion of the SSP's connectors on a variable that the plant's mapping converts: give the connectors the contract's units"
    )]
    ConvertedTwice,
}

impl SetupError {
    /// This problem at `place`.
    pub fn at(self, place: impl Into<String>) -> SetupError {
        SetupError::At { place: place.into(), source: Box::new(self) }
    }
}

impl From<SetupError> for String {
    fn from(e: SetupError) -> String {
        e.to_string()
    }
}

/// What the system is made of.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// The SSP archive, if any.
    pub ssp: Option<PathBuf>,
    /// The `.ssd` variant (None: SystemStructure.ssd).
    pub variant: Option<String>,
    /// `--fmu name=path`: replaces a component's FMU, or (without an SSP) adds one.
    pub fmus: Vec<(String, PathBuf)>,
    /// `--connect a.x=b.y` (without an SSP; with one: added to its connections).
    pub connect: Vec<(String, String)>,
    /// Instances whose outputs are taken as free of their inputs.
    pub no_feedthrough: Vec<String>,
    /// `--set instance.var=value` in the order given (the last for a name wins).
    pub sets: Vec<(String, String)>,
    /// Shared libraries to load first with RTLD_GLOBAL (`--preload`).
    pub preload: Vec<PathBuf>,
    /// A plant mapping file (`--map`): the instance `plant` coupled through it.
    pub map: Option<PathBuf>,
}

/// The aliases of the instance `plant` through the mapping file `map`: the plant checked
/// against the contract as `webtension-cosim` checks it ([`super::contract::couple`]), every
/// problem of a plant that does not meet it listed, each naming the variable.
/// `assume_no_feedthrough`: the plant's outputs are taken as free of its inputs.
/// With a `controller` FMU in the system, a plant other than WebPlant is also run through the
/// checker's trial ([`super::trial::couple_tried`]).
pub fn plant_coupling(
    plant: &Component,
    map: &std::path::Path,
    assume_no_feedthrough: bool,
    controller: Option<&std::path::Path>,
) -> Result<super::contract::Aliases, SetupError> {
    let (coupling, _) = match controller {
        Some(c) => super::trial::couple_tried(&plant.path, Some(map), assume_no_feedthrough, c)?,
        None => super::contract::couple(&plant.path, Some(map), assume_no_feedthrough)?,
    };
    Ok(coupling.master_aliases())
}

/// A system ready to initialise.
pub struct Prepared {
    /// The system.
    pub system: System,
    /// Start values per component (index of `system.components`), in the order they are set.
    pub start: Vec<Vec<(String, Value)>>,
    /// The default experiment (SSP): start time.
    pub start_time: f64,
    /// Stop time, if the SSP gives one.
    pub stop_time: Option<f64>,
    /// Communication step, if the SSP gives one.
    pub step_size: Option<f64>,
    /// (kept so that the extracted FMUs outlive the system)
    _archive: Option<Archive>,
}

/// Splits `a=b` (for `--fmu`, `--set`, `--connect`).
pub fn split_eq(flag: &'static str, item: &str) -> Result<(String, String), SetupError> {
    match item.split_once('=') {
        Some((a, b)) if !a.trim().is_empty() && !b.trim().is_empty() => {
            Ok((a.trim().to_string(), b.trim().to_string()))
        }
        _ => Err(SetupError::NotAPair { option: flag, item: item.into() }),
    }
}

/// A unit by name: the SSD's `ssd:Units`, then the FMU's `<UnitDefinitions>`, then units.toml.
fn find_unit(name: &str, ssd: &BTreeMap<String, Unit>, md: &ModelDescription) -> Option<Unit> {
    ssd.get(name).or_else(|| md.units.get(name)).or_else(|| units::table().get(name)).cloned()
}

/// The base SI value a factor ("1.2x") applies to: the bound value, else the FMU's start.
fn base_si(declared: Option<&Unit>, v: &Variable, bound: Option<&Value>) -> Option<f64> {
    let x = match bound {
        Some(Value::Real(x)) => *x,
        Some(_) => return None,
        None => v.start.as_ref()?.trim().parse().ok()?,
    };
    Some(declared.map(|u| u.to_si(x)).unwrap_or(x))
}

/// The value `text` ("0.5 kgf", "1.2x", "true", "3") for `comp.var` (a contract name of a
/// mapped plant: its model variable), typed and in the FMU's declared unit; `bound` is the
/// value bound so far (the base of a factor).
pub fn typed_value(comp: &Component, var: &str, text: &str, bound: Option<&Value>) -> Result<Value, SetupError> {
    let (v, alias) = comp.resolve(var)?;
    let name = format!("{}.{var}", comp.name);
    match v.ty {
        VarType::Boolean => match text.trim().to_ascii_lowercase().as_str() {
            "true" => Ok(Value::Boolean(true)),
            "false" => Ok(Value::Boolean(false)),
            _ => Err(SetupError::Type { text: text.into(), name, ty: "Boolean", hint: "give true or false" }),
        },
        VarType::Integer | VarType::Enumeration => {
            let i: i32 = text.trim().parse().map_err(|_| SetupError::Type {
                text: text.into(),
                name,
                ty: "Integer",
                hint: "give a whole number",
            })?;
            check_bounds(text, v, i as f64, i as f64, "")?;
            Ok(Value::Integer(i))
        }
        VarType::String => Ok(Value::String(text.to_string())),
        VarType::Real => {
            let declared = comp.unit_of(v, alias);
            let unit_error = |source| SetupError::Unit { text: text.into(), source };
            let q = units::parse(text).map_err(unit_error)?;
            let base = if q.relative { base_si(declared.as_ref(), v, bound) } else { None };
            let si = units::si_value(&q, declared.as_ref(), base).map_err(unit_error)?;
            if !si.is_finite() {
                return Err(SetupError::NotFinite(text.into()));
            }
            let x = declared.as_ref().map(|u| u.from_si(si)).unwrap_or(si);
            let unit = v.unit.as_deref().map(|u| format!(" {u}")).unwrap_or_default();
            check_bounds(text, v, si, x, &unit)?;
            Ok(Value::Real(x))
        }
    }
}

fn check_bounds(text: &str, v: &Variable, si: f64, declared: f64, unit: &str) -> Result<(), SetupError> {
    let bound = |side, bound, limit| SetupError::Bound { text: text.into(), si, unit: unit.into(), side, bound, limit };
    if let Some(min) = v.min.filter(|m| declared < *m) {
        return Err(bound("below", "min", min));
    }
    if let Some(max) = v.max.filter(|m| declared > *m) {
        return Err(bound("above", "max", max));
    }
    Ok(())
}

fn param_value(
    comp: &Component,
    ssd_units: &BTreeMap<String, Unit>,
    name: &str,
    p: &ParamValue,
) -> Result<Value, SetupError> {
    let (v, alias) = comp.resolve(name)?;
    let mismatch = || SetupError::ParameterType {
        name: name.into(),
        value: format!("{p:?}"),
        instance: comp.name.clone(),
        ty: v.ty.name(),
    };
    Ok(match (p, v.ty) {
        // a contract variable of a mapped plant: a value without a unit is in the contract's SI unit
        (ParamValue::Real(x, None), VarType::Real) => Value::Real(alias.map(|a| a.as_unit().from_si(*x)).unwrap_or(*x)),
        (ParamValue::Real(x, unit), VarType::Real) => match unit {
            None => Value::Real(*x),
            Some(u) => {
                let from = find_unit(u, ssd_units, &comp.md)
                    .ok_or_else(|| SetupError::ParameterUnit { name: name.into(), unit: u.clone() })?;
                match comp.unit_of(v, alias) {
                    Some(to) if to.name == from.name => Value::Real(*x),
                    Some(to) if !to.fits(&from) => {
                        return Err(SetupError::ParameterDimension {
                            name: name.into(),
                            unit: u.clone(),
                            declared: to.name.clone(),
                        });
                    }
                    Some(to) => Value::Real(to.from_si(from.to_si(*x))),
                    None => Value::Real(from.to_si(*x)),
                }
            }
        },
        (ParamValue::Real(x, _), VarType::Integer | VarType::Enumeration) if x.fract() == 0.0 => {
            Value::Integer(*x as i32)
        }
        (ParamValue::Integer(i), VarType::Integer | VarType::Enumeration) => {
            Value::Integer(i32::try_from(*i).map_err(|_| SetupError::OutOfRange { name: name.into(), value: *i })?)
        }
        (ParamValue::Integer(i), VarType::Real) => Value::Real(*i as f64),
        (ParamValue::Boolean(b), VarType::Boolean) => Value::Boolean(*b),
        (ParamValue::String(s), VarType::String) => Value::String(s.clone()),
        _ => return Err(mismatch()),
    })
}

/// The conversion of connection `label` from `src` (its unit `su`) to `dst` (unit `du`).
fn conversion(
    label: &str,
    t: Option<&Transformation>,
    su: Option<Unit>,
    du: Option<Unit>,
) -> Result<Conversion, SetupError> {
    if let Some(Transformation::Linear { factor, offset }) = t {
        if *factor == 0.0 || !factor.is_finite() || !offset.is_finite() {
            return Err(
                SetupError::Transformation { factor: *factor, offset: *offset }.at(format!("connection {label}"))
            );
        }
        return Ok(Conversion::linear(*factor, *offset));
    }
    match (su, du) {
        (Some(a), Some(b)) => {
            if a.name == b.name {
                Ok(Conversion::default())
            } else if !a.fits(&b) {
                Err(SetupError::Incompatible {
                    from: a.name.clone(),
                    from_dims: units::describe_dims(&a.dims),
                    to: b.name.clone(),
                    to_dims: units::describe_dims(&b.dims),
                }
                .at(format!("connection {label}")))
            } else {
                Ok(Conversion::units(&a, &b))
            }
        }
        _ => Ok(Conversion::default()),
    }
}

/// The unit of a connector `var` of `comp` without an SSD unit: a mapped plant's contract unit
/// (SI; the alias converts the model's value to it), else the FMU's declared unit.
fn contract_or_declared_unit(comp: &Component, var: &str) -> Option<Unit> {
    match comp.aliases.get(var) {
        Some(a) => units::unit(a.unit).ok().cloned(),
        None => comp.md.variable(var).and_then(|v| comp.md.declared_unit(v)),
    }
}

/// A connection's conversion with the aliases of its ends (a mapped plant's variables): the
/// source's value to SI (`x * factor + offset`), then into the destination's variable
/// (`(x - offset) / factor`), each stage skipped when there is none, as master.py converts.
/// `units` is the conversion of the connectors' units, the aliases' values taken in SI.
fn through_aliases(
    label: &str,
    units: Conversion,
    src: Option<(f64, f64)>,
    dst: Option<(f64, f64)>,
) -> Result<Conversion, SetupError> {
    if src.is_none() && dst.is_none() {
        return Ok(units);
    }
    if !units.is_identity() {
        return Err(SetupError::ConvertedTwice.at(format!("connection {label}")));
    }
    Ok(Conversion { to_base: src, from_base: dst })
}

/// The system of `opts`, checked.
pub fn prepare(opts: &Options) -> Result<Prepared, SetupError> {
    super::log::install();
    for lib in &opts.preload {
        crate::load::preload(lib).map_err(SetupError::Preload)?;
    }
    let (archive, structure) = match &opts.ssp {
        Some(p) => {
            let a = Archive::open(p)?;
            let s = a.read(opts.variant.as_deref())?;
            (Some(a), s)
        }
        None => {
            if opts.variant.is_some() {
                return Err(SetupError::VariantWithoutSsp);
            }
            (None, SystemStructure::default())
        }
    };
    let mut fmus: Vec<(String, PathBuf)> =
        structure.components.iter().map(|c| (c.name.clone(), c.fmu.clone())).collect();
    for (name, path) in &opts.fmus {
        match fmus.iter_mut().find(|(n, _)| n == name) {
            Some(slot) => slot.1 = path.clone(),
            None if opts.ssp.is_some() => {
                return Err(SetupError::NoComponent {
                    name: name.clone(),
                    known: fmus.iter().map(|f| f.0.as_str()).collect::<Vec<_>>().join(", "),
                })
            }
            None => fmus.push((name.clone(), path.clone())),
        }
    }
    if fmus.is_empty() {
        return Err(SetupError::NoFmus);
    }
    let mut components = Vec::new();
    for (name, path) in &fmus {
        if !path.exists() {
            return Err(SetupError::NoFile { instance: name.clone(), path: path.clone() });
        }
        let mut c = Component::open(name, path)?;
        c.no_feedthrough = opts.no_feedthrough.contains(name);
        if let Some(map) = opts.map.as_ref().filter(|_| name == "plant") {
            let controller = fmus.iter().find(|(n, _)| n == "controller").map(|(_, p)| p.as_path());
            c.aliases = plant_coupling(&c, map, opts.no_feedthrough.contains(name), controller)?;
        }
        components.push(c);
    }
    if let Some(map) = &opts.map {
        if !components.iter().any(|c| c.name == "plant") {
            return Err(SetupError::MapWithoutPlant {
                path: map.clone(),
                known: components.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", "),
            });
        }
    }
    for n in &opts.no_feedthrough {
        if !fmus.iter().any(|f| &f.0 == n) {
            return Err(SetupError::NoInstance(n.clone()).at(format!("--assume-no-feedthrough {n}")));
        }
    }
    let index = |inst: &str, what: &str| -> Result<usize, SetupError> {
        components.iter().position(|c| c.name == inst).ok_or_else(|| SetupError::NoInstance(inst.into()).at(what))
    };
    let mut links = Vec::new();
    // a connector's unit: the SSD's (looked up in its ssd:Units, the FMU's, units.toml), else the FMU's
    let connector_unit = |c: usize, var: &str, label: &str| -> Result<Option<Unit>, SetupError> {
        let comp = &components[c];
        let ssd_comp = structure.components.iter().find(|s| s.name == comp.name);
        let named = ssd_comp.and_then(|s| s.connectors.iter().find(|k| k.name == var)).and_then(|k| k.unit.clone());
        match named {
            Some(u) => find_unit(&u, &structure.units, &comp.md)
                .map(Some)
                .ok_or_else(|| SetupError::ConnectorUnit(u.clone()).at(format!("connection {label}"))),
            None => Ok(contract_or_declared_unit(comp, var)),
        }
    };
    // a connector of a mapped plant: the model's variable and the alias's conversion to SI
    let end = |c: usize, var: &str| -> (String, Option<(f64, f64)>) {
        match components[c].aliases.get(var) {
            Some(a) => (a.name.clone(), a.converts().then_some((a.factor, a.offset))),
            None => (var.to_string(), None),
        }
    };
    for c in &structure.connections {
        let label = c.label();
        let s = index(&c.start_element, &format!("connection {label}"))?;
        let d = index(&c.end_element, &format!("connection {label}"))?;
        for (i, var) in [(s, &c.start_connector), (d, &c.end_connector)] {
            components[i].resolve(var).map_err(|e| SetupError::from(e).at(format!("connection {label}")))?;
        }
        let su = connector_unit(s, &c.start_connector, &label)?;
        let du = connector_unit(d, &c.end_connector, &label)?;
        let (sv, sa) = end(s, &c.start_connector);
        let (dv, da) = end(d, &c.end_connector);
        let conversion = through_aliases(&label, conversion(&label, c.transformation.as_ref(), su, du)?, sa, da)?;
        links.push(Link { src: (s, sv), dst: (d, dv), conversion, label });
    }
    for (a, b) in &opts.connect {
        let label = format!("{a} -> {b}");
        let parse = |x: &str| -> Result<(usize, String), SetupError> {
            let at = format!("--connect {label}");
            let (inst, var) = x.split_once('.').ok_or_else(|| SetupError::NotAName(x.into()).at(&at))?;
            let i = index(inst, &at)?;
            components[i].resolve(var).map_err(|e| SetupError::from(e).at(&at))?;
            Ok((i, var.to_string()))
        };
        let (src, dst) = (parse(a)?, parse(b)?);
        let unit = |(c, var): &(usize, String)| contract_or_declared_unit(&components[*c], var);
        let (su, du) = (unit(&src), unit(&dst));
        let (sv, sa) = end(src.0, &src.1);
        let (dv, da) = end(dst.0, &dst.1);
        let conversion = through_aliases(&label, conversion(&label, None, su, du)?, sa, da)?;
        links.push(Link { src: (src.0, sv), dst: (dst.0, dv), conversion, label });
    }

    // start values: the parameter bindings, then --set (the last for a name wins)
    let mut start: Vec<Vec<(String, Value)>> = vec![Vec::new(); components.len()];
    for sc in &structure.components {
        let i = index(&sc.name, "parameter binding")?;
        for (name, p) in &sc.parameters {
            let v = param_value(&components[i], &structure.units, name, p)
                .map_err(|e| e.at(format!("{}: parameter", sc.name)))?;
            let var = components[i].resolve(name).map(|(v, _)| v.name.clone()).unwrap_or_else(|_| name.clone());
            upsert(&mut start[i], &var, v);
        }
    }
    let connected: Vec<(usize, &str)> = links.iter().map(|l| (l.dst.0, l.dst.1.as_str())).collect();
    for (name, text) in &opts.sets {
        let at = format!("--set {name}");
        let (inst, var) =
            name.split_once('.').ok_or_else(|| SetupError::NotAName(name.clone()).at(format!("{at}={text}")))?;
        let i = index(inst, &at)?;
        let comp = &components[i];
        let (v, _) = comp.resolve(var).map_err(|e| SetupError::from(e).at(&at))?;
        if !(v.causality == "parameter" || v.causality == "input") || v.variability == "constant" {
            return Err(SetupError::NotSettable {
                name: name.clone(),
                variability: v.variability.clone(),
                causality: v.causality.clone(),
            }
            .at(&at));
        }
        if connected.contains(&(i, v.name.as_str())) {
            return Err(SetupError::Connected(name.clone()).at(&at));
        }
        let bound = start[i].iter().find(|(n, _)| *n == v.name).map(|(_, v)| v);
        let value = typed_value(comp, var, text, bound).map_err(|e| e.at(format!("{at}={text}")))?;
        let model_name = v.name.clone();
        upsert(&mut start[i], &model_name, value);
    }
    let system = System::new(components, links)?;
    Ok(Prepared {
        system,
        start,
        start_time: structure.start_time,
        stop_time: structure.stop_time,
        step_size: structure.step_size,
        _archive: archive,
    })
}

fn upsert(list: &mut Vec<(String, Value)>, name: &str, v: Value) {
    match list.iter_mut().find(|(n, _)| n == name) {
        Some(slot) => slot.1 = v,
        None => list.push((name.to_string(), v)),
    }
}
