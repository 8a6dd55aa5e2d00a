"""Units: what a person types ("0.5 kgf", "4.9 N", "1.2x") becomes the SI value, or a clear error."""

import math

import pytest

from webtension_cosim.fmuinfo import read_model_info
from webtension_cosim.scenarios import Scenario, start_values
from webtension_cosim.units import TENSION, UnitError, newton, parse, si_value, table, unit


def test_kgf_is_the_standard_gravity_newton():
    assert si_value(parse("0.5 kgf"), TENSION) == 0.5 * 9.80665
    assert newton("0.5 kgf") == 4.903325
    assert newton("4.9 N") == 4.9
    assert newton("4.9N") == 4.9  # the space is optional
    assert newton(4.9) == 4.9  # a bare number is newtons
    assert newton("250 gf") == 250 * 0.00980665


def test_factor_needs_and_uses_a_base():
    assert si_value(parse("1.2x"), TENSION, base=4.903325) == 1.2 * 4.903325
    with pytest.raises(ValueError, match="needs a base"):
        si_value(parse("1.2x"), TENSION)


def test_unknown_unit_is_named():
    with pytest.raises(UnitError, match="unknown unit 'kp'"):
        parse("0.5 kp")


def test_unit_of_another_dimension_is_refused_naming_both():
    with pytest.raises(UnitError, match=r"'V' .* does not fit 'N'.*kgf"):
        si_value(parse("2 V"), TENSION)


def test_angular_units():
    rad_s = unit("rad/s")
    assert si_value(parse("60 rpm"), rad_s) == pytest.approx(2 * math.pi, rel=1e-15)
    assert si_value(parse("180 deg"), unit("rad")) == pytest.approx(math.pi, rel=1e-15)
    with pytest.raises(UnitError):  # rad/s is not 1/s: FMI counts rad as a base unit
        si_value(parse("1 rad/s"), unit("m/s"))


def test_every_unit_the_fmus_declare_is_in_the_table_with_their_dimension(plant_info, controller_info):
    for info in (plant_info, controller_info):
        for v in info.variables.values():
            if v.unit is None:
                continue
            assert v.unit in table(), f"{info.model_name}.{v.name}: {v.unit!r} missing from units.toml"
            if v.unit in info.units:
                assert table()[v.unit].dims == info.units[v.unit].dims, v.unit
                assert table()[v.unit].factor == info.units[v.unit].factor == 1.0, v.unit


def test_scenario_t_ref_takes_units_and_bare_newtons():
    assert Scenario("Case4", t_ref="0.5 kgf").t_ref == 4.903325
    assert Scenario("Case4", t_ref=0.5).t_ref == 0.5  # newtons, as documented
    assert Scenario("Case4", t_ref="0.3 kgf").t_ref_kgf == pytest.approx(0.3, rel=1e-15)


def test_scenario_overrides_as_dict_with_units(fmus):
    plant, controller = (read_model_info(p) for p in fmus)
    sc = Scenario("Case4", plant={"e_u": "1 mm"}, controller={"C_hat": "0.8x", "u_max": "9000 mV"})
    hash(sc)  # still usable as a key
    sv = start_values(sc, plant, controller)
    assert sv["plant"]["e_u"] == 1 * 0.001
    assert sv["controller"]["C_hat"] == 0.8 * plant.start("C_u")  # the case's C_hat = plant C_u
    assert sv["controller"]["u_max"] == 9000 * 0.001


def test_a_given_initial_tension_is_kept_and_the_load_cell_reading_follows(fmus):
    plant, controller = (read_model_info(p) for p in fmus)
    sv = start_values(Scenario("Case4", plant={"tension_0": "0.6 kgf"}), plant, controller)
    assert sv["plant"]["tension_0"] == 0.6 * 9.80665 == sv["controller"]["tension_meas"]
    derived = start_values(Scenario("Case1", controller={"C_hat": 0.0}), plant, controller)
    # docs/model.md §5: t(0) = t_ref + (C_su - C_hat) / R_u0 with the plant's declared C_su and R_u0
    expected = 4.903325 + (plant.start("C_su") - 0.0) / plant.start("R_u0")
    assert derived["plant"]["tension_0"] == expected == derived["controller"]["tension_meas"]
