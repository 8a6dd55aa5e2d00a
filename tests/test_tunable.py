"""Tunable parameters in a running line (docs/interface.md "Tunable parameters"): Case 4 at
0.5 kgf in which the unwind's Coulomb friction C_u doubles at 5 s (through the plant's tunable
parameter), the controller's C_hat follows at 6 s, and the tension gain K_pt is raised at 8 s.
Checked against docs/model.md: with a stale C_hat the tension sits (C_u,new - C_hat)/R_u above
its set point (E1's offset); once C_hat follows it returns within E4's band; the gain change
leaves no bump; and the whole state, tuned values included, round-trips through a serialized
FMU state."""

import numpy as np
import pytest

from webtension_cosim.scenarios import RECORD, Scenario
from webtension_cosim.simulation import make_system, simulate, window

C_U = 0.034323  # N·m, the plant's default Coulomb friction (docs/model.md §4)
K_PT = 0.04413  # V/N, the default tension gain


def _tuned_run(fmus, stop=10.0):
    """The run with the three changes; returns the system (still running) and the result."""
    sc = Scenario(case="Case4")
    system = make_system(sc, *fmus)
    parts = [system.run(5.0, 1e-3, record=RECORD)]
    system.set("plant.C_su", 2 * C_U)  # static friction first: C_s >= C at every set
    system.set("plant.C_u", 2 * C_U)
    parts.append(system.run(6.0, 1e-3, record=RECORD)[1:])
    system.set("controller.C_hat", 2 * C_U)
    parts.append(system.run(8.0, 1e-3, record=RECORD)[1:])
    system.set("controller.K_pt", 1.5 * K_PT)
    parts.append(system.run(stop, 1e-3, record=RECORD)[1:])
    return system, np.concatenate(parts)


def test_friction_change_and_compensation_and_gain_change(fmus):
    system, r = _tuned_run(fmus)
    system.terminate()
    t_ref = Scenario(case="Case4").t_ref
    dev = r["plant.tension"] - t_ref
    # 5.5-6 s: the stale C_hat leaves the extra Coulomb torque uncompensated: the tension sits
    # dC/R_u above the unchanged Case 4 run (the observer's bias (C - C_hat)/R, docs/model.md §2)
    base = simulate(Scenario(case="Case4"), *fmus)
    w, wb = window(r, 5.5, 6.0), window(base, 5.5, 6.0)
    expected = C_U / np.mean(w["plant.R_u"])
    assert np.mean(w["plant.tension"] - wb["plant.tension"]) == pytest.approx(expected, rel=0.05)
    assert np.all(window(r, 0.0, 5.0)["plant.tension"] == window(base, 0.0, 5.0)["plant.tension"])
    # after C_hat follows (and the ramp ends at 7 s) the tension is back within E4's 0.3 N
    late = window(r, 8.5, 10.0)
    assert np.max(np.abs(late["plant.tension"] - t_ref)) < 0.3
    # no bump at the gain change: u_u moves no more at 8 s than from sample to sample around it
    i = int(np.argmin(np.abs(r["time"] - 8.0)))
    jumps = np.abs(np.diff(r["controller.u_u"][i - 50 : i + 50]))
    assert jumps[50] <= 3 * np.median(jumps) + 1e-6
    assert np.all(np.isfinite(dev))


def test_tuned_values_round_trip_through_a_serialized_state(fmus):
    system, first = _tuned_run(fmus, stop=8.5)
    slaves = {n: c.slave for n, c in system.components.items()}
    blobs = {n: bytes(s.serializeFMUstate(s.getFMUstate())) for n, s in slaves.items()}
    clock = (system.time, system._clock)
    rest = system.run(10.0, 1e-3, record=RECORD)
    # a fresh pair of instances, restored from the bytes, continues identically
    again = make_system(Scenario(case="Case4"), *fmus)
    for n, comp in again.components.items():
        comp.slave.setFMUstate(comp.slave.deSerializeFMUstate(blobs[n]))
        assert comp.get_value({"plant": "C_u", "controller": "C_hat"}[n]) == pytest.approx(2 * C_U)
    assert again.components["controller"].get_value("K_pt") == pytest.approx(1.5 * K_PT)
    again.time, again._clock = clock
    replay = again.run(10.0, 1e-3, record=RECORD)
    system.terminate()
    again.terminate()
    for name in rest.dtype.names:
        np.testing.assert_array_equal(rest[name], replay[name], err_msg=name)
