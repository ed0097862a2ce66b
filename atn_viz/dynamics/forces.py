"""Forces on the vehicle (docs/model.md, "Forces" and "Disturbances and friction").

Plain functions of numbers or arrays: Davis resistance, the wind gust, arm friction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from atn_viz.errors import InputError


def davis_resistance(s_dot: Any, c0: float, c1: float, c2: float) -> Any:
    """``F_R = c0 sign(ṡ) + c1 ṡ + c2 ṡ|ṡ|`` (thesis eq. 53), zero at rest."""
    return c0 * np.sign(s_dot) + c1 * s_dot + c2 * s_dot * abs(s_dot)


def friction_coefficient(v: Any, gamma: tuple[float, ...]) -> Any:
    """Makkar's ``μ(v) = γ1 (tanh γ2 v − tanh γ3 v) + γ4 tanh γ5 v + γ6 v`` (thesis §5.4)."""
    g1, g2, g3, g4, g5, g6 = gamma
    if g1 == 0.0 and g2 == 0.0 and g3 == 0.0 and g4 == 0.0 and g5 == 0.0 and g6 == 0.0:
        # every γ zero (the compiled engine's "no friction"): the formula's own value,
        # +0 for a finite v and NaN else, without its three tanh (5 % of an evaluation)
        return 0.0 * v + 0.0
    return g1 * (np.tanh(g2 * v) - np.tanh(g3 * v)) + g4 * np.tanh(g5 * v) + g6 * v


def arm_friction_torque(
    q_dot: Any,
    arm_length_m: float,
    cabin_mass_kg: float,
    gravity_mps2: float,
    gamma: tuple[float, ...] | None,
) -> Any:
    """``T_f = μ(l_c q̇) m_C g l_c``; zero when friction is off. Odd in ``q̇``."""
    if gamma is None:
        return 0.0 * q_dot
    return (
        friction_coefficient(arm_length_m * q_dot, gamma)
        * cabin_mass_kg
        * gravity_mps2
        * arm_length_m
    )


@dataclass(frozen=True)
class WindGust:
    """A gust of peak ``peak_N`` from ``start_s`` to ``end_s`` along ``direction`` (world).

    ``F_W(t) = F0/(2π) (4πu − sin 4πu)``, ``u = (t − t_a)/(t_b − t_a)`` folded to
    ``min(u, 1 − u)`` (thesis eq. 106 with its falling half corrected): zero, with zero
    first and second derivative, at both ends, and ``F0`` at the middle.
    """

    peak_N: float
    start_s: float
    end_s: float
    direction: tuple[float, float, float] = (0.0, 1.0, 0.0)

    def __post_init__(self) -> None:
        for name, bound in (("peak_N", 1e7), ("start_s", 1e6), ("end_s", 1e6)):
            if not (math.isfinite(getattr(self, name)) and abs(getattr(self, name)) <= bound):
                raise InputError(f"expected a number within ±{bound:g}", key=name)
        if isinstance(self.direction, tuple | list) and any(
            isinstance(c, bool) for c in self.direction
        ):
            raise InputError("expected three numbers, got a boolean", key="direction")
        if not self.end_s > self.start_s:
            raise InputError(f"must be after start_s ({self.start_s:g} s)", key="end_s")
        norm = math.sqrt(sum(c * c for c in self.direction))
        if len(self.direction) != 3 or not math.isfinite(norm) or norm == 0:
            raise InputError("expected a non-zero vector of 3 numbers", key="direction")
        object.__setattr__(self, "direction", tuple(c / norm for c in self.direction))

    def magnitude_N(self, t: float) -> float:
        return gust_magnitude(t, self.peak_N, self.start_s, self.end_s)


def gust_magnitude(t: float, peak_N: float, start_s: float, end_s: float) -> float:
    """:meth:`WindGust.magnitude_N` on plain numbers."""
    if not start_s < t < end_s:
        return 0.0
    u = (t - start_s) / (end_s - start_s)
    u = min(u, 1.0 - u)
    return peak_N / (2.0 * math.pi) * (4.0 * math.pi * u - math.sin(4.0 * math.pi * u))


def total_wind_N(gusts: tuple[WindGust, ...], t: float) -> tuple[float, float, float]:
    """Sum of all gusts at time ``t``, world vector (applied to each particle)."""
    x = y = z = 0.0
    for g in gusts:
        m = g.magnitude_N(t)
        x, y, z = x + m * g.direction[0], y + m * g.direction[1], z + m * g.direction[2]
    return x, y, z


def wind_series(gusts: tuple[WindGust, ...], t: Any) -> Any:
    """All gusts at sample times ``t`` (shape (n,)): world vectors, shape (3, n)."""
    t = np.asarray(t, dtype=float)
    out = np.zeros((3, t.size))
    for g in gusts:
        u = (t - g.start_s) / (g.end_s - g.start_s)
        u = np.minimum(u, 1.0 - u)
        inside = (t > g.start_s) & (t < g.end_s)
        m = np.where(
            inside, g.peak_N / (2 * math.pi) * (4 * math.pi * u - np.sin(4 * math.pi * u)), 0.0
        )
        out += np.outer(g.direction, m)
    return out
