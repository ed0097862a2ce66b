"""Derivative jets: a function and its first few derivatives, carried through arithmetic.

A :class:`Jet` holds ``(f, f', f'', ...)`` at many stations at once (each an array), so
frames and their arc-length derivatives follow exactly from a layout's closed forms.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class Jet:
    """Values and derivatives ``d[0] = f, d[1] = f', ...`` with respect to one parameter.

    Parameters
    ----------
    d : sequence of ndarray, each shape (n,)
        The function and its derivatives; the jet's order is ``len(d) - 1``.
    """

    __slots__ = ("d",)

    def __init__(self, d: Sequence[Array | float]):
        self.d = [np.asarray(x, dtype=float) for x in d]

    @property
    def order(self) -> int:
        return len(self.d) - 1

    def truncate(self, order: int) -> Jet:
        return Jet(self.d[: order + 1])

    def derivative(self) -> Jet:
        """The jet of ``f'`` (one order lower)."""
        return Jet(self.d[1:])

    @staticmethod
    def antiderivative(value: Array | float, derivative: Jet) -> Jet:
        """The jet of a function whose value is ``value`` and whose derivative is ``derivative``."""
        return Jet([np.asarray(value, dtype=float), *derivative.d])

    def __add__(self, other: Jet | float) -> Jet:
        if isinstance(other, Jet):
            n = min(len(self.d), len(other.d))
            return Jet([self.d[i] + other.d[i] for i in range(n)])
        return Jet([self.d[0] + other, *self.d[1:]])

    __radd__ = __add__

    def __neg__(self) -> Jet:
        return Jet([-x for x in self.d])

    def __sub__(self, other: Jet | float) -> Jet:
        return self + (-other)

    def __rsub__(self, other: float) -> Jet:
        return (-self) + other

    def __mul__(self, other: Jet | float) -> Jet:
        if not isinstance(other, Jet):
            return Jet([x * other for x in self.d])
        f, g = self.d, other.d
        n = min(len(f), len(g))
        out = []
        for k in range(n):  # Leibniz rule
            term = f[0] * g[k]
            for j in range(1, k + 1):
                term = term + _BINOM[k][j] * f[j] * g[k - j]
            out.append(term)
        return Jet(out)

    __rmul__ = __mul__

    def __truediv__(self, other: Jet | float) -> Jet:
        if not isinstance(other, Jet):
            return Jet([x / other for x in self.d])
        return self * other.reciprocal()

    def reciprocal(self) -> Jet:
        g = self.d
        inv = 1.0 / g[0]
        h = [inv]
        for k in range(1, len(g)):
            acc = g[k] * h[0]
            for j in range(1, k):
                acc = acc + _BINOM[k][j] * g[k - j] * h[j]
            h.append(-acc * inv)
        return Jet(h)

    def compose(self, outer: Sequence[Array]) -> Jet:
        """``h(f)`` given ``outer = (h(f0), h'(f0), h''(f0), h'''(f0))`` (Faà di Bruno)."""
        f = self.d
        n = min(len(f), len(outer))
        out = [outer[0]]
        if n > 1:
            out.append(outer[1] * f[1])
        if n > 2:
            out.append(outer[2] * f[1] ** 2 + outer[1] * f[2])
        if n > 3:
            out.append(outer[3] * f[1] ** 3 + 3.0 * outer[2] * f[1] * f[2] + outer[1] * f[3])
        if n > 4:
            raise NotImplementedError("jets above order 3")
        return Jet(out)

    def sin(self) -> Jet:
        s, c = np.sin(self.d[0]), np.cos(self.d[0])
        return self.compose([s, c, -s, -c])

    def cos(self) -> Jet:
        s, c = np.sin(self.d[0]), np.cos(self.d[0])
        return self.compose([c, -s, -c, s])

    def sqrt(self) -> Jet:
        r = np.sqrt(self.d[0])
        return self.compose([r, 0.5 / r, -0.25 / (r * self.d[0]), 0.375 / (r * self.d[0] ** 2)])


def atan2(y: Jet, x: Jet) -> Jet:
    """The jet of ``atan2(y, x)``; its derivative is ``(x y' − y x') / (x² + y²)``."""
    n = min(y.order, x.order)
    y, x = y.truncate(n), x.truncate(n)
    if n == 0:
        return Jet([np.arctan2(y.d[0], x.d[0])])
    yl, xl = y.truncate(n - 1), x.truncate(n - 1)
    rate = (xl * y.derivative() - yl * x.derivative()) / (xl * xl + yl * yl)
    return Jet.antiderivative(np.arctan2(y.d[0], x.d[0]), rate)


def reparametrize(f: Jet, dp_ds: Jet) -> Jet:
    """Turn a jet in parameter ``p`` into a jet in arc length ``s``.

    Parameters
    ----------
    f : Jet
        ``f`` and its derivatives with respect to ``p``.
    dp_ds : Jet
        ``dp/ds`` and its derivatives with respect to ``p``, of order ``f.order - 1``.
    """
    out = [f.d[0]]
    current = f
    for _ in range(f.order):
        current = dp_ds.truncate(current.order - 1) * current.derivative()
        out.append(current.d[0])
    return Jet(out)


_BINOM = [[1], [1, 1], [1, 2, 1], [1, 3, 3, 1], [1, 4, 6, 4, 1]]
