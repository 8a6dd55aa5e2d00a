"""The mapping file: how a third-party plant's variables meet the plant contract.

A TOML file (docs/plant-contract.md, "The mapping file", is the reference; the Rust master
reads the same files)::

    format = 1                                  # optional; 1 is the only format
    [variables]
    tension = "web_force"                       # contract name = the model's name
    omega_u = { name = "unwind_speed" }         # the same, as a table
    u_u = { name = "unwind_cmd", unit = "V" }   # a unit (units.toml) for a model that declares none
    R_u = { name = "r_unwind", factor = 0.001, offset = 0.0 }   # or the conversion itself

This module reads and checks the file's form only (every problem found, each naming the
entry); whether the named variables exist and what their units are is the contract
check's business (contract.py).  Standard library only.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

FORMAT = 1


@dataclass(frozen=True)
class Entry:
    """One ``[variables]`` entry: the contract variable ``contract`` is the model's ``name``.

    ``unit`` (a units.toml name) or ``factor``/``offset`` (SI = factor * value + offset)
    say what the model's value means when its model description declares no unit.
    """

    contract: str
    name: str
    unit: str | None = None
    factor: float | None = None
    offset: float | None = None

    @property
    def conversion(self) -> tuple[float, float] | None:
        """(factor, offset) given in the file, None if the entry gives none."""
        if self.factor is None and self.offset is None:
            return None
        return (1.0 if self.factor is None else self.factor, 0.0 if self.offset is None else self.offset)


@dataclass(frozen=True)
class Mapping:
    source: str  # the file's path, as given (for messages)
    entries: dict  # contract name -> Entry, in file order

    def __getitem__(self, contract: str) -> Entry:
        return self.entries[contract]

    def get(self, contract: str) -> Entry | None:
        return self.entries.get(contract)


class MappingError(ValueError):
    """A mapping file that cannot be used: every problem found, each naming the entry."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


def _number(value) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value)


def parse_mapping(data: dict, source: str, contract_names) -> Mapping:
    """A Mapping from the parsed TOML ``data``; MappingError lists every problem."""
    problems = []
    where = source
    for key in data:
        if key not in ("format", "variables"):
            problems.append(f"{where}: unknown key {key!r} (known: format, [variables])")
    if data.get("format", FORMAT) != FORMAT:
        problems.append(f"{where}: format {data['format']!r}: this version reads format {FORMAT}")
    variables = data.get("variables")
    if variables is None:
        problems.append(f"{where}: no [variables] table")
        variables = {}
    elif not isinstance(variables, dict):
        problems.append(f"{where}: variables must be a table, [variables]")
        variables = {}
    entries = {}
    used = {}
    known = list(contract_names)
    for contract, value in variables.items():
        label = f"{where}: [variables] {contract}"
        if contract not in known:
            import difflib

            close = difflib.get_close_matches(contract, known, n=1, cutoff=0.6)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            problems.append(f"{label}: not a contract variable{hint}; the contract's are: {', '.join(known)}")
            continue
        if isinstance(value, str):
            value = {"name": value}
        if not isinstance(value, dict):
            problems.append(f'{label}: give the model\'s name ("name") or a table {{ name = ..., unit = ... }}')
            continue
        extra = sorted(set(value) - {"name", "unit", "factor", "offset"})
        if extra:
            problems.append(f"{label}: unknown key(s) {', '.join(extra)} (known: name, unit, factor, offset)")
        name = value.get("name")
        if not isinstance(name, str) or not name:
            problems.append(f'{label}: no name (the model\'s variable, e.g. name = "web_force")')
            continue
        unit = value.get("unit")
        if unit is not None and not isinstance(unit, str):
            problems.append(f'{label}: unit must be text, e.g. unit = "kN"')
            unit = None
        if unit is not None:
            from .units import UnitError
            from .units import unit as lookup

            try:
                lookup(unit)
            except UnitError as e:
                problems.append(f"{label}: {e}")
        nums = {}
        for key in ("factor", "offset"):
            if key in value:
                x = _number(value[key])
                if x is None or not math.isfinite(x):
                    problems.append(f"{label}: {key} must be a finite number, got {value[key]!r}")
                else:
                    nums[key] = x
        if nums.get("factor") == 0.0:
            problems.append(f"{label}: factor 0 would lose the value")
        if unit is not None and ("factor" in value or "offset" in value):
            problems.append(f"{label}: give either unit or factor/offset, not both")
        if name in used:
            problems.append(f"{label}: {name!r} is mapped twice (also to {used[name]})")
        used[name] = contract
        entries[contract] = Entry(contract, name, unit, nums.get("factor"), nums.get("offset"))
    if problems:
        raise MappingError(problems)
    return Mapping(source, entries)


def load_mapping(path, contract_names) -> Mapping:
    """The mapping file at ``path``; MappingError for a file that is not one."""
    path = Path(path)
    text = path.read_text(encoding="utf-8")  # FileNotFoundError names the path
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise MappingError([f"{path}: not TOML: {e}"]) from None
    return parse_mapping(data, str(path), contract_names)


__all__ = ["Entry", "Mapping", "MappingError", "load_mapping", "parse_mapping"]
