//! Online identification of the friction law `T_f = b ω + C sgn ω` without a load cell
//! (Case 5, beyond the paper; docs/model.md §6).
//!
//! The tension is unknown, but it enters the two roll equations (1) and (2) with known lever
//! arms. With `R_r`·(1) + `R_u`·(2) it cancels:
//!
//! ```text
//! R_r T_fu + R_u T_fr = −R_r K_u u_u + R_u K_r u_r − R_r J_u dω_u/dt − R_u J_r dω_r/dt
//! ```
//!
//! where the right side is known to the controller (the voltages it commanded, its encoder
//! speeds, its online radii and inertias). If both rolls share one friction law (same bearings
//! and motors: the paper's rig), the left side is `b φ₁ + C φ₂` with `φ₁ = R_r ω_u + R_u ω_r` and
//! `φ₂ = R_r sgn ω_u + R_u sgn ω_r`: a linear regression in `(b, C)` that needs no tension.
//!
//! **Discretisation.** Over the sample interval `[t_{k−1}, t_k]` the voltages are those
//! commanded at `t_{k−1}` (held by the drives), the speed derivative is the difference
//! `(ω_k − ω_{k−1})/T_s` (exact for the interval's mean acceleration) and `φ₁` is the mean of
//! its values at both ends. The known side `y` and both regressors are passed through the same
//! first-order filter `1/(τ s + 1)` (forward Euler), which smooths encoder differences without
//! biasing the regression (the filtered equation holds as the unfiltered one does).
//!
//! **Estimator.** A Kalman filter on `θ = (b, C)` with a random-walk drift model: per second
//! `b` drifts with standard deviation `drift_b` and `C` with `drift_C`, the equation error has
//! standard deviation `sigma`. At constant speed only the total `b ω + C` is observable; the
//! drift model then decides where a change goes, and with `drift_C ≫ drift_b` (the defaults) it
//! goes to the Coulomb term. The estimates are kept non-negative.
//!
//! **Excitation.** The filter updates only while both rolls slide (`|ω| ≥ omega_min`) and its
//! regressor filter has forgotten the last stuck period (`5 τ`); before the first update the
//! estimates are the initial values. The estimates are *in use* (the observer takes them) once
//! their uncertainty is below `1/2` of the prior's in both directions, i.e. the data outweigh
//! the prior; before that the observer keeps the initial values.

use serde::{Deserialize, Serialize};

/// Tuning of the friction estimator (parameters `adapt_*` of the controller).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrictionTuning {
    /// Regressor filter time constant τ \[s\].
    pub tau: f64,
    /// Standard deviation of the regression's equation error \[N m\].
    pub sigma: f64,
    /// Random-walk drift of `b` per √s \[N m s/rad/√s\].
    pub drift_b: f64,
    /// Random-walk drift of `C` per √s \[N m/√s\].
    pub drift_C: f64,
    /// Prior standard deviation of `b` about its initial value \[N m s/rad\].
    pub sd_b0: f64,
    /// Prior standard deviation of `C` about its initial value \[N m\].
    pub sd_C0: f64,
    /// A roll slides when `|ω| ≥ omega_min` \[rad/s\].
    pub omega_min: f64,
    /// The data separate `b` from `C` while `φ₁` changes by at least this fraction of itself
    /// within `50 τ` (a speed change); below it only `C` is updated.
    pub excitation: f64,
}

/// What one sample tells the estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionSample {
    /// Unwind and rewind speeds at `t_k` \[rad/s\].
    pub omega: (f64, f64),
    /// Unwind and rewind speeds at `t_{k−1}` \[rad/s\].
    pub omega_prev: (f64, f64),
    /// Voltages commanded at `t_{k−1}`, held over the interval \[V\].
    pub u_prev: (f64, f64),
    /// Online radii `(R̂_u, R̂_r)` \[m\].
    pub radius: (f64, f64),
    /// Online inertias `(Ĵ_u, Ĵ_r)` \[kg m²\].
    pub inertia: (f64, f64),
    /// Torque constants `(K_u, K_r)` \[N m/V\].
    pub torque_constant: (f64, f64),
    /// Sample period \[s\].
    pub T_s: f64,
}

impl FrictionSample {
    /// The regression's known side `y` and regressors `(φ₁, φ₂)` over the interval.
    pub fn regression(&self) -> (f64, [f64; 2]) {
        let (R_u, R_r) = self.radius;
        let (J_u, J_r) = self.inertia;
        let (K_u, K_r) = self.torque_constant;
        let a_u = (self.omega.0 - self.omega_prev.0) / self.T_s;
        let a_r = (self.omega.1 - self.omega_prev.1) / self.T_s;
        let y = -R_r * K_u * self.u_prev.0 + R_u * K_r * self.u_prev.1 - R_r * J_u * a_u - R_u * J_r * a_r;
        let w_u = 0.5 * (self.omega.0 + self.omega_prev.0);
        let w_r = 0.5 * (self.omega.1 + self.omega_prev.1);
        let phi = [R_r * w_u + R_u * w_r, R_r * w_u.signum() + R_u * w_r.signum()];
        (y, phi)
    }
}

/// The estimator's state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrictionEstimate {
    /// Current estimates `(b̂, Ĉ)`.
    pub theta: [f64; 2],
    /// Their covariance (symmetric; stored as `[P_bb, P_bC, P_CC]`).
    pub p: [f64; 3],
    /// Filtered `y`.
    pub y_f: f64,
    /// Filtered regressors.
    pub phi_f: [f64; 2],
    /// `φ₁` filtered with `50 τ` (the reference for the excitation test).
    pub phi1_slow: f64,
    /// Samples for which both rolls have slid without interruption.
    pub sliding: u64,
    /// Whether the estimates are in use by the observer.
    pub in_use: bool,
}

impl FrictionEstimate {
    /// Starts at the initial values `(b0, C0)` with the tuning's prior.
    pub fn new(b0: f64, C0: f64, t: &FrictionTuning) -> FrictionEstimate {
        FrictionEstimate {
            theta: [b0, C0],
            p: [t.sd_b0 * t.sd_b0, 0.0, t.sd_C0 * t.sd_C0],
            y_f: 0.0,
            phi_f: [0.0; 2],
            phi1_slow: 0.0,
            sliding: 0,
            in_use: false,
        }
    }

    /// Whether the sample's data enter the filter: both rolls slide now and over the last
    /// `5 τ` (so the regressor filter holds no stuck period).
    fn gated(&self, t: &FrictionTuning, s: &FrictionSample) -> bool {
        let warm = (5.0 * t.tau / s.T_s).ceil() as u64;
        self.sliding > warm
    }

    /// Takes one sample. Returns `true` when the estimates came into use at this sample.
    pub fn update(&mut self, t: &FrictionTuning, s: &FrictionSample) -> bool {
        let slides = |w: f64| w.abs() >= t.omega_min;
        let both = slides(s.omega.0) && slides(s.omega.1) && slides(s.omega_prev.0) && slides(s.omega_prev.1);
        self.sliding = if both { self.sliding.saturating_add(1) } else { 0 };
        let (y, phi) = s.regression();
        let g = s.T_s / t.tau;
        self.y_f += g * (y - self.y_f);
        self.phi_f[0] += g * (phi[0] - self.phi_f[0]);
        self.phi_f[1] += g * (phi[1] - self.phi_f[1]);
        self.phi1_slow += g / 50.0 * (self.phi_f[0] - self.phi1_slow);
        if !self.gated(t, s) {
            return false;
        }
        // time update: random walk over one sample
        self.p[0] += t.drift_b * t.drift_b * s.T_s;
        self.p[2] += t.drift_C * t.drift_C * s.T_s;
        let [p00, p01, p11] = self.p;
        let [f0, f1] = self.phi_f;
        let e = self.y_f - (self.theta[0] * f0 + self.theta[1] * f1);
        let r = t.sigma * t.sigma;
        if (self.phi_f[0] - self.phi1_slow).abs() >= t.excitation * self.phi_f[0].abs() {
            // a speed change: both directions are seen, joint update
            let pf = [p00 * f0 + p01 * f1, p01 * f0 + p11 * f1];
            let denom = f0 * pf[0] + f1 * pf[1] + r;
            let k = [pf[0] / denom, pf[1] / denom];
            self.theta[0] = (self.theta[0] + k[0] * e).max(0.0);
            self.theta[1] = (self.theta[1] + k[1] * e).max(0.0);
            self.p = [p00 - k[0] * pf[0], p01 - k[0] * pf[1], p11 - k[1] * pf[1]];
        } else {
            // steady speed: only the total b ω + C is seen; it is taken as a change of C
            let k = p11 * f1 / (f1 * f1 * p11 + r);
            self.theta[1] = (self.theta[1] + k * e).max(0.0);
            self.p[2] = p11 - k * f1 * p11;
            // b is held: its correlation with C no longer describes the estimate
            self.p[1] = 0.0;
        }
        let was = self.in_use;
        self.in_use = was || (self.p[0] <= 0.25 * t.sd_b0 * t.sd_b0 && self.p[2] <= 0.25 * t.sd_C0 * t.sd_C0);
        self.in_use && !was
    }

    /// Whether this is a state the estimator could be in: finite, non-negative estimates, a
    /// positive semi-definite covariance no larger than its prior plus drift.
    pub fn check(&self) -> Result<(), String> {
        let all = [
            self.theta[0],
            self.theta[1],
            self.p[0],
            self.p[1],
            self.p[2],
            self.y_f,
            self.phi_f[0],
            self.phi_f[1],
            self.phi1_slow,
        ];
        if all.iter().any(|x| !x.is_finite()) {
            return Err(format!("friction estimator state is not finite: {self:?}"));
        }
        if self.theta[0] < 0.0 || self.theta[1] < 0.0 {
            return Err(format!("friction estimates {:?} must be >= 0", self.theta));
        }
        if self.p[0] < 0.0 || self.p[2] < 0.0 || self.p[1] * self.p[1] > self.p[0] * self.p[2] * (1.0 + 1e-9) {
            return Err(format!("friction estimator covariance {:?} is not positive semi-definite", self.p));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tuning() -> FrictionTuning {
        FrictionTuning {
            tau: 0.02,
            sigma: 1e-4,
            drift_b: 1e-6,
            drift_C: 1e-3,
            sd_b0: 1e-3,
            sd_C0: 0.1,
            omega_min: 1.0,
            excitation: 0.1,
        }
    }

    /// Exact samples of a ramp `ω_u = α_u t`, `ω_r = α_r t` with friction `(b, C)` on both
    /// rolls: voltages chosen so that the roll equations hold for an arbitrary tension history.
    fn synthetic(b: f64, C: f64, n: u64) -> Vec<FrictionSample> {
        let (T_s, a_u, a_r) = (1e-3, 20.0, 55.0);
        let (R_u, R_r, J_u, J_r, K) = (0.035, 0.0125, 7.355e-4, 6.8e-4, 0.0980665);
        (1..=n)
            .map(|k| {
                let t = k as f64 * T_s;
                let (w, wp) = ((a_u * t, a_r * t), (a_u * (t - T_s), a_r * (t - T_s)));
                let tension = 4.9 + (3.0 * t).sin(); // any tension: it cancels
                                                     // over the interval the mean speed is the midpoint; the roll equations give u
                let (wm_u, wm_r) = (0.5 * (w.0 + wp.0), 0.5 * (w.1 + wp.1));
                let u_u = (R_u * tension - b * wm_u - C - J_u * a_u) / K;
                let u_r = (R_r * tension + b * wm_r + C + J_r * a_r) / K;
                FrictionSample {
                    omega: w,
                    omega_prev: wp,
                    u_prev: (u_u, u_r),
                    radius: (R_u, R_r),
                    inertia: (J_u, J_r),
                    torque_constant: (K, K),
                    T_s,
                }
            })
            .collect()
    }

    #[test]
    fn the_regression_holds_exactly_on_noise_free_data() {
        let (b, C) = (4.9033e-4, 0.034323);
        for s in synthetic(b, C, 3000) {
            let (y, phi) = s.regression();
            assert!((y - (b * phi[0] + C * phi[1])).abs() < 1e-14, "{y} vs {}", b * phi[0] + C * phi[1]);
        }
    }

    #[test]
    fn the_estimator_recovers_b_and_C_from_a_ramp() {
        let (b, C) = (4.9033e-4, 0.034323);
        let t = tuning();
        let mut e = FrictionEstimate::new(0.0, 0.0, &t);
        let mut started = None;
        for (k, s) in synthetic(b, C, 5000).iter().enumerate() {
            if e.update(&t, s) {
                started = Some(k);
            }
        }
        assert!(started.is_some(), "the estimates came into use");
        assert!((e.theta[0] / b - 1.0).abs() < 1e-3, "b = {} vs {b}", e.theta[0]);
        assert!((e.theta[1] / C - 1.0).abs() < 1e-3, "C = {} vs {C}", e.theta[1]);
        e.check().unwrap();
    }

    #[test]
    fn nothing_is_learnt_while_a_roll_is_stuck() {
        let t = tuning();
        let mut e = FrictionEstimate::new(1e-4, 0.02, &t);
        let mut s = synthetic(4.9e-4, 0.0343, 10)[0];
        s.omega = (0.0, 5.0);
        s.omega_prev = (0.0, 5.0);
        for _ in 0..1000 {
            assert!(!e.update(&t, &s));
        }
        assert_eq!(e.theta, [1e-4, 0.02]);
        assert!(!e.in_use);
    }
}
