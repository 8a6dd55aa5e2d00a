//! The co-simulation master (crates/core) on dist/WebTensionSystem.ssp, from Rust: the order
//! derived from the ModelStructure, the paper's Case 4 numbers (docs/model.md §5 reference
//! table), and a second run on the same instances (fmi2Reset) equal to the first bit for bit.
//! Needs dist/ (`./build-fmu`); skipped without it unless WEBTENSION_REQUIRE_FMUS=1.

use webtension_core::setup::{self, Options};
use webtension_core::system::{Conversion, Trajectory};
use webtension_core::units;

#[path = "../../../tests/common/mod.rs"]
mod common;

fn case4() -> Option<setup::Prepared> {
    common::fmu("WebPlant")?;
    let ssp = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("dist")
        .join("WebTensionSystem.ssp");
    Some(
        setup::prepare(&Options { ssp: Some(ssp), variant: Some("Case4".into()), ..Default::default() })
            .expect("the SSP"),
    )
}

fn at(tr: &Trajectory, t: f64) -> f64 {
    let k = (t / 1e-3).round() as usize;
    assert!((tr.data[k * tr.names.len()] - t).abs() < 1e-9);
    tr.data[k * tr.names.len() + 1]
}

#[test]
fn case4_follows_the_reference_table_and_a_reset_run_repeats_it_bit_for_bit() {
    let Some(mut p) = case4() else { return };
    let order: Vec<&str> = p.system.order.iter().map(|&i| p.system.components[i].name.as_str()).collect();
    assert_eq!(order, ["plant", "controller"], "the plant's outputs do not feed through; the controller's do");
    p.system.prepare(&["plant.tension".into(), "controller.u_u".into()]).expect("record");
    p.system.initialize(&p.start, 0.0).expect("initialize");
    let first = p.system.run(10.0, 1e-3, false).expect("run");
    assert_eq!(first.rows(), 10_001);
    // docs/model.md §5: Case 4 at 0.5 kgf, within 0.01 kgf
    for (t, kgf) in [(1.9, 0.500), (4.5, 0.524), (6.9, 0.530), (9.9, 0.509)] {
        let x = at(&first, t) / webtension::G0;
        assert!((x - kgf).abs() <= 0.01, "t = {t} s: {x} kgf, reference {kgf}");
    }
    // the same instances again, through fmi2Reset: the same doubles
    p.system.initialize(&p.start, 0.0).expect("reset");
    let second = p.system.run(10.0, 1e-3, false).expect("run again");
    assert!(first.data.iter().zip(&second.data).all(|(a, b)| a.to_bits() == b.to_bits()));
}

#[test]
fn a_run_in_pieces_meets_the_same_points() {
    let Some(mut p) = case4() else { return };
    p.system.prepare(&["plant.tension".into()]).expect("record");
    p.system.initialize(&p.start, 0.0).expect("initialize");
    let whole = p.system.run(0.5, 1e-3, false).expect("run");
    p.system.initialize(&p.start, 0.0).expect("reset");
    let head = p.system.run(0.2, 1e-3, false).expect("first piece");
    let tail = p.system.run(0.5, 1e-3, false).expect("second piece");
    assert_eq!(head.rows() + tail.rows() - 1, whole.rows());
    let last = tail.data.len() - 2;
    assert_eq!(tail.data[last + 1].to_bits(), whole.data[whole.data.len() - 1].to_bits());
}

#[test]
fn kgf_to_newton_on_a_connection_is_one_multiplication() {
    let (kgf, n) = (units::unit("kgf").unwrap(), units::unit("N").unwrap());
    let c = Conversion::units(kgf, n);
    assert_eq!(c, Conversion { to_base: Some((9.80665, 0.0)), from_base: None });
    assert!(Conversion::units(n, n).is_identity());
    assert_eq!(Conversion::linear(1.0, 0.0), Conversion::default());
}

#[test]
fn failures_are_typed_and_an_fmu_refusal_carries_the_fmus_own_message() {
    use webtension_core::system::{RunError, Value};
    let Some(mut p) = case4() else { return };
    let e = p.system.prepare(&["plant.no_such".into()]).expect_err("an unknown variable");
    let RunError::InRecord { name, source } = &e else { panic!("{e:?}") };
    assert_eq!(name, "plant.no_such");
    assert!(
        matches!(&**source, RunError::NoVariable { instance, variable, .. } if instance == "plant" && variable == "no_such")
    );
    let e = p.system.prepare(&["tension".into()]).expect_err("not instance.variable");
    assert!(matches!(&e, RunError::InRecord { source, .. } if matches!(**source, RunError::BadName { .. })), "{e:?}");

    // the controller refuses a negative friction estimate: the run's error is the FMI call's,
    // with the FMU's logged reason in it
    let c = p.system.index("controller").expect("controller");
    p.start[c].push(("b_hat".into(), Value::Real(-1.0)));
    let e = p.system.initialize(&p.start, 0.0).expect_err("b_hat below its min");
    let RunError::Call { function, instance, status, message, .. } = &e else { panic!("{e:?}") };
    assert_eq!(
        (function.as_str(), instance.as_str(), status.as_str()),
        ("setting the start value of b_hat", "controller", "fmi2Error")
    );
    let message = message.as_deref().expect("the FMU logged why");
    assert!(message.contains("b_hat"), "{message}");
    assert!(e.to_string().ends_with(message), "{e}");

    p.start[c].pop();
    p.system.prepare(&[]).expect("record nothing");
    p.system.initialize(&p.start, 0.0).expect("initialize");
    assert_eq!(p.system.run(1.0, -1e-3, false).expect_err("a negative step"), RunError::Step { step: -1e-3 });
    p.system.run(0.01, 1e-3, false).expect("ten steps");
    assert!(matches!(p.system.run(0.005, 1e-3, false), Err(RunError::StopBeforeNow { .. })));
}

#[test]
fn a_run_refused_while_setting_it_up_says_where_with_a_typed_error() {
    use webtension_core::setup::SetupError;
    use webtension_core::system::RunError;
    let Some(_) = common::fmu("WebPlant") else { return };
    let ssp = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join("dist/WebTensionSystem.ssp");
    let opts = |sets: &[(&str, &str)]| Options {
        ssp: Some(ssp.clone()),
        variant: Some("Case4".into()),
        sets: sets.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect(),
        ..Default::default()
    };
    let e = setup::prepare(&opts(&[("plant.nope", "1")])).err().expect("no such variable");
    let SetupError::At { place, source } = &e else { panic!("{e:?}") };
    assert_eq!(place, "--set plant.nope");
    assert!(matches!(&**source, SetupError::Run(RunError::NoVariable { variable, .. }) if variable == "nope"), "{e:?}");
    let e = setup::prepare(&opts(&[("controller.tension_ref", "2 V")])).err().expect("a voltage for a force");
    assert!(
        matches!(&e, SetupError::At { source, .. } if matches!(&**source, SetupError::Unit { source: units::UnitError::Dimension { .. }, .. })),
        "{e:?}"
    );
    let e = setup::prepare(&opts(&[("controller.b_hat", "-1")])).err().expect("below min");
    assert!(
        matches!(&e, SetupError::At { source, .. } if matches!(**source, SetupError::Bound { side: "below", .. })),
        "{e:?}"
    );
    assert_eq!(setup::prepare(&Options::default()).err(), Some(SetupError::NoFmus));
    let no_ssp = Options { variant: Some("Case4".into()), ..Default::default() };
    assert_eq!(setup::prepare(&no_ssp).err(), Some(SetupError::VariantWithoutSsp));
    let e = setup::prepare(&Options { variant: Some("Case9".into()), ..opts(&[]) }).err().expect("no Case9");
    assert!(matches!(e, SetupError::Ssp(webtension_core::ssp::SspError::NoVariant { .. })), "{e:?}");
}
