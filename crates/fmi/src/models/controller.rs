//! TensionController: the digital controller of [`webtension::control`] bound to the FMI export
//! layer. It is a sampled-data controller in a continuous-time world, and takes any
//! communication step `h > 0` (docs/interface.md "Timing"):
//!
//! * sample instants are `t_k = t_start + k T_s`; a communication point within
//!   `SAMPLE_RTOL · T_s` of a sample instant *coincides* with it (so a master's rounded sums of
//!   steps, 9.999999999999897 for 10.0, neither add nor lose a sample);
//! * at a communication point that coincides with sample k (not yet processed), the outputs are
//!   computed from the state and the inputs set at that point (direct feedthrough, declared in
//!   ModelStructure); `fmi2DoStep` then runs sample k with those inputs;
//! * a sample instant strictly inside a step `(t, t + h)` runs during the step with the inputs
//!   the master set at `t` (zero-order hold of the inputs);
//! * between samples the outputs are those of the last sample (zero-order hold): they change
//!   only at sample instants.
//!
//! With steps that are multiples of `T_s` every communication point is a sample instant and the
//! result equals stepping by `T_s` bit for bit. The speed profile's time is the time since the
//! start of the experiment.

use crate::fmi2::{self, concat, param_rows, Events, Model, ModelError, ModelInfo, Values, VarDef, Variability};
use crate::var_table;
use serde::{Deserialize, Serialize};
use webtension::control::{
    Controller, ControllerInputs, ControllerOutputs, ControllerParams, ControllerState, FrictionEstimate,
    TENSION_REF_DEFAULT,
};
use webtension::params::ParamSet;

const C: Variability = Variability::Continuous;
const D: Variability = Variability::Discrete;

var_table! {
    /// Typed handles of TensionController's inputs and outputs.
    pub struct V => IO {
        omega_u: Real = real_input("rad/s", 0.0, C, "Measured unwind roll speed"),
        omega_r: Real = real_input("rad/s", 0.0, C, "Measured rewind roll speed"),
        theta_u: Real = real_input("rad", 0.0, C, "Measured unwind roll angle (online radius)"),
        theta_r: Real = real_input("rad", 0.0, C, "Measured rewind roll angle (online radius)"),
        tension_meas: Real = real_input(
            "N",
            TENSION_REF_DEFAULT,
            C,
            "Load-cell tension: feedback with feedback=3; its initial value sets the rewind's holding torque"
        )
        .display("kgf"),
        tension_ref: Real = real_input("N", TENSION_REF_DEFAULT, C, "Tension set point").display("kgf"),
        u_u: Real = real_output("V", D, "Unwind drive voltage (positive brakes the web)").depends(&[
            V::omega_u.vr(),
            V::theta_u.vr(),
            V::tension_meas.vr(),
            V::tension_ref.vr()
        ]),
        u_r: Real = real_output("V", D, "Rewind drive voltage").depends(&[
            V::omega_r.vr(),
            V::theta_r.vr(),
            appended::V2::speed_ref.vr()
        ]),
        tension_est: Real = real_output("N", D, "Observer's tension estimate (Song's formula with feedback=2)")
            .display("kgf")
            .depends(&[V::omega_u.vr(), V::theta_u.vr()]),
        R_u_est: Real = real_output("m", D, "Online unwind radius estimate (29)").depends(&[V::theta_u.vr()]),
        R_r_est: Real = real_output("m", D, "Online rewind radius estimate (30)").depends(&[V::theta_r.vr()]),
        v_ref: Real = real_output("m/s", D, "Surface speed reference: the start-up profile's, or speed_ref")
            .depends(&[appended::V2::speed_ref.vr()]),
        J_u_est: Real = real_output("kg.m2", D, "Online unwind inertia estimate J(R_u_est)").depends(&[V::theta_u.vr()]),
        b_est: Real = real_output("N.m.s/rad", D, "Bearing friction the observer uses: b_hat, or its online estimate (friction_adaptation)"),
        C_est: Real = real_output("N.m", D, "Coulomb friction the observer uses: C_hat, or its online estimate (friction_adaptation)"),
    }
}

/// The variables added after the parameters (their value references follow the parameters', so
/// that no earlier value reference moved).
mod appended {
    use super::{ControllerParams, C, V};
    use crate::var_table;

    var_table! {
        /// Typed handles of the inputs appended after the parameters.
        pub struct V2 => IO2 @ (V::COUNT + ControllerParams::COUNT) {
            speed_ref: Real = real_input(
                "m/s",
                0.0,
                C,
                "The line's surface-speed reference, used with speed_ref_external (else ignored)"
            ),
        }
    }
}
use appended::{IO2, V2};

const N_FIRST: usize = V::COUNT + ControllerParams::COUNT;
const N_VARS: usize = N_FIRST + V2::COUNT;
const VAR_ROWS: [VarDef; N_VARS] = concat::<N_FIRST, { V2::COUNT }, N_VARS>(
    concat::<{ V::COUNT }, { ControllerParams::COUNT }, N_FIRST>(IO, param_rows(&ControllerParams::TABLE)),
    IO2,
);
/// TensionController's variable table: inputs and outputs, then the controller parameters.
pub static VARS: [VarDef; N_VARS] = VAR_ROWS;

/// The controller parameters in the FMU's values.
pub fn params_from(v: &Values) -> Result<ControllerParams, String> {
    ControllerParams::from_scalars(&v.scalars(&VARS, V::COUNT, ControllerParams::COUNT))
}

fn inputs_from(v: &Values) -> ControllerInputs {
    ControllerInputs {
        omega_u: v.real(V::omega_u),
        omega_r: v.real(V::omega_r),
        theta_u: v.real(V::theta_u),
        theta_r: v.real(V::theta_r),
        tension_meas: v.real(V::tension_meas),
        tension_ref: v.real(V::tension_ref),
        speed_ref: v.real(V2::speed_ref),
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

/// Most sample instants one doStep processes (about a quarter of a second of work), so no
/// single call can hang a host; split longer steps.
pub const MAX_SAMPLES_PER_CALL: u64 = 2_000_000;

/// The largest sample index the controller counts to (2^52: `k T_s` stays exact in a double).
const MAX_SAMPLE_INDEX: u64 = 1 << 52;

/// The TensionController FMU model.
#[derive(Clone, Debug)]
pub struct TensionController {
    ctrl: Controller,
    start_time: f64,
    /// The next sample instant not yet processed: the first `k` with `t_k` at or after the
    /// current time (within the tolerance).
    next_k: u64,
    /// The outputs of sample `next_k - 1`, shown while the time is between samples.
    held: ControllerOutputs,
}

/// What a serialized TensionController state holds beyond its variables.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TensionControllerState {
    ctrl: ControllerState,
    next_k: u64,
    held: ControllerOutputs,
}

impl TensionController {
    fn ts(&self) -> f64 {
        self.ctrl.params().sample_period
    }

    fn t_of(&self, k: u64) -> f64 {
        self.start_time + k as f64 * self.ts()
    }

    /// Whether the communication point `t` is the sample instant `next_k`.
    fn at_sample(&self, t: f64) -> bool {
        (t - self.t_of(self.next_k)).abs() <= SAMPLE_RTOL * self.ts()
    }

    /// Number of samples a step from `t` by `h` processes: those with `t_k < t + h − tol`.
    fn samples_in(&self, t: f64, h: f64) -> f64 {
        let end = t + h - SAMPLE_RTOL * self.ts();
        (webtension::numerics::ceil((end - self.start_time) / self.ts()) - self.next_k as f64).max(0.0)
    }
}

impl Model for TensionController {
    type State = TensionControllerState;
    const MAGIC: u64 = fmi2::instance_magic(&INFO, &VAR_ROWS);

    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn variables() -> &'static [VarDef] {
        &VARS
    }

    fn setup(values: &Values, start_time: f64) -> Result<Self, ModelError> {
        let mut ctrl = Controller::new(params_from(values)?)?;
        let inputs = inputs_from(values);
        ctrl.initialize(&inputs);
        let held = ctrl.outputs(0, &inputs);
        Ok(TensionController { ctrl, start_time, next_k: 0, held })
    }

    /// At a sample instant: from the state and the current inputs; between samples: held.
    fn outputs(&self, v: &mut Values, time: f64) -> Result<(), ModelError> {
        let o = if self.at_sample(time) { self.ctrl.outputs(self.next_k, &inputs_from(v)) } else { self.held };
        for (h, x) in [
            (V::u_u, o.u_u),
            (V::u_r, o.u_r),
            (V::tension_est, o.tension_est),
            (V::R_u_est, o.R_u_est),
            (V::R_r_est, o.R_r_est),
            (V::v_ref, o.v_ref),
            (V::J_u_est, o.J_u_est),
            (V::b_est, o.b_est),
            (V::C_est, o.C_est),
        ] {
            v.set_real(h, x);
        }
        Ok(())
    }

    /// A step may cover at most [`MAX_SAMPLES_PER_CALL`] samples.
    fn check_step(&self, _v: &Values, t: f64, h: f64) -> Result<(), ModelError> {
        let n = self.samples_in(t, h);
        if n > MAX_SAMPLES_PER_CALL as f64 || self.next_k as f64 + n > MAX_SAMPLE_INDEX as f64 {
            return Err(ModelError::error(format!(
                "a step of {h} s is {n:.3e} samples of {} s; at most {MAX_SAMPLES_PER_CALL:.0e} per call, so split the step",
                self.ts()
            )));
        }
        Ok(())
    }

    fn do_step(&mut self, v: &Values, t: f64, h: f64, events: &mut Events<'_>) -> Result<(), ModelError> {
        let inputs = inputs_from(v);
        let end = t + h - SAMPLE_RTOL * self.ts();
        // bounded by check_step: at most MAX_SAMPLES_PER_CALL iterations
        while self.t_of(self.next_k) < end {
            let k = self.next_k;
            let before = if events.enabled() { self.ctrl.friction_estimate().copied() } else { None };
            self.held = self.ctrl.sample(k, &inputs);
            self.next_k += 1;
            if let (Some(a), Some(b)) = (before, self.ctrl.friction_estimate()) {
                friction_events(a, b, self.t_of(k), events);
            }
        }
        Ok(())
    }

    fn state(&self) -> TensionControllerState {
        TensionControllerState { ctrl: self.ctrl.state(), next_k: self.next_k, held: self.held }
    }

    fn restore(values: &Values, start_time: f64, time: f64, state: TensionControllerState) -> Result<Self, ModelError> {
        let ctrl = Controller::from_state(params_from(values)?, &state.ctrl)?;
        let m = TensionController { ctrl, start_time, next_k: state.next_k, held: state.held };
        let tol = SAMPLE_RTOL * m.ts();
        let k = state.next_k;
        if k > MAX_SAMPLE_INDEX || m.t_of(k) < time - tol || (k > 0 && m.t_of(k - 1) >= time - tol) {
            return Err(ModelError::error(format!(
                "the controller's next sample index {k} does not belong to t = {time} s (samples of {} s since {start_time} s)",
                m.ts()
            )));
        }
        check_held(m.ctrl.params(), &m.held)?;
        Ok(m)
    }

    /// Tunable parameters changed between steps: effective from the next sample, no bump.
    fn retune(&mut self, values: &Values) -> Result<(), ModelError> {
        let t = self.t_of(self.next_k) - self.start_time;
        self.ctrl.retune(params_from(values)?, t)?;
        Ok(())
    }
}

/// The friction adaptation's events: learning starts or stops (both rolls slide or not), the
/// estimates come into use.
fn friction_events(a: FrictionEstimate, b: &FrictionEstimate, t: f64, events: &mut Events<'_>) {
    if a.in_use != b.in_use {
        events.log(format_args!(
            "t = {t:.3} s: friction estimates in use by the observer: b = {:.4e} N.m.s/rad, C = {:.4e} N.m",
            b.theta[0], b.theta[1]
        ));
    }
    if (a.sliding > 0) != (b.sliding > 0) {
        let what = if b.sliding > 0 {
            "both rolls slide: friction adaptation learns"
        } else {
            "a roll is at rest: friction adaptation paused"
        };
        events.log(format_args!("t = {t:.3} s: {what} (b = {:.4e}, C = {:.4e})", b.theta[0], b.theta[1]));
    }
}

/// Held outputs of a restored state must be outputs the controller could have produced: finite,
/// and within the bounds that hold for any input and any retuning. The voltages are held from a
/// sample that may have used a larger (since lowered, tunable) `u_max`, and a roll that turned
/// backwards (`theta_u < 0`) gives radii and inertias above the full roll's, so those have no
/// upper bound here.
fn check_held(p: &ControllerParams, o: &ControllerOutputs) -> Result<(), String> {
    let radius = p.radius_estimator();
    let checks = [
        ("u_u", o.u_u, f64::NEG_INFINITY, f64::INFINITY),
        ("u_r", o.u_r, f64::NEG_INFINITY, f64::INFINITY),
        ("tension_est", o.tension_est, f64::NEG_INFINITY, f64::INFINITY),
        ("R_u_est", o.R_u_est, p.R_core, f64::INFINITY),
        ("R_r_est", o.R_r_est, p.R_r0.min(p.R_core), f64::INFINITY),
        ("v_ref", o.v_ref, 0.0, f64::INFINITY),
        ("J_u_est", o.J_u_est, radius.min_inertia(), f64::INFINITY),
    ];
    for (name, x, lo, hi) in checks {
        if !x.is_finite() || x < lo || x > hi {
            return Err(format!("the held output {name} = {x} is outside [{lo}, {hi}]"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::testutil::{my_log, TestHost, ERROR, OK};
    use crate::fmi2::{craft_state, Phase};

    #[test]
    fn table_starts_are_the_controller_defaults() {
        assert_eq!(params_from(&Values::from_table(&VARS)).unwrap(), ControllerParams::default());
    }

    /// A real controller state after `n` samples of rest inputs, as its model holds it.
    fn real_state(n: u64) -> (Values, TensionControllerState) {
        let values = Values::from_table(&VARS);
        let mut m = TensionController::setup(&values, 0.0).unwrap();
        m.do_step(&values, 0.0, n as f64 * 1e-3, &mut Events::off()).unwrap();
        (values, m.state())
    }

    fn refused(time: f64, values: Values, state: TensionControllerState, words: &str) {
        let host = TestHost::<TensionController>::initialized();
        let before = my_log().len();
        let buf = craft_state::<TensionController>(Phase::StepComplete, time, 0.0, values, Some(state));
        assert_eq!(host.restore(&buf), ERROR);
        let log = my_log()[before..].join("\n");
        assert!(log.contains(words), "expected {words:?} in {log}");
        // the instance is unchanged and usable
        assert_eq!(host.do_step(0.0, 1e-3), OK);
    }

    /// Found by fuzzing (docs/fuzzing.md): time 2^54 and next_k 2^64 - 5 with a valid checksum hung doStep.
    #[test]
    fn a_sample_counter_that_does_not_belong_to_the_time_is_refused() {
        let (values, mut st) = real_state(10);
        st.next_k = u64::MAX - 4;
        refused(2f64.powi(54), values.clone(), st.clone(), "next sample index");
        st.next_k = 11; // one ahead of t = 10 ms
        refused(0.01, values, st, "next sample index");
    }

    /// Finding 2: a NaN or negative u_max inside the payload made doStep panic in clamp. The
    /// limits are no longer in the payload (rebuilt from the validated parameters); what is, is
    /// checked against them.
    #[test]
    fn integrals_beyond_the_validated_limit_are_refused() {
        let (values, mut st) = real_state(10);
        st.ctrl.tension_integral = 10.5;
        refused(0.01, values.clone(), st.clone(), "tension_integral");
        st.ctrl.tension_integral = f64::NAN;
        refused(0.01, values, st, "tension_integral = NaN");
    }

    /// Finding 3: NaN internals were accepted and gave NaN outputs with fmi2OK.
    #[test]
    fn non_finite_internals_and_impossible_held_outputs_are_refused() {
        let (values, st) = real_state(10);
        let mut bad = st.clone();
        bad.ctrl.z = f64::NAN;
        refused(0.01, values.clone(), bad, "z = NaN");
        let mut bad = st.clone();
        bad.held.R_u_est = 0.001; // inside the core
        refused(0.0105, values.clone(), TensionControllerState { next_k: 11, ..bad }, "R_u_est");
        // a tampered parameter among the variables: NaN is refused by its bound check
        let mut v = values;
        let i = VARS.iter().position(|d| d.name == "u_max").unwrap();
        v.put(i, crate::fmi2::Value::Real(f64::NAN));
        refused(0.01, v, st, "u_max");
    }

    #[test]
    fn a_real_state_restores() {
        let (values, st) = real_state(10);
        let host = TestHost::<TensionController>::initialized();
        let buf = craft_state::<TensionController>(Phase::StepComplete, 0.01, 0.0, values, Some(st));
        assert_eq!(host.restore(&buf), OK);
        // and what it serializes restores into another instance, bit for bit
        let other = TestHost::<TensionController>::initialized();
        assert_eq!(other.restore(&host.serialize()), OK);
        for h in [&host, &other] {
            assert_eq!(h.do_step(0.01, 0.5e-3), OK);
        }
        assert_eq!(host.get_real(&["u_u", "u_r", "tension_est"]), other.get_real(&["u_u", "u_r", "tension_est"]));
    }

    /// Case 5's estimates are part of the FMU state: they survive serialization bit for bit.
    #[test]
    fn friction_estimates_round_trip_through_a_serialized_state() {
        let idx = |n: &str| VARS.iter().position(|d| d.name == n).unwrap();
        let mut values = Values::from_table(&VARS);
        values.put(idx("friction_adaptation"), crate::fmi2::Value::Boolean(true));
        values.put(idx("b_hat"), crate::fmi2::Value::Real(0.0));
        values.put(idx("C_hat"), crate::fmi2::Value::Real(0.0));
        let mut m = TensionController::setup(&values, 0.0).unwrap();
        let mut v = values.clone();
        for k in 0..3000u64 {
            let t = k as f64 * 1e-3;
            v.set_real(V::omega_u, 5.0 + 20.0 * t);
            v.set_real(V::omega_r, 14.0 + 56.0 * t);
            m.do_step(&v, t, 1e-3, &mut Events::off()).unwrap();
        }
        let st = m.state();
        let f = st.ctrl.friction.expect("an estimator");
        assert!(f.sliding > 0 && f.theta != [0.0, 0.0], "it learnt something: {f:?}");
        let host = TestHost::<TensionController>::initialized();
        let buf = craft_state::<TensionController>(Phase::StepComplete, 3.0, 0.0, v, Some(st));
        assert_eq!(host.restore(&buf), OK, "{:?}", my_log());
        let other = TestHost::<TensionController>::initialized();
        assert_eq!(other.restore(&host.serialize()), OK);
        for h in [&host, &other] {
            assert_eq!(h.do_step(3.0, 1e-3), OK);
        }
        let names = ["b_est", "C_est", "u_u"];
        assert_eq!(host.get_real(&names), other.get_real(&names));
        // a state whose estimator does not fit friction_adaptation is refused
        let mut no = m.state();
        no.ctrl.friction = None;
        let buf = craft_state::<TensionController>(Phase::StepComplete, 3.0, 0.0, values, Some(no));
        assert_eq!(host.restore(&buf), ERROR);
    }

    /// Found by fuzzing (calls_controller, docs/fuzzing.md): held outputs the controller
    /// reaches were refused on restore: radius and inertia estimates above the full roll's
    /// after the unwind roll turned backwards (theta_u < 0), and voltages above a u_max that
    /// was lowered (it is tunable) after the sample that produced them.
    #[test]
    fn held_outputs_after_a_backward_turn_or_a_lowered_u_max_restore() {
        let host = TestHost::<TensionController>::initialized();
        assert_eq!(host.set_real(&["theta_u"], &[-1e3]), OK);
        for k in 0..10 {
            assert_eq!(host.do_step(k as f64 * 1e-3, 1e-3), OK);
        }
        // between samples: the outputs shown are the held ones
        assert_eq!(host.do_step(0.01, 0.5e-3), OK);
        let (s, y) = host.get_real(&["R_u_est", "J_u_est", "u_u"]);
        assert_eq!(s, OK);
        let p = ControllerParams::default();
        assert!(y[0] > p.R_u0 && y[1] > p.radius_estimator().max_inertia(), "{y:?}");
        let bytes = host.serialize();
        assert_eq!(host.restore(&bytes), OK, "{:?}", my_log());
        // lower u_max below the held voltage
        let lower = y[2].abs() / 2.0;
        assert!(lower > 0.0, "a voltage is held: {y:?}");
        assert_eq!(host.set_real(&["u_max"], &[lower]), OK, "{:?}", my_log());
        let (s, u) = host.get_real(&["u_u"]);
        assert_eq!((s, u[0]), (OK, y[2]), "the held voltage is still shown");
        let bytes = host.serialize();
        assert_eq!(host.restore(&bytes), OK, "{:?}", my_log());
        let other = TestHost::<TensionController>::initialized();
        assert_eq!(other.restore(&bytes), OK);
        assert_eq!(other.get_real(&["u_u"]), (OK, vec![y[2]]));
    }
}
