"""Types of ``webtension_cosim._core``, the co-simulation core (crates/py, PyO3).

Values cross as plain Python objects. A *study dict* is the dict of
:class:`webtension_cosim.Study`'s fields; a *run dict* is one of :meth:`Plan.runs`; a
*trajectory* is ``(names, data)`` with ``data`` the row-major float64 bytes of the columns
``names`` ("time" first). Errors are the classes of :mod:`webtension_cosim.errors`.
"""

from collections.abc import Mapping, Sequence
from typing import Any, TypeAlias

#: A value as typed by a person: a number (SI), a bool, or text such as "0.5 kgf" or "1.2x".
Raw: TypeAlias = bool | int | float | str
#: A typed value of a run: Real (SI), Integer or Boolean.
Val: TypeAlias = bool | int | float
#: A conversion (factor, offset): ``x * factor + offset``; None is the identity.
Conv: TypeAlias = tuple[float, float] | None
#: (names, row-major float64 bytes).
Trajectory: TypeAlias = tuple[list[str], bytes]
#: A study dict (the fields of Study); axes as (name, values, low, high).
StudyDict: TypeAlias = dict[str, Any]
#: A run of :meth:`Plan.runs`: index, run_id, values and axes.
RunDict: TypeAlias = dict[str, Any]
#: A row of the result table, by column.
RowDict: TypeAlias = dict[str, Any]

def units_table() -> list[tuple[str, float, float, list[int]]]:
    """The unit table: (name, factor, offset, exponents of kg m s A K mol cd rad)."""

def si(value: Raw, unit: str | None = None, base: float | None = None) -> float:
    """The SI value of ``value`` for a variable of unit ``unit``; factors apply to ``base``.

    Raises UnitError naming the value.
    """

def system_data() -> dict[str, Any]:
    """The cases, connections, record set, set points and reference table of the core."""

def failure_logging(unzipdir: str) -> tuple[bool, list[str]]:
    """(a pythonfmu model, the failure log categories it declares) of an extracted FMU."""

def model_info(fmu: str) -> dict[str, Any]:
    """What the core reads of an FMU's model description. Raises MasterError."""

def load_study(path: str) -> StudyDict:
    """A study file as a study dict. Raises StudyError with every problem."""

def inline(sets: Sequence[str], samples: Sequence[str]) -> tuple[dict[str, Raw], list[tuple[Any, ...]]]:
    """The inline form (``--set``, ``--sample``) as (fixed values, axes)."""

def describe(study: Mapping[str, Any]) -> str:
    """The identity of a study's table (JSON)."""

def axis_names(study: Mapping[str, Any]) -> list[str]:
    """The names of a study's axes, in table order."""

def check_plant(
    fmu: str,
    plant_map: str | None = None,
    assume_no_feedthrough: bool = False,
    controller: str | None = None,
    trial: bool = True,
) -> tuple[bool, str]:
    """(meets the plant contract, the report's text). FileNotFoundError for a missing file."""

def couple(
    fmus: Sequence[tuple[str, str]],
    connections: Sequence[tuple[str, str]],
    aliases: Sequence[tuple[str, Sequence[tuple[str, tuple[str, float, float]]]]] | None = None,
    no_feedthrough: Sequence[str] | None = None,
) -> SystemSpec:
    """FMUs connected by name as a spec. Raises MasterError for a wiring the core refuses."""

def metric_columns() -> list[tuple[str, str]]:
    """The metric columns of the result table: (name, unit), in order."""

def metrics(
    time: Sequence[float],
    tension: Sequence[float],
    u_u: Sequence[float],
    u_r: Sequence[float],
    profile: Mapping[str, float],
) -> list[float]:
    """The metrics of one run, in the order of :func:`metric_columns`."""

class SystemSpec:
    """One coupled run as data: components, connections, order, start values, record, times."""

    @property
    def components(self) -> list[tuple[str, str, bool]]:
        """(instance, FMU path, outputs taken as free of inputs) per component."""
    @property
    def links(self) -> list[tuple[int, str, int, str, Conv, Conv]]:
        """(source, variable, destination, variable, to_base, from_base) per connection."""
    @property
    def order(self) -> list[int]:
        """Component indices in the order of the step loop."""
    @property
    def starts(self) -> list[list[tuple[str, Any]]]:
        """Per component: (variable, value) to set before initialization."""
    @property
    def record(self) -> list[tuple[str, int, str, Conv]]:
        """(name, component, variable, conversion to the name's unit) per recorded name."""
    @property
    def times(self) -> tuple[float, float, float]:
        """(start, stop, step) in s."""
    @property
    def profile(self) -> dict[str, float] | None:
        """The run's speed profile and limits for the metrics; None outside a study."""
    def resolve(self, name: str) -> tuple[int, str, Conv]:
        """(component, the model's variable, conversion) behind ``<instance>.<name>``."""
    def run_native(self) -> Trajectory:
        """Runs the spec with the core's engine, the GIL released. Raises MasterError."""
    def with_(
        self,
        starts: Sequence[Sequence[tuple[str, Any]]] | None = None,
        record: Sequence[str] | None = None,
        times: tuple[float, float, float] | None = None,
    ) -> SystemSpec:
        """The spec with other start values, record or time grid."""

class ResultStore:
    """The result table of a study: rows kept, written as parts, consolidated at the end."""

    @property
    def parts(self) -> str:
        """The parts folder."""
    @property
    def rows_written(self) -> int:
        """Rows written to parts by this store."""
    def open(self) -> list[RowDict]:
        """Creates or checks the parts folder; the rows already there. Raises ResumeError."""
    def add(self, row: Mapping[str, Any], trajectory: Trajectory | None = None) -> None:
        """Keeps a row and writes its trajectory."""
    def due(self, every_rows: int, every_s: float) -> bool:
        """Whether the rows kept should be written now."""
    def flush(self) -> None:
        """Writes the rows kept as a part."""
    def consolidate(self, run_ids: Sequence[str]) -> list[RowDict]:
        """One row per run of ``run_ids`` written to the table; the rows."""

class NativeRunner:
    """The core's engine on the runs of a plan, one worker's FMU instances reused."""

    def run(self, run: Mapping[str, Any]) -> tuple[RowDict, Trajectory | None]:
        """Runs ``run`` with the GIL released: (row, the study's record or None)."""

class Plan:
    """A study planned on a plant and a controller: its runs and, per run, its spec."""

    def __init__(
        self,
        study: Mapping[str, Any],
        plant: str,
        controller: str,
        plant_map: str | None = None,
        assume_no_feedthrough: bool = False,
    ) -> None:
        """Plans ``study``. Raises StudyError (every problem) or PlantError."""
    def study(self) -> StudyDict:
        """The study as the core read it."""
    def runs(self) -> list[RunDict]:
        """The runs, in study order, with their ids."""
    def starts(self, run: Mapping[str, Any]) -> dict[str, dict[str, Val]]:
        """The start values of ``run`` per instance, by contract name, SI."""
    def spec(self, run: Mapping[str, Any], record: Sequence[str] | None = None) -> SystemSpec:
        """The whole coupled run of ``run``. Raises MasterError."""
    def store(self, out: str) -> ResultStore:
        """The result table ``out`` of this plan."""
    def runner(self, worker: str) -> NativeRunner:
        """A native runner of this plan's runs. Raises MasterError."""
    def outcome(
        self,
        run: Mapping[str, Any],
        trajectory: Trajectory | None,
        setup_s: float,
        wall_s: float,
        worker: str,
        error: str | None = None,
    ) -> tuple[RowDict, Trajectory | None]:
        """The row of ``run`` from what an engine gave (its trajectory, or its error)."""
    def plant_info(self) -> dict[str, Any]:
        """The plant as the study sees it, as :func:`model_info` gives it."""
    def controller_info(self) -> dict[str, Any]:
        """The controller's model description, as :func:`model_info` gives it."""
    def coupling(self) -> str:
        """The coupling of a mapped plant, canonical ("" for none)."""
    def check_summary(self) -> str:
        """What the plant contract check says about the plant ("" for nothing)."""
    def __reduce__(self) -> tuple[type[Plan], tuple[StudyDict, str, str, str | None, bool]]:
        """Pickled as the arguments it was made from (a Dask worker plans again)."""
