//! TensionController: the digital controller of [`crate::control`] bound to the FMI export
//! layer, with the timing semantics of INTERFACE.md "Coupling and timing":
//!
//! * sample instants are `t_k = t_start + k T_s`;
//! * at a communication point that is a sample instant, the outputs are computed from the
//!   state and the inputs set at that point (direct feedthrough, declared in ModelStructure);
//!   every communication point is a sample instant, since steps off the grid are refused;
//! * `fmi2DoStep(t, h)` processes every sample instant in `[t, t + h)` with the inputs held,
//!   so one step of `n T_s` equals `n` steps of `T_s` bit for bit; a step that does not start
//!   and end on sample instants is refused with `fmi2Error` (the instance stays usable).
//!
//! The speed profile's time is the time since the start of the experiment.

use crate::control::{Controller, ControllerInputs, ControllerOutputs, ControllerParams, Feedback};
use crate::fmi2::{Model, ModelInfo, VarDef, Values, Variability};
use crate::var_table;
use crate::G0;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

const C: Variability = Variability::Continuous;
const D: Variability = Variability::Discrete;

// Defaults of MODEL.md §4 (Case 4); `tests::table_starts_are_the_controller_defaults` ties them
// to `ControllerParams::default()`.
const RU0: f64 = 0.035;
const RCORE: f64 = 0.0125;
const H0: f64 = 40e-6;
const RHO0: f64 = 1390.0;
const W0: f64 = 2840.5 / (4.0e9 * H0);
const JU0: f64 = 7.5e-5 * G0;
const JFIX0: f64 = JU0 - 0.5 * PI * RHO0 * W0 * (RU0 * RU0 * RU0 * RU0 - RCORE * RCORE * RCORE * RCORE);
const TAU_O: f64 = 0.15;
const T_REF0: f64 = 0.5 * G0;

var_table!(VARS, V {
    omega_u = VarDef::real_input("omega_u", "rad/s", 0.0, C, "Measured unwind roll speed"),
    omega_r = VarDef::real_input("omega_r", "rad/s", 0.0, C, "Measured rewind roll speed"),
    theta_u = VarDef::real_input("theta_u", "rad", 0.0, C, "Measured unwind roll angle (online radius)"),
    theta_r = VarDef::real_input("theta_r", "rad", 0.0, C, "Measured rewind roll angle (online radius)"),
    tension_meas = VarDef::real_input("tension_meas", "N", T_REF0, C, "Load-cell tension: feedback with feedback=3; its initial value sets the rewind's holding torque").display("kgf"),
    tension_ref = VarDef::real_input("tension_ref", "N", T_REF0, C, "Tension set point").display("kgf"),
    u_u = VarDef::real_output("u_u", "V", D, "Unwind drive voltage (positive brakes the web)")
        .depends(&[V::omega_u as usize, V::theta_u as usize, V::tension_meas as usize, V::tension_ref as usize]),
    u_r = VarDef::real_output("u_r", "V", D, "Rewind drive voltage").depends(&[V::omega_r as usize, V::theta_r as usize]),
    tension_est = VarDef::real_output("tension_est", "N", D, "Observer's tension estimate (Song's formula with feedback=2)")
        .display("kgf")
        .depends(&[V::omega_u as usize, V::theta_u as usize]),
    R_u_est = VarDef::real_output("R_u_est", "m", D, "Online unwind radius estimate (29)").depends(&[V::theta_u as usize]),
    R_r_est = VarDef::real_output("R_r_est", "m", D, "Online rewind radius estimate (30)").depends(&[V::theta_r as usize]),
    v_ref = VarDef::real_output("v_ref", "m/s", D, "Surface speed reference of the start-up profile"),
    J_u_est = VarDef::real_output("J_u_est", "kg.m2", D, "Online unwind inertia estimate J(R_u_est)").depends(&[V::theta_u as usize]),
    feedback = VarDef::int_param("feedback", 1, 1, 3, "Tension feedback: 1 PI observer (Figs. 2-4), 2 Song's formula, 3 load cell (Fig. 5)"),
    inertia_compensation = VarDef::bool_param("inertia_compensation", true, "gamma of the PI observer: add the filtered inertia torque to the estimate"),
    b_hat = VarDef::real_param("b_hat", "N.m.s/rad", 5.0e-5 * G0, "Bearing friction coefficient used by the observer").min(0.0),
    C_hat = VarDef::real_param("C_hat", "N.m", 3.5e-3 * G0, "Coulomb friction torque used by the observer").min(0.0),
    sample_period = VarDef::real_param("sample_period", "s", 1e-3, "Controller sample time T_s").min(0.0),
    K_pt = VarDef::real_param("K_pt", "V/N", 0.04413, "Tension PI proportional gain"),
    K_it = VarDef::real_param("K_it", "V/(N.s)", 0.5019, "Tension PI integral gain"),
    K_ps = VarDef::real_param("K_ps", "V.s/rad", 0.3686, "Speed PI proportional gain"),
    K_is = VarDef::real_param("K_is", "V/rad", 2.580, "Speed PI integral gain"),
    K_po = VarDef::real_param("K_po", "N.m.s/rad", 2.0 * JU0 / TAU_O, "Observer proportional gain (2 J/tau_o)"),
    K_io = VarDef::real_param("K_io", "N.m/rad", JU0 / (TAU_O * TAU_O), "Observer integral gain (J/(zeta tau_o)^2)"),
    T_f = VarDef::real_param("T_f", "s", TAU_O / 10.0, "Filtered inertia block time constant (tau_o/a)").min(0.0),
    omega_f = VarDef::real_param("omega_f", "rad/s", 66.7, "Song's filter natural frequency").min(0.0),
    zeta_f = VarDef::real_param("zeta_f", "1", 1.0, "Song's filter damping ratio").min(0.0),
    R_u0 = VarDef::real_param("R_u0", "m", RU0, "Controller's initial unwind radius").min(0.0),
    R_r0 = VarDef::real_param("R_r0", "m", RCORE, "Controller's initial rewind radius").min(0.0),
    h = VarDef::real_param("h", "m", H0, "Controller's web thickness").min(0.0),
    R_core = VarDef::real_param("R_core", "m", RCORE, "Controller's core radius").min(0.0),
    J_fix_u = VarDef::real_param("J_fix_u", "kg.m2", JFIX0, "Controller's unwind motor + hub inertia").min(0.0),
    rho = VarDef::real_param("rho", "kg/m3", RHO0, "Controller's web density").min(0.0),
    w = VarDef::real_param("w", "m", W0, "Controller's web width").min(0.0),
    K_u = VarDef::real_param("K_u", "N.m/V", 0.01 * G0, "Controller's unwind torque constant").min(0.0),
    K_r = VarDef::real_param("K_r", "N.m/V", 0.01 * G0, "Controller's rewind torque constant").min(0.0),
    u_max = VarDef::real_param("u_max", "V", 10.0, "Drive voltage limit (both drives, anti-windup)").min(0.0),
    t_hold = VarDef::real_param("t_hold", "s", 2.0, "Speed profile: time at rest before the ramp").min(0.0),
    accel = VarDef::real_param("accel", "m/s2", 0.7, "Speed profile: surface acceleration of the ramp"),
    v_final = VarDef::real_param("v_final", "m/s", 3.5, "Speed profile: final surface speed"),
});

/// Reads the controller parameters from the FMU's values.
pub fn params_from(v: &Values) -> Result<ControllerParams, String> {
    Ok(ControllerParams {
        feedback: Feedback::try_from(v.integer(V::feedback))?,
        inertia_compensation: v.boolean(V::inertia_compensation),
        b_hat: v.real(V::b_hat),
        C_hat: v.real(V::C_hat),
        sample_period: v.real(V::sample_period),
        K_pt: v.real(V::K_pt),
        K_it: v.real(V::K_it),
        K_ps: v.real(V::K_ps),
        K_is: v.real(V::K_is),
        K_po: v.real(V::K_po),
        K_io: v.real(V::K_io),
        T_f: v.real(V::T_f),
        omega_f: v.real(V::omega_f),
        zeta_f: v.real(V::zeta_f),
        R_u0: v.real(V::R_u0),
        R_r0: v.real(V::R_r0),
        h: v.real(V::h),
        R_core: v.real(V::R_core),
        J_fix_u: v.real(V::J_fix_u),
        rho: v.real(V::rho),
        w: v.real(V::w),
        K_u: v.real(V::K_u),
        K_r: v.real(V::K_r),
        u_max: v.real(V::u_max),
        t_hold: v.real(V::t_hold),
        accel: v.real(V::accel),
        v_final: v.real(V::v_final),
    })
}

fn inputs_from(v: &Values) -> ControllerInputs {
    ControllerInputs {
        omega_u: v.real(V::omega_u),
        omega_r: v.real(V::omega_r),
        theta_u: v.real(V::theta_u),
        theta_r: v.real(V::theta_r),
        tension_meas: v.real(V::tension_meas),
        tension_ref: v.real(V::tension_ref),
    }
}

static INFO: ModelInfo = ModelInfo {
    model_identifier: "TensionController",
    description: "Observer-based web tension controller with Coulomb friction, bearing friction and inertia compensation (Lin 2003), digital at sample_period",
    version: env!("CARGO_PKG_VERSION"),
    default_start: 0.0,
    default_stop: 10.0,
    default_step: 1e-3,
    documentation: include_str!("controller_doc.html"),
};

/// Relative tolerance (of T_s) for deciding that a communication point is a sample instant.
const SAMPLE_RTOL: f64 = 1e-6;

/// Most sample instants one doStep processes (≈ 1 s of work), so no single call can hang a host.
const MAX_SAMPLES_PER_CALL: f64 = 1e7;

/// The TensionController FMU model.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TensionController {
    ctrl: Controller,
    start_time: f64,
    /// The next sample instant not yet processed (the one at the current communication point).
    next_k: u64,
}

impl TensionController {
    fn t_of(&self, k: u64) -> f64 {
        self.start_time + k as f64 * self.ctrl.params.sample_period
    }
}

impl Model for TensionController {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn variables() -> &'static [VarDef] {
        VARS
    }

    fn setup(values: &Values, start_time: f64) -> Result<Self, String> {
        let mut ctrl = Controller::new(params_from(values)?)?;
        let inputs = inputs_from(values);
        ctrl.initialize(&inputs);
        Ok(TensionController { ctrl, start_time, next_k: 0 })
    }

    /// `check_step` keeps every communication point on a sample instant, the one of `next_k`.
    fn outputs(&self, v: &mut Values, _time: f64) -> Result<(), String> {
        let o: ControllerOutputs = self.ctrl.outputs(self.next_k, &inputs_from(v));
        for (vr, x) in [
            (V::u_u, o.u_u),
            (V::u_r, o.u_r),
            (V::tension_est, o.tension_est),
            (V::R_u_est, o.R_u_est),
            (V::R_r_est, o.R_r_est),
            (V::v_ref, o.v_ref),
            (V::J_u_est, o.J_u_est),
        ] {
            v.set_real(vr, x);
        }
        Ok(())
    }

    /// A step must start and end on sample instants (INTERFACE.md: communication steps are
    /// multiples of `sample_period`) and cover at most `MAX_SAMPLES_PER_CALL` samples.
    fn check_step(&self, _v: &Values, t: f64, h: f64) -> Result<(), String> {
        let ts = self.ctrl.params.sample_period;
        let n = (h / ts).round();
        let on_grid = |x: f64, k: f64| (x - (self.start_time + k * ts)).abs() <= SAMPLE_RTOL * ts;
        let k0 = self.next_k as f64;
        if !on_grid(t, k0) || n < 1.0 || !on_grid(t + h, k0 + n) {
            return Err(format!(
                "communicationStepSize = {h} s is not a whole multiple of sample_period = {ts} s \
                 (steps must start and end on the controller's sample instants)"
            ));
        }
        if n > MAX_SAMPLES_PER_CALL {
            return Err(format!("a step of {h} s is {n:.3e} samples of {ts} s; at most {MAX_SAMPLES_PER_CALL:.0e} per call, so split the step"));
        }
        Ok(())
    }

    fn check_restored(&self, v: &Values) -> Result<(), String> {
        if params_from(v)? != self.ctrl.params {
            return Err("its controller parameters differ from its variables".into());
        }
        self.ctrl.params.validate()?;
        if !self.start_time.is_finite() {
            return Err("its sample bookkeeping is not finite".into());
        }
        Ok(())
    }

    fn do_step(&mut self, v: &Values, t: f64, h: f64, _events: &mut Vec<String>) -> Result<(), String> {
        let inputs = inputs_from(v);
        let ts = self.ctrl.params.sample_period;
        let end = t + h - SAMPLE_RTOL * ts;
        while self.t_of(self.next_k) < end {
            let k = self.next_k;
            self.ctrl.sample(k, &inputs);
            self.next_k += 1;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_starts_are_the_defaults_and_cover_every_parameter() {
        crate::models::assert_table_is_default(VARS, &params_from(&Values::from_table(VARS)).unwrap(), &ControllerParams::default(), 1e-12);
    }
}
