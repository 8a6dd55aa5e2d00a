//! Online roll radii (29), (30) from the encoder angles, and the unwind inertia `Ĵ_u = J(R̂_u)`
//! (docs/model.md §1, §3).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The controller's own estimates of the roll geometry: Archimedean spiral of web thickness `h`,
/// `R̂_u = R̂_u0 − h θ_u / 2π`, `R̂_r = R̂_r0 + h θ_r / 2π`, and the inertia of the unwind roll as
/// a hollow cylinder of web on a fixed part, `Ĵ_u = J_fix_u + (π ρ w / 2)(R̂_u⁴ − R_core⁴)`.
///
/// The estimates never leave the physical range, so the controller never divides by zero: `R̂_u`
/// is clamped from below at `R_core` (an unwind roll cannot unwind past its core; the plant reports
/// that as an error, the controller just stops shrinking its estimate) and `R̂_r` at
/// `min(R_r0, R_core)` (a rewind roll turning backwards cannot lose more web than it gained).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RadiusEstimator {
    /// Initial unwind radius \[m\].
    pub R_u0: f64,
    /// Initial rewind radius \[m\].
    pub R_r0: f64,
    /// Web thickness \[m\].
    pub h: f64,
    /// Core radius \[m\].
    pub R_core: f64,
    /// Fixed (motor + hub) inertia of the unwind drive \[kg m²\].
    pub J_fix_u: f64,
    /// Fixed (motor + hub) inertia of the rewind drive \[kg m²\] (used by the friction
    /// adaptation only).
    pub J_fix_r: f64,
    /// Web density \[kg/m³\].
    pub rho: f64,
    /// Web width \[m\].
    pub w: f64,
}

impl RadiusEstimator {
    /// Unwind radius estimate from the unwind angle \[m\] (29).
    pub fn unwind_radius(&self, theta_u: f64) -> f64 {
        (self.R_u0 - self.h * theta_u / (2.0 * PI)).max(self.R_core)
    }

    /// Rewind radius estimate from the rewind angle \[m\] (30).
    pub fn rewind_radius(&self, theta_r: f64) -> f64 {
        (self.R_r0 + self.h * theta_r / (2.0 * PI)).max(self.R_r0.min(self.R_core))
    }

    /// Inertia of the unwind roll of radius `R` \[kg m²\].
    pub fn inertia(&self, R: f64) -> f64 {
        self.J_fix_u + 0.5 * PI * self.rho * self.w * (R.powi(4) - self.R_core.powi(4))
    }

    /// Inertia of the rewind roll of radius `R` \[kg m²\].
    pub fn rewind_inertia(&self, R: f64) -> f64 {
        self.J_fix_r + 0.5 * PI * self.rho * self.w * (R.powi(4) - self.R_core.powi(4))
    }

    /// `Ĵ_u` at the unwind angle `theta_u` \[kg m²\].
    pub fn unwind_inertia(&self, theta_u: f64) -> f64 {
        self.inertia(self.unwind_radius(theta_u))
    }

    /// Smallest inertia the estimator can report (empty roll, `R̂_u = R_core`).
    pub fn min_inertia(&self) -> f64 {
        self.inertia(self.R_core)
    }

    /// Largest inertia the estimator reports in normal use (full roll, `R̂_u = R_u0`).
    pub fn max_inertia(&self) -> f64 {
        self.inertia(self.R_u0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControllerParams;

    fn est() -> RadiusEstimator {
        ControllerParams::default().radius_estimator()
    }

    #[test]
    fn radii_follow_the_spiral() {
        let r = est();
        assert_eq!(r.unwind_radius(0.0), 0.035);
        assert_eq!(r.rewind_radius(0.0), 0.0125);
        // one revolution removes / adds exactly one web thickness
        assert!((r.unwind_radius(2.0 * PI) - (0.035 - 40e-6)).abs() < 1e-15);
        assert!((r.rewind_radius(2.0 * PI) - (0.0125 + 40e-6)).abs() < 1e-15);
        // docs/model.md §4: R_u(10 s) ≈ 0.0313 m; ∫ω_u ≈ 3.5 m/s ... ≈ 580 rad at 10 s
        let theta = 2.0 * PI * (0.035 - 0.0313) / 40e-6;
        assert!((r.unwind_radius(theta) - 0.0313).abs() < 1e-12);
    }

    #[test]
    fn radii_are_clamped() {
        let r = est();
        assert_eq!(r.unwind_radius(1e9), 0.0125);
        assert_eq!(r.rewind_radius(-1e9), 0.0125);
        assert!(r.unwind_radius(f64::MAX) > 0.0);
    }

    #[test]
    fn inertia_matches_model_table() {
        let r = est();
        // docs/model.md §4: J_u(R_u0) = 7.3550e-4 kg m², J_fix = 6.783e-4 kg m²
        assert!((r.inertia(0.035) - 7.3550e-4).abs() < 5e-9);
        assert!((r.min_inertia() - 6.783e-4).abs() / 6.783e-4 < 1e-4);
        assert_eq!(r.max_inertia(), r.inertia(0.035));
        // quartic growth: hollow cylinder of web, m = ρ w π (R² − R_c²), J = m (R² + R_c²)/2
        let R: f64 = 0.03;
        let m = 1390.0 * r.w * PI * (R * R - 0.0125f64.powi(2));
        let J = r.J_fix_u + 0.5 * m * (R * R + 0.0125f64.powi(2));
        assert!((r.inertia(R) - J).abs() < 1e-15);
    }
}
