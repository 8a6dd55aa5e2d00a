//! Physics tests of the plant against hand-derived numbers (docs/model.md §1, §4).

use super::*;
use crate::G0;
use std::f64::consts::PI;

const TS: f64 = 1e-3; // controller sample time of the reference set-up

fn defaults() -> PlantParams {
    PlantParams::default()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The start-up speed profile of docs/model.md §4 \[m/s\].
fn v_ref(t: f64) -> f64 {
    if t < 2.0 {
        0.0
    } else if t < 7.0 {
        0.7 * (t - 2.0)
    } else {
        3.5
    }
}

/// A minimal digital load-cell feedback loop (Fig. 5 with the gains of
/// docs/model.md §4), sampled every 1 ms, written here only to exercise the plant
/// the way the reference start-up does. Returns the tension every 1 ms and the
/// final plant.
fn startup_lc(params: PlantParams, t_end: f64) -> (Vec<f64>, Plant) {
    let (k_pt, k_it, k_ps, k_is, u_max) = (0.04413, 0.5019, 0.3686, 2.580, 10.0);
    let t_ref = 0.5 * G0;
    let mut plant = Plant::new(PlantParams { tension_0: t_ref, ..params }).unwrap();
    let p = plant.params.clone();
    // bumpless start on the verge of slip (C_hat = C_s), docs/model.md §5
    let mut i_t = (p.R_u0 * t_ref - p.C_su) / p.K_u;
    let mut i_s = p.R_r0 * t_ref / p.K_r;
    let n = (t_end / TS).round() as usize;
    let mut out = Vec::with_capacity(n + 1);
    for k in 0..n {
        let time = k as f64 * TS;
        let y = plant.outputs();
        out.push(y.tension);
        let e_t = t_ref - y.tension;
        let e_s = v_ref(time) / y.R_r - y.omega_r;
        let u_u_raw = k_pt * e_t + i_t;
        let u_r_raw = k_ps * e_s + i_s;
        let u_u = u_u_raw.clamp(-u_max, u_max);
        let u_r = u_r_raw.clamp(-u_max, u_max);
        if u_u == u_u_raw {
            i_t += k_it * e_t * TS;
        }
        if u_r == u_r_raw {
            i_s += k_is * e_s * TS;
        }
        plant.advance(u_u, u_r, TS).unwrap();
    }
    out.push(plant.outputs().tension);
    (out, plant)
}

fn max_rel_diff(a: &[f64], b: &[f64], scale: f64) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs() / x.abs().max(scale)).fold(0.0, f64::max)
}

#[test]
fn default_parameters_match_model_table() {
    let p = defaults();
    assert!(p.validate().is_ok());
    // J_u(R_u0) = 7.5e-5 kgf m s^2 = 7.3550e-4 kg m^2 (J/b = 1.5 s)
    assert!((p.inertia_u(p.R_u0) - 7.3550e-4).abs() < 5e-9, "{}", p.inertia_u(p.R_u0));
    assert!(rel(p.inertia_u(p.R_u0) / p.b_u, 1.5) < 1e-12);
    // J_fix = 7.3550e-4 − (π ρ w/2)(R_u0⁴ − R_core⁴) with w = 2840.55/(4e9 · 40e-6)
    assert!((p.w - 0.017753).abs() < 1e-6, "w = {}", p.w);
    assert!((p.J_fix_u - 6.783e-4).abs() < 1e-7, "J_fix = {}", p.J_fix_u);
    assert_eq!(p.J_fix_u, p.J_fix_r);
    // the rewind starts on its bare core: J_r(R_r0) = J_fix
    assert_eq!(p.inertia_r(p.R_r0), p.J_fix_r);
    // hand-computed wound inertia at R = 0.02 m: 38.758 · (0.02⁴ − 0.0125⁴)
    let c = 0.5 * PI * 1390.0 * p.w;
    assert!((c - 38.758).abs() < 1e-2, "pi rho w / 2 = {c}");
    let j = p.J_fix_u + c * (1.6e-7 - 2.44140625e-8);
    assert!(rel(p.inertia_u(0.02), j) < 1e-12);
    assert!((p.C_u - 0.034323).abs() < 1e-6 && (p.b_u - 4.9033e-4).abs() < 1e-8);
    assert!((p.K_u - 0.0980665).abs() < 1e-12 && (p.tension_0 - 4.903325).abs() < 1e-12);
    assert_eq!(p.e_u, 0.0);
    let plant = Plant::new(p).unwrap();
    assert_eq!(plant.state, PlantState::at_rest(4.903325));
}

#[test]
fn at_rest_within_static_friction_both_rolls_stay_stuck() {
    let p = defaults();
    let t0 = p.tension_0;
    // the unwind on the verge of forward slip, computed in two different
    // orders as a controller might (docs/model.md §5)
    let candidates =
        [(p.R_u0 * t0 - p.C_su) / p.K_u, p.R_u0 * t0 / p.K_u - p.C_su / p.K_u, (t0 * p.R_u0 - p.C_su) * (1.0 / p.K_u)];
    // the observer start (Case 1, Ĉ = 0): t(0) = t_ref + C_s/R_u0, u_u = R_u0 t_ref/K_u
    let t_case1 = t0 + p.C_su / p.R_u0;
    let case1 = (t_case1, p.R_u0 * t0 / p.K_u);
    let mut rounding_seen = false;
    for (t, u_u) in candidates.iter().map(|&u| (t0, u)).chain([case1]) {
        let d = (p.R_u0 * t - p.K_u * u_u) - p.C_su;
        rounding_seen |= d > 0.0;
        assert!(d.abs() < 1e-15, "{d}");
    }
    // at least one of these lands a few ulps above C_s: the stick test's
    // slack is what keeps the roll at rest
    assert!(rounding_seen);
    let mut plant = Plant::new(PlantParams { tension_0: t_case1, ..p.clone() }).unwrap();
    plant.advance(case1.1, p.R_r0 * t_case1 / p.K_r, 2.0).unwrap();
    assert_eq!(plant.state, PlantState::at_rest(t_case1));
    for &u_u in &candidates {
        // rewind torque within static friction (half of it) in the wind-on direction
        let u_r = (p.R_r0 * t0 + 0.5 * p.C_sr) / p.K_r;
        let mut plant = Plant::new(p.clone()).unwrap();
        let s0 = plant.state;
        for _ in 0..2000 {
            plant.advance(u_u, u_r, TS).unwrap();
        }
        assert_eq!(plant.state, s0, "u_u = {u_u:.17e}");
        let y = plant.outputs();
        assert_eq!((y.omega_u, y.omega_r, y.tension), (0.0, 0.0, t0));
    }
}

#[test]
fn beyond_static_friction_the_unwind_slips_forward() {
    let p = defaults();
    let t0 = p.tension_0;
    // 1 % less braking than the verge: net torque ΔT = 0.01 · K_u u_verge
    let u_verge = (p.R_u0 * t0 - p.C_su) / p.K_u;
    let u_u = 0.99 * u_verge;
    let u_r = p.R_r0 * t0 / p.K_r;
    let mut plant = Plant::new(p.clone()).unwrap();
    let d = plant.derivatives(&plant.state, u_u, u_r).unwrap();
    // hand value: dω_u/dt = 0.01 · K_u u_verge / J_u(R_u0), u_verge = 1.4000 V
    assert!((u_verge - 1.4000).abs() < 1e-3, "u_verge = {u_verge}");
    let expect = 0.01 * p.K_u * u_verge / 7.3550e-4;
    assert!(rel(d[1], expect) < 1e-4, "{} vs {}", d[1], expect);
    assert_eq!((d[0], d[2]), (0.0, 0.0));
    plant.advance(u_u, u_r, 0.01).unwrap();
    assert!(plant.state.theta_u > 0.0 && plant.state.omega_u >= 0.0);
    assert!(plant.state.tension < t0, "paying out web must drop tension");
    assert_eq!(plant.state.omega_r, 0.0);
}

#[test]
fn tension_relaxes_to_steady_state_of_span_equation() {
    // Friction balanced by the drives, radii frozen (h → tiny), so the
    // equilibrium has V_u = 1.000 m/s, V_r = 1.002 m/s and
    // t_ss = K L (V_r − V_u)/V_r = 2840.55 · 0.002 / 1.002 = 5.66976 N.
    let p = PlantParams { h: 1e-15, ..defaults() };
    let (v_u, v_r) = (1.0, 1.002);
    let t_ss = p.K * p.L * (v_r - v_u) / v_r;
    assert!((t_ss - 5.66976).abs() < 1e-4, "t_ss = {t_ss}");
    let (w_u, w_r) = (v_u / p.R_u0, v_r / p.R_r0);
    let u_u = (p.R_u0 * t_ss - p.b_u * w_u - p.C_u) / p.K_u;
    let u_r = (p.R_r0 * t_ss + p.b_r * w_r + p.C_r) / p.K_r;
    let mut plant = Plant::new(p.clone()).unwrap();
    plant.state = PlantState { tension: 0.0, omega_u: w_u, omega_r: w_r, ..PlantState::at_rest(0.0) };
    for _ in 0..30 {
        plant.advance(u_u, u_r, 1.0).unwrap();
    }
    let y = plant.outputs();
    assert!(rel(y.tension, t_ss) < 1e-6, "t = {} vs t_ss = {t_ss}", y.tension);
    assert!(rel(y.v_u, v_u) < 1e-6 && rel(y.v_r, v_r) < 1e-6, "{y:?}");
}

#[test]
fn tension_equation_alone_has_time_constant_l_over_vr() {
    // Huge inertias hold the speeds; from t = 0 the tension follows
    // t_ss (1 − exp(−V_r t / L)), V_r/L = 1.002/0.3 s⁻¹.
    let p = PlantParams {
        h: 1e-15,
        J_fix_u: 1e9,
        J_fix_r: 1e9,
        b_u: 0.0,
        b_r: 0.0,
        C_u: 0.0,
        C_r: 0.0,
        C_su: 0.0,
        C_sr: 0.0,
        ..defaults()
    };
    let (v_u, v_r) = (1.0, 1.002);
    let t_ss = p.K * p.L * (v_r - v_u) / v_r;
    let mut plant = Plant::new(p.clone()).unwrap();
    plant.state = PlantState { omega_u: v_u / p.R_u0, omega_r: v_r / p.R_r0, ..PlantState::at_rest(0.0) };
    plant.advance(0.0, 0.0, 0.3).unwrap();
    let expect = t_ss * (1.0 - (-v_r / p.L * 0.3f64).exp());
    assert!(rel(plant.state.tension, expect) < 1e-6, "{} vs {expect}", plant.state.tension);
}

#[test]
fn radius_after_n_turns_and_startup_radius() {
    let p = defaults();
    let mut plant = Plant::new(p.clone()).unwrap();
    plant.state.theta_u = 2.0 * PI * 25.0;
    plant.state.theta_r = 2.0 * PI * 100.0;
    // R_u = 0.035 − 25 · 40e-6 = 0.034, R_r = 0.0125 + 100 · 40e-6 = 0.0165
    assert!((plant.radius_u() - 0.034).abs() < 1e-15);
    assert!((plant.radius_r() - 0.0165).abs() < 1e-15);
    let y = plant.outputs();
    assert_eq!((y.R_u, y.R_r), (plant.radius_u(), plant.radius_r()));
    // the 10 s start-up ends near R_u = 0.0313 m, ω_u = 111.5 rad/s (docs/model.md §4)
    let (_, plant) = startup_lc(p, 10.0);
    let y = plant.outputs();
    assert!((y.R_u - 0.0313).abs() < 1e-4, "R_u(10 s) = {}", y.R_u);
    assert!((y.omega_u - 111.5).abs() < 1.0, "omega_u(10 s) = {}", y.omega_u);
    // both rolls carry the same web speed, 3.5 m/s (within 0.5 %)
    assert!(rel(y.v_r, 3.5) < 5e-3 && rel(y.v_u, 3.5) < 5e-3, "{y:?}");
    // the web paid out equals the web wound on: (R_u0² − R_u²) = (R_r² − R_r0²)
    let a_u = 0.035f64.powi(2) - y.R_u.powi(2);
    let a_r = y.R_r.powi(2) - 0.0125f64.powi(2);
    assert!(rel(a_u, a_r) < 2e-3, "{a_u} vs {a_r}");
}

#[test]
fn no_web_steady_speed_is_coulomb_plus_viscous() {
    // Friction identification (Fig. 10): −K_u u_u = C + b ω for the unwind,
    // K_r u_r = C + b ω for the rewind: with |u| = 1 V,
    // ω = (0.0980665 − 0.0343233)/4.90333e-4 = 130.000 rad/s.
    let p = PlantParams { web_attached: false, ..defaults() };
    let w_hand: f64 = (0.0980665 - 0.034323275) / 4.903325e-4;
    assert!((w_hand - 130.0).abs() < 1e-3);
    let mut plant = Plant::new(p.clone()).unwrap();
    assert_eq!(plant.state.tension, 0.0);
    for _ in 0..20 {
        plant.advance(-1.0, 1.0, 1.0).unwrap(); // τ = J/b = 1.5 s, 20 s ≫ τ
    }
    let y = plant.outputs();
    assert!(rel(y.omega_u, w_hand) < 1e-4 && rel(y.omega_r, w_hand * 7.3550e-4 / 7.3550e-4) < 1e-4, "{y:?}");
    assert_eq!(y.tension, 0.0);
    // no web moves, so the radii stay put
    assert_eq!((y.R_u, y.R_r), (p.R_u0, p.R_r0));
    // a positive u_u spins it backwards to −130 rad/s
    let mut plant = Plant::new(p.clone()).unwrap();
    for _ in 0..20 {
        plant.advance(1.0, 0.0, 1.0).unwrap();
    }
    assert!(rel(plant.state.omega_u, -w_hand) < 1e-4);
    assert_eq!(plant.state.omega_r, 0.0);
    // below the breakaway torque (K_u · 0.3 V = 0.0294 < C) nothing moves
    let mut plant = Plant::new(p).unwrap();
    plant.advance(-0.3, 0.3, 2.0).unwrap();
    assert_eq!((plant.state.omega_u, plant.state.theta_u), (0.0, 0.0));
    assert_eq!((plant.state.omega_r, plant.state.theta_r), (0.0, 0.0));
}

#[test]
fn decelerating_roll_sticks_at_zero() {
    // No web, unwind coasting from 5 rad/s with no drive: friction stops it
    // after T = (J/b) ln(1 + b ω0 / C) and it stays at exactly 0.
    let p = PlantParams { web_attached: false, ..defaults() };
    let mut plant = Plant::new(p.clone()).unwrap();
    plant.state.omega_u = 5.0;
    let j = p.inertia_u(p.R_u0);
    let t_stop = j / p.b_u * (1.0 + p.b_u * 5.0 / p.C_u).ln();
    // angle turned: (J/b)(ω0 − C T / J)  from J dω/dt = −bω − C
    let theta_stop = (j / p.b_u) * (5.0 - p.C_u * t_stop / j);
    plant.advance(0.0, 0.0, t_stop - 0.01).unwrap();
    assert!(plant.state.omega_u > 0.0);
    plant.advance(0.0, 0.0, 0.02).unwrap();
    assert_eq!(plant.state.omega_u, 0.0);
    let th = plant.state.theta_u;
    plant.advance(0.0, 0.0, 1.0).unwrap();
    assert_eq!(plant.state.theta_u, th);
    assert!((th - theta_stop).abs() < 1e-5, "{th} vs {theta_stop}");
}

#[test]
fn eccentricity_torque_has_roll_rotation_frequency() {
    // No web, unwind driven at ω0 = 50 rad/s: −K_u u_u = C + b ω0. The
    // eccentric weight adds −W e sin(θ + φ), so the speed ripples at
    // ω0/(2π) = 7.958 Hz (period 0.12566 s).
    let w0 = 50.0;
    let base = PlantParams { web_attached: false, e_u: 1e-3, ..defaults() };
    let u_u = -(base.C_u + base.b_u * w0) / base.K_u;
    // ripple amplitude ≈ W e / (J ω0) = 8.125e-4 / (7.355e-4 · 50) = 0.0221 rad/s;
    // start on the periodic solution ω = ω0 + amp cos θ (no DC transient)
    let amp = base.W_u * base.e_u / (base.inertia_u(base.R_u0) * w0);
    assert!((amp - 0.0221).abs() < 1e-4, "{amp}");
    let mut plant = Plant::new(base.clone()).unwrap();
    plant.state.omega_u = w0 + amp;
    let dt = 1e-4;
    let (mut ups, mut first, mut last) = (0usize, None, 0.0);
    let mut prev = 0.0;
    let mut max_dev: f64 = 0.0;
    for k in 1..=20000 {
        plant.advance(u_u, 0.0, dt).unwrap();
        let d = plant.state.omega_u - w0;
        max_dev = max_dev.max(d.abs());
        if k > 1 && prev < 0.0 && d >= 0.0 {
            let t = k as f64 * dt;
            ups += 1;
            if first.is_none() {
                first = Some(t);
            }
            last = t;
        }
        prev = d;
    }
    let period = (last - first.unwrap()) / (ups - 1) as f64;
    let expect = 2.0 * PI / w0;
    assert!(rel(period, expect) < 2e-3, "ripple period {period} s vs {expect} s ({ups} cycles)");
    assert!((max_dev / amp - 1.0).abs() < 0.05, "ripple {max_dev} vs {amp}");
    // without eccentricity the speed stays put
    let mut plant = Plant::new(PlantParams { e_u: 0.0, ..base }).unwrap();
    plant.state.omega_u = w0;
    plant.advance(u_u, 0.0, 1.0).unwrap();
    assert!((plant.state.omega_u - w0).abs() < 1e-12);
}

#[test]
fn slack_web_holds_zero_tension() {
    // Rewind held (stuck), unwind driven forward with u_u = −2 V: the web
    // goes slack and stays at exactly t = 0; the unwind then runs as with no
    // web: ω → (2 K_u − C)/b = 330.0 rad/s... we only check the first 0.5 s,
    // where J dω/dt = 2 K_u − C − b ω.
    let p = PlantParams { tension_0: 0.1, ..defaults() };
    let mut plant = Plant::new(p.clone()).unwrap();
    let mut went_slack = false;
    for _ in 0..500 {
        plant.advance(-2.0, 0.0, TS).unwrap();
        assert!(plant.state.tension >= 0.0);
        if plant.state.tension == 0.0 {
            went_slack = true;
        } else {
            assert!(!went_slack, "tension came back with a slack web: {}", plant.state.tension);
        }
    }
    assert!(went_slack);
    assert_eq!(plant.outputs().tension, 0.0);
    assert_eq!(plant.state.omega_r, 0.0);
    // the unwind speed follows the no-web law (radius change over 0.5 s is tiny)
    let j = p.inertia_u(p.R_u0);
    let w_inf = (2.0 * p.K_u - p.C_u) / p.b_u;
    let expect = w_inf * (1.0 - (-p.b_u / j * 0.5f64).exp());
    assert!(rel(plant.state.omega_u, expect) < 2e-3, "{} vs {expect}", plant.state.omega_u);
    // winding the rewind on again takes up the web: the tension rises
    plant.state.omega_u = 0.0;
    plant.advance(1.0, 2.0, 0.05).unwrap();
    assert!(plant.state.tension > 0.0);
}

#[test]
fn unwinding_past_the_core_is_an_error() {
    let p = defaults();
    let mut plant = Plant::new(p.clone()).unwrap();
    // 1 µm of web left above the core, running forward at 100 rad/s with no
    // brake and no tension: gone in ≈ 2π · 1e-6/(40e-6 · 100) ≈ 1.6 ms
    plant.state = PlantState {
        tension: 0.0,
        omega_u: 100.0,
        theta_u: 2.0 * PI * (p.R_u0 - p.R_core - 1e-6) / p.h,
        ..PlantState::at_rest(0.0)
    };
    let before = plant.state;
    let err = plant.advance(0.0, 0.0, 0.01).unwrap_err();
    match err {
        PlantError::UnwindCoreReached { time_hint, radius } => {
            assert!(radius <= p.R_core && radius > 0.0, "{radius}");
            assert!(time_hint > 1e-3 && time_hint < 2e-3, "{time_hint}");
        }
        e => panic!("wrong error {e}"),
    }
    assert_eq!(plant.state, before, "state must be unchanged on error");
    assert!(err.to_string().contains("core"));
    // a state already past the core is rejected by the RHS
    let s = PlantState { theta_u: 2.0 * PI * (p.R_u0 - p.R_core + 1e-9) / p.h, ..before };
    assert!(matches!(plant.derivatives(&s, 0.0, 0.0), Err(PlantError::UnwindCoreReached { .. })));
}

#[test]
fn rewind_may_turn_back_one_turn_at_its_core_but_not_more() {
    // Zero voltages with the default web: the tension pulls the bare rewind core backwards.
    // Less than one reversed turn holds R_r = R_core (a master's 0 V first step survives) ...
    let p = defaults();
    let mut plant = Plant::new(p.clone()).unwrap();
    plant.advance(0.0, 0.0, 1e-3).unwrap();
    assert!(plant.state.theta_r < 0.0 && plant.state.theta_r > -2.0 * PI);
    assert_eq!(plant.radius_r(), p.R_core);
    // ... a rewind already more than one turn back is the core error, never a radius below the core.
    let mut plant = Plant::new(p.clone()).unwrap();
    plant.state.theta_r = -2.0 * PI * 1.001;
    let err = plant.advance(0.0, 0.0, 1e-3).unwrap_err();
    assert!(matches!(err, PlantError::RewindCoreReached { .. }), "{err}");
    assert!(err.to_string().contains("core"));
}

#[test]
fn bad_inputs_and_steps_are_errors() {
    let mut plant = Plant::new(defaults()).unwrap();
    let s0 = plant.state;
    assert!(matches!(plant.advance(f64::NAN, 0.0, TS), Err(PlantError::NonFinite(m)) if m.contains("u_u")));
    assert!(matches!(plant.advance(0.0, f64::INFINITY, TS), Err(PlantError::NonFinite(m)) if m.contains("u_r")));
    assert!(matches!(plant.advance(0.0, 0.0, -TS), Err(PlantError::InvalidArgument(_))));
    assert!(matches!(plant.advance(0.0, 0.0, f64::NAN), Err(PlantError::InvalidArgument(_))));
    assert_eq!(plant.state, s0);
    plant.advance(0.0, 0.0, 0.0).unwrap();
    assert_eq!(plant.state, s0);
    plant.state.omega_u = f64::NAN;
    assert!(matches!(plant.advance(0.0, 0.0, TS), Err(PlantError::NonFinite(_))));
}

#[test]
fn validate_rejects_each_bad_parameter_by_name() {
    type Edit = fn(&mut PlantParams);
    let cases: Vec<(&str, Edit)> = vec![
        ("L", |p| p.L = 0.0),
        ("L", |p| p.L = f64::NAN),
        ("K", |p| p.K = -1.0),
        ("R_u0", |p| p.R_u0 = 0.01),
        ("R_u0", |p| p.R_u0 = f64::INFINITY),
        ("R_r0", |p| p.R_r0 = 0.01),
        ("R_core", |p| p.R_core = 0.0),
        ("h", |p| p.h = 0.0),
        ("rho", |p| p.rho = -1.0),
        ("w", |p| p.w = 0.0),
        ("J_fix_u", |p| p.J_fix_u = 0.0),
        ("J_fix_r", |p| p.J_fix_r = -1e-4),
        ("b_u", |p| p.b_u = -1e-6),
        ("b_r", |p| p.b_r = f64::NAN),
        ("C_u", |p| p.C_u = -0.01),
        ("C_r", |p| p.C_r = -0.01),
        ("C_su", |p| p.C_su = -0.01),
        ("C_su", |p| p.C_su = 0.5 * p.C_u),
        ("C_sr", |p| p.C_sr = 0.0),
        ("K_u", |p| p.K_u = 0.0),
        ("K_r", |p| p.K_r = -0.1),
        ("W_u", |p| p.W_u = -1.0),
        ("e_u", |p| p.e_u = -1e-3),
        ("phi_u", |p| p.phi_u = f64::NAN),
        ("omega_eps", |p| p.omega_eps = 0.0),
        ("max_step", |p| p.max_step = 0.0),
        ("max_step", |p| p.max_step = -1e-4),
        ("max_step", |p| p.max_step = 0.05), // > 1/omega_n ≈ 4.7 ms
        ("tension_0", |p| p.tension_0 = -1.0),
        ("tau_lc", |p| p.tau_lc = -0.01),
        ("tau_lc", |p| p.tau_lc = 1e-9),
    ];
    for (name, edit) in cases {
        let mut p = defaults();
        edit(&mut p);
        let err = p.validate().expect_err(name);
        assert!(err.starts_with(&format!("{name} = ")), "{name}: {err}");
        assert!(Plant::new(p).is_err());
    }
    let mut p = defaults();
    p.R_u0 = 0.01;
    assert_eq!(p.validate().unwrap_err(), "R_u0 = 0.01 m must be > R_core = 0.0125 m");
    // edge values that are fine
    let ok = PlantParams { C_u: 0.0, C_su: 0.0, b_u: 0.0, tension_0: 0.0, tau_lc: 0.01, e_u: 1e-3, ..defaults() };
    assert!(ok.validate().is_ok());
}

#[test]
fn load_cell_lag_is_first_order() {
    // both rolls stuck with t = 5 N; the load cell starts at 0 and reads
    // 5 (1 − e^{−t/τ}) with τ = 10 ms: 3.16060 N after 10 ms
    let p = PlantParams { tension_0: 5.0, tau_lc: 0.01, ..defaults() };
    let mut plant = Plant::new(p.clone()).unwrap();
    plant.state.tension_lc = 0.0;
    let (u_u, u_r) = (p.R_u0 * 5.0 / p.K_u, p.R_r0 * 5.0 / p.K_r);
    plant.advance(u_u, u_r, 0.01).unwrap();
    let y = plant.outputs();
    assert!((y.tension - 3.160603).abs() < 1e-5, "{}", y.tension);
    assert_eq!(plant.state.tension, 5.0);
    // without lag the output is the tension itself
    let mut plant = Plant::new(PlantParams { tau_lc: 0.0, ..p }).unwrap();
    plant.advance(u_u, u_r, 0.01).unwrap();
    assert_eq!(plant.outputs().tension, 5.0);
}

#[test]
fn one_ms_is_exactly_four_default_substeps() {
    // n = ceil(h/max_step) must not become 5 through 1e-3/2.5e-4 rounding:
    // one 1 ms advance equals four 0.25 ms advances bit for bit.
    let p = PlantParams { tension_0: 4.0, ..defaults() };
    let mut a = Plant::new(p.clone()).unwrap();
    let mut b = Plant::new(p).unwrap();
    a.state.omega_u = 10.0;
    a.state.omega_r = 28.0;
    b.state = a.state;
    for _ in 0..50 {
        a.advance(1.0, 1.5, 1e-3).unwrap();
        for _ in 0..4 {
            b.advance(1.0, 1.5, 2.5e-4).unwrap();
        }
    }
    assert_eq!(a.state, b.state);
}

#[test]
fn halving_max_step_changes_startup_tension_by_less_than_1e6() {
    let p = defaults();
    let (t1, plant1) = startup_lc(p.clone(), 10.0);
    let (t2, _) = startup_lc(PlantParams { max_step: p.max_step / 2.0, ..p.clone() }, 10.0);
    let d = max_rel_diff(&t1, &t2, p.tension_0);
    assert!(d < 1e-6, "max relative tension change {d:.3e}");
    // the loop really moved the plant (not a trivially constant trajectory)
    assert!(plant1.outputs().v_r > 3.4, "{:?}", plant1.outputs());
    let spread = t1.iter().cloned().fold(f64::MIN, f64::max) - t1.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread > 0.1, "tension spread {spread}");
}

#[test]
#[ignore]
fn report_convergence_table() {
    let p = defaults();
    let steps = [1e-3, 5e-4, 2.5e-4, 1.25e-4, 1e-4, 5e-5, 2.5e-5];
    let runs: Vec<_> = steps.iter().map(|&h| startup_lc(PlantParams { max_step: h, ..p.clone() }, 10.0).0).collect();
    let reference = runs.last().unwrap();
    for (i, h) in steps.iter().enumerate() {
        let half = if i + 1 < steps.len() && steps[i + 1] * 2.0 == *h {
            format!("{:.3e}", max_rel_diff(&runs[i], &runs[i + 1], p.tension_0))
        } else {
            "-".into()
        };
        println!("max_step {h:.3e}: vs 2.5e-5 {:.3e}, vs half {half}", max_rel_diff(&runs[i], reference, p.tension_0));
    }
    // with an eccentric unwind (e_u = 1 mm, W_u = web weight)
    let pe = PlantParams { e_u: 1e-3, ..p.clone() };
    for h in [5e-4, 2.5e-4] {
        let a = startup_lc(PlantParams { max_step: h, ..pe.clone() }, 10.0).0;
        let b = startup_lc(PlantParams { max_step: h / 2.0, ..pe.clone() }, 10.0).0;
        println!("e_u = 1 mm, max_step {h:.3e}: vs half {:.3e}", max_rel_diff(&a, &b, p.tension_0));
    }
    // (the cost of advance() is measured by `cargo bench -p fmi-cost --bench dostep`, not here)
}
