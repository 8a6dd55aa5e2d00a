//! The digital tension controller of Lin (2003), docs/model.md §2-§3, as plain Rust.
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
#![allow(non_snake_case)] // the paper's symbols (R_u, J_u, K_pt, T_s, ...)

mod friction;
mod observer;
mod params;
mod pi;
mod profile;
mod radius;
mod song;
#[cfg(test)]
mod tests;

pub use friction::{FrictionEstimate, FrictionSample, FrictionTuning};
pub use observer::{coulomb_sign, observer_gains, PiObserver};
pub use params::{ControllerParams, Feedback, A_O, B_FRICTION, C_FRICTION, TAU_O, TENSION_REF_DEFAULT, ZETA_O};
pub use pi::PiController;
pub use profile::{RampStart, SpeedProfile};
pub use radius::RadiusEstimator;
pub use song::SongEstimator;

use serde::{Deserialize, Serialize};

/// Inputs sampled at a sample instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerInputs {
    /// Unwind roll speed \[rad/s\].
    pub omega_u: f64,
    /// Rewind roll speed \[rad/s\].
    pub omega_r: f64,
    /// Unwind roll angle since start \[rad\].
    pub theta_u: f64,
    /// Rewind roll angle since start \[rad\].
    pub theta_r: f64,
    /// Load-cell tension \[N\].
    pub tension_meas: f64,
    /// Tension set point \[N\].
    pub tension_ref: f64,
    /// The line's surface-speed reference \[m/s\], used in place of the start-up profile when
    /// `speed_ref_external` is set.
    #[serde(default)]
    pub speed_ref: f64,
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
            ("speed_ref", self.speed_ref),
        ] {
            if !v.is_finite() {
                return Err(format!("input {n} = {v} must be finite"));
            }
        }
        Ok(())
    }
}

/// Outputs at a sample instant (held by the caller until the next one).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ControllerOutputs {
    /// Unwind drive voltage \[V\] (positive brakes the web).
    pub u_u: f64,
    /// Rewind drive voltage \[V\] (positive winds on).
    pub u_r: f64,
    /// Tension estimate of the selected observer \[N\] (the PI observer under load-cell feedback).
    pub tension_est: f64,
    /// Online unwind radius \[m\].
    pub R_u_est: f64,
    /// Online rewind radius \[m\].
    pub R_r_est: f64,
    /// Speed reference V_ref(t_k) \[m/s\].
    pub v_ref: f64,
    /// Online unwind inertia \[kg m²\].
    pub J_u_est: f64,
    /// Bearing friction the observer uses \[N m s/rad\] (`b_hat`, or its online estimate).
    pub b_est: f64,
    /// Coulomb friction the observer uses \[N m\] (`C_hat`, or its online estimate).
    pub C_est: f64,
}

/// Everything computed at a sample instant, shared by `outputs` and `sample`.
struct Evaluation {
    out: ControllerOutputs,
    tension_error: f64,
    speed_error: f64,
}

/// The dynamic state of a [`Controller`]: everything that changes from sample to sample.
/// The parameters (and the gains of every component) are not part of it: a controller is
/// rebuilt from validated parameters plus this state ([`Controller::from_state`]), so a restored
/// controller cannot carry parameters that disagree with its own.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// PI observer: speed estimate ω̂_u \[rad/s\].
    pub omega_hat: f64,
    /// PI observer: integral part of the torque estimate \[N m\].
    pub z: f64,
    /// PI observer: low-passed speed of the inertia filter \[rad/s\].
    pub x_f: f64,
    /// Song's filter: low-passed speed \[rad/s\].
    pub song_y: f64,
    /// Song's filter: filtered acceleration \[rad/s²\].
    pub song_alpha: f64,
    /// Integral term of the tension PI law \[V\].
    pub tension_integral: f64,
    /// Integral term of the speed PI law \[V\].
    pub speed_integral: f64,
    /// Unwind voltage commanded at the previous sample (used by Song's formula) \[V\].
    pub u_u_prev: f64,
    /// Where the speed ramp starts (time \[s\]; moves when `accel` or `v_final` is retuned).
    pub ramp_t: f64,
    /// Speed at the ramp's start \[m/s\].
    pub ramp_v: f64,
    /// Tension error of the last processed sample \[N\] (for a bumpless retune).
    pub tension_error: f64,
    /// Speed error of the last processed sample \[rad/s\] (for a bumpless retune).
    pub speed_error: f64,
    /// Unwind speed of the last processed sample \[rad/s\] (for a bumpless retune).
    pub omega_u: f64,
    /// Rewind speed of the last processed sample \[rad/s\] (friction adaptation).
    pub omega_r: f64,
    /// Rewind voltage commanded at the previous sample \[V\] (friction adaptation).
    pub u_r_prev: f64,
    /// The friction estimator (with `friction_adaptation` only).
    pub friction: Option<FrictionEstimate>,
}

/// The controller of Figs. 5 and 6: tension PI on the unwind drive fed by the PI observer, Song's
/// formula or the load cell; speed PI on the rewind drive following `V_ref / R̂_r`.
///
/// Its components are built from its (validated) parameters; change parameters with
/// [`Controller::new`] or [`Controller::from_state`].
#[derive(Clone, Debug, PartialEq)]
pub struct Controller {
    params: ControllerParams,
    profile: SpeedProfile,
    radius: RadiusEstimator,
    observer: PiObserver,
    song: SongEstimator,
    tension_pi: PiController,
    speed_pi: PiController,
    u_u_prev: f64,
    ramp: RampStart,
    last: LastSample,
    u_r_prev: f64,
    friction: Option<FrictionEstimate>,
}

/// What the controller remembers of the last sample it processed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct LastSample {
    tension_error: f64,
    speed_error: f64,
    omega_u: f64,
    omega_r: f64,
}

impl Controller {
    /// Validate the parameters and build a controller, initialised at the static equilibrium
    /// of all-zero inputs (call [`Controller::initialize`] with the real initial inputs).
    pub fn new(params: ControllerParams) -> Result<Controller, String> {
        params.validate()?;
        let mut c = Controller::assemble(params);
        c.initialize(&ControllerInputs::default());
        Ok(c)
    }

    /// The components of `params` (validated by the caller), all with zero state.
    fn assemble(params: ControllerParams) -> Controller {
        Controller {
            profile: params.speed_profile(),
            radius: params.radius_estimator(),
            observer: params.pi_observer(),
            song: params.song_estimator(),
            tension_pi: PiController::new(params.K_pt, params.K_it, params.u_max),
            speed_pi: PiController::new(params.K_ps, params.K_is, params.u_max),
            u_u_prev: 0.0,
            ramp: params.speed_profile().start(),
            last: LastSample::default(),
            u_r_prev: 0.0,
            friction: params
                .friction_adaptation
                .then(|| FrictionEstimate::new(params.b_hat, params.C_hat, &params.friction_tuning())),
            params,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The speed reference.
    pub fn profile(&self) -> &SpeedProfile {
        &self.profile
    }

    /// The online radius and inertia estimator.
    pub fn radius(&self) -> &RadiusEstimator {
        &self.radius
    }

    /// The PI tension observer (always running).
    pub fn observer(&self) -> &PiObserver {
        &self.observer
    }

    /// Song's estimator (always running).
    pub fn song(&self) -> &SongEstimator {
        &self.song
    }

    /// The tension PI law on the unwind drive (24).
    pub fn tension_pi(&self) -> &PiController {
        &self.tension_pi
    }

    /// The speed PI law on the rewind drive (25).
    pub fn speed_pi(&self) -> &PiController {
        &self.speed_pi
    }

    /// The dynamic state.
    pub fn state(&self) -> ControllerState {
        ControllerState {
            omega_hat: self.observer.omega_hat,
            z: self.observer.z,
            x_f: self.observer.x_f,
            song_y: self.song.y,
            song_alpha: self.song.alpha,
            tension_integral: self.tension_pi.integral,
            speed_integral: self.speed_pi.integral,
            u_u_prev: self.u_u_prev,
            ramp_t: self.ramp.t,
            ramp_v: self.ramp.v,
            tension_error: self.last.tension_error,
            speed_error: self.last.speed_error,
            omega_u: self.last.omega_u,
            omega_r: self.last.omega_r,
            u_r_prev: self.u_r_prev,
            friction: self.friction,
        }
    }

    /// A controller of `params` (validated) in the dynamic state `state` (checked: finite, the
    /// PI integrals and the remembered voltage within `±u_max`). The error names the field.
    pub fn from_state(params: ControllerParams, state: &ControllerState) -> Result<Controller, String> {
        params.validate()?;
        let u_max = params.u_max;
        let fields = [
            ("omega_hat", state.omega_hat, f64::INFINITY),
            ("z", state.z, f64::INFINITY),
            ("x_f", state.x_f, f64::INFINITY),
            ("song_y", state.song_y, f64::INFINITY),
            ("song_alpha", state.song_alpha, f64::INFINITY),
            ("tension_integral", state.tension_integral, u_max),
            ("speed_integral", state.speed_integral, u_max),
            ("u_u_prev", state.u_u_prev, u_max),
            ("ramp_t", state.ramp_t, f64::INFINITY),
            ("tension_error", state.tension_error, f64::INFINITY),
            ("speed_error", state.speed_error, f64::INFINITY),
            ("omega_u", state.omega_u, f64::INFINITY),
            ("omega_r", state.omega_r, f64::INFINITY),
            ("u_r_prev", state.u_r_prev, u_max),
        ];
        for (name, x, limit) in fields {
            if !x.is_finite() {
                return Err(format!("controller state {name} = {x} is not finite"));
            }
            if x.abs() > limit {
                return Err(format!("controller state {name} = {x} V is beyond u_max = {u_max} V"));
            }
        }
        let v_max = state.ramp_v.max(params.v_final);
        if !(state.ramp_v.is_finite() && (0.0..=v_max).contains(&state.ramp_v)) || state.ramp_t < params.t_hold {
            return Err(format!(
                "controller state ramp start ({} s, {} m/s) is not one the speed profile can have (t >= t_hold = {} s, v >= 0)",
                state.ramp_t, state.ramp_v, params.t_hold
            ));
        }
        match (&state.friction, params.friction_adaptation) {
            (Some(f), true) => f.check()?,
            (None, false) => {}
            (_, on) => {
                return Err(format!("controller state has no friction estimator that fits friction_adaptation = {on}"))
            }
        }
        let mut c = Controller::assemble(params);
        c.set_state(state);
        Ok(c)
    }

    fn set_state(&mut self, s: &ControllerState) {
        self.observer.omega_hat = s.omega_hat;
        self.observer.z = s.z;
        self.observer.x_f = s.x_f;
        self.song.y = s.song_y;
        self.song.alpha = s.song_alpha;
        self.tension_pi.integral = s.tension_integral;
        self.speed_pi.integral = s.speed_integral;
        self.u_u_prev = s.u_u_prev;
        self.ramp = RampStart { t: s.ramp_t, v: s.ramp_v };
        self.last = LastSample {
            tension_error: s.tension_error,
            speed_error: s.speed_error,
            omega_u: s.omega_u,
            omega_r: s.omega_r,
        };
        self.u_r_prev = s.u_r_prev;
        self.friction = s.friction;
        self.use_friction_estimates();
    }

    /// With friction adaptation, the observer takes the estimates once they are in use.
    fn use_friction_estimates(&mut self) {
        if let Some(f) = self.friction.filter(|f| f.in_use) {
            self.observer.b_hat = f.theta[0];
            self.observer.C_hat = f.theta[1];
        }
    }

    /// The friction estimator, with `friction_adaptation`.
    pub fn friction_estimate(&self) -> Option<&FrictionEstimate> {
        self.friction.as_ref()
    }

    /// The friction `(b̂, Ĉ)` the observer uses now.
    pub fn friction_in_use(&self) -> (f64, f64) {
        (self.observer.b_hat, self.observer.C_hat)
    }

    /// Takes new tunable parameters (the rows marked `Tunable` in the table) during a run, at
    /// time `t` since the start of the experiment, without a bump:
    ///
    /// * the state is kept (no integrator is reset);
    /// * a new `K_p` of a PI law moves its integral by `(K_p,old − K_p,new) e`, with `e` the error
    ///   of the last sample, so the output at that error is unchanged; the integrals are kept
    ///   within a new `u_max`;
    /// * a new observer gain `K_po` moves `z` and a new `T_f` moves `x_f` likewise, so `T̂` and
    ///   `α_f` at the last sample's speed are unchanged;
    /// * a new `accel` or `v_final` continues the speed ramp from where it has got to.
    ///
    /// Refused (nothing changes) if a fixed parameter differs or the new set is invalid.
    pub fn retune(&mut self, params: ControllerParams, t: f64) -> Result<(), String> {
        use crate::params::ParamSet;
        self.params.check_only_tunables_differ(&params)?;
        params.validate()?;
        let before = self.clone();
        let state = self.state();
        *self = Controller::assemble(params);
        self.set_state(&state);
        let (o, n) = (&before.params, &self.params);
        let last = self.last;
        self.tension_pi.integral += (o.K_pt - n.K_pt) * last.tension_error;
        self.speed_pi.integral += (o.K_ps - n.K_ps) * last.speed_error;
        for pi in [&mut self.tension_pi, &mut self.speed_pi] {
            pi.integral = pi.integral.clamp(-n.u_max, n.u_max);
        }
        // both remembered voltages, as the restored-state check wants them within the new limit
        self.u_u_prev = self.u_u_prev.clamp(-n.u_max, n.u_max);
        self.u_r_prev = self.u_r_prev.clamp(-n.u_max, n.u_max);
        let e_obs = last.omega_u - before.observer.omega_hat;
        self.observer.z += (o.K_po - n.K_po) * e_obs;
        self.observer.x_f = last.omega_u - (last.omega_u - before.observer.x_f) * n.T_f / o.T_f;
        self.ramp = self.profile.restart(&before.profile, before.ramp, t);
        Ok(())
    }

    /// Replace the parameters (validated; on error nothing changes) and restart at the static
    /// equilibrium of all-zero inputs, as [`Controller::new`].
    pub fn set_params(&mut self, params: ControllerParams) -> Result<(), String> {
        *self = Controller::new(params)?;
        Ok(())
    }

    /// Bumpless start at the static equilibrium of the initial inputs (docs/model.md §5), for sample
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
        self.ramp = self.profile.start();
        let ev = self.evaluate(0, inputs);
        self.tension_pi.set_bumpless(u_u0, ev.tension_error);
        self.speed_pi.set_bumpless(u_r0, ev.speed_error);
        self.last = LastSample {
            tension_error: ev.tension_error,
            speed_error: ev.speed_error,
            omega_u: inputs.omega_u,
            omega_r: inputs.omega_r,
        };
        self.u_r_prev = u_r0;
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
        // the line's own speed master, or the start-up profile (docs/model.md §3.2)
        let v_ref = if p.speed_ref_external { inputs.speed_ref } else { self.profile.velocity_from(self.ramp, t) };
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
                b_est: self.observer.b_hat,
                C_est: self.observer.C_hat,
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
    /// remembered voltage set to `u_u[k]`. Returns the outputs at sample k (those of
    /// [`Controller::outputs`]), which a sampled-data host holds until sample k+1.
    pub fn sample(&mut self, k: u64, inputs: &ControllerInputs) -> ControllerOutputs {
        let ev = self.evaluate(k, inputs);
        let T_s = self.params.sample_period;
        self.tension_pi.update(T_s, ev.tension_error);
        self.speed_pi.update(T_s, ev.speed_error);
        self.observer.step(T_s, inputs.omega_u, ev.out.u_u, ev.out.J_u_est);
        self.song.step(T_s, inputs.omega_u);
        if let Some(f) = self.friction.as_mut() {
            let s = FrictionSample {
                omega: (inputs.omega_u, inputs.omega_r),
                omega_prev: (self.last.omega_u, self.last.omega_r),
                u_prev: (self.u_u_prev, self.u_r_prev),
                radius: (ev.out.R_u_est, ev.out.R_r_est),
                inertia: (ev.out.J_u_est, self.radius.rewind_inertia(ev.out.R_r_est)),
                torque_constant: (self.params.K_u, self.params.K_r),
                T_s,
            };
            f.update(&self.params.friction_tuning(), &s);
        }
        self.use_friction_estimates();
        self.u_u_prev = ev.out.u_u;
        self.u_r_prev = ev.out.u_r;
        self.last = LastSample {
            tension_error: ev.tension_error,
            speed_error: ev.speed_error,
            omega_u: inputs.omega_u,
            omega_r: inputs.omega_r,
        };
        ev.out
    }
}
