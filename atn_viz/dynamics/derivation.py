"""The equations of motion derived with ``sympy.physics.mechanics.KanesMethod``.

The open counterpart of the thesis's MotionGenesis derivation: the guideway frame enters
as nine functions ``R_ij(t)``, with the chain rule ``dR/dt = ṡ dR/ds`` and
``d(dR/ds)/dt = ṡ d²R/ds²`` substituted, so the result takes ``R``, ``dR/ds`` and
``d²R/ds²`` as inputs. For verification and for anyone changing the model; the
simulator's fast path never imports sympy.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import Any

import numpy as np


@lru_cache(maxsize=1)
def derive() -> tuple[Any, Any, tuple[Any, ...]]:
    """Symbolic mass matrix ``M`` (2×2) and forcing ``F`` (2), and their argument symbols.

    Arguments, in order: ``R (9), D = dR/ds (9), E = d²R/ds² (9), s_dot, q, q_dot, m_B,
    m_C, l_c, g, F_P, T_A, F_R, T_arm, W (3)`` where ``T_arm = c_c q̇ + T_f`` and ``W`` is
    the wind force on each particle (world components).
    """
    import sympy as sp
    from sympy.physics.mechanics import KanesMethod, Particle, Point, ReferenceFrame, dynamicsymbols

    t = dynamicsymbols._t
    s, q = dynamicsymbols("s q")
    u1, u2 = dynamicsymbols("u1 u2")
    Rf = [[dynamicsymbols(f"R{i}{j}") for j in range(3)] for i in range(3)]
    Df = [[dynamicsymbols(f"D{i}{j}") for j in range(3)] for i in range(3)]
    R = [[sp.Symbol(f"r{i}{j}") for j in range(3)] for i in range(3)]
    D = [[sp.Symbol(f"d{i}{j}") for j in range(3)] for i in range(3)]
    E = [[sp.Symbol(f"e{i}{j}") for j in range(3)] for i in range(3)]
    m_B, m_C, l_c, g = sp.symbols("m_B m_C l_c g", positive=True)
    F_P, T_A, F_R, T_arm = sp.symbols("F_P T_A F_R T_arm")
    W = sp.symbols("W_x W_y W_z")
    sd, qv, qd = sp.symbols("s_dot q_val q_dot")

    N = ReferenceFrame("N")

    def vec(c: list[Any]) -> Any:
        return c[0] * N.x + c[1] * N.y + c[2] * N.z

    Sx, Sy, Sz = (vec(Rf[i]) for i in range(3))
    # the guideway frame S and the arm frame A, as frames for the torques
    dSx, dSy, dSz = (vec(Df[i]) for i in range(3))
    # Darboux vector from k_x = dSy·Sz, k_y = dSz·Sx, k_z = dSx·Sy (per metre)
    kvec = (dSy.dot(Sz)) * Sx + (dSz.dot(Sx)) * Sy + (dSx.dot(Sy)) * Sz
    S = ReferenceFrame("S")
    S.set_ang_vel(N, u1 * kvec)
    A = ReferenceFrame("A")
    A.set_ang_vel(N, u1 * kvec + u2 * Sx)

    origin = Point("O")
    origin.set_vel(N, 0)
    B = Point("B")
    B.set_vel(N, u1 * Sx)
    Az = -sp.sin(q) * Sy + sp.cos(q) * Sz
    # r_C = r_B − l_c Az: differentiate, then apply the chain rule dR/dt = ṡ dR/ds
    chain_R = {sp.Derivative(Rf[i][j], t): u1 * Df[i][j] for i in range(3) for j in range(3)}
    dAz = Az.dt(N).subs(chain_R).subs({q.diff(t): u2})
    C = Point("C")
    C.set_vel(N, u1 * Sx - l_c * dAz)

    g_vec = -g * N.z
    wind = vec(list(W))
    loads = [
        (B, (F_P - F_R) * Sx + m_B * g_vec + wind),
        (C, m_C * g_vec + wind),
        (A, (T_A - T_arm) * Sx),
        (S, -(T_A - T_arm) * Sx),
    ]
    bodies = [Particle("pB", B, m_B), Particle("pC", C, m_C)]
    kane = KanesMethod(N, q_ind=[s, q], u_ind=[u1, u2], kd_eqs=[s.diff(t) - u1, q.diff(t) - u2])
    kane.kanes_equations(bodies, loads)

    subs, plain = _frame_substitutions(Rf, Df, R, D, E, u1)
    plain.update({u1: sd, u2: qd, q: qv})
    M = kane.mass_matrix.subs(subs).subs(plain)
    F = kane.forcing.subs(subs).subs({s.diff(t): u1, q.diff(t): u2}).subs(subs).subs(plain)
    args = (*_flat(R), *_flat(D), *_flat(E), sd, qv, qd, m_B, m_C, l_c, g, F_P, T_A, F_R, T_arm, *W)
    return M, F, args


def _frame_substitutions(
    Rf: Any, Df: Any, R: Any, D: Any, E: Any, s_dot: Any
) -> tuple[dict[Any, Any], dict[Any, Any]]:
    """The chain rule ``dR/dt = ṡ D``, ``dD/dt = ṡ E``, and the functions ``R(t), D(t)``
    as the plain symbols the results take."""
    import sympy as sp
    from sympy.physics.mechanics import dynamicsymbols

    t = dynamicsymbols._t
    subs: dict[Any, Any] = {}
    for i in range(3):
        for j in range(3):
            subs[sp.Derivative(Df[i][j], t)] = s_dot * E[i][j]
            subs[sp.Derivative(Rf[i][j], t)] = s_dot * D[i][j]
    plain = {Rf[i][j]: R[i][j] for i in range(3) for j in range(3)}
    plain.update({Df[i][j]: D[i][j] for i in range(3) for j in range(3)})
    return subs, plain


def _flat(m: list[list[Any]]) -> list[Any]:
    return [x for row in m for x in row]


@lru_cache(maxsize=1)
def numeric() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """``f(*args) -> (M (2, 2), F (2,))`` from :func:`derive` through ``sympy.lambdify``."""
    return _lambdified(*derive())


def _lambdified(M: Any, F: Any, args: tuple[Any, ...]) -> Callable[..., Any]:
    import sympy as sp

    fM = sp.lambdify(args, M, modules="numpy", cse=True)
    fF = sp.lambdify(args, F, modules="numpy", cse=True)

    def evaluate(*values: Any) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(fM(*values), dtype=float), np.asarray(fF(*values), dtype=float)

    return evaluate


def sympy_accelerations(
    R: Any,
    dR: Any,
    d2R: Any,
    s_dot: float,
    q: float,
    q_dot: float,
    m_B: float,
    m_C: float,
    l_c: float,
    g: float,
    F_P: float,
    T_A: float,
    F_R: float,
    T_arm: float,
    wind_N: Any,
) -> tuple[float, float]:
    """``s̈, q̈`` from the derived equations at one state; ``R, dR, d2R`` shape (3, 3)."""
    M, F = numeric()(
        *np.ravel(R),
        *np.ravel(dR),
        *np.ravel(d2R),
        s_dot,
        q,
        q_dot,
        m_B,
        m_C,
        l_c,
        g,
        F_P,
        T_A,
        F_R,
        T_arm,
        *wind_N,
    )
    acc = np.linalg.solve(M.reshape(2, 2), F.reshape(2))
    return float(acc[0]), float(acc[1])


@lru_cache(maxsize=1)
def derive_suspended() -> tuple[Any, Any, tuple[Any, ...]]:
    """The suspended model's mass matrix ``M`` (5×5) and forcing ``F`` (5) over the speeds
    ``(ṡ, q̇, φ̇, θ̇, ḃ)`` (docs/model.md, "Suspension"), and their argument symbols.

    Arguments, in order: ``R (9), D (9), E (9), s_dot, q, q_dot, phi, phi_dot, theta,
    theta_dot, b, b_dot, m_B, m_C, l_c, g, J_A, k_r, c_r, k_p, c_p, k_h, c_h, F_P, T_A,
    F_R, T_arm, W (3)`` with ``T_arm`` the pivot bearing's torque on the cabin's roll. Every
    joint is in; the hand form's absent joints are its rows left out.
    """
    import sympy as sp
    from sympy.physics.mechanics import (
        KanesMethod,
        Particle,
        Point,
        ReferenceFrame,
        RigidBody,
        dynamicsymbols,
    )

    t = dynamicsymbols._t
    s, q, phi, th, b = dynamicsymbols("s q phi theta b")
    u = dynamicsymbols("u1:6")
    Rf = [[dynamicsymbols(f"R{i}{j}") for j in range(3)] for i in range(3)]
    Df = [[dynamicsymbols(f"D{i}{j}") for j in range(3)] for i in range(3)]
    R = [[sp.Symbol(f"r{i}{j}") for j in range(3)] for i in range(3)]
    D = [[sp.Symbol(f"d{i}{j}") for j in range(3)] for i in range(3)]
    E = [[sp.Symbol(f"e{i}{j}") for j in range(3)] for i in range(3)]
    m_B, m_C, l_c, g, J_A = sp.symbols("m_B m_C l_c g J_A", positive=True)
    k_r, c_r, k_p, c_p, k_h, c_h = sp.symbols("k_r c_r k_p c_p k_h c_h")
    F_P, T_A, F_R, T_arm = sp.symbols("F_P T_A F_R T_arm")
    W = sp.symbols("W_x W_y W_z")
    values = sp.symbols("s_dot q_val q_dot phi_val phi_dot th_val th_dot b_val b_dot")

    N = ReferenceFrame("N")

    def vec(c: list[Any]) -> Any:
        return c[0] * N.x + c[1] * N.y + c[2] * N.z

    Sx, Sy, Sz = (vec(Rf[i]) for i in range(3))
    dSx, dSy, dSz = (vec(Df[i]) for i in range(3))
    kvec = (dSy.dot(Sz)) * Sx + (dSz.dot(Sx)) * Sy + (dSx.dot(Sy)) * Sz
    Ay = sp.cos(phi) * Sy + sp.sin(phi) * Sz
    Az = -sp.sin(phi) * Sy + sp.cos(phi) * Sz
    Hz = sp.sin(th) * Sx + sp.cos(th) * Az
    # the bodies' frames, for the torques and the rotor: bogie S, actuator Q, arm A, hanger H
    S, Q, A, H = (ReferenceFrame(n) for n in "SQAH")
    S.set_ang_vel(N, u[0] * kvec)
    Q.set_ang_vel(N, u[0] * kvec + u[1] * Sx)
    A.set_ang_vel(N, u[0] * kvec + u[2] * Sx)
    H.set_ang_vel(N, u[0] * kvec + u[2] * Sx + u[3] * Ay)

    origin = Point("O")
    origin.set_vel(N, 0)
    B = Point("B")
    B.set_vel(N, u[0] * Sx)
    # r_C = r_B − (l_c + b) Hz, differentiated with the chain rule dR/dt = ṡ dR/ds
    chain_R = {sp.Derivative(Rf[i][j], t): u[0] * Df[i][j] for i in range(3) for j in range(3)}
    rates = {c.diff(t): w for c, w in zip((q, phi, th, b), u[1:], strict=True)}
    r_BC = -(l_c + b) * Hz
    C = Point("C")
    C.set_vel(N, u[0] * Sx + r_BC.dt(N).subs(chain_R).subs(rates))

    g_vec = -g * N.z
    wind = vec(list(W))
    tension = m_C * g + k_h * b + c_h * u[4]  # the hanger, cabin to bogie along Hz
    tau_r = k_r * (q - phi) + c_r * (u[1] - u[2])
    tau_p = k_p * th + c_p * u[3]
    loads = [
        (B, (F_P - F_R) * Sx + m_B * g_vec + wind - tension * Hz),
        (C, m_C * g_vec + wind + tension * Hz),
        (Q, (T_A - tau_r) * Sx),
        (S, (-T_A + T_arm) * Sx),
        (A, (tau_r - T_arm) * Sx + tau_p * Ay),
        (H, -tau_p * Ay),
    ]
    rotor = RigidBody("rotor", B, Q, 0, (J_A * (Sx | Sx), B))
    bodies = [Particle("pB", B, m_B), Particle("pC", C, m_C), rotor]
    coords = [s, q, phi, th, b]
    kane = KanesMethod(
        N,
        q_ind=coords,
        u_ind=list(u),
        kd_eqs=[c.diff(t) - w for c, w in zip(coords, u, strict=True)],
    )
    kane.kanes_equations(bodies, loads)

    subs, plain = _frame_substitutions(Rf, Df, R, D, E, u[0])
    sd, qv, qd, pv, pd, tv, td, bv, bd = values
    plain.update({u[0]: sd, u[1]: qd, u[2]: pd, u[3]: td, u[4]: bd})
    plain.update({q: qv, phi: pv, th: tv, b: bv})
    derivs = {c.diff(t): w for c, w in zip(coords, u, strict=True)}
    M = kane.mass_matrix.subs(subs).subs(plain)
    F = kane.forcing.subs(subs).subs(derivs).subs(subs).subs(plain)
    constants = (m_B, m_C, l_c, g, J_A, k_r, c_r, k_p, c_p, k_h, c_h, F_P, T_A, F_R, T_arm)
    args = (*_flat(R), *_flat(D), *_flat(E), *values, *constants, *W)
    return M, F, args


@lru_cache(maxsize=1)
def numeric_suspended() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """``f(*args) -> (M (5, 5), F (5,))`` from :func:`derive_suspended` through lambdify."""
    return _lambdified(*derive_suspended())


def sympy_suspended_accelerations(
    R: Any,
    dR: Any,
    d2R: Any,
    y: Any,
    constants: Any,
    dofs: tuple[bool, bool, bool],
) -> np.ndarray:
    """``(s̈, q̈, φ̈, θ̈, b̈)`` from the derived equations at one state ``y`` laid out as
    ``atn_viz.dynamics.suspended.STATE``; ``constants`` as :func:`derive_suspended`'s
    ``m_B … T_arm``, ``W (3)``; ``dofs`` which of roll compliance, pitch and bounce are
    there. An absent joint's rows and columns are projected out (without roll compliance
    ``q̇`` drives both ``q`` and ``φ``: Kane's constrained equations), its acceleration
    zero (``q̈ = φ̈``)."""
    roll, pitch, bounce = dofs
    _, q, sd, qd, phi, th, b, pd, td, bd = (float(x) for x in y)
    constants = list(constants)
    if not roll:  # the actuator is the arm: no rotor of its own
        phi, pd = q, qd
        constants[4] = 0.0
    M, F = numeric_suspended()(
        *np.ravel(R), *np.ravel(dR), *np.ravel(d2R), sd, q, qd, phi, pd, th, td, b, bd, *constants
    )
    M, F = M.reshape(5, 5), F.reshape(5)
    columns = [[1, 0, 0, 0, 0]]
    columns.append([0, 1, 0, 0, 0] if roll else [0, 1, 1, 0, 0])
    if roll:
        columns.append([0, 0, 1, 0, 0])
    if pitch:
        columns.append([0, 0, 0, 1, 0])
    if bounce:
        columns.append([0, 0, 0, 0, 1])
    C = np.array(columns, dtype=float).T
    acc = C @ np.linalg.solve(C.T @ M @ C, C.T @ F)
    return acc
