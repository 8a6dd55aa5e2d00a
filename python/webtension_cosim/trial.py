"""The checker's trial: the plant alone for a few milliseconds, to test what a model description cannot say.

``webtension-cosim check-plant`` runs it after the model description passes (unless
``--no-trial``).  From the Case 4 start (the plant's start values as a run sets them), three
short runs with the drive voltages held:

1. both drives off: the web's tension pulls the unwind roll forward (``omega_u > 0``,
   ``theta_u > 0``) and the rewind roll back (``omega_r < 0``), and the tension falls;
2. ``u_u`` braking hard (its torque twice the tension's): the unwind turns slower than in 1;
3. ``u_r`` driving hard: the rewind turns faster than in 1.

Before the first step the angles must read 0 (the controller's online radii start there) and
the tension the ``tension_0`` the run set.  A speed is judged by its largest value over the
run (signed), an angle and the tension by their last.  A sign convention the other way round shows up
here as a problem naming the variable (an output that counts the other way can be mapped
with ``factor = -1``).  A model that starts without tension, or whose rolls do not move,
makes the trial inconclusive (a note), not a failure.
"""

from __future__ import annotations

import math

import numpy as np

from .contract import Report
from .fmuinfo import read_model_info
from .master import System
from .scenarios import Scenario, start_values

DURATION = 0.02  # s
STEP = 1e-3  # s
EPS = 1e-9  # rad/s, rad: "moved"
OUTPUTS = ("tension", "omega_u", "omega_r", "theta_u", "theta_r")


def _run(system: System, starts: dict, inputs: dict, first: bool) -> tuple[dict, dict]:
    """(values before the first step, values after DURATION) of one trial run."""
    values = {"plant": {**starts, **inputs}}
    if first:
        system.initialize(values)
    else:
        system.reset(values)
    before = {n: system.get(f"plant.{n}") for n in OUTPUTS}
    r = system.run(DURATION, STEP, record=[f"plant.{n}" for n in OUTPUTS])
    # the angles and the tension at the end; the speeds at their largest (a roll that turned
    # and was stopped again by friction still shows which way it turned)
    after = {n: float(r[f"plant.{n}"][-1]) for n in OUTPUTS}
    for n in ("omega_u", "omega_r"):
        x = r[f"plant.{n}"]
        after[n] = float(x[int(np.argmax(np.abs(x)))])
    return before, after


def run_trial(report: Report, plant, controller) -> None:
    """Run the trial of ``plant`` (whose static check passed) and add what it finds to ``report``."""
    coupling = report.coupling
    lines = report.trial
    if controller is None:
        report.notes.append("trial skipped: no controller FMU to take the start values from (--controller, --dist)")
        return
    view = coupling.view(read_model_info(plant))
    cinfo = read_model_info(controller)
    starts = start_values(Scenario("Case4"), view, cinfo)["plant"]
    t0 = starts.get("tension_0")
    ctrl = cinfo.defaults()
    R_u0 = view.start("R_u0") if "R_u0" in view.variables else ctrl["R_u0"]
    options = coupling.system_options()
    system = System({"plant": str(plant)}, [], aliases=options["aliases"])
    try:
        rest, off = _run(system, starts, {"u_u": 0.0, "u_r": 0.0}, first=True)
        if t0 is None:
            t0 = rest["tension"]
        U_u = 2 * R_u0 * t0 / ctrl["K_u"]
        U_r = 2 * ctrl["R_r0"] * t0 / ctrl["K_r"]
        _, brake = _run(system, starts, {"u_u": U_u, "u_r": 0.0}, first=False)
        _, drive = _run(system, starts, {"u_u": 0.0, "u_r": U_r}, first=False)
    except Exception as e:  # noqa: BLE001 - whatever the model does wrong is a finding
        report.problems.append(f"trial: the model failed: {e}")
        return
    finally:
        system.terminate()
    ms = f"{DURATION * 1e3:g} ms"
    lines.append(f"the model alone from the Case 4 start, {ms} with the drive voltages held:")
    _start(report, rest, starts)
    if not t0 > 0 or not math.isfinite(t0):
        report.notes.append(f"trial: the web starts without tension ({t0!r} N): the sign conventions are not tested")
        return
    _drives_off(report, rest, off)
    du, dr = brake["omega_u"] - off["omega_u"], drive["omega_r"] - off["omega_r"]
    lines.append(
        _line(
            f"u_u = {U_u:.4g} V (brakes):",
            f"omega_u up to {brake['omega_u']:+.4g} rad/s, {'slower' if du < 0 else 'not slower'} than with 0 V",
        )
    )
    if not du < -EPS:
        report.problems.append(
            f"u_u: a positive u_u must brake the unwind roll, but with u_u = {U_u:.4g} V omega_u is "
            f"{brake['omega_u']:+.4g} rad/s against {off['omega_u']:+.4g} with 0 V: does u_u act the other way?"
        )
    lines.append(
        _line(
            f"u_r = {U_r:.4g} V (drives):",
            f"omega_r up to {drive['omega_r']:+.4g} rad/s, {'faster' if dr > 0 else 'not faster'} than with 0 V",
        )
    )
    if not dr > EPS:
        report.problems.append(
            f"u_r: a positive u_r must drive the rewind roll forward, but with u_r = {U_r:.4g} V omega_r is "
            f"{drive['omega_r']:+.4g} rad/s against {off['omega_r']:+.4g} with 0 V: does u_r act the other way?"
        )


def _line(label: str, text: str) -> str:
    return f"  {label:<24}{text}"


def _start(report: Report, rest: dict, starts: dict):
    t0 = starts.get("tension_0")
    given = f" (tension_0 = {t0:.6g} N)" if t0 is not None else " (its own initial tension)"
    report.trial.append(
        _line("at t = 0:", ", ".join(f"{n} = {rest[n]:.6g}" for n in ("theta_u", "theta_r", "omega_u", "omega_r")))
    )
    report.trial.append(_line("", f"tension = {rest['tension']:.6g} N{given}"))
    for n in ("theta_u", "theta_r"):
        if not abs(rest[n]) <= EPS:
            report.problems.append(
                f"{n}: reads {rest[n]!r} rad at the start; the controller's online radius assumes the encoder "
                "angles start at 0"
            )
    for n in ("omega_u", "omega_r"):
        if not abs(rest[n]) <= EPS:
            report.warnings.append(f"{n}: reads {rest[n]!r} rad/s at the start; the start-up assumes the line at rest")
    if t0 is not None and not abs(rest["tension"] - t0) <= 1e-9 * max(1.0, abs(t0)):
        report.problems.append(
            f"tension: reads {rest['tension']!r} N at the start although the run set tension_0 = {t0!r} N: "
            "the model must start from tension_0"
        )


def _drives_off(report: Report, rest: dict, off: dict):
    report.trial.append(
        _line("drives off:", f"omega_u up to {off['omega_u']:+.4g} rad/s, omega_r up to {off['omega_r']:+.4g} rad/s,")
        + "\n"
        + _line(
            "",
            f"theta_u = {off['theta_u']:+.3g} rad, theta_r = {off['theta_r']:+.3g} rad, "
            f"tension {rest['tension']:.4g} -> {off['tension']:.4g} N",
        )
    )
    moved = False
    for n, sign, what in (("omega_u", 1, "forward (omega_u > 0)"), ("omega_r", -1, "back (omega_r < 0)")):
        roll = "unwind" if n.endswith("u") else "rewind"
        theta = "theta_" + n[-1]
        if abs(off[n]) <= EPS:
            continue
        moved = True
        if off[n] * sign < 0:
            report.problems.append(
                f"{n}: with both drives off the web's tension pulls the {roll} roll {what}, but {n} = "
                f"{off[n]:+.4g} rad/s: does it count the other way? (map it with factor = -1 if so)"
            )
        if off[theta] * off[n] < 0:
            report.problems.append(
                f"{theta}: {off[theta]:+.3g} rad after {n} = {off[n]:+.4g} rad/s: the angle must count with the speed"
            )
    if not moved:
        report.notes.append("trial: with both drives off neither roll moved (static friction?): signs not tested")
    elif not off["tension"] < rest["tension"]:
        report.problems.append(
            f"tension: rose from {rest['tension']:.4g} to {off['tension']:.4g} N while both rolls let web go "
            "(drives off): the tension's sign or the web's equation is the other way round"
        )


__all__ = ["run_trial"]
