//! Friction identification (31), Fig. 10: the unwind drive in torque mode with no web, a
//! series of voltages, the steady speed at each; `K_u |u_u| = C + b ω` fitted by least squares.
//!
//! With no web the unwind roll's equation is `J_u dω_u/dt = −K_u u_u − b ω_u − C sgn(ω_u)`
//! (positive `u_u` brakes), so the roll turns forward for `u_u < 0`; each voltage of the
//! series is applied as `u_u = −|V|`. Voltages whose torque does not overcome static
//! friction leave the roll stuck; they are reported and left out of the fit (the paper's
//! "amount of motor torque required to overcome the Coulomb friction before the motor
//! starts up").
//!
//! The plant can be driven through `WebPlant.fmu` (the deliverable, loaded with the fmi-rs
//! importer exactly as a host would) or through the Rust plant model directly.

use super::params::FrictionIdSpec;
use crate::error::DesignError;
use serde::Serialize;
use std::path::Path;
use webtension::params::{ParamSet, Scalar};
use webtension::plant::{Plant, PlantParams, PlantState};

#[derive(Debug, Clone, Serialize)]
pub struct FrictionSample {
    /// applied voltage \[V\] (negative: drives the unwind roll forward)
    pub u: f64,
    /// drive torque K_u |u| \[N m\]
    pub torque: f64,
    /// steady speed \[rad/s\]
    pub omega: f64,
    /// simulated time it took to settle \[s\]
    pub settle_time: f64,
    /// roll stayed stuck (not used in the fit)
    pub stuck: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct FrictionId {
    pub samples: Vec<FrictionSample>,
    /// bearing (viscous) coefficient, slope \[N m s/rad\]
    pub b: f64,
    /// Coulomb torque, intercept \[N m\]
    pub C: f64,
    /// RMS residual of the line fit \[N m\]
    pub rms_residual: f64,
    /// `"fmu:<path>"` or `"rust-plant"`
    pub source: String,
}

/// Least-squares line `torque = C + b ω`. Returns (b, C, rms residual).
pub fn fit_line(omega: &[f64], torque: &[f64]) -> Result<(f64, f64, f64), DesignError> {
    let n = omega.len();
    if n < 2 || torque.len() != n {
        return Err(DesignError::infeasible("friction fit", format!("needs ≥ 2 moving samples (got {n})")));
    }
    let nf = n as f64;
    let mx = omega.iter().sum::<f64>() / nf;
    let my = torque.iter().sum::<f64>() / nf;
    let sxx: f64 = omega.iter().map(|x| (x - mx) * (x - mx)).sum();
    let sxy: f64 = omega.iter().zip(torque).map(|(x, y)| (x - mx) * (y - my)).sum();
    // written with is_nan so that a NaN spread is refused too
    if sxx.is_nan() || sxx <= 0.0 {
        return Err(DesignError::infeasible("friction fit", "all steady speeds are equal"));
    }
    let b = sxy / sxx;
    let c = my - b * mx;
    let rms = (omega.iter().zip(torque).map(|(x, y)| (y - c - b * x).powi(2)).sum::<f64>() / nf).sqrt();
    Ok((b, c, rms))
}

/// Drive a plant (given as "apply voltage, advance by dt, return ω_u") through the voltage
/// series; each voltage is held until the speed has settled.
pub fn run_series<F>(
    spec: &FrictionIdSpec,
    K_u: f64,
    omega_eps: f64,
    mut advance: F,
    source: String,
) -> Result<FrictionId, DesignError>
where
    F: FnMut(f64, f64) -> Result<f64, DesignError>,
{
    let dt = spec.step;
    let per_second = (1.0 / dt).round().max(1.0) as usize;
    let mut samples = Vec::new();
    let mut omega = 0.0;
    for &v in &spec.voltages {
        let u = -v.abs();
        let mut t = 0.0;
        let mut last_second = f64::NAN;
        let cap = 20.0 * spec.settle_time;
        loop {
            for _ in 0..per_second {
                omega = advance(u, dt)?;
                t += dt;
            }
            if t >= spec.settle_time
                && last_second.is_finite()
                && (omega - last_second).abs() <= 1e-6 * (1.0 + omega.abs())
            {
                break;
            }
            if t >= cap {
                return Err(DesignError::infeasible(
                    "friction identification",
                    format!("speed did not settle within {cap} s at u_u = {u} V (ω = {omega} rad/s)"),
                ));
            }
            last_second = omega;
        }
        samples.push(FrictionSample {
            u,
            torque: K_u * v.abs(),
            omega,
            settle_time: t,
            stuck: omega.abs() <= 10.0 * omega_eps,
        });
    }
    let moving: Vec<&FrictionSample> = samples.iter().filter(|s| !s.stuck).collect();
    let w: Vec<f64> = moving.iter().map(|s| s.omega).collect();
    let tq: Vec<f64> = moving.iter().map(|s| s.torque).collect();
    let (b, C, rms) = fit_line(&w, &tq)?;
    Ok(FrictionId { samples, b, C, rms_residual: rms, source })
}

/// Identification on the Rust plant model (no FMU), web detached.
pub fn identify_plant(params: &PlantParams, spec: &FrictionIdSpec) -> Result<FrictionId, DesignError> {
    let mut p = params.clone();
    p.web_attached = false;
    p.tension_0 = 0.0;
    let mut plant = Plant::new(p.clone()).map_err(|rule| DesignError::parameter("plant", rule))?;
    plant.state = PlantState::at_rest(0.0);
    run_series(
        spec,
        p.K_u,
        p.omega_eps,
        |u, dt| {
            plant.advance(u, 0.0, dt).map_err(DesignError::simulation("friction identification"))?;
            Ok(plant.state.omega_u)
        },
        "rust-plant".into(),
    )
}

/// Identification through `WebPlant.fmu`: every row of the plant's parameter table that the FMU
/// exposes as a parameter of the same name is set from `params`, with its type (so the "true"
/// values are known), then `web_attached = false`.
pub fn identify_fmu(fmu: &Path, params: &PlantParams, spec: &FrictionIdSpec) -> Result<FrictionId, DesignError> {
    use fmi::fmi2::import::Fmi2Import;
    use fmi::fmi2::instance::{CoSimulation, Common};
    use fmi::traits::FmiImport;

    let fail = |what: &str, e: &dyn std::fmt::Display| DesignError::Fmu {
        fmu: fmu.to_path_buf(),
        what: what.into(),
        reason: e.to_string(),
    };
    let imp: Fmi2Import = fmi::import::from_path(fmu).map_err(|e| fail("import", &e))?;
    let md = imp.model_description();
    let vr = |name: &str| -> Result<u32, DesignError> {
        md.model_variable_by_name(name)
            .map(|v| v.value_reference)
            .map_err(|e| fail(&format!("no variable `{name}`"), &e))
    };
    let mut inst = imp.instantiate_cs("friction_id", false, false).map_err(|e| fail("fmi2Instantiate", &e))?;
    let ok = |what: &str, r: Result<_, fmi::fmi2::Fmi2Error>| -> Result<(), DesignError> {
        r.map(|_| ()).map_err(|e| fail(what, &e))
    };

    // plant parameters by name
    let mut p = params.clone();
    p.web_attached = false;
    p.tension_0 = 0.0;
    for (def, value) in PlantParams::table().iter().zip(p.to_scalars()) {
        let name = def.name;
        let Ok(var) = md.model_variable_by_name(name) else { continue };
        if !matches!(var.causality, fmi::fmi2::schema::Causality::Parameter) {
            continue;
        }
        let r = var.value_reference;
        let what = format!("set {name}");
        match value {
            Scalar::Real(x) => ok(&what, inst.set_real(&[r], &[x]))?,
            Scalar::Integer(i) => ok(&what, inst.set_integer(&[r], &[i]))?,
            Scalar::Boolean(b) => ok(&what, inst.set_boolean(&[r], &[b as i32]))?,
        }
    }
    ok("setup_experiment", inst.setup_experiment(None, 0.0, None))?;
    ok("enter_initialization_mode", inst.enter_initialization_mode())?;
    ok("exit_initialization_mode", inst.exit_initialization_mode())?;
    let (vr_uu, vr_ur, vr_wu) = (vr("u_u")?, vr("u_r")?, vr("omega_u")?);
    let mut time = 0.0;
    let mut step = |u: f64, dt: f64| -> Result<f64, DesignError> {
        ok("set u_u", inst.set_real(&[vr_uu, vr_ur], &[u, 0.0]))?;
        ok("do_step", inst.do_step(time, dt, true))?;
        time += dt;
        let mut w = [0.0];
        ok("get omega_u", inst.get_real(&[vr_wu], &mut w))?;
        Ok(w[0])
    };
    let res = run_series(spec, p.K_u, p.omega_eps, &mut step, format!("fmu:{}", fmu.display()));
    let _ = inst.terminate();
    res
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_fit_is_exact_on_a_line() {
        let w = [10.0, 20.0, 40.0];
        let t: Vec<f64> = w.iter().map(|x| 0.03 + 5e-4 * x).collect();
        let (b, c, r) = fit_line(&w, &t).unwrap();
        assert!((b - 5e-4).abs() < 1e-15 && (c - 0.03).abs() < 1e-14 && r < 1e-14);
        let e = fit_line(&[10.0, 10.0], &[0.1, 0.2]).unwrap_err();
        assert_eq!(e, DesignError::infeasible("friction fit", "all steady speeds are equal"));
        assert!(
            matches!(fit_line(&[1.0], &[0.1]), Err(DesignError::Infeasible { subject, .. }) if subject == "friction fit")
        );
    }
}
