//! Discrete PI law with output saturation and anti-windup (docs/model.md §3, (24), (25)).

use serde::{Deserialize, Serialize};

/// `u = sat(K_p e + I)`, `I ≈ K_i ∫ e dt`, saturation at `±u_max`.
///
/// **Discretisation**: forward Euler at the sample instants, `I[k+1] = I[k] + T_s K_i e[k]`; the
/// output at sample k is `sat(K_p e[k] + I[k])` (direct feedthrough of `e[k]`). For a constant
/// error this is the continuous PI law sampled exactly (`I(t_k) = K_i e t_k`).
///
/// The integral state is kept in output units (volts) so that a bumpless start works for any
/// `K_i`, including 0 (then `I` is a constant bias).
///
/// **Anti-windup**: conditional integration plus clamping.
/// 1. The integrator is frozen while the unsaturated output `K_p e + I` is at or beyond a limit
///    and the error would drive it further into that limit (`K_i e > 0` at `+u_max`, `K_i e < 0`
///    at `−u_max`); it keeps integrating when the error pulls the output back.
/// 2. The integral term itself is clamped to `[−u_max, u_max]`.
///
/// Hence `|I| ≤ u_max` at all times, and as soon as the error changes sign after a long
/// saturation (with `K_p > 0`) the output leaves the limit at the very next sample instead of
/// after the time a free integrator would need to unwind.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PiController {
    /// Proportional gain \[output unit / error unit\].
    pub K_p: f64,
    /// Integral gain \[output unit / (error unit · s)\].
    pub K_i: f64,
    /// Output limit (> 0); the output is clamped to `[−u_max, u_max]`.
    pub u_max: f64,
    /// Integral term `I` \[output unit\].
    pub integral: f64,
}

impl PiController {
    /// A PI law with zero integral state.
    pub fn new(K_p: f64, K_i: f64, u_max: f64) -> Self {
        PiController { K_p, K_i, u_max, integral: 0.0 }
    }

    /// Output before saturation, `K_p e + I`.
    pub fn unsaturated(&self, e: f64) -> f64 {
        self.K_p * e + self.integral
    }

    /// Saturated output for the error `e` (pure).
    pub fn output(&self, e: f64) -> f64 {
        self.unsaturated(e).clamp(-self.u_max, self.u_max)
    }

    /// Whether the output for the error `e` is at a limit.
    pub fn is_saturated(&self, e: f64) -> bool {
        self.unsaturated(e).abs() >= self.u_max
    }

    /// Advance the integral over one sample period `T_s` with the error `e` held (forward Euler,
    /// conditional integration, clamping).
    pub fn update(&mut self, T_s: f64, e: f64) {
        let v = self.unsaturated(e);
        let de = T_s * self.K_i * e;
        let winding_up = (v >= self.u_max && de > 0.0) || (v <= -self.u_max && de < 0.0);
        if !winding_up {
            self.integral = (self.integral + de).clamp(-self.u_max, self.u_max);
        }
    }

    /// Set the integral so that the output for the error `e0` equals `u0` (bumpless transfer).
    /// `u0` is clamped to the limits first.
    pub fn set_bumpless(&mut self, u0: f64, e0: f64) {
        let u0 = u0.clamp(-self.u_max, self.u_max);
        self.integral = (u0 - self.K_p * e0).clamp(-self.u_max, self.u_max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_error_is_sampled_exactly() {
        // K_p e + K_i e t_k exactly at every sample (forward Euler is exact for a constant input)
        let mut pi = PiController::new(0.04413, 0.5019, 10.0);
        let (T_s, e) = (1e-3, 2.0);
        for k in 0..1000u64 {
            let t = k as f64 * T_s;
            let expected = 0.04413 * e + 0.5019 * e * t;
            assert!((pi.output(e) - expected).abs() < 1e-12, "k={k}");
            pi.update(T_s, e);
        }
    }

    #[test]
    fn saturation_and_anti_windup() {
        let (K_p, K_i, u_max, T_s) = (0.04413, 0.5019, 10.0, 1e-3);
        let mut pi = PiController::new(K_p, K_i, u_max);
        // a large positive error for 5 s: output pinned at +u_max, integral never beyond u_max
        let e_big = 100.0;
        for k in 0..5000 {
            assert!(pi.output(e_big) <= u_max);
            if k >= 200 {
                // K_p e_big + K_i e_big t reaches u_max after 0.11 s
                assert_eq!(pi.output(e_big), u_max);
            }
            pi.update(T_s, e_big);
            assert!(pi.integral <= u_max && pi.integral >= -u_max);
        }
        // the integrator stopped winding once saturated: the unsaturated output first reached
        // u_max when I = u_max − K_p e_big = 5.587 V, and I must have stayed within one step of it
        let i_stop = u_max - K_p * e_big;
        assert!(pi.integral <= i_stop + T_s * K_i * e_big + 1e-12, "I = {}", pi.integral);
        assert!(pi.integral >= i_stop - 1e-12);
        // a free integrator would hold K_i e_big · 5 s = 251 V and need > 400 s to unwind with
        // e = −1 N; with anti-windup the output leaves the limit at the first sample
        let free = K_i * e_big * 5.0;
        assert!(free / (K_i * 1.0) > 400.0);
        let e_neg = -1.0;
        assert!(pi.output(e_neg) < u_max);
        // and it keeps integrating downwards (not frozen) in the recovering direction
        let before = pi.integral;
        pi.update(T_s, e_neg);
        assert!(pi.integral < before);
    }

    #[test]
    fn negative_saturation_is_symmetric() {
        let mut pi = PiController::new(0.3686, 2.580, 10.0);
        for _ in 0..10000 {
            pi.update(1e-3, -1000.0);
        }
        assert_eq!(pi.output(-1000.0), -10.0);
        assert!(pi.integral >= -10.0);
        assert!(pi.output(0.1) > -10.0);
    }

    #[test]
    fn integral_clamped_even_without_proportional_action() {
        // with K_p = 0 conditional integration alone bounds I at u_max + one step; clamping makes
        // it exact
        let mut pi = PiController::new(0.0, 100.0, 1.0);
        for _ in 0..100 {
            pi.update(0.01, 0.7);
        }
        assert_eq!(pi.integral, 1.0);
        assert_eq!(pi.output(0.7), 1.0);
    }

    #[test]
    fn bumpless_transfer() {
        let mut pi = PiController::new(0.5, 2.0, 10.0);
        pi.set_bumpless(3.0, 0.4);
        assert!((pi.output(0.4) - 3.0).abs() < 1e-15);
        pi.set_bumpless(30.0, 0.0);
        assert_eq!(pi.output(0.0), 10.0);
    }
}
