"""Figures of the start-up study (PNG).  Tension is plotted in kgf, as in the paper.

Each function takes the results of study.run_all ({(case, t_ref_kgf): result})
and a file name, and writes one PNG.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .scenarios import CASE_TITLES, T_REF_KGF, to_kgf  # noqa: E402

OBSERVER_CASES = ("Case1", "Case2", "Case3", "Case4")


def _tension_axes(ax, title=None):
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tension [kgf]")
    ax.grid(True, alpha=0.3)
    ax.set_xlim(0, 10)
    if title:
        ax.set_title(title, fontsize=10)


def speed_tracking(results, path):
    """Fig. 14: the rewind surface speed against the reference V_ref (Case 4, 0.5 kgf)."""
    r = results[("Case4", 0.5)]
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(r["time"], r["controller.v_ref"], "k--", label="reference $V_{ref}$")
    ax.plot(r["time"], r["plant.v_r"], label="rewind surface speed $V_r$")
    ax.plot(r["time"], r["plant.v_u"], alpha=0.7, label="unwind surface speed $V_u$")
    ax.set_ylabel("speed [m/s]")
    ax.set_title("Speed control (cf. Fig. 14), Case 4, $t_{ref}$ = 0.5 kgf", fontsize=10)
    ax.legend()
    ax.grid(True, alpha=0.3)
    ax2.plot(r["time"], 1e3 * (r["plant.v_r"] - r["controller.v_ref"]))
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("$V_r - V_{ref}$ [mm/s]")
    ax2.grid(True, alpha=0.3)
    ax2.set_xlim(0, 10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def tension_cases(results, path, t_ref_kgf=0.5):
    """Figs. 15/16: tension of Cases 1-4, four panels."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, sharey=True)
    for ax, case, letter in zip(axes.flat, OBSERVER_CASES, "abcd"):
        r = results[(case, t_ref_kgf)]
        ax.plot(r["time"], to_kgf(r["plant.tension"]), label="tension (load cell)")
        ax.axhline(t_ref_kgf, color="k", ls="--", lw=0.8, label="$t_{ref}$")
        _tension_axes(ax, f"({letter}) {CASE_TITLES[case]}")
    axes.flat[0].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"Observer-based tension control, $t_{{ref}}$ = {t_ref_kgf} kgf (cf. Figs. 15/16)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def set_points(results, path):
    """Figs. 17/18: Cases 1-4 at the three set points, the deviation from t_ref overlaid."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, sharey=True)
    for ax, case, letter in zip(axes.flat, OBSERVER_CASES, "abcd"):
        for t_kgf in T_REF_KGF:
            r = results[(case, t_kgf)]
            ax.plot(r["time"], to_kgf(r["plant.tension"]) - t_kgf, label=f"$t_{{ref}}$ = {t_kgf} kgf", lw=1)
        _tension_axes(ax, f"({letter}) {CASE_TITLES[case]}")
        ax.set_ylabel("tension − $t_{ref}$ [kgf]")
    axes.flat[0].legend(loc="upper left", fontsize=8)
    fig.suptitle("Deviation from the set point at 0.3, 0.5 and 0.8 kgf (cf. Figs. 16-18)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def observer_estimate(results, path, t_ref_kgf=0.5):
    """The observer's estimate against the true tension, Cases 1-4."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, sharey=True)
    for ax, case, letter in zip(axes.flat, OBSERVER_CASES, "abcd"):
        r = results[(case, t_ref_kgf)]
        ax.plot(r["time"], to_kgf(r["plant.tension"]), label="true tension")
        ax.plot(r["time"], to_kgf(r["controller.tension_est"]), label="observer estimate", alpha=0.8)
        ax.axhline(t_ref_kgf, color="k", ls="--", lw=0.8)
        _tension_axes(ax, f"({letter}) {CASE_TITLES[case]}")
    axes.flat[0].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"Tension observer: estimate and true tension, $t_{{ref}}$ = {t_ref_kgf} kgf")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def load_cell_comparison(results, path):
    """Fig. 19: classical load-cell feedback against Case 4 at the three set points."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=False)
    for ax, t_kgf, letter in zip(axes, T_REF_KGF, "abc"):
        lc, c4 = results[("LC", t_kgf)], results[("Case4", t_kgf)]
        ax.plot(lc["time"], to_kgf(lc["plant.tension"]), label="load-cell feedback")
        ax.plot(c4["time"], to_kgf(c4["plant.tension"]), "--", label="observer, Case 4")
        ax.axhline(t_kgf, color="k", ls=":", lw=0.8)
        _tension_axes(ax, f"({letter}) $t_{{ref}}$ = {t_kgf} kgf")
    axes[0].legend(loc="upper left", fontsize=8)
    fig.suptitle("Classical load-cell feedback against the proposed observer (cf. Fig. 19)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def eccentricity(results, path):
    """Case 4 with an eccentric unwind roll: the tension ripple and the roll speed."""
    r, base = results[("ecc", 0.5)], results[("Case4", 0.5)]
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax.plot(r["time"], to_kgf(r["plant.tension"]), label="eccentric unwind roll")
    ax.plot(base["time"], to_kgf(base["plant.tension"]), alpha=0.7, label="round roll")
    _tension_axes(ax, "Case 4 with unwind eccentricity $e_u$ > 0")
    ax.set_xlabel("")
    ax.legend(fontsize=8)
    ax2.plot(r["time"], r["plant.omega_u"] / (2 * np.pi))
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("unwind rotation frequency [Hz]")
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_all(results, out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figures = [
        ("fig14_speed_tracking.png", speed_tracking),
        ("fig15_tension_cases.png", tension_cases),
        ("fig17_18_set_points.png", set_points),
        ("observer_estimate.png", observer_estimate),
        ("fig19_load_cell.png", load_cell_comparison),
    ]
    if ("ecc", 0.5) in results:
        figures.append(("eccentricity.png", eccentricity))
    written = []
    for name, fn in figures:
        fn(results, out / name)
        written.append(out / name)
    return written
