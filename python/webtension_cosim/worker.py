"""What runs a study's runs: in the client or on a Dask worker, on FMU instances kept and reused.

A worker gets each FMU's bytes once (scattered by the client; workers on other machines have
no copy of the files), writes them to a folder of its own, plans the study again from the
plan's arguments (the core reads the FMUs from its extraction cache: no unzip per run), and
keeps one engine per (plan, thread). Every run after the first resets it (fmi2Reset, the run's
start values, the same initialisation), so a run costs its simulation, not its setup. A run
that fails is a row with its error (the FMU's own message), and the next run starts on fresh
instances. The row itself, metrics and all, is the core's (``Plan.outcome``), whichever engine ran.
"""

from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import tempfile
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from . import _core
from .errors import MasterError
from .master import System

ENGINES = ("fmpy", "native")


@dataclass(frozen=True)
class FMURef:
    """An FMU as the client sends it: its bytes and their SHA-256 (the worker's cache key)."""

    name: str
    sha256: str
    data: bytes = field(repr=False)

    @classmethod
    def from_path(cls, path) -> FMURef:
        with open(path, "rb") as f:
            data = f.read()
        return cls(os.path.basename(str(path)), hashlib.sha256(data).hexdigest(), data)


class _Files:
    """The FMUs this process was sent, written once each (to a folder removed at exit)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.folder: str | None = None
        self.paths: dict[str, str] = {}

    def path(self, ref) -> str:
        if isinstance(ref, str | os.PathLike):
            return os.fspath(ref)
        with self.lock:
            path = self.paths.get(ref.sha256)
            if path is None:
                if self.folder is None:
                    self.folder = tempfile.mkdtemp(prefix="webtension-worker-")
                    atexit.register(shutil.rmtree, self.folder, True)
                os.makedirs(os.path.join(self.folder, ref.sha256[:16]), exist_ok=True)
                path = os.path.join(self.folder, ref.sha256[:16], ref.name)
                with open(path + ".tmp", "wb") as f:
                    f.write(ref.data)
                os.replace(path + ".tmp", path)
                self.paths[ref.sha256] = path
            return path


_FILES = _Files()
_LOCAL = threading.local()


def _as_bytes(result: np.ndarray) -> tuple[list[str], bytes]:
    names = list(result.dtype.names or ())
    return names, np.column_stack([result[n] for n in names]).astype("<f8").tobytes()


class Runner:
    """Runs the runs of one plan with one engine, reusing its instances."""

    def __init__(self, plan, engine: str = "fmpy", reuse: bool = True):
        if engine not in ENGINES:
            raise ValueError(f"engine {engine!r}: one of {', '.join(ENGINES)}")
        self.plan, self.engine, self.reuse = plan, engine, reuse
        self.worker = f"{os.uname().nodename}:{os.getpid()}:{threading.get_ident() % 10000}"
        self.native = plan.runner(self.worker) if engine == "native" else None
        self.system: System | None = None

    def run(self, run: dict) -> tuple[dict, tuple | None]:
        """One run -> (result-table row, trajectory of the study's record as (names, bytes) or None)."""
        if self.native is not None:
            return self.native.run(run)
        t0 = time.perf_counter()
        try:
            spec = self.plan.spec(run)
            if self.system is None or not self.reuse:
                self.close()
                self.system = System(spec)
                self.system.initialize()
            else:
                self.system.reset(spec.starts)
            t1 = time.perf_counter()
            _, stop, step = spec.times
            result = self.system.run(stop, step, record=[name for name, *_ in spec.record])
            trajectory, error = _as_bytes(result), None
        except Exception as e:  # noqa: BLE001 - a failed run is a row, never a crashed study
            self.close()
            t1, trajectory = t0, None
            error = str(e) if isinstance(e, MasterError) else f"{type(e).__name__}: {e}"
            error = f"MasterError: {error}" if isinstance(e, MasterError) else error
        return self.plan.outcome(run, trajectory, t1 - t0, time.perf_counter() - t0, self.worker, error)

    def close(self):
        if self.system is not None:
            try:
                self.system.terminate()
            except Exception:  # noqa: BLE001 - an instance in error may refuse to terminate
                pass
            self.system = None


def runner_for(plan_args: tuple, plant_ref, controller_ref, engine: str, reuse: bool = True) -> Runner:
    """This thread's Runner for a plan (planned again here from its arguments, the FMUs from
    what the client sent), made on first use, then kept."""
    cache = getattr(_LOCAL, "runners", None)
    if cache is None:
        cache = _LOCAL.runners = {}
    key = (repr(plan_args[0]), _key(plant_ref), _key(controller_ref), plan_args[3:], engine, reuse)
    r = cache.get(key)
    if r is None:
        study, _, _, plant_map, assume = plan_args
        plan = _core.Plan(study, _FILES.path(plant_ref), _FILES.path(controller_ref), plant_map, assume)
        r = cache[key] = Runner(plan, engine, reuse)
    return r


def _key(ref) -> str:
    return ref.sha256 if isinstance(ref, FMURef) else os.fspath(ref)


def run_batch(runs: list, plan_args: tuple, plant_ref, controller_ref, engine: str = "fmpy", reuse: bool = True):
    """The Dask task: a few runs of a study, in order, on this worker's reused instances."""
    runner = runner_for(plan_args, plant_ref, controller_ref, engine, reuse)
    return [runner.run(run) for run in runs]


__all__ = ["ENGINES", "FMURef", "Runner", "run_batch", "runner_for"]
