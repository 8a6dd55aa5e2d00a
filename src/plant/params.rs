//! The plant's parameters (one table, docs/model.md §4) and the roll quantities derived from
//! them: inertia `J(R)`, the fastest web-spring frequency, the unwind web mass.

use crate::param_table;
use crate::params::Bound::*;
use crate::params::ParamSet;
use crate::G0;
use std::f64::consts::PI;

// Defaults of docs/model.md §4, as constant expressions (the table is a `const`).
const L0: f64 = 0.3;
const K0: f64 = 9468.5;
const H0: f64 = 40e-6;
const RHO0: f64 = 1390.0;
/// Web width from E·A = K·L with E = 4 GPa (only the roll inertia uses it).
const W0: f64 = K0 * L0 / (4.0e9 * H0);
const RU0: f64 = 0.035;
const RCORE: f64 = 0.0125;
/// Unwind roll inertia at `R_u0` from which the default `J_fix` is derived:
/// 7.5e-5 kg·m·s² (paper units) = 7.3550e-4 kg·m², i.e. `J/b = τ_ol = 1.5 s`.
pub const J_U0_DEFAULT: f64 = 7.5e-5 * G0;
const JFIX0: f64 = J_U0_DEFAULT - 0.5 * PI * RHO0 * W0 * (RU0 * RU0 * RU0 * RU0 - RCORE * RCORE * RCORE * RCORE);
/// Default roll weight: the web wound on the full unwind roll.
const WU0: f64 = RHO0 * W0 * PI * (RU0 * RU0 - RCORE * RCORE) * G0;
/// Coulomb friction of the rig: 3.5e-3 kgf·m = 0.034323 N·m (C/R_u0 = 0.1 kgf).
const C0: f64 = 3.5e-3 * G0;
/// Bearing friction of the rig: 5.0e-5 kgf·m·s = 4.9033e-4 N·m·s/rad.
const B0: f64 = 5.0e-5 * G0;
/// Motor torque constant: 0.01 kgf·m/V = 0.0980665 N·m/V.
const KM0: f64 = 0.01 * G0;

/// Default largest RK4 sub-step \[s\]; 1 ms controller samples are exactly 4 sub-steps.
/// Measured on the 10 s start-up under a 1 ms load-cell PI loop (`report_convergence_table`),
/// the largest tension change on halving the step, relative to max(|t|, 4.9 N), is 1.5e-6 at
/// 1 ms, 9.4e-8 at 0.5 ms, 5.9e-9 at 0.25 ms (RK4's fourth order); 0.25 ms keeps a margin of
/// more than 100 below 1e-6 for stiffer webs or faster speeds.
pub const MAX_STEP_DEFAULT: f64 = 2.5e-4;
/// Smallest accepted `max_step` \[s\] (guards against absurd run times).
pub const MAX_STEP_MIN: f64 = 1e-7;
/// Smallest accepted non-zero `tau_lc` \[s\].
pub const TAU_LC_MIN: f64 = 1e-6;

param_table! {
    /// Plant parameters, SI units. Defaults: docs/model.md §4. The order is the FMU's
    /// value-reference order.
    pub struct PlantParams {
        tension_0: f64 = 0.5 * G0, "N", NonNegative, Fixed, "Initial web tension, rolls at rest", display "kgf";
        L: f64 = L0, "m", Positive, Fixed, "Total free web length between the rolls";
        K: f64 = K0, "N/m", Positive, Fixed, "Web spring constant (K L = E A)";
        R_u0: f64 = RU0, "m", Positive, Fixed, "Initial unwind roll radius";
        R_r0: f64 = RCORE, "m", Positive, Fixed, "Initial rewind roll radius";
        R_core: f64 = RCORE, "m", Positive, Fixed, "Core radius of both rolls";
        h: f64 = H0, "m", Positive, Fixed, "Web thickness";
        rho: f64 = RHO0, "kg/m3", Positive, Fixed, "Web density (roll inertia only)";
        w: f64 = W0, "m", Positive, Fixed, "Web width (roll inertia only)";
        J_fix_u: f64 = JFIX0, "kg.m2", Positive, Fixed, "Unwind motor + hub inertia (without web)";
        J_fix_r: f64 = JFIX0, "kg.m2", Positive, Fixed, "Rewind motor + hub inertia (without web)";
        b_u: f64 = B0, "N.m.s/rad", NonNegative, Tunable, "Unwind bearing (viscous) friction coefficient";
        b_r: f64 = B0, "N.m.s/rad", NonNegative, Tunable, "Rewind bearing (viscous) friction coefficient";
        C_u: f64 = C0, "N.m", NonNegative, Tunable, "Unwind Coulomb friction torque";
        C_r: f64 = C0, "N.m", NonNegative, Tunable, "Rewind Coulomb friction torque";
        C_su: f64 = C0, "N.m", NonNegative, Tunable, "Unwind static (breakaway) friction torque, >= C_u";
        C_sr: f64 = C0, "N.m", NonNegative, Tunable, "Rewind static (breakaway) friction torque, >= C_r";
        K_u: f64 = KM0, "N.m/V", Positive, Tunable, "Unwind motor torque constant";
        K_r: f64 = KM0, "N.m/V", Positive, Tunable, "Rewind motor torque constant";
        W_u: f64 = WU0, "N", NonNegative, Fixed, "Weight of the unwind roll (eccentricity torque)";
        e_u: f64 = 0.0, "m", NonNegative, Tunable, "Eccentricity of the unwind roll";
        phi_u: f64 = 0.0, "rad", Any, Fixed, "Initial angle of the eccentricity";
        omega_eps: f64 = 1e-4, "rad/s", Positive, Fixed, "Karnopp stick window: |omega| below it counts as at rest";
        max_step: f64 = MAX_STEP_DEFAULT, "s", AtLeast(MAX_STEP_MIN), Fixed, "Largest internal RK4 sub-step";
        tau_lc: f64 = 0.0, "s", NonNegative, Fixed, "Load-cell first-order lag time constant (0: ideal load cell)";
        noise_lc: f64 = 0.0, "N", NonNegative, Fixed, "Load-cell noise: standard deviation of white Gaussian noise added to tension, one draw per communication step (0: off)";
        noise_seed: i32 = 1, "", Range(0.0, i32::MAX as f64), Fixed, "Seed of the load-cell noise (same seed, same noise)";
        web_attached: bool = true, "", Any, Fixed, "false detaches the web: rolls run alone (friction identification)";
    }
}

impl PlantParams {
    /// Checks every parameter: the bound of each (table) and the conditions between them.
    /// The error lists every violation, each naming the parameter and the bound.
    pub fn validate(&self) -> Result<(), String> {
        let mut e = self.bound_errors();
        if !e.is_empty() {
            return Err(e.join("; "));
        }
        if self.R_u0 <= self.R_core {
            e.push(format!("R_u0 = {} m must be > R_core = {} m", self.R_u0, self.R_core));
        }
        if self.R_r0 < self.R_core {
            e.push(format!("R_r0 = {} m must be >= R_core = {} m", self.R_r0, self.R_core));
        }
        // A static torque below the Coulomb torque is not physical and makes the Karnopp
        // model chatter at rest (a roll released with C_s < |T_ext| < C would be driven
        // backwards by its own friction).
        if self.C_su < self.C_u {
            e.push(format!(
                "C_su = {} N.m must be >= C_u = {} N.m (static friction at least Coulomb friction)",
                self.C_su, self.C_u
            ));
        }
        if self.C_sr < self.C_r {
            e.push(format!(
                "C_sr = {} N.m must be >= C_r = {} N.m (static friction at least Coulomb friction)",
                self.C_sr, self.C_r
            ));
        }
        if self.tau_lc > 0.0 && self.tau_lc < TAU_LC_MIN {
            e.push(format!("tau_lc = {} s must be 0 (no lag) or >= {TAU_LC_MIN} s", self.tau_lc));
        }
        // RK4 accuracy/stability: keep max_step * (fastest web-spring frequency) <= 1 (RK4 is
        // stable up to about 2.8).
        let wn = self.spring_frequency_bound();
        if self.max_step * wn > 1.0 {
            e.push(format!(
                "max_step = {} s must be <= 1/omega_n = {:.6e} s (omega_n = {:.4} rad/s, fastest tension mode)",
                self.max_step,
                1.0 / wn,
                wn
            ));
        }
        if e.is_empty() {
            Ok(())
        } else {
            Err(e.join("; "))
        }
    }

    /// Coefficient `π ρ w / 2` of the wound-web inertia \[kg/m²\].
    #[inline]
    pub(crate) fn wound_coeff(&self) -> f64 {
        0.5 * PI * self.rho * self.w
    }

    /// Unwind roll inertia `J_u(R) = J_fix_u + (π ρ w / 2)(R⁴ − R_core⁴)` \[kg·m²\].
    #[inline]
    pub fn inertia_u(&self, R: f64) -> f64 {
        self.J_fix_u + self.wound_coeff() * (pow4(R) - pow4(self.R_core))
    }

    /// Rewind roll inertia `J_r(R) = J_fix_r + (π ρ w / 2)(R⁴ − R_core⁴)` \[kg·m²\].
    #[inline]
    pub fn inertia_r(&self, R: f64) -> f64 {
        self.J_fix_r + self.wound_coeff() * (pow4(R) - pow4(self.R_core))
    }

    /// The fixed (motor + hub) inertia that gives a total `J_total` at radius `R`.
    pub fn fixed_inertia_for(&self, J_total: f64, R: f64) -> f64 {
        J_total - self.wound_coeff() * (pow4(R) - pow4(self.R_core))
    }

    /// Upper bound \[rad/s\] of the undamped web-spring frequency `sqrt(K (R_u²/J_u + R_r²/J_r))`
    /// over all reachable radii (unwind in `[R_core, R_u0]`, rewind in `[R_r0, ∞)`).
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

    /// Mass of the web wound on the unwind roll at `R_u0` \[kg\].
    pub fn unwind_web_mass(&self) -> f64 {
        self.rho * self.w * PI * (self.R_u0 * self.R_u0 - self.R_core * self.R_core)
    }
}

#[inline(always)]
pub(crate) fn pow4(x: f64) -> f64 {
    let x2 = x * x;
    x2 * x2
}
