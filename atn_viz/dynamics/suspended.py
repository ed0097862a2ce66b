"""The general model with passive suspension (docs/model.md, "Suspension"): the cabin's
pitch, the tilt drive's roll compliance and the hanger's bounce, by Kane's method in closed form.

Plain arithmetic on numbers or arrays, in tuples, as :mod:`atn_viz.dynamics.general`:
tests run it on thousands of random states, the simulator on one. With every joint absent
it is the rigid model (:func:`rigid_projection` shows how, and tests hold it to 1e-12).

Generalized speeds ``u = (ṡ, q̇, φ̇, θ̇, ḃ)``: bogie, tilt actuator, cabin roll, pitch,
bounce. The cabin's partial velocities for ``φ̇, θ̇, ḃ`` are along ``Ay, −Hx, −Hz``,
mutually perpendicular, and the actuator is a pure rotor, so the mass matrix is an arrow:
a full first row and column (``ṡ``) and a diagonal (:func:`solve_arrow`).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from atn_viz.dynamics.general import vehicle_arm_torque, vehicle_resistance
from atn_viz.geometry.frames import Rows, Vec, cross, dot, world_vector

#: dofs of the suspended model, in the order of its generalized speeds
DOFS = ("s", "q", "phi", "theta", "b")


class SuspendedKinematics(NamedTuple):
    """Cabin frame axes, partial velocities and velocity-dependent acceleration."""

    Ay: Vec  # the arm's lateral axis (the pitch hinge's axis)
    Hx: Vec  # the hanger's fore-and-aft axis
    Hz: Vec  # the hanger's axis, cabin to bogie
    P_s: Vec  # Sx − L (k × Hz)
    P_phi: Vec  # L cos θ Ay
    P_theta: Vec  # −L Hx
    P_b: Vec  # −Hz
    a_C0: Vec  # a_C at u̇ = 0
    v_C: Vec  # the cabin's velocity


def suspended_kinematics(
    rows: Rows,
    k: Vec,
    dk: Vec,
    s_dot: Any,
    cos_phi: Any,
    sin_phi: Any,
    phi_dot: Any,
    cos_th: Any,
    sin_th: Any,
    th_dot: Any,
    b: Any,
    b_dot: Any,
    l_c: float,
) -> SuspendedKinematics:
    """docs/model.md "Suspension": ``r_C = r_B − (l_c + b) Hz`` with ``A`` the guideway
    frame rolled by the cabin's roll ``φ`` about ``Sx`` and ``H`` that pitched by ``θ``
    about ``Ay``: ``Hx = cos θ Sx − sin θ Az``, ``Hz = sin θ Sx + cos θ Az``."""
    Sx, Sy, Sz = rows
    Ay = (
        cos_phi * Sy[0] + sin_phi * Sz[0],
        cos_phi * Sy[1] + sin_phi * Sz[1],
        cos_phi * Sy[2] + sin_phi * Sz[2],
    )
    Az = (
        cos_phi * Sz[0] - sin_phi * Sy[0],
        cos_phi * Sz[1] - sin_phi * Sy[1],
        cos_phi * Sz[2] - sin_phi * Sy[2],
    )
    Hx = (
        cos_th * Sx[0] - sin_th * Az[0],
        cos_th * Sx[1] - sin_th * Az[1],
        cos_th * Sx[2] - sin_th * Az[2],
    )
    Hz = (
        sin_th * Sx[0] + cos_th * Az[0],
        sin_th * Sx[1] + cos_th * Az[1],
        sin_th * Sx[2] + cos_th * Az[2],
    )
    L = l_c + b
    kN = world_vector(k, rows)
    dkN = world_vector(dk, rows)
    k_x_Sx = cross(kN, Sx)
    k_x_Hz = cross(kN, Hz)
    k_x_Ay = cross(kN, Ay)
    P_s = (Sx[0] - L * k_x_Hz[0], Sx[1] - L * k_x_Hz[1], Sx[2] - L * k_x_Hz[2])
    Lc = L * cos_th
    P_phi = (Lc * Ay[0], Lc * Ay[1], Lc * Ay[2])
    P_theta = (-L * Hx[0], -L * Hx[1], -L * Hx[2])
    P_b = (-Hz[0], -Hz[1], -Hz[2])
    # ω_H = ṡ k + φ̇ Sx + θ̇ Ay; α_H = s̈ k + φ̈ Sx + θ̈ Ay + α0
    w_H = (
        s_dot * kN[0] + phi_dot * Sx[0] + th_dot * Ay[0],
        s_dot * kN[1] + phi_dot * Sx[1] + th_dot * Ay[1],
        s_dot * kN[2] + phi_dot * Sx[2] + th_dot * Ay[2],
    )
    v2 = s_dot * s_dot
    ps = phi_dot * s_dot
    ts, tp = th_dot * s_dot, th_dot * phi_dot
    alpha0 = (  # ṡ² dk/ds + φ̇ ṡ (k × Sx) + θ̇ (ṡ k × Ay + φ̇ Az)
        v2 * dkN[0] + ps * k_x_Sx[0] + ts * k_x_Ay[0] + tp * Az[0],
        v2 * dkN[1] + ps * k_x_Sx[1] + ts * k_x_Ay[1] + tp * Az[1],
        v2 * dkN[2] + ps * k_x_Sx[2] + ts * k_x_Ay[2] + tp * Az[2],
    )
    w_x_Hz = cross(w_H, Hz)
    t1 = cross(alpha0, Hz)
    t2 = cross(w_H, w_x_Hz)
    a_C0 = (  # ṡ² (k × Sx) − 2 ḃ ω_H × Hz − L [α0 × Hz + ω_H × (ω_H × Hz)]
        v2 * k_x_Sx[0] - 2.0 * b_dot * w_x_Hz[0] - L * (t1[0] + t2[0]),
        v2 * k_x_Sx[1] - 2.0 * b_dot * w_x_Hz[1] - L * (t1[1] + t2[1]),
        v2 * k_x_Sx[2] - 2.0 * b_dot * w_x_Hz[2] - L * (t1[2] + t2[2]),
    )
    v_C = (
        s_dot * P_s[0] + phi_dot * P_phi[0] + th_dot * P_theta[0] + b_dot * P_b[0],
        s_dot * P_s[1] + phi_dot * P_phi[1] + th_dot * P_theta[1] + b_dot * P_b[1],
        s_dot * P_s[2] + phi_dot * P_phi[2] + th_dot * P_theta[2] + b_dot * P_b[2],
    )
    return SuspendedKinematics(Ay, Hx, Hz, P_s, P_phi, P_theta, P_b, a_C0, v_C)


class ArrowMassForcing(NamedTuple):
    """``M u̇ = f + inputs`` with ``M`` an arrow: ``M_ss``, the first row ``c_*`` and the
    diagonal ``D_*`` over ``(q, φ, θ, b)``; ``f`` free of the two inputs."""

    M_ss: Any
    c_q: Any
    c_phi: Any
    c_theta: Any
    c_b: Any
    D_q: Any
    D_phi: Any
    D_theta: Any
    D_b: Any
    f_s: Any
    f_q: Any
    f_phi: Any
    f_theta: Any
    f_b: Any


def suspended_mass_forcing(
    rows: Rows,
    k: Vec,
    dk: Vec,
    s_dot: Any,
    q: Any,
    q_dot: Any,
    phi: Any,
    cos_phi: Any,
    sin_phi: Any,
    phi_dot: Any,
    theta: Any,
    cos_th: Any,
    sin_th: Any,
    th_dot: Any,
    b: Any,
    b_dot: Any,
    m_B: float,
    m_C: float,
    l_c: float,
    g: float,
    resistance_N: Any,
    arm_torque_Nm: Any,
    wind_N: Vec,
    susp: tuple[float, ...],
) -> ArrowMassForcing:
    """Mass matrix and forcing of the suspended model (docs/model.md, "Suspension").

    ``susp`` is :attr:`atn_viz.dynamics.vehicle.Suspension.parameters`; an absent joint's
    row is left out by :func:`solve_arrow` (without roll compliance the actuator is the
    arm, ``q = φ``, and the actuator's inertia is zero). ``arm_torque_Nm`` is the pivot
    bearing's ``c_c φ̇ + T_f(φ̇)``, ``resistance_N`` is ``F_R(ṡ)``, ``wind_N`` the gust on
    each particle (world).
    """
    roll, k_r, c_r, J_A = susp[0], susp[1], susp[2], susp[3]
    k_p, c_p, k_h, c_h = susp[5], susp[6], susp[8], susp[9]
    kin = suspended_kinematics(
        rows, k, dk, s_dot, cos_phi, sin_phi, phi_dot, cos_th, sin_th, th_dot, b, b_dot, l_c
    )
    Sx = rows[0]
    fb = -resistance_N - m_B * g * Sx[2] + dot(wind_N, Sx)
    a = kin.a_C0
    fc = (wind_N[0] - m_C * a[0], wind_N[1] - m_C * a[1], wind_N[2] - m_C * a[2] - m_C * g)
    J = J_A * roll  # the actuator is a rotor of its own only with roll compliance
    kx, dkx = k[0], dk[0]
    tau_r = roll * (k_r * (q - phi) + c_r * (q_dot - phi_dot))  # the roll spring, on the cabin
    L = l_c + b
    v2 = s_dot * s_dot
    zero = 0.0 * s_dot
    return ArrowMassForcing(
        M_ss=m_B + m_C * dot(kin.P_s, kin.P_s) + J * kx * kx,
        c_q=J * kx + zero,
        c_phi=m_C * dot(kin.P_s, kin.P_phi),
        c_theta=m_C * dot(kin.P_s, kin.P_theta),
        c_b=m_C * dot(kin.P_s, kin.P_b),
        D_q=J + zero,
        D_phi=m_C * L * L * cos_th * cos_th,
        D_theta=m_C * L * L + zero,
        D_b=m_C + zero,
        f_s=fb + dot(fc, kin.P_s) - J * kx * v2 * dkx,
        f_q=-tau_r - J * v2 * dkx,
        f_phi=dot(fc, kin.P_phi) + tau_r - arm_torque_Nm,
        f_theta=dot(fc, kin.P_theta) - k_p * theta - c_p * th_dot,
        # the hanger's tension: the cabin's weight (its preload, so b = 0 at rest) and the spring
        f_b=dot(fc, kin.P_b) - (m_C * g + k_h * b + c_h * b_dot),
    )


def solve_arrow(
    mf: ArrowMassForcing, F_P: Any, T_A: Any, susp: tuple[float, ...]
) -> tuple[Any, Any, Any, Any, Any]:
    """``(s̈, q̈, φ̈, θ̈, b̈)`` from the arrow system plus the inputs, by the Schur complement
    of the diagonal: ``s̈ = (f_s − Σ c_i f_i / D_i) / (M_ss − Σ c_i² / D_i)``, then
    ``ü_i = (f_i − c_i s̈) / D_i``. An absent joint's acceleration is zero; without roll
    compliance ``T_A`` drives the arm's row and ``q̈ = φ̈``."""
    roll, pitch, bounce = susp[0] > 0.0, susp[4] > 0.0, susp[7] > 0.0
    r_s = mf.f_s + F_P
    r_phi = mf.f_phi if roll else mf.f_phi + T_A
    r_q = mf.f_q + T_A
    num = r_s - mf.c_phi * r_phi / mf.D_phi
    den = mf.M_ss - mf.c_phi * mf.c_phi / mf.D_phi
    if roll:
        num = num - mf.c_q * r_q / mf.D_q
        den = den - mf.c_q * mf.c_q / mf.D_q
    if pitch:
        num = num - mf.c_theta * mf.f_theta / mf.D_theta
        den = den - mf.c_theta * mf.c_theta / mf.D_theta
    if bounce:
        num = num - mf.c_b * mf.f_b / mf.D_b
        den = den - mf.c_b * mf.c_b / mf.D_b
    s_dd = num / den
    phi_dd = (r_phi - mf.c_phi * s_dd) / mf.D_phi
    q_dd = (r_q - mf.c_q * s_dd) / mf.D_q if roll else phi_dd
    zero = 0.0 * s_dd
    th_dd = (mf.f_theta - mf.c_theta * s_dd) / mf.D_theta if pitch else zero
    b_dd = (mf.f_b - mf.c_b * s_dd) / mf.D_b if bounce else zero
    return s_dd, q_dd, phi_dd, th_dd, b_dd


#: the suspended state: the rigid one's four first, then the joints' positions and rates
STATE = ("s", "q", "s_dot", "q_dot", "phi", "theta", "b", "phi_dot", "theta_dot", "b_dot")


def state_parts(y: Any, susp: tuple[float, ...]) -> tuple[Any, ...]:
    """``(s, q, ṡ, q̇, φ, φ̇, θ, θ̇, b, ḃ)`` of a state laid out as :data:`STATE` (a row
    per entry for many states); without roll compliance the arm's angle is ``q`` (``y``'s
    ``φ`` entries are then ignored)."""
    roll = susp[0] > 0.0
    phi = y[4] if roll else y[1]
    phi_dot = y[7] if roll else y[3]
    return y[0], y[1], y[2], y[3], phi, phi_dot, y[5], y[8], y[6], y[9]


def suspended_accelerations(
    rows: Rows,
    k: Vec,
    dk: Vec,
    y: Any,
    p: tuple[float, ...],
    susp: tuple[float, ...],
    friction: tuple[float, ...] | None,
    wind_N: Vec,
    F_P: Any,
    T_A: Any,
) -> tuple[Any, Any, Any, Any, Any]:
    """``(s̈, q̈, φ̈, θ̈, b̈)`` of a vehicle at the state ``y`` (:data:`STATE`; numbers, or
    arrays of states); ``p`` is ``Vehicle.parameters``."""
    m_B, m_C, l_c, g = p[0], p[1], p[2], p[3]
    _, q, s_dot, q_dot, phi, phi_dot, theta, th_dot, b, b_dot = state_parts(y, susp)
    mf = suspended_mass_forcing(
        rows,
        k,
        dk,
        s_dot,
        q,
        q_dot,
        phi,
        np.cos(phi),
        np.sin(phi),
        phi_dot,
        theta,
        np.cos(theta),
        np.sin(theta),
        th_dot,
        b,
        b_dot,
        m_B,
        m_C,
        l_c,
        g,
        vehicle_resistance(s_dot, p),
        vehicle_arm_torque(phi_dot, p, friction),
        wind_N,
        susp,
    )
    return solve_arrow(mf, F_P, T_A, susp)


def state_rate(y: Any, acc: tuple[Any, Any, Any, Any, Any]) -> list[Any]:
    """``dy/dt`` of a state laid out as :data:`STATE` from its accelerations."""
    return [y[2], y[3], acc[0], acc[1], y[7], y[8], y[9], acc[2], acc[3], acc[4]]


def rigid_projection(mf: ArrowMassForcing) -> tuple[Any, Any, Any, Any, Any]:
    """The arrow system projected on the rigid model's speeds ``u = C (ṡ, q̇)`` with
    ``C`` taking ``q̇`` to both ``q̇`` and ``φ̇`` and none to ``θ̇, ḃ``: ``Cᵀ M C`` and
    ``Cᵀ f`` as ``(M11, M12, M22, f1, f2)``. At ``θ = b = 0, φ = q`` this is Kane's
    rigid model (:func:`atn_viz.dynamics.general.general_mass_forcing`): the internal
    springs cancel and what is left is the constrained system's equations."""
    return (
        mf.M_ss,
        mf.c_q + mf.c_phi,
        mf.D_q + mf.D_phi,
        mf.f_s,
        mf.f_q + mf.f_phi,
    )


def state_kinematics(
    rows: Rows, k: Vec, dk: Vec, y: Any, l_c: float, susp: tuple[float, ...]
) -> SuspendedKinematics:
    """:func:`suspended_kinematics` at the state ``y`` (:data:`STATE`)."""
    _, _, s_dot, _, phi, phi_dot, theta, th_dot, b, b_dot = state_parts(y, susp)
    return suspended_kinematics(
        rows,
        k,
        dk,
        s_dot,
        np.cos(phi),
        np.sin(phi),
        phi_dot,
        np.cos(theta),
        np.sin(theta),
        th_dot,
        b,
        b_dot,
        l_c,
    )


def suspended_energy(
    rows: Rows,
    k: Vec,
    dk: Vec,
    z_B: Any,
    y: Any,
    p: tuple[float, ...],
    susp: tuple[float, ...],
) -> Any:
    """The mechanical energy at the state ``y`` (:data:`STATE`), J:
    ``½ m_B ṡ² + ½ m_C |v_C|² + ½ J_A (q̇ + ṡ k_x)² + g (m_B z_B + m_C z_C)`` and the
    springs' ``½ k_r (q − φ)² + ½ k_p θ² + m_C g b + ½ k_h b²`` (the hanger's preload is
    the cabin's weight)."""
    m_B, m_C, l_c, g = p[0], p[1], p[2], p[3]
    _, q, s_dot, q_dot, phi, _, theta, _, b, _ = state_parts(y, susp)
    kin = state_kinematics(rows, k, dk, y, l_c, susp)
    v = kin.v_C
    z_C = z_B - (l_c + b) * kin.Hz[2]
    spin = q_dot + s_dot * k[0]
    return (
        0.5 * m_B * s_dot * s_dot
        + 0.5 * m_C * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        + 0.5 * susp[3] * susp[0] * spin * spin
        + g * (m_B * z_B + m_C * z_C)
        + 0.5 * susp[1] * susp[0] * (q - phi) ** 2
        + 0.5 * susp[5] * theta * theta
        + susp[7] * (m_C * g * b + 0.5 * susp[8] * b * b)
    )


def suspended_cabin(
    rows: Rows,
    k: Vec,
    dk: Vec,
    y: Any,
    acc: tuple[Any, Any, Any, Any, Any],
    l_c: float,
    g: float,
    susp: tuple[float, ...],
) -> tuple[Any, Any, Any, Any]:
    """What the passenger feels at the state ``y`` (:data:`STATE`) with accelerations
    ``acc``: the specific force ``a_C − g_vec`` along the cabin's own axes ``Ay, Hz, Hx``
    (lateral, vertical, longitudinal, m/s²) and its roll rate in the world ``ω_H·Hx`` (rad/s)."""
    _, _, s_dot, _, _, phi_dot, theta, _, _, _ = state_parts(y, susp)
    kin = state_kinematics(rows, k, dk, y, l_c, susp)
    s_dd, _, phi_dd, th_dd, b_dd = acc
    P_s, P_phi, P_th, P_b, a0 = kin.P_s, kin.P_phi, kin.P_theta, kin.P_b, kin.a_C0
    f = (
        s_dd * P_s[0] + phi_dd * P_phi[0] + th_dd * P_th[0] + b_dd * P_b[0] + a0[0],
        s_dd * P_s[1] + phi_dd * P_phi[1] + th_dd * P_th[1] + b_dd * P_b[1] + a0[1],
        s_dd * P_s[2] + phi_dd * P_phi[2] + th_dd * P_th[2] + b_dd * P_b[2] + a0[2] + g,
    )
    kN = world_vector(k, rows)
    roll_rate = s_dot * dot(kN, kin.Hx) + phi_dot * np.cos(theta)
    return dot(f, kin.Ay), dot(f, kin.Hz), dot(f, kin.Hx), roll_rate
