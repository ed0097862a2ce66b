"""Merge control (docs/network.md, "Merges"): slots granted upstream on the gap a vehicle
will keep, a zipper between the branches by planned arrival, the gaps made by the
following law before the merge zone, and the merge metrics (delay against the plan, stops).

Each merge keeps an *order*: the vehicles that hold a slot, first to pass first. A vehicle
asks for its slot from :data:`RESERVE_AHEAD_M` before the merge zone. It is granted once

- its own leader on its branch holds one (or has passed, or goes elsewhere);
- no vehicle at the front of the other branch that also asks would reach the merge first
  (:func:`arrival_s`: at its speed, or the envelope's, whichever is higher); and
- the comfortable following law (:mod:`atn_viz.network.motion`) can keep the headway to
  the last vehicle in the order from where it is, within the jerk and service braking
  limits: the gap it will keep.

A vehicle with a slot follows the one before it in the order as a leader (the law opens
the gap upstream, by speed); one without is held by a stop line at the start of the merge
zone. Every pair through the merge keeps the brick-wall gap (the motion loop caps it), so
the smallest gap ratio stays ≥ 1.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from atn_viz.network import motion
from atn_viz.network.fleet import DT_S, Fleet, Vehicle
from atn_viz.network.plans import RoutePlan

#: a vehicle asks for its merge slot from this far before the merge zone, m
RESERVE_AHEAD_M = 200.0
#: a vehicle refused a slot asks again this much later, s
RETRY_S = 0.5
#: the share of its time to the merge zone a vehicle may lose easing off for a slot
EASE_SHARE = 0.2
#: two slots are the time headway at line speed and this much more apart, s
SLOT_SPARE_S = 0.5
#: a vehicle that has asked this long goes before the other branch's later vehicles, which
#: make its gap by slowing (before, a siding's vehicle at its stop line could wait for ever
#: behind a main line that always had one sooner: 200 s and more on the 20-station
#: network), s
STARVED_S = 10.0


def _plan_time(plan: RoutePlan, d: float) -> float:
    return float(np.interp(d, plan.step_m * np.arange(len(plan.t_at_d)), plan.t_at_d))


class MergeControl:
    """Every merge's order, requests and metrics."""

    def __init__(self, fleet: Fleet):
        op = fleet.op
        self.fleet = fleet
        #: the merge zone: the braking distance from line speed plus four vehicle spacings
        self.zone_m = op.line_speed_mps**2 / (2 * op.decel_mps2) + 4 * (
            op.vehicle_length_m + op.headway_margin_m
        )
        self.order: dict[int, list[int]] = {m: [] for m in fleet.merges}
        #: each merge's vehicles that asked: when, and where they were on their plan
        self.requests: dict[int, dict[int, tuple[float, RoutePlan | None, float, float, int]]] = {
            m: {} for m in fleet.merges
        }
        self.delays: dict[int, list[float]] = {m: [] for m in fleet.merges}
        self.stops: dict[int, int] = {m: 0 for m in fleet.merges}
        self.now_s = 0.0
        #: when a vehicle refused a slot asks again; each vehicle's first merge, by route
        self._retry: dict[int, float] = {}
        self._next: dict[int, Any] = {}
        self._ins = {m: {fleet.index[n] for n in node.ins} for m, node in fleet.merges.items()}
        self._reach_m = self.zone_m + RESERVE_AHEAD_M  # where a vehicle asks from

    # -- where a vehicle is relative to a merge -----------------------------------------
    def next_merge(self, me: Vehicle) -> tuple[int, int, float] | None:
        """The next merge on the vehicle's way before its stop: (merge, in-link, distance to
        it), within the request range (where on its route that is: kept per route)."""
        found = self._next.get(me.index)
        if found is None or found[0] != me.route_rev or found[1] != len(me.route):
            found = self._next[me.index] = (me.route_rev, len(me.route), self._first_merge(me))
        first = found[2]
        if first is None:
            return None
        d = first[2] - me.x
        return (first[0], first[1], d) if d <= self._reach_m else None

    def _first_merge(self, me: Vehicle) -> tuple[int, int, float] | None:
        fleet = self.fleet
        at = 0.0
        last = len(me.route) - 1
        for k, lk in enumerate(me.route):
            at += fleet.length_m[lk]
            m = fleet.merge_of_link.get(lk)
            if m is not None and not (k == last and me.target is not None and me.target[0] == lk):
                return m, lk, float(at)
        return None

    def distance_to_merge(self, me: Vehicle, m: int) -> float:
        """Distance from the vehicle to merge ``m`` (negative once past it: on the out-link)."""
        found = self._where(me, m)
        return -me.x if found is None else found[0]

    def _where(self, me: Vehicle, m: int) -> tuple[float, int] | None:
        """Distance from the vehicle to merge ``m`` along its route and the in-link it comes
        by (``None``: no in-link of it on the route)."""
        ins, length = self._ins[m], self.fleet.length_m
        d = -me.x
        for lk in me.route:
            d += length[lk]
            if lk in ins:
                return d, lk
        return None

    def arrival_s(self, me: Vehicle, d: float, lk: int) -> float:
        """When it would reach the merge ``d`` ahead unhindered, s from now: the later of
        the ride at the envelope and of speeding up at ``max_accel`` to line speed (a
        vehicle standing in a siding), after any dwell it is in."""
        fleet, op = self.fleet, self.fleet.op
        along = fleet.time_to(me.route[0], me.x)
        if me.route[0] != lk:
            times = fleet.time_along_s
            for r in me.route[1:]:
                along += times[r][-1]
                if r == lk:
                    break
        v, top, acc = me.v, op.line_speed_mps, op.accel_mps2
        speeding = max(top * top - v * v, 0.0) / (2 * acc)
        if d <= speeding:
            kin = (math.sqrt(v * v + 2 * acc * max(d, 0.0)) - v) / acc
        else:
            kin = (top - v) / acc + (d - speeding) / top
        if v < top - 0.5:
            kin += acc / op.jerk_mps3 / 2  # the jerk-limited start of its acceleration
        return max(along, kin) + max(me.dwell_until - self.now_s, 0.0)

    def slack_s(self, me: Vehicle, d: float) -> float:
        """How much later than unhindered a vehicle can reach the merge by easing off before
        the zone (:data:`EASE_SHARE` of its time to the zone); a standing one can wait."""
        if me.v < 0.5:
            return math.inf
        return EASE_SHARE * max(d - self.zone_m, 0.0) / max(me.v, 1.0)

    # -- each step ----------------------------------------------------------------------
    def tidy(self, vs: list[Vehicle]) -> None:
        """Drop from the orders the vehicles that gave their slots up (a change of route)."""
        for m, order in self.order.items():
            if any(m not in vs[i].reserved for i in order):
                self.order[m] = [i for i in order if m in vs[i].reserved]
        for m, asked in self.requests.items():
            for i in list(asked):
                found = self._where(vs[i], m)
                if found is None or found[0] <= 0:  # no longer on its way, or past it
                    del asked[i]

    def gap(self, vs: list[Vehicle], i: int, t: float) -> tuple[str, float, int, int]:
        """What the next merge asks of vehicle ``i``: ``("vehicle", gap, leader, merge)`` to
        the one before it in the order, ``("line", distance, -1, merge)`` to the zone's stop
        line, or ``("none", inf, -1, -1)``."""
        me = vs[i]
        found = self.next_merge(me)
        if found is None:
            return "none", math.inf, -1, -1
        m, lk, d = found
        if m not in me.reserved:
            if d > self.zone_m + RESERVE_AHEAD_M:
                return "none", math.inf, -1, -1
            if i not in self.requests[m]:
                self.requests[m][i] = (t, me.plan, me.ran_m, d, lk)
            pos = None
            if self._retry.get(i, -math.inf) <= t:
                pos = self._may_reserve(vs, i, m, lk, d)
                if pos is None:
                    self._retry[i] = t + RETRY_S
            if pos is None:
                if me.v <= 0.0:  # standing (at its berth): it waits there for its slot
                    return "line", 0.0, -1, m
                return "line", max(d - self.zone_m, 0.0), -1, m
            self._retry.pop(i, None)
            me.reserved[m] = pos
            self.order[m].insert(pos, i)
        order = self.order[m]
        pos = order.index(i)
        if pos == 0:
            return "none", math.inf, -1, m
        j = order[pos - 1]
        return (
            "vehicle",
            d - self.distance_to_merge(vs[j], m) - self.fleet.op.vehicle_length_m,
            j,
            m,
        )

    def _front(self, vs: list[Vehicle], i: int, m: int) -> bool:
        """Whether no vehicle without a slot at merge ``m`` is between vehicle ``i`` and it."""
        j = vs[i].leader
        if j < 0 or m in vs[j].reserved:
            return True
        found = self._where(vs[j], m)
        return found is None or found[0] <= 0  # not on its way, or past it

    def _may_reserve(self, vs: list[Vehicle], i: int, m: int, lk: int, d: float) -> int | None:
        """Where in merge ``m``'s order vehicle ``i`` may take its slot (``None``: not yet):
        after those that reach the merge sooner (its own branch's vehicles ahead always),
        where the one before it and the one after it are a time headway apart from it, or
        can be by easing off upstream (:meth:`slack_s`), and where no one brakes at once.
        One that has asked for :data:`STARVED_S` waits no more for the other branch's
        vehicles that would come sooner, nor for the one after it to be able to ease off
        within its slack: that one slows for it, within the jerk and service limits."""
        me = vs[i]
        if not self._front(vs, i, m):
            return None  # its own leader, still before the merge, reserves first
        mine = self.arrival_s(me, d, lk)
        starved = self.now_s - self.requests[m][i][0] >= STARVED_S
        for k in self.requests[m]:  # the zipper: the other branch first, if it is sooner
            if starved:
                break
            if k == i or m in vs[k].reserved:
                continue
            found = self._where(vs[k], m)
            if found is None or found[1] == lk or not self._front(vs, k, m):
                continue
            theirs = self.arrival_s(vs[k], *found)
            if theirs < mine or (theirs == mine and k < i):
                return None
        order = self.order[m]
        where = [self._where(vs[j], m) for j in order]
        dist = [-vs[j].x if w is None else w[0] for j, w in zip(order, where, strict=True)]
        side = [-1 if w is None else w[1] for w in where]
        when = [self.arrival_s(vs[j], dj, sj) for j, dj, sj in zip(order, dist, side, strict=True)]
        pos = sum(1 for w in when if w <= mine)
        mine_ahead = [k for k in range(len(order)) if side[k] == lk and dist[k] < d]
        if mine_ahead:
            pos = max(pos, mine_ahead[-1] + 1)
        behind = [k for k in range(pos) if side[k] == lk and dist[k] > d]
        if behind:  # one of its own branch behind it holds a slot (it got it while this one
            pos = behind[0]  # was parked, or elsewhere): this one goes before it, as it must
        op = self.fleet.op
        L = op.vehicle_length_m
        headway = (
            motion.HEADWAY_FACTOR
            * (op.line_speed_mps**2 / (2 * op.emergency_decel_mps2) + op.headway_margin_m)
            + L
        ) / op.line_speed_mps + SLOT_SPARE_S
        if pos > 0:
            k = pos - 1
            if when[k] + headway - mine > self.slack_s(me, d):
                return None
            if not keeps_headway(self.fleet, me, vs[order[k]], d - dist[k] - L):
                return None
        if pos < len(order):  # and the one that will follow it
            j = order[pos]
            if mine + headway - when[pos] > self.slack_s(vs[j], dist[pos]) and not starved:
                return None  # (one that has waited long enough: the next slows for it)
            if not keeps_headway(self.fleet, vs[j], me, dist[pos] - d - L):
                return None
        return pos

    def passed(self, vs: list[Vehicle], i: int, m: int, t: float) -> None:
        """Vehicle ``i`` has left merge ``m``'s in-link at ``t``: its slot goes, and its
        delay, from its first request against its unobstructed plan, is kept."""
        me = vs[i]
        if m in me.reserved:
            del me.reserved[m]
            if i in self.order[m]:
                self.order[m].remove(i)
        asked = self.requests[m].pop(i, None)
        if asked is None:
            return
        t0, plan, ran0, d0, lk = asked
        if plan is not None and plan is me.plan:
            alone = _plan_time(plan, me.ran_m) - _plan_time(plan, ran0)
        else:
            alone = d0 / max(self.fleet.v_env(lk, self.fleet.length[lk] - 1e-9), 1.0)
        self.delays[m].append(max(0.0, t - t0 - alone))


def keeps_headway(fleet: Fleet, me: Vehicle, leader: Vehicle, gap: float) -> bool:
    """Whether the comfortable following law can keep the headway to ``leader`` at ``gap``
    from where the vehicle is, braking no harder than the jerk and service rate allow."""
    op = fleet.op
    brick_wall = me.v * me.v / (2 * op.emergency_decel_mps2) + op.headway_margin_m
    if gap < motion.HEADWAY_FACTOR * brick_wall:
        return False  # not the headway now (the brick-wall cap would brake for it)
    lo = max(me.a - op.jerk_mps3 * DT_S, -op.decel_mps2)
    gaps = np.array([gap])
    return motion._keeps(
        lo,
        me.a,
        me.v,
        DT_S,
        op.decel_mps2,
        op.jerk_mps3,
        op.emergency_decel_mps2,
        op.headway_margin_m,
        math.inf,
        gaps,
        np.array([leader.v]),
        # a leader standing ready to leave is about to speed up
        np.array([leader.a if leader.v > 0.0 else op.accel_mps2]),
        True,
    )
