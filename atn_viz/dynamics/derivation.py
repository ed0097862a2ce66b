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

    subs: dict[Any, Any] = {}
    for i in range(3):
        for j in range(3):
            subs[sp.Derivative(Df[i][j], t)] = u1 * E[i][j]
            subs[sp.Derivative(Rf[i][j], t)] = u1 * D[i][j]
    plain = {Rf[i][j]: R[i][j] for i in range(3) for j in range(3)}
    plain.update({Df[i][j]: D[i][j] for i in range(3) for j in range(3)})
    plain.update({u1: sd, u2: qd, q: qv})
    M = kane.mass_matrix.subs(subs).subs(plain)
    F = kane.forcing.subs(subs).subs({s.diff(t): u1, q.diff(t): u2}).subs(subs).subs(plain)
    args = (*_flat(R), *_flat(D), *_flat(E), sd, qv, qd, m_B, m_C, l_c, g, F_P, T_A, F_R, T_arm, *W)
    return M, F, args


def _flat(m: list[list[Any]]) -> list[Any]:
    return [x for row in m for x in row]


@lru_cache(maxsize=1)
def numeric() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """``f(*args) -> (M (2, 2), F (2,))`` from :func:`derive` through ``sympy.lambdify``."""
    import sympy as sp

    M, F, args = derive()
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
