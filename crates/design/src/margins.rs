//! Gain, phase and stability margins of a loop gain, and every 0 dB / −180° crossing.
//!
//! Same definitions as python-control's `stability_margins` (polynomial method):
//! * phase crossovers: ω ≥ 0 with `Im L(jω) = 0` and `L(jω)` real and `≤ 0`; GM = 1/|L|;
//! * gain crossovers: ω > 0 with `|L(jω)| = 1`; PM = (∠L mod 360°) − 180°;
//! * stability margin: the local minima of `|1 + L(jω)|`;
//! * the reported single values are the GM closest to 1 (in log), the PM smallest in
//!   magnitude and the smallest stability margin.

use super::tf::Tf;
use crate::error::DesignError;
use nalgebra::Complex;
use serde::Serialize;

/// One crossing of the 0 dB line by `|L(jω)|`.
#[derive(Debug, Clone, Serialize)]
pub struct GainCrossing {
    /// rad/s
    pub omega: f64,
    /// ∠L(jω) in (−180°, 180°]
    pub phase_deg: f64,
    /// phase margin at this crossing, (∠L mod 360°) − 180°
    pub phase_margin_deg: f64,
    /// true when |L| falls through 1 with increasing ω
    pub falling: bool,
}

/// One crossing of the negative real axis (−180°).
#[derive(Debug, Clone, Serialize)]
pub struct PhaseCrossing {
    pub omega: f64,
    /// 1/|L(jω)|
    pub gain_margin: f64,
    pub gain_margin_db: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Margins {
    /// gain margin (absolute); `inf` when there is no phase crossover
    pub gm: f64,
    /// phase margin in degrees; `inf` when there is no gain crossover
    pub pm_deg: f64,
    /// stability margin min |1 + L|; `inf` when none found
    pub sm: f64,
    /// phase-crossover frequency of `gm` (NaN when none)
    pub w_pc: f64,
    /// gain-crossover frequency of `pm_deg` (NaN when none)
    pub w_gc: f64,
    /// frequency of `sm` (NaN when none)
    pub w_sm: f64,
    pub gain_crossings: Vec<GainCrossing>,
    pub phase_crossings: Vec<PhaseCrossing>,
    /// all local minima of |1+L|: (ω, |1+L|)
    pub stability_points: Vec<(f64, f64)>,
}

fn norm_sqr(p_re: &super::poly::Poly, p_im: &super::poly::Poly) -> super::poly::Poly {
    p_re.mul(p_re).add(&p_im.mul(p_im))
}

/// Margins of the loop gain `l` (continuous-time SISO).
pub fn margins(l: &Tf) -> Result<Margins, DesignError> {
    let (nr, ni) = l.num.split_jw();
    let (dr, di) = l.den.split_jw();

    // Phase crossovers: Im(N conj D) = Ni Dr − Nr Di = 0
    let im_poly = ni.mul(&dr).sub(&nr.mul(&di));
    let mut phase_crossings = Vec::new();
    if !im_poly.is_zero() {
        for w in im_poly.real_roots(0.0)? {
            let z = l.eval_jw(w);
            if z.re.is_finite() && z.im.is_finite() && z.re <= 0.0 {
                let gm = 1.0 / z.norm();
                phase_crossings.push(PhaseCrossing { omega: w, gain_margin: gm, gain_margin_db: 20.0 * gm.log10() });
            }
        }
    }

    // Gain crossovers: |N|² − |D|² = 0
    let n2 = norm_sqr(&nr, &ni);
    let d2 = norm_sqr(&dr, &di);
    let mag1 = n2.sub(&d2);
    let dmag1 = mag1.derivative();
    let mut gain_crossings = Vec::new();
    if !mag1.is_zero() {
        for w in mag1.real_roots(0.0)? {
            if w <= 0.0 {
                continue;
            }
            let z = l.eval_jw(w);
            let ph = z.im.atan2(z.re).to_degrees();
            gain_crossings.push(GainCrossing {
                omega: w,
                phase_deg: ph,
                phase_margin_deg: ph.rem_euclid(360.0) - 180.0,
                falling: dmag1.eval(w) < 0.0,
            });
        }
    }

    // Stability margin: stationary points of |N + D|² / |D|² with positive curvature
    let (sr, si) = (nr.add(&dr), ni.add(&di));
    let s2 = norm_sqr(&sr, &si);
    let test = s2.derivative().mul(&d2).sub(&d2.derivative().mul(&s2));
    let dtest = test.derivative();
    let mut stability_points = Vec::new();
    if !test.is_zero() {
        for w in test.real_roots(0.0)? {
            if w <= 0.0 || dtest.eval(w) <= 0.0 {
                continue;
            }
            let z = l.eval_jw(w) + Complex::new(1.0, 0.0);
            stability_points.push((w, z.norm()));
        }
    }

    let (mut gm, mut w_pc) = (f64::INFINITY, f64::NAN);
    let mut best = f64::INFINITY;
    for p in &phase_crossings {
        let d = p.gain_margin.ln().abs();
        if d < best {
            best = d;
            gm = p.gain_margin;
            w_pc = p.omega;
        }
    }
    let (mut pm, mut w_gc) = (f64::INFINITY, f64::NAN);
    for g in &gain_crossings {
        if g.phase_margin_deg.abs() < pm.abs() {
            pm = g.phase_margin_deg;
            w_gc = g.omega;
        }
    }
    let (mut sm, mut w_sm) = (f64::INFINITY, f64::NAN);
    for (w, s) in &stability_points {
        if *s < sm {
            sm = *s;
            w_sm = *w;
        }
    }
    Ok(Margins { gm, pm_deg: pm, sm, w_pc, w_gc, w_sm, gain_crossings, phase_crossings, stability_points })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn third_order_textbook_margins() {
        // L = 1/(s (s+1)^2)... scaled: K/(s^3+2s^2+s): phase crossover at ω=1, |L|=K/2
        let l = Tf::from_descending(&[0.5], &[1.0, 2.0, 1.0, 0.0]).unwrap();
        let m = margins(&l).unwrap();
        assert!((m.w_pc - 1.0).abs() < 1e-10);
        assert!((m.gm - 4.0).abs() < 1e-10);
        assert_eq!(m.gain_crossings.len(), 1);
        assert!(m.gain_crossings[0].falling);
        assert!(m.pm_deg > 0.0 && m.pm_deg < 90.0);
    }
}
