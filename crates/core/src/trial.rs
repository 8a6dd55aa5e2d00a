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
const T_REF: f64 = 0.5 * webtension::G0;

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
    /// The optional outputs recorded after [`OUTPUTS`] (v_u, v_r, R_u, R_r, those the plant has).
    extra: Vec<&'static str>,
}

/// One run of the trial: every recorded output at each communication point.
struct Series {
    /// Columns by name: [`OUTPUTS`], then [`Trial::extra`].
    columns: Vec<(&'static str, Vec<f64>)>,
}

impl Series {
    fn get(&self, name: &str) -> Option<&[f64]> {
        self.columns.iter().find(|(n, _)| *n == name).map(|(_, x)| x.as_slice())
    }
    fn col(&self, name: &str) -> &[f64] {
        self.get(name).expect("a recorded output")
    }
}

/// The line's parameters the drive voltages are computed with (R_u0 the plant's, if it has it).
struct Drives {
    r_u0: f64,
    k_u: f64,
    r_r0: f64,
    k_r: f64,
}

impl Trial {
    /// (values before the first step, values after DURATION, the whole run) of one run with
    /// `inputs` held.
    fn run(&mut self, inputs: [(&str, f64); 2]) -> Result<(Values, Values, Series), String> {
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
        let names = OUTPUTS.iter().chain(&self.extra).copied();
        let columns = names.enumerate().map(|(j, n)| (n, tr.column(j + 1))).collect();
        Ok((before, after, Series { columns }))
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
        let extra: Vec<&'static str> =
            ["v_u", "v_r", "R_u", "R_r"].into_iter().filter(|n| view.variable(n).is_some()).collect();
        let record: Vec<String> = OUTPUTS.iter().chain(&extra).map(|n| format!("plant.{n}")).collect();
        system.prepare(&record)?;
        let drives = Drives { r_u0, k_u: ctrl("K_u")?, r_r0: ctrl("R_r0")?, k_r: ctrl("K_r")? };
        Ok((Trial { system, starts, extra }, drives))
    })();
    let (mut t, Drives { r_u0, k_u, r_r0, k_r }) = match setup {
        Ok(x) => x,
        Err(e) => return failed(report, e),
    };
    let given = t.starts.iter().find(|(n, _)| n == "tension_0").map(|(_, x)| *x);
    let runs = (|| -> Result<_, String> {
        let (rest, off, off_s) = t.run([("u_u", 0.0), ("u_r", 0.0)])?;
        let t0 = given.unwrap_or(at(&rest, "tension"));
        let u_u = 2.0 * r_u0 * t0 / k_u;
        let u_r = 2.0 * r_r0 * t0 / k_r;
        let (_, brake, brake_s) = t.run([("u_u", u_u), ("u_r", 0.0)])?;
        let (_, drive, drive_s) = t.run([("u_u", 0.0), ("u_r", u_r)])?;
        Ok((rest, off, t0, u_u, u_r, brake, drive, [off_s, brake_s, drive_s]))
    })();
    t.system.terminate();
    let (rest, off, t0, u_u, u_r, brake, drive, series) = match runs {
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
    if report.problems.is_empty() {
        let line = Line::of(&view, &cmd);
        consistency(report, &line, &series, (u_u, u_r));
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

// ---------------------------------------------------------------------------- consistency

/// Unit factors a mistaken unit leaves in a ratio of the trial: (factor, the unit it suggests).
/// A ratio within ±10 % of one of them (and outside [1/3, 3] of the expectation) is a scale
/// error, not a different plant.
pub const SCALE_FACTORS: [(f64, &str); 10] = [
    (1e3, "a factor 1000 (k, or m the other way)"),
    (1e-3, "a factor 1/1000 (m, or k the other way)"),
    (60.0 / std::f64::consts::TAU, "rpm (×0.1047 to rad/s)"),
    (std::f64::consts::TAU / 60.0, "rpm the other way (×9.549)"),
    (180.0 / std::f64::consts::PI, "degrees (×0.01745 to rad)"),
    (std::f64::consts::PI / 180.0, "degrees the other way (×57.30)"),
    (webtension::G0, "kgf (×9.807 to N)"),
    (1.0 / webtension::G0, "kgf the other way"),
    (6.0, "degrees and rpm (an angle in degrees, its speed in rpm)"),
    (1.0 / 6.0, "rpm and degrees the other way"),
];

/// The band of a ratio that is only a different plant (a stronger drive, a heavier roll).
pub const PLAUSIBLE: (f64, f64) = (1.0 / 3.0, 3.0);

/// The unit factor that `ratio` lies within ±10 % of, if any.
pub fn scale_factor(ratio: f64) -> Option<(f64, &'static str)> {
    SCALE_FACTORS.iter().copied().find(|(f, _)| (ratio / f - 1.0).abs() <= 0.1)
}

/// What the trial expects of the line (SI): the plant's own parameters where it declares them,
/// else the controller's defaults (the paper's line).
struct Line {
    j_u: f64,
    j_r: f64,
    r_u0: f64,
    k_u: f64,
    k_r: f64,
    c_u: f64,
    c_r: f64,
    b_u: f64,
}

impl Line {
    fn of(view: &ModelDescription, controller: &ModelDescription) -> Line {
        let si = |md: &ModelDescription, n: &str| match md.variable(n).and_then(|v| super::study::start_si(md, v)) {
            Some(super::study::Val::Real(x)) => Some(x),
            _ => None,
        };
        let p = |n: &str, c: &str| si(view, n).or_else(|| si(controller, c)).unwrap_or(f64::NAN);
        let inertia = |fix: &str, r0: &str| {
            let (rho, w, core) = (p("rho", "rho"), p("w", "w"), p("R_core", "R_core"));
            p(fix, fix) + std::f64::consts::PI * rho * w / 2.0 * (p(r0, r0).powi(4) - core.powi(4))
        };
        Line {
            j_u: inertia("J_fix_u", "R_u0"),
            j_r: inertia("J_fix_r", "R_r0"),
            r_u0: p("R_u0", "R_u0"),
            k_u: p("K_u", "K_u"),
            k_r: p("K_r", "K_r"),
            c_u: p("C_u", "C_hat"),
            c_r: p("C_r", "C_hat"),
            b_u: p("b_u", "b_hat"),
        }
    }
}

/// The trapezoid integral of samples `x` at the trial's step.
fn integral(x: &[f64]) -> f64 {
    x.windows(2).map(|w| (w[0] + w[1]) / 2.0 * STEP).sum()
}

/// The consistency checks' verdicts so far: the variables a scale error was found on (a later
/// check that reads one of them is skipped: its ratio would only repeat the error).
#[derive(Default)]
struct Suspects(Vec<&'static str>);

impl Suspects {
    /// Whether a check that reads `vars` can still say something new.
    fn clear(&self, report: &mut Report, check: &str, vars: &[&str]) -> bool {
        match vars.iter().find(|v| self.0.contains(v)) {
            Some(v) => {
                report.trial.push(consistency_line(check, &format!("not checked ({v}'s scale is in doubt)")));
                false
            }
            None => true,
        }
    }
}

fn consistency_line(check: &str, text: &str) -> String {
    format!("  {check:<48}{text}")
}

/// One consistency check's verdict on `ratio` (measured over expected): a scale error (a
/// problem, naming the variable `hint` gives for the factor), something unusual (a warning),
/// or nothing to say.
fn judge(
    report: &mut Report,
    suspects: &mut Suspects,
    check: &'static str,
    variable: &'static str,
    ratio: f64,
    hint: &dyn Fn(f64) -> Option<(Vec<&'static str>, String)>,
) {
    if !ratio.is_finite() {
        return;
    }
    report.trial.push(consistency_line(check, &py_g(ratio, 4, false)));
    if ratio >= PLAUSIBLE.0 && ratio <= PLAUSIBLE.1 {
        return;
    }
    match scale_factor(ratio) {
        Some((factor, unit)) => {
            // the variables at fault (the first is the one the problem names)
            let (vars, looks_like) = hint(factor).unwrap_or((vec![variable], format!("{variable} looks like {unit}")));
            let variable = vars[0];
            suspects.0.extend(vars);
            report.problems.push(ContractError::ScaleError { check, variable, ratio, factor, looks_like })
        }
        None => report.warnings.push(format!(
            "trial: {check} is {} of what the line's parameters give (expected within [1/3, 3]): a plant \
             unlike the paper's line, or {variable} in another unit",
            py_g(ratio, 4, false)
        )),
    }
}

/// Whether `f` is the factor `g` of [`SCALE_FACTORS`].
fn is(f: f64, g: f64) -> bool {
    (f / g - 1.0).abs() < 1e-9
}

const RPM: f64 = std::f64::consts::TAU / 60.0;
const DEG: f64 = 180.0 / std::f64::consts::PI;

/// The consistency checks of the trial (docs/plant-contract.md, "The trial"): each angle
/// against the integral of its speed, `v = R ω` where the plant gives both, the unwind's
/// torque balance while it slides (the tension it reads against the tension its acceleration
/// implies), and the gain of each drive over the first step. A ratio off by a unit factor is
/// refused, naming the variable and the unit it looks like.
fn consistency(report: &mut Report, line: &Line, [off, brake, drive]: &[Series; 3], (u_u, u_r): (f64, f64)) {
    report.trial.push("consistency, measured over what the contract and the line's parameters give:".into());
    let mut suspects = Suspects::default();
    let s = &mut suspects;
    // 1. theta against the integral of omega, with both drives off
    for (check, theta, omega) in
        [("theta_u / ∫omega_u dt", "theta_u", "omega_u"), ("theta_r / ∫omega_r dt", "theta_r", "omega_r")]
    {
        let (th, w) = (off.col(theta), off.col(omega));
        let moved = integral(w);
        if moved.abs() > 1e-6 {
            let ratio = (th[th.len() - 1] - th[0]) / moved;
            judge(report, s, check, omega, ratio, &|f| match f {
                f if is(f, RPM) => Some((vec![omega], format!("{omega} looks like rpm: ×0.1047"))),
                f if is(f, DEG) => Some((vec![theta], format!("{theta} looks like degrees: ×0.01745"))),
                f if is(f, 6.0) => {
                    Some((vec![theta, omega], format!("{theta} looks like degrees and {omega} like rpm")))
                }
                _ => None,
            });
        }
    }
    // 2. v = R omega, where the plant gives v and R
    for (check, v, r, omega) in
        [("v_u / (R_u omega_u)", "v_u", "R_u", "omega_u"), ("v_r / (R_r omega_r)", "v_r", "R_r", "omega_r")]
    {
        let (Some(vs), Some(rs)) = (off.get(v), off.get(r)) else { continue };
        if !s.clear(report, check, &[omega]) {
            continue;
        }
        let w = off.col(omega);
        let k = w.len() - 1;
        if w[k].abs() > 1e-6 && rs[k] != 0.0 {
            let ratio = vs[k] / (rs[k] * w[k]);
            judge(report, s, check, r, ratio, &|f| match f {
                f if is(f, 1e-3) => Some((vec![r], format!("{r} looks like mm: ×0.001"))),
                f if is(f, 1e3) => Some((vec![v], format!("{v} looks like mm/s: ×0.001"))),
                f if is(f, RPM) => Some((vec![omega], format!("{omega} looks like rpm: ×0.1047"))),
                _ => None,
            });
        }
    }
    // 3. the unwind's torque balance while it slides forward with both drives off:
    //    J_u Δω_u = R_u0 ∫t dt − C_u Δt − b_u ∫ω_u dt, read as the tension it implies
    let check = "unwind torque balance: implied / read tension";
    let (w, t) = (off.col("omega_u"), off.col("tension"));
    if let Some(first) = w.iter().position(|x| *x > 1e-3).filter(|_| s.clear(report, check, &["omega_u"])) {
        let (w, t) = (&w[first..], &t[first..]);
        let span = (w.len() - 1) as f64 * STEP;
        let read = integral(t);
        if w.len() > 2 && w.iter().all(|x| *x > 0.0) && read.abs() > 0.0 {
            let implied = (line.j_u * (w[w.len() - 1] - w[0]) + line.c_u * span + line.b_u * integral(w)) / line.r_u0;
            judge(report, s, check, "tension", implied / read, &|f| match f {
                f if is(f, 1e3) => Some((vec!["tension"], "tension looks like kN: ×1000".into())),
                f if is(f, 1e-3) => Some((vec!["tension"], "tension looks like mN: ×0.001".into())),
                f if is(f, webtension::G0) => Some((vec!["tension"], "tension looks like kgf: ×9.807".into())),
                _ => None,
            });
        }
    }
    // 4. each drive's gain over the first step: the torque the change of speed implies (the
    //    Coulomb friction added back where the drive turns the roll the other way than without
    //    it) against K u
    let sign = |x: f64| if x.abs() > 1e-9 { x.signum() } else { 0.0 };
    for (check, input, omega, series, torque, c, j) in [
        ("u_u's torque in the first step / K_u u_u", "u_u", "omega_u", brake, -line.k_u * u_u, line.c_u, line.j_u),
        ("u_r's torque in the first step / K_r u_r", "u_r", "omega_r", drive, line.k_r * u_r, line.c_r, line.j_r),
    ] {
        if !s.clear(report, check, &[omega]) {
            continue;
        }
        let (w_on, w_off) = (series.col(omega)[1], off.col(omega)[1]);
        let measured = j * (w_on - w_off) / STEP + c * (sign(w_on) - sign(w_off));
        judge(report, s, check, input, measured / torque, &|f| match f {
            f if is(f, 1e3) => Some((vec![input], format!("{input} looks like mV: ×1000 too strong"))),
            f if is(f, 1e-3) => Some((vec![input], format!("{input} looks like kV: ×1000 too weak"))),
            f if is(f, 1.0 / RPM) => Some((vec![omega], format!("{omega} looks like rpm: ×0.1047"))),
            _ => None,
        });
    }
}

// ---------------------------------------------------------------------------- before a run

/// Whether `md` is this project's WebPlant (its trial is the test suite's, not every run's).
fn is_ours(md: Option<&ModelDescription>) -> bool {
    md.is_some_and(|md| {
        md.model_name == "WebPlant" && md.generation_tool.as_deref().is_some_and(|t| t.starts_with("webtension "))
    })
}

/// [`super::contract::couple`], and for a plant that is not this project's WebPlant the trial
/// too (its start values from `controller`): what every run and study on such a plant is
/// checked with before it starts (docs/plant-contract.md §4.3). [`ContractError::Refused`]
/// with every problem, the trial's included.
pub fn couple_tried(
    fmu: &Path,
    mapping: Option<&Path>,
    assume_no_feedthrough: bool,
    controller: &Path,
) -> Result<(Coupling, Report), ContractError> {
    let (coupling, mut report) = super::contract::couple(fmu, mapping, assume_no_feedthrough)?;
    if is_ours(report.model.as_ref()) {
        return Ok((coupling, report));
    }
    run_trial(&mut report, fmu, Some(controller));
    match report.coupling.clone() {
        Some(c) if report.problems.is_empty() => Ok((c, report)),
        _ => Err(ContractError::Refused {
            fmu: fmu.display().to_string(),
            problems: report.problems,
            hints: report.hints,
        }),
    }
}
