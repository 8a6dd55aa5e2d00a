"""docs/model.md §5 expectations E1-E7 with the default parameters, at communication steps of 1 and 2 ms.

Tolerances: the numbers docs/model.md §5 gives (E4 0.3 N, E5 0.3 N / 0.06 N,
E6 0.07 N, E7 0.5 %).  Where an expectation says only "≈" (E1-E3) the
tolerance is the reference table's 0.01 kgf for a tension, and twice that
for a difference of two tensions (each may be off by 0.01 kgf).
"""

import numpy as np
import pytest

from webtension_cosim.scenarios import T_REF_DEFAULT, T_REF_KGF, Scenario, from_kgf, to_kgf
from webtension_cosim.simulation import value_at, window

TOL = from_kgf(0.01)  # N, the reference table's tolerance for a tension
TOL_DIFF = 2 * TOL  # N, for a difference of two tensions
STEPS = [1e-3, 2e-3]

# docs/model.md §4 plant values used to state the expectations
R_U0, R_CORE, RHO, W, J_FIX = 0.035, 0.0125, 1390.0, 0.01775, 6.783e-4


def run(sim, case, step, t_ref=T_REF_DEFAULT):
    return sim(Scenario(case=case, t_ref=t_ref, step_size=step))


def inertia(R):
    return J_FIX + np.pi * RHO * W / 2 * (R**4 - R_CORE**4)


def mean_in(result, name, t0, t1):
    return float(np.mean(window(result, t0, t1)[name]))


def assert_e4(r, t_ref):
    """E4 on the Case 4 run ``r`` at ``t_ref`` (also applied to the third-party example plants)."""
    dev = r["plant.tension"] - t_ref
    t = r["time"]
    inside = np.abs(dev) <= 0.3
    assert np.mean(inside) > 0.5
    # The excursions beyond ±0.3 N belong to the overshoot after 2 s and the undershoot after 7 s:
    # each corner of the speed profile rings the web resonance (≈ 134 rad/s, docs/model.md §4),
    # which decays within about 2 s.
    transients = ((t >= 2.0) & (t < 4.0)) | ((t >= 7.0) & (t < 9.0))
    assert np.all(inside[~transients]), t[~inside & ~transients][:5]
    after_start = (t >= 2.0) & (t < 3.0)
    after_end = (t >= 7.0) & (t < 8.0)
    assert np.max(dev[after_start]) > value_at(r, "plant.tension", 4.5) - t_ref  # overshoot
    assert np.min(dev[after_end]) < 0.0  # undershoot below t_ref


@pytest.mark.parametrize("step", STEPS, ids=["1ms", "2ms"])
class TestExpectations:
    def test_e1_case1_coulomb_offset_at_rest(self, sim, plant_info, step):
        """E1: Case 1 sits C/R_u0 ≈ 0.98 N (0.1 kgf) above t_ref during 0-2 s."""
        r = window(run(sim, "Case1", step), 0.0, 2.0 - step)
        offset = r["plant.tension"] - T_REF_DEFAULT
        expected = plant_info.start("C_u") / R_U0
        assert expected == pytest.approx(0.98, abs=0.005)
        assert np.max(np.abs(offset - expected)) <= TOL, (offset.min(), offset.max())

    def test_e2_inertia_step_during_ramp(self, sim, plant_info, step):
        """E2: without inertia compensation the ramp adds ≈ Jα/R (≈ 0.044 kgf); it vanishes after 7 s.

        The only difference between Case 3 and Case 4 is γ, so Case 3 − Case 4 is the
        inertia step; Jα/R is computed from the plant's own radius and speed.
        """
        c3, c4 = run(sim, "Case3", step), run(sim, "Case4", step)
        d = c3["plant.tension"] - c4["plant.tension"]
        R = c4["plant.R_u"]
        alpha = np.gradient(c4["plant.omega_u"], c4["time"])
        j_alpha_over_r = inertia(R) * alpha / R
        ramp = (c4["time"] >= 3.0) & (c4["time"] <= 6.9)
        predicted = np.mean(j_alpha_over_r[ramp])
        assert to_kgf(predicted) == pytest.approx(0.044, abs=0.01)
        assert np.mean(d[ramp]) == pytest.approx(predicted, abs=TOL_DIFF)
        after = c4["time"] >= 8.0
        assert abs(np.mean(d[after])) <= TOL_DIFF

    def test_e2_bearing_ramp_grows(self, sim, plant_info, step):
        """E2: bearing friction adds a growing ramp ≈ bω/R: Case 2 − Case 3 ≈ 0.13 kgf by 7 s."""
        c2, c3 = run(sim, "Case2", step), run(sim, "Case3", step)
        diffs = [value_at(c2, "plant.tension", t) - value_at(c3, "plant.tension", t) for t in (3.0, 4.5, 6.0, 6.9)]
        assert diffs == sorted(diffs) and diffs[0] > 0, [to_kgf(x) for x in diffs]
        assert to_kgf(diffs[-1]) == pytest.approx(0.13, abs=to_kgf(TOL_DIFF))

    def test_e3_coulomb_compensation(self, sim, plant_info, step):
        """E3: Case 2 removes the Coulomb offset; Case 1 − Case 2 is C/R_u all along."""
        c1, c2 = run(sim, "Case1", step), run(sim, "Case2", step)
        rest = window(c2, 0.0, 2.0 - step)
        assert np.max(np.abs(rest["plant.tension"] - T_REF_DEFAULT)) <= TOL
        for t in (1.9, 4.5, 6.9, 9.9):
            offset = value_at(c1, "plant.tension", t) - value_at(c2, "plant.tension", t)
            assert offset == pytest.approx(plant_info.start("C_u") / value_at(c2, "plant.R_u", t), abs=TOL_DIFF), t

    def test_e3_bearing_compensation(self, sim, plant_info, step):
        """E3: Case 3 also removes the bearing ramp: at full speed (bω/R ≈ 0.17 kgf) it equals Case 4."""
        c2, c3, c4 = (run(sim, c, step) for c in ("Case2", "Case3", "Case4"))
        full = window(c4, 8.5, 10.0)
        bearing = np.mean(plant_info.start("b_u") * full["plant.omega_u"] / full["plant.R_u"])
        assert to_kgf(bearing) > 0.1  # what is being compensated is large
        d3 = mean_in(c3, "plant.tension", 8.5, 10.0) - mean_in(c4, "plant.tension", 8.5, 10.0)
        d2 = mean_in(c2, "plant.tension", 8.5, 10.0) - mean_in(c4, "plant.tension", 8.5, 10.0)
        assert abs(d3) <= TOL_DIFF
        assert d2 == pytest.approx(bearing, abs=TOL_DIFF)

    def test_e4_case4_holds_reference(self, sim, plant_info, step):
        """E4: Case 4 within ±0.3 N most of the time; overshoot after 2 s, undershoot after 7 s."""
        assert_e4(run(sim, "Case4", step), T_REF_DEFAULT)

    def test_e5_case4_matches_load_cell(self, sim, plant_info, step):
        """E5: Case 4 against load-cell feedback: max |diff| ≤ 0.3 N, RMS ≤ 0.06 N over 0-10 s."""
        c4, lc = run(sim, "Case4", step), run(sim, "LC", step)
        diff = c4["plant.tension"] - lc["plant.tension"]
        assert np.max(np.abs(diff)) <= 0.3
        assert np.sqrt(np.mean(diff**2)) <= 0.06

    @pytest.mark.parametrize("case", ["Case1", "Case2", "Case3", "Case4", "LC"])
    def test_e6_deviation_independent_of_set_point(self, sim, plant_info, step, case):
        """E6: the deviation from t_ref is the same at 0.3, 0.5 and 0.8 kgf within 0.07 N."""
        devs = {}
        for t_kgf in T_REF_KGF:
            t_ref = from_kgf(t_kgf)
            devs[t_kgf] = run(sim, case, step, t_ref)["plant.tension"] - t_ref
        for t_kgf in (0.3, 0.8):
            worst = np.max(np.abs(devs[t_kgf] - devs[0.5]))
            assert worst <= 0.07, (t_kgf, worst)

    def test_e7_speed_tracking(self, sim, plant_info, step):
        """E7: the rewind surface speed follows V_ref within 0.5 % after the ramp (Fig. 14)."""
        r = run(sim, "Case4", step)
        after = window(r, 7.5, 10.0)
        assert np.all(np.abs(after["controller.v_ref"] - 3.5) <= 1e-9)  # the profile's final speed
        rel = np.abs(after["plant.v_r"] - after["controller.v_ref"]) / after["controller.v_ref"]
        assert np.max(rel) <= 0.005, np.max(rel)
