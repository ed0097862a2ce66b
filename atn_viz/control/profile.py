"""The displacement profile ``s_ref(t)`` (thesis eq. 97), the integrated transition function."""

from __future__ import annotations

from typing import Any

import numpy as np

from atn_viz.control.settings import Profile


def reference(profile: Profile, t: Any) -> tuple[Any, Any, Any]:
    """``s_ref, ṡ_ref, s̈_ref`` from the profile's start, at times ``t`` (numbers or arrays).

    Ramps follow ``a(τ) = (v0/T)(1 − cos(2πτ/T))``, ``0 ≤ τ ≤ T = 2 v0 / a_max``: peak
    ``a_max``, peak jerk ``π a_max / T``, zero acceleration and jerk at both ends.
    """
    t = np.asarray(t, dtype=float)
    v0, T, D, t0 = profile.cruise_speed_mps, profile.ramp_s, profile.distance_m, profile.dwell_s
    w = 2.0 * np.pi / T
    cruise = (D - v0 * T) / v0
    t_down = t0 + T + cruise

    def ramp(tau: Any) -> tuple[Any, Any, Any]:
        tau = np.clip(tau, 0.0, T)
        acc = (v0 / T) * (1.0 - np.cos(w * tau))
        vel = (v0 / T) * (tau - np.sin(w * tau) / w)
        pos = (v0 / T) * (0.5 * tau * tau + (np.cos(w * tau) - 1.0) / (w * w))
        return pos, vel, acc

    up_s, up_v, up_a = ramp(t - t0)
    dn_s, dn_v, dn_a = ramp(t - t_down)
    s_up_end = 0.5 * v0 * T
    cruising = np.clip(t - (t0 + T), 0.0, cruise)
    s = np.where(
        t < t0 + T,
        up_s,
        s_up_end + v0 * cruising + np.where(t > t_down, v0 * np.clip(t - t_down, 0, T) - dn_s, 0.0),
    )
    v = np.where(t < t0 + T, up_v, np.where(t > t_down, v0 - dn_v, v0))
    a = np.where(t < t0 + T, up_a, np.where(t > t_down, -dn_a, 0.0))
    s = np.where(t >= t_down + T, D, s)
    v = np.where(t >= t_down + T, 0.0, v)
    return s, v, a
