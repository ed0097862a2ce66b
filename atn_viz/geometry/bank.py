"""Bank: a roll angle about the tangent, changed between stations along a ramp.

The default ramp is the cosine, whose bank rate is zero at every given station, so the
frame's twist ``k_x`` is continuous; a row may ask for another transition shape
(:mod:`atn_viz.geometry.transitions`: linear, as IFC's LINEARTRANSITION cant, or Bloss,
sine, Helmert).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.jets import Jet
from atn_viz.geometry.transitions import SHAPES, shape_jet

Array = NDArray[np.float64]


class BankProfile:
    """Bank angle ``φ(u)`` through ``(station_m, bank_rad)`` rows.

    Parameters
    ----------
    stations_m : sequence of float
        Horizontal stations, strictly increasing.
    bank_rad : sequence of float
        Bank at each station; held constant before the first and after the last.
    shapes : sequence of str, optional
        The ramp's shape into each station (the first entry is unused); default cosine.
    """

    def __init__(
        self, stations_m: list[float], bank_rad: list[float], shapes: list[str] | None = None
    ):
        self.stations = np.asarray(stations_m, dtype=float)
        self.bank = np.asarray(bank_rad, dtype=float)
        self.shapes = list(shapes) if shapes is not None else ["cosine"] * len(self.stations)
        # each row's shape as its index in SHAPES, for lookups (built once: comparing an
        # object array of names costs a Python comparison a station)
        self._codes = np.array(
            [SHAPES.index(x) if x in SHAPES else -1 for x in self.shapes], dtype=np.intp
        )
        if np.any(np.diff(self.stations) <= 0):
            i = int(np.flatnonzero(np.diff(self.stations) <= 0)[0]) + 1
            raise InputError("stations must increase", key=f"bank[{i}].station_m")
        for i, shape in enumerate(self.shapes):
            if shape not in SHAPES:
                raise InputError(f"expected one of {SHAPES}, got {shape!r}", key=f"bank[{i}].shape")

    @property
    def joints_m(self) -> Array:
        return self.stations.copy()

    def evaluate(self, u: Array, side: str = "right", order: int = 3) -> Jet:
        """``φ`` and its first ``order`` (at most three) derivatives in ``u``, as a :class:`Jet`."""
        u = np.asarray(u, dtype=float)
        n = len(self.stations)
        zero = np.zeros_like(u)
        if n == 0:
            return Jet([zero] * (order + 1))
        if n == 1:
            return Jet([zero + self.bank[0]] + [zero] * order)
        idx = np.searchsorted(self.stations, u, side=side) - 1  # type: ignore[call-overload]
        inside = (idx >= 0) & (idx < n - 1)
        j = np.clip(idx, 0, n - 2)
        ua, ub = self.stations[j], self.stations[j + 1]
        pa, pb = self.bank[j], self.bank[j + 1]
        span = ub - ua
        xi = np.clip((u - ua) / span, 0.0, 1.0)
        g = [np.zeros_like(u) for _ in range(order + 1)]
        into = self._codes[j + 1]
        for code in np.flatnonzero(np.bincount(into, minlength=len(SHAPES))):
            shape = SHAPES[code]
            sel = np.flatnonzero(into == code)
            for k, value in enumerate(shape_jet(shape, xi[sel], order)):
                g[k][sel] = value
        rise = pb - pa
        phi = pa + rise * g[0]
        phi = np.where(idx < 0, self.bank[0], np.where(idx >= n - 1, self.bank[-1], phi))
        rates = [np.where(inside, rise * g[k] / span**k, 0.0) for k in range(1, order + 1)]
        return Jet([phi, *rates])
