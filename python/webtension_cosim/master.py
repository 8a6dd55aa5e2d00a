"""The FMPy engine: a coupled system of FMI 2.0 Co-Simulation FMUs run with FMPy's FMU2Slave.

The engine executes a system the co-simulation core has worked out (a ``_core.SystemSpec``:
components, connections with their unit conversions, the order of the step loop, start values
in each FMU's own names and units, what to record); it decides nothing about the coupling
itself. The same spec run by the core's own engine (``engine="native"``) makes the same FMI
calls with the same values, so both give the same doubles::

    from webtension_cosim import _core
    system = System(_core.couple([("plant", "dist/WebPlant.fmu"), ...], connections))
    system.initialize({"plant": {"tension_0": 5.88}, "controller": {...}})
    result = system.run(10.0, 1e-3, record=["plant.tension", "controller.u_u"])

Coupling schemes: ``"gauss-seidel"`` (docs/interface.md §4: at every communication point,
FMU by FMU in the spec's order, read the outputs and set the inputs they feed; then every FMU
steps: no delay) and ``"jacobi"`` (every FMU steps, then all outputs are passed on, so each
connection carries the previous point's value: what many masters do, here to compare them on
equal terms; ``zero_start`` feeds 0 into the first step as fmpy.ssp does).

Results are NumPy structured arrays: ``time`` and one column per recorded name.
"""

from __future__ import annotations

import ctypes
import shutil
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypeAlias, TypedDict, TypeVar, cast

import numpy as np
from fmpy import calloc, extract, free, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2ValueReference

from . import _core
from .errors import MasterError

if TYPE_CHECKING:
    from _ctypes import CFuncPtr

    from _typeshed import StrPath
    from numpy.typing import NDArray

    from ._core import Conv, Raw

    #: Start values: {instance: {name or alias: value}}, or a spec's ``starts`` (a list per component).
    StartValues: TypeAlias = Mapping[str, Mapping[str, Raw]] | list[list[tuple[str, Any]]]
    #: Per component in the step loop's order: its outputs read, and (component, their value
    #: references, its edges).
    _Layout: TypeAlias = list[tuple[list[str], tuple["Component", ctypes.Array[Any], list["_Edges"]]]]
    #: Per recorded name: (component position, column, conversion).
    _Cols: TypeAlias = list[tuple[int, int, Conv]]

_T = TypeVar("_T")

# fmi2GetReal/fmi2SetReal(c, vr[], nvr, value[]) and fmi2DoStep(c, t, h, noSetPrior) with plain
# addresses, so that the loop passes Python ints and no ctypes objects. PYFUNCTYPE keeps the GIL
# during these short calls: CFUNCTYPE releases and retakes it around each of the 60 000 calls of
# a 10 s run, and in a Dask worker every retake waits for the worker's other threads.
_GET_REAL = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p)
_SET_REAL = _GET_REAL
_DO_STEP = ctypes.PYFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int)
_STATUS = {0: "OK", 1: "Warning", 2: "Discard", 3: "Error", 4: "Fatal", 5: "Pending"}

__all__ = ["MasterError", "System"]


# Instances that returned fmi2Fatal, with their callbacks: never called again, never freed.
_ABANDONED: list[tuple[FMU2Slave, object]] = []


def _vrs(values: Sequence[int]) -> ctypes.Array[Any]:
    return (fmi2ValueReference * max(1, len(values)))(*values)


def _address(function: CFuncPtr) -> int:
    """The address of a function of a loaded library (for a ctypes prototype of it)."""
    address = ctypes.cast(function, ctypes.c_void_p).value
    if address is None:
        raise MasterError(f"{function}: a null function pointer")
    return address


class SystemState(TypedDict):
    """A saved state of a :class:`System` (:meth:`System.get_state`)."""

    time: float | None
    clock: tuple[float, int, float | None]
    fmu: dict[str, Any]


class Component:
    """One FMU instance: FMPy's slave, its variables by name, the last messages it logged."""

    def __init__(self, name: str, filename: str) -> None:
        self.name, self.filename = name, filename
        md = read_model_description(filename, validate=False)
        self.model_description = md
        self.variables = {v.name: v for v in md.modelVariables}
        self.slave: FMU2Slave | None = None
        self.unzipdir: str | None = None
        self.initialized = False
        self.fatal = False  # a call returned fmi2Fatal: no further call (see free)
        # the FMU's log messages: the last few are kept and put into the error of a failed call
        self.log: deque[tuple[int, str]] = deque(maxlen=16)

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def instantiate(self) -> None:
        from fmpy.fmi2 import (
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        md = self.model_description
        self.unzipdir = extract(self.filename)
        self.slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=self.name,
        )

        def logger(env: object, instance: object, status: int, category: object, message: bytes | None) -> None:
            self.log.append((status, message.decode("utf-8", "replace") if message else ""))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self._callbacks = cb  # the ctypes callbacks live as long as the instance
        # Logging on where the FMU declares the categories of its failures (the core's
        # system.toml), restricted to them: a failing call says why, a run that goes well logs
        # nothing. A pythonfmu model logs its Python exception only unrestricted (and declares
        # nothing else that would log on success): on for every category. Any other FMU runs
        # with logging off (unrestricted, it could log every step).
        pythonfmu, categories = _core.failure_logging(str(self.unzipdir))
        self.slave.instantiate(loggingOn=bool(categories) or pythonfmu, callbacks=cb)
        self.fatal = False
        if categories and not pythonfmu:
            self.slave.setDebugLogging(True, categories)
        self.initialized = False
        dll = self.slave.dll
        self.c = self.slave.component.value if hasattr(self.slave.component, "value") else self.slave.component
        self.get_real = _GET_REAL(_address(dll.fmi2GetReal))
        self.set_real = _SET_REAL(_address(dll.fmi2SetReal))
        self.do_step = _DO_STEP(_address(dll.fmi2DoStep))

    def last_message(self) -> str:
        """The FMU's last warning or error message, if any."""
        for status, message in reversed(self.log):
            if status >= 1:
                return message
        return ""

    def call(self, what: str, fn: Callable[..., _T], *args: Any) -> _T:
        """An FMPy call; its failure as a MasterError with the FMU's own message."""
        try:
            return fn(*args)
        except Exception as e:  # noqa: BLE001 - FMPy raises FMICallException, ctypes may raise others
            if getattr(e, "status", None) == 4:
                self.fatal = True
            why = self.last_message()
            raise MasterError(f"{what} of {self.name} failed" + (f": {why}" if why else f" ({e})")) from None

    def check(self, status: int, what: str, t: float) -> None:
        if status == 4:
            self.fatal = True
        if status > 1:
            why = self.last_message()
            raise MasterError(
                f"{what} of {self.name} returned fmi2{_STATUS.get(status, status)} at t = {t:.6f} s"
                + (f": {why}" if why else "")
            )

    def _live(self) -> FMU2Slave:
        if self.slave is None:
            raise MasterError(f"{self.name} is not instantiated")
        return self.slave

    def set_value(self, name: str, value: Raw | np.bool_) -> None:
        """One start value, typed as the FMU declares the variable."""
        v, slave = self.variables[name], self._live()
        vr = [v.valueReference]
        if v.type == "Real":
            slave.setReal(vr, [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            if isinstance(value, bool):
                raise TypeError(f"{self.name}.{name} is Integer, got a bool")
            slave.setInteger(vr, [int(value)])
        elif v.type == "Boolean":
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"{self.name}.{name} is Boolean, got {value!r}")
            slave.setBoolean(vr, [bool(value)])
        else:
            slave.setString(vr, [str(value)])

    def get_value(self, name: str) -> Raw:
        v, slave = self.variables[name], self._live()
        vr = [v.valueReference]
        if v.type == "Real":
            return slave.getReal(vr)[0]
        if v.type in ("Integer", "Enumeration"):
            return slave.getInteger(vr)[0]
        if v.type == "Boolean":
            return bool(slave.getBoolean(vr)[0])
        return slave.getString(vr)[0]

    def free(self) -> None:
        if self.slave is not None and self.fatal:
            # fmi2Fatal: FMI 2.0 (§2.1.5) allows no further call, fmi2FreeInstance included
            # (pythonfmu crashes in it after a Python exception): the instance is left as it
            # is, its callbacks kept alive for as long as the process runs
            _ABANDONED.append((self.slave, self._callbacks))
            self.slave = None
        if self.slave is not None:
            if self.initialized:
                try:
                    self.slave.terminate()
                except Exception:  # noqa: BLE001 - an instance in error may refuse
                    pass
            self.slave.freeInstance()
            self.slave = None
        if self.unzipdir:
            shutil.rmtree(self.unzipdir, ignore_errors=True)
            self.unzipdir = None


def _through(x: float, to_base: Conv, from_base: Conv) -> float:
    """A value through a connection's conversion (x f1 + o1, then (x - o2) / f2; None: identity)."""
    if to_base is not None:
        x = x * to_base[0] + to_base[1]
    if from_base is not None:
        x = (x - from_base[1]) / from_base[0]
    return x


class _Edges:
    """The connections out of one component: for each destination, the source's outputs (a
    contiguous slice of its output row) in the order of the destination's inputs."""

    def __init__(self, dst: Component, vrs: list[int], offset: int, conversions: list[tuple[Conv, Conv]]) -> None:
        self.dst, self.n, self.offset = dst, len(vrs), offset
        self.vr = _vrs(vrs)
        self.vr_addr = ctypes.addressof(self.vr)
        self.conversions = conversions if any(a or b for a, b in conversions) else None
        self.buf = np.zeros(max(1, self.n))
        self.buf_addr = self.buf.ctypes.data


class System:
    """A coupled system of FMUs (a core SystemSpec), simulated with a fixed or given grid.

    The FMPy engine: it executes a system the co-simulation core has worked out (components,
    connections with their unit conversions, the order of the step loop, start values in each
    FMU's own names and units, what to record) and decides nothing about the coupling itself.
    Make one from a spec, or from FMUs connected by name (:meth:`of`); then
    :meth:`initialize`, :meth:`run` (in pieces if wanted, :meth:`get` and :meth:`set` between
    them) and :meth:`terminate`, or use it in a ``with`` block, which terminates it.

    Parameters
    ----------
    spec : _core.SystemSpec
        The coupled system: ``webtension_cosim.simulation.spec(scenario)``, ``Plan.spec(run)``
        of a study's run, or ``_core.couple(...)``.
    scheme : {"gauss-seidel", "jacobi"}, default "gauss-seidel"
        "gauss-seidel" (docs/interface.md §4): at every communication point, FMU by FMU in the
        spec's order, read the outputs and set the inputs they feed; then every FMU steps: no
        delay. "jacobi": every FMU steps, then all outputs are passed on, so each connection
        carries the previous point's value (what many masters do, here to compare them on
        equal terms).
    zero_start : bool, default False
        With "jacobi": feed 0 into the first step, as fmpy.ssp does.

    Attributes
    ----------
    spec : _core.SystemSpec
        The coupled system.
    components : dict of str to Component
        The FMU instances by name (each reads its model description when the System is made).
    order : list of str
        The instances in the order of the step loop.
    time : float or None
        The current time [s]; None before :meth:`initialize` and after :meth:`terminate`.

    Raises
    ------
    ValueError
        For an unknown scheme, or ``zero_start`` without "jacobi".

    Examples
    --------
    The two FMUs connected as the paper's system (``PLANT_CONTROLLER``), the controller's
    and the plant's declared start values but a set point of 0.5 kgf:

    >>> from webtension_cosim import PLANT_CONTROLLER, fmu_path
    >>> fmus = {"plant": fmu_path("plant"), "controller": fmu_path("controller")}
    >>> with System.of(fmus, PLANT_CONTROLLER) as system:
    ...     system.initialize({"controller": {"tension_ref": 4.903325}})
    ...     r = system.run(1.0, 1e-3, record=["plant.tension", "controller.u_u"])
    >>> r.dtype.names, len(r)
    (('time', 'plant.tension', 'controller.u_u'), 1001)
    """

    def __init__(self, spec: _core.SystemSpec, scheme: str = "gauss-seidel", zero_start: bool = False) -> None:
        if scheme not in ("gauss-seidel", "jacobi"):
            raise ValueError(f"unknown coupling scheme {scheme!r}")
        if zero_start and scheme != "jacobi":
            raise ValueError("zero_start applies to the jacobi scheme only")
        self.spec, self.scheme, self.zero_start = spec, scheme, zero_start
        self.components = {name: Component(name, path) for name, path, _ in spec.components}
        self._by_index = list(self.components.values())
        self.order = [self._by_index[i].name for i in spec.order]
        self.time: float | None = None
        self._clock: tuple[float, int, float | None] = (0.0, 0, None)  # (t0, k, h): points t0 + k h, k counted from t0
        self._stepped = False  # whether a step was taken since initialization (zero_start)
        self._outs: dict[str, list[str]] = {}
        self._layout: tuple[tuple[str, ...], tuple[_Layout, _Cols]] | None = None

    @classmethod
    def of(
        cls,
        fmus: Mapping[str, StrPath],
        connections: Sequence[tuple[str, str]],
        aliases: Mapping[str, Mapping[str, tuple[str, float, float]]] | None = None,
        no_feedthrough: Sequence[str] = (),
        scheme: str = "gauss-seidel",
        zero_start: bool = False,
    ) -> System:
        """Any FMUs connected by name (the core checks the connections and derives the order).

        Parameters
        ----------
        fmus : mapping of str to str or os.PathLike
            ``{instance: FMU path}``.
        connections : sequence of (str, str)
            ``(source output, destination input)``, each ``<instance>.<variable>`` (an alias
            too), e.g. ``PLANT_CONTROLLER``.
        aliases : mapping, optional
            ``{instance: {alias: (variable, factor, offset)}}`` name a model's variable with a
            conversion to SI: SI = factor x + offset.
        no_feedthrough : sequence of str, default ()
            Instances whose outputs are taken as free of inputs (for the order).
        scheme : {"gauss-seidel", "jacobi"}, default "gauss-seidel"
            The coupling scheme, as for the constructor.
        zero_start : bool, default False
            With "jacobi": feed 0 into the first step.

        Returns
        -------
        System
            The system, not yet initialised; the spec's start values are none.

        Raises
        ------
        MasterError
            For a wiring the core refuses (an unknown instance or variable, an input connected
            twice, an algebraic loop through FMUs with direct feedthrough, ...).
        ValueError
            For an unknown scheme, or ``zero_start`` without "jacobi".
        """
        spec = _core.couple(
            [(n, str(p)) for n, p in fmus.items()],
            [(src, dst) for src, dst in connections],
            [
                (inst, [(a, cast("tuple[str, float, float]", tuple(t))) for a, t in al.items()])
                for inst, al in (aliases or {}).items()
            ],
            list(no_feedthrough),
        )
        return cls(spec, scheme=scheme, zero_start=zero_start)

    # ------------------------------------------------------------------ set up
    def _starts(self, start_values: StartValues | None) -> list[list[tuple[str, Any]]]:
        """Start values as the FMUs take them: the spec's (None), a spec's ``starts`` (a list per
        component), or ``start_values`` {instance: {name: value}} by name or alias (through an
        alias: (value - offset) / factor)."""
        if start_values is None:
            return self.spec.starts
        if isinstance(start_values, list):
            return start_values
        out: list[list[tuple[str, Any]]] = [[] for _ in self._by_index]
        for inst, values in start_values.items():
            if inst not in self.components:
                raise MasterError(f"start values for unknown FMU instance {inst!r}")
            for name, value in values.items():
                c, var, conv = self.spec.resolve(f"{inst}.{name}")
                if conv is not None:
                    if self._by_index[c].variables[var].type != "Real":
                        raise MasterError(f"{inst}.{name}: a conversion applies to Real variables only")
                    value = (float(value) - conv[1]) / conv[0]
                out[c].append((var, value))
        return out

    def initialize(self, start_values: StartValues | None = None, start_time: float | None = None) -> None:
        """Instantiate every FMU, apply the start values, initialise the coupled system.

        In initialization mode the connected values are passed on once in the step loop's
        order, so an FMU that computes its initial state from its inputs (the controller's
        bumpless start) sees its neighbours' initial outputs.

        Parameters
        ----------
        start_values : mapping or list, optional
            None: the spec's start values. A spec's ``starts`` (a list per component, in the
            FMUs' own names and units), or ``{instance: {name: value}}`` by name or alias
            (through an alias the value is in the alias's unit, and the FMU gets
            (value - offset) / factor): these instead of the spec's, not in addition.
        start_time : float, optional
            The start time [s]; by default the spec's.

        Raises
        ------
        MasterError
            For a failed FMI call (with the FMU's message), start values for an unknown
            instance or variable, a conversion on a variable that is not Real.
        """
        starts = self._starts(start_values)
        for comp in self._by_index:
            if comp.slave is None:
                comp.instantiate()
        self._initialize(starts, self.spec.times[0] if start_time is None else start_time)

    def reset(self, start_values: StartValues | None = None, start_time: float | None = None) -> None:
        """Run again with new start values on the same instances (fmi2Reset).

        The run that follows is the run a fresh System gives, bit for bit; an FMU not yet
        instantiated is instantiated.

        Parameters
        ----------
        start_values : mapping or list, optional
            As for :meth:`initialize`: None for the spec's.
        start_time : float, optional
            The start time [s]; by default the spec's.

        Raises
        ------
        MasterError
            As for :meth:`initialize`, and for a failed fmi2Reset.
        """
        starts = self._starts(start_values)
        for comp in self._by_index:
            if comp.slave is None:
                comp.instantiate()
            else:
                comp.log.clear()
                comp.initialized = False
                comp.call("fmi2Reset", comp.slave.reset)
        self._initialize(starts, self.spec.times[0] if start_time is None else start_time)

    def _initialize(self, starts: list[list[tuple[str, Any]]], start_time: float) -> None:
        for i in self.spec.order:
            comp = self._by_index[i]
            comp.call("fmi2SetupExperiment", comp._live().setupExperiment, None, start_time)
            for name, value in starts[i]:
                comp.call(f"setting the start value of {name}", comp.set_value, name, value)
        for i in self.spec.order:
            comp = self._by_index[i]
            comp.call("fmi2EnterInitializationMode", comp._live().enterInitializationMode)
        layout, _ = self._plan([])
        self._exchange(layout, [np.zeros(max(1, len(outs))) for outs, _ in layout], start_time)
        for i in self.spec.order:
            comp = self._by_index[i]
            comp.call("fmi2ExitInitializationMode", comp._live().exitInitializationMode)
            comp.initialized = True
        self.time = start_time
        self._clock = (start_time, 0, None)
        self._stepped = False

    def _plan(self, record: Sequence[str]) -> tuple[_Layout, _Cols]:
        """Per component (in the step loop's order): its outputs read (connected, then
        recorded) and its edges; plus, per recorded name, (component position, column, conversion)."""
        key = tuple(record)
        if self._layout is not None and self._layout[0] == key:
            return self._layout[1]
        outs: list[list[str]] = [[] for _ in self._by_index]
        pairs: dict[tuple[int, int], list[tuple[str, str, tuple[Conv, Conv]]]] = {}
        for s, sv, d, dv, to_base, from_base in self.spec.links:
            pairs.setdefault((s, d), []).append((sv, dv, (to_base, from_base)))
        edges: list[list[_Edges]] = [[] for _ in self._by_index]
        for (s, d), links in pairs.items():
            offset = len(outs[s])
            outs[s].extend(sv for sv, _, _ in links)
            dst = self._by_index[d]
            edges[s].append(_Edges(dst, [dst.vr(dv) for _, dv, _ in links], offset, [c for _, _, c in links]))
        cols: _Cols = []
        for name in record:
            c, var, conv = self.spec.resolve(name)
            if self._by_index[c].variables[var].type != "Real":
                raise MasterError(f"{name}: only Real variables can be recorded")
            if var not in outs[c]:
                outs[c].append(var)
            cols.append((self.spec.order.index(c), outs[c].index(var), conv))
        layout: _Layout = []
        for i in self.spec.order:
            comp = self._by_index[i]
            layout.append((outs[i], (comp, _vrs([comp.vr(n) for n in outs[i]]), edges[i])))
        self._layout = (key, (layout, cols))
        return layout, cols

    def _exchange(self, layout: _Layout, rows: Sequence[NDArray[np.float64]], t: float) -> None:
        """One exchange in the step loop's order: each FMU's outputs into its row, then the
        inputs they feed (in initialization mode)."""
        for (outs, (comp, vr, edges)), row in zip(layout, rows):
            if outs:
                comp.check(comp.get_real(comp.c, ctypes.addressof(vr), len(outs), row.ctypes.data), "fmi2GetReal", t)
            self._feed(edges, row, row.ctypes.data, t)

    @staticmethod
    def _feed(edges: list[_Edges], row: NDArray[np.float64], row_addr: int, t: float) -> None:
        for e in edges:
            if e.conversions is None:
                st = e.dst.set_real(e.dst.c, e.vr_addr, e.n, row_addr + 8 * e.offset)
            else:
                for j, (to_base, from_base) in enumerate(e.conversions):
                    e.buf[j] = _through(float(row[e.offset + j]), to_base, from_base)
                st = e.dst.set_real(e.dst.c, e.vr_addr, e.n, e.buf_addr)
            if st > 1:
                e.dst.check(st, "fmi2SetReal", t)

    # ------------------------------------------------------------------ run
    def run(self, stop_time: float, step_size: float, record: Sequence[str] = ()) -> NDArray[np.void]:
        """Simulate from the current time to ``stop_time``.

        One row per communication point, both ends included, each holding the values after
        that point's exchange. Points are ``t0 + k step_size`` with k counted from where a run
        with this step began (a run in pieces meets the same floating-point times); a stop
        time off that grid ends with a shorter step that ends exactly at it.

        Parameters
        ----------
        stop_time : float
            The end [s], not before the current time.
        step_size : float
            The communication step [s], positive.
        record : sequence of str, default ()
            The names to record, ``<instance>.<variable>`` or an alias (in the alias's unit);
            Real variables only.

        Returns
        -------
        numpy.ndarray
            A structured array: ``time`` [s] and one column per recorded name.

        Raises
        ------
        MasterError
            Before :meth:`initialize`; for a failed FMI call (its status, the time and the
            FMU's message); for an unknown name or one that is not Real.
        ValueError
            For a step that is not positive, or a stop time before the current time.
        """
        if self.time is None:
            raise MasterError("initialize() first")
        if not step_size > 0:
            raise ValueError(f"step_size must be positive, got {step_size}")
        n_float = (stop_time - self.time) / step_size
        if n_float < -1e-6:
            raise ValueError(f"stop time {stop_time} s is before the current time {self.time} s")
        t0, k0, h = self._clock
        if h != step_size:
            t0, k0 = self.time, 0
        n = int(round(n_float))
        if abs(n - n_float) <= 1e-6:
            times = t0 + (k0 + np.arange(n + 1)) * step_size
            out = self._run(times, np.full(n, step_size), record)
            self._clock = (t0, k0 + n, step_size)
            self.time = t0 + (k0 + n) * step_size
            return out
        n = int(np.floor(n_float))
        grid = t0 + (k0 + np.arange(n + 1)) * step_size
        steps = np.append(np.full(n, step_size), stop_time - grid[-1])
        out = self._run(np.append(grid, stop_time), steps, record)
        self._clock, self.time = (stop_time, 0, None), stop_time
        return out

    def run_points(self, times: Sequence[float], record: Sequence[str] = ()) -> NDArray[np.void]:
        """Simulate along the communication points ``times``: a variable-step master.

        Each step is ``times[k+1] - times[k]``; the rows are as :meth:`run` gives them.

        Parameters
        ----------
        times : sequence of float
            The communication points [s]: the first is the current time, then increasing.
        record : sequence of str, default ()
            The names to record, as for :meth:`run`.

        Returns
        -------
        numpy.ndarray
            A structured array: ``time`` (the points) and one column per recorded name.

        Raises
        ------
        MasterError
            Before :meth:`initialize`; for a failed FMI call; for a name that cannot be recorded.
        ValueError
            For a first point that is not the current time, or points that do not increase.
        """
        if self.time is None:
            raise MasterError("initialize() first")
        points = np.asarray(times, dtype=np.float64)
        if len(points) < 1 or abs(points[0] - self.time) > 1e-9 * max(1.0, abs(self.time)):
            raise ValueError(f"the first communication point must be the current time {self.time} s")
        steps = np.diff(points)
        if np.any(~(steps > 0)):
            raise ValueError("communication points must increase")
        out = self._run(points, steps, record)
        self._clock, self.time = (float(points[-1]), 0, None), float(points[-1])
        return out

    def _run(self, times: NDArray[np.float64], steps: NDArray[np.float64], record: Sequence[str]) -> NDArray[np.void]:
        layout, cols = self._plan(record)
        rows = [np.zeros((len(times), max(1, len(outs)))) for outs, _ in layout]
        if self.scheme == "gauss-seidel":
            self._gauss_seidel(layout, rows, times, steps)
        else:
            self._jacobi(layout, rows, times, steps)
        out = np.empty(len(times), dtype=[("time", np.float64)] + [(n, np.float64) for n in record])
        out["time"] = times
        for name, (pos, j, conv) in zip(record, cols):
            x = rows[pos][:, j]
            out[name] = x if conv is None else x * conv[0] + conv[1]
        return out

    def _gauss_seidel(
        self,
        layout: _Layout,
        rows: list[NDArray[np.float64]],
        times: NDArray[np.float64],
        steps: NDArray[np.float64],
    ) -> None:
        """At each point, FMU by FMU in order: read its outputs into row k of its array, set the
        inputs they feed straight from that row; then every FMU steps."""
        loop = [
            (comp, ctypes.addressof(vr), len(outs), rows[p].ctypes.data, 8 * rows[p].shape[1], rows[p], edges)
            for p, (outs, (comp, vr, edges)) in enumerate(layout)
        ]
        feed = self._feed
        n = len(steps)
        for k in range(n + 1):
            t = float(times[k])
            for comp, vr, nout, base, stride, a, edges in loop:
                addr = base + k * stride
                if nout:
                    st = comp.get_real(comp.c, vr, nout, addr)
                    if st > 1:
                        comp.check(st, "fmi2GetReal", t)
                if edges:
                    feed(edges, a[k], addr, t)
            if k == n:
                break
            h = float(steps[k])
            for comp, *_ in loop:
                st = comp.do_step(comp.c, t, h, 0)
                if st > 1:
                    comp.check(st, "fmi2DoStep", t)

    def _jacobi(
        self,
        layout: _Layout,
        rows: list[NDArray[np.float64]],
        times: NDArray[np.float64],
        steps: NDArray[np.float64],
    ) -> None:
        """Every FMU steps, then all outputs are read and passed on: each connection carries
        the previous point's value (0 into the first step with ``zero_start``)."""
        loop = [
            (comp, ctypes.addressof(vr), len(outs), rows[p].ctypes.data, 8 * rows[p].shape[1], rows[p], edges)
            for p, (outs, (comp, vr, edges)) in enumerate(layout)
        ]
        n = len(steps)
        zero = np.zeros(max([a.shape[1] for *_, a, _ in loop] + [1]))
        for k in range(n + 1):
            t = float(times[k])
            for comp, vr, nout, base, stride, _, _ in loop:
                if nout:
                    comp.check(comp.get_real(comp.c, vr, nout, base + k * stride), "fmi2GetReal", t)
            if k == n:
                break
            first = self.zero_start and not self._stepped
            self._stepped = True
            for _, _, _, base, stride, a, edges in loop:
                if first:
                    self._feed(edges, zero, zero.ctypes.data, t)
                else:
                    self._feed(edges, a[k], base + k * stride, t)
            h = float(steps[k])
            for comp, *_ in loop:
                comp.check(comp.do_step(comp.c, t, h, 0), "fmi2DoStep", t)

    # ------------------------------------------------------------------ state
    def get_state(self) -> SystemState:
        """Save every FMU's state (fmi2GetFMUstate) and the master's clock.

        Returns
        -------
        SystemState
            ``{"time", "clock", "fmu"}``: give it to :meth:`set_state` to go back to this
            point (as often as wanted), and to :meth:`free_state` when done.

        Raises
        ------
        MasterError
            For an FMU that cannot get and set its state, or one not instantiated.
        """
        states: dict[str, Any] = {}
        for name, comp in self.components.items():
            if not comp.model_description.coSimulation.canGetAndSetFMUstate:
                raise MasterError(f"{name} cannot get and set its FMU state")
            states[name] = comp._live().getFMUstate()
        return {"time": self.time, "clock": self._clock, "fmu": states}

    def set_state(self, state: SystemState) -> None:
        """Go back to a state saved by :meth:`get_state` (fmi2SetFMUstate and the clock).

        Parameters
        ----------
        state : SystemState
            What :meth:`get_state` gave, not yet freed.

        Raises
        ------
        MasterError
            For an FMU not instantiated.
        """
        for name, s in state["fmu"].items():
            self.components[name]._live().setFMUstate(s)
        self.time, self._clock = state["time"], state["clock"]

    def free_state(self, state: SystemState) -> None:
        """Free the FMU states of a saved state (fmi2FreeFMUstate).

        Parameters
        ----------
        state : SystemState
            What :meth:`get_state` gave; not to be used again.

        Raises
        ------
        MasterError
            For an FMU not instantiated.
        """
        for name, s in state["fmu"].items():
            self.components[name]._live().freeFMUstate(s)

    # ------------------------------------------------------------------ misc
    def get(self, name: str) -> Raw:
        """The current value of ``<instance>.<name>`` (through an alias: in the alias's unit).

        Parameters
        ----------
        name : str
            ``<instance>.<variable>``, or an alias.

        Returns
        -------
        float, int, bool or str
            The value, typed as the FMU declares the variable (Real, Integer or Enumeration,
            Boolean, String).

        Raises
        ------
        MasterError
            For an unknown name, or an FMU not instantiated.
        """
        c, var, conv = self.spec.resolve(name)
        x = self._by_index[c].get_value(var)
        return x if conv is None else float(x) * conv[0] + conv[1]

    def set(self, name: str, value: Raw) -> None:
        """Set ``<instance>.<name>`` between two steps, typed as the FMU declares it.

        Parameters
        ----------
        name : str
            ``<instance>.<variable>``, or an alias.
        value : float, int, bool or str
            The value (through an alias: ``value`` in the alias's unit): a Real takes
            ``float(value)``, an Integer ``int(value)``, a Boolean a bool, a String ``str(value)``.

        Raises
        ------
        MasterError
            For an unknown name, or an FMU not instantiated.
        TypeError
            For a bool given to an Integer, or a value that is not a bool given to a Boolean.
        """
        c, var, conv = self.spec.resolve(name)
        self._by_index[c].set_value(var, value if conv is None else (float(value) - conv[1]) / conv[0])

    def terminate(self) -> None:
        """Terminate and free every FMU, in the reverse of the step loop's order.

        An instance in error that refuses fmi2Terminate is freed all the same; the FMUs'
        extracted files are removed. A second call does nothing; :meth:`initialize` starts
        the system again.
        """
        for name in reversed(self.order):
            self.components[name].free()
        self.time = None

    def __enter__(self) -> System:
        return self

    def __exit__(self, *exc: object) -> None:
        self.terminate()
