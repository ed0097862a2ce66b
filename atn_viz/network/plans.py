"""The planned speed profile of a vehicle's route across a network's links (docs/network.md,
"Planned profiles"): the planner of docs/planning.md run on the links' track one after
another. What a fleet vehicle asks of a plan each step is
:func:`atn_viz.network.motion.plan_accel`."""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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
    links: list[Link],
    x0: float,
    x1: float,
    criteria: Criteria,
    step_m: float | None = None,
    digests: dict[int, tuple[object, str]] | None = None,
) -> RoutePlan:
    """The jerk-limited minimum-time plan along ``links`` (each leaving where the one before
    ends) from rest at ``x0`` on the first to rest at ``x1`` on the last. ``digests``: the
    guideways' digests (:func:`guideway_digest`) kept by a caller whose guideways do not
    change (a fleet run), so that each is evaluated once for all the route plans."""
    from atn_viz.planning.speed import MAX_STATIONS, STEP_M, leg_motion, limit_values, plan_leg

    lengths = np.array([link.length_m for link in links])
    starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    distance = float(starts[-1] + x1 - x0)
    step = step_m or max(STEP_M, distance / MAX_STATIONS)
    n = max(math.ceil(distance / step), 8)
    d = np.linspace(0.0, distance, n + 1)
    along = d + x0  # from the first link's start
    key = _plan_key(d, x0, links, criteria, {} if digests is None else digests)
    stored = _load_plan(key)
    if stored is not None:
        return stored
    stations = route_rows(links, starts, lengths, along)
    leg = plan_leg(d, d, stations, limit_values(criteria))
    table, t, _v, _a, _j = leg_motion(leg, criteria)
    T = float(table[-1, 0])
    grid = np.arange(0.0, T + TABLE_DT_S, TABLE_DT_S)
    v_at_t = np.interp(grid, table[:, 0], table[:, 2], right=0.0)
    v_at_t[-1] = 0.0
    ends = np.linspace(0.0, END_M, round(END_M / END_STEP_M) + 1)
    s_rows = np.maximum.accumulate(table[:, 1])
    t_leaving = np.interp(ends, s_rows, table[:, 0])
    t_arriving = np.interp(distance - END_M + ends, s_rows, table[:, 0])
    plan = RoutePlan(distance, float(d[1] - d[0]), t, v_at_t, T, t_leaving, t_arriving)
    _store_plan(key, plan)
    return plan


def route_rows(links: list[Link], starts: Array, lengths: Array, along: Array) -> Array:
    """The planner's station rows (:func:`~atn_viz.planning.kernel.station_rows`) at the
    increasing distances ``along`` from the first link's start: each on the link it falls
    on, every guideway evaluated once for all its links' stations (a route's links are
    mostly stretches of a few guideways: one call each instead of one a link)."""
    from atn_viz.planning import kernel

    # the stations on link k: along[ends[k] : ends[k + 1]] (the last link takes the rest)
    ends = np.searchsorted(along, starts, side="left")
    ends[0] = 0
    ends = np.append(ends, along.size)
    parts: dict[int, list[tuple[int, int, Array]]] = {}
    guideways = {}
    for k, link in enumerate(links):
        a, b = int(ends[k]), int(ends[k + 1])
        if b > a:
            x = np.clip(along[a:b] - starts[k], 0.0, lengths[k])
            guideways[id(link.guideway)] = link.guideway
            parts.setdefault(id(link.guideway), []).append((a, b, link.stations(x)))
    rows = np.empty((along.size, 8))
    for key, runs in parts.items():
        got = kernel.station_rows(guideways[key].evaluate(np.concatenate([s for *_, s in runs])))
        start = 0
        for a, b, _ in runs:
            rows[a:b] = got[start : start + b - a]
            start += b - a
    return rows


# -- plans on disk: a plan is a pure function of the route's track and the limits ----------
#: the modules whose code makes a plan: their sources are part of every plan's key
_PLANNER = ("atn_viz.planning.speed", "atn_viz.planning.kernel", "atn_viz.network.plans")
#: a guideway's digest is its planner rows (:func:`~atn_viz.planning.kernel.station_rows`)
#: at every this many metres along it, m
DIGEST_STEP_M = 0.5


def guideway_digest(guideway: Any) -> str:
    """What a route's plan depends on of a guideway, as a digest: its length, whether it
    is closed, where its pieces meet, and its track (the planner's rows, curvatures and
    frames with their rates, at every :data:`DIGEST_STEP_M` along it and at the joints: the
    geometry code's answer, so that a change of that code is a new digest too). Two
    guideways with one digest are the same track to the last bit at all those stations."""
    import hashlib

    from atn_viz.planning import kernel

    length = float(guideway.length_m)
    joints = np.asarray(guideway.joints_s_m, dtype=np.float64)
    grid = np.linspace(0.0, length, max(math.ceil(length / DIGEST_STEP_M), 1) + 1)
    h = hashlib.sha256(f"{length!r} {bool(guideway.closed)}".encode())
    h.update(joints.tobytes())  # (a piece's end moved by less than the step: another)
    s = np.sort(np.concatenate([grid, joints]))
    h.update(kernel.station_rows(guideway.evaluate(s)).tobytes())
    return h.hexdigest()


_PLANNER_DIGEST: list[bytes] = []


def _planner_digest() -> bytes:
    """The digest of the planner's sources (:data:`_PLANNER`), read once a process."""
    if not _PLANNER_DIGEST:
        import hashlib
        import importlib.util
        import sys

        h = hashlib.sha256()
        for name in _PLANNER:
            module = sys.modules.get(name)
            spec = None if module is not None else importlib.util.find_spec(name)
            where = module.__file__ if module is not None else (spec.origin if spec else None)
            h.update(Path(where or "").read_bytes())
        _PLANNER_DIGEST.append(h.digest())
    return _PLANNER_DIGEST[0]


def _plan_key(
    d: Array, x0: float, links: list[Link], criteria: Criteria, digests: dict[int, Any]
) -> str:
    """The digest of everything a plan depends on: the grid and where it starts, each
    link's guideway (:func:`guideway_digest`, kept in ``digests`` by the guideway's ``id``
    with the guideway itself) and stretch of it, the limits and the planner's code."""
    import hashlib

    h = hashlib.sha256(_planner_digest())
    h.update(np.ascontiguousarray(d).tobytes())
    for link in links:
        g = link.guideway
        found = digests.get(id(g))
        if found is None or found[0] is not g:
            found = digests[id(g)] = (g, guideway_digest(g))
        h.update(f"{found[1]} {link.from_s_m!r} {link.length_m!r};".encode())
    h.update(f"{x0!r} {criteria!r}".encode())
    return h.hexdigest()[:32]


#: the route plans kept on disk: beyond this the least recently used go, at the first plan a
#: process stores (the 20-station benchmark network's 1,520 plans take ~220 MB)
PLAN_CACHE_BYTES = 1 << 30
_PRUNED: list[bool] = []


#: a plan on disk: one ``.npy`` array of float64, ``distance_m, step_m, trip_time_s``, the
#: lengths of the four tables, then the tables (``t_at_d, v_at_t, t_leaving, t_arriving``)
#: end to end: read in 0.1 ms, where an ``.npz`` of them took 1.7 ms (its zip members)
PLAN_SUFFIX = ".npy"
_TABLES = ("t_at_d", "v_at_t", "t_leaving", "t_arriving")


def _plan_file(key: str) -> Path:
    from atn_viz.resources import cache_root

    return cache_root() / "plans" / f"{key}{PLAN_SUFFIX}"


def _load_plan(key: str) -> RoutePlan | None:
    """A plan made before on this machine, or ``None`` (none, or unreadable: planned anew)."""
    import os

    path = _plan_file(key)
    try:
        row = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError):
        return None
    if row.dtype != np.float64 or row.ndim != 1 or row.size < 7:
        return None
    sizes = row[3:7]
    if not np.all(sizes == np.floor(sizes)) or 7 + sizes.sum() != row.size:
        return None  # (a file cut short, or another layout)
    ends = 7 + np.cumsum(sizes).astype(int)
    tables = [row[a:b] for a, b in zip(np.concatenate([[7], ends[:-1]]), ends, strict=True)]
    with contextlib.suppress(OSError):  # used: the pruning keeps the most recently used
        os.utime(path)
    t_at_d, v_at_t, t_leaving, t_arriving = tables
    return RoutePlan(
        float(row[0]), float(row[1]), t_at_d, v_at_t, float(row[2]), t_leaving, t_arriving
    )


def _store_plan(key: str, plan: RoutePlan) -> None:
    """Keep ``plan`` on disk (written under a temporary name, then renamed); a cache that
    cannot be written is no error."""
    import os
    import tempfile

    from atn_viz.resources import prune_cache

    path = _plan_file(key)
    tables = [np.asarray(getattr(plan, name), dtype=np.float64) for name in _TABLES]
    head = [plan.distance_m, plan.step_m, plan.trip_time_s, *(t.size for t in tables)]
    row = np.concatenate([np.array(head, dtype=np.float64), *tables])
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if not _PRUNED:
            _PRUNED.append(True)
            # (and the .npz plans of the layout before, read no more: the oldest)
            prune_cache(path.parent, PLAN_CACHE_BYTES, (PLAN_SUFFIX, ".npz"))
        # (a temporary file a process left behind is pruned with the plans)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=PLAN_SUFFIX)
        with os.fdopen(fd, "wb") as f:
            np.save(f, row, allow_pickle=False)
        os.replace(tmp, path)
    except OSError:
        return
