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

from webtension_cosim.metrics import COLUMNS, metrics
from webtension_cosim.scenarios import REFERENCE_KGF, REFERENCE_TOLERANCE_KGF, to_kgf
from webtension_cosim.spec import Study, plan, study_from_cli
from webtension_cosim.sweep import settings_of, sweep
from webtension_cosim.worker import Runner

BIN = Path(sys.executable).parent
CLI = [str(BIN / "webtension-cosim")]
RECORDED = ("plant.tension", "plant.omega_u", "controller.u_u", "controller.u_r", "controller.tension_est")


def _settings(case="Case4", stop=3.0):
    return settings_of(Study(case=case, stop_time=stop, record=RECORDED))


# ----------------------------------------------------------------------------- reuse

RUNS = [
    ("Case4", {}),
    ("LC", {"controller.tension_ref": 0.3 * 9.80665}),
    ("Case4", {"plant.e_u": 1e-3, "plant.W_u": 12.0, "controller.C_hat": 0.8 * 0.034323275}),
    ("Case1", {"controller.u_max": 2.2, "plant.noise_lc": 0.05, "plant.noise_seed": 3}),
]
FAILING = ("Case4", {"plant.R_u0": 0.01})  # within its bounds, but below R_core: refused at initialization


def _run(runner, case, values, stop=3.0):
    result, *_ = runner.simulate(values, _settings(case, stop), RECORDED)
    return result


@pytest.fixture(scope="module")
def fresh(fmus):
    """Each run on instances of its own (no reuse)."""
    out = []
    for case, values in RUNS:
        r = Runner(*fmus, reuse=False)
        out.append(_run(r, case, values))
        r.close()
    return out


@pytest.mark.parametrize("order", [[0, 1, 2, 3], [3, 2, 1, 0, 3, 0], [2, 0, 2, 1]])
def test_reused_instances_give_bit_identical_results_in_any_order(fmus, fresh, order):
    runner = Runner(*fmus, reuse=True)
    try:
        first_system = None
        for n, i in enumerate(order):
            result = _run(runner, *RUNS[i])
            first_system = first_system or runner.system
            assert runner.system is first_system, "the instances are reused, not made again"
            for name in result.dtype.names:
                assert np.array_equal(result[name], fresh[i][name]), (order, n, i, name)
    finally:
        runner.close()


def test_a_failed_run_is_a_row_and_the_next_run_is_unaffected(fmus, fresh):
    runner = Runner(*fmus, reuse=True)
    try:
        _run(runner, *RUNS[0])
        row, _ = runner.run({"index": 0, "run_id": "x", "values": FAILING[1], "axes": {}}, _settings())
        assert row["status"] == "failed"
        assert "R_u0" in row["error"] and "R_core" in row["error"], row["error"]
        assert all(math.isnan(row[c]) for c in COLUMNS)
        result = _run(runner, *RUNS[2])
        for name in result.dtype.names:
            assert np.array_equal(result[name], fresh[2][name]), name
    finally:
        runner.close()


# ----------------------------------------------------------------------------- metrics


def _synthetic(tension, u_u, h=0.5):
    n = len(tension)
    r = np.zeros(n, dtype=[("time", "f8"), ("plant.tension", "f8"), ("controller.u_u", "f8"), ("controller.u_r", "f8")])
    r["time"] = np.arange(n) * h
    r["plant.tension"] = tension
    r["controller.u_u"] = u_u
    r["controller.u_r"] = -np.asarray(u_u) / 2
    return r


def test_metrics_by_their_definitions():
    # t = 0, 0.5, ..., 5.0; corners at 1.0 and 2.0 s; t_ref = 10 N; band 0.3 N
    tension = [10, 10, 11, 10.5, 10.2, 10.0, 9.5, 9.9, 10.1, 10.0, 10.0]
    u_u = [0, 1, 2, 2, 2, 1, 0, 0, 0, 0, 2]
    m = metrics(_synthetic(tension, u_u), t_ref=10.0, u_max=2.0, t_hold=1.0, v_final=1.0, accel=1.0, band=0.3)
    dev = np.array(tension) - 10
    assert m["max_abs_dev"] == 1.0
    assert m["rms_dev"] == pytest.approx(math.sqrt(np.mean(dev**2)), rel=1e-15)
    # after the transient: t >= 2.0 + 2.0 = 4.0 s: 10.1, 10.0, 10.0
    assert m["max_abs_dev_steady"] == abs(10.1 - 10.0)
    assert m["rms_dev_steady"] == pytest.approx(math.sqrt((10.1 - 10.0) ** 2 / 3), rel=1e-15)
    assert m["final_tension"] == 10.0
    assert m["max_abs_u"] == 2.0
    # steps starting saturated: k = 2, 3, 4 (u_u = 2); k = 10 is the last point, no step after it
    assert m["saturation_time"] == 3 * 0.5
    # after c1 = 1.0 over [1.0, 2.0]: |dev| = 1.0, 0.5, 0.2 -> last outside at t = 1.5, settles at 2.0
    assert m["settling_time_ramp_start"] == 1.0
    # after c2 = 2.0 over [2.0, 5.0]: 0.2, 0.0, 0.5, 0.1, 0.1, 0, 0 -> last outside t = 3.0, settles 3.5
    assert m["settling_time_ramp_end"] == 1.5


def test_metrics_not_settled_and_after_the_stop_are_nan():
    inside = [10, 10, 10, 10.1, 10]  # t = 0 ... 2 s
    m = metrics(_synthetic(inside, [0] * 5), t_ref=10.0, u_max=2.0, t_hold=1.0, v_final=5.0, accel=1.0)
    assert m["settling_time_ramp_start"] == 0.0  # inside the band over [1.0, 2.0]
    assert math.isnan(m["settling_time_ramp_end"])  # c2 = 6.0 s, after the stop
    assert math.isnan(m["max_abs_dev_steady"])
    tension = [10, 10, 10, 10, 11]
    m = metrics(_synthetic(tension, [0] * 5), t_ref=10.0, u_max=2.0, t_hold=0.5, v_final=0.5, accel=1.0)
    assert math.isnan(m["settling_time_ramp_end"])  # still outside the band at the last point


def test_metrics_of_case4_follow_model_md(fmus):
    runner = Runner(*fmus)
    try:
        s = settings_of(Study(case="Case4"))
        row, _ = runner.run({"index": 0, "run_id": "a", "values": {}, "axes": {}}, s)
        assert row["status"] == "ok"
        assert abs(to_kgf(row["final_tension"]) - REFERENCE_KGF["Case4"][3]) <= REFERENCE_TOLERANCE_KGF
        assert row["max_abs_dev_steady"] <= 0.3  # E4: inside +-0.3 N once the corners' transients are over
        assert row["max_abs_dev"] > 0.3  # ... but not during them
        assert row["saturation_time"] == 0.0 and row["max_abs_u"] < 10.0
        assert 0 < row["settling_time_ramp_start"] < 2.0 and 0 <= row["settling_time_ramp_end"] < 2.0
        low, _ = runner.run({"index": 1, "run_id": "b", "values": {"controller.u_max": 2.2}, "axes": {}}, s)
        assert low["max_abs_u"] == 2.2 and low["saturation_time"] > 0.0
    finally:
        runner.close()


# ----------------------------------------------------------------------------- Dask


def _serial_rows(study, fmus):
    from webtension_cosim.fmuinfo import read_model_info

    runner = Runner(*fmus, reuse=False)
    rows = {}
    for r in plan(study, read_model_info(fmus[0]), read_model_info(fmus[1])):
        row, traj = runner.run(
            {"index": r.index, "run_id": r.run_id, "values": r.values, "axes": r.axes}, settings_of(study)
        )
        rows[r.run_id] = (row, traj)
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
    assert study.returncode == 3, stderr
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
