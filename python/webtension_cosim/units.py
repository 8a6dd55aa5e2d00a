"""Quantities with units: what a person types ("0.5 kgf", "4.9 N", "1.2x") to an SI value.

The units are the rows of ``units.toml`` beside this file (one data file, shared with the
Rust master).  A value is resolved against the variable it is for:

- a bare number is SI, in the variable's dimension: ``4.903325`` for a tension is 4.903325 N;
- ``"<number> <unit>"`` (the space is optional) is converted with the unit's factor, and the
  unit must have the variable's dimension (``"0.5 kgf"`` fits a tension, ``"0.5 kgf"`` for a
  voltage is refused, naming both);
- ``"<number>x"`` is a factor on the variable's base value (the case's value, else the FMU's
  start value): ``"1.2x"`` of C_hat = 0.034323275 N.m is 1.2 * 0.034323275;
- an unknown unit is an error naming it, with the units that would fit.

Values then go into the FMU in the unit it declares (``to_declared``), using the FMU's own
``<UnitDefinitions>`` (factor, offset): a plant that declares its tension in kN receives kN.

    >>> from webtension_cosim.units import parse, si_value, TENSION
    >>> si_value(parse("0.5 kgf"), TENSION)
    4.903325
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources

#: The order of the exponents in a dimension tuple (FMI 2.0 <BaseUnit> attributes).
BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")

_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*(.*?)\s*$")


class UnitError(ValueError):
    """A unit that is unknown or does not fit the quantity it is given for."""


@dataclass(frozen=True)
class Unit:
    name: str
    factor: float  # SI value of 1 of this unit
    dims: tuple  # exponents in BASE order
    offset: float = 0.0  # only FMU-declared units may have one (FMI BaseUnit offset)

    def fits(self, other: Unit) -> bool:
        return self.dims == other.dims


@dataclass(frozen=True)
class Quantity:
    """What a person typed, parsed: a number with a unit, a bare number, or a factor ("1.2x")."""

    number: float
    unit: str | None = None
    relative: bool = False
    text: str = ""

    def __str__(self):
        return self.text or (f"{self.number!r}x" if self.relative else f"{self.number!r} {self.unit or ''}".strip())


def dims_of(exponents: dict) -> tuple:
    return tuple(int(exponents.get(b, 0)) for b in BASE)


@cache
def table() -> dict[str, Unit]:
    """Every unit of units.toml by name."""
    data = tomllib.loads(resources.files(__package__).joinpath("units.toml").read_text(encoding="utf-8"))
    if data.get("format") != 1:
        raise UnitError(f"units.toml: unsupported format {data.get('format')!r}")
    return {name: Unit(name, float(row["factor"]), dims_of(row)) for name, row in data["unit"].items()}


def unit(name: str) -> Unit:
    try:
        return table()[name]
    except KeyError:
        raise UnitError(f"unknown unit {name!r} (known: {', '.join(table())})") from None


def units_of_dimension(dims: tuple) -> list[str]:
    return [u.name for u in table().values() if u.dims == dims]


def describe_dims(dims: tuple) -> str:
    parts = [f"{b}^{e}" if e != 1 else b for b, e in zip(BASE, dims) if e]
    return " ".join(parts) or "dimensionless"


def parse(text) -> Quantity:
    """Parse a typed value: a number, ``"<number> <unit>"`` or ``"<number>x"``.

    Numbers (int, float) pass through as bare SI numbers.  Raises ValueError for text that is
    not a number followed by an optional unit.
    """
    if isinstance(text, bool):
        raise ValueError(f"{text!r} is not a number")
    if isinstance(text, int | float):
        return Quantity(float(text), None, False, repr(text))
    s = str(text)
    m = _QUANTITY.match(s)
    if not m:
        raise ValueError(f"{s!r} is not a number with an optional unit (e.g. '0.5 kgf', '4.9 N', '1.2x')")
    number, rest = float(m.group(1)), m.group(2)
    if rest == "x":
        return Quantity(number, None, True, s.strip())
    if rest == "":
        return Quantity(number, None, False, s.strip())
    unit(rest)  # unknown unit: an error naming it
    return Quantity(number, rest, False, s.strip())


def si_value(q: Quantity, expected: Unit | None, base: float | None = None) -> float:
    """The SI value of ``q`` for a variable whose declared unit is ``expected`` (None: no unit).

    ``base`` is the SI base value for a factor ("1.2x"); a factor without a base is an error.
    """
    if q.relative:
        if base is None:
            raise ValueError(f"{q}: a factor needs a base value, and this variable has none")
        return q.number * base
    if q.unit is None:
        return q.number
    u = unit(q.unit)
    if expected is not None and not u.fits(expected):
        fitting = units_of_dimension(expected.dims)
        raise UnitError(
            f"unit {q.unit!r} ({describe_dims(u.dims)}) does not fit {expected.name!r} ({describe_dims(expected.dims)})"
            + (f"; use one of: {', '.join(fitting)}" if fitting else "")
        )
    if expected is None and u.dims != dims_of({}):
        raise UnitError(f"unit {q.unit!r} given for a variable without a unit")
    return q.number * u.factor


def to_declared(value_si: float, declared: Unit | None) -> float:
    """An SI value in the FMU's declared unit (FMI: SI = factor * value + offset)."""
    if declared is None or (declared.factor == 1.0 and declared.offset == 0.0):
        return value_si
    return (value_si - declared.offset) / declared.factor


def from_declared(value: float, declared: Unit | None) -> float:
    if declared is None or (declared.factor == 1.0 and declared.offset == 0.0):
        return value
    return value * declared.factor + declared.offset


G = 9.80665  # m/s², 1 kgf = G newton (the kgf row of units.toml)
TENSION = Unit("N", 1.0, dims_of({"kg": 1, "m": 1, "s": -2}))


def newton(value) -> float:
    """A tension typed by a person ("0.5 kgf", "4.9 N", 4.9) in newtons; a bare number is newtons."""
    q = parse(value)
    if q.relative:
        raise ValueError(f"{q}: a tension set point cannot be a factor here; give N or kgf")
    return si_value(q, TENSION)
