"""A fleet on a network: headway control, merges, stations, demand (docs/network.md, "Operate").

Vehicles are points with a length moving along the links in steps of :data:`DT_S`. Each
step a vehicle takes the largest acceleration that keeps, at once,

- what it would do alone: run the planned profile of its route
  (:mod:`atn_viz.network.plans`), or, re-routed on the move, its link's speed envelope (the
  constant-speed ceiling of every comfort limit of docs/planning.md at each metre, lowered
  backwards by service braking across every link that can follow) and its stop;
- the brick-wall headway to each leader: after the step, the gap to the leader's rear must
  hold the distance to stop at emergency deceleration from the new speed plus a margin, as
  if the leader stopped dead where it is now. Braking at ``−emergency_decel`` always keeps
  this (``v'²/2d = v²/2d − Δx``), so the invariant, once true, stays true.

Leaders are the nearest vehicle ahead along the vehicle's own route, and at a merge the
vehicle before it in the merge's order. A vehicle joins a merge's order (reserves its
slot) only when the brick-wall gap to the last vehicle in that order already holds along
the merged line and its own leader has reserved; until then the start of the merge zone is
a stop line for it. So vehicles from both branches interleave in reservation order and
every pair keeps the brick-wall gap: the smallest gap ever seen over the safe gap
(``min_gap_ratio``) is ≥ 1 by construction, and the run asserts it.

Each step the dispatcher here (stations, merges, wave-offs) works out every vehicle's stop
line and merge gap in Python; the motion itself (leaders, accelerations, moves) runs
in :func:`atn_viz.network.motion.fleet_step`, compiled (or, ``engine="reference"``, the
same code in plain Python).
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.criteria import Criteria
from atn_viz.network.comfort import TRIP_INDICES, TripSamples, summary, trip_comfort
from atn_viz.network.model import Network
from atn_viz.network.plans import RoutePlan, plan_route, strictest

Array = NDArray[np.float64]

DT_S = 0.25
#: the grid step of the routes' planned profiles, m (trip times within 0.1 % of 1 m's)
PLAN_STEP_M = 2.0
#: the envelope's and the lookahead's sampling step, m
ENVELOPE_STEP_M = 1.0
#: how far ahead a vehicle looks for leaders and stops, m
LOOKAHEAD_M = 200.0
#: a vehicle asks for its merge slot from this far before the merge zone, m
RESERVE_AHEAD_M = 100.0
#: a vehicle decides whether to enter its station's siding this far before the diverge, m
WAVE_OFF_DECIDE_M = 120.0
#: vehicles a siding takes beyond its berths (queued behind the platform)
SIDING_QUEUE = 1


@dataclass(frozen=True)
class Operation:
    """The fleet and the limits it runs at (network ``[criteria]``, docs/network.md)."""

    vehicles: int = 10
    duration_s: float = 3600.0
    accel_mps2: float = 1.0
    decel_mps2: float = 1.25
    jerk_mps3: float = 1.0
    emergency_decel_mps2: float = 4.0
    headway_margin_m: float = 2.0
    vehicle_length_m: float = 3.0
    line_speed_mps: float = 15.0

    @classmethod
    def of(cls, net: Network, vehicles: int, duration_s: float) -> Operation:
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
        )


@dataclass
class Trip:
    origin: str
    destination: str
    request_s: float
    pickup_s: float | None = None
    dropoff_s: float | None = None
    vehicle: int | None = None


@dataclass
class Vehicle:
    route: list[int]  # link indices, the first the one it is on
    x: float  # along its current link
    v: float = 0.0
    target: tuple[int, float] | None = None  # (link, x) it stops at
    trip: int | None = None  # the trip it is serving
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
    behind_m: float = 0.0  # how far behind the plan's start it started (in the platform)
    a: float = 0.0  # the acceleration of its last step
    to_go_m: float = math.inf  # along its route to its target


class Fleet:
    """The network prepared for a fleet: links by index, envelopes, routes, merges."""

    def __init__(self, net: Network, op: Operation):
        self.net, self.op = net, op
        self.names = list(net.links)
        self.index = {n: i for i, n in enumerate(self.names)}
        self.length = np.array([net.links[n].length_m for n in self.names])
        self.succ = [[self.index[s] for s in net.successors(n)] for n in self.names]
        self.envelope = self._envelopes()
        self.criteria = dataclasses.replace(
            strictest([net.links[n] for n in self.names], op.line_speed_mps),
            max_accel_mps2=op.accel_mps2,
            max_decel_mps2=op.decel_mps2,
            max_jerk_mps3=op.jerk_mps3,
        )
        self.merges = {i: node for i, node in enumerate(net.nodes.values()) if node.kind == "merge"}
        self.merge_of_link = {self.index[n]: m for m, node in self.merges.items() for n in node.ins}
        self.stations = {s.name: s for s in net.stations.values()}
        self._routes: dict[tuple[int, int], list[int]] = {}
        #: each merge's order: the vehicles that hold a slot, first to pass first
        self.order: dict[int, list[int]] = {m: [] for m in self.merges}
        self.count = {m: 0 for m in self.merges}
        #: completed trips ridden on their planned profile to the end (not waved off)
        self.on_plan = 0
        #: each merge's vehicles asking for a slot, and since when
        self.requests: dict[int, dict[int, float]] = {m: {} for m in self.merges}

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
                cache[key] = plan_route(links, x0, x1, self.criteria, PLAN_STEP_M)
            except InputError:
                cache[key] = None
        return cache[key]

    # -- routes -------------------------------------------------------------------------
    def route(self, frm: int, to: int) -> list[int]:
        """Links from link ``frm`` to link ``to`` (both included), fastest at the envelope."""
        key = (frm, to)
        if key in self._routes:
            return self._routes[key]
        times = [float(np.sum(ENVELOPE_STEP_M / np.maximum(e, 0.5))) for e in self.envelope]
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


def _gap_ahead(
    fleet: Fleet, vs: list[Vehicle], i: int, on_link: list[list[int]]
) -> tuple[float, int | None]:
    """Distance from vehicle ``i``'s front to the rear of the nearest vehicle ahead on its
    route (``inf`` when none within :data:`LOOKAHEAD_M`), and that vehicle."""
    me = vs[i]
    L = fleet.op.vehicle_length_m
    dist = -me.x
    for k, link in enumerate(me.route):
        best = math.inf
        who = None
        for j in on_link[link]:
            if j == i:
                continue
            xj = vs[j].x
            if k == 0 and xj < me.x - 1e-9:
                continue
            if k == 0 and abs(xj - me.x) <= 1e-9 and j < i:
                continue
            if xj < best:
                best, who = xj, j
        if who is not None:
            return dist + best - L, who
        dist += fleet.length[link]
        if dist > LOOKAHEAD_M:
            break
    return math.inf, None


def _distance_to(vs: Vehicle, fleet: Fleet, link: int, x: float) -> float:
    """Along the vehicle's route to ``(link, x)`` (``inf`` if not on it): on its own link
    only if still ahead, else where the route comes back to that link."""
    d = -vs.x
    for k, lk in enumerate(vs.route):
        if lk == link and (k > 0 or x >= vs.x - 1e-9):
            return d + x
        d += fleet.length[lk]
    return math.inf


def operate(
    net: Network,
    op: Operation,
    trips: list[tuple[str, str, float]],
    progress: Any = None,
    on_step: Any = None,
    trip_log: list[dict[str, Any]] | None = None,
    engine: str = "compiled",
) -> dict[str, Any]:
    """Run the fleet for ``op.duration_s`` serving ``trips`` (origin, destination, time);
    ``trip_log`` receives one row per requested trip (``operate --csv``). ``engine``:
    ``"compiled"`` moves the fleet with :mod:`atn_viz.network.motion` compiled,
    ``"reference"`` with the same code in plain Python (the same run)."""
    wall0 = time.perf_counter()
    fleet = Fleet(net, op)
    stations = list(net.stations.values())
    if not stations:
        raise InputError("a network with no stations has nobody to carry", net.source, "station")
    for origin in stations:  # a passenger must be able to get from anywhere to anywhere
        reach = net.reachable(origin.link)
        for dest in stations:
            if dest is not origin and dest.link != origin.link and dest.link not in reach:
                raise InputError(
                    f"station {dest.name!r} cannot be reached from {origin.name!r}",
                    net.source,
                    "station",
                )
    vs = _place(fleet, op)
    demand = [Trip(o, d, t) for o, d, t in sorted(trips, key=lambda r: r[2])]
    waiting: dict[str, list[int]] = {s.name: [] for s in stations}
    next_trip = 0
    on_link: list[list[int]] = [[] for _ in fleet.names]
    for i, v in enumerate(vs):
        v.index = i
        on_link[v.route[0]].append(i)
    merge_order, merge_count = fleet.order, fleet.count
    entries = np.zeros(len(fleet.names))
    #: the smallest gap ratio seen, and the steps that needed emergency braking
    stats = np.array([math.inf, 0.0])
    merge_delays: list[float] = []
    per_merge: dict[int, list[float]] = {m: [] for m in fleet.merges}
    reserve_info: dict[tuple[int, int], tuple[float, float]] = {}
    dt = DT_S
    steps = round(op.duration_s / dt)
    samples = TripSamples()
    kernel = _Kernel(fleet, len(vs), compiled=engine == "compiled")
    for step in range(steps):
        t = step * dt
        while next_trip < len(demand) and demand[next_trip].request_s <= t:
            waiting[demand[next_trip].origin].append(next_trip)
            next_trip += 1
        _dispatch(fleet, vs, demand, waiting, t, on_link)
        moving = [False] * len(vs)
        line = [math.inf] * len(vs)  # a merge zone's stop line ahead, m
        virtual = [math.inf] * len(vs)  # the gap to the one before it in a merge's order
        for i, me in enumerate(vs):
            if me.dwell_until > t:
                continue  # standing
            if me.target is None:  # parked: stands where it is
                if _in_platform(fleet, me):
                    continue
                _send(fleet, me, _emptiest(fleet, vs))
            _wave_off(fleet, vs, me)
            g, kind = _merge_gap(fleet, vs, i, merge_order, merge_count, on_link, t, reserve_info)
            if kind == "line":
                line[i] = g
            elif kind == "vehicle":
                virtual[i] = g
            moving[i] = True
            if me.carrying and me.trip is not None and me.trip not in samples.rows:
                samples.add(me.trip, t, me.route[0], me.x, me.v)  # at rest, leaving
        kernel.step(vs, moving, line, virtual, stats)
        for i, me in enumerate(vs):
            if not moving[i]:
                me.a = 0.0
                continue
            if not me.idle:
                me.busy_s += dt
            while me.x >= fleet.length[me.route[0]] - 1e-12 and len(me.route) > 1:
                old = me.route.pop(0)
                me.x -= fleet.length[old]
                if me.committed == me.route[0]:
                    me.committed = None
                on_link[old].remove(i)
                on_link[me.route[0]].append(i)
                entries[me.route[0]] += 1
                m = fleet.merge_of_link.get(old)
                if m is not None and m in me.reserved:
                    merge_order[m].remove(i)
                    info = reserve_info.pop((m, i), None)
                    if info is not None:
                        delay = max(0.0, t + dt - info[0] - info[1])
                        merge_delays.append(delay)
                        per_merge[m].append(delay)
                    del me.reserved[m]
            if me.x > fleet.length[me.route[0]]:
                me.x = fleet.length[me.route[0]]
                me.v = 0.0
            if me.carrying and me.trip is not None:
                samples.add(me.trip, t + dt, me.route[0], me.x, me.v)
            _arrive(fleet, vs, i, demand, waiting, t + dt)
        if on_step is not None:
            on_step(t + dt, vs, waiting)
        if progress is not None and step % 400 == 0:
            progress(step / steps)
    completed = [d for d in demand if d.dropoff_s is not None]
    for k in [k for k in samples.rows if demand[k].dropoff_s is None]:
        del samples.rows[k]  # still riding at the end: not a whole trip
    scores = trip_comfort(net, fleet.names, samples)
    waits = [d.pickup_s - d.request_s for d in demand if d.pickup_s is not None]
    unobstructed: dict[tuple[str, str], float | None] = {}
    ratios = []
    for d in completed:
        key = (d.origin, d.destination)
        if key not in unobstructed:
            unobstructed[key] = lone_ride_time(fleet, *key)
        assert d.pickup_s is not None and d.dropoff_s is not None
        dwell = fleet.stations[d.origin].dwell_s  # boarding: the lone ride starts after it
        alone = unobstructed[key]
        if alone is not None:
            ratios.append((d.dropoff_s - d.pickup_s - dwell) / alone)
    if trip_log is not None:
        for n, d in enumerate(demand[:next_trip]):
            key = (d.origin, d.destination)
            ride = None
            if d.dropoff_s is not None and d.pickup_s is not None:
                ride = d.dropoff_s - d.pickup_s - fleet.stations[d.origin].dwell_s
            trip_log.append(
                {
                    "origin": d.origin,
                    "destination": d.destination,
                    "request_s": d.request_s,
                    "pickup_s": d.pickup_s,
                    "dropoff_s": d.dropoff_s,
                    "vehicle": d.vehicle,
                    "wait_s": None if d.pickup_s is None else d.pickup_s - d.request_s,
                    "ride_s": ride,
                    "unobstructed_s": unobstructed.get(key),
                    **{k: scores[n][k] if n in scores else None for k in TRIP_INDICES},
                }
            )
    hours = op.duration_s / 3600.0
    min_ratio, emergencies = float(stats[0]), int(stats[1])
    if min_ratio < 1.0 - 1e-9:
        raise AssertionError(f"a gap fell below the safe gap (ratio {min_ratio:.6f})")
    return {
        "network": net.name,
        "vehicles": op.vehicles,
        "duration_s": op.duration_s,
        "trips_requested": next_trip,
        "trips_completed": len(completed),
        "wait_time_mean_s": float(np.mean(waits)) if waits else None,
        "wait_time_p95_s": float(np.percentile(waits, 95)) if waits else None,
        "trip_time_ratio_mean": float(np.mean(ratios)) if ratios else None,
        "min_gap_ratio": None if math.isinf(min_ratio) else float(min_ratio),
        "merge_delay_mean_s": float(np.mean(merge_delays)) if merge_delays else 0.0,
        "merges": {
            fleet.merges[m].name: {
                "vehicles_per_hour": len(d) / hours,
                "delay_mean_s": float(np.mean(d)) if d else 0.0,
            }
            for m, d in per_merge.items()
        },
        "emergency_brakings": emergencies,
        "trips_on_plan": fleet.on_plan,
        "comfort": summary(scores),
        "vehicle_utilisation": float(np.mean([v.busy_s for v in vs]) / op.duration_s),
        "links": {
            n: {"vehicles_per_hour": float(entries[i] / hours)} for i, n in enumerate(fleet.names)
        },
        "wall_s": time.perf_counter() - wall0,
    }


def _place(fleet: Fleet, op: Operation) -> list[Vehicle]:
    """The fleet at rest in the stations' berths, the rest spaced along the links."""
    L, margin = op.vehicle_length_m, op.headway_margin_m
    vs: list[Vehicle] = []
    for st in fleet.stations.values():
        link = fleet.index[st.link]
        for k in range(st.berths):
            if len(vs) == op.vehicles:
                return vs
            x = st.position_m - k * (L + margin + 0.5)
            if x < 0:
                break
            vs.append(Vehicle([link], x, station=st.name))
    spacing = 4 * (L + margin)
    spots = [
        (i, x)
        for i in range(len(fleet.names))
        for x in np.arange(spacing, fleet.length[i] - spacing, spacing)
        if fleet.names[i] not in {s.link for s in fleet.stations.values()}
    ]
    room = len(vs) + len(spots)
    if op.vehicles > room:
        raise InputError(
            f"a fleet of {op.vehicles} is more than the berths and guideway can hold ({room})",
            key="--vehicles",
        )
    for i, x in spots[: op.vehicles - len(vs)]:
        vs.append(Vehicle([i], float(x), idle=True))
    return vs


def lone_ride_time(fleet: Fleet, origin: str, destination: str) -> float | None:
    """The unobstructed ride: the planned profile from rest at the origin's berth to rest
    at the destination's, along the fleet's route (``None`` if it has none)."""
    a, b = fleet.stations[origin], fleet.stations[destination]
    route = _route_via(fleet, fleet.index[a.link], fleet.index[b.link])
    plan = fleet.plan(route, a.position_m, b.position_m)
    return None if plan is None else plan.trip_time_s


class _Kernel:
    """The fleet's numbers packed for :func:`atn_viz.network.motion.fleet_step`, each step
    (compiled, or the plain Python of the reference engine)."""

    def __init__(self, fleet: Fleet, n: int, compiled: bool):
        from atn_viz.network import motion

        self.fleet = fleet
        self.fleet_step = motion.compiled_step() if compiled else motion.fleet_step
        self.store = motion.PlanStore()
        self.length = np.asarray(fleet.length, dtype=float)
        self.env = np.concatenate(fleet.envelope)
        self.env_n = np.array([len(e) for e in fleet.envelope], dtype=np.int64)
        self.env_at = np.concatenate([[0], np.cumsum(self.env_n)[:-1]]).astype(np.int64)
        self.params = motion.params_of(fleet.op, DT_S, LOOKAHEAD_M, ENVELOPE_STEP_M)
        self.routes = np.zeros((n, 8), dtype=np.int64)
        self.route_len = np.zeros(n, dtype=np.int64)
        self.seen: list[tuple[int, int]] = [(0, -1)] * n  # (identity, length) of each route

    def _pack_routes(self, vs: list[Vehicle]) -> None:
        for i, me in enumerate(vs):
            r = me.route
            if self.seen[i] != (id(r), len(r)):
                if len(r) > self.routes.shape[1]:
                    wider = np.zeros((len(vs), 2 * len(r)), dtype=np.int64)
                    wider[:, : self.routes.shape[1]] = self.routes
                    self.routes = wider
                self.routes[i, : len(r)] = r
                self.route_len[i] = len(r)
                self.seen[i] = (id(r), len(r))

    def step(
        self,
        vs: list[Vehicle],
        moving: list[bool],
        line: list[float],
        virtual: list[float],
        stats: Array,
    ) -> None:
        self._pack_routes(vs)
        store = self.store
        plan = np.array([store.of(me.plan) for me in vs], dtype=np.int64)
        x = np.array([me.x for me in vs])
        v = np.array([me.v for me in vs])
        a = np.array([me.a for me in vs])
        ran = np.array([me.ran_m for me in vs])
        behind = np.array([me.behind_m for me in vs])
        to_go = np.array([me.to_go_m for me in vs])
        target_x = np.array([me.target[1] if me.target is not None else 0.0 for me in vs])
        here = np.array([me.target is not None and me.target[0] == me.route[0] for me in vs])
        self.fleet_step(
            np.array(moving),
            x,
            v,
            a,
            ran,
            behind,
            to_go,
            plan,
            target_x,
            here,
            self.routes,
            self.route_len,
            np.array(line),
            np.array(virtual),
            self.length,
            self.env,
            self.env_at,
            self.env_n,
            store.meta,
            store.t_at_d.data,
            store.v_at_t.data,
            store.ends.data,
            self.params,
            stats,
        )
        columns = zip(x.tolist(), v.tolist(), a.tolist(), ran.tolist(), to_go.tolist(), strict=True)
        for me, go, (xi, vi, ai, ri, ti) in zip(vs, moving, columns, strict=True):
            if go:
                me.x, me.v, me.a, me.ran_m, me.to_go_m = xi, vi, ai, ri, ti


def _route_via(fleet: Fleet, frm: int, to: int) -> list[int]:
    """A route that leaves link ``frm`` and reaches link ``to`` (around again if equal)."""
    if frm == to:
        best = min((fleet.route(s, to) for s in fleet.succ[frm]), key=len)
        return [frm, *best]
    return list(fleet.route(frm, to))  # a copy: vehicles consume their routes


def _merge_gap(
    fleet: Fleet,
    vs: list[Vehicle],
    i: int,
    order: dict[int, list[int]],
    count: dict[int, int],
    on_link: list[list[int]],
    t: float,
    info: dict[tuple[int, int], tuple[float, float]],
) -> tuple[float, str]:
    """The gap the next merge on the vehicle's route asks it to keep: to the vehicle before
    it in the merge's order once reserved (``"vehicle"``), else to the zone's stop line
    (``"line"``: at once, if it is already inside the zone); ``(inf, "none")`` if none."""
    me = vs[i]
    op = fleet.op
    d = -me.x
    for lk in me.route:
        d += fleet.length[lk]
        m = fleet.merge_of_link.get(lk)
        if m is None or (lk == me.route[-1] and me.target is not None and me.target[0] == lk):
            if d > LOOKAHEAD_M:
                return math.inf, "none"
            continue
        zone = op.line_speed_mps**2 / (2 * op.decel_mps2) + 4 * (
            op.vehicle_length_m + op.headway_margin_m
        )
        if m not in me.reserved:
            if d > zone + LOOKAHEAD_M:
                return math.inf, "none"
            if d <= zone + RESERVE_AHEAD_M:
                fleet.requests[m].setdefault(i, t)  # when it first asked
            if d <= zone + RESERVE_AHEAD_M and _may_reserve(fleet, vs, i, m, order, on_link, d):
                fleet.requests[m].pop(i, None)
                me.reserved[m] = count[m]
                count[m] += 1
                order[m].append(i)
                info[(m, i)] = (t, d / max(fleet.v_env(lk, fleet.length[lk] - 1e-9), 1.0))
            else:
                return max(d - zone, 0.0), "line"
        pos = order[m].index(i)
        if pos == 0:
            return math.inf, "none"
        j = order[m][pos - 1]
        dj = _distance_to_end(vs[j], fleet, m)
        return d - dj - op.vehicle_length_m, "vehicle"
    return math.inf, "none"


def _distance_to_end(v: Vehicle, fleet: Fleet, m: int) -> float:
    """Distance from the vehicle to merge ``m`` (negative once past it: on the out-link)."""
    node = fleet.merges[m]
    ins = {fleet.index[n] for n in node.ins}
    d = -v.x
    for lk in v.route:
        d += fleet.length[lk]
        if lk in ins:
            return d
    return -v.x  # past it, on the merge's out-link


def _may_reserve(
    fleet: Fleet,
    vs: list[Vehicle],
    i: int,
    m: int,
    order: dict[int, list[int]],
    on_link: list[list[int]],
    d: float,
) -> bool:
    op = fleet.op
    me = vs[i]
    if not _front(fleet, vs, i, m, on_link):
        return False  # its own leader, still before the merge, reserves first
    # first come, first served between the branches: the other branch's front vehicle
    # that asked earlier goes first (so neither branch starves the other)
    mine = fleet.requests[m].get(i, math.inf)
    side = _in_link_towards(fleet, me, m)
    for k, since in list(fleet.requests[m].items()):
        other_side = _in_link_towards(fleet, vs[k], m)
        if other_side is None:  # it no longer comes this way
            del fleet.requests[m][k]
            continue
        if since < mine and k != i and other_side != side:
            if m not in vs[k].reserved and _front(fleet, vs, k, m, on_link):
                return False
    if not order[m]:
        return True
    j = order[m][-1]
    g = d - _distance_to_end(vs[j], fleet, m) - op.vehicle_length_m
    return g >= me.v * me.v / (2 * op.emergency_decel_mps2) + op.headway_margin_m + 2.0


def _front(fleet: Fleet, vs: list[Vehicle], i: int, m: int, on_link: list[list[int]]) -> bool:
    """Whether no vehicle without a slot at merge ``m`` is between vehicle ``i`` and it."""
    _, leader = _gap_ahead(fleet, vs, i, on_link)
    if leader is None or m in vs[leader].reserved:
        return True
    return _distance_to_end(vs[leader], fleet, m) <= 0  # its leader has passed the merge


def _in_link_towards(fleet: Fleet, v: Vehicle, m: int) -> int | None:
    """The in-link of merge ``m`` on the vehicle's way (``None``: not on it)."""
    ins = {fleet.index[n] for n in fleet.merges[m].ins}
    return next((lk for lk in v.route if lk in ins), None)


def _dispatch(
    fleet: Fleet,
    vs: list[Vehicle],
    demand: list[Trip],
    waiting: dict[str, list[int]],
    t: float,
    on_link: list[list[int]],
) -> None:
    """Idle vehicles to waiting passengers: the one at the front of the station's platform
    boards; else the nearest idle vehicle is sent there empty. A parked vehicle with a
    working one behind it on its station's siding moves on to the emptiest other station
    (it would hold the berths)."""
    for link in {fleet.index[s.link] for s in fleet.stations.values()}:
        here = sorted((vs[i] for i in on_link[link]), key=lambda v: -v.x)
        for k, v in enumerate(here):
            parked = v.idle and v.target is None and v.trip is None
            if parked and any(not w.idle or w.target is not None for w in here[k + 1 :]):
                others = [n for n in fleet.stations if n != v.station]
                if others:
                    _send(fleet, v, _emptiest(fleet, vs, others))
    for st, queue in waiting.items():
        unserved = [k for k in queue if demand[k].vehicle is None]
        if not unserved:
            continue
        k = unserved[0]
        here_idle = [
            i
            for i, v in enumerate(vs)
            if v.idle and v.station == st and v.v == 0.0 and v.trip is None and v.target is None
        ]
        if here_idle:
            _assign(fleet, vs, max(here_idle, key=lambda i: vs[i].x), k, demand, st, t)
            continue
        free = [i for i, v in enumerate(vs) if v.idle and v.trip is None]
        if not free:
            continue
        target = fleet.index[fleet.stations[st].link]
        best = min(free, key=lambda i: len(_route_via(fleet, vs[i].route[0], target)))
        _assign(fleet, vs, best, k, demand, st, t)


def _assign(
    fleet: Fleet, vs: list[Vehicle], i: int, k: int, demand: list[Trip], st: str, t: float
) -> None:
    me = vs[i]
    demand[k].vehicle = i
    me.trip, me.idle, me.carrying = k, False, False
    _send(fleet, me, st)


def _send(fleet: Fleet, me: Vehicle, st: str) -> None:
    """Bound for station ``st``; slots at merges no longer on its way are given up."""
    station = fleet.stations[st]
    link = fleet.index[station.link]
    here = me.route[0]
    origin = fleet.stations[me.station] if me.station is not None else None
    if here == link and me.x <= station.position_m + 1e-9:
        me.route = [here]
    else:
        me.route = _route_via(fleet, here, link)
    me.plan = None  # off any plan (moving, or not in a platform) it runs the envelope
    if origin is not None and origin is not station and _in_platform(fleet, me):
        me.plan = fleet.plan(me.route, origin.position_m, station.position_m)
        me.ran_m, me.behind_m = 0.0, origin.position_m - me.x
    me.target = (link, station.position_m)
    me.to_go_m = _distance_to(me, fleet, *me.target)
    me.station = st
    _give_up_slots(fleet, me)


def _wave_off(fleet: Fleet, vs: list[Vehicle], me: Vehicle) -> None:
    """Before the diverge into its station's siding, a vehicle checks there is room (its
    berths and :data:`SIDING_QUEUE` more, counting those already committed); if not, it
    stays on the main line and comes round again (a wave-off), so that a full station
    never backs vehicles up onto the main line."""
    if me.target is None or len(me.route) < 2 or me.route[1] != me.target[0]:
        return
    siding = me.route[1]
    if me.committed == siding or fleet.length[me.route[0]] - me.x > WAVE_OFF_DECIDE_M:
        return
    name = next(s for s in fleet.stations.values() if fleet.index[s.link] == siding)
    room = name.berths + SIDING_QUEUE
    taken = sum(1 for v in vs if v is not me and (v.route[0] == siding or v.committed == siding))
    if taken < room:
        me.committed = siding
        return
    other = next((o for o in fleet.succ[me.route[0]] if o != siding), None)
    if other is None:
        return
    me.route = [me.route[0], *fleet.route(other, siding)]
    me.plan = None
    me.to_go_m = _distance_to(me, fleet, *me.target)
    _give_up_slots(fleet, me)


def _give_up_slots(fleet: Fleet, me: Vehicle) -> None:
    """After a change of route: the merge slots no longer on the vehicle's way go."""
    for m in list(me.reserved):
        ins = {fleet.index[n] for n in fleet.merges[m].ins}
        if not ins & set(me.route):
            fleet.order[m].remove(me.index)
            del me.reserved[m]


def _in_platform(fleet: Fleet, me: Vehicle) -> bool:
    """Whether the vehicle stands within its station's platform (its berths)."""
    if me.station is None or me.v > 0.0:
        return False
    st = fleet.stations[me.station]
    if me.route[0] != fleet.index[st.link]:
        return False
    platform = st.berths * (fleet.op.vehicle_length_m + fleet.op.headway_margin_m + 0.5) + 1.0
    return st.position_m - platform <= me.x <= st.position_m + 1e-6


def _emptiest(fleet: Fleet, vs: list[Vehicle], among: list[str] | None = None) -> str:
    """The station (of ``among``) with the most berths no vehicle holds or is bound for."""
    held = {name: 0 for name in fleet.stations}
    for v in vs:
        if v.station is not None:
            held[v.station] += 1
    names = among or list(fleet.stations)
    return max(names, key=lambda n: fleet.stations[n].berths - held[n])


def _arrive(
    fleet: Fleet,
    vs: list[Vehicle],
    i: int,
    demand: list[Trip],
    waiting: dict[str, list[int]],
    t: float,
) -> None:
    """A vehicle standing in its station's platform: unload, board, or park."""
    me = vs[i]
    if me.target is None or me.v > 0.0 or me.dwell_until > t or me.station is None:
        return
    if not _in_platform(fleet, me):
        return
    st = fleet.stations[me.station]
    if me.trip is None:
        me.target, me.idle, me.to_go_m = None, True, math.inf
        return
    trip = demand[me.trip]
    if not me.carrying and trip.origin == me.station:
        trip.pickup_s = t
        waiting[me.station].remove(me.trip)
        me.carrying = True
        me.dwell_until = t + st.dwell_s
        _send(fleet, me, trip.destination)
        return
    if me.carrying and trip.destination == me.station:
        trip.dropoff_s = t
        fleet.on_plan += me.plan is not None
        me.dwell_until = t + st.dwell_s
        me.trip, me.carrying, me.idle, me.target = None, False, True, None
        me.to_go_m = math.inf


def random_trips(
    net: Network, per_hour: float, duration_s: float, seed: int
) -> list[tuple[str, str, float]]:
    """Trips at ``per_hour`` (Poisson), origin and destination uniform over the stations."""
    names = list(net.stations)
    if len(names) < 2:
        raise InputError("random trips need two stations or more", net.source, "station")
    rng = np.random.default_rng(seed)
    out, t = [], 0.0
    while per_hour > 0:
        t += float(rng.exponential(3600.0 / per_hour))
        if t >= duration_s:
            break
        o, d = rng.choice(len(names), 2, replace=False)
        out.append((names[int(o)], names[int(d)], t))
    return out


def read_demand(path: Any, net: Network) -> list[tuple[str, str, float]]:
    """A demand table: ``origin,destination,time_s`` rows (a header line first)."""
    import csv
    from pathlib import Path

    from atn_viz.io.fields import read_input_text

    source = str(path)
    text = read_input_text(Path(path))
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip() for c in rows[0]] != ["origin", "destination", "time_s"]:
        raise InputError("the first line must be: origin,destination,time_s", source, "row 1")
    out = []
    for k, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 3:
            raise InputError(f"expected 3 columns, got {len(row)}", source, f"row {k}")
        o, d, ts = (c.strip() for c in row)
        for name in (o, d):
            if name not in net.stations:
                raise InputError(f"no station named {name[:60]!r}", source, f"row {k}")
        if o == d:
            raise InputError("origin and destination are the same station", source, f"row {k}")
        try:
            when = float(ts)
        except ValueError:
            raise InputError(f"time_s is not a number: {ts[:40]!r}", source, f"row {k}") from None
        if not (math.isfinite(when) and when >= 0.0):
            raise InputError(f"time_s must be ≥ 0, got {ts[:40]!r}", source, f"row {k}")
        out.append((o, d, when))
    return out


#: ``operate --csv`` columns
TRIP_COLUMNS = (
    "origin",
    "destination",
    "request_s",
    "pickup_s",
    "dropoff_s",
    "vehicle",
    "wait_s",
    "ride_s",
    "unobstructed_s",
    *TRIP_INDICES,
)


def write_trips_csv(rows: list[dict[str, Any]], path: Any) -> None:
    """One row per requested trip (empty cells where it was not picked up or set down)."""
    import csv
    from pathlib import Path

    with Path(path).open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(TRIP_COLUMNS)
        for r in rows:
            w.writerow(
                [
                    "" if r[k] is None else (f"{r[k]:.3f}" if isinstance(r[k], float) else r[k])
                    for k in TRIP_COLUMNS
                ]
            )
