"""Read what the package needs from an FMU's modelDescription.xml (standard library only).

ssp.py uses this so that writing the .ssp needs nothing beyond Python itself; the batch
layer uses it to validate a study (names, causality, min/max, units) before any run.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

from .units import Unit, dims_of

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
    min: float | int | None = None
    max: float | int | None = None
    display_unit: str | None = None


@dataclass(frozen=True)
class ModelInfo:
    model_name: str
    model_identifier: str
    guid: str
    variables: dict  # name -> Variable
    units: dict = field(default_factory=dict)  # unit name -> units.Unit, from <UnitDefinitions>
    can_get_set_state: bool = False
    fmi_version: str = "2.0"
    generation_tool: str | None = None
    needs_execution_tool: bool = False
    can_vary_step: bool = True  # canHandleVariableCommunicationStepSize
    #: ModelStructure <Outputs>: output name -> names of the variables it depends on directly,
    #: or None when the <Unknown> has no ``dependencies`` attribute (FMI 2.0: depends on every
    #: input).  An output missing from <Outputs> is missing here too.
    output_dependencies: dict = field(default_factory=dict)

    def start(self, name: str):
        try:
            return self.variables[name].start
        except KeyError:
            raise KeyError(f"{self.model_name} has no variable {name!r}") from None

    def defaults(self) -> dict:
        """{name: start value} of every variable that has one."""
        return {n: v.start for n, v in self.variables.items() if v.start is not None}

    def declared_unit(self, name: str) -> Unit | None:
        """The variable's unit as the FMU defines it (its <UnitDefinitions>), None if it has none.

        A unit named by the variable but not defined in the model description is looked up
        in units.toml; if it is in neither, UnitError names it.
        """
        from .units import UnitError, table

        u = self.variables[name].unit
        if u is None:
            return None
        if u in self.units:
            return self.units[u]
        if u in table():
            return table()[u]
        raise UnitError(f"{self.model_name}.{name}: unit {u!r} is not defined in the model description")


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


def _unit_definitions(root) -> dict:
    units = {}
    ud = root.find("UnitDefinitions")
    if ud is None:
        return units
    for u in ud.findall("Unit"):
        bu = u.find("BaseUnit")
        attrs = dict(bu.attrib) if bu is not None else {}
        units[u.get("name")] = Unit(
            u.get("name"),
            float(attrs.pop("factor", 1.0)),
            dims_of({k: v for k, v in attrs.items() if k != "offset"}),
            float(attrs.get("offset", 0.0)),
        )
    return units


def parse_model_description(xml: bytes) -> ModelInfo:
    root = ET.fromstring(xml)
    cs = root.find("CoSimulation")
    if cs is None:
        raise ValueError("not a Co-Simulation FMU (no <CoSimulation>)")
    types = {}
    td = root.find("TypeDefinitions")
    if td is not None:
        for st in td.findall("SimpleType"):
            el = next((st.find(t) for t in TYPES if st.find(t) is not None), None)
            if el is not None:
                types[st.get("name")] = el.attrib
    variables = {}
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        kind = next(t for t in TYPES if sv.find(t) is not None)
        el = sv.find(kind)
        attrs = dict(types.get(el.get("declaredType"), {}))
        attrs.update(el.attrib)
        variables[sv.get("name")] = Variable(
            name=sv.get("name"),
            value_reference=int(sv.get("valueReference")),
            type=kind,
            causality=sv.get("causality", "local"),
            variability=sv.get("variability", "continuous"),
            start=_typed(kind, attrs.get("start")),
            unit=attrs.get("unit"),
            description=sv.get("description"),
            min=_typed(kind, attrs.get("min")) if kind in ("Real", "Integer", "Enumeration") else None,
            max=_typed(kind, attrs.get("max")) if kind in ("Real", "Integer", "Enumeration") else None,
            display_unit=attrs.get("displayUnit"),
        )
    order = [sv.get("name") for sv in root.find("ModelVariables").findall("ScalarVariable")]
    deps = {}
    outputs = root.find("ModelStructure/Outputs")
    for u in outputs.findall("Unknown") if outputs is not None else ():
        text = u.get("dependencies")
        names = None if text is None else tuple(order[int(i) - 1] for i in text.split())
        deps[order[int(u.get("index")) - 1]] = names
    flag = {"true": True, "1": True}
    return ModelInfo(
        model_name=root.get("modelName"),
        model_identifier=cs.get("modelIdentifier"),
        guid=root.get("guid"),
        variables=variables,
        units=_unit_definitions(root),
        can_get_set_state=cs.get("canGetAndSetFMUstate") in ("true", "1"),
        fmi_version=root.get("fmiVersion"),
        generation_tool=root.get("generationTool"),
        needs_execution_tool=flag.get(cs.get("needsExecutionTool"), False),
        can_vary_step=flag.get(cs.get("canHandleVariableCommunicationStepSize"), False),
        output_dependencies=deps,
    )


@lru_cache(maxsize=32)
def _read_cached(path: str, mtime_ns: int, size: int) -> ModelInfo:
    with zipfile.ZipFile(path) as zf:
        return parse_model_description(zf.read("modelDescription.xml"))


def read_model_info(fmu_path) -> ModelInfo:
    """The model description of ``fmu_path`` (re-read when the file changes)."""
    p = Path(fmu_path)
    st = p.stat()
    try:
        return _read_cached(str(p.resolve()), st.st_mtime_ns, st.st_size)
    except ValueError as e:
        raise ValueError(f"{fmu_path}: {e}") from None
