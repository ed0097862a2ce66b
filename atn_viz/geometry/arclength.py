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


def _interpolate(f: Callable[[Array], Array], deg: int) -> Array:
    """``numpy.polynomial.chebyshev.chebinterpolate(f, deg)``, its points and matrix kept
    between calls (the same arrays, so the same numbers: only the building is saved)."""
    if deg not in _NODES:
        x = cheb.chebpts1(deg + 1)
        _NODES[deg] = (x, cheb.chebvander(x, deg))
    x, m = _NODES[deg]
    order = deg + 1
    c = np.dot(m.T, f(x))
    c[0] /= order
    c[1:] /= 0.5 * order
    return np.asarray(c)


def _adaptive_cheb(f: Callable[[Array], Array]) -> Array:
    """Chebyshev coefficients of ``f`` on [-1, 1]; degree doubles until the tail is negligible."""
    deg = 8
    while True:
        coef = _interpolate(f, deg)
        scale = max(float(np.max(np.abs(coef))), 1e-300)
        if np.max(np.abs(coef[-3:])) <= 1e-15 * scale or deg >= _MAX_DEGREE:
            return np.asarray(coef, dtype=float)
        deg *= 2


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
        self._forward: list[Array] = []
        self._inverse: list[Array] = []
        for i in range(m):
            a, b = self.edges[i], self.edges[i + 1]
            key = None if keys is None else (keys[i], float(b - a))
            if key is not None and key in _FIT_CACHE:
                const, forward, inverse, length = _FIT_CACHE[key]
                self.constant_speed[i] = const
                self.s_edges[i + 1] = self.s_edges[i] + length
                self._forward.append(forward)
                self._inverse.append(inverse)
                continue
            n_before = len(self._forward)
            self._fit_piece(i, a, b, speed)
            if key is not None and len(self._forward) > n_before:
                if len(_FIT_CACHE) > _FIT_CACHE_SIZE:
                    _FIT_CACHE.clear()
                _FIT_CACHE[key] = (
                    self.constant_speed[i],
                    self._forward[i],
                    self._inverse[i],
                    float(self.s_edges[i + 1] - self.s_edges[i]),
                )
        self.length = float(self.s_edges[-1])
        self._forward_T = _stacked(self._forward)
        self._inverse_T = _stacked(self._inverse)

    def _fit_piece(self, i: int, a: float, b: float, speed: Speed) -> None:
        """Fit piece ``i`` on ``[a, b]``: its forward series, inverse series and end station."""
        half = 0.5 * (b - a)
        idx = np.full(1, i, dtype=np.intp)

        def f(x: Array, a: float = a, half: float = half, i: int = i) -> Array:
            return speed(a + (x + 1.0) * half, np.full(x.shape, i, dtype=np.intp))

        coef = _adaptive_cheb(f)
        if np.all(np.abs(coef[1:]) <= 1e-15 * abs(coef[0])):
            v = float(speed(np.array([0.5 * (a + b)]), idx)[0])
            self.constant_speed[i] = v
            self.s_edges[i + 1] = self.s_edges[i] + v * (b - a)
            self._forward.append(np.zeros(0))
            self._inverse.append(np.zeros(0))
            return
        integral = np.asarray(cheb.chebint(coef, lbnd=-1.0) * half, dtype=float)  # s − s_a in x
        self._forward.append(integral)
        length = float(cheb.chebval(1.0, integral))
        self.s_edges[i + 1] = self.s_edges[i] + length
        self._inverse.append(self._build_inverse(integral, coef, half, length))

    @staticmethod
    def _build_inverse(integral: Array, coef: Array, half: float, length: float) -> Array:
        """Chebyshev series of x(σ), σ ∈ [-1, 1] ↦ s − s_a = (σ + 1) length / 2, by Newton."""

        n_int, n_coef = len(integral), len(coef)
        degree = max(n_int, n_coef) - 1

        def newton_step(x: Array, target: Array) -> Array:
            # one table of T_k(x) serves both series (a third of chebval's work, twice)
            T = cheb.chebvander(x, degree)
            return (T[:, :n_int] @ integral - target) / (T[:, :n_coef] @ coef * half)

        def x_of_sigma(sigma: Array) -> Array:
            target = 0.5 * (sigma + 1.0) * length
            x = sigma.copy()
            for _ in range(30):  # Newton: quadratic, so one more step after 1e-13 is exact
                step = newton_step(x, target)
                x = np.clip(x - step, -1.0, 1.0)
                if np.max(np.abs(step)) < 1e-13:
                    return np.clip(x - newton_step(x, target), -1.0, 1.0)
            return x

        return _adaptive_cheb(x_of_sigma)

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
