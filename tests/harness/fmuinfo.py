"""Read what the harness needs from an FMU's modelDescription.xml (standard library only).

ssp.py uses this so that writing the .ssp needs nothing beyond Python itself.
"""

from __future__ import annotations

import zipfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass

TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")


@dataclass(frozen=True)
class Variable:
    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    start: object
    unit: str | None
    description: str | None


@dataclass(frozen=True)
class ModelInfo:
    model_name: str
    model_identifier: str
    guid: str
    variables: dict  # name -> Variable

    def start(self, name: str):
        try:
            return self.variables[name].start
        except KeyError:
            raise KeyError(f"{self.model_name} has no variable {name!r}") from None


def _typed(kind: str, text: str | None):
    if text is None:
        return None
    if kind == "Real":
        return float(text)
    if kind in ("Integer", "Enumeration"):
        return int(text)
    if kind == "Boolean":
        return text.strip() in ("true", "1")
    return text


def read_model_info(fmu_path) -> ModelInfo:
    with zipfile.ZipFile(fmu_path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    cs = root.find("CoSimulation")
    if cs is None:
        raise ValueError(f"{fmu_path} is not a Co-Simulation FMU")
    variables = {}
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        kind = next(t for t in TYPES if sv.find(t) is not None)
        el = sv.find(kind)
        variables[sv.get("name")] = Variable(
            name=sv.get("name"),
            value_reference=int(sv.get("valueReference")),
            type=kind,
            causality=sv.get("causality", "local"),
            variability=sv.get("variability", "continuous"),
            start=_typed(kind, el.get("start")),
            unit=el.get("unit"),
            description=sv.get("description"),
        )
    return ModelInfo(
        model_name=root.get("modelName"),
        model_identifier=cs.get("modelIdentifier"),
        guid=root.get("guid"),
        variables=variables,
    )
