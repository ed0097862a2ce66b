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


def _adaptive_cheb(f: Callable[[Array], Array]) -> Array:
    """Chebyshev coefficients of ``f`` on [-1, 1]; degree doubles until the tail is negligible."""
    deg = 8
    while True:
        coef = cheb.chebinterpolate(f, deg)  # type: ignore[type-var]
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

        def x_of_sigma(sigma: Array) -> Array:
            target = 0.5 * (sigma + 1.0) * length
            x = sigma.copy()
            for _ in range(30):  # Newton: quadratic, so one more step after 1e-13 is exact
                step = (cheb.chebval(x, integral) - target) / (cheb.chebval(x, coef) * half)
                x = np.clip(x - step, -1.0, 1.0)
                if np.max(np.abs(step)) < 1e-13:
                    step = (cheb.chebval(x, integral) - target) / (cheb.chebval(x, coef) * half)
                    return np.clip(x - step, -1.0, 1.0)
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
        out = np.empty_like(p)
        for i, sel in _groups(idx):
            a, b = self.edges[i], self.edges[i + 1]
            if self.constant_speed[i] > 0:
                out[sel] = self.s_edges[i] + self.constant_speed[i] * (p[sel] - a)
            else:
                x = (2.0 * p[sel] - (a + b)) / (b - a)
                out[sel] = self.s_edges[i] + cheb.chebval(x, self._forward[i])
        return out

    def p_of_s(self, s: Array, side: str = "right") -> tuple[Array, NDArray[np.intp]]:
        """Parameter values at arc lengths ``s``, and the piece of each."""
        s = np.asarray(s, dtype=float)
        idx = self.piece_of_s(s, side)
        out = np.empty_like(s)
        for i, sel in _groups(idx):
            a, b = self.edges[i], self.edges[i + 1]
            sa, sb = self.s_edges[i], self.s_edges[i + 1]
            if self.constant_speed[i] > 0:
                out[sel] = a + (s[sel] - sa) / self.constant_speed[i]
            else:
                sigma = (2.0 * s[sel] - (sa + sb)) / (sb - sa)
                x = cheb.chebval(sigma, self._inverse[i])
                out[sel] = a + (x + 1.0) * 0.5 * (b - a)
        return out, idx


def _groups(idx: NDArray[np.intp]) -> list[tuple[int, slice | NDArray[np.intp]]]:
    """Split stations by piece: contiguous slices when sorted, index arrays otherwise."""
    if idx.size == 0:
        return []
    if idx.size == 1 or np.all(idx[1:] >= idx[:-1]):
        cuts = np.flatnonzero(np.diff(idx)) + 1
        starts = np.concatenate(([0], cuts))
        ends = np.concatenate((cuts, [idx.size]))
        return [(int(idx[a]), slice(int(a), int(b))) for a, b in zip(starts, ends, strict=True)]
    order = np.argsort(idx, kind="stable")
    sorted_idx = idx[order]
    cuts = np.flatnonzero(np.diff(sorted_idx)) + 1
    return [
        (int(part[0]), order_part)
        for part, order_part in zip(np.split(sorted_idx, cuts), np.split(order, cuts), strict=True)
    ]
