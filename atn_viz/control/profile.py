"""The displacement profile ``s_ref(t)`` (thesis eq. 97), the integrated transition function."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from atn_viz.control.settings import Profile


def _ramp(v0: float, T: float, tau: float) -> tuple[float, float, float]:
    """Position, speed and acceleration ``tau`` into a ramp ``a = (v0/T)(1 − cos 2πτ/T)``."""
    tau = min(max(tau, 0.0), T)
    w = 2.0 * math.pi / T
    c, s = math.cos(w * tau), math.sin(w * tau)
    k = v0 / T
    return k * (0.5 * tau * tau + (c - 1.0) / (w * w)), k * (tau - s / w), k * (1.0 - c)


def profile_numbers(profile: Profile) -> tuple[float, float, float, float]:
    """``v0, T, D, t0``: the numbers :func:`profile_reference` takes."""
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


def reference(profile: Profile, t: Any) -> tuple[Any, Any, Any]:
    """:func:`profile_reference` of a profile for a number or an array of times."""
    numbers = profile_numbers(profile)
    if np.ndim(t) == 0:
        return profile_reference(*numbers, float(t))
    out = np.array([profile_reference(*numbers, x) for x in np.ravel(t).tolist()])
    out = out.reshape(*np.shape(t), 3)
    return out[..., 0], out[..., 1], out[..., 2]
