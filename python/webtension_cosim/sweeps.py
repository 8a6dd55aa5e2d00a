"""Batch studies: ``sweep(study, out=..., workers=N | scheduler=ADDRESS, engine=...)``.

    from webtension_cosim import Study, sweep
    study = Study.grid("Case4", {"controller.C_hat": ["0.8x", "1.0x", "1.2x"],
                                 "controller.tension_ref": ["0.3 kgf", "0.5 kgf"]})
    table = sweep(study, out="study.parquet", workers=2)     # a pyarrow Table, one row per run

The core plans the study (its runs, their ids, every check before any run) and keeps its result
table (the schema, the parts written as rows arrive, the resume rule: the same command after an
interruption runs only the runs without a row). The runs go to a local Dask cluster of N
single-threaded worker processes (``workers=N``), to an existing one (``scheduler=``), or, for a
study too small to pay for a cluster, run in this process. Either engine runs them: ``"fmpy"``
(the reference) or ``"native"`` (the core's).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, TypeAlias, TypeVar

from .errors import StudyError
from .spec import Study, plan
from .worker import FMURef, Runner, run_batch

if TYPE_CHECKING:
    import pyarrow as pa
    from _typeshed import StrPath
    from distributed import Client, LocalCluster
    from tqdm import tqdm

    from . import _core
    from ._core import RowDict, RunDict, Trajectory

    #: What a run gives: its row of the result table and its trajectory (the study's record).
    _Outcome: TypeAlias = tuple[RowDict, Trajectory | None]

_T = TypeVar("_T")

#: A study of at most this many runs to do, with no scheduler given, runs in this process: a
#: local cluster takes longer to start than such a study takes to run.
IN_PROCESS_RUNS = 4


class ClusterLost(RuntimeError):
    """The scheduler or the connection to it went away mid-study (the study can be resumed)."""


def _progress(total: int, initial: int, enabled: bool | None) -> tqdm:
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        unit="run",
        desc="runs",
        disable=None if enabled is None else not enabled,  # None: only on a terminal
        dynamic_ncols=True,
        smoothing=0.1,
    )


def _client(workers: int | None, scheduler: str | None) -> tuple[Client, LocalCluster | None]:
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="30s"), None
        except (OSError, TimeoutError) as e:
            raise ClusterLost(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    cluster = LocalCluster(
        n_workers=workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=40,
        worker_dashboard_address=None,
    )
    return Client(cluster), cluster


def _batches(items: list[_T], size: int) -> Iterator[list[_T]]:
    for i in range(0, len(items), size):
        yield items[i : i + size]


def sweep(
    study: Study,
    out: StrPath,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    engine: str = "fmpy",
    plant: StrPath | None = None,
    controller: StrPath | None = None,
    plant_map: StrPath | None = None,
    assume_no_feedthrough: bool | None = None,
    progress: bool | None = None,
    batch_size: int | None = None,
    retry_failed: bool = False,
    flush_rows: int = 16,
    flush_seconds: float = 2.0,
    reuse: bool = True,
    log: Callable[[str], object] | None = None,
) -> pa.Table:
    """Run every run of ``study`` that ``out`` has no row for; the study's table (pyarrow).

    The core plans the study (its runs, their ids, every check before any run) and keeps its
    result table: rows are written to ``<out>.parts`` as they arrive, and the same call after
    an interruption runs only the runs without a row (docs/studies.md, "Results and
    resuming"). The runs go to a local Dask cluster of single-threaded worker processes, to an
    existing one (``scheduler``), or, for a study of at most ``IN_PROCESS_RUNS`` runs to do and
    no scheduler, run in this process. A run that fails is a row with its error.

    Parameters
    ----------
    study : Study
        The study.
    out : str or os.PathLike
        The result table (Parquet); its parts folder is ``<out>.parts``, the recorded
        trajectories go to ``<out>.trajectories``.
    workers : int, optional
        Processes of a local cluster (default: one per core).
    scheduler : str, optional
        The address of an existing Dask scheduler instead (``"tcp://HOST:8786"``).
    engine : {"fmpy", "native"}, default "fmpy"
        The engine of every run: the FMPy engine (the reference) or the core's.
    plant, controller : str or os.PathLike, optional
        The FMUs, instead of the study's (which default to the rule of
        :mod:`webtension_cosim.fmus`).
    plant_map : str or os.PathLike, optional
        The plant's mapping file, instead of the study's.
    assume_no_feedthrough : bool, optional
        Take the plant's outputs as free of its inputs; None: the study's.
    progress : bool, optional
        Show a progress bar; None shows a bar on a terminal only.
    batch_size : int, optional
        Runs per Dask task; by default up to 4, fewer when there are few runs per worker.
    retry_failed : bool, default False
        Run again the runs whose row is ``failed``, too.
    flush_rows : int, default 16
        Rows are written every ``flush_rows`` rows or ``flush_seconds``.
    flush_seconds : float, default 2.0
        Rows are written every ``flush_seconds`` [s] or ``flush_rows`` rows.
    reuse : bool, default True
        Reuse each worker's FMU instances from run to run (fmi2Reset); False: fresh ones.
    log : callable, optional
        Takes each message for people (the plant check's summary, what a resume skips, an
        interruption); by default they are printed to stderr.

    Returns
    -------
    pyarrow.Table
        The study's table, read back from ``out``: one row per run, in run order
        (docs/studies.md, "The result table"), its metadata kept.

    Raises
    ------
    StudyError
        Before any run (nothing is written then): every problem of the study; a study without
        runs.
    PlantError
        Before any run: a plant that does not meet the plant contract.
    ResumeError
        For an ``out`` of another study (or another version of its FMUs).
    ClusterLost
        When the scheduler or the connection to it goes away mid-study; the rows so far are
        kept, and the same call (with a running scheduler) finishes the study.
    FileNotFoundError
        For an FMU that is not found.

    Examples
    --------
    A study of two runs runs in this process:

    >>> import os, tempfile
    >>> study = Study.grid("Case4", {"controller.C_hat": ["0.8x", "1.2x"]}, stop_time=1.0)
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     table = sweep(study, os.path.join(folder, "study.parquet"), progress=False)
    >>> table.num_rows, table.column("status").to_pylist()
    (2, ['ok', 'ok'])
    >>> table.column_names[:3]
    ['run_id', 'run_index', 'controller.C_hat']
    """
    log = log or (lambda msg: print(msg, file=sys.stderr))
    p = plan(study, plant, controller, plant_map, assume_no_feedthrough)
    if p.check_summary():
        log(p.check_summary())
    runs = p.runs()
    if not runs:
        raise StudyError("the study has no runs")
    store = p.store(str(out))
    have = store.open()
    done = {r["run_id"] for r in have if not retry_failed or r["status"] == "ok"}
    todo = [r for r in runs if r["run_id"] not in done]
    n_done = len(runs) - len(todo)
    if n_done:
        log(f"{out}: {n_done} of {len(runs)} runs have a row already; running the other {len(todo)}")
    bar = _progress(len(runs), n_done, progress)

    def keep(rows: list[_Outcome]) -> int:
        failures = 0
        for row, trajectory in rows:
            failures += row["status"] != "ok"
            store.add(row, trajectory)
        bar.update(len(rows))
        if store.due(flush_rows, flush_seconds):
            store.flush()
        return failures

    failures = 0
    try:
        if todo and scheduler is None and len(todo) <= IN_PROCESS_RUNS:
            runner = Runner(p, engine, reuse)
            try:
                for run in todo:
                    failures += keep([runner.run(run)])
            finally:
                runner.close()
        elif todo:
            failures = _distributed(p, todo, keep, workers, scheduler, engine, reuse, batch_size)
    except ClusterLost as e:
        raise ClusterLost(
            f"the Dask cluster went away ({e}); {store.rows_written} rows are kept in {store.parts}: "
            "run the same command again (with a running scheduler) to finish"
        ) from None
    except KeyboardInterrupt:
        log(f"\ninterrupted: the rows so far are kept in {store.parts}; run the same command again to finish")
        raise
    finally:
        store.flush()
        bar.close()
    if failures:
        bar.write(f"{failures} of {len(todo)} runs failed (their rows say why)")
    store.consolidate([r["run_id"] for r in runs])
    from .results import read_table

    return read_table(out)


def _distributed(
    p: _core.Plan,
    todo: list[RunDict],
    keep: Callable[[list[_Outcome]], int],
    workers: int | None,
    scheduler: str | None,
    engine: str,
    reuse: bool,
    batch_size: int | None,
) -> int:
    """The runs of ``todo`` on a Dask cluster, their rows to ``keep`` as they arrive; the
    number that failed."""
    from concurrent.futures import CancelledError

    from distributed import KilledWorker, as_completed

    client, cluster = _client(workers, scheduler)
    failures = 0
    try:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
        size = batch_size or max(1, min(4, math.ceil(len(todo) / (4 * n_workers))))
        study, plant, controller, plant_map, assume = p.__reduce__()[1]
        refs = client.scatter([FMURef.from_path(plant), FMURef.from_path(controller)], broadcast=True)
        args = (study, None, None, plant_map, assume)
        batches, futures = {}, []
        for batch in _batches(todo, size):
            key = f"webtension-{batch[0]['run_id']}-{len(batch)}"
            fut = client.submit(run_batch, batch, args, refs[0], refs[1], engine, reuse, key=key, pure=False, retries=0)
            batches[fut.key] = batch
            futures.append(fut)
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except (CancelledError, OSError, TimeoutError) as e:
                raise ClusterLost(f"{type(e).__name__}: {e}") from None
            except Exception as e:  # noqa: BLE001 - the task failed: its runs are failed rows
                why = " (its worker died each time it ran them)" if isinstance(e, KilledWorker) else ""
                error = f"{type(e).__name__}: {e}{why}"
                rows = [p.outcome(r, None, math.nan, math.nan, "", error) for r in batches[fut.key]]
            failures += keep(rows)
    finally:
        try:
            client.close()
            if cluster is not None:
                cluster.close()
        except Exception:  # noqa: BLE001 - a scheduler that is gone cannot be closed politely
            pass
    return failures


__all__ = ["IN_PROCESS_RUNS", "ClusterLost", "sweep"]
