"""The fleet's motion loop: every vehicle's step at once (docs/network.md, "The motion loop").

One call of :func:`fleet_step` takes the fleet's numbers for a step (positions, speeds,
routes, plans, and the merge gaps and stop lines the dispatcher in
atn_viz/network/operate.py worked out) and, for every vehicle that moves, finds its leader
along its route, the acceleration its plan (or envelope) asks for, caps it by the
brick-wall and comfortable gaps, and moves it. The functions here are plain Python (the
reference engine runs them so); :func:`compiled_step` is the same code compiled by numba
the way the simulator's shared equations are (atn_viz/jit.py), and both give the
same run to the last bit (tests/test_operate.py).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.network.plans import END_M, END_STEP_M, TABLE_DT_S, RoutePlan

Array = NDArray[np.float64]
Ints = NDArray[np.int64]
#: the entries of a plan's time tables at each rest
N_ENDS = round(END_M / END_STEP_M) + 1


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
    dt: float,
) -> float:
    """The acceleration that brings speed ``v`` to plan ``p``'s one step after the plan
    passes where the vehicle is, for a vehicle that has run ``ran`` from a start ``behind``
    behind the plan's (a berth further back in the platform): the smaller of the plan at
    ``ran`` and at ``ran − behind`` (where the track is), where inside the plan; ``inf``
    if neither is. So a vehicle never runs faster than the plan where the track is."""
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
        u = (t + dt) / TABLE_DT_S
        k = int(u)
        n = int(meta[p, 5])
        if k >= n - 1:
            speed = 0.0
        else:
            f = u - k
            at = int(meta[p, 4])
            speed = v_at_t[at + k] * (1.0 - f) + v_at_t[at + k + 1] * f
        best = min(best, (speed - v) / dt)
    return best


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


def fleet_step(
    moving: NDArray[np.bool_],
    x: Array,
    v: Array,
    a_prev: Array,
    ran: Array,
    behind: Array,
    to_go: Array,
    plan: Ints,
    target_x: Array,
    stops_here: NDArray[np.bool_],
    routes: Ints,
    route_len: Ints,
    line: Array,
    virtual: Array,
    length: Array,
    env: Array,
    env_at: Ints,
    env_n: Ints,
    meta: Array,
    t_at_d: Array,
    v_at_t: Array,
    ends: Array,
    params: Array,
    stats: Array,
) -> Array:
    """One step of every ``moving`` vehicle: its acceleration (returned; ``-inf`` for the
    others), and ``x, v, a_prev, ran, to_go`` updated in place. ``stats``: the smallest
    gap ratio seen and the emergency brakings, updated."""
    dt, accel, decel, jerk, de, margin, L, lookahead, env_step = params
    n = len(x)
    n_links = len(length)
    # the vehicles on each link (index order): counts, offsets, members
    count = np.zeros(n_links + 1, dtype=np.int64)
    for i in range(n):
        count[routes[i, 0] + 1] += 1
    start = np.cumsum(count)
    members = np.empty(n, dtype=np.int64)
    fill = start[:-1].copy()
    for i in range(n):
        lk = routes[i, 0]
        members[fill[lk]] = i
        fill[lk] += 1
    out = np.full(n, -math.inf)
    for i in range(n):
        if not moving[i]:
            continue
        vi, xi = v[i], x[i]
        # what it would do alone: its plan (or its link's envelope), its stop, the jerk
        d_stop = to_go[i]
        stop = math.sqrt(2 * decel * max(d_stop, 0.0)) if math.isfinite(d_stop) else math.inf
        if plan[i] >= 0:
            a = plan_accel(meta, t_at_d, v_at_t, ends, plan[i], ran[i], behind[i], vi, dt)
            a = min(a, (stop - vi) / dt)
        else:
            lk = routes[i, 0]
            k = min(int(xi / env_step), env_n[lk] - 1)
            a = (min(env[env_at[lk] + k], stop) - vi) / dt
        a = min(a, accel, max(a_prev[i], 0.0) + jerk * dt)
        # the leader along its route
        gap = math.inf
        dist = -xi
        for r in range(route_len[i]):
            lk = routes[i, r]
            best = math.inf
            found = False
            for m in range(start[lk], start[lk + 1]):
                j = members[m]
                if j == i:
                    continue
                xj = x[j]
                if r == 0 and xj < xi - 1e-9:
                    continue
                if r == 0 and abs(xj - xi) <= 1e-9 and j < i:
                    continue
                if xj < best:
                    best = xj
                    found = True
            if found:
                gap = dist + best - L
                break
            dist += length[lk]
            if dist > lookahead:
                break
        if math.isfinite(line[i]):  # a stop line: brake to stand at it (not a vehicle)
            a = min(a, (math.sqrt(2 * decel * max(line[i], 0.0)) - vi) / dt)
        for which in range(2):
            g = gap if which == 0 else virtual[i]
            if not math.isfinite(g):
                continue
            ratio = g / (vi * vi / (2 * de) + margin) if g > 0 else 0.0
            if vi > 0 or g < margin:
                stats[0] = min(stats[0], ratio)
            comfort = math.sqrt(max(2 * decel * (g - margin - 2.0), 0.0))
            a = min(a, (comfort - vi) / dt)
            safe = safe_accel(vi, g, dt, de, margin)
            if safe < -decel - 1e-9:
                stats[1] += 1
            a = min(a, safe)
        out[i] = max(a, -de)
    for i in range(n):  # every vehicle moves after every acceleration is known
        if not moving[i]:
            continue
        a = out[i]
        v1 = max(v[i] + a * dt, 0.0)
        dx = 0.5 * (v[i] + v1) * dt
        if stops_here[i]:
            to_stop = target_x[i] - x[i]
            if 0.0 <= to_stop <= dx + 1e-9:
                dx, v1 = to_stop, 0.0
        v[i] = v1
        x[i] += dx
        ran[i] += dx
        to_go[i] -= dx
        a_prev[i] = a
    return out


_COMPILED: list[Any] = []


def compiled_step() -> Any:
    """:func:`fleet_step` and its helpers compiled (once a process; numba's cache keeps
    them on disk)."""
    if not _COMPILED:
        from atn_viz.jit import compile_shared

        for f in (plan_table, plan_accel, safe_accel):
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
