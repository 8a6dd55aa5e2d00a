//! The controller's parameters (one table, docs/model.md §2-§4) and the components they
//! describe.

use super::{FrictionTuning, PiObserver, RadiusEstimator, SongEstimator, SpeedProfile};
use crate::param_table;
use crate::params::Bound::*;
use crate::params::{ParamSet, ParamType, Scalar};
use crate::G0;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Observer time constant of the paper's design, `τ_o = τ_ol / 10` \[s\] (docs/model.md §2).
pub const TAU_O: f64 = 0.15;
/// Observer damping ζ of the paper's design.
pub const ZETA_O: f64 = 1.0;
/// Ratio `a = τ_o / T_f` of the paper's design.
pub const A_O: f64 = 10.0;
/// Bearing friction of the rig, `b_u = b_r` \[N m s/rad\] (5.0e-5 kgf m s).
pub const B_FRICTION: f64 = 5.0e-5 * G0;
/// Coulomb friction of the rig, `C_u = C_r` \[N m\] (3.5e-3 kgf m).
pub const C_FRICTION: f64 = 3.5e-3 * G0;

const RU0: f64 = 0.035;
const RCORE: f64 = 0.0125;
const H0: f64 = 40e-6;
const RHO0: f64 = 1390.0;
/// Web width from E·A = K·L = 2840.5 N with E = 4 GPa.
const W0: f64 = 2840.5 / (4.0e9 * H0);
/// `J_u(R_u0) = τ_ol b = 1.5 s · 5.0e-5 kgf m s = 7.5e-5 kgf m s² = 7.3550e-4 kg m²`.
const JU0: f64 = 7.5e-5 * G0;
const JFIX0: f64 = JU0 - 0.5 * PI * RHO0 * W0 * (RU0 * RU0 * RU0 * RU0 - RCORE * RCORE * RCORE * RCORE);
const T_REF0: f64 = 0.5 * G0;

// Friction adaptation defaults: the rounded result of `webtension design` for the default line
// (crates/design/src/adaptation.rs says why each is what it is; a test checks they agree).
/// Regressor filter: 20 samples of T_s (forward Euler within a few %), well below τ_o = 150 ms.
pub const ADAPT_TAU: f64 = 0.02;
/// Equation error: 1 % of the friction torque at the operating speed.
pub const ADAPT_SIGMA: f64 = 8e-4;
/// Bearing friction drifts by a tenth of itself in 100 s.
pub const ADAPT_DRIFT_B: f64 = 5e-6;
/// Coulomb friction is followed with a time constant of 0.2 s at steady speed.
pub const ADAPT_DRIFT_C: f64 = 2.7e-3;
/// Prior: b within about twice the rig's value.
pub const ADAPT_SD_B0: f64 = 2.0 * B_FRICTION;
/// Prior: C within about twice the rig's value.
pub const ADAPT_SD_C0: f64 = 2.0 * C_FRICTION;
/// Excitation threshold: between the start-up ramp's and the steady speed's (geometric mean).
pub const ADAPT_EXCITATION: f64 = 0.07;
/// A roll slides above 1 % of the unwind speed at the operating point.
pub const ADAPT_OMEGA_MIN: f64 = 1.0;

/// Which tension the tension PI law feeds back.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Feedback {
    /// The unified PI observer of Figs. 2-4 (Fig. 6).
    PiObserver = 1,
    /// Song's formula (9), (10).
    Song = 2,
    /// The load cell (classical controller, Fig. 5); the PI observer still runs for monitoring.
    LoadCell = 3,
}

impl TryFrom<i32> for Feedback {
    type Error = String;
    fn try_from(v: i32) -> Result<Self, String> {
        match v {
            1 => Ok(Feedback::PiObserver),
            2 => Ok(Feedback::Song),
            3 => Ok(Feedback::LoadCell),
            _ => Err(format!("feedback = {v} is not one of 1 (PI observer), 2 (Song's formula), 3 (load cell)")),
        }
    }
}

impl From<Feedback> for i32 {
    fn from(f: Feedback) -> i32 {
        f as i32
    }
}

impl ParamType for Feedback {
    fn to_scalar(&self) -> Scalar {
        Scalar::Integer(*self as i32)
    }
    fn from_scalar(value: Scalar, name: &str) -> Result<Self, String> {
        Feedback::try_from(i32::from_scalar(value, name)?)
    }
}

/// The tension set point of the paper's start-up \[N\] (0.5 kgf).
pub const TENSION_REF_DEFAULT: f64 = T_REF0;

param_table! {
    /// Controller parameters, SI units. Defaults: docs/model.md §4, Case 4 (the proposed
    /// controller). The order is the FMU's value-reference order.
    pub struct ControllerParams {
        feedback: Feedback = Feedback::PiObserver, "", Range(1.0, 3.0), Fixed, "Tension feedback: 1 PI observer (Figs. 2-4), 2 Song's formula, 3 load cell (Fig. 5)";
        inertia_compensation: bool = true, "", Any, Fixed, "gamma of the PI observer: add the filtered inertia torque to the estimate";
        b_hat: f64 = B_FRICTION, "N.m.s/rad", NonNegative, Tunable, "Bearing friction coefficient used by the observer";
        C_hat: f64 = C_FRICTION, "N.m", NonNegative, Tunable, "Coulomb friction torque used by the observer";
        sample_period: f64 = 1e-3, "s", Positive, Fixed, "Controller sample time T_s";
        K_pt: f64 = 0.04413, "V/N", NonNegative, Tunable, "Tension PI proportional gain";
        K_it: f64 = 0.5019, "V/(N.s)", NonNegative, Tunable, "Tension PI integral gain";
        K_ps: f64 = 0.3686, "V.s/rad", NonNegative, Tunable, "Speed PI proportional gain";
        K_is: f64 = 2.580, "V/rad", NonNegative, Tunable, "Speed PI integral gain";
        K_po: f64 = 2.0 * JU0 / TAU_O, "N.m.s/rad", Positive, Tunable, "Observer proportional gain (2 J/tau_o)";
        K_io: f64 = JU0 / (TAU_O * TAU_O), "N.m/rad", Positive, Tunable, "Observer integral gain (J/(zeta tau_o)^2)";
        T_f: f64 = TAU_O / A_O, "s", Positive, Tunable, "Filtered inertia block time constant (tau_o/a)";
        omega_f: f64 = 66.7, "rad/s", Positive, Tunable, "Song's filter natural frequency";
        zeta_f: f64 = 1.0, "1", Positive, Tunable, "Song's filter damping ratio";
        R_u0: f64 = RU0, "m", Positive, Fixed, "Controller's initial unwind radius";
        R_r0: f64 = RCORE, "m", Positive, Fixed, "Controller's initial rewind radius";
        h: f64 = H0, "m", NonNegative, Fixed, "Controller's web thickness";
        R_core: f64 = RCORE, "m", Positive, Fixed, "Controller's core radius";
        J_fix_u: f64 = JFIX0, "kg.m2", Positive, Fixed, "Controller's unwind motor + hub inertia";
        rho: f64 = RHO0, "kg/m3", NonNegative, Fixed, "Controller's web density";
        w: f64 = W0, "m", NonNegative, Fixed, "Controller's web width";
        K_u: f64 = 0.01 * G0, "N.m/V", Positive, Fixed, "Controller's unwind torque constant";
        K_r: f64 = 0.01 * G0, "N.m/V", Positive, Fixed, "Controller's rewind torque constant";
        u_max: f64 = 10.0, "V", Positive, Tunable, "Drive voltage limit (both drives, anti-windup)";
        t_hold: f64 = 2.0, "s", NonNegative, Fixed, "Speed profile: time at rest before the ramp";
        accel: f64 = 0.7, "m/s2", NonNegative, Tunable, "Speed profile: surface acceleration of the ramp";
        v_final: f64 = 3.5, "m/s", NonNegative, Tunable, "Speed profile: final surface speed";
        friction_adaptation: bool = false, "", Any, Fixed, "Case 5: identify b and C online (no load cell) and use the estimates in the observer, starting from b_hat, C_hat";
        J_fix_r: f64 = JFIX0, "kg.m2", Positive, Fixed, "Controller's rewind motor + hub inertia (friction adaptation only)";
        adapt_tau: f64 = ADAPT_TAU, "s", Positive, Fixed, "Friction adaptation: regressor filter time constant";
        adapt_sigma: f64 = ADAPT_SIGMA, "N.m", Positive, Fixed, "Friction adaptation: standard deviation of the regression's equation error";
        adapt_drift_b: f64 = ADAPT_DRIFT_B, "N.m.s/rad", NonNegative, Fixed, "Friction adaptation: drift of b per square root of a second";
        adapt_drift_C: f64 = ADAPT_DRIFT_C, "N.m", NonNegative, Fixed, "Friction adaptation: drift of C per square root of a second";
        adapt_sd_b0: f64 = ADAPT_SD_B0, "N.m.s/rad", Positive, Fixed, "Friction adaptation: prior standard deviation of b about b_hat";
        adapt_sd_C0: f64 = ADAPT_SD_C0, "N.m", Positive, Fixed, "Friction adaptation: prior standard deviation of C about C_hat";
        adapt_omega_min: f64 = ADAPT_OMEGA_MIN, "rad/s", Positive, Fixed, "Friction adaptation: a roll slides (and its data count) above this speed";
        adapt_excitation: f64 = ADAPT_EXCITATION, "1", Positive, Fixed, "Friction adaptation: b and C are separated while the speed regressor changes by this fraction within 50 adapt_tau";
        speed_ref_external: bool = false, "", Any, Fixed, "Speed reference from the input speed_ref (the line's speed master) instead of the start-up profile t_hold, accel, v_final";
    }
}

impl ControllerParams {
    /// Paper's Case 1-4 observer settings (`case` 1..=4) on top of the defaults, with the
    /// rig's friction `B_FRICTION`, `C_FRICTION` as b̂, Ĉ where a case uses them; Case 5 is
    /// Case 4 with `b̂ = Ĉ = 0` and the friction identified online (docs/model.md §6).
    pub fn case(case: u8) -> Result<ControllerParams, String> {
        let mut p = ControllerParams::default();
        let (g, b, c) = match case {
            1 => (false, 0.0, 0.0),
            2 => (false, 0.0, C_FRICTION),
            3 => (false, B_FRICTION, C_FRICTION),
            4 => (true, B_FRICTION, C_FRICTION),
            5 => (true, 0.0, 0.0),
            _ => return Err(format!("case = {case} must be 1, 2, 3, 4 or 5")),
        };
        p.inertia_compensation = g;
        p.b_hat = b;
        p.C_hat = c;
        p.friction_adaptation = case == 5;
        Ok(p)
    }

    /// The online radius / inertia estimator these parameters describe.
    pub fn radius_estimator(&self) -> RadiusEstimator {
        RadiusEstimator {
            R_u0: self.R_u0,
            R_r0: self.R_r0,
            h: self.h,
            R_core: self.R_core,
            J_fix_u: self.J_fix_u,
            J_fix_r: self.J_fix_r,
            rho: self.rho,
            w: self.w,
        }
    }

    /// The PI observer (zero state) these parameters describe.
    pub fn pi_observer(&self) -> PiObserver {
        PiObserver::new(self.K_po, self.K_io, self.T_f, self.inertia_compensation, self.b_hat, self.C_hat, self.K_u)
    }

    /// Song's estimator (zero state) these parameters describe.
    pub fn song_estimator(&self) -> SongEstimator {
        SongEstimator::new(self.omega_f, self.zeta_f, self.K_u)
    }

    /// The friction estimator's tuning.
    pub fn friction_tuning(&self) -> FrictionTuning {
        FrictionTuning {
            tau: self.adapt_tau,
            sigma: self.adapt_sigma,
            drift_b: self.adapt_drift_b,
            drift_C: self.adapt_drift_C,
            sd_b0: self.adapt_sd_b0,
            sd_C0: self.adapt_sd_C0,
            omega_min: self.adapt_omega_min,
            excitation: self.adapt_excitation,
        }
    }

    /// The speed reference these parameters describe.
    pub fn speed_profile(&self) -> SpeedProfile {
        SpeedProfile { t_hold: self.t_hold, accel: self.accel, v_final: self.v_final }
    }

    /// Checks every parameter; the error lists every violated bound, naming the parameter.
    /// Beyond each parameter's bound: the radii against the core, and a sample period for which
    /// the discretised PI observer (over the whole inertia range `Ĵ ∈ [J(R_core), J(R_u0)]`) or
    /// Song's filter is stable (spectral radius of the forward-Euler transition matrix < 1).
    pub fn validate(&self) -> Result<(), String> {
        let mut e = self.bound_errors();
        let p = self;
        if e.is_empty() {
            if p.R_u0 <= p.R_core {
                e.push(format!("R_u0 = {} m must be > R_core = {} m", p.R_u0, p.R_core));
            }
            if p.R_r0 < p.R_core {
                e.push(format!("R_r0 = {} m must be >= R_core = {} m", p.R_r0, p.R_core));
            }
        }
        if !e.is_empty() {
            return Err(e.join("; "));
        }
        // discrete stability of the observers at this sample period
        let T_s = p.sample_period;
        let radius = p.radius_estimator();
        let obs = p.pi_observer();
        let (J_lo, J_hi) = (radius.min_inertia(), radius.max_inertia());
        let n = 16;
        let mut worst: (f64, f64) = (0.0, J_hi);
        for i in 0..=n {
            let J = J_lo + (J_hi - J_lo) * i as f64 / n as f64;
            let r = obs
                .discrete_spectral_radius(T_s, J)
                .map_err(|m| format!("PI observer at sample_period = {T_s} s: {m}"))?;
            if r > worst.0 {
                worst = (r, J);
            }
        }
        if worst.0 >= 1.0 {
            e.push(format!(
                "sample_period = {T_s} s makes the discretised PI observer unstable: spectral radius \
                 of I + T_s A is {:.6} >= 1 at J_hat = {:.4e} kg m^2 (continuous poles -1/T_f = {:.4} \
                 1/s and the roots of J_hat s^2 + K_po s + K_io; forward Euler needs |1 + T_s lambda| < 1)",
                worst.0,
                worst.1,
                -1.0 / p.T_f
            ));
        }
        let song = p.song_estimator();
        let r =
            song.discrete_spectral_radius(T_s).map_err(|m| format!("Song filter at sample_period = {T_s} s: {m}"))?;
        if r >= 1.0 {
            e.push(format!(
                "sample_period = {T_s} s makes the discretised Song filter unstable: spectral radius \
                 of I + T_s A is {r:.6} >= 1 (omega_f = {} rad/s, zeta_f = {}; needs roughly \
                 sample_period < 2 zeta_f / omega_f)",
                p.omega_f, p.zeta_f
            ));
        }
        if e.is_empty() {
            Ok(())
        } else {
            Err(e.join("; "))
        }
    }
}
