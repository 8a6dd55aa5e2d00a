"""The plant contract through the Python face (docs/plant-contract.md): check-plant, and runs and
studies that refuse a plant before anything runs or is written; the FMPy engine's conversions
through a mapping. The checker itself (every refusal, the mapping files, the hints, the trial)
is the core's and is tested there (crates/core/tests/plant_contract.rs).

Plants that break the contract are the example FMUs with their model description edited.
"""

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from conftest import DIST

from webtension_cosim import cli
from webtension_cosim.errors import MasterError, PlantError
from webtension_cosim.master import System
from webtension_cosim.scenarios import PLANT_CONTROLLER, Scenario
from webtension_cosim.simulation import scenario_start_values
from webtension_cosim.spec import Study, load_study, plan

VENDOR_MAP = """[variables]
tension = "web_force"
omega_u = "unwind_speed"
omega_r = "rewind_speed"
theta_u = "unwind_angle"
theta_r = "rewind_angle"
u_u = "unwind_drive"
u_r = "rewind_drive"
"""


def edited(fmu, dest: Path, edit) -> str:
    """A copy of ``fmu`` whose modelDescription.xml went through ``edit(root)``."""
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(dest, "w") as out:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                edit(root)
                data = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
            out.writestr(info, data)
    return str(dest)


def variable(root, name):
    return next(sv for sv in root.iter("ScalarVariable") if sv.get("name") == name)


def write(path: Path, text: str) -> str:
    path.write_text(text, encoding="utf-8")
    return str(path)


# ------------------------------------------------------------------------------ check-plant


def test_check_plant_says_whether_a_plant_meets_the_contract(plant_fmu, py_plant_fmu, capsys):
    assert cli.main(["check-plant", plant_fmu]) == 0
    assert f"{plant_fmu} meets the plant contract" in capsys.readouterr().out
    # no dependencies declared: FMI 2.0's default is "depends on every input", a loop
    assert cli.main(["check-plant", py_plant_fmu, "--no-trial"]) == 2
    out = capsys.readouterr().out
    assert "algebraic loop" in out and "--assume-no-feedthrough" in out
    assert cli.main(["check-plant", py_plant_fmu, "--assume-no-feedthrough"]) == 0


def test_the_master_refuses_the_loop_and_couples_when_told_to_assume(py_plant_fmu, controller_fmu):
    fmus = {"plant": py_plant_fmu, "controller": controller_fmu}
    with pytest.raises(MasterError, match="algebraic loop through FMUs with direct feedthrough: controller, plant"):
        System.of(fmus, PLANT_CONTROLLER)
    s = System.of(fmus, PLANT_CONTROLLER, no_feedthrough=("plant",))
    assert s.order == ["plant", "controller"]


# ------------------------------------------------------------------------------ refusals


def _missing_tension(root):
    variable(root, "tension").set("name", "web_tension")


def _omega_u_parameter(root):
    sv = variable(root, "omega_u")
    sv.set("causality", "parameter")
    sv.set("variability", "fixed")
    sv.find("Real").set("start", "0")


def _undefined_rpm(root):
    ud = root.find("UnitDefinitions")
    ud.remove(next(u for u in ud if u.get("name") == "rpm"))


def _force_in_mm(root):
    variable(root, "web_force").find("Real").set("unit", "mm")


REFUSALS = {
    # name: (example, edit, mapping, the variable named, what the message says)
    "missing tension": ("py", _missing_tension, None, "tension", "missing: PyWebPlant has no variable 'tension'"),
    "omega_u a parameter": ("py", _omega_u_parameter, None, "omega_u", "is a fixed parameter, expected continuous"),
    "undefined unit": ("vendor", _undefined_rpm, VENDOR_MAP, "omega_u (unwind_speed)", "unit 'rpm' is not defined"),
    "incompatible unit": ("vendor", _force_in_mm, VENDOR_MAP, "tension (web_force)", "is m, expected N (kg m s^-2)"),
    "no such variable": (
        "vendor",
        None,
        VENDOR_MAP.replace('"web_force"', '"web_forse"'),
        "tension",
        "no variable 'web_forse' (did you mean 'web_force'?)",
    ),
}


@pytest.fixture
def refused(request, py_plant_fmu, vendor_fmu, tmp_path):
    example, edit, mapping, name, text = REFUSALS[request.param]
    fmu = {"py": py_plant_fmu, "vendor": vendor_fmu}[example]
    if edit is not None:
        fmu = edited(fmu, tmp_path / "Bad.fmu", edit)
    map_file = write(tmp_path / "bad.map.toml", mapping) if mapping else None
    return fmu, map_file, name, text


@pytest.mark.parametrize("refused", list(REFUSALS), indirect=True)
def test_refused_before_the_run_naming_the_variable(refused, tmp_path, capsys, monkeypatch):
    fmu, map_file, name, text = refused
    with pytest.raises(PlantError) as e:
        plan(Study(), fmu, plant_map=map_file, assume_no_feedthrough=True)
    assert any(f"plant {fmu}: {name}:" in p and text in p for p in e.value.problems), e.value.problems
    # check-plant lists it and says no; run and sweep refuse before anything runs or is written
    assert cli.main(["check-plant", fmu, *(["--map", map_file] if map_file else []), "--assume-no-feedthrough"]) == 2
    assert f"{name}:" in capsys.readouterr().out
    monkeypatch.chdir(tmp_path)
    plant = ["--plant", fmu, *(["--map", map_file] if map_file else []), "--assume-no-feedthrough", "--dist", str(DIST)]
    assert cli.main(["run", *plant, "--out", "run.csv"]) == 2
    assert f"{name}:" in capsys.readouterr().err
    assert cli.main(["sweep", *plant, "--set", "controller.C_hat=0.8x,1.2x", "--out", "s.parquet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "refused before any run" in err and f"{name}:" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        p for p in ("Bad.fmu", "bad.map.toml") if (tmp_path / p).exists()
    )


def test_check_plant_exit_status_for_files_that_do_not_exist(py_plant_fmu, tmp_path, capsys):
    assert cli.main(["check-plant", str(tmp_path / "Nope.fmu")]) == 2
    assert "Nope.fmu: no such file" in capsys.readouterr().err
    assert cli.main(["check-plant", py_plant_fmu, "--map", str(tmp_path / "nope.toml"), "--no-trial"]) == 2
    assert "nope.toml" in capsys.readouterr().err


# ------------------------------------------------------------------------------ without plant parameters


def test_a_plant_without_tension_0_R_u0_and_C_su_takes_them_from_the_controller(py_plant_fmu, controller_fmu, tmp_path):
    def drop(root):
        for name in ("tension_0", "R_u0", "C_su", "C_u", "b_u"):
            variable(root, name).set("name", f"vendor_{name}")

    fmu = edited(py_plant_fmu, tmp_path / "Bare.fmu", drop)
    for case in ("Case1", "Case4", "LC"):
        sv = scenario_start_values(Scenario(case, t_ref="0.3 kgf"), fmu, controller_fmu, assume_no_feedthrough=True)
        # C_su is the controller's C_hat, so t(0) = t_ref; nothing is set in the plant
        assert sv["plant"] == {} and sv["controller"]["tension_meas"] == 0.3 * 9.80665, case
    assert "C_hat" not in sv["controller"]  # LC: "C_hat = C" leaves the controller's own C_hat


# ------------------------------------------------------------------------------ the master's conversion


def test_the_master_converts_exactly_as_documented(plant_fmu, controller_fmu):
    """Through an alias: read factor * x + offset; set (v - offset) / factor (docs/plant-contract.md).
    The model's own name stays usable beside an alias that is not a contract name."""
    f, o = 0.3, 0.7
    s = System.of(
        {"plant": plant_fmu, "controller": controller_fmu},
        PLANT_CONTROLLER,
        aliases={"plant": {"t0_odd": ("tension_0", f, o), "v_odd": ("v_r", f, o)}},
    )
    try:
        s.initialize({"plant": {"t0_odd": 5.0}})
        plant = s.components["plant"]
        assert plant.get_value("tension_0") == (5.0 - o) / f
        assert s.get("plant.t0_odd") == ((5.0 - o) / f) * f + o
        s.run(0.5, 1e-3, record=["plant.tension", "plant.v_odd"])
        v_r = s.run(0.501, 1e-3, record=["plant.v_odd"])  # one step more, to read v_r itself after it
        assert plant.get_value("v_r") * f + o == v_r["plant.v_odd"][-1]
        # an alias that is not a contract name leaves the model's own name usable (a mapping
        # file's contract names hide it: crates/core/src/system.rs, resolve_in)
        assert s.get("plant.v_r") == plant.get_value("v_r")
    finally:
        s.terminate()


# ------------------------------------------------------------------------------ studies


def test_a_study_names_the_plant_its_mapping_and_the_assumption(tmp_path):
    (tmp_path / "plants").mkdir()
    study = write(
        tmp_path / "s.toml",
        '[fmus]\nplant = "plants/VendorRoll.fmu"\nplant_map = "plants/vendor.map.toml"\nassume_no_feedthrough = true\n',
    )
    s = load_study(study)
    assert (s.plant, s.plant_map, s.assume_no_feedthrough) == (
        str(tmp_path / "plants/VendorRoll.fmu"),
        str(tmp_path / "plants/vendor.map.toml"),
        True,
    )
    with pytest.raises(Exception, match=r"\[fmus\]: unknown key 'map'"):
        load_study(write(tmp_path / "t.toml", '[fmus]\nmap = "x.toml"\n'))
    with pytest.raises(Exception, match="assume_no_feedthrough: give true or false"):
        load_study(write(tmp_path / "u.toml", '[fmus]\nassume_no_feedthrough = "yes"\n'))


def test_run_ids_include_the_coupling(vendor_fmu, vendor_map, py_plant_fmu):
    mapped = plan(Study(), vendor_fmu, plant_map=vendor_map)
    coupling = mapped.coupling()
    assert '"C_su":{"factor":"3ff0000000000000","name":"unwind_stiction"' in coupling
    assert '"tension":{"factor":"408f400000000000","name":"web_force","offset":"0000000000000000"}' in coupling
    # a plant coupled as it is has no coupling entry
    assert plan(Study(), py_plant_fmu, assume_no_feedthrough=True).coupling() == ""
