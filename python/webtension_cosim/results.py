"""Result tables (docs/studies.md, "The result table"): the core writes them, this reads them.

The table of a study is a Parquet file with one row per run: the run id and index, the axis
columns, the metrics, status and error, timings and the worker; its parts folder holds the rows
as they arrived (the resume rule). Both are the core's (``_core.ResultStore``); Python reads
them with pyarrow, and ``read_table(path).to_pandas()`` gives a DataFrame.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from .errors import ResumeError

if TYPE_CHECKING:
    import pyarrow as pa
    from _typeshed import StrPath


def read_table(path: StrPath) -> pa.Table:
    """A result table (pyarrow.Table), its metadata kept (study, units, fixed values)."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(path))


__all__ = ["ResumeError", "read_table"]
