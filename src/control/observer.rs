//! The unified PI-type tension observer (docs/model.md §2, Fig. 4; Figs. 2 and 3 and Cases 1-3 are
//! parameter choices), its gain procedure and its discretisation.

use crate::numerics::spectral_radius;
use nalgebra::{DMatrix, Matrix3};
use serde::{Deserialize, Serialize};

/// Observer gains from the procedure of docs/model.md §2: `K_po = 2 Ĵ/τ_o`, `K_io = Ĵ/(ζ τ_o)²`,
/// `T_f = τ_o / a`. Returns `(K_po, K_io, T_f)`.
///
/// With `ζ = 1` the characteristic polynomial `Ĵ s² + K_po s + K_io` is `Ĵ (s + 1/τ_o)²`: a double
/// pole at `−1/τ_o`.
pub fn observer_gains(J_hat: f64, tau_o: f64, zeta: f64, a: f64) -> (f64, f64, f64) {
    (2.0 * J_hat / tau_o, J_hat / (zeta * tau_o).powi(2), tau_o / a)
}

/// `σ(ω)`: +1 for `ω ≥ 0`, −1 otherwise (the direction of the Coulomb torque the observer assumes;
/// at rest the roll is taken to be on the verge of forward slip).
pub fn coulomb_sign(omega: f64) -> f64 {
    if omega >= 0.0 {
        1.0
    } else {
        -1.0
    }
}

/// Unified PI observer (docs/model.md §2), inputs `ω_u` and the drive voltage `u_u`:
///
/// ```text
/// e    = ω_u − ω̂_u
/// T̂    = K_po e + z,                 dz/dt = K_io e
/// α_f  = (ω_u − x_f) / T_f,          dx_f/dt = α_f
/// Ĵ_u dω̂_u/dt = T̂ + Ĵ_u α_f − K_u u_u − b̂ ω_u − Ĉ σ(ω_u)
/// t̂    = (T̂ + γ Ĵ_u α_f) / R̂_u
/// ```
///
/// `γ = 0, b̂ = Ĉ = 0` is Fig. 2 (torque observer, Case 1), `γ = 1, b̂ = Ĉ = 0` Fig. 3, `γ = 0` with
/// `Ĉ` (and `b̂`) Cases 2 and 3, `γ = 1, b̂, Ĉ` Fig. 4 / Case 4.
///
/// **Discretisation**: forward Euler at the sample instants with the inputs sampled at `t_k` and
/// held: `x[k+1] = x[k] + T_s f(x[k], ω_u[k], u_u[k], Ĵ_u[k])`, `x = (ω̂_u, z, x_f)`. The estimate at
/// sample k uses `x[k]` and `ω_u[k]` only (no `u_u` feedthrough, so no algebraic loop with the
/// tension PI law). Forward Euler preserves the steady states the paper's analysis relies on: for
/// constant `u_u` and a ramp `ω_u = ω_0 + α t` the continuous steady state is affine in t, hence
/// `x(t_k)` satisfies the Euler recursion exactly and t̂ converges to the same value (17)-(19).
/// Its poles are `1 + T_s λ` for the continuous poles λ (`−1/T_f` and the roots of
/// `Ĵ s² + K_po s + K_io`), stable iff all lie in the unit circle; see [`PiObserver::discrete_matrix`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PiObserver {
    /// Proportional gain \[N m s/rad\].
    pub K_po: f64,
    /// Integral gain \[N m/rad\].
    pub K_io: f64,
    /// Time constant of the filtered inertia block `s/(T_f s + 1)` \[s\].
    pub T_f: f64,
    /// Inertia compensation γ (0 or 1).
    pub gamma: f64,
    /// Bearing friction estimate b̂ \[N m s/rad\].
    pub b_hat: f64,
    /// Coulomb friction estimate Ĉ \[N m\].
    pub C_hat: f64,
    /// Torque constant of the unwind drive \[N m/V\].
    pub K_u: f64,
    /// State: speed estimate ω̂_u \[rad/s\].
    pub omega_hat: f64,
    /// State: integral part of the torque estimate \[N m\].
    pub z: f64,
    /// State: low-passed speed of the inertia filter \[rad/s\].
    pub x_f: f64,
}

impl PiObserver {
    /// Observer with zero state. `inertia_compensation` is γ.
    pub fn new(K_po: f64, K_io: f64, T_f: f64, inertia_compensation: bool, b_hat: f64, C_hat: f64, K_u: f64) -> Self {
        PiObserver {
            K_po,
            K_io,
            T_f,
            gamma: if inertia_compensation { 1.0 } else { 0.0 },
            b_hat,
            C_hat,
            K_u,
            omega_hat: 0.0,
            z: 0.0,
            x_f: 0.0,
        }
    }

    /// Steady state for a constant speed `omega` and a constant voltage `u_u`:
    /// `ω̂ = x_f = ω`, `z = T̂ = K_u u_u + b̂ ω + Ĉ σ(ω)`.
    pub fn set_steady_state(&mut self, omega: f64, u_u: f64) {
        self.set_ramp_steady_state(omega, 0.0, u_u);
    }

    /// Steady state on the ramp `ω(t) = omega + alpha (t − t_now)` with constant `u_u`:
    /// `x_f = ω − α T_f` (so `α_f = α`), `e = b̂ α / K_io`, `ω̂ = ω − e`,
    /// `T̂ = K_u u_u + b̂ ω + Ĉ σ(ω)`, `z = T̂ − K_po e`. (Needs `K_io > 0` when `b̂ α ≠ 0`.)
    pub fn set_ramp_steady_state(&mut self, omega: f64, alpha: f64, u_u: f64) {
        let e = if self.K_io != 0.0 { self.b_hat * alpha / self.K_io } else { 0.0 };
        let T_hat = self.K_u * u_u + self.b_hat * omega + self.C_hat * coulomb_sign(omega);
        self.x_f = omega - alpha * self.T_f;
        self.omega_hat = omega - e;
        self.z = T_hat - self.K_po * e;
    }

    /// Torque estimate `T̂ = K_po (ω − ω̂) + z` \[N m\].
    pub fn torque_estimate(&self, omega: f64) -> f64 {
        self.K_po * (omega - self.omega_hat) + self.z
    }

    /// Filtered acceleration `α_f = (ω − x_f)/T_f` \[rad/s²\].
    pub fn acceleration_estimate(&self, omega: f64) -> f64 {
        (omega - self.x_f) / self.T_f
    }

    /// Tension estimate `t̂ = (T̂ + γ Ĵ α_f) / R̂` \[N\].
    pub fn tension_estimate(&self, omega: f64, J_hat: f64, R_hat: f64) -> f64 {
        (self.torque_estimate(omega) + self.gamma * J_hat * self.acceleration_estimate(omega)) / R_hat
    }

    /// Time derivatives `(dω̂/dt, dz/dt, dx_f/dt)` of the continuous observer.
    pub fn derivatives(&self, omega: f64, u_u: f64, J_hat: f64) -> [f64; 3] {
        let e = omega - self.omega_hat;
        let T_hat = self.K_po * e + self.z;
        let alpha_f = self.acceleration_estimate(omega);
        let domega_hat =
            (T_hat + J_hat * alpha_f - self.K_u * u_u - self.b_hat * omega - self.C_hat * coulomb_sign(omega)) / J_hat;
        [domega_hat, self.K_io * e, alpha_f]
    }

    /// One forward-Euler step of length `T_s` with the inputs held.
    pub fn step(&mut self, T_s: f64, omega: f64, u_u: f64, J_hat: f64) {
        let d = self.derivatives(omega, u_u, J_hat);
        self.omega_hat += T_s * d[0];
        self.z += T_s * d[1];
        self.x_f += T_s * d[2];
    }

    /// State matrix `A` of the continuous observer in `(ω̂, z, x_f)` (inputs excluded).
    #[rustfmt::skip]
    pub fn continuous_matrix(&self, J_hat: f64) -> Matrix3<f64> {
        Matrix3::new(
            -self.K_po / J_hat, 1.0 / J_hat, -1.0 / self.T_f,
            -self.K_io, 0.0, 0.0,
            0.0, 0.0, -1.0 / self.T_f,
        )
    }

    /// Transition matrix of the discretised observer, `I + T_s A`.
    pub fn discrete_matrix(&self, T_s: f64, J_hat: f64) -> Matrix3<f64> {
        Matrix3::identity() + self.continuous_matrix(J_hat) * T_s
    }

    /// Spectral radius of [`Self::discrete_matrix`].
    pub fn discrete_spectral_radius(&self, T_s: f64, J_hat: f64) -> Result<f64, String> {
        let m = self.discrete_matrix(T_s, J_hat);
        spectral_radius(&DMatrix::from_iterator(3, 3, m.iter().copied()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs() -> PiObserver {
        let (K_po, K_io, T_f) = observer_gains(7.355e-4, 0.15, 1.0, 10.0);
        PiObserver::new(K_po, K_io, T_f, true, 4.9e-4, 0.0343, 0.0980665)
    }

    #[test]
    fn gains_from_procedure() {
        let (K_po, K_io, T_f) = observer_gains(7.3550e-4, 0.15, 1.0, 10.0);
        // docs/model.md §4: 9.807e-3, 3.269e-2, 0.015
        assert!((K_po - 9.807e-3).abs() / 9.807e-3 < 5e-4);
        assert!((K_io - 3.269e-2).abs() / 3.269e-2 < 5e-4);
        assert!((T_f - 0.015).abs() < 1e-15);
    }

    #[test]
    fn continuous_poles_are_double_tau_o_and_T_f() {
        let o = obs();
        let A = o.continuous_matrix(7.355e-4);
        let ev = A.complex_eigenvalues();
        let mut re: Vec<f64> = ev.iter().map(|z| z.re).collect();
        re.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert!((re[0] + 1.0 / 0.015).abs() < 1e-6, "{re:?}");
        // double pole: numerically split by ~sqrt(eps)
        assert!((re[1] + 1.0 / 0.15).abs() < 1e-4, "{re:?}");
        assert!((re[2] + 1.0 / 0.15).abs() < 1e-4, "{re:?}");
        assert!(ev.iter().all(|z| z.im.abs() < 1e-4));
    }

    #[test]
    fn discrete_spectral_radius_is_euler_map() {
        let o = obs();
        // poles 1 − T_s/τ_o (double) and 1 − T_s/T_f
        let r = o.discrete_spectral_radius(1e-3, 7.355e-4).unwrap();
        assert!((r - (1.0 - 1e-3 / 0.15)).abs() < 1e-6, "{r}");
        let r = o.discrete_spectral_radius(0.04, 7.355e-4).unwrap();
        assert!((r - (0.04 / 0.015 - 1.0)).abs() < 1e-9, "{r}");
        assert!(r > 1.0);
    }

    #[test]
    fn steady_state_is_a_fixed_point_at_rest() {
        let mut o = obs();
        o.set_steady_state(0.0, 1.234);
        let d = o.derivatives(0.0, 1.234, 7.355e-4);
        assert!(d.iter().all(|x| x.abs() < 1e-15), "{d:?}");
        // T̂ = K_u u + Ĉ: the Coulomb torque is assumed forward at rest
        assert!((o.torque_estimate(0.0) - (0.0980665 * 1.234 + 0.0343)).abs() < 1e-15);
    }
}
