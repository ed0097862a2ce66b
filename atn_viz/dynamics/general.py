"""The general equations of motion on any guideway frame (docs/model.md, Kane's method).

Written as plain arithmetic on numbers or arrays, in tuples, so the simulator's
single-state call, the tests' thousands of random states and the compiled right-hand side
(:mod:`atn_viz.sim.compiled`) run the same lines.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from atn_viz.dynamics.forces import arm_friction_torque, davis_resistance
from atn_viz.geometry.frames import Rows, Vec, cross, dot, world_vector


class CabinKinematics(NamedTuple):
    """Arm axes, the cabin's partial velocity ``P`` and its velocity-dependent acceleration."""

    Ay: Vec
    Az: Vec
    P: Vec  # Sx − l_c (k × Az)
    a_C0: Vec  # ṡ² (k × Sx) − l_c [α0 × Az + ω_A × (ω_A × Az)]
    k_x_Sx: Vec  # k × Sx, the bogie's centripetal direction times curvature


def cabin_kinematics(
    rows: Rows, k: Vec, dk: Vec, s_dot: Any, cos_q: Any, sin_q: Any, q_dot: Any, l_c: float
) -> CabinKinematics:
    """docs/model.md "Kinematics", from the frame rows ``Sx, Sy, Sz`` and ``k, dk/ds``."""
    Sx, Sy, Sz = rows
    Ay = (
        cos_q * Sy[0] + sin_q * Sz[0],
        cos_q * Sy[1] + sin_q * Sz[1],
        cos_q * Sy[2] + sin_q * Sz[2],
    )
    Az = (
        cos_q * Sz[0] - sin_q * Sy[0],
        cos_q * Sz[1] - sin_q * Sy[1],
        cos_q * Sz[2] - sin_q * Sy[2],
    )
    kN = world_vector(k, rows)
    dkN = world_vector(dk, rows)
    k_x_Sx = cross(kN, Sx)
    k_x_Az = cross(kN, Az)
    P = (Sx[0] - l_c * k_x_Az[0], Sx[1] - l_c * k_x_Az[1], Sx[2] - l_c * k_x_Az[2])
    w_A = (
        s_dot * kN[0] + q_dot * Sx[0],
        s_dot * kN[1] + q_dot * Sx[1],
        s_dot * kN[2] + q_dot * Sx[2],
    )
    v2 = s_dot * s_dot
    qs = q_dot * s_dot
    alpha0 = (
        v2 * dkN[0] + qs * k_x_Sx[0],
        v2 * dkN[1] + qs * k_x_Sx[1],
        v2 * dkN[2] + qs * k_x_Sx[2],
    )
    t1 = cross(alpha0, Az)
    t2 = cross(w_A, cross(w_A, Az))
    a_C0 = (
        v2 * k_x_Sx[0] - l_c * (t1[0] + t2[0]),
        v2 * k_x_Sx[1] - l_c * (t1[1] + t2[1]),
        v2 * k_x_Sx[2] - l_c * (t1[2] + t2[2]),
    )
    return CabinKinematics(Ay, Az, P, a_C0, k_x_Sx)


class MassForcing(NamedTuple):
    """``M [s̈, q̈]ᵀ = [f1 + F_P, f2 + T_A]`` with ``f`` free of the two inputs."""

    M11: Any
    M12: Any
    M22: Any
    f1: Any
    f2: Any


def general_mass_forcing(
    rows: Rows,
    k: Vec,
    dk: Vec,
    s_dot: Any,
    cos_q: Any,
    sin_q: Any,
    q_dot: Any,
    m_B: float,
    m_C: float,
    l_c: float,
    g: float,
    resistance_N: Any,
    arm_torque_Nm: Any,
    wind_N: Vec,
) -> MassForcing:
    """Mass matrix and forcing of the general model (docs/model.md, "Equations of motion").

    ``resistance_N`` is ``F_R(ṡ)``; ``arm_torque_Nm`` is ``c_c q̇ + T_f(q̇)`` (opposing the
    swing); ``wind_N`` the gust force on each particle as a world vector.
    """
    kin = cabin_kinematics(rows, k, dk, s_dot, cos_q, sin_q, q_dot, l_c)
    Sx = rows[0]
    # F_B·Sx with F_B = −F_R Sx + m_B g_vec + F_W, g_vec = (0, 0, −g)
    fb = -resistance_N - m_B * g * Sx[2] + dot(wind_N, Sx)
    # F_C − m_C a_C0 with F_C = m_C g_vec + F_W
    a = kin.a_C0
    fc = (wind_N[0] - m_C * a[0], wind_N[1] - m_C * a[1], wind_N[2] - m_C * a[2] - m_C * g)
    M11 = m_B + m_C * dot(kin.P, kin.P)
    M12 = m_C * l_c * l_c * k[0]
    M22 = m_C * l_c * l_c + 0.0 * M11
    f1 = fb + dot(fc, kin.P)
    f2 = l_c * dot(fc, kin.Ay) - arm_torque_Nm
    return MassForcing(M11, M12, M22, f1, f2)


def vehicle_mass_forcing(
    rows: Rows,
    k: Vec,
    dk: Vec,
    s_dot: Any,
    cos_q: Any,
    sin_q: Any,
    q_dot: Any,
    p: tuple[float, ...],
    friction: tuple[float, ...] | None,
    wind_N: Vec,
) -> MassForcing:
    """:func:`general_mass_forcing` with the resistance and arm torque of a vehicle.

    ``p`` is :meth:`atn_viz.dynamics.vehicle.Vehicle.parameters`: masses, arm, gravity,
    Davis coefficients, arm damping; ``friction`` Makkar's six γ, or ``None``.
    """
    m_B, m_C, l_c, g = p[0], p[1], p[2], p[3]
    F_R, T_arm = vehicle_resistance(s_dot, p), vehicle_arm_torque(q_dot, p, friction)
    return general_mass_forcing(
        rows, k, dk, s_dot, cos_q, sin_q, q_dot, m_B, m_C, l_c, g, F_R, T_arm, wind_N
    )


def vehicle_resistance(s_dot: Any, p: tuple[float, ...]) -> Any:
    """``F_R(ṡ)`` of a vehicle with parameters ``p`` (see :func:`vehicle_mass_forcing`)."""
    return davis_resistance(s_dot, p[4], p[5], p[6])


def vehicle_arm_torque(q_dot: Any, p: tuple[float, ...], friction: tuple[float, ...] | None) -> Any:
    """``c_c q̇ + T_f(q̇)``: what the arm's damping and friction take from the swing."""
    return p[7] * q_dot + arm_friction_torque(q_dot, p[2], p[1], p[3], friction)


def solve_2x2(mf: MassForcing, F_P: Any, T_A: Any) -> tuple[Any, Any]:
    """``[s̈, q̈]`` from the mass matrix and forcing plus the inputs."""
    r1, r2 = mf.f1 + F_P, mf.f2 + T_A
    det = mf.M11 * mf.M22 - mf.M12 * mf.M12
    return (mf.M22 * r1 - mf.M12 * r2) / det, (mf.M11 * r2 - mf.M12 * r1) / det
