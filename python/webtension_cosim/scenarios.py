"""The paper's cases and one start-up run of them, :class:`Scenario`.

The cases, the connections of the two FMUs, what a start-up records and the reference table
are data of the co-simulation core (``crates/core/data/system.toml``); this module shows them
as Python values. SI throughout; kgf only in names ending in ``_kgf`` and in what people see.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

from . import _core

G = 9.80665  # standard gravity [m/s²]: 1 kgf = G N

_DATA = _core.system_data()

#: Controller values of the cases; "plant.<variable>" is the plant's declared start value.
CASES: dict[str, dict] = {name: dict(values) for name, _title, values in _DATA["cases"]}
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


def to_kgf(newton_value):
    return newton_value / G


def from_kgf(kgf):
    return kgf * G


T_REF_DEFAULT = from_kgf(0.5)  # 4.903325 N


def newton(value) -> float:
    """A tension as newtons: a number is newtons, a string may carry a unit ("0.5 kgf")."""
    return _core.si(value, "N")


def _as_pairs(overrides) -> tuple:
    """Overrides as a hashable, ordered tuple of (name, value) pairs (a dict is fine too)."""
    if isinstance(overrides, Mapping):
        return tuple(overrides.items())
    return tuple(tuple(p) for p in overrides)


@dataclass(frozen=True)
class Scenario:
    """One start-up run: a case, a set point, a communication step and parameter overrides.

    ``t_ref`` is a tension: a bare number is newtons, a string may carry a unit
    (``"0.5 kgf"``). ``plant`` / ``controller`` are overrides by variable name, as a dict or
    (name, value) pairs: SI numbers, or strings with a unit or a factor (``"1 mm"``,
    ``"0.8x"``), resolved by the core as a study's values are (docs/studies.md).
    """

    case: str = "Case4"
    t_ref: float = T_REF_DEFAULT  # N
    step_size: float = 1e-3  # s
    stop_time: float = 10.0  # s
    plant: tuple = ()
    controller: tuple = ()

    def __post_init__(self):
        if self.case not in CASES:
            raise ValueError(f"unknown case {self.case!r}; known: {', '.join(CASES)}")
        object.__setattr__(self, "t_ref", newton(self.t_ref))
        object.__setattr__(self, "plant", _as_pairs(self.plant))
        object.__setattr__(self, "controller", _as_pairs(self.controller))

    @property
    def t_ref_kgf(self) -> float:
        return to_kgf(self.t_ref)

    def with_(self, **changes) -> Scenario:
        return replace(self, **changes)

    def label(self) -> str:
        extra = "".join(
            f", {k}={v:g}" if isinstance(v, float) else f", {k}={v}" for k, v in self.plant + self.controller
        )
        return f"{self.case} at {self.t_ref_kgf:.1f} kgf, h = {self.step_size * 1e3:g} ms{extra}"

    def study(self) -> dict:
        """The scenario as a one-run study (the fields of Study): its overrides are its fixed values."""
        values = {"controller.tension_ref": self.t_ref}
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
