"""The planar closed form on a horizontal circle (the thesis's hand derivation, eq. 78 and 81).

Independent of the guideway machinery: the circle's frame is written down analytically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from atn_viz.dynamics.general import MassForcing, vehicle_arm_torque, vehicle_resistance
from atn_viz.errors import InputError
from atn_viz.geometry.frames import Vec
from atn_viz.geometry.guideway import Guideway


@dataclass(frozen=True)
class Circle:
    """A horizontal circle travelled from ``phase0_rad``: centre, signed curvature (+ left)."""

    centre_m: tuple[float, float, float]
    curvature_1pm: float
    phase0_rad: float

    @staticmethod
    def of(guideway: Guideway) -> Circle:
        """The circle a guideway is, or an :class:`InputError` if it is not one."""
        s = np.linspace(0.0, guideway.length_m, 257)
        fr = guideway.evaluate(s)
        kz = fr.k_1pm[:, 2]
        flat = np.abs(fr.k_1pm[:, :2]).max() < 1e-9 and np.abs(fr.grade).max() < 1e-12
        if not flat or np.ptp(kz) > 1e-9 * abs(kz[0]) + 1e-12 or abs(kz[0]) < 1e-9:
            raise InputError(
                f"the planar model needs a constant-radius horizontal guideway, and "
                f'"{guideway.name}" is not one (use "general")',
                key="vehicle.model",
            )
        kappa = float(np.mean(kz))
        p0, Sy0 = fr.position_m[0], fr.R[0, 1]
        centre = p0 + Sy0 / kappa
        phase0 = math.atan2(p0[1] - centre[1], p0[0] - centre[0])
        return Circle((float(centre[0]), float(centre[1]), float(p0[2])), kappa, phase0)

    def axes(self, s: Any) -> tuple[Vec, Vec]:
        """``Sx`` and ``Sy`` (world) at arc length ``s``; ``Sz = +z``."""
        return circle_axes(self.curvature_1pm, self.phase0_rad, s)

    def position(self, s: Any) -> list[Any]:
        phase = self.phase0_rad + self.curvature_1pm * s
        r = 1.0 / abs(self.curvature_1pm)
        return [
            self.centre_m[0] + r * np.cos(phase),
            self.centre_m[1] + r * np.sin(phase),
            self.centre_m[2] + 0.0 * phase,
        ]


def circle_axes(kappa: float, phase0_rad: float, s: Any) -> tuple[Vec, Vec]:
    """``Sx`` and ``Sy`` (world) at arc length ``s`` on a circle of signed curvature ``κ``."""
    phase = phase0_rad + kappa * s
    c, sn = np.cos(phase), np.sin(phase)
    sign = 1.0 if kappa > 0 else -1.0
    Sx = (-sign * sn, sign * c, 0.0 * c)
    Sy = (-c, -sn, 0.0 * c) if sign > 0 else (c, sn, 0.0 * c)
    return Sx, Sy


def planar_vehicle_mass_forcing(
    kappa: float,
    phase0_rad: float,
    s: Any,
    s_dot: Any,
    q: Any,
    q_dot: Any,
    p: tuple[float, ...],
    friction: tuple[float, ...] | None,
    wind_N: Vec,
) -> MassForcing:
    """:func:`planar_mass_forcing` with the resistance and arm torque of a vehicle
    (parameters ``p`` as :func:`~atn_viz.dynamics.general.vehicle_mass_forcing`'s)."""
    F_R, T_arm = vehicle_resistance(s_dot, p), vehicle_arm_torque(q_dot, p, friction)
    return planar_mass_forcing(
        kappa, phase0_rad, s, s_dot, q, q_dot, p[0], p[1], p[2], p[3], F_R, T_arm, wind_N
    )


def planar_mass_forcing(
    kappa: float,
    phase0_rad: float,
    s: Any,
    s_dot: Any,
    q: Any,
    q_dot: Any,
    m_B: float,
    m_C: float,
    l_c: float,
    g: float,
    resistance_N: Any,
    arm_torque_Nm: Any,
    wind_N: Vec,
) -> MassForcing:
    """docs/model.md's planar closed form as mass matrix and forcing, with ``κ = 1/r0`` signed.

    ``a = 1 − l_c κ sin q``; the hand derivation reads
    ``s̈ = (F_P − F_R + F_W·Sx (1 + a) + 2 l_c m_C κ cos q · a · q̇ ṡ) / (m_B + m_C a²)`` and
    ``q̈ = (T_A − c_c q̇ − T_f + l_c F_W·Ay)/(m_C l_c²) − (g/l_c) sin q − κ cos q · a · ṡ²/l_c``.
    """
    Sx, Sy = circle_axes(kappa, phase0_rad, s)
    sq, cq = np.sin(q), np.cos(q)
    a = 1.0 - l_c * kappa * sq
    w_sx = wind_N[0] * Sx[0] + wind_N[1] * Sx[1] + wind_N[2] * Sx[2]
    w_ay = cq * (wind_N[0] * Sy[0] + wind_N[1] * Sy[1]) + sq * wind_N[2]  # Ay = cos q Sy + sin q ẑ
    M11 = m_B + m_C * a * a
    M22 = m_C * l_c * l_c
    f1 = -resistance_N + w_sx * (1.0 + a) + 2.0 * l_c * m_C * kappa * cq * a * q_dot * s_dot
    f2 = -arm_torque_Nm + l_c * w_ay - M22 * ((g / l_c) * sq + kappa * cq * a * s_dot * s_dot / l_c)
    return MassForcing(M11, 0.0 * M11, M22 + 0.0 * M11, f1, f2)
