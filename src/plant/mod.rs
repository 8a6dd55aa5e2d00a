//! The direct unwind/rewind web transport of Lin (2003), Fig. 1 (docs/model.md §1).
//!
//! Plain Rust, no FMI. States (all SI): web tension `t` \[N\], roll speeds `ω_u`, `ω_r`
//! \[rad/s\], roll angles `θ_u`, `θ_r` \[rad\] and the load-cell lag state \[N\]. Equations:
//!
//! ```text
//! (1) J_u(R_u) dω_u/dt = R_u t − K_u u_u − T_fu − W_u e_u sin(θ_u + φ_u)
//! (2) J_r(R_r) dω_r/dt = K_r u_r − R_r t − T_fr
//! (3) dt/dt           = K (V_r − V_u) − t V_r / L          (t_w = 0)
//! (4),(5) V = R ω;   (29),(30) R_u = R_u0 − h θ_u/(2π),  R_r = R_r0 + h θ_r/(2π)
//! J(R) = J_fix + (π ρ w / 2)(R⁴ − R_core⁴)
//! ```
//!
//! Sign conventions: `ω_u > 0` pays web out of the unwind roll, `ω_r > 0` winds it onto the
//! rewind roll. A positive unwind voltage `u_u` brakes the web (its torque opposes the
//! tension's), a positive rewind voltage `u_r` winds the web on.
//!
//! The parts, one concept a file: [`params`](PlantParams) (the parameter table and the roll
//! quantities derived from it), [`friction`](is_stuck_torque) (Karnopp stick-slip), the
//! right-hand side (`dynamics`), the time stepping (`integrator`: RK4 sub-steps), the state
//! and errors, and the load cell's noise ([`LoadCellNoise`]).
//!
//! **No web** (`web_attached = false`, used to identify `b` and `C` as in the paper's
//! Fig. 10): the tension is identically 0, so (1) reduces to
//! `J_u dω_u/dt = −K_u u_u − T_fu − W_u e_u sin(θ_u + φ_u)`. Because `u_u > 0` *brakes*, a
//! *negative* `u_u` spins the unwind forward, and the steady speed obeys
//! `−K_u u_u = C_u + b_u ω_u`. The rewind obeys `K_r u_r = C_r + b_r ω_r`. With no web
//! threaded, spinning a roll moves no web on or off it, so the radii (and inertias) stay at
//! `R_u0`, `R_r0` while the angles keep counting.
#![allow(non_snake_case)] // the paper's symbols (R_u, J_u, K_pt, T_s, ...)

mod dynamics;
mod friction;
mod integrator;
mod loadcell;
mod params;
mod state;
#[cfg(test)]
mod tests;

pub use friction::{is_stuck_torque, STICK_ABS_TOL, STICK_REL_TOL};
pub use integrator::MAX_SUBSTEPS_PER_CALL;
pub use loadcell::LoadCellNoise;
pub use params::{PlantParams, J_U0_DEFAULT, MAX_STEP_DEFAULT, MAX_STEP_MIN, TAU_LC_MIN};
pub use state::{PlantError, PlantOutputs, PlantState};

/// The plant: validated parameters plus state.
#[derive(Clone, Debug, PartialEq)]
pub struct Plant {
    params: PlantParams,
    /// Derived from `params` (the parts of the roll inertia that do not depend on the radius).
    inertia: Inertia,
    /// The state; any finite value may be set (the integrator checks it).
    pub state: PlantState,
}

/// The constant parts of the roll inertias `J(R) = J_fix + (π ρ w / 2)(R⁴ − R_core⁴)`,
/// computed once from the parameters (the right-hand side evaluates J_u and J_r four times per
/// sub-step); the same doubles as [`PlantParams::inertia_u`] computes each time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Inertia {
    pub(crate) wound: f64,
    pub(crate) core4: f64,
}

impl Inertia {
    fn of(p: &PlantParams) -> Inertia {
        Inertia { wound: p.wound_coeff(), core4: params::pow4(p.R_core) }
    }

    /// `J_fix + wound (R⁴ − R_core⁴)`, in the order of [`PlantParams::inertia_u`].
    #[inline(always)]
    pub(crate) fn at(&self, j_fix: f64, R: f64) -> f64 {
        j_fix + self.wound * (params::pow4(R) - self.core4)
    }
}

impl Plant {
    /// Validated plant; rolls at rest, angles 0, tension `tension_0` (0 without web).
    pub fn new(params: PlantParams) -> Result<Plant, String> {
        params.validate()?;
        let t0 = if params.web_attached { params.tension_0 } else { 0.0 };
        Ok(Plant { inertia: Inertia::of(&params), params, state: PlantState::at_rest(t0) })
    }

    /// The parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Replaces the parameters during a run (on error nothing changes), keeping the state: a
    /// friction change or a weakened motor in a running line. Only the table's tunable
    /// parameters may differ; the new set is validated like at the start.
    pub fn set_params(&mut self, params: PlantParams) -> Result<(), String> {
        use crate::params::ParamSet;
        self.params.check_only_tunables_differ(&params)?;
        params.validate()?;
        self.inertia = Inertia::of(&params);
        self.params = params;
        Ok(())
    }

    /// Put the plant back to its initial state.
    pub fn reset(&mut self) {
        let t0 = if self.params.web_attached { self.params.tension_0 } else { 0.0 };
        self.state = PlantState::at_rest(t0);
    }

    /// Current unwind radius \[m\], (29).
    pub fn radius_u(&self) -> f64 {
        self.radius_u_of(&self.state)
    }

    /// Current rewind radius \[m\], (30).
    pub fn radius_r(&self) -> f64 {
        self.radius_r_of(&self.state)
    }

    /// Outputs of the current state (no direct feedthrough of inputs).
    pub fn outputs(&self) -> PlantOutputs {
        let s = &self.state;
        let R_u = self.radius_u();
        let R_r = self.radius_r();
        let tension = if self.params.tau_lc > 0.0 { s.tension_lc } else { s.tension };
        PlantOutputs {
            omega_u: s.omega_u,
            omega_r: s.omega_r,
            theta_u: s.theta_u,
            theta_r: s.theta_r,
            tension,
            v_u: R_u * s.omega_u,
            v_r: R_r * s.omega_r,
            R_u,
            R_r,
        }
    }

    /// Whether `s` is a state this plant can be in: finite, tension and load-cell reading not
    /// negative (0 without web), radii within the cores (a restored FMU state is checked so).
    pub fn check_state(&self, s: &PlantState) -> Result<(), String> {
        if !s.is_finite() {
            return Err(format!("the plant state is not finite: {s:?}"));
        }
        if s.tension < 0.0 || s.tension_lc < 0.0 {
            return Err(format!("tension = {} N, tension_lc = {} N must be >= 0", s.tension, s.tension_lc));
        }
        if !self.params.web_attached && (s.tension != 0.0 || s.tension_lc != 0.0) {
            return Err("a plant without web has no tension".into());
        }
        if self.params.tau_lc <= 0.0 && s.tension_lc != s.tension {
            return Err("without a load-cell lag the load-cell state equals the tension".into());
        }
        self.checked_radii(s).map(|_| ()).map_err(|e| e.to_string())
    }
}
