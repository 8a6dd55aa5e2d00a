"""Units through the Python face: what a person types ("0.5 kgf", "1.2x") becomes the SI value the
core gives, or the core's UnitError. The rules themselves are tested once, in the core
(crates/core/src/units.rs)."""

import pytest

from webtension_cosim.scenarios import Scenario
from webtension_cosim.simulation import scenario_start_values
from webtension_cosim.units import UnitError, newton, si, table


def test_values_with_units_become_si_values():
    assert newton("0.5 kgf") == 4.903325
    assert newton(4.9) == 4.9  # a bare number is newtons
    assert si("30 mN.m", "N.m") == 0.03
    assert si("1.2x", "N", base=4.903325) == 1.2 * 4.903325


def test_a_bad_unit_is_the_cores_unit_error():
    with pytest.raises(UnitError, match="unknown unit 'kp'"):
        newton("0.5 kp")
    with pytest.raises(UnitError, match=r"'V' .* does not fit 'N'"):
        newton("2 V")


def test_every_unit_the_fmus_declare_is_in_the_table_with_their_dimension(plant_info, controller_info):
    units = table()
    for info in (plant_info, controller_info):
        for v in info.variables.values():
            if v.unit is None:
                continue
            assert v.unit in units, f"{info.model_name}.{v.name}: {v.unit!r} missing from the unit table"
            if v.declared_unit is not None:
                _, factor, _offset, dims = v.declared_unit
                assert tuple(dims) == units[v.unit][2], v.unit
                assert factor == units[v.unit][0] == 1.0, v.unit


def test_scenario_t_ref_takes_units_and_bare_newtons():
    assert Scenario("Case4", t_ref="0.5 kgf").t_ref == 4.903325
    assert Scenario("Case4", t_ref=0.5).t_ref == 0.5  # newtons, as documented
    assert Scenario("Case4", t_ref="0.3 kgf").t_ref_kgf == pytest.approx(0.3, rel=1e-15)


def test_scenario_overrides_as_dict_with_units(fmus, plant_info):
    sc = Scenario("Case4", plant={"e_u": "1 mm"}, controller={"C_hat": "0.8x", "u_max": "9000 mV"})
    hash(sc)  # still usable as a key
    sv = scenario_start_values(sc, *fmus)
    assert sv["plant"]["e_u"] == 1 * 0.001
    assert sv["controller"]["C_hat"] == 0.8 * plant_info.start("C_u")  # the case's C_hat = plant C_u
    assert sv["controller"]["u_max"] == 9000 * 0.001


def test_a_given_initial_tension_is_kept_and_the_load_cell_reading_follows(fmus, plant_info):
    sv = scenario_start_values(Scenario("Case4", plant={"tension_0": "0.6 kgf"}), *fmus)
    assert sv["plant"]["tension_0"] == 0.6 * 9.80665 == sv["controller"]["tension_meas"]
    derived = scenario_start_values(Scenario("Case1", controller={"C_hat": 0.0}), *fmus)
    # docs/model.md §5: t(0) = t_ref + (C_su - C_hat) / R_u0 with the plant's declared C_su and R_u0
    expected = 4.903325 + (plant_info.start("C_su") - 0.0) / plant_info.start("R_u0")
    assert derived["plant"]["tension_0"] == expected == derived["controller"]["tension_meas"]
