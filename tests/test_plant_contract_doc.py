"""docs/plant-contract.md §6, the walk-through, is run as written: every command of its console
blocks, in order, in one shell, in an empty folder; each one's output (stdout and stderr) must be
the one the document shows, but for what differs from run to run (GUIDs, run ids, wall times).

WEBTENSION_UPDATE_DOC=1 writes the outputs of this run into the document instead (then read
the diff before committing it).
"""

import os
import sys
from pathlib import Path

from conftest import DIST, REPO
from docrun import console_blocks, normalize, run_all, write_outputs

DOC = REPO / "docs" / "plant-contract.md"
SECTION = "## 6. Walk-through"


def test_the_walk_through_runs_as_written(tmp_path):
    lines = DOC.read_text(encoding="utf-8").split("\n")
    start = next(i for i, line in enumerate(lines) if line.startswith(SECTION))
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    blocks = console_blocks(lines, start, end)
    steps = [s for _, _, b in blocks for s in b]
    assert len(steps) >= 15  # the whole walk-through, not a part of it
    env = {
        "WEBTENSION": str(REPO),
        "WEBTENSION_DIST": str(DIST),
        "PATH": f"{Path(sys.executable).parent}:{os.environ['PATH']}",
    }
    outputs = run_all([c for c, _ in steps], tmp_path, env)
    if os.environ.get("WEBTENSION_UPDATE_DOC"):
        write_outputs(DOC, lines, blocks, outputs)
        return
    for (command, expected), actual in zip(steps, outputs):
        assert normalize(actual, run_ids=False) == normalize(expected, run_ids=False), f"$ {command}\n{actual}"
