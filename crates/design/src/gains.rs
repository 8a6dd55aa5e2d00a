//! PI gains by phase margin (docs/model.md §3) and observer gains (docs/model.md §2).

use super::params::{LoopSpec, ObserverSpec};
use super::tf::{logspace, Tf};
use crate::error::DesignError;
use nalgebra::Complex;
use serde::Serialize;
use webtension::plant::PlantParams;

/// Result of the phase-margin PI design of one loop.
#[derive(Debug, Clone, Serialize)]
pub struct PiDesign {
    pub K_p: f64,
    pub K_i: f64,
    /// design frequency ω₁ \[rad/s\]
    pub omega_1: f64,
    /// ∠G(jω₁) \[deg\] (unwrapped from 0° at low frequency)
    pub plant_phase_deg: f64,
    /// |G(jω₁)|
    pub plant_mag: f64,
    /// required plant phase −180° + φ_m + lag \[deg\]
    pub target_phase_deg: f64,
    /// every frequency where the plant has the target phase (ascending)
    pub target_frequencies: Vec<f64>,
    /// false when no frequency has the target phase and the fallback ω₁ was used
    pub target_reached: bool,
    /// the plant phase range seen on 1e-4 … 1e7 rad/s \[deg\]
    pub phase_min_deg: f64,
    pub phase_max_deg: f64,
    /// human-readable statement of the choice made
    pub note: String,
}

/// Unwrapped phase of `g` on a grid, in degrees, starting from the principal value.
fn unwrapped_phase(g: &Tf, w: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(w.len());
    let mut prev: Option<(f64, Complex<f64>)> = None;
    for &wk in w {
        let z = g.eval_jw(wk);
        let ph = match prev {
            None => z.arg().to_degrees(),
            Some((p, zp)) => p + (z / zp).arg().to_degrees(),
        };
        out.push(ph);
        prev = Some((ph, z));
    }
    out
}

/// Design `K_p + K_i/s` so that the loop has phase margin φ_m at ω₁, where
/// `∠G(jω₁) = −180° + φ_m + lag`: `K_p = cos(lag)/|G|`, `K_i = ω₁ sin(lag)/|G|`.
pub fn design_pi(g: &Tf, spec: &LoopSpec, name: &str) -> Result<PiDesign, DesignError> {
    let lag = spec.pi_lag_deg;
    let target = -180.0 + spec.phase_margin_deg + lag;
    let w = logspace(1e-4, 1e7, 22_001);
    let ph = unwrapped_phase(g, &w);
    let (pmin, pmax) = ph.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &p| (a.min(p), b.max(p)));
    // all crossings of the target phase, refined by bisection on the continuous phase
    let mut freqs = Vec::new();
    for k in 0..w.len() - 1 {
        let (f0, f1) = (ph[k] - target, ph[k + 1] - target);
        if f0 == 0.0 {
            freqs.push(w[k]);
            continue;
        }
        if f0 * f1 < 0.0 {
            let (mut lo, mut hi) = (w[k], w[k + 1]);
            let (zref, pref) = (g.eval_jw(w[k]), ph[k]);
            let phase_at = |x: f64| pref + (g.eval_jw(x) / zref).arg().to_degrees() - target;
            let slo = phase_at(lo).signum();
            for _ in 0..200 {
                let mid = (lo * hi).sqrt();
                if phase_at(mid).signum() == slo {
                    lo = mid;
                } else {
                    hi = mid;
                }
                if hi - lo <= 1e-15 * hi {
                    break;
                }
            }
            freqs.push(0.5 * (lo + hi));
        }
    }
    let (omega_1, reached, note) = if let Some(&w1) = freqs.first() {
        let note = if freqs.len() > 1 {
            format!("{name}: ∠G = {target:.2}° at {} frequencies; the lowest, ω₁ = {w1:.4} rad/s, is used", freqs.len())
        } else {
            format!("{name}: ∠G = {target:.2}° at ω₁ = {w1:.4} rad/s")
        };
        (w1, true, note)
    } else {
        match spec.fallback_omega {
            Some(wf) => {
                let p = unwrapped_phase(g, &[1e-4, wf]);
                (
                    wf,
                    false,
                    format!(
                        "{name}: no frequency has the required phase {target:.2}° (the plant phase stays in \
                         [{pmin:.4}°, {pmax:.4}°] and only approaches it asymptotically); chose ω₁ = {wf} rad/s \
                         (parameter fallback_omega, the paper's choice), where ∠G = {:.2}°, so the achieved \
                         phase margin is {:.2}° instead of {:.2}°",
                        p[1],
                        180.0 + p[1] - lag,
                        spec.phase_margin_deg
                    ),
                )
            }
            None => {
                return Err(DesignError::infeasible(
                    name,
                    format!(
                        "no frequency has the required phase {target:.2}° (plant phase range \
                         [{pmin:.2}°, {pmax:.2}°]) and no fallback_omega is set"
                    ),
                ))
            }
        }
    };
    let z = g.eval_jw(omega_1);
    let mag = z.norm();
    if !(mag.is_finite() && mag > 0.0) {
        return Err(DesignError::infeasible(name, format!("|G(jω₁)| = {mag} at ω₁ = {omega_1}")));
    }
    let phase = unwrapped_phase(g, &[1e-4, omega_1])[1];
    let l = lag.to_radians();
    Ok(PiDesign {
        K_p: l.cos() / mag,
        K_i: omega_1 * l.sin() / mag,
        omega_1,
        plant_phase_deg: phase,
        plant_mag: mag,
        target_phase_deg: target,
        target_frequencies: freqs,
        target_reached: reached,
        phase_min_deg: pmin,
        phase_max_deg: pmax,
        note,
    })
}

/// Observer gains of the PI observer (Fig. 4) and their poles.
#[derive(Debug, Clone, Serialize)]
pub struct ObserverDesign {
    /// J_u(R_u0) used \[kg m²\]
    pub J_u: f64,
    /// open-loop time constant used \[s\] and where it came from
    pub tau_ol: f64,
    pub tau_ol_source: String,
    /// observer time constant τ_o = τ_ol/N \[s\]
    pub tau_o: f64,
    pub K_po: f64,
    pub K_io: f64,
    pub T_f: f64,
    /// poles of Ĵ s² + K_po s + K_io (re, im) and −1/T_f
    pub poles: Vec<(f64, f64)>,
}

/// docs/model.md §2: `τ_o = τ_ol/N`, `K_po = 2Ĵ/τ_o`, `K_io = Ĵ/(ζ τ_o)²`, `T_f = τ_o/a`.
pub fn design_observer(p: &PlantParams, spec: &ObserverSpec) -> Result<ObserverDesign, DesignError> {
    let J = p.inertia_u(p.R_u0);
    let (tau_ol, src) = match spec.tau_ol {
        Some(t) => (t, "given".to_string()),
        None => {
            if p.b_u.is_nan() || p.b_u <= 0.0 {
                return Err(DesignError::infeasible("observer", "τ_ol = J_u/b_u needs b_u > 0; give observer.tau_ol"));
            }
            (J / p.b_u, "J_u(R_u0)/b_u (mechanical time constant of the unwind roll)".to_string())
        }
    };
    let tau_o = tau_ol / spec.N;
    let K_po = 2.0 * J / tau_o;
    let K_io = J / (spec.zeta * tau_o).powi(2);
    let T_f = tau_o / spec.a;
    let q = super::poly::Poly::new(vec![K_io, K_po, J]);
    let mut poles: Vec<(f64, f64)> = q.roots()?.iter().map(|z| (z.re, z.im)).collect();
    poles.push((-1.0 / T_f, 0.0));
    Ok(ObserverDesign { J_u: J, tau_ol, tau_ol_source: src, tau_o, K_po, K_io, T_f, poles })
}
