"""The example roll models of examples/third_party_plants/ take WebPlant's place (docs/plant-contract.md).

py_web_plant.py has the contract's names and units and declares neither units nor output
dependencies (coupled with --assume-no-feedthrough); vendor_roll.py is the same physics with
names of its own and kN, rpm, deg, mV, mm, declared in its model description (coupled through
vendor_roll.map.toml).  Both integrate docs/model.md §1 independently of the Rust plant, so:

- Case 4 on either holds E4 (docs/model.md §5.3, as tests/test_expectations.py applies it);
- Case 4 and LC reproduce the reference table within its 0.01 kgf, as WebPlant does;
- the vendor plant gives the run of py_web_plant.py to round-off (1e-9 in SI): every value
  crossed a unit conversion twice, and a wrong factor would be off by orders of magnitude.
"""

import numpy as np
import pytest
from test_expectations import assert_e4

from webtension_cosim.scenarios import (
    PLANT_MINIMUM,
    REFERENCE_KGF,
    REFERENCE_TIMES,
    REFERENCE_TOLERANCE_KGF,
    Scenario,
    from_kgf,
    to_kgf,
)
from webtension_cosim.simulation import value_at

ROUND_OFF = 1e-9  # SI, the same physics through unit conversions


@pytest.fixture(scope="session")
def examples(py_plant_fmu, vendor_fmu, vendor_map):
    """{example: (plant FMU, coupling options of simulate())}."""
    return {
        "py_web_plant": (py_plant_fmu, {"assume_no_feedthrough": True}),
        "vendor_roll": (vendor_fmu, {"plant_map": vendor_map}),
    }


@pytest.mark.parametrize("example", ["py_web_plant", "vendor_roll"])
def test_case4_on_an_example_plant_holds_e4(examples, sim, example):
    fmu, coupling = examples[example]
    r = sim(Scenario("Case4"), fmu, **coupling)
    assert set(PLANT_MINIMUM) <= set(r.dtype.names)
    assert_e4(r, Scenario("Case4").t_ref)


@pytest.mark.parametrize("case", ["Case4", "LC"])
@pytest.mark.parametrize("example", ["py_web_plant", "vendor_roll"])
def test_an_example_plant_reproduces_the_reference_table(examples, fmus, sim, example, case):
    fmu, coupling = examples[example]
    sc = Scenario(case=case)
    theirs, ours = sim(sc, fmu, **coupling), sim(sc)
    diff = theirs["plant.tension"] - ours["plant.tension"]
    assert np.max(np.abs(diff)) <= from_kgf(REFERENCE_TOLERANCE_KGF), to_kgf(np.max(np.abs(diff)))
    for t, ref in zip(REFERENCE_TIMES, REFERENCE_KGF[case]):
        assert to_kgf(value_at(theirs, "plant.tension", t)) == pytest.approx(ref, abs=REFERENCE_TOLERANCE_KGF)


def test_kn_rpm_deg_mv_give_the_same_run_as_si(examples, sim):
    si_fmu, si = examples["py_web_plant"]
    vendor_fmu, vendor = examples["vendor_roll"]
    a, b = sim(Scenario("Case4"), si_fmu, **si), sim(Scenario("Case4"), vendor_fmu, **vendor)
    assert a.dtype.names == b.dtype.names and len(a.dtype.names) == 17  # every output, by contract name
    for name in a.dtype.names:
        assert np.max(np.abs(a[name] - b[name])) <= ROUND_OFF, name
    assert b["plant.tension"][0] == pytest.approx(4.903325, rel=1e-15)  # N, not kN
    # m/min, mm and rpm converted to SI agree with each other: v = R omega
    np.testing.assert_allclose(b["plant.v_r"], b["plant.R_r"] * b["plant.omega_r"], rtol=1e-12, atol=1e-12)
    assert np.max(b["plant.v_r"]) == pytest.approx(3.5, rel=0.005)  # m/s: the profile's final speed (E7)


def test_a_study_on_the_vendor_plant_gives_the_runs_of_simulate(examples, controller_fmu, sim, tmp_path):
    """A Dask study through the mapping: each run equals a fresh simulate() bit for bit (the
    second reused the first's instances, fmi2Reset), and the ids are those of its plan."""
    import pyarrow.parquet as pq

    from webtension_cosim import Study, sweep
    from webtension_cosim.spec import plan

    fmu, opts = examples["vendor_roll"]
    study = Study.grid("Case4", {"controller.tension_ref": ["0.3 kgf", "0.5 kgf"]}, record=("plant.tension",))
    out = tmp_path / "s.parquet"
    table = sweep(study, out, workers=1, plant=fmu, controller=controller_fmu, progress=False, log=print, **opts)
    rows = table.to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok"], rows
    runs = plan(study, fmu, controller_fmu, plant_map=opts["plant_map"]).runs()
    assert [r["run_id"] for r in rows] == [r["run_id"] for r in runs]
    for row, t_ref in zip(rows, (0.3 * 9.80665, 0.5 * 9.80665)):
        fresh = sim(Scenario("Case4", t_ref=t_ref), fmu, **opts)
        traj = pq.read_table(out.with_name("s.parquet.trajectories") / f"{row['run_id']}.parquet")
        assert traj["plant.tension"].to_numpy().tolist() == fresh["plant.tension"].tolist()
        assert row["final_tension"] == fresh["plant.tension"][-1]
