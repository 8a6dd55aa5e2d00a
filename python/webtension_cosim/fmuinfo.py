"""What the core reads of an FMU's model description, for people and plots."""

from __future__ import annotations

from dataclasses import dataclass

from . import _core


@dataclass(frozen=True)
class Variable:
    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    unit: str | None
    start: str | None
    start_si: object
    min: float | None
    max: float | None
    declared_unit: tuple | None  # (name, factor, offset, exponents) of its <Unit>, if any


@dataclass(frozen=True)
class ModelInfo:
    model_name: str
    guid: str
    variables: dict[str, Variable]

    def start(self, name: str):
        """The SI start value of ``name`` (None if it has none)."""
        v = self.variables.get(name)
        return None if v is None else v.start_si

    def defaults(self) -> dict:
        """{name: SI start value} of every variable that has one."""
        return {n: v.start_si for n, v in self.variables.items() if v.start_si is not None}


def model_info(d: dict) -> ModelInfo:
    """A ModelInfo of the core's model_info (or Plan.plant_info) dict."""
    variables = {v["name"]: Variable(**v) for v in d["variables"]}
    return ModelInfo(d["model_name"], d["guid"], variables)


def read_model_info(fmu) -> ModelInfo:
    """The FMU's model description (read from the core's extraction cache)."""
    return model_info(_core.model_info(str(fmu)))


__all__ = ["ModelInfo", "Variable", "model_info", "read_model_info"]
