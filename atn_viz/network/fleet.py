"""The fleet and the network prepared for it (docs/network.md, "Operate"): the limits it runs
at, its vehicles, the links by index with their speed envelopes, routes, planned times and
route plans, the berths, and where the fleet starts."""

from __future__ import annotations

import dataclasses
import heapq
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.criteria import Criteria
from atn_viz.network.model import Network, Station
from atn_viz.network.motion import STOP_GAP_M, stop_distance
from atn_viz.network.plans import RoutePlan, plan_route, strictest

Array = NDArray[np.float64]

DT_S = 0.25
#: the grid step of the routes' planned profiles, m (trip times within 0.1 % of 1 m's)
PLAN_STEP_M = 2.0
#: the envelope's and the lookahead's sampling step, m
ENVELOPE_STEP_M = 1.0
#: how far ahead a vehicle looks for leaders and stops, m
LOOKAHEAD_M = 250.0


@dataclass(frozen=True)
class Operation:
    """The fleet and the limits it runs at (network ``[criteria]``, docs/network.md), and
    the dispatch policy it is run by (:data:`atn_viz.network.dispatch.POLICIES`)."""

    vehicles: int = 10
    duration_s: float = 3600.0
    accel_mps2: float = 1.0
    decel_mps2: float = 1.25
    jerk_mps3: float = 1.0
    emergency_decel_mps2: float = 4.0
    headway_margin_m: float = 2.0
    vehicle_length_m: float = 3.0
    line_speed_mps: float = 15.0
    dispatch: str = "nearest"

    @classmethod
    def of(
        cls, net: Network, vehicles: int, duration_s: float, dispatch: str = "nearest"
    ) -> Operation:
        """The fleet with the network's ``[criteria]`` headway keys, and the comfort
        limits of its links' own ``[criteria]`` (the strictest of each)."""
        c = net.criteria
        own = strictest(list(net.links.values()), math.inf)
        return cls(
            vehicles=vehicles,
            duration_s=duration_s,
            accel_mps2=own.max_accel_mps2,
            decel_mps2=own.max_decel_mps2,
            jerk_mps3=own.max_jerk_mps3,
            line_speed_mps=own.line_speed_mps,
            emergency_decel_mps2=c["emergency_decel_mps2"],
            headway_margin_m=c["headway_margin_m"],
            vehicle_length_m=c["vehicle_length_m"],
            dispatch=dispatch,
        )

    @property
    def berth_spacing_m(self) -> float:
        """Front to front of two vehicles standing one behind the other (a berth's length)."""
        return self.vehicle_length_m + self.headway_margin_m + STOP_GAP_M


@dataclass
class Trip:
    origin: str
    destination: str
    request_s: float
    pickup_s: float | None = None
    dropoff_s: float | None = None
    vehicle: int | None = None
    #: the carrying vehicle's hardest braking and largest rate of change of acceleration
    max_decel_mps2: float = 0.0
    max_jerk_mps3: float = 0.0


@dataclass
class Vehicle:
    route: list[int]  # link indices, the first the one it is on
    x: float  # along its current link
    v: float = 0.0
    target: tuple[int, float] | None = None  # (link, x) it stops at
    trip: int | None = None  # the trip it is serving
    next_trip: int | None = None  # carrying: the trip it serves next, at its destination
    carrying: bool = False
    dwell_until: float = -1.0
    idle: bool = True
    station: str | None = None  # where it is parked or bound
    reserved: dict[int, int] = field(default_factory=dict)  # merge node → order number
    busy_s: float = 0.0
    index: int = -1  # its number in the fleet
    committed: int | None = None  # the station siding it has decided to enter
    plan: RoutePlan | None = None  # the planned profile it runs (None: the envelope)
    ran_m: float = 0.0  # how far it has run on that plan
    behind_m: float = 0.0  # how far behind the plan's start it started
    a: float = 0.0  # the acceleration of its last step
    to_go_m: float = math.inf  # along its route to its target
    route_rev: int = 0  # bumped at every change of route or plan (the kernel packs both by it)
    leader: int = -1  # the vehicle ahead on its route at the last step (−1: none)
    empty_m: float = 0.0  # run without a passenger
    carrying_m: float = 0.0  # run with one


class Fleet:
    """The network prepared for a fleet: links by index, envelopes, routes, merges."""

    def __init__(self, net: Network, op: Operation):
        self.net, self.op = net, op
        self.names = list(net.links)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.length = np.array([net.links[n].length_m for n in self.names])
        self.length_m: list[float] = self.length.tolist()  # the same, for per-vehicle code
        self.succ = [[self.index[s] for s in net.successors(n)] for n in self.names]
        self.envelope = self._envelopes()
        #: time from each link's start to each of its envelope's samples, at the envelope
        self.time_along = [
            np.concatenate([[0.0], np.cumsum(ENVELOPE_STEP_M / np.maximum(e[:-1], 0.5))])
            for e in self.envelope
        ]
        self.criteria = dataclasses.replace(
            strictest([net.links[n] for n in self.names], op.line_speed_mps),
            max_accel_mps2=op.accel_mps2,
            max_decel_mps2=op.decel_mps2,
            max_jerk_mps3=op.jerk_mps3,
        )
        self.merges = {i: node for i, node in enumerate(net.nodes.values()) if node.kind == "merge"}
        self.merge_of_link = {self.index[n]: m for m, node in self.merges.items() for n in node.ins}
        self.stations = {s.name: s for s in net.stations.values()}
        self.station_names = list(self.stations)
        self.station_of_link = {self.index[s.link]: s for s in self.stations.values()}
        self._routes: dict[tuple[int, int], list[int]] = {}
        self._to_station: Array | None = None
        self._to_station_rows: list[list[float]] | None = None
        self._standing_arrival: dict[tuple[int, float, int], float] = {}
        self._standing_way: dict[tuple[int, float, int], tuple[float, float | None]] = {}
        self._berths: dict[str, list[float]] = {}
        #: each guideway's digest for the plans' keys (the network does not change in a run)
        self._digests: dict[int, tuple[object, str]] = {}
        #: the same times as lists, and each station's link number and berths by name and
        #: by number, for the per-vehicle code (a list's item is read faster than an array's)
        self.time_along_s: list[list[float]] = [ta.tolist() for ta in self.time_along]
        self.platform = {
            name: (self.index[st.link], self.berths_m(st)) for name, st in self.stations.items()
        }
        self._station_at = [(self.index[st.link], st.position_m) for st in self.stations.values()]
        #: completed trips ridden on their planned profile to the end (not waved off)
        self.on_plan = 0

    # -- speed envelopes ----------------------------------------------------------------
    def _envelopes(self) -> list[Array]:
        from atn_viz.planning import kernel
        from atn_viz.planning.speed import CEILING_ITERATIONS, CEILING_SCAN, limit_values

        op = self.op
        ceilings = []
        for n in self.names:
            link = self.net.links[n]
            c = (
                link.guideway.criteria
                if isinstance(link.guideway.criteria, Criteria)
                else Criteria()
            )
            L = limit_values(c)
            L[9] = op.line_speed_mps
            x = np.arange(0.0, link.length_m + ENVELOPE_STEP_M, ENVELOPE_STEP_M)
            x[-1] = link.length_m
            C = kernel.station_rows(link.evaluate(x))
            v2 = np.min(
                [kernel.ceiling(C, L, k, CEILING_SCAN, CEILING_ITERATIONS) for k in range(6)],
                axis=0,
            )
            ceilings.append((x, np.sqrt(v2)))
        env = [v.copy() for _, v in ceilings]
        d = op.decel_mps2
        for _ in range(len(env) + 1):  # braking backwards through every possible successor
            changed = False
            for i, (x, _) in enumerate(ceilings):
                nxt = min((env[j][0] for j in self.succ[i]), default=0.0)
                e = env[i]
                if nxt < e[-1] - 1e-12:
                    e[-1] = nxt
                    changed = True
                for k in range(len(e) - 2, -1, -1):
                    cap = math.sqrt(e[k + 1] ** 2 + 2 * d * (x[k + 1] - x[k]))
                    if cap < e[k] - 1e-12:
                        e[k] = cap
                        changed = True
            if not changed:
                break
        return env

    def v_env(self, link: int, x: float) -> float:
        e = self.envelope[link]
        k = min(int(x / ENVELOPE_STEP_M), len(e) - 1)
        return float(e[k])

    def time_to(self, link: int, x: float) -> float:
        """Time from ``x`` on ``link`` to the link's end at the envelope, s."""
        ta = self.time_along_s[link]
        return ta[-1] - ta[min(int(x / ENVELOPE_STEP_M), len(ta) - 1)]

    # -- planned profiles ---------------------------------------------------------------
    def plan(self, route: list[int], x0: float, x1: float) -> RoutePlan | None:
        """The planned profile from rest at ``x0`` on the route's first link to rest at
        ``x1`` on its last (kept with the network: every run on it reuses it); ``None``
        where the planner finds none (a run too short to start and stop within the jerk
        limit): a vehicle rides the envelope there."""
        key = (tuple(route), round(x0, 6), round(x1, 6), self.criteria)
        cache = self.net.plans
        if key not in cache:
            links = [self.net.links[self.names[i]] for i in route]
            try:
                cache[key] = plan_route(
                    links, x0, x1, self.criteria, PLAN_STEP_M, digests=self._digests
                )
            except InputError:
                cache[key] = None
        return cache[key]

    def planned_time_s(self, origin: str, destination: str) -> float | None:
        """The unobstructed ride: the planned profile from rest at the origin's front berth
        to rest at the destination's, along the fleet's route (``None`` if it has none)."""
        a, b = self.stations[origin], self.stations[destination]
        route = self.route_via(self.index[a.link], self.index[b.link])
        plan = self.plan(route, a.position_m, b.position_m)
        return None if plan is None else plan.trip_time_s

    # -- routes -------------------------------------------------------------------------
    def route(self, frm: int, to: int) -> list[int]:
        """Links from link ``frm`` to link ``to`` (both included), fastest at the envelope."""
        key = (frm, to)
        if key in self._routes:
            return self._routes[key]
        times = [float(ta[-1]) for ta in self.time_along]
        best = {frm: 0.0}
        prev: dict[int, int] = {}
        heap = [(0.0, frm)]
        found = frm == to
        while heap and not found:
            t, i = heapq.heappop(heap)
            for j in self.succ[i]:
                tj = t + times[j]
                if tj < best.get(j, math.inf):
                    best[j], prev[j] = tj, i
                    if j == to:
                        found = True
                    heapq.heappush(heap, (tj, j))
        if not found:
            raise InputError(f"no route from {self.names[frm]!r} to {self.names[to]!r}")
        path = [to]
        while path[-1] != frm:
            path.append(prev[path[-1]])
        out = path[::-1]
        if frm == to and len(out) == 1:
            out = [frm]
        self._routes[key] = out
        return out

    def route_via(self, frm: int, to: int) -> list[int]:
        """A route that leaves link ``frm`` and reaches link ``to`` (around again if equal)."""
        if frm == to:
            best = min((self.route(s, to) for s in self.succ[frm]), key=len)
            return [frm, *best]
        return list(self.route(frm, to))  # a copy: vehicles consume their routes

    def to_station_s(self) -> Array:
        """``[link, station]``: the time from the end of each link to each station's front
        berth at the envelope, s (the planned arrival time's table)."""
        if self._to_station is None:
            out = np.zeros((len(self.names), len(self.station_names)))
            for k, name in enumerate(self.station_names):
                st = self.stations[name]
                to = self.index[st.link]
                at_berth = float(self.time_along[to][int(st.position_m / ENVELOPE_STEP_M)])
                for link in range(len(self.names)):
                    route = self.route_via(link, to)
                    out[link, k] = sum(float(self.time_along[r][-1]) for r in route[1:-1])
                    out[link, k] += at_berth
            self._to_station = out
        return self._to_station

    def arrival_s(self, me: Vehicle, station: int, t: float) -> float:
        """When the vehicle would stand at station number ``station``'s berth, going there
        now at the envelope (after its dwell), s from ``t``: its planned arrival time."""
        key = None
        if me.v <= 0.0 and me.a <= 0.0:  # standing: its way from where it stands, kept
            key = (me.route[0], me.x, station)
            if me.dwell_until <= t:  # (stands_ready) and its arrival too
                found = self._standing_arrival.get(key)
                if found is not None:
                    return found
                wait, way = 0.0, self._way_s(me, station)
            else:  # in its dwell: the way after it, kept
                wait = me.dwell_until - t
                if key in self._standing_way:
                    way = self._standing_way[key]
                else:
                    way = self._standing_way[key] = self._way_s(me, station)
        else:
            wait, way = max(me.dwell_until - t, 0.0), self._way_s(me, station)
        first, then = way
        out = wait + first if then is None else wait + first + then
        if key is not None and wait == 0.0:
            self._standing_arrival[key] = out
        return out

    def _way_s(self, me: Vehicle, station: int) -> tuple[float, float | None]:
        """The time from where the vehicle is to station number ``station``'s berth at the
        envelope, in the terms :meth:`arrival_s` adds to its wait, in order: along its link
        if it can still stop there (``then`` None), else to its link's end and from there."""
        link = me.route[0]
        at, position = self._station_at[station]
        if link == at and self.can_stop(me, position):
            ta = self.time_along_s[link]
            k = lambda x: min(int(x / ENVELOPE_STEP_M), len(ta) - 1)  # noqa: E731
            return ta[k(position)] - ta[k(me.x)], None
        if self._to_station_rows is None:
            self._to_station_rows = self.to_station_s().tolist()
        return self.time_to(link, me.x), self._to_station_rows[link][station]

    def can_stop(self, me: Vehicle, x: float) -> bool:
        """Whether the vehicle, on its link, can still stop at ``x`` ahead of it braking
        jerk-limited at the service rate."""
        op = self.op
        ahead = x - me.x
        return (
            ahead >= -1e-6
            and stop_distance(me.v, me.a, op.decel_mps2, op.jerk_mps3) <= ahead + 1e-6
        )

    # -- berths -------------------------------------------------------------------------
    def berths_m(self, st: Station) -> list[float]:
        """Where on its link each of a station's berths is, the front one first."""
        if st.name not in self._berths:
            s = self.op.berth_spacing_m
            self._berths[st.name] = [
                st.position_m - k * s for k in range(st.berths) if st.position_m - k * s >= 0.0
            ]
        return self._berths[st.name]


def stands_ready(me: Vehicle, t: float) -> bool:
    """At rest, not pulling away and its dwell over (most of those :meth:`Fleet.arrival_s`
    is asked about: parked): its planned arrival anywhere is then a function of where it
    stands alone (no stopping distance, no wait), kept."""
    return me.v <= 0.0 and me.a <= 0.0 and me.dwell_until <= t


def distance_to(me: Vehicle, fleet: Fleet, link: int, x: float) -> float:
    """Along the vehicle's route to ``(link, x)`` (``inf`` if not on it): on its own link
    only if still ahead, else where the route comes back to that link."""
    d = -me.x
    for k, lk in enumerate(me.route):
        if lk == link and (k > 0 or x >= me.x - 1e-9):
            return d + x
        d += fleet.length_m[lk]
    return math.inf


def place(fleet: Fleet) -> list[Vehicle]:
    """The fleet at rest in the stations' berths, the rest spaced along the links."""
    op = fleet.op
    vs: list[Vehicle] = []
    for st in fleet.stations.values():
        link = fleet.index[st.link]
        for x in fleet.berths_m(st):
            if len(vs) == op.vehicles:
                break
            vs.append(Vehicle([link], x, station=st.name))
    spacing = 4 * (op.vehicle_length_m + op.headway_margin_m)
    spots = [
        (i, x)
        for i in range(len(fleet.names))
        for x in np.arange(spacing, fleet.length[i] - spacing, spacing)
        if i not in fleet.station_of_link
    ]
    room = len(vs) + len(spots)
    if op.vehicles > room:
        raise InputError(
            f"a fleet of {op.vehicles} is more than the berths and guideway can hold ({room})",
            key="--vehicles",
        )
    for i, x in spots[: max(op.vehicles - len(vs), 0)]:
        vs.append(Vehicle([i], float(x), idle=True))
    for i, v in enumerate(vs):
        v.index = i
    return vs


def check_connected(net: Network) -> None:
    """A passenger must be able to get from any station to any other."""
    stations = list(net.stations.values())
    if not stations:
        raise InputError("a network with no stations has nobody to carry", net.source, "station")
    for origin in stations:
        reach = net.reachable(origin.link)
        for dest in stations:
            if dest is not origin and dest.link != origin.link and dest.link not in reach:
                raise InputError(
                    f"station {dest.name!r} cannot be reached from {origin.name!r}",
                    net.source,
                    "station",
                )
