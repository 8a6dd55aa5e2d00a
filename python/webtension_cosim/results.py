"""The result table of a study, written as the runs arrive, and what makes a study resumable.

Layout for ``--out study.parquet`` (docs/studies.md, "Results and resuming"):

    study.parquet                    the consolidated table (written when every run has a row)
    study.parquet.parts/study.json   what the table is for (axes, stop time, step, band): checked on resume
    study.parquet.parts/part-<ns>-<pid>.parquet
                                     rows as they arrived, a few at a time; each file is written
                                     to a temporary name and renamed, so it is whole or absent
    study.parquet.trajectories/<run_id>.parquet
                                     the recorded trajectories of a run, when asked for

A run is done when a part holds its row.  Run the same study again with the same output and
only the runs without a row run.  Failed runs are rows too (status "failed"); they run again
only with ``retry_failed``.  The consolidated table has one row per run of the study, in the
study's order; when one run has several rows (a retried failure), the last written wins.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .metrics import COLUMNS as METRIC_COLUMNS

TAIL = ("status", "error", "wall_s", "setup_s", "worker")


class ResumeError(RuntimeError):
    """The output folder belongs to another study."""


def _atomic_write_table(table: pa.Table, path: Path):
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _atomic_write_text(text: str, path: Path):
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


class ResultStore:
    def __init__(self, out, axis_types: dict, description: dict, meta: dict | None = None):
        """``axis_types``: {axis column: "Real" | "Integer" | "Boolean"} in table order."""
        self.out = Path(out)
        if self.out.suffix != ".parquet":
            raise ValueError(f"{out}: the result table is Parquet; give a name ending in .parquet")
        self.parts = self.out.with_name(self.out.name + ".parts")
        self.trajectories = self.out.with_name(self.out.name + ".trajectories")
        self.axis_types = dict(axis_types)
        self.description = description
        self.meta = meta or {}
        self.pending = []
        self.rows_written = 0
        self.last_flush = time.monotonic()
        self.schema = self._schema()

    # ------------------------------------------------------------------ schema
    def _schema(self) -> pa.Schema:
        kinds = {"Real": pa.float64(), "Integer": pa.int64(), "Boolean": pa.bool_()}
        fields = [pa.field("run_id", pa.string(), nullable=False), pa.field("run_index", pa.int64())]
        fields += [pa.field(n, kinds[t]) for n, t in self.axis_types.items()]
        fields += [pa.field(n, pa.float64()) for n in METRIC_COLUMNS]
        fields += [
            pa.field("status", pa.string()),
            pa.field("error", pa.string()),
            pa.field("wall_s", pa.float64()),
            pa.field("setup_s", pa.float64()),
            pa.field("worker", pa.string()),
        ]
        units = {n: u for n, u in METRIC_COLUMNS.items()} | {"wall_s": "s", "setup_s": "s"}
        units |= self.meta.get("axis_units", {})
        metadata = {
            b"webtension.study": json.dumps(self.description, sort_keys=True).encode(),
            b"webtension.units": json.dumps(units, sort_keys=True).encode(),
            b"webtension.fixed": json.dumps(self.meta.get("fixed", {}), sort_keys=True).encode(),
        }
        return pa.schema(fields, metadata=metadata)

    # ------------------------------------------------------------------ resume
    def open(self):
        """Create or check the parts folder; the rows already there (a pyarrow Table)."""
        self.parts.mkdir(parents=True, exist_ok=True)
        for tmp in self.parts.glob(".*.tmp"):  # a write cut short by a kill: never a part
            tmp.unlink(missing_ok=True)
        marker = self.parts / "study.json"
        if marker.exists():
            old = json.loads(marker.read_text(encoding="utf-8"))
            keys = ("case", "axes", "stop_time", "step_size", "settle_band", "record")
            diff = [k for k in keys if old.get(k) != self.description.get(k)]
            if diff:
                raise ResumeError(
                    f"{self.out}: its runs so far belong to another study ({', '.join(diff)} differ: "
                    + "; ".join(f"{k} was {old.get(k)!r}, now {self.description.get(k)!r}" for k in diff)
                    + "); give another --out or remove "
                    + str(self.parts)
                )
        else:
            if self.out.exists():
                # a finished table without its parts (copied, or the parts were removed): its rows count
                table = pq.read_table(self.out)
                _atomic_write_table(table, self.parts / f"part-{0:020d}-imported.parquet")
            _atomic_write_text(json.dumps(self.description, indent=1, sort_keys=True) + "\n", marker)
        return self.read_parts()

    def part_files(self) -> list[Path]:
        return sorted(self.parts.glob("part-*.parquet"))

    def read_parts(self) -> pa.Table:
        files = self.part_files()
        if not files:
            return self.schema.empty_table()
        tables = [pq.read_table(f).cast(self.schema) for f in files]
        return pa.concat_tables(tables)

    @staticmethod
    def done_ids(table: pa.Table, retry_failed: bool = False) -> set:
        ids = table.column("run_id").to_pylist()
        if not retry_failed:
            return set(ids)
        status = table.column("status").to_pylist()
        return {i for i, s in zip(ids, status) if s == "ok"}

    # ------------------------------------------------------------------ writing
    def add(self, row: dict, trajectory=None):
        self.pending.append(row)
        if trajectory is not None:
            self.write_trajectory(row["run_id"], trajectory)

    def due(self, every_rows: int, every_s: float) -> bool:
        return len(self.pending) >= every_rows or (self.pending and time.monotonic() - self.last_flush >= every_s)

    def flush(self):
        if not self.pending:
            return
        cols = {}
        for f in self.schema:
            values = [r.get(f.name) for r in self.pending]
            cols[f.name] = pa.array(values, type=f.type)
        table = pa.table(cols, schema=self.schema)
        name = f"part-{time.time_ns():020d}-{os.getpid()}.parquet"
        _atomic_write_table(table, self.parts / name)
        self.rows_written += len(self.pending)
        self.pending = []
        self.last_flush = time.monotonic()

    def write_trajectory(self, run_id: str, trajectory: np.ndarray):
        self.trajectories.mkdir(parents=True, exist_ok=True)
        table = pa.table({n: np.ascontiguousarray(trajectory[n]) for n in trajectory.dtype.names})
        _atomic_write_table(table, self.trajectories / f"{run_id}.parquet")

    # ------------------------------------------------------------------ the table
    def consolidate(self, run_ids: list) -> pa.Table:
        """One row per run of ``run_ids`` (in that order) from the parts; written to ``out``."""
        table = self.read_parts()
        last = {}
        for i, rid in enumerate(table.column("run_id").to_pylist()):
            last[rid] = i
        take = [last[r] for r in run_ids if r in last]
        result = table.take(pa.array(take, type=pa.int64())) if take else self.schema.empty_table()
        _atomic_write_table(result, self.out)
        return result


def read_table(path) -> pa.Table:
    """A study's result table (the consolidated file, or the parts of an unfinished study)."""
    path = Path(path)
    if path.exists():
        return pq.read_table(path)
    parts = sorted(path.with_name(path.name + ".parts").glob("part-*.parquet"))
    if not parts:
        raise FileNotFoundError(f"{path}: no result table and no parts")
    return pa.concat_tables([pq.read_table(p) for p in parts])
