"""dist/WebTensionSystem.ssp: SSP 1.0, both FMUs under resources/, the connections, a parameter set per case."""

import zipfile
from pathlib import Path

import pytest
from lxml import etree

from fmpy.ssp.ssd import read_ssd, read_ssv, validate_tree

from harness.fmuinfo import read_model_info
from harness.scenarios import CASES, PLANT_CONTROLLER, Scenario, start_values
from harness.ssp import COMPONENTS, DEFAULT_CASE


@pytest.fixture(scope="module")
def archive(ssp_file):
    with zipfile.ZipFile(ssp_file) as zf:
        return {name: zf.read(name) for name in zf.namelist()}


def test_contents(archive, fmus):
    assert "SystemStructure.ssd" in archive
    for (comp, fmu), path in zip(COMPONENTS, fmus):
        assert archive[f"resources/{fmu}"] == Path(path).read_bytes(), f"{fmu} in the SSP is not dist/{fmu}"
    for case in CASES:
        assert f"{case}.ssd" in archive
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
    defaults = {c: {n: v.start for n, v in i.variables.items()} for c, i in infos.items()}
    expected = start_values(Scenario(case=case), defaults["plant"], defaults["controller"])
    for comp, _ in COMPONENTS:
        ps = read_ssv(ssp_file, resource=f"resources/{case}_{comp}.ssv")
        got = {}
        for p in ps.parameters:
            kind = infos[comp].variables[p.name].type
            got[p.name] = {"Real": float, "Integer": int, "Boolean": lambda v: v == "true"}[kind](p.value)
        assert got == pytest.approx(expected[comp]), (case, comp)


def test_default_system_is_case4(archive):
    assert f"resources/{DEFAULT_CASE}_plant.ssv".encode() in archive["SystemStructure.ssd"]
