"""The wheel (scripts/build-wheel) as a user gets it: installed into a fresh venv, on a PATH with
no Rust and outside any checkout, ``webtension-cosim run`` and an inline ``sweep`` work with no
other file, on the FMUs the wheel carries; the API names those FMUs. The dependencies come from
the wheelhouse that scripts/setup fills at the pinned versions (no download here)."""

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import REPO

WHEELHOUSE = REPO / ".venv" / "wheelhouse"
WHEELS = sorted((REPO / "dist").glob("webtension_cosim-*-cp311-abi3-*manylinux_2_17_x86_64.whl"))
KGF = 9.80665


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv bin folder, environment of a user: its PATH has no cargo or rustc, no WEBTENSION_DIST)."""
    if not WHEELS:
        if os.environ.get("WEBTENSION_REQUIRE_FMUS"):
            pytest.fail("no wheel in dist/: scripts/run-tests builds it with scripts/build-wheel")
        pytest.skip("no wheel in dist/ (scripts/build-wheel)")
    assert (WHEELHOUSE / ".complete").exists(), "scripts/setup fills .venv/wheelhouse"
    venv = tmp_path_factory.mktemp("user") / "venv"
    # the venv's own Python: the interpreter this project's venv was made from
    base = Path(sys.base_prefix) / "bin" / "python3"
    subprocess.run([str(base), "-m", "venv", str(venv)], check=True)
    bin_ = venv / "bin"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("WEBTENSION_", "VIRTUAL_ENV", "PYTHON"))}
    env["PATH"] = str(bin_)
    for tool in ("cargo", "rustc", "maturin"):
        assert shutil.which(tool, path=env["PATH"]) is None, tool
    pip = [str(bin_ / "python"), "-m", "pip", "install", "-q", "--no-index", "--find-links", str(WHEELHOUSE)]
    r = subprocess.run(
        [*pip, str(WHEELS[-1])],
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    return bin_, env


def test_the_wheel_carries_the_fmus_and_the_native_core():
    if not WHEELS:
        pytest.skip("no wheel in dist/")
    names = set(zipfile.ZipFile(WHEELS[-1]).namelist())
    for f in ("WebPlant.fmu", "TensionController.fmu", "WebTensionSystem.ssp"):
        assert f"webtension_cosim/fmus/{f}" in names
        # the same bytes as dist/'s
        assert zipfile.ZipFile(WHEELS[-1]).read(f"webtension_cosim/fmus/{f}") == (REPO / "dist" / f).read_bytes()
    assert "webtension_cosim/_core.abi3.so" in names


def test_run_case4_from_the_wheel_alone(installed, tmp_path):
    bin_, env = installed
    r = subprocess.run(
        [str(bin_ / "webtension-cosim"), "run", "--case", "Case4", "--out", "case4.csv"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    final = next(line for line in r.stdout.splitlines() if line.strip().startswith("final_tension"))
    assert "(0.5094 kgf)" in final or "(0.5095 kgf)" in final, final  # the paper's table: 0.509 kgf at 9.9 s
    assert (tmp_path / "case4.csv").stat().st_size > 100_000


def test_an_inline_sweep_from_the_wheel_alone(installed, tmp_path):
    bin_, env = installed
    r = subprocess.run(
        [
            str(bin_ / "webtension-cosim"),
            "sweep",
            "--case",
            "Case4",
            "--set",
            "controller.tension_ref=0.3 kgf,0.5 kgf",
            "--stop",
            "4 s",
            "--workers",
            "1",
            "--out",
            "s.parquet",
            "--no-plots",
            "--quiet",
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    code = (
        "import json, pyarrow.parquet as pq; t = pq.read_table('s.parquet');"
        "print(json.dumps([t.column('status').to_pylist(), t.column('final_tension').to_pylist()]))"
    )
    out = subprocess.run([str(bin_ / "python"), "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    status, final = json.loads(out.stdout)
    assert status == ["ok", "ok"]
    assert abs(final[0] - 0.3 * KGF) < 0.1 * KGF and abs(final[1] - 0.5 * KGF) < 0.1 * KGF


def test_the_api_names_the_bundled_fmus(installed, tmp_path):
    bin_, env = installed
    code = (
        "import json, webtension_cosim.fmus as f;"
        "print(json.dumps([str(f.dist()), str(f.bundled()), str(f.fmu_path('plant')), str(f.fmu_path('ssp'))]))"
    )
    r = subprocess.run([str(bin_ / "python"), "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    dist, bundled, plant, ssp = map(Path, json.loads(r.stdout))
    assert dist == bundled and "site-packages" in bundled.parts
    assert plant == bundled / "WebPlant.fmu" and plant.is_file()
    assert ssp == bundled / "WebTensionSystem.ssp" and ssp.is_file()
