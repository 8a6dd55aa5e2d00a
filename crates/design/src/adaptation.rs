//! Tuning of the online friction identification (Case 5, docs/model.md §6), and the evidence
//! for it: each tuning value follows from a rule stated here, and a simulated Case 5 start-up
//! (the plant of [`webtension::plant`], the designed controller) shows the regression's
//! conditioning, when the estimates come into use and how close they get.
//!
//! Rules (the spec in [`AdaptationSpec`]):
//! * regressor filter `τ = 20 T_s`: the forward-Euler filter is accurate to a few % and still
//!   much faster than the observer (`τ_o`);
//! * equation error `σ = 1 %` of the friction torque `b ω_u + C` at the operating speed
//!   (the noise-free start-up's residual is far smaller; the margin covers a real rig's
//!   encoder differences and model error);
//! * `drift_C` such that at steady speed `C` is followed with time constant `tracking_time`:
//!   with `φ₂ = R_u + R_r` and the random walk's variance `drift_C² T_s` per sample, the
//!   filter's steady gain moves `Ĉ` by the fraction `φ₂ drift_C √T_s / σ` of the error per
//!   sample, so `drift_C = σ √T_s / (φ₂ tracking_time)`;
//! * `drift_b`: the bearing friction may drift by a tenth of itself in 100 s;
//! * priors: twice the nominal `b`, `C` (the estimator starts from zero);
//! * `omega_min = 1 %` of the unwind speed at the operating point;
//! * the excitation threshold: the geometric mean of the smallest relative change of `φ₁` on
//!   the start-up ramp and the largest at steady speed, measured in the simulated start-up.
//!
//! Values are rounded (one or two significant digits) as an engineer would write them; the
//! controller's defaults are these rounded values for the default line (a test checks it).

use super::params::DesignConfig;
use crate::error::DesignError;
use serde::{Deserialize, Serialize};
use webtension::control::{ControllerParams, FrictionTuning};
use webtension::plant::PlantParams;
use webtension::sim::ClosedLoop;

/// What the tuning rules take (docs/model.md §6).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AdaptationSpec {
    /// Regressor filter time constant in samples.
    pub tau_samples: f64,
    /// Equation error as a fraction of the friction torque at the operating speed.
    pub sigma_fraction: f64,
    /// Time constant with which a change of `C` is followed at steady speed \[s\].
    pub tracking_time: f64,
    /// Fraction of `b` it may drift by in `drift_b_time`.
    pub drift_b_fraction: f64,
    /// See `drift_b_fraction` \[s\].
    pub drift_b_time: f64,
    /// Prior standard deviation as a multiple of the nominal friction.
    pub prior_factor: f64,
    /// Sliding threshold as a fraction of the unwind speed at the operating point.
    pub omega_min_fraction: f64,
}

impl Default for AdaptationSpec {
    fn default() -> Self {
        AdaptationSpec {
            tau_samples: 20.0,
            sigma_fraction: 0.01,
            tracking_time: 0.2,
            drift_b_fraction: 0.1,
            drift_b_time: 100.0,
            prior_factor: 2.0,
            omega_min_fraction: 0.01,
        }
    }
}

/// The designed tuning and the simulated start-up that justifies it.
#[derive(Debug, Clone, Serialize)]
pub struct AdaptationDesign {
    /// The tuning: the controller's `adapt_*` parameters.
    pub tuning: FrictionTuning,
    /// Smallest relative change of `φ₁` within `50 τ` on the ramp, and largest at steady speed.
    pub excitation_ramp_min: f64,
    /// See `excitation_ramp_min`.
    pub excitation_steady_max: f64,
    /// RMS residual of the regression with the true `b`, `C` over the sliding samples \[N m\].
    pub residual_rms: f64,
    /// Correlation of the filtered regressors over the ramp and over the steady speed (the
    /// regression's conditioning: |ρ| → 1 means b and C cannot be told apart).
    pub correlation_ramp: f64,
    /// See `correlation_ramp`.
    pub correlation_steady: f64,
    /// When the estimates came into use in the simulated start-up \[s\].
    pub in_use_at: Option<f64>,
    /// Estimates at the end of the ramp, and their errors relative to the plant's.
    pub b_at_ramp_end: f64,
    /// See `b_at_ramp_end`.
    pub C_at_ramp_end: f64,
    /// Relative error of `b_at_ramp_end`.
    pub b_error: f64,
    /// Relative error of `C_at_ramp_end`.
    pub C_error: f64,
    /// (t, b̂, Ĉ) every 50 ms of the simulated start-up (for the report's plot).
    pub history: Vec<(f64, f64, f64)>,
}

/// `x` rounded to `digits` significant digits.
pub fn round_sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = x.abs().log10().floor() as i32 - digits + 1;
    let s = 10f64.powi(e.abs());
    if e >= 0 {
        (x / s).round() * s
    } else {
        (x * s).round() / s
    }
}

/// Designs the tuning for the line of `cfg` with the controller `base` (the designed Case 4
/// controller; its sample period, geometry and profile are used).
pub fn design_adaptation(cfg: &DesignConfig, base: &ControllerParams) -> Result<AdaptationDesign, DesignError> {
    let spec = &cfg.adaptation;
    let p = &cfg.plant;
    let T_s = base.sample_period;
    let omega_op = cfg.operating.V_r / cfg.op_R_u();
    let tau = round_sig(spec.tau_samples * T_s, 2);
    let sigma = round_sig(spec.sigma_fraction * (p.b_u * omega_op + p.C_u), 1);
    let phi2 = cfg.op_R_u() + cfg.op_R_r();
    let drift_C = round_sig(sigma * T_s.sqrt() / (phi2 * spec.tracking_time), 2);
    let drift_b = round_sig(spec.drift_b_fraction * p.b_u / spec.drift_b_time.sqrt(), 1);
    let omega_min = round_sig(spec.omega_min_fraction * omega_op, 1);
    let mut tuned = ControllerParams {
        friction_adaptation: true,
        b_hat: 0.0,
        C_hat: 0.0,
        adapt_tau: tau,
        adapt_sigma: sigma,
        adapt_drift_b: drift_b,
        adapt_drift_C: drift_C,
        adapt_sd_b0: spec.prior_factor * p.b_u,
        adapt_sd_C0: spec.prior_factor * p.C_u,
        adapt_omega_min: omega_min,
        ..base.clone()
    };
    // the regressor statistics do not depend on the threshold: measure them in a first run
    let first = simulate(cfg, &tuned)?;
    let excitation = round_sig((first.x_ramp_min * first.x_steady_max).sqrt(), 1);
    tuned.adapt_excitation = excitation;
    let run = simulate(cfg, &tuned)?;
    let (b_end, C_end) = run.at_ramp_end;
    Ok(AdaptationDesign {
        tuning: tuned.friction_tuning(),
        excitation_ramp_min: first.x_ramp_min,
        excitation_steady_max: first.x_steady_max,
        residual_rms: run.residual_rms,
        correlation_ramp: run.rho_ramp,
        correlation_steady: run.rho_steady,
        in_use_at: run.in_use_at,
        b_at_ramp_end: b_end,
        C_at_ramp_end: C_end,
        b_error: b_end / p.b_u - 1.0,
        C_error: C_end / p.C_u - 1.0,
        history: run.history,
    })
}

struct Run {
    x_ramp_min: f64,
    x_steady_max: f64,
    residual_rms: f64,
    rho_ramp: f64,
    rho_steady: f64,
    in_use_at: Option<f64>,
    at_ramp_end: (f64, f64),
    history: Vec<(f64, f64, f64)>,
}

/// Correlation coefficient of two sequences (uncentred: the regression has no constant term).
fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let (ab, aa, bb) = a.iter().zip(b).fold((0.0, 0.0, 0.0), |s, (x, y)| (s.0 + x * y, s.1 + x * x, s.2 + y * y));
    ab / (aa * bb).sqrt()
}

/// The Case 5 start-up of docs/model.md §5-§6 on the design's plant, with `c` as controller.
fn simulate(cfg: &DesignConfig, c: &ControllerParams) -> Result<Run, DesignError> {
    let p: &PlantParams = &cfg.plant;
    let mut run = ClosedLoop::startup(p.clone(), c.clone(), cfg.tension_ref)
        .map_err(DesignError::simulation("Case 5 start-up"))?;
    let profile = c.speed_profile();
    let (ramp_start, ramp_end) = (profile.t_hold, profile.ramp_end());
    let n = (cfg.startup.t_end / c.sample_period).round() as u64;
    let warm = (5.0 * c.adapt_tau / c.sample_period).ceil() as u64;
    let (mut x_ramp, mut x_steady) = (f64::INFINITY, 0.0f64);
    let (mut ss, mut count) = (0.0, 0u64);
    let (mut ramp_phi, mut steady_phi) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
    let (mut in_use_at, mut at_ramp_end) = (None, (0.0, 0.0));
    let mut history = Vec::new();
    for k in 0..n {
        let t = k as f64 * c.sample_period;
        let u = run.step().map_err(DesignError::simulation("Case 5 start-up"))?;
        let f = run
            .controller
            .friction_estimate()
            .ok_or_else(|| DesignError::infeasible("Case 5 start-up", "the controller has no friction estimator"))?;
        if f.in_use && in_use_at.is_none() {
            in_use_at = Some(t);
        }
        if f.sliding > warm {
            let r = f.y_f - (p.b_u * f.phi_f[0] + p.C_u * f.phi_f[1]);
            ss += r * r;
            count += 1;
            let x = (f.phi_f[0] - f.phi1_slow).abs() / f.phi_f[0].abs();
            if t > ramp_start + 1.0 && t < ramp_end - 0.1 {
                x_ramp = x_ramp.min(x);
                ramp_phi.0.push(f.phi_f[0]);
                ramp_phi.1.push(f.phi_f[1]);
            }
            if t > ramp_end + 1.0 {
                x_steady = x_steady.max(x);
                steady_phi.0.push(f.phi_f[0]);
                steady_phi.1.push(f.phi_f[1]);
            }
        }
        if (t - ramp_end).abs() < 0.5 * c.sample_period {
            at_ramp_end = (u.b_est, u.C_est);
        }
        if k % 50 == 0 {
            history.push((t, u.b_est, u.C_est));
        }
    }
    if count == 0 || ramp_phi.0.is_empty() || steady_phi.0.is_empty() {
        return Err(DesignError::infeasible(
            "friction adaptation",
            "the start-up has no sliding ramp and steady phase to identify the friction from",
        ));
    }
    Ok(Run {
        x_ramp_min: x_ramp,
        x_steady_max: x_steady,
        residual_rms: (ss / count as f64).sqrt(),
        rho_ramp: correlation(&ramp_phi.0, &ramp_phi.1),
        rho_steady: correlation(&steady_phi.0, &steady_phi.1),
        in_use_at,
        at_ramp_end,
        history,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_to_significant_digits() {
        assert_eq!(round_sig(8.33e-4, 1), 8e-4);
        assert_eq!(round_sig(2.6628e-3, 2), 2.7e-3);
        assert_eq!(round_sig(0.0204, 2), 0.02);
        assert_eq!(round_sig(104.9, 1), 100.0);
        assert_eq!(round_sig(0.0701, 1), 0.07);
    }
}
