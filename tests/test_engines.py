"""The two engines, FMPy (``engine="fmpy"``, the reference) and the core's own
(``engine="native"``), give the same result table and the same trajectories to the last bit: on
the paper's cases and on the example third-party plant through its mapping file. Only what
describes the execution may differ: the wall and set-up times and the worker's name."""

import struct

import pyarrow.parquet as pq
import pytest

from webtension_cosim import Study, sweep
from webtension_cosim.results import read_table

EXECUTION = {"wall_s", "setup_s", "worker"}
RECORD = ("plant.tension", "plant.omega_u", "plant.omega_r", "controller.u_u", "controller.u_r")


def _bits(v):
    """A cell as comparable bits: floats by their IEEE 754 pattern (NaN == NaN, -0.0 != 0.0)."""
    return struct.pack("<d", v) if isinstance(v, float) else v


def _tables(study, tmp_path, **kw):
    out = {}
    for engine in ("fmpy", "native"):
        path = tmp_path / f"{engine}.parquet"
        sweep(study, path, engine=engine, progress=False, log=lambda _: None, **kw)
        out[engine] = path
    return out["fmpy"], out["native"]


def _assert_bit_identical(a_path, b_path):
    a, b = pq.read_table(a_path), pq.read_table(b_path)
    assert a.column_names == b.column_names
    assert a.num_rows == b.num_rows > 0
    compared = 0
    for name in a.column_names:
        if name in EXECUTION:
            continue
        x, y = a.column(name).to_pylist(), b.column(name).to_pylist()
        assert [_bits(v) for v in x] == [_bits(v) for v in y], name
        compared += 1
    assert a.schema.metadata[b"webtension.study"] == b.schema.metadata[b"webtension.study"]
    for run_id in a.column("run_id").to_pylist():
        ta = pq.read_table(a_path.with_name(a_path.name + ".trajectories") / f"{run_id}.parquet")
        tb = pq.read_table(b_path.with_name(b_path.name + ".trajectories") / f"{run_id}.parquet")
        assert ta.column_names == tb.column_names and ta.num_rows == tb.num_rows > 1000
        for name in ta.column_names:
            assert ta.column(name).to_numpy().tobytes() == tb.column(name).to_numpy().tobytes(), (run_id, name)
    return compared


@pytest.mark.parametrize("case", ["Case1", "Case2", "Case3", "Case4", "LC", "Case5"])
def test_the_paper_cases_give_the_same_table_with_either_engine(fmus, case, tmp_path):
    study = Study.grid(case, {"controller.tension_ref": ["0.3 kgf", "0.5 kgf"]}, record=RECORD)
    fmpy_table, native_table = _tables(study, tmp_path, plant=fmus[0], controller=fmus[1])
    rows = pq.read_table(fmpy_table).to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok"], rows
    assert _assert_bit_identical(fmpy_table, native_table) > 10
    # the table as a DataFrame (pandas is a dependency of the package)
    df = read_table(native_table).to_pandas()
    assert list(df["status"]) == ["ok", "ok"] and df["final_tension"].dtype == "float64"


def test_the_vendor_plant_gives_the_same_table_with_either_engine(vendor_fmu, vendor_map, controller_fmu, tmp_path):
    """VendorRoll (pythonfmu: its own names and units) through vendor_roll.map.toml."""
    study = Study.grid(
        "Case4",
        {"controller.tension_ref": ["0.3 kgf", "0.5 kgf"], "controller.C_hat": ["0.8x", "1.2x"]},
        stop_time=4.0,
        record=("plant.tension",),
    )
    fmpy_table, native_table = _tables(
        study, tmp_path, plant=vendor_fmu, controller=controller_fmu, plant_map=vendor_map
    )
    rows = pq.read_table(fmpy_table).to_pylist()
    assert [r["status"] for r in rows] == ["ok"] * 4, rows
    assert 0.25 * 9.80665 < rows[0]["final_tension"] < 0.35 * 9.80665  # N, through the kN mapping
    assert _assert_bit_identical(fmpy_table, native_table) > 10
