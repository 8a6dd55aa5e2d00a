"""Bit-identical behaviour: every reference run (tests/data/reference_trajectories.json, recorded
by scripts/record-reference before the refactors) gives the same doubles at every communication
point.  A change here is a change of behaviour: rerun the script only when one is intended."""

import json
from pathlib import Path

import numpy as np
import pytest

from webtension_cosim.reference import DECIMATE, digest, reference_scenarios, run_reference

REFERENCE = json.loads((Path(__file__).parent / "data" / "reference_trajectories.json").read_text())["runs"]
SCENARIOS = dict(reference_scenarios())


@pytest.mark.parametrize("run_id", sorted(REFERENCE))
def test_trajectory_is_bit_identical(fmus, run_id):
    result = run_reference(SCENARIOS[run_id], *fmus)
    for name, ref in REFERENCE[run_id].items():
        column = result[name]
        if digest(column) != ref["sha256"]:
            sampled = column[::DECIMATE]
            worst = float(np.max(np.abs(sampled - np.array(ref["every_100th"]))))
            pytest.fail(f"{run_id}: {name} differs from the reference (largest difference in the samples {worst:.3e})")
