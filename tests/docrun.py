"""Running a document's console blocks (tests/test_docs.py, tests/test_plant_contract_doc.py).

A console block is a fenced block with the info string ``console``: its ``$ `` lines are
commands (a line ending in ``\\`` continues on the next), the lines after each its output.
"""

import os
import re
import subprocess
from pathlib import Path

MARK = "@@webtension-doc-command-{}@@"
PROGRESS = re.compile(r"^runs: .*\|")


def normalize(text: str, run_ids: bool = True) -> str:
    """``text`` without what differs from run to run: GUIDs, timings, progress bars, and unless
    ``run_ids`` (deterministic for a build) the run ids."""
    text = re.sub(r"\{?[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}\}?", "<guid>", text)
    if not run_ids:
        text = re.sub(r"\b[0-9a-f]{16}\b", "<run id>", text)
    text = re.sub(r"[0-9.]+ ms\b", "<t> ms", text)
    text = re.sub(r"\([0-9]+ ns per step\)", "(<t> ns per step)", text)
    text = re.sub(r"(wall_s\s+)[0-9.]+ s", r"\1<t> s", text)
    text = re.sub(r"in [0-9.]+ s, [0-9.]+ runs/s", "in <t> s, <n> runs/s", text)
    lines = [line.rstrip() for line in text.strip("\n").split("\n") if not PROGRESS.match(line)]
    return "\n".join(lines)


def console_blocks(lines: list[str], start: int = 0, end: int | None = None):
    """[(first, last, [(command, expected output)])]: the console blocks of ``lines[start:end]``,
    each with its line range (the lines between the fences) and its steps."""
    end = len(lines) if end is None else end
    blocks, i = [], start
    while i < end:
        if lines[i] == "```console":
            j = lines.index("```", i + 1)
            steps: list[list] = []
            for line in lines[i + 1 : j]:
                if line.startswith("$ "):
                    steps.append([line[2:], []])
                elif steps and steps[-1][1] == [] and steps[-1][0].endswith("\\"):
                    steps[-1][0] += "\n" + line
                else:
                    steps[-1][1].append(line)
            blocks.append((i + 1, j, [(c, "\n".join(out)) for c, out in steps]))
            i = j
        i += 1
    return blocks


def run_all(commands: list[str], folder: Path, env: dict[str, str]) -> list[str]:
    """Each command's output (stdout and stderr), run in order in one shell in ``folder``."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "LC_ALL": "C", **env}
    script = "exec 2>&1\n" + "".join(f"echo '{MARK.format(k)}'\n{c}\n" for k, c in enumerate(commands))
    out = subprocess.run(["bash", "-c", script], cwd=folder, env=env, capture_output=True, text=True, timeout=900)
    parts = re.split(r"@@webtension-doc-command-\d+@@\n", out.stdout)
    assert len(parts) == len(commands) + 1, out.stdout
    return parts[1:]


def write_outputs(path: Path, lines: list[str], blocks, outputs: list[str]) -> None:
    """``path`` with each block's outputs replaced by those of this run (WEBTENSION_UPDATE_DOC)."""
    k = sum(len(b) for _, _, b in blocks)
    for first, last, b in reversed(blocks):
        k -= len(b)
        body = []
        for (command, _), out in zip(b, outputs[k : k + len(b)]):
            out_lines = [x.rstrip() for x in out.rstrip("\n").split("\n") if out.strip()]
            body += [f"$ {command}", *[x for x in out_lines if not PROGRESS.match(x)]]
        lines[first:last] = body
    path.write_text("\n".join(lines), encoding="utf-8")
