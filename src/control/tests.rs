//! Controller-level tests against docs/model.md §2-§5.

use super::*;
use crate::G0;
use nalgebra::{Complex, DMatrix, DVector, Matrix3};
use std::f64::consts::PI;

const T_REF: f64 = 0.5 * G0; // 4.903 N

// ---------------------------------------------------------------------------------------------
// default gains vs the design procedures of docs/model.md §2 and §3
// ---------------------------------------------------------------------------------------------

/// Rig values of docs/model.md §4 used by the design (not controller parameters).
const K_WEB: f64 = 9468.5;
const L_WEB: f64 = 0.3;
const V_BAR: f64 = 3.5;

fn G_t(w: f64, J_u: f64, R_u: f64) -> Complex<f64> {
    let s = Complex::new(0.0, w);
    let (b, K, L, K_u) = (B_FRICTION, K_WEB, L_WEB, 0.01 * G0);
    let num = Complex::new(K * K_u * L * R_u, 0.0);
    let den = s * s * (J_u * L) + s * (J_u * V_BAR + L * b) + (K * L * R_u * R_u + V_BAR * b);
    num / den
}

fn G_s(w: f64, J_r: f64, R_r: f64) -> Complex<f64> {
    let s = Complex::new(0.0, w);
    let (b, K, L, K_r) = (B_FRICTION, K_WEB, L_WEB, 0.01 * G0);
    let num = (s * L + V_BAR) * K_r;
    let den = s * s * (J_r * L) + s * (J_r * V_BAR + L * b) + (K * L * R_r * R_r + V_BAR * b);
    num / den
}

/// docs/model.md §3: `K_p = cos(−5°)/|G(jω₁)|`, `K_i = −ω₁ sin(−5°)/|G(jω₁)|`.
fn pm_gains(g: Complex<f64>, w1: f64) -> (f64, f64) {
    let d = (-5.0f64).to_radians();
    (d.cos() / g.norm(), -w1 * d.sin() / g.norm())
}

#[test]
fn default_gains_match_procedures() {
    let p = ControllerParams::default();
    let rad = p.radius_estimator();
    let J_u = rad.inertia(p.R_u0);
    let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b.abs();
    // §2: K_po = 2Ĵ/τ_o, K_io = Ĵ/(ζτ_o)², T_f = τ_o/a with Ĵ = J(R_u0), τ_o = 0.15, ζ = 1, a = 10
    assert!(close(p.K_po, 2.0 * J_u / 0.15, 1e-12));
    assert!(close(p.K_io, J_u / 0.15f64.powi(2), 1e-12));
    assert!(close(p.T_f, 0.015, 1e-12));
    // §4 table
    for (v, table) in [(p.K_po, 9.807e-3), (p.K_io, 3.269e-2), (p.T_f, 0.015)] {
        assert!(close(v, table, 5e-3), "{v} vs {table}");
    }
    // §3 tension loop: φ_m = 50° → ∠G_t(jω₁) = −125°, found by bisection (phase is monotone)
    let (mut lo, mut hi) = (50.0, 300.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if G_t(mid, J_u, p.R_u0).arg().to_degrees() > -125.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let w1 = 0.5 * (lo + hi);
    assert!((w1 - 130.0).abs() < 1.0, "tension crossover {w1} rad/s (paper: 130)");
    let (K_pt, K_it) = pm_gains(G_t(w1, J_u, p.R_u0), w1);
    assert!(close(p.K_pt, K_pt, 5e-3), "K_pt {} vs procedure {K_pt}", p.K_pt);
    assert!(close(p.K_it, K_it, 5e-3), "K_it {} vs procedure {K_it}", p.K_it);
    assert!(close(p.K_pt, 0.04413, 1e-12) && close(p.K_it, 0.5019, 1e-12));
    // §3 speed loop: φ_m = 85° would need −90°, approached only asymptotically; the paper's
    // ω₁ = 80 rad/s (∠ = −85°) is used
    let J_r = rad.inertia(p.R_r0);
    let g = G_s(80.0, J_r, p.R_r0);
    assert!((g.arg().to_degrees() + 85.0).abs() < 0.5, "{}", g.arg().to_degrees());
    let (K_ps, K_is) = pm_gains(g, 80.0);
    assert!(close(p.K_ps, K_ps, 5e-3), "K_ps {} vs procedure {K_ps}", p.K_ps);
    assert!(close(p.K_is, K_is, 5e-3), "K_is {} vs procedure {K_is}", p.K_is);
    assert!(close(p.K_ps, 0.3686, 1e-12) && close(p.K_is, 2.580, 1e-12));
}

#[test]
fn default_params_are_case_4_and_valid() {
    let p = ControllerParams::default();
    assert_eq!(p, ControllerParams::case(4).unwrap());
    assert_eq!(p.feedback, Feedback::PiObserver);
    assert!(p.inertia_compensation);
    assert!((p.b_hat - 4.9033e-4).abs() < 1e-8);
    assert!((p.C_hat - 0.034323).abs() < 1e-6);
    assert_eq!(p.sample_period, 1e-3);
    let J_u0 = p.radius_estimator().inertia(p.R_u0);
    assert!((J_u0 - 7.3550e-4).abs() < 5e-9);
    assert!((J_u0 / B_FRICTION - 1.5).abs() < 1e-12, "J/b = τ_ol = 1.5 s");
    assert!((p.J_fix_u - 6.783e-4).abs() < 1e-7);
    assert!((p.w - 0.0177531).abs() < 1e-6);
    assert!(p.validate().is_ok());
    assert!(ControllerParams::case(0).is_err());
}

// ---------------------------------------------------------------------------------------------
// docs/model.md §2 table: synthetic plant-consistent inputs
// ---------------------------------------------------------------------------------------------

/// The "true" unwind roll: `J ω' = R t − K_u u − b ω − C` with constant `u` and `ω = α t`, i.e.
/// the tension that makes the given ramp consistent.
struct Rig {
    J: f64,
    R: f64,
    b: f64,
    C: f64,
    K_u: f64,
    u: f64,
    alpha: f64,
}

impl Rig {
    fn new() -> Rig {
        // α = 0.7 m/s² / R_u0 = 20 rad/s²: the paper's ramp
        Rig { J: 7.355e-4, R: 0.035, b: B_FRICTION, C: C_FRICTION, K_u: 0.01 * G0, u: 1.4, alpha: 20.0 }
    }
    fn omega(&self, t: f64) -> f64 {
        self.alpha * t
    }
    fn tension(&self, t: f64) -> f64 {
        (self.J * self.alpha + self.K_u * self.u + self.b * self.omega(t) + self.C) / self.R
    }
}

fn observer(gamma: bool, b_hat: f64, C_hat: f64) -> PiObserver {
    let mut p = ControllerParams { inertia_compensation: gamma, ..Default::default() };
    p.b_hat = b_hat;
    p.C_hat = C_hat;
    p.pi_observer()
}

/// Run the discrete observer from its rest steady state for `n` samples of `T_s` on the rig's
/// ramp; returns the observer at sample n and `(t_k, t̂_k, t_k true)` at every sample.
fn run_observer(mut o: PiObserver, rig: &Rig, J_hat: f64, T_s: f64, n: u64) -> (PiObserver, Vec<(f64, f64, f64)>) {
    o.set_steady_state(0.0, rig.u);
    let mut out = Vec::with_capacity(n as usize + 1);
    for k in 0..=n {
        let t = k as f64 * T_s;
        let w = rig.omega(t);
        out.push((t, o.tension_estimate(w, J_hat, rig.R), rig.tension(t)));
        if k < n {
            o.step(T_s, w, rig.u, J_hat);
        }
    }
    (o, out)
}

#[test]
fn table_fig2_torque_observer_converges_to_K_u_u() {
    let rig = Rig::new();
    let (o, hist) = run_observer(observer(false, 0.0, 0.0), &rig, rig.J, 1e-3, 10_000);
    let t_end = 10.0;
    let w = rig.omega(t_end);
    // T̂ → K_u u_u = R t − J α − b ω − C: a torque, not the tension
    let T_hat = o.torque_estimate(w);
    assert!((T_hat - rig.K_u * rig.u).abs() < 1e-6 * rig.K_u * rig.u, "T̂ = {T_hat}");
    let expect = rig.R * rig.tension(t_end) - rig.J * rig.alpha - rig.b * w - rig.C;
    assert!((T_hat - expect).abs() < 1e-6 * expect);
    let (_, t_hat, t_true) = *hist.last().unwrap();
    assert!((t_hat - rig.K_u * rig.u / rig.R).abs() < 1e-6 * t_hat);
    assert!(t_true - t_hat > 1.0, "Fig. 2 misses friction and inertia by > 1 N");
}

#[test]
fn table_fig3_and_song_converge_to_inertia_compensated_value() {
    let rig = Rig::new();
    let (_, hist) = run_observer(observer(true, 0.0, 0.0), &rig, rig.J, 1e-3, 10_000);
    let expect = (rig.K_u * rig.u + rig.J * rig.alpha) / rig.R; // (14)
    let (_, t_hat, _) = *hist.last().unwrap();
    assert!((t_hat - expect).abs() < 1e-6 * expect, "{t_hat} vs {expect}");
    // Song's formula with the same inputs (u_u held, so u_u[k−1] = u_u)
    let mut s = ControllerParams::default().song_estimator();
    s.set_steady_state(0.0);
    let T_s = 1e-3;
    for k in 0..10_000u64 {
        s.step(T_s, rig.omega(k as f64 * T_s));
    }
    let t_song = s.tension_estimate(rig.u, rig.J, rig.R);
    assert!((t_song - expect).abs() < 1e-6 * expect, "{t_song} vs {expect}");
}

#[test]
fn table_fig4_matched_estimates_true_tension_while_speed_grows() {
    let rig = Rig::new();
    let (_, hist) = run_observer(observer(true, rig.b, rig.C), &rig, rig.J, 1e-3, 10_000);
    // the error decays to zero although ω and t keep growing
    let err = |i: usize| (hist[i].2 - hist[i].1).abs();
    assert!(err(0) > 0.3, "initial inertia step Jα/R = 0.42 N");
    assert!(err(1000) < 0.05 * err(0));
    for &(t, t_hat, t_true) in &hist[5000..] {
        assert!((t_true - t_hat).abs() < 1e-9 * t_true, "t = {t}: {t_hat} vs {t_true}");
    }
    assert!(hist[10_000].2 > hist[5000].2 + 0.1, "true tension grows with ω (bω/R)");
}

#[test]
fn table_error_formula_with_mismatched_parameters() {
    // (17)-(19): R(t − t̂) → (C − Ĉ) + (J − γĴ)α + (b − b̂)ω(t), for all four cases and a wrong Ĵ
    let rig = Rig::new();
    let J_hat = 0.8 * rig.J;
    for (gamma, b_hat, C_hat) in [
        (false, 0.0, 0.0),
        (false, 0.0, 0.6 * rig.C),
        (false, 0.5 * rig.b, 0.6 * rig.C),
        (true, 0.5 * rig.b, 0.6 * rig.C),
        (true, 1.5 * rig.b, 1.2 * rig.C),
    ] {
        let g = if gamma { 1.0 } else { 0.0 };
        let (_, hist) = run_observer(observer(gamma, b_hat, C_hat), &rig, J_hat, 1e-3, 10_000);
        for &(t, t_hat, t_true) in &hist[6000..] {
            let formula = (rig.C - C_hat) + (rig.J - g * J_hat) * rig.alpha + (rig.b - b_hat) * rig.omega(t);
            let got = rig.R * (t_true - t_hat);
            assert!(
                (got - formula).abs() <= 1e-6 * formula.abs(),
                "γ={g} b̂={b_hat} Ĉ={C_hat} t={t}: {got} vs {formula}"
            );
        }
    }
}

#[test]
fn continuous_ramp_steady_state_is_a_discrete_steady_state() {
    // start exactly on the continuous ramp steady state: forward Euler stays on it, sample by
    // sample, so t̂ is exact from k = 0 (matched Fig. 4) and the state is affine in t_k
    let rig = Rig::new();
    for T_s in [1e-3, 4e-3] {
        let mut o = observer(true, rig.b, rig.C);
        o.set_ramp_steady_state(0.0, rig.alpha, rig.u);
        let o0 = o;
        for k in 0..2000u64 {
            let t = k as f64 * T_s;
            let w = rig.omega(t);
            let mut star = o0;
            star.set_ramp_steady_state(w, rig.alpha, rig.u);
            assert!((o.omega_hat - star.omega_hat).abs() < 1e-9 * (1.0 + w), "k={k}");
            assert!((o.z - star.z).abs() < 1e-12, "k={k}");
            assert!((o.x_f - star.x_f).abs() < 1e-9 * (1.0 + w), "k={k}");
            let t_hat = o.tension_estimate(w, rig.J, rig.R);
            assert!((t_hat - rig.tension(t)).abs() < 1e-10 * rig.tension(t), "k={k}");
            o.step(T_s, w, rig.u, rig.J);
        }
        // and Song's filter
        let mut s = ControllerParams::default().song_estimator();
        s.set_ramp_steady_state(0.0, rig.alpha);
        for k in 0..2000u64 {
            assert!((s.acceleration_estimate() - rig.alpha).abs() < 1e-9, "k={k}");
            s.step(T_s, rig.omega(k as f64 * T_s));
        }
    }
}

// ---------------------------------------------------------------------------------------------
// E8: convergence rate, and discretised vs continuous
// ---------------------------------------------------------------------------------------------

#[test]
fn observer_error_decay_recovers_tau_o_and_T_f() {
    // Matched Fig. 4 observer, ramp starting from rest: the error obeys the observer's free
    // response. Fit a 3rd-order linear recurrence (Prony) to it and map the poles back through
    // the forward-Euler map z = 1 + T_s λ.
    let rig = Rig::new();
    let T_s = 1e-3;
    let (_, hist) = run_observer(observer(true, rig.b, rig.C), &rig, rig.J, T_s, 800);
    let eps: Vec<f64> = hist.iter().map(|h| h.2 - h.1).collect();
    let n = eps.len() - 3;
    let A = DMatrix::from_fn(n, 3, |i, j| eps[i + 2 - j]);
    let y = DVector::from_fn(n, |i, _| eps[i + 3]);
    let coef = A.clone().svd(true, true).solve(&y, 1e-300).unwrap();
    let comp = Matrix3::new(coef[0], coef[1], coef[2], 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let mut lam: Vec<Complex<f64>> = comp.complex_eigenvalues().iter().map(|z| (z - 1.0) / T_s).collect();
    lam.sort_by(|a, b| a.re.partial_cmp(&b.re).unwrap());
    let T_f = -1.0 / lam[0].re;
    let tau_1 = -1.0 / lam[1].re;
    let tau_2 = -1.0 / lam[2].re;
    assert!((T_f - 0.015).abs() < 0.01 * 0.015, "T_f = {T_f}, poles {lam:?}");
    assert!((tau_1 - 0.15).abs() < 0.01 * 0.15, "τ_o = {tau_1}, poles {lam:?}");
    assert!((tau_2 - 0.15).abs() < 0.01 * 0.15, "τ_o = {tau_2}, poles {lam:?}");
    assert!(lam.iter().all(|l| l.im.abs() < 0.05 * l.re.abs()), "real poles: {lam:?}");
    // and the fit really describes the data
    let resid = (&A * &coef - &y).norm() / y.norm();
    assert!(resid < 1e-8, "{resid}");
}

fn rk4_observer(o: &mut PiObserver, h: f64, t: f64, rig: &Rig, J: f64) {
    let x = crate::numerics::rk4_step(t, &[o.omega_hat, o.z, o.x_f], h, |t, x| {
        let p = PiObserver { omega_hat: x[0], z: x[1], x_f: x[2], ..*o };
        Ok::<_, ()>(p.derivatives(rig.omega(t), rig.u, J))
    })
    .unwrap();
    (o.omega_hat, o.z, o.x_f) = (x[0], x[1], x[2]);
}

#[test]
fn discrete_observer_matches_continuous_within_O_Ts() {
    let rig = Rig::new();
    let o0 = observer(true, rig.b, rig.C);
    // continuous reference, RK4 at 10 µs, recorded every 1 ms
    let mut c = o0;
    c.set_steady_state(0.0, rig.u);
    let h = 1e-5;
    let mut reference = Vec::new();
    for i in 0..=50_000u64 {
        let t = i as f64 * h;
        if i % 100 == 0 {
            reference.push(c.tension_estimate(rig.omega(t), rig.J, rig.R));
        }
        rk4_observer(&mut c, h, t, &rig, rig.J);
    }
    let mut errs = Vec::new();
    for (T_s, stride) in [(1e-3, 1usize), (5e-4, 2), (2.5e-4, 4)] {
        let (_, hist) = run_observer(o0, &rig, rig.J, T_s, (0.5 / T_s).round() as u64);
        let e = reference.iter().enumerate().map(|(j, r)| (hist[j * stride].1 - r).abs()).fold(0.0, f64::max);
        errs.push(e);
    }
    // O(T_s): small at the default T_s relative to the 0.42 N transient, halving with T_s
    assert!(errs[0] < 0.05 * 0.42, "{errs:?}");
    for i in 0..2 {
        let ratio = errs[i] / errs[i + 1];
        assert!(ratio > 1.7 && ratio < 2.3, "{errs:?}");
    }
}

/// Closed loop of a PI law and the first-order plant `J y' = g u − b y` (y the speed) with a
/// reference step; returns y at every 1 ms for 1 s. `T_s = None`: continuous PI (RK4 at 10 µs);
/// otherwise the sampled [`PiController`] with the voltage held, plant solved exactly.
fn pi_loop(K_p: f64, K_i: f64, plant: (f64, f64, f64), r: f64, T_s: Option<f64>) -> Vec<f64> {
    let (J, g, b) = plant;
    let mut ys = Vec::new();
    match T_s {
        None => {
            let h = 1e-5;
            let f = |x: &[f64; 2]| [(g * (K_p * (r - x[0]) + x[1]) - b * x[0]) / J, K_i * (r - x[0])];
            let mut x = [0.0, 0.0];
            for i in 0..=100_000u64 {
                if i % 100 == 0 {
                    ys.push(x[0]);
                }
                x = crate::numerics::rk4_step(0.0, &x, h, |_, x| Ok::<_, ()>(f(x))).unwrap();
            }
        }
        Some(T_s) => {
            let mut pi = PiController::new(K_p, K_i, 1e9);
            let stride = (1e-3 / T_s).round() as u64;
            let mut y: f64 = 0.0;
            for k in 0..=(1.0 / T_s).round() as u64 {
                if k % stride == 0 {
                    ys.push(y);
                }
                let e = r - y;
                let u = pi.output(e);
                pi.update(T_s, e);
                let y_ss = g * u / b;
                y = y_ss + (y - y_ss) * (-b * T_s / J).exp();
            }
        }
    }
    ys
}

#[test]
fn discrete_pi_laws_match_continuous_within_O_Ts() {
    let p = ControllerParams::default();
    // speed loop on the rewind roll (J_r, K_r, b_r), and the tension gains on a first-order
    // stand-in of the tension loop (τ = 50 ms)
    for (K_p, K_i, plant, r) in
        [(p.K_ps, p.K_is, (6.783e-4, p.K_r, B_FRICTION), 10.0), (p.K_pt, p.K_it, (0.05, 100.0, 1.0), 4.9)]
    {
        let cont = pi_loop(K_p, K_i, plant, r, None);
        // the continuous loop settles at the reference (integral action)
        assert!((cont.last().unwrap() - r).abs() < 0.01 * r, "{}", cont.last().unwrap());
        let errs: Vec<f64> = [1e-3, 5e-4, 2.5e-4]
            .iter()
            .map(|&T_s| {
                let d = pi_loop(K_p, K_i, plant, r, Some(T_s));
                d.iter().zip(&cont).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
            })
            .collect();
        assert!(errs[0] < 0.05 * r, "{errs:?}");
        for i in 0..2 {
            let ratio = errs[i] / errs[i + 1];
            assert!(ratio > 1.7 && ratio < 2.3, "{errs:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Controller: bumpless start, timing, feedback selection, saturation
// ---------------------------------------------------------------------------------------------

fn rest_inputs(t_m: f64) -> ControllerInputs {
    ControllerInputs { tension_meas: t_m, tension_ref: T_REF, ..Default::default() }
}

#[test]
fn bumpless_start_at_rest() {
    // (params, plant's t(0) of docs/model.md §5, expected u_u(0), u_r(0), t̂(0)) in kgf-friendly numbers:
    // Case 4: u_u = (0.035·0.5 − 0.0035)/0.01 = 1.4 V, u_r = 0.0125·0.5/0.01 = 0.625 V
    // Case 1: u_u = 1.75 V, t(0) = 0.6 kgf, u_r = 0.75 V
    let song = ControllerParams { feedback: Feedback::Song, ..Default::default() };
    let lc = ControllerParams { feedback: Feedback::LoadCell, ..Default::default() };
    let cases = [
        (ControllerParams::case(4).unwrap(), 0.5 * G0, 1.4, 0.625, T_REF),
        (ControllerParams::case(3).unwrap(), 0.5 * G0, 1.4, 0.625, T_REF),
        (ControllerParams::case(2).unwrap(), 0.5 * G0, 1.4, 0.625, T_REF),
        (ControllerParams::case(1).unwrap(), 0.6 * G0, 1.75, 0.75, T_REF),
        // Song has no friction term: u_u = R t_ref / K_u makes its t̂(0) = t_ref
        (song, 0.6 * G0, 1.75, 0.75, T_REF),
        // load cell, Ĉ = C_s: t(0) = t_ref; t̂(0) from the PI observer equals t_m(0) here
        (lc, 0.5 * G0, 1.4, 0.625, 0.5 * G0),
    ];
    for (p, t_m, u_u0, u_r0, t_hat0) in cases {
        let name = format!("{:?} γ={} b̂={} Ĉ={}", p.feedback, p.inertia_compensation, p.b_hat, p.C_hat);
        let mut c = Controller::new(p).unwrap();
        let inp = rest_inputs(t_m);
        c.initialize(&inp);
        let y0 = c.outputs(0, &inp);
        assert!((y0.u_u - u_u0).abs() < 1e-12, "{name}: u_u(0) = {}", y0.u_u);
        assert!((y0.u_r - u_r0).abs() < 1e-12, "{name}: u_r(0) = {}", y0.u_r);
        assert!((y0.tension_est - t_hat0).abs() < 1e-12, "{name}: t̂(0) = {}", y0.tension_est);
        assert_eq!(y0.R_u_est, 0.035);
        assert_eq!(y0.R_r_est, 0.0125);
        assert_eq!(y0.v_ref, 0.0);
        assert!((y0.J_u_est - 7.355e-4).abs() < 5e-9);
        // constant rest inputs: nothing moves until the ramp starts at t_hold = 2 s
        for k in 0..=2000u64 {
            let y = c.outputs(k, &inp);
            for (a, b) in [(y.u_u, y0.u_u), (y.u_r, y0.u_r), (y.tension_est, y0.tension_est)] {
                assert!((a - b).abs() < 1e-12, "{name}: k={k}: {a} vs {b}");
            }
            c.sample(k, &inp);
        }
        // then the speed loop starts to wind on
        assert!(c.outputs(2001, &inp).v_ref > 0.0);
        assert!(c.outputs(2001, &inp).u_r > y0.u_r);
    }
}

#[test]
fn bumpless_start_at_constant_speed() {
    // generalisation: constant nonzero speeds and angles, observer feedback
    let p = ControllerParams::default();
    let mut c = Controller::new(p.clone()).unwrap();
    let inp = ControllerInputs {
        omega_u: 100.0,
        omega_r: 0.0,
        theta_u: 300.0,
        theta_r: 0.0,
        tension_meas: T_REF,
        tension_ref: T_REF,
        speed_ref: 0.0,
    };
    c.initialize(&inp);
    let R_u = 0.035 - 40e-6 * 300.0 / (2.0 * PI);
    let y0 = c.outputs(0, &inp);
    assert!((y0.R_u_est - R_u).abs() < 1e-15);
    assert!((y0.tension_est - T_REF).abs() < 1e-12);
    let u_u0 = (R_u * T_REF - p.b_hat * 100.0 - p.C_hat) / p.K_u;
    assert!((y0.u_u - u_u0).abs() < 1e-12);
    // observer and tension loop at rest with ω_u held constant
    for k in 0..500u64 {
        let y = c.outputs(k, &inp);
        assert!((y.u_u - u_u0).abs() < 1e-10 && (y.tension_est - T_REF).abs() < 1e-10, "k={k}");
        c.sample(k, &inp);
    }
}

#[test]
fn outputs_are_pure_and_time_is_k_times_Ts() {
    let mut c = Controller::new(ControllerParams::default()).unwrap();
    let inp = rest_inputs(T_REF);
    c.initialize(&inp);
    let before = c.clone();
    let moving = ControllerInputs { omega_u: 5.0, omega_r: 3.0, theta_u: 1.0, theta_r: 2.0, ..inp };
    let a = c.outputs(4500, &moving);
    let b = c.outputs(4500, &moving);
    assert_eq!(a, b);
    assert_eq!(c, before);
    // V_ref at sample k is V_ref(k T_s)
    assert!((a.v_ref - 0.7 * (4500.0 * 1e-3 - 2.0)).abs() < 1e-12);
    assert_eq!(c.outputs(7000, &moving).v_ref, 3.5);
    // speed error uses V_ref / R̂_r
    let R_r = 0.0125 + 40e-6 * 2.0 / (2.0 * PI);
    assert!((a.R_r_est - R_r).abs() < 1e-15);
    let e = a.v_ref / R_r - 3.0;
    assert!((a.u_r - c.speed_pi.output(e)).abs() < 1e-15);
    // sample() changes the state
    c.sample(4500, &moving);
    assert_ne!(c, before);
}

#[test]
fn load_cell_feedback_uses_measurement_and_observer_monitors() {
    let p = ControllerParams { feedback: Feedback::LoadCell, ..Default::default() };
    let mut c = Controller::new(p.clone()).unwrap();
    let inp = rest_inputs(T_REF);
    c.initialize(&inp);
    let y0 = c.outputs(0, &inp);
    // a 1 N rise of the measured tension lowers the brake voltage by K_pt · 1 N at once
    let high = ControllerInputs { tension_meas: T_REF + 1.0, ..inp };
    let y1 = c.outputs(0, &high);
    assert!((y0.u_u - y1.u_u - p.K_pt).abs() < 1e-12);
    // the observer estimate does not see the load cell
    assert_eq!(y0.tension_est, y1.tension_est);
    // under observer feedback the load cell is ignored
    let mut c = Controller::new(ControllerParams::default()).unwrap();
    c.initialize(&inp);
    assert_eq!(c.outputs(0, &inp), c.outputs(0, &high));
}

#[test]
fn song_formula_uses_previous_commanded_voltage() {
    let p = ControllerParams { feedback: Feedback::Song, ..Default::default() };
    let mut c = Controller::new(p.clone()).unwrap();
    let inp = rest_inputs(T_REF);
    c.initialize(&inp);
    // a set-point step changes u_u at k = 0 but t̂(0) still uses the voltage before it
    let step = ControllerInputs { tension_ref: T_REF + 1.0, ..inp };
    let y0 = c.outputs(0, &step);
    assert!((y0.tension_est - T_REF).abs() < 1e-12);
    assert!((y0.u_u - (1.75 + p.K_pt)).abs() < 1e-12);
    c.sample(0, &step);
    assert_eq!(c.u_u_prev, y0.u_u);
    let y1 = c.outputs(1, &step);
    assert!((y1.tension_est - p.K_u * y0.u_u / 0.035).abs() < 1e-12);
}

#[test]
fn saturation_and_anti_windup_in_the_controller() {
    let p = ControllerParams { feedback: Feedback::LoadCell, ..Default::default() };
    let mut c = Controller::new(p.clone()).unwrap();
    let inp = rest_inputs(T_REF);
    c.initialize(&inp);
    // an unreachable set point for 3 s: u_u pinned at +10 V, integral never beyond 10 V
    let high = ControllerInputs { tension_ref: 100.0, ..inp };
    for k in 0..3000u64 {
        // saturated once K_pt·95 N + 1.4 V + K_it·95 N·t ≥ 10 V, i.e. after 0.092 s
        assert!(c.outputs(k, &high).u_u <= 10.0);
        if k >= 100 {
            assert_eq!(c.outputs(k, &high).u_u, 10.0);
        }
        c.sample(k, &high);
        assert!(c.tension_pi.integral <= 10.0);
    }
    // the integral stopped within one step of where the output first hit the limit
    let e = 100.0 - T_REF;
    assert!(c.tension_pi.integral < 10.0 - p.K_pt * e + 1e-3 * p.K_it * e + 1e-12);
    // back to the old set point: out of saturation at the first sample (the stored integral is
    // below u_max; a free integrator would hold 1.4 V + 0.5019·95·3 = 144 V)
    let y = c.outputs(3000, &inp);
    assert!(y.u_u < 10.0 - p.K_pt * e + 1e-3 * p.K_it * e + 1e-12, "{}", y.u_u);
    // and negative saturation
    let low = ControllerInputs { tension_ref: -100.0, ..inp };
    let mut c = Controller::new(p).unwrap();
    c.initialize(&inp);
    for k in 0..3000u64 {
        c.sample(k, &low);
    }
    assert_eq!(c.outputs(3000, &low).u_u, -10.0);
    assert!(c.tension_pi.integral >= -10.0);
    assert!(c.outputs(3000, &inp).u_u > -10.0);
}

/// First-order loop `J y' = g u − b y` with a sampled PI (`T_s` = 1 ms), reference `r(t)`;
/// `anti_windup = false` uses a free integrator with the same output clamp. Returns y at every
/// sample.
fn saturating_loop(anti_windup: bool, r: impl Fn(f64) -> f64, t_end: f64) -> Vec<f64> {
    let (J, g, b, T_s) = (0.05, 100.0, 1.0, 1e-3);
    let p = ControllerParams::default();
    let mut pi = PiController::new(p.K_pt, p.K_it, p.u_max);
    let mut free_integral = 0.0;
    let mut y: f64 = 0.0;
    let mut ys = Vec::new();
    for k in 0..(t_end / T_s).round() as u64 {
        let e = r(k as f64 * T_s) - y;
        let u = if anti_windup {
            let u = pi.output(e);
            pi.update(T_s, e);
            u
        } else {
            let u = (p.K_pt * e + free_integral).clamp(-p.u_max, p.u_max);
            free_integral += T_s * p.K_it * e;
            u
        };
        ys.push(y);
        let y_ss = g * u / b;
        y = y_ss + (y - y_ss) * (-b * T_s / J).exp();
    }
    ys
}

#[test]
fn anti_windup_bounds_recovery_time() {
    // an unreachable reference (max reachable output g u_max / b = 1000) for 3 s, then back to
    // 4.9: time until |y − 4.9| < 0.1. The unsaturated loop (poles −10.3, −97.9 1/s) needs
    // ln(1000/0.1)/10.3 ≈ 0.9 s to come back from 1000; anti-windup keeps within that, a free
    // integrator takes longer than the 3 s it was wound up for
    let r = |t: f64| if (1.0..4.0).contains(&t) { 2000.0 } else { 4.9 };
    let recovery = |ys: &[f64]| {
        let last_out = ys.iter().rposition(|y| (y - 4.9).abs() >= 0.1).unwrap();
        (last_out + 1) as f64 * 1e-3 - 4.0
    };
    let with = saturating_loop(true, r, 10.0);
    let without = saturating_loop(false, r, 10.0);
    assert!((with[999] - 4.9).abs() < 0.01, "settled before the step");
    assert!(with[3999] > 990.0, "saturated: {}", with[3999]);
    let (t_aw, t_free) = (recovery(&with), recovery(&without));
    assert!(t_aw > 0.0 && t_aw < 1.0, "recovery with anti-windup {t_aw} s");
    assert!(t_free > 3.0, "recovery of a free integrator {t_free} s");
}

#[test]
fn initial_voltage_beyond_the_limit_is_clamped() {
    let mut c = Controller::new(ControllerParams::default()).unwrap();
    let inp = ControllerInputs { tension_meas: 100.0, tension_ref: 100.0, ..Default::default() };
    c.initialize(&inp);
    let y = c.outputs(0, &inp);
    assert_eq!(y.u_u, 10.0);
    assert_eq!(y.u_r, 10.0);
    // the observer integrates the voltage actually applied
    assert!((c.observer.z - (0.01 * G0 * 10.0 + C_FRICTION)).abs() < 1e-12);
}

// ---------------------------------------------------------------------------------------------
// validation, enum conversion, serialisation
// ---------------------------------------------------------------------------------------------

#[test]
fn validate_names_parameter_and_bound() {
    type Edit = fn(&mut ControllerParams);
    let cases: Vec<(Edit, &str)> = vec![
        (|p| p.sample_period = 0.0, "sample_period = 0 s must be > 0 s"),
        (|p| p.sample_period = f64::NAN, "sample_period = NaN s must be finite"),
        (|p| p.K_pt = -1.0, "K_pt = -1 V/N must be >= 0 V/N"),
        (|p| p.K_it = f64::INFINITY, "K_it = inf V/(N.s) must be finite"),
        (|p| p.K_ps = f64::NAN, "K_ps"),
        (|p| p.K_is = -2.0, "K_is = -2 V/rad must be >= 0 V/rad"),
        (|p| p.K_po = 0.0, "K_po = 0 N.m.s/rad must be > 0 N.m.s/rad"),
        (|p| p.K_io = -1.0, "K_io = -1 N.m/rad must be > 0 N.m/rad"),
        (|p| p.T_f = 0.0, "T_f = 0 s must be > 0 s"),
        (|p| p.omega_f = -1.0, "omega_f = -1 rad/s must be > 0 rad/s"),
        (|p| p.zeta_f = 0.0, "zeta_f = 0 must be > 0"),
        (|p| p.b_hat = -1e-4, "b_hat = -0.0001 N.m.s/rad must be >= 0 N.m.s/rad"),
        (|p| p.C_hat = f64::NAN, "C_hat"),
        (|p| p.R_core = 0.0, "R_core = 0 m must be > 0 m"),
        (|p| p.R_u0 = 0.01, "R_u0 = 0.01 m must be > R_core = 0.0125 m"),
        (|p| p.R_r0 = 0.0, "R_r0 = 0 m must be > 0 m"),
        (|p| p.R_r0 = 0.01, "R_r0 = 0.01 m must be >= R_core = 0.0125 m"),
        (|p| p.h = -1e-6, "h = -0.000001 m must be >= 0 m"),
        (|p| p.J_fix_u = 0.0, "J_fix_u = 0 kg.m2 must be > 0 kg.m2"),
        (|p| p.rho = -1.0, "rho = -1 kg/m3 must be >= 0 kg/m3"),
        (|p| p.w = f64::NEG_INFINITY, "w = -inf m must be finite"),
        (|p| p.K_u = 0.0, "K_u = 0 N.m/V must be > 0 N.m/V"),
        (|p| p.K_r = -0.1, "K_r = -0.1 N.m/V must be > 0 N.m/V"),
        (|p| p.u_max = 0.0, "u_max = 0 V must be > 0 V"),
        (|p| p.t_hold = -1.0, "t_hold = -1 s must be >= 0 s"),
        (|p| p.accel = -0.7, "accel = -0.7 m/s2 must be >= 0 m/s2"),
        (|p| p.v_final = -3.5, "v_final = -3.5 m/s must be >= 0 m/s"),
        // unstable discretisations: T_s > 2 T_f for the observer (Song still stable) ...
        (
            |p| {
                p.sample_period = 0.025;
                p.T_f = 0.01
            },
            "makes the discretised PI observer unstable: spectral radius",
        ),
        // ... and T_s > 2/ω_f for Song's filter (observer still stable)
        (
            |p| {
                p.sample_period = 0.025;
                p.omega_f = 100.0
            },
            "makes the discretised Song filter unstable: spectral radius",
        ),
    ];
    for (edit, msg) in cases {
        let mut p = ControllerParams::default();
        edit(&mut p);
        let err = p.validate().expect_err(msg);
        assert!(err.contains(msg), "expected '{msg}' in '{err}'");
        assert!(Controller::new(p).is_err());
    }
    // the stability checks catch only what they should
    let mut p = ControllerParams { sample_period: 0.035, ..Default::default() };
    let err = p.validate().unwrap_err();
    assert!(err.contains("PI observer") && err.contains("Song"), "{err}");
    p.sample_period = 0.02;
    assert!(p.validate().is_ok());
    // several errors are all reported
    let mut p = ControllerParams { u_max: -1.0, ..Default::default() };
    p.K_u = 0.0;
    let err = p.validate().unwrap_err();
    assert!(err.contains("u_max") && err.contains("K_u"), "{err}");
    // a tiny rho/w make the inertia range degenerate but valid
    let p = ControllerParams { rho: 0.0, ..Default::default() };
    assert!(p.validate().is_ok());
}

#[test]
fn inputs_validate_names_variable() {
    let mut i = rest_inputs(T_REF);
    assert!(i.validate().is_ok());
    i.theta_r = f64::NAN;
    assert_eq!(i.validate().unwrap_err(), "input theta_r = NaN must be finite");
}

#[test]
fn feedback_from_integer() {
    assert_eq!(Feedback::try_from(1), Ok(Feedback::PiObserver));
    assert_eq!(Feedback::try_from(2), Ok(Feedback::Song));
    assert_eq!(Feedback::try_from(3), Ok(Feedback::LoadCell));
    let e = Feedback::try_from(0).unwrap_err();
    assert!(e.contains("feedback = 0") && e.contains("1") && e.contains("3"), "{e}");
    assert!(Feedback::try_from(4).is_err());
    assert_eq!(i32::from(Feedback::LoadCell), 3);
}

#[test]
fn controller_state_round_trips_through_from_state() {
    let mut c = Controller::new(ControllerParams::default()).unwrap();
    let inp = rest_inputs(T_REF);
    c.initialize(&inp);
    let moving = ControllerInputs { omega_u: 2.0, omega_r: 5.0, ..inp };
    for k in 0..2100u64 {
        c.sample(k, &moving);
    }
    // the dynamic state plus the parameters rebuild the same controller, through postcard
    // (the FMU state format, bit-exact for f64)
    let bytes = postcard::to_allocvec(&c.state()).unwrap();
    let s: ControllerState = postcard::from_bytes(&bytes).unwrap();
    let d = Controller::from_state(c.params().clone(), &s).unwrap();
    assert_eq!(c, d);
    assert_eq!(c.outputs(2100, &moving), d.outputs(2100, &moving));
    // a state the controller cannot reach is refused, naming the field
    let bad = ControllerState { tension_integral: 11.0, ..s };
    assert!(Controller::from_state(c.params().clone(), &bad).unwrap_err().contains("tension_integral"));
    let bad = ControllerState { z: f64::NAN, ..s };
    assert!(Controller::from_state(c.params().clone(), &bad).unwrap_err().contains("z = NaN"));
}

// ---------------------------------------------------------------------------------------------
// Closed loop with the plant of crate::plant against the docs/model.md §5 reference table
// ---------------------------------------------------------------------------------------------

/// Tension in kgf at 1.9, 4.5, 6.9, 9.9 s.
fn closed_loop(p: ControllerParams) -> [f64; 4] {
    let run = run_loop(p, 10_000, |_, _| {});
    [1900, 4500, 6900, 9900].map(|k| run[k].1 / G0)
}

#[test]
fn closed_loop_reproduces_reference_table() {
    // docs/model.md §5 reference values (kgf) of an independent simulation
    let lc = ControllerParams { feedback: Feedback::LoadCell, ..Default::default() };
    let table = [
        (ControllerParams::case(1).unwrap(), [0.600, 0.721, 0.814, 0.802]),
        (ControllerParams::case(2).unwrap(), [0.500, 0.620, 0.709, 0.690]),
        (ControllerParams::case(3).unwrap(), [0.500, 0.567, 0.579, 0.516]),
        (ControllerParams::case(4).unwrap(), [0.500, 0.524, 0.530, 0.509]),
        (lc, [0.500, 0.524, 0.530, 0.509]),
    ];
    for (p, expect) in table {
        let name = format!("{:?} γ={} b̂={} Ĉ={}", p.feedback, p.inertia_compensation, p.b_hat, p.C_hat);
        let got = closed_loop(p);
        eprintln!("{name}: {got:?} (reference {expect:?})");
        for i in 0..4 {
            assert!((got[i] - expect[i]).abs() < 0.002, "{name}: {got:?} vs {expect:?}");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// retuning during a run
// ---------------------------------------------------------------------------------------------

/// A controller after 3 s of a ramp-like run, and the inputs of its next sample.
fn running() -> (Controller, ControllerInputs) {
    let mut c = Controller::new(ControllerParams::default()).unwrap();
    let inp = rest_inputs(T_REF);
    c.initialize(&inp);
    for k in 0..3000u64 {
        let t = k as f64 * 1e-3;
        let w = if t > 2.0 { 20.0 * (t - 2.0) } else { 0.0 };
        c.sample(k, &ControllerInputs { omega_u: w, omega_r: 2.8 * w, theta_u: 10.0 * w * w / 40.0, ..inp });
    }
    let next = ControllerInputs { omega_u: 20.0, omega_r: 56.0, ..inp };
    (c, next)
}

#[test]
fn retuned_gains_take_effect_without_a_bump() {
    let (c, next) = running();
    let last = c.state();
    let mut tuned = c.clone();
    let p = ControllerParams { K_pt: 2.0 * c.params().K_pt, K_ps: 0.5 * c.params().K_ps, ..c.params().clone() };
    tuned.retune(p.clone(), 3.0).unwrap();
    // the integrals absorb the proportional change at the last sample's error
    let s = tuned.state();
    assert_eq!(s.tension_integral, last.tension_integral - c.params().K_pt * last.tension_error);
    assert_eq!(s.z, last.z);
    // so the output at the last sample's error is unchanged
    let u_old = c.tension_pi().output(last.tension_error);
    let u_new = tuned.tension_pi().output(last.tension_error);
    assert!((u_old - u_new).abs() < 1e-12, "{u_old} vs {u_new}");
    // and at the next sample the outputs differ only by the new gain times the error's change
    let (a, b) = (c.outputs(3000, &next), tuned.outputs(3000, &next));
    let e_next = next.tension_ref - a.tension_est; // same estimator state in both
    assert_eq!(a.tension_est, b.tension_est);
    let expect = c.params().K_pt * (e_next - last.tension_error);
    assert!((b.u_u - a.u_u - expect).abs() < 1e-9, "{} vs {}", b.u_u - a.u_u, expect);
}

#[test]
fn retuning_refuses_fixed_and_invalid_parameters_and_changes_nothing() {
    let (mut c, _) = running();
    let before = c.clone();
    let fixed = ControllerParams { sample_period: 2e-3, ..c.params().clone() };
    assert!(c.retune(fixed, 3.0).unwrap_err().contains("sample_period is fixed"));
    let fixed = ControllerParams { feedback: Feedback::LoadCell, ..c.params().clone() };
    assert!(c.retune(fixed, 3.0).unwrap_err().contains("feedback is fixed"));
    // a filter made unstable: T_s = 1 ms > 2 T_f
    let unstable = ControllerParams { T_f: 4e-4, ..c.params().clone() };
    assert!(c.retune(unstable, 3.0).unwrap_err().contains("unstable"));
    assert_eq!(c, before);
}

#[test]
fn a_retuned_speed_profile_continues_its_ramp() {
    let (mut c, next) = running();
    let v_before = c.outputs(3000, &next).v_ref;
    let p = ControllerParams { accel: 0.35, ..c.params().clone() };
    c.retune(p, 3.0).unwrap();
    assert_eq!(c.outputs(3000, &next).v_ref, v_before, "no jump at the change");
    let s = c.state();
    assert_eq!((s.ramp_t, s.ramp_v), (3.0, v_before));
    assert!((c.outputs(5000, &next).v_ref - (v_before + 0.35 * 2.0)).abs() < 1e-12);
}

/// A closed loop of `p` with the plant of crate::plant at 0.5 kgf, started as docs/model.md §5
/// says ([`crate::sim::ClosedLoop`]), for `n` samples; `change(k, plant)` may retune the plant.
/// Returns (t, tension, controller outputs) at every sample.
fn run_loop(
    p: ControllerParams,
    n: u64,
    mut change: impl FnMut(u64, &mut crate::plant::Plant),
) -> Vec<(f64, f64, ControllerOutputs)> {
    let mut run = crate::sim::ClosedLoop::startup(Default::default(), p, T_REF).unwrap();
    (0..n)
        .map(|k| {
            change(k, &mut run.plant);
            let (t, tension) = (run.time(), run.plant.outputs().tension);
            (t, tension, run.step().unwrap())
        })
        .collect()
}

fn max_dev(run: &[(f64, f64, ControllerOutputs)], t0: f64, t1: f64) -> f64 {
    run.iter().filter(|r| r.0 >= t0 && r.0 <= t1).map(|r| (r.1 - T_REF).abs()).fold(0.0, f64::max)
}

fn rms_dev(run: &[(f64, f64, ControllerOutputs)], t0: f64, t1: f64) -> f64 {
    let d: Vec<f64> = run.iter().filter(|r| r.0 >= t0 && r.0 <= t1).map(|r| r.1 - T_REF).collect();
    (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt()
}

/// Case 5 (docs/model.md §6): from b̂ = Ĉ = 0 the estimates reach the plant's b and C within
/// 10 % by 7 s, and over 5-10 s the tension deviates at most 1.2 times as much as Case 4's.
#[test]
fn case5_identifies_the_friction_online_and_holds_the_tension_like_case4() {
    let case4 = run_loop(ControllerParams::case(4).unwrap(), 10_000, |_, _| {});
    let case5 = run_loop(ControllerParams::case(5).unwrap(), 10_000, |_, _| {});
    let at7 = case5[7000].2;
    assert!((at7.b_est / B_FRICTION - 1.0).abs() < 0.1, "b = {} vs {B_FRICTION}", at7.b_est);
    assert!((at7.C_est / C_FRICTION - 1.0).abs() < 0.1, "C = {} vs {C_FRICTION}", at7.C_est);
    // before both rolls slide (0-2 s) nothing is learnt: the estimates are the initial zeros
    assert!(case5[..2000].iter().all(|r| r.2.b_est == 0.0 && r.2.C_est == 0.0));
    let (m4, m5) = (max_dev(&case4, 5.0, 10.0), max_dev(&case5, 5.0, 10.0));
    assert!(m5 <= 1.2 * m4, "Case 5 {m5} N vs Case 4 {m4} N over 5-10 s");
}

/// Drift: C_u and C_r (and the static friction) doubled at 8 s: Ĉ follows within 1 s, and from
/// 10 s on (the transient over) the tension error is within twice Case 4's steady error over
/// the same time without the change; Case 4 holding the stale Ĉ is far off.
#[test]
fn case5_follows_a_friction_change_that_stale_case4_cannot() {
    let double = |k: u64, plant: &mut crate::plant::Plant| {
        if k == 8000 {
            let mut p = plant.params().clone();
            (p.C_su, p.C_sr, p.C_u, p.C_r) = (2.0 * p.C_su, 2.0 * p.C_sr, 2.0 * p.C_u, 2.0 * p.C_r);
            plant.set_params(p).unwrap();
        }
    };
    let steady4 = run_loop(ControllerParams::case(4).unwrap(), 20_000, |_, _| {});
    let stale4 = run_loop(ControllerParams::case(4).unwrap(), 20_000, double);
    let case5 = run_loop(ControllerParams::case(5).unwrap(), 20_000, double);
    let c9 = case5[9000].2.C_est;
    assert!((c9 / (2.0 * C_FRICTION) - 1.0).abs() < 0.1, "C at 9 s = {c9} vs {}", 2.0 * C_FRICTION);
    let (e4, e5, stale) = (rms_dev(&steady4, 10.0, 20.0), rms_dev(&case5, 10.0, 20.0), rms_dev(&stale4, 10.0, 20.0));
    assert!(e5 <= 2.0 * e4, "Case 5 after the change {e5} N vs Case 4's steady {e4} N");
    assert!(stale > 5.0 * e5, "stale Case 4 {stale} N");
}

#[test]
fn an_external_speed_reference_replaces_the_profile_and_is_ignored_without_the_flag() {
    let rest = rest_inputs(T_REF);
    // at t = 5 s the internal profile is at 0.7 * 3 = 2.1 m/s
    let k = 5000;
    let internal = Controller::new(ControllerParams::default()).unwrap();
    let with = ControllerInputs { speed_ref: 1.25, ..rest };
    assert_eq!(internal.outputs(k, &with).v_ref, internal.outputs(k, &rest).v_ref);
    assert!((internal.outputs(k, &rest).v_ref - 2.1).abs() < 1e-12);
    let p = ControllerParams { speed_ref_external: true, ..ControllerParams::default() };
    let mut external = Controller::new(p).unwrap();
    external.initialize(&rest);
    assert_eq!(external.outputs(k, &with).v_ref, 1.25);
    // the speed loop acts on the reference given: more speed asked, more rewind voltage
    assert!(external.outputs(k, &with).u_r > external.outputs(k, &rest).u_r);
    let bad = ControllerInputs { speed_ref: f64::NAN, ..rest };
    assert_eq!(bad.validate().unwrap_err(), "input speed_ref = NaN must be finite");
}
