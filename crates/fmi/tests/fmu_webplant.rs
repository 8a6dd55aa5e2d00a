//! WebPlant.fmu driven from Rust through the fmi-rs importer (`fmi` crate), as a host would:
//! load, instantiate, initialize, step, get/set, FMU state save/restore/serialize, free.
//! Needs `dist/WebPlant.fmu` (`./build-fmu`; the README's test command builds it first,
//! a plain `cargo test` without it skips these tests with a message).

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::traits::{FmiInstance, FmiStatus};
use webtension::plant::PlantParams;
use webtension_fmi::models::plant::VARS;

#[path = "../../../tests/common/mod.rs"]
mod common;

/// The importer of dist/WebPlant.fmu; `None` (test skipped) when it was not built.
fn import() -> Option<Fmi2Import> {
    let path = common::fmu("WebPlant")?;
    Some(fmi::import::from_path::<Fmi2Import>(path).expect("WebPlant.fmu imports"))
}

/// The value reference of a variable, by name (as a host finds it in the model description).
fn vr(name: &str) -> u32 {
    VARS.iter().position(|v| v.name == name).unwrap_or_else(|| panic!("no variable {name}")) as u32
}

/// Instantiates, sets parameters (name, value), initializes at t = 0.
fn start(imp: &Fmi2Import, params: &[(&str, f64)], inputs: &[(&str, f64)]) -> InstanceCS {
    let mut inst = imp.instantiate_cs("plant", false, false).expect("instantiate");
    inst.setup_experiment(None, 0.0, None).expect("setup");
    let vrs: Vec<u32> = params.iter().map(|p| vr(p.0)).collect();
    let vals: Vec<f64> = params.iter().map(|p| p.1).collect();
    inst.set_real(&vrs, &vals).expect("set parameters");
    Common::enter_initialization_mode(&mut inst).expect("enter init");
    let vrs: Vec<u32> = inputs.iter().map(|p| vr(p.0)).collect();
    let vals: Vec<f64> = inputs.iter().map(|p| p.1).collect();
    inst.set_real(&vrs, &vals).expect("set inputs");
    Common::exit_initialization_mode(&mut inst).expect("exit init");
    inst
}

fn get(inst: &mut InstanceCS, v: &str) -> f64 {
    let mut x = [0.0];
    inst.get_real(&[vr(v)], &mut x).expect("get_real");
    x[0]
}

fn run(inst: &mut InstanceCS, t0: f64, n: usize, h: f64) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(n);
    let mut t = t0;
    for _ in 0..n {
        inst.do_step(t, h, true).expect("do_step");
        t += h;
        out.push([get(inst, "tension"), get(inst, "omega_u"), get(inst, "theta_r")]);
    }
    out
}

#[test]
fn stuck_rolls_hold_the_tension() {
    // |R_u t - K_u u_u| <= C_s and |K_r u_r - R_r t| <= C_s: both rolls stay stuck, t constant.
    let p = PlantParams::default();
    let t0 = 5.0;
    let u_u = (p.R_u0 * t0 - 0.5 * p.C_su) / p.K_u;
    let u_r = (p.R_r0 * t0 + 0.5 * p.C_sr) / p.K_r;
    let Some(imp) = import() else { return };
    let mut inst = start(&imp, &[("tension_0", t0)], &[("u_u", u_u), ("u_r", u_r)]);
    let tr = run(&mut inst, 0.0, 2000, 1e-3);
    for s in &tr {
        assert_eq!(s[0], t0);
        assert_eq!(s[1], 0.0);
    }
}

#[test]
fn detached_unwind_spins_up_to_the_friction_balance() {
    // No web: steady state -K_u u_u = C_u + b_u omega (u_u < 0 drives the unwind forward),
    // reached with time constant J_u(R_u0)/b_u = 1.5 s; after 30 s the rest is e^-20.
    let p = PlantParams::default();
    let u_u = -2.0;
    let expect = (-p.K_u * u_u - p.C_u) / p.b_u;
    let Some(imp) = import() else { return };
    let mut inst = start(&imp, &[], &[("u_u", u_u)]);
    let mut b = [0];
    inst.set_boolean(&[vr("web_attached")], &[0]).expect_err("web_attached is fixed after initialization");
    inst.get_boolean(&[vr("web_attached")], &mut b).unwrap();
    assert_eq!(b[0], 1);
    drop(inst);
    let mut inst = imp.instantiate_cs("plant", false, false).unwrap();
    inst.setup_experiment(None, 0.0, None).unwrap();
    inst.set_boolean(&[vr("web_attached")], &[0]).unwrap();
    Common::enter_initialization_mode(&mut inst).unwrap();
    inst.set_real(&[vr("u_u")], &[u_u]).unwrap();
    Common::exit_initialization_mode(&mut inst).unwrap();
    // Variable communication step sizes: 30 s in steps of 10 ms and 20 ms.
    let mut t = 0.0;
    for i in 0..2000 {
        let h = if i % 2 == 0 { 0.01 } else { 0.02 };
        inst.do_step(t, h, true).unwrap();
        t += h;
    }
    let w = get(&mut inst, "omega_u");
    assert!((w - expect).abs() < 1e-6 * expect, "omega_u = {w}, expected {expect}");
    assert_eq!(get(&mut inst, "tension"), 0.0);
    assert!((get(&mut inst, "v_u") - w * p.R_u0).abs() < 1e-12);
}

#[test]
fn constant_torques_settle_at_the_hand_derived_steady_state() {
    // With (nearly) constant radii (h = 1e-12 m; h must be > 0) and constant drive torques the plant settles where
    //   R_u t = K_u u_u + b_u w_u + C_u,   K_r u_r = R_r t + b_r w_r + C_r,   t V_r = K L (V_r - V_u)
    // (steady state of (1)-(3)). Pick t and w_u, solve by hand for w_r, u_u, u_r, and check
    // that the FMU, started at rest, relaxes to exactly that point (slowest mode ~1.4 s).
    let p = PlantParams::default();
    let (t_ss, w_u) = (5.0, 50.0);
    let v_u = p.R_u0 * w_u;
    let v_r = v_u / (1.0 - t_ss / (p.K * p.L));
    let w_r = v_r / p.R_r0;
    let u_u = (p.R_u0 * t_ss - p.b_u * w_u - p.C_u) / p.K_u;
    let u_r = (p.R_r0 * t_ss + p.b_r * w_r + p.C_r) / p.K_r;
    let Some(imp) = import() else { return };
    let mut inst = start(&imp, &[("tension_0", t_ss), ("h", 1e-12)], &[("u_u", u_u), ("u_r", u_r)]);
    run(&mut inst, 0.0, 3000, 0.01);
    let t = get(&mut inst, "tension");
    assert!((t - t_ss).abs() < 1e-6 * t_ss, "tension {t} N, hand-derived {t_ss} N");
    assert!((get(&mut inst, "omega_u") - w_u).abs() < 1e-6 * w_u);
    assert!((get(&mut inst, "omega_r") - w_r).abs() < 1e-6 * w_r);
    assert!((get(&mut inst, "v_r") - v_r).abs() < 1e-6 * v_r);
}

#[test]
fn fmu_state_restore_and_serialization_reproduce_the_trajectory_bit_for_bit() {
    let Some(imp) = import() else { return };
    let mut inst = start(&imp, &[("tension_0", 4.0)], &[("u_u", 1.6), ("u_r", 1.5)]);
    run(&mut inst, 0.0, 300, 1e-3);
    let s = inst.get_fmu_state().expect("get state");
    let bytes = inst.serialize_fmu_state(&s).expect("serialize");
    let first = run(&mut inst, 0.3, 500, 1e-3);
    inst.set_fmu_state(&s).ok().expect("set state");
    let again = run(&mut inst, 0.3, 500, 1e-3);
    assert_eq!(first, again, "restored state must reproduce the trajectory exactly");

    // A fresh instance restored from the serialized bytes does the same.
    let mut other = imp.instantiate_cs("plant2", false, false).unwrap();
    let s2 = other.deserialize_fmu_state(&bytes).expect("deserialize");
    other.set_fmu_state(&s2).ok().expect("set deserialized state");
    let third = run(&mut other, 0.3, 500, 1e-3);
    assert_eq!(first, third);

    // Corrupt and foreign states are rejected.
    let mut bad = bytes.clone();
    let n = bad.len();
    bad[n - 3] ^= 0x55;
    assert!(other.deserialize_fmu_state(&bad).is_err(), "corrupt state accepted");
    assert!(other.deserialize_fmu_state(&bytes[..n / 2]).is_err(), "truncated state accepted");
    assert!(other.deserialize_fmu_state(b"not a state at all").is_err());
}

#[test]
fn instances_are_independent_across_threads() {
    let Some(imp) = import() else { return };
    let imp = std::sync::Arc::new(imp);
    let reference = {
        let mut inst = start(&imp, &[("tension_0", 4.0)], &[("u_u", 1.6), ("u_r", 1.5)]);
        run(&mut inst, 0.0, 400, 1e-3)
    };
    let handles: Vec<_> = (0..2)
        .map(|k| {
            let imp = imp.clone();
            std::thread::spawn(move || {
                // A second, differently driven instance runs interleaved on the same thread.
                let mut a = start(&imp, &[("tension_0", 4.0)], &[("u_u", 1.6), ("u_r", 1.5)]);
                let b = start(&imp, &[("tension_0", 2.0 + k as f64)], &[("u_u", 0.5), ("u_r", 2.5)]);
                let mut out = Vec::new();
                let mut t = 0.0;
                for _ in 0..400 {
                    a.do_step(t, 1e-3, true).unwrap();
                    b.do_step(t, 1e-3, true).unwrap();
                    t += 1e-3;
                    out.push([get(&mut a, "tension"), get(&mut a, "omega_u"), get(&mut a, "theta_r")]);
                }
                out
            })
        })
        .collect();
    for h in handles {
        assert_eq!(h.join().unwrap(), reference);
    }
}

#[test]
fn radius_outputs_follow_the_spiral_law() {
    // R_u = R_u0 - h theta_u / 2pi, R_r = R_r0 + h theta_r / 2pi (29), (30), as seen by a host.
    let p = PlantParams::default();
    let Some(imp) = import() else { return };
    let mut inst = start(&imp, &[("tension_0", 4.0)], &[("u_u", 1.6), ("u_r", 1.5)]);
    run(&mut inst, 0.0, 2000, 1e-3);
    let (tu, tr) = (get(&mut inst, "theta_u"), get(&mut inst, "theta_r"));
    assert!(tu > 20.0 && tr > 20.0, "both rolls must have turned (theta_u = {tu}, theta_r = {tr})");
    let two_pi = 2.0 * std::f64::consts::PI;
    assert!((get(&mut inst, "R_u") - (p.R_u0 - p.h * tu / two_pi)).abs() < 1e-15);
    assert!((get(&mut inst, "R_r") - (p.R_r0 + p.h * tr / two_pi)).abs() < 1e-15);
    assert_eq!(VARS[vr("R_r") as usize].name, "R_r");
    Common::terminate(&mut inst).expect("terminate");
    assert_eq!(inst.name(), "plant");
}
