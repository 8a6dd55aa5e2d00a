"""docs/model.md §5 reference table: tension at 1.9, 4.5, 6.9 and 9.9 s per case, within 0.01 kgf."""

import pytest

from webtension_cosim.scenarios import REFERENCE_KGF, REFERENCE_TIMES, REFERENCE_TOLERANCE_KGF, Scenario, to_kgf
from webtension_cosim.simulation import value_at


@pytest.mark.parametrize("step", [1e-3, 2e-3], ids=["1ms", "2ms"])
@pytest.mark.parametrize("case", list(REFERENCE_KGF))
def test_reference_table(sim, case, step):
    r = sim(Scenario(case=case, step_size=step))
    got = [to_kgf(value_at(r, "plant.tension", t)) for t in REFERENCE_TIMES]
    for t, g, ref in zip(REFERENCE_TIMES, got, REFERENCE_KGF[case]):
        assert g == pytest.approx(ref, abs=REFERENCE_TOLERANCE_KGF), f"{case} t({t} s) = {g:.4f} kgf, reference {ref}"
