"""Transition shapes: how curvature (or bank) runs from one value to another over a length.

A shape is ``g(x)`` on ``x ∈ [0, 1]`` with ``g(0) = 0``, ``g(1) = 1``; a transition from
``a`` to ``b`` over ``L`` is ``a + (b − a) g(u / L)``. The clothoid's ``g`` is linear; Bloss,
cosine, sine and Helmert shapes have zero slope at both ends, so the curvature rate (and a
tilting cabin's roll acceleration) is continuous where they meet arcs and straights
(docs/geometry.md, "Transition shapes"; IFC 4.3 IfcAlignmentHorizontalSegmentTypeEnum).
Every shape here has ``∫₀¹ g = 1/2``: a transition turns the heading by ``L (a + b) / 2``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: the shapes, by the name files use (``"linear"`` is the clothoid's)
SHAPES = ("linear", "bloss", "cosine", "sine", "helmert")
#: shapes whose ``g''`` jumps inside (at ``x = 1/2``): quadrature and smoothness breaks split there
SPLIT_AT_HALF = frozenset({"helmert"})

_PI = np.pi


def shape_jet(shape: str, x: Array, order: int = 3) -> tuple[Array, ...]:
    """``g, g', g'', g'''`` of ``shape`` at ``x`` (derivatives in ``x``): the first
    ``order + 1`` of them (a trigonometric shape's value alone skips the other function;
    the same numbers)."""
    x = np.asarray(x, dtype=float)
    one, zero = np.ones_like(x), np.zeros_like(x)
    jet: tuple[Array, ...]
    if shape == "linear":
        jet = x.copy(), one, zero, zero
    elif shape == "bloss":  # 3x² − 2x³
        jet = x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x), 6.0 - 12.0 * x, -12.0 * one
    elif shape == "cosine":  # (1 − cos πx) / 2
        c = np.cos(_PI * x)
        if order == 0:
            return (0.5 * (1.0 - c),)
        s = np.sin(_PI * x)
        jet = 0.5 * (1.0 - c), 0.5 * _PI * s, 0.5 * _PI**2 * c, -0.5 * _PI**3 * s
    elif shape == "sine":  # x − sin(2πx) / 2π
        s = np.sin(2 * _PI * x)
        if order == 0:
            return (x - s / (2 * _PI),)
        c = np.cos(2 * _PI * x)
        jet = x - s / (2 * _PI), 1.0 - c, 2 * _PI * s, 4 * _PI**2 * c
    elif shape == "helmert":  # 2x² to the middle, then 1 − 2(1 − x)²
        first = x < 0.5
        y = 1.0 - x
        g = np.where(first, 2.0 * x * x, 1.0 - 2.0 * y * y)
        d1 = np.where(first, 4.0 * x, 4.0 * y)
        d2 = np.where(first, 4.0, -4.0)
        jet = g, d1, d2, zero
    else:
        raise ValueError(f"unknown transition shape {shape!r}")
    return jet[: order + 1]


def shape_integral(shape: str, x: Array) -> Array:
    """``G(x) = ∫₀ˣ g``: the heading a transition has turned, in units of ``(b − a) L``."""
    x = np.asarray(x, dtype=float)
    if shape == "linear":
        return 0.5 * x * x
    if shape == "bloss":
        return x**3 - 0.5 * x**4
    if shape == "cosine":
        return 0.5 * x - np.sin(_PI * x) / (2 * _PI)
    if shape == "sine":
        # written as 0.5 x² − sin²(πx) / 2π², which loses no digits near x = 0
        return 0.5 * x * x - np.sin(_PI * x) ** 2 / (2 * _PI**2)
    if shape == "helmert":
        y = 1.0 - x
        return np.where(x < 0.5, 2.0 * x**3 / 3.0, x - 0.5 + 2.0 * y**3 / 3.0)
    raise ValueError(f"unknown transition shape {shape!r}")
