"""The design tool (`webtension design`) against python-control and the coupled FMUs.

The Rust tool writes its transfer functions (coefficients), frequency responses, margins,
crossings and poles as JSON; python-control recomputes all of them from the coefficients
(and from the closed-loop state-space matrices) and must agree to 1e-6 relative. The .ssv
it writes is read with FMPy's SSP reader (schema-validated) and applied to the controller
FMU in a coupled start-up, which must give the Case 4 results of docs/model.md §5.
"""

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

import control as ct

REPO = Path(__file__).resolve().parent.parent
BIN = REPO / "target" / "release" / "webtension"
RTOL = 1e-6


def _binary():
    # always ask cargo: a no-op when up to date, a rebuild when the design code changed
    subprocess.run(["cargo", "build", "--release", "-p", "webtension-cli", "--bin", "webtension"], cwd=REPO, check=True)
    return BIN


@pytest.fixture(scope="module")
def design_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("design")
    js = out / "design.json"
    ssv = out / "controller.ssv"
    r = subprocess.run(
        [str(_binary()), "design", "--out", str(out), "--json", str(js), "--ssv", str(ssv), "--friction", "model"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return out, json.loads(js.read_text()), ssv, r.stdout


def _tf(rep):
    return ct.tf(rep["num"], rep["den"])


def _complex(resp):
    return np.asarray(resp["re"]) + 1j * np.asarray(resp["im"])


def _close(a, b, rtol=RTOL):
    a, b = np.asarray(a, dtype=complex), np.asarray(b, dtype=complex)
    err = np.abs(a - b) / np.maximum(np.abs(b), 1e-300)
    assert np.all(err <= rtol), f"max relative error {err.max():.3e}"


def _num(x):
    return math.inf if x is None else x


def _all_tfs(d):
    return {
        "G_t": d["tension"]["plant"],
        "L_t": d["tension"]["loop_gain"],
        "G_s": d["speed"]["plant"],
        "L_s": d["speed"]["loop_gain"],
        "T/T_ref": d["mimo"]["t_over_tref"],
        "w_r/w_r,ref": d["mimo"]["wr_over_wref"],
        "T/d_ecc": d["mimo"]["t_over_ecc"],
    }


def test_frequency_responses_match_python_control(design_run):
    _, j, _, _ = design_run
    for name, rep in _all_tfs(j["design"]).items():
        omega = np.asarray(rep["response"]["omega"])
        fr = ct.frequency_response(_tf(rep), omega)
        assert len(fr.omega) == len(omega), name
        _close(_complex(rep["response"]), fr.complex)
        _close(rep["response"]["mag"], fr.magnitude)


def test_closed_mimo_loop_matches_python_control_state_space(design_run):
    _, j, _, _ = design_run
    m = j["design"]["mimo"]
    A, B, C = (np.asarray(m[k]) for k in ("A", "B", "C"))
    sys = ct.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
    # eigenvalues of the closed loop (26)
    eig = np.linalg.eigvals(A)
    mine = np.array([complex(*p) for p in m["eigenvalues"]])
    for z in eig:
        assert np.min(np.abs(mine - z)) <= RTOL * abs(z), z
    # T/T_ref (Fig. 12), ω_r/ω_r,ref (Fig. 13), tension per eccentricity torque
    for (o, i), key in (((0, 0), "t_over_tref"), ((1, 1), "wr_over_wref"), ((0, 2), "t_over_ecc")):
        rep = m[key]
        omega = np.asarray(rep["response"]["omega"])
        fr = ct.frequency_response(sys[o, i], omega)
        _close(_complex(rep["response"]), np.squeeze(fr.complex))
        # the coefficients' poles are the closed-loop eigenvalues
        p = np.sort_complex(np.asarray([complex(*q) for q in rep["poles"]]))
        _close(p, np.sort_complex(eig))
    # the open-loop (23) eigenvalues
    lin = j["design"]["linear"]
    e = np.linalg.eigvals(np.asarray(lin["A"]))
    mine = np.array([complex(*p) for p in lin["eigenvalues"]])
    for z in e:
        assert np.min(np.abs(mine - z)) <= RTOL * abs(z), z


@pytest.mark.parametrize("loop", ["tension", "speed"])
def test_margins_and_crossings_match_python_control(design_run, loop):
    _, j, _, _ = design_run
    rep = j["design"][loop]
    L = _tf(rep["loop_gain"])
    mine = rep["margins"]
    gm, pm, wpc, wgc = ct.margin(L)
    assert _num(mine["gm"]) == pytest.approx(gm, rel=RTOL) if math.isfinite(gm) else mine["gm"] is None
    assert mine["pm_deg"] == pytest.approx(pm, rel=RTOL)
    assert mine["w_gc"] == pytest.approx(wgc, rel=RTOL)
    if math.isfinite(gm):
        assert mine["w_pc"] == pytest.approx(wpc, rel=RTOL)
    GM, PM, SM, W180, WC, WSTAB = ct.stability_margins(L, returnall=True)
    # every 0 dB crossing, with its phase margin
    wc = [c["omega"] for c in mine["gain_crossings"]]
    pms = [c["phase_margin_deg"] for c in mine["gain_crossings"]]
    assert len(wc) == len(WC), (wc, WC)
    assert wc == pytest.approx(sorted(WC), rel=RTOL)
    order = np.argsort(WC)
    assert pms == pytest.approx(list(np.asarray(PM)[order]), rel=RTOL)
    # every −180° crossing (positive frequencies)
    w180 = [w for w in W180 if w > 0]
    assert [c["omega"] for c in mine["phase_crossings"]] == pytest.approx(sorted(w180), rel=RTOL)
    # stability margin min |1 + L|
    assert mine["sm"] == pytest.approx(float(np.min(SM)), rel=RTOL)
    # the tension loop's resonance gives three 0 dB crossings
    if loop == "tension":
        assert len(wc) == 3
        assert pm == pytest.approx(50.0, abs=1e-6)


def test_poles_of_the_loops_match_python_control(design_run):
    _, j, _, _ = design_run
    for _name, rep in _all_tfs(j["design"]).items():
        p = np.sort_complex(ct.poles(_tf(rep)))
        mine = np.sort_complex(np.asarray([complex(*q) for q in rep["poles"]]))
        _close(mine, p)


def test_report_plots_and_gains(design_run):
    out, j, ssv, stdout = design_run
    for f in (
        "bode_tension.png",
        "bode_speed.png",
        "loop_tension.png",
        "loop_speed.png",
        "roll_life_margins.png",
        "eccentricity.png",
        "friction_fit.png",
    ):
        data = (out / f).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, f
    assert "no frequency has the required phase" in stdout
    g = j["design"]["gains"]
    ob = j["design"]["observer"]
    spec = {"K_pt": 0.04413, "K_it": 0.5019, "K_ps": 0.3686, "K_is": 2.580}
    for k, v in spec.items():
        assert g[k] == pytest.approx(v, rel=5e-3), k
    for k, v in {"K_po": 9.807e-3, "K_io": 3.269e-2, "T_f": 0.015}.items():
        assert ob[k] == pytest.approx(v, rel=5e-3), k
    fr = j["friction"]
    assert fr["b"] == pytest.approx(4.9033e-4, rel=0.02)
    assert fr["C"] == pytest.approx(0.034323, rel=0.02)


def _ssv_overrides(path):
    from fmpy.ssp.ssd import read_ssv

    ps = read_ssv(str(path))  # validates against the SSP schema
    conv = {"Real": float, "Integer": int, "Boolean": lambda v: v in ("true", "1")}
    return tuple((p.name, conv[p.type](p.value)) for p in ps.parameters)


def test_written_parameter_file_gives_case_4(design_run, fmus):
    from webtension_cosim.scenarios import REFERENCE_KGF, REFERENCE_TIMES, REFERENCE_TOLERANCE_KGF, Scenario, to_kgf
    from webtension_cosim.simulation import simulate, value_at

    _, j, ssv, _ = design_run
    overrides = _ssv_overrides(ssv)
    names = dict(overrides)
    assert names["feedback"] == 1 and names["inertia_compensation"] is True
    assert names["K_pt"] == pytest.approx(j["design"]["gains"]["K_pt"], rel=1e-15)
    r = simulate(Scenario(case="Case4", controller=overrides), *fmus)
    got = [to_kgf(value_at(r, "plant.tension", t)) for t in REFERENCE_TIMES]
    for t, g, ref in zip(REFERENCE_TIMES, got, REFERENCE_KGF["Case4"]):
        assert g == pytest.approx(ref, abs=REFERENCE_TOLERANCE_KGF), f"t({t} s) = {g:.4f} kgf, docs/model.md §5: {ref}"
    # E4: within ≈ ±0.3 N of t_ref most of the time
    dev = np.abs(r["plant.tension"] - 0.5 * 9.80665)
    assert np.mean(dev <= 0.3) > 0.9
