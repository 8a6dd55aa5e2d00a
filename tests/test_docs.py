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
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import DIST, REPO
from test_rust_master import rust_master  # noqa: F401 - the fixture

MARK = "@@webtension-doc-command-{}@@"
DOCS = [REPO / "README.md", *sorted(p for p in (REPO / "docs").glob("*.md") if p.name != "plant-contract.md")]


def normalize(text: str) -> str:
    text = re.sub(r"\{?[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}?", "<guid>", text)
    text = re.sub(r"[0-9.]+ ms\b", "<t> ms", text)
    text = re.sub(r"\([0-9]+ ns per step\)", "(<t> ns per step)", text)
    text = re.sub(r"(wall_s\s+)[0-9.]+ s", r"\1<t> s", text)
    text = re.sub(r"in [0-9.]+ s, [0-9.]+ runs/s", "in <t> s, <n> runs/s", text)
    lines = [line.rstrip() for line in text.strip("\n").split("\n") if not re.match(r"^runs: .*\|", line)]
    return "\n".join(lines)


def console_blocks(lines: list[str]):
    """[(first, last, [(command, expected output)])]: each console block's line range and steps."""
    blocks, i = [], 0
    while i < len(lines):
        if lines[i] == "```console":
            j = lines.index("```", i + 1)
            steps: list[list] = []
            for line in lines[i + 1 : j]:
                if line.startswith("$ "):
                    steps.append([line[2:], []])
                elif steps and steps[-1][1] == [] and steps[-1][0].endswith("\\"):
                    steps[-1][0] += "\n" + line  # a command continued on the next line
                else:
                    steps[-1][1].append(line)
            blocks.append((i + 1, j, [(c, "\n".join(out)) for c, out in steps]))
            i = j
        i += 1
    return blocks


def run_all(commands: list[str], folder: Path) -> list[str]:
    for name in ("dist", "target", "examples", ".venv"):
        src = DIST if name == "dist" else REPO / name
        (folder / name).symlink_to(src, target_is_directory=True)
    env = dict(os.environ)
    env.update(
        WEBTENSION_DIST=str(DIST),
        PATH=f"{REPO / 'target' / 'release'}:{Path(sys.executable).parent}:{env['PATH']}",
        PYTHONUNBUFFERED="1",
        LC_ALL="C",
    )
    script = "exec 2>&1\n" + "".join(f"echo '{MARK.format(k)}'\n{c}\n" for k, c in enumerate(commands))
    out = subprocess.run(["bash", "-c", script], cwd=folder, env=env, capture_output=True, text=True, timeout=900)
    parts = re.split(r"@@webtension-doc-command-\d+@@\n", out.stdout)
    assert len(parts) == len(commands) + 1, out.stdout
    return parts[1:]


RUN = [d for d in DOCS if "```console" in d.read_text(encoding="utf-8")]


@pytest.mark.parametrize("doc", RUN, ids=lambda d: d.name)
def test_the_documents_commands_give_the_outputs_shown(doc, tmp_path, rust_master, fmus):  # noqa: F811
    """``rust_master`` builds target/release/webtension if missing, ``fmus`` needs dist/."""
    text = doc.read_text(encoding="utf-8")
    lines = text.split("\n")
    blocks = console_blocks(lines)
    steps = [s for _, _, b in blocks for s in b]
    outputs = run_all([c for c, _ in steps], tmp_path)
    if os.environ.get("WEBTENSION_UPDATE_DOC"):
        k = len(steps)
        for first, last, b in reversed(blocks):
            k -= len(b)
            body = []
            for (command, _), out in zip(b, outputs[k : k + len(b)]):
                out_lines = [x.rstrip() for x in out.rstrip("\n").split("\n") if out.strip()]
                body += [f"$ {command}", *[x for x in out_lines if not re.match(r"^runs: .*\|", x)]]
            lines[first:last] = body
        doc.write_text("\n".join(lines), encoding="utf-8")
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
