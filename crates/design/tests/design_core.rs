//! The design tool against docs/model.md §3-§4: gains, eigenvalues, margins, crossings, the
//! linearisation against the plant's own right-hand side, the parameter file.

use nalgebra::Complex;
use webtension::plant::PlantParams;
use webtension::G0;
use webtension_design::analysis::design;
use webtension_design::linear::{jacobian_exact, model23, numerical_jacobian, OpPoint};
use webtension_design::loops::{speed_plant, speed_plant_formula, tension_plant, tension_plant_formula};
use webtension_design::params::DesignConfig;
use webtension_design::ssv;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn default_design_reproduces_model_section_4_gains() {
    let d = design(&DesignConfig::default()).unwrap();
    let g = &d.gains;
    let o = &d.observer;
    for (name, got, spec) in [
        ("K_pt", g.K_pt, 0.04413),
        ("K_it", g.K_it, 0.5019),
        ("K_ps", g.K_ps, 0.3686),
        ("K_is", g.K_is, 2.580),
        ("K_po", o.K_po, 9.807e-3),
        ("K_io", o.K_io, 3.269e-2),
        ("T_f", o.T_f, 0.015),
    ] {
        assert!(rel(got, spec) < 0.005, "{name} = {got}, docs/model.md §4: {spec}");
    }
    // kgf-based values of the paper's units
    assert!(rel(g.K_pt * G0, 0.4328) < 0.005);
    assert!(rel(g.K_it * G0, 4.922) < 0.005);
    // observer: τ_ol = J/b = 1.5 s, τ_o = 0.15 s, critically damped double pole at −1/τ_o
    assert!(rel(o.tau_ol, 1.5) < 1e-3 && rel(o.tau_o, 0.15) < 1e-3);
    let double = o.poles.iter().filter(|p| (p.0 + 1.0 / 0.15).abs() < 1e-3 && p.1.abs() < 1e-3).count();
    assert_eq!(double, 2, "poles {:?}", o.poles);
    assert!(o.poles.iter().any(|p| rel(p.0, -1.0 / 0.015) < 1e-9));
}

#[test]
fn design_frequencies_and_phases_are_those_of_the_paper() {
    let d = design(&DesignConfig::default()).unwrap();
    // tension: ∠G_t = −125° at 130 rad/s
    let t = &d.tension.pi;
    assert!(t.target_reached);
    assert!((t.target_phase_deg + 125.0).abs() < 1e-12);
    assert!((t.omega_1 - 130.0).abs() < 0.5, "ω₁ = {}", t.omega_1);
    assert!((t.plant_phase_deg + 125.0).abs() < 1e-9);
    // speed: −90° is never reached; the choice (80 rad/s, −85°) is stated
    let s = &d.speed.pi;
    assert!(!s.target_reached);
    assert!(s.target_frequencies.is_empty());
    assert_eq!(s.omega_1, 80.0);
    assert!((s.plant_phase_deg + 85.0).abs() < 0.1, "∠G_s(j80) = {}", s.plant_phase_deg);
    assert!(s.phase_min_deg > -90.0);
    assert!(s.note.contains("no frequency has the required phase"), "{}", s.note);
    assert!(s.note.contains("80"), "{}", s.note);
}

#[test]
fn margins_and_every_crossing() {
    let d = design(&DesignConfig::default()).unwrap();
    let mt = &d.tension.margins;
    // the design gives exactly φ_m = 50° at ω₁
    assert!((mt.pm_deg - 50.0).abs() < 1e-6, "PM_t = {}", mt.pm_deg);
    assert!(rel(mt.w_gc, d.tension.pi.omega_1) < 1e-9);
    // the span resonance makes three 0 dB crossings: low frequency, and a rise and fall at the peak
    assert_eq!(mt.gain_crossings.len(), 3, "{:?}", mt.gain_crossings);
    let w: Vec<f64> = mt.gain_crossings.iter().map(|c| c.omega).collect();
    assert!(w[0] > 1.0 && w[0] < 2.0 && w[1] > 110.0 && w[1] < 128.0, "{w:?}");
    assert!(mt.gain_crossings[0].falling && !mt.gain_crossings[1].falling && mt.gain_crossings[2].falling);
    assert!(mt.gm.is_infinite() && mt.phase_crossings.is_empty());
    let ms = &d.speed.margins;
    // at 80 rad/s: ∠G_s = −85.05°, PI −5°: PM = 89.95°
    assert!((ms.pm_deg - 89.95).abs() < 0.01, "PM_s = {}", ms.pm_deg);
    assert!(ms.gain_crossings.iter().any(|c| (c.omega - 80.0).abs() < 1e-6));
    assert!(ms.gain_crossings.len() >= 2);
    // each crossing is a crossing: |L(jω)| = 1
    for c in mt.gain_crossings.iter().chain(&ms.gain_crossings) {
        let l = if mt.gain_crossings.iter().any(|x| x.omega == c.omega) {
            &d.tension.loop_gain
        } else {
            &d.speed.loop_gain
        };
        let z = l.tf.as_ref().unwrap().eval_jw(c.omega);
        assert!((z.norm() - 1.0).abs() < 1e-9, "|L(j{})| = {}", c.omega, z.norm());
    }
}

#[test]
fn open_loop_and_closed_mimo_eigenvalues() {
    let d = design(&DesignConfig::default()).unwrap();
    let eig: Vec<Complex<f64>> = d.linear.eigenvalues.iter().map(|p| Complex::new(p.0, p.1)).collect();
    // docs/model.md §4: ≈ −0.716 s⁻¹ and −6.17 ± 133.9j
    for spec in [Complex::new(-0.716, 0.0), Complex::new(-6.17, 133.9), Complex::new(-6.17, -133.9)] {
        let best = eig.iter().map(|z| (z - spec).norm()).fold(f64::INFINITY, f64::min);
        assert!(best < 0.005 * spec.norm().max(1.0) && (best < 0.01 || spec.im != 0.0), "{spec} not in {eig:?}");
    }
    assert!(rel(d.linear.tau_slowest, 1.0 / 0.716) < 0.005);
    // closed MIMO loop: stable, resonance near 140 rad/s (paper: 150)
    let m = &d.mimo;
    assert!(m.stable);
    assert_eq!(m.eigenvalues.len(), 5);
    assert!((m.resonance_pole_omega - 140.0).abs() < 3.0, "pole pair at {}", m.resonance_pole_omega);
    assert!((m.resonance_omega - 140.0).abs() < 3.0, "|T/T_ref| peak at {}", m.resonance_omega);
    // good steady-state accuracy: unit DC gain of both closed loops
    assert!((m.t_over_tref.tf.as_ref().unwrap().dc_gain() - 1.0).abs() < 1e-9);
    assert!((m.wr_over_wref.tf.as_ref().unwrap().dc_gain() - 1.0).abs() < 1e-9);
    // the resonance lies above the start-up eccentricity band (0 … ≈ 111.5 rad/s)
    let e = &d.eccentricity;
    assert!((e.band_max - 111.5).abs() < 1.0, "band top {}", e.band_max);
    assert!((e.R_u_end - 0.0313).abs() < 1e-4, "R_u(10 s) = {}", e.R_u_end);
    assert!(e.separation_ratio > 1.2);
}

#[test]
fn decentralised_loops_match_the_closed_forms_of_model() {
    let p = PlantParams::default();
    for (ru, rr, v) in [(0.035, 0.0125, 3.5), (0.025, 0.027, 2.0)] {
        let op = OpPoint::new(&p, v, ru, rr, 4.9).unwrap();
        let m = model23(&p, &op);
        for (a, b) in [
            (tension_plant(&m).unwrap(), tension_plant_formula(&p, &m).unwrap()),
            (speed_plant(&m).unwrap(), speed_plant_formula(&p, &m).unwrap()),
        ] {
            for w in [0.1, 10.0, 130.0, 1e3] {
                let (za, zb) = (a.eval_jw(w), b.eval_jw(w));
                assert!((za - zb).norm() < 1e-12 * zb.norm(), "ω = {w}: {za} vs {zb}");
            }
        }
    }
}

#[test]
fn numerical_jacobian_of_the_plant_matches_the_linearisation_at_three_points() {
    let p = PlantParams::default();
    let points = [
        // start of the run at full speed, 0.5 kgf
        (3.5, p.R_u0, p.R_r0, 0.5 * G0),
        // mid-roll, 2 m/s, 0.3 kgf
        (2.0, 0.026, OpPoint::rewind_radius_for(&p, 0.026), 0.3 * G0),
        // near the core, 1 m/s, 0.8 kgf
        (1.0, 0.015, OpPoint::rewind_radius_for(&p, 0.015), 0.8 * G0),
    ];
    for (v, ru, rr, t) in points {
        let op = OpPoint::new(&p, v, ru, rr, t).unwrap();
        let (an, bn, f0) = numerical_jacobian(&p, &op).unwrap();
        // the operating point is an equilibrium of the plant
        assert!(f0.iter().all(|x| x.abs() < 1e-9), "residual {f0:?}");
        let ex = jacobian_exact(&p, &op);
        let m23 = model23(&p, &op);
        for i in 0..3 {
            for j in 0..3 {
                let (n, e) = (an[(i, j)], ex.A[(i, j)]);
                assert!((n - e).abs() <= 1e-7 * e.abs().max(1.0), "A[{i}][{j}] numeric {n} vs analytic {e} at {op:?}");
                if (i, j) != (0, 2) {
                    assert_eq!(m23.A[(i, j)], e);
                }
            }
            for j in 0..2 {
                let (n, e) = (bn[(i, j)], ex.B[(i, j)]);
                assert!((n - e).abs() <= 1e-7 * e.abs().max(1.0), "B[{i}][{j}] numeric {n} vs analytic {e}");
            }
        }
        // (23) as printed drops −t̄ R_r/L: relative t̄/(K L)
        let d = (m23.A[(0, 2)] - an[(0, 2)]) / m23.A[(0, 2)];
        assert!((d - t / (p.K * p.L)).abs() < 1e-7, "{d}");
    }
}

#[test]
fn margins_across_the_roll_life() {
    let d = design(&DesignConfig::default()).unwrap();
    assert_eq!(d.life.len(), 12);
    assert!((d.life[0].R_u - 0.035).abs() < 1e-15 && (d.life[11].R_u - 0.0125).abs() < 1e-15);
    for l in &d.life {
        assert!(l.mimo_stable, "unstable at R_u = {}", l.R_u);
        assert!(l.tension_pm_deg > 40.0 && l.tension_pm_deg <= 50.0 + 1e-6, "{l:?}");
        assert!(l.speed_pm_deg > 85.0, "{l:?}");
    }
    // the tension margin erodes as the roll empties
    assert!(d.life[11].tension_pm_deg < d.life[0].tension_pm_deg - 5.0);
    // at 3.5 m/s the eccentricity frequency reaches the resonance part way down the roll
    let r = d.eccentricity.life_crossing_R_u.unwrap();
    assert!(r > 0.020 && r < 0.030, "{r}");
}

#[test]
fn parameter_file_changes_the_design() {
    // a slower line with a stiffer web: everything follows
    let cfg = DesignConfig::from_str_over_defaults(
        "tension_ref = 7.845\n[plant]\nK = 20000.0\n[operating]\nV_r = 2.0\n[tension_loop]\nphase_margin_deg = 45.0\n",
        false,
    )
    .unwrap();
    let d = design(&cfg).unwrap();
    assert!((d.tension.margins.pm_deg - 45.0).abs() < 1e-6);
    assert!((d.linear.op.tension - 7.845).abs() < 1e-12);
    assert!(d.gains.K_pt != design(&DesignConfig::default()).unwrap().gains.K_pt);
    assert!(DesignConfig::from_str_over_defaults("[tension_loop]\nphase_margin = 45.0\n", false).is_err());
}

#[test]
fn ssv_holds_the_designed_controller_parameters() {
    let d = design(&DesignConfig::default()).unwrap();
    let cp = ssv::controller_params(&d);
    let doc = ssv::ssv_document("test", &cp).unwrap();
    let vals = ssv::read_ssv_values(&doc).unwrap();
    let get = |n: &str| vals.iter().find(|v| v.0 == n).unwrap_or_else(|| panic!("{n} missing")).1;
    assert_eq!(get("K_pt"), d.gains.K_pt);
    assert_eq!(get("K_is"), d.gains.K_is);
    assert_eq!(get("K_po"), d.observer.K_po);
    assert_eq!(get("T_f"), d.observer.T_f);
    assert_eq!(get("feedback"), 1.0);
    assert_eq!(get("inertia_compensation"), 1.0);
    assert_eq!(get("b_hat"), d.config.plant.b_u);
    assert_eq!(get("C_hat"), d.config.plant.C_u);
    assert!(doc.contains("<ssv:Integer value=\"1\"/>") && doc.contains("<ssv:Boolean value=\"true\"/>"));
}

/// The controller's friction-adaptation defaults are the design tool's result for the default
/// line (docs/model.md §6), and that design identifies the friction in the simulated start-up.
#[test]
fn adaptation_defaults_are_the_designed_tuning() {
    let d = design(&DesignConfig::default()).unwrap();
    let a = &d.adaptation;
    assert_eq!(a.tuning, webtension::control::ControllerParams::default().friction_tuning());
    // the ramp separates b from C, the steady speed does not
    assert!(
        a.correlation_ramp < 0.99 && a.correlation_steady > 0.999,
        "{} {}",
        a.correlation_ramp,
        a.correlation_steady
    );
    assert!(a.excitation_ramp_min > a.tuning.excitation && a.tuning.excitation > a.excitation_steady_max);
    assert!(a.in_use_at.is_some_and(|t| t > 2.0 && t < 4.0), "{:?}", a.in_use_at);
    assert!(a.b_error.abs() < 0.1 && a.C_error.abs() < 0.1, "{} {}", a.b_error, a.C_error);
    assert!(a.residual_rms < 1e-3 * a.tuning.sigma, "noise-free residual {}", a.residual_rms);
}
