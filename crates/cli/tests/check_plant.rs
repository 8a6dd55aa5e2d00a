//! `webtension check-plant`: the report of the core's checker on stdout, the exit status of
//! `webtension-cosim check-plant` (0 meets the contract, 2 does not or a file does not exist).
//! Needs dist/ (`./build-fmu`); skipped without it unless WEBTENSION_REQUIRE_FMUS=1.

use std::process::Command;
use webtension_core::{contract, trial};

#[path = "../../../tests/common/mod.rs"]
mod common;

fn check_plant(args: &[&std::ffi::OsStr]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_webtension")).arg("check-plant").args(args).output().unwrap();
    (out.status.code().unwrap(), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn webplant_meets_the_contract_and_the_report_is_the_cores() {
    let Some(plant) = common::fmu("WebPlant") else { return };
    let dist = plant.parent().unwrap();
    let (code, out, err) = check_plant(&[plant.as_os_str(), "--no-trial".as_ref()]);
    assert_eq!(code, 0, "{err}");
    let report = contract::check_plant(&plant, None, false).unwrap();
    assert_eq!(out, report.text() + "\n");
    assert!(out.ends_with("WebPlant.fmu meets the plant contract (docs/plant-contract.md)\n"), "{out}");
    // with the trial: the controller from --dist
    let (code, out, err) = check_plant(&[plant.as_os_str(), "--dist".as_ref(), dist.as_os_str()]);
    assert_eq!(code, 0, "{err}");
    let mut report = contract::check_plant(&plant, None, false).unwrap();
    trial::run_trial(&mut report, &plant, Some(&dist.join("TensionController.fmu")));
    assert_eq!(out, report.text() + "\n");
    assert!(
        out.contains("\ntrial: the model alone from the Case 4 start, 20 ms with the drive voltages held:\n"),
        "{out}"
    );
}

#[test]
fn a_plant_that_does_not_meet_the_contract_and_files_that_do_not_exist_exit_with_2() {
    let Some(plant) = common::fmu("WebPlant") else { return };
    let dir = tempfile::tempdir().unwrap();
    let map = dir.path().join("m.toml");
    std::fs::write(&map, "[variables]\ntension = \"web_tension\"\n").unwrap();
    let (code, out, _) = check_plant(&[plant.as_os_str(), "--map".as_ref(), map.as_os_str()]);
    assert_eq!(code, 2, "{out}");
    let report = contract::check_plant(&plant, Some(&map), false).unwrap();
    assert_eq!(out, report.text() + "\n");
    assert_eq!(
        report.problem_texts(),
        ["tension: the mapping names 'web_tension', but WebPlant has no variable 'web_tension' (did you mean 'tension'?)"]
    );
    assert!(out.ends_with("does not meet the plant contract: 1 problem(s); a run is refused\n"), "{out}");
    assert!(!out.contains("\ntrial: "), "no trial for a plant that fails the check");
    let nope = dir.path().join("Nope.fmu");
    let (code, out, err) = check_plant(&[nope.as_os_str()]);
    assert_eq!((code, out.as_str()), (2, ""));
    assert_eq!(err, format!("webtension check-plant: {}: no such file\n", nope.display()));
    let (code, _, err) = check_plant(&[
        plant.as_os_str(),
        "--map".as_ref(),
        dir.path().join("nope.toml").as_os_str(),
        "--no-trial".as_ref(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("No such file or directory") && err.contains("nope.toml"), "{err}");
}
