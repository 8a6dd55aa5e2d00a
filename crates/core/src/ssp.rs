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

/// A problem of an SSP archive, an `.ssd` or an `.ssv`, naming the file, element, component,
/// parameter or connection at fault.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SspError {
    /// The file cannot be extracted as a zip archive.
    #[error("{reason} (not an SSP?)")]
    NotAnArchive {
        /// The archive.
        path: PathBuf,
        /// The extraction's message.
        reason: String,
    },
    /// A file that cannot be read or is not XML.
    #[error("{}: {reason}", file.display())]
    File {
        /// The file.
        file: PathBuf,
        /// The reader's or the XML parser's message.
        reason: String,
    },
    /// A problem inside one file.
    #[error("{}: {source}", file.display())]
    In {
        /// The file.
        file: PathBuf,
        /// The problem.
        source: Box<SspError>,
    },
    /// A variant the archive does not have.
    #[error("no variant '{variant}' in the SSP (its .ssd files: {})", files.join(", "))]
    NoVariant {
        /// The variant asked for.
        variant: String,
        /// The archive's .ssd files, without the extension.
        files: Vec<String>,
    },
    /// An .ssd that does not parse as XML.
    #[error("{0}")]
    Xml(String),
    /// The root is not an SSP 1.0 `ssd:SystemStructureDescription`.
    #[error("not an SSP 1.0 SystemStructureDescription")]
    NotAnSsd,
    /// An .ssv whose root is not `ssv:ParameterSet`.
    #[error("not an ssv:ParameterSet")]
    NotAParameterSet,
    /// An element the reader needs is not there.
    #[error("{0}")]
    Missing(&'static str),
    /// A numeric attribute that is not a number.
    #[error("{element}: {attribute}={text:?} is not a number")]
    NotANumber {
        /// The element.
        element: String,
        /// The attribute.
        attribute: String,
        /// Its text.
        text: String,
    },
    /// An `ssc:Unit` that is not a unit.
    #[error("{0}")]
    Unit(String),
    /// A parameter without a value or with a value of the wrong form.
    #[error("parameter {parameter}: {reason}")]
    Parameter {
        /// The parameter.
        parameter: String,
        /// What is wrong.
        reason: String,
    },
    /// An element that is not an FMU component.
    #[error("element {element:?}: ssd:{tag} is not supported (only FMU components)")]
    Element {
        /// Its name.
        element: String,
        /// Its tag.
        tag: String,
    },
    /// A component the reader does not take (its type, source, connectors, bindings).
    #[error("component {component}: {reason}")]
    Component {
        /// The component.
        component: String,
        /// What is wrong.
        reason: String,
    },
    /// A problem of a component's parameter set.
    #[error("component {component}: {source}")]
    InComponent {
        /// The component.
        component: String,
        /// The problem.
        source: Box<SspError>,
    },
    /// A connection without one of its four attributes.
    #[error("a connection without {0}")]
    ConnectionWithout(&'static str),
    /// A connection transformation other than linear.
    #[error("connection {connection}: ssc:{tag} is not supported")]
    Transformation {
        /// The connection.
        connection: String,
        /// The transformation's tag.
        tag: String,
    },
}

impl From<SspError> for String {
    fn from(e: SspError) -> String {
        e.to_string()
    }
}

impl Archive {
    /// Opens `path`, extracted into the cache unless a run did so before.
    pub fn open(path: &Path) -> Result<Self, SspError> {
        let dir =
            super::cache::extracted(path).map_err(|reason| SspError::NotAnArchive { path: path.into(), reason })?;
        let mut variants = Vec::new();
        let unreadable = |e: std::io::Error| SspError::File { file: dir.clone(), reason: e.to_string() };
        for entry in std::fs::read_dir(&dir).map_err(unreadable)? {
            let name = entry.map_err(unreadable)?.file_name().to_string_lossy().into_owned();
            if name.ends_with(".ssd") {
                variants.push(name);
            }
        }
        variants.sort();
        Ok(Archive { dir, variants })
    }

    /// The .ssd of `variant`: None: SystemStructure.ssd; "Case4": Case4.ssd, or the .ssd whose
    /// system description is named "Case4" or ends in "_Case4".
    pub fn read(&self, variant: Option<&str>) -> Result<SystemStructure, SspError> {
        let file = match variant {
            None => "SystemStructure.ssd".to_string(),
            Some(v) => self.find_variant(v)?,
        };
        let text = self.text(&file)?;
        parse_ssd(&text, &self.dir).map_err(|e| SspError::In { file: file.into(), source: Box::new(e) })
    }

    fn find_variant(&self, v: &str) -> Result<String, SspError> {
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
        let files = self.variants.iter().map(|f| f.trim_end_matches(".ssd").to_string()).collect();
        Err(SspError::NoVariant { variant: v.into(), files })
    }

    fn text(&self, file: &str) -> Result<String, SspError> {
        let mut s = String::new();
        std::fs::File::open(self.dir.join(file))
            .and_then(|mut f| f.read_to_string(&mut s))
            .map_err(|e| SspError::File { file: file.into(), reason: e.to_string() })?;
        Ok(s)
    }
}

fn num(n: roxmltree::Node, name: &str) -> Result<Option<f64>, SspError> {
    match n.attribute(name) {
        None => Ok(None),
        Some(s) => s.trim().parse().map(Some).map_err(|_| SspError::NotANumber {
            element: n.tag_name().name().into(),
            attribute: name.into(),
            text: s.into(),
        }),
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

fn parse_unit(u: roxmltree::Node) -> Result<Unit, SspError> {
    let name = u.attribute("name").ok_or(SspError::Missing("an ssc:Unit without a name"))?.to_string();
    super::units::unit_from_xml(name, kid(u, SSC, "BaseUnit")).map_err(SspError::Unit)
}

/// The parameters of an `ssv:ParameterSet` element, in order.
pub fn parameter_set(set: roxmltree::Node) -> Result<Vec<(String, ParamValue)>, SspError> {
    let mut out = Vec::new();
    let Some(params) = kid(set, SSV, "Parameters") else { return Ok(out) };
    for p in kids(params, SSV, "Parameter") {
        let name = p.attribute("name").ok_or(SspError::Missing("an ssv:Parameter without a name"))?.to_string();
        let wrong = |reason: String| SspError::Parameter { parameter: name.clone(), reason };
        let el = p.children().find(|c| c.is_element()).ok_or_else(|| wrong("no value".into()))?;
        let text = el.attribute("value").ok_or_else(|| wrong("no value attribute".into()))?;
        let bad = || wrong(format!("{text:?} is not a valid {}", el.tag_name().name()));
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
            t => return Err(wrong(format!("unsupported type ssv:{t}"))),
        };
        out.push((name, v));
    }
    Ok(out)
}

/// Reads an `.ssv` file.
pub fn read_ssv(path: &Path) -> Result<Vec<(String, ParamValue)>, SspError> {
    let file = |reason: String| SspError::File { file: path.into(), reason };
    let within = |e: SspError| SspError::In { file: path.into(), source: Box::new(e) };
    let text = std::fs::read_to_string(path).map_err(|e| file(e.to_string()))?;
    let doc = roxmltree::Document::parse(&text).map_err(|e| file(e.to_string()))?;
    let root = doc.root_element();
    if root.tag_name().name() != "ParameterSet" {
        return Err(within(SspError::NotAParameterSet));
    }
    parameter_set(root).map_err(within)
}

/// Parses an .ssd; `base` is the folder its relative `source`s resolve against.
pub fn parse_ssd(text: &str, base: &Path) -> Result<SystemStructure, SspError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| SspError::Xml(e.to_string()))?;
    let root = doc.root_element();
    if root.tag_name().name() != "SystemStructureDescription" || root.tag_name().namespace() != Some(SSD) {
        return Err(SspError::NotAnSsd);
    }
    let system = kid(root, SSD, "System").ok_or(SspError::Missing("no ssd:System"))?;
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
                return Err(SspError::Element { element: name, tag: tag.into() });
            }
            let wrong = |reason: String| SspError::Component { component: name.clone(), reason };
            let ty = el.attribute("type").unwrap_or("application/x-fmu-sharedlibrary");
            if ty != "application/x-fmu-sharedlibrary" {
                return Err(wrong(format!("type {ty} is not supported (only FMUs)")));
            }
            let source = el.attribute("source").ok_or_else(|| wrong("no source".into()))?;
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
                            .ok_or_else(|| wrong("a connector without a name".into()))?
                            .to_string(),
                        kind: c.attribute("kind").unwrap_or_default().to_string(),
                        unit: unit.map(str::to_string),
                    });
                }
            }
            if let Some(bs) = kid(el, SSD, "ParameterBindings") {
                for b in kids(bs, SSD, "ParameterBinding") {
                    if kid(b, SSD, "ParameterMapping").is_some() {
                        return Err(wrong("ssd:ParameterMapping is not supported".into()));
                    }
                    let set = if let Some(src) = b.attribute("source") {
                        if let Some(t) = b.attribute("type") {
                            if t != "application/x-ssp-parameter-set" {
                                return Err(wrong(format!("parameter binding type {t} is not supported")));
                            }
                        }
                        read_ssv(&base.join(src))?
                    } else if let Some(set) = kid(b, SSD, "ParameterValues").and_then(|v| kid(v, SSV, "ParameterSet")) {
                        parameter_set(set)
                            .map_err(|e| SspError::InComponent { component: name.clone(), source: Box::new(e) })?
                    } else {
                        return Err(wrong("a parameter binding without a source or values".into()));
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
            let get = |a: &'static str| c.attribute(a).map(str::to_string).ok_or(SspError::ConnectionWithout(a));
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
                    (_, other) => return Err(SspError::Transformation { connection: conn.label(), tag: other.into() }),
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

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str = r#"<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
        xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" version="1.0" name="s">"#;

    #[test]
    fn problems_are_typed_and_name_what_is_at_fault() {
        let base = Path::new(".");
        assert_eq!(parse_ssd("<a/>", base).err(), Some(SspError::NotAnSsd));
        assert!(matches!(parse_ssd("<a", base), Err(SspError::Xml(_))));
        let no_system = format!("{HEAD}</ssd:SystemStructureDescription>");
        assert_eq!(parse_ssd(&no_system, base).err(), Some(SspError::Missing("no ssd:System")));
        let signal = format!(
            "{HEAD}<ssd:System name=\"s\"><ssd:Elements><ssd:SignalDictionary name=\"d\"/></ssd:Elements></ssd:System></ssd:SystemStructureDescription>"
        );
        assert_eq!(
            parse_ssd(&signal, base).err(),
            Some(SspError::Element { element: "d".into(), tag: "SignalDictionary".into() })
        );
        let table = format!(
            "{HEAD}<ssd:System name=\"s\"><ssd:Connections><ssd:Connection startElement=\"a\" startConnector=\"x\" \
             endElement=\"b\" endConnector=\"y\"><ssc:MapTransformation/></ssd:Connection></ssd:Connections></ssd:System>\
             </ssd:SystemStructureDescription>"
        );
        let e = parse_ssd(&table, base).expect_err("a map transformation");
        assert_eq!(e, SspError::Transformation { connection: "a.x -> b.y".into(), tag: "MapTransformation".into() });
        assert_eq!(e.to_string(), "connection a.x -> b.y: ssc:MapTransformation is not supported");
        let missing = Path::new("/nonexistent/x.ssv");
        assert!(matches!(read_ssv(missing), Err(SspError::File { file, .. }) if file == missing));
    }
}
