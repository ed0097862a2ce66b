"""The planned speed profile of a vehicle's route across a network's links (docs/network.md,
"Planned profiles"): the planner of docs/planning.md run on the links' track one after
another. What a fleet vehicle asks of a plan each step is
:func:`atn_viz.network.motion.plan_accel`."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atn_viz.geometry.criteria import Criteria
from atn_viz.network.model import Link

Array = NDArray[np.float64]

#: the time step of a plan's speed table, s
TABLE_DT_S = 0.02
#: near each rest (where speed is low and the grid too coarse for time by distance) the
#: plan's time is tabled this finely over this far, m
END_STEP_M, END_M = 0.005, 6.0
#: the limits a route's plan keeps: on every link its strictest (the smallest value)
STRICTEST = (
    "max_tilt_deg",
    "max_lateral_accel_mps2",
    "max_lateral_jerk_mps3",
    "max_roll_rate_degps",
    "max_vertical_accel_mps2",
    "max_accel_mps2",
    "max_decel_mps2",
    "max_jerk_mps3",
    "line_speed_mps",
)


def strictest(links: list[Link], line_speed_mps: float) -> Criteria:
    """One set of limits that every link's own ``[criteria]`` allows."""
    own = [
        link.guideway.criteria if isinstance(link.guideway.criteria, Criteria) else Criteria()
        for link in links
    ] or [Criteria()]
    values = {key: min(getattr(c, key) for c in own) for key in STRICTEST}
    values["line_speed_mps"] = min(values["line_speed_mps"], line_speed_mps)
    return dataclasses.replace(own[0], **values)


@dataclass(frozen=True)
class RoutePlan:
    """From rest at ``x0`` on a route's first link to rest at ``x1`` on its last: the plan's
    time at each grid distance (every ``step_m``; finer near both rests, where speed is
    low) and its speed every :data:`TABLE_DT_S`."""

    distance_m: float
    step_m: float
    t_at_d: Array
    v_at_t: Array
    trip_time_s: float
    #: the time at every :data:`END_STEP_M` over the first and the last :data:`END_M`
    t_leaving: Array
    t_arriving: Array


def plan_route(
    links: list[Link], x0: float, x1: float, criteria: Criteria, step_m: float | None = None
) -> RoutePlan:
    """The jerk-limited minimum-time plan along ``links`` (each leaving where the one before
    ends) from rest at ``x0`` on the first to rest at ``x1`` on the last."""
    from atn_viz.planning import kernel
    from atn_viz.planning.speed import MAX_STATIONS, STEP_M, leg_motion, limit_values, plan_leg

    lengths = np.array([link.length_m for link in links])
    starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    distance = float(starts[-1] + x1 - x0)
    step = step_m or max(STEP_M, distance / MAX_STATIONS)
    n = max(math.ceil(distance / step), 8)
    d = np.linspace(0.0, distance, n + 1)
    along = d + x0  # from the first link's start
    which = np.clip(np.searchsorted(starts, along, side="right") - 1, 0, len(links) - 1)
    rows = []
    for k in np.unique(which):
        x = np.clip(along[which == k] - starts[k], 0.0, lengths[k])
        rows.append(kernel.station_rows(links[k].evaluate(x)))
    leg = plan_leg(d, d, np.ascontiguousarray(np.vstack(rows)), limit_values(criteria))
    table, t, _v, _a, _j = leg_motion(leg, criteria)
    T = float(table[-1, 0])
    grid = np.arange(0.0, T + TABLE_DT_S, TABLE_DT_S)
    v_at_t = np.interp(grid, table[:, 0], table[:, 2], right=0.0)
    v_at_t[-1] = 0.0
    ends = np.linspace(0.0, END_M, round(END_M / END_STEP_M) + 1)
    s_rows = np.maximum.accumulate(table[:, 1])
    t_leaving = np.interp(ends, s_rows, table[:, 0])
    t_arriving = np.interp(distance - END_M + ends, s_rows, table[:, 0])
    return RoutePlan(distance, float(d[1] - d[0]), t, v_at_t, T, t_leaving, t_arriving)
