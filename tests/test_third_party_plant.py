"""A plant FMU other than ours (pythonfmu, MODEL.md §1 in plain Python) runs under the same harness.

Both plants integrate the same equations independently, so Case 4 and LC with
either plant agree within the reference table's tolerance (0.01 kgf).
"""

import numpy as np
import pytest

from webtension_cosim.scenarios import (
    PLANT_MINIMUM,
    REFERENCE_KGF,
    REFERENCE_TIMES,
    REFERENCE_TOLERANCE_KGF,
    Scenario,
    from_kgf,
    to_kgf,
)
from webtension_cosim.simulation import value_at


@pytest.mark.parametrize("case", ["Case4", "LC"])
def test_third_party_plant_reproduces_case(py_plant_fmu, fmus, sim, case):
    _, controller = fmus
    sc = Scenario(case=case)
    theirs = sim(sc, py_plant_fmu, controller)
    ours = sim(sc)
    assert set(PLANT_MINIMUM) <= set(theirs.dtype.names)
    diff = theirs["plant.tension"] - ours["plant.tension"]
    assert np.max(np.abs(diff)) <= from_kgf(REFERENCE_TOLERANCE_KGF), to_kgf(np.max(np.abs(diff)))
    for t, ref in zip(REFERENCE_TIMES, REFERENCE_KGF[case]):
        assert to_kgf(value_at(theirs, "plant.tension", t)) == pytest.approx(ref, abs=REFERENCE_TOLERANCE_KGF)
