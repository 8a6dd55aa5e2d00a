"""The plant contract's checker, mapping files and refusals (docs/plant-contract.md).

Plants that break the contract are the example FMUs with their model description edited: the
checker reads the model description, so that is what it must catch, before any run, naming
the variable; and a refused run or study leaves no file behind.
"""

import hashlib
import re
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from conftest import DIST, REPO

from webtension_cosim import cli
from webtension_cosim.contract import CONTRACT, Alias, Coupling, PlantError, check_plant, couple
from webtension_cosim.fmuinfo import read_model_info
from webtension_cosim.master import MasterError, System
from webtension_cosim.scenarios import PLANT_CONTROLLER, Scenario, start_values
from webtension_cosim.spec import load_study, run_document, run_id
from webtension_cosim.trial import run_trial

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


# ------------------------------------------------------------------------------ what passes


def test_webplant_meets_the_contract_as_it_is(plant_fmu):
    r = check_plant(plant_fmu)
    assert r.ok and not r.warnings and not r.notes, r.text()
    assert {row.term.name: row.status for row in r.rows} == {t.name: "found" for t in CONTRACT}
    assert r.coupling.nontrivial() == {} and r.coupling.canonical() == {} and r.summary() == ""
    assert {row.term.name: row.depends for row in r.rows if row.term.kind == "output"}["tension"] == "nothing"


def test_the_vendor_plant_is_mapped_with_its_declared_units(vendor_fmu, vendor_map):
    r = check_plant(vendor_fmu, vendor_map)
    assert r.ok and not r.warnings, r.text()
    a = r.coupling.aliases
    assert (a["tension"].name, a["tension"].factor, a["tension"].offset) == ("web_force", 1000.0, 0.0)
    assert a["omega_u"].factor == 0.10471975511965977  # rpm, the <BaseUnit factor> as declared
    assert a["theta_r"].factor == 0.017453292519943295  # deg
    assert (a["u_u"].name, a["u_u"].factor) == ("unwind_drive", 0.001)  # mV
    assert (a["C_su"].name, a["C_su"].converts) == ("unwind_stiction", False)
    # the package sees contract names in SI
    view = r.coupling.view(read_model_info(vendor_fmu))
    assert view.start("tension_0") == pytest.approx(4.903325, rel=1e-15) and view.variables["R_u0"].unit == "m"
    assert "web_force" not in view.variables and view.renamed["web_force"] == "tension"


def test_no_dependencies_is_an_algebraic_loop_unless_assumed(py_plant_fmu):
    r = check_plant(py_plant_fmu)
    loop = [p for p in r.problems if "algebraic loop" in p]
    assert [p.split(":")[0] for p in loop] == ["tension", "omega_u", "omega_r", "theta_u", "theta_r"]
    assert all("no dependencies attribute, FMI 2.0's default" in p for p in loop)
    assert any('dependencies=""' in h and "--assume-no-feedthrough" in h for h in r.hints)
    assumed = check_plant(py_plant_fmu, assume_no_feedthrough=True)
    assert assumed.ok and assumed.coupling.no_feedthrough
    assert any(n.startswith("--assume-no-feedthrough: tension, omega_u") for n in assumed.notes)


def test_the_master_refuses_the_loop_and_couples_when_told_to_assume(py_plant_fmu, controller_fmu):
    fmus = {"plant": py_plant_fmu, "controller": controller_fmu}
    with pytest.raises(MasterError, match="algebraic loop through FMUs with direct feedthrough: controller, plant"):
        System(fmus, PLANT_CONTROLLER)
    s = System(fmus, PLANT_CONTROLLER, no_feedthrough=("plant",))
    assert s.order == ["plant", "controller"]
    assert all(not deps for deps in s.components["plant"].feedthrough.values())


def test_a_declared_direct_dependency_is_refused_and_overriding_it_is_a_warning(vendor_fmu, vendor_map, tmp_path):
    def declare(root):
        index = [sv.get("name") for sv in root.iter("ScalarVariable")].index("unwind_drive") + 1
        for u in root.find("ModelStructure/Outputs"):
            u.set("dependencies", str(index))

    fmu = edited(vendor_fmu, tmp_path / "Feedthrough.fmu", declare)
    r = check_plant(fmu, vendor_map)
    assert "tension (web_force): depends directly on unwind_drive (declared)" in r.problems[0]
    assumed = check_plant(fmu, vendor_map, assume_no_feedthrough=True)
    assert assumed.ok
    assert any(
        w.startswith("tension (web_force): declares a direct dependency on unwind_drive") for w in assumed.warnings
    )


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
    r = check_plant(fmu, map_file, assume_no_feedthrough=True)
    mine = [p for p in r.problems if p.startswith(f"{name}:")]
    assert mine and text in mine[0], r.problems
    with pytest.raises(PlantError) as e:
        couple(fmu, map_file, assume_no_feedthrough=True)
    assert any(f"plant {fmu}: {name}:" in p for p in e.value.problems)
    # check-plant lists it and fails; run and sweep refuse before anything runs or is written
    assert cli.main(["check-plant", fmu, *(["--map", map_file] if map_file else []), "--assume-no-feedthrough"]) == 1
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


def test_every_problem_is_listed_not_only_the_first(py_plant_fmu, tmp_path):
    def break_three(root):
        _missing_tension(root)
        _omega_u_parameter(root)
        variable(root, "u_r").find("Real").set("unit", "rpm")  # named, not defined

    r = check_plant(edited(py_plant_fmu, tmp_path / "Bad.fmu", break_three), assume_no_feedthrough=True)
    assert [p.split(":")[0] for p in r.problems] == ["tension", "omega_u", "u_r"]
    assert '<Unit name="rpm"><BaseUnit s="-1" rad="1" factor="0.10471975511965977"/></Unit>' in r.problems[2]
    assert 'u_r = { name = "u_r", unit = "rpm" }' in r.problems[2]


def test_mapping_file_problems_are_listed_each_naming_the_entry(py_plant_fmu, tmp_path):
    bad = write(
        tmp_path / "bad.toml",
        """colour = "red"
[variables]
tenson = "T"
omega_u = { name = "w", unit = "rpm", factor = 2.0 }
omega_r = { name = "w" }
theta_u = { name = "a", factor = 0 }
theta_r = { nme = "b" }
u_u = { name = "v", unit = "volt" }
""",
    )
    r = check_plant(py_plant_fmu, bad)
    got = [p.split(": ", 1)[1] for p in r.problems if p.startswith(str(bad))]
    assert len(got) == 8 and got[7].startswith("[variables] u_u: unknown unit 'volt'"), got
    assert got[:7] == [
        "unknown key 'colour' (known: format, [variables])",
        "[variables] tenson: not a contract variable (did you mean 'tension'?); the contract's are: "
        + ", ".join(t.name for t in CONTRACT),
        "[variables] omega_u: give either unit or factor/offset, not both",
        "[variables] omega_r: 'w' is mapped twice (also to omega_u)",
        "[variables] theta_u: factor 0 would lose the value",
        "[variables] theta_r: unknown key(s) nme (known: name, unit, factor, offset)",
        '[variables] theta_r: no name (the model\'s variable, e.g. name = "web_force")',
    ]
    not_toml = write(tmp_path / "x.toml", "[variables\n")
    assert check_plant(py_plant_fmu, not_toml).problems[0].startswith(f"{not_toml}: not TOML")


def test_a_declared_unit_wins_and_a_mapping_unit_against_it_is_refused(vendor_fmu, tmp_path):
    m = write(tmp_path / "m.toml", VENDOR_MAP.replace('"web_force"', '{ name = "web_force", unit = "N" }'))
    r = check_plant(vendor_fmu, m)
    assert r.problems == [
        "tension (web_force): the model declares unit 'kN'; the mapping's unit is for a variable that declares "
        "no unit: remove it"
    ]


# ------------------------------------------------------------------------------ units and signs


def test_a_mapping_gives_units_to_a_model_that_declares_none(vendor_fmu, tmp_path):
    """The vendor plant without its <UnitDefinitions> and units, the units given by the mapping instead:
    the same coupling, factor for factor (units.toml has the same factors)."""

    def strip(root):
        root.remove(root.find("UnitDefinitions"))
        for real in root.iter("Real"):
            real.attrib.pop("unit", None)

    bare = edited(vendor_fmu, tmp_path / "Bare.fmu", strip)
    declared = check_plant(vendor_fmu, write(tmp_path / "a.toml", VENDOR_MAP)).coupling
    units = {"tension": "kN", "omega_u": "rpm", "omega_r": "rpm", "theta_u": "deg", "theta_r": "deg"}
    text = "[variables]\n" + "".join(
        f'{c} = {{ name = "{a.name}", unit = "{units[c]}" }}\n' for c, a in declared.aliases.items() if c in units
    )
    text += (
        'u_u = { name = "unwind_drive", factor = 0.001 }\nu_r = { name = "rewind_drive", factor = 1e-3, offset = 0 }\n'
    )
    r = check_plant(bare, write(tmp_path / "b.toml", text))
    assert r.ok, r.text()
    assert r.coupling.master_aliases() == declared.master_aliases()
    no_unit = check_plant(bare, write(tmp_path / "c.toml", VENDOR_MAP))
    assert no_unit.ok and no_unit.coupling.aliases["tension"].factor == 1.0  # taken as N: a warning says so
    assert any("declare no unit, taken as the contract's: tension [N]" in w for w in no_unit.warnings)


@pytest.mark.parametrize(
    "entry, named, says",
    [
        ('omega_u = { name = "omega_u", factor = -1 }', "omega_u", "pulls the unwind roll forward (omega_u > 0)"),
        ('omega_r = { name = "omega_r", factor = -1 }', "omega_r", "pulls the rewind roll back (omega_r < 0)"),
        ('u_u = { name = "u_u", factor = -1 }', "u_u", "a positive u_u must brake the unwind roll"),
        ('u_r = { name = "u_r", factor = -1 }', "u_r", "a positive u_r must drive the rewind roll forward"),
        ('theta_u = { name = "theta_u", offset = 1.0 }', "theta_u", "reads 1.0 rad at the start"),
        ('tension = { name = "tension", factor = -1 }', "tension", "reads -4.903325 N at the start although"),
    ],
)
def test_the_trial_finds_a_sign_the_other_way_round(py_plant_fmu, controller_fmu, tmp_path, entry, named, says):
    """A sign convention turned round (here by a mapping) is a problem of the trial, naming the variable."""
    r = check_plant(py_plant_fmu, write(tmp_path / "m.toml", f"[variables]\n{entry}\n"), assume_no_feedthrough=True)
    assert r.ok
    run_trial(r, py_plant_fmu, controller_fmu)
    mine = [p for p in r.problems if p.startswith(f"{named}:")]
    assert mine and says in mine[0], r.problems


def test_the_trial_passes_for_ours_and_the_examples(plant_fmu, py_plant_fmu, vendor_fmu, vendor_map, controller_fmu):
    for fmu, m, assume in ((plant_fmu, None, False), (py_plant_fmu, None, True), (vendor_fmu, vendor_map, False)):
        r = check_plant(fmu, m, assume)
        run_trial(r, fmu, controller_fmu)
        assert r.ok and len(r.trial) == 6, r.text()
        assert r.trial[1].split() == "at t = 0: theta_u = 0, theta_r = 0, omega_u = 0, omega_r = 0".split()
        assert r.trial[2].split()[:3] == ["tension", "=", "4.90332"]


# ------------------------------------------------------------------------------ without plant parameters


def test_a_plant_without_tension_0_R_u0_and_C_su_takes_them_from_the_controller(py_plant_fmu, controller_fmu, tmp_path):
    def drop(root):
        for name in ("tension_0", "R_u0", "C_su", "C_u", "b_u"):
            variable(root, name).set("name", f"vendor_{name}")

    fmu = edited(py_plant_fmu, tmp_path / "Bare.fmu", drop)
    r = check_plant(fmu, assume_no_feedthrough=True)
    assert r.ok
    assert [n.split(":")[0] for n in r.notes[:5]] == ["tension_0", "R_u0", "C_su", "C_u", "b_u"]
    plant, controller = read_model_info(fmu), read_model_info(controller_fmu)
    for case in ("Case1", "Case4", "LC"):
        sv = start_values(Scenario(case, t_ref="0.3 kgf"), plant, controller)
        # C_su is the controller's C_hat, so t(0) = t_ref; nothing is set in the plant
        assert sv["plant"] == {} and sv["controller"]["tension_meas"] == 0.3 * 9.80665, case
    assert "C_hat" not in sv["controller"]  # LC: "C_hat = C" leaves the controller's own C_hat


# ------------------------------------------------------------------------------ the master's conversion


def test_the_master_converts_exactly_as_documented(plant_fmu, controller_fmu):
    """Through an alias: read factor * x + offset; set (v - offset) / factor (docs/plant-contract.md)."""
    f, o = 0.3, 0.7
    s = System(
        {"plant": plant_fmu, "controller": controller_fmu},
        PLANT_CONTROLLER,
        aliases={"plant": {"t0_odd": ("tension_0", f, o), "T_odd": ("tension", f, o)}},
    )
    try:
        s.initialize({"plant": {"t0_odd": 5.0}})
        assert s.get("plant.tension_0") == (5.0 - o) / f
        assert s.get("plant.t0_odd") == ((5.0 - o) / f) * f + o
        r = s.run(0.01, 1e-3, record=["plant.tension", "plant.T_odd"])
        assert list(r["plant.T_odd"]) == [x * f + o for x in r["plant.tension"]]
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


def test_run_ids_include_the_coupling(vendor_fmu, vendor_map):
    coupling = check_plant(vendor_fmu, vendor_map).coupling
    guids = {"plant": "{p}", "controller": "{c}"}
    plain = run_document("Case4", {}, 10.0, 1e-3, guids)
    coupled = run_document("Case4", {}, 10.0, 1e-3, guids, {"plant": coupling.canonical()})
    assert '"coupling":{"plant":{"C_su":{"factor":"3ff0000000000000","name":"unwind_stiction"' in coupled
    assert '"tension":{"factor":"408f400000000000","name":"web_force","offset":"0000000000000000"}' in coupled
    assert coupled.replace(coupled[coupled.index(',"coupling"') : coupled.index(',"fmus"')], "") == plain
    assert run_id("Case4", {}, 10.0, 1e-3, guids, {"plant": {}}) == run_id("Case4", {}, 10.0, 1e-3, guids)


def test_the_coupled_run_document_of_studies_md():
    """docs/studies.md, "Run ids": run 0 of the worked example with tension = web_force in kN."""
    doc = (REPO / "docs" / "studies.md").read_text(encoding="utf-8")
    documented, rid = re.search(
        r'```\n(\{"case":"Case4","coupling".*?)\n```\n\nwhose id is `([0-9a-f]{16})`', doc
    ).groups()
    coupling = Coupling({"tension": Alias("web_force", 1000.0, 0.0), "omega_u": Alias("omega_u")})
    values = {"controller.tension_ref": 0.3 * 9.80665, "plant.C_u": 0.03508394147264078}
    guids = {"plant": "{00000000-0000-0000-0000-00000000aaaa}", "controller": "{00000000-0000-0000-0000-00000000bbbb}"}
    assert run_document("Case4", values, 10.0, 0.001, guids, {"plant": coupling.canonical()}) == documented
    assert hashlib.sha256(documented.encode()).hexdigest()[:16] == rid
    assert run_id("Case4", values, 10.0, 0.001, guids, {"plant": coupling.canonical()}) == rid
    assert run_id("Case4", values, 10.0, 0.001, guids) == "133b56dab53c1b2a"  # the worked example's, uncoupled


def test_check_plant_exit_status_for_files_that_do_not_exist(py_plant_fmu, tmp_path, capsys):
    assert cli.main(["check-plant", str(tmp_path / "Nope.fmu")]) == 2
    assert "Nope.fmu: no such file" in capsys.readouterr().err
    assert cli.main(["check-plant", py_plant_fmu, "--map", str(tmp_path / "nope.toml"), "--no-trial"]) == 2
    assert "nope.toml" in capsys.readouterr().err
