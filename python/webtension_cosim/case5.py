"""Case 5 through the FMUs: its figures in the start-up study, the drift run and the robustness map.

Case 5 (docs/model.md §6, docs/case5.md) is Case 4 with ``b_hat = C_hat = 0`` and
``friction_adaptation = true``: the controller identifies the friction online and its outputs
``b_est``, ``C_est`` are the values its observer uses.

    webtension-cosim case5 drift --out out/case5        C_u, C_r doubled at 8 s, run to 20 s
    webtension-cosim case5 robustness --out out/case5   unequal friction on the rolls and
                                                        mismatched inertia, Case 5 vs Case 4 (Dask)

Every figure is measured on the recorded communication points (1 ms): tensions in N (kgf for
display only), friction in SI.  The truth the estimates are compared with is the plant's own
declared friction (``b_u``, ``C_u`` of WebPlant's model description: the unwind roll's, which
is what the observer compensates).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .scenarios import RECORD, T_REF_DEFAULT, T_REF_KGF, Scenario, from_kgf, to_kgf
from .simulation import make_system, value_at, window

CASE = "Case5"
#: the controller's outputs of the friction in use (b_hat/C_hat, or the online estimates)
FRICTION = ("controller.b_est", "controller.C_est")
RECORD5 = (*RECORD, *FRICTION)

# Case 5's requirements (docs/model.md §6.3)
T_ESTIMATE = 7.0  # s: b_est, C_est within ESTIMATE_TOLERANCE of the plant's by then
ESTIMATE_TOLERANCE = 0.10
WINDOW = (5.0, 10.0)  # s: the window of the largest deviation, Case 5 against Case 4
MAX_RATIO = 1.2  # Case 5's largest deviation over WINDOW at most this times Case 4's
DRIFT_RMS_RATIO = 2.0  # after the drift: Case 5's RMS at most this times Case 4's steady one


def friction_truth(plant_info) -> tuple[float, float]:
    """(b, C) of the plant's unwind roll: its declared ``b_u``, ``C_u`` (SI)."""
    d = plant_info.defaults() if hasattr(plant_info, "defaults") else dict(plant_info)
    return float(d["b_u"]), float(d["C_u"])


def max_dev(result, t_ref, t0, t1) -> float:
    """The largest |tension - t_ref| over the points t0 <= t <= t1 [N]."""
    w = window(result, t0, t1)
    return float(np.max(np.abs(w["plant.tension"] - t_ref)))


def rms_dev(result, t_ref, t0, t1) -> float:
    """The RMS of tension - t_ref over the points t0 <= t <= t1 [N]."""
    w = window(result, t0, t1)
    return float(np.sqrt(np.mean((w["plant.tension"] - t_ref) ** 2)))


def first_change(result, name) -> float:
    """The first time ``name`` differs from its initial value (NaN if never)."""
    v = result[name]
    idx = np.flatnonzero(v != v[0])
    return float(result["time"][idx[0]]) if idx.size else math.nan


# ----------------------------------------------------------------------------- the study


def study_rows(results, plant_info, set_points_kgf=T_REF_KGF) -> list[dict]:
    """The issue's Case 5 figures per set point, from the start-up study's results
    ({(case, t_ref_kgf): result} of study.run_all, Case 5 recorded with RECORD5)."""
    b, C = friction_truth(plant_info)
    rows = []
    for kgf in set_points_kgf:
        r5, r4 = results[(CASE, kgf)], results[("Case4", kgf)]
        t_ref = from_kgf(kgf)
        b7 = value_at(r5, "controller.b_est", T_ESTIMATE)
        C7 = value_at(r5, "controller.C_est", T_ESTIMATE)
        late = window(r5, T_ESTIMATE, r5["time"][-1])
        worst_b = float(np.max(np.abs(late["controller.b_est"] / b - 1.0)))
        worst_C = float(np.max(np.abs(late["controller.C_est"] / C - 1.0)))
        m5, m4 = max_dev(r5, t_ref, *WINDOW), max_dev(r4, t_ref, *WINDOW)
        w5, w4 = window(r5, *WINDOW), window(r4, *WINDOW)
        rows.append(
            {
                "t_ref_kgf": kgf,
                "t_ref_N": t_ref,
                "b_plant": b,
                "C_plant": C,
                "b_est_7s": b7,
                "C_est_7s": C7,
                "b_error_7s": b7 / b - 1.0,
                "C_error_7s": C7 / C - 1.0,
                "b_worst_error_after_7s": worst_b,
                "C_worst_error_after_7s": worst_C,
                "estimates_in_use_s": first_change(r5, "controller.C_est"),
                "max_dev_5_10_case5_N": m5,
                "max_dev_5_10_case4_N": m4,
                "ratio_5_10": m5 / m4,
                "max_difference_to_case4_5_10_N": float(np.max(np.abs(w5["plant.tension"] - w4["plant.tension"]))),
                "rms_dev_case5_N": rms_dev(r5, t_ref, 0.0, r5["time"][-1]),
                "rms_dev_case4_N": rms_dev(r4, t_ref, 0.0, r4["time"][-1]),
                "estimates_ok": worst_b <= ESTIMATE_TOLERANCE and worst_C <= ESTIMATE_TOLERANCE,
                "deviation_ok": m5 <= MAX_RATIO * m4,
            }
        )
    return rows


def format_study(rows) -> str:
    lines = [
        "Case 5 (friction identified online, docs/model.md §6): estimates at 7 s against the plant's "
        f"b_u = {rows[0]['b_plant']:.5g} N.m.s/rad, C_u = {rows[0]['C_plant']:.5g} N.m;",
        "largest tension deviation over 5-10 s against Case 4's (requirements: within 10 % by 7 s; "
        f"at most {MAX_RATIO:g}x Case 4)",
        "",
        f"{'t_ref':>7}  {'b_est(7 s)':>11} {'err':>7}  {'C_est(7 s)':>11} {'err':>7}  {'in use':>6}  "
        f"{'max|dev| 5-10 s: Case 5':>24} {'Case 4':>8} {'ratio':>6}  {'max|t5-t4|':>10}  ok",
    ]
    for r in rows:
        ok = "yes" if r["estimates_ok"] and r["deviation_ok"] else "NO"
        lines.append(
            f"{r['t_ref_kgf']:>3.1f} kgf  {r['b_est_7s']:>11.5g} {100 * r['b_error_7s']:>+6.2f}%  "
            f"{r['C_est_7s']:>11.5g} {100 * r['C_error_7s']:>+6.2f}%  {r['estimates_in_use_s']:>5.3f}s  "
            f"{r['max_dev_5_10_case5_N']:>20.4f} N {r['max_dev_5_10_case4_N']:>6.4f} N {r['ratio_5_10']:>6.3f}  "
            f"{r['max_difference_to_case4_5_10_N']:>8.4f} N  {ok}"
        )
    lines += [
        "",
        "err: estimate / plant - 1; in use: when the observer starts using the estimates (before: b_hat = "
        "C_hat = 0); max|t5-t4|: largest difference of the two tensions over 5-10 s; ok: both estimates "
        "within 10 % from 7 s to the end, and the ratio <= 1.2.",
    ]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- drift


@dataclass(frozen=True)
class Drift:
    """The drift run: the plant's Coulomb and static friction times ``factor`` at ``t_change``."""

    t_ref: float = T_REF_DEFAULT  # N
    t_change: float = 8.0  # s
    factor: float = 2.0
    t_follow: float = 9.0  # s: Ĉ within ESTIMATE_TOLERANCE of the new C by then ("within 1 s")
    window: tuple = (10.0, 20.0)  # s: the RMS tension error after the change
    stop_time: float = 20.0  # s (the unwind roll is at R_u ≈ 23 mm then, above its 12.5 mm core)
    step_size: float = 1e-3  # s


#: the plant's tunable friction that the drift scales; static first when it grows, Coulomb first
#: when it shrinks, so that C_s >= C holds after every single set
COULOMB = ("C_u", "C_r")
STATIC = ("C_su", "C_sr")


def scale_friction(system, factor: float) -> tuple[dict, dict]:
    """Multiply the plant's Coulomb and static friction by ``factor`` (fmi2SetReal between two
    steps, one variable at a time); ({name: before}, {name: after})."""
    names = STATIC + COULOMB if factor >= 1.0 else COULOMB + STATIC
    before = {n: float(system.get(f"plant.{n}")) for n in names}
    after = {}
    for n in names:
        after[n] = factor * before[n]
        system.set(f"plant.{n}", after[n])
    return before, after


def drift_run(case, plant, controller, change: bool, d: Drift = Drift()):
    """One run of the drift experiment: (result with RECORD5, friction before, after the change)."""
    sc = Scenario(case=case, t_ref=d.t_ref, step_size=d.step_size, stop_time=d.stop_time)
    system = make_system(sc, plant, controller)
    try:
        first = system.run(d.t_change, d.step_size, record=RECORD5)
        before = after = {n: float(system.get(f"plant.{n}")) for n in STATIC + COULOMB}
        if change:
            before, after = scale_friction(system, d.factor)
        rest = system.run(d.stop_time, d.step_size, record=RECORD5)
    finally:
        system.terminate()
    return np.concatenate([first, rest[1:]]), before, after


DRIFT_RUNS = (
    ("Case5", CASE, True),  # Case 5, the friction doubled at 8 s
    ("Case4 stale", "Case4", True),  # Case 4 holding its offline (now stale) C_hat
    ("Case4 steady", "Case4", False),  # Case 4 without the change: the reference error
)


def drift(plant, controller, d: Drift = Drift()) -> tuple[dict, dict]:
    """The three drift runs and their figures: ({label: result}, figures)."""
    runs, frictions = {}, {}
    for label, case, change in DRIFT_RUNS:
        runs[label], before, after = drift_run(case, plant, controller, change, d)
        frictions[label] = (before, after)
    before, after = frictions["Case5"]
    C_old, C_new = before["C_u"], after["C_u"]
    r5 = runs["Case5"]
    C_follow = value_at(r5, "controller.C_est", d.t_follow)
    # when Ĉ came (and stayed) within the tolerance of the new C: the point after the last one outside
    late = window(r5, d.t_change, d.stop_time)
    off = np.flatnonzero(np.abs(late["controller.C_est"] / C_new - 1.0) > ESTIMATE_TOLERANCE)
    last = int(off[-1]) if off.size else -1
    settled = float(late["time"][last + 1]) if last + 1 < len(late) else math.nan
    rms = {label: rms_dev(r, d.t_ref, *d.window) for label, r in runs.items()}
    figures = {
        "t_ref_N": d.t_ref,
        "t_change_s": d.t_change,
        "factor": d.factor,
        "C_u_before": C_old,
        "C_u_after": C_new,
        "C_est_before_change": value_at(r5, "controller.C_est", d.t_change),
        "C_est_at_follow": C_follow,
        "t_follow_s": d.t_follow,
        "C_error_at_follow": C_follow / C_new - 1.0,
        "C_within_10pct_after_s": settled - d.t_change,
        "b_est_end": float(r5["controller.b_est"][-1]),
        "window_s": list(d.window),
        "rms_case5_N": rms["Case5"],
        "rms_case4_stale_N": rms["Case4 stale"],
        "rms_case4_steady_N": rms["Case4 steady"],
        "rms_ratio_case5_to_case4_steady": rms["Case5"] / rms["Case4 steady"],
        "rms_ratio_stale_to_case4_steady": rms["Case4 stale"] / rms["Case4 steady"],
        "max_dev_case5_after_window_start_N": max_dev(r5, d.t_ref, *d.window),
        "follow_ok": abs(C_follow / C_new - 1.0) <= ESTIMATE_TOLERANCE,
        "rms_ok": rms["Case5"] <= DRIFT_RMS_RATIO * rms["Case4 steady"],
    }
    return runs, figures


def format_drift(f) -> str:
    w0, w1 = f["window_s"]
    ok = "yes" if f["follow_ok"] and f["rms_ok"] else "NO"
    return "\n".join(
        [
            f"Case 5 drift: plant C_u, C_r (and C_su, C_sr) x{f['factor']:g} at {f['t_change_s']:g} s "
            f"({f['C_u_before']:.5g} -> {f['C_u_after']:.5g} N.m), t_ref = {to_kgf(f['t_ref_N']):.1f} kgf, "
            f"constant speed to {w1:g} s",
            f"  C_est at {f['t_follow_s']:g} s       {f['C_est_at_follow']:.5g} N.m "
            f"({100 * f['C_error_at_follow']:+.2f} % of the new C; within 10 % from "
            f"{f['C_within_10pct_after_s']:.3f} s after the change)",
            f"  RMS(t - t_ref) {w0:g}-{w1:g} s   Case 5 {f['rms_case5_N']:.4f} N, Case 4 steady (no change) "
            f"{f['rms_case4_steady_N']:.4f} N: ratio {f['rms_ratio_case5_to_case4_steady']:.3f} (requirement <= 2)",
            f"                        Case 4 with the stale C_hat {f['rms_case4_stale_N']:.4f} N "
            f"({f['rms_ratio_stale_to_case4_steady']:.1f}x Case 4 steady)   ok: {ok}",
        ]
    )


# ----------------------------------------------------------------------------- robustness

#: b_r/b_u and C_r/C_u of the map (the rewind's friction scaled, the unwind's kept)
FRICTION_RATIOS = (0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4)
#: the controller's J_fix_u and J_fix_r against the plant's (the full map's friction panels)
INERTIA_PANELS = (0.8, 1.0, 1.2)
#: the inertia line at equal friction
INERTIA_RATIOS = (0.8, 0.9, 1.0, 1.1, 1.2)
#: the small map (CI): 5x5 friction at the nominal inertia
SMALL_FRICTION_RATIOS = (0.6, 0.8, 1.0, 1.2, 1.4)
MAP_CASES = ("Case5", "Case4")
MAP_RECORD = ("plant.tension", *FRICTION)


def _x(r: float) -> str:
    return f"{r:.6g}x"


def map_point(b_ratio: float, C_ratio: float, J_ratio: float) -> dict:
    """The values of one point of the map: the rewind's b_r, C_r, C_sr scaled (the unwind's kept),
    the controller's fixed inertias J_fix_u and J_fix_r scaled (the plant's kept)."""
    return {
        "plant.b_r": _x(b_ratio),
        "plant.C_sr": _x(C_ratio),
        "plant.C_r": _x(C_ratio),
        "controller.J_fix_u": _x(J_ratio),
        "controller.J_fix_r": _x(J_ratio),
    }


def map_grid(friction=FRICTION_RATIOS, panels=INERTIA_PANELS, line=INERTIA_RATIOS) -> list[tuple]:
    """(b_ratio, C_ratio, J_ratio) of the map: every friction pair at each panel's inertia, and
    the inertia line at equal friction."""
    pts = [(b, c, j) for j in panels for c in friction for b in friction]
    pts += [(1.0, 1.0, j) for j in line if (1.0, 1.0, j) not in pts]
    return pts


def map_studies(points, t_ref=T_REF_DEFAULT, stop_time=10.0, step_size=1e-3) -> dict:
    """{case: Study} of the map: explicit points, the tension and the friction in use recorded."""
    from .spec import Study

    return {
        case: Study(
            case=case,
            points=tuple(map_point(*p) for p in points),
            set={"controller.tension_ref": repr(float(t_ref))},
            stop_time=stop_time,
            step_size=step_size,
            record=MAP_RECORD,
            name=f"case5-robustness-{case}",
        )
        for case in MAP_CASES
    }


def _trajectory(folder: Path, run_id: str) -> np.ndarray:
    import pyarrow.parquet as pq

    t = pq.read_table(folder / f"{run_id}.parquet")
    out = np.empty(t.num_rows, dtype=[(n, "f8") for n in t.column_names])
    for n in t.column_names:
        out[n] = t.column(n).to_numpy()
    return out


def reduce_map(tables: dict, outs: dict, plant_info, controller_info, t_ref=T_REF_DEFAULT) -> list[dict]:
    """One row per point of the map: both cases' max |dev| over WINDOW and RMS over the run,
    their ratios, and Case 5's estimates at 7 s and at the end against the unwind's friction."""
    pd, cd = plant_info.defaults(), controller_info.defaults()
    b_u, C_u = friction_truth(plant_info)
    per_case = {}
    for case, table in tables.items():
        folder = Path(str(outs[case]) + ".trajectories")
        rows = {}
        for row in table.to_pylist():
            if row["status"] != "ok":
                raise RuntimeError(f"{case} run {row['run_id']} failed: {row['error']}")
            key = (
                round(row["plant.b_r"] / pd["b_r"], 6),
                round(row["plant.C_r"] / pd["C_r"], 6),
                round(row["controller.J_fix_u"] / cd["J_fix_u"], 6),
            )
            r = _trajectory(folder, row["run_id"])
            rows[key] = {
                "run_id": row["run_id"],
                "max_dev_5_10": max_dev(r, t_ref, *WINDOW),
                "rms_dev": row["rms_dev"],
                "rms_dev_5_10": rms_dev(r, t_ref, *WINDOW),
                "b_est_7s": value_at(r, "controller.b_est", T_ESTIMATE),
                "C_est_7s": value_at(r, "controller.C_est", T_ESTIMATE),
                "b_est_end": float(r["controller.b_est"][-1]),
                "C_est_end": float(r["controller.C_est"][-1]),
            }
        per_case[case] = rows
    out = []
    for key in per_case["Case5"]:
        c5, c4 = per_case["Case5"][key], per_case["Case4"][key]
        out.append(
            {
                "b_ratio": key[0],
                "C_ratio": key[1],
                "J_ratio": key[2],
                "case5_max_dev_5_10_N": c5["max_dev_5_10"],
                "case4_max_dev_5_10_N": c4["max_dev_5_10"],
                "ratio_max_dev_5_10": c5["max_dev_5_10"] / c4["max_dev_5_10"],
                "case5_rms_dev_N": c5["rms_dev"],
                "case4_rms_dev_N": c4["rms_dev"],
                "ratio_rms_dev": c5["rms_dev"] / c4["rms_dev"],
                "case5_rms_dev_5_10_N": c5["rms_dev_5_10"],
                "case4_rms_dev_5_10_N": c4["rms_dev_5_10"],
                "ratio_rms_dev_5_10": c5["rms_dev_5_10"] / c4["rms_dev_5_10"],
                "case5_b_est_7s_over_b_u": c5["b_est_7s"] / b_u,
                "case5_C_est_7s_over_C_u": c5["C_est_7s"] / C_u,
                "case5_b_est_end_over_b_u": c5["b_est_end"] / b_u,
                "case5_C_est_end_over_C_u": c5["C_est_end"] / C_u,
                "case5_run_id": c5["run_id"],
                "case4_run_id": c4["run_id"],
            }
        )
    out.sort(key=lambda r: (r["J_ratio"], r["C_ratio"], r["b_ratio"]))
    return out


def robustness(out_dir, plant, controller, points=None, workers=None, scheduler=None, progress=None):
    """Run the map through the batch tools (sweeps.py: Dask, resumable) and reduce it; the rows."""
    from .fmuinfo import read_model_info
    from .sweeps import sweep

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    points = map_grid() if points is None else points
    studies = map_studies(points)
    outs = {case: out_dir / f"robustness_{case}.parquet" for case in studies}
    tables = {
        case: sweep(
            study,
            outs[case],
            workers=workers,
            scheduler=scheduler,
            plant=plant,
            controller=controller,
            progress=progress,
        )
        for case, study in studies.items()
    }
    return reduce_map(tables, outs, read_model_info(plant), read_model_info(controller))


def summarize_map(rows) -> dict:
    """Where Case 5 is better (ratio < 1) and worse than Case 4, per metric."""
    out: dict[str, object] = {"points": len(rows)}
    for metric in ("ratio_max_dev_5_10", "ratio_rms_dev", "ratio_rms_dev_5_10"):
        v = np.array([r[metric] for r in rows])
        best, worst = rows[int(np.argmin(v))], rows[int(np.argmax(v))]
        out[metric] = {
            "better": int(np.sum(v < 1.0)),
            "within_1.2": int(np.sum(v <= MAX_RATIO)),
            "worse_than_1.2": int(np.sum(v > MAX_RATIO)),
            "min": float(v.min()),
            "min_at": [best["b_ratio"], best["C_ratio"], best["J_ratio"]],
            "max": float(v.max()),
            "max_at": [worst["b_ratio"], worst["C_ratio"], worst["J_ratio"]],
        }
    return out


def format_map(rows) -> str:
    s = summarize_map(rows)
    lines = [
        f"Case 5 / Case 4 over {s['points']} points (b_r/b_u, C_r/C_u, J_hat/J); Case 4 uses the unwind's "
        "true b, C (offline identification)"
    ]
    for metric, text in (
        ("ratio_max_dev_5_10", "max|dev| 5-10 s"),
        ("ratio_rms_dev", "RMS dev 0-10 s"),
        ("ratio_rms_dev_5_10", "RMS dev 5-10 s"),
    ):
        m = s[metric]
        lines.append(
            f"  {text:16} better (< 1) at {m['better']}, within 1.2x at {m['within_1.2']}, worse than 1.2x at "
            f"{m['worse_than_1.2']}; from {m['min']:.3f} at {tuple(m['min_at'])} to {m['max']:.3f} at "
            f"{tuple(m['max_at'])}"
        )
    return "\n".join(lines)


# ----------------------------------------------------------------------------- output


def write_csv(rows, path):
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in r.items()})
    return path


def write_drift_csv(runs, path, every=10):
    """The drift runs' tension and friction in use, every ``every``-th point (a table to plot again)."""
    names = list(runs)
    path = Path(path)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        head = ["time"]
        for n in names:
            head += [f"{n}: tension [N]", f"{n}: b_est [N.m.s/rad]", f"{n}: C_est [N.m]"]
        w.writerow(head)
        t = runs[names[0]]["time"]
        for i in range(0, len(t), every):
            row = [f"{t[i]:.6g}"]
            for n in names:
                r = runs[n]
                row += [
                    f"{r['plant.tension'][i]:.9g}",
                    f"{r['controller.b_est'][i]:.9g}",
                    f"{r['controller.C_est'][i]:.9g}",
                ]
            w.writerow(row)
    return path


def main(argv=None):
    import json

    from .fmus import fmu_path

    ap = argparse.ArgumentParser(
        prog="webtension-cosim case5",
        description="Case 5 (friction identified online) through the FMUs: the drift run and the robustness map "
        "(docs/case5.md). Writes a CSV table, a JSON summary and PNGs to --out.",
    )
    sub = ap.add_subparsers(dest="what", required=True, metavar="drift|robustness")
    for name, text in (
        (
            "drift",
            "the plant's C_u, C_r (and C_su, C_sr) doubled at 8 s, 20 s at constant speed: Case 5 against "
            "Case 4 with the stale C_hat and Case 4 without the change",
        ),
        (
            "robustness",
            "unequal friction on the two rolls (b_r/b_u, C_r/C_u 0.6-1.4) and mismatched inertia "
            "(the controller's J_fix_u, J_fix_r 0.8-1.2x): Case 5 against Case 4 with the offline values, "
            "through the batch tools (Dask)",
        ),
    ):
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("--out", default="out/case5", help="output folder (default out/case5)")
        p.add_argument("--plant", help="the plant FMU (default: by the rule of webtension_cosim.fmus)")
        p.add_argument("--controller", help="the controller FMU (default: by the same rule)")
        p.add_argument("--no-plots", action="store_true")
        if name == "robustness":
            p.add_argument(
                "--small", action="store_true", help="the small map: 5x5 friction at the nominal inertia (50 runs)"
            )
            p.add_argument("--workers", type=int, help="worker processes of a local Dask cluster (default 2)")
            p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler instead")
    args = ap.parse_args(argv)
    plant, controller = str(fmu_path("plant", args.plant)), str(fmu_path("controller", args.controller))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.what == "drift":
        runs, figures = drift(plant, controller)
        print(format_drift(figures))
        written = [write_drift_csv(runs, out / "drift.csv")]
        (out / "drift.json").write_text(json.dumps(figures, indent=2) + "\n")
        written.append(out / "drift.json")
        if not args.no_plots:
            from .plots import case5_drift

            written.append(case5_drift(runs, figures, out / "case5_drift.png"))
    else:
        if args.small:
            points = map_grid(SMALL_FRICTION_RATIOS, (1.0,), ())
        else:
            points = map_grid()
        rows = robustness(out, plant, controller, points, workers=args.workers or 2, scheduler=args.scheduler)
        print(format_map(rows))
        written = [write_csv(rows, out / "robustness.csv")]
        (out / "robustness.json").write_text(json.dumps(summarize_map(rows), indent=2) + "\n")
        written.append(out / "robustness.json")
        if not args.no_plots:
            from .plots import case5_robustness

            written += case5_robustness(rows, out)
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
