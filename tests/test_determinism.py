"""Repeatability: a repeated run is identical; so is a run restored from an FMU state saved at 5 s."""

import numpy as np
import pytest

from webtension_cosim.scenarios import RECORD, Scenario
from webtension_cosim.simulation import make_system


def _run(fmus, scenario, stop):
    system = make_system(scenario, *fmus)
    try:
        return system.run(stop, scenario.step_size, record=RECORD)
    finally:
        system.terminate()


@pytest.mark.parametrize("case", ["Case4", "LC"])
def test_repeated_run_is_identical(fmus, case):
    sc = Scenario(case=case, stop_time=10.0)
    a, b = _run(fmus, sc, 10.0), _run(fmus, sc, 10.0)
    assert a.dtype == b.dtype
    for name in a.dtype.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


@pytest.mark.parametrize("case", ["Case4", "LC"])
def test_state_saved_at_5s_replays_identically(fmus, case):
    sc = Scenario(case=case)
    system = make_system(sc, *fmus)
    try:
        first = system.run(5.0, sc.step_size, record=RECORD)
        state = system.get_state()
        continued = system.run(10.0, sc.step_size, record=RECORD)
        system.set_state(state)
        replayed = system.run(10.0, sc.step_size, record=RECORD)
        system.free_state(state)
    finally:
        system.terminate()
    assert first["time"][-1] == pytest.approx(5.0) and continued["time"][0] == pytest.approx(5.0)
    assert len(continued) == len(replayed) == 5001
    for name in continued.dtype.names:
        np.testing.assert_array_equal(continued[name], replayed[name], err_msg=name)
    # and the continuation is the uninterrupted run
    whole = _run(fmus, sc, 10.0)
    for name in continued.dtype.names:
        np.testing.assert_array_equal(continued[name], whole[name][5000:], err_msg=name)
