"""The study format of docs/studies.md through the Python face: the worked example's file and
document, the order of the runs, the inline and file forms, and the refusals before any run.
The worked example's ids (with the documented GUIDs), the random numbers and the sampling are
checked once, in the core (crates/core/tests/study_doc.rs)."""

import hashlib
import re
import struct
from pathlib import Path

import pytest

from webtension_cosim.errors import StudyError
from webtension_cosim.spec import Study, load_study, plan, study_from_cli

REPO = Path(__file__).resolve().parent.parent
DOC = (REPO / "docs" / "studies.md").read_text(encoding="utf-8")
GUIDS = {"plant": "{00000000-0000-0000-0000-00000000aaaa}", "controller": "{00000000-0000-0000-0000-00000000bbbb}"}


def _section(title):
    start = DOC.index(f"## {title}")
    end = DOC.find("\n## ", start + 1)
    return DOC[start : end if end > 0 else None]


def _hex(x):
    return struct.pack(">d", x).hex()


def test_worked_example_file_is_the_documented_one():
    block = re.search(r"```toml\n(.*?)```", _section("Worked example"), re.S).group(1)
    assert (REPO / "docs" / "examples" / "example.toml").read_text(encoding="utf-8") == block


def test_worked_example_canonical_document_by_hand():
    """The documented document, rebuilt from the rules of "Run ids" without the package,
    hashes to the documented id (that the core writes exactly that document is checked in
    crates/core/tests/study_doc.rs)."""
    section = _section("Worked example")
    documented = re.search(r"The canonical document of run 0 \(one line\):\n\n```\n(.*?)\n```", section).group(1)
    t_ref = 0.3 * 9.80665
    d = _draws(7)
    assert int(d[0] * 2) == 0  # Fisher-Yates for n = 2 swaps: perm = [1, 0]
    perm0_u = (1 + d[1]) / 2
    c_u = 30 * 0.001 + (40 * 0.001 - 30 * 0.001) * perm0_u
    by_hand = (
        '{"case":"Case4","fmus":{"controller":"' + GUIDS["controller"] + '","plant":"' + GUIDS["plant"] + '"},'
        '"format":1,"step_size":"' + _hex(0.001) + '","stop_time":"' + _hex(10.0) + '",'
        '"values":{"controller.tension_ref":"' + _hex(t_ref) + '","plant.C_u":"' + _hex(c_u) + '"}}'
    )
    assert documented == by_hand
    assert hashlib.sha256(by_hand.encode()).hexdigest()[:16] == "133b56dab53c1b2a"
    assert _hex(0.001) == "3f50624dd2f1a9fc" and _hex(10.0) == "4024000000000000"


def _draws(seed, n=3):
    """SplitMix64 written out again from the document's formula (an independent copy)."""
    m = (1 << 64) - 1
    s, out = seed, []
    for _ in range(n):
        s = (s + 0x9E3779B97F4A7C15) & m
        z = s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & m
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & m
        out.append(((z ^ (z >> 31)) >> 11) * 2.0**-53)
    return out


def test_grid_order_last_axis_fastest_and_duplicates_dropped(fmus):
    study = study_from_cli("Case4", ["controller.K_pt=0.04,0.05", "controller.T_f=0.01,0.02,0.01"])
    runs = plan(study, *fmus).runs()
    assert [(r["values"]["controller.K_pt"], r["values"]["controller.T_f"]) for r in runs] == [
        (0.04, 0.01),
        (0.04, 0.02),
        (0.05, 0.01),
        (0.05, 0.02),
    ]
    assert [r["index"] for r in runs] == [0, 1, 2, 3]


def test_ids_do_not_depend_on_how_a_value_is_typed(fmus, plant_info):
    a = plan(study_from_cli("Case4", ["controller.tension_ref=0.5 kgf,0.3 kgf"]), *fmus).runs()
    b = plan(study_from_cli("Case4", ["controller.tension_ref=4.903325,2.941995"]), *fmus).runs()
    assert [r["run_id"] for r in a] == [r["run_id"] for r in b]
    factor = plan(study_from_cli("Case4", ["controller.C_hat=1.0x,0.5x"]), *fmus).runs()
    assert factor[0]["values"]["controller.C_hat"] == plant_info.start("C_u")
    assert len({r["run_id"] for r in a + factor}) == 4


def test_inline_and_file_forms_give_the_same_runs(tmp_path, fmus):
    f = tmp_path / "s.toml"
    f.write_text(
        '[study]\ncase = "LC"\nstop_time = 5.0\n[set]\n"plant.e_u" = "1 mm"\n'
        '[[axis]]\nname = "controller.C_hat"\nvalues = ["0.8x", "1.2x"]\n'
    )
    from_file = plan(load_study(f), *fmus).runs()
    inline = plan(
        study_from_cli("LC", ["plant.e_u=1 mm", "controller.C_hat=0.8x,1.2x"], stop_time=5.0),
        *fmus,
    ).runs()
    assert [r["run_id"] for r in from_file] == [r["run_id"] for r in inline]
    assert from_file[0]["values"]["plant.e_u"] == 0.001


def _refusal(study, fmus):
    with pytest.raises(StudyError) as e:
        plan(study, *fmus)
    return e.value.problems


def test_refusals_name_the_axis_and_the_value(fmus):
    problems = _refusal(
        study_from_cli(
            "Case4",
            [
                "controller.C_hatt=0.8x,1.2x",  # unknown parameter
                "controller.C_hat=-0.01,0.03",  # below min = 0
                "controller.tension_ref=0.5 kgf,2 V",  # a unit that does not fit
                "plant.u_u=1,2",  # an input the controller sets
                "controller.feedback=1,7",  # above max = 3
                "controller.inertia_compensation=yes,no",  # not a Boolean
                "plant.tension=1,2",  # an output
            ],
        ),
        fmus,
    )
    text = "\n".join(problems)
    assert "axis controller.C_hatt:" in text and "no variable 'C_hatt'" in text and "did you mean 'C_hat'" in text
    assert re.search(r"axis controller.C_hat \(value 1\): '-0.01' is -0.01 N.m, below the FMU's min 0.0", text)
    assert re.search(r"axis controller.tension_ref \(value 2\): '2 V': unit 'V' .* does not fit 'N'", text)
    assert "plant.u_u is connected to controller.u_u" in text
    assert re.search(r"axis controller.feedback \(value 2\): '7' is 7, above the FMU's max 3", text)
    assert "controller.inertia_compensation is Boolean" in text
    assert "plant.tension is continuous output" in text
    assert len(problems) == 8  # every problem, not only the first ("yes" and "no" both)


def test_refusals_of_ranges_steps_and_duplicates(fmus):
    text = "\n".join(
        _refusal(
            study_from_cli("Case4", ["controller.C_hat=1,2"], ["controller.C_hat=0.04..0.02", "plant.C_u=1x..2x"]),
            fmus,
        )
    )
    assert "axis controller.C_hat: given twice" in text
    assert "range low 0.04 is not below high 0.02" in text
    assert "sampled axes need samples > 0" in text
    assert plan(Study(step_size=1.5e-3, stop_time=3.0), *fmus).runs()  # any step the FMUs take
    with pytest.raises(StudyError, match="not a whole number of steps"):
        plan(Study(stop_time=1.0005), *fmus).runs()


def test_unknown_keys_in_a_study_file_are_refused(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[study]\ncase = "Case4"\nstop = 3\n[[axis]]\nname = "controller.C_hat"\nvalue = [1]\n[sweep]\n')
    with pytest.raises(StudyError) as e:
        load_study(f)
    text = str(e.value)
    assert "unknown table [sweep]" in text and "unknown key 'stop'" in text and "value" in text


SSV = """<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="g">
  <ssv:Parameters>
    <ssv:Parameter name="K_pt"><ssv:Real value="0.05"/></ssv:Parameter>
    <ssv:Parameter name="T_f"><ssv:Real value="20" unit="ms"/></ssv:Parameter>
    <ssv:Parameter name="feedback"><ssv:Integer value="1"/></ssv:Parameter>
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def test_base_from_an_ssv_file_with_axes_and_points(tmp_path, fmus):
    (tmp_path / "gains.ssv").write_text(SSV)
    f = tmp_path / "s.toml"
    f.write_text(
        '[ssv]\ncontroller = "gains.ssv"\n'
        '[[axis]]\nname = "controller.K_pt"\nvalues = ["1.0x", "2.0x"]\n'
        '[[point]]\n"plant.C_u" = "30 mN.m"\n"plant.C_su" = "35 mN.m"\n'
        '[[point]]\n"plant.C_u" = "40 mN.m"\n"plant.C_su" = "45 mN.m"\n'
    )
    runs = plan(load_study(f), *fmus).runs()
    assert len(runs) == 4
    for r in runs:  # the .ssv's values are fixed values of every run, the axis replaces its K_pt
        assert r["values"]["controller.T_f"] == 20 * 0.001 and r["values"]["controller.feedback"] == 1
        assert set(r["axes"]) == {"plant.C_u", "plant.C_su", "controller.K_pt"}
    # points outermost, then the grid; "1.0x" of K_pt is the .ssv's value
    assert [(r["values"]["plant.C_u"], r["values"]["controller.K_pt"]) for r in runs] == [
        (30 * 0.001, 1.0 * 0.05),
        (30 * 0.001, 2.0 * 0.05),
        (40 * 0.001, 1.0 * 0.05),
        (40 * 0.001, 2.0 * 0.05),
    ]


def test_every_export_is_the_documented_object_whatever_was_imported_before():
    """A submodule bound on the package must not hide an export of the same name (the batch
    module is ``sweeps`` for that reason: ``from webtension_cosim import sweep`` is the function
    even after the CLI imported its module)."""
    import importlib
    import pkgutil
    import types

    import webtension_cosim

    for m in pkgutil.iter_modules(webtension_cosim.__path__):
        if m.name == "__main__":  # the command itself, not a module to import
            continue
        importlib.import_module(f"webtension_cosim.{m.name}")
    for name, module in webtension_cosim._EXPORTS.items():
        value = getattr(webtension_cosim, name)
        assert not isinstance(value, types.ModuleType), name
        assert value is getattr(importlib.import_module(f"webtension_cosim.{module}"), name)
    assert callable(webtension_cosim.sweep) and webtension_cosim.sweep.__module__ == "webtension_cosim.sweeps"
