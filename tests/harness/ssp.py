"""Write dist/WebTensionSystem.ssp: both FMUs, their connections, a parameter set per case (SSP 1.0).

    python -m harness.ssp dist/            (from tests/; standard library only)
    scripts/make-ssp dist/                 (from the repository top)

Layout of the archive::

    SystemStructure.ssd          the system with the Case 4 parameter sets (the default)
    Case1.ssd ... LC.ssd         variants of the same system, one per case (SSP 1.0 allows
                                 further .ssd files in the root as variants)
    resources/WebPlant.fmu
    resources/TensionController.fmu
    resources/<case>_plant.ssv, resources/<case>_controller.ssv

Parameter sets are bound per component (names relative to the component), which
is what libcosim, ecos and OMSimulator read.  Each case's controller set holds
the controller parameters of the case, the set point ``tension_ref`` and the
controller's initial input ``tension_meas`` = t(0); the plant set holds
``tension_0`` from MODEL.md §5.  With those a master that does not pass values
between the FMUs during initialization still starts bumpless.

Connectors: every output of both FMUs, and the inputs that are connected.  An
input left unconnected (``tension_ref``) is not a connector, so that simple
masters (fmpy.ssp) do not overwrite its start value with zero.
"""

from __future__ import annotations

import argparse
import os
import sys
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

from .fmuinfo import read_model_info
from .scenarios import CASES, PLANT_CONTROLLER, Scenario, start_values

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

SSP_NAME = "WebTensionSystem.ssp"
DEFAULT_CASE = "Case4"
COMPONENTS = (("plant", "WebPlant.fmu"), ("controller", "TensionController.fmu"))

# SI base-unit exponents of the units the connectors use (ssc:BaseUnit attributes)
UNITS = {
    "N": {"kg": "1", "m": "1", "s": "-2"},
    "V": {"kg": "1", "m": "2", "s": "-3", "A": "-1"},
    "m": {"m": "1"},
    "m/s": {"m": "1", "s": "-1"},
    "rad": {"rad": "1"},
    "rad/s": {"rad": "1", "s": "-1"},
    "kg.m2": {"kg": "1", "m": "2"},
}


def _q(prefix, tag):
    return f"{{{NS[prefix]}}}{tag}"


def _value_element(parent, prefix, kind, value):
    if kind == "Boolean":
        text = "true" if value else "false"
    elif kind in ("Integer", "Enumeration"):
        text = str(int(value))
    elif kind == "Real":
        text = repr(float(value))
    else:
        text = str(value)
    ET.SubElement(parent, _q(prefix, kind), {"value": text})


def parameter_set_xml(name, values, info) -> bytes:
    """An .ssv ParameterSet with the typed values of ``values`` (names of ``info``'s variables)."""
    root = ET.Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": name})
    params = ET.SubElement(root, _q("ssv", "Parameters"))
    for pname, value in values.items():
        var = info.variables[pname]
        p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": pname})
        _value_element(p, "ssv", var.type, value)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def system_xml(case, infos, connected_inputs) -> bytes:
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {
        "version": "1.0",
        "name": "WebTensionSystem" if case == DEFAULT_CASE else f"WebTensionSystem_{case}",
        "generationTool": "webtension harness.ssp",
    })
    system = ET.SubElement(root, _q("ssd", "System"), {
        "name": "WebTensionSystem",
        "description": f"Unwind/rewind web transport with observer-based tension control ({case})",
    })
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    used_units = set()
    for comp, fmu in COMPONENTS:
        info = infos[comp]
        el = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": comp, "source": f"resources/{fmu}", "type": "application/x-fmu-sharedlibrary"})
        connectors = ET.SubElement(el, _q("ssd", "Connectors"))
        for var in info.variables.values():
            if var.causality == "output" or (var.causality == "input" and (comp, var.name) in connected_inputs):
                c = ET.SubElement(connectors, _q("ssd", "Connector"), {"name": var.name, "kind": var.causality})
                attrs = {}
                if var.type == "Real" and var.unit in UNITS:
                    attrs["unit"] = var.unit
                    used_units.add(var.unit)
                ET.SubElement(c, _q("ssc", var.type), attrs)
        bindings = ET.SubElement(el, _q("ssd", "ParameterBindings"))
        ET.SubElement(bindings, _q("ssd", "ParameterBinding"), {
            "type": "application/x-ssp-parameter-set", "source": f"resources/{case}_{comp}.ssv"})
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for src, dst in PLANT_CONTROLLER:
        se, sc = src.split(".", 1)
        de, dc = dst.split(".", 1)
        ET.SubElement(connections, _q("ssd", "Connection"), {
            "startElement": se, "startConnector": sc, "endElement": de, "endConnector": dc})
    if used_units:
        units = ET.SubElement(root, _q("ssd", "Units"))
        for u in sorted(used_units):
            unit = ET.SubElement(units, _q("ssc", "Unit"), {"name": u})
            ET.SubElement(unit, _q("ssc", "BaseUnit"), UNITS[u])
    exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": "10.0"})
    ann = ET.SubElement(ET.SubElement(exp, _q("ssd", "Annotations")), _q("ssc", "Annotation"),
                        {"type": "com.opensimulationplatform"})
    alg = ET.SubElement(ann, _q("osp", "Algorithm"))
    ET.SubElement(alg, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": "0.001"})
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def case_parameters(case, infos):
    """{component: {name: value}} of ``case`` at the default set point (0.5 kgf)."""
    plant_defaults = {n: v.start for n, v in infos["plant"].variables.items()}
    controller_defaults = {n: v.start for n, v in infos["controller"].variables.items()}
    return start_values(Scenario(case=case), plant_defaults, controller_defaults)


def write_ssp(dist, out=None) -> Path:
    dist = Path(dist)
    out = Path(out) if out else dist / SSP_NAME
    fmus = {comp: dist / fmu for comp, fmu in COMPONENTS}
    for p in fmus.values():
        if not p.exists():
            raise FileNotFoundError(f"{p} is missing (build the FMUs first)")
    infos = {comp: read_model_info(p) for comp, p in fmus.items()}
    connected_inputs = {tuple(dst.split(".", 1)) for _, dst in PLANT_CONTROLLER}
    tmp = out.with_name(f".{out.name}.{os.getpid()}.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", system_xml(DEFAULT_CASE, infos, connected_inputs))
        for case in CASES:
            zf.writestr(f"{case}.ssd", system_xml(case, infos, connected_inputs))
            for comp, values in case_parameters(case, infos).items():
                zf.writestr(f"resources/{case}_{comp}.ssv", parameter_set_xml(case, values, infos[comp]))
        for comp, fmu in COMPONENTS:
            zf.write(fmus[comp], f"resources/{fmu}")
    tmp.replace(out)
    return out


def fmpy_parameter_set(ssp, case):
    """The case's parameter sets as one fmpy ParameterSet for fmpy.ssp.simulate_ssp.

    fmpy's simulate_ssp does not apply the SSD's bindings itself; it takes one
    set with names prefixed by the component.  Values are converted to Python
    types here because fmpy sets a Boolean as ``value != 0.0``, which is true
    for the string "false".
    """
    from fmpy.ssp.ssd import ParameterSet, read_ssv

    combined = ParameterSet(name=case)
    for comp, _ in COMPONENTS:
        ps = read_ssv(str(ssp), resource=f"resources/{case}_{comp}.ssv")
        for p in ps.parameters:
            if p.type == "Boolean":
                p.value = p.value in ("true", "1")
            elif p.type == "Integer":
                p.value = int(p.value)
            else:
                p.value = float(p.value)
            p.name = f"{comp}.{p.name}"
            combined.parameters.append(p)
    return combined


def main(argv=None):
    ap = argparse.ArgumentParser(description="Write WebTensionSystem.ssp from dist/WebPlant.fmu and dist/TensionController.fmu")
    ap.add_argument("dist", nargs="?", default="dist", help="folder with the two FMUs (default dist/)")
    ap.add_argument("-o", "--output", help=f"output file (default <dist>/{SSP_NAME})")
    args = ap.parse_args(argv)
    path = write_ssp(args.dist, args.output)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
