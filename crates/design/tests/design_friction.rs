//! Friction identification (31), Fig. 10, through WebPlant.fmu (loaded with the fmi-rs
//! importer, web detached by its `web_attached` parameter) and through the Rust plant.
//! Needs `dist/WebPlant.fmu` (`./build-fmu`; without it the FMU tests skip with a message).

use webtension::plant::PlantParams;
use webtension_design::friction::{identify_fmu, identify_plant, FrictionId};
use webtension_design::params::FrictionIdSpec;

#[path = "../../../tests/common/mod.rs"]
mod common;

/// A plant with other friction and inertia: more bearing friction, Coulomb friction large
/// enough that the lowest voltage of the series (0.5 V) leaves the roll stuck.
fn other_plant() -> PlantParams {
    PlantParams { b_u: 8.0e-4, C_u: 0.06, C_su: 0.06, J_fix_u: 1.2e-3, ..PlantParams::default() }
}

fn check(f: &FrictionId, p: &PlantParams) {
    assert!((f.b / p.b_u - 1.0).abs() < 0.02, "b = {} vs true {} ({})", f.b, p.b_u, f.source);
    assert!((f.C / p.C_u - 1.0).abs() < 0.02, "C = {} vs true {} ({})", f.C, p.C_u, f.source);
    // each steady state obeys K_u |u| = C + b ω of the true plant
    for s in f.samples.iter().filter(|s| !s.stuck) {
        let w = (s.torque - p.C_u) / p.b_u;
        assert!((s.omega - w).abs() < 1e-3 * w, "ω = {} vs {w} at {} V", s.omega, s.u);
    }
}

#[test]
fn fmu_recovers_default_friction() {
    let Some(fmu) = common::fmu("WebPlant") else { return };
    let p = PlantParams::default();
    let f = identify_fmu(&fmu, &p, &FrictionIdSpec::default()).unwrap();
    assert!(f.source.starts_with("fmu:"));
    assert_eq!(f.samples.len(), 8);
    assert!(f.samples.iter().all(|s| !s.stuck && s.u < 0.0));
    check(&f, &p);
}

#[test]
fn fmu_recovers_other_friction_and_reports_stuck_voltages() {
    let Some(fmu) = common::fmu("WebPlant") else { return };
    let p = other_plant();
    let f = identify_fmu(&fmu, &p, &FrictionIdSpec::default()).unwrap();
    // 0.5 V · K_u = 0.049 N m < C_s = 0.06 N m: stuck, left out of the fit
    assert!(f.samples[0].stuck && f.samples[0].omega.abs() < 1e-9, "{:?}", f.samples[0]);
    assert!(f.samples[1..].iter().all(|s| !s.stuck));
    check(&f, &p);
}

#[test]
fn rust_plant_gives_the_same_identification() {
    let Some(fmu) = common::fmu("WebPlant") else { return };
    for p in [PlantParams::default(), other_plant()] {
        let a = identify_plant(&p, &FrictionIdSpec::default()).unwrap();
        check(&a, &p);
        let b = identify_fmu(&fmu, &p, &FrictionIdSpec::default()).unwrap();
        assert!((a.b / b.b - 1.0).abs() < 1e-6 && (a.C / b.C - 1.0).abs() < 1e-6);
    }
}
