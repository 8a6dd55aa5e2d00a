"""The paper's cases and one start-up run of them, :class:`Scenario`.

The cases, the connections of the two FMUs, what a start-up records and the reference table
are data of the co-simulation core (``crates/core/data/system.toml``); this module shows them
as Python values. SI throughout; kgf only in names ending in ``_kgf`` and in what people see.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, TypeAlias, TypeVar, cast

from . import _core

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from ._core import Raw

    #: Overrides by variable name: a dict, or (name, value) pairs.
    Overrides: TypeAlias = Mapping[str, Raw] | Iterable[tuple[str, Raw]]

#: A tension: a number, or an array of them (the column of a result).
_Tension = TypeVar("_Tension", float, "NDArray[np.float64]")

G = 9.80665  # standard gravity [m/s²]: 1 kgf = G N

_DATA = _core.system_data()

#: Controller values of the cases; "plant.<variable>" is the plant's declared start value.
CASES: dict[str, dict[str, Raw]] = {name: dict(values) for name, _title, values in _DATA["cases"]}
CASE_TITLES: dict[str, str] = {name: title for name, title, _ in _DATA["cases"]}
#: docs/interface.md "Coupling and timing": (source output, destination input).
PLANT_CONTROLLER: tuple[tuple[str, str], ...] = tuple(tuple(c) for c in _DATA["connections"])
#: What a start-up run records.
RECORD: tuple[str, ...] = tuple(_DATA["record"])
#: The interface every plant must offer: the outputs the controller reads.
PLANT_MINIMUM: tuple[str, ...] = tuple(src for src, _ in PLANT_CONTROLLER if src.startswith("plant."))
#: The paper's set points [kgf].
T_REF_KGF: tuple[float, ...] = tuple(_DATA["set_points_kgf"])
#: docs/model.md §5.4: the reference table, tension in kgf at t_ref = 0.5 kgf.
REFERENCE_TIMES: tuple[float, ...] = tuple(_DATA["reference"]["times"])
REFERENCE_KGF: dict[str, tuple[float, ...]] = {k: tuple(v) for k, v in _DATA["reference"]["kgf"].items()}
REFERENCE_TOLERANCE_KGF: float = _DATA["reference"]["tolerance_kgf"]
LOAD_CELL: int = _DATA["load_cell_feedback"]


def to_kgf(newton_value: _Tension) -> _Tension:
    """A tension in kgf, the display unit, from newtons.

    Parameters
    ----------
    newton_value : float or numpy.ndarray
        A tension [N], or an array of them (a result's column).

    Returns
    -------
    float or numpy.ndarray
        The same in kgf: ``newton_value / G`` with standard gravity G = 9.80665 m/s²
        (1 kgf = G N), of the same shape.

    Examples
    --------
    >>> to_kgf(9.80665)
    1.0
    >>> to_kgf(4.903325)
    0.5
    """
    return newton_value / G


def from_kgf(kgf: _Tension) -> _Tension:
    """A tension in newtons from kgf, the display unit.

    Parameters
    ----------
    kgf : float or numpy.ndarray
        A tension [kgf], or an array of them.

    Returns
    -------
    float or numpy.ndarray
        The same in newtons [N]: ``kgf * G`` with standard gravity G = 9.80665 m/s², of the
        same shape.

    Examples
    --------
    >>> from_kgf(0.5)
    4.903325
    >>> from_kgf(1.0) == 9.80665
    True
    """
    return kgf * G


T_REF_DEFAULT = from_kgf(0.5)  # 4.903325 N


def newton(value: Raw) -> float:
    """A tension as newtons: a number is newtons, a string may carry a unit ("0.5 kgf")."""
    return _core.si(value, "N")


def _as_pairs(overrides: Overrides) -> tuple[tuple[str, Raw], ...]:
    """Overrides as a hashable, ordered tuple of (name, value) pairs (a dict is fine too)."""
    if isinstance(overrides, Mapping):
        return tuple(overrides.items())
    return tuple(cast("tuple[str, Raw]", tuple(p)) for p in overrides)


@dataclass(frozen=True)
class Scenario:
    """One start-up run: a case, a set point, a communication step and parameter overrides.

    The run is the paper's start-up with the case's controller values, from t = 0 to
    ``stop_time`` (docs/studies.md, "What a run does"); :func:`~webtension_cosim.simulate`
    runs it. A scenario is frozen and hashable; :meth:`with_` gives a changed copy.

    Parameters
    ----------
    case : str, default "Case4"
        The paper's case, a key of ``CASES``: "Case1", "Case2", "Case3", "Case4", "LC" or
        "Case5".
    t_ref : float or str, default 4.903325
        The tension set point [N]: a bare number is newtons, a string may carry a unit
        (``"0.5 kgf"``). Kept as newtons (the default is 0.5 kgf).
    step_size : float, default 1e-3
        The communication step [s]. It need not divide ``stop_time``: the last step is then
        shorter.
    stop_time : float, default 10.0
        The end of the run [s].
    plant : mapping or iterable of (str, value) pairs, default ()
        Overrides of the plant's variables by variable name, as a dict or (name, value) pairs:
        SI numbers, or strings with a unit or a factor (``"1 mm"``, ``"0.8x"``), resolved by
        the core as a study's values are (docs/studies.md). Kept as a tuple of pairs.
    controller : mapping or iterable of (str, value) pairs, default ()
        Overrides of the controller's variables, in the same forms.

    Raises
    ------
    ValueError
        For a case that is not one of ``CASES``.
    UnitError
        For a ``t_ref`` that is not a tension (an unknown unit, one that does not fit N, no
        number). The overrides are checked when the scenario is planned (StudyError).

    Examples
    --------
    >>> s = Scenario("Case4", t_ref="0.5 kgf", plant={"e_u": "1 mm"})
    >>> s.t_ref
    4.903325
    >>> s.plant
    (('e_u', '1 mm'),)
    """

    case: str = "Case4"
    t_ref: float = T_REF_DEFAULT  # N
    step_size: float = 1e-3  # s
    stop_time: float = 10.0  # s
    plant: tuple[tuple[str, Raw], ...] = ()
    controller: tuple[tuple[str, Raw], ...] = ()

    if TYPE_CHECKING:
        # what the constructor takes (__post_init__ turns t_ref into newtons, the overrides into pairs)
        def __init__(
            self,
            case: str = "Case4",
            t_ref: float | str = T_REF_DEFAULT,
            step_size: float = 1e-3,
            stop_time: float = 10.0,
            plant: Overrides = (),
            controller: Overrides = (),
        ) -> None: ...

    def __post_init__(self) -> None:
        if self.case not in CASES:
            raise ValueError(f"unknown case {self.case!r}; known: {', '.join(CASES)}")
        object.__setattr__(self, "t_ref", newton(self.t_ref))
        object.__setattr__(self, "plant", _as_pairs(self.plant))
        object.__setattr__(self, "controller", _as_pairs(self.controller))

    @property
    def t_ref_kgf(self) -> float:
        """The set point in kgf, the display unit (``t_ref / G``).

        Examples
        --------
        >>> Scenario(t_ref=4.903325).t_ref_kgf
        0.5
        """
        return to_kgf(self.t_ref)

    def with_(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (:func:`dataclasses.replace`).

        Parameters
        ----------
        **changes
            Fields and their new values, in the forms the constructor takes
            (``t_ref="0.3 kgf"``, ``plant={"e_u": "1 mm"}``).

        Returns
        -------
        Scenario
            The new scenario; this one is unchanged.

        Raises
        ------
        ValueError
            For an unknown case (TypeError for an unknown field).
        UnitError
            For a ``t_ref`` that is not a tension.

        Examples
        --------
        >>> Scenario("Case4").with_(case="LC", t_ref="0.3 kgf").label()
        'LC at 0.3 kgf, h = 1 ms'
        """
        return replace(self, **changes)

    def label(self) -> str:
        """The scenario for people, on one line: case, set point [kgf], step [ms], overrides.

        Returns
        -------
        str
            For example ``"Case4 at 0.5 kgf, h = 1 ms, e_u=0.001"``; a float override is
            written with ``:g``, any other value as it is.

        Examples
        --------
        >>> Scenario("Case4", step_size=5e-4, plant={"e_u": 1e-3}).label()
        'Case4 at 0.5 kgf, h = 0.5 ms, e_u=0.001'
        """
        extra = "".join(
            f", {k}={v:g}" if isinstance(v, float) else f", {k}={v}" for k, v in self.plant + self.controller
        )
        return f"{self.case} at {self.t_ref_kgf:.1f} kgf, h = {self.step_size * 1e3:g} ms{extra}"

    def study(self) -> dict[str, Any]:
        """The scenario as a one-run study (the fields of Study): its overrides are its fixed values.

        Returns
        -------
        dict
            ``case``, ``set`` (``controller.tension_ref`` [N], then ``plant.<name>`` and
            ``controller.<name>`` for the overrides), ``stop_time`` [s] and ``step_size`` [s]:
            a study dict as the core's ``Plan`` takes it.

        Examples
        --------
        >>> Scenario("Case4", plant={"e_u": "1 mm"}).study()  # doctest: +NORMALIZE_WHITESPACE
        {'case': 'Case4', 'set': {'controller.tension_ref': 4.903325, 'plant.e_u': '1 mm'},
         'stop_time': 10.0, 'step_size': 0.001}
        """
        values: dict[str, Raw] = {"controller.tension_ref": self.t_ref}
        values |= {f"plant.{k}": v for k, v in self.plant}
        values |= {f"controller.{k}": v for k, v in self.controller}
        return {"case": self.case, "set": values, "stop_time": self.stop_time, "step_size": self.step_size}


def all_cases(t_ref: float = T_REF_DEFAULT, step_size: float = 1e-3) -> list[Scenario]:
    return [Scenario(case=c, t_ref=t_ref, step_size=step_size) for c in CASES]


#: The eccentricity scenario: Case 4 with an eccentric unwind roll (docs/model.md §1, (32)).
#: W_u is the weight of a full 70 mm roll of web (rho * g * pi * w * (R_u0^2 - R_core^2)) plus
#: an assumed 1 kg hub; e_u = 1 mm. Values are assumptions of the scenario, not model defaults.
ECCENTRIC_W_U = 1390.0 * G * 3.141592653589793 * 0.01775 * (0.035**2 - 0.0125**2) + 1.0 * G
ECCENTRIC = Scenario(case="Case4", plant=(("W_u", ECCENTRIC_W_U), ("e_u", 1e-3)))
