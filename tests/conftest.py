"""Fixtures of the Python tests: the FMUs in dist/ (built with ./build-fmu if missing), and a
memo of simulated scenarios for this test session (the package itself caches nothing)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DIST = Path(os.environ.get("WEBTENSION_DIST", REPO / "dist"))

# The tests run as in an activated venv: the Rust master finds the environment a pythonfmu
# model needs (pythonfmu, libpython) through VIRTUAL_ENV, as it does for a user who activated it
os.environ.setdefault("VIRTUAL_ENV", sys.prefix)
PLANT = DIST / "WebPlant.fmu"
CONTROLLER = DIST / "TensionController.fmu"
SSP = DIST / "WebTensionSystem.ssp"
EXAMPLES = REPO / "examples" / "third_party_plants"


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


def build_example(script: str, dest) -> str:
    """An example plant of examples/third_party_plants/ built as its README says (pythonfmu build)."""
    import sys

    out = subprocess.run(
        [sys.executable, "-m", "pythonfmu", "build", "-f", str(EXAMPLES / script), "-d", str(dest)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    [fmu] = Path(dest).glob("*.fmu")
    return str(fmu)


@pytest.fixture(scope="session")
def py_plant_fmu(tmp_path_factory):
    """The example plant with our names and units, no units and no dependencies declared (py_web_plant.py)."""
    return build_example("py_web_plant.py", tmp_path_factory.mktemp("py_web_plant"))


@pytest.fixture(scope="session")
def vendor_fmu(tmp_path_factory):
    """The example plant with its own names and units, declared (vendor_roll.py; vendor_roll.map.toml)."""
    return build_example("vendor_roll.py", tmp_path_factory.mktemp("vendor_roll"))


@pytest.fixture(scope="session")
def vendor_map():
    return str(EXAMPLES / "vendor_roll.map.toml")
