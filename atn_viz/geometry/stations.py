"""Stations on a guideway: the one rule that brings a station onto a closed or open track.

Plain functions of numbers, so the compiled simulator compiles the same code.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def wrap_station(s_m: float, length_m: float, closed: bool) -> float:
    """A station on a guideway of ``length_m``: modulo the length when closed, else clipped
    to ``[0, length_m]``. The one rule for every track, the plant's and the controller's."""
    return s_m % length_m if closed else min(max(s_m, 0.0), length_m)


def wrap_stations(s_m: Any, length_m: float, closed: bool) -> Array:
    """:func:`wrap_station` over an array."""
    s = np.asarray(s_m, dtype=float)
    return np.mod(s, length_m) if closed else np.clip(s, 0.0, length_m)


def distinct_sorted(x: Any) -> Array:
    """``np.unique(x)`` of a float array (sorted, each value once, one NaN at the end where
    there are NaNs), without the import of ``numpy.ma`` that NumPy 2's ``unique`` makes on
    its first call (~30 ms of a command's start-up, ``atn-viz validate``'s included)."""
    v = np.sort(np.asarray(x, dtype=float).ravel())
    keep = np.ones(v.size, dtype=bool)
    keep[1:] = (v[1:] != v[:-1]) & ~(np.isnan(v[1:]) & np.isnan(v[:-1]))
    return v[keep]
