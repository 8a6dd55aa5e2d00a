//! The digital tension controller of Lin (2003), MODEL.md §2-§3, as plain Rust.
//!
//! Components (each individually usable and tested):
//! * [`SpeedProfile`]: the start-up reference `V_ref(t)`;
//! * [`RadiusEstimator`]: online radii (29), (30) and `Ĵ_u = J(R̂_u)`;
//! * [`PiController`]: PI law with saturation and anti-windup (24), (25);
//! * [`PiObserver`]: the unified PI tension observer (Figs. 2-4, Cases 1-4);
//! * [`SongEstimator`]: Song's formula (9), (10).
//!
//! [`Controller`] composes them into the controller of Figs. 5 and 6. It is a sampled-data
//! controller: at each sample instant `t_k = k T_s` the caller (the FMU wrapper) calls
//! [`Controller::outputs`] with the inputs sampled at `t_k` (the outputs it returns are held by
//! the caller until `t_{k+1}`), then [`Controller::sample`] with the same inputs to advance the
//! state to `k+1`. All dynamic parts are discretised by forward Euler at the sample instants with
//! the inputs held (see the component docs for why this preserves the observers' steady states).
//!
//! Sign convention (plant eq. (1), (2)): positive `u_u` brakes the unwind roll and so raises the
//! tension; positive `u_r` winds the web on.

mod observer;
mod pi;
mod profile;
mod radius;
mod song;
#[cfg(test)]
mod tests;

pub use observer::{coulomb_sign, observer_gains, spectral_radius, PiObserver};
pub use pi::PiController;
pub use profile::SpeedProfile;
pub use radius::RadiusEstimator;
pub use song::SongEstimator;

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use crate::G0;

/// Observer time constant of the paper's design, `τ_o = τ_ol / 10` [s] (MODEL.md §2).
pub const TAU_O: f64 = 0.15;
/// Observer damping ζ of the paper's design.
pub const ZETA_O: f64 = 1.0;
/// Ratio `a = τ_o / T_f` of the paper's design.
pub const A_O: f64 = 10.0;
/// Bearing friction of the rig, `b_u = b_r` [N m s/rad] (MODEL.md §4: 5.0e-5 kgf m s).
pub const B_FRICTION: f64 = 5.0e-5 * G0;
/// Coulomb friction of the rig, `C_u = C_r` [N m] (MODEL.md §4: 3.5e-3 kgf m).
pub const C_FRICTION: f64 = 3.5e-3 * G0;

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
            _ => Err(format!(
                "feedback = {v} is not one of 1 (PI observer), 2 (Song's formula), 3 (load cell)"
            )),
        }
    }
}

impl From<Feedback> for i32 {
    fn from(f: Feedback) -> i32 {
        f as i32
    }
}

/// Controller parameters, SI units. Defaults: MODEL.md §4, Case 4 (proposed controller).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerParams {
    /// Tension feedback source.
    pub feedback: Feedback,
    /// γ of the PI observer.
    pub inertia_compensation: bool,
    /// Bearing friction used by the observer b̂ [N m s/rad].
    pub b_hat: f64,
    /// Coulomb friction used by the observer Ĉ [N m].
    pub C_hat: f64,
    /// Sample period T_s [s].
    pub sample_period: f64,
    /// Tension PI proportional gain [V/N].
    pub K_pt: f64,
    /// Tension PI integral gain [V/(N s)].
    pub K_it: f64,
    /// Speed PI proportional gain [V s/rad].
    pub K_ps: f64,
    /// Speed PI integral gain [V/rad].
    pub K_is: f64,
    /// Observer proportional gain [N m s/rad].
    pub K_po: f64,
    /// Observer integral gain [N m/rad].
    pub K_io: f64,
    /// Observer inertia-filter time constant [s].
    pub T_f: f64,
    /// Song filter natural frequency [rad/s].
    pub omega_f: f64,
    /// Song filter damping.
    pub zeta_f: f64,
    /// Controller's initial unwind radius R̂_u0 [m].
    pub R_u0: f64,
    /// Controller's initial rewind radius R̂_r0 [m].
    pub R_r0: f64,
    /// Controller's web thickness ĥ [m].
    pub h: f64,
    /// Core radius [m].
    pub R_core: f64,
    /// Fixed inertia of the unwind drive [kg m²].
    pub J_fix_u: f64,
    /// Web density [kg/m³].
    pub rho: f64,
    /// Web width [m].
    pub w: f64,
    /// Unwind torque constant [N m/V].
    pub K_u: f64,
    /// Rewind torque constant [N m/V].
    pub K_r: f64,
    /// Drive voltage limit [V].
    pub u_max: f64,
    /// Rest time before the speed ramp [s].
    pub t_hold: f64,
    /// Ramp acceleration [m/s²].
    pub accel: f64,
    /// Final web speed [m/s].
    pub v_final: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        let (R_u0, R_core, h, rho): (f64, f64, f64, f64) = (0.035, 0.0125, 40e-6, 1390.0);
        // E·A = K·L = 2840.5 N with E = 4 GPa: w = E·A / (E h)
        let w = 2840.5 / (4e9 * h);
        // J_u(R_u0) = τ_ol b = 1.5 s · 5.0e-5 kgf m s = 7.5e-5 kgf m s² = 7.3550e-4 kg m²
        let J_u0 = 7.5e-5 * G0;
        let J_fix_u = J_u0 - 0.5 * PI * rho * w * (R_u0.powi(4) - R_core.powi(4));
        let (K_po, K_io, T_f) = observer_gains(J_u0, TAU_O, ZETA_O, A_O);
        ControllerParams {
            feedback: Feedback::PiObserver,
            inertia_compensation: true,
            b_hat: B_FRICTION,
            C_hat: C_FRICTION,
            sample_period: 1e-3,
            // phase-margin design of MODEL.md §3 at V̄_r = 3.5 m/s (4 significant digits)
            K_pt: 0.04413,
            K_it: 0.5019,
            K_ps: 0.3686,
            K_is: 2.580,
            K_po,
            K_io,
            T_f,
            omega_f: 66.7,
            zeta_f: 1.0,
            R_u0,
            R_r0: 0.0125,
            h,
            R_core,
            J_fix_u,
            rho,
            w,
            K_u: 0.01 * G0,
            K_r: 0.01 * G0,
            u_max: 10.0,
            t_hold: 2.0,
            accel: 0.7,
            v_final: 3.5,
        }
    }
}

fn require(errs: &mut Vec<String>, name: &str, value: f64, ok: bool, bound: &str) {
    if !value.is_finite() {
        errs.push(format!("{name} = {value} must be finite and {bound}"));
    } else if !ok {
        errs.push(format!("{name} = {value} must be {bound}"));
    }
}

impl ControllerParams {
    /// Paper's Case 1-4 observer settings (`case` 1..=4) on top of these parameters, with the
    /// rig's friction `B_FRICTION`, `C_FRICTION` as b̂, Ĉ where a case uses them.
    pub fn case(case: u8) -> Result<ControllerParams, String> {
        let mut p = ControllerParams::default();
        let (g, b, c) = match case {
            1 => (false, 0.0, 0.0),
            2 => (false, 0.0, C_FRICTION),
            3 => (false, B_FRICTION, C_FRICTION),
            4 => (true, B_FRICTION, C_FRICTION),
            _ => return Err(format!("case = {case} must be 1, 2, 3 or 4")),
        };
        p.inertia_compensation = g;
        p.b_hat = b;
        p.C_hat = c;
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
            rho: self.rho,
            w: self.w,
        }
    }

    /// The PI observer (zero state) these parameters describe.
    pub fn pi_observer(&self) -> PiObserver {
        PiObserver::new(
            self.K_po,
            self.K_io,
            self.T_f,
            self.inertia_compensation,
            self.b_hat,
            self.C_hat,
            self.K_u,
        )
    }

    /// Song's estimator (zero state) these parameters describe.
    pub fn song_estimator(&self) -> SongEstimator {
        SongEstimator::new(self.omega_f, self.zeta_f, self.K_u)
    }

    /// The speed reference these parameters describe.
    pub fn speed_profile(&self) -> SpeedProfile {
        SpeedProfile {
            t_hold: self.t_hold,
            accel: self.accel,
            v_final: self.v_final,
        }
    }

    /// Check every parameter; the error lists every violated bound, naming the parameter.
    /// Also rejects a sample period for which the discretised PI observer (over the whole
    /// inertia range `Ĵ ∈ [J(R_core), J(R_u0)]`) or Song's filter is unstable (spectral radius of
    /// the forward-Euler transition matrix ≥ 1).
    pub fn validate(&self) -> Result<(), String> {
        let mut e = Vec::new();
        let p = self;
        require(
            &mut e,
            "sample_period",
            p.sample_period,
            p.sample_period > 0.0,
            "> 0 s",
        );
        for (n, v) in [
            ("K_pt", p.K_pt),
            ("K_it", p.K_it),
            ("K_ps", p.K_ps),
            ("K_is", p.K_is),
        ] {
            require(&mut e, n, v, v >= 0.0, ">= 0");
        }
        require(&mut e, "K_po", p.K_po, p.K_po > 0.0, "> 0 N m s/rad");
        require(&mut e, "K_io", p.K_io, p.K_io > 0.0, "> 0 N m/rad");
        require(&mut e, "T_f", p.T_f, p.T_f > 0.0, "> 0 s");
        require(&mut e, "omega_f", p.omega_f, p.omega_f > 0.0, "> 0 rad/s");
        require(&mut e, "zeta_f", p.zeta_f, p.zeta_f > 0.0, "> 0");
        require(&mut e, "b_hat", p.b_hat, p.b_hat >= 0.0, ">= 0 N m s/rad");
        require(&mut e, "C_hat", p.C_hat, p.C_hat >= 0.0, ">= 0 N m");
        require(&mut e, "R_core", p.R_core, p.R_core > 0.0, "> 0 m");
        require(
            &mut e,
            "R_u0",
            p.R_u0,
            p.R_u0 > p.R_core,
            &format!("> R_core = {} m", p.R_core),
        );
        require(
            &mut e,
            "R_r0",
            p.R_r0,
            p.R_r0 >= p.R_core,
            &format!(">= R_core = {} m", p.R_core),
        );
        require(&mut e, "h", p.h, p.h >= 0.0, ">= 0 m");
        require(&mut e, "J_fix_u", p.J_fix_u, p.J_fix_u > 0.0, "> 0 kg m^2");
        require(&mut e, "rho", p.rho, p.rho >= 0.0, ">= 0 kg/m^3");
        require(&mut e, "w", p.w, p.w >= 0.0, ">= 0 m");
        require(&mut e, "K_u", p.K_u, p.K_u > 0.0, "> 0 N m/V");
        require(&mut e, "K_r", p.K_r, p.K_r > 0.0, "> 0 N m/V");
        require(&mut e, "u_max", p.u_max, p.u_max > 0.0, "> 0 V");
        require(&mut e, "t_hold", p.t_hold, p.t_hold >= 0.0, ">= 0 s");
        require(&mut e, "accel", p.accel, p.accel >= 0.0, ">= 0 m/s^2");
        require(&mut e, "v_final", p.v_final, p.v_final >= 0.0, ">= 0 m/s");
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
        let r = song
            .discrete_spectral_radius(T_s)
            .map_err(|m| format!("Song filter at sample_period = {T_s} s: {m}"))?;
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

/// Inputs sampled at a sample instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerInputs {
    /// Unwind roll speed [rad/s].
    pub omega_u: f64,
    /// Rewind roll speed [rad/s].
    pub omega_r: f64,
    /// Unwind roll angle since start [rad].
    pub theta_u: f64,
    /// Rewind roll angle since start [rad].
    pub theta_r: f64,
    /// Load-cell tension [N].
    pub tension_meas: f64,
    /// Tension set point [N].
    pub tension_ref: f64,
}

impl ControllerInputs {
    /// Error naming the first non-finite input.
    pub fn validate(&self) -> Result<(), String> {
        for (n, v) in [
            ("omega_u", self.omega_u),
            ("omega_r", self.omega_r),
            ("theta_u", self.theta_u),
            ("theta_r", self.theta_r),
            ("tension_meas", self.tension_meas),
            ("tension_ref", self.tension_ref),
        ] {
            if !v.is_finite() {
                return Err(format!("input {n} = {v} must be finite"));
            }
        }
        Ok(())
    }
}

/// Outputs at a sample instant (held by the caller until the next one).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControllerOutputs {
    /// Unwind drive voltage [V] (positive brakes the web).
    pub u_u: f64,
    /// Rewind drive voltage [V] (positive winds on).
    pub u_r: f64,
    /// Tension estimate of the selected observer [N] (the PI observer under load-cell feedback).
    pub tension_est: f64,
    /// Online unwind radius [m].
    pub R_u_est: f64,
    /// Online rewind radius [m].
    pub R_r_est: f64,
    /// Speed reference V_ref(t_k) [m/s].
    pub v_ref: f64,
    /// Online unwind inertia [kg m²].
    pub J_u_est: f64,
}

/// Everything computed at a sample instant, shared by `outputs` and `sample`.
struct Evaluation {
    out: ControllerOutputs,
    tension_error: f64,
    speed_error: f64,
}

/// The controller of Figs. 5 and 6: tension PI on the unwind drive fed by the PI observer, Song's
/// formula or the load cell; speed PI on the rewind drive following `V_ref / R̂_r`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    /// The (validated) parameters the controller was built with. The components below were
    /// built from them; to change parameters use [`Controller::new`] or
    /// [`Controller::set_params`].
    pub params: ControllerParams,
    /// Speed reference.
    pub profile: SpeedProfile,
    /// Online radii and inertia.
    pub radius: RadiusEstimator,
    /// PI tension observer (always running).
    pub observer: PiObserver,
    /// Song's estimator (always running).
    pub song: SongEstimator,
    /// Tension PI law on the unwind drive (24).
    pub tension_pi: PiController,
    /// Speed PI law on the rewind drive (25).
    pub speed_pi: PiController,
    /// Unwind voltage commanded at the previous sample (used by Song's formula).
    pub u_u_prev: f64,
}

impl Controller {
    /// Validate the parameters and build a controller, initialised at the static equilibrium
    /// of all-zero inputs (call [`Controller::initialize`] with the real initial inputs).
    pub fn new(params: ControllerParams) -> Result<Controller, String> {
        params.validate()?;
        let mut c = Controller {
            profile: params.speed_profile(),
            radius: params.radius_estimator(),
            observer: params.pi_observer(),
            song: params.song_estimator(),
            tension_pi: PiController::new(params.K_pt, params.K_it, params.u_max),
            speed_pi: PiController::new(params.K_ps, params.K_is, params.u_max),
            u_u_prev: 0.0,
            params,
        };
        c.initialize(&ControllerInputs::default());
        Ok(c)
    }

    /// Replace the parameters (validated); the state is reset as by [`Controller::new`].
    pub fn set_params(&mut self, params: ControllerParams) -> Result<(), String> {
        *self = Controller::new(params)?;
        Ok(())
    }

    /// Bumpless start at the static equilibrium of the initial inputs (MODEL.md §5), for sample
    /// instant k = 0. The speeds are taken as constant (zero acceleration):
    /// * observers at their constant-speed steady state (`ω̂ = x_f = ω_u`, `z = K_u u_u(0) +
    ///   b̂ ω_u + Ĉ σ(ω_u)`; Song: `y = ω_u`, `α̂ = 0`);
    /// * PI observer feedback: `u_u(0) = (R̂_u t_ref − b̂ ω_u − Ĉ σ(ω_u)) / K_u`, so `t̂(0) = t_ref`
    ///   (at rest: `(R̂_u0 t_ref − Ĉ)/K_u`);
    /// * load-cell feedback: the same with `t_m(0)` in place of `t_ref`;
    /// * Song feedback: `u_u(0) = R̂_u t_ref / K_u` (Song's formula has no friction term, so this is
    ///   the voltage for which its `t̂(0) = t_ref`);
    /// * `u_r(0) = R̂_r t_m(0) / K_r` (static torque balance; the controller has no rewind
    ///   friction estimate);
    /// * both PI integrators set so that these are the outputs at sample 0 (`I = u(0) − K_p e(0)`),
    ///   voltages clamped to `±u_max`; `u_u_prev = u_u(0)`.
    pub fn initialize(&mut self, inputs: &ControllerInputs) {
        let p = &self.params;
        let R_u = self.radius.unwind_radius(inputs.theta_u);
        let R_r = self.radius.rewind_radius(inputs.theta_r);
        let friction = p.b_hat * inputs.omega_u + p.C_hat * coulomb_sign(inputs.omega_u);
        let u_u0 = match p.feedback {
            Feedback::PiObserver => (R_u * inputs.tension_ref - friction) / p.K_u,
            Feedback::LoadCell => (R_u * inputs.tension_meas - friction) / p.K_u,
            Feedback::Song => R_u * inputs.tension_ref / p.K_u,
        };
        let u_u0 = u_u0.clamp(-p.u_max, p.u_max);
        let u_r0 = (R_r * inputs.tension_meas / p.K_r).clamp(-p.u_max, p.u_max);
        self.observer.set_steady_state(inputs.omega_u, u_u0);
        self.song.set_steady_state(inputs.omega_u);
        self.u_u_prev = u_u0;
        self.tension_pi.integral = 0.0;
        self.speed_pi.integral = 0.0;
        let ev = self.evaluate(0, inputs);
        self.tension_pi.set_bumpless(u_u0, ev.tension_error);
        self.speed_pi.set_bumpless(u_r0, ev.speed_error);
    }

    fn evaluate(&self, k: u64, inputs: &ControllerInputs) -> Evaluation {
        let p = &self.params;
        let t = k as f64 * p.sample_period;
        let R_u = self.radius.unwind_radius(inputs.theta_u);
        let R_r = self.radius.rewind_radius(inputs.theta_r);
        let J_u = self.radius.inertia(R_u);
        let t_obs = self.observer.tension_estimate(inputs.omega_u, J_u, R_u);
        let (tension_est, t_fb) = match p.feedback {
            Feedback::PiObserver => (t_obs, t_obs),
            Feedback::Song => {
                let t_song = self.song.tension_estimate(self.u_u_prev, J_u, R_u);
                (t_song, t_song)
            }
            Feedback::LoadCell => (t_obs, inputs.tension_meas),
        };
        let tension_error = inputs.tension_ref - t_fb;
        let v_ref = self.profile.velocity(t);
        let speed_error = v_ref / R_r - inputs.omega_r;
        Evaluation {
            out: ControllerOutputs {
                u_u: self.tension_pi.output(tension_error),
                u_r: self.speed_pi.output(speed_error),
                tension_est,
                R_u_est: R_u,
                R_r_est: R_r,
                v_ref,
                J_u_est: J_u,
            },
            tension_error,
            speed_error,
        }
    }

    /// Outputs at sample instant k (time `k T_s`) from the state and the inputs sampled at that
    /// instant (direct feedthrough). Pure: no state change.
    pub fn outputs(&self, k: u64, inputs: &ControllerInputs) -> ControllerOutputs {
        self.evaluate(k, inputs).out
    }

    /// Advance the state from sample k to k+1 with the inputs sampled at k: PI integrators with
    /// the errors at k, both observers with `ω_u[k]` and the commanded (saturated) `u_u[k]`, Song's
    /// remembered voltage set to `u_u[k]`.
    pub fn sample(&mut self, k: u64, inputs: &ControllerInputs) {
        let ev = self.evaluate(k, inputs);
        let T_s = self.params.sample_period;
        self.tension_pi.update(T_s, ev.tension_error);
        self.speed_pi.update(T_s, ev.speed_error);
        self.observer
            .step(T_s, inputs.omega_u, ev.out.u_u, ev.out.J_u_est);
        self.song.step(T_s, inputs.omega_u);
        self.u_u_prev = ev.out.u_u;
    }
}
