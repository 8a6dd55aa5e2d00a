"""The summary of a study: best and worst runs in the terminal, plots, and an HTML page.

    webtension-cosim report study.parquet [--plots DIR]

Plots (matplotlib PNG): each metric against each axis, a heatmap over the first two axes
(the metric averaged over the other axes), and the tension of the best and the worst run.
Tension is shown in N with kgf beside it; the table itself is SI.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from .units import G

SHOWN = ("max_abs_dev", "rms_dev", "rms_dev_steady", "final_tension", "max_abs_u", "saturation_time")


def table_info(table):
    meta = table.schema.metadata or {}
    study = json.loads(meta.get(b"webtension.study", b"{}"))
    units = json.loads(meta.get(b"webtension.units", b"{}"))
    return study, units


def _fmt(x, unit=""):
    if x is None:
        return "-"
    if isinstance(x, bool | np.bool_):
        return str(bool(x)).lower()
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float) and math.isnan(x):
        return "nan"
    s = f"{x:.4g}"
    if unit == "N":
        s += f" ({x / G:.4g} kgf)"
    return s


def ranked(table, metric="rms_dev"):
    """(ok rows sorted by ``metric``, failed rows) as lists of dicts."""
    rows = table.to_pylist()
    ok = [r for r in rows if r["status"] == "ok" and r.get(metric) is not None and not math.isnan(r[metric])]
    ok.sort(key=lambda r: r[metric])
    failed = [r for r in rows if r["status"] != "ok"]
    return ok, failed


def summary_text(table, metric="rms_dev", top=5) -> str:
    study, units = table_info(table)
    axes = study.get("axes", [])
    ok, failed = ranked(table, metric)
    lines = [
        f"{study.get('name', 'study')}: {table.num_rows} runs ({len(ok)} ok, {len(failed)} failed), "
        f"{study.get('case', '?')}, {study.get('stop_time', '?')} s at {study.get('step_size', '?')} s; "
        f"ranked by {metric} [{units.get(metric, '')}]",
    ]
    head = ["run_id"] + [f"{a} [{units.get(a, '')}]" for a in axes] + [f"{m} [{units.get(m, '')}]" for m in SHOWN]

    def block(title, rows):
        if not rows:
            return
        cells = [
            [r["run_id"]] + [_fmt(r[a], units.get(a, "")) for a in axes] + [_fmt(r[m]) for m in SHOWN] for r in rows
        ]
        widths = [max(len(h), *(len(c[i]) for c in cells)) for i, h in enumerate(head)]
        lines.append("")
        lines.append(title)
        lines.append("  ".join(h.ljust(w) for h, w in zip(head, widths)))
        for c in cells:
            lines.append("  ".join(x.ljust(w) for x, w in zip(c, widths)))

    block(f"best {min(top, len(ok))}:", ok[:top])
    rest = min(top, len(ok) - top)
    if rest > 0:
        block(f"worst {rest}:", ok[-rest:][::-1])
    if failed:
        lines.append("")
        lines.append(f"failed ({len(failed)}):")
        for r in failed[:top]:
            lines.append(f"  {r['run_id']}: {r['error']}")
    return "\n".join(lines)


def _axis_values(table, name):
    return np.asarray(table.column(name).to_numpy(zero_copy_only=False), dtype=float)


def plot_metrics_vs_axes(table, path, metrics=("max_abs_dev", "rms_dev", "rms_dev_steady")):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    study, units = table_info(table)
    axes = study.get("axes", [])
    if not axes:
        return None
    ok = np.asarray([s == "ok" for s in table.column("status").to_pylist()])
    fig, grid = plt.subplots(len(metrics), len(axes), figsize=(4 * len(axes), 2.8 * len(metrics)), squeeze=False)
    for j, a in enumerate(axes):
        x = _axis_values(table, a)[ok]
        for i, m in enumerate(metrics):
            y = np.asarray(table.column(m).to_numpy(zero_copy_only=False), dtype=float)[ok]
            ax = grid[i][j]
            ax.plot(x, y, "o", ms=4, alpha=0.7)
            ax.grid(True, alpha=0.3)
            if i == len(metrics) - 1:
                ax.set_xlabel(f"{a} [{units.get(a, '')}]")
            if j == 0:
                ax.set_ylabel(f"{m} [{units.get(m, '')}]")
    fig.suptitle(f"{study.get('name', 'study')}: metrics against each axis ({int(ok.sum())} runs)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_heatmap(table, path, metric="rms_dev"):
    """The metric over the first two axes, averaged over any others (None if fewer than two)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    study, units = table_info(table)
    axes = study.get("axes", [])
    if len(axes) < 2:
        return None
    ok = np.asarray([s == "ok" for s in table.column("status").to_pylist()])
    xa, ya = (_axis_values(table, a)[ok] for a in axes[:2])
    z = np.asarray(table.column(metric).to_numpy(zero_copy_only=False), dtype=float)[ok]
    xs, ys = np.unique(xa), np.unique(ya)
    if len(xs) * len(ys) > 400 or len(xs) < 2 or len(ys) < 2:
        return None  # sampled axes: not a grid
    grid = np.full((len(ys), len(xs)), np.nan)
    for i, yv in enumerate(ys):
        for j, xv in enumerate(xs):
            sel = (xa == xv) & (ya == yv)
            if sel.any():
                grid[i, j] = np.nanmean(z[sel])
    fig, ax = plt.subplots(figsize=(1.2 * len(xs) + 3, 0.8 * len(ys) + 2.5))
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(xs)), [f"{v:.4g}" for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:.4g}" for v in ys])
    ax.set_xlabel(f"{axes[0]} [{units.get(axes[0], '')}]")
    ax.set_ylabel(f"{axes[1]} [{units.get(axes[1], '')}]")
    for i in range(len(ys)):
        for j in range(len(xs)):
            if not np.isnan(grid[i, j]):
                ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", color="w", fontsize=8)
    fig.colorbar(im, ax=ax, label=f"{metric} [{units.get(metric, '')}]" + (" (mean)" if len(axes) > 2 else ""))
    ax.set_title(f"{metric} over {axes[0]} and {axes[1]}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_best_worst(trajectories: dict, labels: dict, t_ref: dict, path):
    """Tension of the best and the worst run: ``trajectories`` {run_id: result}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for rid, r in trajectories.items():
        line = ax.plot(r["time"], r["plant.tension"], lw=1, label=f"{labels[rid]} ({rid})")[0]
        ax.axhline(t_ref[rid], color=line.get_color(), ls="--", lw=0.7)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tension [N]")

    def kgf(n):
        return n / G

    def newton(k):
        return k * G

    sec = ax.secondary_yaxis("right", functions=(kgf, newton))
    sec.set_ylabel("tension [kgf]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("best and worst run (dashed: their t_ref)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_html(table, images, path, metric="rms_dev", top=10):
    study, units = table_info(table)
    text = summary_text(table, metric, top)
    imgs = "\n".join(f'<p><img src="{html.escape(Path(p).name)}" style="max-width:100%"></p>' for p in images if p)
    Path(path).write_text(
        "<!doctype html><meta charset='utf-8'><title>"
        + html.escape(study.get("name", "study"))
        + "</title><body style='font-family:sans-serif'><h1>"
        + html.escape(study.get("name", "study"))
        + "</h1><pre>"
        + html.escape(text)
        + "</pre>"
        + imgs
        + "</body>",
        encoding="utf-8",
    )
    return path
