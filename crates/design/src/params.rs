//! The design tool's input: plant parameters, operating point and design specifications.
//!
//! Every field has a default (docs/model.md §4); a parameter file (TOML or JSON) only lists
//! what differs. Unknown keys are rejected with their full path, so a typo cannot pass
//! silently as "default".

use super::adaptation::AdaptationSpec;
use crate::error::DesignError;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;
use webtension::control::SpeedProfile;
use webtension::plant::PlantParams;

/// Operating point of the linearisation (23). Radii default to the start of the run
/// (`R_u0`, `R_r0`), tension to the set point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OperatingPoint {
    /// Rewind surface speed V̄_r \[m/s\] (paper: 3.5).
    pub V_r: f64,
    /// Unwind radius \[m\]; `null` = `plant.R_u0`.
    pub R_u: Option<f64>,
    /// Rewind radius \[m\]; `null` = `plant.R_r0`.
    pub R_r: Option<f64>,
    /// Operating tension t̄ \[N\]; `null` = `tension_ref`.
    pub tension: Option<f64>,
}

impl Default for OperatingPoint {
    fn default() -> Self {
        OperatingPoint { V_r: 3.5, R_u: None, R_r: None, tension: None }
    }
}

/// PI design specification for one loop (docs/model.md §3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoopSpec {
    /// Required phase margin φ_m \[deg\].
    pub phase_margin_deg: f64,
    /// Phase the PI controller contributes at ω₁ \[deg, positive = lag\] (paper: 5°).
    pub pi_lag_deg: f64,
    /// Frequency ω₁ \[rad/s\] used when no frequency has the required plant phase;
    /// `null` makes that case an error.
    pub fallback_omega: Option<f64>,
}

/// Observer gain procedure (docs/model.md §2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObserverSpec {
    /// Filter ratio a = τ_o / T_f (paper range 3-10).
    pub a: f64,
    /// Speed-up N = τ_ol / τ_o (paper 5-10).
    pub N: f64,
    /// Observer damping ζ (1 = critically damped).
    pub zeta: f64,
    /// Open-loop time constant τ_ol \[s\]; `null` = J_u(R_u0) / b_u (the mechanical time constant).
    pub tau_ol: Option<f64>,
}

impl Default for ObserverSpec {
    fn default() -> Self {
        ObserverSpec { a: 10.0, N: 10.0, zeta: 1.0, tau_ol: None }
    }
}

/// Start-up of the roll-life and eccentricity views: the controller's speed profile
/// ([`SpeedProfile`], the same one the FMU runs) until `t_end`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Startup {
    /// `t_hold`, `accel`, `v_final` (docs/model.md §4).
    #[serde(flatten)]
    pub profile: SpeedProfile,
    /// End of the start-up \[s\].
    pub t_end: f64,
}

impl Default for Startup {
    fn default() -> Self {
        Startup { profile: SpeedProfile::default(), t_end: 10.0 }
    }
}

/// Friction identification (31), Fig. 10.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrictionIdSpec {
    /// Drive voltages magnitudes \[V\]; applied so that the unwind roll turns forward.
    pub voltages: Vec<f64>,
    /// Simulated time per voltage \[s\] (several J/b so the speed settles).
    pub settle_time: f64,
    /// Communication step \[s\].
    pub step: f64,
}

impl Default for FrictionIdSpec {
    fn default() -> Self {
        FrictionIdSpec { voltages: vec![0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0], settle_time: 15.0, step: 1e-3 }
    }
}

/// Frequency grid of the reports and plots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Grid {
    pub w_min: f64,
    pub w_max: f64,
    pub points: usize,
}

impl Default for Grid {
    fn default() -> Self {
        Grid { w_min: 0.1, w_max: 1e4, points: 1001 }
    }
}

/// Everything the design tool reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignConfig {
    pub plant: PlantParams,
    /// Tension set point \[N\] (paper: 0.5 kgf).
    pub tension_ref: f64,
    pub operating: OperatingPoint,
    pub tension_loop: LoopSpec,
    pub speed_loop: LoopSpec,
    pub observer: ObserverSpec,
    pub startup: Startup,
    /// Number of radii in the roll-life sweep (R_u0 down to R_core).
    pub life_points: usize,
    pub friction_id: FrictionIdSpec,
    pub grid: Grid,
    /// Tuning rules of the online friction identification (Case 5).
    pub adaptation: AdaptationSpec,
}

impl Default for DesignConfig {
    fn default() -> Self {
        DesignConfig {
            plant: PlantParams::default(),
            tension_ref: 0.5 * webtension::G0,
            operating: OperatingPoint::default(),
            tension_loop: LoopSpec { phase_margin_deg: 50.0, pi_lag_deg: 5.0, fallback_omega: None },
            // The speed loop's plant phase only approaches −90°: the paper's 80 rad/s is the choice.
            speed_loop: LoopSpec { phase_margin_deg: 85.0, pi_lag_deg: 5.0, fallback_omega: Some(80.0) },
            observer: ObserverSpec::default(),
            startup: Startup::default(),
            life_points: 12,
            friction_id: FrictionIdSpec::default(),
            grid: Grid::default(),
            adaptation: AdaptationSpec::default(),
        }
    }
}

fn merge(base: &mut Value, over: &Value, path: &str) -> Result<(), DesignError> {
    match (base, over) {
        (Value::Object(b), Value::Object(o)) => {
            for (k, v) in o {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match b.get_mut(k) {
                    Some(slot) => {
                        if slot.is_object() && v.is_object() {
                            merge(slot, v, &p)?;
                        } else {
                            *slot = v.clone();
                        }
                    }
                    None => return Err(DesignError::UnknownParameter(p)),
                }
            }
            Ok(())
        }
        (b, o) => {
            *b = o.clone();
            Ok(())
        }
    }
}

impl DesignConfig {
    /// Parse a parameter file's text over the defaults. `json` selects JSON, else TOML.
    pub fn from_str_over_defaults(text: &str, json: bool) -> Result<DesignConfig, DesignError> {
        let over: Value = if json {
            serde_json::from_str(text)
                .map_err(|e| DesignError::ParameterFile { format: Some("JSON"), reason: e.to_string() })?
        } else {
            let t: toml::Value = toml::from_str(text)
                .map_err(|e| DesignError::ParameterFile { format: Some("TOML"), reason: e.to_string() })?;
            serde_json::to_value(t).map_err(|e| DesignError::ParameterFile { format: None, reason: e.to_string() })?
        };
        let mut base = serde_json::to_value(DesignConfig::default())
            .map_err(|e| DesignError::Serialize { what: "defaults", reason: e.to_string() })?;
        merge(&mut base, &over, "")?;
        let cfg: DesignConfig = serde_json::from_value(base)
            .map_err(|e| DesignError::ParameterFile { format: None, reason: e.to_string() })?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Read a `.toml` or `.json` parameter file.
    pub fn from_file(path: &Path) -> Result<DesignConfig, DesignError> {
        let text = std::fs::read_to_string(path).map_err(DesignError::io("read", path))?;
        let json = path.extension().map(|e| e.eq_ignore_ascii_case("json")).unwrap_or(false);
        DesignConfig::from_str_over_defaults(&text, json)
    }

    pub fn validate(&self) -> Result<(), DesignError> {
        self.plant.validate().map_err(|rule| DesignError::parameter("plant", rule))?;
        let pos = |name: &str, v: f64| -> Result<(), DesignError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(DesignError::parameter(name, format!("must be finite and > 0 (got {v})")))
            }
        };
        pos("tension_ref", self.tension_ref)?;
        pos("operating.V_r", self.operating.V_r)?;
        if let Some(r) = self.operating.R_u {
            if !(r > self.plant.R_core && r <= self.plant.R_u0) {
                return Err(DesignError::parameter(
                    "operating.R_u",
                    format!("must be in (R_core, R_u0] = ({}, {}] m (got {r})", self.plant.R_core, self.plant.R_u0),
                ));
            }
        }
        if let Some(r) = self.operating.R_r {
            pos("operating.R_r", r)?;
        }
        if let Some(t) = self.operating.tension {
            pos("operating.tension", t)?;
        }
        for (n, l) in [("tension_loop", &self.tension_loop), ("speed_loop", &self.speed_loop)] {
            if !(l.phase_margin_deg > 0.0 && l.phase_margin_deg < 180.0) {
                return Err(DesignError::parameter(
                    format!("{n}.phase_margin_deg"),
                    format!("must be in (0, 180) (got {})", l.phase_margin_deg),
                ));
            }
            if !(l.pi_lag_deg > 0.0 && l.pi_lag_deg < 90.0) {
                return Err(DesignError::parameter(
                    format!("{n}.pi_lag_deg"),
                    format!("must be in (0, 90) (got {})", l.pi_lag_deg),
                ));
            }
            if let Some(w) = l.fallback_omega {
                pos(&format!("{n}.fallback_omega"), w)?;
            }
        }
        pos("observer.a", self.observer.a)?;
        pos("observer.N", self.observer.N)?;
        pos("observer.zeta", self.observer.zeta)?;
        if let Some(t) = self.observer.tau_ol {
            pos("observer.tau_ol", t)?;
        }
        pos("startup.accel", self.startup.profile.accel)?;
        pos("startup.v_final", self.startup.profile.v_final)?;
        pos("startup.t_end", self.startup.t_end)?;
        if self.life_points < 2 {
            return Err(DesignError::parameter("life_points", "must be ≥ 2"));
        }
        if self.friction_id.voltages.len() < 2 {
            return Err(DesignError::parameter("friction_id.voltages", "needs at least two voltages"));
        }
        pos("friction_id.settle_time", self.friction_id.settle_time)?;
        pos("friction_id.step", self.friction_id.step)?;
        pos("grid.w_min", self.grid.w_min)?;
        if self.grid.w_max.is_nan() || self.grid.w_max <= self.grid.w_min || self.grid.points < 2 {
            return Err(DesignError::parameter("grid", "needs w_max > w_min and points ≥ 2"));
        }
        Ok(())
    }

    pub fn op_R_u(&self) -> f64 {
        self.operating.R_u.unwrap_or(self.plant.R_u0)
    }
    pub fn op_R_r(&self) -> f64 {
        self.operating.R_r.unwrap_or(self.plant.R_r0)
    }
    pub fn op_tension(&self) -> f64 {
        self.operating.tension.unwrap_or(self.tension_ref)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_file_overrides_defaults_and_rejects_typos() {
        let c = DesignConfig::from_str_over_defaults("[plant]\nb_u = 1e-3\n[observer]\nN = 5\n", false).unwrap();
        assert_eq!(c.plant.b_u, 1e-3);
        assert_eq!(c.plant.K, PlantParams::default().K);
        assert_eq!(c.observer.N, 5.0);
        let e = DesignConfig::from_str_over_defaults("[plant]\nbu = 1e-3\n", false).unwrap_err();
        assert_eq!(e, DesignError::UnknownParameter("plant.bu".into()));
        let e = DesignConfig::from_str_over_defaults("[tension_loop]\nphase_margin_deg = 190.0\n", false).unwrap_err();
        assert!(matches!(&e, DesignError::Parameter { name, .. } if name == "tension_loop.phase_margin_deg"), "{e:?}");
        let e = DesignConfig::from_str_over_defaults("[plant\n", false).unwrap_err();
        assert!(matches!(e, DesignError::ParameterFile { format: Some("TOML"), .. }), "{e:?}");
        let j = DesignConfig::from_str_over_defaults(r#"{"operating": {"V_r": 2.0}}"#, true).unwrap();
        assert_eq!(j.operating.V_r, 2.0);
    }
}
