//! Song's tension formula (9), (10) with a second-order filtered derivative of the unwind speed
//! (docs/model.md §2).

use nalgebra::{DMatrix, Matrix2};
use serde::{Deserialize, Serialize};

use crate::numerics::spectral_radius;

/// `t̂ = (K_u u_u + Ĵ_u α̂_u) / R̂_u`, `α̂_u(s) = ω_f² s / (s² + 2 ζ_f ω_f s + ω_f²) · ω_u(s)`.
///
/// Realisation: `dy/dt = α̂`, `dα̂/dt = ω_f² (ω_u − y) − 2 ζ_f ω_f α̂` (`y` is the low-passed
/// speed, `α̂ = s y` its derivative; `α̂` has no direct feedthrough of `ω_u`).
///
/// **Discretisation**: forward Euler at the sample instants with `ω_u[k]` held,
/// `(y, α̂)[k+1] = (y, α̂)[k] + T_s f(·)`. For a speed ramp `ω_u = ω_0 + α t` the continuous steady
/// state (`α̂ = α`, `y = ω_u − 2 ζ_f α / ω_f`) is affine in t, hence also a steady state of the
/// discrete recursion. Discrete poles `1 + T_s λ`; for `ζ_f = 1` a double pole at `1 − ω_f T_s`
/// (stable for `T_s < 2/ω_f`).
///
/// **Voltage used in the formula**: the controller passes the voltage it commanded at the
/// *previous* sample, `u_u[k−1]` (the one held by the drive up to `t_k`), so t̂\[k\] does not
/// depend on `u_u[k]` and the tension loop has no algebraic loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SongEstimator {
    /// Filter natural frequency ω_f \[rad/s\].
    pub omega_f: f64,
    /// Filter damping ζ_f.
    pub zeta_f: f64,
    /// Torque constant of the unwind drive \[N m/V\].
    pub K_u: f64,
    /// State: low-passed speed \[rad/s\].
    pub y: f64,
    /// State: filtered acceleration α̂ \[rad/s²\].
    pub alpha: f64,
}

impl SongEstimator {
    /// Estimator with zero state.
    pub fn new(omega_f: f64, zeta_f: f64, K_u: f64) -> Self {
        SongEstimator { omega_f, zeta_f, K_u, y: 0.0, alpha: 0.0 }
    }

    /// Steady state at the constant speed `omega`.
    pub fn set_steady_state(&mut self, omega: f64) {
        self.set_ramp_steady_state(omega, 0.0);
    }

    /// Steady state on the ramp through `omega` with slope `alpha`.
    pub fn set_ramp_steady_state(&mut self, omega: f64, alpha: f64) {
        self.alpha = alpha;
        self.y = omega - 2.0 * self.zeta_f * alpha / self.omega_f;
    }

    /// Filtered acceleration α̂ \[rad/s²\].
    pub fn acceleration_estimate(&self) -> f64 {
        self.alpha
    }

    /// Tension estimate (9) \[N\] from the voltage `u_u` (the previously commanded one, see above).
    pub fn tension_estimate(&self, u_u: f64, J_hat: f64, R_hat: f64) -> f64 {
        (self.K_u * u_u + J_hat * self.alpha) / R_hat
    }

    /// Time derivatives `(dy/dt, dα̂/dt)`.
    pub fn derivatives(&self, omega: f64) -> [f64; 2] {
        let w = self.omega_f;
        [self.alpha, w * w * (omega - self.y) - 2.0 * self.zeta_f * w * self.alpha]
    }

    /// One forward-Euler step of length `T_s` with `omega` held.
    pub fn step(&mut self, T_s: f64, omega: f64) {
        let d = self.derivatives(omega);
        self.y += T_s * d[0];
        self.alpha += T_s * d[1];
    }

    /// Transition matrix of the discretised filter, `I + T_s A`.
    pub fn discrete_matrix(&self, T_s: f64) -> Matrix2<f64> {
        let w = self.omega_f;
        Matrix2::new(1.0, T_s, -w * w * T_s, 1.0 - 2.0 * self.zeta_f * w * T_s)
    }

    /// Spectral radius of [`Self::discrete_matrix`].
    pub fn discrete_spectral_radius(&self, T_s: f64) -> Result<f64, String> {
        let m = self.discrete_matrix(T_s);
        spectral_radius(&DMatrix::from_iterator(2, 2, m.iter().copied()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_dc_gain_and_ramp_steady_state() {
        // a constant speed gives α̂ → 0, a ramp gives α̂ → α (exactly, after settling)
        let mut s = SongEstimator::new(66.7, 1.0, 0.0980665);
        s.set_steady_state(50.0);
        for _ in 0..100 {
            s.step(1e-3, 50.0);
        }
        assert_eq!(s.acceleration_estimate(), 0.0);
        let (T_s, alpha) = (1e-3, 20.0);
        for k in 0..3000u64 {
            s.step(T_s, 50.0 + alpha * k as f64 * T_s);
        }
        assert!((s.acceleration_estimate() - alpha).abs() < 1e-9 * alpha);
    }

    #[test]
    fn discrete_poles() {
        let s = SongEstimator::new(66.7, 1.0, 0.0980665);
        let r = s.discrete_spectral_radius(1e-3).unwrap();
        // double pole 1 − ω_f T_s, numerically split by ~sqrt(eps)
        assert!((r - (1.0 - 0.0667)).abs() < 1e-6, "{r}");
        assert!(s.discrete_spectral_radius(0.031).unwrap() > 1.0);
        assert!(s.discrete_spectral_radius(0.029).unwrap() < 1.0);
    }

    #[test]
    fn step_response_of_the_derivative_filter() {
        // α̂ for a unit speed step: ω_f² t e^{−ω_f t} (ζ = 1); discrete within O(T_s)
        let w: f64 = 66.7;
        let mut errs = Vec::new();
        for &T_s in &[1e-3f64, 5e-4, 2.5e-4] {
            let mut s = SongEstimator::new(w, 1.0, 0.0);
            let n = (0.2 / T_s).round() as u64;
            let mut max_err: f64 = 0.0;
            for k in 0..=n {
                let t = k as f64 * T_s;
                let exact = w * w * t * (-w * t).exp();
                max_err = max_err.max((s.acceleration_estimate() - exact).abs());
                s.step(T_s, 1.0);
            }
            errs.push(max_err);
        }
        let peak = w / std::f64::consts::E;
        assert!(errs[0] < 0.1 * peak, "{errs:?}");
        for i in 0..2 {
            let ratio = errs[i] / errs[i + 1];
            assert!(ratio > 1.7 && ratio < 2.3, "O(T_s) convergence: {errs:?}");
        }
    }
}
