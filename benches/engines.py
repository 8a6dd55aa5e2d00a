"""The two engines of the Python package on the same study: time per run and the equality of
their result tables, cell by cell (floats by their bits), excluding the execution columns
(wall_s, setup_s, worker).

    .venv/bin/python benches/engines.py [--runs 12] [--case Case4]

Runs in this process, one after the other on reused instances (no Dask): the figure is the\nengine's own speed.
"""

from __future__ import annotations

import argparse
import os
import struct
import time

from webtension_cosim import Study
from webtension_cosim.spec import plan
from webtension_cosim.worker import Runner

EXECUTION = {"wall_s", "setup_s", "worker"}


def bits(v):
    return struct.pack("<d", v) if isinstance(v, float) else v


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=12, help="runs of the study (C_hat from 0.8x to 1.2x)")
    ap.add_argument("--case", default="Case4")
    args = ap.parse_args()
    factors = [f"{0.8 + 0.4 * i / max(1, args.runs - 1):.4f}x" for i in range(args.runs)]
    p = plan(Study.grid(args.case, {"controller.C_hat": factors}))
    rows = {}
    for engine in ("fmpy", "native"):
        runner = Runner(p, engine)
        t0 = time.perf_counter()
        rows[engine] = [runner.run(r)[0] for r in p.runs()]
        seconds = time.perf_counter() - t0
        runner.close()
        per_run = seconds / args.runs * 1e3
        print(f"{engine:7} {args.runs} runs of {args.case} in {seconds:.2f} s: {per_run:.1f} ms per run")
    cells = differ = 0
    for a, b in zip(rows["fmpy"], rows["native"]):
        assert a.keys() == b.keys()
        for k in a:
            if k not in EXECUTION:
                cells += 1
                differ += bits(a[k]) != bits(b[k])
    n = len(rows["fmpy"])
    print(f"rows: {n}, {cells} cells compared, {differ} differ (load average {os.getloadavg()[0]:.2f})")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
