"""docs/plant-contract.md §6, the walk-through, is run as written: every command of its console
blocks, in order, in one shell, in an empty folder; each one's output (stdout and stderr) must be
the one the document shows, but for what differs from run to run (GUIDs, run ids, wall times).

WEBTENSION_UPDATE_DOC=1 writes the outputs of this run into the document instead (then read
the diff before committing it).
"""

import os
import re
import subprocess
import sys
from pathlib import Path

from conftest import DIST, REPO

DOC = REPO / "docs" / "plant-contract.md"
SECTION = "## 6. Walk-through"
MARK = "@@webtension-doc-command-{}@@"


def normalize(text: str) -> str:
    text = re.sub(r"\{?[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}?", "<guid>", text)
    text = re.sub(r"\b[0-9a-f]{16}\b", "<run id>", text)
    text = re.sub(r"(wall_s\s+)[0-9.]+ s", r"\1<s> s", text)
    return "\n".join(line.rstrip() for line in text.strip("\n").split("\n"))


def console_blocks(doc: str):
    """[(start, end, [(command, expected output)])] of the walk-through's console blocks (line numbers)."""
    lines = doc.split("\n")
    start = next(i for i, line in enumerate(lines) if line.startswith(SECTION))
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    blocks, i = [], start
    while i < end:
        if lines[i] == "```console":
            j = lines.index("```", i + 1)
            steps = []
            for line in lines[i + 1 : j]:
                if line.startswith("$ "):
                    steps.append([line[2:], []])
                else:
                    steps[-1][1].append(line)
            blocks.append((i + 1, j, [(c, "\n".join(out)) for c, out in steps]))
            i = j
        i += 1
    return blocks


def run_all(commands, folder: Path) -> list[str]:
    env = dict(os.environ)
    env.update(
        WEBTENSION=str(REPO),
        WEBTENSION_DIST=str(DIST),
        PATH=f"{Path(sys.executable).parent}:{env['PATH']}",
        PYTHONUNBUFFERED="1",
        LC_ALL="C",
    )
    script = "exec 2>&1\n" + "".join(f"echo '{MARK.format(k)}'\n{c}\n" for k, c in enumerate(commands))
    out = subprocess.run(["bash", "-c", script], cwd=folder, env=env, capture_output=True, text=True, timeout=600)
    parts = re.split(r"@@webtension-doc-command-\d+@@\n", out.stdout)
    assert len(parts) == len(commands) + 1, out.stdout
    return parts[1:]


def test_the_walk_through_runs_as_written(tmp_path):
    doc = DOC.read_text(encoding="utf-8")
    blocks = console_blocks(doc)
    steps = [s for _, _, b in blocks for s in b]
    assert len(steps) >= 15  # the whole walk-through, not a part of it
    outputs = run_all([c for c, _ in steps], tmp_path)
    if os.environ.get("WEBTENSION_UPDATE_DOC"):
        lines = doc.split("\n")
        k = len(steps)
        for first, last, b in reversed(blocks):
            k -= len(b)
            body = []
            for (command, _), out in zip(b, outputs[k : k + len(b)]):
                body += [f"$ {command}", *[x.rstrip() for x in out.rstrip("\n").split("\n") if out.strip()]]
            lines[first:last] = body
        DOC.write_text("\n".join(lines), encoding="utf-8")
        return
    for (command, expected), actual in zip(steps, outputs):
        assert normalize(actual) == normalize(expected), f"$ {command}\n{actual}"
