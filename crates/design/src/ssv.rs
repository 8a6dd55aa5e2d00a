//! The designed controller parameters as an SSP parameter file (`.ssv`, SSP 1.0
//! SystemStructureParameterValues), to be applied as start values of TensionController.fmu
//! by the harness or an SSP's ParameterBinding.
//!
//! The parameter names and types are the rows of [`ControllerParams`]'s table, which are the
//! controller FMU's parameters (docs/interface.md). The set is the proposed controller
//! (Case 4): `feedback = 1`, `inertia_compensation = true`, `b_hat = b_u`, `C_hat = C_u`,
//! the designed gains, and the controller's knowledge of the line (radii, web, drives,
//! start-up profile) taken from the design's plant parameters.

use super::analysis::Design;
use super::gains::ObserverDesign;
use super::loops::PiGains;
use super::params::DesignConfig;
use crate::error::DesignError;
use webtension::control::ControllerParams;
use webtension::params::{ParamSet, Scalar};

/// The controller parameters the design produces (Case 4 observer settings, and the tuning of
/// the online friction identification for Case 5).
pub fn controller_params(d: &Design) -> ControllerParams {
    let a = &d.adaptation.tuning;
    ControllerParams {
        adapt_tau: a.tau,
        adapt_sigma: a.sigma,
        adapt_drift_b: a.drift_b,
        adapt_drift_C: a.drift_C,
        adapt_sd_b0: a.sd_b0,
        adapt_sd_C0: a.sd_C0,
        adapt_omega_min: a.omega_min,
        adapt_excitation: a.excitation,
        ..controller_params_of(&d.config, &d.gains, &d.observer)
    }
}

/// The Case 4 controller of a line with the designed gains and observer.
pub fn controller_params_of(cfg: &DesignConfig, gains: &PiGains, observer: &ObserverDesign) -> ControllerParams {
    let p = &cfg.plant;
    let s = &cfg.startup;
    let base = ControllerParams::default();
    ControllerParams {
        inertia_compensation: true,
        b_hat: p.b_u,
        C_hat: p.C_u,
        K_pt: gains.K_pt,
        K_it: gains.K_it,
        K_ps: gains.K_ps,
        K_is: gains.K_is,
        K_po: observer.K_po,
        K_io: observer.K_io,
        T_f: observer.T_f,
        // Song's filter with the PI observer's bandwidth (docs/model.md §4: ω_f = 1/T_f = 66.7 rad/s)
        omega_f: 1.0 / observer.T_f,
        R_u0: p.R_u0,
        R_r0: p.R_r0,
        h: p.h,
        R_core: p.R_core,
        J_fix_u: p.J_fix_u,
        J_fix_r: p.J_fix_r,
        rho: p.rho,
        w: p.w,
        K_u: p.K_u,
        K_r: p.K_r,
        t_hold: s.profile.t_hold,
        accel: s.profile.accel,
        v_final: s.profile.v_final,
        ..base
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The `.ssv` document for a set of controller parameters.
pub fn ssv_document(name: &str, c: &ControllerParams) -> Result<String, DesignError> {
    c.validate().map_err(DesignError::InvalidController)?;
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    s.push_str(&format!(
        "<ssv:ParameterSet xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" \
         xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" version=\"1.0\" name=\"{}\">\n",
        esc(name)
    ));
    s.push_str("  <ssv:Parameters>\n");
    for (def, value) in ControllerParams::table().iter().zip(c.to_scalars()) {
        let body = match value {
            Scalar::Boolean(b) => format!("<ssv:Boolean value=\"{b}\"/>"),
            Scalar::Integer(i) => format!("<ssv:Integer value=\"{i}\"/>"),
            Scalar::Real(x) => format!("<ssv:Real value=\"{x:e}\"/>"),
        };
        s.push_str(&format!("    <ssv:Parameter name=\"{}\">{body}</ssv:Parameter>\n", esc(def.name)));
    }
    s.push_str("  </ssv:Parameters>\n</ssv:ParameterSet>\n");
    Ok(s)
}

/// Parse the parameters of an `.ssv` written by [`ssv_document`] (name → value as f64; Booleans
/// as 0/1). A small reader for tests and tools, not a general XML parser.
pub fn read_ssv_values(text: &str) -> Result<Vec<(String, f64)>, DesignError> {
    let mut out = Vec::new();
    for line in text.lines() {
        let l = line.trim();
        if !l.starts_with("<ssv:Parameter name=") {
            continue;
        }
        let name = l
            .split('"')
            .nth(1)
            .ok_or_else(|| DesignError::SsvLine { line: l.into(), reason: "bad parameter line".into() })?
            .to_string();
        let value = l
            .split("value=\"")
            .nth(1)
            .and_then(|r| r.split('"').next())
            .ok_or_else(|| DesignError::SsvLine { line: l.into(), reason: "no value".into() })?;
        let x = match value {
            "true" => 1.0,
            "false" => 0.0,
            v => {
                v.parse::<f64>().map_err(|e| DesignError::SsvLine { line: l.into(), reason: format!("{name}: {e}") })?
            }
        };
        out.push((name, x));
    }
    Ok(out)
}
