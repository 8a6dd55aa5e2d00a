//! The design report: human-readable text and machine-readable JSON.

use super::analysis::{Design, LoopReport};
use super::friction::FrictionId;
use std::fmt::Write;
use webtension::G0;

fn cplx(v: &[(f64, f64)]) -> String {
    v.iter()
        .map(|(re, im)| {
            if *im == 0.0 {
                format!("{re:.4}")
            } else if *im > 0.0 {
                format!("{re:.4}+{im:.4}j")
            } else {
                format!("{re:.4}{im:.4}j")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn db(x: f64) -> String {
    if x.is_finite() {
        format!("{:.2} dB", 20.0 * x.log10())
    } else {
        "inf".into()
    }
}

fn loop_text(out: &mut String, title: &str, l: &LoopReport, kp_unit: &str, ki_unit: &str) {
    let _ = writeln!(out, "\n== {title} ==");
    let _ = writeln!(out, "plant  num {:?}", l.plant.num);
    let _ = writeln!(out, "       den {:?}", l.plant.den);
    let _ = writeln!(out, "plant poles: {}", cplx(&l.plant.poles));
    let _ = writeln!(out, "{}", l.pi.note);
    let _ = writeln!(
        out,
        "ω₁ = {:.4} rad/s, ∠G(jω₁) = {:.3}°, |G(jω₁)| = {:.6}",
        l.pi.omega_1, l.pi.plant_phase_deg, l.pi.plant_mag
    );
    let _ = writeln!(out, "K_p = {:.6} {kp_unit}   K_i = {:.6} {ki_unit}", l.pi.K_p, l.pi.K_i);
    let m = &l.margins;
    let gm_at = if m.w_pc.is_finite() { format!("at {:.3} rad/s", m.w_pc) } else { "no −180° crossing".to_owned() };
    let _ = writeln!(
        out,
        "margins: GM = {} ({gm_at}), PM = {:.3}° (at {:.4} rad/s), stability margin min|1+L| = {:.4} (at {:.3} rad/s)",
        db(m.gm),
        m.pm_deg,
        m.w_gc,
        m.sm,
        m.w_sm
    );
    let _ = writeln!(out, "0 dB crossings of the loop gain ({}):", m.gain_crossings.len());
    for c in &m.gain_crossings {
        let _ = writeln!(
            out,
            "   ω = {:10.4} rad/s  ∠L = {:8.3}°  PM = {:8.3}°  |L| {}",
            c.omega,
            c.phase_deg,
            c.phase_margin_deg,
            if c.falling { "falls through 1" } else { "rises through 1" }
        );
    }
    if m.phase_crossings.is_empty() {
        let _ = writeln!(out, "−180° crossings: none (gain margin infinite)");
    }
    for c in &m.phase_crossings {
        let _ = writeln!(out, "   −180° at ω = {:.4} rad/s, GM = {:.3} dB", c.omega, c.gain_margin_db);
    }
    let _ = writeln!(out, "closed SISO loop poles: {}", cplx(&l.closed_poles));
}

/// The text report.
pub fn text(d: &Design, friction: Option<&FrictionId>) -> String {
    let mut out = String::new();
    let p = &d.config.plant;
    let o = &d.linear.op;
    let _ = writeln!(out, "Web tension control design (Lin 2003, Section IV) — SI units");
    let _ = writeln!(
        out,
        "operating point: V̄_r = {} m/s, R_u = {} m, R_r = {} m, J_u = {:.5e} kg m², J_r = {:.5e} kg m², t̄ = {:.4} N ({:.4} kgf)",
        o.V_r, o.R_u, o.R_r, o.J_u, o.J_r, o.tension, o.tension / G0
    );
    let _ = writeln!(out, "\n== Linearisation (23) ==");
    for (i, r) in d.linear.A.iter().enumerate() {
        let _ = writeln!(
            out,
            "A[{i}] = [{:12.5}, {:12.5}, {:12.5}]   B[{i}] = [{:10.5}, {:10.5}]",
            r[0], r[1], r[2], d.linear.B[i][0], d.linear.B[i][1]
        );
    }
    let _ = writeln!(
        out,
        "exact Jacobian A[0][2] = K R_r − t̄ R_r/L = {:.5} ((23) of docs/model.md §3 uses K R_r = {:.5}; relative {:.3e})",
        d.linear.A02_exact,
        d.linear.A[0][2],
        (d.linear.A[0][2] - d.linear.A02_exact) / d.linear.A[0][2]
    );
    let _ = writeln!(
        out,
        "open-loop eigenvalues: {}  (slowest τ = {:.3} s)",
        cplx(&d.linear.eigenvalues),
        d.linear.tau_slowest
    );
    loop_text(&mut out, "Tension loop (27), PI (24)", &d.tension, "V/N", "V/(N s)");
    let _ = writeln!(
        out,
        "   (kgf display: K_pt = {:.4} V/kgf, K_it = {:.4} V/(kgf s))",
        d.gains.K_pt * G0,
        d.gains.K_it * G0
    );
    loop_text(&mut out, "Speed loop (28), PI (25)", &d.speed, "V s/rad", "V/rad");

    let ob = &d.observer;
    let _ = writeln!(out, "\n== Observer (docs/model.md §2) ==");
    let _ = writeln!(
        out,
        "a = {}, N = {}, ζ = {}; J_u(R_u0) = {:.5e} kg m²; τ_ol = {:.4} s ({}); τ_o = {:.4} s",
        d.config.observer.a, d.config.observer.N, d.config.observer.zeta, ob.J_u, ob.tau_ol, ob.tau_ol_source, ob.tau_o
    );
    let _ = writeln!(
        out,
        "K_po = {:.6e} N m s/rad, K_io = {:.6e} N m/rad, T_f = {:.6} s; poles {}",
        ob.K_po,
        ob.K_io,
        ob.T_f,
        cplx(&ob.poles)
    );

    let a = &d.adaptation;
    let at = &a.tuning;
    let _ = writeln!(out, "\n== Online friction identification, Case 5 (docs/model.md §6) ==");
    let _ = writeln!(
        out,
        "regressor filter τ = {} s (20 T_s; τ_o = {:.3} s); equation error σ = {:.1e} N m (1 % of b ω_u + C at V̄_r; noise-free residual {:.1e} N m)",
        at.tau, ob.tau_o, at.sigma, a.residual_rms
    );
    let _ = writeln!(
        out,
        "drift: C {:.2e} N m/√s (followed with a 0.2 s time constant at steady speed), b {:.1e} N m s/rad/√s (a tenth in 100 s); priors 2 b = {:.3e}, 2 C = {:.4e}; slides above {} rad/s",
        at.drift_C, at.drift_b, at.sd_b0, at.sd_C0, at.omega_min
    );
    let _ = writeln!(
        out,
        "conditioning of the regression (correlation of the regressors): ramp {:.4}, steady speed {:.6} (b and C separable on the ramp only)",
        a.correlation_ramp, a.correlation_steady
    );
    let _ = writeln!(
        out,
        "excitation threshold {} (geometric mean of the ramp's smallest relative change of φ₁, {:.3}, and the steady speed's largest, {:.3}): below it only C is updated",
        at.excitation, a.excitation_ramp_min, a.excitation_steady_max
    );
    let _ = writeln!(
        out,
        "simulated Case 5 start-up: estimates in use from {}; at the ramp's end b̂ = {:.4e} ({:+.2} %), Ĉ = {:.4e} ({:+.2} %)",
        a.in_use_at.map(|t| format!("{t:.3} s")).unwrap_or_else(|| "never".into()),
        a.b_at_ramp_end,
        100.0 * a.b_error,
        a.C_at_ramp_end,
        100.0 * a.C_error
    );

    let m = &d.mimo;
    let _ = writeln!(out, "\n== Closed MIMO loop (26) ==");
    let _ = writeln!(out, "eigenvalues: {}  ({})", cplx(&m.eigenvalues), if m.stable { "stable" } else { "UNSTABLE" });
    let _ = writeln!(
        out,
        "resonance: |T/T_ref| peaks at {:.4} ({}) at {:.2} rad/s; lightly damped pole pair at {:.2} rad/s, ζ = {:.4}",
        m.resonance_peak,
        db(m.resonance_peak),
        m.resonance_omega,
        m.resonance_pole_omega,
        m.resonance_pole_damping
    );
    let dc_t = m.t_over_tref.tf.as_ref().map(|t| t.dc_gain()).unwrap_or(f64::NAN);
    let dc_w = m.wr_over_wref.tf.as_ref().map(|t| t.dc_gain()).unwrap_or(f64::NAN);
    let _ = writeln!(out, "DC gains: T/T_ref = {dc_t:.6}, ω_r/ω_r,ref = {dc_w:.6}");

    let _ = writeln!(out, "\n== Roll life (R_u from R_u0 to the core; gains fixed, V̄_r = {} m/s) ==", o.V_r);
    let _ = writeln!(
        out,
        "{:>9} {:>9} {:>11} {:>9} {:>9} {:>9} {:>9} {:>7} {:>10} {:>10}",
        "R_u [mm]", "R_r [mm]", "J_u", "GM_t dB", "PM_t °", "GM_s dB", "PM_s °", "stable", "ω_res", "ω_ecc"
    );
    for l in &d.life {
        let gm = |x: f64| if x.is_finite() { format!("{:.2}", 20.0 * x.log10()) } else { "inf".into() };
        let _ = writeln!(
            out,
            "{:9.3} {:9.3} {:11.4e} {:>9} {:9.2} {:>9} {:9.2} {:>7} {:10.2} {:10.2}",
            l.R_u * 1e3,
            l.R_r * 1e3,
            l.J_u,
            gm(l.tension_gm),
            l.tension_pm_deg,
            gm(l.speed_gm),
            l.speed_pm_deg,
            if l.mimo_stable { "yes" } else { "NO" },
            l.resonance_omega,
            l.eccentricity_omega
        );
    }
    let _ = writeln!(out, "\n== Eccentricity (Section IV.D) ==\n{}", d.eccentricity.note);
    let _ = writeln!(out, "unwind radius at the end of the start-up: {:.4} mm", d.eccentricity.R_u_end * 1e3);
    if let Some(f) = friction {
        let _ = writeln!(out, "\n== Friction identification (31), Fig. 10 ({}, no web, torque mode) ==", f.source);
        for s in &f.samples {
            let _ = writeln!(
                out,
                "   u_u = {:7.3} V  torque = {:.5e} N m  ω = {:9.4} rad/s{}",
                s.u,
                s.torque,
                s.omega,
                if s.stuck { "  (stuck: below static friction, not fitted)" } else { "" }
            );
        }
        let _ = writeln!(
            out,
            "fit: b = {:.5e} N m s/rad (true {:.5e}, {:+.3} %), C = {:.5e} N m (true {:.5e}, {:+.3} %)",
            f.b,
            p.b_u,
            100.0 * (f.b / p.b_u - 1.0),
            f.C,
            p.C_u,
            100.0 * (f.C / p.C_u - 1.0)
        );
    }
    let _ = writeln!(out, "\n== Controller parameters ==");
    let _ = writeln!(
        out,
        "K_pt = {:.6}  K_it = {:.6}  K_ps = {:.6}  K_is = {:.6}  K_po = {:.6e}  K_io = {:.6e}  T_f = {:.6}",
        d.gains.K_pt, d.gains.K_it, d.gains.K_ps, d.gains.K_is, ob.K_po, ob.K_io, ob.T_f
    );
    out
}
