#!/usr/bin/env python3
"""The Case 4 start-up's tension at 9.9 s per master and communication step (README "The FMUs in
any master"): the project's FMPy master at steps on and off the controller's 1 ms grid, a random
step sequence, a run that ends on a floating-point sliver as OMSimulator's does, and the Jacobi
masters libcosim, ecos and fmpy.ssp. Run it with the venv's Python after ./build-fmu:

    .venv/bin/python scripts/masters-table.py [--dist dist]
"""

import argparse
import contextlib
import os
import sys
from pathlib import Path

import numpy as np

from webtension_cosim import Scenario, simulate
from webtension_cosim.others import run_ecospy, run_fmpy_ssp, run_libcosim
from webtension_cosim.scenarios import to_kgf
from webtension_cosim.simulation import make_system


def _at(result, t=9.9):
    i = int(np.argmin(np.abs(result["time"] - t)))
    return result["time"][i], to_kgf(result["plant.tension"][i]), result["time"][-1]


def _points(plant, controller, times):
    system = make_system(Scenario(case="Case4"), plant, controller)
    try:
        return system.run_points(times, record=["plant.tension"])
    finally:
        system.terminate()


@contextlib.contextmanager
def _quiet():
    """libcosim and ecos log every FMI call to the process's stdout and stderr: silence both."""
    sys.stdout.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        os.dup2(null.fileno(), 2)
        try:
            yield
        finally:
            for fd, copy in zip((1, 2), saved):
                os.dup2(copy, fd)
                os.close(copy)


def rows(dist: Path):
    plant, controller, ssp = dist / "WebPlant.fmu", dist / "TensionController.fmu", dist / "WebTensionSystem.ssp"
    for h in (1e-3, 2e-3, 0.5e-3, 0.25e-3, 0.3e-3, 1.5e-3):
        yield f"project master, {h * 1e3:g} ms", simulate(Scenario("Case4", step_size=h), plant, controller)
    rng = np.random.default_rng(2026)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1e-3, 3e-3, size=20000))])
    yield "project master, random steps of 0.1-3 ms", _points(plant, controller, np.append(t[t < 10.0], 10.0))
    t = [0.0]
    for _ in range(10000):
        t.append(t[-1] + 1e-3)
    yield (
        f"project master, 1 ms summed to {t[-1]!r} s, then {10.0 - t[-1]:.3g} s",
        _points(plant, controller, [*t, 10.0]),
    )
    with _quiet():
        results = [("libcosim, 1 ms", run_libcosim(ssp)), ("ecos, 1 ms", run_ecospy(plant, controller))]
    yield from results
    yield "fmpy.ssp, 1 ms", run_fmpy_ssp(ssp, stop_time=10 - 0.0005)


def main(argv=None):
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("--dist", type=Path, default=Path("dist"), help="folder of the FMUs and the SSP")
    args = parser.parse_args(argv)
    print(f"{'master and step':66s} {'t [s]':>9s} {'tension [kgf]':>14s} {'run ends [s]':>13s}")
    for label, result in rows(args.dist):
        t, kgf, end = _at(result)
        print(f"{label:66s} {t:9.4f} {kgf:14.5f} {end:13.10g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
