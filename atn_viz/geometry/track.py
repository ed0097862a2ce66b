"""A guideway prepared for the simulator: piecewise Chebyshev series in arc length.

Yaw, pitch, roll (with their first two derivatives) and the position are fitted on pieces
between joints, split until each series is exact to rounding, so one station costs a few
microseconds. Within a stretch between joints the series extend smoothly past its ends,
so an integrator step never sees a joint's jump.
"""

from __future__ import annotations

import bisect
import functools
import itertools
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.polynomial import chebyshev as cheb
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.frames import Frames, Rows, Vec, frame_kernel, frames_from_angles
from atn_viz.geometry.guideway import Guideway
from atn_viz.geometry.jets import Jet
from atn_viz.geometry.stations import (
    wrap_station,  # noqa: F401
    wrap_stations,
)

Array = NDArray[np.float64]

#: series per piece: θ, θ', θ'', β, β', β'', ρ, ρ', ρ'', x, y, z
N_SERIES = 12
DEGREE = 16
#: a series is accepted when its last two coefficients are below this times max(1, |f|),
#: plus a floor at the rounding noise of the exact evaluation (positions: the s ↔ u map)
FIT_TOLERANCE = 2e-15
_NOISE_FLOOR = np.array([1e-15] * 9 + [2e-11] * 3)
_MIN_PIECE_M = 1e-3
_RECENT: OrderedDict[tuple[int, str], Track] = OrderedDict()
_RECENT_SIZE = 16
_RECENT_LOCK = threading.Lock()


@dataclass(frozen=True)
class Location:
    """Where an unwrapped station lies: its lap and its stretch between joints.

    ``offset_m`` is the lap's start (a multiple of the length; 0 when open); ``stretch`` the
    stretch index, or ``None`` on a closed guideway without joints (no stops needed);
    ``lo_m, hi_m`` the stretch's ends as unwrapped stations (NaN without a stretch).
    """

    offset_m: float
    stretch: int | None
    lo_m: float
    hi_m: float


@dataclass(frozen=True)
class Station:
    """One station for the simulator: plain floats, S-component Darboux vector."""

    position: tuple[float, float, float]
    rows: Rows  # Sx, Sy, Sz
    k: Vec
    dk: Vec


class Track:
    """Piecewise Chebyshev form of a guideway's frame.

    Parameters
    ----------
    guideway : Guideway
    frame : {"vertical", "frenet"}, optional
        Defaults to the guideway's own; Frenet is refused where it is undefined or flips.
    """

    def __init__(self, guideway: Guideway, frame: str | None = None):
        self.guideway = guideway
        self.frame = frame or guideway.frame
        self.length_m = guideway.length_m
        self.closed = guideway.closed
        L = self.length_m
        joints = np.asarray(guideway.joints_s_m, dtype=float)
        self.boundaries = np.unique(np.concatenate([[0.0], joints, [L]]))
        if self.frame == "frenet":
            _require_frenet(guideway)
        edges: list[float] = [0.0]
        coefs: list[Array] = []
        self.stretch_pieces: list[tuple[int, int]] = []  # piece range of each stretch
        breaks = np.asarray(guideway.layout.smoothness_breaks_s_m(), dtype=float)
        for a, b in zip(self.boundaries[:-1], self.boundaries[1:], strict=True):
            first = len(coefs)
            inner = breaks[(breaks > a + _MIN_PIECE_M) & (breaks < b - _MIN_PIECE_M)]
            cuts = np.concatenate([[a], inner, [b]])
            for ca, cb in itertools.pairwise(cuts):
                for _, hi, c in self._fit(ca, cb, 0):
                    coefs.append(c)
                    edges.append(hi)
            self.stretch_pieces.append((first, len(coefs) - 1))
        self.edges = np.array(edges)
        self._edges_list = edges
        self.coef = np.stack(coefs)  # (pieces, DEGREE + 1, N_SERIES)
        #: True where stretches meet at real joints (the integrator stops there)
        self.has_joints = joints.size > 0
        #: a stretch is left only this far past its end, far above the rounding of laps
        #: (``L`` × 1e-13 is ~450 ulp), so a state on a joint never re-enters its stretch
        self.hysteresis_m = 1e-9 + 1e-13 * L

    @classmethod
    def of(cls, guideway: Guideway, frame: str | None = None) -> Track:
        """The track of ``guideway``, fitted once and kept for the last few guideways.

        Sweeps, benchmarks and the editor run many scenarios on one guideway object; a
        guideway is not changed after it is built, so its series can be reused.
        """
        key = (id(guideway), frame or guideway.frame)
        with _RECENT_LOCK:
            track = _RECENT.get(key)
        if track is None or track.guideway is not guideway:
            track = cls(guideway, frame)
        with _RECENT_LOCK:  # the editor simulates and warms up on two threads
            _RECENT[key] = track
            _RECENT.move_to_end(key)
            while len(_RECENT) > _RECENT_SIZE:
                _RECENT.popitem(last=False)
        return track

    @functools.cached_property
    def curvature_jumps(self) -> int:
        """How many joints have a jump in ``k`` above the continuity limit."""
        from atn_viz.tolerances import CURVATURE_CONTINUITY_1PM

        j = self.guideway.joints_s_m
        if j.size == 0:
            return 0
        a, b = self.guideway.evaluate(j, side="left"), self.guideway.evaluate(j, side="right")
        return int(np.sum(np.linalg.norm(a.k_1pm - b.k_1pm, axis=1) > CURVATURE_CONTINUITY_1PM))

    # -- fitting --------------------------------------------------------------------
    def _samples(self, s: Array) -> Array:
        a = self.guideway.angles(s, self.frame)
        theta = np.unwrap(a.theta.d[0])
        cols = [
            theta,
            a.theta.d[1],
            a.theta.d[2],
            a.beta.d[0],
            a.beta.d[1],
            a.beta.d[2],
            a.bank.d[0],
            a.bank.d[1],
            a.bank.d[2],
            *a.position_m.T,
        ]
        return np.column_stack(cols)

    def _fit(self, a: float, b: float, depth: int) -> list[tuple[float, float, Array]]:
        x = cheb.chebpts1(DEGREE + 1)
        s = 0.5 * (a + b) + 0.5 * (b - a) * x
        values = self._samples(s)
        coef = np.asarray(np.linalg.solve(cheb.chebvander(x, DEGREE), values), dtype=np.float64)
        scale = np.maximum(1.0, np.max(np.abs(values), axis=0))
        ok = np.all(np.max(np.abs(coef[-2:]), axis=0) <= FIT_TOLERANCE * scale + _NOISE_FLOOR)
        if ok or b - a < _MIN_PIECE_M or depth > 40:
            return [(a, b, coef)]
        mid = 0.5 * (a + b)
        return self._fit(a, mid, depth + 1) + self._fit(mid, b, depth + 1)

    # -- lookup -----------------------------------------------------------------------
    def stretch_of(self, s: float, forward: bool = True) -> int:
        """Index of the stretch between joints that holds station ``s`` (in [0, L]); on a
        joint, the one after it when moving ``forward``, else the one before."""
        i = int(np.searchsorted(self.boundaries, s, side="right" if forward else "left")) - 1
        return min(max(i, 0), len(self.stretch_pieces) - 1)

    def locate(self, s_m: float, forward: bool = True) -> Location:
        """The lap and stretch of the unwrapped station ``s_m`` (the one place that maps
        a station to them; the simulator integrates one stretch at a time)."""
        L = self.length_m
        lap = math.floor(s_m / L) if self.closed else 0
        offset = lap * L
        local = s_m - offset
        if self.closed and local >= L:  # rounding of s/L just below a whole lap
            offset, local = offset + L, local - L
        if self.closed and not self.has_joints:
            return Location(offset, None, math.nan, math.nan)
        j = self.stretch_of(local, forward)
        return Location(offset, j, offset + self.boundaries[j], offset + self.boundaries[j + 1])

    def station(self, s: float, stretch: int | None = None) -> Station:
        """Frame at station ``s`` (already in [0, L]); within ``stretch`` if given, extended
        smoothly past its ends."""
        if stretch is None:
            lo, hi = 0, len(self.coef) - 1
        else:
            lo, hi = self.stretch_pieces[stretch]
        i = bisect.bisect_right(self._edges_list, s, lo + 1, hi + 1) - 1
        i = min(max(i, lo), hi)
        a, b = self._edges_list[i], self._edges_list[i + 1]
        x = (2.0 * s - a - b) / (b - a)
        t = [1.0, x]
        two_x = 2.0 * x
        for _ in range(DEGREE - 1):
            t.append(two_x * t[-1] - t[-2])
        v = np.dot(t, self.coef[i]).tolist()
        rows, k, dk = series_frame(v)
        return Station((v[9], v[10], v[11]), rows, k, dk)

    def series(self, s: Array) -> Array:
        """The series' values (see :data:`N_SERIES`) at stations ``s`` (n, 12), stations
        brought onto the track by :func:`~atn_viz.geometry.stations.wrap_stations`."""
        s = np.asarray(s, dtype=float)
        sw = wrap_stations(s, self.length_m, self.closed)
        idx = np.clip(np.searchsorted(self.edges, sw, side="right") - 1, 0, len(self.coef) - 1)
        a, b = self.edges[idx], self.edges[idx + 1]
        x = (2.0 * sw - a - b) / (b - a)
        T = cheb.chebvander(x, DEGREE)
        # one product per piece: ten times faster than gathering a coefficient block per station
        order = np.argsort(idx, kind="stable")
        v = np.empty((s.size, N_SERIES))
        for part in np.split(order, np.flatnonzero(np.diff(idx[order])) + 1):
            if part.size:
                v[part] = T[part] @ self.coef[idx[part[0]]]
        return v

    def components(self, s: Array) -> tuple[Array, Rows, Vec, Vec]:
        """Position ``(n, 3)``, frame rows, ``k`` and ``dk/ds`` (component arrays) at
        stations ``s``: what the simulator's outputs need, without the frame's rates."""
        v = self.series(s)
        rows, k, dk = frame_kernel(
            v[:, 1],
            v[:, 2],
            np.sin(v[:, 0]),
            np.cos(v[:, 0]),
            np.sin(v[:, 3]),
            np.cos(v[:, 3]),
            v[:, 4],
            v[:, 5],
            np.sin(v[:, 6]),
            np.cos(v[:, 6]),
            v[:, 7],
            v[:, 8],
        )
        return v[:, 9:12].copy(), rows, k, dk

    def evaluate(self, s: Array) -> Frames:
        """Vectorized evaluation of the series, stations brought onto the track by
        :func:`~atn_viz.geometry.stations.wrap_stations` (as the guideway's own evaluate)."""
        s = np.asarray(s, dtype=float)
        v = self.series(s)
        zero = np.zeros_like(s)
        theta = Jet([v[:, 0], v[:, 1], v[:, 2]])
        beta = Jet([v[:, 3], v[:, 4], v[:, 5]])
        roll = Jet([v[:, 6], v[:, 7], v[:, 8]])
        grade = np.tan(v[:, 3])
        return frames_from_angles(s, v[:, 9:12].copy(), theta, beta, roll, grade + zero)


def series_frame(v: Any) -> tuple[Rows, Vec, Vec]:
    """Rows, ``k`` and ``dk/ds`` from one station's series values (see :data:`N_SERIES`)."""
    return frame_kernel(
        v[1],
        v[2],
        math.sin(v[0]),
        math.cos(v[0]),
        math.sin(v[3]),
        math.cos(v[3]),
        v[4],
        v[5],
        math.sin(v[6]),
        math.cos(v[6]),
        v[7],
        v[8],
    )


def _require_frenet(guideway: Guideway) -> None:
    from atn_viz.geometry.validation import frenet_analysis, sample_stations

    _, undefined, flips = frenet_analysis(guideway, sample_stations(guideway))
    if undefined or flips:
        where = f"s = {undefined[0][0]:.6g} m" if undefined else f"s = {flips[0]:.6g} m"
        what = "undefined (zero curvature)" if undefined else "flips at an inflection"
        raise InputError(
            f'frame = "frenet" is {what} at {where}; the simulator needs "vertical" here',
            guideway.source or guideway.name,
            "frame",
        )
