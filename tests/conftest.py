"""Fixtures of the Python tests: the FMUs in dist/ (built with ./build-fmu if missing), and a
memo of simulated scenarios for this test session (the package itself caches nothing)."""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DIST = Path(os.environ.get("WEBTENSION_DIST", REPO / "dist"))
PLANT = DIST / "WebPlant.fmu"
CONTROLLER = DIST / "TensionController.fmu"
SSP = DIST / "WebTensionSystem.ssp"
PY_PLANT_SOURCE = REPO / "tests" / "third_party" / "py_web_plant.py"


def _build():
    if not (PLANT.exists() and CONTROLLER.exists()):
        subprocess.run([str(REPO / "build-fmu")], cwd=REPO, check=True)


@pytest.fixture(scope="session")
def fmus():
    """(plant, controller) paths of our two FMUs."""
    _build()
    return str(PLANT), str(CONTROLLER)


@pytest.fixture(scope="session")
def plant_fmu(fmus):
    return fmus[0]


@pytest.fixture(scope="session")
def controller_fmu(fmus):
    return fmus[1]


@pytest.fixture(scope="session")
def plant_info(fmus):
    from webtension_cosim.fmuinfo import read_model_info

    return read_model_info(fmus[0])


@pytest.fixture(scope="session")
def controller_info(fmus):
    from webtension_cosim.fmuinfo import read_model_info

    return read_model_info(fmus[1])


@pytest.fixture(scope="session")
def sim(fmus):
    """simulate() with a memo for this session: sim(scenario, plant=..., controller=..., **coupling)."""
    from webtension_cosim.simulation import simulate

    memo = {}

    def run(scenario, plant=None, controller=None, **coupling):
        key = (scenario, plant or fmus[0], controller or fmus[1], tuple(sorted(coupling.items())))
        if key not in memo:
            r = simulate(scenario, key[1], key[2], **coupling)
            r.setflags(write=False)
            memo[key] = r
        return memo[key]

    return run


@pytest.fixture(scope="session")
def ssp_file(fmus, tmp_path_factory):
    """The .ssp written by build-fmu; written from the FMUs here if build-fmu did not."""
    if SSP.exists() and SSP.stat().st_mtime >= max(Path(f).stat().st_mtime for f in fmus):
        return str(SSP)
    from webtension_cosim.ssp import write_ssp

    return str(write_ssp(DIST, tmp_path_factory.mktemp("ssp") / "WebTensionSystem.ssp"))


@pytest.fixture(scope="session")
def py_plant_fmu(tmp_path_factory):
    """The third-party plant (tests/third_party/py_web_plant.py) packaged with pythonfmu."""
    from webtension_cosim.thirdparty import build_pythonfmu

    return str(build_pythonfmu(PY_PLANT_SOURCE, tmp_path_factory.mktemp("third_party")))
