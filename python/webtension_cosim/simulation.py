"""Run a scenario of scenarios.py with the master of master.py.

    from webtension_cosim import Scenario, simulate
    result = simulate(Scenario("Case4", t_ref="0.5 kgf"), plant="dist/WebPlant.fmu",
                      controller="dist/TensionController.fmu")
    result["plant.tension"]   # N, one value per communication point

A plant other than WebPlant is checked against the plant contract first (contract.py) and
coupled through its mapping file, if it needs one:

    simulate(Scenario("Case4"), "VendorRoll.fmu", "dist/TensionController.fmu",
             plant_map="vendor_roll.map.toml")

Nothing is cached: every call runs the FMUs (a batch of runs reuses its instances through
sweep.py instead).
"""

from __future__ import annotations

import os

import numpy as np

from .contract import Coupling, couple, plant_view
from .fmuinfo import read_model_info
from .master import System
from .scenarios import PLANT_CONTROLLER, RECORD, Scenario, start_values


def plant_coupling(plant, plant_map=None, assume_no_feedthrough=False, coupling: Coupling | None = None) -> Coupling:
    """The plant's Coupling: ``coupling`` if given, else the contract check's (PlantError if it fails)."""
    if coupling is not None:
        return coupling
    return couple(plant, plant_map, assume_no_feedthrough)[0]


def scenario_start_values(scenario: Scenario, plant, controller, coupling: Coupling | None = None) -> dict:
    """{instance: {name: value}} for ``scenario`` with these FMUs (plant values by contract name, SI)."""
    return start_values(scenario, plant_view(plant, coupling), read_model_info(controller))


def make_system(
    scenario: Scenario,
    plant,
    controller,
    scheme="gauss-seidel",
    connections=PLANT_CONTROLLER,
    zero_start=False,
    plant_map=None,
    assume_no_feedthrough=False,
    coupling: Coupling | None = None,
):
    """An initialised System for ``scenario`` (the caller terminates it)."""
    coupling = plant_coupling(plant, plant_map, assume_no_feedthrough, coupling)
    starts = scenario_start_values(scenario, plant, controller, coupling)
    system = System(
        {"plant": str(plant), "controller": str(controller)},
        connections,
        scheme=scheme,
        zero_start=zero_start,
        **coupling.system_options(),
    )
    try:
        system.initialize(starts)
    except Exception:
        system.terminate()
        raise
    return system


def available(record, plant, coupling: Coupling | None = None):
    """The names in ``record`` that the plant FMU actually has (third-party plants may offer fewer)."""
    names = set(plant_view(plant, coupling).variables)
    return tuple(r for r in record if not r.startswith("plant.") or r.split(".", 1)[1] in names)


def simulate(
    scenario: Scenario,
    plant,
    controller,
    scheme="gauss-seidel",
    record=RECORD,
    zero_start=False,
    plant_map=None,
    assume_no_feedthrough=False,
) -> np.ndarray:
    """Simulate ``scenario`` from 0 to its stop time; a structured array (``time`` + ``record``).

    ``scheme`` and ``zero_start`` choose the coupling (see master.System); ``plant_map`` (a
    mapping file) and ``assume_no_feedthrough`` how the plant meets the plant contract
    (docs/plant-contract.md).  A plant that does not meet it raises contract.PlantError.
    """
    plant, controller = os.path.abspath(plant), os.path.abspath(controller)
    coupling = plant_coupling(plant, plant_map, assume_no_feedthrough)
    record = available(tuple(record), plant, coupling)
    system = make_system(scenario, plant, controller, scheme=scheme, zero_start=zero_start, coupling=coupling)
    try:
        return system.run(scenario.stop_time, scenario.step_size, record=record)
    finally:
        system.terminate()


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
