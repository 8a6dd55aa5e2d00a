"""Third-party masters from PyPI run the system and agree with the harness.

Coupling schemes, and the tolerance each one earns:

- libcosim (fixed-step algorithm, on the .ssp) and Ecos (the FMUs coupled by the
  harness's connection table) step every FMU and then pass the outputs on
  (Jacobi), after passing the initial outputs during initialization.  Every
  connection then carries the value of the previous communication point: a
  one-step delay the harness's own scheme (docs/interface.md order) does not have.
  The harness runs that scheme too (scheme="jacobi"); against it the tension must
  agree to round-off (1e-9 N: libcosim counts time in integer nanoseconds).
- fmpy.ssp.simulate_ssp is Jacobi as well, but starts every connection at 0.0
  instead of the initial outputs, so the plant sees u_u = u_r = 0 V for the first
  step; the harness reproduces that with zero_start=True, again to round-off.

Against the harness's own scheme the one-step delay (a 7° phase lag at the
130 rad/s crossover, inside the 50° margin of docs/model.md §3) must not cost more
than E5's figures, the spec's measure of "performs as well as" (0.3 N max,
0.06 N RMS).  For fmpy.ssp that holds once the start-up kick is gone: the kick
changes the tension by a fraction of a newton that static friction holds until
the rolls move at 2 s; it is checked from 5 s on (2 s + 2 τ_ol, τ_ol = 1.5 s).
"""

import numpy as np
import pytest

from webtension_cosim.others import run_ecospy, run_fmpy_ssp, run_libcosim
from webtension_cosim.scenarios import Scenario
from webtension_cosim.ssp import write_ssp

CASES = ["Case4", "LC"]
ROUND_OFF = 1e-9  # N, same coupling scheme
E5_MAX, E5_RMS = 0.3, 0.06  # N, docs/model.md §5 E5


def harness(sim, fmus, case, **coupling):
    return sim(Scenario(case=case), *fmus, **coupling)


def difference(theirs, ours, t_from=0.0, name="plant.tension"):
    """max and RMS of their values minus ours at their communication points (t >= t_from)."""
    idx = np.round(theirs["time"] / 1e-3).astype(int)
    np.testing.assert_allclose(ours["time"][idx], theirs["time"], rtol=0, atol=1e-9)
    d = (theirs[name] - ours[name][idx])[theirs["time"] >= t_from - 1e-9]
    return float(np.max(np.abs(d))), float(np.sqrt(np.mean(d**2)))


@pytest.mark.parametrize("case", CASES)
def test_libcosim(ssp_file, fmus, case, sim):
    theirs = run_libcosim(ssp_file, case)
    assert len(theirs) == 10000 and theirs["time"][-1] == pytest.approx(10.0)
    assert difference(theirs, harness(sim, fmus, case, scheme="jacobi"))[0] <= ROUND_OFF
    worst, rms = difference(theirs, harness(sim, fmus, case))
    assert worst <= E5_MAX and rms <= E5_RMS, (worst, rms)


@pytest.mark.parametrize("case", CASES)
def test_ecospy(fmus, case, sim):
    theirs = run_ecospy(*fmus, case=case)
    assert len(theirs) == 10001
    assert difference(theirs, harness(sim, fmus, case, scheme="jacobi"))[0] <= ROUND_OFF
    worst, rms = difference(theirs, harness(sim, fmus, case))
    assert worst <= E5_MAX and rms <= E5_RMS, (worst, rms)


@pytest.mark.parametrize("case", CASES)
def test_fmpy_ssp(ssp_file, fmus, case, sim):
    # fmpy.ssp starts every connection at 0 V: in the first step the tension pulls the bare
    # rewind core back a little (less than a turn, which WebPlant allows), then the loop takes over.
    theirs = run_fmpy_ssp(ssp_file, case)
    assert difference(theirs, harness(sim, fmus, case, scheme="jacobi", zero_start=True))[0] <= ROUND_OFF
    worst, rms = difference(theirs, harness(sim, fmus, case), t_from=5.0)
    assert worst <= E5_MAX and rms <= E5_RMS, (worst, rms)


def test_fmpy_ssp_scheme_with_third_party_plant(py_plant_fmu, controller_fmu, tmp_path, sim):
    """The same SSP with the third-party plant in it (no core stop) shows fmpy.ssp's scheme in full."""
    dist = tmp_path / "dist"
    dist.mkdir()
    (dist / "WebPlant.fmu").write_bytes(open(py_plant_fmu, "rb").read())
    (dist / "TensionController.fmu").write_bytes(open(controller_fmu, "rb").read())
    ssp = write_ssp(dist)
    fmus = (str(dist / "WebPlant.fmu"), str(dist / "TensionController.fmu"))
    theirs = run_fmpy_ssp(ssp, "Case4")
    # (the example plant declares no output dependencies: our master needs to be told it has none)
    free = {"assume_no_feedthrough": True}
    assert difference(theirs, harness(sim, fmus, "Case4", scheme="jacobi", zero_start=True, **free))[0] <= ROUND_OFF
    worst, rms = difference(theirs, harness(sim, fmus, "Case4", **free), t_from=5.0)
    assert worst <= E5_MAX and rms <= E5_RMS, (worst, rms)
    # before the rolls move, the kick of the zero start is held by static friction
    assert difference(theirs, harness(sim, fmus, "Case4", **free), t_from=0.0)[0] > ROUND_OFF
