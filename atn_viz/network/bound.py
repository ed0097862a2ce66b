"""The most a fleet can carry on a network (docs/network.md, "The limit"): the fluid bound of
Lees-Miller, Hammersley and Wilson, "Theoretical maximum capacity as benchmark for empty
vehicle redistribution in personal rapid transit", Transportation Research Record 2146
(2010), and the line's own limit at the brick-wall headway.

For trip shares ``p_ij``, unobstructed (planned) ride times ``t_ij`` and dwells ``w_i``, each
trip costs the fleet ``Σ p_ij (t_ij + w_i + w_j) + Σ e_ij t_ij`` vehicle seconds, where
``e_ij ≥ 0`` is the least empty-vehicle flow (per trip) that balances every station, the
transportation linear programme ``min Σ e_ij t_ij`` subject to, at each station ``k``,
``Σ_i (p_ik + e_ik) = Σ_j (p_kj + e_kj)``; ``F`` vehicles carry at most ``3600 F`` over that
an hour. The line carries at most the demand at which its busiest link (every occupied and
empty trip counted on the links of its route) reaches the brick-wall capacity
``1 / h`` with ``h = (v/(2 d_e) + (margin + length)/v)`` at the link's top speed ``v``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.network.fleet import Fleet

Array = NDArray[np.float64]


def brick_wall_headway_s(speed_mps: float, emergency_decel_mps2: float, spacing_m: float) -> float:
    """The time from front to front of vehicles following at the brick-wall gap, s
    (``spacing_m``: the vehicle's length and the margin)."""
    return speed_mps / (2 * emergency_decel_mps2) + spacing_m / speed_mps


def empty_flow(p: Array, t: Array) -> Array:
    """The least-cost empty flow ``e`` (per trip) balancing occupied flow ``p``: the
    transportation LP, solved by HiGHS (:class:`atn_viz.planning.speed.Programme`, without
    importing ``scipy.optimize``: 0.3 s of ``operate``'s start); zero where it has none."""
    from atn_viz.planning.speed import Programme

    n = len(p)
    off = ~np.eye(n, dtype=bool)
    pairs = np.argwhere(off)
    surplus = p.sum(axis=0) - p.sum(axis=1)  # arrivals less departures at each station
    # row k, station k: +1 for each empty vehicle leaving it (it takes one of its arrivals
    # away), −1 for each arriving
    index, value = [], []
    for k in range(n):
        leaving, arriving = np.flatnonzero(pairs[:, 0] == k), np.flatnonzero(pairs[:, 1] == k)
        index.append(np.concatenate([leaving, arriving]))
        value.append(np.concatenate([np.ones(len(leaving)), -np.ones(len(arriving))]))
    start = np.concatenate([[0], np.cumsum([len(i) for i in index])])
    lp = Programme(
        len(pairs),
        start.astype(np.int32),
        np.concatenate(index).astype(np.int32),
        np.concatenate(value),
        surplus,
        surplus,
    )
    x = lp.solve(np.full(len(pairs), np.inf), -t[off])
    e = np.zeros((n, n))
    if x is not None:
        e[off] = x
    return e


def capacity_bound(fleet: Fleet, p: Array) -> dict[str, Any]:
    """``operate --json``'s ``bound`` for shares ``p[origin, destination]`` (over
    ``fleet.station_names``): ``trips_per_hour`` (the lower of the fleet's and the line's),
    ``empty_share`` (of the fleet's time, riding empty), ``vehicle_s_per_trip``,
    ``fleet_trips_per_hour``, ``line_trips_per_hour`` and ``limited_by``."""
    names = fleet.station_names
    n = len(names)
    op = fleet.op
    t = np.zeros((n, n))
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if i != j:
                planned = fleet.planned_time_s(a, b)
                t[i, j] = planned if planned is not None else _envelope_time(fleet, i, j)
    dwell = np.array([fleet.stations[name].dwell_s for name in names])
    e = empty_flow(p, t)
    occupied = float(np.sum(p * (t + dwell[:, None] + dwell[None, :])))
    empty = float(np.sum(e * t))
    per_trip = occupied + empty
    fleet_tph = 3600.0 * op.vehicles / per_trip
    flow = np.zeros(len(fleet.names))  # vehicles over each link per trip requested
    for i, a in enumerate(names):
        for j, b in enumerate(names):
            if i != j and p[i, j] + e[i, j] > 0:
                route = fleet.route_via(
                    fleet.index[fleet.stations[a].link], fleet.index[fleet.stations[b].link]
                )
                for lk in set(route):
                    flow[lk] += p[i, j] + e[i, j]
    spacing = op.vehicle_length_m + op.headway_margin_m
    cap = np.array(
        [
            3600.0
            / brick_wall_headway_s(
                min(float(np.max(env)), op.line_speed_mps), op.emergency_decel_mps2, spacing
            )
            for env in fleet.envelope
        ]
    )
    used = flow > 0
    line_tph = float(np.min(cap[used] / flow[used])) if used.any() else float("inf")
    return {
        "trips_per_hour": min(fleet_tph, line_tph),
        "empty_share": empty / per_trip,
        "vehicle_s_per_trip": per_trip,
        "fleet_trips_per_hour": fleet_tph,
        "line_trips_per_hour": line_tph,
        "limited_by": "fleet" if fleet_tph <= line_tph else "line",
    }


def _envelope_time(fleet: Fleet, i: int, j: int) -> float:
    """Where no plan exists: the ride at the envelope, front berth to front berth."""
    from atn_viz.network.fleet import Vehicle

    a = fleet.stations[fleet.station_names[i]]
    me = Vehicle([fleet.index[a.link]], a.position_m)
    return fleet.arrival_s(me, j, 0.0)
