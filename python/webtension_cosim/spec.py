"""Batch studies as Python values: :class:`Study` and :class:`Axis` (docs/studies.md).

A study is data; the co-simulation core reads study files, checks a study, plans its runs
and gives them their ids (``_core.Plan``). This module holds the dataclasses people build
studies with and hands them to the core.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace

from . import _core
from .errors import StudyError
from .fmus import fmu_path


@dataclass(frozen=True)
class Axis:
    """One swept variable: ``values`` (a grid axis) or ``low``/``high`` (a sampled axis).

    Values are what a person typed: numbers (SI), ``"0.5 kgf"``, ``"1.2x"``, ``True``.
    """

    name: str
    values: tuple = ()
    low: object = None
    high: object = None

    @property
    def sampled(self) -> bool:
        return self.low is not None


@dataclass(frozen=True)
class Study:
    """A study (docs/studies.md): a case, axes, points, fixed values, sampling, the run's
    time grid, what to keep, the FMUs."""

    case: str = "Case4"
    axes: tuple = ()  # Axis, in order: grid axes combine as a product, sampled axes are sampled together
    points: tuple = ()  # explicit points: ({name: value}, ...), combined with the grid
    set: dict = field(default_factory=dict)  # fixed values of every run {name: value}
    ssv: dict = field(default_factory=dict)  # {instance: path of an .ssv parameter set}
    samples: int = 0  # number of samples of the sampled axes
    method: str = "lhs"  # "lhs" (Latin hypercube) or "mc" (Monte Carlo)
    seed: int = 0
    stop_time: float = 10.0  # s
    step_size: float = 1e-3  # s
    record: tuple = ()  # trajectories to keep per run ("<instance>.<variable>"); () = none
    settle_band: float = 0.3  # N, the band of the settling times
    name: str = "study"
    plant: str | None = None  # FMU paths (None: by the rule of fmus.py)
    controller: str | None = None
    plant_map: str | None = None  # the plant's mapping file (docs/plant-contract.md), if it needs one
    assume_no_feedthrough: bool = False  # take the plant's outputs as free of its inputs

    @classmethod
    def grid(cls, case: str = "Case4", axes: dict | None = None, **kw) -> Study:
        """A grid study: ``{"controller.C_hat": ["0.8x", "1.2x"], ...}`` (a product over the axes)."""
        return cls(case=case, axes=tuple(Axis(n, tuple(v)) for n, v in (axes or {}).items()), **kw)

    def with_(self, **changes) -> Study:
        return replace(self, **changes)

    def to_core(self) -> dict:
        """The study as the core takes it (the dict of its fields)."""
        d = asdict(self)
        d["axes"] = list(self.axes)
        return d


def _from_core(d: dict) -> Study:
    axes = tuple(Axis(name, tuple(values), low, high) for name, values, low, high in d.pop("axes"))
    d["points"] = tuple(d["points"])
    d["record"] = tuple(d["record"])
    return Study(axes=axes, **d)


def load_study(path) -> Study:
    """A study from a TOML file (docs/studies.md, "The study file"); StudyError lists every problem."""
    return _from_core(_core.load_study(str(path)))


def study_from_cli(case: str | None = None, sets=(), samples_spec=(), base: Study | None = None, **changes) -> Study:
    """The inline form (``--set NAME=V`` fixed, ``--set NAME=V1,V2`` a grid axis,
    ``--sample NAME=LOW..HIGH`` a sampled axis) added to ``base`` (a study file's, or the default)."""
    fixed, axes = _core.inline(list(sets), list(samples_spec))
    study = base or Study()
    kw = {k: v for k, v in changes.items() if v is not None}
    return study.with_(
        case=case or study.case,
        set={**study.set, **fixed},
        axes=study.axes + tuple(Axis(n, tuple(v), lo, hi) for n, v, lo, hi in axes),
        **kw,
    )


def plan(study: Study, plant=None, controller=None, plant_map=None, assume_no_feedthrough=None):
    """The study planned by the core on its FMUs (``_core.Plan``: runs in study order with
    their ids, and each run's coupled system). Raises StudyError or PlantError, every problem
    named, before any run."""
    plant = fmu_path("plant", plant or study.plant)
    controller = fmu_path("controller", controller or study.controller)
    plant_map = plant_map or study.plant_map
    assume = study.assume_no_feedthrough if assume_no_feedthrough is None else assume_no_feedthrough
    return _core.Plan(
        study.to_core(),
        str(plant),
        str(controller),
        None if plant_map is None else str(plant_map),
        bool(assume),
    )


def describe(study: Study) -> dict:
    """What identifies the study's table beyond its runs (kept with the results, checked on resume)."""
    return json.loads(_core.describe(study.to_core()))


def axis_names(study: Study) -> list[str]:
    """The axis columns of the result table, in study order."""
    return _core.axis_names(study.to_core())


__all__ = ["Axis", "Study", "StudyError", "axis_names", "describe", "load_study", "plan", "study_from_cli"]
