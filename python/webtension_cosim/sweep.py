"""Batch studies in parallel with Dask: ``sweep(study, out=..., workers=N | scheduler=ADDRESS)``.

    from webtension_cosim import Study, sweep
    study = Study.grid("Case4", {"controller.C_hat": ["0.8x", "1.0x", "1.2x"],
                                 "controller.tension_ref": ["0.3 kgf", "0.5 kgf"]})
    table = sweep(study, out="study.parquet", workers=2)     # a pyarrow Table, one row per run

The same code path runs on a local cluster (``workers=N``: a dask.distributed LocalCluster of
N single-threaded worker processes, started and stopped here) and on an existing cluster
(``scheduler="tcp://host:8786"``), which is how a study grows past one machine.  The client
validates the study before any run (StudyError), sends each FMU's bytes to the workers once,
submits the runs in small batches, and writes the rows as they arrive (results.py), so that an
interrupted study run again with the same ``out`` does only the runs it has no row for.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

from .contract import couple
from .fmuinfo import read_model_info
from .results import ResultStore
from .spec import Study, StudyError, axis_names, describe, plan
from .worker import FMURef, run_batch


class ClusterLost(RuntimeError):
    """The scheduler or the connection to it went away mid-study (the study can be resumed)."""


def default_fmus(plant=None, controller=None, dist=None):
    """The FMU paths: given ones, else <dist>/ (WEBTENSION_DIST, else ./dist)."""
    dist = Path(dist or os.environ.get("WEBTENSION_DIST", "dist"))
    plant = Path(plant) if plant else dist / "WebPlant.fmu"
    controller = Path(controller) if controller else dist / "TensionController.fmu"
    missing = [str(p) for p in (plant, controller) if not p.exists()]
    if missing:
        raise FileNotFoundError(
            f"{', '.join(missing)} not found; build the FMUs with ./build-fmu, or pass --plant/--controller or --dist"
        )
    return plant, controller


def checked_fmus(
    study: Study, plant=None, controller=None, plant_map=None, assume_no_feedthrough=None, log=None, dist=None
):
    """(Coupling, plant path, controller path) of a study: the FMUs given, else the study's, else
    dist/; the plant checked against the plant contract (PlantError), the check's summary logged."""
    plant, controller = default_fmus(plant or study.plant, controller or study.controller, dist)
    assume = study.assume_no_feedthrough if assume_no_feedthrough is None else assume_no_feedthrough
    coupling, report = couple(plant, plant_map or study.plant_map, assume)
    if log is not None and report.summary():
        log(report.summary())
    return coupling, plant, controller


def settings_of(study: Study) -> dict:
    return {
        "case": study.case,
        "stop_time": study.stop_time,
        "step_size": study.step_size,
        "settle_band": study.settle_band,
        "record": list(study.record),
    }


def _batches(items, size):
    for i in range(0, len(items), size):
        yield items[i : i + size]


def _progress(total, initial, enabled):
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


def _client(workers, scheduler):
    import logging

    from distributed import Client, LocalCluster

    # distributed logs a lost scheduler or a closing worker as tracebacks; the study reports
    # what happened itself (ClusterLost, failed rows)
    for name in ["distributed", *logging.root.manager.loggerDict]:
        if name.startswith("distributed"):
            logging.getLogger(name).setLevel(logging.CRITICAL)

    if scheduler:
        try:
            return Client(scheduler, timeout="30s"), None
        except (OSError, TimeoutError) as e:
            raise ClusterLost(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    n = workers or os.cpu_count() or 1
    # the scheduler's HTTP server moves off a port another cluster has taken; that is no news here
    import warnings

    warnings.filterwarnings("ignore", message="Port [0-9]+ is already in use", category=UserWarning)
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=40,
        worker_dashboard_address=None,
    )
    return Client(cluster), cluster


def sweep(
    study: Study,
    out,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    plant=None,
    controller=None,
    plant_map=None,
    assume_no_feedthrough: bool | None = None,
    coupling=None,
    progress: bool | None = None,
    batch_size: int | None = None,
    retry_failed: bool = False,
    flush_rows: int = 16,
    flush_seconds: float = 2.0,
    reuse: bool = True,
    log=None,
):
    """Run every run of ``study`` that ``out`` has no row for; the study's table (pyarrow).

    ``workers``: processes of a local cluster (default: one per core); ``scheduler``: the
    address of an existing Dask scheduler instead.  ``progress``: None shows a bar on a
    terminal only.  Rows are written every ``flush_rows`` rows or ``flush_seconds``.
    ``plant_map``/``assume_no_feedthrough`` (default: the study's) couple a third-party plant;
    ``coupling`` (contract.couple's) instead of them skips the check, made already.
    Raises StudyError (naming the axis and the value) before any run for a bad study, and
    contract.PlantError (naming the variable) for a plant that does not meet the contract:
    then nothing is written.
    """
    log = log or (lambda msg: print(msg, file=sys.stderr))
    if coupling is None:
        coupling, plant, controller = checked_fmus(study, plant, controller, plant_map, assume_no_feedthrough, log)
    else:
        plant, controller = default_fmus(plant or study.plant, controller or study.controller)
    pinfo, cinfo = coupling.view(read_model_info(plant)), read_model_info(controller)
    runs = plan(study, pinfo, cinfo, coupling)
    if not runs:
        raise StudyError("the study has no runs")
    infos = {"plant": pinfo, "controller": cinfo}
    names = axis_names(study)
    axis_types = {n: infos[n.split(".", 1)[0]].variables[n.split(".", 1)[1]].type for n in names}
    axis_units = {n: infos[n.split(".", 1)[0]].variables[n.split(".", 1)[1]].unit or "" for n in names}
    fixed = {k: v for k, v in runs[0].values.items() if k not in runs[0].axes}
    store = ResultStore(out, axis_types, describe(study), {"axis_units": axis_units, "fixed": fixed})
    have = store.open()
    done = store.done_ids(have, retry_failed)
    todo = [r for r in runs if r.run_id not in done]
    n_done = len(runs) - len(todo)
    if n_done:
        log(f"{out}: {n_done} of {len(runs)} runs have a row already; running the other {len(todo)}")
    settings = settings_of(study)
    failures = 0
    if todo:
        client, cluster = _client(workers, scheduler)
        bar = _progress(len(runs), n_done, progress)
        try:
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or (workers or 1))
            size = batch_size or max(1, min(4, math.ceil(len(todo) / (4 * n_workers))))
            refs = client.scatter([FMURef.from_path(plant), FMURef.from_path(controller)], broadcast=True)
            futures = []
            for batch in _batches(todo, size):
                payload = [{"index": r.index, "run_id": r.run_id, "values": r.values, "axes": r.axes} for r in batch]
                futures.append(
                    client.submit(
                        run_batch,
                        payload,
                        settings,
                        refs[0],
                        refs[1],
                        reuse,
                        coupling,
                        key=f"webtension-{batch[0].run_id}-{len(batch)}",
                        pure=False,
                        retries=0,
                    )
                )
            futures_batches = {f.key: b for f, b in zip(futures, _batches(todo, size))}
            from concurrent.futures import CancelledError

            from distributed import KilledWorker, as_completed

            for fut in as_completed(futures):
                try:
                    rows = fut.result()
                except (CancelledError, OSError, TimeoutError) as e:
                    # the cluster went away (a killed scheduler, a lost connection): the runs
                    # without a row stay to do; the same command resumes the study
                    raise ClusterLost(f"{type(e).__name__}: {e}") from None
                except Exception as e:  # noqa: BLE001 - the task failed: its runs are failed rows
                    why = "its worker died each time it ran them" if isinstance(e, KilledWorker) else ""
                    rows = [
                        (
                            {
                                "run_id": r.run_id,
                                "run_index": r.index,
                                **r.axes,
                                "status": "failed",
                                "error": f"{type(e).__name__}: {e}" + (f" ({why})" if why else ""),
                            },
                            None,
                        )
                        for r in futures_batches[fut.key]
                    ]
                for row, trajectory in rows:
                    failures += row["status"] != "ok"
                    store.add(row, trajectory)
                bar.update(len(rows))
                if failures:
                    bar.set_postfix(failed=failures)
                if store.due(flush_rows, flush_seconds):
                    store.flush()
        except ClusterLost as e:
            store.flush()
            bar.close()
            raise ClusterLost(
                f"the Dask cluster went away ({e}); {store.rows_written} rows are kept in {store.parts}: "
                "run the same command again (with a running scheduler) to finish"
            ) from None
        except KeyboardInterrupt:
            store.flush()
            bar.close()
            log(f"\ninterrupted: the rows so far are kept in {store.parts}; run the same command again to finish")
            raise
        finally:
            store.flush()
            bar.close()
            try:
                client.close()
                if cluster is not None:
                    cluster.close()
            except Exception:  # noqa: BLE001 - a scheduler that is gone cannot be closed politely
                pass
    return store.consolidate([r.run_id for r in runs])


def run_locally(study: Study, runs, plant, controller, record=("plant.tension",), coupling=None):
    """Rerun some runs of ``study`` in this process (fresh instances): {run_id: trajectory}."""
    from .worker import Runner

    settings = settings_of(study)
    runner = Runner(str(plant), str(controller), reuse=True, coupling=coupling)
    out = {}
    try:
        for r in runs:
            result, *_ = runner.simulate(r.values, settings, record)
            out[r.run_id] = result
    finally:
        runner.close()
    return out


__all__ = ["ClusterLost", "checked_fmus", "default_fmus", "run_locally", "sweep"]
