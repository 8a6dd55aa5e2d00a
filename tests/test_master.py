"""The FMPy engine (master.py) on the core's coupling: the order the core derives from the
ModelStructure, no delay in the loop, the shorter last step, the core's refusals."""

import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

from webtension_cosim.errors import MasterError
from webtension_cosim.master import System
from webtension_cosim.scenarios import PLANT_CONTROLLER, RECORD, Scenario
from webtension_cosim.simulation import make_system, simulate


def test_order_follows_model_structure(fmus):
    plant, controller = fmus
    # whatever order the FMUs are given in, the plant (no feedthrough) is visited first
    s = System.of({"controller": controller, "plant": plant}, PLANT_CONTROLLER)
    assert s.order == ["plant", "controller"]


def test_result_is_structured_array(fmus):
    r = simulate(Scenario(case="Case4"), *fmus)
    assert r.dtype.names == ("time",) + RECORD
    assert len(r) == 10001
    np.testing.assert_allclose(r["time"], np.arange(10001) * 1e-3, rtol=0, atol=1e-12)


def test_no_delay_in_the_loop(fmus):
    """At a communication point each input holds the output of the same point."""
    sc = Scenario(case="LC")
    s = make_system(sc, *fmus)
    try:
        r = s.run(2.5, sc.step_size, record=RECORD)
        assert s.get("plant.u_u") == r["controller.u_u"][-1]
        assert s.get("plant.u_r") == r["controller.u_r"][-1]
        assert s.get("controller.tension_meas") == r["plant.tension"][-1]
        assert s.get("controller.omega_r") == r["plant.omega_r"][-1]
    finally:
        s.terminate()


def test_bumpless_start_from_initial_outputs(fmus):
    """The controller's first output is the static equilibrium of docs/model.md §5.2 (inputs set at initialization)."""
    r = simulate(Scenario(case="LC"), *fmus)
    K_r, R_r0 = 0.0980665, 0.0125
    assert r["controller.u_r"][0] == pytest.approx(R_r0 * r["plant.tension"][0] / K_r, rel=1e-9)


def test_a_stop_time_off_the_step_grid_ends_with_a_shorter_step(fmus):
    s = make_system(Scenario(step_size=0.3e-3), *fmus)
    try:
        r = s.run(0.01, 0.3e-3, record=["plant.tension"])
    finally:
        s.terminate()
    assert r["time"][-1] == 0.01 and len(r) == 35  # 33 whole steps of 0.3 ms and one of 0.1 ms
    assert np.all(np.diff(r["time"]) > 0)


def test_refuses_unknown_variable(fmus):
    plant, controller = fmus
    with pytest.raises(MasterError, match="no variable 'speed'"):
        System.of({"plant": plant, "controller": controller}, [("plant.speed", "controller.omega_u")])
    with pytest.raises(MasterError, match="is output, not input"):
        System.of({"plant": plant, "controller": controller}, [("plant.tension", "controller.u_u")])


def test_refuses_algebraic_loop(py_plant_fmu, controller_fmu, tmp_path):
    """A plant that declares feedthrough (no ``dependencies``) closes an algebraic loop: refused."""
    src = zipfile.ZipFile(py_plant_fmu)
    feedthrough = tmp_path / "Feedthrough.fmu"
    with zipfile.ZipFile(feedthrough, "w") as out:
        for info in src.infolist():
            data = src.read(info.filename)
            if info.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                for u in root.iter("Unknown"):
                    u.attrib.pop("dependencies", None)
                data = ET.tostring(root)
            out.writestr(info, data)
    with pytest.raises(MasterError, match="algebraic loop"):
        System.of({"plant": str(feedthrough), "controller": controller_fmu}, PLANT_CONTROLLER)
