"""Run a :class:`~webtension_cosim.scenarios.Scenario`: the core plans it, an engine runs it.

    from webtension_cosim import Scenario, simulate
    result = simulate(Scenario("Case4", t_ref="0.5 kgf"))      # the FMUs by the rule of fmus.py
    result["plant.tension"]                                    # N, one value per communication point

Engines: ``"fmpy"`` (the FMPy engine of master.py, the reference) and ``"native"`` (the core's
own Rust master, with the GIL released); both run the same spec and give the same doubles. A
plant other than WebPlant is checked against the plant contract and coupled through its
mapping file (docs/plant-contract.md):

    simulate(Scenario("Case4"), "VendorRoll.fmu", plant_map="vendor_roll.map.toml")
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from . import _core
from .fmus import fmu_path
from .master import System
from .scenarios import RECORD, Scenario

ENGINES = ("fmpy", "native")


def plan(scenario: Scenario, plant=None, controller=None, plant_map=None, assume_no_feedthrough=False):
    """The scenario as the core plans it (a one-run ``_core.Plan``): PlantError for a plant
    that does not meet the contract, StudyError for an override that does not fit.

    Unlike a study's, a scenario's step need not divide its stop time (the last step is then
    shorter, docs/interface.md §4.2): the plan's own time grid is one step to the stop time,
    and :func:`spec` gives the run the scenario's grid."""
    plant, controller = fmu_path("plant", plant), fmu_path("controller", controller)
    study = scenario.study() | {"step_size": scenario.stop_time}
    return _core.Plan(
        study, os.path.abspath(plant), os.path.abspath(controller), plant_map and str(plant_map), assume_no_feedthrough
    )


def spec(scenario: Scenario, plant=None, controller=None, record: Sequence[str] = RECORD, **plant_options):
    """The scenario's run as a ``_core.SystemSpec`` (what an engine executes); ``record`` keeps
    the names the plant has (a third-party plant may lack optional outputs)."""
    p = plan(scenario, plant, controller, **plant_options)
    return p.spec(p.runs()[0], list(record)).with_(times=(0.0, scenario.stop_time, scenario.step_size))


def scenario_start_values(
    scenario: Scenario, plant=None, controller=None, *, as_fmus: bool = False, **plant_options
) -> dict:
    """{instance: {variable: value}}: the scenario's start values, in the order they are set.

    By contract name in SI (``as_fmus`` False: what ``--set`` takes), or as the FMUs take them
    (``as_fmus`` True: the models' own names and declared units, e.g. for another master's
    parameter set). They differ only for a plant coupled through a mapping file."""
    if as_fmus:
        s = spec(scenario, plant, controller, (), **plant_options)
        names = [name for name, _, _ in s.components]
        return {names[i]: dict(values) for i, values in enumerate(s.starts)}
    p = plan(scenario, plant, controller, **plant_options)
    return p.starts(p.runs()[0])


def make_system(
    scenario: Scenario,
    plant=None,
    controller=None,
    scheme: str = "gauss-seidel",
    zero_start: bool = False,
    **plant_options,
) -> System:
    """The FMPy engine's System for ``scenario``, initialised (the caller terminates it)."""
    system = System(spec(scenario, plant, controller, (), **plant_options), scheme=scheme, zero_start=zero_start)
    try:
        system.initialize()
    except Exception:
        system.terminate()
        raise
    return system


def structured(names: Sequence[str], data: bytes) -> np.ndarray:
    """A structured array of row-major float64 ``data`` with columns ``names`` (what the core
    gives for a trajectory)."""
    values = np.frombuffer(data, dtype="<f8").reshape(-1, len(names))
    out = np.empty(len(values), dtype=[(n, np.float64) for n in names])
    for j, n in enumerate(names):
        out[n] = values[:, j]
    return out


def run_spec(s, engine: str = "fmpy", scheme: str = "gauss-seidel", zero_start: bool = False) -> np.ndarray:
    """Execute a ``_core.SystemSpec`` with ``engine``: a structured array (``time`` + its record)."""
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: one of {', '.join(ENGINES)}")
    if engine == "native":
        if scheme != "gauss-seidel" or zero_start:
            raise ValueError("the native engine couples Gauss-Seidel only")
        return structured(*s.run_native())
    system = System(s, scheme=scheme, zero_start=zero_start)
    try:
        system.initialize()
        _, stop, step = s.times
        return system.run(stop, step, record=[name for name, *_ in s.record])
    finally:
        system.terminate()


def simulate(
    scenario: Scenario,
    plant=None,
    controller=None,
    *,
    engine: str = "fmpy",
    scheme: str = "gauss-seidel",
    record: Sequence[str] = RECORD,
    zero_start: bool = False,
    plant_map=None,
    assume_no_feedthrough: bool = False,
) -> np.ndarray:
    """Simulate ``scenario`` from 0 to its stop time: a structured array (``time`` + the names
    of ``record`` the plant has).

    ``engine`` "fmpy" or "native"; ``scheme`` and ``zero_start`` choose the FMPy engine's
    coupling (master.System); ``plant_map`` and ``assume_no_feedthrough`` how the plant meets
    the plant contract. Raises PlantError, StudyError, or MasterError with the FMU's message.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: one of {', '.join(ENGINES)}")
    s = spec(scenario, plant, controller, record, plant_map=plant_map, assume_no_feedthrough=assume_no_feedthrough)
    return run_spec(s, engine, scheme, zero_start)


def value_at(result: np.ndarray, name: str, t: float) -> float:
    """The value of ``name`` at the communication point nearest ``t``."""
    i = int(np.argmin(np.abs(result["time"] - t)))
    if abs(result["time"][i] - t) > 1e-9 + 0.5 * (result["time"][1] - result["time"][0]):
        raise ValueError(f"no communication point near t = {t}")
    return float(result[name][i])


def window(result: np.ndarray, t_start: float, t_end: float) -> np.ndarray:
    """The rows with t_start <= time <= t_end (with a tolerance of a nanosecond)."""
    t = result["time"]
    return result[(t >= t_start - 1e-9) & (t <= t_end + 1e-9)]
