//! The checker's trial: the plant alone for a few milliseconds, to test what a model
//! description cannot say (python/webtension_cosim/trial.py's `run_trial`, text for text).
//!
//! `check-plant` runs it after the model description passes (unless `--no-trial`). From the
//! Case 4 start (the plant's start values as a run sets them), three short runs with the drive
//! voltages held:
//!
//! 1. both drives off: the web's tension pulls the unwind roll forward (`omega_u > 0`,
//!    `theta_u > 0`) and the rewind roll back (`omega_r < 0`), and the tension falls;
//! 2. `u_u` braking hard (its torque twice the tension's): the unwind turns slower than in 1;
//! 3. `u_r` driving hard: the rewind turns faster than in 1.
//!
//! Before the first step the angles must read 0 (the controller's online radii start there)
//! and the tension the `tension_0` the run set. A speed is judged by its largest value over the
//! run (signed), an angle and the tension by their last. A sign convention the other way round
//! shows up here as a problem naming the variable (an output that counts the other way can be
//! mapped with `factor = -1`). A model that starts without tension, or whose rolls do not
//! move, makes the trial inconclusive (a note), not a failure.
//!
//! The plant runs in this process through [`System`]: a pythonfmu plant needs its libpython
//! loaded first ([`super::load::preload`]).

// `!(x <= y)` where Python says `not x <= y`: a NaN fails the check, as it does there.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::contract::{read_fmu, ContractError, Coupling, Report};
use super::md::ModelDescription;
use super::pytext::{py_float, py_g};
use super::system::{Component, System, Value};
use std::path::Path;

/// How long each of the three runs lasts, s.
pub const DURATION: f64 = 0.02;
/// Its communication step, s.
pub const STEP: f64 = 1e-3;
/// What counts as "moved" (rad/s, rad).
pub const EPS: f64 = 1e-9;
/// The plant outputs the trial reads.
pub const OUTPUTS: [&str; 5] = ["tension", "omega_u", "omega_r", "theta_u", "theta_r"];

/// The Case 4 set point, 0.5 kgf (scenarios.py's `T_REF_DEFAULT`).
const T_REF: f64 = 0.5 * 9.80665;

/// The five outputs, in [`OUTPUTS`] order.
type Values = [f64; 5];

fn at(v: &Values, name: &str) -> f64 {
    v[OUTPUTS.iter().position(|n| *n == name).expect("an output of the trial")]
}

/// The start value of `name` as a number, if the model description gives one.
fn start(md: &ModelDescription, name: &str) -> Option<f64> {
    md.variable(name)?.start.as_ref()?.trim().parse().ok()
}

/// The plant's start values of a Case 4 run (scenarios.py's `start_values(Scenario("Case4"),
/// view, controller)["plant"]`): `tension_0`, if the plant has it, as t_ref + (C_su -
/// C_hat) / R_u0 with the plant's values, else the controller's.
pub fn case4_start(view: &ModelDescription, controller: &ModelDescription) -> Result<Vec<(String, f64)>, String> {
    let ctrl = |n: &str| start(controller, n).ok_or_else(|| format!("the controller declares no start value of {n}"));
    // Case 4: C_hat = C, the plant's C_u if it declares one, else the controller's own C_hat
    let c_hat = match start(view, "C_u") {
        Some(c) => c,
        None => ctrl("C_hat")?,
    };
    let c_s = start(view, "C_su").unwrap_or(c_hat);
    let r_u0 = match start(view, "R_u0") {
        Some(r) => r,
        None => ctrl("R_u0")?,
    };
    let t0 = T_REF + (c_s - c_hat) / r_u0;
    Ok(if start(view, "tension_0").is_some() { vec![("tension_0".to_string(), t0)] } else { Vec::new() })
}

struct Trial {
    system: System,
    starts: Vec<(String, f64)>,
}

/// The line's parameters the drive voltages are computed with (R_u0 the plant's, if it has it).
struct Drives {
    r_u0: f64,
    k_u: f64,
    r_r0: f64,
    k_r: f64,
}

impl Trial {
    /// (values before the first step, values after DURATION) of one run with `inputs` held.
    fn run(&mut self, inputs: [(&str, f64); 2]) -> Result<(Values, Values), String> {
        let comp = &self.system.components[0];
        let mut values = Vec::new();
        for (name, x) in self.starts.iter().map(|(n, x)| (n.as_str(), *x)).chain(inputs) {
            let (v, alias) = comp.resolve(name)?;
            let x = match alias {
                Some(a) => a.as_unit().from_si(x),
                None => x,
            };
            values.push((v.name.clone(), Value::Real(x)));
        }
        self.system.initialize(&[values], 0.0)?;
        let tr = self.system.run(DURATION, STEP, false)?;
        let rows = tr.rows();
        let mut before = [0.0; 5];
        let mut after = [0.0; 5];
        for (j, name) in OUTPUTS.iter().enumerate() {
            let x = tr.column(j + 1);
            before[j] = x[0];
            after[j] = x[rows - 1];
            // the speeds at their largest (a roll that turned and was stopped again by friction
            // still shows which way it turned): numpy's argmax of |x|, the first of equals
            if name.starts_with("omega") {
                let mut best = 0;
                for (i, v) in x.iter().enumerate() {
                    if v.abs().is_nan() {
                        best = i;
                        break;
                    }
                    if v.abs() > x[best].abs() {
                        best = i;
                    }
                }
                after[j] = x[best];
            }
        }
        Ok((before, after))
    }
}

fn line(label: &str, text: &str) -> String {
    format!("  {label:<24}{text}")
}

/// Runs the trial of `plant` (whose contract check in `report` passed) and adds what it finds
/// to `report`: its lines (`report.trial`), problems, warnings and notes; the coupling is
/// dropped when the trial finds a problem. `controller` is the controller FMU whose defaults
/// the start values take (without one the trial is skipped, with a note). A report without a
/// coupling (its check failed) is left as it is.
pub fn run_trial(report: &mut Report, plant: &Path, controller: Option<&Path>) {
    let Some(coupling) = report.coupling.clone() else { return };
    let Some(controller) = controller else {
        report
            .notes
            .push("trial skipped: no controller FMU to take the start values from (--controller, --dist)".into());
        return;
    };
    let before = report.problems.len();
    trial(report, &coupling, plant, controller);
    if report.problems.len() > before {
        report.coupling = None;
    }
}

fn trial(report: &mut Report, coupling: &Coupling, plant: &Path, controller: &Path) {
    super::log::install();
    let failed = |report: &mut Report, message: String| report.problems.push(ContractError::TrialFailed { message });
    let view = match read_fmu(plant) {
        Ok((md, _)) => coupling.view(&md),
        Err(e) => return failed(report, e),
    };
    let cmd = match read_fmu(controller) {
        Ok((md, _)) => md,
        Err(e) => return failed(report, format!("{}: {e}", controller.display())),
    };
    let setup = (|| -> Result<(Trial, Drives), String> {
        let starts = case4_start(&view, &cmd)?;
        let ctrl = |n: &str| start(&cmd, n).ok_or_else(|| format!("the controller declares no start value of {n}"));
        let r_u0 = match view.variable("R_u0") {
            Some(_) => start(&view, "R_u0").ok_or("the plant's R_u0 has no start value")?,
            None => ctrl("R_u0")?,
        };
        let mut c = Component::open("plant", plant)?;
        c.aliases = coupling.master_aliases();
        let mut system = System::new(vec![c], Vec::new())?;
        let record: Vec<String> = OUTPUTS.iter().map(|n| format!("plant.{n}")).collect();
        system.prepare(&record)?;
        let drives = Drives { r_u0, k_u: ctrl("K_u")?, r_r0: ctrl("R_r0")?, k_r: ctrl("K_r")? };
        Ok((Trial { system, starts }, drives))
    })();
    let (mut t, Drives { r_u0, k_u, r_r0, k_r }) = match setup {
        Ok(x) => x,
        Err(e) => return failed(report, e),
    };
    let given = t.starts.iter().find(|(n, _)| n == "tension_0").map(|(_, x)| *x);
    let runs = (|| -> Result<_, String> {
        let (rest, off) = t.run([("u_u", 0.0), ("u_r", 0.0)])?;
        let t0 = given.unwrap_or(at(&rest, "tension"));
        let u_u = 2.0 * r_u0 * t0 / k_u;
        let u_r = 2.0 * r_r0 * t0 / k_r;
        let (_, brake) = t.run([("u_u", u_u), ("u_r", 0.0)])?;
        let (_, drive) = t.run([("u_u", 0.0), ("u_r", u_r)])?;
        Ok((rest, off, t0, u_u, u_r, brake, drive))
    })();
    t.system.terminate();
    let (rest, off, t0, u_u, u_r, brake, drive) = match runs {
        Ok(x) => x,
        Err(e) => return failed(report, e),
    };
    report.trial.push(format!(
        "the model alone from the Case 4 start, {} ms with the drive voltages held:",
        py_g(DURATION * 1e3, 6, false)
    ));
    at_start(report, &rest, given);
    if !(t0 > 0.0) || !t0.is_finite() {
        report.notes.push(format!(
            "trial: the web starts without tension ({} N): the sign conventions are not tested",
            py_float(t0)
        ));
        return;
    }
    drives_off(report, &rest, &off);
    let du = at(&brake, "omega_u") - at(&off, "omega_u");
    let dr = at(&drive, "omega_r") - at(&off, "omega_r");
    report.trial.push(line(
        &format!("u_u = {} V (brakes):", py_g(u_u, 4, false)),
        &format!(
            "omega_u up to {} rad/s, {} than with 0 V",
            py_g(at(&brake, "omega_u"), 4, true),
            if du < 0.0 { "slower" } else { "not slower" }
        ),
    ));
    if !(du < -EPS) {
        report.problems.push(ContractError::UuDoesNotBrake {
            voltage: u_u,
            speed: at(&brake, "omega_u"),
            speed_off: at(&off, "omega_u"),
        });
    }
    report.trial.push(line(
        &format!("u_r = {} V (drives):", py_g(u_r, 4, false)),
        &format!(
            "omega_r up to {} rad/s, {} than with 0 V",
            py_g(at(&drive, "omega_r"), 4, true),
            if dr > 0.0 { "faster" } else { "not faster" }
        ),
    ));
    if !(dr > EPS) {
        report.problems.push(ContractError::UrDoesNotDrive {
            voltage: u_r,
            speed: at(&drive, "omega_r"),
            speed_off: at(&off, "omega_r"),
        });
    }
}

fn at_start(report: &mut Report, rest: &Values, t0: Option<f64>) {
    let given = match t0 {
        Some(t) => format!(" (tension_0 = {} N)", py_g(t, 6, false)),
        None => " (its own initial tension)".into(),
    };
    let values: Vec<String> = ["theta_u", "theta_r", "omega_u", "omega_r"]
        .iter()
        .map(|n| format!("{n} = {}", py_g(at(rest, n), 6, false)))
        .collect();
    report.trial.push(line("at t = 0:", &values.join(", ")));
    report.trial.push(line("", &format!("tension = {} N{given}", py_g(at(rest, "tension"), 6, false))));
    for angle in ["theta_u", "theta_r"] {
        if !(at(rest, angle).abs() <= EPS) {
            report.problems.push(ContractError::AngleAtStart { angle, value: at(rest, angle) });
        }
    }
    for n in ["omega_u", "omega_r"] {
        if !(at(rest, n).abs() <= EPS) {
            report.warnings.push(format!(
                "{n}: reads {} rad/s at the start; the start-up assumes the line at rest",
                py_float(at(rest, n))
            ));
        }
    }
    if let Some(t0) = t0 {
        let tension = at(rest, "tension");
        if !((tension - t0).abs() <= 1e-9 * t0.abs().max(1.0)) {
            report.problems.push(ContractError::TensionAtStart { value: tension, tension_0: t0 });
        }
    }
}

fn drives_off(report: &mut Report, rest: &Values, off: &Values) {
    report.trial.push(format!(
        "{}\n{}",
        line(
            "drives off:",
            &format!(
                "omega_u up to {} rad/s, omega_r up to {} rad/s,",
                py_g(at(off, "omega_u"), 4, true),
                py_g(at(off, "omega_r"), 4, true)
            )
        ),
        line(
            "",
            &format!(
                "theta_u = {} rad, theta_r = {} rad, tension {} -> {} N",
                py_g(at(off, "theta_u"), 3, true),
                py_g(at(off, "theta_r"), 3, true),
                py_g(at(rest, "tension"), 4, false),
                py_g(at(off, "tension"), 4, false)
            )
        )
    ));
    let mut moved = false;
    for (speed, sign, angle) in [("omega_u", 1.0, "theta_u"), ("omega_r", -1.0, "theta_r")] {
        let w = at(off, speed);
        if w.abs() <= EPS {
            continue;
        }
        moved = true;
        if w * sign < 0.0 {
            report.problems.push(ContractError::SpeedSign { speed, value: w });
        }
        if at(off, angle) * w < 0.0 {
            report.problems.push(ContractError::AngleAgainstSpeed {
                angle,
                angle_value: at(off, angle),
                speed,
                speed_value: w,
            });
        }
    }
    if !moved {
        report.notes.push("trial: with both drives off neither roll moved (static friction?): signs not tested".into());
    } else if !(at(off, "tension") < at(rest, "tension")) {
        report.problems.push(ContractError::TensionRose { from: at(rest, "tension"), to: at(off, "tension") });
    }
}
