"""dist/WebTensionSystem.ssp: SSP 1.0, both FMUs under resources/, the connections, a parameter set per case."""

import zipfile
from pathlib import Path

import pytest
from fmpy.ssp.ssd import read_ssd, read_ssv, validate_tree
from lxml import etree

from webtension_cosim.fmuinfo import read_model_info
from webtension_cosim.scenarios import CASES, PLANT_CONTROLLER, Scenario
from webtension_cosim.simulation import scenario_start_values
from webtension_cosim.ssp import COMPONENTS, DEFAULT_CASE, variant_file, variant_name


@pytest.fixture(scope="module")
def archive(ssp_file):
    with zipfile.ZipFile(ssp_file) as zf:
        return {name: zf.read(name) for name in zf.namelist()}


def test_contents(archive, fmus):
    assert "SystemStructure.ssd" in archive
    for (_, fmu), path in zip(COMPONENTS, fmus):
        assert archive[f"resources/{fmu}"] == Path(path).read_bytes(), f"{fmu} in the SSP is not dist/{fmu}"
    ssds = sorted(n for n in archive if n.endswith(".ssd"))
    assert ssds == sorted(variant_file(c) for c in CASES), "one .ssd per case, the default one of them"
    for case in CASES:
        for comp, _ in COMPONENTS:
            assert f"resources/{case}_{comp}.ssv" in archive


def test_validates_against_ssp_1_0_schema(archive, ssp_file):
    ssd = read_ssd(ssp_file, validate=True)  # SystemStructure.ssd
    assert ssd.version == "1.0"
    for name, data in archive.items():
        if name.endswith(".ssd"):
            validate_tree(etree.fromstring(data), "SystemStructureDescription.xsd")
        elif name.endswith(".ssv"):
            validate_tree(etree.fromstring(data), "SystemStructureParameterValues.xsd")


def test_connections_are_the_interface(ssp_file):
    ssd = read_ssd(ssp_file)
    got = {(f"{c.startElement}.{c.startConnector}", f"{c.endElement}.{c.endConnector}") for c in ssd.system.connections}
    assert got == set(PLANT_CONTROLLER)
    sources = {e.name: e.source for e in ssd.system.elements}
    assert sources == {"plant": "resources/WebPlant.fmu", "controller": "resources/TensionController.fmu"}


@pytest.mark.parametrize("case", list(CASES))
def test_parameter_sets_are_the_cases(ssp_file, fmus, case):
    infos = {"plant": read_model_info(fmus[0]), "controller": read_model_info(fmus[1])}
    expected = scenario_start_values(Scenario(case=case), *fmus)
    if case == "Case4":  # docs/model.md §5: C_hat = C = 0.35 kgf.cm, b_hat = b, t(0) = t_ref = 0.5 kgf
        assert expected["controller"]["C_hat"] == 0.034323275 and expected["controller"]["b_hat"] == 4.903325e-4
        assert expected["plant"]["tension_0"] == 4.903325 == expected["controller"]["tension_meas"]
    for comp, _ in COMPONENTS:
        ps = read_ssv(ssp_file, resource=f"resources/{case}_{comp}.ssv")
        got = {}
        for p in ps.parameters:
            kind = infos[comp].variables[p.name].type
            got[p.name] = {"Real": float, "Integer": int, "Boolean": lambda v: v == "true"}[kind](p.value)
        assert got == pytest.approx(expected[comp]), (case, comp)


def test_default_system_is_case4(archive):
    assert variant_file(DEFAULT_CASE) == "SystemStructure.ssd"
    assert f"resources/{DEFAULT_CASE}_plant.ssv".encode() in archive["SystemStructure.ssd"]
    assert f"resources/{DEFAULT_CASE}_controller.ssv".encode() in archive["SystemStructure.ssd"]


def test_variants_have_distinct_names(archive):
    """Tools that load every variant (OMSimulator's SSP loader) refuse two with the same name."""
    names = {n: etree.fromstring(d).get("name") for n, d in archive.items() if n.endswith(".ssd")}
    assert len(set(names.values())) == len(names), names
    for case in CASES:
        assert names[variant_file(case)] == variant_name(case)
        bindings = etree.fromstring(archive[variant_file(case)]).iter("{*}ParameterBinding")
        assert {b.get("source") for b in bindings} == {f"resources/{case}_{c}.ssv" for c, _ in COMPONENTS}


def _first_annotation(annotations):
    """What OMSimulator's importer reads (src/OMSimulatorLib/Model.cpp, System.cpp): the first
    ssc:Annotation child of an ssd:Annotations, matched by its prefixed tag name."""
    children = [c for c in annotations if c.prefix == "ssc" and etree.QName(c).localname == "Annotation"]
    return children[0] if children else None


@pytest.mark.parametrize("case", list(CASES))
def test_omsimulator_annotations(archive, case):
    """The system type OMSimulator takes from the org.openmodelica annotation (a weakly coupled
    system with a fixed-step master of 1 ms), read as its importer reads it: pugixml, no
    namespaces, prefixes as written; plus the OSP algorithm libcosim reads, beside it."""
    root = etree.fromstring(archive[variant_file(case)])
    assert root.get("version") == "1.0"
    system = root.find("{*}System")
    ann = _first_annotation(system.find("ssd:Annotations", root.nsmap))
    assert ann is not None and ann.get("type") == "org.openmodelica"
    oms = ann.find("oms:Annotations", root.nsmap)
    info = oms.find("oms:SimulationInformation", root.nsmap)
    master = info.find("oms:FixedStepMaster", root.nsmap)
    assert master.get("description") == "oms-ma"
    assert float(master.get("stepSize")) == 0.001
    # OMSimulator reads a missing relativeTolerance as 0 (passed to fmi2SetupExperiment) and a
    # missing bufferSize as 0 (a zero-length result buffer it then overruns)
    assert float(master.get("relativeTolerance")) == 1e-4
    exp = root.find("ssd:DefaultExperiment", root.nsmap)
    assert float(exp.get("startTime")) == 0.0 and float(exp.get("stopTime")) == 10.0
    exp_anns = exp.find("ssd:Annotations", root.nsmap)
    first = _first_annotation(exp_anns)
    assert first.get("type") == "org.openmodelica"
    result = first.find("oms:Annotations/oms:SimulationInformation", root.nsmap)
    assert result.get("resultFile") and int(result.get("bufferSize")) >= 1
    osp = [a for a in exp_anns if a.get("type") == "com.opensimulationplatform"]
    assert len(osp) == 1
    fixed = osp[0].find("{*}Algorithm/{*}FixedStepAlgorithm")
    assert float(fixed.get("baseStepSize")) == 0.001
