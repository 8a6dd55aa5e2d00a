//! The model descriptions: generated from the variable tables, kept in `modelDescription/`,
//! packaged into the FMUs; all three must agree, and the GUID must follow the content.

use std::io::Read;
use std::path::PathBuf;
use webtension_cli::package::model_description_of;
use webtension_fmi::fmi2::{modeldesc, Causality, Model};
use webtension_fmi::models::{controller::TensionController, plant::WebPlant};

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn check_kept_file(model: &str) {
    let generated = model_description_of(model).unwrap();
    let kept = std::fs::read_to_string(root().join("modelDescription").join(format!("{model}.xml"))).unwrap();
    assert!(
        generated == kept,
        "modelDescription/{model}.xml is out of date with the variable table: \
         regenerate it with `target/release/webtension xml {model} > modelDescription/{model}.xml`"
    );
}

#[path = "../../../tests/common/mod.rs"]
mod common;

#[test]
fn kept_model_descriptions_match_the_code() {
    check_kept_file("WebPlant");
    check_kept_file("TensionController");
}

#[test]
fn packaged_model_descriptions_match_the_code() {
    for model in ["WebPlant", "TensionController"] {
        let Some(path) = common::fmu(model) else { return };
        let mut z = zip::ZipArchive::new(std::fs::File::open(&path).unwrap()).unwrap();
        let mut xml = String::new();
        z.by_name("modelDescription.xml").unwrap().read_to_string(&mut xml).unwrap();
        // The packaged description is the generated one plus generationDateAndTime (not part
        // of the GUID); one description for every platform's binary.
        let date = xml.split("generationDateAndTime=\"").nth(1).and_then(|s| s.split('"').next()).unwrap_or("");
        assert_eq!(
            xml.replacen(&format!(" generationDateAndTime=\"{date}\""), "", 1),
            model_description_of(model).unwrap(),
            "{model}.fmu was packaged from another build"
        );
        assert!(date.len() == 20 && date.ends_with('Z'), "{model}.fmu: generationDateAndTime {date:?}");
        assert!(z.by_name(&format!("binaries/linux64/{model}.so")).is_ok());
        assert!(z.by_name(&format!("binaries/win64/{model}.dll")).is_ok());
        let mut html = String::new();
        z.by_name("documentation/index.html").unwrap().read_to_string(&mut html).unwrap();
        assert!(html.contains("tension") && html.contains("<table>"));
        assert!(!html.contains("source repository"), "{model}: the documentation points to no repository");
        // the interface and the import guides, as text, as the repository has them
        for (name, text) in webtension_cli::package::DOCUMENTS {
            let mut doc = String::new();
            z.by_name(&format!("documentation/{name}")).unwrap().read_to_string(&mut doc).unwrap();
            assert_eq!(doc, text, "{model}.fmu: documentation/{name}");
            assert!(html.contains(&format!("<code>{name}</code>")), "{model}: index.html names {name}");
        }
    }
}

#[test]
fn guid_follows_the_content() {
    let info = WebPlant::info();
    let vars = WebPlant::variables();
    let g = modeldesc::guid(info, vars).unwrap();
    assert_eq!(g, modeldesc::guid(info, vars).unwrap(), "GUID must be deterministic");
    let mut changed = vars.to_vec();
    changed[0].description = "another description";
    assert_ne!(g, modeldesc::guid(info, &changed).unwrap());
    let mut changed = vars.to_vec();
    changed.swap(0, 1);
    assert_ne!(g, modeldesc::guid(info, &changed).unwrap());
    assert_ne!(g, modeldesc::guid(TensionController::info(), TensionController::variables()).unwrap());
    let xml = model_description_of("WebPlant").unwrap();
    assert!(xml.contains(&format!("guid=\"{g}\"")));
}

#[test]
fn plant_outputs_have_no_direct_feedthrough_and_controller_outputs_do() {
    let xml = model_description_of("WebPlant").unwrap();
    let outputs = xml.split("<Outputs>").nth(1).unwrap().split("</Outputs>").next().unwrap();
    let n_out = WebPlant::variables().iter().filter(|v| v.causality == Causality::Output).count();
    assert_eq!(outputs.matches("dependencies=\"\"").count(), n_out);
    let xml = model_description_of("TensionController").unwrap();
    // u_u (index 7) depends on omega_u, theta_u, tension_meas, tension_ref (1, 3, 5, 6).
    assert!(xml.contains(r#"<Unknown index="7" dependencies="1 3 5 6""#));
    // Every output appears under InitialUnknowns.
    let initial = xml.split("<InitialUnknowns>").nth(1).unwrap();
    for (i, v) in TensionController::variables().iter().enumerate() {
        if v.causality == Causality::Output {
            assert!(initial.contains(&format!("<Unknown index=\"{}\"/>", i + 1)), "{} missing", v.name);
        }
    }
}

#[test]
fn plant_initial_unknowns_depend_only_on_the_parameters_that_set_them() {
    let xml = model_description_of("WebPlant").unwrap();
    let init = xml.split("<InitialUnknowns>").nth(1).unwrap().split("</InitialUnknowns>").next().unwrap();
    let idx = |name: &str| WebPlant::variables().iter().position(|v| v.name == name).unwrap() + 1;
    // tension(0) = tension_0 (0 without web): on tension_0 and web_attached, on no input
    assert!(init.contains(&format!(
        r#"<Unknown index="{}" dependencies="{} {}""#,
        idx("tension"),
        idx("tension_0"),
        idx("web_attached")
    )));
    assert!(init.contains(&format!(r#"<Unknown index="{}" dependencies="""#, idx("omega_u"))));
    for input in ["u_u", "u_r"] {
        let i = idx(input).to_string();
        for dep in init.split("dependencies=\"").skip(1).map(|d| d.split('"').next().unwrap()) {
            assert!(!dep.split(' ').any(|x| x == i), "an initial unknown depends on input {input}");
        }
    }
}

#[test]
fn tension_carries_kgf_as_display_unit() {
    let xml = model_description_of("WebPlant").unwrap();
    assert!(xml.contains(r#"<DisplayUnit name="kgf" factor="0.10197162129779283"/>"#));
    assert!(xml.contains(r#"unit="N" displayUnit="kgf""#));
}
