"""Values with units (docs/studies.md, "Values and units"): the core's unit table and rules.

si("0.5 kgf", "N")          # 4.903325
si("30 mN.m", "N.m")        # 0.03
si("1.2x", "N", base=4.9)   # 5.88
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from . import _core
from .errors import UnitError

if TYPE_CHECKING:
    from ._core import Raw

G = 9.80665  # standard gravity [m/s²]: 1 kgf = G N

_BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def si(value: Raw, unit: str | None = None, base: float | None = None) -> float:
    """The SI value of ``value``: a number is SI already; a string is a number with a unit of
    the table ("0.5 kgf"), which must fit ``unit``, or a factor ("1.2x") of ``base``.
    Raises UnitError naming the value."""
    return _core.si(value, unit, base)


def table() -> dict[str, tuple[float, float, tuple[int, ...]]]:
    """{unit: (factor, offset, base-unit exponents kg m s A K mol cd rad)}: SI = factor * x + offset."""
    return {name: (factor, offset, tuple(dims)) for name, factor, offset, dims in _core.units_table()}


def describe_dims(dims: Sequence[int]) -> str:
    """Base-unit exponents as a person reads them: "kg m s^-2"."""
    parts = [b if e == 1 else f"{b}^{e}" for b, e in zip(_BASE, dims) if e]
    return " ".join(parts) or "1"


def newton(value: Raw) -> float:
    """A tension in newtons (a number, or a string with a force unit)."""
    return si(value, "N")


__all__ = ["G", "UnitError", "describe_dims", "newton", "si", "table"]
