"""webtension-cosim: co-simulation of WebPlant.fmu and TensionController.fmu with FMPy.

The API in one place (each name lives in a small module of its own, as in FMPy):

    from webtension_cosim import Scenario, simulate, sweep, Study

    r = simulate(Scenario("Case4", t_ref="0.5 kgf"), "dist/WebPlant.fmu", "dist/TensionController.fmu")
    table = sweep(Study.grid("Case4", {"controller.C_hat": ["0.8x", "1.0x", "1.2x"]}), workers=2,
                  out="study.parquet")

See docs/studies.md for the study format, the units, the metrics and the result table.
"""

from .master import MasterError, System
from .metrics import metrics
from .scenarios import CASES, PLANT_CONTROLLER, RECORD, Scenario, from_kgf, start_values, to_kgf
from .simulation import make_system, simulate, value_at, window
from .spec import Axis, Study, StudyError, load_study, run_id
from .sweep import sweep

__version__ = "0.1.0"

__all__ = [
    "CASES",
    "PLANT_CONTROLLER",
    "RECORD",
    "Axis",
    "MasterError",
    "Scenario",
    "Study",
    "StudyError",
    "System",
    "from_kgf",
    "load_study",
    "make_system",
    "metrics",
    "run_id",
    "simulate",
    "start_values",
    "sweep",
    "to_kgf",
    "value_at",
    "window",
]
