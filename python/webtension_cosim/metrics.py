"""The metrics of one start-up run, as defined in docs/studies.md ("Metrics").

Every metric is computed from the values at the communication points t_k = k h,
k = 0..N (both ends included), as the master records them: the plant's tension and the
controller's drive voltages.  Tensions are in N, voltages in V, times in s.

- ``max_abs_dev``, ``rms_dev``: largest and RMS |tension - t_ref| over every point.
- ``max_abs_dev_steady``, ``rms_dev_steady``: the same over the points with
  t_k >= t_corner2 + TRANSIENT (2 s after the end of the speed ramp: "after the
  start-up transient"); NaN when the run stops before that.
- ``final_tension``: the tension at the last point.
- ``max_abs_u``: the largest |u_u| or |u_r| at any point.
- ``saturation_time``: h times the number of steps k = 0..N-1 that start with
  max(|u_u|, |u_r|) >= u_max (1 - 1e-9): the controller holds its outputs through a step.
- ``settling_time_ramp_start``, ``settling_time_ramp_end``: after each corner c of the speed
  profile (c1 = t_hold, the start of the ramp; c2 = t_hold + v_final / accel, its end), over
  the points c <= t_k <= e (e = the next corner, or the stop time after the last): 0 if
  |tension - t_ref| <= band at all of them; else, with j the last of them outside the band,
  t_{j+1} - c, or NaN if j is the last point of the window (not settled) or c is after the
  stop time.
"""

from __future__ import annotations

import math

import numpy as np

TRANSIENT = 2.0  # s: the web resonance rung by a corner of the profile has decayed (docs/model.md §5 E4)
SETTLE_BAND = 0.3  # N: E4's band around t_ref
SATURATION_TOLERANCE = 1e-9  # relative
TIME_TOLERANCE = 1e-6  # relative to the step: t_k >= c is t_k >= c - 1e-6 h

#: Result-table columns of the metrics, in table order, with their SI unit.
COLUMNS = {
    "max_abs_dev": "N",
    "rms_dev": "N",
    "max_abs_dev_steady": "N",
    "rms_dev_steady": "N",
    "final_tension": "N",
    "max_abs_u": "V",
    "saturation_time": "s",
    "settling_time_ramp_start": "s",
    "settling_time_ramp_end": "s",
}

#: What a run must record for its metrics.
NEEDS = ("plant.tension", "controller.u_u", "controller.u_r")


def corners(t_hold: float, v_final: float, accel: float) -> tuple[float, float]:
    """The corners of the controller's speed profile: start and end of the ramp."""
    return t_hold, t_hold + v_final / accel


def _settling(t, dev, c, e, band, h):
    tol = TIME_TOLERANCE * h
    if c > t[-1] + tol:
        return math.nan
    inside = (t >= c - tol) & (t <= e + tol)
    idx = np.flatnonzero(inside)
    if idx.size == 0:
        return math.nan
    outside = idx[np.abs(dev[idx]) > band]
    if outside.size == 0:
        return 0.0
    j = int(outside[-1])
    if j == int(idx[-1]):
        return math.nan
    return float(t[j + 1] - c)


def metrics(
    result: np.ndarray,
    t_ref: float,
    u_max: float,
    t_hold: float,
    v_final: float,
    accel: float,
    band: float = SETTLE_BAND,
) -> dict:
    """{column: value} of COLUMNS for one run's ``result`` (a structured array from System.run)."""
    t = np.asarray(result["time"], dtype=float)
    dev = np.asarray(result["plant.tension"], dtype=float) - t_ref
    h = float(t[1] - t[0]) if len(t) > 1 else 0.0
    c1, c2 = corners(t_hold, v_final, accel)
    steady = t >= c2 + TRANSIENT - TIME_TOLERANCE * h
    u = np.maximum(np.abs(result["controller.u_u"]), np.abs(result["controller.u_r"]))
    saturated = u[:-1] >= u_max * (1.0 - SATURATION_TOLERANCE)
    out = {
        "max_abs_dev": float(np.max(np.abs(dev))),
        "rms_dev": float(np.sqrt(np.mean(dev**2))),
        "max_abs_dev_steady": float(np.max(np.abs(dev[steady]))) if steady.any() else math.nan,
        "rms_dev_steady": float(np.sqrt(np.mean(dev[steady] ** 2))) if steady.any() else math.nan,
        "final_tension": float(result["plant.tension"][-1]),
        "max_abs_u": float(np.max(u)),
        "saturation_time": float(np.count_nonzero(saturated) * h),
        "settling_time_ramp_start": _settling(t, dev, c1, c2, band, h),
        "settling_time_ramp_end": _settling(t, dev, c2, t[-1], band, h),
    }
    return out
