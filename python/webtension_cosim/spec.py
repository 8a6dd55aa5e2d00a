"""Batch studies as Python values: :class:`Study` and :class:`Axis` (docs/studies.md).

A study is data; the co-simulation core reads study files, checks a study, plans its runs
and gives them their ids (``_core.Plan``). This module holds the dataclasses people build
studies with and hands them to the core.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

from . import _core
from .errors import StudyError
from .fmus import fmu_path

if TYPE_CHECKING:
    from _typeshed import StrPath

    from ._core import Raw, StudyDict


@dataclass(frozen=True)
class Axis:
    """One swept variable: ``values`` (a grid axis) or ``low``/``high`` (a sampled axis).

    Values are what a person typed: numbers (SI), ``"0.5 kgf"``, ``"1.2x"``, ``True``
    (docs/studies.md, "Values and units"); the core resolves them when the study is planned.

    Parameters
    ----------
    name : str
        The variable, ``<instance>.<variable>`` (``"controller.C_hat"``).
    values : tuple, default ()
        A grid axis's values, in order.
    low, high : float, str or None, default None
        A sampled axis's bounds (``low`` below ``high``; a Real variable only): its values are
        drawn between them, ``samples`` of them by the study's ``method``.

    Examples
    --------
    >>> Axis("controller.C_hat", ("0.8x", "1.0x", "1.2x")).sampled
    False
    >>> Axis("plant.b_u", low="0.8x", high="1.2x").sampled
    True
    """

    name: str
    values: tuple[Raw, ...] = ()
    low: Raw | None = None
    high: Raw | None = None

    @property
    def sampled(self) -> bool:
        """Whether the axis is a sampled one (it has bounds), not a grid axis."""
        return self.low is not None


@dataclass(frozen=True)
class Study:
    """A study (docs/studies.md): a case, axes, points, fixed values, sampling, the time grid, what to keep, the FMUs.

    A study is data, the fields of a study file (docs/studies.md, "The study file"): nothing
    is checked until it is planned on its FMUs (:func:`~webtension_cosim.sweep`, or
    ``webtension_cosim.spec.plan``), which raises StudyError with every problem. Its runs are
    ``points x grid x samples``, in that order. The times and the band are SI numbers here
    (a study file's ``"10 s"`` becomes 10.0).

    Parameters
    ----------
    case : str, default "Case4"
        The base scenario, a key of ``CASES``: its controller values.
    axes : tuple of Axis, default ()
        The swept variables, in order: grid axes combine as a product (the last varying
        fastest), sampled axes are sampled together.
    points : tuple of dict, default ()
        Explicit points, ``({name: value}, ...)``, combined with the grid; every point names
        the same variables.
    set : dict, default {}
        Fixed values of every run, ``{name: value}`` (they win over the ``.ssv`` files).
    ssv : dict, default {}
        ``{instance: path of an SSP 1.0 .ssv parameter set}``, applied to every run.
    samples : int, default 0
        Number of samples of the sampled axes.
    method : {"lhs", "mc"}, default "lhs"
        How the sampled axes are sampled: "lhs" (Latin hypercube) or "mc" (Monte Carlo).
    seed : int, default 0
        The seed of the sampling's SplitMix64 random numbers (an unsigned 64-bit integer).
    stop_time : float, default 10.0
        The end of every run [s]: a whole number of steps.
    step_size : float, default 1e-3
        The communication step [s].
    record : tuple of str, default ()
        Trajectories to keep per run (``"<instance>.<variable>"``); () keeps none.
    settle_band : float, default 0.3
        The band of the settling times [N].
    name : str, default "study"
        The study's name, shown in the summary.
    plant, controller : str, optional
        FMU paths (None: by the rule of :mod:`webtension_cosim.fmus`).
    plant_map : str, optional
        The plant's mapping file (docs/plant-contract.md), if it needs one.
    assume_no_feedthrough : bool, default False
        Take the plant's outputs as free of its inputs.

    Examples
    --------
    >>> s = Study(axes=(Axis("controller.C_hat", ("0.8x", "1.2x")),), stop_time=5.0)
    >>> s.case, s.step_size, s.axes[0].values
    ('Case4', 0.001, ('0.8x', '1.2x'))
    """

    case: str = "Case4"
    axes: tuple[Axis, ...] = ()  # Axis, in order: grid axes combine as a product, sampled axes are sampled together
    points: tuple[dict[str, Raw], ...] = ()  # explicit points: ({name: value}, ...), combined with the grid
    set: dict[str, Raw] = field(default_factory=dict)  # fixed values of every run {name: value}
    ssv: dict[str, str] = field(default_factory=dict)  # {instance: path of an .ssv parameter set}
    samples: int = 0  # number of samples of the sampled axes
    method: str = "lhs"  # "lhs" (Latin hypercube) or "mc" (Monte Carlo)
    seed: int = 0
    stop_time: float = 10.0  # s
    step_size: float = 1e-3  # s
    record: tuple[str, ...] = ()  # trajectories to keep per run ("<instance>.<variable>"); () = none
    settle_band: float = 0.3  # N, the band of the settling times
    name: str = "study"
    plant: str | None = None  # FMU paths (None: by the rule of fmus.py)
    controller: str | None = None
    plant_map: str | None = None  # the plant's mapping file (docs/plant-contract.md), if it needs one
    assume_no_feedthrough: bool = False  # take the plant's outputs as free of its inputs

    @classmethod
    def grid(cls, case: str = "Case4", axes: Mapping[str, Iterable[Raw]] | None = None, **kw: Any) -> Study:
        """A grid study: ``{"controller.C_hat": ["0.8x", "1.2x"], ...}`` (a product over the axes).

        Parameters
        ----------
        case : str, default "Case4"
            The base scenario.
        axes : mapping of str to iterable, optional
            ``{name: values}``: one grid axis per entry, in order (the last varies fastest).
        **kw
            Other fields of the study (``stop_time=5.0``, ``record=("plant.tension",)``, ...).

        Returns
        -------
        Study
            The study, with one :class:`Axis` per entry of ``axes``.

        Examples
        --------
        >>> s = Study.grid("Case4", {"controller.C_hat": ["0.8x", "1.2x"]}, stop_time=5.0)
        >>> s.axes
        (Axis(name='controller.C_hat', values=('0.8x', '1.2x'), low=None, high=None),)
        >>> s.stop_time
        5.0
        """
        return cls(case=case, axes=tuple(Axis(n, tuple(v)) for n, v in (axes or {}).items()), **kw)

    def with_(self, **changes: Any) -> Study:
        """A copy with some fields changed (:func:`dataclasses.replace`).

        Parameters
        ----------
        **changes
            Fields and their new values (TypeError for an unknown field).

        Returns
        -------
        Study
            The new study; this one is unchanged.

        Examples
        --------
        >>> Study(name="a").with_(name="b", samples=8).samples
        8
        """
        return replace(self, **changes)

    def to_core(self) -> dict[str, Any]:
        """The study as the core takes it (the dict of its fields).

        Returns
        -------
        dict
            Every field by name (a study dict, the fields of a study file), ``axes`` as a list
            of :class:`Axis`.

        Examples
        --------
        >>> d = Study(stop_time=5.0).to_core()
        >>> d["case"], d["stop_time"], d["axes"]
        ('Case4', 5.0, [])
        """
        d = asdict(self)
        d["axes"] = list(self.axes)
        return d


def _from_core(d: StudyDict) -> Study:
    axes = tuple(Axis(name, tuple(values), low, high) for name, values, low, high in d.pop("axes"))
    d["points"] = tuple(d["points"])
    d["record"] = tuple(d["record"])
    return Study(axes=axes, **d)


def load_study(path: StrPath) -> Study:
    """A study from a TOML file (docs/studies.md, "The study file").

    Values are kept as typed (``"0.5 kgf"``, ``"1.2x"``) except the times and the band, which
    become SI numbers; relative FMU paths resolve against the file's folder. The FMUs are not
    read here: the study is checked on them when it is planned (:func:`~webtension_cosim.sweep`).

    Parameters
    ----------
    path : str or os.PathLike
        The study file.

    Returns
    -------
    Study
        The study; its ``name`` is the file's stem unless ``[study] name`` says otherwise.

    Raises
    ------
    StudyError
        Lists every problem: a file that cannot be read or is not TOML, an unknown table or
        key, a value of the wrong kind.

    Examples
    --------
    The worked example of docs/studies.md, from the repository's top folder:

    >>> s = load_study("docs/examples/example.toml")
    >>> s.name, s.samples, s.seed, [a.name for a in s.axes]
    ('example', 2, 7, ['controller.tension_ref', 'plant.C_u'])
    >>> s.axes[1]
    Axis(name='plant.C_u', values=(), low='30 mN.m', high='40 mN.m')
    """
    return _from_core(_core.load_study(str(path)))


def study_from_cli(
    case: str | None = None,
    sets: Sequence[str] = (),
    samples_spec: Sequence[str] = (),
    base: Study | None = None,
    **changes: Any,
) -> Study:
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


def plan(
    study: Study,
    plant: StrPath | None = None,
    controller: StrPath | None = None,
    plant_map: StrPath | None = None,
    assume_no_feedthrough: bool | None = None,
) -> _core.Plan:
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


def describe(study: Study) -> dict[str, Any]:
    """What identifies the study's table beyond its runs (kept with the results, checked on resume)."""
    return json.loads(_core.describe(study.to_core()))


def axis_names(study: Study) -> list[str]:
    """The axis columns of the result table, in study order."""
    return _core.axis_names(study.to_core())


__all__ = ["Axis", "Study", "StudyError", "axis_names", "describe", "load_study", "plan", "study_from_cli"]
