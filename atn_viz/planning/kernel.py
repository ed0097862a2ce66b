"""The speed planner's limits at one station, and its two passes, compiled (docs/planning.md).

Every limit is written once, here, in terms of ``x = v²`` and the longitudinal acceleration
``a`` at a station whose guideway is described by one row of ``C``:
``k_z, k_y, dk_z/ds, dk_y/ds, Sy_z, Sz_z, dSy_z/ds, dSz_z/ds`` (the Darboux vector, its rate,
and the vertical components of the frame rows with their rates; docs/model.md). ``L`` holds
the limits in SI units, in the order of :data:`LIMIT_VALUES`.

The apparent gravity in the guideway frame is ``f_y = x k_z + g Sy_z``,
``f_z = −x k_y + g Sz_z`` (docs/model.md, "Tilt setpoint"); the cabin's tilt setpoint is
``q = atan2(−f_y, f_z)``. Along the trip ``ḟ = v (∂f/∂s + 2a ∂f/∂x)``, so

- lateral jerk ``d(v² k_z)/dt = v (x dk_z/ds + 2 a k_z)``;
- roll rate ``dq/dt = v (A(x) + 2 a B) / |f|²`` with
  ``A = −(x dk_z + g dSy_z) f_z + f_y (−x dk_y + g dSz_z)`` and ``B = −(k_z f_z + k_y f_y)``
  (``B`` does not depend on ``x``).

Both are linear in ``a`` for a given ``x``: at each station they leave an interval of
accelerations, intersected with ``[−max_decel, max_accel]``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.jit import jit

Array = NDArray[np.float64]

#: the order of the limits in ``L``
LIMIT_VALUES = (
    "gravity_mps2",
    "max_tilt_rad",
    "max_lateral_accel_mps2",
    "max_lateral_jerk_mps3",
    "max_roll_rate_radps",
    "max_vertical_accel_mps2",
    "max_accel_mps2",
    "max_decel_mps2",
    "max_jerk_mps3",
    "line_speed_mps",
)
#: the limits a plan keeps, in the order of the columns :func:`ratios` returns
LIMITS = (
    "line_speed",
    "tilt",
    "lateral_accel",
    "vertical_accel",
    "lateral_jerk",
    "roll_rate",
    "max_accel",
    "max_decel",
    "max_jerk",
)
#: of those, the ones that hold the speed down by themselves (a ceiling at each station)
CEILINGS = ("line_speed", "tilt", "lateral_accel", "vertical_accel", "lateral_jerk", "roll_rate")


@jit
def apparent(C: Array, i: int, x: float, g: float) -> tuple[float, float]:
    """``f_y, f_z`` at station ``i`` and ``x = v²``."""
    return x * C[i, 0] + g * C[i, 4], -x * C[i, 1] + g * C[i, 5]


@jit
def roll_terms(C: Array, i: int, x: float, g: float) -> tuple[float, float, float, float]:
    """``A(x), dA/dx, B, |f|²`` of the roll rate ``v (A + 2aB) / |f|²``."""
    kz, ky, dkz, dky = C[i, 0], C[i, 1], C[i, 2], C[i, 3]
    fy, fz = apparent(C, i, x, g)
    py = x * dkz + g * C[i, 6]
    pz = -x * dky + g * C[i, 7]
    A = -py * fz + fy * pz
    dA = -dkz * fz + py * ky + kz * pz - fy * dky
    return A, dA, -(kz * fz + ky * fy), fy * fy + fz * fz


@jit
def _narrow(c0: float, c1: float, r: float, lo: float, hi: float) -> tuple[float, float]:
    """``[lo, hi]`` narrowed to the ``a`` with ``|c0 + c1 a| ≤ r``."""
    if c1 == 0.0:
        if abs(c0) > r:
            return math.inf, -math.inf
        return lo, hi
    a1, a2 = (-r - c0) / c1, (r - c0) / c1
    return max(lo, min(a1, a2)), min(hi, max(a1, a2))


@jit
def accel_interval(C: Array, i: int, x: float, L: Array) -> tuple[float, float]:
    """The accelerations that keep lateral jerk and roll rate within limits at ``x``."""
    lo, hi = -L[7], L[6]
    if x <= 0.0:
        return lo, hi
    v = math.sqrt(x)
    lo, hi = _narrow(x * C[i, 2], 2.0 * C[i, 0], L[3] / v, lo, hi)
    A, _, B, f2 = roll_terms(C, i, x, L[0])
    return _narrow(A, 2.0 * B, L[4] * f2 / v, lo, hi)


@jit
def speed_ratios(C: Array, i: int, x: float, L: Array, out: Array) -> None:
    """The limits that depend on speed alone, as value / limit: line speed, tilt, lateral
    specific force in the tilted cabin (tilt clamped), vertical acceleration."""
    fy, fz = apparent(C, i, x, L[0])
    q = math.atan2(-fy, fz)
    qc = min(max(q, -L[1]), L[1])
    out[0] = math.sqrt(max(x, 0.0)) / L[9]
    out[1] = abs(q) / L[1]
    out[2] = abs(fy * math.cos(qc) + fz * math.sin(qc)) / L[2]
    out[3] = x * abs(C[i, 1]) / L[5]


@jit
def feasible(C: Array, i: int, x: float, L: Array, out: Array, coupled: bool) -> bool:
    """Whether some acceleration keeps every limit at ``x`` (``coupled``: lateral jerk and
    roll rate too, at their best acceleration; else at ``a = 0``, the constant-speed ceiling)."""
    speed_ratios(C, i, x, L, out)
    for k in range(4):
        if out[k] > 1.0:
            return False
    if coupled:
        lo, hi = accel_interval(C, i, x, L)
        return lo <= hi
    return True


@jit
def ceiling(C: Array, L: Array, which: int, scan: int, iterations: int) -> Array:
    """The largest ``x`` at each station below which every ``x`` is feasible.

    ``which`` = −1: every limit (lateral jerk and roll rate with the acceleration free);
    ``k ≥ 0``: only :data:`CEILINGS`\\ [k], at constant speed. Speeds are scanned up to line
    speed in ``scan`` steps, then the first infeasible step is bisected ``iterations`` times.
    """
    n = C.shape[0]
    out = np.empty(n)
    r = np.empty(4)
    v_top = L[9]
    for i in range(n):
        lo, hi = 0.0, v_top
        for k in range(1, scan + 1):
            v = v_top * k / scan
            if not _feasible_one(C, i, v * v, L, r, which):
                hi = v
                break
            lo = v
        if lo < hi:
            for _ in range(iterations):
                mid = 0.5 * (lo + hi)
                if _feasible_one(C, i, mid * mid, L, r, which):
                    lo = mid
                else:
                    hi = mid
        out[i] = lo * lo
    return out


@jit
def lowest_ceiling(C: Array, L: Array, scan: int, iterations: int) -> float:
    """The lowest of :func:`ceiling` over every station and every limit of
    :data:`CEILINGS` (``which = k ≥ 0``), the same number with less work: at each station
    the six limits are scanned together (one :func:`speed_ratios` a speed serves the first
    four), the scan stops once no limit still in it can come out below the lowest found so
    far (the scan and the bisection only raise a limit's value), and only a limit below
    it is bisected, as :func:`ceiling` bisects it."""
    n = C.shape[0]
    m = len(CEILINGS)
    r = np.empty(4)
    lo, hi = np.empty(m), np.empty(m)
    scanning = np.empty(m, dtype=np.bool_)
    v_top = L[9]
    best = v_top
    for i in range(n):
        lo[:] = 0.0
        hi[:] = v_top
        scanning[:] = True
        for k in range(1, scan + 1):
            live = False
            for w in range(m):
                live = live or (scanning[w] and lo[w] < best)
            if not live:
                break
            v = v_top * k / scan
            x = v * v
            speed_ratios(C, i, x, L, r)
            for w in range(m):
                if scanning[w]:
                    ok = r[w] <= 1.0 if w <= 3 else _feasible_one(C, i, x, L, r, w)
                    if ok:
                        lo[w] = v
                    else:
                        hi[w] = v
                        scanning[w] = False
        for w in range(m):
            if lo[w] >= best:
                continue
            a, b = lo[w], hi[w]
            if a < b:
                for _ in range(iterations):
                    mid = 0.5 * (a + b)
                    if _feasible_one(C, i, mid * mid, L, r, w):
                        a = mid
                    else:
                        b = mid
            best = min(best, a)
    return best * best


@jit
def _feasible_one(C: Array, i: int, x: float, L: Array, r: Array, which: int) -> bool:
    if which < 0:
        return feasible(C, i, x, L, r, True)
    if which <= 3:
        speed_ratios(C, i, x, L, r)
        return r[which] <= 1.0
    v = math.sqrt(x)
    if which == 4:  # lateral jerk at constant speed
        return v * x * abs(C[i, 2]) <= L[3]
    A, _, _, f2 = roll_terms(C, i, x, L[0])
    return v * abs(A) <= L[4] * f2


@jit
def forward_backward(C: Array, L: Array, x_max: Array, h: float) -> Array:
    """The fastest ``x`` under ``x_max`` from rest to rest with the accelerations
    :func:`accel_interval` allows (no jerk limit): the forward pass accelerates as hard as
    allowed, the backward pass brakes as hard as allowed, and the lower of the two holds.
    On the grid this is exactly minimum-time (Consolini et al., arXiv:1809.01959)."""
    n = C.shape[0]
    fwd = np.empty(n)
    fwd[0] = 0.0
    for i in range(n - 1):
        _, hi = accel_interval(C, i, fwd[i], L)
        fwd[i + 1] = min(x_max[i + 1], max(fwd[i] + 2.0 * h * hi, 0.0))
    fwd[n - 1] = 0.0
    for i in range(n - 1, 0, -1):
        lo, _ = accel_interval(C, i, fwd[i], L)
        fwd[i - 1] = min(fwd[i - 1], max(fwd[i] - 2.0 * h * lo, 0.0))
    return fwd


@jit
def ratios(C: Array, L: Array, x: Array, a: Array, j: Array) -> Array:
    """Every limit of :data:`LIMITS` as value / limit at each station, for ``x = v²``,
    acceleration ``a`` and jerk ``j`` there: a plan is within its limits where all are ≤ 1."""
    n = C.shape[0]
    out = np.zeros((n, len(LIMITS)))
    r = np.empty(4)
    g = L[0]
    for i in range(n):
        xi = max(x[i], 0.0)
        speed_ratios(C, i, xi, L, r)
        out[i, :4] = r
        v = math.sqrt(xi)
        out[i, 4] = v * abs(xi * C[i, 2] + 2.0 * a[i] * C[i, 0]) / L[3]
        A, _, B, f2 = roll_terms(C, i, xi, g)
        out[i, 5] = v * abs(A + 2.0 * a[i] * B) / (f2 * L[4])
        out[i, 6] = max(a[i], 0.0) / L[6]
        out[i, 7] = max(-a[i], 0.0) / L[7]
        out[i, 8] = abs(j[i]) / L[8]
    return out


@jit
def roll_linear(C: Array, L: Array, x: Array) -> tuple[Array, Array, Array, Array]:
    """``A, dA/dx, B, |f|²`` at every station (the planner's linear programme)."""
    n = C.shape[0]
    A, dA, B, f2 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        A[i], dA[i], B[i], f2[i] = roll_terms(C, i, max(x[i], 0.0), L[0])
    return A, dA, B, f2


def station_rows(frames: Any) -> Array:
    """``C`` for a guideway's :class:`~atn_viz.geometry.frames.Frames`."""
    k, dk, R, dR = frames.k_1pm, frames.dk_ds_1pm2, frames.R, frames.dR_ds
    return np.ascontiguousarray(
        np.column_stack(
            [k[:, 2], k[:, 1], dk[:, 2], dk[:, 1], R[:, 1, 2], R[:, 2, 2], dR[:, 1, 2], dR[:, 2, 2]]
        )
    )
