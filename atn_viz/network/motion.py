"""The fleet's motion loop: every vehicle's step at once (docs/network.md, "The motion loop").

One call of :func:`fleet_step` takes the fleet's numbers for a step (a :class:`FleetArrays`:
positions, speeds, routes, plans, and the merge gaps and stop lines the policies worked
out) and, for every vehicle that moves, finds its leader along its route
(:func:`leader_of`, the one leader search), the acceleration its plan (or envelope) asks
for, holds it to the comfortable following law (jerk-limited, :func:`comfortable_accel`)
and caps it by the brick-wall gap, then moves it. The functions here are plain Python (the
reference engine runs them so); :func:`compiled_step` is the same code compiled by numba
the way the simulator's shared equations are (atn_viz/jit.py), and both give the same run
to the last bit (tests/test_operate.py).

The comfortable following law. A step's acceleration ``a'`` may differ from the last one by
at most ``max_jerk · dt`` and lie in ``[−max_decel, max_accel]``; of those, the vehicle takes
the largest (at most what its plan asks) after which, for every leader (the one ahead on
its route and, at a merge, the one before it in the merge's order) and every stop ahead,

- it can still stop behind where the leader would stop, both braking jerk-limited at the
  service rate (:func:`stop_distance`), with :data:`STOP_GAP_M` beyond the margin to spare;
- once it has matched the leader's speed, jerk-limited (:func:`closing_distance`), the gap
  left is at least :data:`HEADWAY_FACTOR` × the brick-wall gap at its present speed. At line
  speed that is the time headway it follows at (the gap closes while it matches, and the
  brick-wall gap only shrinks as it slows, so the brick-wall gap holds all the way);
- it can stop, jerk-limited at the service rate, at its stop (a berth) or a merge's stop
  line.

Only where none of these can be kept within the jerk limit does it brake harder (then at
once, up to the service rate), and the brick-wall cap below all of it brakes up to the
emergency rate: ``emergency_brakings`` counts every vehicle step below ``−max_decel``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from atn_viz.network.plans import END_M, END_STEP_M, TABLE_DT_S, RoutePlan

Array = NDArray[np.float64]
Ints = NDArray[np.int64]
Bools = NDArray[np.bool_]
#: the entries of a plan's time tables at each rest
N_ENDS = round(END_M / END_STEP_M) + 1
#: following at line speed, the gap a vehicle keeps over the brick-wall gap
HEADWAY_FACTOR = 1.1
#: a vehicle stops this far beyond the headway margin behind a standing leader, m (so that
#: vehicles queue one berth spacing apart: vehicle length + margin + this)
STOP_GAP_M = 0.5
#: slack for the step's discretisation in the comfortable law's distances, m
SLACK_M = 0.05
#: a vehicle that comes to rest this near short of its stop's mark is at it, m (its stops
#: are planned up to 2·SLACK_M short: the step's constant jerk follows a jerk-limited stop
#: only so near)
SNAP_M = 3 * SLACK_M
#: a vehicle that will come to rest this far past its stop's mark runs on to rest, and is
#: then at it (with none close behind), m: the last millimetres of a stop that switched its
#: jerk within a step (further, it is stopped at its mark at once: a jolt)
SNAP_BACK_M = 0.01
#: a vehicle comes to rest within a step braking at most this share of a step's jerk
STAND_JOLT = 0.1
#: how many steps ahead the law looks for the brick-wall gap while braking
LOOK_STEPS = 10
#: bisection steps of the comfortable law (of a range of at most 2·jerk·dt)
BISECTIONS = 12


class FleetArrays(NamedTuple):
    """One step's numbers for :func:`fleet_step`, one entry per vehicle (``routes``: one row
    of link indices per vehicle, the first the link it is on)."""

    moving: Bools
    x_m: Array  # along its current link (updated)
    v_mps: Array  # (updated)
    a_mps2: Array  # the acceleration of its last step (updated)
    ran_m: Array  # run on its plan (updated)
    behind_m: Array  # how far behind its plan's start it started
    to_go_m: Array  # along its route to its stop (updated)
    plan: Ints  # its plan's number in the plan tables (−1: the envelope)
    target_x_m: Array  # where on its stop's link it stops
    stops_here: Bools  # its stop is on the link it is on
    routes: Ints
    route_len: Ints
    line_m: Array  # a merge zone's stop line ahead (inf: none)
    virtual_gap_m: Array  # the gap to the one before it in a merge's order (inf: none)
    virtual_leader: Ints  # that vehicle (−1: none)
    leader: Ints  # the vehicle ahead on its route (−1: none; written)
    gap_m: Array  # the gap to it (inf: none; written)


class TrackArrays(NamedTuple):
    """The links: lengths and speed envelopes (every ``envelope_step_m``), packed."""

    length_m: Array
    env_mps: Array
    env_at: Ints
    env_n: Ints


class PlanTables(NamedTuple):
    """The route plans a fleet rides, packed (:class:`PlanStore`)."""

    meta: Array
    t_at_d: Array
    v_at_t: Array
    ends: Array


class Packed:
    """Arrays that grow: each added item's values go at the end, its offset is kept."""

    def __init__(self) -> None:
        self.data = np.zeros(1024)
        self.used = 0

    def add(self, values: Array) -> int:
        n = len(values)
        while self.used + n > len(self.data):
            self.data = np.concatenate([self.data, np.zeros(len(self.data))])
        at = self.used
        self.data[at : at + n] = values
        self.used += n
        return at


class PlanStore:
    """The route plans a fleet rides, packed for the kernel (a plan's number by identity)."""

    def __init__(self) -> None:
        self.number: dict[int, int] = {}
        self.plans: list[RoutePlan] = []  # kept alive: their identities stay theirs
        self.t_at_d, self.v_at_t, self.ends = Packed(), Packed(), Packed()
        self.meta = np.zeros((16, 8))  # distance, step, offsets and lengths, per plan

    def of(self, plan: RoutePlan | None) -> int:
        if plan is None:
            return -1
        k = self.number.get(id(plan))
        if k is None:
            k = self.number[id(plan)] = len(self.plans)
            self.plans.append(plan)
            if k >= len(self.meta):
                self.meta = np.concatenate([self.meta, np.zeros_like(self.meta)])
            self.meta[k] = (
                plan.distance_m,
                plan.step_m,
                self.t_at_d.add(plan.t_at_d),
                len(plan.t_at_d),
                self.v_at_t.add(plan.v_at_t),
                len(plan.v_at_t),
                self.ends.add(plan.t_leaving),
                self.ends.add(plan.t_arriving),
            )
        return k

    def tables(self) -> PlanTables:
        return PlanTables(self.meta, self.t_at_d.data, self.v_at_t.data, self.ends.data)


def plan_table(data: Array, at: int, n: int, u: float) -> float:
    """Linear interpolation in the ``n`` values from ``data[at]``, at fractional index ``u``."""
    k = max(min(int(u), n - 2), 0)
    f = u - k
    return data[at + k] * (1.0 - f) + data[at + k + 1] * f


def plan_accel(
    meta: Array,
    t_at_d: Array,
    v_at_t: Array,
    ends: Array,
    p: int,
    ran: float,
    behind: float,
    v: float,
    a0: float,
    dt: float,
) -> float:
    """The acceleration to end the step at (:func:`ramp`) that follows plan ``p`` from
    where the plan passes the vehicle: the plan's acceleration one step on, corrected by
    what speed ``v`` (and its acceleration ``a0``) leave from the plan's speed there
    (``(v_p − v)/dt + (a_p − a0)/2``: any error gone within two steps, with no ringing),
    for a vehicle that has run ``ran`` from a start ``behind`` behind the plan's: the
    smaller of the plan at ``ran`` and at ``ran − behind`` (where the track is), where
    inside the plan; ``inf`` if neither is."""
    distance, step = meta[p, 0], meta[p, 1]
    n_ends = N_ENDS
    best = math.inf
    for which in range(2 if behind > 0.0 else 1):
        d = ran if which == 0 else ran - behind
        if d < 0.0 or d > distance:
            continue
        if d < END_M:
            t = plan_table(ends, int(meta[p, 6]), n_ends, d / END_STEP_M)
        elif d > distance - END_M:
            t = plan_table(ends, int(meta[p, 7]), n_ends, (d - (distance - END_M)) / END_STEP_M)
        else:
            t = plan_table(t_at_d, int(meta[p, 2]), int(meta[p, 3]), d / step)
        n = int(meta[p, 5])
        at = int(meta[p, 4])
        speed = _plan_speed(v_at_t, at, n, (t + dt) / TABLE_DT_S)
        h = 0.5 * dt / TABLE_DT_S  # the plan's acceleration there, over a step
        slope = (
            _plan_speed(v_at_t, at, n, (t + dt) / TABLE_DT_S + h)
            - _plan_speed(v_at_t, at, n, (t + dt) / TABLE_DT_S - h)
        ) / dt
        best = min(best, (speed - v) / dt + 0.5 * (slope - a0))
    return best


def _plan_speed(v_at_t: Array, at: int, n: int, u: float) -> float:
    """A plan's speed at fractional index ``u`` of its ``n`` speeds from ``v_at_t[at]``
    (0 beyond its end, its start's before it)."""
    if u <= 0.0:
        return v_at_t[at]
    k = int(u)
    if k >= n - 1:
        return 0.0
    f = u - k
    return v_at_t[at + k] * (1.0 - f) + v_at_t[at + k + 1] * f


def ramp(v: float, a0: float, a1: float, dt: float) -> tuple[float, float, float]:
    """A step whose acceleration ramps from ``a0`` to ``a1`` (a constant jerk): the speed
    at its end, the distance run, m, and the acceleration it ends at. A vehicle whose speed
    reaches 0 within the step stands from then on (speed 0, the distance to where it
    stopped, and the acceleration it had when it did: it stands smoothly if that is 0)."""
    j = (a1 - a0) / dt
    v1 = v + 0.5 * (a0 + a1) * dt
    # the first instant within the step its speed v + a0 τ + j τ²/2 reaches 0, if any
    tau = math.inf
    if v <= 0.0 and (a0 < 0.0 or (a0 == 0.0 and j <= 0.0)):
        tau = 0.0  # at rest, and not starting
    elif j == 0.0:
        if a0 < 0.0:
            tau = -v / a0
    else:
        disc = a0 * a0 - 2.0 * j * v
        if disc >= 0.0:
            # the roots of j τ²/2 + a0 τ + v without the difference that cancels (the
            # second from their product, 2v/j): as (−a0 ± r)/j, a jerk of 2e-16 made the
            # root −v/a0 of a moving vehicle 0, and it stood still at once
            q = -0.5 * (a0 + math.copysign(math.sqrt(disc), a0))
            first = 1e-12 if v <= 0.0 else 0.0  # (from rest: not the start itself)
            for root in (2.0 * q / j, v / q if q != 0.0 else math.inf):
                if first <= root < tau:
                    tau = root
    if tau < dt:
        return 0.0, v * tau + a0 * tau * tau / 2 + j * tau * tau * tau / 6, a0 + j * tau
    return max(v1, 0.0), v * dt + (2.0 * a0 + a1) * dt * dt / 6, a1


def approach_accel(v: float, a0: float, target: float, dt: float, jerk: float) -> float:
    """The acceleration to end the step at (:func:`ramp`) that brings speed ``v`` to
    ``target``: the error gone within two steps (as :func:`plan_accel`), and, speeding up,
    no more than lets it ease off to ``target`` at ``jerk`` without overshooting it."""
    base = (target - v) / dt - 0.5 * a0
    if base <= 0.0:
        return base
    # v' + a1²/(2 jerk) ≤ target with v' = v + (a0 + a1) dt/2
    q = dt * dt / 4 - 2 * (v + a0 * dt / 2 - target) / jerk
    if q < 0.0:
        return 0.0
    return min(base, jerk * (-dt / 2 + math.sqrt(q)))


def safe_accel(v: float, gap: float, dt: float, de: float, margin: float) -> float:
    """The largest ``a`` with ``gap − Δx ≥ v'²/(2 de) + margin`` after a step of ``dt``."""
    # gap − (v dt + a dt²/2) − (v + a dt)²/(2 de) − margin ≥ 0, a quadratic in a
    A = dt * dt / (2 * de)
    B = dt * dt / 2 + v * dt / de
    Cq = v * dt + v * v / (2 * de) + margin - gap
    disc = B * B - 4 * A * Cq
    if disc < 0:
        return -de
    return (-B + math.sqrt(disc)) / (2 * A)


def safe_ramp(v: float, a0: float, gap: float, dt: float, de: float, margin: float) -> float:
    """The largest ``a1`` with ``gap − Δx ≥ v'²/(2 de) + margin`` after a step whose
    acceleration ramps from ``a0`` to ``a1`` (:func:`ramp`, while it is still moving)."""
    # Δx = v dt + (2 a0 + a1) dt²/6, v' = w + a1 dt/2 with w = v + a0 dt/2: a quadratic in a1
    c = dt / 2
    w = v + a0 * c
    A = c * c / (2 * de)
    B = dt * dt / 6 + w * c / de
    Cq = v * dt + a0 * dt * dt / 3 + w * w / (2 * de) + margin - gap
    disc = B * B - 4 * A * Cq
    if disc < 0:
        return -math.inf
    return (-B + math.sqrt(disc)) / (2 * A)


def stop_distance(v: float, a: float, decel: float, jerk: float) -> float:
    """How far a vehicle at speed ``v`` and acceleration ``a`` runs to rest, braking as hard
    as ``decel`` allows with its acceleration changing at most at ``jerk`` (and easing off
    to stand still), m. Below rest (``v ≤ 0``) with no acceleration: 0."""
    if v <= 0.0 and a <= 0.0:
        return 0.0
    a = max(a, -decel)
    if a < 0.0 and a * a > 2.0 * jerk * v:  # it stands still before it has eased off
        t = (-a - math.sqrt(a * a - 2.0 * jerk * v)) / jerk
        return v * t + a * t * t / 2 + jerk * t * t * t / 6
    peak2 = jerk * v + a * a / 2  # the braking peak, squared, if it never holds -decel
    if peak2 <= decel * decel:
        ap, t2 = -math.sqrt(peak2), 0.0
    else:
        ap, t2 = -decel, (v + (a * a - 2 * decel * decel) / (2 * jerk)) / decel
    t1 = (a - ap) / jerk  # easing into the peak
    x = v * t1 + a * t1 * t1 / 2 - jerk * t1 * t1 * t1 / 6
    v1 = v + a * t1 - jerk * t1 * t1 / 2
    x += v1 * t2 + ap * t2 * t2 / 2  # holding it
    v2 = v1 + ap * t2
    t3 = -ap / jerk  # easing off to rest
    return x + v2 * t3 + ap * t3 * t3 / 2 + jerk * t3 * t3 * t3 / 6


def closing_distance(u: float, a: float, decel: float, jerk: float) -> float:
    """How far a vehicle closes on its leader while it brings the speed difference ``u``
    (its speed less the leader's) and acceleration difference ``a`` to zero, jerk-limited
    (:func:`stop_distance` in the leader's frame), m; 0 once it falls back for good."""
    if u < 0.0:
        if a <= 0.0:
            return 0.0
        u = u + a * a / (2.0 * jerk)  # what is left once the acceleration is eased off
        if u <= 0.0:
            return 0.0
        a = 0.0
    return stop_distance(u, a, decel, jerk)


def leader_of(
    i: int,
    x: Array,
    routes: Ints,
    route_len: Ints,
    start: Ints,
    members: Ints,
    length: Array,
    vehicle_length: float,
    lookahead: float,
    first: int = 0,
    skip: int = -1,
) -> tuple[float, int]:
    """The gap from vehicle ``i``'s front to the rear of the nearest vehicle ahead along its
    route (``inf`` when none within ``lookahead``), and that vehicle (−1: none). ``members``
    from ``start[k]`` to ``start[k+1]`` are the vehicles on link ``k``. (``first``, ``skip``:
    from that link of its route on, leaving that vehicle out: :func:`leader_beyond`.)"""
    xi = x[i]
    dist = -xi
    for r in range(first):
        dist += length[routes[i, r]]
    for r in range(first, route_len[i]):
        lk = routes[i, r]
        best = math.inf
        who = -1
        for m in range(start[lk], start[lk + 1]):
            j = members[m]
            if j == i or j == skip:
                continue
            xj = x[j]
            if r == 0 and xj < xi - 1e-9:
                continue
            if r == 0 and abs(xj - xi) <= 1e-9 and j < i:
                continue
            if xj < best:
                best = xj
                who = j
        if who >= 0:
            return dist + best - vehicle_length, who
        dist += length[lk]
        if dist > lookahead:
            break
    return math.inf, -1


def leader_beyond(
    i: int,
    j: int,
    x: Array,
    routes: Ints,
    route_len: Ints,
    start: Ints,
    members: Ints,
    length: Array,
    vehicle_length: float,
    lookahead: float,
) -> tuple[float, int]:
    """Where vehicle ``i``'s leader ``j`` leaves its route at the next diverge, the nearest
    vehicle ahead on the links of its route beyond ``j``'s (``inf``, −1: none, or ``j``
    goes its way): the one it will follow once ``j`` has gone, seen before then (it was
    hidden behind ``j``: a siding's queue behind a main-line vehicle)."""
    if j < 0:
        return math.inf, -1
    lk = routes[j, 0]
    for r in range(route_len[i] - 1):
        if routes[i, r] == lk:
            if route_len[j] > 1 and routes[j, 1] == routes[i, r + 1]:
                return math.inf, -1  # it goes the same way
            return leader_of(
                i,
                x,
                routes,
                route_len,
                start,
                members,
                length,
                vehicle_length,
                lookahead,
                r + 1,
                j,
            )
    return math.inf, -1


def leader_step(vl: float, al: float, dt: float, decel: float, jerk: float) -> tuple[float, float]:
    """The least a leader at speed ``vl`` and acceleration ``al`` can run in the step its
    follower is choosing for, within the jerk and service limits (its own step is chosen at
    the same time): its acceleration eased down as fast as the jerk allows, to no harder than
    ``decel`` (or harder braking kept), :func:`ramp`. Its speed after it, and the distance, m.
    (Its present acceleration held over the step ran up to ``jerk dt³/6`` further: a follower
    riding the brick-wall gap found it 2-3 mm short after the step and had to brake at once.)"""
    vl1, dxl, _ = ramp(vl, al, min(al, max(al - jerk * dt, -decel)), dt)
    return vl1, dxl


def _ease_limit(v: float, a0: float, dt: float, jerk: float) -> float:
    """The hardest braking ``a1`` to end a step at (from speed ``v`` and acceleration
    ``a0``) from which a vehicle can still ease off before it stands: ``a1² ≤ 2 jerk v'``."""
    w = max(v + a0 * dt / 2, 0.0)  # v' = w + a1 dt/2
    return 0.5 * (jerk * dt - math.sqrt(jerk * jerk * dt * dt + 8.0 * jerk * w))


def _can_stop(v: float, a: float, room: float, dt: float, decel: float, jerk: float) -> bool:
    """Whether a vehicle at speed ``v`` and acceleration ``a`` can stop within ``room``
    (:func:`stop_distance`) and still can after its next step braking as hard as the jerk
    limit, the service rate and easing off before standstill allow (a stop that switches
    from one jerk to the next within a step is followed by the step's constant jerk only so
    near: without this look a step ahead, the largest acceleration that keeps the stop
    leaves none for the next step)."""
    if stop_distance(v, a, decel, jerk) > room:
        return False
    if v <= 0.0:
        return True
    a2 = max(a - jerk * dt, -decel, _ease_limit(v, a, dt, jerk))
    v2, dx2, _ = ramp(v, a, a2, dt)
    return stop_distance(v2, 0.0 if v2 <= 0.0 else a2, decel, jerk) <= room - dx2


def _brick_wall_ahead(
    v: float,
    a: float,
    gap: float,
    vl: float,
    al: float,
    dt: float,
    decel: float,
    jerk: float,
    de: float,
    margin: float,
) -> bool:
    """Whether a vehicle at speed ``v`` and acceleration ``a``, ``gap`` behind a leader at
    ``vl`` (which may brake at the service rate from now on: ``al`` is not counted), keeps
    the brick-wall gap at every step to come while it brakes as hard as the jerk and service
    limits allow, until it is no
    faster than the leader and not speeding up (at most :data:`LOOK_STEPS`): the cap below
    the law then never has to brake for it."""
    al = -decel  # it may brake at the service rate from now on (as the law's stops have it)
    top = v + max(a, 0.0) * LOOK_STEPS * dt  # (no faster than this within the look)
    if gap - top * LOOK_STEPS * dt >= top * top / (2 * de) + margin + de * dt * dt / 8:
        return True  # far enough behind whatever the leader does
    for _ in range(LOOK_STEPS):
        if a <= 0.0 and v <= vl:
            return True
        a2 = max(a - jerk * dt, -decel)
        v2, dx, _ = ramp(v, a, a2, dt)
        if gap - dx < v2 * v2 / (2 * de) + margin + de * dt * dt / 8:
            return False
        vl2, dxl, _ = ramp(vl, al, al, dt)  # (to rest within the step: not beyond)
        gap += dxl - dx
        v, a, vl = v2, 0.0 if v2 <= 0.0 else a2, vl2
    return True


def _keeps(
    a1: float,
    a0: float,
    v: float,
    dt: float,
    decel: float,
    jerk: float,
    de: float,
    margin: float,
    stop_m: float,
    gaps: Array,
    lead_v: Array,
    lead_a: Array,
    headway: bool,
    slack: float = SLACK_M,
) -> bool:
    """Whether a step whose acceleration ramps from ``a0`` to ``a1`` (:func:`ramp`) keeps
    the comfortable law (module docstring) to its stop ``stop_m`` ahead and to each leader
    (``gaps``, with their speeds and accelerations; ``inf`` gaps are none);
    ``headway=False`` leaves out the following gap (:data:`HEADWAY_FACTOR`), which is
    spacing, not safety. Its stops (at ``stop_m``, behind each leader) are ``slack`` short
    (the step's constant jerk follows a stop that switches within a step only so near; a
    negative ``slack`` lets them run that long). The brick-wall gap must hold after the step
    and, braking as hard as the jerk and service limits allow, after the next. A step
    after which the vehicle would come to rest before it could ease its braking off
    (``a1² > 2 jerk v'``, or standing within the step still braking: a jolt at
    standstill) keeps none of it."""
    v1, dx, a_end = ramp(v, a0, a1, dt)
    if v1 <= 0.0:
        if v <= 0.0:
            return True  # standing still keeps it (none can do more)
        if a_end < -STAND_JOLT * jerk * dt:
            return False  # it would stand still braking
        a1 = 0.0  # it stands from within the step
    elif a1 < 0.0 and a1 * a1 > 2.0 * jerk * v1 + 1e-9:
        return False
    # (its stop's mark it never runs past: a berth is where the platform is)
    if math.isfinite(stop_m) and not _can_stop(
        v1, a1, stop_m - dx - max(slack, 0.0), dt, decel, jerk
    ):
        return False
    for k in range(len(gaps)):
        g = gaps[k]
        if not math.isfinite(g):
            continue
        # (the law keeps its slack beyond the cap's margin: a leader's step is known only
        # so near before it is taken)
        bw = margin + max(slack, 0.0)
        if g - dx < v1 * v1 / (2 * de) + bw + de * dt * dt / 8:
            return False  # the brick-wall gap, as the cap below the law keeps it
        vl, al = lead_v[k], lead_a[k]
        # the brick-wall gap ahead with the leader's least step (safety); the stop behind
        # it and the following gap (spacing) with its present acceleration held (the least
        # step there too held the queues back: demo 422/h, seeds 1-3, mean wait 58.0 s
        # against 47.7)
        if v1 > 0.0:
            vl1, dxl = leader_step(vl, al, dt, decel, jerk)
            if not _brick_wall_ahead(v1, a1, g + dxl - dx, vl1, al, dt, decel, jerk, de, bw):
                return False
        vl1 = max(vl + al * dt, 0.0)
        g1 = g + 0.5 * (vl + vl1) * dt - dx
        # where the leader would stand braking at the service rate at once (as a vehicle
        # that cannot keep the law does), not eased in: the queue behind it stays comfortable
        room = g1 + vl1 * vl1 / (2 * decel) - (margin + STOP_GAP_M)
        if not _can_stop(v1, a1, room - slack, dt, decel, jerk):
            return False
        if not headway:
            continue
        keep = HEADWAY_FACTOR * (v1 * v1 / (2 * de) + margin)
        # relative to a leader speeding up, braking at the service rate closes faster
        closing = closing_distance(v1 - vl1, a1 - al, decel + max(al, 0.0), jerk)
        if g1 - closing < keep - SLACK_M:
            if v1 > 0.0:
                return False
    return True


def comfortable_accel(
    want: float,
    a_prev: float,
    v: float,
    dt: float,
    accel: float,
    decel: float,
    jerk: float,
    de: float,
    margin: float,
    stop_m: float,
    gaps: Array,
    lead_v: Array,
    lead_a: Array,
) -> float:
    """The largest acceleration to end the step at, up to ``want``, within the jerk,
    acceleration and service braking limits, that keeps the comfortable law
    (:func:`_keeps`, its stops :data:`SLACK_M` short). Where none does, in turn: the
    hardest braking the jerk limit allows, if that keeps the law but for the following gap
    (a leader that slows pulls the gap in by one step's reaction before the follower can
    answer: the gap is made good jerk-limited, never by a jolt); the largest within the
    jerk limit that keeps it but for the following gap with its stops let run
    :data:`SLACK_M` long (a stop a few centimetres long is no jolt); the largest that
    keeps it with the jerk limit set aside; else ``−decel``."""
    lo = max(a_prev - jerk * dt, -decel)
    hi = min(want, a_prev + jerk * dt, accel)
    if hi < lo:  # the plan asks for less than the jerk limit allows: ease down to it
        hi = lo
    args = (a_prev, v, dt, decel, jerk, de, margin, stop_m, gaps, lead_v, lead_a)
    a = _largest(lo, hi, args, True, 2.0 * SLACK_M)
    # the fallbacks may ease braking off more than the plan asks, not speed up beyond it
    hi = max(hi, min(a_prev + jerk * dt, accel, 0.0))
    if math.isnan(a):
        a = _largest(lo, hi, args, True, SLACK_M)
    if math.isnan(a):
        a = _largest(lo, lo, args, False, SLACK_M)
    if math.isnan(a):
        a = _largest(lo, hi, args, False, 0.0)
    if math.isnan(a):
        a = _largest(lo, hi, args, False, -SLACK_M)
    if math.isnan(a) and v > 0.0:
        # the hardest braking within the jerk limit from which it can still ease off before
        # standstill (or, nearly standing, easing off as fast as it may), if that keeps the
        # brick-wall gaps: a stop a little long, smoothly
        run_on = (
            max(stop_m, 0.0) + SNAP_BACK_M
        )  # (its mark by millimetres, a leader by the queue's spare)
        smooth = (a_prev, v, dt, decel, jerk, de, margin, run_on, gaps, lead_v, lead_a)
        for c in (max(lo, _ease_limit(v, a_prev, dt, jerk)), a_prev + jerk * dt):
            ok = c <= hi or ramp(v, a_prev, c, dt)[0] <= 0.0  # (or it stands within the step)
            if ok and not math.isnan(_largest(c, c, smooth, False, -STOP_GAP_M)):
                a = c
                break
    if math.isnan(a) and v <= 0.0:
        return 0.0  # it stands
        a = _largest(-decel, lo, args, False, SLACK_M)
    return -decel if math.isnan(a) else a


def _largest(
    lo: float,
    hi: float,
    args: tuple[float, float, float, float, float, float, float, float, Array, Array, Array],
    headway: bool,
    slack: float,
) -> float:
    """The largest acceleration in ``[lo, hi]`` that keeps the law (:func:`_keeps` with
    ``args``), to :data:`BISECTIONS` halvings; ``nan`` if ``lo`` does not."""
    a0, v, dt, decel, jerk, de, margin, stop_m, gaps, lead_v, lead_a = args
    if _keeps(hi, a0, v, dt, decel, jerk, de, margin, stop_m, gaps, lead_v, lead_a, headway, slack):
        return hi
    if not _keeps(
        lo, a0, v, dt, decel, jerk, de, margin, stop_m, gaps, lead_v, lead_a, headway, slack
    ):
        return math.nan
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        if _keeps(
            mid, a0, v, dt, decel, jerk, de, margin, stop_m, gaps, lead_v, lead_a, headway, slack
        ):
            lo = mid
        else:
            hi = mid
    return lo


def fleet_step(
    s: FleetArrays, track: TrackArrays, plans: PlanTables, params: Array, stats: Array
) -> None:
    """One step of every ``moving`` vehicle: ``x, v, a, ran, to_go`` updated in place, and
    each vehicle's leader and gap written. ``stats``: the smallest gap ratio seen and the
    vehicle steps braked harder than the service rate, updated."""
    dt, accel, decel, jerk, de, margin, L, lookahead, env_step = params
    x, v = s.x_m, s.v_mps
    n = len(x)
    length = track.length_m
    n_links = len(length)
    # the vehicles on each link (index order): counts, offsets, members
    count = np.zeros(n_links + 1, dtype=np.int64)
    for i in range(n):
        count[s.routes[i, 0] + 1] += 1
    start = np.cumsum(count)
    members = np.empty(n, dtype=np.int64)
    fill = start[:-1].copy()
    for i in range(n):
        lk = s.routes[i, 0]
        members[fill[lk]] = i
        fill[lk] += 1
    out = np.zeros(n)
    jump = np.zeros(n, dtype=np.bool_)
    gaps = np.empty(3)
    lead_v = np.empty(3)
    lead_a = np.empty(3)
    for i in range(n):
        gap, j = leader_of(i, x, s.routes, s.route_len, start, members, length, L, lookahead)
        s.leader[i], s.gap_m[i] = j, gap
        if not s.moving[i]:
            continue
        gap3, j3 = leader_beyond(
            i, j, x, s.routes, s.route_len, start, members, length, L, lookahead
        )
        vi = v[i]
        # what it would do alone: its plan (or its link's envelope)
        if s.plan[i] >= 0:
            want = plan_accel(
                plans.meta,
                plans.t_at_d,
                plans.v_at_t,
                plans.ends,
                s.plan[i],
                s.ran_m[i],
                s.behind_m[i],
                vi,
                s.a_mps2[i],
                dt,
            )
        else:
            lk = s.routes[i, 0]
            k = min(int(x[i] / env_step), track.env_n[lk] - 1)
            want = approach_accel(vi, s.a_mps2[i], track.env_mps[track.env_at[lk] + k], dt, jerk)
        stop = min(s.to_go_m[i], s.line_m[i])
        gaps[0], gaps[1], gaps[2] = gap, s.virtual_gap_m[i], gap3
        for w in range(3):
            lead = j if w == 0 else (s.virtual_leader[i] if w == 1 else j3)
            lead_v[w] = v[lead] if lead >= 0 else 0.0
            lead_a[w] = s.a_mps2[lead] if lead >= 0 else 0.0
        a = comfortable_accel(
            want, s.a_mps2[i], vi, dt, accel, decel, jerk, de, margin, stop, gaps, lead_v, lead_a
        )
        a0 = s.a_mps2[i]
        # the brick-wall gap, whatever the law asked: the margin and what a last step's
        # stop can overrun the continuous stop by
        bw = margin + de * dt * dt / 8
        held = False  # the ramp cannot keep it: braking at once (an emergency)
        for w in range(3):
            g = gaps[w]
            if not math.isfinite(g):
                continue
            ratio = g / (vi * vi / (2 * de) + margin) if g > 0 else 0.0
            if vi > 0 or g < margin:
                stats[0] = min(stats[0], ratio)
            v1, dx, _ = ramp(vi, a0, a, dt)
            if g - dx >= v1 * v1 / (2 * de) + bw:
                continue
            cap = safe_ramp(vi, a0, g, dt, de, bw)
            if cap >= -de:
                v1, dx, _ = ramp(vi, a0, cap, dt)
                if g - dx >= v1 * v1 / (2 * de) + bw - 1e-9:
                    a = min(a, cap)
                    continue
            held = True
        if held:  # a constant step at once, as the brick-wall argument has it
            for w in range(3):
                if math.isfinite(gaps[w]):
                    a = min(a, safe_accel(vi, gaps[w], dt, de, bw))
        out[i] = max(a, -de)
        jump[i] = held
    for i in range(n):  # every vehicle moves after every acceleration is known
        if not s.moving[i]:
            s.a_mps2[i] = 0.0
            continue
        a = out[i]
        if jump[i]:  # constant over the step
            v1 = max(v[i] + a * dt, 0.0)
            dx = 0.5 * (v[i] + v1) * dt
        else:
            v1, dx, _ = ramp(v[i], s.a_mps2[i], a, dt)
        if s.stops_here[i]:
            to_stop = s.target_x_m[i] - x[i]
            end = to_stop - dx  # where it ends the step from its mark (< 0: past it)
            room = min(s.gap_m[i], s.virtual_gap_m[i]) - margin  # to move up at rest
            if v1 <= 0.0:
                if 0.0 <= end <= min(SNAP_M, room - dx):
                    dx = to_stop  # at rest within SNAP_M short of its mark: at it
                elif end < 0.0 and (to_stop >= 0.0 or _clear_behind(s, i, margin)):
                    dx = to_stop  # past it: at it (SNAP_BACK_M: the last millimetres)
            elif end < 0.0 and end - stop_distance(v1, a, decel, jerk) < -SNAP_BACK_M:
                dx, v1 = max(to_stop, 0.0), 0.0  # it would run past its mark: it stops there
        if v1 <= 0.0:
            a = 0.0  # standing
        if a < -decel - 1e-9:
            stats[1] += 1
        v[i] = v1
        x[i] += dx
        s.ran_m[i] += dx
        s.to_go_m[i] -= dx
        s.a_mps2[i] = a


def _clear_behind(s: FleetArrays, i: int, margin: float) -> bool:
    """Whether vehicle ``i`` may stand :data:`SNAP_BACK_M` further back: every vehicle that
    follows it is more than the margin and that behind it (one that moves keeps, after its
    step, the margin and ``e·dt²/8`` more from where ``i`` was: the brick-wall gap holds)."""
    for j in range(len(s.leader)):
        if s.leader[j] == i and s.gap_m[j] < margin + SNAP_BACK_M:
            return False
        if s.virtual_leader[j] == i and s.virtual_gap_m[j] < margin + SNAP_BACK_M:
            return False
    return True


_COMPILED: list[Any] = []


def compiled_step() -> Any:
    """:func:`fleet_step` and its helpers compiled (once a process; numba's cache keeps
    them on disk)."""
    if not _COMPILED:
        from atn_viz.jit import compile_shared

        for f in (
            plan_table,
            _plan_speed,
            ramp,
            approach_accel,
            safe_ramp,
            plan_accel,
            safe_accel,
            stop_distance,
            closing_distance,
            leader_of,
            leader_beyond,
            leader_step,
            _ease_limit,
            _can_stop,
            _brick_wall_ahead,
            _keeps,
            _largest,
            comfortable_accel,
            _clear_behind,
        ):
            compile_shared(f)
        _COMPILED.append(compile_shared(fleet_step))
    return _COMPILED[0]


def is_cached() -> bool:
    """Whether this machine has the compiled motion loop on disk already."""
    try:
        folder = Path(compiled_step()._cache._cache_path)
    except AttributeError:  # a numba without this internal: assume so, say nothing
        return True
    return any(folder.glob("motion.fleet_step-*.nbi"))


def params_of(op: Any, dt: float, lookahead_m: float, envelope_step_m: float) -> Array:
    return np.array(
        [
            dt,
            op.accel_mps2,
            op.decel_mps2,
            op.jerk_mps3,
            op.emergency_decel_mps2,
            op.headway_margin_m,
            op.vehicle_length_m,
            lookahead_m,
            envelope_step_m,
        ]
    )
