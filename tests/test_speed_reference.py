"""The controller follows a line's own speed master (``speed_ref_external``, input ``speed_ref``).

A trapezoid other than the start-up profile (rest for 1.5 s, 0.5 m/s² up to 2.5 m/s, held), fed
into ``controller.speed_ref`` at every communication point of 1 and 2 ms: the rewind surface
speed follows it within 0.5 % after the ramp (docs/model.md §5.3 E7) and the tension keeps E4's
±0.3 N band but just after the ramp starts and ends. Without the flag the input is ignored and
Case 4 is the paper's, bit for bit (tests/test_reference_trajectories.py).
"""

import numpy as np
import pytest

from webtension_cosim import Scenario
from webtension_cosim.scenarios import T_REF_DEFAULT
from webtension_cosim.simulation import make_system

HOLD, ACCEL, V_FINAL, STOP = 1.5, 0.5, 2.5, 10.0
RAMP_END = HOLD + V_FINAL / ACCEL  # 6.5 s


def trapezoid(t: float) -> float:
    return min(V_FINAL, max(0.0, ACCEL * (t - HOLD)))


def run(fmus, step: float, external: bool = True) -> np.ndarray:
    scenario = Scenario("Case4", controller={"speed_ref_external": external}, step_size=step)
    record = ["plant.tension", "plant.v_r", "controller.v_ref"]
    rows = []
    with make_system(scenario, *fmus) as system:
        n = round(STOP / step)
        for k in range(n):
            t = k * step
            system.set("controller.speed_ref", trapezoid(t))
            r = system.run((k + 1) * step, step, record=record)
            rows.append(r[:1] if k < n - 1 else r)
    return np.concatenate(rows)


@pytest.mark.parametrize("step", [1e-3, 2e-3])
def test_a_speed_master_of_its_own_is_followed_and_the_tension_kept(fmus, step):
    r = run(fmus, step)
    t, tension, v_r, v_ref = r["time"], r["plant.tension"], r["plant.v_r"], r["controller.v_ref"]
    # the controller's reference is the input (held from the last sample: at most one sample old)
    assert np.all(np.abs(v_ref - np.array([trapezoid(x) for x in t])) <= ACCEL * step + 1e-12)
    # E7 after the ramp
    after = t >= RAMP_END + 1.0
    rel = np.abs(v_r[after] - V_FINAL) / V_FINAL
    assert rel.max() <= 0.005, rel.max()
    # E4: more than half of the points within 0.3 N, the others just after the ramp starts or ends
    dev = np.abs(tension - T_REF_DEFAULT)
    assert np.mean(dev <= 0.3) > 0.5
    out = t[dev > 0.3]
    assert np.all(((out >= HOLD) & (out <= HOLD + 2.0)) | ((out >= RAMP_END) & (out <= RAMP_END + 2.0))), out


def test_without_the_flag_the_input_is_ignored(fmus):
    with_input = run(fmus, 2e-3, external=False)
    # the start-up profile's reference, whatever speed_ref says: 0.7 m/s² from 2 s up to 3.5 m/s
    t = with_input["time"]
    expected = np.clip(0.7 * (t - 2.0), 0.0, 3.5)
    assert np.allclose(with_input["controller.v_ref"], expected, atol=0.7 * 2e-3 + 1e-12)
