"""webtension-cosim: the co-simulation of WebPlant.fmu and TensionController.fmu, from Python.

The co-simulation core (the native module ``_core``, the project's Rust core) plans every run
and study; the FMPy engine (``engine="fmpy"``, the reference, master.py) or the core's own
engine (``engine="native"``) runs them; Dask spreads a study over processes or machines::

    from webtension_cosim import Scenario, Study, simulate, sweep

    r = simulate(Scenario("Case4", t_ref="0.5 kgf"))          # a structured array, one row per 1 ms
    table = sweep(Study.grid("Case4", {"controller.C_hat": ["0.8x", "1.0x", "1.2x"]}),
                  out="study.parquet", workers=2)             # a pyarrow Table

The FMUs come from the rule of :mod:`webtension_cosim.fmus` (an argument, ``WEBTENSION_DIST``,
a checkout's ``dist/``, the bundled ones). docs/studies.md is the reference of the study format,
the units, the metrics and the result table.
"""

from __future__ import annotations

from importlib import import_module

# typing.TYPE_CHECKING without importing typing (~15 ms, most of this import's time): type
# checkers take a TYPE_CHECKING of any origin as true
TYPE_CHECKING = False

__version__ = "0.1.0"

# name -> module: imported when first used, so that importing the package stays fast (Dask,
# matplotlib and pyarrow are loaded only by what needs them)
_EXPORTS = {
    "CASES": "scenarios",
    "PLANT_CONTROLLER": "scenarios",
    "RECORD": "scenarios",
    "Scenario": "scenarios",
    "from_kgf": "scenarios",
    "to_kgf": "scenarios",
    "simulate": "simulation",
    "make_system": "simulation",
    "value_at": "simulation",
    "window": "simulation",
    "System": "master",
    "Axis": "spec",
    "Study": "spec",
    "load_study": "spec",
    "sweep": "sweeps",
    "fmu_path": "fmus",
    "StudyError": "errors",
    "PlantError": "errors",
    "UnitError": "errors",
    "MasterError": "errors",
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:
    # What a type checker sees of _EXPORTS (nothing of this runs): each name from its module,
    # re-exported explicitly ("X as X"). scripts/check-docstrings checks that the two agree.
    from .errors import MasterError as MasterError
    from .errors import PlantError as PlantError
    from .errors import StudyError as StudyError
    from .errors import UnitError as UnitError
    from .fmus import fmu_path as fmu_path
    from .master import System as System
    from .scenarios import CASES as CASES
    from .scenarios import PLANT_CONTROLLER as PLANT_CONTROLLER
    from .scenarios import RECORD as RECORD
    from .scenarios import Scenario as Scenario
    from .scenarios import from_kgf as from_kgf
    from .scenarios import to_kgf as to_kgf
    from .simulation import make_system as make_system
    from .simulation import simulate as simulate
    from .simulation import value_at as value_at
    from .simulation import window as window
    from .spec import Axis as Axis
    from .spec import Study as Study
    from .spec import load_study as load_study
    from .sweeps import sweep as sweep
else:
    # At run time the names come from the modules when first used. (Only here, so that a type
    # checker reports a name the package does not export instead of taking it as an object.)

    def __getattr__(name: str) -> object:
        module = _EXPORTS.get(name)
        if module is None:
            raise AttributeError(f"module 'webtension_cosim' has no attribute {name!r}")
        value = getattr(import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
