"""The commands the README and docs/*.md show are run as written, and their outputs must be the
ones shown: a document cannot drift from what the project does.

Every fenced block whose info string is ``console`` is run: its ``$ `` lines are commands, the
lines after each its output. The blocks of one document run in order, in one shell each, in one
empty folder (with ``dist``, ``target``, ``examples`` and ``.venv`` of the checkout linked in, and
``webtension`` and the venv's commands on PATH). What differs from run to run or from machine to
machine is normalized on both sides: GUIDs, timings (``ms``, ``ns per step``, ``wall_s``,
``runs/s``) and progress bars. Run ids are not: they are deterministic, and a document that shows
an old one is out of date.

Blocks that are illustrative (an abbreviated command, a tool not installed here, a long or
machine-dependent run) are fenced without ``console`` (``sh`` or plain), and are not run.
docs/plant-contract.md's walk-through has a runner of its own (test_plant_contract_doc.py).

WEBTENSION_UPDATE_DOC=1 writes this run's outputs into the documents instead (then read the
diff before committing it).
"""

import os
import re
import sys
from pathlib import Path

import pytest
from conftest import DIST, REPO
from docrun import console_blocks, normalize, run_all, write_outputs
from test_rust_master import rust_master  # noqa: F401 - the fixture

DOCS = [REPO / "README.md", *sorted(p for p in (REPO / "docs").glob("*.md") if p.name != "plant-contract.md")]


RUN = [d for d in DOCS if "```console" in d.read_text(encoding="utf-8")]


@pytest.mark.parametrize("doc", RUN, ids=lambda d: d.name)
def test_the_documents_commands_give_the_outputs_shown(doc, tmp_path, rust_master, fmus):  # noqa: F811
    """``rust_master`` builds target/release/webtension if missing, ``fmus`` needs dist/."""
    lines = doc.read_text(encoding="utf-8").split("\n")
    blocks = console_blocks(lines)
    steps = [s for _, _, b in blocks for s in b]
    for name in ("dist", "target", "examples", ".venv"):
        (tmp_path / name).symlink_to(DIST if name == "dist" else REPO / name, target_is_directory=True)
    path = f"{REPO / 'target' / 'release'}:{Path(sys.executable).parent}:{os.environ['PATH']}"
    outputs = run_all([c for c, _ in steps], tmp_path, {"WEBTENSION_DIST": str(DIST), "PATH": path})
    if os.environ.get("WEBTENSION_UPDATE_DOC"):
        write_outputs(doc, lines, blocks, outputs)
        return
    for (command, expected), actual in zip(steps, outputs):
        assert normalize(actual) == normalize(expected), f"{doc.name}: $ {command}\n{actual}"


def test_no_document_refers_to_an_issue_number():
    """Issue numbers mean nothing in a clone: documents and code say what they mean instead."""
    pattern = re.compile(r"\bissues? [0-9]+\b")
    found = []
    for path in [*DOCS, REPO / "docs" / "plant-contract.md"]:
        for n, line in enumerate(path.read_text(encoding="utf-8").split("\n"), 1):
            if pattern.search(line):
                found.append(f"{path.relative_to(REPO)}:{n}: {line.strip()}")
    assert not found, "\n".join(found)


def test_the_readmes_api_example_names_the_run_its_sweep_shows_best():
    """The README's Python example prints the best run of the same study as its console sweep:
    the id in its comment is the one the (executed) console block ranks first."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    ranked = re.search(r"^best 5:\nrun_id .*\n([0-9a-f]{16}) ", text, re.M)
    printed = re.search(r"# 6 ([0-9a-f]{16}) ", text)
    assert ranked and printed and printed.group(1) == ranked.group(1)
