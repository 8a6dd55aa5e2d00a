"""The metrics of a run (docs/studies.md, "Metrics"), computed by the core."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from . import _core

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

#: The metric columns of the result table, in order, and their units.
COLUMNS: tuple[str, ...] = tuple(name for name, _ in _core.metric_columns())
UNITS: dict[str, str] = dict(_core.metric_columns())
#: What a run records for its metrics.
NEEDS: tuple[str, ...] = ("plant.tension", "controller.u_u", "controller.u_r")


def metrics(result: NDArray[np.void], profile: Mapping[str, float]) -> dict[str, float]:
    """{column: value} of a run's result (a structured array with time and NEEDS) with the run's
    profile (``SystemSpec.profile``: t_ref, u_max, t_hold, v_final, accel, band)."""
    values = _core.metrics(
        list(result["time"]),
        list(result["plant.tension"]),
        list(result["controller.u_u"]),
        list(result["controller.u_r"]),
        profile,
    )
    return dict(zip(COLUMNS, values))


__all__ = ["COLUMNS", "NEEDS", "UNITS", "metrics"]
