//! `modelDescription.xml`, its content-derived GUID and the FMU's `documentation/index.html`,
//! generated from a model's [`ModelInfo`] and variable table.
//!
//! The GUID is the SHA-256 of the description written with an empty `guid` attribute,
//! so it changes exactly when the interface (or any declared default) changes, and
//! the binary, which computes the same string at `fmi2Instantiate`, always agrees
//! with the XML it was packaged with.

use super::vars::{Causality, Initial, Start, VarDef, VarType};
use sha2::{Digest, Sha256};
use std::fmt::Write;

/// Static facts about a model that go into its model description.
#[derive(Clone, Copy, Debug)]
pub struct ModelInfo {
    /// modelName and modelIdentifier (the binary's file stem).
    pub model_identifier: &'static str,
    /// One line for the model description's `description`.
    pub description: &'static str,
    /// The model's version (the crate's).
    pub version: &'static str,
    /// DefaultExperiment startTime \[s\].
    pub default_start: f64,
    /// DefaultExperiment stopTime \[s\].
    pub default_stop: f64,
    /// DefaultExperiment stepSize \[s\].
    pub default_step: f64,
    /// HTML fragment for `documentation/index.html` (equations, assumptions).
    pub documentation: &'static str,
}

/// Log categories every FMU of this project offers (FMI 2.0 §2.2.4 names where they exist).
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "Initialization, state changes of the model (e.g. stick/slip, slack web)"),
    ("logStatusWarning", "Calls that returned fmi2Warning"),
    ("logStatusError", "Calls that returned fmi2Error, with the reason"),
    ("logStatusFatal", "Calls that returned fmi2Fatal"),
    ("logAll", "Every call"),
];

/// SI units used by the project's variables: name and base-unit exponents
/// (kg, m, s, A, rad). Tension in N carries `kgf` as a display unit.
const UNITS: &[(&str, [i32; 5])] = &[
    ("1", [0, 0, 0, 0, 0]),
    ("A.s", [0, 0, 1, 1, 0]),
    ("kg.m2", [1, 2, 0, 0, 0]),
    ("kg/m3", [1, -3, 0, 0, 0]),
    ("m", [0, 1, 0, 0, 0]),
    ("m/s", [0, 1, -1, 0, 0]),
    ("m/s2", [0, 1, -2, 0, 0]),
    ("N", [1, 1, -2, 0, 0]),
    ("N.m", [1, 2, -2, 0, 0]),
    ("N.m.s/rad", [1, 2, -1, 0, -1]),
    ("N.m/rad", [1, 2, -2, 0, -1]),
    ("N.m/V", [0, 0, 1, 1, 0]),
    ("N/m", [1, 0, -2, 0, 0]),
    ("rad", [0, 0, 0, 0, 1]),
    ("rad/s", [0, 0, -1, 0, 1]),
    ("s", [0, 0, 1, 0, 0]),
    ("V", [1, 2, -3, -1, 0]),
    ("V.s/rad", [1, 2, -2, -1, -1]),
    ("V/(N.s)", [0, 1, -2, -1, 0]),
    ("V/N", [0, 1, -1, -1, 0]),
    ("V/rad", [1, 2, -3, -1, -1]),
];

/// kgf per N: display value = factor · value in N.
pub const KGF_PER_N: f64 = 1.0 / webtension::G0;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// Shortest round-trip representation of a float for XML attributes.
fn num(x: f64) -> String {
    let s = format!("{x:?}");
    s.strip_suffix(".0").map(str::to_owned).unwrap_or(s)
}

/// The unit names a table uses, in table order of [`UNITS`]; unknown units are an error
/// (caught by the model-description tests, never at run time).
fn used_units(vars: &[VarDef]) -> Result<Vec<&'static (&'static str, [i32; 5])>, String> {
    for v in vars {
        if let Some(u) = v.unit {
            if !UNITS.iter().any(|(n, _)| *n == u) {
                return Err(format!("variable {} uses unit {u} that is not in the unit table", v.name));
            }
        }
    }
    Ok(UNITS.iter().filter(|(n, _)| vars.iter().any(|v| v.unit == Some(*n))).collect())
}

/// One `<Unknown>` of ModelStructure (0-based `i`); `deps` None leaves `dependencies` out.
fn unknown(w: &mut String, i: usize, deps: Option<&[usize]>) {
    match deps {
        None => {
            let _ = writeln!(w, r#"      <Unknown index="{}"/>"#, i + 1);
        }
        Some(deps) => {
            let idx: Vec<String> = deps.iter().map(|d| (d + 1).to_string()).collect();
            let kinds: Vec<&str> = deps.iter().map(|_| "dependent").collect();
            let _ = writeln!(
                w,
                r#"      <Unknown index="{}" dependencies="{}" dependenciesKind="{}"/>"#,
                i + 1,
                idx.join(" "),
                kinds.join(" ")
            );
        }
    }
}

fn write_xml(info: &ModelInfo, vars: &[VarDef], guid: &str) -> Result<String, String> {
    let mut x = String::with_capacity(16 * 1024);
    let w = &mut x;
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{id}" guid="{guid}" description="{d}" author="webtension developers" version="{v}" copyright="MIT OR Apache-2.0" license="MIT OR Apache-2.0" generationTool="webtension {v}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        id = info.model_identifier,
        d = esc(info.description),
        v = info.version
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{}" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>"#,
        info.model_identifier
    );
    let units = used_units(vars)?;
    let _ = writeln!(w, "  <UnitDefinitions>");
    for (name, e) in units {
        let _ = write!(w, r#"    <Unit name="{}"><BaseUnit"#, esc(name));
        for (k, label) in ["kg", "m", "s", "A", "rad"].iter().enumerate() {
            if e[k] != 0 {
                let _ = write!(w, r#" {label}="{}""#, e[k]);
            }
        }
        let _ = write!(w, "/>");
        if *name == "N" {
            let _ = write!(w, r#"<DisplayUnit name="kgf" factor="{}"/>"#, num(KGF_PER_N));
        }
        let _ = writeln!(w, "</Unit>");
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
    let _ = writeln!(w, "  <LogCategories>");
    for (name, d) in LOG_CATEGORIES {
        let _ = writeln!(w, r#"    <Category name="{name}" description="{}"/>"#, esc(d));
    }
    let _ = writeln!(w, "  </LogCategories>");
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="{}" stopTime="{}" stepSize="{}"/>"#,
        num(info.default_start),
        num(info.default_stop),
        num(info.default_step)
    );
    let _ = writeln!(w, "  <ModelVariables>");
    for (vr, v) in vars.iter().enumerate() {
        let _ = write!(
            w,
            r#"    <ScalarVariable name="{}" valueReference="{vr}" description="{}" causality="{}" variability="{}""#,
            esc(v.name),
            esc(v.description),
            v.causality.as_str(),
            v.variability.as_str()
        );
        if let Some(i) = v.initial {
            let _ = write!(w, r#" initial="{}""#, i.as_str());
        }
        let _ = write!(w, ">\n      <{}", v.ty.as_str());
        if let Some(u) = v.unit {
            let _ = write!(w, r#" unit="{}""#, esc(u));
        }
        if let Some(du) = v.display_unit {
            let _ = write!(w, r#" displayUnit="{}""#, esc(du));
        }
        match v.ty {
            VarType::Real => {
                if let Some(m) = v.min {
                    let _ = write!(w, r#" min="{}""#, num(m));
                }
                if let Some(m) = v.max {
                    let _ = write!(w, r#" max="{}""#, num(m));
                }
            }
            VarType::Integer => {
                if let Some(m) = v.min {
                    let _ = write!(w, r#" min="{}""#, m as i64);
                }
                if let Some(m) = v.max {
                    let _ = write!(w, r#" max="{}""#, m as i64);
                }
            }
            _ => {}
        }
        match v.start {
            Start::None => {}
            Start::Real(s) => {
                let _ = write!(w, r#" start="{}""#, num(s));
            }
            Start::Integer(s) => {
                let _ = write!(w, r#" start="{s}""#);
            }
            Start::Boolean(s) => {
                let _ = write!(w, r#" start="{s}""#);
            }
            Start::String(s) => {
                let _ = write!(w, r#" start="{}""#, esc(s));
            }
        }
        let _ = writeln!(w, "/>\n    </ScalarVariable>");
    }
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    let outputs: Vec<usize> = (0..vars.len()).filter(|&i| vars[i].causality == Causality::Output).collect();
    if !outputs.is_empty() {
        let _ = writeln!(w, "    <Outputs>");
        for &i in &outputs {
            unknown(w, i, Some(vars[i].depends_on));
        }
        let _ = writeln!(w, "    </Outputs>");
    }
    // InitialUnknowns: outputs with initial="approx"/"calculated" and calculated parameters,
    // ascending index, with the knowns each depends on where the table says; without a list
    // the attribute is absent, which FMI 2.0 §2.2.8 reads as "depends on all knowns".
    let initial: Vec<usize> = (0..vars.len())
        .filter(|&i| {
            let v = &vars[i];
            (v.causality == Causality::Output && matches!(v.initial, Some(Initial::Approx | Initial::Calculated)))
                || v.causality == Causality::CalculatedParameter
        })
        .collect();
    if !initial.is_empty() {
        let _ = writeln!(w, "    <InitialUnknowns>");
        for i in initial {
            unknown(w, i, vars[i].init_depends);
        }
        let _ = writeln!(w, "    </InitialUnknowns>");
    }
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    Ok(x)
}

/// The GUID of a model: derived from its description's content.
pub fn guid(info: &ModelInfo, vars: &[VarDef]) -> Result<String, String> {
    let body = write_xml(info, vars, "")?;
    let d = Sha256::digest(body.as_bytes());
    let h: String = d.iter().take(16).map(|b| format!("{b:02x}")).collect();
    Ok(format!("{{{}-{}-{}-{}-{}}}", &h[0..8], &h[8..12], &h[12..16], &h[16..20], &h[20..32]))
}

/// The complete `modelDescription.xml`.
pub fn model_description(info: &ModelInfo, vars: &[VarDef]) -> Result<String, String> {
    let g = guid(info, vars)?;
    write_xml(info, vars, &g)
}

/// What every FMU's `documentation/` holds beside this page (the packager puts the texts there).
const FOLDER: &str = "<p>This folder also holds the interface as text: <code>interface.md</code> (every variable,
the timing, the coupling and the start values a master must set), <code>simulink.md</code> and
<code>modelica.md</code> (wiring, block settings, the start values that matter, and what a wrong
wiring looks like, for Simulink's FMU Import block, OpenModelica and Dymola). They refer to other
documents of the webtension project (<code>model.md</code>: the equations and the cases;
<code>plant-contract.md</code>: the contract a plant of your own meets), which are not part of
the FMU.</p>
";

/// `documentation/index.html`: the model's description, its variables and units.
pub fn documentation_html(info: &ModelInfo, vars: &[VarDef]) -> Result<String, String> {
    let g = guid(info, vars)?;
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{id}</title>\
         <style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}table{{border-collapse:collapse}}\
         td,th{{border:1px solid #999;padding:2px 6px;text-align:left}}code{{white-space:pre}}</style></head><body>\
         <h1>{id}</h1><p>{d}</p><p>FMI 2.0 Co-Simulation, version {v}, GUID <code>{g}</code>. All values SI; \
         tension may be displayed in kgf (1 kgf = 9.80665 N).</p>",
        id = info.model_identifier,
        d = esc(info.description),
        v = info.version
    );
    h.push_str(info.documentation);
    h.push_str(FOLDER);
    for (title, causalities) in [
        ("Inputs", &[Causality::Input][..]),
        ("Outputs", &[Causality::Output][..]),
        ("Parameters", &[Causality::Parameter, Causality::CalculatedParameter][..]),
    ] {
        let _ = writeln!(
            h,
            "<h2>{title}</h2><table><tr><th>name</th><th>vr</th><th>type</th><th>unit</th><th>start</th><th>min</th><th>max</th><th>description</th></tr>"
        );
        for (vr, v) in vars.iter().enumerate().filter(|(_, v)| causalities.contains(&v.causality)) {
            let start = match v.start {
                Start::None => String::new(),
                Start::Real(x) => num(x),
                Start::Integer(i) => i.to_string(),
                Start::Boolean(b) => b.to_string(),
                Start::String(s) => esc(s),
            };
            let opt = |x: Option<f64>| x.map(num).unwrap_or_default();
            let _ = writeln!(
                h,
                "<tr><td><code>{}</code></td><td>{vr}</td><td>{}</td><td>{}</td><td>{start}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                esc(v.name),
                v.ty.as_str(),
                esc(v.unit.unwrap_or("")),
                opt(v.min),
                opt(v.max),
                esc(v.description)
            );
        }
        h.push_str("</table>\n");
    }
    h.push_str("</body></html>\n");
    Ok(h)
}
