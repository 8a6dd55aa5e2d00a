"""Write dist/WebTensionSystem.ssp: both FMUs, their connections, a parameter set per case (SSP 1.0).

    webtension-cosim ssp dist/             (or python -m webtension_cosim.ssp dist/; standard library only)
    scripts/make-ssp dist/                 (from the repository top)

Layout of the archive::

    SystemStructure.ssd          the default variant: Case 4 (named WebTensionSystem_Case4)
    Case1.ssd Case2.ssd Case3.ssd LC.ssd Case5.ssd
                                 the other variants, one per case, each named
                                 WebTensionSystem_<case> (SSP 1.0 allows further .ssd files in
                                 the root as variants; tools that load every variant, such as
                                 OMSimulator's, need their names to differ)
    resources/WebPlant.fmu
    resources/TensionController.fmu
    resources/<case>_plant.ssv, resources/<case>_controller.ssv

Parameter sets are bound per component (names relative to the component), which
is what libcosim, ecos and OMSimulator read.  Each case's controller set holds
the controller parameters of the case, the set point ``tension_ref`` and the
controller's initial input ``tension_meas`` = t(0); the plant set holds
``tension_0`` from docs/model.md §5.  With those a master that does not pass values
between the FMUs during initialization still starts bumpless.

Each .ssd carries, beside the OSP annotation that libcosim reads (a fixed-step algorithm,
1 ms), the OpenModelica annotations OMSimulator reads: the system's type from
``ssd:System/ssd:Annotations/ssc:Annotation[@type="org.openmodelica"]/oms:Annotations/
oms:SimulationInformation/oms:FixedStepMaster`` (a weakly coupled system with a fixed-step
master of 1 ms; without it OMSimulator's importer fails with "[NewSystem] internal error"),
and ``oms:SimulationInformation`` in the DefaultExperiment's annotations (the result file).
OMSimulator reads only the first ``ssc:Annotation`` of each ``ssd:Annotations`` and matches
element names with their prefixes, so the OpenModelica annotation comes first and is written
with the ``oms`` prefix.

Connectors: every output of both FMUs, and the inputs that are connected.  An
input left unconnected (``tension_ref``) is not a connector, so that simple
masters (fmpy.ssp) do not overwrite its start value with zero.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .fmuinfo import read_model_info
from .scenarios import CASES, PLANT_CONTROLLER, Scenario
from .simulation import scenario_start_values

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

SSP_NAME = "WebTensionSystem.ssp"
SYSTEM_NAME = "WebTensionSystem"
DEFAULT_CASE = "Case4"
STEP_SIZE = 0.001  # s, the fixed communication step the masters are told to use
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


def variant_file(case: str) -> str:
    """The .ssd of ``case`` in the archive: SystemStructure.ssd for the default case."""
    return "SystemStructure.ssd" if case == DEFAULT_CASE else f"{case}.ssd"


def variant_name(case: str) -> str:
    """The ``name`` of the case's SystemStructureDescription (distinct for every variant)."""
    return f"{SYSTEM_NAME}_{case}"


def _oms_annotation(parent, **simulation_information):
    """ssd:Annotations/ssc:Annotation[org.openmodelica]/oms:Annotations/oms:SimulationInformation."""
    ann = ET.SubElement(parent, _q("ssc", "Annotation"), {"type": "org.openmodelica"})
    info = ET.SubElement(
        ET.SubElement(ann, _q("oms", "Annotations")), _q("oms", "SimulationInformation"), simulation_information
    )
    return info


def system_xml(case, infos, connected_inputs) -> bytes:
    root = ET.Element(
        _q("ssd", "SystemStructureDescription"),
        {
            "version": "1.0",
            "name": variant_name(case),
            "generationTool": "webtension-cosim (webtension_cosim.ssp)",
        },
    )
    system = ET.SubElement(
        root,
        _q("ssd", "System"),
        {
            "name": "WebTensionSystem",
            "description": f"Unwind/rewind web transport with observer-based tension control ({case})",
        },
    )
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    used_units = set()
    for comp, fmu in COMPONENTS:
        info = infos[comp]
        el = ET.SubElement(
            elements,
            _q("ssd", "Component"),
            {"name": comp, "source": f"resources/{fmu}", "type": "application/x-fmu-sharedlibrary"},
        )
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
        ET.SubElement(
            bindings,
            _q("ssd", "ParameterBinding"),
            {"type": "application/x-ssp-parameter-set", "source": f"resources/{case}_{comp}.ssv"},
        )
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for src, dst in PLANT_CONTROLLER:
        se, sc = src.split(".", 1)
        de, dc = dst.split(".", 1)
        ET.SubElement(
            connections,
            _q("ssd", "Connection"),
            {"startElement": se, "startConnector": sc, "endElement": de, "endConnector": dc},
        )
    if used_units:
        units = ET.SubElement(root, _q("ssd", "Units"))
        for u in sorted(used_units):
            unit = ET.SubElement(units, _q("ssc", "Unit"), {"name": u})
            ET.SubElement(unit, _q("ssc", "BaseUnit"), UNITS[u])
    # OMSimulator: a weakly coupled (co-simulation) system with a fixed-step master
    sys_info = _oms_annotation(ET.SubElement(system, _q("ssd", "Annotations")))
    # relativeTolerance: without it OMSimulator's API (not its CLI) calls fmi2SetupExperiment with a
    # defined tolerance of 0
    ET.SubElement(
        sys_info,
        _q("oms", "FixedStepMaster"),
        {"description": "oms-ma", "stepSize": repr(STEP_SIZE), "relativeTolerance": "0.0001"},
    )
    exp = ET.SubElement(root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": "10.0"})
    exp_ann = ET.SubElement(exp, _q("ssd", "Annotations"))
    # bufferSize: OMSimulator (3.0) reads a missing one as 0, allocates an empty result buffer and
    # writes past its end (a crash of `OMSimulator WebTensionSystem.ssp`); 1 is its API's default
    _oms_annotation(exp_ann, resultFile=f"{variant_name(case)}_res.mat", loggingInterval="0", bufferSize="1")
    ann = ET.SubElement(exp_ann, _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    alg = ET.SubElement(ann, _q("osp", "Algorithm"))
    ET.SubElement(alg, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": repr(STEP_SIZE)})
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def case_parameters(case, fmus):
    """{component: {name: value}} of ``case`` at the default set point (0.5 kgf), as the core
    plans them."""
    # (the start values do not depend on how the plant's outputs depend on its inputs)
    return scenario_start_values(
        Scenario(case=case), fmus["plant"], fmus["controller"], as_fmus=True, assume_no_feedthrough=True
    )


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
    stamp = _zip_date()

    def put(name, data):
        # fixed order, time and permissions: the same FMUs give a byte-identical SSP
        info = zipfile.ZipInfo(name, date_time=stamp)
        info.compress_type = zipfile.ZIP_DEFLATED
        info.external_attr = 0o644 << 16
        zf.writestr(info, data, compresslevel=9)

    with zipfile.ZipFile(tmp, "w") as zf:
        for case in CASES:
            put(variant_file(case), system_xml(case, infos, connected_inputs))
            for comp, values in case_parameters(case, fmus).items():
                put(f"resources/{case}_{comp}.ssv", parameter_set_xml(case, values, infos[comp]))
        for comp, fmu in COMPONENTS:
            put(f"resources/{fmu}", fmus[comp].read_bytes())
    tmp.replace(out)
    return out


def _zip_date():
    """The zip entries' date: SOURCE_DATE_EPOCH (build-fmu sets it to the commit's time), else
    1980-01-01, the earliest a zip can hold."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if not epoch:
        return (1980, 1, 1, 0, 0, 0)
    t = time.gmtime(max(int(epoch), 315532800))
    return (t.tm_year, t.tm_mon, t.tm_mday, t.tm_hour, t.tm_min, t.tm_sec)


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
    ap = argparse.ArgumentParser(
        prog="webtension-cosim ssp",
        description="Write WebTensionSystem.ssp from dist/WebPlant.fmu and dist/TensionController.fmu",
    )
    ap.add_argument("dist", nargs="?", default="dist", help="folder with the two FMUs (default dist/)")
    ap.add_argument("-o", "--output", help=f"output file (default <dist>/{SSP_NAME})")
    args = ap.parse_args(argv)
    path = write_ssp(args.dist, args.output)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
