//! Time stepping: classical RK4 ([`crate::numerics::rk4_step`]) in equal sub-steps of at most
//! `max_step`, with the friction sign of a sliding roll frozen over a sub-step and the
//! stick/slack rules applied after it.

use super::friction::{frozen_sign, post_step_speed};
use super::{Plant, PlantError, PlantState};
use crate::numerics::rk4_step;

/// Most RK4 sub-steps one `advance` does, so that no single call can hang a host: 2e6
/// sub-steps take about 0.25 s on a 2-core 2020s machine (`cargo bench -p fmi-cost --bench dostep`) and
/// cover 500 s of simulated time at the default `max_step`. Split longer steps.
pub const MAX_SUBSTEPS_PER_CALL: u64 = 2_000_000;

impl Plant {
    /// Number of equal RK4 sub-steps `advance(.., h)` takes (at most `max_step`, and `tau_lc`
    /// with a load-cell lag), or an error past [`MAX_SUBSTEPS_PER_CALL`].
    #[inline]
    pub fn substeps(&self, h: f64) -> Result<u64, PlantError> {
        let p = &self.params;
        let mut hmax = p.max_step;
        if p.tau_lc > 0.0 && p.tau_lc < hmax {
            hmax = p.tau_lc;
        }
        let n = crate::numerics::ceil(h / hmax * (1.0 - 1e-9)).max(1.0);
        if n.is_nan() || n > MAX_SUBSTEPS_PER_CALL as f64 {
            return Err(too_many_substeps(h, n, hmax));
        }
        Ok(n as u64)
    }

    /// `Ok` if [`Plant::substeps`] accepts `h` (the same test, without the count: an FMU
    /// checks every step before it takes it).
    #[inline]
    pub fn check_substeps(&self, h: f64) -> Result<(), PlantError> {
        let p = &self.params;
        let hmax = if p.tau_lc > 0.0 && p.tau_lc < p.max_step { p.tau_lc } else { p.max_step };
        // ceil(x) > MAX exactly when x > MAX (MAX is an integer)
        let x = h / hmax * (1.0 - 1e-9);
        if x.is_nan() || x > MAX_SUBSTEPS_PER_CALL as f64 {
            return self.substeps(h).map(|_| ());
        }
        Ok(())
    }

    /// Advance by `h` \[s\] with the inputs held, in `n = ceil(h / max_step)` equal RK4
    /// sub-steps (a ratio within 1e-9 of an integer counts as that integer, so 1 ms / 0.25 ms
    /// gives exactly 4 sub-steps; with `tau_lc > 0` the sub-step is also kept `<= tau_lc`).
    ///
    /// After each sub-step: the tension is clipped at 0; a roll that is in the stick window,
    /// or that crossed zero speed within the sub-step, and whose external torque is within
    /// static friction, is set to exactly `ω = 0`.
    ///
    /// On error the state is left unchanged. `h = 0` is a no-op.
    pub fn advance(&mut self, u_u: f64, u_r: f64, h: f64) -> Result<(), PlantError> {
        if !u_u.is_finite() {
            return Err(PlantError::NonFinite(format!("input u_u = {u_u} V")));
        }
        if !u_r.is_finite() {
            return Err(PlantError::NonFinite(format!("input u_r = {u_r} V")));
        }
        if !h.is_finite() || h < 0.0 {
            return Err(PlantError::InvalidArgument(format!("step size h = {h} s must be finite and >= 0")));
        }
        if h == 0.0 {
            return Ok(());
        }
        if !self.state.is_finite() {
            return Err(PlantError::NonFinite(format!("state {:?}", self.state)));
        }
        let n = self.substeps(h)?;
        let dt = h / n as f64;
        let mut s = self.state;
        for i in 0..n {
            s = self.substep(&s, u_u, u_r, dt).map_err(|e| with_time(e, i as f64 * dt))?;
        }
        self.state = s;
        Ok(())
    }

    /// One RK4 step of length `dt` plus the post-step stick/slack rules.
    #[inline]
    fn substep(&self, s0: &PlantState, u_u: f64, u_r: f64, dt: f64) -> Result<PlantState, PlantError> {
        let p = &self.params;
        // A roll sliding at the start keeps its friction sign for the whole sub-step, so the
        // RHS is smooth within it; a zero crossing is then an event handled after the step
        // (below). Without this, RK4 stages on both sides of ω = 0 can cancel and park a
        // decelerating roll at a small non-zero speed.
        let sg_u = frozen_sign(s0.omega_u, p.omega_eps);
        let sg_r = frozen_sign(s0.omega_r, p.omega_eps);
        let x = rk4_step(0.0, &s0.to_array(), dt, |_, x| self.rhs(&PlantState::from_array(*x), u_u, u_r, sg_u, sg_r))?;
        let mut s = PlantState::from_array(x);
        if !p.web_attached {
            s.tension = 0.0;
            s.tension_lc = 0.0;
        } else if s.tension < 0.0 {
            s.tension = 0.0;
        }
        if p.tau_lc <= 0.0 {
            s.tension_lc = s.tension;
        } else if s.tension_lc < 0.0 {
            // a first-order lag of a non-negative signal cannot go negative
            s.tension_lc = 0.0;
        }
        // Core limits and the torques at the new state.
        let (R_u, R_r) = self.checked_radii(&s)?;
        let (tu, tr) = self.ext_torques_at(&s, R_u, R_r, u_u, u_r);
        let eps = p.omega_eps;
        s.omega_u = post_step_speed(s.omega_u, sg_u, tu, p.C_su, eps);
        s.omega_r = post_step_speed(s.omega_r, sg_r, tr, p.C_sr, eps);
        if !s.is_finite() {
            return Err(PlantError::NonFinite(format!("state after sub-step: {s:?}")));
        }
        Ok(s)
    }
}

#[cold]
fn too_many_substeps(h: f64, n: f64, hmax: f64) -> PlantError {
    PlantError::InvalidArgument(format!(
        "step size h = {h} s needs {n:.3e} sub-steps of max_step = {hmax} s; at most \
         {MAX_SUBSTEPS_PER_CALL:.0e} per call (about a quarter of a second of work), so split the step"
    ))
}

fn with_time(e: PlantError, t: f64) -> PlantError {
    match e {
        PlantError::UnwindCoreReached { radius, .. } => PlantError::UnwindCoreReached { time_hint: t, radius },
        PlantError::RewindCoreReached { radius, .. } => PlantError::RewindCoreReached { time_hint: t, radius },
        other => other,
    }
}
