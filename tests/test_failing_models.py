"""A model that fails never takes a master down, and the error carries the model's own reason.

The model: the example pythonfmu plant whose ``do_step`` raises ``RuntimeError('unwind roll
empty')`` from t = 0.5 s on (pythonfmu turns it into fmi2Fatal, and logs the exception only
with logging on). Each master ends that run only, with exit status 1 (README, "Exit status"):

- the FMPy engine (``webtension-cosim run``): the exception's text in the error;
- the core's engine (``--engine native``) and the Rust master (``webtension run``): the call,
  the status and the time, and why the exception is not there (the ``fmi`` crate's logger
  cannot take pythonfmu's messages) with the command that shows it;
- a study: the failed runs are rows with that error, the table is written, exit status 1.

And a plant whose tension turns NaN: the controller refuses the value when it is set, and both
engines end the run with that refusal (the input named, the time given).

Before the fix the FMPy engine dropped the message and the core's engine died of a segfault
(exit status 139) freeing the instance after fmi2Fatal, which FMI 2.0 does not allow.
"""

import os
import subprocess
import sys

import pytest
from conftest import DIST, EXAMPLES
from test_rust_master import rust_master  # noqa: F401 - the fixture

REASON = "RuntimeError('unwind roll empty')"


def plant_variant(tmp_path_factory, name: str, old: str, new: str) -> str:
    """The example pythonfmu plant as class ``name``, with its source line(s) ``old`` made ``new``."""
    src = (EXAMPLES / "py_web_plant.py").read_text(encoding="utf-8")
    assert old in src
    src = src.replace("class PyWebPlant(Fmi2Slave):", f"class {name}(Fmi2Slave):").replace(old, new)
    d = tmp_path_factory.mktemp(name)
    (d / "plant.py").write_text(src, encoding="utf-8")
    cmd = [sys.executable, "-m", "pythonfmu", "build", "-f", str(d / "plant.py"), "-d", str(d)]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return str(d / f"{name}.fmu")


@pytest.fixture(scope="module")
def failing_fmu(tmp_path_factory):
    """The example plant whose do_step raises from t = 0.5 s on."""
    head = "    def do_step(self, current_time, step_size):\n"
    fail = "        if current_time >= 0.5:\n            raise RuntimeError('unwind roll empty')\n"
    return plant_variant(tmp_path_factory, "FailingPlant", head, head + fail)


@pytest.fixture(scope="module")
def nan_fmu(tmp_path_factory):
    """The example plant whose tension turns NaN from t = 0.5 s on."""
    tail = "        self.x = x\n        return True"
    nan = '        self.x = [float("nan"), *x[1:]] if current_time >= 0.5 else x\n        return True'
    return plant_variant(tmp_path_factory, "NanPlant", tail, nan)


@pytest.mark.parametrize("engine", ["fmpy", "native"])
def test_a_nan_output_ends_the_run_naming_the_input_that_refused_it(nan_fmu, tmp_path, engine):
    r = cosim("run", "--case", "Case4", "--plant", nan_fmu, "--assume-no-feedthrough", "--engine", engine, cwd=tmp_path)
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    assert 'fmi2SetReal: "tension_meas" = NaN is not a finite number' in r.stderr, r.stderr
    assert "t = 0.501000 s" in r.stderr, r.stderr


def cosim(*args, cwd):
    cmd = [sys.executable, "-m", "webtension_cosim", *map(str, args), "--dist", str(DIST)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.mark.parametrize("engine", ["fmpy", "native"])
def test_a_failing_run_ends_with_status_1_and_the_models_reason(failing_fmu, tmp_path, engine):
    r = cosim(
        "run", "--case", "Case4", "--plant", failing_fmu, "--assume-no-feedthrough", "--engine", engine, cwd=tmp_path
    )
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    assert "fmi2DoStep of plant returned fmi2Fatal at t = 0.500000 s" in r.stderr, r.stderr
    if engine == "fmpy":
        assert REASON in r.stderr, r.stderr
    else:
        assert "--engine fmpy` shows the exception" in r.stderr, r.stderr


def test_the_rust_master_ends_the_run_with_status_1(rust_master, ssp_file, failing_fmu, tmp_path):  # noqa: F811
    env = dict(os.environ, VIRTUAL_ENV=sys.prefix)
    cmd = [rust_master, "run", ssp_file, "--fmu", f"plant={failing_fmu}", "--assume-no-feedthrough", "plant"]
    r = subprocess.run([*cmd, "--stop", "1"], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert "fmi2DoStep of plant returned fmi2Fatal at t = 0.500000 s" in r.stderr and "panicked" not in r.stderr


def test_a_study_keeps_the_failures_as_rows_and_exits_with_1(failing_fmu, tmp_path):
    import pyarrow.parquet as pq

    out = tmp_path / "f.parquet"
    sets = ["--set", "controller.tension_ref=0.3 kgf,0.5 kgf"]
    r = cosim(
        "sweep", "--case", "Case4", *sets, "--plant", failing_fmu, "--assume-no-feedthrough", "--out", out, cwd=tmp_path
    )
    assert r.returncode == 1, (r.returncode, r.stderr[-2000:])
    t = pq.read_table(out).to_pylist()
    assert [row["status"] for row in t] == ["failed", "failed"]
    assert all(REASON in row["error"] and "t = 0.500000 s" in row["error"] for row in t), t
