"""Batch studies: reused instances, metrics, Dask (a LocalCluster, and a separate scheduler and
workers on loopback), results as they arrive, resuming after a SIGKILL, failures as rows."""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from webtension_cosim.master import System
from webtension_cosim.metrics import COLUMNS, metrics
from webtension_cosim.scenarios import REFERENCE_KGF, REFERENCE_TOLERANCE_KGF, to_kgf
from webtension_cosim.simulation import run_spec, structured
from webtension_cosim.spec import Study, plan, study_from_cli
from webtension_cosim.sweeps import sweep
from webtension_cosim.worker import Runner

BIN = Path(sys.executable).parent
CLI = [str(BIN / "webtension-cosim")]
RECORDED = ("plant.tension", "plant.omega_u", "controller.u_u", "controller.u_r", "controller.tension_est")


# ----------------------------------------------------------------------------- reuse

RUNS = [
    ("Case4", {}),
    ("LC", {"controller.tension_ref": 0.3 * 9.80665}),
    ("Case4", {"plant.e_u": 1e-3, "plant.W_u": 12.0, "controller.C_hat": 0.8 * 0.034323275}),
    ("Case1", {"controller.u_max": 2.2, "plant.noise_lc": 0.05, "plant.noise_seed": 3}),
]
FAILING = {"plant.R_u0": 0.01}  # within its bounds, but below R_core: refused at initialization


def _spec(fmus, case, values, stop=3.0):
    p = plan(Study(case=case, set=values, stop_time=stop, record=RECORDED), *fmus)
    return p.spec(p.runs()[0])


@pytest.fixture(scope="module")
def fresh(fmus):
    """Each run on instances of its own (no reuse)."""
    return [run_spec(_spec(fmus, case, values)) for case, values in RUNS]


@pytest.mark.parametrize("order", [[0, 1, 2, 3], [3, 2, 1, 0, 3, 0], [2, 0, 2, 1]])
def test_reused_instances_give_bit_identical_results_in_any_order(fmus, fresh, order):
    """One System, reset (fmi2Reset) with each run's start values: the run a fresh one gives."""
    specs = [_spec(fmus, case, values) for case, values in RUNS]
    system = System(specs[order[0]])
    try:
        system.initialize()
        slaves = {n: c.slave for n, c in system.components.items()}
        for n, i in enumerate(order):
            if n:
                system.reset(specs[i].starts)
            result = system.run(3.0, 1e-3, record=list(RECORDED))
            assert {n: c.slave for n, c in system.components.items()} == slaves, "reused, not made again"
            for name in result.dtype.names:
                assert np.array_equal(result[name], fresh[i][name]), (order, n, i, name)
    finally:
        system.terminate()


@pytest.mark.parametrize("engine", ["fmpy", "native"])
def test_a_failed_run_is_a_row_and_the_next_run_is_unaffected(fmus, fresh, engine):
    """A run the plant refuses is a failed row with the FMU's reason; the runner's next run
    (on fresh instances) is the run a fresh runner gives."""
    study = Study(case="Case4", points=(FAILING, {"plant.R_u0": 0.035}), stop_time=3.0, record=RECORDED)
    p = plan(study, *fmus)
    failing, ok = p.runs()
    runner = Runner(p, engine)
    try:
        row, trajectory = runner.run(failing)
        assert row["status"] == "failed" and trajectory is None
        assert "R_u0" in row["error"] and "R_core" in row["error"], row["error"]
        assert all(math.isnan(row[c]) for c in COLUMNS)
        row, trajectory = runner.run(ok)
        assert row["status"] == "ok"
        result = structured(*trajectory)
        for name in result.dtype.names:
            assert np.array_equal(result[name], fresh[0][name]), name
    finally:
        runner.close()


# ----------------------------------------------------------------------------- metrics


def test_metrics_reach_python_as_the_core_computes_them():
    """The definitions are tested in the core (crates/core/src/metrics.rs); this is the face."""
    n = 11
    r = np.zeros(n, dtype=[("time", "f8"), ("plant.tension", "f8"), ("controller.u_u", "f8"), ("controller.u_r", "f8")])
    r["time"] = np.arange(n) * 0.5
    r["plant.tension"] = [10, 10, 11, 10.5, 10.2, 10.0, 9.5, 9.9, 10.1, 10.0, 10.0]
    r["controller.u_u"] = [0, 1, 2, 2, 2, 1, 0, 0, 0, 0, 2]
    profile = {"t_ref": 10.0, "u_max": 2.0, "t_hold": 1.0, "v_final": 1.0, "accel": 1.0, "band": 0.3}
    m = metrics(r, profile)
    assert list(m) == list(COLUMNS)
    assert (m["max_abs_dev"], m["saturation_time"], m["settling_time_ramp_end"]) == (1.0, 1.5, 1.5)


@pytest.mark.parametrize("engine", ["fmpy", "native"])
def test_metrics_of_case4_follow_model_md(fmus, engine):
    p = plan(study_from_cli("Case4", ["controller.u_max=10,2.2"]), *fmus)
    runner = Runner(p, engine)
    try:
        (row, _), (low, _) = (runner.run(r) for r in p.runs())
    finally:
        runner.close()
    assert row["status"] == "ok"
    assert abs(to_kgf(row["final_tension"]) - REFERENCE_KGF["Case4"][3]) <= REFERENCE_TOLERANCE_KGF
    assert row["max_abs_dev_steady"] <= 0.3  # E4: inside +-0.3 N once the corners' transients are over
    assert row["max_abs_dev"] > 0.3  # ... but not during them
    assert row["saturation_time"] == 0.0 and row["max_abs_u"] < 10.0
    assert 0 < row["settling_time_ramp_start"] < 2.0 and 0 <= row["settling_time_ramp_end"] < 2.0
    assert low["max_abs_u"] == 2.2 and low["saturation_time"] > 0.0


# ----------------------------------------------------------------------------- Dask


def _serial_rows(study, fmus):
    p = plan(study, *fmus)
    runner = Runner(p, reuse=False)
    rows = {}
    for r in p.runs():
        row, traj = runner.run(r)
        rows[r["run_id"]] = (row, None if traj is None else structured(*traj))
    runner.close()
    return rows


def test_local_cluster_study_equals_serial_runs(fmus, tmp_path):
    study = study_from_cli(
        "Case4",
        ["controller.C_hat=0.8x,1.2x", "controller.tension_ref=0.3 kgf,0.5 kgf", "plant.R_u0=0.035,0.01"],
        stop_time=3.0,
        record=("plant.tension",),
    )
    out = tmp_path / "study.parquet"
    table = sweep(study, out, workers=2, plant=fmus[0], controller=fmus[1], progress=False)
    serial = _serial_rows(study, fmus)
    assert table.num_rows == 8 and table.column("run_id").to_pylist() == list(serial)
    assert table.column("run_index").to_pylist() == list(range(8))
    for row in table.to_pylist():
        ref, traj = serial[row["run_id"]]
        assert row["status"] == ref["status"]
        if row["plant.R_u0"] == 0.01:
            assert row["status"] == "failed" and "R_u0" in row["error"]
            continue
        assert row["status"] == "ok" and row["error"] is None
        for c in COLUMNS:
            assert row[c] == ref[c] or (math.isnan(row[c]) and math.isnan(ref[c])), c
        saved = pq.read_table(tmp_path / "study.parquet.trajectories" / f"{row['run_id']}.parquet")
        assert saved.column_names == ["time", "plant.tension"]
        assert np.array_equal(saved.column("plant.tension").to_numpy(), traj["plant.tension"])
    assert pq.read_table(out).schema.metadata[b"webtension.study"]
    # the axis columns are SI: 0.3 kgf in N
    assert sorted(set(table.column("controller.tension_ref").to_pylist())) == [0.3 * 9.80665, 0.5 * 9.80665]
    # the summary and plots again from the table alone
    r = subprocess.run([*CLI, "report", str(out), "--plots", str(tmp_path / "plots")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "8 runs (4 ok, 4 failed)" in r.stdout and "best 4:" in r.stdout and "failed (4):" in r.stdout
    for png in ("metrics_vs_axes.png", "heatmap.png"):
        assert (tmp_path / "plots" / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def _wait_for(predicate, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _rows_in_parts(out):
    parts = sorted(Path(str(out) + ".parts").glob("part-*.parquet"))
    return [r for p in parts for r in pq.read_table(p).to_pylist()]


def _big_study_args(n_tref=10):
    refs = ",".join(f"{0.3 + 0.05 * i:.2f} kgf" for i in range(n_tref))
    return ["--set", "controller.C_hat=0.9x,1.0x,1.1x", "--set", f"controller.tension_ref={refs}"]


class Cluster:
    """A `dask scheduler` and `dask worker` processes on loopback, started for one test."""

    def __init__(self, folder):
        self.folder = Path(folder)
        self.procs = []
        self.env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}

    def _start(self, *args):
        p = subprocess.Popen(
            [str(BIN / "dask"), *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=self.env
        )
        self.procs.append(p)
        return p

    def scheduler(self, name="scheduler"):
        import json

        f = self.folder / f"{name}.json"
        self.scheduler_proc = self._start(
            "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", str(f)
        )
        _wait_for(f.exists, 60, "the scheduler file")
        self.address = json.loads(f.read_text())["address"]
        assert self.address.startswith("tcp://127.0.0.1:")
        self.file = f
        return self.address

    def worker(self):
        return self._start(
            "worker", "--scheduler-file", str(self.file), "--nthreads", "1", "--no-dashboard", "--no-nanny"
        )

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                p.send_signal(signal.SIGKILL)
            p.wait(timeout=30)


def _sweep_cmd(fmus, out, *extra):
    return [*CLI, "sweep", *_big_study_args(), "--out", str(out), "--batch-size", "1", "--no-plots"] + [
        "--dist",
        str(Path(fmus[0]).parent),
        *extra,
    ]


def test_external_scheduler_and_workers_survive_a_killed_worker(fmus, tmp_path):
    """`dask scheduler` + two `dask worker` processes on loopback; the study goes through
    --scheduler ADDRESS; one worker is SIGKILLed mid-study and the other finishes it."""
    cluster = Cluster(tmp_path)
    try:
        address = cluster.scheduler()
        workers = [cluster.worker(), cluster.worker()]
        out = tmp_path / "ext.parquet"
        study = subprocess.Popen(
            _sweep_cmd(fmus, out, "--scheduler", address, "--flush-rows", "1"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        _wait_for(lambda: len(_rows_in_parts(out)) >= 3 or study.poll() is not None, 120, "the first rows")
        workers[0].send_signal(signal.SIGKILL)
        stdout, stderr = study.communicate(timeout=300)
        assert study.returncode == 0, stderr
        table = pq.read_table(out)
        ids = table.column("run_id").to_pylist()
        assert len(ids) == 30 and len(set(ids)) == 30
        assert set(table.column("status").to_pylist()) == {"ok"}
        assert len(_rows_in_parts(out)) == 30, "every run written once"
        assert "wrote" in stdout and "best 5:" in stdout
    finally:
        cluster.close()


def test_killed_scheduler_then_resume_on_a_new_cluster(fmus, tmp_path):
    out = tmp_path / "sched.parquet"
    first = Cluster(tmp_path)
    try:
        address = first.scheduler("first")
        first.worker()
        study = subprocess.Popen(
            _sweep_cmd(fmus, out, "--scheduler", address, "--flush-rows", "1"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        _wait_for(lambda: len(_rows_in_parts(out)) >= 3 or study.poll() is not None, 120, "the first rows")
        first.scheduler_proc.send_signal(signal.SIGKILL)
        _, stderr = study.communicate(timeout=300)
    finally:
        first.close()
    assert study.returncode == 1, stderr  # work done, not all of it: exit 1 (README, exit codes)
    assert "the Dask cluster went away" in stderr and "run the same command again" in stderr
    assert "Traceback" not in stderr
    before = {r["run_id"]: r for r in _rows_in_parts(out)}
    assert 3 <= len(before) < 30 and all(r["status"] == "ok" for r in before.values())
    second = Cluster(tmp_path)
    try:
        address = second.scheduler("second")
        second.worker()
        r = subprocess.run(_sweep_cmd(fmus, out, "--scheduler", address), capture_output=True, text=True, timeout=300)
    finally:
        second.close()
    assert r.returncode == 0, r.stderr
    assert f"{len(before)} of 30 runs have a row already" in r.stderr
    table = pq.read_table(out)
    assert table.num_rows == 30 and len(set(table.column("run_id").to_pylist())) == 30
    rows = {row["run_id"]: row for row in table.to_pylist()}
    assert all(rows[rid]["wall_s"] == row["wall_s"] for rid, row in before.items())


def test_sigkill_mid_study_then_resume_runs_only_the_missing(fmus, tmp_path):
    out = tmp_path / "resume.parquet"
    cmd = _sweep_cmd(fmus, out, "--workers", "1", "--flush-rows", "2")
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _wait_for(lambda: len(_rows_in_parts(out)) >= 4 or first.poll() is not None, 120, "the first rows")
        assert first.poll() is None, "the study ended before it could be killed"
        os.killpg(first.pid, signal.SIGKILL)  # the client and its local cluster, without warning
        first.wait(timeout=30)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    before = {r["run_id"]: r for r in _rows_in_parts(out)}
    assert 4 <= len(before) < 30 and not out.exists()
    parts_before = set(Path(str(out) + ".parts").glob("part-*.parquet"))

    second = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0, second.stderr
    assert f"{len(before)} of 30 runs have a row already; running the other {30 - len(before)}" in second.stderr
    assert "run/s" not in second.stderr and "it/s" not in second.stderr  # no progress bar off a terminal
    table = pq.read_table(out)
    ids = table.column("run_id").to_pylist()
    assert len(ids) == 30 and len(set(ids)) == 30  # none lost, none twice
    rows = {r["run_id"]: r for r in table.to_pylist()}
    for rid, r in before.items():  # kept as written, not run again
        assert rows[rid]["wall_s"] == r["wall_s"] and rows[rid]["worker"] == r["worker"]
    new_parts = set(Path(str(out) + ".parts").glob("part-*.parquet")) - parts_before
    rerun = [r["run_id"] for p in new_parts for r in pq.read_table(p).to_pylist()]
    assert not set(rerun) & set(before) and len(rerun) == 30 - len(before)

    third = subprocess.run(cmd, capture_output=True, text=True, timeout=120)  # nothing left to do
    assert third.returncode == 0 and "30 of 30 runs have a row already" in third.stderr


# ----------------------------------------------------------------------------- CLI


@pytest.mark.parametrize("sub", ["", "run", "sweep", "report", "study", "ssp", "info", "units"])
def test_every_subcommand_has_help(sub):
    r = subprocess.run([*CLI, *([sub] if sub else []), "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "usage:" in r.stdout.lower()


def test_run_writes_the_trajectory_and_prints_metrics(fmus, sim, tmp_path):
    from webtension_cosim.scenarios import Scenario

    out = tmp_path / "run.parquet"
    r = subprocess.run(
        [*CLI, "run", "--case", "LC", "--set", "controller.tension_ref=0.3 kgf", "--stop", "5", "--out", str(out)]
        + ["--record", "plant.tension,controller.u_u", "--dist", str(Path(fmus[0]).parent)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    t = pq.read_table(out)
    assert t.column_names == ["time", "plant.tension", "controller.u_u"] and t.num_rows == 5001
    ref = sim(Scenario("LC", t_ref="0.3 kgf", stop_time=5.0))
    assert np.array_equal(t.column("plant.tension").to_numpy(), ref["plant.tension"])
    line = next(x for x in r.stdout.splitlines() if x.strip().startswith("final_tension"))
    assert float(line.split()[1]) == pytest.approx(ref["plant.tension"][-1], rel=1e-5)


def test_sweep_refuses_bad_input_before_any_run(fmus, tmp_path):
    out = tmp_path / "bad.parquet"
    r = subprocess.run(
        [*CLI, "sweep", "--set", "controller.C_hat=0.8x,-1", "--set", "controller.tension_ref=0.5 kgf,3 m"]
        + ["--out", str(out), "--dist", str(Path(fmus[0]).parent)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2
    assert "refused before any run" in r.stderr
    assert "axis controller.C_hat (value 2): '-1'" in r.stderr and "below the FMU's min" in r.stderr
    assert "axis controller.tension_ref (value 2): '3 m'" in r.stderr and "does not fit 'N'" in r.stderr
    assert not out.exists() and not Path(str(out) + ".parts").exists()


def test_failed_runs_run_again_only_with_retry_failed(fmus, tmp_path):
    study = study_from_cli("Case4", ["plant.R_u0=0.035,0.01"], stop_time=1.0)
    out = tmp_path / "retry.parquet"
    logs = []
    kw = dict(workers=1, plant=fmus[0], controller=fmus[1], progress=False, log=logs.append)
    first = sweep(study, out, **kw)
    assert first.column("status").to_pylist() == ["ok", "failed"]
    again = sweep(study, out, **kw)  # every run has a row: nothing runs
    assert logs[-1].endswith("2 of 2 runs have a row already; running the other 0")
    assert again.column("wall_s").to_pylist() == first.column("wall_s").to_pylist()
    retried = sweep(study, out, retry_failed=True, **kw)
    assert logs[-1].endswith("1 of 2 runs have a row already; running the other 1")
    rows = _rows_in_parts(out)
    assert len(rows) == 3  # the failed run has two rows now; the table keeps the last written
    assert retried.num_rows == 2 and retried.column("status").to_pylist() == ["ok", "failed"]
    failed = [r for r in rows if r["status"] == "failed"]
    assert retried.to_pylist()[1]["wall_s"] == failed[-1]["wall_s"] != failed[0]["wall_s"]
