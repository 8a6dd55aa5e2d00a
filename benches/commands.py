#!/usr/bin/env python3
"""Benchmark (not a test): whole commands as a user runs them, wall time from start to exit.

    .venv/bin/python benches/commands.py [--repeat 5] [--only run,sweep,cosim]

- ``run``: ``target/release/webtension run dist/WebTensionSystem.ssp --out <tmp>.parquet`` (the
  10 s Case 4 start-up, default recording), first with an empty FMU cache (the archives are
  unzipped once), then with the cache filled (the median of the repeats);
- ``sweep``: ``webtension sweep`` of the 108-run study (C_hat x b_hat x t_ref, 6 x 6 x 3,
  default output) with ``--threads 1`` and ``--threads 2``: runs/s of the whole command and the
  speedup;
- ``cosim``: ``webtension-cosim sweep`` (FMPy + Dask) of a 1-run study and of the 108-run study
  on ``--workers 2``, whole command (cluster start, imports, runs, the report and its plots).

Each figure is the median over ``--repeat`` runs of the command, each into a fresh output; the
load average is printed before and after (timings on a shared machine vary; the instruction
counts of scripts/cost-gate do not). docs/performance.md holds the figures and their history.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MASTER = REPO / "target" / "release" / "webtension"
COSIM = REPO / ".venv" / "bin" / "webtension-cosim"
STUDY_108 = [
    "--case",
    "Case4",
    "--set",
    "controller.C_hat=0.8x,0.9x,1.0x,1.1x,1.2x,1.3x",
    "--set",
    "controller.b_hat=0.5x,0.75x,1.0x,1.25x,1.5x,2.0x",
    "--set",
    "controller.tension_ref=0.3 kgf,0.5 kgf,0.8 kgf",
]
STUDY_1 = ["--case", "Case4", "--set", "controller.C_hat=1.0x"]


def loadavg() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def wall(cmd, env=None) -> float:
    t = time.perf_counter()
    r = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed (exit {r.returncode}):\n{r.stderr}")
    return dt


def median_of(repeat, make_cmd, env=None):
    with tempfile.TemporaryDirectory() as tmp:
        return statistics.median(wall(make_cmd(Path(tmp) / f"out{i}.parquet"), env) for i in range(repeat))


def bench_run(repeat):
    ssp = REPO / "dist" / "WebTensionSystem.ssp"
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "WEBTENSION_CACHE_DIR": cache}
        with tempfile.TemporaryDirectory() as tmp:
            cold = wall([MASTER, "run", ssp, "--out", Path(tmp) / "cold.parquet"], env)
        warm = median_of(repeat, lambda out: [MASTER, "run", ssp, "--out", out], env)
    print(f"webtension run, 10 s Case 4: {1e3 * cold:.0f} ms with an empty cache, {1e3 * warm:.0f} ms with it filled")


def bench_sweep(repeat):
    per = {}
    for threads in (1, 2):
        t = median_of(repeat, lambda out, n=threads: [MASTER, "sweep", *STUDY_108, "--threads", str(n), "--out", out])
        per[threads] = 108 / t
        print(f"webtension sweep, 108 runs, {threads} thread(s): {t:.2f} s, {per[threads]:.0f} runs/s")
    print(f"  speedup 1 -> 2 threads: {per[2] / per[1]:.2f}x")


def bench_cosim(repeat):
    quiet = ["--quiet"]
    t1 = median_of(repeat, lambda out: [COSIM, "sweep", *STUDY_1, "--workers", "2", *quiet, "--out", out])
    print(f"webtension-cosim sweep, 1 run, 2 workers: {t1:.2f} s")
    t = median_of(repeat, lambda out: [COSIM, "sweep", *STUDY_108, "--workers", "2", *quiet, "--out", out])
    print(f"webtension-cosim sweep, 108 runs, 2 workers: {t:.2f} s, {108 / t:.1f} runs/s")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs of each command (default 5; the median is shown)")
    ap.add_argument("--only", default="run,sweep,cosim", help="comma-separated: run, sweep, cosim")
    args = ap.parse_args()
    for p in (MASTER, REPO / "dist" / "WebTensionSystem.ssp"):
        if not p.exists():
            raise SystemExit(f"{p} missing: run ./build-fmu first")
    print(f"load average {loadavg()} (before)")
    benches = {"run": bench_run, "sweep": bench_sweep, "cosim": bench_cosim}
    for name in args.only.split(","):
        benches[name.strip()](args.repeat)
    print(f"load average {loadavg()} (after)")


if __name__ == "__main__":
    main()
