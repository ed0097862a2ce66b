"""The vertical profile: constant grades joined by vertical transitions, in horizontal distance.

Transitions are the smooth kind (grade follows a cubic smoothstep, so vertical curvature
rises from and returns to zero) or the road/rail parabolic kind (curvature jumps at the ends).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.arclength import ArcLengthMap

Array = NDArray[np.float64]

CURVE_KINDS = ("smooth", "parabolic")


@dataclass(frozen=True)
class Vertex:
    """A vertex of the tangent polygon (a PVI): horizontal station, elevation, curve length."""

    station_m: float
    elevation_m: float
    curve_m: float = 0.0
    name: str = ""


class VerticalProfile:
    """``z(u)`` from a tangent polygon with a transition of given length centred on each vertex.

    Parameters
    ----------
    vertices : list of Vertex
        Increasing stations; the first and last are the profile's ends (their curves
        must be 0), the others are PVIs.
    kind : {"smooth", "parabolic"}
    """

    def __init__(self, vertices: list[Vertex], kind: str = "smooth"):
        if kind not in CURVE_KINDS:
            raise InputError(
                f"expected one of {CURVE_KINDS}, got {kind!r}", key="vertical_curve_kind"
            )
        self.kind = kind
        self.vertices = vertices
        u = [v.station_m for v in vertices]
        for a, b in itertools.pairwise(vertices):
            if not b.station_m > a.station_m:
                raise InputError(
                    f"stations must increase (got {a.station_m:g} then {b.station_m:g} m)",
                    key=b.name or None,
                )
        grades = [
            (b.elevation_m - a.elevation_m) / (b.station_m - a.station_m)
            for a, b in itertools.pairwise(vertices)
        ]
        self.start_grade = grades[0]
        pieces: list[tuple[float, float, list[float]]] = []  # (u_a, u_b, z-polynomial in t)
        cursor_u, cursor_z = u[0], vertices[0].elevation_m
        for i in range(1, len(vertices) - 1):
            v, g1, g2 = vertices[i], grades[i - 1], grades[i]
            half = 0.5 * v.curve_m
            ua, ub = v.station_m - half, v.station_m + half
            if ua < cursor_u - 1e-9:
                prev = vertices[i - 1].name or "the start"
                raise InputError(
                    f"vertical curve ({v.curve_m:g} m) overlaps {prev}'s", key=v.name or None
                )
            nxt = vertices[i + 1]
            nxt_half = 0.5 * nxt.curve_m if i + 1 < len(vertices) - 1 else 0.0
            if ub > nxt.station_m - nxt_half + 1e-9:
                what = "the end of the profile" if i + 1 == len(vertices) - 1 else nxt.name
                raise InputError(
                    f"vertical curve ({v.curve_m:g} m) runs into {what}", key=v.name or None
                )
            za = v.elevation_m - g1 * half
            if ua > cursor_u:
                pieces.append((cursor_u, ua, [cursor_z, g1]))
            if v.curve_m > 0:
                L = v.curve_m
                if kind == "smooth":
                    poly = [za, g1, 0.0, (g2 - g1) / L**2, -(g2 - g1) / (2 * L**3)]
                else:
                    poly = [za, g1, (g2 - g1) / (2 * L)]
                pieces.append((ua, ub, poly))
            cursor_u, cursor_z = ub, v.elevation_m + g2 * half
        pieces.append((cursor_u, u[-1], [cursor_z, grades[-1]]))
        self.end_grade = grades[-1]
        self.edges = np.array([p[0] for p in pieces] + [pieces[-1][1]])
        self.coef = np.zeros((len(pieces), 5))
        for i, (_, _, poly) in enumerate(pieces):
            self.coef[i, : len(poly)] = poly
        # derivative coefficient tables: dcoef[k][:, j] multiplies t**j in z^(k)
        self._dcoef = [self.coef]
        for _ in range(4):
            c = self._dcoef[-1]
            self._dcoef.append(c[:, 1:] * np.arange(1, c.shape[1])[None, :])
        # the speed on a piece depends only on its slope coefficients: reuse unchanged fits
        keys = [tuple(row[1:]) for row in self.coef.tolist()]
        self.arc = ArcLengthMap(self.edges, self._speed, keys)
        if not math.isfinite(self.arc.length):
            raise InputError(
                "the vertical profile has a non-finite length (grades too steep)", key="pvi"
            )

    @property
    def joints_m(self) -> Array:
        return self.edges[1:-1].copy()

    def _speed(self, u: Array, idx: NDArray[np.intp]) -> Array:
        t = u - self.edges[idx]
        g = _horner(self._dcoef[1], idx, t)
        return np.sqrt(1.0 + g * g)

    def evaluate(self, u: Array, side: str = "right", order: int = 4) -> list[Array]:
        """``[z, z', z'', z''', z'''']`` (derivatives in ``u``) at stations ``u``."""
        u = np.asarray(u, dtype=float)
        idx = self.arc.piece_of_p(u, side)
        t = u - self.edges[idx]
        return [_horner(self._dcoef[k], idx, t) for k in range(order + 1)]


def _horner(coef: Array, idx: NDArray[np.intp], t: Array) -> Array:
    ncol = coef.shape[1]
    if ncol == 0:
        return np.zeros_like(t)
    out = coef[idx, ncol - 1].copy()
    for j in range(ncol - 2, -1, -1):
        out *= t
        out += coef[idx, j]
    return out
