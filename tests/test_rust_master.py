"""`webtension run` (the Rust master, crates/core/src/) against the FMPy harness (master.py).

The Rust master reads the system from dist/WebTensionSystem.ssp (the .ssd of each case and its
.ssv parameter sets) and must give, at every communication point, the very doubles the
harness gives for the same case: the same start values, the same Gauss-Seidel order, the
same values passed in the same calls.  Also: a third-party FMU (the pythonfmu plant), unit
conversions on connections (ssc:LinearTransformation, kgf to N), and the refusals (an
incompatible connection, an algebraic loop, an unknown variable), each before any run,
exit code 2, naming what is wrong.
"""

import os
import re
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from webtension_cosim.scenarios import RECORD, Scenario
from webtension_cosim.simulation import simulate

REPO = Path(__file__).resolve().parent.parent
BIN = REPO / "target" / "release" / "webtension"


@pytest.fixture(scope="session")
def rust_master():
    """target/release/webtension (built by ./build-fmu; built here if missing)."""
    if not BIN.exists():
        subprocess.run(
            ["cargo", "build", "--release", "--locked", "-p", "webtension-cli", "--bin", "webtension"],
            cwd=REPO,
            check=True,
        )
    return str(BIN)


def run_rust(rust_master, *args, env=None):
    return subprocess.run([rust_master, "run", *map(str, args)], capture_output=True, text=True, env=env)


def table(path) -> dict:
    t = pq.read_table(path)
    return {n: t.column(n).to_numpy() for n in t.column_names}


def assert_bits_equal(rust: dict, harness: np.ndarray, names):
    assert list(rust) == ["time", *names]
    for n in ["time", *names]:
        a, b = np.ascontiguousarray(rust[n]), np.ascontiguousarray(harness[n])
        assert a.shape == b.shape, n
        diff = np.flatnonzero(a.view(np.uint64) != b.view(np.uint64))
        assert diff.size == 0, f"{n}: first difference at row {diff[0]}: {a[diff[0]]!r} vs {b[diff[0]]!r}"


@pytest.mark.parametrize("case", ["Case4", "LC", "Case1"])
def test_the_rust_master_gives_the_harness_doubles(rust_master, ssp_file, fmus, sim, tmp_path, case):
    out = tmp_path / f"{case}.parquet"
    r = run_rust(rust_master, ssp_file, "--variant", case, "--record", ",".join(RECORD), "--out", out)
    assert r.returncode == 0, r.stderr
    ours = table(out)
    assert len(ours["time"]) == 10001
    assert_bits_equal(ours, sim(Scenario(case)), RECORD)


def test_csv_carries_the_same_doubles(rust_master, ssp_file, sim, tmp_path):
    out = tmp_path / "case4.csv"
    names = ("plant.tension", "controller.u_u")
    r = run_rust(rust_master, ssp_file, "--record", ",".join(names), "--out", out)
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == "time,plant.tension,controller.u_u"
    cols = list(zip(*[[float(x) for x in line.split(",")] for line in lines[1:]]))
    harness = sim(Scenario("Case4"))
    for j, n in enumerate(("time", *names)):
        assert list(cols[j]) == harness[n].tolist(), n


def test_set_with_a_unit_string_is_the_harness_run_with_that_set_point(rust_master, ssp_file, fmus, tmp_path):
    """--set overrides the SSP's bindings: the set point in kgf, and the plant's initial tension
    the harness derives from it (the SSP's is that of 0.5 kgf)."""
    from webtension_cosim.simulation import scenario_start_values

    sc = Scenario("Case4", t_ref="0.3 kgf", stop_time=2.0)
    t0 = scenario_start_values(sc, *fmus)["plant"]["tension_0"]
    out = tmp_path / "t.parquet"
    sets = ["--set", "controller.tension_ref=0.3 kgf", "--set", f"plant.tension_0={t0!r}"]
    r = run_rust(rust_master, ssp_file, *sets, "--stop", "2 s", "--record", "plant.tension", "--out", out)
    assert r.returncode == 0, r.stderr
    harness = simulate(sc, *fmus, record=("plant.tension",))
    assert_bits_equal(table(out), harness, ("plant.tension",))
    assert harness["plant.tension"][-1] == pytest.approx(0.3 * 9.80665, abs=0.1)


def test_a_stop_time_off_the_grid_ends_with_a_shorter_step(rust_master, ssp_file, fmus, tmp_path):
    from webtension_cosim.simulation import make_system

    out = tmp_path / "t.parquet"
    r = run_rust(rust_master, ssp_file, "--stop", "0.0105", "--record", "plant.tension", "--out", out)
    assert r.returncode == 0, r.stderr
    system = make_system(Scenario("Case4"), *fmus)
    try:
        harness = system.run(0.0105, 1e-3, record=("plant.tension",))
    finally:
        system.terminate()
    assert_bits_equal(table(out), harness, ("plant.tension",))
    assert table(out)["time"][-1] == 0.0105


# ------------------------------------------------------------------ a third-party FMU


def _libpython() -> str | None:
    """The shared libpython of this interpreter (its soname first), if it has one."""
    names = [sysconfig.get_config_var(v) for v in ("INSTSONAME", "LDLIBRARY")]
    for d in (sysconfig.get_config_var("LIBDIR"), "/usr/lib/x86_64-linux-gnu"):
        for name in names:
            if d and name and name.endswith((".so", ".so.1.0")) and (Path(d) / name).exists():
                return str(Path(d) / name)
    return None


def libpython() -> str:
    """_libpython(), or a skip; under the README's test command (WEBTENSION_REQUIRE_FMUS=1) a
    missing libpython is a failure, so the third-party run is never silently left out."""
    lib = _libpython()
    if lib is None:
        if os.environ.get("WEBTENSION_REQUIRE_FMUS") == "1":
            pytest.fail("no shared libpython for this interpreter: the pythonfmu plant cannot be loaded")
        pytest.skip("no shared libpython for this interpreter")
    return lib


@pytest.mark.parametrize("flags", [True, False], ids=["preload", "found"])
def test_the_pythonfmu_plant_runs_under_the_rust_master(
    rust_master, ssp_file, controller_fmu, py_plant_fmu, tmp_path, flags
):
    """pythonfmu's binary embeds the Python of the process that loads it: the Rust master
    loads libpython first, with this interpreter's module path: given (--preload,
    PYTHONHOME/PYTHONPATH), or found without flags (the active environment, VIRTUAL_ENV)."""
    lib = libpython()
    from webtension_cosim.simulation import scenario_start_values

    if flags:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p), PYTHONHOME=sys.base_prefix)
    else:
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONHOME", "PYTHONPATH", "WEBTENSION_PYTHON")}
        env["VIRTUAL_ENV"] = sys.prefix
    out = tmp_path / "py.parquet"
    names = ("plant.tension", "plant.omega_u", "controller.u_u")
    # this plant declares its own nominal friction (C_u, b_u): the case's C_hat, b_hat follow it
    starts = scenario_start_values(Scenario("Case4"), py_plant_fmu, controller_fmu, assume_no_feedthrough=True)
    sets = []
    for inst, values in starts.items():
        for name, value in values.items():
            if name != "tension_meas":  # connected: the master passes the plant's tension
                text = str(value).lower() if isinstance(value, bool) else repr(value)
                sets += ["--set", f"{inst}.{name}={text}"]
    r = run_rust(
        rust_master,
        ssp_file,
        *sets,
        "--fmu",
        f"plant={py_plant_fmu}",
        "--assume-no-feedthrough",
        "plant",
        *(["--preload", lib] if flags else []),
        "--record",
        ",".join(names),
        "--out",
        out,
        env=env,
    )
    assert r.returncode == 0, r.stderr
    harness = simulate(Scenario("Case4"), py_plant_fmu, controller_fmu, record=names, assume_no_feedthrough=True)
    assert_bits_equal(table(out), harness, names)


def test_a_pythonfmu_plant_without_a_python_environment_is_refused_saying_what_to_give(
    rust_master, ssp_file, py_plant_fmu, tmp_path
):
    """No environment with pythonfmu to be found (an interpreter without it, and no
    --preload): the run is refused before it starts (exit status 2), with what was tried and
    what to give instead."""
    bare = tmp_path / "python"
    bare.write_text("#!/bin/sh\nexit 3\n")
    bare.chmod(0o755)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONHOME", "PYTHONPATH", "VIRTUAL_ENV")}
    env["WEBTENSION_PYTHON"] = str(bare)
    r = run_rust(rust_master, ssp_file, "--fmu", f"plant={py_plant_fmu}", "--assume-no-feedthrough", "plant", env=env)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "a pythonfmu model needs a Python environment with pythonfmu" in r.stderr, r.stderr
    assert str(bare) in r.stderr and "WEBTENSION_PYTHON" in r.stderr and "--preload" in r.stderr, r.stderr
    assert "panicked" not in r.stderr and "ran " not in r.stdout


def _start_sets(starts: dict) -> list:
    """--set arguments of scenario_start_values (the connected tension_meas left to the connection)."""
    sets = []
    for inst, values in starts.items():
        for name, value in values.items():
            if name != "tension_meas":
                text = str(value).lower() if isinstance(value, bool) else repr(value)
                sets += ["--set", f"{inst}.{name}={text}"]
    return sets


@pytest.mark.parametrize("system", ["ssp", "connect"])
def test_a_mapped_vendor_plant_gives_the_harness_doubles(
    rust_master, ssp_file, controller_fmu, vendor_fmu, vendor_map, tmp_path, system
):
    """Case 4 on VendorRoll (kN, rpm, deg, mV, mm, m/min) through vendor_roll.map.toml: the
    Rust master couples it by contract names, converting on the connections, the start values
    (--set plant.tension_0 in N reaches web_force_start in kN) and the recorded outputs as
    master.py does, so every recorded double equals the harness's.  ``system``: the SSP's
    connections (its plant connectors in the contract's units), or --fmu and --connect alone."""
    lib = libpython()
    from webtension_cosim.simulation import scenario_start_values

    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p), PYTHONHOME=sys.base_prefix)
    out = tmp_path / "vendor.parquet"
    names = ("plant.tension", "plant.omega_u", "plant.theta_r", "plant.v_r", "plant.R_u", "controller.u_u")
    starts = scenario_start_values(Scenario("Case4"), vendor_fmu, controller_fmu, plant_map=vendor_map)
    assert "tension_0" in starts["plant"]  # a start value through the mapping
    args = ["--fmu", f"plant={vendor_fmu}", "--map", vendor_map, "--preload", lib]
    if system == "ssp":
        args = [ssp_file, *args]
    else:
        from webtension_cosim.scenarios import PLANT_CONTROLLER

        args += ["--fmu", f"controller={controller_fmu}", "--stop", "10", "--step", "1 ms"]
        args += [f"--connect={a}={b}" for a, b in PLANT_CONTROLLER]
    r = run_rust(rust_master, *args, *_start_sets(starts), "--record", ",".join(names), "--out", out, env=env)
    assert r.returncode == 0, r.stderr
    harness = simulate(Scenario("Case4"), vendor_fmu, controller_fmu, record=names, plant_map=vendor_map)
    assert_bits_equal(table(out), harness, names)
    assert harness["plant.tension"][0] == pytest.approx(4.903325, rel=1e-15)  # N, not kN


def _vendor_map(vendor_map, dest, edit) -> Path:
    text = Path(vendor_map).read_text()
    dest.write_text(edit(text))
    return dest


@pytest.mark.parametrize(
    "edit, says",
    [
        (
            lambda t: t.replace('tension = "web_force"', 'tension = "web_forse"'),
            "tension: the mapping names 'web_forse', but VendorRoll has no variable 'web_forse'",
        ),
        (
            lambda t: t.replace('tension = "web_force"', 'tension = "unwind_radius"').replace(
                'R_u = "unwind_radius"\n', ""
            ),
            "tension (unwind_radius): unit 'mm' (<UnitDefinitions>) is m, expected N (kg m s^-2)",
        ),
        (
            lambda t: t.replace('u_u = "unwind_drive"', 'u_u = { name = "unwind_drive", unit = "furlong" }'),
            "[variables] u_u: unknown unit 'furlong'",
        ),
        (
            lambda t: t.replace('u_u = "unwind_drive"', 'u_u = { name = "unwind_drive", unit = "V" }'),
            "u_u (unwind_drive): the model declares unit 'mV'; the mapping's unit is for a variable that declares no",
        ),
    ],
    ids=["no-such-variable", "wrong-dimension", "undefined-unit", "unit-over-a-declared-one"],
)
def test_a_bad_mapping_is_refused_before_the_run(rust_master, ssp_file, vendor_fmu, vendor_map, tmp_path, edit, says):
    """The core's contract check refuses the plant before the run, naming the entry: exit code 2."""
    bad = _vendor_map(vendor_map, tmp_path / "bad.map.toml", edit)
    r = run_rust(rust_master, ssp_file, "--fmu", f"plant={vendor_fmu}", "--map", bad, "--stop", "0.01")
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert says in r.stderr, r.stderr
    assert "panicked" not in r.stderr and "ran " not in r.stdout


def test_a_mapped_variable_is_named_by_its_contract_name(rust_master, ssp_file, vendor_fmu, vendor_map):
    """Through the mapping, plant.tension_0 is VendorRoll's web_force_start; its own name is
    hidden (as the Python side's view hides it), so a --set by it is refused, naming both."""
    r = run_rust(
        rust_master, ssp_file, "--fmu", f"plant={vendor_fmu}", "--map", vendor_map, "--set", "plant.web_force_start=0.1"
    )
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert "'web_force_start' is the contract's 'tension_0'" in r.stderr and "plant.tension_0" in r.stderr, r.stderr


# ------------------------------------------------------------------ conversions, refusals


def _edit_ssp(src, dest, edit, ssd="SystemStructure.ssd"):
    """A copy of the SSP with its ``ssd`` passed through ``edit`` (text -> text)."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dest, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == ssd:
                data = edit(data.decode()).encode()
            zout.writestr(item, data)
    return dest


TENSION_CONN = 'startElement="plant" startConnector="tension" endElement="controller" endConnector="tension_meas"'


def _connector_unit(text, element, connector, unit):
    """The ssd text with the unit of ``element``'s connector ``connector`` replaced."""
    start = text.index(f'<ssd:Component name="{element}"')
    at = text.index(f'<ssd:Connector name="{connector}"', start)
    end = text.index("</ssd:Connector>", at)
    old = text[at:end]
    new = old.replace('unit="N"', f'unit="{unit}"').replace('unit="V"', f'unit="{unit}"')
    return text[:at] + new + text[end:]


def test_a_linear_transformation_scales_the_connection(rust_master, ssp_file, fmus, tmp_path):
    """factor 1.125, offset 0.25 N on plant.tension -> controller.tension_meas: under load-cell
    feedback (LC) the controller holds 1.125 t + 0.25 at the set point; exactly the harness with
    the same conversion (an alias of the plant's tension)."""
    from webtension_cosim.master import System
    from webtension_cosim.simulation import scenario_start_values

    ssp = _edit_ssp(
        ssp_file,
        tmp_path / "lin.ssp",
        lambda t: re.sub(
            f"<ssd:Connection {TENSION_CONN}\\s*/>",
            f'<ssd:Connection {TENSION_CONN}><ssc:LinearTransformation factor="1.125" offset="0.25"/></ssd:Connection>',
            t,
        ),
        ssd="LC.ssd",
    )
    out = tmp_path / "lin.parquet"
    names = ("plant.tension", "controller.u_u")
    r = run_rust(rust_master, ssp, "--variant", "LC", "--stop", "3", "--record", ",".join(names), "--out", out)
    assert r.returncode == 0, r.stderr
    conns = [(s, d) if d != "controller.tension_meas" else ("plant.tension_scaled", d) for s, d in _pairs()]
    system = System.of(
        {"plant": fmus[0], "controller": fmus[1]},
        conns,
        aliases={"plant": {"tension_scaled": ("tension", 1.125, 0.25)}},
    )
    try:
        system.initialize(scenario_start_values(Scenario("LC"), *fmus))
        harness = system.run(3.0, 1e-3, record=names)
    finally:
        system.terminate()
    assert_bits_equal(table(out), harness, names)
    # on its way to (t_ref - 0.25) / 1.125 = 4.14 N, far below the unconverted loop's t_ref
    assert table(out)["plant.tension"][-1] < 4.903325 - 0.4


def _pairs():
    from webtension_cosim.scenarios import PLANT_CONTROLLER

    return list(PLANT_CONTROLLER)


def test_kgf_to_newton_on_a_connection_is_converted(rust_master, ssp_file, fmus, tmp_path):
    """The plant's tension connector in kgf (an ssd:Units entry), the controller's in N: the
    value is multiplied by 9.80665 on the way (the plant's newtons taken as kgf reach the
    controller 9.8 times too high; Case 4's observer feedback still holds the true tension)."""
    kgf = '<ssc:Unit name="kgf"><ssc:BaseUnit kg="1" m="1" s="-2" factor="9.80665"/></ssc:Unit>'
    ssp = _edit_ssp(
        ssp_file,
        tmp_path / "kgf.ssp",
        lambda t: _connector_unit(t, "plant", "tension", "kgf").replace("<ssd:Units>", "<ssd:Units>" + kgf),
    )
    out = tmp_path / "kgf.parquet"
    r = run_rust(rust_master, ssp, "--stop", "5", "--record", "plant.tension,controller.tension_meas", "--out", out)
    assert r.returncode == 0, r.stderr
    t = table(out)
    # controller.tension_meas is an input: recorded as the controller holds it
    np.testing.assert_array_equal(t["controller.tension_meas"], t["plant.tension"] * 9.80665)
    assert t["controller.tension_meas"][0] == 4.903325 * 9.80665


def test_an_incompatible_connection_is_refused_before_the_run(rust_master, ssp_file, tmp_path):
    ssp = _edit_ssp(ssp_file, tmp_path / "bad.ssp", lambda t: _connector_unit(t, "plant", "tension", "V"))
    out = tmp_path / "never.csv"
    r = run_rust(rust_master, ssp, "--out", out)
    assert r.returncode == 2
    assert "plant.tension -> controller.tension_meas" in r.stderr and "incompatible units" in r.stderr, r.stderr
    assert "'V'" in r.stderr and "'N'" in r.stderr
    assert not out.exists()


def test_an_algebraic_loop_is_refused_naming_it(rust_master, ssp_file, py_plant_fmu, tmp_path):
    """The pythonfmu plant declares no output dependencies (every output depends on every
    input); with the controller's feedthrough that is a loop: refused before loading anything."""
    r = run_rust(rust_master, ssp_file, "--fmu", f"plant={py_plant_fmu}")
    assert r.returncode == 2
    assert "algebraic loop" in r.stderr and "controller, plant" in r.stderr, r.stderr
    assert "plant.tension -> controller.tension_meas" in r.stderr and "controller.u_u -> plant.u_u" in r.stderr


def test_a_run_the_fmu_refuses_exits_1_with_the_fmu_s_message(rust_master, ssp_file, tmp_path):
    """Inputs accepted, the run started: the plant refuses R_u0 below R_core at initialization.
    Exit status 1 (work done, not all of it succeeded), the FMU's reason on stderr, no table."""
    out = tmp_path / "never.csv"
    r = run_rust(rust_master, ssp_file, "--set", "plant.R_u0=0.01", "--out", out)
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert "R_u0" in r.stderr and "R_core" in r.stderr, r.stderr
    assert "panicked" not in r.stderr and not out.exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--set", "controller.no_such=1"], "has no variable 'no_such'"),
        (["--set", "plant.tension_0=0.5 V"], "unit 'V'"),
        (["--set", "controller.tension_meas=3"], "connected input"),
        (["--set", "plant.tension_0=-1"], "below the FMU's min"),
        (["--set", "nobody.x=1"], "no FMU instance 'nobody'"),
        (["--record", "plant.tension,plant.nope"], "has no variable 'nope'"),
        (["--record", "tension"], "not of the form"),
        (["--variant", "Case9"], "no variant 'Case9'"),
        (["--stop", "3 kgf"], "unit 'kgf'"),
        (["--out", "x.txt"], ".csv or a .parquet"),
        (["--fmu", "robot=x.fmu"], "no component 'robot'"),
        (["--map", "no_such.map.toml"], "no_such.map.toml"),
    ],
)
def test_bad_input_is_refused_with_exit_code_2(rust_master, ssp_file, args, message):
    r = run_rust(rust_master, ssp_file, *args)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert message in r.stderr, r.stderr
    assert "panicked" not in r.stderr


def test_every_subcommand_has_help(rust_master):
    for sub in ("run", "sweep"):
        r = subprocess.run([rust_master, sub, "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "Usage:" in r.stdout, (sub, r.stderr)


def test_extracted_fmus_are_cached_once_safely_across_processes(rust_master, ssp_file, tmp_path):
    """The SSP and its two FMUs are unzipped once into the cache (content-addressed folders);
    a second run unzips nothing; four runs at once into an empty cache all succeed and leave
    one folder per archive and no temporary one; a half-written extraction left by a killed
    run (a temporary folder) is never used."""
    cache = tmp_path / "cache"
    env = {**os.environ, "WEBTENSION_CACHE_DIR": str(cache)}
    # a leftover of a run killed while extracting: a temporary folder with a partial FMU
    cache.mkdir()
    stale = cache / ".tmp-00000000000000000000000000000000-1-1"
    (stale / "binaries").mkdir(parents=True)
    args = ("--stop", "0.01", "--record", "plant.tension")
    procs = [
        subprocess.Popen(
            [rust_master, "run", str(ssp_file), *args, "--out", str(tmp_path / f"r{i}.csv")],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(4)
    ]
    for p in procs:
        out, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    results = {(tmp_path / f"r{i}.csv").read_text() for i in range(4)}
    assert len(results) == 1, "the runs sharing the cache gave different results"
    entries = sorted(e.name for e in cache.iterdir() if e != stale)
    assert len(entries) == 3 and all(re.fullmatch(r"[0-9a-f]{32}", e) for e in entries), entries
    assert sorted((cache / e / "modelDescription.xml").is_file() for e in entries) == [False, True, True]
    # a second run finds every extraction and writes none (nothing in the cache changes)
    before = {p: p.stat().st_mtime_ns for p in cache.rglob("*")}
    r = run_rust(rust_master, ssp_file, *args, "--out", tmp_path / "again.csv", env=env)
    assert r.returncode == 0, r.stderr
    assert {p: p.stat().st_mtime_ns for p in cache.rglob("*")} == before
    assert (tmp_path / "again.csv").read_text() in results
