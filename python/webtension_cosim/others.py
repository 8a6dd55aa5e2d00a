"""The same system under third-party masters from PyPI, with results shaped like the harness's.

- ``run_fmpy_ssp``: the .ssp under ``fmpy.ssp.simulate_ssp``.
- ``run_libcosim``: the .ssp (or one of its case variants) under libcosim (libcosimpy).
- ``run_ecospy``: the two FMUs coupled in Ecos (ecospy) by the harness's connection table.

Each returns a structured array with ``time`` and the requested ``"<instance>.<variable>"``
columns, one row per communication point from 0 to the stop time.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import zipfile

import numpy as np

from .fmuinfo import read_model_info
from .scenarios import PLANT_CONTROLLER, Scenario
from .simulation import scenario_start_values

DEFAULT_RECORD = ("plant.tension", "plant.omega_u", "plant.v_r", "controller.u_u", "controller.u_r")


def _structured(times, columns):
    dtype = [("time", np.float64)] + [(name, np.float64) for name in columns]
    out = np.empty(len(times), dtype=dtype)
    out["time"] = times
    for name, values in columns.items():
        out[name] = values
    return out


def run_fmpy_ssp(ssp, case="Case4", stop_time=10.0, step_size=1e-3, record=DEFAULT_RECORD):
    """fmpy.ssp.simulate_ssp with the case's parameter sets from the SSP.

    simulate_ssp labels each row with the time at the *start* of the step that
    produced it (values after the step), so the row for time t holds the values
    at t + step_size; here they are put back at the time they belong to, and the
    initial point (not recorded by fmpy) is left out.
    """
    from fmpy.ssp.simulation import simulate_ssp

    from .ssp import fmpy_parameter_set

    ps = fmpy_parameter_set(ssp, case)
    # simulate_ssp accumulates time; stop a hair early so it does not take one step too many
    res = simulate_ssp(str(ssp), stop_time=stop_time - step_size / 2, step_size=step_size, parameter_set=ps)
    names = res.dtype.names
    cols = {}
    for r in record:
        key = f"WebTensionSystem.{r}" if f"WebTensionSystem.{r}" in names else r
        cols[r] = res[key]
    times = np.round((res["time"] + step_size) / step_size) * step_size
    return _structured(times, cols)


def _extract_ssp(ssp):
    tmp = tempfile.mkdtemp(prefix="webtension-ssp-")
    with zipfile.ZipFile(ssp) as zf:
        zf.extractall(tmp)
    return tmp


def run_libcosim(ssp, case="Case4", stop_time=10.0, step_size=1e-3, record=DEFAULT_RECORD):
    """libcosim's fixed-step algorithm on the SSP variant of ``case`` (ssp.variant_file)."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    from .ssp import variant_file

    tmp = _extract_ssp(ssp)
    try:
        ssd = os.path.join(tmp, variant_file(case))
        step_ns = int(round(step_size * 1e9))
        ex = CosimExecution.from_ssp_file(ssd, step_size=step_ns)
        observer = CosimObserver.create_last_value()
        ex.add_observer(observer)
        refs = {}
        for r in record:
            inst, var = r.split(".", 1)
            idx = ex.slave_index_from_instance_name(inst)
            vr = next(v.reference for v in ex.slave_variables(idx) if v.name.decode() == var)
            refs[r] = (idx, vr)
        n = int(round(stop_time / step_size))
        data = np.empty((n, len(record)))
        for k in range(n):
            if not ex.step(1):
                raise RuntimeError(f"libcosim step {k} failed")
            for c, r in enumerate(record):
                idx, vr = refs[r]
                data[k, c] = observer.last_real_values(idx, [vr])[0]
        times = (np.arange(n) + 1) * step_size
        return _structured(times, {r: data[:, c] for c, r in enumerate(record)})
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run_ecospy(plant, controller, case="Case4", stop_time=10.0, step_size=1e-3, record=DEFAULT_RECORD):
    """Ecos: the FMUs added by path, connected by PLANT_CONTROLLER, the case as a named parameter set."""
    from ecospy import EcosSimulation, EcosSimulationStructure

    plant_info, controller_info = read_model_info(plant), read_model_info(controller)
    starts = scenario_start_values(Scenario(case=case), plant, controller, as_fmus=True)
    infos = {"plant": plant_info, "controller": controller_info}
    ss = EcosSimulationStructure()
    ss.add_model("plant", os.fspath(plant))
    ss.add_model("controller", os.fspath(controller))
    for src, dst in PLANT_CONTROLLER:
        ss.make_real_connection(src.replace(".", "::", 1), dst.replace(".", "::", 1))
    params = {}
    for inst, values in starts.items():
        for name, value in values.items():
            kind = infos[inst].variables[name].type
            params[f"{inst}::{name}"] = {"Real": float, "Integer": int, "Boolean": bool}[kind](value)
    ss.add_parameter_set(case, params)
    sim = EcosSimulation(structure=ss, step_size=step_size)
    try:
        sim.init(parameter_set=case)
        n = int(round(stop_time / step_size))
        ids = [r.replace(".", "::", 1) for r in record]
        data = np.empty((n + 1, len(record)))
        data[0] = [sim.get_real(i) for i in ids]
        for k in range(1, n + 1):
            sim.step()
            data[k] = [sim.get_real(i) for i in ids]
        sim.terminate()
    finally:
        sim.free()
    times = np.arange(n + 1) * step_size
    return _structured(times, {r: data[:, c] for c, r in enumerate(record)})


__all__ = ["run_fmpy_ssp", "run_libcosim", "run_ecospy"]
