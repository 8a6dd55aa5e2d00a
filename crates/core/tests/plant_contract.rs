//! The plant contract's checker, mapping files, refusals and trial (docs/plant-contract.md),
//! from Rust: what tests/test_plant_contract.py holds of the Python checker, held of the core's
//! (`webtension_core::contract`, `webtension_core::trial`), which the Python package calls.
//!
//! Plants that break the contract are the example FMUs of examples/third_party_plants/ (built
//! with pythonfmu, as that folder's README says) with their model description edited: the
//! checker reads the model description, so that is what it must catch, naming the variable.
//!
//! `tests/data/plant_contract.json` holds, per case, the texts that the Python checker
//! (`contract.py`, `trial.py`) printed for the same FMU and mapping file: the report, its
//! summary, its problems and `couple`'s refusal, with the folder, dist/ and GUIDs replaced by
//! `<dir>`, `<dist>` and `<guid>`. The core's must be the same, byte for byte.
//! `WEBTENSION_UPDATE_GOLDEN=1` writes the core's texts into that file instead (read the diff
//! before committing it).
//!
//! Needs dist/ (`./build-fmu`) and the project's venv with pythonfmu (`scripts/setup`), and a
//! shared libpython for the pythonfmu plants; skipped without them, with a message, unless
//! WEBTENSION_REQUIRE_FMUS=1.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};
use webtension_core::contract::{self, check_plant, couple, ContractError, Report, Status, UnitSource, CONTRACT};
use webtension_core::trial::run_trial;

#[path = "../../../tests/common/mod.rs"]
mod common;

/// The example plants, built once, and the FMUs of dist/.
struct Plants {
    dir: PathBuf,
    dist: PathBuf,
    py: PathBuf,
    vendor: PathBuf,
    vendor_map: PathBuf,
}

/// FMUs run one test at a time (pythonfmu's binaries share the one embedded interpreter).
static RUNNING: Mutex<()> = Mutex::new(());

fn skip(why: &str) -> Option<&'static Plants> {
    if std::env::var("WEBTENSION_REQUIRE_FMUS").as_deref() == Ok("1") {
        panic!("{why}");
    }
    eprintln!("SKIPPED: {why}");
    None
}

fn plants() -> Option<&'static Plants> {
    static PLANTS: OnceLock<Result<Plants, String>> = OnceLock::new();
    let p = PLANTS.get_or_init(|| {
        let dist = common::fmu("TensionController").ok_or("dist/TensionController.fmu is missing")?;
        let dist = std::fs::canonicalize(dist.parent().expect("dist/")).map_err(|e| e.to_string())?;
        let repo = common::repo();
        let python = repo.join(".venv/bin/python");
        if !python.exists() {
            return Err(format!("{} is missing (scripts/setup): the example plants cannot be built", python.display()));
        }
        // under target/ (not committed, gone with cargo clean), one folder per test process
        let dir = repo.join("target").join(format!("contract-plants-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let dir = std::fs::canonicalize(&dir).map_err(|e| e.to_string())?;
        let examples = repo.join("examples/third_party_plants");
        for script in ["py_web_plant.py", "vendor_roll.py"] {
            let out = std::process::Command::new(&python)
                .args(["-m", "pythonfmu", "build", "-f"])
                .arg(examples.join(script))
                .arg("-d")
                .arg(&dir)
                .output()
                .map_err(|e| format!("{}: {e}", python.display()))?;
            if !out.status.success() {
                return Err(format!("pythonfmu build {script}: {}", String::from_utf8_lossy(&out.stderr)));
            }
        }
        // pythonfmu's binary embeds the Python of its host process: load libpython first, with
        // the interpreter's home and module path (as tests/test_rust_master.py does)
        let info = std::process::Command::new(&python)
            .args([
                "-c",
                "import os, sys, sysconfig; from pathlib import Path\n\
                 names = [sysconfig.get_config_var(v) for v in ('INSTSONAME', 'LDLIBRARY')]\n\
                 libs = [str(Path(d) / n) for d in (sysconfig.get_config_var('LIBDIR'), '/usr/lib/x86_64-linux-gnu') for n in names\n\
                         if d and n and n.endswith(('.so', '.so.1.0')) and (Path(d) / n).exists()]\n\
                 print(sys.base_prefix); print(os.pathsep.join(p for p in sys.path if p)); print(libs[0] if libs else '')",
            ])
            .output()
            .map_err(|e| e.to_string())?;
        let text = String::from_utf8_lossy(&info.stdout).to_string();
        let lines: Vec<&str> = text.lines().collect();
        let [home, path, lib] = lines[..] else { return Err(format!("python's sysconfig: {text}")) };
        if lib.is_empty() {
            return Err("no shared libpython for the venv's interpreter: the pythonfmu plants cannot be loaded".into());
        }
        std::env::set_var("PYTHONHOME", home);
        std::env::set_var("PYTHONPATH", path);
        webtension_core::load::preload(Path::new(lib))?;
        let vendor_map = dir.join("vendor_roll.map.toml");
        std::fs::copy(examples.join("vendor_roll.map.toml"), &vendor_map).map_err(|e| e.to_string())?;
        Ok(Plants { py: dir.join("PyWebPlant.fmu"), vendor: dir.join("VendorRoll.fmu"), dir, dist, vendor_map })
    });
    match p {
        Ok(p) => Some(p),
        Err(why) => skip(why),
    }
}

const VENDOR_MAP: &str = "[variables]\ntension = \"web_force\"\nomega_u = \"unwind_speed\"\nomega_r = \"rewind_speed\"\ntheta_u = \"unwind_angle\"\ntheta_r = \"rewind_angle\"\nu_u = \"unwind_drive\"\nu_r = \"rewind_drive\"\n";

fn write(p: &Plants, name: &str, text: &str) -> PathBuf {
    let path = p.dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

// ------------------------------------------------------------------------------ edited FMUs

/// The `<ScalarVariable>` element of `name`: its byte range in `xml`.
fn variable(xml: &str, name: &str) -> std::ops::Range<usize> {
    let start = xml.find(&format!("<ScalarVariable name=\"{name}\"")).unwrap_or_else(|| panic!("no variable {name}"));
    let end = start + xml[start..].find("</ScalarVariable>").expect("a closed element");
    start..end
}

fn in_variable(xml: &mut String, name: &str, from: &str, to: &str) {
    let r = variable(xml, name);
    let edited = xml[r.clone()].replacen(from, to, 1);
    assert_ne!(edited, xml[r.clone()], "{name}: no {from}");
    xml.replace_range(r, &edited);
}

fn remove_element(xml: &mut String, open: &str, close: &str) {
    let start = xml.find(open).unwrap_or_else(|| panic!("no {open}"));
    let end = start + xml[start..].find(close).expect("closed") + close.len();
    xml.replace_range(start..end, "");
}

/// The edits of the Python tests (tests/test_plant_contract.py), on the model description's text.
fn edit(name: &str, xml: &mut String) {
    match name {
        "missing_tension" => in_variable(xml, "tension", "name=\"tension\"", "name=\"web_tension\""),
        "omega_param" => {
            in_variable(xml, "omega_u", "causality=\"output\"", "causality=\"parameter\" variability=\"fixed\"");
            in_variable(xml, "omega_u", "<Real/>", "<Real start=\"0\"/>");
        }
        "undefined_rpm" => remove_element(xml, "<Unit name=\"rpm\">", "</Unit>"),
        "force_mm" => in_variable(xml, "web_force", "unit=\"kN\"", "unit=\"mm\""),
        "three" => {
            edit("missing_tension", xml);
            edit("omega_param", xml);
            in_variable(xml, "u_r", "<Real start=\"0\"/>", "<Real start=\"0\" unit=\"rpm\"/>");
        }
        "declare" => {
            let before = &xml[..variable(xml, "unwind_drive").start];
            let index = before.matches("<ScalarVariable ").count() + 1;
            *xml = xml.replace("dependencies=\"\"", &format!("dependencies=\"{index}\""));
        }
        "strip" => {
            remove_element(xml, "<UnitDefinitions>", "</UnitDefinitions>");
            while let Some(i) = xml.find(" unit=\"") {
                let end = i + 7 + xml[i + 7..].find('"').expect("closed");
                xml.replace_range(i..=end, "");
            }
        }
        "drop" => {
            for n in ["tension_0", "R_u0", "C_su", "C_u", "b_u"] {
                in_variable(xml, n, &format!("name=\"{n}\""), &format!("name=\"vendor_{n}\""));
            }
        }
        other => panic!("no edit {other}"),
    }
}

/// A copy of `fmu` (as `dest`) whose modelDescription.xml went through `edits`.
fn edited(fmu: &Path, dest: &Path, edits: &[&str]) -> PathBuf {
    use std::io::{Read, Write};
    let mut zin = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    let mut zout = zip::ZipWriter::new(std::fs::File::create(dest).unwrap());
    for i in 0..zin.len() {
        let mut f = zin.by_index(i).unwrap();
        let name = f.name().to_string();
        let mut data = Vec::new();
        f.read_to_end(&mut data).unwrap();
        if name == "modelDescription.xml" {
            let mut xml = String::from_utf8(data).unwrap();
            for e in edits {
                edit(e, &mut xml);
            }
            data = xml.into_bytes();
        }
        let opts = zip::write::SimpleFileOptions::default().unix_permissions(f.unix_mode().unwrap_or(0o644));
        if f.is_dir() {
            zout.add_directory(name.as_str(), opts).unwrap();
        } else {
            zout.start_file(name.as_str(), opts).unwrap();
            zout.write_all(&data).unwrap();
        }
    }
    zout.finish().unwrap();
    dest.to_path_buf()
}

fn controller(p: &Plants) -> PathBuf {
    p.dist.join("TensionController.fmu")
}

fn check(fmu: &Path, map: Option<&Path>, assume: bool) -> Report {
    check_plant(fmu, map, assume).unwrap_or_else(|e| panic!("{e}"))
}

// ------------------------------------------------------------------------------ what passes

#[test]
fn webplant_meets_the_contract_as_it_is() {
    let Some(p) = plants() else { return };
    let r = check(&p.dist.join("WebPlant.fmu"), None, false);
    assert!(r.ok() && r.warnings.is_empty() && r.notes.is_empty(), "{}", r.text());
    assert!(r.rows.iter().all(|row| row.status == Status::Found));
    assert_eq!(r.rows.iter().map(|row| row.term.name).collect::<Vec<_>>(), CONTRACT.map(|t| t.name));
    let c = r.coupling.as_ref().unwrap();
    assert!(c.nontrivial().is_empty() && c.canonical() == "{}" && r.summary().is_empty());
    assert_eq!(r.rows[0].depends, "nothing");
    assert!(r.text().ends_with("WebPlant.fmu meets the plant contract (docs/plant-contract.md)"));
}

#[test]
fn the_vendor_plant_is_mapped_with_its_declared_units() {
    let Some(p) = plants() else { return };
    let r = check(&p.vendor, Some(&p.vendor_map), false);
    assert!(r.ok() && r.warnings.is_empty(), "{}", r.text());
    let c = r.coupling.as_ref().unwrap();
    let a = |n: &str| c.get(n).unwrap();
    assert_eq!((a("tension").name.as_str(), a("tension").factor, a("tension").offset), ("web_force", 1000.0, 0.0));
    assert_eq!(a("omega_u").factor, 0.10471975511965977); // rpm, the <BaseUnit factor> as declared
    assert_eq!(a("theta_r").factor, 0.017453292519943295); // deg
    assert_eq!((a("u_u").name.as_str(), a("u_u").factor), ("unwind_drive", 0.001)); // mV
    assert_eq!((a("C_su").name.as_str(), a("C_su").converts()), ("unwind_stiction", false));
    assert!(r.rows.iter().all(|row| row.status == Status::Mapped));
    // the package sees contract names in SI
    let (md, _) = contract::read_fmu(&p.vendor).unwrap();
    let view = c.view(&md);
    let t0: f64 = view.variable("tension_0").unwrap().start.as_ref().unwrap().parse().unwrap();
    assert!((t0 - 4.903325).abs() <= 4.903325 * 1e-15, "{t0}");
    assert_eq!(view.variable("R_u0").unwrap().unit.as_deref(), Some("m"));
    assert!(view.variable("web_force").is_none());
}

#[test]
fn no_dependencies_is_an_algebraic_loop_unless_assumed() {
    let Some(p) = plants() else { return };
    let r = check(&p.py, None, false);
    let looped: Vec<&str> = r
        .problems
        .iter()
        .filter_map(|e| match e {
            ContractError::AlgebraicLoop { contract, by_default: true, inputs, .. } if inputs == &["u_u", "u_r"] => {
                Some(*contract)
            }
            _ => None,
        })
        .collect();
    assert_eq!(looped, ["tension", "omega_u", "omega_r", "theta_u", "theta_r"], "{:?}", r.problems);
    assert!(r.hints.iter().any(|h| h.contains("dependencies=\"\"") && h.contains("--assume-no-feedthrough")));
    let assumed = check(&p.py, None, true);
    assert!(assumed.ok() && assumed.coupling.as_ref().unwrap().no_feedthrough);
    assert!(assumed.notes.iter().any(|n| n.starts_with("--assume-no-feedthrough: tension, omega_u")));
}

#[test]
fn a_declared_direct_dependency_is_refused_and_overriding_it_is_a_warning() {
    let Some(p) = plants() else { return };
    let fmu = edited(&p.vendor, &p.dir.join("Feedthrough.fmu"), &["declare"]);
    let r = check(&fmu, Some(&p.vendor_map), false);
    assert!(
        matches!(&r.problems[0], ContractError::AlgebraicLoop { contract: "tension", name, inputs, by_default: false }
            if name == "web_force" && inputs == &["unwind_drive"]),
        "{:?}",
        r.problems
    );
    assert!(r.problems[0].to_string().starts_with("tension (web_force): depends directly on unwind_drive (declared)"));
    let assumed = check(&fmu, Some(&p.vendor_map), true);
    assert!(assumed.ok());
    assert!(assumed
        .warnings
        .iter()
        .any(|w| w.starts_with("tension (web_force): declares a direct dependency on unwind_drive")));
}

// ------------------------------------------------------------------------------ refusals

#[test]
fn refused_before_the_run_naming_the_variable() {
    let Some(p) = plants() else { return };
    type Case<'a> = (&'a str, &'a Path, &'a [&'a str], Option<String>, fn(&ContractError) -> bool, &'a str);
    let forse = VENDOR_MAP.replace("\"web_force\"", "\"web_forse\"");
    let cases: [Case; 5] = [
        (
            "missing",
            &p.py,
            &["missing_tension"],
            None,
            |e| matches!(e, ContractError::Missing { contract: "tension", .. }),
            "missing: PyWebPlant has no variable 'tension'",
        ),
        (
            "param",
            &p.py,
            &["omega_param"],
            None,
            |e| matches!(e, ContractError::WrongCausality { contract: "omega_u", causality, variability, .. } if causality == "parameter" && variability == "fixed"),
            "is a fixed parameter, expected continuous",
        ),
        (
            "undefined",
            &p.vendor,
            &["undefined_rpm"],
            Some(VENDOR_MAP.into()),
            |e| matches!(e, ContractError::UndefinedUnit { contract: "omega_u", unit, .. } if unit == "rpm"),
            "unit 'rpm' is not defined",
        ),
        (
            "dimension",
            &p.vendor,
            &["force_mm"],
            Some(VENDOR_MAP.into()),
            |e| matches!(e, ContractError::WrongDimension { contract: "tension", source_of: UnitSource::Declared(u), .. } if u == "mm"),
            "is m, expected N (kg m s^-2)",
        ),
        (
            "nosuch",
            &p.vendor,
            &[],
            Some(forse),
            |e| matches!(e, ContractError::MappedVariableMissing { contract: "tension", name, hint: Some(h), .. } if name == "web_forse" && h == "web_force"),
            "no variable 'web_forse' (did you mean 'web_force'?)",
        ),
    ];
    for (name, base, edits, mapping, is, says) in cases {
        let fmu = if edits.is_empty() {
            base.to_path_buf()
        } else {
            edited(base, &p.dir.join(format!("Bad_{name}.fmu")), edits)
        };
        let map = mapping.map(|m| write(p, &format!("bad_{name}.toml"), &m));
        let r = check(&fmu, map.as_deref(), true);
        let mine: Vec<&ContractError> = r.problems.iter().filter(|e| is(e)).collect();
        assert_eq!(mine.len(), 1, "{name}: {:?}", r.problems);
        assert!(mine[0].to_string().contains(says), "{name}: {}", mine[0]);
        match couple(&fmu, map.as_deref(), true) {
            Err(ContractError::Refused { fmu: f, problems, .. }) => {
                assert_eq!(f, fmu.display().to_string());
                assert!(problems.iter().any(is), "{name}");
            }
            other => panic!("{name}: {other:?}"),
        }
        let refused = couple(&fmu, map.as_deref(), true).unwrap_err().to_string();
        let label = mine[0].to_string().split(':').next().unwrap().to_string();
        assert!(refused.lines().any(|l| l.starts_with(&format!("plant {}: {label}:", fmu.display()))), "{refused}");
    }
}

#[test]
fn every_problem_is_listed_not_only_the_first() {
    let Some(p) = plants() else { return };
    let r = check(&edited(&p.py, &p.dir.join("Three.fmu"), &["three"]), None, true);
    assert_eq!(r.problems.iter().map(|e| e.contract().unwrap()).collect::<Vec<_>>(), ["tension", "omega_u", "u_r"]);
    let third = r.problems[2].to_string();
    assert!(third.contains("<Unit name=\"rpm\"><BaseUnit s=\"-1\" rad=\"1\" factor=\"0.10471975511965977\"/></Unit>"));
    assert!(third.contains("u_r = { name = \"u_r\", unit = \"rpm\" }"), "{third}");
}

#[test]
fn mapping_file_problems_are_listed_each_naming_the_entry() {
    let Some(p) = plants() else { return };
    let bad = write(
        p,
        "bad.toml",
        "colour = \"red\"\n[variables]\ntenson = \"T\"\nomega_u = { name = \"w\", unit = \"rpm\", factor = 2.0 }\nomega_r = { name = \"w\" }\ntheta_u = { name = \"a\", factor = 0 }\ntheta_r = { nme = \"b\" }\nu_u = { name = \"v\", unit = \"volt\" }\n",
    );
    let r = check(&p.py, Some(&bad), false);
    let prefix = format!("{}: ", bad.display());
    let got: Vec<String> =
        r.problem_texts().iter().filter_map(|t| t.strip_prefix(&prefix).map(str::to_string)).collect();
    assert_eq!(got.len(), 8, "{got:?}");
    assert!(got[7].starts_with("[variables] u_u: unknown unit 'volt'"), "{got:?}");
    let names: Vec<&str> = CONTRACT.iter().map(|t| t.name).collect();
    assert_eq!(
        got[..7],
        [
            "unknown key 'colour' (known: format, [variables])".to_string(),
            format!(
                "[variables] tenson: not a contract variable (did you mean 'tension'?); the contract's are: {}",
                names.join(", ")
            ),
            "[variables] omega_u: give either unit or factor/offset, not both".into(),
            "[variables] omega_r: 'w' is mapped twice (also to omega_u)".into(),
            "[variables] theta_u: factor 0 would lose the value".into(),
            "[variables] theta_r: unknown key(s) nme (known: name, unit, factor, offset)".into(),
            "[variables] theta_r: no name (the model's variable, e.g. name = \"web_force\")".into(),
        ]
    );
    assert!(matches!(&r.problems[0], ContractError::UnknownKey { key, .. } if key == "colour"));
    assert!(
        matches!(&r.problems[3], ContractError::MappedTwice { entry, name, other, .. } if entry == "omega_r" && name == "w" && other == "omega_u")
    );
    let not_toml = write(p, "x.toml", "[variables\n");
    let r = check(&p.py, Some(&not_toml), false);
    assert!(matches!(&r.problems[0], ContractError::NotToml { file, .. } if *file == not_toml.display().to_string()));
    assert!(r.problems[0].to_string().starts_with(&format!("{}: not TOML", not_toml.display())));
}

#[test]
fn misspelled_names_get_difflibs_hints() {
    let Some(p) = plants() else { return };
    let m = write(
        p,
        "typos.toml",
        "[variables]\ntenson = \"web_force\"\nOmega_u = \"unwind_speed\"\nthetar = \"rewind_angle\"\nRu0 = \"unwind_radius_start\"\nfriction = \"unwind_coulomb\"\n",
    );
    let r = check(&p.vendor, Some(&m), false);
    let hints: Vec<(&str, Option<&str>)> = r
        .problems
        .iter()
        .filter_map(|e| match e {
            ContractError::NotAContractVariable { entry, hint, .. } => Some((entry.as_str(), hint.as_deref())),
            _ => None,
        })
        .collect();
    // difflib.get_close_matches(entry, contract names, n=1, cutoff=0.6) in Python 3.11
    assert_eq!(
        hints,
        [
            ("tenson", Some("tension")),
            ("Omega_u", Some("omega_u")),
            ("thetar", Some("theta_r")),
            ("Ru0", Some("R_u0")),
            ("friction", None)
        ]
    );
    // and a model's variable misspelled in a mapping
    let m = write(
        p,
        "typo2.toml",
        &VENDOR_MAP.replace("\"unwind_speed\"", "\"unwind_sped\"").replace("\"rewind_angle\"", "\"rewnd_angel\""),
    );
    let r = check(&p.vendor, Some(&m), false);
    let hints: Vec<(&str, Option<&str>)> = r
        .problems
        .iter()
        .filter_map(|e| match e {
            ContractError::MappedVariableMissing { name, hint, .. } => Some((name.as_str(), hint.as_deref())),
            _ => None,
        })
        .collect();
    assert_eq!(hints, [("unwind_sped", Some("unwind_speed")), ("rewnd_angel", Some("rewind_angle"))]);
}

#[test]
fn a_declared_unit_wins_and_a_mapping_unit_against_it_is_refused() {
    let Some(p) = plants() else { return };
    let m = write(p, "m.toml", &VENDOR_MAP.replace("\"web_force\"", "{ name = \"web_force\", unit = \"N\" }"));
    let r = check(&p.vendor, Some(&m), false);
    assert_eq!(
        r.problem_texts(),
        ["tension (web_force): the model declares unit 'kN'; the mapping's unit is for a variable that declares no unit: remove it"]
    );
    assert!(
        matches!(&r.problems[0], ContractError::UnitOverDeclared { contract: "tension", declared, mapping_unit: true, .. } if declared == "kN")
    );
}

// ------------------------------------------------------------------------------ units and signs

#[test]
fn a_mapping_gives_units_to_a_model_that_declares_none() {
    let Some(p) = plants() else { return };
    let bare = edited(&p.vendor, &p.dir.join("Bare.fmu"), &["strip"]);
    let declared = check(&p.vendor, Some(&write(p, "a.toml", VENDOR_MAP)), false).coupling.unwrap();
    let units = [("tension", "kN"), ("omega_u", "rpm"), ("omega_r", "rpm"), ("theta_u", "deg"), ("theta_r", "deg")];
    let mut text = String::from("[variables]\n");
    for (c, u) in units {
        text += &format!("{c} = {{ name = \"{}\", unit = \"{u}\" }}\n", declared.get(c).unwrap().name);
    }
    text += "u_u = { name = \"unwind_drive\", factor = 0.001 }\nu_r = { name = \"rewind_drive\", factor = 1e-3, offset = 0 }\n";
    let r = check(&bare, Some(&write(p, "b.toml", &text)), false);
    assert!(r.ok(), "{}", r.text());
    assert_eq!(r.coupling.unwrap().master_aliases(), declared.master_aliases());
    let no_unit = check(&bare, Some(&write(p, "c.toml", VENDOR_MAP)), false);
    assert!(no_unit.ok() && no_unit.coupling.as_ref().unwrap().get("tension").unwrap().factor == 1.0);
    assert!(no_unit.warnings.iter().any(|w| w.contains("declare no unit, taken as the contract's: tension [N]")));
}

#[test]
fn the_trial_finds_a_sign_the_other_way_round() {
    let Some(p) = plants() else { return };
    let _running = RUNNING.lock().unwrap_or_else(|e| e.into_inner());
    type Is = fn(&ContractError) -> bool;
    let cases: [(&str, &str, Is, &str); 6] = [
        (
            "omega_u = { name = \"omega_u\", factor = -1 }",
            "omega_u",
            |e| matches!(e, ContractError::SpeedSign { speed: "omega_u", value } if *value < 0.0),
            "pulls the unwind roll forward (omega_u > 0)",
        ),
        (
            "omega_r = { name = \"omega_r\", factor = -1 }",
            "omega_r",
            |e| matches!(e, ContractError::SpeedSign { speed: "omega_r", value } if *value > 0.0),
            "pulls the rewind roll back (omega_r < 0)",
        ),
        (
            "u_u = { name = \"u_u\", factor = -1 }",
            "u_u",
            |e| matches!(e, ContractError::UuDoesNotBrake { .. }),
            "a positive u_u must brake the unwind roll",
        ),
        (
            "u_r = { name = \"u_r\", factor = -1 }",
            "u_r",
            |e| matches!(e, ContractError::UrDoesNotDrive { .. }),
            "a positive u_r must drive the rewind roll forward",
        ),
        (
            "theta_u = { name = \"theta_u\", offset = 1.0 }",
            "theta_u",
            |e| matches!(e, ContractError::AngleAtStart { angle: "theta_u", value } if *value == 1.0),
            "reads 1.0 rad at the start",
        ),
        (
            "tension = { name = \"tension\", factor = -1 }",
            "tension",
            |e| matches!(e, ContractError::TensionAtStart { value, tension_0 } if *value == -*tension_0),
            "reads -4.903325 N at the start although",
        ),
    ];
    for (i, (entry, named, is, says)) in cases.into_iter().enumerate() {
        let m = write(p, &format!("sign{i}.toml"), &format!("[variables]\n{entry}\n"));
        let mut r = check(&p.py, Some(&m), true);
        assert!(r.ok());
        run_trial(&mut r, &p.py, Some(&controller(p)));
        let mine: Vec<&ContractError> = r.problems.iter().filter(|e| e.contract() == Some(named)).collect();
        assert!(!mine.is_empty() && is(mine[0]) && mine[0].to_string().contains(says), "{named}: {:?}", r.problems);
        assert!(r.coupling.is_none(), "a trial that finds a problem drops the coupling");
    }
}

#[test]
fn the_trial_passes_for_ours_and_the_examples() {
    let Some(p) = plants() else { return };
    let _running = RUNNING.lock().unwrap_or_else(|e| e.into_inner());
    let plant = p.dist.join("WebPlant.fmu");
    for (fmu, m, assume) in
        [(&plant, None, false), (&p.py, None, true), (&p.vendor, Some(p.vendor_map.as_path()), false)]
    {
        let mut r = check(fmu, m, assume);
        run_trial(&mut r, fmu, Some(&controller(p)));
        assert!(r.ok() && r.trial.len() >= 12, "{}", r.text());
        assert!(r.warnings.iter().all(|w| !w.starts_with("trial:")), "{}", r.text());
        // every consistency ratio of ours and the examples is 1 within 0.5 %
        for l in &r.trial[7..] {
            let ratio: f64 = l.split_whitespace().last().unwrap().parse().unwrap();
            assert!((ratio - 1.0).abs() < 5e-3, "{l}");
        }
        assert_eq!(
            r.trial[1].split_whitespace().collect::<Vec<_>>(),
            "at t = 0: theta_u = 0, theta_r = 0, omega_u = 0, omega_r = 0".split_whitespace().collect::<Vec<_>>()
        );
        assert_eq!(r.trial[2].split_whitespace().take(3).collect::<Vec<_>>(), ["tension", "=", "4.90332"]);
        assert!(r.coupling.is_some());
    }
    let mut r = check(&p.py, None, true);
    run_trial(&mut r, &p.py, None);
    assert!(r.trial.is_empty() && r.notes.last().unwrap().starts_with("trial skipped: no controller FMU"));
}

#[test]
fn a_plant_without_tension_0_r_u0_and_c_su_takes_them_from_the_controller() {
    let Some(p) = plants() else { return };
    let fmu = edited(&p.py, &p.dir.join("Dropped.fmu"), &["drop"]);
    let r = check(&fmu, None, true);
    assert!(r.ok());
    let notes: Vec<&str> = r.notes.iter().take(5).map(|n| n.split(':').next().unwrap()).collect();
    assert_eq!(notes, ["tension_0", "R_u0", "C_su", "C_u", "b_u"]);
    let (md, _) = contract::read_fmu(&fmu).unwrap();
    let (cmd, _) = contract::read_fmu(&controller(p)).unwrap();
    assert!(webtension_core::trial::case4_start(&r.coupling.unwrap().view(&md), &cmd).unwrap().is_empty());
}

#[test]
fn files_that_do_not_exist_are_errors_not_problems() {
    let Some(p) = plants() else { return };
    let nope = p.dir.join("Nope.fmu");
    let e = check_plant(&nope, None, false).unwrap_err();
    assert!(matches!(&e, ContractError::NoSuchFile { path } if *path == nope.display().to_string()));
    assert_eq!(e.to_string(), format!("{}: no such file", nope.display()));
    let map = p.dir.join("nope.toml");
    let e = check_plant(&p.py, Some(&map), false).unwrap_err();
    assert!(matches!(&e, ContractError::Unreadable { .. }));
    assert_eq!(e.to_string(), format!("[Errno 2] No such file or directory: '{}'", map.display()));
}

// ------------------------------------------------------------------------------ the Python checker's texts

fn normalize(dist: &Path, dir: &Path, s: &str) -> String {
    let s = s.replace(&dist.display().to_string(), "<dist>").replace(&dir.display().to_string(), "<dir>");
    // GUIDs: 8-4-4-4-12 hex digits
    let mut out = String::new();
    let b = s.as_bytes();
    let mut i = 0;
    let shape = [8, 4, 4, 4, 12];
    'scan: while i < b.len() {
        let mut j = i;
        for (k, n) in shape.iter().enumerate() {
            if j + n > b.len() || !b[j..j + n].iter().all(|c| c.is_ascii_hexdigit() && !c.is_ascii_uppercase()) {
                out.push(b[i] as char);
                i += 1;
                continue 'scan;
            }
            j += n;
            if k < 4 {
                if b.get(j) != Some(&b'-') {
                    out.push(b[i] as char);
                    i += 1;
                    continue 'scan;
                }
                j += 1;
            }
        }
        out.push_str("<guid>");
        i = j;
    }
    out
}

#[test]
fn the_reports_are_the_python_checkers_byte_for_byte() {
    let Some(p) = plants() else { return };
    let _running = RUNNING.lock().unwrap_or_else(|e| e.into_inner());
    let golden = common::repo().join("crates/core/tests/data/plant_contract.json");
    let mut cases: serde_json::Map<String, serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&golden).unwrap()).unwrap();
    let update = std::env::var("WEBTENSION_UPDATE_GOLDEN").as_deref() == Ok("1");
    // The texts name the files, and a long name wraps a line earlier: the folders are named
    // as they were for the Python checker, relative to the crate (cargo test's working folder).
    assert!(Path::new("tests/plant_contract.rs").exists(), "run from crates/core (as cargo test does)");
    let (dir, dist) = (PathBuf::from("../../target/contract-golden"), PathBuf::from("../../dist"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["PyWebPlant.fmu", "VendorRoll.fmu", "vendor_roll.map.toml"] {
        std::fs::copy(p.dir.join(f), dir.join(f)).unwrap();
    }
    let mut failed = Vec::new();
    for (name, case) in cases.iter_mut() {
        let base = case["base"].as_str().unwrap().to_string();
        let src = if base == "WebPlant" { dist.join("WebPlant.fmu") } else { dir.join(format!("{base}.fmu")) };
        let fmu = match case["edit"].as_str() {
            Some(e) => edited(&src, &dir.join(format!("{base}_{e}.fmu")), &[e]),
            None => src,
        };
        let map = case["mapping"].as_array().map(|m| {
            let path = dir.join(m[0].as_str().unwrap());
            if let Some(text) = m[1].as_str() {
                std::fs::write(&path, text).unwrap();
            }
            path
        });
        let assume = case["assume"].as_bool().unwrap();
        let mut r = check(&fmu, map.as_deref(), assume);
        let refused = match couple(&fmu, map.as_deref(), assume) {
            Ok(_) => String::new(),
            Err(e) => e.to_string(),
        };
        if case["trial"].as_bool().unwrap() && r.ok() {
            run_trial(&mut r, &fmu, Some(&dist.join("TensionController.fmu")));
        }
        let got = serde_json::json!({
            "text": normalize(&dist, &dir, &r.text()),
            "summary": normalize(&dist, &dir, &r.summary()),
            "problems": r.problem_texts().iter().map(|t| normalize(&dist, &dir, t)).collect::<Vec<_>>(),
            "refused": normalize(&dist, &dir, &refused),
        });
        for key in ["text", "summary", "problems", "refused"] {
            // WebPlant changes with the project: its rows and verdict are held above, not its text
            if base == "WebPlant" && key == "text" {
                continue;
            }
            if case[key] != got[key] {
                if update {
                    case[key] = got[key].clone();
                } else {
                    failed.push(format!("{name}.{key}:\n--- python\n{}\n--- core\n{}", case[key], got[key]));
                }
            }
        }
    }
    if update {
        std::fs::write(&golden, serde_json::to_string_pretty(&cases).unwrap() + "\n").unwrap();
    }
    assert!(failed.is_empty(), "{}", failed.join("\n\n"));
}

#[test]
fn the_trial_refuses_a_unit_scale_error_naming_the_variable_and_the_unit_it_looks_like() {
    let Some(p) = plants() else { return };
    let _running = RUNNING.lock().unwrap_or_else(|e| e.into_inner());
    // PyWebPlant declares no units: a mapping that converts a variable it should not, or
    // that misses a conversion, is the unit error a third-party model makes
    let cases = [
        ("u_u = { name = \"u_u\", unit = \"mV\" }", "u_u", 1e3, "u_u looks like mV: ×1000 too strong"),
        (
            "omega_u = { name = \"omega_u\", factor = 9.549296585513721 }",
            "omega_u",
            0.1,
            "omega_u looks like rpm: ×0.1047",
        ),
        (
            "tension = { name = \"tension\", factor = 0.001 }\ntension_0 = { name = \"tension_0\", factor = 0.001 }",
            "tension",
            1e3,
            "tension looks like kN: ×1000",
        ),
        ("R_u = { name = \"R_u\", factor = 1000 }", "R_u", 1e-3, "R_u looks like mm: ×0.001"),
        (
            "theta_u = { name = \"theta_u\", factor = 57.29577951308232 }",
            "theta_u",
            57.3,
            "theta_u looks like degrees: ×0.01745",
        ),
    ];
    for (i, (entry, variable, near, says)) in cases.into_iter().enumerate() {
        let m = write(p, &format!("scale{i}.toml"), &format!("[variables]\n{entry}\n"));
        let mut r = check(&p.py, Some(&m), true);
        assert!(r.ok(), "{}", r.text());
        run_trial(&mut r, &p.py, Some(&controller(p)));
        let found: Vec<&ContractError> =
            r.problems.iter().filter(|e| matches!(e, ContractError::ScaleError { .. })).collect();
        assert_eq!(found.len(), 1, "{entry}: {}", r.text());
        let ContractError::ScaleError { variable: v, ratio, looks_like, .. } = found[0] else { unreachable!() };
        assert_eq!(*v, variable, "{entry}");
        assert!((ratio / near).max(near / ratio) < 1.5, "{entry}: ratio {ratio}");
        assert!(looks_like.contains(says), "{entry}: {looks_like}");
        assert!(r.coupling.is_none(), "refused");
        // and a run on it is refused before it starts, with the same problem
        let e = webtension_core::trial::couple_tried(&p.py, Some(&m), true, &controller(p)).unwrap_err();
        assert!(e.to_string().contains(says), "{e}");
    }
    // a drive twice as strong is another plant, not a unit error: it passes; five times as
    // strong passes with a warning
    for (factor, warned) in [(0.5, false), (0.2, true)] {
        let m = write(p, "stronger.toml", &format!("[variables]\nu_u = {{ name = \"u_u\", factor = {factor} }}\n"));
        let mut r = check(&p.py, Some(&m), true);
        run_trial(&mut r, &p.py, Some(&controller(p)));
        assert!(r.ok(), "{}", r.text());
        assert_eq!(r.warnings.iter().any(|w| w.starts_with("trial: u_u's torque")), warned, "{}", r.text());
    }
}
