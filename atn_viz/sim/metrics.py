"""Run metrics with the docs/formats.md keys, from a run's output series."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def _max_abs(x: Array) -> float | None:
    x = np.asarray(x, dtype=float)
    if x.size:  # a finite largest |x| has every x finite (NaN and ±inf carry into it)
        largest = float(np.max(np.abs(x)))
        if math.isfinite(largest):
            return largest
    x = x[np.isfinite(x)]
    return float(np.max(np.abs(x))) if x.size else None


def compute_metrics(series: dict[str, Array], end_reason: str) -> dict[str, Any]:
    """Maxima of |·| over the run (NaN-free; ``None`` where a series has no values)."""
    kW = 1e-3
    bogie_power = _max_abs(series["P_bogie_W"])
    tilt_power = _max_abs(series["P_tilt_W"])
    return {
        "max_bogie_accel_mps2": _max_abs(series["s_ddot_mps2"]),
        "max_bogie_jerk_mps3": _max_abs(series["jerk_mps3"]),
        "max_tilt_accel_mps2": _max_abs(series["tilt_accel_mps2"]),
        "max_tilt_jerk_mps3": _max_abs(series["tilt_jerk_mps3"]),
        "max_bogie_power_kW": None if bogie_power is None else bogie_power * kW,
        "max_tilt_power_kW": None if tilt_power is None else tilt_power * kW,
        "max_tracking_error_m": _max_abs(series["tracking_error_m"]),
        "max_horizontal_reaction_mps2": _max_abs(series["horizontal_reaction_mps2"]),
        "max_vertical_reaction_mps2": _max_abs(series["vertical_reaction_mps2"]),
        "max_lateral_mps2": _max_abs(series["lateral_mps2"]),
        "max_vertical_mps2": _max_abs(series["vertical_mps2"]),
        "end_reason": end_reason,
        "wall_s": None,
    }
