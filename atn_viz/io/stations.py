"""Station tables: the guideway sampled at a fixed step (joints included), as CSV."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.geometry.guideway import Guideway
from atn_viz.geometry.stations import distinct_sorted

Array = NDArray[np.float64]

STATION_COLUMNS = (
    "s_m,x_m,y_m,z_m,Sx_x,Sx_y,Sx_z,Sy_x,Sy_y,Sy_z,Sz_x,Sz_y,Sz_z,"
    "k_x_1pm,k_y_1pm,k_z_1pm,curvature_1pm,grade,station_m"
).split(",")


def station_count(guideway: Guideway, step_m: float, key: str = "step_m") -> int:
    """How many stations a grid of ``step_m`` has, checked against
    :data:`~atn_viz.limits.MAX_STATIONS` (``key`` names the option that set the step)."""
    if not (np.isfinite(step_m) and step_m > 0):
        raise InputError(f"must be > 0, got {step_m:g}", key=key)
    n = guideway.length_m / step_m + guideway.joints_s_m.size + 2
    if n > limits.MAX_STATIONS:
        raise InputError(
            f"{n:.3g} stations is more than {limits.MAX_STATIONS:,}; use a larger step", key=key
        )
    return int(n)


def station_grid(guideway: Guideway, step_m: float = 1.0) -> Array:
    """Stations every ``step_m`` from 0 to the end, plus every joint, sorted and unique."""
    station_count(guideway, step_m)
    L = guideway.length_m
    s = np.arange(0.0, L, step_m)
    return distinct_sorted(np.concatenate([s, guideway.joints_s_m, [L]]))


def station_table(guideway: Guideway, step_m: float = 1.0) -> Array:
    """Rows of :data:`STATION_COLUMNS`, shape (n, 19)."""
    fr = guideway.evaluate(station_grid(guideway, step_m))
    n = len(fr)
    return (
        np.column_stack(
            [
                fr.s_m,
                fr.position_m,
                fr.R.reshape(n, 9),
                fr.k_1pm,
                fr.curvature_1pm,
                fr.grade,
                guideway.station_m(fr.s_m),
            ]
        )
        + 0.0
    )  # no negative zeros in the file


def write_station_csv(guideway: Guideway, path: Path, step_m: float = 1.0) -> int:
    """Write the station table; returns the number of rows."""
    table = station_table(guideway, step_m)
    np.savetxt(
        path, table, delimiter=",", header=",".join(STATION_COLUMNS), comments="", fmt="%.15g"
    )
    return len(table)
