"""The vertical profile: constant grades joined by vertical transitions, in horizontal distance.

Transitions are the smooth kind (grade follows a cubic smoothstep, so vertical curvature
rises from and returns to zero), or the road/rail kinds whose curvature jumps at the ends:
the parabolic curve (IFC PARABOLICARC, LandXML ParaCurve) and the circular arc (IFC
CIRCULARARC, LandXML CircCurve). The smooth kind is written to those formats as a chain
of parabolic curves (:func:`smooth_as_parabolic`).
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

CURVE_KINDS = ("smooth", "parabolic", "circular")


@dataclass(frozen=True)
class Vertex:
    """A vertex of the tangent polygon (a PVI): horizontal station, elevation, curve length.

    ``curve_m`` is the curve's horizontal length and ``kind`` its kind ("": the profile's).
    A smooth or parabolic curve is centred on the PVI; a circular one reaches back
    ``T cos α₁`` and on ``T cos α₂`` (tangent length ``T``, grade angles ``α``).
    """

    station_m: float
    elevation_m: float
    curve_m: float = 0.0
    name: str = ""
    kind: str = ""


def circular_radius_m(curve_m: float, grade_in: float, grade_out: float) -> float:
    """Radius of the circular vertical curve of horizontal length ``curve_m`` between grades."""
    a1, a2 = math.atan(grade_in), math.atan(grade_out)
    return curve_m / abs(math.sin(a2) - math.sin(a1))


def curve_reach_m(v: Vertex, kind: str, grade_in: float, grade_out: float) -> tuple[float, float]:
    """Horizontal reach of the curve at ``v`` before and after its station."""
    if kind != "circular" or v.curve_m == 0.0 or grade_in == grade_out:
        return 0.5 * v.curve_m, 0.5 * v.curve_m
    a1, a2 = math.atan(grade_in), math.atan(grade_out)
    T = circular_radius_m(v.curve_m, grade_in, grade_out) * math.tan(0.5 * abs(a2 - a1))
    return T * math.cos(a1), T * math.cos(a2)


def smooth_pieces(length_m: float, grade_change: float, tolerance_m: float) -> int:
    """How many pieces :func:`smooth_as_parabolic` cuts a smooth curve into: the least ``n``
    whose bound ``|Δg| L (1/(54 n³) + 1/(32 n⁴))`` on the elevation error is within
    ``tolerance_m`` (the bound is derived there)."""
    scale = abs(grade_change) * length_m
    n = max(1, math.ceil((scale / (54.0 * tolerance_m)) ** (1.0 / 3.0)))
    while scale * (1.0 / (54.0 * n**3) + 1.0 / (32.0 * n**4)) > tolerance_m:
        n += 1
    return n


def smooth_as_parabolic(
    v: Vertex, grade_in: float, grade_out: float, tolerance_m: float, min_length_m: float = 0.0
) -> list[Vertex]:
    """The smooth curve at ``v`` as abutting parabolic curves, within ``tolerance_m`` of it.

    Over a smooth curve of length ``L`` the grade is ``g = g₁ + Δg (3x² − 2x³)``,
    ``x = t / L``, so ``z`` is a quartic in ``t``. The curve is cut into ``n`` equal pieces
    of length ``h``; each becomes two parabolic curves (constant ``z''``) meeting at its
    middle. At the piece's ends they have the smooth curve's grade; at the middle, the grade
    ``q = 4/3 g(m) − (g(a) + g(b)) / 6`` that makes the pair rise as much as the smooth curve
    over the piece (Simpson's rule, exact for a cubic grade). So elevation and grade equal
    the smooth curve's at every piece end, and both are continuous at every joint.

    Inside a piece the elevation error is linear in the grade's quadratic and cubic parts
    about the piece's middle: at most ``|g''| h³ / 324`` from the first (a third of the way
    into each half) and ``|g'''| h⁴ / 384`` from the second. With ``|g''| ≤ 6 |Δg| / L²``
    and ``|g'''| = 12 |Δg| / L³`` the error is at most ``|Δg| L (1/(54 n³) + 1/(32 n⁴))``:
    ``n`` is the least that keeps it within ``tolerance_m`` (:func:`smooth_pieces`), and no
    more than keeps each parabola at least ``min_length_m`` long (a curve shorter than two
    of those stays one parabolic curve).

    Returns
    -------
    list of Vertex
        The parabolic curves' vertices (tangent intersections, ``kind="parabolic"``,
        ``curve_m`` each parabola's length), in order; ``v`` alone, made parabolic, when the
        grades are equal (a straight either way).
    """
    L, dg = v.curve_m, grade_out - grade_in
    if L <= 0.0 or dg == 0.0 or L < 2.0 * min_length_m:
        return [Vertex(v.station_m, v.elevation_m, L, v.name, "parabolic")]
    n = smooth_pieces(L, dg, tolerance_m)
    if min_length_m > 0.0:
        n = min(n, int(L / (2.0 * min_length_m)))
    ua = v.station_m - 0.5 * L
    za = v.elevation_m - grade_in * 0.5 * L

    def grade(t: float) -> float:
        x = t / L
        return grade_in + dg * x * x * (3.0 - 2.0 * x)

    def elevation(t: float) -> float:
        x = t / L
        return za + grade_in * t + dg * L * x**3 * (1.0 - 0.5 * x)

    name = v.name or "a PVI"
    out = []
    for j in range(n):
        a, b = L * j / n, L * (j + 1) / n
        ga, gb = grade(a), grade(b)
        q = 4.0 / 3.0 * grade(0.5 * (a + b)) - (ga + gb) / 6.0
        half = 0.5 * (b - a)
        z_a = elevation(a)
        z_m = z_a + 0.5 * (ga + q) * half
        for k, (t0, z0, g0) in enumerate(((a, z_a, ga), (a + half, z_m, q))):
            label = f"{name} (parabola {2 * j + k + 1} of {2 * n})"
            out.append(Vertex(ua + t0 + 0.5 * half, z0 + g0 * 0.5 * half, half, label, "parabolic"))
    return out


class VerticalProfile:
    """``z(u)`` from a tangent polygon with a vertical curve at each vertex.

    Parameters
    ----------
    vertices : list of Vertex
        Increasing stations; the first and last are the profile's ends (their curves
        must be 0), the others are PVIs.
    kind : {"smooth", "parabolic", "circular"}
        The curve kind of vertices that do not name their own.
    """

    def __init__(self, vertices: list[Vertex], kind: str = "smooth"):
        for v in [*vertices, Vertex(0.0, 0.0, kind=kind)]:
            if v.kind and v.kind not in CURVE_KINDS:
                raise InputError(
                    f"expected one of {CURVE_KINDS}, got {v.kind!r}",
                    key=f"{v.name}.kind" if v.name else "vertical_curve_kind",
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
        kinds = [v.kind or kind for v in vertices]
        reach = [(0.0, 0.0)]
        reach += [
            curve_reach_m(vertices[i], kinds[i], grades[i - 1], grades[i])
            for i in range(1, len(vertices) - 1)
        ]
        reach.append((0.0, 0.0))
        pieces: list[tuple[float, float, list[float]]] = []  # (u_a, u_b, z-polynomial in t)
        #: circular pieces by index: (w_a, z_a, R, +1 sag / −1 crest), ``z_a`` the
        #: elevation where the piece starts and ``w_a`` the horizontal distance there from
        #: the circle's centre
        self.circles: dict[int, tuple[float, float, float, float]] = {}
        cursor_u, cursor_z = u[0], vertices[0].elevation_m
        for i in range(1, len(vertices) - 1):
            v, g1, g2 = vertices[i], grades[i - 1], grades[i]
            before, after = reach[i]
            ua, ub = v.station_m - before, v.station_m + after
            if ua < cursor_u - 1e-9:
                prev = vertices[i - 1].name or "the start"
                raise InputError(
                    f"vertical curve ({v.curve_m:g} m) overlaps {prev}'s", key=v.name or None
                )
            nxt = vertices[i + 1]
            if ub > nxt.station_m - reach[i + 1][0] + 1e-9:
                what = "the end of the profile" if i + 1 == len(vertices) - 1 else nxt.name
                raise InputError(
                    f"vertical curve ({v.curve_m:g} m) runs into {what}", key=v.name or None
                )
            za = v.elevation_m - g1 * before
            if ua > cursor_u + 1e-9:  # abutting curves (a parabolic chain) round apart by ~1e-14
                pieces.append((cursor_u, ua, [cursor_z, g1]))
            if v.curve_m > 0:
                L = ub - ua
                if kinds[i] == "smooth":
                    poly = [za, g1, 0.0, (g2 - g1) / L**2, -(g2 - g1) / (2 * L**3)]
                elif kinds[i] == "parabolic" or g1 == g2:
                    poly = [za, g1, (g2 - g1) / (2 * L)]
                else:
                    R = circular_radius_m(v.curve_m, g1, g2)
                    sign = 1.0 if g2 > g1 else -1.0
                    wa = sign * R * math.sin(math.atan(g1))
                    self.circles[len(pieces)] = (wa, za, R, sign)
                    poly = [za, g1]  # placeholder: the circle table is what is evaluated
                pieces.append((ua, ub, poly))
            cursor_u, cursor_z = ub, v.elevation_m + g2 * after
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
        self._circle_pieces = np.array(sorted(self.circles), dtype=np.intp)
        # the speed on a piece depends only on its slope coefficients: reuse unchanged fits
        keys: list[tuple[float, ...]] = [tuple(row[1:]) for row in self.coef.tolist()]
        for i, (wa, _, R, sign) in self.circles.items():
            keys[i] = (math.inf, R, sign, wa)
        self.arc = ArcLengthMap(self.edges, self._speed, keys)
        if not math.isfinite(self.arc.length):
            raise InputError(
                "the vertical profile has a non-finite length (grades too steep)", key="pvi"
            )

    @property
    def joints_m(self) -> Array:
        return self.edges[1:-1].copy()

    def _speed(self, u: Array, idx: NDArray[np.intp]) -> Array:
        g = self._derivatives(u, idx, 1)[1]
        return np.sqrt(1.0 + g * g)

    def evaluate(self, u: Array, side: str = "right", order: int = 4) -> list[Array]:
        """``[z, z', z'', z''', z'''']`` (derivatives in ``u``) at stations ``u``."""
        u = np.asarray(u, dtype=float)
        return self._derivatives(u, self.arc.piece_of_p(u, side), order)

    def _derivatives(self, u: Array, idx: NDArray[np.intp], order: int) -> list[Array]:
        t = u - self.edges[idx]
        out = [_horner(self._dcoef[k], idx, t) for k in range(order + 1)]
        if self._circle_pieces.size:
            on = np.flatnonzero(np.isin(idx, self._circle_pieces))
            if on.size:
                table = np.array([self.circles[int(i)] for i in idx[on]])
                jet = _circle_jet(t[on], table[:, 0], table[:, 1], table[:, 2], table[:, 3])
                for k in range(order + 1):
                    out[k][on] = jet[k]
        return out


def _circle_jet(t: Array, wa: Array, za: Array, R: Array, sign: Array) -> list[Array]:
    """``z`` and four derivatives of the circle ``z = z_c − sign·√(R² − w²)``, ``t`` into
    the piece that starts at ``w = w_a``, ``z = z_a`` (``w = w_a + t``).

    ``z − z_a = sign·t (w + w_a) / (√(R² − w_a²) + √(R² − w²))`` and ``R² − w² =
    (R − w)(R + w)``: no difference of large numbers, so the elevation keeps its digits
    however large the radius (between grades equal but for rounding it is ~1e19 m, and
    ``z_c − sign·√(R² − w²)`` kept none of them).
    """
    w = wa + t
    r2 = (R - w) * (R + w)
    r = np.sqrt(r2)
    ra = np.sqrt((R - wa) * (R + wa))
    R2 = R * R
    return [
        za + sign * t * (w + wa) / (ra + r),
        sign * w / r,
        sign * R2 / (r2 * r),
        sign * 3.0 * R2 * w / (r2 * r2 * r),
        sign * 3.0 * R2 * (r2 + 5.0 * w * w) / (r2 * r2 * r2 * r),
    ]


def _horner(coef: Array, idx: NDArray[np.intp], t: Array) -> Array:
    ncol = coef.shape[1]
    if ncol == 0:
        return np.zeros_like(t)
    out = coef[idx, ncol - 1].copy()
    for j in range(ncol - 2, -1, -1):
        out *= t
        out += coef[idx, j]
    return out
