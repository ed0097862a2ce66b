"""What a run's outputs are at one sample, from its state, its accelerations and the frame
there: plain arithmetic on numbers or arrays, so the reference path runs it on a run's
arrays and the compiled engine (:func:`atn_viz.sim.compiled.outputs_at`) in its loop over
the samples, the same lines.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from atn_viz.dynamics.general import cabin_kinematics
from atn_viz.dynamics.suspended import state_parts, suspended_cabin, suspended_energy
from atn_viz.geometry.frames import Rows, Vec, dot


def cabin_outputs(
    rows: Rows,
    k: Vec,
    dk: Vec,
    z_B: Any,
    s_dot: Any,
    cos_q: Any,
    sin_q: Any,
    q_dot: Any,
    s_dd: Any,
    q_dd: Any,
    vehicle: tuple[float, float, float, float],
) -> tuple[Any, Any, Any, Any, Any, Any, Any]:
    """The cabin's specific force and the run's energy and reactions (docs/model.md).

    ``vehicle`` is ``(m_B, m_C, l_c, g)``; ``z_B`` the bogie's height. Returns
    ``lateral, vertical, longitudinal`` (the specific force ``a_C − g`` along ``Ay, Az,
    Ax``, m/s²), ``energy_J``, the horizontal and vertical reactions (m/s²) and the cabin's
    roll rate in the world ``q̇ + ṡ k_x`` (rad/s).
    """
    m_B, m_C, l_c, g = vehicle
    kin = cabin_kinematics(rows, k, dk, s_dot, cos_q, sin_q, q_dot, l_c)
    P, Ay, Az, a_C0 = kin.P, kin.Ay, kin.Az, kin.a_C0
    f = (  # a_C − g_vec, a_C = s̈ P + q̈ l_c Ay + a_C0
        s_dd * P[0] + q_dd * l_c * Ay[0] + a_C0[0],
        s_dd * P[1] + q_dd * l_c * Ay[1] + a_C0[1],
        s_dd * P[2] + q_dd * l_c * Ay[2] + a_C0[2] + g,
    )
    v_C = (
        s_dot * P[0] + l_c * q_dot * Ay[0],
        s_dot * P[1] + l_c * q_dot * Ay[1],
        s_dot * P[2] + l_c * q_dot * Ay[2],
    )
    z_C = z_B - l_c * Az[2]
    energy = (
        0.5 * m_B * s_dot**2
        + 0.5 * m_C * (v_C[0] ** 2 + v_C[1] ** 2 + v_C[2] ** 2)
        + g * (m_B * z_B + m_C * z_C)
    )
    kappa = abs(k[2])
    aq = abs(sin_q)
    centripetal = s_dot**2 * kappa * (1.0 + l_c * kappa * aq)
    return (
        dot(f, Ay),
        dot(f, Az),
        dot(f, rows[0]),
        energy,
        -centripetal * cos_q + g * aq,
        centripetal * aq + g * cos_q,
        q_dot + s_dot * k[0],
    )


def suspended_cabin_outputs(
    rows: Rows,
    k: Vec,
    dk: Vec,
    z_B: Any,
    y: Any,
    acc: tuple[Any, Any, Any, Any, Any],
    p: tuple[float, ...],
    susp: tuple[float, ...],
) -> tuple[Any, Any, Any, Any, Any, Any, Any]:
    """:func:`cabin_outputs` of a suspended plant (docs/model.md, "Suspension") at states
    ``y`` (``suspended.STATE``) with accelerations ``acc``: the specific force along the
    cabin's own axes and its roll rate (:func:`~atn_viz.dynamics.suspended.suspended_cabin`),
    the energy with the rotor and springs, the reactions with the cabin's roll ``φ``.
    ``p`` is ``Vehicle.parameters``."""
    _, _, s_dot, _, phi, phi_dot, _, _, _, _ = state_parts(y, susp)
    vehicle = (p[0], p[1], p[2], p[3])
    rigid = cabin_outputs(
        rows, k, dk, z_B, s_dot, np.cos(phi), np.sin(phi), phi_dot, acc[0], acc[2], vehicle
    )
    lateral, vertical, longitudinal, roll_rate = suspended_cabin(
        rows, k, dk, y, acc, p[2], p[3], susp
    )
    energy = suspended_energy(rows, k, dk, z_B, y, p, susp)
    return lateral, vertical, longitudinal, energy, rigid[4], rigid[5], roll_rate
