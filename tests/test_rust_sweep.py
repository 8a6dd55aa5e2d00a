"""`webtension sweep` (the Rust master) and `webtension-cosim sweep` (FMPy + Dask) share a study
format, run ids and result table (docs/studies.md): a study started by one is finished by the
other, and the rows either writes hold the same doubles."""

import math
import os
import subprocess
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from test_rust_master import rust_master  # noqa: F401 - the fixture

from webtension_cosim.metrics import COLUMNS
from webtension_cosim.spec import plan, study_from_cli
from webtension_cosim.sweeps import sweep

C_HAT = ["0.8x", "1.0x", "1.2x"]
STOP = 2.0


def rust_sweep(rust_master, fmus, out, *args):  # noqa: F811 - the fixture's value
    return subprocess.run(
        [rust_master, "sweep", *map(str, args), "--out", str(out), "--dist", str(Path(fmus[0]).parent), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )


def py_sweep(fmus, out, c_hat, **kw):
    study = study_from_cli("Case4", [f"controller.C_hat={','.join(c_hat)}"], stop_time=STOP, **kw)
    return sweep(study, out, workers=1, plant=fmus[0], controller=fmus[1], progress=False, log=print)


def rows(path) -> list:
    return pq.read_table(path).to_pylist()


def same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


@pytest.fixture(scope="module")
def reference(fmus, tmp_path_factory):
    """The whole study run by the Python side alone: {run_id: row}."""
    out = tmp_path_factory.mktemp("ref") / "s.parquet"
    table = py_sweep(fmus, out, C_HAT, record=("plant.tension",))
    return {r["run_id"]: r for r in table.to_pylist()}


def assert_rows_equal(table, reference, run_index=(0, 1, 2)):
    """Rows equal to the reference; ``run_index``: the position in the study that wrote each."""
    assert [r["run_id"] for r in table] == list(reference)
    assert [r["run_index"] for r in table] == list(run_index)
    for r in table:
        ref = reference[r["run_id"]]
        assert r["status"] == ref["status"] == "ok" and r["error"] is None
        assert r["controller.C_hat"] == ref["controller.C_hat"]
        for c in COLUMNS:
            assert same(r[c], ref[c]), (c, r[c], ref[c])


def test_the_run_ids_are_those_of_the_python_plan(rust_master, fmus):  # noqa: F811
    study = study_from_cli("Case4", [f"controller.C_hat={','.join(C_HAT)}", "controller.tension_ref=0.3 kgf,0.5 kgf"])
    ids = [r["run_id"] for r in plan(study, fmus[0], fmus[1]).runs()]
    r = rust_sweep(
        rust_master,
        fmus,
        "unused.parquet",
        "--set",
        f"controller.C_hat={','.join(C_HAT)}",
        "--set",
        "controller.tension_ref=0.3 kgf,0.5 kgf",
        "--dry-run",
    )
    assert r.returncode == 0, r.stderr
    assert [line.split()[0] for line in r.stdout.splitlines()] == ids
    assert "6 runs" in r.stderr


def test_a_study_started_in_python_is_finished_in_rust(rust_master, fmus, reference, tmp_path):  # noqa: F811
    out = tmp_path / "s.parquet"
    py_sweep(fmus, out, C_HAT[:2], record=("plant.tension",))  # an interrupted study: 2 of its 3 runs
    study = ("--set", f"controller.C_hat={','.join(C_HAT)}", "--stop", "2 s", "--record", "plant.tension")
    r = rust_sweep(rust_master, fmus, out, *study)
    assert r.returncode == 0, r.stderr
    assert "2 of 3 runs have a row already; running the other 1" in r.stderr, r.stderr
    table = rows(out)
    assert_rows_equal(table, reference)
    here = str(os.getpid())  # worker = host:pid:thread; Python ran in this process, Rust in its own
    assert [r["worker"].split(":")[1] == here for r in table] == [True, True, False]
    # the trajectory of the run made in Rust is the one Python made
    rid = table[2]["run_id"]
    ours = pq.read_table(tmp_path / "s.parquet.trajectories" / f"{rid}.parquet")
    assert ours.column_names == ["time", "plant.tension"]
    assert ours.column("plant.tension").to_pylist()[-1] == reference[rid]["final_tension"]
    # run again: nothing left to do, the table is the same
    again = rust_sweep(rust_master, fmus, out, *study)
    assert again.returncode == 0 and "3 of 3 runs have a row already" in again.stderr
    again_rows = rows(out)
    assert len(again_rows) == len(table)
    for a, b in zip(again_rows, table):
        assert a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)


def test_a_study_started_in_rust_is_finished_in_python(rust_master, fmus, reference, tmp_path):  # noqa: F811
    out = tmp_path / "s.parquet"
    r = rust_sweep(
        rust_master,
        fmus,
        out,
        "--set",
        f"controller.C_hat={C_HAT[0]},{C_HAT[2]}",
        "--stop",
        "2",
        "--threads",
        "2",
        "--record",
        "plant.tension",
    )
    assert r.returncode == 0, r.stderr
    assert len(rows(out)) == 2
    # Python reads the Rust parts (and Rust's study.json), runs only the missing 1.0x
    table = py_sweep(fmus, out, C_HAT, record=("plant.tension",)).to_pylist()
    assert_rows_equal(table, reference, run_index=(0, 1, 1))  # 1.2x was run 1 of the Rust study
    here = str(os.getpid())  # worker = host:pid:thread; Python ran in this process, Rust in its own
    assert [r["worker"].split(":")[1] == here for r in table] == [False, True, False]


def test_another_study_in_the_same_output_is_refused(rust_master, fmus, tmp_path):  # noqa: F811
    out = tmp_path / "s.parquet"
    py_sweep(fmus, out, C_HAT[:2])
    r = rust_sweep(rust_master, fmus, out, "--set", "controller.C_hat=0.8x,1.0x", "--stop", "3")
    assert r.returncode == 2
    assert "belong to another study (stop_time differ" in r.stderr, r.stderr


def test_a_failed_run_is_a_row_with_the_fmu_s_message(rust_master, fmus, tmp_path):  # noqa: F811
    out = tmp_path / "f.parquet"
    r = rust_sweep(rust_master, fmus, out, "--set", "plant.R_u0=0.035,0.01", "--stop", "1", "--threads", "2")
    assert r.returncode == 1, r.stderr  # work done, not all of it succeeded (README, "Exit status")
    assert "1 of 2 runs failed" in r.stderr, r.stderr
    ok, failed = rows(out)
    assert ok["status"] == "ok" and ok["error"] is None and ok["final_tension"] > 4.0
    assert failed["status"] == "failed" and "R_u0" in failed["error"] and "R_core" in failed["error"], failed["error"]
    assert all(math.isnan(failed[c]) for c in COLUMNS)
    assert "1 failed" in r.stdout


def test_bad_input_is_refused_before_any_run_naming_the_axis_and_the_value(rust_master, fmus, tmp_path):  # noqa: F811
    out = tmp_path / "bad.parquet"
    r = rust_sweep(
        rust_master, fmus, out, "--set", "controller.C_hat=0.8x,-1", "--set", "controller.tension_ref=0.5 kgf,3 m"
    )
    assert r.returncode == 2
    assert "refused before any run" in r.stderr
    assert "axis controller.C_hat (value 2): '-1'" in r.stderr and "below the FMU's min" in r.stderr, r.stderr
    assert "axis controller.tension_ref (value 2): '3 m'" in r.stderr and "does not fit 'N'" in r.stderr
    assert not out.exists() and not Path(str(out) + ".parts").exists()


def test_a_mapped_plant_sweeps_as_in_python(rust_master, fmus, vendor_fmu, vendor_map, tmp_path):  # noqa: F811
    """--map on VendorRoll (kN, rpm, mV, ...): the run ids of the Python plan (with the coupling
    in their documents) and, row for row, the metrics of `webtension-cosim sweep --map`; a plant
    parameter axis by its contract name (plant.C_u is VendorRoll's unwind_coulomb)."""
    import os
    import sys

    from test_rust_master import libpython

    lib = libpython()
    sets = ["controller.tension_ref=0.3 kgf,0.5 kgf", "plant.C_u=0.9x,1.1x"]
    study = study_from_cli("Case4", sets, stop_time=STOP)
    py_out, rs_out = tmp_path / "py.parquet", tmp_path / "rs.parquet"
    ref = sweep(
        study, py_out, workers=1, plant=vendor_fmu, controller=fmus[1], plant_map=vendor_map, progress=False, log=print
    ).to_pylist()
    assert len(ref) == 4 and all(r["status"] == "ok" for r in ref), ref
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p), PYTHONHOME=sys.base_prefix)
    args = ["--set", sets[0], "--set", sets[1], "--stop", f"{STOP} s", "--plant", vendor_fmu, "--map", vendor_map]
    cmd = [rust_master, "sweep", *args, "--preload", lib, "--out", str(rs_out), "--quiet", "--threads", "1"]
    r = subprocess.run([*cmd, "--dist", str(Path(fmus[0]).parent)], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    ours = rows(rs_out)
    assert [x["run_id"] for x in ours] == [x["run_id"] for x in ref]
    for a, b in zip(ours, ref):
        assert a["status"] == "ok" and a["error"] is None, a
        for c in ("controller.tension_ref", "plant.C_u", *COLUMNS):
            assert same(a[c], b[c]), (c, a[c], b[c])
    assert 1.0 < ours[0]["final_tension"] < 5.0  # N (not kN): through the mapping, 2 s into the 2.94 N step


def test_a_study_files_plant_map_gives_the_python_plan(rust_master, fmus, vendor_fmu, vendor_map, tmp_path):  # noqa: F811
    """[fmus] plant_map (relative to the study file): the ids of the Python plan through the
    mapping, a plant axis by contract name in N taken to VendorRoll's kN start."""
    import shutil

    from webtension_cosim.spec import load_study

    shutil.copy(vendor_map, tmp_path / "roll.map.toml")
    toml = tmp_path / "v.toml"
    toml.write_text(
        f'[study]\ncase = "Case4"\n[fmus]\nplant = "{vendor_fmu}"\nplant_map = "roll.map.toml"\n'
        '[[axis]]\nname = "plant.tension_0"\nvalues = ["0.5 kgf", "4.9 N", "1.1x"]\n'
    )
    study = load_study(toml)
    runs = plan(study, controller=fmus[1]).runs()
    r = rust_sweep(rust_master, fmus, tmp_path / "unused.parquet", toml, "--dry-run")
    assert r.returncode == 0, r.stderr
    assert [line.split()[0] for line in r.stdout.splitlines()] == [x["run_id"] for x in runs]
    assert len(runs) == 3


def test_a_study_file_runs_as_in_python(rust_master, fmus, tmp_path):  # noqa: F811
    """A TOML study with a sampled axis (Latin hypercube) and an Integer axis: the same runs."""
    from webtension_cosim.spec import load_study

    toml = tmp_path / "lhs.toml"
    toml.write_text(
        '[study]\ncase = "LC"\nstop_time = "0.5 s"\n'
        '[[axis]]\nname = "plant.b_u"\nrange = ["0.8x", "1.2x"]\n'
        '[[axis]]\nname = "plant.noise_seed"\nvalues = [1, 2]\n'
        "[sampling]\nsamples = 3\nseed = 7\n"
    )
    study = load_study(toml)
    ids = [r["run_id"] for r in plan(study, fmus[0], fmus[1]).runs()]
    out = tmp_path / "lhs.parquet"
    r = rust_sweep(rust_master, fmus, out, toml)
    assert r.returncode == 0, r.stderr
    table = rows(out)
    assert [r["run_id"] for r in table] == ids and len(ids) == 6
    assert all(r["status"] == "ok" for r in table)
    ref = sweep(
        study, tmp_path / "py.parquet", workers=1, plant=fmus[0], controller=fmus[1], progress=False
    ).to_pylist()
    for a, b in zip(table, ref):
        assert a["plant.b_u"] == b["plant.b_u"] and a["plant.noise_seed"] == b["plant.noise_seed"]
        for c in COLUMNS:
            assert same(a[c], b[c]), c
