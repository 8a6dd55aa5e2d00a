//! The subset of SSP 1.0 the master reads: one `.ssd` of an `.ssp` archive (the default
//! `SystemStructure.ssd` or a variant `<name>.ssd`), its components (FMUs), their connectors,
//! the parameter bindings (`.ssv` files or inline parameter sets), the connections (with an
//! optional `ssc:LinearTransformation`), the `ssd:Units`, and the default experiment.

use super::units::Unit;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

const SSD: &str = "http://ssp-standard.org/SSP1/SystemStructureDescription";
const SSC: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
const SSV: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";

/// A value of a parameter set, as written.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// `ssv:Real`, with its `unit` attribute if any.
    Real(f64, Option<String>),
    /// `ssv:Integer` (or `ssv:Enumeration`).
    Integer(i64),
    /// `ssv:Boolean`.
    Boolean(bool),
    /// `ssv:String`.
    String(String),
}

/// One connector of a component.
#[derive(Clone, Debug)]
pub struct Connector {
    /// The FMU variable's name.
    pub name: String,
    /// `kind` (input, output, parameter, ...).
    pub kind: String,
    /// The unit of its `ssc:Real`, if given.
    pub unit: Option<String>,
}

/// One `ssd:Component`.
#[derive(Clone, Debug)]
pub struct Component {
    /// Instance name.
    pub name: String,
    /// The FMU file (extracted from the archive, or given with `--fmu`).
    pub fmu: PathBuf,
    /// Its connectors.
    pub connectors: Vec<Connector>,
    /// The bound parameter values, in the order of the bindings and their files.
    pub parameters: Vec<(String, ParamValue)>,
}

/// A conversion on a connection.
#[derive(Clone, Debug, PartialEq)]
pub enum Transformation {
    /// `ssc:LinearTransformation`: end = factor * start + offset.
    Linear {
        /// factor
        factor: f64,
        /// offset
        offset: f64,
    },
}

/// One `ssd:Connection`.
#[derive(Clone, Debug)]
pub struct Connection {
    /// `startElement`.
    pub start_element: String,
    /// `startConnector`.
    pub start_connector: String,
    /// `endElement`.
    pub end_element: String,
    /// `endConnector`.
    pub end_connector: String,
    /// An explicit transformation, if any.
    pub transformation: Option<Transformation>,
}

impl Connection {
    /// "a.x -> b.y".
    pub fn label(&self) -> String {
        format!("{}.{} -> {}.{}", self.start_element, self.start_connector, self.end_element, self.end_connector)
    }
}

/// A system read from an SSP.
#[derive(Clone, Debug, Default)]
pub struct SystemStructure {
    /// The `name` of the SystemStructureDescription.
    pub name: String,
    /// Components in document order.
    pub components: Vec<Component>,
    /// Connections in document order.
    pub connections: Vec<Connection>,
    /// `ssd:Units` by name.
    pub units: BTreeMap<String, Unit>,
    /// DefaultExperiment startTime (default 0).
    pub start_time: f64,
    /// DefaultExperiment stopTime.
    pub stop_time: Option<f64>,
    /// The fixed step of the annotations (OSP `FixedStepAlgorithm/@baseStepSize` or
    /// OpenModelica `FixedStepMaster/@stepSize`), if any.
    pub step_size: Option<f64>,
}

/// An SSP archive opened: its extraction in the cache ([`super::cache`]).
pub struct Archive {
    dir: PathBuf,
    /// The .ssd files in the archive's root.
    pub variants: Vec<String>,
}

impl Archive {
    /// Opens `path`, extracted into the cache unless a run did so before.
    pub fn open(path: &Path) -> Result<Self, String> {
        let dir = super::cache::extracted(path).map_err(|e| format!("{e} (not an SSP?)"))?;
        let mut variants = Vec::new();
        for entry in std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))? {
            let name = entry.map_err(|e| e.to_string())?.file_name().to_string_lossy().into_owned();
            if name.ends_with(".ssd") {
                variants.push(name);
            }
        }
        variants.sort();
        Ok(Archive { dir, variants })
    }

    /// The .ssd of `variant`: None: SystemStructure.ssd; "Case4": Case4.ssd, or the .ssd whose
    /// system description is named "Case4" or ends in "_Case4".
    pub fn read(&self, variant: Option<&str>) -> Result<SystemStructure, String> {
        let file = match variant {
            None => "SystemStructure.ssd".to_string(),
            Some(v) => self.find_variant(v)?,
        };
        let text = self.text(&file)?;
        parse_ssd(&text, &self.dir).map_err(|e| format!("{file}: {e}"))
    }

    fn find_variant(&self, v: &str) -> Result<String, String> {
        let file = if v.ends_with(".ssd") { v.to_string() } else { format!("{v}.ssd") };
        if self.variants.contains(&file) {
            return Ok(file);
        }
        for f in &self.variants {
            let text = self.text(f)?;
            if let Ok(doc) = roxmltree::Document::parse(&text) {
                let name = doc.root_element().attribute("name").unwrap_or_default();
                if name == v || name.ends_with(&format!("_{v}")) {
                    return Ok(f.clone());
                }
            }
        }
        let names: Vec<&str> = self.variants.iter().map(|f| f.trim_end_matches(".ssd")).collect();
        Err(format!("no variant '{v}' in the SSP (its .ssd files: {})", names.join(", ")))
    }

    fn text(&self, file: &str) -> Result<String, String> {
        let mut s = String::new();
        std::fs::File::open(self.dir.join(file))
            .and_then(|mut f| f.read_to_string(&mut s))
            .map_err(|e| format!("{file}: {e}"))?;
        Ok(s)
    }
}

fn num(n: roxmltree::Node, name: &str) -> Result<Option<f64>, String> {
    match n.attribute(name) {
        None => Ok(None),
        Some(s) => {
            s.trim().parse().map(Some).map_err(|_| format!("{}: {name}={s:?} is not a number", n.tag_name().name()))
        }
    }
}

fn kids<'a, 'i>(
    n: roxmltree::Node<'a, 'i>,
    ns: &'a str,
    tag: &'a str,
) -> impl Iterator<Item = roxmltree::Node<'a, 'i>> {
    n.children().filter(move |c| c.is_element() && c.tag_name().name() == tag && c.tag_name().namespace() == Some(ns))
}

fn kid<'a, 'i>(n: roxmltree::Node<'a, 'i>, ns: &'a str, tag: &'a str) -> Option<roxmltree::Node<'a, 'i>> {
    kids(n, ns, tag).next()
}

fn parse_unit(u: roxmltree::Node) -> Result<Unit, String> {
    let name = u.attribute("name").ok_or("an ssc:Unit without a name")?.to_string();
    super::units::unit_from_xml(name, kid(u, SSC, "BaseUnit"))
}

/// The parameters of an `ssv:ParameterSet` element, in order.
pub fn parameter_set(set: roxmltree::Node) -> Result<Vec<(String, ParamValue)>, String> {
    let mut out = Vec::new();
    let Some(params) = kid(set, SSV, "Parameters") else { return Ok(out) };
    for p in kids(params, SSV, "Parameter") {
        let name = p.attribute("name").ok_or("an ssv:Parameter without a name")?.to_string();
        let el = p.children().find(|c| c.is_element()).ok_or_else(|| format!("parameter {name}: no value"))?;
        let text = el.attribute("value").ok_or_else(|| format!("parameter {name}: no value attribute"))?;
        let bad = || format!("parameter {name}: {text:?} is not a valid {}", el.tag_name().name());
        let v = match el.tag_name().name() {
            "Real" => {
                ParamValue::Real(text.trim().parse().map_err(|_| bad())?, el.attribute("unit").map(str::to_string))
            }
            "Integer" | "Enumeration" => ParamValue::Integer(text.trim().parse().map_err(|_| bad())?),
            "Boolean" => ParamValue::Boolean(match text.trim() {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => return Err(bad()),
            }),
            "String" => ParamValue::String(text.to_string()),
            t => return Err(format!("parameter {name}: unsupported type ssv:{t}")),
        };
        out.push((name, v));
    }
    Ok(out)
}

/// Reads an `.ssv` file.
pub fn read_ssv(path: &Path) -> Result<Vec<(String, ParamValue)>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let root = doc.root_element();
    if root.tag_name().name() != "ParameterSet" {
        return Err(format!("{}: not an ssv:ParameterSet", path.display()));
    }
    parameter_set(root).map_err(|e| format!("{}: {e}", path.display()))
}

/// Parses an .ssd; `base` is the folder its relative `source`s resolve against.
pub fn parse_ssd(text: &str, base: &Path) -> Result<SystemStructure, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| e.to_string())?;
    let root = doc.root_element();
    if root.tag_name().name() != "SystemStructureDescription" || root.tag_name().namespace() != Some(SSD) {
        return Err("not an SSP 1.0 SystemStructureDescription".into());
    }
    let system = kid(root, SSD, "System").ok_or("no ssd:System")?;
    let mut out =
        SystemStructure { name: root.attribute("name").unwrap_or_default().to_string(), ..Default::default() };
    if let Some(units) = kid(root, SSD, "Units") {
        for u in kids(units, SSC, "Unit") {
            let u = parse_unit(u)?;
            out.units.insert(u.name.clone(), u);
        }
    }
    if let Some(elements) = kid(system, SSD, "Elements") {
        for el in elements.children().filter(|c| c.is_element()) {
            let tag = el.tag_name().name();
            let name = el.attribute("name").unwrap_or_default().to_string();
            if tag != "Component" {
                return Err(format!("element {name:?}: ssd:{tag} is not supported (only FMU components)"));
            }
            let ty = el.attribute("type").unwrap_or("application/x-fmu-sharedlibrary");
            if ty != "application/x-fmu-sharedlibrary" {
                return Err(format!("component {name}: type {ty} is not supported (only FMUs)"));
            }
            let source = el.attribute("source").ok_or_else(|| format!("component {name}: no source"))?;
            let mut comp = Component {
                name: name.clone(),
                fmu: base.join(source),
                connectors: Vec::new(),
                parameters: Vec::new(),
            };
            if let Some(cs) = kid(el, SSD, "Connectors") {
                for c in kids(cs, SSD, "Connector") {
                    let unit = c
                        .children()
                        .find(|t| t.is_element() && t.tag_name().name() == "Real")
                        .and_then(|r| r.attribute("unit"));
                    comp.connectors.push(Connector {
                        name: c
                            .attribute("name")
                            .ok_or_else(|| format!("component {name}: a connector without a name"))?
                            .to_string(),
                        kind: c.attribute("kind").unwrap_or_default().to_string(),
                        unit: unit.map(str::to_string),
                    });
                }
            }
            if let Some(bs) = kid(el, SSD, "ParameterBindings") {
                for b in kids(bs, SSD, "ParameterBinding") {
                    if kid(b, SSD, "ParameterMapping").is_some() {
                        return Err(format!("component {name}: ssd:ParameterMapping is not supported"));
                    }
                    let set = if let Some(src) = b.attribute("source") {
                        if let Some(t) = b.attribute("type") {
                            if t != "application/x-ssp-parameter-set" {
                                return Err(format!("component {name}: parameter binding type {t} is not supported"));
                            }
                        }
                        read_ssv(&base.join(src))?
                    } else if let Some(set) = kid(b, SSD, "ParameterValues").and_then(|v| kid(v, SSV, "ParameterSet")) {
                        parameter_set(set).map_err(|e| format!("component {name}: {e}"))?
                    } else {
                        return Err(format!("component {name}: a parameter binding without a source or values"));
                    };
                    let prefix = b.attribute("prefix").unwrap_or("");
                    for (pname, v) in set {
                        if let Some(rest) = pname.strip_prefix(prefix) {
                            comp.parameters.push((rest.to_string(), v));
                        }
                    }
                }
            }
            out.components.push(comp);
        }
    }
    if let Some(cs) = kid(system, SSD, "Connections") {
        for c in kids(cs, SSD, "Connection") {
            let get = |a: &str| c.attribute(a).map(str::to_string).ok_or_else(|| format!("a connection without {a}"));
            let mut conn = Connection {
                start_element: get("startElement")?,
                start_connector: get("startConnector")?,
                end_element: get("endElement")?,
                end_connector: get("endConnector")?,
                transformation: None,
            };
            for t in c.children().filter(|t| t.is_element()) {
                match (t.tag_name().namespace(), t.tag_name().name()) {
                    (Some(SSC), "LinearTransformation") => {
                        conn.transformation = Some(Transformation::Linear {
                            factor: num(t, "factor")?.unwrap_or(1.0),
                            offset: num(t, "offset")?.unwrap_or(0.0),
                        })
                    }
                    (_, "Annotations") => {}
                    (_, other) => return Err(format!("connection {}: ssc:{other} is not supported", conn.label())),
                }
            }
            out.connections.push(conn);
        }
    }
    if let Some(exp) = kid(root, SSD, "DefaultExperiment") {
        out.start_time = num(exp, "startTime")?.unwrap_or(0.0);
        out.stop_time = num(exp, "stopTime")?;
    }
    for n in root.descendants().filter(|n| n.is_element()) {
        let step = match n.tag_name().name() {
            "FixedStepAlgorithm" => num(n, "baseStepSize")?,
            "FixedStepMaster" => num(n, "stepSize")?,
            _ => None,
        };
        if step.is_some() && out.step_size.is_none() {
            out.step_size = step;
        }
    }
    Ok(out)
}
