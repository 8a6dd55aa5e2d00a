//! The coupled system: FMI 2.0 Co-Simulation FMUs loaded through the `fmi` crate, connected
//! output to input, stepped with a fixed communication step in the Gauss-Seidel order that
//! `webtension_cosim.master` (the FMPy harness) derives from the ModelStructure.
//!
//! Order: an FMU whose outputs depend directly on an input (ModelStructure/Outputs) must come
//! after the FMU that feeds that input; the order is the topological one of these edges, FMUs
//! without a pending edge taken first-in first-out in the system's order, successors in name
//! order (exactly master.py's `_evaluation_order`). A loop of such edges is an algebraic loop
//! and is refused, naming its connections.
//!
//! A communication point: for each FMU in order, one `fmi2GetReal` of every output it passes
//! on or records, then for each FMU it feeds one `fmi2SetReal` of those inputs; then every FMU
//! takes its step (`fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = false)`), in order.
//! Value references are resolved and buffers allocated once, before the first step.

use super::contract::{Alias, Aliases};
use super::md::{ModelDescription, VarType, Variable};
use super::units::Unit;
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::traits::FmiImport;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// A failure of the coupled run: an FMU that cannot be opened, a wiring the master refuses,
/// an FMI call that failed. Each variant carries the names and values at fault; its text is
/// the message a person reads (the CLI prints it, a result table keeps it in `error`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The file cannot be extracted as a zip archive.
    #[error("{instance}: {reason} (not an FMU?)")]
    NotAnFmu {
        /// Instance name.
        instance: String,
        /// Why the extraction failed.
        reason: String,
    },
    /// No `modelDescription.xml` in the archive.
    #[error("{instance}: {} has no modelDescription.xml", path.display())]
    NoModelDescription {
        /// Instance name.
        instance: String,
        /// The FMU file.
        path: PathBuf,
    },
    /// The model description does not parse.
    #[error("{instance}: {}: {reason}", path.display())]
    ModelDescription {
        /// Instance name.
        instance: String,
        /// The FMU file.
        path: PathBuf,
        /// The parser's message.
        reason: String,
    },
    /// An FMI version the master does not run.
    #[error("{instance}: {}: FMI {version}, need 2.0", path.display())]
    FmiVersion {
        /// Instance name.
        instance: String,
        /// The FMU file.
        path: PathBuf,
        /// `fmiVersion` of the model description.
        version: String,
    },
    /// The FMU has no Co-Simulation interface.
    #[error("{instance}: {} is not a Co-Simulation FMU", path.display())]
    NotCoSimulation {
        /// Instance name.
        instance: String,
        /// The FMU file.
        path: PathBuf,
    },
    /// The binary cannot be loaded (or the import folder made).
    #[error("{instance}: cannot import {}: {reason}{}", path.display(), host_hint(reason))]
    Import {
        /// Instance name.
        instance: String,
        /// The FMU file.
        path: PathBuf,
        /// The loader's message.
        reason: String,
    },
    /// A pythonfmu model, and no Python environment for it in this process
    /// ([`super::pyhost::ensure`]).
    #[error("{instance}: {reason}")]
    PythonHost {
        /// Instance name.
        instance: String,
        /// What was tried, and what to give instead.
        reason: String,
    },
    /// `fmi2Instantiate` returned no instance.
    #[error("fmi2Instantiate of {instance} failed: {reason}{}{}", with_colon(message), host_hint(&format!("{reason}{}", with_colon(message))))]
    Instantiate {
        /// Instance name.
        instance: String,
        /// The importer's message.
        reason: String,
        /// The FMU's last logged warning or error.
        message: Option<String>,
    },
    /// An FMI call returned a status other than OK/Warning.
    #[error(
        "{function} of {instance} returned {status} at t = {time:.6} s{}{}",
        with_colon(message),
        if message.is_none() && *pythonfmu { PYTHONFMU_SILENT } else { "" }
    )]
    Call {
        /// The call (`fmi2DoStep`, ...), or what it did.
        function: String,
        /// Instance name.
        instance: String,
        /// `fmi2Discard`, `fmi2Error` or `fmi2Fatal`.
        status: String,
        /// Simulation time of the call, s.
        time: f64,
        /// The FMU's last logged warning or error: the model's own reason.
        message: Option<String>,
        /// A pythonfmu model (its Python exception is not logged to this master).
        pythonfmu: bool,
    },
    /// No such variable.
    #[error("{instance} ({model}) has no variable '{variable}'")]
    NoVariable {
        /// Instance name.
        instance: String,
        /// The model's name.
        model: String,
        /// The name asked for.
        variable: String,
    },
    /// A model's own name that the mapping file gives a contract name.
    #[error("{instance} ({model}): '{variable}' is the contract's '{contract}' through the mapping file: name it {instance}.{contract}")]
    Renamed {
        /// Instance name.
        instance: String,
        /// The model's name.
        model: String,
        /// The model's variable.
        variable: String,
        /// Its contract name.
        contract: String,
    },
    /// Not `<instance>.<variable>`.
    #[error("{name:?} is not of the form '<instance>.<variable>'")]
    BadName {
        /// The name given.
        name: String,
    },
    /// No FMU instance of that name.
    #[error("no FMU instance '{instance}' (instances: {known})")]
    NoInstance {
        /// The instance asked for.
        instance: String,
        /// The system's instances, comma-separated.
        known: String,
    },
    /// A connection's end has the wrong causality.
    #[error("{instance}.{variable} is {found}, not {expected}")]
    Causality {
        /// Instance name.
        instance: String,
        /// Variable.
        variable: String,
        /// Its causality.
        found: String,
        /// What the connection needs ("output" or "input").
        expected: &'static str,
    },
    /// Only Real variables are connected or recorded.
    #[error("{instance}.{variable} is {ty}; only Real variables can be {what}")]
    NotReal {
        /// Instance name.
        instance: String,
        /// Variable.
        variable: String,
        /// Its type.
        ty: &'static str,
        /// "connected" or "recorded".
        what: &'static str,
    },
    /// A problem of one connection.
    #[error("connection {connection}: {source}")]
    InConnection {
        /// The connection, "a.x -> b.y".
        connection: String,
        /// What is wrong with it.
        source: Box<RunError>,
    },
    /// A problem of one recorded name.
    #[error("--record {name}: {source}")]
    InRecord {
        /// The name to record.
        name: String,
        /// What is wrong with it.
        source: Box<RunError>,
    },
    /// A problem of one alias (a model's variable under another name, with a conversion).
    #[error("alias {alias}: {source}")]
    InAlias {
        /// `<instance>.<alias>`.
        alias: String,
        /// What is wrong with it.
        source: Box<RunError>,
    },
    /// An alias whose conversion factor is 0.
    #[error("{alias}: a conversion factor of 0")]
    ZeroFactor {
        /// `<instance>.<alias>`.
        alias: String,
    },
    /// A problem of one name asked for.
    #[error("{name}: {source}")]
    ForName {
        /// `<instance>.<variable>`.
        name: String,
        /// What is wrong with it.
        source: Box<RunError>,
    },
    /// An input fed by two connections.
    #[error("input {instance}.{variable} is connected twice")]
    ConnectedTwice {
        /// Instance name.
        instance: String,
        /// Input.
        variable: String,
    },
    /// A connection from an FMU into its own input that feeds straight through.
    #[error("algebraic loop: {connection} feeds straight through {instance}")]
    SelfLoop {
        /// The connection.
        connection: String,
        /// The FMU.
        instance: String,
    },
    /// A loop of direct-feedthrough connections between FMUs.
    #[error("algebraic loop through FMUs with direct feedthrough: {} (connections {})", instances.join(", "), connections.join(", "))]
    AlgebraicLoop {
        /// The FMUs in the loop, by name.
        instances: Vec<String>,
        /// The connections that close it.
        connections: Vec<String>,
    },
    /// A start value of another type than the variable's.
    #[error("{instance}.{variable} is {ty}, got {value}")]
    ValueType {
        /// Instance name.
        instance: String,
        /// Variable.
        variable: String,
        /// The variable's type.
        ty: &'static str,
        /// The value given.
        value: String,
    },
    /// A String start value with a NUL in it.
    #[error("{instance}.{variable}: a NUL in the string")]
    Nul {
        /// Instance name.
        instance: String,
        /// Variable.
        variable: String,
    },
    /// A communication step that is not a positive number.
    #[error("the communication step must be positive, got {step}")]
    Step {
        /// The step, s.
        step: f64,
    },
    /// A stop time before the system's time.
    #[error("stop time {stop} s is before the current time {now} s")]
    StopBeforeNow {
        /// The stop time, s.
        stop: f64,
        /// The system's time, s.
        now: f64,
    },
}

/// Why a pythonfmu model's failure comes without its reason here.
const PYTHONFMU_SILENT: &str = " (a pythonfmu model logs its Python exception only with logging on for \
     every category, and its messages carry no category, which the `fmi` crate's logger cannot take: \
     `webtension-cosim run --engine fmpy` shows the exception)";

fn with_colon(message: &Option<String>) -> String {
    message.as_deref().map(|m| format!(": {m}")).unwrap_or_default()
}

impl From<RunError> for String {
    fn from(e: RunError) -> String {
        e.to_string()
    }
}

/// What the system's functions return on failure.
pub type Error = RunError;

/// One FMU of the system: its model description and, once instantiated, its instance.
pub struct Component {
    /// Instance name.
    pub name: String,
    /// The FMU file.
    pub path: PathBuf,
    /// Its model description.
    pub md: ModelDescription,
    /// Outputs taken as free of every input (`--assume-no-feedthrough`).
    pub no_feedthrough: bool,
    /// Contract name -> the model's variable and its conversion to SI (a plant mapping file,
    /// [`super::contract`]): wherever such a name is used, the alias is meant.
    pub aliases: Aliases,
    /// Its extraction in the cache ([`super::cache`]).
    dir: PathBuf,
    xml: String,
    // (instance before import: dropped first)
    instance: Option<InstanceCS>,
    import: Option<Fmi2Import>,
    initialized: bool,
    /// A call of the instance returned fmi2Fatal: FMI 2.0 (§2.1.5) allows no further call,
    /// fmi2FreeInstance included, so the instance and its library are left as they are.
    fatal: std::cell::Cell<bool>,
}

impl Component {
    /// Reads the FMU's model description (nothing is loaded yet); the FMU is extracted into
    /// the cache unless a run did so before.
    pub fn open(name: &str, path: &Path) -> Result<Self, Error> {
        let (instance, file) = (name.to_string(), path.to_path_buf());
        let dir = super::cache::extracted(path).map_err(|reason| RunError::NotAnFmu { instance, reason })?;
        let xml = std::fs::read_to_string(dir.join("modelDescription.xml"))
            .map_err(|_| RunError::NoModelDescription { instance: name.into(), path: file.clone() })?;
        let md = ModelDescription::parse(&xml).map_err(|reason| RunError::ModelDescription {
            instance: name.into(),
            path: file.clone(),
            reason,
        })?;
        if md.fmi_version != "2.0" {
            return Err(RunError::FmiVersion { instance: name.into(), path: file, version: md.fmi_version });
        }
        if !md.co_simulation {
            return Err(RunError::NotCoSimulation { instance: name.into(), path: file });
        }
        if super::pyhost::is_pythonfmu(&md, &dir) {
            super::pyhost::ensure().map_err(|reason| RunError::PythonHost { instance: name.into(), reason })?;
        }
        Ok(Component {
            name: name.into(),
            path: path.into(),
            md,
            no_feedthrough: false,
            aliases: Aliases::new(),
            dir,
            xml,
            instance: None,
            import: None,
            initialized: false,
            fatal: std::cell::Cell::new(false),
        })
    }

    /// The variable `var`, or an error naming the FMU.
    pub fn variable(&self, var: &str) -> Result<&Variable, Error> {
        self.md.variable(var).ok_or_else(|| RunError::NoVariable {
            instance: self.name.clone(),
            model: self.md.model_name.clone(),
            variable: var.into(),
        })
    }

    /// The variable behind `name` (an alias of [`Component::aliases`] or the model's own name)
    /// and the alias, if it is one; a model's name that an alias renames is refused (the
    /// contract name is the variable's name, as the Python side sees it).
    pub fn resolve(&self, name: &str) -> Result<(&Variable, Option<&Alias>), Error> {
        resolve_in(&self.name, &self.md, &self.aliases, name)
    }

    /// The unit of the values of `v` as seen through `alias` (the alias's conversion), else
    /// the unit the model description declares for it.
    pub fn unit_of(&self, v: &Variable, alias: Option<&Alias>) -> Option<Unit> {
        match alias {
            Some(a) => Some(a.as_unit()),
            None => self.md.declared_unit(v),
        }
    }

    /// The name under which the model's variable `var` is seen (its contract name if an alias
    /// renames it).
    pub fn seen_as<'a>(&'a self, var: &'a str) -> &'a str {
        self.aliases.iter().find(|(_, a)| a.name == var).map(|(c, _)| c.as_str()).unwrap_or(var)
    }

    fn feeds_through(&self, input: &str) -> bool {
        !self.no_feedthrough && self.md.feeds_through(input)
    }

    fn instantiate(&mut self) -> Result<(), Error> {
        if self.import.is_none() {
            // the cached extraction, seen through a folder of links (no unzip)
            let import =
                |reason: String| RunError::Import { instance: self.name.clone(), path: self.path.clone(), reason };
            let dir = super::cache::import_dir(&self.dir, self.md.once_per_process).map_err(import)?;
            let imp = Fmi2Import::new(dir, &self.xml).map_err(|e| import(e.to_string()))?;
            self.import = Some(imp);
        }
        let imp = self.import.as_ref().expect("imported above");
        let _ = imp.model_description();
        // An FMU that declares the categories of its failures (crates/core/data/system.toml)
        // runs with logging on, restricted to them: a failing call says why, a run that goes
        // well logs nothing. Any other runs with logging off (unrestricted, it could log every
        // step; and a message without a category, as pythonfmu sends, would crash the `fmi`
        // crate's logger, which reads the category as a string).
        let categories = self.md.status_log_categories();
        let logging = !categories.is_empty();
        let mut inst = imp.instantiate_cs(&self.name, false, logging).map_err(|e| RunError::Instantiate {
            instance: self.name.clone(),
            reason: e.to_string(),
            message: super::log::last(&self.name),
        })?;
        if logging {
            let _ = Common::set_debug_logging(&mut inst, true, &categories);
        }
        self.instance = Some(inst);
        self.initialized = false;
        self.fatal.set(false);
        Ok(())
    }

    fn inst(&mut self) -> &mut InstanceCS {
        self.instance.as_mut().expect("instantiated")
    }
}

/// What to do about a model binary that needs symbols its host does not have: a pythonfmu
/// model embeds the Python of the process that loads it, so the process must hold libpython.
pub fn host_hint(error: &str) -> &'static str {
    if error.contains("undefined symbol: _Py") || error.contains("undefined symbol: Py") {
        "; the model needs libpython in the host process (a pythonfmu model): give --preload with \
         the libpython of the interpreter it was built for (e.g. --preload \
         /usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0) and PYTHONHOME/PYTHONPATH of that \
         environment (docs/rust-master.md)"
    } else {
        ""
    }
}

/// [`Component::resolve`] for a component `instance` of model description `md` with `aliases`.
pub fn resolve_in<'a>(
    instance: &str,
    md: &'a ModelDescription,
    aliases: &'a Aliases,
    name: &str,
) -> Result<(&'a Variable, Option<&'a Alias>), Error> {
    let variable = |var: &str| {
        md.variable(var).ok_or_else(|| RunError::NoVariable {
            instance: instance.into(),
            model: md.model_name.clone(),
            variable: var.into(),
        })
    };
    match aliases.get(name) {
        Some(a) => Ok((variable(&a.name)?, Some(a))),
        None => match aliases
            .iter()
            .find(|(c, a)| a.name == name && *c != name && super::contract::contract_term(c).is_some())
        {
            // hidden, as the contract's view of a mapped plant hides it: the mapping gives it a
            // contract name (an alias by another name leaves the model's own name usable)
            Some((c, _)) => Err(RunError::Renamed {
                instance: instance.into(),
                model: md.model_name.clone(),
                variable: name.into(),
                contract: c.clone(),
            }),
            None => Ok((variable(name)?, None)),
        },
    }
}

/// A start value for one variable, typed as the FMU declares it (Real in the FMU's unit).
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// fmi2SetReal.
    Real(f64),
    /// fmi2SetInteger.
    Integer(i32),
    /// fmi2SetBoolean.
    Boolean(bool),
    /// fmi2SetString.
    String(String),
}

/// The conversion of one connection: `stage1` then `stage2`, each `x * factor + offset`
/// (identity stages are None, so that unconverted values are copied untouched).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Conversion {
    /// Applied first: (factor, offset).
    pub to_base: Option<(f64, f64)>,
    /// Then: (factor, offset) of the destination's unit, inverted: (x - offset) / factor.
    pub from_base: Option<(f64, f64)>,
}

impl Conversion {
    /// A linear transformation `factor * x + offset`.
    pub fn linear(factor: f64, offset: f64) -> Self {
        Conversion { to_base: (factor != 1.0 || offset != 0.0).then_some((factor, offset)), from_base: None }
    }
    /// From a value in unit `a` to one in unit `b` (same dimension).
    pub fn units(a: &Unit, b: &Unit) -> Self {
        let id = |u: &Unit| u.factor == 1.0 && u.offset == 0.0;
        if a.factor == b.factor && a.offset == b.offset {
            return Conversion::default();
        }
        Conversion {
            to_base: (!id(a)).then_some((a.factor, a.offset)),
            from_base: (!id(b)).then_some((b.factor, b.offset)),
        }
    }
    /// Whether it changes nothing.
    pub fn is_identity(&self) -> bool {
        self.to_base.is_none() && self.from_base.is_none()
    }
    #[inline]
    fn apply(&self, mut x: f64) -> f64 {
        if let Some((f, o)) = self.to_base {
            x = x * f + o;
        }
        if let Some((f, o)) = self.from_base {
            x = (x - o) / f;
        }
        x
    }
}

/// A connection between two Real variables, by component index.
#[derive(Clone, Debug)]
pub struct Link {
    /// Source component and output.
    pub src: (usize, String),
    /// Destination component and input.
    pub dst: (usize, String),
    /// Its conversion.
    pub conversion: Conversion,
    /// How it is named in messages ("plant.tension -> controller.tension_meas").
    pub label: String,
}

/// One (source, destination) pair of the step loop: the source's outputs in `src_range` of
/// its output buffer go to the destination's inputs `vr`.
struct Edge {
    dst: usize,
    vr: Vec<u32>,
    offset: usize,
    conversions: Option<Vec<Conversion>>,
    buf: Vec<f64>,
}

struct Plan {
    out_vr: Vec<u32>,
    out_buf: Vec<f64>,
    edges: Vec<Edge>,
}

/// The recorded values of a run: `time` and one column per recorded name, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// "time", then the recorded names.
    pub names: Vec<String>,
    /// (1 + names.len() - 1) values per row.
    pub data: Vec<f64>,
}

impl Trajectory {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.data.len() / self.names.len()
    }
    /// Column `j` (0: time).
    pub fn column(&self, j: usize) -> Vec<f64> {
        self.data.chunks_exact(self.names.len()).map(|r| r[j]).collect()
    }
}

/// A recorded name: its component, the model's variable, the conversion of an alias.
pub type Recorded = (usize, String, Option<(f64, f64)>);

/// The coupled system.
pub struct System {
    /// The components, in the system's order.
    pub components: Vec<Component>,
    /// The connections.
    pub links: Vec<Link>,
    /// Component indices in the order of the step loop.
    pub order: Vec<usize>,
    plans: Vec<Plan>,
    record: Vec<(usize, usize)>,
    /// Per recorded name: the conversion of an alias (factor, offset), applied as master.py does.
    record_conv: Vec<Option<(f64, f64)>>,
    record_names: Vec<String>,
    time: f64,
    /// The grid of communication points: t0 + k h, k counted from t0 (master.py's clock), so
    /// that a run in pieces meets the same floating-point times as a run in one piece.
    clock: (f64, u64, Option<f64>),
    /// Seconds spent inside the FMI calls of the step loop, when profiling.
    pub fmu_seconds: f64,
}

fn split(name: &str) -> Result<(&str, &str), Error> {
    match name.split_once('.') {
        Some((a, b)) if !a.is_empty() && !b.is_empty() => Ok((a, b)),
        _ => Err(RunError::BadName { name: name.into() }),
    }
}

impl System {
    /// A system of `components` and `links` (checked: variables exist, are Real, outputs to
    /// inputs, each input fed once; the order derived, an algebraic loop refused).
    pub fn new(components: Vec<Component>, links: Vec<Link>) -> Result<Self, Error> {
        let mut sinks = BTreeSet::new();
        for l in &links {
            for ((c, var), causality) in [(&l.src, "output"), (&l.dst, "input")] {
                let comp = &components[*c];
                let within = |e: RunError| RunError::InConnection { connection: l.label.clone(), source: Box::new(e) };
                let v = comp.variable(var).map_err(within)?;
                if v.causality != causality {
                    return Err(within(RunError::Causality {
                        instance: comp.name.clone(),
                        variable: var.clone(),
                        found: v.causality.clone(),
                        expected: causality,
                    }));
                }
                if v.ty != VarType::Real {
                    return Err(within(RunError::NotReal {
                        instance: comp.name.clone(),
                        variable: var.clone(),
                        ty: v.ty.name(),
                        what: "connected",
                    }));
                }
            }
            if !sinks.insert(l.dst.clone()) {
                return Err(RunError::ConnectedTwice {
                    instance: components[l.dst.0].name.clone(),
                    variable: l.dst.1.clone(),
                });
            }
        }
        let order = evaluation_order(&components, &links)?;
        Ok(System {
            components,
            links,
            order,
            plans: Vec::new(),
            record: Vec::new(),
            record_conv: Vec::new(),
            record_names: Vec::new(),
            time: 0.0,
            clock: (0.0, 0, None),
            fmu_seconds: 0.0,
        })
    }

    /// The index of component `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.components.iter().position(|c| c.name == name)
    }

    /// Checks `instance.variable` names for recording (any Real variable): the component, the
    /// model's variable and the conversion of an alias, if any.
    pub fn check_record(&self, names: &[String]) -> Result<Vec<Recorded>, Error> {
        let mut out = Vec::new();
        for r in names {
            let within = |e: RunError| RunError::InRecord { name: r.clone(), source: Box::new(e) };
            let (inst, var) = split(r).map_err(within)?;
            let c = self
                .index(inst)
                .ok_or_else(|| within(RunError::NoInstance { instance: inst.into(), known: self.instance_names() }))?;
            let (v, alias) = self.components[c].resolve(var).map_err(within)?;
            if v.ty != VarType::Real {
                return Err(within(RunError::NotReal {
                    instance: inst.into(),
                    variable: var.into(),
                    ty: v.ty.name(),
                    what: "recorded",
                }));
            }
            let conv = alias.filter(|a| a.converts()).map(|a| (a.factor, a.offset));
            out.push((c, v.name.clone(), conv));
        }
        Ok(out)
    }

    /// "plant, controller".
    pub fn instance_names(&self) -> String {
        self.components.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
    }

    /// Builds the step loop's plan: value references, buffers, what each get/set carries.
    pub fn prepare(&mut self, record: &[String]) -> Result<(), Error> {
        let rec = self.check_record(record)?;
        let n = self.components.len();
        let mut outs: Vec<Vec<String>> = vec![Vec::new(); n];
        // one edge per (source, destination) pair, in the order of the first connection of each
        let mut pairs: Vec<((usize, usize), Vec<usize>)> = Vec::new();
        for (i, l) in self.links.iter().enumerate() {
            let key = (l.src.0, l.dst.0);
            match pairs.iter_mut().find(|(k, _)| *k == key) {
                Some((_, v)) => v.push(i),
                None => pairs.push((key, vec![i])),
            }
        }
        let mut plans: Vec<Plan> =
            (0..n).map(|_| Plan { out_vr: Vec::new(), out_buf: Vec::new(), edges: Vec::new() }).collect();
        for ((s, d), links) in &pairs {
            let offset = outs[*s].len();
            let mut vr = Vec::new();
            let mut convs = Vec::new();
            for &i in links {
                let l = &self.links[i];
                outs[*s].push(l.src.1.clone());
                vr.push(self.components[*d].variable(&l.dst.1)?.vr);
                convs.push(l.conversion);
            }
            let any = convs.iter().any(|c| !c.is_identity());
            plans[*s].edges.push(Edge {
                dst: *d,
                buf: vec![0.0; vr.len()],
                vr,
                offset,
                conversions: any.then_some(convs),
            });
        }
        let mut cols = Vec::new();
        for (c, var, _) in &rec {
            let pos = match outs[*c].iter().position(|o| o == var) {
                Some(p) => p,
                None => {
                    outs[*c].push(var.clone());
                    outs[*c].len() - 1
                }
            };
            cols.push((*c, pos));
        }
        for (c, plan) in plans.iter_mut().enumerate() {
            for o in &outs[c] {
                plan.out_vr.push(self.components[c].variable(o)?.vr);
            }
            plan.out_buf = vec![0.0; outs[c].len()];
        }
        self.plans = plans;
        self.record = cols;
        self.record_conv = rec.iter().map(|r| r.2).collect();
        self.record_names = record.to_vec();
        Ok(())
    }

    /// Instantiates (first run) or resets (`fmi2Reset`, later runs) every FMU, applies the
    /// start values, and initialises the system at `start_time`: in initialization mode the
    /// connected values are passed on once in the step loop's order.
    pub fn initialize(&mut self, start: &[Vec<(String, Value)>], start_time: f64) -> Result<(), Error> {
        if self.plans.is_empty() {
            self.prepare(&[])?;
        }
        for &c in &self.order.clone() {
            let comp = &mut self.components[c];
            super::log::clear(&comp.name);
            if comp.fatal.get() {
                // not called again (see terminate): a new import, a new instance
                std::mem::forget(comp.instance.take());
                std::mem::forget(comp.import.take());
            }
            if comp.instance.is_none() {
                comp.instantiate()?;
            } else {
                comp.initialized = false;
                let r = Common::reset(comp.inst());
                check(r.map(|_| ()), "fmi2Reset", comp, start_time)?;
            }
        }
        for &c in &self.order.clone() {
            let comp = &mut self.components[c];
            let r = comp.inst().setup_experiment(None, start_time, None);
            check(r.map(|_| ()), "fmi2SetupExperiment", comp, start_time)?;
            set_values(comp, start.get(c).map(|v| v.as_slice()).unwrap_or(&[]))?;
        }
        for &c in &self.order.clone() {
            let comp = &mut self.components[c];
            let r = comp.inst().enter_initialization_mode();
            check(r.map(|_| ()), "fmi2EnterInitializationMode", comp, start_time)?;
        }
        self.exchange(start_time, false)?;
        for &c in &self.order.clone() {
            let comp = &mut self.components[c];
            let r = comp.inst().exit_initialization_mode();
            check(r.map(|_| ()), "fmi2ExitInitializationMode", comp, start_time)?;
            comp.initialized = true;
        }
        self.time = start_time;
        self.clock = (start_time, 0, None);
        Ok(())
    }

    /// One exchange: for each FMU in order, get its outputs, set the inputs they feed.
    #[inline]
    fn exchange(&mut self, t: f64, profile: bool) -> Result<(), Error> {
        let clock = std::time::Instant::now;
        for &c in &self.order {
            let plan = &mut self.plans[c];
            if !plan.out_vr.is_empty() {
                let c0 = profile.then(clock);
                let r = self.components[c].inst().get_real(&plan.out_vr, &mut plan.out_buf);
                if let Some(c0) = c0 {
                    self.fmu_seconds += c0.elapsed().as_secs_f64();
                }
                if r.is_err() {
                    check(r.map(|_| ()), "fmi2GetReal", &self.components[c], t)?;
                }
            }
            for e in &mut plan.edges {
                let src = &plan.out_buf[e.offset..e.offset + e.vr.len()];
                let values: &[f64] = match &e.conversions {
                    None => src,
                    Some(convs) => {
                        for ((b, x), cv) in e.buf.iter_mut().zip(src).zip(convs) {
                            *b = cv.apply(*x);
                        }
                        &e.buf
                    }
                };
                let c0 = profile.then(clock);
                let dst = &mut self.components[e.dst];
                let r = dst.inst().set_real(&e.vr, values);
                if let Some(c0) = c0 {
                    self.fmu_seconds += c0.elapsed().as_secs_f64();
                }
                if r.is_err() {
                    check(r.map(|_| ()), "fmi2SetReal", &self.components[e.dst], t)?;
                }
            }
        }
        Ok(())
    }

    /// Simulates from the current time to `stop_time` with step `step_size`, recording the
    /// names given to [`System::prepare`] at every communication point (both ends included).
    /// Points are `t0 + k h`; when `stop_time` is not a whole number of steps away the last
    /// step is shorter and ends at `stop_time` (as master.py does).
    pub fn run(&mut self, stop_time: f64, step_size: f64, profile: bool) -> Result<Trajectory, Error> {
        if step_size.is_nan() || step_size <= 0.0 || !step_size.is_finite() {
            return Err(RunError::Step { step: step_size });
        }
        let n_float = (stop_time - self.time) / step_size;
        if n_float < -1e-6 || !n_float.is_finite() {
            return Err(RunError::StopBeforeNow { stop: stop_time, now: self.time });
        }
        if self.clock.2 != Some(step_size) {
            self.clock = (self.time, 0, Some(step_size));
        }
        let (t0, k0) = (self.clock.0, self.clock.1 as f64);
        let mut n = n_float.round() as usize;
        let mut last: Option<f64> = None;
        if (n as f64 - n_float).abs() > 1e-6 {
            n = n_float.floor() as usize;
            last = Some(stop_time);
            n += 1;
        }
        let width = 1 + self.record.len();
        let mut data = vec![0.0; (n + 1) * width];
        let order = self.order.clone();
        for k in 0..=n {
            let t = if last.is_some() && k == n { stop_time } else { t0 + (k0 + k as f64) * step_size };
            self.exchange(t, profile)?;
            let row = &mut data[k * width..(k + 1) * width];
            row[0] = t;
            for (j, (&(c, i), conv)) in self.record.iter().zip(&self.record_conv).enumerate() {
                let x = self.plans[c].out_buf[i];
                row[1 + j] = match conv {
                    None => x,
                    Some((f, o)) => x * f + o,
                };
            }
            if k == n {
                break;
            }
            let h = match last {
                Some(stop) if k + 1 == n => stop - (t0 + (k0 + k as f64) * step_size),
                _ => step_size,
            };
            for &c in &order {
                let comp = &mut self.components[c];
                let c0 = profile.then(std::time::Instant::now);
                let r = comp.inst().do_step(t, h, false);
                if let Some(c0) = c0 {
                    self.fmu_seconds += c0.elapsed().as_secs_f64();
                }
                if r.is_err() {
                    check(r.map(|_| ()), "fmi2DoStep", comp, t)?;
                }
            }
        }
        if last.is_some() {
            self.time = stop_time;
            self.clock = (stop_time, 0, None);
        } else {
            self.clock.1 += n as u64;
            self.time = t0 + self.clock.1 as f64 * step_size;
        }
        let mut names = vec!["time".to_string()];
        names.extend(self.record_names.iter().cloned());
        Ok(Trajectory { names, data })
    }

    /// fmi2Terminate (initialised instances) and free every instance, in reverse order.
    /// An instance that returned fmi2Fatal is not called again (FMI 2.0 §2.1.5): it and its
    /// library are left in memory, and the next run imports the FMU afresh.
    pub fn terminate(&mut self) {
        for &c in self.order.iter().rev() {
            let comp = &mut self.components[c];
            if comp.fatal.get() {
                std::mem::forget(comp.instance.take());
                std::mem::forget(comp.import.take());
            }
            if let Some(inst) = comp.instance.as_mut() {
                if comp.initialized {
                    let _ = Common::terminate(inst);
                }
            }
            comp.instance = None;
            comp.initialized = false;
        }
    }
}

impl Drop for System {
    fn drop(&mut self) {
        self.terminate();
    }
}

fn check(r: Result<(), fmi::fmi2::Fmi2Error>, what: &str, comp: &Component, t: f64) -> Result<(), Error> {
    r.map_err(|e| {
        let status = match e {
            fmi::fmi2::Fmi2Error::Discard => "fmi2Discard".to_string(),
            fmi::fmi2::Fmi2Error::Error => "fmi2Error".to_string(),
            fmi::fmi2::Fmi2Error::Fatal => {
                comp.fatal.set(true);
                "fmi2Fatal".to_string()
            }
            other => other.to_string(),
        };
        RunError::Call {
            function: what.into(),
            instance: comp.name.clone(),
            status,
            time: t,
            message: super::log::last(&comp.name),
            pythonfmu: super::pyhost::is_pythonfmu(&comp.md, &comp.dir),
        }
    })
}

fn set_values(comp: &mut Component, values: &[(String, Value)]) -> Result<(), Error> {
    for (name, value) in values {
        let v = comp.variable(name)?.clone();
        let vr = [v.vr];
        let r = match (value, v.ty) {
            (Value::Real(x), VarType::Real) => comp.inst().set_real(&vr, &[*x]),
            (Value::Integer(i), VarType::Integer | VarType::Enumeration) => comp.inst().set_integer(&vr, &[*i]),
            (Value::Boolean(b), VarType::Boolean) => comp.inst().set_boolean(&vr, &[*b as i32]),
            (Value::String(s), VarType::String) => {
                let cs = std::ffi::CString::new(s.as_str())
                    .map_err(|_| RunError::Nul { instance: comp.name.clone(), variable: name.clone() })?;
                comp.inst().set_string(&vr, &[cs]).map(|_| fmi::fmi2::Fmi2Res::OK)
            }
            (val, ty) => {
                return Err(RunError::ValueType {
                    instance: comp.name.clone(),
                    variable: name.clone(),
                    ty: ty.name(),
                    value: format!("{val:?}"),
                })
            }
        };
        check(r.map(|_| ()), &format!("setting the start value of {name}"), comp, 0.0)?;
    }
    Ok(())
}

/// master.py's `_evaluation_order`: the topological order of the FMUs along connections into
/// inputs that some output of the destination depends on directly.
pub fn evaluation_order(components: &[Component], links: &[Link]) -> Result<Vec<usize>, Error> {
    let n = components.len();
    let mut edges: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    let mut indeg = vec![0usize; n];
    for l in links {
        let (si, di) = (l.src.0, l.dst.0);
        if components[di].feeds_through(&l.dst.1) && !edges[si].contains(&di) {
            if si == di {
                return Err(RunError::SelfLoop { connection: l.label.clone(), instance: components[di].name.clone() });
            }
            edges[si].insert(di);
            indeg[di] += 1;
        }
    }
    let mut order = Vec::new();
    let mut ready: std::collections::VecDeque<usize> = (0..n).filter(|&i| indeg[i] == 0).collect();
    while let Some(i) = ready.pop_front() {
        order.push(i);
        let mut next: Vec<usize> = edges[i].iter().copied().collect();
        next.sort_by(|a, b| components[*a].name.cmp(&components[*b].name));
        for m in next {
            indeg[m] -= 1;
            if indeg[m] == 0 {
                ready.push_back(m);
            }
        }
    }
    if order.len() != n {
        let mut instances: Vec<String> =
            (0..n).filter(|i| !order.contains(i)).map(|i| components[i].name.clone()).collect();
        instances.sort();
        let connections: Vec<String> = links
            .iter()
            .filter(|l| {
                !order.contains(&l.src.0) && !order.contains(&l.dst.0) && components[l.dst.0].feeds_through(&l.dst.1)
            })
            .map(|l| l.label.clone())
            .collect();
        return Err(RunError::AlgebraicLoop { instances, connections });
    }
    Ok(order)
}

#[cfg(test)]
mod size {
    #[test]
    fn the_step_loops_error_stays_small() {
        // lib.rs allows clippy's result_large_err on this promise
        assert!(std::mem::size_of::<super::RunError>() <= 128, "{}", std::mem::size_of::<super::RunError>());
    }
}
