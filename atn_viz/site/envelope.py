"""The cabin's swept envelope: a box hanging under the beam, tilted over the range from the
standstill hang to the setpoint at the design speed, swung fore and aft by the design braking.

Only points of the box matter to the checks: its lowest point at each station (exact over
the tilt range) and its corners in plan (docs/site.md, "The envelope").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.comfort import tilt_setpoint
from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.frames import Frames

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Cabin:
    """The box the envelope sweeps (``[site.cabin]``), metres and m/s².

    Parameters
    ----------
    width_m, length_m : float
        Across and along the guideway.
    depth_m : float
        From the beam's underside to the cabin's bottom, hanging plumb (hanger and cabin).
    design_braking_mps2 : float
        The deceleration the fore-and-aft swing is sized for: ``atan(b / g)``.
    """

    width_m: float = 1.6
    length_m: float = 2.8
    depth_m: float = 2.6
    design_braking_mps2: float = 2.5

    def __post_init__(self) -> None:
        for name in ("width_m", "length_m", "depth_m"):
            v = getattr(self, name)
            if not 0.05 <= v <= 50.0:
                raise InputError(f"must be between 0.05 and 50 m, got {v:g}", key=name)
        if not 0.0 <= self.design_braking_mps2 <= 20.0:
            raise InputError(
                f"must be between 0 and 20 m/s², got {self.design_braking_mps2:g}",
                key="design_braking_mps2",
            )


@dataclass(frozen=True)
class Envelope:
    """The envelope at ``n`` stations.

    ``low_m`` holds, for each of the bottom face's 4 corners at both swing directions, its
    lowest position over the tilt range (shape (n, 8, 3)); ``plan_m`` every corner of the box
    at both ends of the tilt range and both swings, in plan (shape (n, 32, 2)).
    """

    s_m: Array
    low_m: Array
    plan_m: Array
    tilt_lo_rad: Array
    tilt_hi_rad: Array

    @property
    def lowest_z_m(self) -> Array:
        """The envelope's lowest point at each station, shape (n,)."""
        return np.min(self.low_m[:, :, 2], axis=1)


def tilt_range(frames: Frames, criteria: Criteria) -> tuple[Array, Array]:
    """The tilt the cabin takes between standing still (its hang under gravity) and the
    setpoint at the design speed (clipped to ``max_tilt_deg``), rad, each shape (n,)."""
    g = criteria.gravity_mps2
    q0 = tilt_setpoint(frames, 0.0, g)
    v = criteria.design_speed_mps
    if v is None:
        return q0, q0
    q_max = math.radians(criteria.max_tilt_deg)
    qv = np.clip(tilt_setpoint(frames, v, g), -q_max, q_max)
    return np.minimum(q0, qv), np.maximum(q0, qv)


def envelope(frames: Frames, cabin: Cabin, beam_depth_m: float, criteria: Criteria) -> Envelope:
    """The swept envelope of ``cabin`` along ``frames`` (docs/site.md, "The envelope").

    The hanger's pivot is on the guideway's line; a box corner at ``(a, b, c)`` in the arm's
    frame (``c = −beam_depth_m`` at the cabin's top, ``−beam_depth_m − depth_m`` at its
    bottom) swung by ``±p = ±atan(braking / g)`` about the arm's ``Ay`` and tilted by ``q``
    about ``Sx`` is at ``r + α Sx + cos q (b Sy + γ Sz) + sin q (b Sz − γ Sy)`` with
    ``α = a cos p + c sin p``, ``γ = c cos p − a sin p`` (``Ay = cos q Sy + sin q Sz``,
    ``Az = −sin q Sy + cos q Sz``, docs/model.md). Its height is ``A cos q + B sin q`` plus a
    constant, lowest over ``[q_lo, q_hi]`` at an end or at ``atan2(B, A) + π``.
    """
    q_lo, q_hi = tilt_range(frames, criteria)
    p = math.atan2(cabin.design_braking_mps2, criteria.gravity_mps2)
    R = frames.R  # rows Sx, Sy, Sz in world coordinates
    Sx, Sy, Sz = R[:, 0, :], R[:, 1, :], R[:, 2, :]
    r = frames.position_m
    half_l, half_w = 0.5 * cabin.length_m, 0.5 * cabin.width_m
    top, bottom = -beam_depth_m, -beam_depth_m - cabin.depth_m
    n = len(r)
    low = np.empty((n, 8, 3))
    plan = np.empty((n, 32, 2))
    k_low = k_plan = 0
    for c in (bottom, top):
        for a in (-half_l, half_l):
            for b in (-half_w, half_w):
                for sp in (-p, p):
                    alpha = a * math.cos(sp) + c * math.sin(sp)
                    gamma = c * math.cos(sp) - a * math.sin(sp)
                    U = b * Sy + gamma * Sz  # (n, 3)
                    V = b * Sz - gamma * Sy
                    base = r + alpha * Sx
                    for q in (q_lo, q_hi):
                        point = base + np.cos(q)[:, None] * U + np.sin(q)[:, None] * V
                        plan[:, k_plan] = point[:, :2]
                        k_plan += 1
                    if c == bottom:
                        low[:, k_low] = _lowest(base, U, V, q_lo, q_hi)
                        k_low += 1
    return Envelope(frames.s_m, low, plan, q_lo, q_hi)


def _lowest(base: Array, U: Array, V: Array, q_lo: Array, q_hi: Array) -> Array:
    """The lowest of ``base + cos q U + sin q V`` over ``q ∈ [q_lo, q_hi]``, shape (n, 3)."""
    q_star = np.arctan2(V[:, 2], U[:, 2]) + math.pi  # the minimum of A cos q + B sin q
    q_star = q_lo + np.mod(q_star - q_lo, 2.0 * math.pi)  # its first turn at or after q_lo
    candidates = [q_lo, q_hi, np.where(q_star <= q_hi, q_star, q_lo)]
    best = None
    best_z = None
    for q in candidates:
        point = base + np.cos(q)[:, None] * U + np.sin(q)[:, None] * V
        if best is None or best_z is None:
            best, best_z = point, point[:, 2]
            continue
        lower = point[:, 2] < best_z
        best = np.where(lower[:, None], point, best)
        best_z = np.where(lower, point[:, 2], best_z)
    assert best is not None
    return best
