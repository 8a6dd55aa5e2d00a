//! The right-hand side of the plant equations (1)-(5), (29), (30), (32) (docs/model.md §1):
//! radii from the angles, external torques, Karnopp friction per roll, the span equation
//! with the slack-web rule and the load-cell lag.

use super::friction::{roll_accel, Roll};
use super::{Plant, PlantError, PlantState};
use std::f64::consts::PI;

impl Plant {
    /// Unwind radius of a state, (29). Constant `R_u0` without web.
    #[inline]
    pub fn radius_u_of(&self, s: &PlantState) -> f64 {
        let p = &self.params;
        if p.web_attached {
            p.R_u0 - p.h * s.theta_u / (2.0 * PI)
        } else {
            p.R_u0
        }
    }

    /// Rewind radius of a state, (30), held at `R_core` while the leader unwraps from the core.
    /// Constant `R_r0` without web.
    #[inline]
    pub fn radius_r_of(&self, s: &PlantState) -> f64 {
        self.rewind_spiral_radius(s).max(self.params.R_core)
    }

    /// (30) without the core floor. The rewind may turn back by up to one turn past its core
    /// (the web's leader unwrapping from the core, radius held at `R_core`): a master that feeds
    /// 0 V for its first step (fmpy.ssp starts every connection at 0) must not end the run.
    /// A further backward turn is the `RewindCoreReached` error.
    #[inline(always)]
    fn rewind_spiral_radius(&self, s: &PlantState) -> f64 {
        let p = &self.params;
        if p.web_attached {
            p.R_r0 + p.h * s.theta_r / (2.0 * PI)
        } else {
            p.R_r0
        }
    }

    /// Tension acting on the rolls in state `s` (clipped at 0; 0 without web).
    #[inline(always)]
    pub(crate) fn effective_tension(&self, s: &PlantState) -> f64 {
        if self.params.web_attached {
            s.tension.max(0.0)
        } else {
            0.0
        }
    }

    /// Radii of `s`, or the core error.
    #[inline(always)]
    pub(crate) fn checked_radii(&self, s: &PlantState) -> Result<(f64, f64), PlantError> {
        let R_u = self.radius_u_of(s);
        let R_r = self.radius_r_of(s);
        // written so that a NaN radius also fails
        if R_u.is_nan() || R_u <= self.params.R_core {
            return Err(PlantError::UnwindCoreReached { time_hint: 0.0, radius: R_u });
        }
        let spiral = self.rewind_spiral_radius(s);
        if R_r.is_nan() || spiral.is_nan() || spiral < self.params.R_core - self.params.h {
            return Err(PlantError::RewindCoreReached { time_hint: 0.0, radius: spiral });
        }
        Ok((R_u, R_r))
    }

    /// External (non-friction) torques `(T_ext_u, T_ext_r)` \[N·m\] on the unwind and rewind
    /// rolls in state `s`, positive in each roll's forward direction:
    /// `T_ext_u = R_u t − K_u u_u − W_u e_u sin(θ_u + φ_u)`, `T_ext_r = K_r u_r − R_r t`.
    /// A roll at rest is stuck iff [`is_stuck_torque`](super::is_stuck_torque)`(T_ext, C_s)`.
    pub fn external_torques(&self, s: &PlantState, u_u: f64, u_r: f64) -> (f64, f64) {
        let R_u = self.radius_u_of(s);
        let R_r = self.radius_r_of(s);
        self.ext_torques_at(s, R_u, R_r, u_u, u_r)
    }

    #[inline(always)]
    pub(crate) fn ext_torques_at(&self, s: &PlantState, R_u: f64, R_r: f64, u_u: f64, u_r: f64) -> (f64, f64) {
        let p = &self.params;
        let t = self.effective_tension(s);
        let mut tu = R_u * t - p.K_u * u_u;
        let we = p.W_u * p.e_u;
        if we != 0.0 {
            tu -= we * (s.theta_u + p.phi_u).sin();
        }
        let tr = p.K_r * u_r - R_r * t;
        (tu, tr)
    }

    /// Right-hand side of (1)-(5): d/dt of `(tension, omega_u, omega_r, theta_u, theta_r,
    /// tension_lc)`.
    ///
    /// * Karnopp friction per roll: with `T_ext` the external torque (see
    ///   [`Plant::external_torques`]), if `|ω| < omega_eps` and `|T_ext| <= C_s` (with the
    ///   rounding slack of [`is_stuck_torque`](super::is_stuck_torque)) the roll is stuck,
    ///   `dω/dt = 0`; otherwise friction is `b ω + C sgn(ω)`, `sgn` taken from `T_ext` while
    ///   `|ω| < omega_eps`.
    /// * Slack web: the rolls see `max(t, 0)`; when `t <= 0` and the web would shorten
    ///   further, `dt/dt = 0`.
    /// * Load cell: `(t − t_lc)/tau_lc`, or `dt/dt` when `tau_lc = 0`.
    ///
    /// Inputs are not checked here (see [`Plant::advance`]); a state past a core gives the
    /// core error.
    pub fn derivatives(&self, s: &PlantState, u_u: f64, u_r: f64) -> Result<[f64; 6], PlantError> {
        self.rhs(s, u_u, u_r, None, None)
    }

    /// [`Plant::derivatives`] with optionally frozen friction signs.
    #[inline(always)]
    pub(crate) fn rhs(
        &self,
        s: &PlantState,
        u_u: f64,
        u_r: f64,
        sg_u: Option<f64>,
        sg_r: Option<f64>,
    ) -> Result<[f64; 6], PlantError> {
        let p = &self.params;
        let (R_u, R_r) = self.checked_radii(s)?;
        let (tu, tr) = self.ext_torques_at(s, R_u, R_r, u_u, u_r);
        let J_u = self.inertia.at(p.J_fix_u, R_u);
        let J_r = self.inertia.at(p.J_fix_r, R_r);
        let ru = Roll { b: p.b_u, c: p.C_u, c_s: p.C_su };
        let rr = Roll { b: p.b_r, c: p.C_r, c_s: p.C_sr };
        let dwu = roll_accel(J_u, s.omega_u, tu, &ru, p.omega_eps, sg_u);
        let dwr = roll_accel(J_r, s.omega_r, tr, &rr, p.omega_eps, sg_r);
        let dt = if p.web_attached {
            let t = s.tension.max(0.0);
            let v_u = R_u * s.omega_u;
            let v_r = R_r * s.omega_r;
            let d = p.K * (v_r - v_u) - t * v_r / p.L;
            if t <= 0.0 && d < 0.0 {
                0.0
            } else {
                d
            }
        } else {
            0.0
        };
        let dlc = if p.tau_lc > 0.0 { (self.effective_tension(s) - s.tension_lc) / p.tau_lc } else { dt };
        Ok([dt, dwu, dwr, s.omega_u, s.omega_r, dlc])
    }
}
