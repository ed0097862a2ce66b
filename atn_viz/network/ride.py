"""One trip of a fleet run ridden with full dynamics (``operate --ride K``, docs/network.md):
the vehicle's own motion during the trip becomes the controller's reference on the
guideway it rode, and the controlled suspended vehicle of docs/model.md rides it."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.network.model import Network

Array = NDArray[np.float64]

#: the route is sampled this often for the guideway the ride runs on, m
PATH_STEP_M = 1.0


class Tracks:
    """The link, position and speed at every step of a fleet run (an ``on_step`` of
    :func:`~atn_viz.network.operate.operate`) of the vehicles serving trip ``trip`` (an
    index of the run's trips; ``None``: every vehicle), and of each one step after."""

    def __init__(self, names: list[str], trip: int | None = None):
        self.names = names
        self.trip = trip
        self.t: list[float] = []
        self.rows: list[dict[int, tuple[int, float, float]]] = []
        self._serving: set[int] = set()

    def __call__(self, t: float, vs: list[Any], waiting: Any = None) -> None:
        serving = {i for i, v in enumerate(vs) if self.trip is None or v.trip == self.trip}
        self.t.append(t)
        self.rows.append({i: (vs[i].route[0], vs[i].x, vs[i].v) for i in serving | self._serving})
        self._serving = serving


def ride_trip(
    net: Network, tracks: Tracks, trip: dict[str, Any], dwell_s: float
) -> tuple[Any, Any]:
    """Simulate trip ``trip`` (a row of the trip log) with full dynamics; returns the result
    and the scenario it ran."""
    from atn_viz.control.settings import PlannedProfile
    from atn_viz.geometry.guideway import Guideway, TableLayout
    from atn_viz.geometry.point_table import PointSpline
    from atn_viz.planning.speed import integrate_jerk_linear
    from atn_viz.sim.ride import ride_scenario_for

    if trip.get("dropoff_s") is None:
        raise InputError("that trip was not completed within the run", key="--ride")
    i = int(trip["vehicle"])
    t = np.array(tracks.t)
    start, end = trip["pickup_s"] + dwell_s, trip["dropoff_s"]
    sel = (t >= start - 1e-9) & (t <= end + 1e-9)
    sel &= np.array([i in r for r in tracks.rows], dtype=bool)
    rows = [r[i] for r, s in zip(tracks.rows, sel, strict=True) if s]
    times = t[sel] - start
    # the path: each link's stretch in the order it was ridden
    pieces: list[tuple[str, float, float]] = []
    for link, x, _ in rows:
        name = tracks.names[link]
        if pieces and pieces[-1][0] == name:
            pieces[-1] = (name, pieces[-1][1], x)
        else:
            if pieces:  # the previous link was ridden to its end, this one from its start
                prev = pieces[-1]
                pieces[-1] = (prev[0], prev[1], net.links[prev[0]].length_m)
            pieces.append((name, 0.0 if pieces else x, x))
    points: list[Array] = []
    dist: list[Array] = []
    offset = 0.0
    along = np.zeros(len(rows))
    k = 0
    for name, x0, x1 in pieces:
        xs = np.arange(x0, x1, PATH_STEP_M)
        xs = np.append(xs, x1) if x1 > x0 else xs
        p = net.links[name].evaluate(xs).position_m
        if points:
            p, xs = p[1:], xs[1:]  # the join is the last link's end
        points.append(p)
        dist.append(offset + (xs - x0))
        while k < len(rows) and tracks.names[rows[k][0]] == name:
            along[k] = offset + rows[k][1] - x0
            k += 1
        offset += x1 - x0
    pts = np.vstack(points)
    param = np.concatenate(dist)
    keep = np.concatenate([[True], np.diff(param) > 1e-6])
    spline = PointSpline(pts[keep], False, param[keep])
    guideway = Guideway(
        name=f"{trip['origin']} → {trip['destination']}",
        layout=TableLayout(spline),
        kind="points",
        source=net.source,
    )
    L = guideway.length_m
    s = np.clip(along * (L / max(offset, 1e-9)), 0.0, L)  # the spline's 3D length
    v = np.array([r[2] for r in rows])
    a = np.gradient(v, times) if len(times) > 2 else np.zeros_like(v)
    s_int, v_int = integrate_jerk_linear(times, a, 0.0, 0.0)
    scale = s[-1] / s_int[-1] if s_int[-1] > 0 else 1.0
    table = np.column_stack([times, s_int * scale, v_int * scale, a * scale])
    profile = PlannedProfile(np.ascontiguousarray(table))
    scenario = ride_scenario_for(
        guideway, profile, f"trip {trip['origin']} → {trip['destination']}"
    )
    from atn_viz.sim.runner import Simulation

    return Simulation(scenario).run(), scenario
