"""What runs on a Dask worker: the runs of a study, on FMU instances that are kept and reused.

A worker process receives each FMU's bytes once (scattered by the client), writes them to
a folder of its own, and keeps one coupled System per (plant, controller, thread).  Every
run after the first resets that System (fmi2Reset, then the run's start values and the same
initialisation as a fresh one), so a run costs its simulation, not its setup: no unzip, no
dlopen, no fmi2Instantiate.  A run that fails (an FMU error, a diverging run) becomes a row
with its error, and the System is discarded, so the next run starts on fresh instances.
"""

from __future__ import annotations

import atexit
import hashlib
import math
import os
import shutil
import tempfile
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from .contract import plant_view
from .fmuinfo import read_model_info
from .master import System
from .metrics import COLUMNS as METRIC_COLUMNS
from .metrics import NEEDS, metrics
from .scenarios import PLANT_CONTROLLER, Scenario
from .simulation import scenario_start_values
from .units import from_declared


@dataclass(frozen=True)
class FMURef:
    """An FMU as the client sends it: its bytes and their SHA-256 (the worker's cache key)."""

    name: str
    sha256: str
    data: bytes = field(repr=False)

    @classmethod
    def from_path(cls, path) -> FMURef:
        data = open(path, "rb").read()
        return cls(os.path.basename(str(path)), hashlib.sha256(data).hexdigest(), data)


_DIR = None
_FILES: dict[str, str] = {}
_LOCK = threading.Lock()
_LOCAL = threading.local()


def _cleanup():
    if _DIR:
        shutil.rmtree(_DIR, ignore_errors=True)


def fmu_file(ref) -> str:
    """The path of ``ref``'s FMU on this worker: written once per process."""
    global _DIR
    if isinstance(ref, str | os.PathLike):
        return os.fspath(ref)
    with _LOCK:
        path = _FILES.get(ref.sha256)
        if path is None:
            if _DIR is None:
                _DIR = tempfile.mkdtemp(prefix="webtension-worker-")
                atexit.register(_cleanup)
            folder = os.path.join(_DIR, ref.sha256[:16])
            os.makedirs(folder, exist_ok=True)
            path = os.path.join(folder, ref.name)
            with open(path + ".tmp", "wb") as f:
                f.write(ref.data)
            os.replace(path + ".tmp", path)
            _FILES[ref.sha256] = path
        return path


class Runner:
    """Runs the runs of studies on one pair of FMUs, reusing the instances (one per thread).

    ``coupling`` (contract.Coupling, checked by the client) couples a third-party plant: its
    names and units as the contract's; None couples the plant as it is.
    """

    def __init__(self, plant: str, controller: str, reuse: bool = True, coupling=None):
        self.plant, self.controller = str(plant), str(controller)
        self.reuse = reuse
        self.coupling = coupling
        self.system = None
        self.plant_info = plant_view(self.plant, coupling)
        self.controller_info = read_model_info(self.controller)
        self.runs = 0

    def scenario(self, values: dict, settings: dict) -> Scenario:
        ctrl = self.controller_info
        t_ref = values.get("controller.tension_ref")
        if t_ref is None:
            t_ref = from_declared(ctrl.start("tension_ref"), ctrl.declared_unit("tension_ref"))
        plant = tuple((k.split(".", 1)[1], v) for k, v in values.items() if k.startswith("plant."))
        controller = tuple(
            (k.split(".", 1)[1], v)
            for k, v in values.items()
            if k.startswith("controller.") and k != "controller.tension_ref"
        )
        return Scenario(
            case=settings["case"],
            t_ref=t_ref,
            step_size=settings["step_size"],
            stop_time=settings["stop_time"],
            plant=plant,
            controller=controller,
        )

    def effective(self, name: str, starts: dict):
        """The value the run gives the controller's ``name``: its start value or the FMU's default."""
        if name in starts["controller"]:
            return starts["controller"][name]
        return self.controller_info.start(name)

    def simulate(self, values: dict, settings: dict, record=()):
        """(result, starts, setup seconds, simulation seconds) of one run."""
        t0 = time.perf_counter()
        sc = self.scenario(values, settings)
        starts = scenario_start_values(sc, self.plant, self.controller, self.coupling)
        if self.system is None or not self.reuse:
            self.close()
            options = self.coupling.system_options() if self.coupling is not None else {}
            self.system = System({"plant": self.plant, "controller": self.controller}, PLANT_CONTROLLER, **options)
            self.system.initialize(starts)
        else:
            self.system.reset(starts)
        t1 = time.perf_counter()
        names = list(dict.fromkeys([*NEEDS, *record]))
        result = self.system.run(sc.stop_time, sc.step_size, record=names)
        t2 = time.perf_counter()
        self.runs += 1
        return result, starts, sc, t1 - t0, t2 - t1

    def run(self, run: dict, settings: dict) -> tuple[dict, np.ndarray | None]:
        """One run -> (result-table row, trajectory of ``settings['record']`` or None)."""
        t0 = time.perf_counter()
        row = {"run_id": run["run_id"], "run_index": run["index"], **run["axes"]}
        record = tuple(settings.get("record", ()))
        trajectory = None
        try:
            result, starts, sc, setup, sim = self.simulate(run["values"], settings, record)
            tension = result["plant.tension"]
            if not np.all(np.isfinite(tension)):
                bad = int(np.flatnonzero(~np.isfinite(tension))[0])
                raise FloatingPointError(f"the tension diverged (not finite at t = {result['time'][bad]:.6g} s)")
            m = metrics(
                result,
                t_ref=sc.t_ref,
                u_max=self.effective("u_max", starts),
                t_hold=self.effective("t_hold", starts),
                v_final=self.effective("v_final", starts),
                accel=self.effective("accel", starts),
                band=settings["settle_band"],
            )
            row.update(m)
            row.update(status="ok", error=None, setup_s=setup)
            if record:
                trajectory = result[["time", *record]]
        except Exception as e:  # noqa: BLE001 - a failed run is a row, never a crashed study
            self.close()
            row.update({c: math.nan for c in METRIC_COLUMNS})
            row.update(status="failed", error=f"{type(e).__name__}: {e}", setup_s=math.nan)
        row["wall_s"] = time.perf_counter() - t0
        row["worker"] = f"{os.uname().nodename}:{os.getpid()}"
        return row, trajectory

    def close(self):
        if self.system is not None:
            try:
                self.system.terminate()
            except Exception:  # noqa: BLE001 - an instance in error may refuse to terminate
                pass
            self.system = None


def _key(ref) -> str:
    # (not getattr(ref, "sha256", str(ref)): the default would be made every time, and the
    # str() of a megabyte of FMU bytes costs tens of milliseconds)
    return ref.sha256 if isinstance(ref, FMURef) else os.fspath(ref)


def runner_for(plant_ref, controller_ref, reuse=True, coupling=None) -> Runner:
    """This thread's Runner for these FMUs (made on first use, then kept)."""
    cache = getattr(_LOCAL, "runners", None)
    if cache is None:
        cache = _LOCAL.runners = {}
    key = (_key(plant_ref), _key(controller_ref), reuse, None if coupling is None else coupling.key())
    r = cache.get(key)
    if r is None:
        r = cache[key] = Runner(fmu_file(plant_ref), fmu_file(controller_ref), reuse=reuse, coupling=coupling)
    return r


def run_batch(runs: list, settings: dict, plant_ref, controller_ref, reuse: bool = True, coupling=None) -> list:
    """The Dask task: a few runs of a study, in order, on this worker's reused instances."""
    runner = runner_for(plant_ref, controller_ref, reuse, coupling)
    return [runner.run(run, settings) for run in runs]
