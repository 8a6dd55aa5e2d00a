"""Reference trajectories that guard bit-identical behaviour across refactors.

Each reference run is a scenario of the start-up study; for each recorded variable the
SHA-256 of the float64 bytes of its whole trajectory is kept, plus every 100th value so
that a changed hash can be read as a difference in numbers.
"""

from __future__ import annotations

import hashlib
import os

import numpy as np

from .scenarios import ECCENTRIC, RECORD, T_REF_KGF, Scenario, from_kgf
from .simulation import make_system

DECIMATE = 100


def reference_scenarios():
    """(id, Scenario) of every reference run."""
    runs = []
    for step in (1e-3, 2e-3):
        for case in ("Case1", "Case2", "Case3", "Case4", "LC"):
            for kgf in T_REF_KGF:
                runs.append((f"{case}-{kgf}kgf-{step * 1e3:g}ms", Scenario(case=case, t_ref=from_kgf(kgf), step_size=step)))
    runs.append(("Case4-eccentric-1ms", ECCENTRIC))
    runs.append(("LC-noise-1ms", Scenario(case="LC", plant=(("noise_lc", 0.05), ("noise_seed", 7)))))
    return runs


def digest(column: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(column, dtype="<f8").tobytes()).hexdigest()


def run_reference(scenario: Scenario, plant, controller) -> np.ndarray:
    system = make_system(scenario, plant, controller)
    try:
        return system.run(scenario.stop_time, scenario.step_size, record=RECORD)
    finally:
        system.terminate()


def summarize(result: np.ndarray) -> dict:
    return {
        name: {"sha256": digest(result[name]), "every_100th": [float(x) for x in result[name][::DECIMATE]]}
        for name in result.dtype.names
    }


def record_reference(dist) -> dict:
    plant = os.path.join(dist, "WebPlant.fmu")
    controller = os.path.join(dist, "TensionController.fmu")
    return {"runs": {rid: summarize(run_reference(sc, plant, controller)) for rid, sc in reference_scenarios()}}
