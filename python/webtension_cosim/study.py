"""The start-up study: every case at every set point, the summary table and the plots.

    webtension-cosim study --out out/           (or python -m webtension_cosim.study)
    scripts/startup-study                        (the same, from the repository top)

The table has, per case at t_ref = 0.5 kgf: the tension at 1.9, 4.5, 6.9 and
9.9 s, the maximum and RMS deviation from t_ref over 0-10 s, and the maximum
difference to the load-cell case.  Tension is shown in kgf, to compare with
the paper and the docs/model.md §5 reference table; the JSON has SI values too.
Case 5 (friction identified online, beyond the paper: docs/model.md §6) has no
independent reference; its own block gives, at 0.3/0.5/0.8 kgf, the estimates at
7 s and the largest deviation over 5-10 s against Case 4's, and the drift run
(case5.py) its figures.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import case5
from .fmus import fmu_path
from .scenarios import CASES, ECCENTRIC, REFERENCE_KGF, REFERENCE_TIMES, T_REF_KGF, Scenario, from_kgf, to_kgf
from .simulation import simulate, value_at


def run_all(plant, controller, step_size=1e-3, set_points_kgf=T_REF_KGF):
    """{(case, t_ref_kgf): result} for every case and set point, plus the eccentric run under ("ecc", 0.5)."""
    results = {}
    for t_kgf in set_points_kgf:
        for case in CASES:
            sc = Scenario(case=case, t_ref=from_kgf(t_kgf), step_size=step_size)
            results[(case, t_kgf)] = simulate(sc, plant, controller, record=case5.RECORD5)
    results[("ecc", 0.5)] = simulate(ECCENTRIC.with_(step_size=step_size), plant, controller)
    return results


def deviation_stats(result, t_ref):
    dev = result["plant.tension"] - t_ref
    return float(np.max(np.abs(dev))), float(np.sqrt(np.mean(dev**2)))


def summary(results, t_ref_kgf=0.5):
    """One row per case: SI values (N) and the same in kgf."""
    t_ref = from_kgf(t_ref_kgf)
    lc = results[("LC", t_ref_kgf)]["plant.tension"]
    rows = []
    for case in CASES:
        r = results[(case, t_ref_kgf)]
        max_dev, rms_dev = deviation_stats(r, t_ref)
        tensions = [value_at(r, "plant.tension", t) for t in REFERENCE_TIMES]
        rows.append(
            {
                "case": case,
                "t_ref_N": t_ref,
                "tension_N": dict(zip(map(str, REFERENCE_TIMES), tensions)),
                "tension_kgf": dict(zip(map(str, REFERENCE_TIMES), map(to_kgf, tensions))),
                # Case 5 has no independent reference (beyond the paper)
                "reference_kgf": dict(zip(map(str, REFERENCE_TIMES), REFERENCE_KGF[case]))
                if case in REFERENCE_KGF
                else None,
                "max_deviation_N": max_dev,
                "rms_deviation_N": rms_dev,
                "max_difference_to_LC_N": float(np.max(np.abs(r["plant.tension"] - lc))),
            }
        )
    return rows


def format_table(rows, step_size):
    head = (
        f"Start-up study, t_ref = {to_kgf(rows[0]['t_ref_N']):.1f} kgf, communication step "
        f"{step_size * 1e3:g} ms; tension in kgf (docs/model.md §5 reference in brackets)"
    )
    cols = "".join(f"  {f't({t:g} s)':13}" for t in REFERENCE_TIMES)
    lines = [head, "", f"{'case':6}{cols}  {'max|dev|':9}{'RMS dev':9}max|t-t_LC|  [kgf]", ""]
    for row in rows:
        ref = row["reference_kgf"]
        cells = "".join(
            f"  {row['tension_kgf'][str(t)]:.3f} " + (f"({ref[str(t)]:.3f})" if ref else "(  -  )")
            for t in REFERENCE_TIMES
        )
        lines.append(
            f"{row['case']:6}{cells}  {to_kgf(row['max_deviation_N']):<9.4f}"
            f"{to_kgf(row['rms_deviation_N']):<9.4f}{to_kgf(row['max_difference_to_LC_N']):.4f}"
        )
    lines.append("")
    lines.append(
        "max|dev|, RMS dev: deviation of the tension from t_ref over 0-10 s; "
        "max|t-t_LC|: largest difference to the load-cell case."
    )
    if any(row["reference_kgf"] is None for row in rows):
        lines.append("(  -  ): no independent reference (Case 5 is beyond the paper: docs/model.md §6).")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="webtension-cosim study", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="out", help="output folder for the PNGs and the summary (default out/)")
    ap.add_argument(
        "--dist", help="folder with WebPlant.fmu and TensionController.fmu (default: the rule of webtension_cosim.fmus)"
    )
    ap.add_argument("--step", type=float, default=1e-3, help="communication step in s (a multiple of 1 ms)")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--no-drift", action="store_true", help="leave out Case 5's drift run (3 runs of 20 s)")
    args = ap.parse_args(argv)

    plant, controller = fmu_path("plant", folder=args.dist), fmu_path("controller", folder=args.dist)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    t0 = time.perf_counter()
    results = run_all(str(plant), str(controller), step_size=args.step)
    elapsed = time.perf_counter() - t0
    rows = summary(results)
    table = format_table(rows, args.step)
    from .fmuinfo import read_model_info

    plant_info = read_model_info(str(plant))
    case5_rows = case5.study_rows(results, plant_info)
    t1 = time.perf_counter()
    drift = None
    if not args.no_drift:
        drift_runs, drift = case5.drift(str(plant), str(controller), case5.Drift(step_size=args.step))
    elapsed_drift = time.perf_counter() - t1
    text = table + "\n\n" + case5.format_study(case5_rows)
    if drift is not None:
        text += "\n\n" + case5.format_drift(drift)
    print(text)
    print(
        f"\n{len(results)} runs of 10 s in {elapsed:.1f} s"
        + (f", 3 drift runs of 20 s in {elapsed_drift:.1f} s" if drift else "")
    )
    (out / "summary.txt").write_text(text + "\n")
    report = {"step_size_s": args.step, "units": "SI (N, s); *_kgf in kgf", "cases": rows, "case5": case5_rows}
    if drift is not None:
        report["case5_drift"] = drift
    (out / "summary.json").write_text(json.dumps(report, indent=2) + "\n")
    if not args.no_plots:
        from . import plots

        written = plots.write_all(results, out, truth=case5.friction_truth(plant_info))
        if drift is not None:
            written.append(plots.case5_drift(drift_runs, drift, out / "case5_drift.png"))
        print("plots: " + ", ".join(str(p) for p in written))
    print(f"summary: {out / 'summary.txt'}, {out / 'summary.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
