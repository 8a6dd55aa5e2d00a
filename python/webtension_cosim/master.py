"""A small co-simulation master on top of FMPy's FMU2Slave.

It couples any set of FMI 2.0 Co-Simulation FMUs through a connection table
given as data::

    system = System({"plant": "dist/WebPlant.fmu", "controller": "dist/TensionController.fmu"},
                    connections=[("plant.tension", "controller.tension_meas"), ...])
    system.initialize(start_values={"plant": {"tension_0": 5.88}, "controller": {...}})
    result = system.run(10.0, step_size=1e-3, record=["plant.tension", "controller.u_u"])

Variables are named, never numbered: value references are looked up in each
FMU's modelDescription.xml.

Coupling scheme ("gauss-seidel", the default, the order of docs/interface.md): at
every communication point the FMUs are visited in an order derived from the
ModelStructure (an FMU whose outputs do not depend directly on its inputs comes
before the FMUs it feeds).  For each FMU in that order its outputs are read and
written to the inputs they are connected to; then every FMU takes its step.
A loop of connections through FMUs that all have direct feedthrough is an
algebraic loop and is refused.  There is no extra delay: an FMU with direct
feedthrough sees the inputs of the same communication point.

The "jacobi" scheme is what many masters do: all FMUs step, then all outputs
are read and passed on, so every connection carries the value of the previous
communication point (a one-step delay).  It is here to compare third-party
masters with the harness on equal terms.

Results are NumPy structured arrays with a ``time`` column and one column per
recorded variable, named ``"<instance>.<variable>"``.

Aliases (``aliases={"plant": {"tension": ("web_force", 1000.0, 0.0)}}``) give an FMU's
variable another name and a linear conversion: wherever the alias is used (connections,
recorded names, start values, ``get``) its value is ``factor * value + offset`` of the FMU's
variable (FMI 2.0's <BaseUnit> rule, to SI), and a value set through it reaches the FMU as
``(value - offset) / factor``.  A connection from an output to an input thus carries the
source's value through the source's conversion, then the destination's inverse one, each
stage skipped when it is the identity (docs/plant-contract.md, "Conversion").  This is how
a third-party plant with other names and units takes WebPlant's place (contract.py).
``no_feedthrough=("plant",)`` takes an FMU's outputs as depending on none of its inputs,
whatever its ModelStructure says (--assume-no-feedthrough).
"""

from __future__ import annotations

import ctypes
import shutil
import time as _time
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

FMI2_OK, FMI2_WARNING = 0, 1

# fmi2GetReal/fmi2SetReal(c, vr[], nvr, value[]) and fmi2DoStep(c, t, h, noSetPrior) with
# plain addresses, so that the fast loop passes Python ints and no ctypes objects.  PYFUNCTYPE:
# the GIL stays held during these short calls.  CFUNCTYPE would release and retake it around
# each of the 60 000 calls of a 10 s run, and in a Dask worker (an event-loop thread and a
# profiler beside the task's thread) every retake waits for the other threads: runs took
# twice as long there.  The FMU's logger callback still works (it runs on this thread).
_GET_REAL = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p)
_SET_REAL = _GET_REAL
_DO_STEP = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}


class MasterError(RuntimeError):
    """An FMI call failed or the system is ill-formed."""


def _split(name: str) -> tuple[str, str]:
    instance, sep, variable = name.partition(".")
    if not sep or not variable:
        raise ValueError(f"{name!r} is not of the form '<instance>.<variable>'")
    return instance, variable


@dataclass
class Component:
    """One FMU instance and what the master needs to drive it fast."""

    name: str
    filename: str
    model_description: object = None
    slave: FMU2Slave = None
    unzipdir: str = None
    variables: dict = field(default_factory=dict)
    feedthrough: dict = field(default_factory=dict)  # output name -> set of input names
    aliases: dict = field(default_factory=dict)  # alias -> (variable, factor, offset)
    no_feedthrough: bool = False

    def __post_init__(self):
        md = read_model_description(self.filename, validate=False)
        if md.coSimulation is None:
            raise MasterError(f"{self.filename} is not a Co-Simulation FMU")
        if md.fmiVersion != "2.0":
            raise MasterError(f"{self.filename}: FMI {md.fmiVersion}, need 2.0")
        self.model_description = md
        self.variables = {v.name: v for v in md.modelVariables}
        inputs = {v.name for v in md.modelVariables if v.causality == "input"}
        for unknown in md.outputs:
            if unknown.dependencies is None:  # FMI 2.0: no attribute = depends on everything
                deps = set(inputs)
            else:
                deps = {d.name for d in unknown.dependencies if d.name in inputs}
            self.feedthrough[unknown.variable.name] = set() if self.no_feedthrough else deps
        for alias, (var, factor, _) in self.aliases.items():
            self.variable(var)
            if factor == 0.0:
                raise MasterError(f"{self.name}.{alias}: a conversion factor of 0")

    def resolve(self, name: str) -> tuple[str, tuple | None]:
        """The FMU's variable behind ``name`` (an alias or its own name) and the conversion
        (factor, offset) from its value to the alias's, None for none."""
        a = self.aliases.get(name)
        if a is None:
            self.variable(name)
            return name, None
        var, factor, offset = a
        return var, (None if factor == 1.0 and offset == 0.0 else (float(factor), float(offset)))

    def variable(self, name: str):
        try:
            return self.variables[name]
        except KeyError:
            raise MasterError(f"{self.name} ({self.model_description.modelName}) has no variable {name!r}") from None

    def start_value(self, name: str):
        """The start value declared in the model description, typed."""
        v = self.variable(name)
        if v.start is None:
            return None
        if v.type == "Real":
            return float(v.start)
        if v.type in ("Integer", "Enumeration"):
            return int(v.start)
        if v.type == "Boolean":
            return v.start in ("true", "1", True)
        return v.start

    def instantiate(self):
        md = self.model_description
        self.unzipdir = extract(self.filename)
        self.slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        # The FMU's log messages are kept (the last few) and put into the MasterError of a
        # failed call, instead of being printed: a failed run in a study says why it failed.
        self.log = deque(maxlen=16)

        def logger(env, instance, status, category, message):
            self.log.append((status, message.decode("utf-8", "replace") if message else ""))

        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb  # keep the ctypes callbacks alive as long as the instance
        self.slave.instantiate(callbacks=cb)
        self.initialized = False

    def last_message(self) -> str:
        """The FMU's last warning or error message, if any."""
        for status, message in reversed(getattr(self, "log", ())):
            if status >= 1:
                return message
        return ""

    def call(self, what: str, fn, *args):
        """An FMPy call; its failure as a MasterError with the FMU's own message."""
        try:
            return fn(*args)
        except MasterError:
            raise
        except Exception as e:  # noqa: BLE001 - FMPy raises FMICallException, ctypes may raise others
            why = self.last_message()
            raise MasterError(f"{what} of {self.name} failed" + (f": {why}" if why else f" ({e})")) from None

    def set_values(self, values: Mapping):
        """Set start values (parameters, inputs) by name or alias, each with its declared type."""
        for name, value in values.items():
            raw, conv = self.resolve(name)
            v = self.variable(raw)
            vr = [v.valueReference]
            if conv is not None and v.type != "Real":
                raise MasterError(f"{self.name}.{name}: a conversion applies to Real variables only")
            if v.type == "Real":
                x = float(value)
                self.slave.setReal(vr, [x if conv is None else (x - conv[1]) / conv[0]])
            elif v.type in ("Integer", "Enumeration"):
                if isinstance(value, bool):
                    raise TypeError(f"{self.name}.{name} is Integer, got a bool")
                self.slave.setInteger(vr, [int(value)])
            elif v.type == "Boolean":
                if not isinstance(value, (bool, np.bool_)):
                    raise TypeError(f"{self.name}.{name} is Boolean, got {value!r}")
                self.slave.setBoolean(vr, [bool(value)])
            elif v.type == "String":
                self.slave.setString(vr, [str(value)])
            else:
                raise MasterError(f"{self.name}.{name}: unsupported type {v.type}")

    def get_value(self, name: str):
        raw, conv = self.resolve(name)
        v = self.variable(raw)
        vr = [v.valueReference]
        if v.type == "Real":
            x = self.slave.getReal(vr)[0]
            return x if conv is None else x * conv[0] + conv[1]
        if v.type in ("Integer", "Enumeration"):
            return self.slave.getInteger(vr)[0]
        if v.type == "Boolean":
            return bool(self.slave.getBoolean(vr)[0])
        return self.slave.getString(vr)[0]

    def free(self):
        if self.slave is not None:
            if getattr(self, "initialized", False):
                try:
                    self.slave.terminate()
                except Exception:  # noqa: BLE001 - an instance in error may refuse
                    pass
            self.slave.freeInstance()
            self.slave = None
        if self.unzipdir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
            self.unzipdir = None


def _convert(x: float, source, destination) -> float:
    """A value through a connection: to the source's alias (factor * x + offset), then into the
    destination's variable ((x - offset) / factor); None is the identity."""
    if source is not None:
        x = x * source[0] + source[1]
    if destination is not None:
        x = (x - destination[1]) / destination[0]
    return x


class _Plan:
    """Pre-resolved value references and reusable ctypes buffers of one component."""

    def __init__(self, comp: Component, outputs: list[str], inputs: list[str]):
        self.comp = comp
        self.out_names = outputs
        self.in_names = inputs
        f = comp.slave._functions  # the raw ctypes functions, no Python wrapper per call
        self.c = comp.slave.component
        self.get_real = f["fmi2GetReal"]
        self.set_real = f["fmi2SetReal"]
        self.do_step = f["fmi2DoStep"]
        self.n_out = len(outputs)
        self.n_in = len(inputs)
        self.out_vr = (fmi2ValueReference * max(1, self.n_out))(*[comp.variable(n).valueReference for n in outputs])
        self.out_buf = (fmi2Real * max(1, self.n_out))()
        self.out_np = np.frombuffer(self.out_buf, dtype=np.float64, count=max(1, self.n_out))
        self.in_vr = (fmi2ValueReference * max(1, self.n_in))(*[comp.variable(n).valueReference for n in inputs])
        self.in_buf = (fmi2Real * max(1, self.n_in))()
        self.in_np = np.frombuffer(self.in_buf, dtype=np.float64, count=max(1, self.n_in))
        for n in outputs + inputs:
            if comp.variable(n).type != "Real":
                raise MasterError(f"{comp.name}.{n}: only Real variables can be connected or recorded")


class System:
    """FMUs plus a connection table, simulated with a fixed communication step."""

    def __init__(
        self,
        fmus: Mapping[str, str],
        connections: Sequence[tuple[str, str]],
        scheme: str = "gauss-seidel",
        zero_start: bool = False,
        aliases: Mapping[str, Mapping] | None = None,
        no_feedthrough: Sequence[str] = (),
    ):
        """``zero_start`` (Jacobi only): the connections carry 0.0 into the first step instead of
        the initial outputs, as fmpy.ssp.simulate_ssp does.  ``aliases``: {instance: {alias:
        (variable, factor, offset)}}; ``no_feedthrough``: instances whose outputs are taken as
        free of their inputs (see the module's docstring)."""
        if scheme not in ("gauss-seidel", "jacobi"):
            raise ValueError(f"unknown coupling scheme {scheme!r}")
        if zero_start and scheme != "jacobi":
            raise ValueError("zero_start applies to the jacobi scheme only")
        self.scheme = scheme
        self.zero_start = zero_start
        aliases = aliases or {}
        for name in list(aliases) + list(no_feedthrough):
            if name not in fmus:
                raise MasterError(f"aliases or no_feedthrough for unknown FMU instance {name!r}")
        self.components = {
            name: Component(name, str(path), aliases=dict(aliases.get(name, {})), no_feedthrough=name in no_feedthrough)
            for name, path in fmus.items()
        }
        self.connections = []  # (source instance, its variable, destination instance, its variable)
        self.conversions = []  # per connection: (source conversion, destination conversion), None = identity
        sinks = set()
        for src, dst in connections:
            si, sv = _split(src)
            di, dv = _split(dst)
            ends = []
            for inst, var, causality in ((si, sv, "output"), (di, dv, "input")):
                if inst not in self.components:
                    raise MasterError(f"connection {src} -> {dst}: no FMU instance {inst!r}")
                raw, conv = self.components[inst].resolve(var)
                v = self.components[inst].variable(raw)
                if v.causality != causality:
                    raise MasterError(f"connection {src} -> {dst}: {inst}.{raw} is {v.causality}, not {causality}")
                if conv is not None and v.type != "Real":
                    raise MasterError(f"connection {src} -> {dst}: a conversion applies to Real variables only")
                ends.append((raw, conv))
            (sv, cs), (dv, cd) = ends
            if (di, dv) in sinks:
                raise MasterError(f"input {dst} is connected twice")
            sinks.add((di, dv))
            self.connections.append((si, sv, di, dv))
            self.conversions.append((cs, cd))
        self._converts = any(cs or cd for cs, cd in self.conversions)
        self.order = self._evaluation_order()
        self.time = None
        self._k = 0
        self._t0 = 0.0
        self._h = None
        self._plans = None
        self._record_key = None
        self.fmu_seconds = 0.0  # time spent inside FMI calls, when profiling

    # ------------------------------------------------------------------ order
    def _evaluation_order(self) -> list[str]:
        """Topological order of the FMUs along connections into feedthrough inputs."""
        edges = {name: set() for name in self.components}
        indeg = {name: 0 for name in self.components}
        for si, sv, di, dv in self.connections:
            dst = self.components[di]
            if any(dv in deps for deps in dst.feedthrough.values()) and di not in edges[si]:
                if si == di:
                    raise MasterError(f"algebraic loop: {si}.{sv} -> {di}.{dv} feeds straight through {di}")
                edges[si].add(di)
                indeg[di] += 1
        order, ready = [], [n for n in self.components if indeg[n] == 0]
        while ready:
            n = ready.pop(0)
            order.append(n)
            for m in sorted(edges[n]):
                indeg[m] -= 1
                if indeg[m] == 0:
                    ready.append(m)
        if len(order) != len(self.components):
            loop = sorted(n for n in self.components if n not in order)
            raise MasterError(f"algebraic loop through FMUs with direct feedthrough: {', '.join(loop)}")
        return order

    # ------------------------------------------------------------------ set up
    def initialize(self, start_values: Mapping[str, Mapping] | None = None, start_time: float = 0.0):
        """Instantiate every FMU, apply start values, and initialise the coupled system.

        Inside initialization mode the connected values are propagated in the
        evaluation order, so an FMU that computes its initial state from its
        inputs (the controller's bumpless start) sees its neighbours' initial outputs.
        """
        self._check_start_values(start_values)
        for name in self.order:
            self.components[name].instantiate()
        self._initialize(start_values or {}, start_time)

    def reset(self, start_values: Mapping[str, Mapping] | None = None, start_time: float = 0.0):
        """Run again from the start with new start values, reusing the instances (fmi2Reset).

        The FMUs stay loaded and extracted; each returns to its instantiated state with
        every variable at its declared start value, then gets ``start_values`` and is
        initialised exactly as by initialize(), so the run that follows is the run a fresh
        System would give (tests/test_sweep.py checks that bit for bit).
        """
        self._check_start_values(start_values)
        for name in self.order:
            comp = self.components[name]
            if comp.slave is None:
                comp.instantiate()
            else:
                comp.log.clear()
                comp.initialized = False
                comp.call("fmi2Reset", comp.slave.reset)
        self._initialize(start_values or {}, start_time)

    def _check_start_values(self, start_values):
        for name in start_values or {}:
            if name not in self.components:
                raise MasterError(f"start values for unknown FMU instance {name!r}")

    def _initialize(self, start_values, start_time):
        for name in self.order:
            comp = self.components[name]
            comp.call("fmi2SetupExperiment", comp.slave.setupExperiment, None, start_time)
            comp.call("setting the start values", comp.set_values, start_values.get(name, {}))
        for name in self.order:
            comp = self.components[name]
            comp.call("fmi2EnterInitializationMode", comp.slave.enterInitializationMode)
        self._plans = None
        self._build_plans([])
        self._exchange_all()
        for name in self.order:
            comp = self.components[name]
            comp.call("fmi2ExitInitializationMode", comp.slave.exitInitializationMode)
            comp.initialized = True
        self._t0 = start_time
        self._k = 0
        self._h = None
        self.time = start_time
        if self.scheme == "jacobi":
            # Connection values are those of the initial point; the first step uses them.
            self._exchange_all()

    def _build_plans(self, record: Sequence[str]):
        outs = {n: [] for n in self.components}
        ins = {n: [] for n in self.components}
        for si, sv, di, dv in self.connections:
            if sv not in outs[si]:
                outs[si].append(sv)
            ins[di].append(dv)
        recs = []
        for r in record:
            inst, var = _split(r)
            if inst not in self.components:
                raise MasterError(f"cannot record {r}: no FMU instance {inst!r}")
            raw, conv = self.components[inst].resolve(var)
            if raw not in outs[inst]:
                outs[inst].append(raw)
            recs.append((inst, raw, conv))
        plans = {n: _Plan(self.components[n], outs[n], ins[n]) for n in self.components}
        # routes: for each source FMU, the triples (dst plan, src index, dst index); those of
        # connections with a conversion separately, with (source conversion, destination conversion)
        self._routes = {n: [] for n in self.components}
        self._conv_routes = {n: [] for n in self.components}
        for (si, sv, di, dv), (cs, cd) in zip(self.connections, self.conversions):
            route = (plans[di], plans[si].out_names.index(sv), ins[di].index(dv))
            if cs is None and cd is None:
                self._routes[si].append(route)
            else:
                self._conv_routes[si].append((*route, cs, cd))
        self._record_cols = [(plans[inst], plans[inst].out_names.index(raw)) for inst, raw, _ in recs]
        self._record_convs = [conv for _, _, conv in recs]
        self._plans = plans
        self._record_key = tuple(record)

    @staticmethod
    def _check(status: int, what: str, comp: Component, t: float):
        if status > FMI2_WARNING:
            why = comp.last_message()
            raise MasterError(
                f"{what} of {comp.name} returned fmi2{_STATUS.get(status, status)} at t = {t:.6f} s"
                + (f": {why}" if why else "")
            )

    def _exchange_all(self, t: float = 0.0):
        """Read outputs and set connected inputs, FMU by FMU in evaluation order."""
        for name in self.order:
            p = self._plans[name]
            if p.n_out:
                self._check(p.get_real(p.c, p.out_vr, p.n_out, p.out_buf), "fmi2GetReal", p.comp, t)
            for dst, i, j in self._routes[name]:
                dst.in_buf[j] = p.out_buf[i]
            for dst, i, j, cs, cd in self._conv_routes[name]:
                dst.in_buf[j] = _convert(p.out_buf[i], cs, cd)
            for dst in self._targets(name):
                self._check(dst.set_real(dst.c, dst.in_vr, dst.n_in, dst.in_buf), "fmi2SetReal", dst.comp, t)

    def _targets(self, name: str) -> list:
        """The plans whose inputs the outputs of ``name`` set, each once."""
        routes = self._routes[name] + self._conv_routes[name]
        return list({id(r[0]): r[0] for r in routes}.values())

    # ------------------------------------------------------------------ run
    def run(self, stop_time: float, step_size: float, record: Sequence[str] = (), profile: bool = False) -> np.ndarray:
        """Simulate from the current time to ``stop_time`` with communication step ``step_size``.

        Returns a structured array with one row per communication point from
        the current time to ``stop_time`` (both included).  Each row holds the
        values at that point after the exchange (plant outputs and the
        controller outputs computed from them).  When ``stop_time`` is not a whole
        number of steps away, the last step is shorter and ends exactly at ``stop_time``.
        """
        if self.time is None:
            raise MasterError("initialize() first")
        if not step_size > 0:
            raise ValueError(f"step_size must be positive, got {step_size}")
        n_float = (stop_time - self.time) / step_size
        n = int(round(n_float))
        if n_float < -1e-6:
            raise ValueError(f"stop time {stop_time} s is before the current time {self.time} s")
        if abs(n - n_float) > 1e-6:
            # whole steps, then one shorter step to stop_time
            n = int(np.floor(n_float))
            if self._h != step_size:
                self._t0, self._k, self._h = self.time, 0, step_size
            grid = self._t0 + (self._k + np.arange(n + 1)) * step_size
            times = np.append(grid, stop_time)
            steps = [step_size] * n + [stop_time - grid[-1]]
            out = self._run_points(times, steps, list(record), profile)
            self._t0, self._k, self._h = stop_time, 0, None
            return out
        # Communication points are start_time + k * step_size with k counted from the
        # start, so that a run split in pieces (or replayed from a saved state) meets
        # exactly the same floating-point times as an uninterrupted one.
        if self._h != step_size:
            self._t0, self._k, self._h = self.time, 0, step_size
        record = list(record)
        if self.scheme == "gauss-seidel" and not profile and not self._converts_any(record):
            return self._run_direct(n, step_size, record)
        if self._record_key != tuple(record):
            self._build_plans(record)
        self._loop_times = None
        return self._loop(n, record, profile, step_size)

    def _converts_any(self, record) -> bool:
        """Whether a connection or a recorded name carries a conversion (then the generic loop runs)."""
        return self._converts or any(self.components[_split(r)[0]].resolve(_split(r)[1])[1] for r in record)

    def _loop(self, n: int, record: list, profile: bool, step_size: float | None = None) -> np.ndarray:
        """The generic loop over n steps: on the grid ``t0 + k step_size`` or, when
        ``_loop_times`` is set, over those points with the steps ``_loop_steps``."""
        times, steps = getattr(self, "_loop_times", None), getattr(self, "_loop_steps", None)
        order = [self._plans[name] for name in self.order]
        routes = [self._routes[name] for name in self.order]
        conv_routes = [self._conv_routes[name] for name in self.order]
        set_targets = [self._targets(name) for name in self.order]
        cols = self._record_cols
        data = np.empty((n + 1, 1 + len(cols)))
        check = self._check
        t0, k0 = self._t0, self._k
        jacobi = self.scheme == "jacobi"
        clock = _time.perf_counter
        fmu_time = 0.0

        for k in range(n + 1):
            if times is None:
                t, h = t0 + (k0 + k) * step_size, step_size
            else:
                t, h = float(times[k]), (steps[k] if k < n else 0.0)
            if jacobi:
                # outputs were read after the previous step; connections carry them now
                if k == 0:
                    for p in order:
                        if p.n_out:
                            check(p.get_real(p.c, p.out_vr, p.n_out, p.out_buf), "fmi2GetReal", p.comp, t)
                for p, r, cr in zip(order, routes, conv_routes):
                    zero = self.zero_start and k0 + k == 0
                    for dst, i, j in r:
                        dst.in_buf[j] = 0.0 if zero else p.out_buf[i]
                    for dst, i, j, cs, cd in cr:
                        dst.in_buf[j] = 0.0 if zero else _convert(p.out_buf[i], cs, cd)
            else:
                for p, r, cr, targets in zip(order, routes, conv_routes, set_targets):
                    if p.n_out:
                        if profile:
                            c0 = clock()
                            st = p.get_real(p.c, p.out_vr, p.n_out, p.out_buf)
                            fmu_time += clock() - c0
                        else:
                            st = p.get_real(p.c, p.out_vr, p.n_out, p.out_buf)
                        if st > 1:
                            check(st, "fmi2GetReal", p.comp, t)
                    for dst, i, j in r:
                        dst.in_buf[j] = p.out_buf[i]
                    for dst, i, j, cs, cd in cr:
                        dst.in_buf[j] = _convert(p.out_buf[i], cs, cd)
                    for dst in targets:
                        if profile:
                            c0 = clock()
                            st = dst.set_real(dst.c, dst.in_vr, dst.n_in, dst.in_buf)
                            fmu_time += clock() - c0
                        else:
                            st = dst.set_real(dst.c, dst.in_vr, dst.n_in, dst.in_buf)
                        if st > 1:
                            check(st, "fmi2SetReal", dst.comp, t)
            row = data[k]
            row[0] = t
            for c, (p, i) in enumerate(cols, start=1):
                row[c] = p.out_buf[i]
            if k == n:
                break
            if jacobi:
                for p in order:
                    if p.n_in:
                        check(p.set_real(p.c, p.in_vr, p.n_in, p.in_buf), "fmi2SetReal", p.comp, t)
            for p in order:
                if profile:
                    c0 = clock()
                    st = p.do_step(p.c, t, h, 0)
                    fmu_time += clock() - c0
                else:
                    st = p.do_step(p.c, t, h, 0)
                if st > 1:
                    check(st, "fmi2DoStep", p.comp, t)
            if jacobi:
                for p in order:
                    if p.n_out:
                        check(p.get_real(p.c, p.out_vr, p.n_out, p.out_buf), "fmi2GetReal", p.comp, t + h)
        if times is None:
            self._k = k0 + n
            self.time = t0 + self._k * step_size
        else:
            self.time = float(times[-1])
        self.fmu_seconds += fmu_time
        for c, conv in enumerate(self._record_convs, start=1):
            if conv is not None:
                data[:, c] = data[:, c] * conv[0] + conv[1]
        dtype = [("time", np.float64)] + [(name, np.float64) for name in record]
        out = np.empty(n + 1, dtype=dtype)
        for c, (name, _) in enumerate(dtype):
            out[name] = data[:, c]
        return out

    def run_points(self, times: Sequence[float], record: Sequence[str] = (), profile: bool = False) -> np.ndarray:
        """Simulate along the communication points ``times`` (the first is the current time;
        increasing): a variable-step master. Each step is ``times[k+1] - times[k]``."""
        if self.time is None:
            raise MasterError("initialize() first")
        times = np.asarray(times, dtype=np.float64)
        if len(times) < 1 or abs(times[0] - self.time) > 1e-9 * max(1.0, abs(self.time)):
            raise ValueError(f"the first communication point must be the current time {self.time} s")
        steps = np.diff(times)
        if np.any(~(steps > 0)):
            raise ValueError("communication points must increase")
        out = self._run_points(times, [float(h) for h in steps], list(record), profile)
        self._t0, self._k, self._h = float(times[-1]), 0, None
        return out

    def _run_points(self, times, steps, record: list, profile: bool) -> np.ndarray:
        """The generic loop (Gauss-Seidel or Jacobi) over given points and steps."""
        if self._record_key != tuple(record):
            self._build_plans(record)
        self._loop_times, self._loop_steps = times, steps
        try:
            return self._loop(len(steps), record, profile)
        finally:
            self._loop_times = self._loop_steps = None

    # ------------------------------------------------------------------ fast path
    def _direct_plan(self, record: Sequence[str]):
        """Raw C entry points and the layout of each FMU's output row (see _run_direct)."""
        key = tuple(record)
        if getattr(self, "_direct_key", None) == key:
            return self._direct
        plan = {}
        for name in self.order:
            comp = self.components[name]
            plan[name] = {"comp": comp, "outs": [], "edges": []}
        # one edge per (source, destination) pair: the source's outputs in the order of the
        # destination's inputs, a contiguous slice of the source's output row
        edges = {}
        for si, sv, di, dv in self.connections:
            edges.setdefault((si, di), []).append((sv, dv))
        for (si, di), pairs in edges.items():
            offset = len(plan[si]["outs"])
            plan[si]["outs"].extend(sv for sv, _ in pairs)
            plan[si]["edges"].append((di, [dv for _, dv in pairs], offset))
        cols = []
        for r in record:
            inst, var = _split(r)
            if inst not in self.components:
                raise MasterError(f"cannot record {r}: no FMU instance {inst!r}")
            var = self.components[inst].resolve(var)[0]  # (no conversion: see run())
            outs = plan[inst]["outs"]
            if var not in outs:
                outs.append(var)
            cols.append((inst, outs.index(var)))
        for p in plan.values():
            comp = p["comp"]
            for n in p["outs"]:
                if comp.variable(n).type != "Real":
                    raise MasterError(f"{comp.name}.{n}: only Real variables can be connected or recorded")
            dll = comp.slave.dll
            p["get"] = _GET_REAL(ctypes.cast(dll.fmi2GetReal, ctypes.c_void_p).value)
            p["set"] = _SET_REAL(ctypes.cast(dll.fmi2SetReal, ctypes.c_void_p).value)
            p["step"] = _DO_STEP(ctypes.cast(dll.fmi2DoStep, ctypes.c_void_p).value)
            p["c"] = comp.slave.component.value if hasattr(comp.slave.component, "value") else comp.slave.component
            vr = (fmi2ValueReference * max(1, len(p["outs"])))(*[comp.variable(n).valueReference for n in p["outs"]])
            p["out_vr"] = vr
        for p in plan.values():
            resolved = []
            for di, dvs, offset in p["edges"]:
                dst = plan[di]
                for dv in dvs:
                    if dst["comp"].variable(dv).type != "Real":
                        raise MasterError(f"{di}.{dv}: only Real variables can be connected")
                vr = (fmi2ValueReference * len(dvs))(*[dst["comp"].variable(dv).valueReference for dv in dvs])
                resolved.append((dst, vr, len(dvs), offset * 8))
            p["edges_resolved"] = resolved
        self._direct = (plan, cols)
        self._direct_key = key
        return self._direct

    def _run_direct(self, n: int, step_size: float, record: list) -> np.ndarray:
        """The Gauss-Seidel loop with every FMI call made straight into the result arrays.

        Each FMU's outputs are read (fmi2GetReal) into row k of that FMU's own output
        array, and each connected FMU's inputs are set (fmi2SetReal) from a slice of that
        same row: no copies and no Python work per value, only the six C calls of a
        communication point.  The sequence of FMI calls and their values are exactly those
        of the generic loop below (tests/test_master.py compares them bit for bit).
        """
        plan, cols = self._direct_plan(record)
        arrays = {}
        steps = []
        loop = []
        for name in self.order:
            p = plan[name]
            width = max(1, len(p["outs"]))
            a = np.zeros((n + 1, width))
            arrays[name] = a
            base = a.ctypes.data
            vr_addr = ctypes.addressof(p["out_vr"])
            edges = [
                (dst["set"], dst["c"], ctypes.addressof(vr), m, off, dst["comp"])
                for dst, vr, m, off in p["edges_resolved"]
            ]
            loop.append((p["get"], p["c"], vr_addr, len(p["outs"]), base, width * 8, edges, p["comp"]))
            steps.append((p["step"], p["c"], p["comp"]))
        t0, k0 = self._t0, self._k
        check = self._check
        for k in range(n + 1):
            t = t0 + (k0 + k) * step_size
            for get, c, vr, nout, base, stride, edges, comp in loop:
                row = base + k * stride
                if nout:
                    st = get(c, vr, nout, row)
                    if st > 1:
                        check(st, "fmi2GetReal", comp, t)
                for set_, dc, dvr, m, off, dcomp in edges:
                    st = set_(dc, dvr, m, row + off)
                    if st > 1:
                        check(st, "fmi2SetReal", dcomp, t)
            if k == n:
                break
            for do_step, c, comp in steps:
                st = do_step(c, t, step_size, 0)
                if st > 1:
                    check(st, "fmi2DoStep", comp, t)
        self._k = k0 + n
        self.time = t0 + self._k * step_size
        dtype = [("time", np.float64)] + [(name, np.float64) for name in record]
        out = np.empty(n + 1, dtype=dtype)
        out["time"] = t0 + (k0 + np.arange(n + 1)) * step_size
        for name, (inst, i) in zip(record, cols):
            out[name] = arrays[inst][:, i]
        return out

    # ------------------------------------------------------------------ state
    def get_state(self):
        """Save the state of every FMU (fmi2GetFMUstate) and the master's time."""
        states = {}
        for name, comp in self.components.items():
            if not comp.model_description.coSimulation.canGetAndSetFMUstate:
                raise MasterError(f"{name} cannot get and set its FMU state")
            states[name] = comp.slave.getFMUstate()
        return {"time": self.time, "clock": (self._t0, self._k, self._h), "fmu": states}

    def set_state(self, state):
        for name, s in state["fmu"].items():
            self.components[name].slave.setFMUstate(s)
        self.time = state["time"]
        self._t0, self._k, self._h = state["clock"]
        if self.scheme == "jacobi":
            self._exchange_outputs_only()

    def _exchange_outputs_only(self):
        for p in self._plans.values():
            if p.n_out:
                self._check(p.get_real(p.c, p.out_vr, p.n_out, p.out_buf), "fmi2GetReal", p.comp, self.time)

    def free_state(self, state):
        for name, s in state["fmu"].items():
            self.components[name].slave.freeFMUstate(s)

    # ------------------------------------------------------------------ misc
    def get(self, name: str):
        inst, var = _split(name)
        if inst not in self.components:
            raise MasterError(f"no FMU instance {inst!r}")
        return self.components[inst].get_value(var)

    def terminate(self):
        for name in reversed(self.order):
            self.components[name].free()
        self.time = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.terminate()
