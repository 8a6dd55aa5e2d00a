//! WebPlant: the web transport of [`crate::plant`] bound to the FMI export layer.

use crate::fmi2::{Model, ModelInfo, VarDef, Values, Variability};
use crate::plant::{Plant, PlantParams};
use crate::var_table;
use crate::G0;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

// Defaults of MODEL.md §4, as constants so the variable table (and so the XML) can carry
// them; `tests::table_starts_are_the_plant_defaults` ties them to `PlantParams::default()`.
const L0: f64 = 0.3;
const K0: f64 = 9468.5;
const H0: f64 = 40e-6;
const RHO0: f64 = 1390.0;
const W0: f64 = K0 * L0 / (4.0e9 * H0);
const RU0: f64 = 0.035;
const RCORE: f64 = 0.0125;
const JFIX0: f64 = 7.5e-5 * G0 - 0.5 * PI * RHO0 * W0 * (RU0 * RU0 * RU0 * RU0 - RCORE * RCORE * RCORE * RCORE);
const WU0: f64 = RHO0 * W0 * PI * (RU0 * RU0 - RCORE * RCORE) * G0;
const C0: f64 = 3.5e-3 * G0;
const B0: f64 = 5.0e-5 * G0;
const KM0: f64 = 0.01 * G0;

const C: Variability = Variability::Continuous;

var_table!(VARS, V {
    // Start values: the voltages whose torques balance the default tension_0 on both rolls, so
    // the plant left alone with its defaults is at rest (with zero voltages the web would pull
    // the empty rewind core backwards, which is an error).
    u_u = VarDef::real_input("u_u", "V", RU0 * 0.5 / 0.01, C, "Unwind drive voltage (torque command; positive brakes the web)"),
    u_r = VarDef::real_input("u_r", "V", RCORE * 0.5 / 0.01, C, "Rewind drive voltage (positive winds the web on)"),
    // Initially the rolls are at rest at angle 0: speeds and angles depend on nothing.
    omega_u = VarDef::real_output("omega_u", "rad/s", C, "Unwind roll speed (encoder)").init_depends(&[]),
    omega_r = VarDef::real_output("omega_r", "rad/s", C, "Rewind roll speed (encoder)").init_depends(&[]),
    theta_u = VarDef::real_output("theta_u", "rad", C, "Unwind roll angle since start (encoder)").init_depends(&[]),
    theta_r = VarDef::real_output("theta_r", "rad", C, "Rewind roll angle since start (encoder)").init_depends(&[]),
    tension = VarDef::real_output("tension", "N", C, "Web tension at the load cell")
        .display("kgf")
        .min(0.0)
        .init_depends(&[V::tension_0 as usize, V::web_attached as usize]),
    v_u = VarDef::real_output("v_u", "m/s", C, "Surface speed of the unwind roll").init_depends(&[]),
    v_r = VarDef::real_output("v_r", "m/s", C, "Surface speed of the rewind roll").init_depends(&[]),
    R_u = VarDef::real_output("R_u", "m", C, "True unwind roll radius").init_depends(&[V::R_u0 as usize]),
    R_r = VarDef::real_output("R_r", "m", C, "True rewind roll radius").init_depends(&[V::R_r0 as usize, V::R_core as usize]),
    tension_0 = VarDef::real_param("tension_0", "N", 0.5 * G0, "Initial web tension, rolls at rest").display("kgf").min(0.0),
    L = VarDef::real_param("L", "m", L0, "Total free web length between the rolls").min(0.0),
    K = VarDef::real_param("K", "N/m", K0, "Web spring constant (K L = E A)").min(0.0),
    R_u0 = VarDef::real_param("R_u0", "m", RU0, "Initial unwind roll radius").min(0.0),
    R_r0 = VarDef::real_param("R_r0", "m", RCORE, "Initial rewind roll radius").min(0.0),
    R_core = VarDef::real_param("R_core", "m", RCORE, "Core radius of both rolls").min(0.0),
    h = VarDef::real_param("h", "m", H0, "Web thickness").min(0.0),
    rho = VarDef::real_param("rho", "kg/m3", RHO0, "Web density (roll inertia only)").min(0.0),
    w = VarDef::real_param("w", "m", W0, "Web width (roll inertia only)").min(0.0),
    J_fix_u = VarDef::real_param("J_fix_u", "kg.m2", JFIX0, "Unwind motor + hub inertia (without web)").min(0.0),
    J_fix_r = VarDef::real_param("J_fix_r", "kg.m2", JFIX0, "Rewind motor + hub inertia (without web)").min(0.0),
    b_u = VarDef::real_param("b_u", "N.m.s/rad", B0, "Unwind bearing (viscous) friction coefficient").min(0.0),
    b_r = VarDef::real_param("b_r", "N.m.s/rad", B0, "Rewind bearing (viscous) friction coefficient").min(0.0),
    C_u = VarDef::real_param("C_u", "N.m", C0, "Unwind Coulomb friction torque").min(0.0),
    C_r = VarDef::real_param("C_r", "N.m", C0, "Rewind Coulomb friction torque").min(0.0),
    C_su = VarDef::real_param("C_su", "N.m", C0, "Unwind static (breakaway) friction torque").min(0.0),
    C_sr = VarDef::real_param("C_sr", "N.m", C0, "Rewind static (breakaway) friction torque").min(0.0),
    K_u = VarDef::real_param("K_u", "N.m/V", KM0, "Unwind motor torque constant").min(0.0),
    K_r = VarDef::real_param("K_r", "N.m/V", KM0, "Rewind motor torque constant").min(0.0),
    W_u = VarDef::real_param("W_u", "N", WU0, "Weight of the unwind roll (eccentricity torque)").min(0.0),
    e_u = VarDef::real_param("e_u", "m", 0.0, "Eccentricity of the unwind roll").min(0.0),
    phi_u = VarDef::real_param("phi_u", "rad", 0.0, "Initial angle of the eccentricity"),
    omega_eps = VarDef::real_param("omega_eps", "rad/s", 1e-4, "Karnopp stick window: |omega| below it counts as at rest").min(0.0),
    max_step = VarDef::real_param("max_step", "s", crate::plant::MAX_STEP_DEFAULT, "Largest internal RK4 sub-step").min(0.0),
    tau_lc = VarDef::real_param("tau_lc", "s", 0.0, "Load-cell first-order lag time constant (0: ideal load cell)").min(0.0),
    noise_lc = VarDef::real_param("noise_lc", "N", 0.0, "Load-cell noise: standard deviation of white Gaussian noise added to tension, one draw per communication step (0: off)").min(0.0),
    noise_seed = VarDef::int_param("noise_seed", 1, 0, i32::MAX, "Seed of the load-cell noise (same seed, same noise)"),
    web_attached = VarDef::bool_param("web_attached", true, "false detaches the web: rolls run alone (friction identification)"),
});

/// Reads the plant parameters from the FMU's values.
pub fn params_from(v: &Values) -> PlantParams {
    PlantParams {
        L: v.real(V::L),
        K: v.real(V::K),
        R_u0: v.real(V::R_u0),
        R_r0: v.real(V::R_r0),
        R_core: v.real(V::R_core),
        h: v.real(V::h),
        rho: v.real(V::rho),
        w: v.real(V::w),
        J_fix_u: v.real(V::J_fix_u),
        J_fix_r: v.real(V::J_fix_r),
        b_u: v.real(V::b_u),
        b_r: v.real(V::b_r),
        C_u: v.real(V::C_u),
        C_r: v.real(V::C_r),
        C_su: v.real(V::C_su),
        C_sr: v.real(V::C_sr),
        K_u: v.real(V::K_u),
        K_r: v.real(V::K_r),
        W_u: v.real(V::W_u),
        e_u: v.real(V::e_u),
        phi_u: v.real(V::phi_u),
        omega_eps: v.real(V::omega_eps),
        max_step: v.real(V::max_step),
        tension_0: v.real(V::tension_0),
        tau_lc: v.real(V::tau_lc),
        web_attached: v.boolean(V::web_attached),
    }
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
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WebPlant {
    plant: Plant,
    /// Load-cell noise: standard deviation, generator state, current sample [N].
    noise_sd: f64,
    rng: u64,
    noise: f64,
}

/// splitmix64: a small, well-known generator; its whole state is one u64, so the noise is
/// part of the FMU state (save/restore and serialization reproduce it).
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal draw (Box-Muller) from two uniform draws in (0, 1].
fn gaussian(state: &mut u64) -> f64 {
    let u = |s: &mut u64| ((splitmix64(s) >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
    let (u1, u2) = (u(state), u(state));
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

impl WebPlant {
    fn draw_noise(&mut self) {
        self.noise = if self.noise_sd > 0.0 { self.noise_sd * gaussian(&mut self.rng) } else { 0.0 };
    }
}

impl Model for WebPlant {
    fn info() -> &'static ModelInfo {
        &INFO
    }

    fn variables() -> &'static [VarDef] {
        VARS
    }

    fn setup(values: &Values, _start_time: f64) -> Result<Self, String> {
        let mut m = WebPlant {
            plant: Plant::new(params_from(values))?,
            noise_sd: values.real(V::noise_lc),
            rng: values.integer(V::noise_seed) as u64,
            noise: 0.0,
        };
        m.draw_noise();
        Ok(m)
    }

    fn outputs(&self, v: &mut Values, _time: f64) -> Result<(), String> {
        let o = self.plant.outputs();
        v.set_real(V::omega_u, o.omega_u);
        v.set_real(V::omega_r, o.omega_r);
        v.set_real(V::theta_u, o.theta_u);
        v.set_real(V::theta_r, o.theta_r);
        // A load cell reads no less than 0 even with noise.
        v.set_real(V::tension, (o.tension + self.noise).max(0.0));
        v.set_real(V::v_u, o.v_u);
        v.set_real(V::v_r, o.v_r);
        v.set_real(V::R_u, o.R_u);
        v.set_real(V::R_r, o.R_r);
        Ok(())
    }

    fn check_step(&self, _v: &Values, _time: f64, h: f64) -> Result<(), String> {
        self.plant.substeps(h).map(|_| ()).map_err(|e| e.to_string())
    }

    fn check_restored(&self, v: &Values) -> Result<(), String> {
        if params_from(v) != self.plant.params || self.noise_sd != v.real(V::noise_lc) {
            return Err("its plant parameters differ from its variables".into());
        }
        if !self.noise.is_finite() {
            return Err("its load-cell noise sample is not finite".into());
        }
        self.plant.params.validate()?;
        // the RHS rejects non-finite states and radii past the cores
        self.plant.derivatives(&self.plant.state, 0.0, 0.0).map(|_| ()).map_err(|e| e.to_string())
    }

    fn do_step(&mut self, v: &Values, time: f64, h: f64, events: &mut Vec<String>) -> Result<(), String> {
        let before = self.plant.state;
        self.plant.advance(v.real(V::u_u), v.real(V::u_r), h).map_err(|e| e.to_string())?;
        let after = self.plant.state;
        self.draw_noise();
        let t = time + h;
        for (roll, w0, w1) in [("unwind", before.omega_u, after.omega_u), ("rewind", before.omega_r, after.omega_r)] {
            if w0 == 0.0 && w1 != 0.0 {
                events.push(format!("t = {t:.6} s: {roll} roll breaks away (omega = {w1:.3e} rad/s)"));
            } else if w0 != 0.0 && w1 == 0.0 {
                events.push(format!("t = {t:.6} s: {roll} roll sticks"));
            }
        }
        if self.plant.params.web_attached && (before.tension > 0.0) != (after.tension > 0.0) {
            events.push(format!("t = {t:.6} s: web {}", if after.tension > 0.0 { "taut again" } else { "goes slack (tension held at 0)" }));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_starts_are_the_defaults_and_cover_every_parameter() {
        crate::models::assert_table_is_default(VARS, &params_from(&Values::from_table(VARS)), &PlantParams::default(), 1e-15);
    }
}
