"""The ``webtension-cosim`` command: one run, batch studies, the start-up study, the SSP.

    webtension-cosim run --case Case4 --set controller.tension_ref="0.3 kgf" --out run.csv
    webtension-cosim sweep --case Case4 --set controller.C_hat=0.8x,1.0x,1.2x \\
        --set controller.tension_ref="0.3 kgf,0.5 kgf" --workers 2 --out study.parquet
    webtension-cosim sweep mismatch.toml --scheduler tcp://10.0.0.5:8786 --out mismatch.parquet
    webtension-cosim study --out out/         the paper's start-up study (the main job)
    webtension-cosim case5 drift|robustness --out out/case5
                                              Case 5's drift run and robustness map (docs/case5.md)
    webtension-cosim ssp dist/                dist/WebTensionSystem.ssp
    webtension-cosim info dist/WebPlant.fmu   the variables a study can set, with units and bounds
    webtension-cosim units                    the units a value may carry
    webtension-cosim check-plant MODEL.fmu [--map MAP.toml]   a roll model against the plant contract

A plant other than WebPlant (``--plant MODEL.fmu``, with ``--map MAP.toml`` if its names or
units differ) is checked against the plant contract (docs/plant-contract.md) before every run
and study, which it refuses, listing every problem, when the plant does not meet it.

Every subcommand has --help.  Values are SI unless they carry a unit (docs/studies.md).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .scenarios import CASES, RECORD


def _fmu_args(p):
    g = p.add_argument_group("FMUs")
    g.add_argument(
        "--dist", help="folder with WebPlant.fmu and TensionController.fmu (default: see webtension_cosim.fmus)"
    )
    g.add_argument("--plant", help="the plant FMU (default <dist>/WebPlant.fmu); checked against the plant contract")
    g.add_argument("--controller", help="the controller FMU (default <dist>/TensionController.fmu)")
    _plant_args(g)
    p.add_argument(
        "--engine",
        choices=("fmpy", "native"),
        default="fmpy",
        help="fmpy: the FMPy engine (the reference); native: the core's Rust engine (same doubles, faster)",
    )


def _plant_args(g):
    g.add_argument("--map", metavar="MAP.toml", help="the plant's mapping file: its names and units as the contract's")
    g.add_argument(
        "--assume-no-feedthrough",
        action="store_true",
        default=None,
        help="take the plant's outputs as depending on none of its inputs, whatever its ModelStructure says",
    )


def _time_args(p, stop_default=None, step_default=None):
    p.add_argument("--stop", help=f"stop time, s or with a unit (default {stop_default or 'the study file or 10 s'})")
    p.add_argument("--step", help=f"communication step (default {step_default or 'the study file or 1 ms'})")


def _seconds(text):
    from .units import si

    return si(text, "s")


def _fmus(args):
    from .fmus import fmu_path

    return fmu_path("plant", args.plant, args.dist), fmu_path("controller", args.controller, args.dist)


def _plan(args, study):
    """The study planned by the core on the FMUs of ``args`` (a third-party plant checked first)."""
    from .spec import plan

    plant, controller = _fmus(args)
    p = plan(study, plant, controller, args.map, args.assume_no_feedthrough)
    if p.check_summary():
        print(p.check_summary(), file=sys.stderr)
    return p


# ------------------------------------------------------------------------------ run


def cmd_run(args):
    from .metrics import COLUMNS, UNITS
    from .simulation import structured
    from .spec import study_from_cli
    from .units import G
    from .worker import Runner

    kw = {}
    if args.stop:
        kw["stop_time"] = _seconds(args.stop)
    if args.step:
        kw["step_size"] = _seconds(args.step)
    study = study_from_cli(args.case, args.set or (), **kw)
    if study.axes:
        bad = ", ".join(a.name for a in study.axes)
        raise ValueError(f"one value per --set ({bad} has several; use 'webtension-cosim sweep')")
    if args.out:
        record = tuple(r.strip() for r in args.record.split(",")) if args.record else RECORD
        study = study.with_(record=record)
    p = _plan(args, study)
    [run] = p.runs()
    runner = Runner(p, args.engine)
    try:
        row, trajectory = runner.run(run)
    finally:
        runner.close()
    if row["status"] != "ok":
        print(f"webtension-cosim run: run {run['run_id']} failed: {row['error']}", file=sys.stderr)
        return 1
    if args.out and trajectory is not None:
        result = structured(*trajectory)
        names = list(result.dtype.names or ())[1:]
        _write_trajectory(result, names, args.out)
        print(f"wrote {args.out}: {len(result)} rows, time + {len(names)} columns")
    print(f"run {run['run_id']}: {study.case}" + "".join(f", {k}={v!r}" for k, v in run["values"].items()))
    for name in COLUMNS:
        x, unit = row[name], UNITS[name]
        print(f"  {name:26} {x:10.6g} {unit}" + (f"  ({x / G:.4g} kgf)" if unit == "N" else ""))
    print(f"  {'wall_s':26} {row['wall_s']:.3f} s")
    return 0


def _write_trajectory(result, names, out):
    out = Path(out)
    cols = ["time", *names]
    if out.suffix == ".parquet":
        import numpy as np
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({n: pa.array(np.ascontiguousarray(result[n])) for n in cols}), out)
    elif out.suffix == ".csv":
        import numpy as np

        data = np.column_stack([result[n] for n in cols])
        np.savetxt(out, data, delimiter=",", header=",".join(cols), comments="", fmt="%.17g")
    else:
        raise ValueError(f"--out {out}: give a .csv or a .parquet file")


# ------------------------------------------------------------------------------ sweep


def _study_from_args(args):
    from .spec import load_study, study_from_cli

    kw = {}
    if args.stop:
        kw["stop_time"] = _seconds(args.stop)
    if args.step:
        kw["step_size"] = _seconds(args.step)
    if args.record:
        kw["record"] = tuple(r.strip() for r in args.record.split(","))
    if args.study:
        study = load_study(args.study)
        inline = study_from_cli(args.case or study.case, args.set or (), args.sample or ())
        changes = dict(kw)
        if args.case:
            changes["case"] = args.case
        if inline.set:
            changes["set"] = {**study.set, **inline.set}
        if inline.axes:
            changes["axes"] = study.axes + inline.axes
        for name in ("samples", "method", "seed"):
            if getattr(args, name) is not None:
                changes[name] = getattr(args, name)
        return study.with_(**changes)
    return study_from_cli(
        args.case or "Case4",
        args.set or (),
        args.sample or (),
        samples=args.samples or 0,
        method=args.method or "lhs",
        seed=args.seed or 0,
        name=Path(args.out).stem,
        **kw,
    )


def _quiet_dask_connection_logs():
    """The command says itself when the cluster goes away (and how to finish): distributed's own
    logged tracebacks of the lost connection would bury that. An application's choice, so the
    CLI makes it, not the library."""
    import logging

    import distributed  # noqa: F401 - it sets its loggers' levels when imported: set ours after

    for name in ("distributed.client", "distributed.comm", "distributed.core", "distributed.batched"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def cmd_sweep(args):
    from .errors import ResumeError, StudyError
    from .sweeps import ClusterLost, sweep

    try:
        study = _study_from_args(args)
        plant, controller = _fmus(args)
        if args.dry_run:
            runs = _plan(args, study).runs()
            for r in runs:
                print(r["run_id"], " ".join(f"{k}={v!r}" for k, v in r["axes"].items()))
            print(f"{len(runs)} runs", file=sys.stderr)
            return 0
        if args.scheduler:
            _quiet_dask_connection_logs()
        table = sweep(
            study,
            args.out,
            workers=args.workers,
            scheduler=args.scheduler,
            engine=args.engine,
            plant=plant,
            controller=controller,
            plant_map=args.map,
            assume_no_feedthrough=args.assume_no_feedthrough,
            progress=False if args.quiet else None,
            batch_size=args.batch_size,
            retry_failed=args.retry_failed,
            flush_rows=args.flush_rows,
        )
    except StudyError as e:
        print("webtension-cosim sweep: the study was refused before any run:", file=sys.stderr)
        for p in e.problems:
            print(f"  {p}", file=sys.stderr)
        return 2
    except ResumeError as e:
        print(f"webtension-cosim sweep: {e}", file=sys.stderr)
        return 2
    except ClusterLost as e:
        print(f"webtension-cosim sweep: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    print(f"wrote {args.out}: {table.num_rows} rows")
    code = _report(table, args, study, plant, controller)
    failed = sum(s != "ok" for s in table.column("status").to_pylist())
    return 1 if failed else code


def _report(table, args, study=None, plant=None, controller=None):
    from . import report

    print(report.summary_text(table, args.metric, args.top))
    if args.no_plots:
        return 0
    folder = Path(args.plots) if args.plots else Path(args.out).with_name(Path(args.out).stem + "_plots")
    folder.mkdir(parents=True, exist_ok=True)
    images = []
    if table.num_rows > 1:  # one run has no axis to plot against
        images += [
            report.plot_metrics_vs_axes(table, folder / "metrics_vs_axes.png"),
            report.plot_heatmap(table, folder / "heatmap.png", args.metric),
        ]
    if study is not None:
        from .simulation import run_spec

        ok, _ = report.ranked(table, args.metric)
        if ok:
            from .spec import plan

            p = plan(study, plant, controller, args.map, args.assume_no_feedthrough)
            runs = {r["run_id"]: r for r in p.runs()}
            picked = [runs[ok[0]["run_id"]]] + ([runs[ok[-1]["run_id"]]] if len(ok) > 1 else [])
            names = ["plant.tension", "controller.v_ref", "plant.v_r"]
            traj = {r["run_id"]: run_spec(p.spec(r, names), args.engine) for r in picked}
            labels = {picked[0]["run_id"]: "best"} | ({picked[-1]["run_id"]: "worst"} if len(picked) > 1 else {})
            t_ref = {}
            for r in picked:
                profile = p.spec(r, []).profile
                assert profile is not None  # a study's run has its profile
                t_ref[r["run_id"]] = profile["t_ref"]
            images.append(report.plot_best_worst(traj, labels, t_ref, folder / "best_worst.png"))
    images = [p for p in images if p]
    page = report.write_html(table, images, folder / "report.html", args.metric)
    print("plots: " + ", ".join(str(p) for p in images) + f"; {page}")
    return 0


def cmd_report(args):
    from .results import read_table

    table = read_table(args.table)
    args.out = args.table
    return _report(table, args)


# ------------------------------------------------------------------------------ other


def cmd_study(args):
    from .study import main

    return main(args.rest)


def cmd_ssp(args):
    from .ssp import main

    return main(args.rest)


def cmd_case5(args):
    from .case5 import main

    return main(args.rest)


def cmd_info(args):
    from .fmuinfo import read_model_info

    info = read_model_info(args.fmu)
    print(f"{info.model_name}  guid {info.guid}")
    print(f"{'name':22} {'causality':10} {'type':8} {'unit':10} {'start':>14} {'min':>8} {'max':>8}")
    for v in info.variables.values():
        if args.all or v.causality in ("parameter", "input"):
            start = "" if v.start is None else f"{v.start!r}"
            lo = "" if v.min is None else f"{v.min!r}"
            hi = "" if v.max is None else f"{v.max!r}"
            print(f"{v.name:22} {v.causality:10} {v.type:8} {v.unit or '':10} {start:>14} {lo:>8} {hi:>8}")
    return 0


def cmd_check_plant(args):
    from . import _core

    controller = args.controller
    if controller is None and not args.no_trial:
        from .fmus import fmu_path

        try:
            controller = fmu_path("controller", None, args.dist)
        except FileNotFoundError:
            controller = None  # the report says the trial was skipped, and why
    ok, text = _core.check_plant(
        str(args.fmu),
        args.map,
        bool(args.assume_no_feedthrough),
        None if controller is None else str(controller),
        not args.no_trial,
    )
    print(text)
    return 0 if ok else 2


def cmd_units(args):
    from .units import describe_dims, table

    for name, (factor, offset, dims) in table().items():
        shift = f" + {offset!r}" if offset else ""
        print(f"{name:12} SI value = {factor!r:>22} x value{shift}   [{describe_dims(dims)}]")
    return 0


def parser():
    ap = argparse.ArgumentParser(
        prog="webtension-cosim",
        description="Co-simulation of WebPlant.fmu and TensionController.fmu with FMPy: one run, batch "
        "studies in parallel with Dask, the paper's start-up study, the SSP. Values are SI unless they carry "
        "a unit ('0.5 kgf', '4.9 N', '1.2x' for a factor on the base value).",
        epilog="See docs/studies.md for the study format, the units, the metrics and the result table.",
    )
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("run", help="one run, its metrics, optionally its trajectory as CSV or Parquet")
    p.add_argument("--case", default="Case4", choices=list(CASES), help="the paper's case (default Case4)")
    p.add_argument(
        "--set", action="append", metavar="NAME=VALUE", help="a start value, e.g. controller.tension_ref='0.3 kgf'"
    )
    _time_args(p, "10 s", "1 ms")
    p.add_argument("--record", help="comma-separated <instance>.<variable> to write (default: all outputs)")
    p.add_argument("--out", help="trajectory file: .csv or .parquet (a time column + one per variable)")
    _fmu_args(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "sweep",
        help="a batch study in parallel with Dask: a Parquet table, a progress bar, plots; resumable",
        description="Run a study (a TOML file, or inline --case/--set/--sample) on a local Dask cluster "
        "(--workers) or an existing one (--scheduler). Bad input is refused before any run. Run the same "
        "command again after an interruption: only the missing runs run.",
    )
    p.add_argument("study", nargs="?", help="study file (TOML, docs/studies.md); inline options add to it")
    p.add_argument("--case", choices=list(CASES), help="base case (default Case4)")
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=V[,V...]",
        help="one value: fixed for every run; several (comma-separated): a grid axis",
    )
    p.add_argument("--sample", action="append", metavar="NAME=LOW..HIGH", help="a sampled axis (with --samples)")
    p.add_argument("--samples", type=int, help="number of samples of the sampled axes")
    p.add_argument("--method", choices=("lhs", "mc"), help="Latin hypercube (default) or Monte Carlo")
    p.add_argument("--seed", type=int, help="seed of the samples (default 0)")
    _time_args(p)
    p.add_argument("--record", help="trajectories to keep per run (comma-separated), in <out>.trajectories/")
    p.add_argument("--out", default="study.parquet", help="result table, .parquet (default study.parquet)")
    g = p.add_argument_group("cluster")
    g.add_argument("--workers", type=int, help="worker processes of a local cluster (default: one per core)")
    g.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    g.add_argument("--batch-size", type=int, help="runs per Dask task (default: automatic, at most 4)")
    g.add_argument("--flush-rows", type=int, default=16, help="write the rows every N runs (default 16) or 2 s")
    p.add_argument("--retry-failed", action="store_true", help="run the failed runs of an earlier attempt again")
    p.add_argument("--dry-run", action="store_true", help="list the runs and their ids, run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress bar (it is off anyway when not on a terminal)")
    _report_args(p)
    _fmu_args(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("report", help="the summary and plots of a result table (again)")
    p.add_argument("table", help="the study's .parquet")
    _report_args(p)
    p.set_defaults(func=cmd_report)

    for name, fn, text in (
        ("study", cmd_study, "the paper's start-up study: table, summary.txt/json and PNGs (the main job)"),
        ("ssp", cmd_ssp, "write WebTensionSystem.ssp (both FMUs, connections, a parameter set per case)"),
        ("case5", cmd_case5, "Case 5 (friction identified online): drift run, robustness map (docs/case5.md)"),
    ):
        p = sub.add_parser(name, help=text, add_help=False)
        p.add_argument("rest", nargs=argparse.REMAINDER, help=f"the options of {name} (see {name} --help)")
        p.set_defaults(func=fn)

    p = sub.add_parser("info", help="the variables of an FMU: causality, type, unit, start, min, max")
    p.add_argument("fmu")
    p.add_argument("--all", action="store_true", help="outputs and locals too, not only what a study can set")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser(
        "check-plant",
        help="check a roll model (an FMU) against the plant contract: names, units, causality, timing, signs",
        description="Check a plant FMU against the plant contract (docs/plant-contract.md): per contract variable "
        "found / mapped / missing, causality, variability, unit and its conversion to ours, the declared output "
        "dependencies; then a short trial of the model alone (initial state, sign conventions). Exits with 1 and "
        "every problem listed when the model does not meet the contract.",
    )
    p.add_argument("fmu", help="the plant FMU")
    _plant_args(p)
    p.add_argument("--no-trial", action="store_true", help="read the model description only; do not run the model")
    p.add_argument("--controller", help="the controller FMU for the trial's start values (default <dist>/...)")
    p.add_argument("--dist", help="folder with TensionController.fmu (default: $WEBTENSION_DIST or dist/)")
    p.set_defaults(func=cmd_check_plant)

    p = sub.add_parser("units", help="the units a value may carry (units.toml)")
    p.set_defaults(func=cmd_units)
    return ap


def _report_args(p):
    g = p.add_argument_group("summary")
    g.add_argument("--metric", default="rms_dev", help="metric to rank the runs by (default rms_dev)")
    g.add_argument("--top", type=int, default=5, help="how many best and worst runs to show (default 5)")
    g.add_argument("--plots", help="folder for the PNGs and report.html (default <out>_plots/)")
    g.add_argument("--no-plots", action="store_true")


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("study", "ssp", "case5"):  # their own parsers take every option, --help too
        from . import case5, ssp, study

        return {"study": study, "ssp": ssp, "case5": case5}[argv[0]].main(argv[1:])
    args = parser().parse_args(argv)
    try:
        return args.func(args) or 0
    except KeyboardInterrupt:  # README, "Exit status": what was done so far is kept
        print(f"webtension-cosim {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `... | head`: the reader has gone, nothing to report
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (FileNotFoundError, ValueError) as e:
        from .errors import StudyError

        if isinstance(e, StudyError) and len(e.problems) > 1:
            print(f"webtension-cosim {args.command}: refused before any run:", file=sys.stderr)
            for p in e.problems:
                print(f"  {p}", file=sys.stderr)
        else:
            print(f"webtension-cosim {args.command}: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
