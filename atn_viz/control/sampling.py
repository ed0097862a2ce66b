"""The sampled-data controller's pieces between the plant and the feedback law: what its
sensors read, the estimator, the actuators' limits, and when each input is applied.

The arithmetic is plain and works on small arrays in place, so the reference path runs it
in Python and the compiled engine compiles the same lines (:mod:`atn_viz.sim.compiled`).
docs/model.md, "Sampled-data control", has the model; the state layout here is
``x = [s, ṡ, q, q̇]`` (channel by channel: the bogie's, then the tilt's).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.dynamics.general import MassForcing, solve_2x2

Array = NDArray[np.float64]

#: breakpoint kinds: a sample (measure, estimate, command) and an input's application
SAMPLE, APPLY = 0.0, 1.0
#: the sampled state's slots (:func:`new_state`)
NEXT, T_LAST, F_APPLIED, T_APPLIED, AS_APPLIED, AQ_APPLIED, STARTED, F_PREV, T_PREV = range(9)
#: the smallest noise the Kalman filter assumes (each column's unit): keeps its
#: innovation covariance invertible where a quantity is measured exactly
NOISE_FLOOR = 1e-9


def breakpoints(rate_hz: float, delay_s: float, duration_s: float) -> Array:
    """Every instant the held inputs may change, in order: rows ``(t, kind, k)`` of sample
    ``k`` at ``k / rate_hz`` and its application at ``k / rate_hz + delay_s`` (a sample
    before the application it coincides with). Times are ``(k + offset) / rate_hz``, so an
    application on a sample instant (a delay of whole periods) is that instant exactly."""
    n = math.floor(duration_s * rate_hz + 1e-9) + 1
    k = np.arange(n, dtype=float)
    offset = delay_s * rate_hz
    rows = np.concatenate(
        [
            np.column_stack([k / rate_hz, np.full(n, SAMPLE), k]),
            np.column_stack([(k + offset) / rate_hz, np.full(n, APPLY), k]),
        ]
    )
    rows = rows[rows[:, 0] <= duration_s]
    order = np.lexsort((rows[:, 1], rows[:, 0]))
    return np.ascontiguousarray(rows[order])


def new_state() -> Array:
    """The sampled controller's state before the first sample: no input applied yet."""
    S = np.zeros(9)
    return S


def kalman_gains(
    rate_hz: float, noise: tuple[float, ...], disturbance: tuple[float, float], kalman: bool
) -> Array:
    """The estimator's gains ``K`` (4, 2): rows ``2c, 2c + 1`` map channel ``c``'s innovation
    (position, rate) to its correction. ``kalman=False``: the identity (the controller uses
    the measurement). Otherwise the steady-state Kalman gain of the double integrator
    ``x⁺ = A x + B a + w`` over one period ``T``, ``w`` the discrete white acceleration of
    standard deviation ``disturbance[c]`` (``Q = σ² G Gᵀ``, ``G = [T²/2, T]``) and the
    measurement noise ``R = diag(σ_p², σ_v²)`` (each at least :data:`NOISE_FLOOR`)."""
    K = np.zeros((4, 2))
    if not kalman:
        K[0, 0] = K[1, 1] = K[2, 0] = K[3, 1] = 1.0
        return K
    from scipy.linalg import solve_discrete_are

    T = 1.0 / rate_hz
    A = np.array([[1.0, T], [0.0, 1.0]])
    G = np.array([[0.5 * T * T], [T]])
    for c in range(2):
        Q = disturbance[c] ** 2 * (G @ G.T)
        R = np.diag([max(noise[2 * c], NOISE_FLOOR) ** 2, max(noise[2 * c + 1], NOISE_FLOOR) ** 2])
        P = solve_discrete_are(A.T, np.eye(2), Q, R)  # the prior's covariance
        K[2 * c : 2 * c + 2] = P @ np.linalg.inv(P + R)
    return K


def estimate_predict(x: Array, a_s: float, a_q: float, tau: float) -> None:
    """The estimate ``tau`` seconds on under the accelerations the applied inputs give on the
    controller's model (each channel a double integrator), in place."""
    x[0] += x[1] * tau + 0.5 * a_s * tau * tau
    x[1] += a_s * tau
    x[2] += x[3] * tau + 0.5 * a_q * tau * tau
    x[3] += a_q * tau


def estimate_correct(x: Array, z: Array, K: Array) -> None:
    """``x ← x + K (z − x)`` channel by channel (the identity ``K``: ``x ← z``), in place."""
    for c in range(2):
        e0, e1 = z[2 * c] - x[2 * c], z[2 * c + 1] - x[2 * c + 1]
        x[2 * c] += K[2 * c, 0] * e0 + K[2 * c, 1] * e1
        x[2 * c + 1] += K[2 * c + 1, 0] * e0 + K[2 * c + 1, 1] * e1


def actuators_limit(F_cmd: float, T_cmd: float, F_prev: float, T_prev: float, lim: Any) -> Any:
    """What the actuators give for a command: each step from the previous output at most
    ``lim[2], lim[3]`` (the slew per sample), then each at most ``±lim[0], ±lim[1]``."""
    F = min(max(F_cmd, F_prev - lim[2]), F_prev + lim[2])
    T = min(max(T_cmd, T_prev - lim[3]), T_prev + lim[3])
    return min(max(F, -lim[0]), lim[0]), min(max(T, -lim[1]), lim[1])


def sensors_read(y: Array, noise: Array, k: int, z: Array) -> None:
    """What the sensors read at sample ``k``: the state ``y = [s, q, ṡ, q̇, …]`` in the
    estimator's order ``[s, ṡ, q, q̇]`` plus that sample's drawn noise, into ``z``."""
    z[0] = y[0] + noise[k, 0]
    z[1] = y[2] + noise[k, 1]
    z[2] = y[1] + noise[k, 2]
    z[3] = y[3] + noise[k, 3]


def sample_begin(
    S: Array, x: Array, z: Array, y: Array, t: float, k: int, noise: Array, K: Array
) -> None:
    """A sample's first half: the estimate predicted from the last breakpoint to ``t``, the
    sensors read (``z``) and the estimate corrected by them (the first sample: taken as
    read). The command is then computed from ``x``."""
    estimate_predict(x, S[AS_APPLIED], S[AQ_APPLIED], t - S[T_LAST])
    S[T_LAST] = t
    sensors_read(y, noise, k, z)
    if S[STARTED] == 0.0:
        for j in range(4):
            x[j] = z[j]
        S[STARTED] = 1.0
    estimate_correct(x, z, K)


def sample_end(
    S: Array, cmds: Array, k: int, mf: MassForcing, F_cmd: float, T_cmd: float, lim: Any
) -> None:
    """A sample's second half: the command through the actuators, kept (``cmds[k]``: the
    inputs and the accelerations the controller's model expects of them) to be applied."""
    F, T = actuators_limit(F_cmd, T_cmd, S[F_PREV], S[T_PREV], lim)
    S[F_PREV], S[T_PREV] = F, T
    a_s, a_q = solve_2x2(mf, F, T)
    cmds[k, 0], cmds[k, 1], cmds[k, 2], cmds[k, 3] = F, T, a_s, a_q


def sample_apply(S: Array, x: Array, cmds: Array, k: int, t: float) -> None:
    """Input ``k`` applied from ``t`` on (the estimate predicted to ``t`` first)."""
    estimate_predict(x, S[AS_APPLIED], S[AQ_APPLIED], t - S[T_LAST])
    S[T_LAST] = t
    S[F_APPLIED], S[T_APPLIED] = cmds[k, 0], cmds[k, 1]
    S[AS_APPLIED], S[AQ_APPLIED] = cmds[k, 2], cmds[k, 3]


def applied_at(B: Array, cmds: Array, t: Array) -> tuple[Array, Array]:
    """The inputs applied at times ``t`` (the last application at or before each; zero
    before the first), ``F_P, T_A`` each (n,)."""
    applies = B[B[:, 1] == APPLY]
    if applies.shape[0] == 0:
        return np.zeros(t.shape), np.zeros(t.shape)
    i = np.searchsorted(applies[:, 0], t, side="right") - 1
    k = applies[np.maximum(i, 0), 2].astype(np.int64)
    F = np.where(i >= 0, cmds[k, 0], 0.0)
    T = np.where(i >= 0, cmds[k, 1], 0.0)
    return F, T


def held_view(t_samples: Array, values: Array, t: Array) -> Array:
    """``values`` (m, …) taken at ``t_samples`` held until the next (a zero-order hold) at
    times ``t``; NaN before the first sample."""
    if t_samples.size == 0:
        return np.full((t.size, *values.shape[1:]), np.nan)
    i = np.searchsorted(t_samples, t + 1e-12, side="right") - 1
    out = values[np.maximum(i, 0)].astype(float)
    out[i < 0] = np.nan
    return out
