"""Ride comfort the way the standards score it: ISO 2631-1 and EN 12299 (docs/planning.md,
"Comfort indices").

Inputs are a run's passenger specific force in the cabin frame (``longitudinal_mps2``,
``lateral_mps2``, ``vertical_mps2``: along ``Ax``, ``Ay``, ``Az`` of docs/model.md) and the
cabin's roll rate. Each signal is measured from its value at the start of the run (the
vehicle at rest: gravity's static part), so that the weightings' high-pass stages start
settled.

The frequency weightings are the analogue filters of ISO 2631-1 Annex A (ISO 8041): a
band limit (second-order high-pass at ``f1`` and low-pass at ``f2``, ``Q = 1/√2``), an
acceleration–velocity transition ``(1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)`` and an upward
step ``(s² + s ω5/Q5 + ω5²) / (s² + s ω6/Q6 + ω6²)`` (gain ω5²/ω6² below, 1 above), times
``K``. They are applied in continuous time (first-order hold: exact for a signal linear
between samples), so
``f2 = 100 Hz`` above a 100 Hz run's Nyquist frequency is no problem.
"""

from __future__ import annotations

import functools
import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
INF = math.inf


@dataclass(frozen=True)
class Weighting:
    """One frequency weighting's parameters (Hz; ``inf`` leaves a stage out)."""

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    Q4: float
    f5: float = INF
    Q5: float = 1.0
    f6: float = INF
    Q6: float = 1.0
    K: float = 1.0


#: ISO 2631-1:1997 Table A.1 (and ISO 8041); Wb: EN 12299 (ISO 2631-4) for N_MV's vertical
WEIGHTINGS = {
    "Wk": Weighting("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": Weighting("Wd", 0.4, 100.0, 2.0, 2.0, 0.63),
    "Wf": Weighting("Wf", 0.08, 0.63, INF, 0.25, 0.86, 0.0625, 0.80, 0.1, 0.80),
    "Wb": Weighting("Wb", 0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.90, 4.0, 0.95, 1.024),
}
BAND_Q = 1.0 / math.sqrt(2.0)


def _poly(*coefficients: float) -> Array:
    return np.array(coefficients, dtype=float)


def sections(w: Weighting) -> list[tuple[Array, Array]]:
    """``W(s)`` as second-order stages ``(numerator, denominator)`` in descending powers of
    ``s``: band limit (high-pass, low-pass), transition, upward step; ``K`` in the first."""
    w1, w2, w4 = (2 * math.pi * f for f in (w.f1, w.f2, w.f4))
    out = [(w.K * _poly(1.0, 0.0, 0.0), _poly(1.0, w1 / BAND_Q, w1 * w1))]
    if math.isfinite(w.f2):
        out.append((_poly(w2 * w2), _poly(1.0, w2 / BAND_Q, w2 * w2)))
    transition = _poly(1.0 / (2 * math.pi * w.f3), 1.0) if math.isfinite(w.f3) else _poly(1.0)
    out.append((transition, _poly(1.0 / (w4 * w4), 1.0 / (w.Q4 * w4), 1.0)))
    if math.isfinite(w.f5):
        w5, w6 = 2 * math.pi * w.f5, 2 * math.pi * w.f6
        out.append((_poly(1.0, w5 / w.Q5, w5 * w5), _poly(1.0, w6 / w.Q6, w6 * w6)))
    return out


def gain(w: Weighting, f_hz: Any) -> Any:
    """``|W(j 2π f)|`` from the definition (the standard's tables list these)."""
    s = 2j * math.pi * np.asarray(f_hz, dtype=float)
    out = np.ones_like(s)
    for num, den in sections(w):
        out = out * np.polyval(num, s) / np.polyval(den, s)
    return np.abs(out)


def _filter(stages: list[tuple[Array, Array]], t: Array, a: Array) -> Array:
    """The analogue stages applied in turn to ``a`` sampled at ``t``, from rest
    (:func:`_filter_bank` with one signal)."""
    return _filter_bank([(stages, a)], t)[0]


def _filter_bank(jobs: list[tuple[list[tuple[Array, Array]], Array]], t: Array) -> list[Array]:
    """Each job's analogue stages applied in turn to its signal sampled at ``t``, from rest:
    each stage's first-order-hold discretisation (exact for a signal linear between
    samples, as ``scipy.signal.lsim`` computes it, and well conditioned stage by stage),
    the signals' recursions run side by side, :data:`LANES` to a compiled call
    (:func:`iir_bank`); uneven samples are first interpolated to an even grid."""
    dt, even, grid = _sampling(t)
    stages = max(1, max((len(st) for st, _ in jobs), default=1))
    out: list[Array] = []
    for first in range(0, len(jobs), LANES):
        group = range(first, min(first + LANES, len(jobs)))
        b, d = _lane_stages([jobs[i][0] for i in group], dt, stages)
        x = np.zeros((LANES, grid.size))
        for lane, i in enumerate(group):
            a = jobs[i][1]
            x[lane] = a if even else np.interp(grid, t, a)
        y = np.empty_like(x)
        _recursion()(b, d, x, y)
        for lane in range(len(group)):
            out.append(np.array(y[lane] if even else np.interp(t, grid, y[lane])))
    return out


#: the last few banks :func:`_lane_stages` made, by their stages' coefficients and step (a
#: run's seven signals have the same stages every run, and a sweep's runs the same step)
_BANKS: dict[tuple[Any, ...], tuple[Array, Array]] = {}
_BANKS_LOCK = threading.Lock()


def _lane_stages(
    lanes: list[list[tuple[Array, Array]]], dt: float, stages: int
) -> tuple[Array, Array]:
    """The bank's ``b, a`` (shape (stages, 3, LANES)) of each lane's analogue stages
    discretised at step ``dt``: a lane with fewer stages (or none in use) passes the rest
    unchanged (``b = a = [1, 0, 0]``: ``y = v`` exactly); a first-order stage is padded
    with zeros. Each call returns arrays of its own (copies of the bank kept for these
    coefficients and step: the same numbers as made again)."""
    key = (
        dt,
        stages,
        tuple(tuple((tuple(n.tolist()), tuple(d.tolist())) for n, d in st) for st in lanes),
    )
    kept = _BANKS.get(key)
    if kept is None:
        kept = _discretised_bank(lanes, dt, stages)
        with _BANKS_LOCK:  # runs in threads (the editor's) share the banks
            _BANKS[key] = kept
            if len(_BANKS) > 16:
                _BANKS.pop(next(iter(_BANKS)))
    return kept[0].copy(), kept[1].copy()


def _discretised_bank(
    lanes: list[list[tuple[Array, Array]]], dt: float, stages: int
) -> tuple[Array, Array]:
    """:func:`_lane_stages`, made from the stages."""
    b, d = np.zeros((stages, 3, LANES)), np.zeros((stages, 3, LANES))
    b[:, 0, :] = d[:, 0, :] = 1.0
    for lane, st in enumerate(lanes):
        for j, (num, den) in enumerate(st):
            numd, dend = _discrete(tuple(num), tuple(den), dt)
            if dend.size > 3:
                raise ValueError("the filter bank runs stages of at most second order")
            b[j, :, lane] = d[j, :, lane] = 0.0
            b[j, : numd.size, lane], d[j, : dend.size, lane] = numd, dend
    return b, d


def _filter_runs(
    jobs: list[tuple[list[tuple[Array, Array]], Array]], t: Array, starts: NDArray[np.intp]
) -> list[Array]:
    """:func:`_filter_bank` of each run ``starts[r]:starts[r + 1]`` of ``t`` and of the
    jobs' signals (at most :data:`LANES` jobs, each signal every run's samples end to end),
    all runs in one compiled call (:func:`iir_bank_runs`): the same numbers as each run
    filtered alone, each on its own sampling (:func:`_sampling`)."""
    if len(jobs) > LANES:
        raise ValueError(f"at most {LANES} signals filtered by runs")
    runs = starts.size - 1
    stages = max(1, max((len(st) for st, _ in jobs), default=1))
    first, last = starts[:-1], starts[1:] - 1  # each run's steps: first .. last - 1
    if np.any(last - first < 1):
        raise ValueError("each run needs two samples at least")
    steps = np.diff(t)
    steps[last[:-1]] = steps[first[:-1]]  # (the step from one run to the next: not a step)
    # a run whose steps are all one value (the fleet's fixed step) is even on that step
    # (its median, exactly); any other is sampled as a single run is
    lo = np.minimum.reduceat(steps, first) if runs else steps[:0]
    hi = np.maximum.reduceat(steps, first) if runs else steps[:0]
    found = [
        (float(lo[r]), True, t[first[r] : last[r] + 1])
        if lo[r] == hi[r]
        else _sampling(t[first[r] : last[r] + 1])
        for r in range(runs)
    ]
    even = all(f[1] for f in found)
    grid_starts = starts if even else np.concatenate([[0], np.cumsum([f[2].size for f in found])])
    x = np.zeros((LANES, int(grid_starts[-1])))
    for lane, (_, a) in enumerate(jobs):
        if even:
            x[lane] = a
        else:
            for r, (_, run_even, grid) in enumerate(found):
                sel, at = slice(first[r], last[r] + 1), slice(grid_starts[r], grid_starts[r + 1])
                x[lane, at] = a[sel] if run_even else np.interp(grid, t[sel], a[sel])
    lanes = [st for st, _ in jobs]
    by_dt: dict[float, tuple[Array, Array]] = {}
    b = np.empty((runs, stages, 3, LANES))
    d = np.empty((runs, stages, 3, LANES))
    for r, (dt, _, _) in enumerate(found):
        if dt not in by_dt:
            by_dt[dt] = _lane_stages(lanes, dt, stages)
        b[r], d[r] = by_dt[dt]
    y = np.empty_like(x)
    _run_recursion()(b, d, x, np.asarray(grid_starts, dtype=np.int64), y)
    if even:
        return [y[lane] for lane in range(len(jobs))]
    out = [np.empty(t.size) for _ in jobs]
    for r, (_, run_even, grid) in enumerate(found):
        sel, at = slice(first[r], last[r] + 1), slice(grid_starts[r], grid_starts[r + 1])
        for lane in range(len(jobs)):
            out[lane][sel] = y[lane, at] if run_even else np.interp(t[sel], grid, y[lane, at])
    return out


#: the last sample times :func:`_sampling` looked at (a copy of them) and what it found: a
#: run's seven filtered signals share them, and the runs of a sweep or a benchmark have the
#: same times (another array, the same values)
_LAST_SAMPLING: list[tuple[Array, tuple[float, bool, Array]]] = []


def _sampling(t: Array) -> tuple[float, bool, Array]:
    """``dt`` (the median step), whether ``t`` is even, and the even grid to filter on."""
    for held, found in _LAST_SAMPLING[:1]:
        if held.shape == t.shape and np.array_equal(held, t):
            return found
    steps = np.diff(t)
    dt = float(np.median(steps))
    # np.allclose(steps, dt, rtol=1e-6, atol=1e-12) in two array operations
    even = bool(np.max(np.abs(steps - dt)) <= 1e-12 + 1e-6 * abs(dt))
    held = np.array(t, dtype=float)
    found = (dt, even, held if even else np.arange(t[0], t[-1] + 0.5 * dt, dt))
    _LAST_SAMPLING[:] = [(held, found)]
    return found


#: the signals :func:`iir_bank` filters side by side (a run's comfort indices need seven)
LANES = 8


def iir_bank(b: Array, a: Array, x: Array, out: Array) -> None:
    """``out[m]`` = the second-order stages ``lfilter(b[j, :, m], a[j, :, m], ·)``
    applied in turn to ``x[m]``, from rest, for each of the :data:`LANES` signals ``m``
    (direct form II transposed; ``b, a`` shape (stages, 3, LANES), ``a[j, 0, m] == 1``;
    ``x, out`` (LANES, samples)), sample by sample, so each stage's recursion overlaps the
    next one's and the signals' run side by side (compiled: in vector registers): the
    recursion every weighting runs, plain Python that numba compiles (:func:`_recursion`)."""
    stages = a.shape[0]
    z0, z1 = np.zeros((stages, LANES)), np.zeros((stages, LANES))
    v = np.empty(LANES)
    for k in range(x.shape[1]):
        for m in range(LANES):
            v[m] = x[m, k]
        for j in range(stages):
            for m in range(LANES):
                vm = v[m]
                yk = b[j, 0, m] * vm + z0[j, m]
                z0[j, m] = b[j, 1, m] * vm + z1[j, m] - a[j, 1, m] * yk
                # a second-order stage's z[2] is always 0.0; added, as lfilter adds it
                z1[j, m] = b[j, 2, m] * vm + 0.0 - a[j, 2, m] * yk
                v[m] = yk
        for m in range(LANES):
            out[m, k] = v[m]


def iir_bank_runs(b: Array, a: Array, x: Array, starts: NDArray[np.int64], out: Array) -> None:
    """:func:`iir_bank` of each run ``starts[r]:starts[r + 1]`` of the samples, from rest,
    with the run's own stages ``b[r], a[r]`` (shape (runs, stages, 3, LANES)): the same
    recursion, its state cleared where each run starts."""
    stages = a.shape[1]
    z0, z1 = np.zeros((stages, LANES)), np.zeros((stages, LANES))
    v = np.empty(LANES)
    for r in range(starts.size - 1):
        z0[:] = 0.0
        z1[:] = 0.0
        for k in range(starts[r], starts[r + 1]):
            for m in range(LANES):
                v[m] = x[m, k]
            for j in range(stages):
                for m in range(LANES):
                    vm = v[m]
                    yk = b[r, j, 0, m] * vm + z0[j, m]
                    z0[j, m] = b[r, j, 1, m] * vm + z1[j, m] - a[r, j, 1, m] * yk
                    z1[j, m] = b[r, j, 2, m] * vm + 0.0 - a[r, j, 2, m] * yk
                    v[m] = yk
            for m in range(LANES):
                out[m, k] = v[m]


@functools.cache
def _run_recursion() -> Any:
    """:func:`iir_bank_runs` compiled (the interpreter's where numba is missing)."""
    try:
        from atn_viz.jit import compile_shared
    except ImportError:
        return iir_bank_runs
    return compile_shared(iir_bank_runs)


@functools.cache
def _recursion() -> Any:
    """:func:`iir_bank` compiled (the interpreter's where numba is missing)."""
    try:
        from atn_viz.jit import compile_shared
    except ImportError:
        return iir_bank
    return compile_shared(iir_bank)


def _expm(M: Array) -> Array:
    """``exp(M)`` of a small matrix: scaling and squaring of the Taylor series (the terms
    past 20 are below 1e-25 of the sum once ``‖M‖ ≤ 1/4``)."""
    norm = float(np.max(np.sum(np.abs(M), axis=1)))
    k = max(0, math.ceil(math.log2(norm / 0.25))) if norm > 0.25 else 0
    X = M / 2.0**k
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for j in range(1, 21):
        term = term @ X / j
        E = E + term
    for _ in range(k):
        E = E @ E
    return E


@functools.lru_cache(maxsize=64)
def _discrete(num: tuple[float, ...], den: tuple[float, ...], dt: float) -> tuple[Array, Array]:
    """A stage's first-order-hold discretisation at step ``dt`` (the same few every run),
    as ``b, a`` of equal length with ``a[0] = 1``.

    The stage ``num/den`` in controllable canonical form ``(A, B, C, D)``; with the input
    linear between samples the state moves as ``x⁺ = Φ x + Γ₀ u + Γ₁ (u⁺ − u)``, where
    ``exp([[A h, B h, 0], [0, 0, 1], [0, 0, 0]])`` holds ``Φ, Γ₀, Γ₁``; in the state
    ``x − Γ₁ u`` that is ``(Φ, Γ₀ − Γ₁ + Φ Γ₁, C, D + C Γ₁)``, whose transfer function is
    ``det(zI − Φ + B_d C) + (D_d − 1) det(zI − Φ)`` over ``det(zI − Φ)`` (as
    ``scipy.signal.cont2discrete(method="foh")`` computes it).
    """
    d = np.array(den, dtype=float)
    b = np.array(num, dtype=float) / d[0]
    d = d / d[0]
    n = d.size - 1
    b = np.concatenate([np.zeros(n + 1 - b.size), b])
    D = b[0]
    C = b[1:] - D * d[1:]
    A = np.zeros((n, n))
    A[0, :] = -d[1:]
    A[1:, :-1] = np.eye(n - 1)
    M = np.zeros((n + 2, n + 2))
    M[:n, :n] = A * dt
    M[0, n] = dt  # B = e₀
    M[n, n + 1] = 1.0
    E = _expm(M)
    Phi, G0, G1 = E[:n, :n], E[:n, n], E[:n, n + 1]
    Bd = G0 - G1 + Phi @ G1
    Dd = D + C @ G1
    dend = np.real(np.poly(Phi))
    numd = np.real(np.poly(Phi - np.outer(Bd, C))) + (Dd - 1.0) * dend
    return numd, dend


def weighted(w: Weighting, t: Array, a: Array) -> Array:
    """``a`` weighted by ``w`` in continuous time, from rest (``a`` measured from ``a[0]``)."""
    return _filter(sections(w), t, a - a[0])


def rms(t: Array, a: Array) -> float:
    """``sqrt(1/T ∫ a² dt)`` (trapezoid)."""
    T = float(t[-1] - t[0])
    return math.sqrt(float(np.trapezoid(a * a, t)) / T) if T > 0 else 0.0


def _energy(t: Array, y: Array) -> Array:
    """``∫ y² dt`` from ``t[0]`` to each sample (trapezoid), along the last axis of ``y``
    (one signal, or signals as rows)."""
    out = np.zeros(y.shape)
    np.cumsum(0.5 * (y[..., 1:] ** 2 + y[..., :-1] ** 2) * np.diff(t), axis=-1, out=out[..., 1:])
    return out


def running_rms(t: Array, a: Array, tau_s: float = 1.0) -> Array:
    """ISO 2631-1's running r.m.s. over the last ``tau_s`` (linear integration)."""
    energy = _energy(t, a)
    back = np.interp(t - tau_s, t, energy, left=0.0)
    span = np.minimum(t - t[0], tau_s)
    out = np.zeros_like(a)
    ok = span > 0
    out[ok] = np.sqrt(np.maximum(energy[ok] - back[ok], 0.0) / tau_s)
    return out


def iso2631(t: Array, ax: Array, ay: Array, az: Array) -> tuple[dict[str, float], dict[str, Array]]:
    """ISO 2631-1: weighted r.m.s. (Wd on x and y, Wk on z), the largest 1 s running
    r.m.s. (MTVV) lateral, the vibration dose value VDV_z and the motion sickness dose
    value MSDV_z (Wf on z); and the weighted signals."""
    names = ("Wd", "Wd", "Wk", "Wf")
    jobs = [
        (sections(WEIGHTINGS[w]), a - a[0]) for w, a in zip(names, (ax, ay, az, az), strict=True)
    ]
    wx, wy, wz, wf = _filter_bank(jobs, t)
    return _iso2631(t, wx, wy, wz, wf)


def _iso2631(
    t: Array, wx: Array, wy: Array, wz: Array, wf: Array
) -> tuple[dict[str, float], dict[str, Array]]:
    """:func:`iso2631` from the weighted signals (Wd on x and y, Wk and Wf on z)."""
    indices = {
        "awd_x_mps2": rms(t, wx),
        "awd_y_mps2": rms(t, wy),
        "awk_z_mps2": rms(t, wz),
        "mtvv_y_mps2": float(np.max(running_rms(t, wy))),
        "vdv_z_mps1_75": float(np.trapezoid(wz**4, t)) ** 0.25,
        "msdv_z_mps1_5": math.sqrt(float(np.trapezoid(wf * wf, t))),
    }
    signals = {
        "weighted_x_Wd_mps2": wx,
        "weighted_y_Wd_mps2": wy,
        "weighted_z_Wk_mps2": wz,
        "weighted_z_Wf_mps2": wf,
    }
    return indices, signals


#: EN 12299 P_CT constants (A, B, C, D, E) for standing and seated passengers
P_CT_CONSTANTS = {
    "standing": (28.54, 20.69, 11.1, 0.185, 2.283),
    "seated": (8.97, 9.68, 5.9, 0.120, 1.626),
}
#: the low-pass of lateral acceleration and roll velocity for P_CT, Hz; the jerk's span, s
P_CT_LOWPASS_HZ, P_CT_JERK_SPAN_S, P_CT_MARGIN_S = 0.3, 1.0, 1.6


def _lowpass(f_hz: float) -> list[tuple[Array, Array]]:
    """A second-order Butterworth low-pass at ``f_hz`` as one stage (applied to a signal
    measured from its first value, which is added back: started settled)."""
    w = 2 * math.pi * f_hz
    return [(_poly(w * w), _poly(1.0, w / BAND_Q, w * w))]


def p_ct(
    t: Array, ay: Array, roll_rate_radps: Array, transitions: list[tuple[float, float]]
) -> list[dict[str, float]]:
    """EN 12299's percentage of passengers dissatisfied in each curve transition:
    ``P_CT = max(0, A ÿ + B y⃛ − C) + D φ̇^E`` with ÿ the largest lateral acceleration
    (0.3 Hz low-pass, m/s²), y⃛ the largest lateral jerk (its change over 1 s, m/s³) and φ̇
    the largest roll velocity (°/s, 0.3 Hz low-pass), each over the transition widened by
    1.6 s on both sides."""
    stages = _lowpass(P_CT_LOWPASS_HZ)
    y, roll = _filter_bank(
        [(stages, ay - ay[0]), (stages, roll_rate_radps - roll_rate_radps[0])], t
    )
    return _p_ct(t, y + ay[0], roll + roll_rate_radps[0], transitions)


def _p_ct(
    t: Array, y: Array, roll_radps: Array, transitions: list[tuple[float, float]]
) -> list[dict[str, float]]:
    """:func:`p_ct` from the low-passed lateral acceleration and roll velocity."""
    back = np.interp(t - P_CT_JERK_SPAN_S, t, y, left=y[0])
    jerk = (y - back) / P_CT_JERK_SPAN_S
    peaks = (np.abs(y), np.abs(jerk), np.abs(np.degrees(roll_radps)))
    out = []
    for t0, t1 in transitions:
        # the samples t0 − margin ≤ t ≤ t1 + margin: a slice, as the times rise
        lo = int(np.searchsorted(t, t0 - P_CT_MARGIN_S, side="left"))
        hi = int(np.searchsorted(t, t1 + P_CT_MARGIN_S, side="right"))
        if hi <= lo:
            continue
        acc, jer, rol = (float(np.max(x[lo:hi])) for x in peaks)
        row = {"from_t_s": t0, "to_t_s": t1, "accel_mps2": acc, "jerk_mps3": jer, "roll_degps": rol}
        for who, (A, B, C, D, E) in P_CT_CONSTANTS.items():
            row[f"p_ct_{who}_pct"] = max(0.0, A * acc + B * jer - C) + D * rol**E
        out.append(row)
    return out


def n_mv(t: Array, ax: Array, ay: Array, az: Array, block_s: float = 5.0) -> float | None:
    """EN 12299's mean comfort, standard method: ``6 √(a_XP95² + a_YP95² + a_ZP95²)`` with
    the 95th percentiles of 5 s r.m.s. values, Wd on x and y, Wb on z (``None`` for a run
    shorter than one block)."""
    names = ("Wd", "Wd", "Wb")
    jobs = [(sections(WEIGHTINGS[w]), a - a[0]) for w, a in zip(names, (ax, ay, az), strict=True)]
    wx, wy, wb = _filter_bank(jobs, t)
    return _n_mv(t, wx, wy, wb, block_s)


def _n_mv(t: Array, wx: Array, wy: Array, wb: Array, block_s: float = 5.0) -> float | None:
    """:func:`n_mv` from the weighted signals (Wd on x and y, the same as ISO 2631's ``a_wd``;
    Wb on z)."""
    blocks = int((t[-1] - t[0]) // block_s)
    if blocks < 1:
        return None
    edges = t[0] + block_s * np.arange(blocks + 1)
    lo = np.searchsorted(t, edges[:-1], side="left")  # each block: edges[k] ≤ t ≤ edges[k+1]
    hi = np.searchsorted(t, edges[1:], side="right")
    last = np.maximum(hi - 1, lo)
    span = t[last] - t[lo]
    # each block's r.m.s. (trapezoid, as :func:`rms`) from the running integral of y²,
    # the three signals as rows of one array
    energy = _energy(t, np.stack([wx, wy, wb]))
    inside = np.maximum(energy[:, last] - energy[:, lo], 0.0)
    span = np.broadcast_to(span, inside.shape)
    values = np.sqrt(np.divide(inside, span, out=np.zeros(inside.shape), where=span > 0))
    total = 0.0
    for p95 in np.percentile(values, 95, axis=1):
        total += float(p95) ** 2
    return 6.0 * math.sqrt(total)


#: the last few guideways' transition stretches, by identity (a sweep's runs share one)
_STRETCHES: dict[int, tuple[Any, list[tuple[float, float]]]] = {}


def transition_stretches(guideway: Any) -> list[tuple[float, float]]:
    """The stretches ``[a, b]`` of a guideway where its curvature changes (``dk_z/ds ≠ 0``,
    sampled every 0.5 m), kept for the guideway's next runs."""
    import weakref

    kept = _STRETCHES.get(id(guideway))
    if kept is not None and kept[0]() is guideway:
        return kept[1]
    step = 0.5
    L = guideway.length_m
    grid = np.arange(0.0, L, step)
    changing = np.abs(guideway.evaluate(grid).dk_ds_1pm2[:, 2]) > 1e-9
    edges = np.flatnonzero(np.diff(changing.astype(int)))
    starts = list(grid[edges[changing[edges + 1]] + 1]) if edges.size else []
    if changing[0]:
        starts.insert(0, 0.0)
    stretches = []
    for a in starts:
        i = int(a / step)
        j = i
        while j < len(changing) and changing[j]:
            j += 1
        stretches.append((float(a), float(min(j * step, L))))
    if len(_STRETCHES) >= 16:
        _STRETCHES.pop(next(iter(_STRETCHES)))
    _STRETCHES[id(guideway)] = (weakref.ref(guideway), stretches)
    return stretches


def transitions_of(guideway: Any, t: Array, s: Array) -> list[tuple[float, float]]:
    """The times the vehicle rode each curve transition (a stretch where the curvature
    changes: ``dk_z/ds ≠ 0``), from the ride's stations."""
    stretches = transition_stretches(guideway)
    L = guideway.length_m
    local = np.mod(s, L) if guideway.closed else np.clip(s, 0.0, L)
    out = []
    for a, b in stretches:
        inside = (local >= a) & (local <= b)
        if not np.any(inside):
            continue
        idx = np.flatnonzero(inside)
        # each pass over the stretch (laps): runs of consecutive samples
        breaks = np.flatnonzero(np.diff(idx) > 1)
        for run in np.split(idx, breaks + 1):
            out.append((float(t[run[0]]), float(t[run[-1]])))
    return sorted(out)


#: the weighted signals a run's series gain (NaN where a run has too few samples)
WEIGHTED_SERIES = (
    "weighted_x_Wd_mps2",
    "weighted_y_Wd_mps2",
    "weighted_z_Wk_mps2",
    "weighted_z_Wf_mps2",
)


def comfort(series: dict[str, Array], guideway: Any) -> tuple[dict[str, Any], dict[str, Array]]:
    """The ``comfort`` object of ``simulate --json`` (docs/formats.md) from a run's series,
    and the weighted signals for its recording."""
    t = series["t_s"]
    ax, ay, az = series["longitudinal_mps2"], series["lateral_mps2"], series["vertical_mps2"]
    if len(t) < 8 or not all(np.all(np.isfinite(a)) for a in (ax, ay, az)):
        empty = {k: np.full(t.shape, np.nan) for k in WEIGHTED_SERIES}
        return {"iso2631": None, "en12299": None}, empty
    s = series["s_m"]
    roll = series["cabin_roll_rate_radps"]
    return indices(t, ax, ay, az, roll, transitions_of(guideway, t, s))


def indices(
    t: Array,
    ax: Array,
    ay: Array,
    az: Array,
    roll_radps: Array,
    transitions: list[tuple[float, float]],
) -> tuple[dict[str, Any], dict[str, Array]]:
    """ISO 2631-1 and EN 12299 from the cabin's specific force, its roll velocity in the
    world and the times of the curve transitions (``{"iso2631", "en12299"}``), and the
    weighted signals. The seven filtered signals are made in one :func:`_filter_bank` call."""
    x, y, z, roll = (a - a[0] for a in (ax, ay, az, roll_radps))
    wx, wy, wz, wf, wb, y_low, roll_low = _filter_bank(_jobs(x, y, z, roll), t)
    y_low += ay[0]
    roll_low += roll_radps[0]
    return _scored(t, (wx, wy, wz, wf, wb, y_low, roll_low), transitions)


def _jobs(
    ax: Array, ay: Array, az: Array, roll_radps: Array
) -> list[tuple[list[tuple[Array, Array]], Array]]:
    """The seven filtered signals of :func:`indices`: Wd on x and y, Wk, Wf and Wb on z, the
    P_CT low-pass on y and the roll velocity (each signal measured from its first value)."""
    low = _lowpass(P_CT_LOWPASS_HZ)
    w = {name: sections(WEIGHTINGS[name]) for name in ("Wd", "Wk", "Wf", "Wb")}
    return [
        (w["Wd"], ax),
        (w["Wd"], ay),
        (w["Wk"], az),
        (w["Wf"], az),
        (w["Wb"], az),
        (low, ay),
        (low, roll_radps),
    ]


def indices_runs(
    t: Array,
    ax: Array,
    ay: Array,
    az: Array,
    roll_radps: Array,
    starts: NDArray[np.intp],
    transitions: list[list[tuple[float, float]]],
) -> list[dict[str, Any]]:
    """:func:`indices` of each run ``starts[r]:starts[r + 1]`` of the samples (many rides
    end to end, ``transitions[r]`` the run's), without the weighted signals: the same
    numbers, every run's seven filtered signals made in one :func:`_filter_runs` call."""
    first = starts[:-1]
    counts = np.diff(starts)
    at_start = [np.repeat(a[first], counts) for a in (ax, ay, az, roll_radps)]
    x, y, z, roll = (a - a0 for a, a0 in zip((ax, ay, az, roll_radps), at_start, strict=True))
    wx, wy, wz, wf, wb, y_low, roll_low = _filter_runs(_jobs(x, y, z, roll), t, starts)
    y_low += at_start[1]
    roll_low += at_start[3]
    return _scored_runs(t, (wx, wy, wz, wf, wb, y_low, roll_low), starts, transitions)


def _scored_runs(
    t: Array,
    filtered: tuple[Array, ...],
    starts: NDArray[np.intp],
    transitions: list[list[tuple[float, float]]],
) -> list[dict[str, Any]]:
    """:func:`_scored` of each run ``starts[r]:starts[r + 1]`` (``t`` increasing within
    each): the formulas of :func:`_iso2631`, :func:`_p_ct` and :func:`_n_mv` with every
    element-wise step done over all runs at once and only the sums, running integrals,
    look-backs and percentiles run by run (each on its run's samples alone, so the same
    numbers: a test holds them equal bit for bit)."""
    wx, wy, wz, wf, wb, y_low, roll_low = filtered
    runs = starts.size - 1
    first, end = starts[:-1], starts[1:]
    d = np.diff(t)  # d[end[r] − 1] crosses to the next run: no run's slice holds it
    # np.trapezoid's terms d (y[1:] + y[:-1]) / 2 of awd_x, awd_y, awk_z, VDV_z, MSDV_z
    integrands = (wx * wx, wy * wy, wz * wz, wz**4, wf * wf)
    trapezoids = np.empty((len(integrands), max(t.size - 1, 0)))
    for i, y in enumerate(integrands):
        trapezoids[i] = d * (y[1:] + y[:-1]) / 2.0
    # _energy's terms of Wd x, Wd y (also the running r.m.s.'s) and Wb z; its running sums
    weighted = np.stack([wx, wy, wb])
    steps = 0.5 * (weighted[:, 1:] ** 2 + weighted[:, :-1] ** 2) * d
    energy = np.zeros(weighted.shape)
    back = np.empty(t.size)  # the running r.m.s.'s energy 1 s before
    y_back = np.empty(t.size)  # the low-passed lateral acceleration P_CT_JERK_SPAN_S before
    sums = np.empty((runs, len(integrands)))
    for r in range(runs):
        a, b = int(first[r]), int(end[r])
        sums[r] = trapezoids[:, a : b - 1].sum(axis=1)
        np.cumsum(steps[:, a : b - 1], axis=-1, out=energy[:, a + 1 : b])
        tr = t[a:b]
        back[a:b] = np.interp(tr - 1.0, tr, energy[1, a:b], left=0.0)
        y_back[a:b] = np.interp(tr - P_CT_JERK_SPAN_S, tr, y_low[a:b], left=y_low[a])
    # running_rms (tau_s = 1 s) of Wd y, its largest value in each run
    counts = end - first
    span = np.minimum(t - np.repeat(t[first], counts), 1.0)
    ok = span > 0
    running = np.zeros(t.size)
    running[ok] = np.sqrt(np.maximum(energy[1][ok] - back[ok], 0.0) / 1.0)
    mtvv = np.maximum.reduceat(running, first) if runs else running[:0]
    # P_CT: the largest |lateral acceleration|, |jerk| and |roll velocity| over each
    # transition widened by P_CT_MARGIN_S, for all transitions of all runs at once
    jerk = (y_low - y_back) / P_CT_JERK_SPAN_S
    peaks = (np.abs(y_low), np.abs(jerk), np.abs(np.degrees(roll_low)))
    keys = _run_keys(t, starts)
    of_run = np.repeat(np.arange(runs), [len(tr) for tr in transitions])
    t0, t1 = np.array([x for tr in transitions for x in tr], dtype=float).reshape(-1, 2).T
    lo = _search_runs(keys, of_run, t0 - P_CT_MARGIN_S, "left")
    hi = _search_runs(keys, of_run, t1 + P_CT_MARGIN_S, "right")
    held = hi > lo  # (a window with no sample is no transition ridden)
    windows = list(zip(of_run[held].tolist(), lo[held].tolist(), hi[held].tolist(), strict=True))
    at = np.stack([lo[held], hi[held]], axis=1).ravel()
    maxima: list[list[float]] = [
        np.maximum.reduceat(np.append(x, 0.0), at)[::2].tolist() if at.size else [] for x in peaks
    ]
    worst: list[dict[str, float | None]] = [dict.fromkeys(P_CT_CONSTANTS) for _ in range(runs)]
    seen = [0] * runs
    for (r, _, _), acc, jer, rol in zip(windows, *maxima, strict=True):
        seen[r] += 1
        for who, (A, B, C, D, E) in P_CT_CONSTANTS.items():
            value = max(0.0, A * acc + B * jer - C) + D * rol**E
            held = worst[r][who]
            worst[r][who] = value if held is None else max(held, value)
    n_mv = _n_mv_runs(t, energy, starts, keys)
    out = []
    for r in range(runs):
        a, b = int(first[r]), int(end[r])
        T = float(t[b - 1] - t[a])
        x2, y2, z2, z4, f2 = (float(v) for v in sums[r])
        iso = {
            "awd_x_mps2": math.sqrt(x2 / T) if T > 0 else 0.0,
            "awd_y_mps2": math.sqrt(y2 / T) if T > 0 else 0.0,
            "awk_z_mps2": math.sqrt(z2 / T) if T > 0 else 0.0,
            "mtvv_y_mps2": float(mtvv[r]),
            "vdv_z_mps1_75": z4**0.25,
            "msdv_z_mps1_5": math.sqrt(f2),
        }
        out.append(
            {
                "iso2631": iso,
                "en12299": {
                    "n_mv": n_mv[r],
                    "p_ct_standing_pct": worst[r]["standing"],
                    "p_ct_seated_pct": worst[r]["seated"],
                    "transitions": seen[r],
                },
            }
        )
    return out


def _run_keys(t: Array, starts: NDArray[np.intp]) -> NDArray[np.complex128]:
    """Each sample's run and time as one number ``run + 1j t``, in increasing order over all
    the runs (numpy orders complex numbers by their real part, then their imaginary), so
    one :func:`numpy.searchsorted` finds places within each run (:func:`_search_runs`)."""
    keys = np.empty(t.size, dtype=np.complex128)
    keys.real = np.repeat(np.arange(starts.size - 1), np.diff(starts))
    keys.imag = t
    return keys


def _search_runs(
    keys: NDArray[np.complex128], run: NDArray[np.intp], x: Array, side: Any
) -> NDArray[np.intp]:
    """Where each ``x`` falls among the times of its run ``run`` (``np.searchsorted`` of
    that run's times, plus where the run starts)."""
    query = np.empty(x.size, dtype=np.complex128)
    query.real = run
    query.imag = x
    return np.searchsorted(keys, query, side=side)


def _n_mv_runs(
    t: Array,
    energy: Array,
    starts: NDArray[np.intp],
    keys: NDArray[np.complex128],
    block_s: float = 5.0,
) -> list[float | None]:
    """:func:`_n_mv` of each run ``starts[r]:starts[r + 1]`` from the running integrals of
    Wd x², Wd y², Wb z² (:func:`_energy` of each run, shape (3, n)) and the runs' keys
    (:func:`_run_keys`): every run's blocks at once, the percentiles of the runs with as
    many blocks in one call."""
    first, end = starts[:-1], starts[1:]
    blocks = ((t[end - 1] - t[first]) // block_s).astype(np.intp)
    scored = np.flatnonzero(blocks >= 1)
    count = blocks[scored]
    # each scored run's blocks, end to end: block k of run r from its edge k to edge k + 1
    run = np.repeat(scored, count)
    k = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    start = t[first[run]] + block_s * k  # edges[k] = t[0] + block_s k, as np.arange's
    stop = t[first[run]] + block_s * (k + 1)
    lo = _search_runs(keys, run, start, "left")  # each block: edges[k] ≤ t ≤ edges[k+1]
    hi = _search_runs(keys, run, stop, "right")
    last = np.maximum(hi - 1, lo)
    span = np.broadcast_to(t[last] - t[lo], (3, lo.size))
    inside = np.maximum(energy[:, last] - energy[:, lo], 0.0)
    values = np.sqrt(np.divide(inside, span, out=np.zeros(inside.shape), where=span > 0))
    out: list[float | None] = [None] * (starts.size - 1)
    offset = np.cumsum(count) - count
    for n in np.unique(count).tolist():
        group = np.flatnonzero(count == n)
        columns = offset[group][:, None] + np.arange(n)  # (runs, blocks)
        p95s = np.percentile(values[:, columns], 95, axis=-1).T  # (runs, 3)
        for r, p95 in zip(scored[group].tolist(), p95s, strict=True):
            total = 0.0
            for x in p95:
                total += float(x) ** 2
            out[r] = 6.0 * math.sqrt(total)
    return out


def _scored(
    t: Array, filtered: tuple[Array, ...], transitions: list[tuple[float, float]]
) -> tuple[dict[str, Any], dict[str, Array]]:
    """:func:`indices` from the seven filtered signals (:func:`_jobs`; the low-passed two
    with their first values added back)."""
    wx, wy, wz, wf, wb, y_low, roll_low = filtered
    rows = _p_ct(t, y_low, roll_low, transitions)
    worst = {who: max((r[f"p_ct_{who}_pct"] for r in rows), default=None) for who in P_CT_CONSTANTS}
    iso, signals = _iso2631(t, wx, wy, wz, wf)
    return {
        "iso2631": iso,
        "en12299": {
            "n_mv": _n_mv(t, wx, wy, wb),
            "p_ct_standing_pct": worst["standing"],
            "p_ct_seated_pct": worst["seated"],
            "transitions": len(rows),
        },
    }, signals
