//! What the master needs from an FMU's `modelDescription.xml`: variables (with unit, min,
//! max, start), the unit definitions, and the output dependencies of the ModelStructure.
//!
//! The `fmi` crate loads and calls the FMU; its schema has no units, bounds or raw
//! dependency lists, so the master reads the same file once more, here.

use super::units::Unit;
use std::collections::BTreeMap;

/// The type of a scalar variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    /// fmi2Real.
    Real,
    /// fmi2Integer.
    Integer,
    /// fmi2Boolean.
    Boolean,
    /// fmi2String.
    String,
    /// An enumeration (an fmi2Integer).
    Enumeration,
}

impl VarType {
    /// The FMI element name.
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
            VarType::Enumeration => "Enumeration",
        }
    }
}

/// One `ScalarVariable`.
#[derive(Clone, Debug)]
pub struct Variable {
    /// Its name.
    pub name: String,
    /// Its value reference.
    pub vr: u32,
    /// `causality` (default "local").
    pub causality: String,
    /// `variability` (default "continuous").
    pub variability: String,
    /// Its type.
    pub ty: VarType,
    /// The declared unit's name, if any (Real only).
    pub unit: Option<String>,
    /// `start`, as written.
    pub start: Option<String>,
    /// `min`, `max` (Real, Integer).
    pub min: Option<f64>,
    /// See `min`.
    pub max: Option<f64>,
}

/// The parts of a model description the master uses.
#[derive(Clone, Debug)]
pub struct ModelDescription {
    /// `modelName`.
    pub model_name: String,
    /// `guid`.
    pub guid: String,
    /// `fmiVersion`.
    pub fmi_version: String,
    /// Whether it has a `<CoSimulation>` element.
    pub co_simulation: bool,
    /// `canGetAndSetFMUstate` of `<CoSimulation>`.
    pub can_get_and_set_state: bool,
    /// `canBeInstantiatedOnlyOncePerProcess` of `<CoSimulation>`.
    pub once_per_process: bool,
    /// `modelIdentifier` of `<CoSimulation>` (the binary's name).
    pub model_identifier: String,
    /// `generationTool`, if given.
    pub generation_tool: Option<String>,
    /// `needsExecutionTool` of `<CoSimulation>`.
    pub needs_execution_tool: bool,
    /// `canHandleVariableCommunicationStepSize` of `<CoSimulation>` (absent: false).
    pub can_vary_step: bool,
    /// Every variable, in the order of `<ModelVariables>`.
    pub variables: Vec<Variable>,
    /// `<UnitDefinitions>` by name.
    pub units: BTreeMap<String, Unit>,
    /// For each output (by name): the inputs it depends on directly (ModelStructure/Outputs;
    /// no `dependencies` attribute: every input).
    pub feedthrough: Vec<(String, Vec<String>)>,
    /// The same `<Unknown>`s as declared: the inputs an output lists in its `dependencies`,
    /// None where it has no such attribute (FMI 2.0's default: every input).
    pub declared_dependencies: Vec<(String, Option<Vec<String>>)>,
    /// `<LogCategories>`, by name, in order.
    pub log_categories: Vec<String>,
}

fn attr_f64(n: roxmltree::Node, name: &str) -> Result<Option<f64>, String> {
    match n.attribute(name) {
        None => Ok(None),
        Some(s) => s.trim().parse().map(Some).map_err(|_| format!("attribute {name}={s:?} is not a number")),
    }
}

fn child<'a, 'i>(parent: roxmltree::Node<'a, 'i>, name: &str) -> Option<roxmltree::Node<'a, 'i>> {
    parent.children().find(|c| c.has_tag_name(name))
}

impl ModelDescription {
    /// Parses the text of a `modelDescription.xml`.
    pub fn parse(xml: &str) -> Result<Self, String> {
        let doc = roxmltree::Document::parse(xml).map_err(|e| format!("modelDescription.xml: {e}"))?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return Err("modelDescription.xml: the root is not fmiModelDescription".into());
        }
        let cs = child(root, "CoSimulation");
        let flag = |name: &str| cs.and_then(|c| c.attribute(name)).is_some_and(|v| v == "true" || v == "1");
        // <TypeDefinitions>: a variable's declaredType gives what its own element does not
        let mut types = BTreeMap::new();
        if let Some(td) = child(root, "TypeDefinitions") {
            for st in td.children().filter(|c| c.has_tag_name("SimpleType")) {
                if let (Some(name), Some(el)) = (st.attribute("name"), st.children().find(|c| c.is_element())) {
                    types.insert(name.to_string(), el);
                }
            }
        }
        let mut units = BTreeMap::new();
        if let Some(ud) = child(root, "UnitDefinitions") {
            for u in ud.children().filter(|c| c.has_tag_name("Unit")) {
                let name = u.attribute("name").unwrap_or_default().to_string();
                let unit = super::units::unit_from_xml(name.clone(), child(u, "BaseUnit"))?;
                units.insert(name, unit);
            }
        }
        let mut variables = Vec::new();
        let mv = child(root, "ModelVariables").ok_or("modelDescription.xml: no ModelVariables")?;
        for sv in mv.children().filter(|c| c.has_tag_name("ScalarVariable")) {
            let name = sv.attribute("name").ok_or("a ScalarVariable without a name")?.to_string();
            let vr = sv
                .attribute("valueReference")
                .and_then(|s| s.trim().parse().ok())
                .ok_or_else(|| format!("variable {name}: no valid valueReference"))?;
            let el =
                sv.children().find(|c| c.is_element()).ok_or_else(|| format!("variable {name}: no type element"))?;
            let ty = match el.tag_name().name() {
                "Real" => VarType::Real,
                "Integer" => VarType::Integer,
                "Boolean" => VarType::Boolean,
                "String" => VarType::String,
                "Enumeration" => VarType::Enumeration,
                t => return Err(format!("variable {name}: unknown type {t}")),
            };
            let declared = el.attribute("declaredType").and_then(|t| types.get(t));
            let attr = |a: &str| el.attribute(a).or_else(|| declared.and_then(|d| d.attribute(a)));
            let bound = |a: &str| -> Result<Option<f64>, String> {
                match el.attribute(a) {
                    Some(_) => attr_f64(el, a),
                    None => declared.map_or(Ok(None), |d| attr_f64(*d, a)),
                }
                .map_err(|e| format!("variable {name}: {e}"))
            };
            variables.push(Variable {
                causality: sv.attribute("causality").unwrap_or("local").to_string(),
                variability: sv.attribute("variability").unwrap_or("continuous").to_string(),
                unit: attr("unit").map(str::to_string),
                start: attr("start").map(str::to_string),
                min: bound("min")?,
                max: bound("max")?,
                name,
                vr,
                ty,
            });
        }
        let inputs: Vec<&Variable> = variables.iter().filter(|v| v.causality == "input").collect();
        let mut feedthrough = Vec::new();
        let mut declared_dependencies = Vec::new();
        if let Some(outs) = child(root, "ModelStructure").and_then(|ms| child(ms, "Outputs")) {
            for u in outs.children().filter(|c| c.has_tag_name("Unknown")) {
                let index: usize = u
                    .attribute("index")
                    .and_then(|s| s.trim().parse().ok())
                    .filter(|i| *i >= 1 && *i <= variables.len())
                    .ok_or("ModelStructure/Outputs: an Unknown with an invalid index")?;
                let out = variables[index - 1].name.clone();
                let deps = match u.attribute("dependencies") {
                    None => {
                        declared_dependencies.push((out.clone(), None));
                        inputs.iter().map(|v| v.name.clone()).collect()
                    }
                    Some(list) => {
                        let mut d = Vec::new();
                        for tok in list.split_whitespace() {
                            let i: usize = tok.parse().map_err(|_| format!("output {out}: dependency {tok:?}"))?;
                            let v = variables
                                .get(i.wrapping_sub(1))
                                .ok_or_else(|| format!("output {out}: dependency {i}"))?;
                            if v.causality == "input" {
                                d.push(v.name.clone());
                            }
                        }
                        declared_dependencies.push((out.clone(), Some(d.clone())));
                        d
                    }
                };
                feedthrough.push((out, deps));
            }
        }
        Ok(ModelDescription {
            model_name: root.attribute("modelName").unwrap_or_default().to_string(),
            guid: root.attribute("guid").unwrap_or_default().to_string(),
            fmi_version: root.attribute("fmiVersion").unwrap_or_default().to_string(),
            co_simulation: cs.is_some(),
            can_get_and_set_state: cs.and_then(|c| c.attribute("canGetAndSetFMUstate")) == Some("true"),
            once_per_process: cs.and_then(|c| c.attribute("canBeInstantiatedOnlyOncePerProcess")) == Some("true"),
            model_identifier: cs.and_then(|c| c.attribute("modelIdentifier")).unwrap_or_default().to_string(),
            generation_tool: root.attribute("generationTool").map(str::to_string),
            needs_execution_tool: flag("needsExecutionTool"),
            can_vary_step: flag("canHandleVariableCommunicationStepSize"),
            variables,
            units,
            feedthrough,
            declared_dependencies,
            log_categories: root
                .children()
                .filter(|n| n.has_tag_name("LogCategories"))
                .flat_map(|n| n.children().filter(|c| c.has_tag_name("Category")))
                .filter_map(|c| c.attribute("name").map(str::to_string))
                .collect(),
        })
    }

    /// The variable `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// The declared unit of a Real variable: its `<UnitDefinitions>` entry, else the row of
    /// units.toml with that name, else a unit of unknown dimension (None).
    pub fn declared_unit(&self, v: &Variable) -> Option<Unit> {
        let name = v.unit.as_ref()?;
        self.units.get(name).cloned().or_else(|| super::units::table().get(name).cloned())
    }

    /// The log categories of this FMU that carry its failures (those of
    /// `status_log_categories` in crates/core/data/system.toml that it declares): what the
    /// masters switch on, so that a failing call says why and a run that goes well logs nothing.
    pub fn status_log_categories(&self) -> Vec<&str> {
        let wanted = &super::system_data::data().status_log_categories;
        self.log_categories.iter().filter(|c| wanted.contains(c)).map(|c| c.as_str()).collect()
    }

    /// Whether some output depends directly on the input `input`.
    pub fn feeds_through(&self, input: &str) -> bool {
        self.feedthrough.iter().any(|(_, deps)| deps.iter().any(|d| d == input))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declared_types_flags_and_declared_dependencies_are_read() {
        let md = ModelDescription::parse(
            r#"<fmiModelDescription fmiVersion="2.0" modelName="M" guid="g" generationTool="T 1">
  <CoSimulation modelIdentifier="M_id" needsExecutionTool="true" canHandleVariableCommunicationStepSize="1"/>
  <TypeDefinitions><SimpleType name="Force"><Real unit="kN" min="0"/></SimpleType></TypeDefinitions>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="f" valueReference="1" causality="output"><Real declaredType="Force"/></ScalarVariable>
    <ScalarVariable name="g" valueReference="2" causality="output"><Real declaredType="Force" unit="N" min="-1"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="2"/><Unknown index="3" dependencies=""/></Outputs></ModelStructure>
</fmiModelDescription>"#,
        )
        .unwrap();
        assert_eq!((md.model_identifier.as_str(), md.generation_tool.as_deref()), ("M_id", Some("T 1")));
        assert!(md.needs_execution_tool && md.can_vary_step);
        let (f, g) = (md.variable("f").unwrap(), md.variable("g").unwrap());
        assert_eq!((f.unit.as_deref(), f.min), (Some("kN"), Some(0.0)), "from the declared type");
        assert_eq!((g.unit.as_deref(), g.min), (Some("N"), Some(-1.0)), "its own attributes win");
        assert_eq!(
            md.declared_dependencies,
            [("f".to_string(), None), ("g".to_string(), Some(Vec::new()))],
            "no attribute (FMI 2.0's default: every input) is not an empty list"
        );
        assert_eq!(md.feedthrough, [("f".to_string(), vec!["u".to_string()]), ("g".to_string(), Vec::new())]);
    }
}
