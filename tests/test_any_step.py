"""Any communication step (docs/interface.md §4.2): the coupled Case 4 and load-cell start-ups at
steps that are divisors of T_s = 1 ms, not divisors of it, longer than it, and a random step
sequence, all to exactly 10 s. Where T_s is a multiple of the step the tension equals the 1 ms
run's at the shared instants (to 1e-9 N); elsewhere it stays within the reference table's
0.01 kgf (docs/model.md §5.4)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from webtension_cosim.scenarios import REFERENCE_KGF, REFERENCE_TIMES, Scenario, from_kgf
from webtension_cosim.simulation import make_system, simulate, value_at

CASES = ["Case4", "LC"]
TOL = from_kgf(0.01)


def _run_points(fmus, case, times):
    system = make_system(Scenario(case=case), *fmus)
    try:
        return system.run_points(times, record=["plant.tension"])
    finally:
        system.terminate()


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("step", [0.25e-3, 0.5e-3], ids=["0.25ms", "0.5ms"])
def test_divisors_of_the_sample_period_give_the_1ms_run(fmus, case, step):
    base = simulate(Scenario(case=case), *fmus)
    fine = simulate(Scenario(case=case, step_size=step), *fmus)
    assert fine["time"][-1] == pytest.approx(10.0, abs=1e-12)
    stride = round(1e-3 / step)
    shared = fine[::stride]
    assert len(shared) == len(base)
    np.testing.assert_allclose(shared["time"], base["time"], atol=1e-12)
    assert np.max(np.abs(shared["plant.tension"] - base["plant.tension"])) <= 1e-9


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("step", [0.3e-3, 1.5e-3, 2e-3], ids=["0.3ms", "1.5ms", "2ms"])
def test_other_steps_stay_on_the_reference_table(fmus, case, step):
    r = simulate(Scenario(case=case, step_size=step), *fmus)
    assert r["time"][-1] == 10.0
    for t, kgf in zip(REFERENCE_TIMES, REFERENCE_KGF[case]):
        assert value_at(r, "plant.tension", t) == pytest.approx(from_kgf(kgf), abs=TOL), f"t = {t} s"


@pytest.mark.parametrize("case", CASES)
def test_a_random_step_sequence(fmus, case):
    rng = np.random.default_rng(2026)
    steps = rng.uniform(0.1e-3, 3e-3, size=20000)
    times = np.concatenate([[0.0], np.cumsum(steps)])
    times = np.append(times[times < 10.0], 10.0)
    r = _run_points(fmus, case, times)
    assert r["time"][-1] == 10.0
    for t, kgf in zip(REFERENCE_TIMES, REFERENCE_KGF[case]):
        i = int(np.argmin(np.abs(r["time"] - t)))
        assert r["plant.tension"][i] == pytest.approx(from_kgf(kgf), abs=TOL), f"t = {t} s"


def test_a_run_that_ends_with_a_sliver_of_a_step_ends_at_10_s(fmus):
    """As OMSimulator's fixed-step master does: the sum of 10 000 steps of 1 ms is
    9.999999999999897, then a step of 1.03e-13 s. Every call returns fmi2OK."""
    times = [0.0]
    for _ in range(10000):
        times.append(times[-1] + 1e-3)
    assert times[-1] != 10.0
    times.append(10.0)
    r = _run_points(fmus, "Case4", times)
    assert r["time"][-1] == 10.0
    assert r["plant.tension"][-1] == pytest.approx(from_kgf(0.509), abs=TOL)


def test_fmpy_simulate_runs_the_controller_at_a_step_off_its_grid(controller_fmu, tmp_path):
    out = tmp_path / "c.csv"
    cmd = [
        str(Path(sys.executable).parent / "fmpy"),
        "simulate",
        controller_fmu,
        "--output-interval",
        "0.0015",
        "--output-file",
        str(out),
    ]
    p = subprocess.run(cmd, capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    rows = out.read_text().splitlines()
    assert len(rows) > 6000  # 10 s in steps of 1.5 ms (and a header)
    assert rows[-1].startswith("10")
