"""Fixtures of the FMPy harness tests: the FMUs in dist/ (built with ./build-fmu if missing)."""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DIST = Path(os.environ.get("WEBTENSION_DIST", REPO / "dist"))
PLANT = DIST / "WebPlant.fmu"
CONTROLLER = DIST / "TensionController.fmu"
SSP = DIST / "WebTensionSystem.ssp"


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
def ssp_file(fmus, tmp_path_factory):
    """The .ssp written by build-fmu; written from the FMUs here if build-fmu did not."""
    if SSP.exists() and SSP.stat().st_mtime >= max(Path(f).stat().st_mtime for f in fmus):
        return str(SSP)
    from harness.ssp import write_ssp

    return str(write_ssp(DIST, tmp_path_factory.mktemp("ssp") / "WebTensionSystem.ssp"))


@pytest.fixture(scope="session")
def py_plant_fmu(tmp_path_factory):
    """The third-party plant (tests/third_party/py_web_plant.py) packaged with pythonfmu."""
    from harness.thirdparty import build_py_web_plant

    return str(build_py_web_plant(tmp_path_factory.mktemp("third_party")))
