"""The displacement profile ``s_ref(t)`` (thesis eq. 97), the integrated transition function."""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from atn_viz.control.settings import PlannedProfile, Profile


def _ramp(v0: float, T: float, tau: float) -> tuple[float, float, float]:
    """Position, speed and acceleration ``tau`` into a ramp ``a = (v0/T)(1 − cos 2πτ/T)``."""
    tau = min(max(tau, 0.0), T)
    w = 2.0 * math.pi / T
    c, s = math.cos(w * tau), math.sin(w * tau)
    k = v0 / T
    return k * (0.5 * tau * tau + (c - 1.0) / (w * w)), k * (tau - s / w), k * (1.0 - c)


def profile_numbers(profile: Profile | PlannedProfile) -> tuple[float, float, float, float]:
    """``v0, T, D, t0``: the numbers :func:`profile_reference` takes (unused numbers for a
    planned profile, whose table :func:`table_reference` reads)."""
    if isinstance(profile, PlannedProfile):
        return 1.0, 1.0, 1.0, 0.0
    return profile.cruise_speed_mps, profile.ramp_s, profile.distance_m, profile.dwell_s


def profile_reference(
    v0: float, T: float, D: float, t0: float, t: float
) -> tuple[float, float, float]:
    """``s_ref, ṡ_ref, s̈_ref`` at time ``t`` from plain numbers (cruise speed, ramp time,
    distance, dwell; :func:`profile_numbers`).

    Ramps follow ``a(τ) = (v0/T)(1 − cos(2πτ/T))``, ``0 ≤ τ ≤ T = 2 v0 / a_max``: peak
    ``a_max``, peak jerk ``π a_max / T``, zero acceleration and jerk at both ends.
    """
    cruise = (D - v0 * T) / v0
    t_down = t0 + T + cruise
    if t < t0 + T:
        return _ramp(v0, T, t - t0)
    if t < t_down:
        return 0.5 * v0 * T + v0 * (t - t0 - T), v0, 0.0
    if t < t_down + T:
        s, v, a = _ramp(v0, T, t - t_down)
        return 0.5 * v0 * T + v0 * cruise + v0 * (t - t_down) - s, v0 - v, -a
    return D, 0.0, 0.0


def table_reference(table: Any, t: float) -> tuple[float, float, float]:
    """``s_ref, ṡ_ref, s̈_ref`` at time ``t`` from a planned profile's table (rows
    ``t, s, ṡ, s̈`` by time, each row's ``s`` and ``ṡ`` the integrals of the acceleration
    before it): between rows the acceleration runs linearly (constant jerk), speed and
    position are its integrals; at rest before the first row and after the last."""
    n = table.shape[0]
    if t <= table[0, 0]:
        return table[0, 1], 0.0, 0.0
    if t >= table[n - 1, 0]:
        return table[n - 1, 1], 0.0, 0.0
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if table[mid, 0] <= t:
            lo = mid
        else:
            hi = mid
    dt = table[hi, 0] - table[lo, 0]
    tau = t - table[lo, 0]
    a0 = table[lo, 3]
    jerk = (table[hi, 3] - a0) / dt if dt > 0.0 else 0.0
    v0 = table[lo, 2]
    s = table[lo, 1] + tau * (v0 + tau * (0.5 * a0 + tau * jerk / 6.0))
    return s, v0 + tau * (a0 + 0.5 * jerk * tau), a0 + jerk * tau


def profile_series(v0: float, T: float, D: float, t0: float, t: Any, out: Any) -> None:
    """:func:`profile_reference` at every time of ``t`` into the rows of ``out`` (n, 3)."""
    for i in range(t.size):
        out[i, 0], out[i, 1], out[i, 2] = profile_reference(v0, T, D, t0, t[i])


def table_series(table: Any, t: Any, out: Any) -> None:
    """:func:`table_reference` at every time of ``t`` into the rows of ``out`` (n, 3)."""
    for i in range(t.size):
        out[i, 0], out[i, 1], out[i, 2] = table_reference(table, t[i])


@functools.cache
def _series() -> tuple[Any, Any]:
    """:func:`profile_series` and :func:`table_series`, compiled from their own code with
    the scalar functions they call (the interpreter's where numba is missing)."""
    try:
        from atn_viz.jit import compile_shared
    except ImportError:
        return profile_series, table_series
    for f in (_ramp, profile_reference, table_reference):
        compile_shared(f)
    return compile_shared(profile_series), compile_shared(table_series)


def reference(profile: Profile | PlannedProfile, t: Any) -> tuple[Any, Any, Any]:
    """``s_ref, ṡ_ref, s̈_ref`` of a profile for a number or an array of times."""
    if np.ndim(t) == 0:
        if isinstance(profile, PlannedProfile):
            return table_reference(profile.table, float(t))
        return profile_reference(*profile_numbers(profile), float(t))
    times = np.ascontiguousarray(np.ravel(t), dtype=float)
    out = np.empty((times.size, 3))
    by_profile, by_table = _series()
    if isinstance(profile, PlannedProfile):
        by_table(np.ascontiguousarray(profile.table, dtype=float), times, out)
    else:
        by_profile(*(float(x) for x in profile_numbers(profile)), times, out)
    out = out.reshape(*np.shape(t), 3)
    return out[..., 0], out[..., 1], out[..., 2]
