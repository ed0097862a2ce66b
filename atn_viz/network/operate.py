"""A fleet on a network, step by step (docs/network.md, "Operate"): the loop that asks the
policies what to do and the motion loop to move.

Each step of :data:`DT_S`: the trips requested by then join their stations' queues; the
dispatch policy (:mod:`atn_viz.network.dispatch`) assigns vehicles and moves empty ones;
each vehicle at its decision point before a station's siding checks there is room
(:mod:`atn_viz.network.stations`); the merge control (:mod:`atn_viz.network.merges`) gives
every vehicle its stop line or the gap to the one before it in a merge's order; then
:func:`atn_viz.network.motion.fleet_step` moves the whole fleet at once (compiled, or,
``engine="reference"``, the same code in plain Python), and the vehicles that reached a
berth set down, board or park. The fleet and its graph are :mod:`atn_viz.network.fleet`,
the run's metrics :mod:`atn_viz.network.metrics`, its demand
:mod:`atn_viz.network.demand`, and the most it could carry :mod:`atn_viz.network.bound`.
"""

from __future__ import annotations

import itertools
import math
import operator
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.network import motion
from atn_viz.network.bound import capacity_bound
from atn_viz.network.comfort import TripSamples
from atn_viz.network.demand import random_trips, read_demand, shares
from atn_viz.network.dispatch import State, policy
from atn_viz.network.fleet import (
    DT_S,
    ENVELOPE_STEP_M,
    LOOKAHEAD_M,
    Fleet,
    Operation,
    Trip,
    Vehicle,
    check_connected,
    place,
)
from atn_viz.network.merges import MergeControl
from atn_viz.network.metrics import TRIP_COLUMNS, results, write_trips_csv
from atn_viz.network.model import Network
from atn_viz.network.stations import (
    arrive,
    blocking,
    deciding,
    in_platform,
    move_up,
    retarget,
    room_at,
    wave_off,
)

Array = NDArray[np.float64]

__all__ = [
    "DT_S",
    "TRIP_COLUMNS",
    "Operation",
    "lone_ride_time",
    "operate",
    "random_trips",
    "read_demand",
    "write_trips_csv",
]


def operate(
    net: Network,
    op: Operation,
    trips: list[tuple[str, str, float]],
    progress: Any = None,
    on_step: Any = None,
    trip_log: list[dict[str, Any]] | None = None,
    engine: str = "compiled",
    pattern: Array | None = None,
) -> dict[str, Any]:
    """Run the fleet for ``op.duration_s`` serving ``trips`` (origin, destination, time);
    ``trip_log`` receives one row per requested trip (``operate --csv``). ``engine``:
    ``"compiled"`` moves the fleet with :mod:`atn_viz.network.motion` compiled,
    ``"reference"`` with the same code in plain Python (the same run). ``pattern``: the
    origin–destination shares the result's ``bound`` is for (default: those of ``trips``)."""
    wall0 = time.perf_counter()
    check_connected(net)
    fleet = Fleet(net, op)
    dispatcher = policy(op.dispatch)
    vs = place(fleet)
    demand = [Trip(o, d, t) for o, d, t in sorted(trips, key=lambda r: r[2])]
    waiting: dict[str, list[int]] = {name: [] for name in fleet.stations}
    state = State(fleet, vs, demand, waiting)
    next_trip = 0
    on_link: list[list[int]] = [[] for _ in fleet.names]
    for i, v in enumerate(vs):
        on_link[v.route[0]].append(i)
    merges = MergeControl(fleet)
    entries = np.zeros(len(fleet.names))
    #: the smallest gap ratio seen, and the vehicle steps braked beyond the service rate
    stats = np.array([math.inf, 0.0])
    dt = DT_S
    steps = round(op.duration_s / dt)
    samples = TripSamples()
    kernel = _Kernel(fleet, len(vs), compiled=engine == "compiled")
    n = len(vs)
    length_m, merge_of_link, sampled = fleet.length_m, fleet.merge_of_link, samples.rows
    for step in range(steps):
        t = step * dt
        while next_trip < len(demand) and demand[next_trip].request_s <= t:
            waiting[demand[next_trip].origin].append(next_trip)
            state.requested[demand[next_trip].origin] += 1
            next_trip += 1
        dispatcher.step(state, t)
        for me in blocking(fleet, vs, on_link):
            dispatcher.park_elsewhere(state, me)
        move_up(fleet, vs, on_link, t)
        merges.tidy(vs)
        merges.now_s = t
        moving = [False] * n
        line = [math.inf] * n  # a merge zone's stop line ahead, m
        virtual = [math.inf] * n  # the gap to the one before it in a merge's order
        vleader = [-1] * n
        go = []  # the moving ones: (number, vehicle, speed and acceleration before the step)
        for i, me in enumerate(vs):
            if me.dwell_until > t:
                continue  # standing
            if me.target is None:  # parked: stands at its berth
                if me.v == 0.0 or in_platform(fleet, me):
                    continue
            elif len(me.route) > 1 and deciding(fleet, me):
                ok, evict = room_at(fleet, vs, me, on_link)
                if evict is not None:
                    dispatcher.park_elsewhere(state, evict)
                if ok:
                    me.committed = me.route[1]
                else:
                    wave_off(fleet, me)
            if len(me.route) == 1:  # (retarget leaves any other as it is)
                retarget(fleet, vs, on_link, me)
            kind, g, j, m = merges.gap(vs, i, t)  # (most: "none")
            if kind == "line":
                line[i] = g
            elif kind == "vehicle":
                virtual[i], vleader[i] = g, j
            moving[i] = True
            go.append((i, me, me.v, me.a, m if kind != "none" else -1))
            if me.carrying and me.trip is not None and me.trip not in sampled:
                samples.add(me.trip, t, me.route[0], me.x, me.v)  # at rest, leaving
        leaders = kernel.step(vs, moving, line, virtual, vleader, stats)
        for me, lead, is_moving in zip(vs, leaders.tolist(), moving, strict=True):
            me.leader = lead
            if not is_moving:
                me.a = 0.0
        for i, me, v_before, a_before, asked in go:
            if not me.idle:
                me.busy_s += dt
            ran = 0.5 * (v_before + me.v) * dt
            if me.carrying and me.trip is not None:
                me.carrying_m += ran
                trip = demand[me.trip]
                trip.max_decel_mps2 = max(trip.max_decel_mps2, -me.a)
                trip.max_jerk_mps3 = max(trip.max_jerk_mps3, abs(me.a - a_before) / dt)
            else:
                me.empty_m += ran
            if asked >= 0 and v_before > 0.0 and me.v == 0.0 and me.to_go_m > 0.01:
                merges.stops[asked] += 1  # brought to a stand before a merge
            while me.x >= length_m[me.route[0]] - 1e-12 and len(me.route) > 1:
                old = me.route.pop(0)
                me.x -= fleet.length[old]
                if me.committed == me.route[0]:
                    me.committed = None
                on_link[old].remove(i)
                on_link[me.route[0]].append(i)
                entries[me.route[0]] += 1
                merge = merge_of_link.get(old)
                if merge is not None:
                    merges.passed(vs, i, merge, t + dt)
            if me.x > length_m[me.route[0]]:
                me.x = fleet.length[me.route[0]]
                me.v = 0.0
            if me.carrying and me.trip is not None:
                samples.add(me.trip, t + dt, me.route[0], me.x, me.v)
            if me.target is not None and not me.v > 0.0:  # (arrive leaves any other)
                arrive(fleet, me, demand, waiting, t + dt, vs)
        if on_step is not None:
            on_step(t + dt, vs, waiting)
        if progress is not None and step % 400 == 0:
            progress(step / steps)
    out = results(fleet, vs, demand, next_trip, samples, merges, entries, stats, trip_log)
    out["bound"] = capacity_bound(
        fleet, pattern if pattern is not None else shares(fleet.station_names, trips)
    )
    out["wall_s"] = time.perf_counter() - wall0
    return out


def lone_ride_time(fleet: Fleet, origin: str, destination: str) -> float | None:
    """The unobstructed ride (:meth:`Fleet.planned_time_s`)."""
    return fleet.planned_time_s(origin, destination)


#: what the kernel reads of each vehicle every step
_STATE = operator.attrgetter("x", "v", "a", "ran_m", "behind_m", "to_go_m")
_TARGET = operator.attrgetter("target")
_ROUTE, _ROUTE_REV = operator.attrgetter("route"), operator.attrgetter("route_rev")


class _Kernel:
    """The fleet's numbers packed for :func:`atn_viz.network.motion.fleet_step`, each step
    (compiled, or the plain Python of the reference engine)."""

    def __init__(self, fleet: Fleet, n: int, compiled: bool):
        self.fleet = fleet
        self.fleet_step = motion.compiled_step() if compiled else motion.fleet_step
        self.store = motion.PlanStore()
        env_n = np.array([len(e) for e in fleet.envelope], dtype=np.int64)
        self.track = motion.TrackArrays(
            np.asarray(fleet.length, dtype=float),
            np.concatenate(fleet.envelope),
            np.concatenate([[0], np.cumsum(env_n)[:-1]]).astype(np.int64),
            env_n,
        )
        self.params = motion.params_of(fleet.op, DT_S, LOOKAHEAD_M, ENVELOPE_STEP_M)
        self.routes = np.zeros((n, 8), dtype=np.int64)
        self.route_len = np.zeros(n, dtype=np.int64)
        self.seen_rev = np.full(n, -1, dtype=np.int64)  # each route's revision when packed
        self.plan = np.full(n, -1, dtype=np.int64)  # each vehicle's plan number
        self.leader = np.full(n, -1, dtype=np.int64)
        self.gap = np.full(n, math.inf)

    def _pack_routes(self, vs: list[Vehicle]) -> None:
        """The routes and plan numbers of the vehicles whose route changed since the last
        step (a plan changes only with its route: :attr:`Vehicle.route_rev`)."""
        n = len(vs)
        revs = np.fromiter(map(_ROUTE_REV, vs), np.int64, n)
        lens = np.fromiter(map(len, map(_ROUTE, vs)), np.int64, n)
        changed = np.flatnonzero((revs != self.seen_rev) | (lens != self.route_len))
        for i in changed.tolist():
            me = vs[i]
            r = me.route
            if len(r) > self.routes.shape[1]:
                wider = np.zeros((n, 2 * len(r)), dtype=np.int64)
                wider[:, : self.routes.shape[1]] = self.routes
                self.routes = wider
            self.routes[i, : len(r)] = r
            self.plan[i] = self.store.of(me.plan)
        self.seen_rev, self.route_len = revs, lens

    def step(
        self,
        vs: list[Vehicle],
        moving: list[bool],
        line: list[float],
        virtual: list[float],
        virtual_leader: list[int],
        stats: Array,
    ) -> NDArray[np.int64]:
        """Move the fleet one step; returns each vehicle's leader (−1: none)."""
        self._pack_routes(vs)
        store = self.store
        # one row of numbers a vehicle (read by attrgetter, in C), then a column per field
        n = len(vs)
        rows = np.fromiter(itertools.chain.from_iterable(map(_STATE, vs)), float, 6 * n)
        x, v, a, ran, behind, to_go = rows.reshape(n, 6).T.copy()
        targets = list(map(_TARGET, vs))
        s = motion.FleetArrays(
            moving=np.array(moving),
            x_m=x,
            v_mps=v,
            a_mps2=a,
            ran_m=ran,
            behind_m=behind,
            to_go_m=to_go,
            plan=self.plan,
            target_x_m=np.array([0.0 if g is None else g[1] for g in targets], dtype=float),
            stops_here=np.array([g is not None for g in targets]) & (self.route_len == 1),
            routes=self.routes,
            route_len=self.route_len,
            line_m=np.array(line),
            virtual_gap_m=np.array(virtual),
            virtual_leader=np.array(virtual_leader, dtype=np.int64),
            leader=self.leader,
            gap_m=self.gap,
        )
        self.fleet_step(s, self.track, store.tables(), self.params, stats)
        # the moving ones' numbers back (the others' are as they were)
        xs, vs_, as_ = s.x_m.tolist(), s.v_mps.tolist(), s.a_mps2.tolist()
        rans, to_gos = s.ran_m.tolist(), s.to_go_m.tolist()
        for i in np.flatnonzero(s.moving).tolist():
            me = vs[i]
            me.x, me.v, me.a, me.ran_m, me.to_go_m = xs[i], vs_[i], as_[i], rans[i], to_gos[i]
        return self.leader
