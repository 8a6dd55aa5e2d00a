//! The plant and the controller of this crate coupled directly, without FMI, exactly as the two
//! FMUs are coupled (docs/interface.md §4): at each sample the controller reads the plant's
//! outputs and the plant takes the controller's voltages, held for one sample period.
#![allow(non_snake_case)] // the paper's symbols (R_u, J_u, K_pt, T_s, ...)

use crate::control::{Controller, ControllerInputs, ControllerOutputs, ControllerParams, Feedback};
use crate::plant::{Plant, PlantParams};

/// A start-up of docs/model.md §5 in plain Rust.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// The plant.
    pub plant: Plant,
    /// The controller.
    pub controller: Controller,
    tension_ref: f64,
    k: u64,
}

impl ClosedLoop {
    /// The start-up at set point `tension_ref` \[N\]: the plant starts at rest with the initial
    /// tension of docs/model.md §5 (`t_ref + (C_su − Ĉ)/R_u0` under observer feedback, `t_ref`
    /// under load-cell feedback), the controller bumpless at that state.
    pub fn startup(plant: PlantParams, controller: ControllerParams, tension_ref: f64) -> Result<ClosedLoop, String> {
        let tension_0 = match controller.feedback {
            Feedback::LoadCell => tension_ref,
            _ => tension_ref + (plant.C_su - controller.C_hat) / plant.R_u0,
        };
        let plant = Plant::new(PlantParams { tension_0, ..plant })?;
        let mut c = ClosedLoop { plant, controller: Controller::new(controller)?, tension_ref, k: 0 };
        let inputs = c.inputs();
        c.controller.initialize(&inputs);
        Ok(c)
    }

    /// The controller's inputs now: the plant's encoders and load cell, the set point.
    pub fn inputs(&self) -> ControllerInputs {
        let y = self.plant.outputs();
        ControllerInputs {
            omega_u: y.omega_u,
            omega_r: y.omega_r,
            theta_u: y.theta_u,
            theta_r: y.theta_r,
            tension_meas: y.tension,
            tension_ref: self.tension_ref,
            speed_ref: 0.0,
        }
    }

    /// Time of the next sample \[s\].
    pub fn time(&self) -> f64 {
        self.k as f64 * self.controller.params().sample_period
    }

    /// One sample: the controller's outputs at this sample, then the plant advanced by one sample
    /// period with them. Returns the outputs.
    pub fn step(&mut self) -> Result<ControllerOutputs, String> {
        let inputs = self.inputs();
        let out = self.controller.sample(self.k, &inputs);
        let T_s = self.controller.params().sample_period;
        self.plant.advance(out.u_u, out.u_r, T_s).map_err(|e| format!("at t = {:.3} s: {e}", self.time()))?;
        self.k += 1;
        Ok(out)
    }
}
