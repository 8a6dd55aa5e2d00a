//! WebPlant: the web transport of [`webtension::plant`] bound to the FMI export layer.
//!
//! Variables: the inputs and outputs below, then every row of [`PlantParams`] (value
//! reference = position). The model owns a [`Plant`] and the load cell's noise source.

use crate::fmi2::{
    self, concat, param_rows, param_vr, Events, Model, ModelError, ModelInfo, Values, VarDef, Variability,
};
use crate::var_table;
use serde::{Deserialize, Serialize};
use webtension::params::ParamSet;
use webtension::plant::{LoadCellNoise, Plant, PlantParams, PlantState};

const C: Variability = Variability::Continuous;

/// Value reference of the plant parameter `name`.
const fn p(name: &str) -> usize {
    param_vr(V::COUNT, &PlantParams::TABLE, name)
}

// The input start values are the voltages whose torques balance the default tension_0 on both
// rolls (u = R t_0 / K with R_u0 = 0.035 m, R_r0 = 0.0125 m, K = 0.01 kgf m/V, t_0 = 0.5 kgf),
// so the plant left alone with its defaults is at rest (with zero voltages the web would pull
// the empty rewind core backwards, which is an error).
var_table! {
    /// Typed handles of WebPlant's inputs and outputs.
    pub struct V => IO {
        u_u: Real = real_input("V", 0.035 * 0.5 / 0.01, C, "Unwind drive voltage (torque command; positive brakes the web)"),
        u_r: Real = real_input("V", 0.0125 * 0.5 / 0.01, C, "Rewind drive voltage (positive winds the web on)"),
        // Initially the rolls are at rest at angle 0: speeds and angles depend on nothing.
        omega_u: Real = real_output("rad/s", C, "Unwind roll speed (encoder)").init_depends(&[]),
        omega_r: Real = real_output("rad/s", C, "Rewind roll speed (encoder)").init_depends(&[]),
        theta_u: Real = real_output("rad", C, "Unwind roll angle since start (encoder)").init_depends(&[]),
        theta_r: Real = real_output("rad", C, "Rewind roll angle since start (encoder)").init_depends(&[]),
        tension: Real = real_output("N", C, "Web tension at the load cell")
            .display("kgf")
            .min(0.0)
            .init_depends(&[p("tension_0"), p("web_attached")]),
        v_u: Real = real_output("m/s", C, "Surface speed of the unwind roll").init_depends(&[]),
        v_r: Real = real_output("m/s", C, "Surface speed of the rewind roll").init_depends(&[]),
        R_u: Real = real_output("m", C, "True unwind roll radius").init_depends(&[p("R_u0")]),
        R_r: Real = real_output("m", C, "True rewind roll radius").init_depends(&[p("R_r0"), p("R_core")]),
    }
}

const N_VARS: usize = V::COUNT + PlantParams::COUNT;
const VAR_ROWS: [VarDef; N_VARS] =
    concat::<{ V::COUNT }, { PlantParams::COUNT }, N_VARS>(IO, param_rows(&PlantParams::TABLE));
/// WebPlant's variable table: inputs and outputs, then the plant parameters.
pub static VARS: [VarDef; N_VARS] = VAR_ROWS;

/// The plant parameters in the FMU's values.
pub fn params_from(v: &Values) -> Result<PlantParams, String> {
    PlantParams::from_scalars(&v.scalars(&VARS, V::COUNT, PlantParams::COUNT))
}

static INFO: ModelInfo = ModelInfo {
    model_identifier: "WebPlant",
    description: "Direct unwind/rewind web transport (Lin 2003, eqs. 1-8, 29-32): web tension, roll speeds and angles, stick-slip friction, roll radius and inertia, unwind eccentricity",
    version: env!("CARGO_PKG_VERSION"),
    default_start: 0.0,
    default_stop: 10.0,
    default_step: 1e-3,
    documentation: include_str!("plant_doc.html"),
};

/// The WebPlant FMU model.
#[derive(Clone, Debug)]
pub struct WebPlant {
    plant: Plant,
    noise: LoadCellNoise,
}

/// What a serialized WebPlant state holds beyond its variables.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WebPlantState {
    plant: PlantState,
    noise: LoadCellNoise,
}

impl WebPlant {
    fn new(params: PlantParams) -> Result<WebPlant, ModelError> {
        let noise = LoadCellNoise::new(params.noise_lc, params.noise_seed as u64);
        Ok(WebPlant { plant: Plant::new(params)?, noise })
    }
}

impl Model for WebPlant {
    type State = WebPlantState;
    const MAGIC: u64 = fmi2::instance_magic(&INFO, &VAR_ROWS);

    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn variables() -> &'static [VarDef] {
        &VARS
    }

    fn setup(values: &Values, _start_time: f64) -> Result<Self, ModelError> {
        WebPlant::new(params_from(values)?)
    }

    fn outputs(&self, v: &mut Values, _time: f64) -> Result<(), ModelError> {
        let o = self.plant.outputs();
        v.set_real(V::omega_u, o.omega_u);
        v.set_real(V::omega_r, o.omega_r);
        v.set_real(V::theta_u, o.theta_u);
        v.set_real(V::theta_r, o.theta_r);
        // A load cell reads no less than 0 even with noise.
        v.set_real(V::tension, (o.tension + self.noise.sample()).max(0.0));
        v.set_real(V::v_u, o.v_u);
        v.set_real(V::v_r, o.v_r);
        v.set_real(V::R_u, o.R_u);
        v.set_real(V::R_r, o.R_r);
        Ok(())
    }

    fn check_step(&self, _v: &Values, _time: f64, h: f64) -> Result<(), ModelError> {
        match self.plant.check_substeps(h) {
            Ok(()) => Ok(()),
            Err(e) => Err(ModelError::error(e.to_string())),
        }
    }

    fn do_step(&mut self, v: &Values, time: f64, h: f64, events: &mut Events<'_>) -> Result<(), ModelError> {
        // the state before the step, only to tell the events
        let before = if events.enabled() { Some(self.plant.state) } else { None };
        self.plant.advance(v.real(V::u_u), v.real(V::u_r), h).map_err(|e| ModelError::error(e.to_string()))?;
        self.noise.draw();
        if let Some(before) = before {
            let after = self.plant.state;
            let t = time + h;
            for (roll, w0, w1) in [("unwind", before.omega_u, after.omega_u), ("rewind", before.omega_r, after.omega_r)]
            {
                if w0 == 0.0 && w1 != 0.0 {
                    events.log(format_args!("t = {t:.6} s: {roll} roll breaks away (omega = {w1:.3e} rad/s)"));
                } else if w0 != 0.0 && w1 == 0.0 {
                    events.log(format_args!("t = {t:.6} s: {roll} roll sticks"));
                }
            }
            if self.plant.params().web_attached && (before.tension > 0.0) != (after.tension > 0.0) {
                let what = if after.tension > 0.0 { "taut again" } else { "goes slack (tension held at 0)" };
                events.log(format_args!("t = {t:.6} s: web {what}"));
            }
        }
        Ok(())
    }

    /// Tunable parameters (friction, torque constants, eccentricity) changed between steps:
    /// in effect from the next instant, the state kept.
    fn retune(&mut self, values: &Values) -> Result<(), ModelError> {
        self.plant.set_params(params_from(values)?)?;
        Ok(())
    }

    fn state(&self) -> WebPlantState {
        WebPlantState { plant: self.plant.state, noise: self.noise.clone() }
    }

    fn restore(values: &Values, _start_time: f64, _time: f64, state: WebPlantState) -> Result<Self, ModelError> {
        let mut m = WebPlant::new(params_from(values)?)?;
        m.plant.check_state(&state.plant)?;
        if state.noise.sd() != m.noise.sd() || !state.noise.is_consistent() {
            return Err(ModelError::error("the load-cell noise state does not belong to noise_lc"));
        }
        m.plant.state = state.plant;
        m.noise = state.noise;
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::testutil::{my_log, TestHost, ERROR, OK};
    use crate::fmi2::{craft_state, Phase, Start};

    /// Found by fuzzing (docs/fuzzing.md): a state with NaN tension or speeds, or Inf, was accepted.
    #[test]
    fn non_finite_or_impossible_plant_states_are_refused() {
        let values = Values::from_table(&VARS);
        let m = WebPlant::setup(&values, 0.0).unwrap();
        let good = m.state();
        type Edit = fn(&mut WebPlantState);
        let cases: Vec<(Edit, &str)> = vec![
            (|s| s.plant.tension = f64::NAN, "not finite"),
            (|s| s.plant.omega_u = f64::NAN, "not finite"),
            (|s| s.plant.omega_r = f64::INFINITY, "not finite"),
            (|s| s.plant.tension = -1.0, "must be >= 0"),
            (|s| s.plant.theta_u = 1e9, "unwind roll reached its core"),
            (|s| s.plant.tension_lc = 3.0, "load-cell state equals the tension"),
        ];
        for (edit, words) in cases {
            let host = TestHost::<WebPlant>::initialized();
            let mut st = good.clone();
            edit(&mut st);
            let before = my_log().len();
            let buf = craft_state::<WebPlant>(Phase::StepComplete, 0.0, 0.0, values.clone(), Some(st));
            assert_eq!(host.restore(&buf), ERROR);
            let log = my_log()[before..].join("\n");
            assert!(log.contains(words), "expected {words:?} in {log}");
            assert_eq!(host.do_step(0.0, 1e-3), OK);
        }
        let host = TestHost::<WebPlant>::initialized();
        let buf = craft_state::<WebPlant>(Phase::StepComplete, 0.0, 0.0, values, Some(good));
        assert_eq!(host.restore(&buf), OK);
    }

    /// Finding 5: a communication point 0.9 ms off at t = 1e6 s was accepted.
    #[test]
    fn a_communication_point_off_the_time_is_refused_at_any_magnitude() {
        let host = TestHost::<WebPlant>::new();
        // SAFETY: a live instance; FMI 2.0 calling sequence.
        unsafe {
            use crate::fmi2::abi;
            assert_eq!(abi::setup_experiment::<WebPlant>(host.c, 0, 0.0, 1e6, 0, 0.0), OK);
            assert_eq!(abi::enter_initialization_mode::<WebPlant>(host.c), OK);
            assert_eq!(abi::exit_initialization_mode::<WebPlant>(host.c), OK);
        }
        assert_eq!(host.do_step(1e6 + 9e-4, 1e-3), ERROR);
        assert_eq!(host.do_step(1e6, 1e-3), OK);
        let (s, y) = host.get_real(&["tension"]);
        assert_eq!(s, OK);
        assert!(y[0].is_finite());
    }

    #[test]
    fn table_starts_are_the_plant_defaults() {
        assert_eq!(params_from(&Values::from_table(&VARS)).unwrap(), PlantParams::default());
        // the parameter rows follow the inputs and outputs, in table order
        for (i, d) in PlantParams::TABLE.iter().enumerate() {
            let row = &VARS[V::COUNT + i];
            assert_eq!(row.name, d.name);
            assert!(matches!(row.start, Start::Real(_) | Start::Integer(_) | Start::Boolean(_)));
        }
    }

    #[test]
    fn magic_differs_from_the_controller() {
        assert_ne!(WebPlant::MAGIC, crate::models::controller::TensionController::MAGIC);
    }
}
