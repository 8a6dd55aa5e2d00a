"""Case 5 through the FMUs (docs/model.md §6, docs/case5.md): friction identified online.

The numbers asserted are the issue's requirements, with the spec's friction (docs/model.md §4):
b and C within 10 % of the plant's by 7 s; over 5-10 s the largest tension deviation at most
1.2x Case 4's; after the plant's Coulomb friction doubles at 8 s, Ĉ within 10 % of the new C by
9 s and the RMS tension error over 10-20 s at most 2x Case 4's steady one; the estimates part of
the FMU state.  The robustness map's test checks what the regression of §6.1 predicts when the
equal-friction assumption fails.
"""

import numpy as np
import pytest

from webtension_cosim import case5
from webtension_cosim.scenarios import CASES, Scenario, from_kgf
from webtension_cosim.simulation import make_system, scenario_start_values, value_at, window

B = 4.9033e-4  # N·m·s/rad, the plant's bearing friction b_u = b_r (docs/model.md §4)
C = 0.034323  # N·m, the plant's Coulomb friction C_u = C_r = C_su = C_sr (docs/model.md §4)
R_U0 = 0.035  # m
KGF = (0.3, 0.5, 0.8)
REC = case5.RECORD5


def _dev_max(r, t_ref, t0, t1):
    w = window(r, t0, t1)
    return np.max(np.abs(w["plant.tension"] - t_ref))


def _dev_rms(r, t_ref, t0, t1):
    w = window(r, t0, t1)
    return np.sqrt(np.mean((w["plant.tension"] - t_ref) ** 2))


def test_case5_is_case4_without_friction_knowledge(fmus):
    """Case 5 = Case 4's settings with b_hat = C_hat = 0 and friction_adaptation on; the plant starts as
    in Case 1: t(0) = t_ref + C_su/R_u0 (docs/model.md §5.2 with C_hat = 0)."""
    c4, c5 = dict(CASES["Case4"]), dict(CASES["Case5"])
    assert c5.pop("friction_adaptation") is True
    assert (c5.pop("b_hat"), c5.pop("C_hat")) == (0.0, 0.0)
    assert {k: v for k, v in c4.items() if k not in ("b_hat", "C_hat")} == c5
    for kgf in KGF:
        sv = scenario_start_values(Scenario("Case5", t_ref=f"{kgf} kgf"), *fmus)
        assert sv["controller"]["friction_adaptation"] is True
        assert sv["plant"]["tension_0"] == pytest.approx(from_kgf(kgf) + C / R_U0, rel=1e-5)  # C to 5 digits
        one = scenario_start_values(Scenario("Case1", t_ref=f"{kgf} kgf"), *fmus)
        assert sv["plant"]["tension_0"] == one["plant"]["tension_0"]


@pytest.mark.parametrize("kgf", KGF)
def test_estimates_reach_the_plant_friction_by_7s(sim, kgf):
    r = sim(Scenario("Case5", t_ref=f"{kgf} kgf"), record=REC)
    # rolls at rest (0-2 s): nothing to learn, the observer keeps the initial b_hat = C_hat = 0
    rest = window(r, 0.0, 2.0)
    assert np.all(rest["controller.b_est"] == 0.0) and np.all(rest["controller.C_est"] == 0.0)
    late = window(r, 7.0, 10.0)
    assert np.max(np.abs(late["controller.b_est"] / B - 1)) <= 0.10
    assert np.max(np.abs(late["controller.C_est"] / C - 1)) <= 0.10


@pytest.mark.parametrize("kgf", KGF)
def test_tension_over_5_to_10s_within_1_2x_case4(sim, kgf):
    t_ref = from_kgf(kgf)
    r5 = sim(Scenario("Case5", t_ref=t_ref), record=REC)
    r4 = sim(Scenario("Case4", t_ref=t_ref), record=REC)
    m5, m4 = _dev_max(r5, t_ref, 5.0, 10.0), _dev_max(r4, t_ref, 5.0, 10.0)
    assert m5 <= 1.2 * m4, f"Case 5 {m5:.4f} N vs Case 4 {m4:.4f} N"


def test_the_study_reports_the_measured_figures(sim, plant_info):
    """The main job's Case 5 block (case5.study_rows) is the measurement above, set point by set point."""
    results = {}
    for kgf in KGF:
        for case in ("Case4", "Case5"):
            results[(case, kgf)] = sim(Scenario(case, t_ref=from_kgf(kgf)), record=REC)
    rows = case5.study_rows(results, plant_info)
    assert [r["t_ref_kgf"] for r in rows] == list(KGF)
    for row, kgf in zip(rows, KGF):
        r5, r4 = results[("Case5", kgf)], results[("Case4", kgf)]
        i7 = int(np.argmin(np.abs(r5["time"] - 7.0)))
        assert row["b_est_7s"] == r5["controller.b_est"][i7] and row["C_est_7s"] == r5["controller.C_est"][i7]
        assert row["b_error_7s"] == pytest.approx(r5["controller.b_est"][i7] / B - 1, abs=1e-4)
        assert row["max_dev_5_10_case5_N"] == _dev_max(r5, from_kgf(kgf), 5.0, 10.0)
        assert row["max_dev_5_10_case4_N"] == _dev_max(r4, from_kgf(kgf), 5.0, 10.0)
        assert row["estimates_ok"] and row["deviation_ok"]
    text = case5.format_study(rows)
    assert all(f"{kgf:.1f} kgf" in text for kgf in KGF)


# ----------------------------------------------------------------------------- drift


@pytest.fixture(scope="module")
def drift(fmus):
    return case5.drift(*fmus)


def test_drift_C_est_follows_within_1s(drift):
    runs, _ = drift
    r5 = runs["Case5"]
    assert value_at(r5, "controller.C_est", 8.0) == pytest.approx(C, rel=0.10)  # before the change
    assert value_at(r5, "controller.C_est", 9.0) == pytest.approx(2 * C, rel=0.10)
    # and it stays there: nothing after 9 s is outside 10 % of the new C
    assert np.max(np.abs(window(r5, 9.0, 20.0)["controller.C_est"] / (2 * C) - 1)) <= 0.10


def test_drift_tension_error_within_2x_case4_steady(drift):
    runs, figures = drift
    t_ref = from_kgf(0.5)
    e5 = _dev_rms(runs["Case5"], t_ref, 10.0, 20.0)
    e4 = _dev_rms(runs["Case4 steady"], t_ref, 10.0, 20.0)
    stale = _dev_rms(runs["Case4 stale"], t_ref, 10.0, 20.0)
    assert e5 <= 2.0 * e4, f"Case 5 {e5:.4f} N vs Case 4 steady {e4:.4f} N"
    # the change is real: Case 4 holding the stale C_hat sits about ΔC/R_u ≈ 1.2 N above (> 2x)
    assert stale > 2.0 * e4
    # before the change the two Case 4 runs are the same run
    np.testing.assert_array_equal(
        window(runs["Case4 stale"], 0.0, 8.0)["plant.tension"], window(runs["Case4 steady"], 0.0, 8.0)["plant.tension"]
    )
    assert (
        figures["rms_case5_N"] == e5 and figures["rms_case4_steady_N"] == e4 and figures["rms_case4_stale_N"] == stale
    )
    assert figures["follow_ok"] and figures["rms_ok"]


def test_friction_scaling_keeps_static_above_coulomb(fmus):
    """Up: static friction first; down: Coulomb first. The plant refuses C_s < C at any single set."""
    system = make_system(Scenario("Case4"), *fmus)
    try:
        system.run(0.01, 1e-3)
        before, after = case5.scale_friction(system, 2.0)
        assert after == pytest.approx({n: 2 * v for n, v in before.items()})
        case5.scale_friction(system, 0.5)
        assert {n: system.get(f"plant.{n}") for n in before} == pytest.approx(before)
        with pytest.raises(Exception):  # noqa: B017 - the FMU's refusal, whatever FMPy raises for it
            system.set("plant.C_u", 2 * before["C_su"])
    finally:
        system.terminate()


# ----------------------------------------------------------------------------- FMU state


def test_estimates_round_trip_through_a_serialized_state(fmus):
    sc = Scenario("Case5")
    system = make_system(sc, *fmus)
    first = system.run(6.0, 1e-3, record=REC)
    # the estimates are learnt and in use by 6 s: a state that carries them
    assert first["controller.C_est"][-1] == pytest.approx(C, rel=0.10)
    slaves = {n: c.slave for n, c in system.components.items()}
    blobs = {n: bytes(s.serializeFMUstate(s.getFMUstate())) for n, s in slaves.items()}
    clock = (system.time, system._clock)
    rest = system.run(10.0, 1e-3, record=REC)
    system.terminate()
    again = make_system(sc, *fmus)
    try:
        assert again.components["controller"].get_value("C_est") == 0.0  # a fresh instance knows nothing
        for n, comp in again.components.items():
            comp.slave.setFMUstate(comp.slave.deSerializeFMUstate(blobs[n]))
        assert again.components["controller"].get_value("C_est") == first["controller.C_est"][-1]
        assert again.components["controller"].get_value("b_est") == first["controller.b_est"][-1]
        again.time, again._clock = clock
        replay = again.run(10.0, 1e-3, record=REC)
    finally:
        again.terminate()
    for name in rest.dtype.names:
        np.testing.assert_array_equal(rest[name], replay[name], err_msg=name)


# ----------------------------------------------------------------------------- robustness


@pytest.fixture(scope="module")
def small_map(fmus, tmp_path_factory):
    """The small map (5x5 friction ratios at the nominal inertia, both cases: 50 runs) through sweep()."""
    points = case5.map_grid(case5.SMALL_FRICTION_RATIOS, (1.0,), ())
    rows = case5.robustness(tmp_path_factory.mktemp("map"), *fmus, points=points, workers=2, progress=False)
    return {(r["b_ratio"], r["C_ratio"]): r for r in rows}


def test_map_at_equal_friction_is_the_case5_run(small_map, sim):
    """At b_r = b_u, C_r = C_u the map's runs are the study's Case 5 and Case 4 runs, and meet 1.2x."""
    t_ref = from_kgf(0.5)
    nominal = small_map[(1.0, 1.0)]
    assert nominal["case5_max_dev_5_10_N"] == _dev_max(sim(Scenario("Case5"), record=REC), t_ref, 5.0, 10.0)
    assert nominal["case4_max_dev_5_10_N"] == _dev_max(sim(Scenario("Case4"), record=REC), t_ref, 5.0, 10.0)
    assert nominal["ratio_max_dev_5_10"] <= 1.2


def test_map_case4_does_not_see_the_rewind_friction(small_map):
    """Case 4's offline b_hat, C_hat are the unwind's true values at every point: its deviation over
    5-10 s is the same (within 1 %) whatever the rewind's friction."""
    m4 = np.array([r["case4_max_dev_5_10_N"] for r in small_map.values()])
    assert np.max(m4) <= 1.01 * np.min(m4)


def test_map_estimates_are_the_lever_arm_weighted_friction(small_map, sim):
    """docs/model.md §6.1 with unequal friction: R_r T_fu + R_u T_fr = b_eff φ₁ + C_eff φ₂ where the
    rewind's share is w_C = R_u/(R_u + R_r) of C and (V_u = V_r) w_b = R_u²/(R_u² + R_r²) of b.  Over the
    ramp (2-7 s), where b and C are separated, these weights run from their start to their 7 s values;
    the estimates at 7 s must move with C_r/C_u (b_r/b_u) by a weight in that range (0.01 slack)."""
    r = sim(Scenario("Case5"), record=REC)
    radii = [(value_at(r, "plant.R_u", t), value_at(r, "plant.R_r", t)) for t in (2.0, 7.0)]
    w_C = sorted(Ru / (Ru + Rr) for Ru, Rr in radii)
    w_b = sorted(Ru**2 / (Ru**2 + Rr**2) for Ru, Rr in radii)
    nominal = small_map[(1.0, 1.0)]
    for ratio in case5.SMALL_FRICTION_RATIOS:
        if ratio == 1.0:
            continue
        wc = (small_map[(1.0, ratio)]["case5_C_est_7s_over_C_u"] - nominal["case5_C_est_7s_over_C_u"]) / (ratio - 1)
        wb = (small_map[(ratio, 1.0)]["case5_b_est_7s_over_b_u"] - nominal["case5_b_est_7s_over_b_u"]) / (ratio - 1)
        assert w_C[0] - 0.01 <= wc <= w_C[1] + 0.01, f"C_r/C_u = {ratio}: rewind weight {wc:.4f}, range {w_C}"
        assert w_b[0] - 0.01 <= wb <= w_b[1] + 0.01, f"b_r/b_u = {ratio}: rewind weight {wb:.4f}, range {w_b}"


def test_map_case5_is_worse_where_both_rolls_differ_the_same_way(small_map):
    """With both of the rewind's coefficients 40 % off, the weighted estimates miss the unwind's friction
    by about 0.3 C/R + 0.3 b ω/R (≈ 0.8 N at full speed, docs/case5.md): Case 5 is more than 1.2x Case 4."""
    for corner in ((0.6, 0.6), (1.4, 1.4)):
        assert small_map[corner]["ratio_max_dev_5_10"] > 1.2, corner


def test_model_md_case5_row_is_the_study_output(sim):
    """docs/model.md §6.3 quotes the main job's Case 5 row (tension in kgf at 0.5 kgf, 3 decimals)."""
    from pathlib import Path

    from webtension_cosim.scenarios import REFERENCE_TIMES, to_kgf

    text = (Path(__file__).resolve().parent.parent / "docs" / "model.md").read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| 5 (measured) |")]
    assert len(rows) == 1
    quoted = [cell.strip() for cell in rows[0].strip("|").split("|")[1:]]
    r = sim(Scenario("Case5"), record=REC)
    assert quoted == [f"{to_kgf(value_at(r, 'plant.tension', t)):.3f}" for t in REFERENCE_TIMES]
