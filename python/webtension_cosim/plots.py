"""Figures of the start-up study (PNG).  Tension is plotted in kgf, as in the paper.

Each function takes the results of study.run_all ({(case, t_ref_kgf): result})
and a file name, and writes one PNG.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.patches  # noqa: E402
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


def write_all(results, out, truth=None):
    """The study's PNGs; with Case 5 in ``results`` and the plant's ``truth`` (b_u, C_u) its two too."""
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
    if all(("Case5", t) in results for t in T_REF_KGF):
        figures.append(("case5_tension.png", case5_tension))
        if truth is not None:
            figures.append(("case5_friction_estimates.png", lambda r, p: case5_estimates(r, p, truth)))
    written = []
    for name, fn in figures:
        fn(results, out / name)
        written.append(out / name)
    return written


# ----------------------------------------------------------------------------- Case 5 (docs/case5.md)

CASE5_COLORS = {"Case1": "tab:gray", "Case4": "tab:blue", "Case5": "tab:red"}


def case5_estimates(results, path, truth):
    """Case 5: b_est(t) and C_est(t) at the three set points against the plant's b_u and C_u."""
    b, C = truth
    fig, (ax_b, ax_c) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for t_kgf in T_REF_KGF:
        r = results[("Case5", t_kgf)]
        ax_b.plot(r["time"], 1e4 * r["controller.b_est"], lw=1.2, label=f"$\\hat b$, $t_{{ref}}$ = {t_kgf} kgf")
        ax_c.plot(r["time"], 1e3 * r["controller.C_est"], lw=1.2, label=f"$\\hat C$, $t_{{ref}}$ = {t_kgf} kgf")
    for ax, true, scale, name, unit in ((ax_b, b, 1e4, "b_u", "1e-4 N·m·s/rad"), (ax_c, C, 1e3, "C_u", "mN·m")):
        ax.axhline(scale * true, color="k", ls="--", lw=0.9, label=f"plant ${name}$")
        ax.axhspan(0.9 * scale * true, 1.1 * scale * true, color="k", alpha=0.07, label="±10 %")
        ax.axvline(7.0, color="k", ls=":", lw=0.8)
        ax.set_ylabel(f"[{unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    ax_b.set_title("Case 5: friction identified online (the values the observer uses) against the plant's", fontsize=10)
    ax_c.set_xlabel("time [s]")
    ax_c.set_xlim(0, 10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def case5_tension(results, path):
    """Case 5's tension beside Cases 1 and 4 at the three set points."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), sharey=False)
    for ax, t_kgf, letter in zip(axes, T_REF_KGF, "abc"):
        for case in ("Case1", "Case4", "Case5"):
            r = results[(case, t_kgf)]
            ax.plot(r["time"], to_kgf(r["plant.tension"]), lw=1.1, color=CASE5_COLORS[case], label=CASE_TITLES[case])
        ax.axhline(t_kgf, color="k", ls=":", lw=0.8)
        ax.axvspan(5.0, 10.0, color="k", alpha=0.05)
        _tension_axes(ax, f"({letter}) $t_{{ref}}$ = {t_kgf} kgf")
    axes[0].legend(loc="upper left", fontsize=8)
    fig.suptitle("Case 5 (b̂, Ĉ identified online from 0) beside Cases 1 and 4; shaded: the 5-10 s window")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def case5_drift(runs, figures, path):
    """The drift run: tension of Case 5, stale Case 4 and unchanged Case 4; Ĉ against the plant's C_u."""
    fig, (ax, ax_c) = plt.subplots(2, 1, figsize=(9, 7), sharex=True, gridspec_kw={"height_ratios": [3, 2]})
    t_ref = figures["t_ref_N"]
    styles = {
        "Case4 steady": dict(color="tab:blue", lw=1.0, label="Case 4, no change"),
        "Case4 stale": dict(color="tab:gray", lw=1.0, label="Case 4, C doubled at 8 s, stale $\\hat C$"),
        "Case5": dict(color="tab:red", lw=1.2, label="Case 5, C doubled at 8 s"),
    }
    for label, st in styles.items():
        r = runs[label]
        ax.plot(r["time"], to_kgf(r["plant.tension"]), **st)
        ax_c.plot(r["time"], 1e3 * r["controller.C_est"], **st)
    ax.axhline(to_kgf(t_ref), color="k", ls=":", lw=0.8)
    w0, w1 = figures["window_s"]
    ax.axvspan(w0, w1, color="k", alpha=0.05)
    ax.set_ylabel("tension [kgf]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(
        f"Drift: plant C_u, C_r ×{figures['factor']:g} at {figures['t_change_s']:g} s. RMS error {w0:g}-{w1:g} s: "
        f"Case 5 {figures['rms_case5_N']:.3f} N, Case 4 (no change) {figures['rms_case4_steady_N']:.3f} N, "
        f"stale Case 4 {figures['rms_case4_stale_N']:.2f} N",
        fontsize=9,
    )
    t = runs["Case5"]["time"]
    truth = np.where(t < figures["t_change_s"], figures["C_u_before"], figures["C_u_after"])
    ax_c.plot(t, 1e3 * truth, "k--", lw=0.9, label="plant $C_u$")
    ax_c.set_ylabel("$\\hat C$ in use [mN·m]")
    ax_c.set_xlabel("time [s]")
    ax_c.grid(True, alpha=0.3)
    ax_c.legend(fontsize=8, loc="lower right")
    ax_c.set_xlim(0, t[-1])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _ratio_map(ax, rows, J, metric, norm, cmap):
    bs = sorted({r["b_ratio"] for r in rows if r["J_ratio"] == J})
    cs = sorted({r["C_ratio"] for r in rows if r["J_ratio"] == J})
    z = np.full((len(cs), len(bs)), np.nan)
    for r in rows:
        if r["J_ratio"] == J and r["b_ratio"] in bs and r["C_ratio"] in cs:
            z[cs.index(r["C_ratio"]), bs.index(r["b_ratio"])] = r[metric]
    im = ax.pcolormesh(_edges(bs), _edges(cs), z, norm=norm, cmap=cmap, shading="flat")
    if len(bs) > 1 and len(cs) > 1 and np.nanmin(z) < 1.2 < np.nanmax(z):
        ax.contour(bs, cs, z, levels=[1.2], colors="k", linewidths=1.0, linestyles="--")
    for i, c in enumerate(cs):
        for j, b in enumerate(bs):
            if np.isfinite(z[i, j]):
                ax.text(b, c, f"{z[i, j]:.2f}", ha="center", va="center", fontsize=6.5)
    if 1.0 in bs and 1.0 in cs:  # the equal-friction point: a frame around its cell
        xe, ye = _edges(bs), _edges(cs)
        i, j = bs.index(1.0), cs.index(1.0)
        ax.add_patch(
            matplotlib.patches.Rectangle(
                (xe[i], ye[j]), xe[i + 1] - xe[i], ye[j + 1] - ye[j], fill=False, ec="k", lw=1.5
            )
        )
    ax.set_xlabel("$b_r / b_u$ (rewind bearing friction / unwind's)")
    ax.set_ylabel("$C_r / C_u$ (rewind Coulomb friction / unwind's)")
    return im


def _ratio_colorbar(fig, im, axes):
    ticks = [t for t in (0.5, 0.7, 0.8, 1.0, 1.2, 1.5, 2.0, 3.0, 4.0, 5.0) if im.norm.vmin <= t <= im.norm.vmax]
    cb = fig.colorbar(im, ax=axes, shrink=0.85, ticks=ticks)
    cb.ax.set_yticklabels([f"{t:g}" for t in ticks])
    cb.minorticks_off()
    cb.set_label("Case 5 / Case 4 (< 1: Case 5 better; dashed: 1.2)")


def _edges(v):
    v = np.asarray(v, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.05, v[0] + 0.05])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def case5_robustness(rows, out):
    """The robustness map: Case 5 / Case 4 over the two friction ratios (nominal inertia), for the
    largest deviation over 5-10 s and the RMS over the run, and against the inertia mismatch at
    equal friction; a second figure with the friction map at each inertia of the map."""
    from matplotlib.colors import LogNorm

    out = Path(out)
    written = []
    metrics = (("ratio_max_dev_5_10", "max|t − t_ref| over 5-10 s"), ("ratio_rms_dev", "RMS(t − t_ref) over 0-10 s"))
    values = np.array([r[m] for r in rows for m, _ in metrics])
    lim = max(float(np.max(values)), 1.0 / float(np.min(values)), 1.5)
    norm = LogNorm(vmin=1.0 / lim, vmax=lim)
    cmap = "RdBu_r"
    Js = sorted({r["J_ratio"] for r in rows})
    nominal = 1.0 if 1.0 in Js else Js[len(Js) // 2]
    line = sorted((r for r in rows if r["b_ratio"] == 1.0 and r["C_ratio"] == 1.0), key=lambda r: r["J_ratio"])

    fig, axes = plt.subplots(
        1, 3 if len(line) > 1 else 2, figsize=(18 if len(line) > 1 else 12, 5.6), layout="constrained"
    )
    for ax, (metric, text) in zip(axes[:2], metrics):
        im = _ratio_map(ax, rows, nominal, metric, norm, cmap)
        ax.set_title(f"Case 5 / Case 4: {text}\n(controller inertia ×{nominal:g})", fontsize=9)
    _ratio_colorbar(fig, im, axes[:2])
    if len(line) > 1:
        ax = axes[2]
        J = [r["J_ratio"] for r in line]
        for metric, text in metrics:
            ax.plot(J, [r[metric] for r in line], "o-", label=text)
        ax.axhline(1.0, color="k", lw=0.8)
        ax.axhline(1.2, color="k", ls="--", lw=0.8, label="1.2x")
        ax.set_xlabel("controller's $J_{fix}$ / plant's (both rolls)")
        ax.set_ylabel("Case 5 / Case 4")
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.set_title("Mismatched inertia, equal friction ($b_r = b_u$, $C_r = C_u$)", fontsize=9)
    fig.suptitle(
        "Robustness of Case 5 (friction identified online, equal-friction assumption) against Case 4 "
        "(offline b, C of the unwind roll)",
        fontsize=11,
    )
    fig.savefig(out / "robustness_map.png", dpi=110)
    plt.close(fig)
    written.append(out / "robustness_map.png")

    panels = [J for J in Js if sum(r["J_ratio"] == J for r in rows) > 1]
    if len(panels) > 1:
        fig, axes = plt.subplots(1, len(panels), figsize=(5.8 * len(panels), 5.4), squeeze=False, layout="constrained")
        for ax, J in zip(axes[0], panels):
            im = _ratio_map(ax, rows, J, "ratio_max_dev_5_10", norm, cmap)
            ax.set_title(f"max|dev| 5-10 s, Case 5 / Case 4; controller inertia ×{J:g}", fontsize=9)
        _ratio_colorbar(fig, im, axes[0].tolist())
        fig.suptitle("Unequal friction with mismatched inertia (the controller's J_fix_u, J_fix_r scaled)", fontsize=11)
        fig.savefig(out / "robustness_inertia.png", dpi=110)
        plt.close(fig)
        written.append(out / "robustness_inertia.png")
    return written
