//! The whole Section IV design from a [`DesignConfig`]: linearisation, decentralised
//! loops, PI and observer gains, margins, the closed MIMO loop, robustness views.

use super::adaptation::AdaptationDesign;
use super::gains::{design_observer, design_pi, ObserverDesign, PiDesign};
use super::linear::{jacobian_exact, model23, LinearModel, OpPoint};
use super::loops::{speed_plant, tension_plant, ClosedLoop, PiGains, IN_ECC, IN_T_REF, IN_W_REF, OUT_T, OUT_W_R};
use super::margins::{margins, Margins};
use super::params::DesignConfig;
use super::tf::{logspace, FreqResponse, Tf};
use crate::error::DesignError;
use nalgebra::Complex;
use serde::Serialize;

/// A transfer function with its coefficients (descending, python-control order), poles,
/// zeros and frequency response on the report grid.
#[derive(Debug, Clone, Serialize)]
pub struct TfReport {
    pub name: String,
    pub num: Vec<f64>,
    pub den: Vec<f64>,
    pub poles: Vec<(f64, f64)>,
    pub zeros: Vec<(f64, f64)>,
    pub response: FreqResponse,
    #[serde(skip)]
    pub tf: Option<Tf>,
}

impl TfReport {
    pub fn new(name: &str, tf: &Tf, omega: &[f64]) -> Result<TfReport, DesignError> {
        let c = |v: Vec<Complex<f64>>| -> Vec<(f64, f64)> {
            let mut v = v;
            super::loops::sort_roots(&mut v);
            v.iter().map(|z| (z.re, z.im)).collect()
        };
        Ok(TfReport {
            name: name.to_string(),
            num: tf.num.descending(),
            den: tf.den.descending(),
            poles: c(tf.poles()?),
            zeros: c(tf.zeros()?),
            response: tf.freq_response(omega),
            tf: Some(tf.clone()),
        })
    }
}

/// One loop: plant, PI, loop gain, margins.
#[derive(Debug, Clone, Serialize)]
pub struct LoopReport {
    pub plant: TfReport,
    pub pi: PiDesign,
    pub loop_gain: TfReport,
    pub margins: Margins,
    /// poles of the closed SISO loop 1 + L = 0
    pub closed_poles: Vec<(f64, f64)>,
}

#[derive(Debug, Clone, Serialize)]
pub struct LinearReport {
    pub op: OpPoint,
    /// (23) as in docs/model.md §3, row-major
    pub A: [[f64; 3]; 3],
    pub B: [[f64; 2]; 3],
    /// exact Jacobian `A[0][2] = K R_r − t̄ R_r / L`
    pub A02_exact: f64,
    pub eigenvalues: Vec<(f64, f64)>,
    /// slowest open-loop time constant −1/Re(λ) \[s\]
    pub tau_slowest: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct MimoReport {
    /// closed-loop state matrix (Δt, Δω_u, Δω_r, ∫e_t, ∫e_s), row-major
    pub A: Vec<Vec<f64>>,
    /// inputs (Δt_ref, Δω_r,ref, unwind disturbance torque)
    pub B: Vec<Vec<f64>>,
    /// outputs (Δt, Δω_r)
    pub C: Vec<Vec<f64>>,
    pub eigenvalues: Vec<(f64, f64)>,
    pub stable: bool,
    /// T/T_ref (Fig. 12)
    pub t_over_tref: TfReport,
    /// ω_r/ω_r,ref (Fig. 13)
    pub wr_over_wref: TfReport,
    /// tension per unit eccentricity torque on the unwind shaft \[N/(N m)\]
    pub t_over_ecc: TfReport,
    /// peak |T/T_ref| and its frequency (the closed-loop resonance)
    pub resonance_peak: f64,
    pub resonance_omega: f64,
    /// lightly damped closed-loop pole pair: |Im λ| \[rad/s\] and its damping ratio
    pub resonance_pole_omega: f64,
    pub resonance_pole_damping: f64,
}

/// One point of the roll-life sweep.
#[derive(Debug, Clone, Serialize)]
pub struct LifePoint {
    pub R_u: f64,
    pub R_r: f64,
    pub J_u: f64,
    pub J_r: f64,
    pub tension_gm: f64,
    pub tension_pm_deg: f64,
    pub tension_crossings: Vec<f64>,
    pub speed_gm: f64,
    pub speed_pm_deg: f64,
    pub speed_crossings: Vec<f64>,
    pub mimo_stable: bool,
    pub resonance_omega: f64,
    /// eccentricity frequency at the operating speed, V̄_r/R_u \[rad/s\]
    pub eccentricity_omega: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct EccentricityReport {
    /// disturbance band = unwind roll speed over the start-up \[rad/s\]
    pub band_min: f64,
    pub band_max: f64,
    /// unwind radius at the end of the start-up \[m\]
    pub R_u_end: f64,
    pub resonance_omega: f64,
    /// resonance / band_max
    pub separation_ratio: f64,
    /// peak |Δt/d_u| over the band and its frequency \[N/(N m)\], and at the resonance
    pub gain_in_band_max: f64,
    pub gain_in_band_omega: f64,
    pub gain_at_resonance: f64,
    /// time (s), ω_u (rad/s) samples of the start-up
    pub startup: Vec<(f64, f64)>,
    /// unwind radius \[m\] below which, at V̄_r, V̄_r/R_u exceeds the closed-loop resonance
    pub life_crossing_R_u: Option<f64>,
    pub note: String,
}

#[derive(Debug, Clone, Serialize)]
pub struct Design {
    pub config: DesignConfig,
    pub linear: LinearReport,
    pub tension: LoopReport,
    pub speed: LoopReport,
    pub gains: PiGains,
    pub observer: ObserverDesign,
    pub mimo: MimoReport,
    pub life: Vec<LifePoint>,
    pub eccentricity: EccentricityReport,
    /// Tuning of the online friction identification (Case 5) and its simulated start-up.
    pub adaptation: AdaptationDesign,
}

fn pairs(v: &[Complex<f64>]) -> Vec<(f64, f64)> {
    v.iter().map(|z| (z.re, z.im)).collect()
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect()).collect()
}

fn loop_report(plant: &Tf, pi: PiDesign, name: &str, omega: &[f64]) -> Result<LoopReport, DesignError> {
    let l = Tf::pi(pi.K_p, pi.K_i).mul(plant);
    let m = margins(&l)?;
    let mut cp = super::loops::closed_loop_poly(&l).roots()?;
    super::loops::sort_roots(&mut cp);
    Ok(LoopReport {
        plant: TfReport::new(&format!("G_{name}"), plant, omega)?,
        pi,
        loop_gain: TfReport::new(&format!("L_{name}"), &l, omega)?,
        margins: m,
        closed_poles: pairs(&cp),
    })
}

/// Closed-loop resonance: the lightly damped complex pole pair with the largest |Im|.
fn resonance_pole(eig: &[Complex<f64>]) -> (f64, f64) {
    let mut best = (f64::NAN, f64::NAN);
    let mut best_im = 0.0;
    for z in eig {
        if z.im > best_im {
            best_im = z.im;
            best = (z.im, -z.re / z.norm());
        }
    }
    best
}

pub fn mimo_report(m: &LinearModel, g: &PiGains, omega: &[f64]) -> Result<MimoReport, DesignError> {
    let cl = ClosedLoop::new(m, g);
    let eig = cl.eigenvalues()?;
    let t_tr = cl.channel(OUT_T, IN_T_REF)?;
    let w_wr = cl.channel(OUT_W_R, IN_W_REF)?;
    let t_ecc = cl.channel(OUT_T, IN_ECC)?;
    let t_rep = TfReport::new("T/T_ref", &t_tr, omega)?;
    // The resonance: the lightly damped pole pair, and the local peak of |T/T_ref| near it
    // (|T/T_ref| ≈ 1 at low frequency, so the global maximum need not be the resonance).
    let (rw, rz) = resonance_pole(&eig);
    let (pk, wpk) = if rw.is_finite() {
        let fine = logspace(rw / 1.5, rw * 1.5, 20_001);
        let r = t_tr.freq_response(&fine);
        let (pk, wpk) = r.peak();
        // a peak at the window's edge is no local maximum: report the pole frequency
        if wpk <= fine[0] * 1.0001 || wpk >= fine[fine.len() - 1] / 1.0001 {
            (t_tr.eval_jw(rw).norm(), rw)
        } else {
            (pk, wpk)
        }
    } else {
        t_rep.response.peak()
    };
    Ok(MimoReport {
        A: rows(&cl.A),
        B: rows(&cl.B),
        C: rows(&cl.C),
        stable: eig.iter().all(|z| z.re < 0.0),
        eigenvalues: pairs(&eig),
        t_over_tref: t_rep,
        wr_over_wref: TfReport::new("omega_r/omega_r_ref", &w_wr, omega)?,
        t_over_ecc: TfReport::new("T/d_ecc", &t_ecc, omega)?,
        resonance_peak: pk,
        resonance_omega: wpk,
        resonance_pole_omega: rw,
        resonance_pole_damping: rz,
    })
}

/// Unwind roll speed over the start-up: the web leaves at V_ref, the radius shrinks as
/// (29). Returns samples (t, ω_u, R_u) every `dt_out`.
pub fn startup_unwind_speed(cfg: &DesignConfig, dt_out: f64) -> Result<Vec<(f64, f64, f64)>, DesignError> {
    let p = &cfg.plant;
    let two_pi = 2.0 * std::f64::consts::PI;
    let radius = |th: f64| p.R_u0 - p.h * th / two_pi;
    let f = |t: f64, th: f64| -> Result<f64, DesignError> {
        let r = radius(th);
        if r <= p.R_core {
            return Err(DesignError::infeasible(
                "start-up",
                format!("the unwind roll reaches its core (t = {t:.3} s)"),
            ));
        }
        Ok(cfg.startup.profile.velocity(t) / r)
    };
    let h = 1e-3;
    let n = (cfg.startup.t_end / h).ceil() as usize;
    let every = ((dt_out / h).round() as usize).max(1);
    let mut th = [0.0];
    let mut out = vec![(0.0, 0.0, p.R_u0)];
    for k in 0..n {
        let t = k as f64 * h;
        th = webtension::numerics::rk4_step(t, &th, h, |t, x| Ok::<_, DesignError>([f(t, x[0])?]))?;
        if (k + 1) % every == 0 || k + 1 == n {
            let tt = (k + 1) as f64 * h;
            out.push((tt, f(tt, th[0])?, radius(th[0])));
        }
    }
    Ok(out)
}

/// Run the full design.
pub fn design(cfg: &DesignConfig) -> Result<Design, DesignError> {
    cfg.validate()?;
    let p = &cfg.plant;
    let omega = logspace(cfg.grid.w_min, cfg.grid.w_max, cfg.grid.points);
    let op = OpPoint::new(p, cfg.operating.V_r, cfg.op_R_u(), cfg.op_R_r(), cfg.op_tension())?;
    let lin = model23(p, &op);
    let exact = jacobian_exact(p, &op);
    let a_dyn = nalgebra::DMatrix::from_fn(3, 3, |i, j| lin.A[(i, j)]);
    let eig = super::loops::eigenvalues(&a_dyn)?;
    let slowest = eig.iter().map(|z| -z.re).filter(|r| *r > 0.0).fold(f64::INFINITY, f64::min);
    let linear = LinearReport {
        op,
        A: [
            [lin.A[(0, 0)], lin.A[(0, 1)], lin.A[(0, 2)]],
            [lin.A[(1, 0)], lin.A[(1, 1)], lin.A[(1, 2)]],
            [lin.A[(2, 0)], lin.A[(2, 1)], lin.A[(2, 2)]],
        ],
        B: [[lin.B[(0, 0)], lin.B[(0, 1)]], [lin.B[(1, 0)], lin.B[(1, 1)]], [lin.B[(2, 0)], lin.B[(2, 1)]]],
        A02_exact: exact.A[(0, 2)],
        eigenvalues: pairs(&eig),
        tau_slowest: 1.0 / slowest,
    };

    let gt = tension_plant(&lin)?;
    let gs = speed_plant(&lin)?;
    let pit = design_pi(&gt, &cfg.tension_loop, "tension loop")?;
    let pis = design_pi(&gs, &cfg.speed_loop, "speed loop")?;
    let gains = PiGains { K_pt: pit.K_p, K_it: pit.K_i, K_ps: pis.K_p, K_is: pis.K_i };
    let tension = loop_report(&gt, pit, "t", &omega)?;
    let speed = loop_report(&gs, pis, "s", &omega)?;
    let observer = design_observer(p, &cfg.observer)?;
    let mimo = mimo_report(&lin, &gains, &omega)?;

    // roll life: R_u from R_u0 to the core, gains fixed
    let mut life = Vec::with_capacity(cfg.life_points);
    for k in 0..cfg.life_points {
        let f = k as f64 / (cfg.life_points - 1) as f64;
        let R_u = p.R_u0 + f * (p.R_core - p.R_u0);
        let R_r = OpPoint::rewind_radius_for(p, R_u);
        let o = OpPoint::new(p, cfg.operating.V_r, R_u, R_r, cfg.op_tension())?;
        let m = model23(p, &o);
        let lt = Tf::pi(gains.K_pt, gains.K_it).mul(&tension_plant(&m)?);
        let ls = Tf::pi(gains.K_ps, gains.K_is).mul(&speed_plant(&m)?);
        let (mt, ms) = (margins(&lt)?, margins(&ls)?);
        let cl = ClosedLoop::new(&m, &gains);
        let e = cl.eigenvalues()?;
        life.push(LifePoint {
            R_u,
            R_r,
            J_u: o.J_u,
            J_r: o.J_r,
            tension_gm: mt.gm,
            tension_pm_deg: mt.pm_deg,
            tension_crossings: mt.gain_crossings.iter().map(|c| c.omega).collect(),
            speed_gm: ms.gm,
            speed_pm_deg: ms.pm_deg,
            speed_crossings: ms.gain_crossings.iter().map(|c| c.omega).collect(),
            mimo_stable: e.iter().all(|z| z.re < 0.0),
            resonance_omega: resonance_pole(&e).0,
            eccentricity_omega: cfg.operating.V_r / R_u,
        });
    }

    // eccentricity (Section IV.D)
    let su = startup_unwind_speed(cfg, 0.05)?;
    let band_max = su.iter().map(|s| s.1).fold(0.0, f64::max);
    let band_min = su.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
    let tecc = cl_tf(&mimo.t_over_ecc)?;
    let band = logspace(band_min.max(1e-2), band_max.max(2e-2), 4001);
    let (gmax, gw) = tecc.freq_response(&band).peak();
    let gres = tecc.eval_jw(mimo.resonance_omega).norm();
    let ratio = mimo.resonance_omega / band_max;
    // over the roll's life, at the operating speed, the eccentricity frequency V̄_r/R_u grows;
    // the radius where it first reaches the closed-loop resonance of that radius
    let mut life_crossing_R_u = None;
    for w in life.windows(2) {
        let (a, b) = (w[0].eccentricity_omega - w[0].resonance_omega, w[1].eccentricity_omega - w[1].resonance_omega);
        if a < 0.0 && b >= 0.0 {
            let f = a / (a - b);
            life_crossing_R_u = Some(w[0].R_u + f * (w[1].R_u - w[0].R_u));
            break;
        }
    }
    let note = format!(
        "start-up disturbance band {band_min:.1}-{band_max:.1} rad/s (unwind roll speed); closed-loop \
         resonance {:.1} rad/s = {ratio:.2} × the band's top; |Δt/d_u| peaks at {gmax:.3} N/(N m) in the band \
         (at {gw:.1} rad/s) against {gres:.3} at the resonance{}",
        mimo.resonance_omega,
        if ratio > 1.2 {
            " — the resonance lies clear of the band"
        } else {
            " — WARNING: the band reaches the resonance"
        }
    ) + &match life_crossing_R_u {
        Some(r) => format!(
            ". Later in the roll's life, at V̄_r = {} m/s the eccentricity frequency V̄_r/R_u reaches the \
             closed-loop resonance at R_u ≈ {:.2} mm: run eccentric rolls slower from there on",
            cfg.operating.V_r,
            r * 1e3
        ),
        None => ". Over the roll's life the eccentricity frequency at V̄_r stays below the resonance".to_string(),
    };
    let eccentricity = EccentricityReport {
        band_min,
        band_max,
        R_u_end: su.last().map(|s| s.2).unwrap_or(p.R_u0),
        resonance_omega: mimo.resonance_omega,
        separation_ratio: ratio,
        gain_in_band_max: gmax,
        gain_in_band_omega: gw,
        gain_at_resonance: gres,
        startup: su.iter().map(|s| (s.0, s.1)).collect(),
        life_crossing_R_u,
        note,
    };

    let base = super::ssv::controller_params_of(cfg, &gains, &observer);
    let adaptation = super::adaptation::design_adaptation(cfg, &base)?;
    Ok(Design { config: cfg.clone(), linear, tension, speed, gains, observer, mimo, life, eccentricity, adaptation })
}

fn cl_tf(r: &TfReport) -> Result<Tf, DesignError> {
    r.tf.clone().ok_or_else(|| DesignError::numerics(format!("{}: no transfer function", r.name)))
}
