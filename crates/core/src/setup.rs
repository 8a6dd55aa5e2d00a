//! From an SSP (or FMUs given with `--fmu`) and the command line's overrides to a checked
//! [`System`] with its start values: every problem is found here, before any FMU runs.

use super::md::{ModelDescription, VarType, Variable};
use super::ssp::{Archive, ParamValue, SystemStructure, Transformation};
use super::system::{Component, Conversion, Link, System, Value};
use super::units::{self, Unit};
use std::collections::BTreeMap;
use std::path::PathBuf;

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
pub fn plant_coupling(
    plant: &Component,
    map: &std::path::Path,
    assume_no_feedthrough: bool,
) -> Result<super::contract::Aliases, String> {
    super::contract::couple(&plant.path, Some(map), assume_no_feedthrough)
        .map(|(c, _)| c.master_aliases())
        .map_err(|e| e.to_string())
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
pub fn split_eq(flag: &str, item: &str) -> Result<(String, String), String> {
    match item.split_once('=') {
        Some((a, b)) if !a.trim().is_empty() && !b.trim().is_empty() => {
            Ok((a.trim().to_string(), b.trim().to_string()))
        }
        _ => Err(format!("{flag} {item:?}: expected NAME=VALUE")),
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
pub fn typed_value(comp: &Component, var: &str, text: &str, bound: Option<&Value>) -> Result<Value, String> {
    let (v, alias) = comp.resolve(var)?;
    let name = format!("{}.{var}", comp.name);
    match v.ty {
        VarType::Boolean => match text.trim().to_ascii_lowercase().as_str() {
            "true" => Ok(Value::Boolean(true)),
            "false" => Ok(Value::Boolean(false)),
            _ => Err(format!("{text:?}: {name} is Boolean; give true or false")),
        },
        VarType::Integer | VarType::Enumeration => {
            let i: i32 =
                text.trim().parse().map_err(|_| format!("{text:?}: {name} is Integer; give a whole number"))?;
            check_bounds(text, v, i as f64, i as f64, "")?;
            Ok(Value::Integer(i))
        }
        VarType::String => Ok(Value::String(text.to_string())),
        VarType::Real => {
            let declared = comp.unit_of(v, alias);
            let q = units::parse(text).map_err(|e| format!("{text:?}: {e}"))?;
            let base = if q.relative { base_si(declared.as_ref(), v, bound) } else { None };
            let si = units::si_value(&q, declared.as_ref(), base).map_err(|e| format!("{text:?}: {e}"))?;
            if !si.is_finite() {
                return Err(format!("{text:?}: not a finite number"));
            }
            let x = declared.as_ref().map(|u| u.from_si(si)).unwrap_or(si);
            let unit = v.unit.as_deref().map(|u| format!(" {u}")).unwrap_or_default();
            check_bounds(text, v, si, x, &unit)?;
            Ok(Value::Real(x))
        }
    }
}

fn check_bounds(text: &str, v: &Variable, si: f64, declared: f64, unit: &str) -> Result<(), String> {
    if let Some(min) = v.min {
        if declared < min {
            return Err(format!("{text:?} is {si:?}{unit}, below the FMU's min {min:?}{unit}"));
        }
    }
    if let Some(max) = v.max {
        if declared > max {
            return Err(format!("{text:?} is {si:?}{unit}, above the FMU's max {max:?}{unit}"));
        }
    }
    Ok(())
}

fn param_value(
    comp: &Component,
    ssd_units: &BTreeMap<String, Unit>,
    name: &str,
    p: &ParamValue,
) -> Result<Value, String> {
    let (v, alias) = comp.resolve(name)?;
    let mismatch = || format!("{} = {p:?}: {}.{name} is {}", name, comp.name, v.ty.name());
    Ok(match (p, v.ty) {
        // a contract variable of a mapped plant: a value without a unit is in the contract's SI unit
        (ParamValue::Real(x, None), VarType::Real) => Value::Real(alias.map(|a| a.as_unit().from_si(*x)).unwrap_or(*x)),
        (ParamValue::Real(x, unit), VarType::Real) => match unit {
            None => Value::Real(*x),
            Some(u) => {
                let from = find_unit(u, ssd_units, &comp.md).ok_or_else(|| format!("{name}: unknown unit {u:?}"))?;
                match comp.unit_of(v, alias) {
                    Some(to) if to.name == from.name => Value::Real(*x),
                    Some(to) if !to.fits(&from) => {
                        return Err(format!("{name}: unit {u:?} does not fit the FMU's {:?}", to.name));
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
            Value::Integer(i32::try_from(*i).map_err(|_| format!("{name} = {i}: out of range"))?)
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
) -> Result<Conversion, String> {
    if let Some(Transformation::Linear { factor, offset }) = t {
        if *factor == 0.0 || !factor.is_finite() || !offset.is_finite() {
            return Err(format!("connection {label}: ssc:LinearTransformation factor {factor}, offset {offset}"));
        }
        return Ok(Conversion::linear(*factor, *offset));
    }
    match (su, du) {
        (Some(a), Some(b)) => {
            if a.name == b.name {
                Ok(Conversion::default())
            } else if !a.fits(&b) {
                Err(format!(
                    "connection {label}: incompatible units: '{}' ({}) cannot be converted to '{}' ({})",
                    a.name,
                    units::describe_dims(&a.dims),
                    b.name,
                    units::describe_dims(&b.dims)
                ))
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
) -> Result<Conversion, String> {
    if src.is_none() && dst.is_none() {
        return Ok(units);
    }
    if !units.is_identity() {
        return Err(format!(
            "connection {label}: a unit conversion of the SSP's connectors on a variable that the plant's mapping converts: give the connectors the contract's units"
        ));
    }
    Ok(Conversion { to_base: src, from_base: dst })
}

/// The system of `opts`, checked.
pub fn prepare(opts: &Options) -> Result<Prepared, String> {
    super::log::install();
    for lib in &opts.preload {
        crate::load::preload(lib)?;
    }
    let (archive, structure) = match &opts.ssp {
        Some(p) => {
            let a = Archive::open(p)?;
            let s = a.read(opts.variant.as_deref())?;
            (Some(a), s)
        }
        None => {
            if opts.variant.is_some() {
                return Err("--variant needs an SSP".into());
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
                return Err(format!(
                    "--fmu {name}=...: the SSP has no component '{name}' (components: {})",
                    fmus.iter().map(|f| f.0.as_str()).collect::<Vec<_>>().join(", ")
                ))
            }
            None => fmus.push((name.clone(), path.clone())),
        }
    }
    if fmus.is_empty() {
        return Err("no FMUs: give an SSP or --fmu NAME=PATH".into());
    }
    let mut components = Vec::new();
    for (name, path) in &fmus {
        if !path.exists() {
            return Err(format!("{name}: {} does not exist", path.display()));
        }
        let mut c = Component::open(name, path)?;
        c.no_feedthrough = opts.no_feedthrough.contains(name);
        if let Some(map) = opts.map.as_ref().filter(|_| name == "plant") {
            c.aliases = plant_coupling(&c, map, opts.no_feedthrough.contains(name))?;
        }
        components.push(c);
    }
    if let Some(map) = &opts.map {
        if !components.iter().any(|c| c.name == "plant") {
            return Err(format!(
                "--map {}: the mapping file is for the instance 'plant', and there is none (instances: {})",
                map.display(),
                components.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
            ));
        }
    }
    for n in &opts.no_feedthrough {
        if !fmus.iter().any(|f| &f.0 == n) {
            return Err(format!("--assume-no-feedthrough {n}: no FMU instance '{n}'"));
        }
    }
    let index = |inst: &str, what: &str| -> Result<usize, String> {
        components.iter().position(|c| c.name == inst).ok_or_else(|| format!("{what}: no FMU instance '{inst}'"))
    };
    let mut links = Vec::new();
    // a connector's unit: the SSD's (looked up in its ssd:Units, the FMU's, units.toml), else the FMU's
    let connector_unit = |c: usize, var: &str, label: &str| -> Result<Option<Unit>, String> {
        let comp = &components[c];
        let ssd_comp = structure.components.iter().find(|s| s.name == comp.name);
        let named = ssd_comp.and_then(|s| s.connectors.iter().find(|k| k.name == var)).and_then(|k| k.unit.clone());
        match named {
            Some(u) => find_unit(&u, &structure.units, &comp.md).map(Some).ok_or_else(|| {
                format!("connection {label}: unknown unit '{u}' (not in the SSD's ssd:Units, the FMU's UnitDefinitions or units.toml)")
            }),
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
            components[i].resolve(var).map_err(|e| format!("connection {label}: {e}"))?;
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
        let parse = |x: &str| -> Result<(usize, String), String> {
            let (inst, var) =
                x.split_once('.').ok_or_else(|| format!("--connect {label}: {x:?} is not <instance>.<variable>"))?;
            let i = index(inst, &format!("--connect {label}"))?;
            components[i].resolve(var).map_err(|e| format!("--connect {label}: {e}"))?;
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
                .map_err(|e| format!("{}: parameter {e}", sc.name))?;
            let var = components[i].resolve(name).map(|(v, _)| v.name.clone()).unwrap_or_else(|_| name.clone());
            upsert(&mut start[i], &var, v);
        }
    }
    let connected: Vec<(usize, &str)> = links.iter().map(|l| (l.dst.0, l.dst.1.as_str())).collect();
    for (name, text) in &opts.sets {
        let (inst, var) = name
            .split_once('.')
            .ok_or_else(|| format!("--set {name}={text}: {name:?} is not <instance>.<variable>"))?;
        let i = index(inst, &format!("--set {name}"))?;
        let comp = &components[i];
        let (v, _) = comp.resolve(var).map_err(|e| format!("--set {name}: {e}"))?;
        if !(v.causality == "parameter" || v.causality == "input") || v.variability == "constant" {
            return Err(format!(
                "--set {name}: {name} is {} {}; only parameters and inputs can be set",
                v.variability, v.causality
            ));
        }
        if connected.contains(&(i, v.name.as_str())) {
            return Err(format!("--set {name}: {name} is a connected input; the connection sets it"));
        }
        let bound = start[i].iter().find(|(n, _)| *n == v.name).map(|(_, v)| v);
        let value = typed_value(comp, var, text, bound).map_err(|e| format!("--set {name}={text}: {e}"))?;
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
