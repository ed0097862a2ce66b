"""The general equations of motion on any guideway frame (MODEL.md, Kane's method).

Written as plain arithmetic on numbers or arrays, so the simulator's single-state call
and the tests' thousands of random states run the same lines.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from atn_viz.geometry.frames import world_vector

Vec = list[Any]


def _dot(a: Vec, b: Vec) -> Any:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Vec, b: Vec) -> Vec:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


class CabinKinematics(NamedTuple):
    """Arm axes, the cabin's partial velocity ``P`` and its velocity-dependent acceleration."""

    Ay: Vec
    Az: Vec
    P: Vec  # Sx − l_c (k × Az)
    a_C0: Vec  # ṡ² (k × Sx) − l_c [α0 × Az + ω_A × (ω_A × Az)]
    k_x_Sx: Vec  # k × Sx, the bogie's centripetal direction times curvature


def cabin_kinematics(
    rows: list[Vec], k: Vec, dk: Vec, s_dot: Any, cos_q: Any, sin_q: Any, q_dot: Any, l_c: float
) -> CabinKinematics:
    """MODEL.md "Kinematics" from the frame rows ``Sx, Sy, Sz`` and ``k, dk/ds`` (S components)."""
    Sx, Sy, Sz = rows
    Ay = [cos_q * Sy[i] + sin_q * Sz[i] for i in range(3)]
    Az = [-sin_q * Sy[i] + cos_q * Sz[i] for i in range(3)]
    kN = world_vector(k, rows)
    dkN = world_vector(dk, rows)
    k_x_Sx = _cross(kN, Sx)
    k_x_Az = _cross(kN, Az)
    P = [Sx[i] - l_c * k_x_Az[i] for i in range(3)]
    w_A = [s_dot * kN[i] + q_dot * Sx[i] for i in range(3)]
    v2 = s_dot * s_dot
    alpha0 = [v2 * dkN[i] + q_dot * s_dot * k_x_Sx[i] for i in range(3)]
    t1 = _cross(alpha0, Az)
    t2 = _cross(w_A, _cross(w_A, Az))
    a_C0 = [v2 * k_x_Sx[i] - l_c * (t1[i] + t2[i]) for i in range(3)]
    return CabinKinematics(Ay, Az, P, a_C0, k_x_Sx)


class MassForcing(NamedTuple):
    """``M [s̈, q̈]ᵀ = [f1 + F_P, f2 + T_A]`` with ``f`` free of the two inputs."""

    M11: Any
    M12: Any
    M22: Any
    f1: Any
    f2: Any


def general_mass_forcing(
    rows: list[Vec],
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
    """Mass matrix and forcing of the general model (MODEL.md, "Equations of motion").

    ``resistance_N`` is ``F_R(ṡ)``; ``arm_torque_Nm`` is ``c_c q̇ + T_f(q̇)`` (opposing the
    swing); ``wind_N`` the gust force on each particle as a world vector.
    """
    kin = cabin_kinematics(rows, k, dk, s_dot, cos_q, sin_q, q_dot, l_c)
    Sx = rows[0]
    # F_B·Sx with F_B = −F_R Sx + m_B g_vec + F_W, g_vec = (0, 0, −g)
    fb = -resistance_N - m_B * g * Sx[2] + _dot(wind_N, Sx)
    # F_C − m_C a_C0 with F_C = m_C g_vec + F_W
    fc = [wind_N[i] - m_C * kin.a_C0[i] for i in range(3)]
    fc[2] = fc[2] - m_C * g
    M11 = m_B + m_C * _dot(kin.P, kin.P)
    M12 = m_C * l_c * l_c * k[0]
    M22 = m_C * l_c * l_c + 0.0 * M11
    f1 = fb + _dot(fc, kin.P)
    f2 = l_c * _dot(fc, kin.Ay) - arm_torque_Nm
    return MassForcing(M11, M12, M22, f1, f2)


def solve_2x2(mf: MassForcing, F_P: Any, T_A: Any) -> tuple[Any, Any]:
    """``[s̈, q̈]`` from the mass matrix and forcing plus the inputs."""
    r1, r2 = mf.f1 + F_P, mf.f2 + T_A
    det = mf.M11 * mf.M22 - mf.M12 * mf.M12
    return (mf.M22 * r1 - mf.M12 * r2) / det, (mf.M11 * r2 - mf.M12 * r1) / det
