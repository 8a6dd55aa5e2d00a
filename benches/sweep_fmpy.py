#!/usr/bin/env python3
"""Benchmark (not a test): the 200-run mismatch study (docs/studies.md) under FMPy + Dask, 1 and 2 workers.

    .venv/bin/python benches/sweep_fmpy.py [--workers 1 2] [--runs-per-axis 5 5 8]

The study: the 10 s Case 4 start-up at 1 ms, a grid of the observer's b_hat and C_hat
(0.6x-1.4x of the plant's nominal friction) and the set point t_ref (0.3-0.8 kgf):
5 x 5 x 8 = 200 runs.  For each worker count a fresh LocalCluster is started (its start-up is
reported apart), the study runs through sweep() into a fresh output twice: cold (the workers
import the package and get and unpack the FMUs on their first task) and warm (the same 200
runs again into another output, on the same workers).  The figures:

- runs/s: 200 / the wall time of sweep() (validation, sending the FMUs, every run, writing the
  rows and the table; the cluster's start-up excluded), cold and warm;
- speedup: runs/s with N workers over runs/s with 1;
- per run (medians over the table's rows, measured on the workers): setup (start values and
  fmi2Reset, or the first instantiation) and simulation (the coupled 10 s + metrics).
"""

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.compute as pc

from webtension_cosim.spec import Axis, Study
from webtension_cosim.study import ensure_fmus
from webtension_cosim.sweeps import sweep


def mismatch_study(n_b=5, n_c=5, n_t=8) -> Study:
    factors = lambda n: [f"{x:.4g}x" for x in np.linspace(0.6, 1.4, n)]  # noqa: E731
    t_refs = [f"{x:.4g} kgf" for x in np.linspace(0.3, 0.8, n_t)]
    return Study(
        case="Case4",
        name="mismatch-200",
        axes=(
            Axis("controller.b_hat", tuple(factors(n_b))),
            Axis("controller.C_hat", tuple(factors(n_c))),
            Axis("controller.tension_ref", tuple(t_refs)),
        ),
    )


def bench(study, workers, plant, controller):
    from distributed import LocalCluster

    t0 = time.perf_counter()
    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40
    )
    start = time.perf_counter() - t0
    walls = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for attempt in ("cold", "warm"):
                t1 = time.perf_counter()
                table = sweep(
                    study,
                    Path(tmp) / f"{attempt}.parquet",
                    scheduler=cluster.scheduler_address,
                    plant=plant,
                    controller=controller,
                    progress=False,
                    log=lambda m: None,
                )
                walls.append(time.perf_counter() - t1)
    finally:
        cluster.close()
    cold, wall = walls
    ok = pc.equal(table.column("status"), "ok")
    assert pc.all(ok).as_py(), "every run ok"
    setup = table.column("setup_s").to_pylist()
    total = table.column("wall_s").to_pylist()
    sim = [w - s for w, s in zip(total, setup)]
    return {
        "runs": table.num_rows,
        "start": start,
        "wall": wall,
        "rate": table.num_rows / wall,
        "cold_wall": cold,
        "cold_rate": table.num_rows / cold,
        "setup_med": statistics.median(setup),
        "setup_max": max(setup),
        "sim_med": statistics.median(sim),
        "run_med": statistics.median(total),
        "busy": sum(total) / (wall * workers),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--runs-per-axis", type=int, nargs=3, default=[5, 5, 8], metavar=("B_HAT", "C_HAT", "T_REF"))
    args = ap.parse_args()
    plant, controller = ensure_fmus()
    study = mismatch_study(*args.runs_per_axis)
    results = {}
    for n in args.workers:
        results[n] = r = bench(study, n, plant, controller)
        print(
            f"{n} worker(s): {r['runs']} runs in {r['wall']:.2f} s = {r['rate']:.1f} runs/s warm, "
            f"{r['cold_wall']:.2f} s = {r['cold_rate']:.1f} runs/s cold "
            f"(cluster start {r['start']:.1f} s, not counted); per run on a worker (warm): "
            f"setup {r['setup_med'] * 1e3:.2f} ms (median; first run of a worker {r['setup_max'] * 1e3:.0f} ms), "
            f"simulation {r['sim_med'] * 1e3:.1f} ms, "
            f"whole run {r['run_med'] * 1e3:.1f} ms; workers busy {r['busy'] * 100:.0f} % of the wall time"
        )
    base = results.get(min(results))
    for n, r in results.items():
        if n != min(results):
            print(
                f"speedup {min(results)} -> {n} workers: {r['rate'] / base['rate']:.2f}x warm, "
                f"{r['cold_rate'] / base['cold_rate']:.2f}x cold"
            )
    load = open("/proc/loadavg").read().split()[:3] if Path("/proc/loadavg").exists() else "?"
    print(f"load average during the benchmark: {' '.join(load)} (on {__import__('os').cpu_count()} cores)")


if __name__ == "__main__":
    main()
