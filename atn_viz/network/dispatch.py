"""Dispatch policies (docs/network.md, "Dispatch"): who serves each waiting passenger and
where the empty vehicles go. Each is a small object behind one interface
(:class:`Policy`), chosen by name (``operate --dispatch NAME``, :data:`POLICIES`).

Every policy (the two here, ``sv`` in :mod:`atn_viz.network.sampling_voting`) assigns by
*planned arrival time*: a waiting passenger gets the free
vehicle that would stand at its station's berth soonest (at the links' speed envelopes,
after any dwell it is in), and the assignment is revisited every step: a vehicle that
becomes free and would arrive :data:`REVISIT_GAIN_S` sooner than the one on its way takes
the passenger over (the other becomes free again). They differ in the empty vehicles:

- ``nearest`` is reactive: a vehicle that sets down parks at that berth; it moves only when
  called, when a working vehicle needs its berth, or (not at a berth) to the station with
  a free berth it reaches soonest.
- ``dtp`` adds a proactive redistribution, the *dynamic transportation problem* of the PRT
  literature (Lees-Miller & Wilson, "Proactive empty vehicle redistribution for personal
  rapid transit and taxis", Transportation Planning and Technology 35(1), 2012; after
  Andréasson's surplus/deficit): every :data:`REDISTRIBUTE_S` each station's target stock
  is the requests it can expect over :data:`HORIZON_S` (its rate so far) and its waiting
  passengers, up to its berths; free vehicles beyond a station's target are matched to the
  stations short of theirs at the least total planned arrival time (an assignment problem,
  scipy's ``linear_sum_assignment``: the transportation problem's integral optimum).
- ``sv``: Sampling and Voting (the same paper), :mod:`atn_viz.network.sampling_voting`.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from atn_viz.errors import InputError
from atn_viz.network.fleet import Fleet, Trip, Vehicle, stands_ready
from atn_viz.network.stations import in_platform, parked, send, stored

#: a free vehicle takes over a passenger if it would arrive this much sooner, s
REVISIT_GAIN_S = 5.0
#: ``dtp``: how often the empty vehicles are redistributed, s
REDISTRIBUTE_S = 10.0
#: ``dtp``: the demand a station's stock is kept for, s
HORIZON_S = 240.0


class State:
    """What a policy sees and changes: the fleet, its vehicles, the trips and who waits."""

    def __init__(
        self, fleet: Fleet, vs: list[Vehicle], demand: list[Trip], waiting: dict[str, list[int]]
    ):
        self.fleet, self.vs, self.demand, self.waiting = fleet, vs, demand, waiting
        #: requests so far at each station
        self.requested = {name: 0 for name in fleet.stations}

    def free(self, t: float) -> list[int]:
        """Vehicles serving no trip (parked, circulating or moving empty)."""
        return [i for i, v in enumerate(self.vs) if v.trip is None and v.next_trip is None]

    def inbound(self) -> list[int]:
        """Carrying vehicles with no trip booked after theirs."""
        return [i for i, v in enumerate(self.vs) if v.carrying and v.next_trip is None]

    def ready_s(self, i: int, station: int, t: float) -> float:
        """When vehicle ``i`` could take a passenger at station number ``station``, s from
        ``t``: a free one its planned arrival (:meth:`Fleet.arrival_s`), a carrying one at
        its own destination only, once it has set down there."""
        me, fleet = self.vs[i], self.fleet
        if not me.carrying:
            return fleet.arrival_s(me, station, t)
        assert me.trip is not None
        name = fleet.station_names[station]
        if self.demand[me.trip].destination != name:
            return math.inf
        return fleet.arrival_s(me, station, t) + fleet.stations[name].dwell_s

    def book(self, i: int, k: int) -> None:
        """Carrying vehicle ``i`` takes trip ``k`` once it has set down (its destination is
        ``k``'s origin)."""
        self.demand[k].vehicle = i
        self.vs[i].next_trip = k

    def take_up_bookings(self) -> list[int]:
        """A vehicle that has set down where its booked passenger waits serves it; returns
        the free vehicles after (:meth:`free`'s, in the same pass)."""
        free = []
        for i, me in enumerate(self.vs):
            if me.trip is None:
                if me.next_trip is None:
                    free.append(i)
                else:  # (taking it up changes this vehicle alone)
                    k, me.next_trip = me.next_trip, None
                    self.assign(i, k, self.demand[k].origin)
        return free

    def assign(self, i: int, k: int, st: str) -> None:
        me = self.vs[i]
        self.demand[k].vehicle = i
        me.trip, me.idle, me.carrying = k, False, False
        if not (in_platform(self.fleet, me) and me.station == st):
            send(self.fleet, me, st)
        else:
            me.target = (me.route[0], me.x)
            me.to_go_m = 0.0

    def release(self, i: int) -> None:
        """Vehicle ``i`` is no longer on its way to a pickup (another took it over): it
        goes on to that station, free (a carrying one: its booking goes)."""
        me = self.vs[i]
        if me.next_trip is not None:
            self.demand[me.next_trip].vehicle = None
            me.next_trip = None
            return
        if me.trip is not None:
            self.demand[me.trip].vehicle = None
        me.trip, me.idle = None, True


class Policy(Protocol):
    name: str

    def step(self, state: State, t: float) -> None:
        """Assign waiting passengers and move empty vehicles, at time ``t``."""


class Nearest:
    """By planned arrival time, revisited every step; empty vehicles move when needed."""

    name = "nearest"

    def __init__(self) -> None:
        self._free: set[int] = set()
        #: the candidates of the last revisit standing ready (:func:`stands_ready`), as
        #: ``(number, link, x)``, and the soonest of them at each station asked for (kept
        #: while the same ones stand where they stood: their arrivals are functions of that)
        self._standing: tuple[tuple[int, int, float], ...] = ()
        self._standing_soonest: dict[int, tuple[float, int]] = {}
        #: each station's number by name, and the fleet they and the kept soonest are of
        self._numbers_of: Fleet | None = None
        self._numbers: dict[str, int] = {}

    def step(self, state: State, t: float) -> None:
        fleet, vs = state.fleet, state.vs
        ordered = state.take_up_bookings()
        free = set(ordered)
        placed: dict[int, bool] = {}  # whether each one asked stands in its platform
        if any(
            state.demand[k].vehicle is not None for queue in state.waiting.values() for k in queue
        ):  # (revisit has nobody to take over otherwise)
            # those that came free, and those standing in a platform (one that parks beside
            # a passenger booked on a vehicle still on its way takes them over)
            before = self._free
            newly = []
            for i in ordered:
                if i not in before:
                    newly.append(i)
                elif vs[i].v == 0.0:
                    placed[i] = here = in_platform(fleet, vs[i])
                    if here:
                        newly.append(i)
            self.revisit(state, t, newly, free)
        self.match(state, t, free)
        # revisit and match keep ``free`` as it is (the vehicles they give a passenger leave
        # it, those that lose theirs join it): :meth:`State.free` now
        self._free = free
        # an idle vehicle not at a berth (nor in a siding's queue) goes to park, in the
        # fleet's order: a parked one was free before revisit and match, and they left it
        # as it was (where it stands too)
        for i in ordered:
            me = vs[i]
            if parked(me) and me.dwell_until <= t:
                here = placed[i] if i in placed else in_platform(fleet, me)
                if not (here or stored(fleet, me)):
                    send(fleet, me, nearest_berth(fleet, vs, me, t))

    def match(self, state: State, t: float, free: set[int]) -> None:
        """The waiting passengers no vehicle serves yet (each station's in the order they
        came) and the vehicles that could serve them, paired soonest first: the free ones
        by planned arrival, and those carrying a passenger to that station once they have
        set down (:meth:`State.ready_s`; a passenger a vehicle sets down beside is served
        by it rather than by one sent empty from further)."""
        fleet = state.fleet
        pending = {
            st: [k for k in queue if state.demand[k].vehicle is None]
            for st, queue in state.waiting.items()
        }
        pending = {st: ks for st, ks in pending.items() if ks}
        if not pending:
            return
        inbound = set(state.inbound())
        can = free | inbound
        if not can:
            return
        at = {st: fleet.station_names.index(st) for st in pending}
        pairs = [(fleet.arrival_s(state.vs[i], at[st], t), i, st) for st in pending for i in free]
        for i in inbound:  # at its own destination only
            trip = state.vs[i].trip
            st = state.demand[trip].destination if trip is not None else None
            if st in pending:
                pairs.append((state.ready_s(i, at[st], t), i, st))
        pairs.sort()
        for when, i, st in pairs:
            if i in can and pending[st] and math.isfinite(when):
                k = pending[st].pop(0)
                if i in inbound:
                    state.book(i, k)
                else:
                    state.assign(i, k, st)
                    free.discard(i)
                can.discard(i)

    def revisit(self, state: State, t: float, newly: list[int], free: set[int]) -> None:
        """A vehicle that came free (``newly``, in the fleet's order) takes over a passenger
        whose vehicle, still on its way (empty, or carrying another to that station), would
        be ready :data:`REVISIT_GAIN_S` later."""
        if not newly:
            return
        fleet, vs, demand = state.fleet, state.vs, state.demand
        cand = [i for i in newly if i in free]
        # the candidate soonest at each station, until a take-over changes the candidates:
        # of those standing ready, kept from the last step while they stand where they stood
        ready: list[tuple[int, int, float]] = []
        others: list[int] = []
        for i in cand:
            me = vs[i]
            if stands_ready(me, t):
                ready.append((i, me.route[0], me.x))
            else:
                others.append(i)
        standing = tuple(ready)
        if self._numbers_of is not fleet:  # (a policy made again for another fleet)
            self._numbers_of, self._standing = fleet, ()
            self._numbers = {name: k for k, name in enumerate(fleet.station_names)}
        if standing != self._standing:
            self._standing, self._standing_soonest = standing, {}
        kept = self._standing_soonest
        soonest: dict[int, tuple[float, int]] = {}
        taken = False  # over by one of the candidates: the rest are asked afresh
        for st, queue in state.waiting.items():
            if not queue:
                continue
            k_st = self._numbers[st]
            for k in queue:
                trip = demand[k]
                if trip.vehicle is None:
                    continue
                if not cand:
                    return
                if k_st not in soonest:
                    if taken:
                        found = min((fleet.arrival_s(vs[i], k_st, t), i) for i in cand)
                    else:
                        if k_st not in kept and standing:
                            kept[k_st] = min(
                                (fleet.arrival_s(vs[i], k_st, t), i) for i, _, _ in standing
                            )
                        if others:
                            found = min((fleet.arrival_s(vs[i], k_st, t), i) for i in others)
                            if standing:
                                found = min(kept[k_st], found)
                        else:
                            found = kept[k_st]
                    soonest[k_st] = found
                when, best = soonest[k_st]
                if when < state.ready_s(trip.vehicle, k_st, t) - REVISIT_GAIN_S:
                    old = trip.vehicle
                    booked = vs[old].next_trip == k
                    state.release(old)
                    state.assign(best, k, st)
                    free.discard(best)
                    if not booked:
                        free.add(old)
                    cand = [i for i in newly if i in free]
                    soonest.clear()
                    taken = True

    def park_elsewhere(self, state: State, me: Vehicle) -> None:
        """A parked vehicle that must leave its berth (a working one needs it)."""
        others = [n for n in state.fleet.stations if n != me.station]
        if others:
            send(state.fleet, me, nearest_berth(state.fleet, state.vs, me, 0.0, others))


class TransportationProblem(Nearest):
    """:class:`Nearest`, and every :data:`REDISTRIBUTE_S` the empty vehicles matched to the
    stations short of their expected demand (the dynamic transportation problem)."""

    name = "dtp"

    def __init__(self) -> None:
        super().__init__()
        self._next_s = 0.0

    def step(self, state: State, t: float) -> None:
        super().step(state, t)
        if t >= self._next_s:
            self._next_s = t + REDISTRIBUTE_S
            self.redistribute(state, t)

    def targets(self, state: State, t: float) -> dict[str, int]:
        """Each station's stock: the requests expected over the horizon and those waiting
        unserved, up to its berths."""
        fleet = state.fleet
        total = sum(state.requested.values())
        n = len(fleet.stations)
        out = {}
        for name, st in fleet.stations.items():
            # the rate so far, with one request spread evenly as the prior
            rate = (state.requested[name] + 1.0 / n) / max(t, 60.0)
            unserved = sum(1 for k in state.waiting[name] if state.demand[k].vehicle is None)
            want = math.ceil(rate * HORIZON_S - 1e-9) + unserved if total else 1
            out[name] = min(want, len(fleet.berths_m(st)))
        return out

    def redistribute(self, state: State, t: float) -> None:
        from scipy.optimize import linear_sum_assignment

        fleet, vs = state.fleet, state.vs
        target = self.targets(state, t)
        at: dict[str, list[int]] = {name: [] for name in fleet.stations}
        loose: list[int] = []
        for i in state.free(t):
            me = vs[i]
            if me.station is not None:
                at[me.station].append(i)
            else:
                loose.append(i)
        spare = list(loose)
        short: list[int] = []
        for k, name in enumerate(fleet.station_names):
            have = at[name]
            if len(have) > target[name]:  # the ones furthest from the berths go
                have.sort(key=lambda i: fleet.arrival_s(vs[i], k, t))
                spare += have[target[name] :]
            short += [k] * max(target[name] - len(have), 0)
        if not spare or not short:
            return
        cost = np.array([[fleet.arrival_s(vs[i], k, t) for k in short] for i in spare])
        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows, cols, strict=True):
            me = vs[spare[r]]
            name = fleet.station_names[short[c]]
            if me.station != name and me.dwell_until <= t:
                send(fleet, me, name)


def free_berths(fleet: Fleet, vs: list[Vehicle]) -> dict[str, int]:
    """Each station's berths that no vehicle holds or is bound for."""
    held = {name: 0 for name in fleet.stations}
    for v in vs:
        if v.station is not None:
            held[v.station] += 1
    return {name: len(fleet.berths_m(st)) - held[name] for name, st in fleet.stations.items()}


def nearest_berth(
    fleet: Fleet, vs: list[Vehicle], me: Vehicle, t: float, among: list[str] | None = None
) -> str:
    """Where a free vehicle goes to park: the station (of ``among``) with a free berth it
    would reach soonest (:func:`free_berths`; the one with the most when none has one). Before,
    the one with the most free berths, wherever it was: a vehicle pushed off a berth rode
    past the next station with room to one a lap away."""
    names = among or list(fleet.stations)
    room = free_berths(fleet, vs)
    if not any(room[n] > 0 for n in names):
        return max(names, key=lambda n: room[n])
    return min(
        (n for n in names if room[n] > 0),
        key=lambda n: fleet.arrival_s(me, fleet.station_names.index(n), t),
    )


#: the dispatch policies by name (``operate --dispatch NAME``): where each one's class is
#: (``module:Class``; a policy of its own file is imported only when chosen)
POLICIES: dict[str, str] = {
    "nearest": "atn_viz.network.dispatch:Nearest",
    "dtp": "atn_viz.network.dispatch:TransportationProblem",
    "sv": "atn_viz.network.sampling_voting:SamplingVoting",
}


def policy(name: str) -> Nearest:
    """The policy called ``name``; an unknown name is the input error naming ``--dispatch``."""
    import importlib

    if name not in POLICIES:
        raise InputError(
            f"no dispatch policy {name[:40]!r} (one of {', '.join(POLICIES)})", key="--dispatch"
        )
    module, cls = POLICIES[name].split(":")
    made: Nearest = getattr(importlib.import_module(module), cls)()
    return made
