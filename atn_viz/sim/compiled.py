"""The compiled engine: the simulator's right-hand side and DOP853, compiled with numba.

The equations are not written twice. The plain-arithmetic functions the reference path
runs (:func:`~atn_viz.geometry.frames.frame_kernel`,
:func:`~atn_viz.dynamics.general.vehicle_mass_forcing`,
:func:`~atn_viz.control.feedback.feedback_law`, the profile, the forces) are compiled
from their own code objects, each bound to the compiled versions of the helpers it calls.
What is new here is glue the interpreter cannot do quickly: the track's Chebyshev series
at one station, the right-hand side assembled from those pieces, and scipy's DOP853 step,
error norm, dense output and event location, ported line by line (``scipy.integrate``'s
``rk.py``, ``common.py`` and ``ivp.py``; Brent's root finder from its ``brentq.c``), so the
compiled run takes ``solve_ivp``'s steps until rounding in the error estimate moves them
(by parts in a million), and agrees with it to the tolerance.

Compiled code is cached on disk by :mod:`atn_viz.jit`, in a folder named by a hash of the
sources it is compiled from, so an edited equation is never served stale. The first
compilation on a machine takes tens of seconds; loading the cache well under one (see
:func:`~atn_viz.sim.runner.warm_up_compiled`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

# -- the shared equations, compiled from their own code ---------------------------------
from atn_viz.control import feedback, profile, sampling
from atn_viz.dynamics import forces, general, planar, suspended
from atn_viz.geometry import comfort, frames, stations, track
from atn_viz.jit import compile_shared as _compile
from atn_viz.jit import compiled as _compiled
from atn_viz.jit import inlined as _inlined
from atn_viz.jit import jit as _jit
from atn_viz.sim import samples

# what :func:`integrate` stopped on, and on which event: the runner's codes
from atn_viz.sim.codes import DIVERGED, EVENT, FAILED, FINISHED, UPPER

Array = NDArray[np.float64]

for _f in (
    frames.dot,
    frames.cross,
    frames.world_vector,
    frames.frame_kernel,
    track.series_frame,
    stations.wrap_station,
    forces.davis_resistance,
    forces.friction_coefficient,
    forces.arm_friction_torque,
    forces.gust_magnitude,
    general.cabin_kinematics,
    general.general_mass_forcing,
    general.vehicle_resistance,
    general.vehicle_arm_torque,
    general.vehicle_mass_forcing,
    general.solve_2x2,
    suspended.suspended_kinematics,
    suspended.suspended_mass_forcing,
    suspended.solve_arrow,
    suspended.state_parts,
    suspended.state_kinematics,
    suspended.suspended_accelerations,
    suspended.suspended_cabin,
    suspended.suspended_energy,
    planar.circle_axes,
    planar.planar_mass_forcing,
    planar.planar_vehicle_mass_forcing,
    comfort.apparent_gravity,
    feedback.tilt_setpoint,
    feedback.feedback_law,
    profile._ramp,
    profile.profile_reference,
    profile.table_reference,
    samples.cabin_outputs,
    samples.suspended_cabin_outputs,
    sampling.estimate_predict,
    sampling.estimate_correct,
    sampling.actuators_limit,
    sampling.sensors_read,
    sampling.sample_begin,
    sampling.sample_end,
    sampling.sample_apply,
):
    _compile(_f)

series_frame = _compiled["series_frame"]
wrap_station = _compiled["wrap_station"]
vehicle_mass_forcing = _compiled["vehicle_mass_forcing"]
planar_vehicle_mass_forcing = _compiled["planar_vehicle_mass_forcing"]
solve_2x2 = _compiled["solve_2x2"]
tilt_setpoint = _compiled["tilt_setpoint"]
feedback_law = _compiled["feedback_law"]
profile_reference = _compiled["profile_reference"]
table_reference = _compiled["table_reference"]
gust_magnitude = _compiled["gust_magnitude"]
cabin_outputs = _compiled["cabin_outputs"]
suspended_accelerations = _compiled["suspended_accelerations"]
suspended_cabin_outputs = _compiled["suspended_cabin_outputs"]
sample_begin = _compiled["sample_begin"]
sample_end = _compiled["sample_end"]
sample_apply = _compiled["sample_apply"]

#: no arm friction: Makkar's μ with every γ zero is exactly zero
NO_FRICTION = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


class Model(NamedTuple):
    """Everything the compiled right-hand side reads, as arrays and numbers.

    ``edges, coef, pieces`` are a :class:`~atn_viz.geometry.track.Track`'s series (the
    plant's); ``m_*`` the controller's guideway's when it has its own (study 6), else
    the same. ``gains[1] == 0`` means the tilt is not controlled (docs/model.md).
    """

    edges: Array
    coef: Array
    pieces: NDArray[np.int64]
    length_m: float
    closed: bool
    m_edges: Array
    m_coef: Array
    m_length_m: float
    m_closed: bool
    own_model_track: bool
    plant: tuple[float, ...]
    friction: tuple[float, ...]
    #: a suspended plant (its state ``suspended.STATE``) and its joints' numbers
    #: (``Suspension.parameters``; all zero for a rigid plant)
    suspended: bool
    suspension: tuple[float, ...]
    #: the planar model's circles (κ, phase at s = 0), used where ``*_planar``
    plant_planar: bool
    plant_circle: tuple[float, float]
    model_planar: bool
    model_circle: tuple[float, float]
    controlled: bool
    feedforward: bool
    gains: tuple[float, float]
    preview_s: float
    profile: tuple[float, float, float, float]
    #: a planned profile's table (t, s, ṡ, s̈ rows); no rows: the ramp profile above
    plan: Array
    s0_m: float
    model: tuple[float, ...]
    open_loop: tuple[float, float]
    winds: Array  # (n, 6): peak, start, end, direction
    #: the sampled controller's held inputs: ``[mode, F_P, T_A]`` (:func:`_evaluate_on`)
    held: Array


# -- the right-hand side ----------------------------------------------------------------
#: the series a frame needs (θ, β, ρ and their derivatives); the position is the last three
FRAME_SERIES = 9


@_inlined
def _series(edges: Array, coef: Array, lo: int, hi: int, s: float, out: Array, n: int) -> None:
    """The first ``n`` series of the piece holding ``s`` among pieces ``lo..hi`` (extended
    past them)."""
    a, b = lo + 1, hi + 1  # bisect_right(edges, s, lo + 1, hi + 1) − 1
    while a < b:
        mid = (a + b) // 2
        if s < edges[mid]:
            b = mid
        else:
            a = mid + 1
    i = min(max(a - 1, lo), hi)
    x = (2.0 * s - edges[i] - edges[i + 1]) / (edges[i + 1] - edges[i])
    c = coef[i]
    for j in range(n):
        out[j] = c[0, j] + x * c[1, j]
    t0, t1, two_x = 1.0, x, 2.0 * x
    for d in range(2, c.shape[0]):
        t0, t1 = t1, two_x * t1 - t0
        for j in range(n):
            out[j] += t1 * c[d, j]


@_inlined
def _station(
    edges: Array, coef: Array, lo: int, hi: int, s: float, v: Array, n: int = FRAME_SERIES
) -> Any:
    """The frame at ``s`` (:func:`_series`); ``n = 12`` leaves the position in ``v[9:12]``."""
    _series(edges, coef, lo, hi, s, v, n)
    return series_frame(v)


@_inlined
def evaluate(
    M: Model, t: float, y: Array, offset: float, stretch: int, v: Array
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """``s̈, q̈, F_P, T_A, s_ref, q_ref, φ̈, θ̈, b̈`` at time ``t`` and state ``y`` (a rigid
    plant's last three: ``q̈, 0, 0``).

    ``stretch`` ≥ 0 evaluates within that stretch (the integrator); −1 anywhere (outputs).
    ``v`` is scratch space for one station's series.
    """
    local = y[0] - offset
    if stretch >= 0:
        lo, hi = M.pieces[stretch, 0], M.pieces[stretch, 1]
    else:
        lo, hi = 0, M.coef.shape[0] - 1
        local = wrap_station(local, M.length_m, M.closed)
    rows, k, dk = _station(M.edges, M.coef, lo, hi, local, v)
    return _evaluate_on(M, t, y, local, rows, k, dk, v)


@_inlined
def _control(
    M: Model,
    t: float,
    s: float,
    s_dot: float,
    q: float,
    q_dot: float,
    cq: float,
    sq: float,
    local: float,
    rows: Any,
    k: Any,
    dk: Any,
    v: Array,
) -> Any:
    """The feedback law's ``F_P, T_A, s_ref, q_ref`` and the controller's model ``mf`` at
    state ``s, ṡ, q, q̇`` (``cq, sq`` = cos q, sin q; the plant's frame at ``local``
    given), for a controlled run."""
    if M.plan.shape[0] > 0:
        s_ref, v_ref, a_ref = table_reference(M.plan, t)
    else:
        v0, T, D, t0 = M.profile
        s_ref, v_ref, a_ref = profile_reference(v0, T, D, t0, t)
    s_ref = s_ref + M.s0_m
    g_model = M.model[3]
    last = M.m_coef.shape[0] - 1
    if M.own_model_track:
        x = wrap_station(local, M.m_length_m, M.m_closed)
        m_rows, m_k, m_dk = _station(M.m_edges, M.m_coef, 0, last, x, v)
    else:
        m_rows, m_k, m_dk = rows, k, dk
    if M.preview_s > 0.0:
        x = wrap_station(s + s_dot * M.preview_s, M.m_length_m, M.m_closed)
        p_rows, p_k, _ = _station(M.m_edges, M.m_coef, 0, last, x, v)
        q_ref = tilt_setpoint(p_rows, p_k, s_dot, g_model)
    else:
        q_ref = tilt_setpoint(m_rows, m_k, s_dot, g_model)
    if M.model_planar:
        kappa, phase0 = M.model_circle
        mf = planar_vehicle_mass_forcing(
            kappa, phase0, s, s_dot, q, q_dot, M.model, NO_FRICTION, (0.0, 0.0, 0.0)
        )
    else:
        mf = vehicle_mass_forcing(
            m_rows, m_k, m_dk, s_dot, cq, sq, q_dot, M.model, NO_FRICTION, (0.0, 0.0, 0.0)
        )
    F_P, T_A = feedback_law(
        mf, s, s_dot, q, q_dot, s_ref, v_ref, a_ref, q_ref, M.gains, M.feedforward
    )
    return F_P, T_A, s_ref, q_ref, mf


@_inlined
def _evaluate_on(
    M: Model, t: float, y: Array, local: float, rows: Any, k: Any, dk: Any, v: Array
) -> tuple[float, float, float, float, float, float, float, float, float]:
    """:func:`evaluate` with the plant's frame at ``local`` (the track's station) given.

    ``M.held[0]``: 0 the continuous controller; 1 the sampled controller's held inputs
    ``M.held[1:3]`` (the integrator: no law evaluated, no references); 2 those inputs
    with the references at this state (the outputs)."""
    s, q, s_dot, q_dot = y[0], y[1], y[2], y[3]
    cq, sq = math.cos(q), math.sin(q)
    mode = M.held[0]
    if mode == 1.0:
        F_P, T_A = M.held[1], M.held[2]
        s_ref = q_ref = math.nan
    elif M.controlled:
        F_P, T_A, s_ref, q_ref, _mf = _control(
            M, t, s, s_dot, q, q_dot, cq, sq, local, rows, k, dk, v
        )
        if mode == 2.0:
            F_P, T_A = M.held[1], M.held[2]
    else:
        F_P, T_A = M.open_loop
        s_ref = math.nan
        q_ref = tilt_setpoint(rows, k, s_dot, M.plant[3])
    wx = wy = wz = 0.0
    for i in range(M.winds.shape[0]):
        w = M.winds[i]
        m = gust_magnitude(t, w[0], w[1], w[2])
        wx, wy, wz = wx + m * w[3], wy + m * w[4], wz + m * w[5]
    wind = (wx, wy, wz)
    if M.suspended:  # the controller above measured s and the actuator's q
        a = suspended_accelerations(
            rows, k, dk, y, M.plant, M.suspension, M.friction, wind, F_P, T_A
        )
        return a[0], a[1], F_P, T_A, s_ref, q_ref, a[2], a[3], a[4]
    if M.plant_planar:
        kappa, phase0 = M.plant_circle
        mf = planar_vehicle_mass_forcing(
            kappa, phase0, s, s_dot, q, q_dot, M.plant, M.friction, wind
        )
    else:
        mf = vehicle_mass_forcing(rows, k, dk, s_dot, cq, sq, q_dot, M.plant, M.friction, wind)
    s_dd, q_dd = solve_2x2(mf, F_P, T_A)
    return s_dd, q_dd, F_P, T_A, s_ref, q_ref, q_dd, 0.0, 0.0


@_inlined
def _rhs(M: Model, t: float, y: Array, offset: float, stretch: int, v: Array, out: Array) -> None:
    r = evaluate(M, t, y, offset, stretch, v)
    out[0], out[1], out[2], out[3] = y[2], y[3], r[0], r[1]
    if M.suspended:  # suspended.state_rate
        out[4], out[5], out[6], out[7], out[8], out[9] = y[7], y[8], y[9], r[6], r[7], r[8]


@_jit
def _rhs_once(
    M: Model, t: float, y: Array, offset: float, stretch: int, v: Array, out: Array
) -> None:
    """:func:`_rhs` as a call of its own, for a leg's first two evaluations (its start and
    the first step's probe): fewer inlined copies of the right-hand side to compile."""
    _rhs(M, t, y, offset, stretch, v, out)


@_jit
def series_at(M: Model, t: Array, states: Array) -> Array:
    """:func:`evaluate` at every sample (``states`` (4 or 10, n), anywhere on the
    guideway): its first six, (6, n)."""
    n = t.shape[0]
    out = np.empty((6, n))
    v = np.empty(M.coef.shape[2])
    y = np.empty(states.shape[0])
    for i in range(n):
        for j in range(y.size):
            y[j] = states[j, i]
        r = evaluate(M, t[i], y, 0.0, -1, v)
        for j in range(6):
            out[j, i] = r[j]
    return out


#: the rows of :func:`outputs_at`
OUTPUTS = (
    "s_ddot_mps2",
    "q_ddot_radps2",
    "F_P_N",
    "T_A_Nm",
    "s_ref_m",
    "q_ref_rad",
    "x_m",
    "y_m",
    "z_m",
    "lateral_mps2",
    "vertical_mps2",
    "longitudinal_mps2",
    "energy_J",
    "horizontal_reaction_mps2",
    "vertical_reaction_mps2",
    "cabin_roll_rate_radps",
)


@_jit
def outputs_at(M: Model, t: Array, states: Array, applied: Array) -> Array:
    """Every sample's :data:`OUTPUTS` (``states`` (4, n), anywhere on the guideway): the
    accelerations and inputs of :func:`evaluate` and the frame's position and
    :func:`~atn_viz.sim.samples.cabin_outputs` at the same station, in one pass: (16, n).
    ``applied`` (2, n): a sampled controller's inputs at those times; (2, 0): continuous."""
    n = t.shape[0]
    sampled = applied.shape[1] > 0
    M.held[0] = 2.0 if sampled else 0.0
    out = np.empty((16, n))
    v = np.empty(M.coef.shape[2])
    y = np.empty(states.shape[0])
    last = M.coef.shape[0] - 1
    vehicle = (M.plant[0], M.plant[1], M.plant[2], M.plant[3])
    for i in range(n):
        for j in range(y.size):
            y[j] = states[j, i]
        local = wrap_station(y[0], M.length_m, M.closed)
        rows, k, dk = _station(M.edges, M.coef, 0, last, local, v, 12)
        x_m, y_m, z_m = v[9], v[10], v[11]  # before the preview's station overwrites v
        if sampled:
            M.held[1], M.held[2] = applied[0, i], applied[1, i]
        r = _evaluate_on(M, t[i], y, local, rows, k, dk, v)
        s_dd, q_dd, F_P, T_A, s_ref, q_ref = r[0], r[1], r[2], r[3], r[4], r[5]
        if M.suspended:
            acc = (s_dd, q_dd, r[6], r[7], r[8])
            cab = suspended_cabin_outputs(rows, k, dk, z_m, y, acc, M.plant, M.suspension)
        else:
            cab = cabin_outputs(
                rows, k, dk, z_m, y[2], math.cos(y[1]), math.sin(y[1]), y[3], s_dd, q_dd, vehicle
            )
        out[0, i], out[1, i], out[2, i], out[3, i] = s_dd, q_dd, F_P, T_A
        out[4, i], out[5, i], out[6, i], out[7, i], out[8, i] = s_ref, q_ref, x_m, y_m, z_m
        for j in range(7):
            out[9 + j, i] = cab[j]
    M.held[0] = 0.0
    return out


def rhs_at(M: Model, t: float, y: Array, offset: float = 0.0, stretch: int = -1) -> Array:
    """The compiled right-hand side at one state (for tests and benchmarks)."""
    out = np.empty(len(y))
    _rhs(M, t, np.asarray(y, dtype=float), offset, stretch, np.empty(M.coef.shape[2]), out)
    return out


# -- DOP853 (scipy.integrate._ivp.rk.DOP853, dense output and events) ---------------------
def _tableau() -> tuple[Array, ...]:
    """scipy's DOP853 coefficients, read from their own module file (it needs only numpy)
    without importing ``scipy.integrate`` (~0.4 s) on the compiled path."""
    import importlib.util

    spec = importlib.util.find_spec("scipy")
    assert spec is not None and spec.origin is not None
    path = Path(spec.origin).parent / "integrate" / "_ivp" / "dop853_coefficients.py"
    loaded = importlib.util.spec_from_file_location("_atn_viz_dop853_coefficients", path)
    assert loaded is not None and loaded.loader is not None
    c = importlib.util.module_from_spec(loaded)
    loaded.loader.exec_module(c)
    n = c.N_STAGES
    return (
        np.ascontiguousarray(c.A[:n, :n]),
        np.ascontiguousarray(c.B),
        np.ascontiguousarray(c.C[:n]),
        np.ascontiguousarray(c.E3),
        np.ascontiguousarray(c.E5),
        np.ascontiguousarray(c.A[n + 1 :]),
        np.ascontiguousarray(c.C[n + 1 :]),
        np.ascontiguousarray(c.D),
    )


_A, _B, _C, _E3, _E5, _A_EXTRA, _C_EXTRA, _D = _tableau()
_N_STAGES = 12
_SAFETY, _MIN_FACTOR, _MAX_FACTOR = 0.9, 0.2, 10.0
_ERROR_EXPONENT = -1.0 / 8.0  # error estimator order 7
_EPS = float(np.finfo(float).eps)


@_jit
def _rms(x: Array) -> float:
    return math.sqrt(np.sum(x * x) / x.size)


@_inlined
def _stage(K: Array, a: Array, s: int, h: float, y: Array, out: Array) -> None:
    """``out = y + (K[:s].T @ a[:s]) h``."""
    for j in range(y.size):
        acc = 0.0
        for i in range(s):
            acc += K[i, j] * a[i]
        out[j] = y[j] + acc * h


@_jit
def _dense(F: Array, y_old: Array, x: float, out: Array) -> None:
    """scipy's ``Dop853DenseOutput`` at ``x = (t − t_old)/h``."""
    n_power = F.shape[0]
    for j in range(y_old.size):
        acc = 0.0
        for i in range(n_power):
            acc += F[n_power - 1 - i, j]
            acc *= x if i % 2 == 0 else 1.0 - x
        out[j] = acc + y_old[j]


@_jit
def _event_value(which: int, y: Array, lo: float, hi: float, limits: tuple[float, float]) -> float:
    if which == DIVERGED:
        return min(limits[0] - abs(y[2]), limits[1] - abs(y[3]))
    return y[0] - (hi if which == UPPER else lo)


@_jit
def _event_on_step(
    which: int,
    F: Array,
    y_old: Array,
    t_old: float,
    h: float,
    lo: float,
    hi: float,
    limits: tuple[float, float],
    scratch: Array,
) -> float:
    """The event's root on one step's dense output: scipy's ``brentq`` (xtol = rtol = 4 ε)."""
    xtol = rtol = 4.0 * _EPS
    xpre, xcur = t_old, t_old + h
    _dense(F, y_old, 0.0, scratch)
    fpre = _event_value(which, scratch, lo, hi, limits)
    _dense(F, y_old, 1.0, scratch)
    fcur = _event_value(which, scratch, lo, hi, limits)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    xblk = fblk = spre = scur = 0.0
    for _ in range(100):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre, scur = scur, stry
            else:
                spre, scur = sbis, sbis
        else:
            spre, scur = sbis, sbis
        xpre, fpre = xcur, fcur
        if abs(scur) > delta:
            xcur += scur
        else:
            xcur += delta if sbis > 0.0 else -delta
        _dense(F, y_old, (xcur - t_old) / h, scratch)
        fcur = _event_value(which, scratch, lo, hi, limits)
    return xcur


@_jit
def integrate(
    M: Model,
    t0: float,
    t_bound: float,
    y0: Array,
    rtol: float,
    atol: float,
    offset: float,
    stretch: int,
    lo: float,
    hi: float,
    limits: tuple[float, float],
) -> tuple[int, int, float, Array, Array, Array, Array, int]:
    """DOP853 from ``t0`` towards ``t_bound`` until it gets there or an event stops it.

    Events (all terminal, as the reference path's): ``DIVERGED`` (``|ṡ|, |q̇|`` reach
    ``limits``), ``UPPER`` (``s`` rises through ``hi``), ``LOWER`` (falls through ``lo``);
    ``lo, hi`` are ignored for ``stretch`` −1. Returns ``status, event, t_end, y_end``,
    the steps' start times ``ts`` (one more than steps), start states and dense-output
    coefficients, and the number of right-hand-side evaluations.
    """
    n = y0.size
    v = np.empty(M.coef.shape[2])
    K = np.empty((16, n))
    y = y0.copy()
    f = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    tmp = np.empty(n)
    scale = np.empty(n)
    _rhs_once(M, t0, y, offset, stretch, v, f)
    nfev = 1
    # select_initial_step (scipy.integrate._ivp.common), max_step = inf, direction +1
    interval = abs(t_bound - t0)
    for j in range(n):
        scale[j] = atol + abs(y[j]) * rtol
    d0, d1 = _rms(y / scale), _rms(f / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, interval)
    _rhs_once(M, t0 + h0, y + h0 * f, offset, stretch, v, tmp)
    nfev += 1
    d2 = _rms((tmp - f) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    h_abs = min(100.0 * h0, h1, interval)

    n_events = 3 if stretch >= 0 else 1
    g = np.empty(3)
    for e in range(n_events):
        g[e] = _event_value(e, y, lo, hi, limits)
    cap = 256
    ts = np.empty(cap + 1)
    y_olds = np.empty((cap, n))
    Fs = np.empty((cap, 7, n))
    ts[0] = t0
    steps = 0
    t = t0
    status, event, t_end = FINISHED, -1, t_bound
    y_end = y.copy()
    while True:
        if t == t_bound:
            y_end[:] = y
            t_end = t
            break
        # RungeKutta._step_impl
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        h_abs = max(h_abs, min_step)
        accepted = rejected = False
        h = t_new = 0.0
        while not accepted:
            if h_abs < min_step:
                status = FAILED
                break
            t_new = t + h_abs
            if t_new - t_bound > 0.0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            # rk_step
            K[0] = f
            for s in range(1, _N_STAGES + 1):  # one call site: one inlined copy to compile
                if s < _N_STAGES:
                    _stage(K, _A[s], s, h, y, tmp)
                    point, t_s = tmp, t + _C[s] * h
                else:  # the step's end and its slope (the next step's first stage)
                    _stage(K, _B, _N_STAGES, h, y, y_new)
                    point, t_s = y_new, t + h
                _rhs(M, t_s, point, offset, stretch, v, K[s])
            f_new[:] = K[_N_STAGES]
            nfev += _N_STAGES
            # DOP853._estimate_error_norm
            e5 = e3 = 0.0
            for j in range(n):
                sc = atol + max(abs(y[j]), abs(y_new[j])) * rtol
                a5 = a3 = 0.0
                for i in range(_N_STAGES + 1):
                    a5 += K[i, j] * _E5[i]
                    a3 += K[i, j] * _E3[i]
                e5 += (a5 / sc) ** 2
                e3 += (a3 / sc) ** 2
            if e5 == 0.0 and e3 == 0.0:
                error_norm = 0.0
            else:
                error_norm = abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * n)
            if error_norm < 1.0:
                if error_norm == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * error_norm**_ERROR_EXPONENT)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                accepted = True
            else:
                shrink = _SAFETY * error_norm**_ERROR_EXPONENT
                h_abs *= shrink if shrink > _MIN_FACTOR else _MIN_FACTOR  # NaN shrinks too
                rejected = True
        if status == FAILED:
            y_end[:] = y
            t_end = t
            break
        # DOP853._dense_output_impl
        for s in range(_N_STAGES + 1, 16):
            _stage(K, _A_EXTRA[s - _N_STAGES - 1], s, h, y, tmp)
            _rhs(M, t + _C_EXTRA[s - _N_STAGES - 1] * h, tmp, offset, stretch, v, K[s])
        nfev += 3
        if steps == cap:
            cap *= 2
            ts2, y2, F2 = np.empty(cap + 1), np.empty((cap, n)), np.empty((cap, 7, n))
            ts2[: steps + 1], y2[:steps], F2[:steps] = ts[: steps + 1], y_olds[:steps], Fs[:steps]
            ts, y_olds, Fs = ts2, y2, F2
        F = Fs[steps]
        for j in range(n):
            dy = y_new[j] - y[j]
            F[0, j] = dy
            F[1, j] = h * f[j] - dy
            F[2, j] = 2.0 * dy - h * (f_new[j] + f[j])
            for r in range(4):
                acc = 0.0
                for i in range(16):
                    acc += _D[r, i] * K[i, j]
                F[3 + r, j] = h * acc
        y_olds[steps] = y
        steps += 1
        ts[steps] = t_new
        t_old = t
        t = t_new
        # solve_ivp's handle_events: the earliest root among the events that fired
        first, t_root = -1, math.inf
        for e in range(n_events):
            g_new = _event_value(e, y_new, lo, hi, limits)
            up = g[e] <= 0.0 and g_new >= 0.0
            down = g[e] >= 0.0 and g_new <= 0.0
            fired = (up or down) if e == DIVERGED else (up if e == UPPER else down)
            if fired:
                root = _event_on_step(e, F, y_olds[steps - 1], t_old, h, lo, hi, limits, tmp)
                if root < t_root:
                    first, t_root = e, root
            g[e] = g_new
        if first >= 0:
            status, event, t_end = EVENT, first, t_root
            _dense(F, y_olds[steps - 1], (t_root - t_old) / h, y_end)
            break
        y[:] = y_new
        f[:] = f_new
        if t - t_bound >= 0.0:
            y_end[:] = y
            t_end = t
            break
    return status, event, t_end, y_end, ts[: steps + 1], y_olds[:steps], Fs[:steps], nfev


@_jit
def sampled_leg(
    M: Model,
    t0: float,
    t_bound: float,
    y0: Array,
    rtol: float,
    atol: float,
    offset: float,
    stretch: int,
    lo: float,
    hi: float,
    limits: tuple[float, float],
    B: Array,
    noise: Array,
    K: Array,
    lim: Array,
    S: Array,
    x: Array,
    cmds: Array,
    seen: Array,
    est: Array,
) -> tuple[int, int, float, Array, Array, Array, Array, int]:
    """:func:`integrate` under the sampled controller (docs/model.md, "Sampled-data
    control"): from breakpoint to breakpoint ``B`` (rows ``t, kind, k``:
    :func:`~atn_viz.control.sampling.breakpoints`) with the applied inputs held, at each
    the sample taken (sensors, estimator, law, actuators) or an input applied, until
    ``t_bound`` or an event. ``S, x, cmds, seen, est`` carry the controller's state from one
    call to the next and what it saw. Returns what :func:`integrate` does, its steps joined."""
    n = y0.size
    v = np.empty(M.coef.shape[2])
    last = M.coef.shape[0] - 1
    y = y0.copy()
    t = t0
    nfev = 0
    cap = 1024
    ts = np.empty(cap + 1)
    y_olds = np.empty((cap, n))
    Fs = np.empty((cap, 7, n))
    ts[0] = t0
    steps = 0
    status, event, t_end = FINISHED, -1, t_bound
    y_end = y.copy()
    nb = B.shape[0]
    while True:
        i = int(S[sampling.NEXT])
        while i < nb and B[i, 0] <= t:
            k = int(B[i, 2])
            if B[i, 1] == sampling.SAMPLE:
                sample_begin(S, x, seen[k], y, B[i, 0], k, noise, K)
                for j in range(4):
                    est[k, j] = x[j]
                local = wrap_station(x[0], M.length_m, M.closed)
                rows, kk, dk = _station(M.edges, M.coef, 0, last, local, v)
                F, T, _s_ref, _q_ref, mf = _control(
                    M,
                    B[i, 0],
                    x[0],
                    x[1],
                    x[2],
                    x[3],
                    math.cos(x[2]),
                    math.sin(x[2]),
                    local,
                    rows,
                    kk,
                    dk,
                    v,
                )
                sample_end(S, cmds, k, mf, F, T, lim)
            else:
                sample_apply(S, x, cmds, k, B[i, 0])
            i += 1
        S[sampling.NEXT] = i
        t_next = min(B[i, 0], t_bound) if i < nb else t_bound
        M.held[0], M.held[1], M.held[2] = 1.0, S[sampling.F_APPLIED], S[sampling.T_APPLIED]
        st, ev, te, ye, ts1, yo1, F1, nf = integrate(
            M, t, t_next, y, rtol, atol, offset, stretch, lo, hi, limits
        )
        M.held[0] = 0.0
        nfev += nf
        m = yo1.shape[0]
        if steps + m > cap:
            while steps + m > cap:
                cap *= 2
            ts2, y2, F2 = np.empty(cap + 1), np.empty((cap, n)), np.empty((cap, 7, n))
            ts2[: steps + 1], y2[:steps], F2[:steps] = ts[: steps + 1], y_olds[:steps], Fs[:steps]
            ts, y_olds, Fs = ts2, y2, F2
        ts[steps + 1 : steps + m + 1] = ts1[1:]
        y_olds[steps : steps + m] = yo1
        Fs[steps : steps + m] = F1
        steps += m
        if st != FINISHED:
            status, event, t_end = st, ev, te
            y_end[:] = ye
            break
        y[:] = ye
        t = te
        if t >= t_bound:
            y_end[:] = y
            t_end = t
            break
    return status, event, t_end, y_end, ts[: steps + 1], y_olds[:steps], Fs[:steps], nfev


class DenseSteps:
    """A compiled run's dense output: states ``(4, m)`` at times ``(m,)``, as ``OdeSolution``."""

    def __init__(self, ts: Array, y_old: Array, F: Array):
        self.ts, self.y_old, self.F = ts, y_old, F

    def __call__(self, t: Array) -> Array:
        t = np.ascontiguousarray(t, dtype=float).reshape(-1)
        out = np.empty((self.y_old.shape[1], t.size))
        dense_at(self.ts, self.y_old, self.F, t, out)
        return out


@_jit
def dense_at(ts: Array, y_old: Array, F: Array, t: Array, out: Array) -> None:
    """The steps' dense output at times ``t`` (each in the step holding it; before the
    first or after the last, that step's polynomial extended) into ``out`` (4, n)."""
    last = y_old.shape[0] - 1
    col = np.empty(y_old.shape[1])
    at = 0  # np.searchsorted(ts, t[m]) (side="left"), found from the last sample's onwards
    for m in range(t.size):
        if m > 0 and not t[m] >= t[m - 1]:  # (times that fall, or NaN: search again)
            at = 0
        if math.isnan(t[m]):  # NaN sorts last
            at = ts.size
        while at < ts.size and ts[at] < t[m]:
            at += 1
        i = min(max(at - 1, 0), last)
        _dense(F[i], y_old[i], (t[m] - ts[i]) / (ts[i + 1] - ts[i]), col)
        for j in range(col.size):
            out[j, m] = col[j]


def model_of(sim: Any) -> Model:
    """The :class:`Model` of a prepared :class:`~atn_viz.sim.runner.Simulation`."""
    from atn_viz.control.feedback import FeedbackLinearization, OpenLoopInputs
    from atn_viz.control.profile import profile_numbers
    from atn_viz.control.settings import PlannedProfile

    plant_track, model_track = sim.track, sim.model_track or sim.track
    plant = sim.plant
    winds = np.array(
        [(w.peak_N, w.start_s, w.end_s, *w.direction) for w in sim.scenario.winds], dtype=float
    ).reshape(-1, 6)
    inputs = sim.inputs
    controlled = isinstance(inputs, FeedbackLinearization)
    if controlled:
        model, gains = inputs.model.parameters, inputs.gains
        feedforward, preview_s = inputs.settings.feedforward, inputs.settings.tilt_preview_s
        numbers, s0 = profile_numbers(inputs.profile), inputs.s0
        open_loop = (0.0, 0.0)
    else:
        assert isinstance(inputs, OpenLoopInputs)
        model, gains, feedforward, preview_s = plant.parameters, (0.0, 0.0), False, 0.0
        numbers, s0 = (1.0, 1.0, 1.0, 0.0), 0.0
        open_loop = (float(inputs.F_P), float(inputs.T_A))
    return Model(
        edges=np.ascontiguousarray(plant_track.edges, dtype=float),
        coef=np.ascontiguousarray(plant_track.coef, dtype=float),
        pieces=np.array(plant_track.stretch_pieces, dtype=np.int64).reshape(-1, 2),
        length_m=float(plant_track.length_m),
        closed=bool(plant_track.closed),
        m_edges=np.ascontiguousarray(model_track.edges, dtype=float),
        m_coef=np.ascontiguousarray(model_track.coef, dtype=float),
        m_length_m=float(model_track.length_m),
        m_closed=bool(model_track.closed),
        own_model_track=sim.model_track is not None,
        plant=tuple(float(x) for x in plant.parameters),
        friction=tuple(float(x) for x in plant.friction) if plant.friction else NO_FRICTION,
        suspended=plant.suspension is not None,
        suspension=tuple(plant.suspension or (0.0,) * 10),
        plant_planar=plant.circle is not None,
        plant_circle=_circle(plant),
        model_planar=controlled and inputs.model.circle is not None,
        model_circle=_circle(inputs.model) if controlled else (0.0, 0.0),
        controlled=controlled,
        feedforward=bool(feedforward),
        gains=(float(gains[0]), float(gains[1])),
        preview_s=float(preview_s),
        profile=tuple(float(x) for x in numbers),  # type: ignore[arg-type]
        plan=np.ascontiguousarray(
            inputs.profile.table
            if controlled and isinstance(inputs.profile, PlannedProfile)
            else np.zeros((0, 4)),
            dtype=float,
        ),
        s0_m=float(s0),
        model=tuple(float(x) for x in model),
        open_loop=open_loop,
        winds=winds,
        held=np.zeros(3),
    )


def is_cached() -> bool:
    """Whether this machine has the compiled engine on disk already (no compiling ahead)."""
    try:
        folder = Path(integrate._cache._cache_path)
    except AttributeError:  # a numba without this internal: assume so, say nothing
        return True
    return any(folder.glob("compiled.integrate-*.nbi"))


def _circle(plant: Any) -> tuple[float, float]:
    c = plant.circle
    return (float(c.curvature_1pm), float(c.phase0_rad)) if c is not None else (0.0, 0.0)
