//! The direct unwind/rewind web transport of Lin (2003), Fig. 1 (MODEL.md §1).
//!
//! Plain Rust, no FMI. States (all SI): web tension `t` [N], roll speeds
//! `ω_u`, `ω_r` [rad/s], roll angles `θ_u`, `θ_r` [rad] and the load-cell lag
//! state [N]. Equations:
//!
//! ```text
//! (1) J_u(R_u) dω_u/dt = R_u t − K_u u_u − T_fu − W_u e_u sin(θ_u + φ_u)
//! (2) J_r(R_r) dω_r/dt = K_r u_r − R_r t − T_fr
//! (3) dt/dt           = K (V_r − V_u) − t V_r / L          (t_w = 0)
//! (4),(5) V = R ω;   (29),(30) R_u = R_u0 − h θ_u/(2π),  R_r = R_r0 + h θ_r/(2π)
//! J(R) = J_fix + (π ρ w / 2)(R⁴ − R_core⁴)
//! ```
//!
//! Sign conventions: `ω_u > 0` pays web out of the unwind roll, `ω_r > 0`
//! winds it onto the rewind roll. A positive unwind voltage `u_u` brakes the
//! web (its torque opposes the tension's), a positive rewind voltage `u_r`
//! winds the web on.
//!
//! Friction is Karnopp stick–slip per roll (see [`Plant::derivatives`]), the
//! web cannot push (slack rule: `t ≥ 0`), and the state is integrated by
//! classical RK4 in equal sub-steps of at most [`PlantParams::max_step`].
//!
//! **No web** (`web_attached = false`, used to identify `b` and `C` as in the
//! paper's Fig. 10): the tension is identically 0, so (1) reduces to
//! `J_u dω_u/dt = −K_u u_u − T_fu − W_u e_u sin(θ_u + φ_u)`. Because `u_u > 0`
//! *brakes* (it acts against the forward direction), a *negative* `u_u` spins
//! the unwind forward, and the steady speed obeys `−K_u u_u = C_u + b_u ω_u`
//! (i.e. `|K_u u_u| = C + b ω`). The rewind obeys `K_r u_r = C_r + b_r ω_r`.
//! With no web threaded, spinning a roll moves no web on or off it, so the
//! radii (and inertias) stay at `R_u0`, `R_r0` while the angles keep counting.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::fmt;

use crate::G0;

#[cfg(test)]
mod tests;

/// Unwind roll inertia at `R_u0` from which the default `J_fix` is derived:
/// 7.5e-5 kg·m·s² (paper units) = 7.3550e-4 kg·m², i.e. `J/b = τ_ol = 1.5 s`
/// (MODEL.md §4).
pub const J_U0_DEFAULT: f64 = 7.5e-5 * G0;

/// Relative and absolute slack of the stick test, see [`is_stuck_torque`].
pub const STICK_REL_TOL: f64 = 1e-12;
/// Absolute slack of the stick test [N·m], see [`is_stuck_torque`].
pub const STICK_ABS_TOL: f64 = 1e-15;

/// Plant parameters, SI units. Defaults are MODEL.md §4.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantParams {
    /// Total free web length between the rolls [m].
    pub L: f64,
    /// Web spring constant [N/m]; `K L = E A`.
    pub K: f64,
    /// Initial unwind radius [m].
    pub R_u0: f64,
    /// Initial rewind radius [m].
    pub R_r0: f64,
    /// Core radius of both rolls [m].
    pub R_core: f64,
    /// Web thickness [m].
    pub h: f64,
    /// Web density [kg/m³].
    pub rho: f64,
    /// Web width [m] (only the roll inertia uses it).
    pub w: f64,
    /// Unwind motor + hub inertia [kg·m²].
    pub J_fix_u: f64,
    /// Rewind motor + hub inertia [kg·m²].
    pub J_fix_r: f64,
    /// Unwind viscous (bearing) friction [N·m·s/rad].
    pub b_u: f64,
    /// Rewind viscous (bearing) friction [N·m·s/rad].
    pub b_r: f64,
    /// Unwind Coulomb friction torque [N·m].
    pub C_u: f64,
    /// Rewind Coulomb friction torque [N·m].
    pub C_r: f64,
    /// Unwind static (stiction) torque [N·m], `≥ C_u`.
    pub C_su: f64,
    /// Rewind static (stiction) torque [N·m], `≥ C_r`.
    pub C_sr: f64,
    /// Unwind drive torque constant [N·m/V].
    pub K_u: f64,
    /// Rewind drive torque constant [N·m/V].
    pub K_r: f64,
    /// Unwind roll weight [N] (acts at the eccentricity `e_u`).
    pub W_u: f64,
    /// Unwind roll eccentricity [m]; 0 = none (default).
    pub e_u: f64,
    /// Initial angular position of the eccentricity [rad].
    pub phi_u: f64,
    /// Karnopp stick window on the speed [rad/s].
    pub omega_eps: f64,
    /// Largest internal RK4 sub-step [s].
    pub max_step: f64,
    /// Initial web tension [N] (rolls at rest).
    pub tension_0: f64,
    /// Load-cell first-order lag time constant [s]; 0 = no lag (default).
    pub tau_lc: f64,
    /// `false`: no web threaded (friction identification): tension ≡ 0,
    /// radii stay at their initial values.
    pub web_attached: bool,
}

/// Default maximum RK4 sub-step [s]; 1 ms controller samples are exactly 4
/// sub-steps. Measured on the 10 s start-up under a 1 ms load-cell PI loop
/// (`tests.rs`, `report_convergence_table`), the largest tension change on
/// halving the step, relative to max(|t|, 4.9 N), is 1.5e-6 at 1 ms, 9.4e-8 at
/// 0.5 ms, 5.9e-9 at 0.25 ms (same with a 1 mm eccentric unwind), i.e. RK4's
/// fourth order; 0.25 ms keeps a margin of > 100 below the 1e-6 requirement
/// for stiffer webs or faster speeds at about 0.3-0.6 µs per 1 ms step.
///
/// `Plant::new` validates the parameters; code that edits `Plant::params`
/// afterwards must call [`PlantParams::validate`] itself.
pub const MAX_STEP_DEFAULT: f64 = 2.5e-4;

/// Most RK4 sub-steps one `advance` does (≈ 1 s of work), so that no single call can hang a host.
pub const MAX_SUBSTEPS_PER_CALL: f64 = 1e7;

impl Default for PlantParams {
    fn default() -> Self {
        let L = 0.3;
        let K = 9468.5;
        let h = 40e-6;
        let E = 4.0e9; // web Young's modulus [Pa], only to size w
        let rho = 1390.0;
        let w = K * L / (E * h);
        let R_u0: f64 = 0.035;
        let R_core: f64 = 0.0125;
        let wound = 0.5 * PI * rho * w * (R_u0.powi(4) - R_core.powi(4));
        let J_fix = J_U0_DEFAULT - wound;
        let C = 3.5e-3 * G0; // 0.034323 N·m (C/R_u0 = 0.1 kgf)
        // Sensible roll weight: the web wound on the full unwind roll.
        let W_u = rho * w * PI * (R_u0 * R_u0 - R_core * R_core) * G0;
        PlantParams {
            L,
            K,
            R_u0,
            R_r0: 0.0125,
            R_core,
            h,
            rho,
            w,
            J_fix_u: J_fix,
            J_fix_r: J_fix,
            b_u: 5.0e-5 * G0, // 4.9033e-4 N·m·s/rad
            b_r: 5.0e-5 * G0,
            C_u: C,
            C_r: C,
            C_su: C,
            C_sr: C,
            K_u: 0.01 * G0, // 0.0980665 N·m/V
            K_r: 0.01 * G0,
            W_u,
            e_u: 0.0,
            phi_u: 0.0,
            omega_eps: 1e-4,
            max_step: MAX_STEP_DEFAULT,
            tension_0: 0.5 * G0, // 4.903325 N
            tau_lc: 0.0,
            web_attached: true,
        }
    }
}

/// Smallest accepted `max_step` [s] (guards against absurd run times).
pub const MAX_STEP_MIN: f64 = 1e-7;
/// Smallest accepted non-zero `tau_lc` [s].
pub const TAU_LC_MIN: f64 = 1e-6;

impl PlantParams {
    /// Check every parameter; the error names the parameter and the bound.
    pub fn validate(&self) -> Result<(), String> {
        let named: [(&str, f64, &str); 25] = [
            ("L", self.L, "m"),
            ("K", self.K, "N/m"),
            ("R_u0", self.R_u0, "m"),
            ("R_r0", self.R_r0, "m"),
            ("R_core", self.R_core, "m"),
            ("h", self.h, "m"),
            ("rho", self.rho, "kg/m3"),
            ("w", self.w, "m"),
            ("J_fix_u", self.J_fix_u, "kg m2"),
            ("J_fix_r", self.J_fix_r, "kg m2"),
            ("b_u", self.b_u, "N m s/rad"),
            ("b_r", self.b_r, "N m s/rad"),
            ("C_u", self.C_u, "N m"),
            ("C_r", self.C_r, "N m"),
            ("C_su", self.C_su, "N m"),
            ("C_sr", self.C_sr, "N m"),
            ("K_u", self.K_u, "N m/V"),
            ("K_r", self.K_r, "N m/V"),
            ("W_u", self.W_u, "N"),
            ("e_u", self.e_u, "m"),
            ("phi_u", self.phi_u, "rad"),
            ("omega_eps", self.omega_eps, "rad/s"),
            ("max_step", self.max_step, "s"),
            ("tension_0", self.tension_0, "N"),
            ("tau_lc", self.tau_lc, "s"),
        ];
        for (name, v, unit) in named {
            if !v.is_finite() {
                return Err(format!("{name} = {v} {unit} must be finite"));
            }
        }
        let positive = [
            ("L", self.L, "m"),
            ("K", self.K, "N/m"),
            ("R_core", self.R_core, "m"),
            ("h", self.h, "m"),
            ("rho", self.rho, "kg/m3"),
            ("w", self.w, "m"),
            ("J_fix_u", self.J_fix_u, "kg m2"),
            ("J_fix_r", self.J_fix_r, "kg m2"),
            ("K_u", self.K_u, "N m/V"),
            ("K_r", self.K_r, "N m/V"),
            ("omega_eps", self.omega_eps, "rad/s"),
        ];
        for (name, v, unit) in positive {
            if v <= 0.0 {
                return Err(format!("{name} = {v} {unit} must be > 0"));
            }
        }
        let non_negative = [
            ("b_u", self.b_u, "N m s/rad"),
            ("b_r", self.b_r, "N m s/rad"),
            ("C_u", self.C_u, "N m"),
            ("C_r", self.C_r, "N m"),
            ("W_u", self.W_u, "N"),
            ("e_u", self.e_u, "m"),
            ("tension_0", self.tension_0, "N"),
        ];
        for (name, v, unit) in non_negative {
            if v < 0.0 {
                return Err(format!("{name} = {v} {unit} must be >= 0"));
            }
        }
        if self.R_u0 <= self.R_core {
            return Err(format!(
                "R_u0 = {} m must be > R_core = {} m",
                self.R_u0, self.R_core
            ));
        }
        if self.R_r0 < self.R_core {
            return Err(format!(
                "R_r0 = {} m must be >= R_core = {} m",
                self.R_r0, self.R_core
            ));
        }
        // A static torque below the Coulomb torque is not physical and makes
        // the Karnopp model chatter at rest (a roll released with
        // C_s < |T_ext| < C would be driven backwards by its own friction).
        if self.C_su < self.C_u {
            return Err(format!(
                "C_su = {} N m must be >= C_u = {} N m (static friction at least Coulomb friction)",
                self.C_su, self.C_u
            ));
        }
        if self.C_sr < self.C_r {
            return Err(format!(
                "C_sr = {} N m must be >= C_r = {} N m (static friction at least Coulomb friction)",
                self.C_sr, self.C_r
            ));
        }
        if self.tau_lc < 0.0 || (self.tau_lc > 0.0 && self.tau_lc < TAU_LC_MIN) {
            return Err(format!(
                "tau_lc = {} s must be 0 (no lag) or >= {} s",
                self.tau_lc, TAU_LC_MIN
            ));
        }
        if self.max_step < MAX_STEP_MIN {
            return Err(format!(
                "max_step = {} s must be >= {} s",
                self.max_step, MAX_STEP_MIN
            ));
        }
        // RK4 accuracy/stability: keep max_step * (fastest web-spring
        // frequency) <= 1 (RK4 is stable up to about 2.8).
        let wn = self.spring_frequency_bound();
        if self.max_step * wn > 1.0 {
            return Err(format!(
                "max_step = {} s must be <= 1/omega_n = {:.6e} s (omega_n = {:.4} rad/s, fastest tension mode)",
                self.max_step,
                1.0 / wn,
                wn
            ));
        }
        Ok(())
    }

    /// Coefficient `π ρ w / 2` of the wound-web inertia [kg/m²].
    #[inline]
    fn wound_coeff(&self) -> f64 {
        0.5 * PI * self.rho * self.w
    }

    /// Unwind roll inertia `J_u(R) = J_fix_u + (π ρ w / 2)(R⁴ − R_core⁴)` [kg·m²].
    #[inline]
    pub fn inertia_u(&self, R: f64) -> f64 {
        self.J_fix_u + self.wound_coeff() * (pow4(R) - pow4(self.R_core))
    }

    /// Rewind roll inertia `J_r(R) = J_fix_r + (π ρ w / 2)(R⁴ − R_core⁴)` [kg·m²].
    #[inline]
    pub fn inertia_r(&self, R: f64) -> f64 {
        self.J_fix_r + self.wound_coeff() * (pow4(R) - pow4(self.R_core))
    }

    /// The fixed (motor + hub) inertia that gives a total `J_total` at radius `R`.
    pub fn fixed_inertia_for(&self, J_total: f64, R: f64) -> f64 {
        J_total - self.wound_coeff() * (pow4(R) - pow4(self.R_core))
    }

    /// Upper bound [rad/s] of the undamped web-spring frequency
    /// `sqrt(K (R_u²/J_u + R_r²/J_r))` over all reachable radii
    /// (unwind in `[R_core, R_u0]`, rewind in `[R_r0, ∞)`).
    pub fn spring_frequency_bound(&self) -> f64 {
        let c = self.wound_coeff();
        let rc4 = pow4(self.R_core);
        // R²/(J0 + c R⁴), J0 = J_fix − c R_core⁴, peaks at R⁴ = J0/c.
        let ratio_max = |J_fix: f64, r_lo: f64, r_hi: f64| -> f64 {
            let j0 = J_fix - c * rc4;
            let f = |r: f64| r * r / (j0 + c * pow4(r));
            let mut m = f(r_lo).max(if r_hi.is_finite() { f(r_hi) } else { 0.0 });
            if j0 > 0.0 && c > 0.0 {
                let r_star = (j0 / c).sqrt().sqrt();
                if r_star > r_lo && r_star < r_hi {
                    m = m.max(f(r_star));
                }
            } else if c <= 0.0 && r_hi.is_infinite() {
                m = f64::INFINITY;
            }
            m
        };
        let ru = ratio_max(self.J_fix_u, self.R_core, self.R_u0);
        let rr = ratio_max(self.J_fix_r, self.R_r0, f64::INFINITY);
        (self.K * (ru + rr)).sqrt()
    }

    /// Mass of the web wound on the unwind roll at `R_u0` [kg].
    pub fn unwind_web_mass(&self) -> f64 {
        self.rho * self.w * PI * (self.R_u0 * self.R_u0 - self.R_core * self.R_core)
    }
}

#[inline(always)]
fn pow4(x: f64) -> f64 {
    let x2 = x * x;
    x2 * x2
}

/// The Karnopp stick test: a roll inside the speed window with external
/// torque `t_ext` is held by static friction `c_s` iff `|t_ext| <= c_s`.
///
/// The comparison carries a tiny slack, `c_s (1 + 1e-12) + 1e-15 N·m`, because
/// the paper's initial condition (MODEL.md §5) puts the unwind exactly on the
/// verge of slip, `R_u0 t(0) − K_u u_u(0) = C_s`, with `u_u(0)` computed by
/// other code (the controller) from the same numbers in a different order.
/// The two sides then differ by a few ulps, and without the slack the roll
/// would randomly break away (and the E1 plateau would be lost) depending on
/// rounding. The slack is far below any physically meaningful torque.
#[inline]
pub fn is_stuck_torque(t_ext: f64, c_s: f64) -> bool {
    t_ext.abs() <= c_s * (1.0 + STICK_REL_TOL) + STICK_ABS_TOL
}

/// Plant state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantState {
    /// Web tension [N], never negative.
    pub tension: f64,
    /// Unwind roll speed [rad/s].
    pub omega_u: f64,
    /// Rewind roll speed [rad/s].
    pub omega_r: f64,
    /// Unwind roll angle since start [rad].
    pub theta_u: f64,
    /// Rewind roll angle since start [rad].
    pub theta_r: f64,
    /// Load-cell lag state [N]; equals `tension` when `tau_lc = 0`.
    pub tension_lc: f64,
}

impl PlantState {
    /// Rolls at rest, angles 0, tension (and load cell) `tension`.
    pub fn at_rest(tension: f64) -> PlantState {
        PlantState {
            tension,
            omega_u: 0.0,
            omega_r: 0.0,
            theta_u: 0.0,
            theta_r: 0.0,
            tension_lc: tension,
        }
    }

    #[inline(always)]
    fn to_array(self) -> [f64; 6] {
        [
            self.tension,
            self.omega_u,
            self.omega_r,
            self.theta_u,
            self.theta_r,
            self.tension_lc,
        ]
    }

    #[inline(always)]
    fn from_array(a: [f64; 6]) -> PlantState {
        PlantState {
            tension: a[0],
            omega_u: a[1],
            omega_r: a[2],
            theta_u: a[3],
            theta_r: a[4],
            tension_lc: a[5],
        }
    }

    /// `true` when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}

/// What the plant shows to the outside (the WebPlant FMU outputs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantOutputs {
    pub omega_u: f64,
    pub omega_r: f64,
    pub theta_u: f64,
    pub theta_r: f64,
    /// Load-cell reading [N] (the lag state when `tau_lc > 0`).
    pub tension: f64,
    pub v_u: f64,
    pub v_r: f64,
    pub R_u: f64,
    pub R_r: f64,
}

/// Errors of the plant integration.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantError {
    /// The unwind roll ran out of web: `R_u <= R_core`. `time_hint` is the
    /// time [s] from the start of the failing `advance` call to the start of
    /// the sub-step in which it happened (0 from `derivatives`).
    UnwindCoreReached { time_hint: f64, radius: f64 },
    /// The rewind roll turned backwards more than one turn past its core: `R_r0 + h θ_r/2π < R_core − h`.
    RewindCoreReached { time_hint: f64, radius: f64 },
    /// A NaN/infinite input, or the state stopped being finite.
    NonFinite(String),
    /// A bad argument, e.g. a negative step size.
    InvalidArgument(String),
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::UnwindCoreReached { time_hint, radius } => write!(
                f,
                "unwind roll reached its core: R_u = {radius} m <= R_core ({time_hint} s into the step)"
            ),
            PlantError::RewindCoreReached { time_hint, radius } => write!(
                f,
                "rewind roll turned back more than one turn past its core: R_r0 + h theta_r/2pi = {radius} m < R_core - h ({time_hint} s into the step)"
            ),
            PlantError::NonFinite(s) => write!(f, "non-finite value: {s}"),
            PlantError::InvalidArgument(s) => write!(f, "invalid argument: {s}"),
        }
    }
}

impl std::error::Error for PlantError {}

/// The plant: parameters plus state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plant {
    pub params: PlantParams,
    pub state: PlantState,
}

/// Per-roll friction data used by the RHS.
struct Roll {
    b: f64,
    c: f64,
    c_s: f64,
}

/// Acceleration of one roll under Karnopp friction. `frozen` is the sign of
/// the kinetic friction fixed for a whole sub-step (a roll that started the
/// sub-step sliding), `None` for the instantaneous Karnopp rule.
#[inline(always)]
fn roll_accel(j: f64, omega: f64, t_ext: f64, roll: &Roll, eps: f64, frozen: Option<f64>) -> f64 {
    let sgn = match frozen {
        Some(sg) => sg,
        None => {
            if omega.abs() < eps {
                if is_stuck_torque(t_ext, roll.c_s) {
                    return 0.0; // stuck: static friction balances t_ext
                }
                t_ext.signum()
            } else {
                omega.signum()
            }
        }
    };
    (t_ext - roll.b * omega - roll.c * sgn) / j
}

/// Friction sign to freeze over a sub-step starting at speed `omega`.
#[inline(always)]
fn frozen_sign(omega: f64, eps: f64) -> Option<f64> {
    if omega.abs() >= eps {
        Some(omega.signum())
    } else {
        None
    }
}

impl Plant {
    /// Validated plant; rolls at rest, angles 0, tension `tension_0`
    /// (0 without web).
    pub fn new(params: PlantParams) -> Result<Plant, String> {
        params.validate()?;
        let t0 = if params.web_attached { params.tension_0 } else { 0.0 };
        Ok(Plant {
            params,
            state: PlantState::at_rest(t0),
        })
    }

    /// Put the plant back to its initial state.
    pub fn reset(&mut self) {
        let t0 = if self.params.web_attached { self.params.tension_0 } else { 0.0 };
        self.state = PlantState::at_rest(t0);
    }

    /// Unwind radius of a state, (29). Constant `R_u0` without web.
    #[inline]
    pub fn radius_u_of(&self, s: &PlantState) -> f64 {
        if self.params.web_attached {
            self.params.R_u0 - self.params.h * s.theta_u / (2.0 * PI)
        } else {
            self.params.R_u0
        }
    }

    /// Rewind radius of a state, (30). Constant `R_r0` without web.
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
        if self.params.web_attached {
            self.params.R_r0 + self.params.h * s.theta_r / (2.0 * PI)
        } else {
            self.params.R_r0
        }
    }

    /// Current unwind radius [m], (29).
    pub fn radius_u(&self) -> f64 {
        self.radius_u_of(&self.state)
    }

    /// Current rewind radius [m], (30).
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

    /// Tension acting on the rolls in state `s` (clipped at 0; 0 without web).
    #[inline(always)]
    fn effective_tension(&self, s: &PlantState) -> f64 {
        if self.params.web_attached {
            s.tension.max(0.0)
        } else {
            0.0
        }
    }

    /// Radii of `s`, or the core error.
    #[inline(always)]
    fn checked_radii(&self, s: &PlantState) -> Result<(f64, f64), PlantError> {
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

    /// External (non-friction) torques `(T_ext_u, T_ext_r)` [N·m] on the
    /// unwind and rewind rolls in state `s`, positive in each roll's forward
    /// direction: `T_ext_u = R_u t − K_u u_u − W_u e_u sin(θ_u + φ_u)`,
    /// `T_ext_r = K_r u_r − R_r t`. A roll at rest is stuck iff
    /// [`is_stuck_torque`]`(T_ext, C_s)`.
    pub fn external_torques(&self, s: &PlantState, u_u: f64, u_r: f64) -> (f64, f64) {
        let R_u = self.radius_u_of(s);
        let R_r = self.radius_r_of(s);
        self.ext_torques_at(s, R_u, R_r, u_u, u_r)
    }

    #[inline(always)]
    fn ext_torques_at(&self, s: &PlantState, R_u: f64, R_r: f64, u_u: f64, u_r: f64) -> (f64, f64) {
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

    /// Right-hand side of (1)-(5): d/dt of
    /// `(tension, omega_u, omega_r, theta_u, theta_r, tension_lc)`.
    ///
    /// * Karnopp friction per roll: with `T_ext` the external torque (see
    ///   [`Plant::external_torques`]), if `|ω| < omega_eps` and
    ///   `|T_ext| <= C_s` (with the rounding slack of [`is_stuck_torque`]) the
    ///   roll is stuck, `dω/dt = 0`; otherwise friction is `b ω + C sgn(ω)`,
    ///   `sgn` taken from `T_ext` while `|ω| < omega_eps`.
    /// * Slack web: the rolls see `max(t, 0)`; when `t <= 0` and the web
    ///   would shorten further, `dt/dt = 0`.
    /// * Load cell: `(t − t_lc)/tau_lc`, or `dt/dt` when `tau_lc = 0`.
    ///
    /// Inputs are not checked here (see [`Plant::advance`]); a state past the
    /// unwind core gives [`PlantError::UnwindCoreReached`].
    pub fn derivatives(&self, s: &PlantState, u_u: f64, u_r: f64) -> Result<[f64; 6], PlantError> {
        self.rhs(s, u_u, u_r, None, None)
    }

    /// [`Plant::derivatives`] with optionally frozen friction signs.
    #[inline(always)]
    fn rhs(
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
        let J_u = p.inertia_u(R_u);
        let J_r = p.inertia_r(R_r);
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
        let dlc = if p.tau_lc > 0.0 {
            (self.effective_tension(s) - s.tension_lc) / p.tau_lc
        } else {
            dt
        };
        Ok([dt, dwu, dwr, s.omega_u, s.omega_r, dlc])
    }

    /// Number of equal RK4 sub-steps `advance(.., h)` takes (at most `max_step`, and `tau_lc`
    /// with a load-cell lag), or an error past [`MAX_SUBSTEPS_PER_CALL`].
    pub fn substeps(&self, h: f64) -> Result<u64, PlantError> {
        let p = &self.params;
        let mut hmax = p.max_step;
        if p.tau_lc > 0.0 && p.tau_lc < hmax {
            hmax = p.tau_lc;
        }
        let n = (h / hmax * (1.0 - 1e-9)).ceil().max(1.0);
        if n.is_nan() || n > MAX_SUBSTEPS_PER_CALL {
            return Err(PlantError::InvalidArgument(format!(
                "step size h = {h} s needs {n:.3e} sub-steps of max_step = {hmax} s; at most {MAX_SUBSTEPS_PER_CALL:.0e} per call \
                 (about a second of work), so split the step"
            )));
        }
        Ok(n as u64)
    }

    /// Advance by `h` [s] with the inputs held, in `n = ceil(h / max_step)`
    /// equal RK4 sub-steps (a ratio within 1e-9 of an integer counts as that
    /// integer, so 1 ms / 0.25 ms gives exactly 4 sub-steps; with
    /// `tau_lc > 0` the sub-step is also kept `<= tau_lc`).
    ///
    /// After each sub-step: the tension is clipped at 0; a roll that is in the
    /// stick window, or that crossed zero speed within the sub-step, and whose
    /// external torque is within static friction, is set to exactly `ω = 0`.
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
            return Err(PlantError::InvalidArgument(format!(
                "step size h = {h} s must be finite and >= 0"
            )));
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
            s = self
                .substep(&s, u_u, u_r, dt)
                .map_err(|e| with_time(e, i as f64 * dt))?;
        }
        self.state = s;
        Ok(())
    }

    /// One RK4 step of length `dt` plus the post-step stick/slack rules.
    #[inline]
    fn substep(&self, s0: &PlantState, u_u: f64, u_r: f64, dt: f64) -> Result<PlantState, PlantError> {
        let p = &self.params;
        let x0 = s0.to_array();
        // A roll sliding at the start keeps its friction sign for the whole
        // sub-step, so the RHS is smooth within it; a zero crossing is then
        // an event handled after the step (below). Without this, RK4 stages
        // on both sides of ω = 0 can cancel and park a decelerating roll at a
        // small non-zero speed.
        let sg_u = frozen_sign(s0.omega_u, p.omega_eps);
        let sg_r = frozen_sign(s0.omega_r, p.omega_eps);
        let k1 = self.rhs(s0, u_u, u_r, sg_u, sg_r)?;
        let k2 = self.rhs(&PlantState::from_array(axpy(&x0, 0.5 * dt, &k1)), u_u, u_r, sg_u, sg_r)?;
        let k3 = self.rhs(&PlantState::from_array(axpy(&x0, 0.5 * dt, &k2)), u_u, u_r, sg_u, sg_r)?;
        let k4 = self.rhs(&PlantState::from_array(axpy(&x0, dt, &k3)), u_u, u_r, sg_u, sg_r)?;
        let mut x = [0.0; 6];
        let c = dt / 6.0;
        for i in 0..6 {
            x[i] = x0[i] + c * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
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

/// Speed of a roll after a sub-step: a roll that slid with friction sign
/// `sg` and reached or crossed zero speed is stopped at exactly 0 (the
/// crossing is an event at the sub-step boundary; the next sub-step decides
/// from the torque whether it stays stuck or breaks away the other way); a
/// roll inside the stick window whose external torque is within static
/// friction is set to exactly 0.
#[inline(always)]
fn post_step_speed(omega: f64, sg: Option<f64>, t_ext: f64, c_s: f64, eps: f64) -> f64 {
    if let Some(sg) = sg {
        if omega * sg <= 0.0 {
            return 0.0;
        }
    }
    if omega.abs() < eps && is_stuck_torque(t_ext, c_s) {
        0.0
    } else {
        omega
    }
}

#[inline(always)]
fn axpy(x: &[f64; 6], a: f64, k: &[f64; 6]) -> [f64; 6] {
    let mut y = [0.0; 6];
    for i in 0..6 {
        y[i] = x[i] + a * k[i];
    }
    y
}

fn with_time(e: PlantError, t: f64) -> PlantError {
    match e {
        PlantError::UnwindCoreReached { radius, .. } => PlantError::UnwindCoreReached { time_hint: t, radius },
        PlantError::RewindCoreReached { radius, .. } => PlantError::RewindCoreReached { time_hint: t, radius },
        other => other,
    }
}
