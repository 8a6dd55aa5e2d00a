"""Reference trajectories that guard bit-identical behaviour across refactors.

Each reference run is a scenario of the start-up study; for each recorded variable the
SHA-256 of the float64 bytes of its whole trajectory is kept, plus every 100th value so
that a changed hash can be read as a difference in numbers.

    python -m webtension_cosim.reference [--out tests/data/reference_trajectories.json] [--dist dist]

records them (rerun only when a change of behaviour is intended, and say so in the commit);
tests/test_reference_trajectories.py reruns the same scenarios and compares.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys

import numpy as np

from .scenarios import CASES, ECCENTRIC, RECORD, T_REF_KGF, Scenario, from_kgf
from .simulation import simulate

DECIMATE = 100

#: The values the cases' "C_hat = C" and "b_hat = b" had when the reference was recorded:
#: constants in scenarios.py then, the plant's declared C_u and b_u (0.034323275 N.m,
#: 4.903325e-4 N.m.s/rad) now.  The reference runs keep them, so that they stay the runs
#: that were recorded and guard the FMUs bit for bit.
RECORDED_NOMINAL = {"C_u": 0.034323, "b_u": 4.9033e-4}


def _as_recorded(case: str, scenario: Scenario) -> Scenario:
    pinned = tuple(
        (name, RECORDED_NOMINAL[value.removeprefix("plant.")])
        for name, value in CASES[case].items()
        if isinstance(value, str) and value.startswith("plant.")
    )
    return scenario.with_(controller=pinned + scenario.controller)


def reference_scenarios():
    """(id, Scenario) of every reference run."""
    runs = []
    for step in (1e-3, 2e-3):
        for case in ("Case1", "Case2", "Case3", "Case4", "LC"):
            for kgf in T_REF_KGF:
                sc = Scenario(case=case, t_ref=from_kgf(kgf), step_size=step)
                runs.append((f"{case}-{kgf}kgf-{step * 1e3:g}ms", _as_recorded(case, sc)))
    runs.append(("Case4-eccentric-1ms", _as_recorded("Case4", ECCENTRIC)))
    noisy = Scenario(case="LC", plant=(("noise_lc", 0.05), ("noise_seed", 7)))
    runs.append(("LC-noise-1ms", _as_recorded("LC", noisy)))
    return runs


def digest(column: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(column, dtype="<f8").tobytes()).hexdigest()


def run_reference(scenario: Scenario, plant, controller, engine: str = "fmpy") -> np.ndarray:
    return simulate(scenario, plant, controller, engine=engine, record=RECORD)


def summarize(result: np.ndarray) -> dict:
    return {
        name: {"sha256": digest(result[name]), "every_100th": [float(x) for x in result[name][::DECIMATE]]}
        for name in result.dtype.names or ()
    }


def record_reference(dist) -> dict:
    plant = os.path.join(dist, "WebPlant.fmu")
    controller = os.path.join(dist, "TensionController.fmu")
    return {"runs": {rid: summarize(run_reference(sc, plant, controller)) for rid, sc in reference_scenarios()}}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m webtension_cosim.reference", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="tests/data/reference_trajectories.json")
    ap.add_argument("--dist", default="dist")
    a = ap.parse_args(argv)
    ref = record_reference(a.dist)
    with open(a.out, "w") as f:
        json.dump(ref, f, indent=1, sort_keys=True)
    print(f"wrote {a.out}: {len(ref['runs'])} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
