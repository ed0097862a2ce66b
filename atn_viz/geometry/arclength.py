"""Exact maps between a curve parameter ``p`` and 3D arc length ``s``, piece by piece.

On each piece the speed ``ds/dp`` is interpolated by a Chebyshev series to rounding
level, integrated exactly, and the inverse is interpolated the same way, so ``s(p)`` and
``p(s)`` agree to ~1e-12 m; pieces of constant speed are handled in closed form.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.polynomial import chebyshev as cheb
from numpy.typing import NDArray

Array = NDArray[np.float64]
Speed = Callable[[Array, NDArray[np.intp]], Array]

_MAX_DEGREE = 128
#: fitted pieces by a caller's key (the piece's defining numbers and length): the editor
#: rebuilds a guideway per drag, and most of its pieces have not changed
_FIT_CACHE: dict[Any, tuple[float, Array, Array, float]] = {}
_FIT_CACHE_SIZE = 20000


#: each degree's Chebyshev points and Vandermonde matrix, as ``chebinterpolate`` builds them
_NODES: dict[int, tuple[Array, Any]] = {}


class ArcLengthMap:
    """Piecewise ``s(p)`` and its inverse.

    Parameters
    ----------
    edges : ndarray, shape (m + 1,)
        Parameter values where pieces meet, increasing.
    speed : callable ``(p, piece) -> ds/dp``
        Vectorized speed, smooth inside each piece.
    """

    def __init__(self, edges: Array, speed: Speed, keys: list[Any] | None = None):
        self.edges = np.asarray(edges, dtype=float)
        m = len(self.edges) - 1
        self.s_edges = np.zeros(m + 1)
        self.constant_speed = np.zeros(m)  # > 0 where the piece has constant speed
        fits: list[_Fit | None] = [None] * m
        todo: list[int] = []
        piece_keys: list[Any] = [None] * m
        for i in range(m):
            if keys is not None:
                piece_keys[i] = (keys[i], float(self.edges[i + 1] - self.edges[i]))
                fits[i] = _FIT_CACHE.get(piece_keys[i])
            if fits[i] is None:
                todo.append(i)
        # the pieces not remembered, fitted together (a batch shares each step's work)
        for at in range(0, len(todo), _BATCH_PIECES):
            batch = todo[at : at + _BATCH_PIECES]
            for i, fitted in zip(batch, _fit_pieces(self.edges, batch, speed), strict=True):
                fits[i] = fitted
                if piece_keys[i] is not None:
                    if len(_FIT_CACHE) > _FIT_CACHE_SIZE:
                        _FIT_CACHE.clear()
                    _FIT_CACHE[piece_keys[i]] = fitted
        self._forward: list[Array] = []
        self._inverse: list[Array] = []
        for i, fit in enumerate(fits):
            assert fit is not None
            const, forward, inverse, length = fit
            self.constant_speed[i] = const
            self.s_edges[i + 1] = self.s_edges[i] + length
            self._forward.append(forward)
            self._inverse.append(inverse)
        self.length = float(self.s_edges[-1])
        self._forward_T = _stacked(self._forward)
        self._inverse_T = _stacked(self._inverse)

    def piece_of_p(self, p: Array, side: str = "right") -> NDArray[np.intp]:
        idx = np.searchsorted(self.edges, p, side=side) - 1  # type: ignore[call-overload]
        return np.clip(idx, 0, len(self.edges) - 2)

    def piece_of_s(self, s: Array, side: str = "right") -> NDArray[np.intp]:
        idx = np.searchsorted(self.s_edges, s, side=side) - 1  # type: ignore[call-overload]
        return np.clip(idx, 0, len(self.s_edges) - 2)

    def s_of_p(self, p: Array, side: str = "right") -> Array:
        """Arc length at parameter values ``p``."""
        p = np.asarray(p, dtype=float)
        idx = self.piece_of_p(p, side)
        a, b = self.edges[idx], self.edges[idx + 1]
        out = self.s_edges[idx] + self.constant_speed[idx] * (p - a)
        curved = self.constant_speed[idx] <= 0
        if curved.any():
            c = idx[curved]
            x = (2.0 * p[curved] - (a[curved] + b[curved])) / (b[curved] - a[curved])
            out[curved] = self.s_edges[c] + _clenshaw(x, self._forward_T, c)
        return out

    def p_of_s(self, s: Array, side: str = "right") -> tuple[Array, NDArray[np.intp]]:
        """Parameter values at arc lengths ``s``, and the piece of each."""
        s = np.asarray(s, dtype=float)
        idx = self.piece_of_s(s, side)
        a, b = self.edges[idx], self.edges[idx + 1]
        sa = self.s_edges[idx]
        speed = self.constant_speed[idx]
        curved = speed <= 0
        out = a + (s - sa) / np.where(curved, 1.0, speed)
        if curved.any():
            c = idx[curved]
            sa_c, sb_c = sa[curved], self.s_edges[c + 1]
            sigma = (2.0 * s[curved] - (sa_c + sb_c)) / (sb_c - sa_c)
            x = _clenshaw(sigma, self._inverse_T, c)
            out[curved] = a[curved] + (x + 1.0) * 0.5 * (b[curved] - a[curved])
        return out, idx


#: a fit: (constant speed or 0, forward series, inverse series, length)
_Fit = tuple[float, Array, Array, float]
#: pieces fitted in one batch (bounds the Chebyshev tables: at most 129 x 129 a piece)
_BATCH_PIECES = 64


def _adaptive_batch(f: Callable[[Array, list[int]], Array], count: int) -> list[Array]:
    """Chebyshev coefficients on [-1, 1] of ``count`` functions at once, each one's degree
    doubling from 8 until its own tail is negligible: ``f(x, which)`` returns functions
    ``which`` at the points ``x``, shape ``(len(which), len(x))``. Each degree's points and
    matrix are ``numpy.polynomial.chebyshev.chebinterpolate``'s, kept between calls, and
    its steps are applied to each function's own values (the same coefficients as
    ``chebinterpolate`` function by function)."""
    out: list[Array | None] = [None] * count
    pending = list(range(count))
    deg = 8
    while pending:
        if deg not in _NODES:
            x = cheb.chebpts1(deg + 1)
            _NODES[deg] = (x, cheb.chebvander(x, deg))
        x, mat = _NODES[deg]
        order = deg + 1
        values = f(x, pending)
        coef = np.array([np.dot(mat.T, v) for v in values])
        coef[:, 0] /= order
        coef[:, 1:] /= 0.5 * order
        scale = np.maximum(np.abs(coef).max(axis=1), 1e-300)
        small = np.abs(coef[:, -3:]).max(axis=1) <= 1e-15 * scale
        for row, j in enumerate(pending):
            if small[row] or deg >= _MAX_DEGREE:
                out[j] = coef[row]
        pending = [j for row, j in enumerate(pending) if not (small[row] or deg >= _MAX_DEGREE)]
        deg *= 2
    return [c for c in out if c is not None]


def _fit_pieces(edges: Array, pieces: list[int], speed: Speed) -> list[_Fit]:
    """Fit ``pieces`` of the map on ``edges``: each one's forward series ``s − s_a`` in
    ``x ∈ [-1, 1]``, inverse series ``x(σ)`` and length, or its constant speed.

    The speed at every piece's points is one call, and the inverse's Newton steps share
    one Chebyshev table; each piece's numbers are those of fitting it alone.
    """
    a = np.array([edges[i] for i in pieces])
    half = 0.5 * (np.array([edges[i + 1] for i in pieces]) - a)
    piece = np.array(pieces, dtype=np.intp)

    def speeds(x: Array, which: list[int]) -> Array:
        w = np.array(which, dtype=np.intp)
        p = a[w][:, None] + (x[None, :] + 1.0) * half[w][:, None]
        idx = np.repeat(piece[w], len(x))
        return np.asarray(speed(p.ravel(), idx), dtype=float).reshape(len(w), len(x))

    coefs = _adaptive_batch(speeds, len(pieces))
    fits: list[_Fit | None] = [None] * len(pieces)
    curved: list[int] = []
    integrals: list[Array] = []
    lengths: list[float] = []
    for j, coef in enumerate(coefs):
        if np.all(np.abs(coef[1:]) <= 1e-15 * abs(coef[0])):
            b = edges[pieces[j] + 1]
            mid = np.array([0.5 * (edges[pieces[j]] + b)])
            v = float(speed(mid, piece[j : j + 1])[0])
            fits[j] = (v, np.zeros(0), np.zeros(0), v * (b - edges[pieces[j]]))
            continue
        integral = np.asarray(cheb.chebint(coef, lbnd=-1.0) * half[j], dtype=float)
        curved.append(j)
        integrals.append(integral)
        lengths.append(float(cheb.chebval(1.0, integral)))
    inverses = _inverse_batch(
        integrals, [coefs[j] for j in curved], [float(half[j]) for j in curved], lengths
    )
    for j, integral, inverse, length in zip(curved, integrals, inverses, lengths, strict=True):
        fits[j] = (0.0, integral, inverse, length)
    return [f for f in fits if f is not None]


def _inverse_batch(
    integrals: list[Array], coefs: list[Array], halves: list[float], lengths: list[float]
) -> list[Array]:
    """Chebyshev series of ``x(σ)``, ``σ ∈ [-1, 1] ↦ s − s_a = (σ + 1) length / 2``, for
    each piece (its forward series ``integral``, speed series ``coef``, half width), by
    Newton from ``x = σ`` at each of the degrees :func:`_adaptive_batch` tries."""
    count = len(integrals)
    if count == 0:
        return []
    n_int = [len(c) for c in integrals]
    n_coef = [len(c) for c in coefs]
    degree = max(max(n_int), max(n_coef)) - 1

    def x_of_sigma(sigma: Array, which: list[int]) -> Array:
        n = len(sigma)
        target = 0.5 * (sigma + 1.0)[None, :] * np.array([lengths[j] for j in which])[:, None]
        half = np.array([halves[j] for j in which])[:, None]
        x = np.tile(sigma, (len(which), 1))

        def newton_step(rows: NDArray[np.intp]) -> Array:
            # one table of T_k(x) serves both series of every piece in ``rows``
            T = cheb.chebvander(x[rows].ravel(), degree)
            s_minus_sa = np.empty((len(rows), n))
            ds_dx = np.empty((len(rows), n))
            for k, r in enumerate(rows):
                j, Tj = which[r], T[k * n : (k + 1) * n]
                s_minus_sa[k] = Tj[:, : n_int[j]] @ integrals[j]
                ds_dx[k] = Tj[:, : n_coef[j]] @ coefs[j]
            return np.asarray((s_minus_sa - target[rows]) / (ds_dx * half[rows]))

        rows = np.arange(len(which))
        for _ in range(30):  # Newton: quadratic, so one more step after 1e-13 is exact
            step = newton_step(rows)
            x[rows] = np.clip(x[rows] - step, -1.0, 1.0)
            converged = np.abs(step).max(axis=1) < 1e-13
            final = rows[converged]
            if final.size:  # the one more step, for the pieces that just converged
                x[final] = np.clip(x[final] - newton_step(final), -1.0, 1.0)
            rows = rows[~converged]
            if rows.size == 0:
                break
        return x

    return _adaptive_batch(x_of_sigma, count)


def _stacked(series: list[Array]) -> Array:
    """Coefficient lists as one zero-padded array, shape (degree + 1, pieces)."""
    K = max([2, *(len(c) for c in series)])
    out = np.zeros((K, len(series)))
    for i, c in enumerate(series):
        out[: len(c), i] = c
    return out


def _clenshaw(x: Array, coef_T: Array, piece: NDArray[np.intp]) -> Array:
    """``Σ_k c_k T_k(x)`` with each point's own piece's coefficients, all points at once.

    One pass over the degree for every piece together, where a ``chebval`` per piece costs
    its Python overhead once per piece; zero padding leaves shorter series unchanged.
    """
    b1 = np.zeros_like(x)
    b2 = np.zeros_like(x)
    x2 = 2.0 * x
    for k in range(coef_T.shape[0] - 1, 0, -1):
        b1, b2 = coef_T[k][piece] + x2 * b1 - b2, b1
    return np.asarray(coef_T[0][piece] + x * b1 - b2)
