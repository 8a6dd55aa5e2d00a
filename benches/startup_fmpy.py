#!/usr/bin/env python3
"""Benchmark (not a test): the full 10 s start-up, both FMUs, 1 ms step, under the FMPy harness.

    .venv/bin/python benches/startup_fmpy.py [--repeat 5] [--case Case4]

Reports the wall time of a run (best and median of --repeat) and the share
spent inside the FMUs (time in fmi2GetReal/SetReal/DoStep, measured in a
separate instrumented run, since timing each call costs a little itself).
"""

import argparse
import statistics
import time

from webtension_cosim.scenarios import RECORD, Scenario
from webtension_cosim.simulation import make_system
from webtension_cosim.study import ensure_fmus


def one_run(fmus, sc, profile):
    system = make_system(sc, *fmus)
    try:
        t0 = time.perf_counter()
        system.run(sc.stop_time, sc.step_size, record=RECORD, profile=profile)
        wall = time.perf_counter() - t0
        return wall, system.fmu_seconds
    finally:
        system.terminate()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--case", default="Case4")
    ap.add_argument("--step", type=float, default=1e-3)
    args = ap.parse_args()
    fmus = [str(p) for p in ensure_fmus()]
    sc = Scenario(case=args.case, step_size=args.step)
    n_steps = int(round(sc.stop_time / sc.step_size))
    one_run(fmus, sc, False)  # warm-up (loading, page cache)
    walls = [one_run(fmus, sc, False)[0] for _ in range(args.repeat)]
    prof = [one_run(fmus, sc, True) for _ in range(args.repeat)]
    share = statistics.median(f / w for w, f in prof)
    best, med = min(walls), statistics.median(walls)
    print(f"start-up {sc.label()}, {sc.stop_time:g} s simulated, {n_steps} communication steps, 2 FMUs")
    print(
        f"wall time: best {best * 1e3:.0f} ms, median {med * 1e3:.0f} ms over {args.repeat} runs "
        f"({med / n_steps * 1e6:.1f} us per communication step, real-time factor {sc.stop_time / med:.0f}x)"
    )
    print(
        f"inside the FMUs: {share * 100:.0f} % of the wall time "
        f"(instrumented runs: median {statistics.median(w for w, _ in prof) * 1e3:.0f} ms); "
        f"the rest is the Python master loop"
    )


if __name__ == "__main__":
    main()
