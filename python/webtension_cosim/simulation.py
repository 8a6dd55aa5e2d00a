"""Run a :class:`~webtension_cosim.scenarios.Scenario`: the core plans it, an engine runs it.

    from webtension_cosim import Scenario, simulate
    result = simulate(Scenario("Case4", t_ref="0.5 kgf"))      # the FMUs by the rule of fmus.py
    result["plant.tension"]                                    # N, one value per communication point

Engines: ``"fmpy"`` (the FMPy engine of master.py, the reference) and ``"native"`` (the core's
own Rust master, with the GIL released); both run the same spec and give the same doubles. A
plant other than WebPlant is checked against the plant contract and coupled through its
mapping file (docs/plant-contract.md):

    simulate(Scenario("Case4"), "VendorRoll.fmu", plant_map="vendor_roll.map.toml")
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _core
from .fmus import fmu_path
from .master import System
from .scenarios import RECORD, Scenario

if TYPE_CHECKING:
    from _typeshed import StrPath
    from numpy.typing import NDArray

ENGINES = ("fmpy", "native")


def plan(
    scenario: Scenario,
    plant: StrPath | None = None,
    controller: StrPath | None = None,
    plant_map: StrPath | None = None,
    assume_no_feedthrough: bool = False,
) -> _core.Plan:
    """The scenario as the core plans it (a one-run ``_core.Plan``): PlantError for a plant
    that does not meet the contract, StudyError for an override that does not fit.

    Unlike a study's, a scenario's step need not divide its stop time (the last step is then
    shorter, docs/interface.md §4.2): the plan's own time grid is one step to the stop time,
    and :func:`spec` gives the run the scenario's grid."""
    plant, controller = fmu_path("plant", plant), fmu_path("controller", controller)
    study = scenario.study() | {"step_size": scenario.stop_time}
    return _core.Plan(
        study,
        os.path.abspath(plant),
        os.path.abspath(controller),
        None if plant_map is None else str(plant_map),
        assume_no_feedthrough,
    )


def spec(
    scenario: Scenario,
    plant: StrPath | None = None,
    controller: StrPath | None = None,
    record: Sequence[str] = RECORD,
    **plant_options: Any,
) -> _core.SystemSpec:
    """The scenario's run as a ``_core.SystemSpec`` (what an engine executes); ``record`` keeps
    the names the plant has (a third-party plant may lack optional outputs)."""
    p = plan(scenario, plant, controller, **plant_options)
    return p.spec(p.runs()[0], list(record)).with_(times=(0.0, scenario.stop_time, scenario.step_size))


def scenario_start_values(
    scenario: Scenario,
    plant: StrPath | None = None,
    controller: StrPath | None = None,
    *,
    as_fmus: bool = False,
    **plant_options: Any,
) -> dict[str, dict[str, Any]]:
    """{instance: {variable: value}}: the scenario's start values, in the order they are set.

    By contract name in SI (``as_fmus`` False: what ``--set`` takes), or as the FMUs take them
    (``as_fmus`` True: the models' own names and declared units, e.g. for another master's
    parameter set). They differ only for a plant coupled through a mapping file."""
    if as_fmus:
        s = spec(scenario, plant, controller, (), **plant_options)
        names = [name for name, _, _ in s.components]
        return {names[i]: dict(values) for i, values in enumerate(s.starts)}
    p = plan(scenario, plant, controller, **plant_options)
    return p.starts(p.runs()[0])


def make_system(
    scenario: Scenario,
    plant: StrPath | None = None,
    controller: StrPath | None = None,
    scheme: str = "gauss-seidel",
    zero_start: bool = False,
    **plant_options: Any,
) -> System:
    """The FMPy engine's System for ``scenario``, initialised (the caller terminates it).

    For a run in pieces, or one that changes values between steps (:meth:`System.set`): the
    system stands at t = 0 with the scenario's start values.

    Parameters
    ----------
    scenario : Scenario
        The run.
    plant, controller : str or os.PathLike, optional
        The FMUs; by default by the rule of :mod:`webtension_cosim.fmus`.
    scheme : {"gauss-seidel", "jacobi"}, default "gauss-seidel"
        The coupling scheme (:class:`System`).
    zero_start : bool, default False
        With "jacobi": feed 0 into the first step, as fmpy.ssp does.
    **plant_options
        ``plant_map`` (the plant's mapping file) and ``assume_no_feedthrough``, as
        :func:`simulate` takes them.

    Returns
    -------
    System
        Instantiated and initialised; run it with :meth:`System.run` (``scenario.stop_time``,
        ``scenario.step_size``), then :meth:`System.terminate` it (or use it in a ``with``).

    Raises
    ------
    PlantError
        For a plant that does not meet the plant contract.
    StudyError
        For an override that does not fit.
    MasterError
        For an FMU that cannot be instantiated or initialised (its own message); the system is
        terminated then.
    ValueError
        For an unknown scheme, or ``zero_start`` without "jacobi".
    FileNotFoundError
        For an FMU that is not found.

    Examples
    --------
    >>> with make_system(Scenario("Case4", stop_time=1.0)) as system:
    ...     first = system.run(0.5, 1e-3, record=["plant.tension"])
    ...     second = system.run(1.0, 1e-3, record=["plant.tension"])
    >>> len(first), len(second), float(second["time"][-1])
    (501, 501, 1.0)
    """
    system = System(spec(scenario, plant, controller, (), **plant_options), scheme=scheme, zero_start=zero_start)
    try:
        system.initialize()
    except Exception:
        system.terminate()
        raise
    return system


def structured(names: Sequence[str], data: bytes) -> NDArray[np.void]:
    """A structured array of row-major float64 ``data`` with columns ``names`` (what the core
    gives for a trajectory)."""
    values = np.frombuffer(data, dtype="<f8").reshape(-1, len(names))
    out = np.empty(len(values), dtype=[(n, np.float64) for n in names])
    for j, n in enumerate(names):
        out[n] = values[:, j]
    return out


def run_spec(
    s: _core.SystemSpec, engine: str = "fmpy", scheme: str = "gauss-seidel", zero_start: bool = False
) -> NDArray[np.void]:
    """Execute a ``_core.SystemSpec`` with ``engine``: a structured array (``time`` + its record)."""
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: one of {', '.join(ENGINES)}")
    if engine == "native":
        if scheme != "gauss-seidel" or zero_start:
            raise ValueError("the native engine couples Gauss-Seidel only")
        return structured(*s.run_native())
    system = System(s, scheme=scheme, zero_start=zero_start)
    try:
        system.initialize()
        _, stop, step = s.times
        return system.run(stop, step, record=[name for name, *_ in s.record])
    finally:
        system.terminate()


def simulate(
    scenario: Scenario,
    plant: StrPath | None = None,
    controller: StrPath | None = None,
    *,
    engine: str = "fmpy",
    scheme: str = "gauss-seidel",
    record: Sequence[str] = RECORD,
    zero_start: bool = False,
    plant_map: StrPath | None = None,
    assume_no_feedthrough: bool = False,
) -> NDArray[np.void]:
    """Simulate ``scenario`` from 0 to its stop time.

    The core plans the run (docs/studies.md, "What a run does"), an engine executes it: both
    engines run the same spec and give the same doubles. A plant other than WebPlant is checked
    against the plant contract and coupled through its mapping file (docs/plant-contract.md).

    Parameters
    ----------
    scenario : Scenario
        The run: case, set point, step, stop time, overrides.
    plant, controller : str or os.PathLike, optional
        The FMUs; by default by the rule of :mod:`webtension_cosim.fmus`.
    engine : {"fmpy", "native"}, default "fmpy"
        "fmpy": the FMPy engine of master.py (the reference); "native": the core's own Rust
        master, with the GIL released.
    scheme : {"gauss-seidel", "jacobi"}, default "gauss-seidel"
        The FMPy engine's coupling (:class:`System`); the native engine couples Gauss-Seidel
        only.
    record : sequence of str, default RECORD
        The names to record, ``<instance>.<variable>``; those the plant does not have are left
        out (a third-party plant may lack optional outputs).
    zero_start : bool, default False
        With "jacobi": feed 0 into the first step, as fmpy.ssp does.
    plant_map : str or os.PathLike, optional
        The plant's mapping file (docs/plant-contract.md), for a plant that needs one.
    assume_no_feedthrough : bool, default False
        Take the plant's outputs as free of its inputs (plant-contract.md §2).

    Returns
    -------
    numpy.ndarray
        A structured array, one row per communication point (0, h, 2h, ..., the stop time; a
        last shorter step if h does not divide it): ``time`` [s] and the names of ``record``
        the plant has, SI (a mapped plant's in the contract's units).

    Raises
    ------
    PlantError
        For a plant that does not meet the plant contract, every problem named.
    StudyError
        For an override that does not fit (an unknown variable, a value out of range, ...).
    MasterError
        For a failed FMI call, with the FMU's message.
    ValueError
        For an unknown engine or scheme, or the native engine with "jacobi" or ``zero_start``.
    FileNotFoundError
        For an FMU that is not found.

    Examples
    --------
    >>> r = simulate(Scenario("Case4", t_ref="0.5 kgf", stop_time=2.0))
    >>> r.dtype.names[:3]
    ('time', 'plant.tension', 'plant.omega_u')
    >>> len(r), float(r["time"][-1])
    (2001, 2.0)
    >>> native = simulate(Scenario("Case4", t_ref="0.5 kgf", stop_time=2.0), engine="native")
    >>> bool((native == r).all())
    True
    """
    if engine not in ENGINES:
        raise ValueError(f"engine {engine!r}: one of {', '.join(ENGINES)}")
    s = spec(scenario, plant, controller, record, plant_map=plant_map, assume_no_feedthrough=assume_no_feedthrough)
    return run_spec(s, engine, scheme, zero_start)


def value_at(result: NDArray[np.void], name: str, t: float) -> float:
    """The value of ``name`` at the communication point nearest ``t``.

    Parameters
    ----------
    result : numpy.ndarray
        A result: a structured array with ``time`` [s], at least two rows (its first step says
        how near a point must be).
    name : str
        The column, ``<instance>.<variable>``.
    t : float
        The time [s].

    Returns
    -------
    float
        The value, in the column's unit (SI).

    Raises
    ------
    ValueError
        For a ``t`` farther than half the first step (and a nanosecond) from the nearest point.

    Examples
    --------
    >>> import numpy as np
    >>> r = np.array([(0.0, 4.9), (1e-3, 5.0), (2e-3, 5.1)], dtype=[("time", float), ("plant.tension", float)])
    >>> value_at(r, "plant.tension", 1.2e-3)
    5.0
    """
    i = int(np.argmin(np.abs(result["time"] - t)))
    if abs(result["time"][i] - t) > 1e-9 + 0.5 * (result["time"][1] - result["time"][0]):
        raise ValueError(f"no communication point near t = {t}")
    return float(result[name][i])


def window(result: NDArray[np.void], t_start: float, t_end: float) -> NDArray[np.void]:
    """The rows with t_start <= time <= t_end (with a tolerance of a nanosecond).

    Parameters
    ----------
    result : numpy.ndarray
        A result: a structured array with ``time`` [s].
    t_start, t_end : float
        The window's ends [s], both included.

    Returns
    -------
    numpy.ndarray
        Those rows of ``result`` (a copy), in order; empty if the window holds no point.

    Examples
    --------
    >>> import numpy as np
    >>> r = np.array([(0.0, 4.9), (1e-3, 5.0), (2e-3, 5.1)], dtype=[("time", float), ("plant.tension", float)])
    >>> window(r, 1e-3, 2e-3)["plant.tension"]
    array([5. , 5.1])
    """
    t = result["time"]
    return result[(t >= t_start - 1e-9) & (t <= t_end + 1e-9)]
