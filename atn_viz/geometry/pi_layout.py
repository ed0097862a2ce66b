"""The control-point (PI) method: tangents between points, spiral–arc–spiral at each point.

Turns a list of PIs into a horizontal segment chain and the vertical tangent polygon
(docs/geometry.md, "The control-point (PI) method").
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.geometry.horizontal import HorizontalAlignment, Segment, clothoid_panels
from atn_viz.geometry.vertical import Vertex

#: deflections below this (rad) need no curve
_STRAIGHT_THROUGH_RAD = 1e-12
#: a PI's ``spiral_kind`` and the segment kind its spirals become
SPIRAL_KINDS = {
    "clothoid": "spiral",
    "bloss": "bloss",
    "cosine": "cosine",
    "sine": "sine",
    "helmert": "helmert",
}


@dataclass(frozen=True)
class ControlPoint:
    """A point of intersection and the curve laid at it.

    Parameters
    ----------
    position_m : (x, y, z)
    radius_m : float or None
        Arc radius; required where the route turns.
    spiral_m : float
        Entry and exit spiral length (0: arc only).
    vertical_curve_m : float
        Length of the vertical transition centred where the route passes the point.
    spiral_kind : {"clothoid", "bloss", "cosine", "sine", "helmert"}
        The shape of both spirals' curvature (docs/geometry.md, "Transition shapes").
    """

    position_m: tuple[float, float, float]
    radius_m: float | None = None
    spiral_m: float = 0.0
    vertical_curve_m: float = 0.0
    spiral_kind: str = "clothoid"

    def __post_init__(self) -> None:
        if len(self.position_m) != 3 or not all(math.isfinite(v) for v in self.position_m):
            raise InputError("expected three finite numbers", key="position_m")
        if self.radius_m is not None and not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise InputError(f"must be > 0, got {self.radius_m:g}", key="radius_m")
        if not (math.isfinite(self.spiral_m) and self.spiral_m >= 0):
            raise InputError(f"must be ≥ 0, got {self.spiral_m:g}", key="spiral_m")
        if not (math.isfinite(self.vertical_curve_m) and self.vertical_curve_m >= 0):
            raise InputError(f"must be ≥ 0, got {self.vertical_curve_m:g}", key="vertical_curve_m")
        if self.spiral_kind not in SPIRAL_KINDS:
            raise InputError(
                f"expected one of {tuple(SPIRAL_KINDS)}, got {self.spiral_kind!r}",
                key="spiral_kind",
            )


@dataclass(frozen=True)
class CurveAtPoint:
    """What the PI method lays at one point (for the editor and for error messages)."""

    index: int
    deflection_rad: float
    tangent_m: float
    spiral_m: float
    arc_m: float
    radius_m: float
    start_station_m: float = math.nan  # horizontal station where the entry spiral starts


@dataclass
class PiSolution:
    start_xy_m: tuple[float, float]
    heading_rad: float
    segments: list[Segment]
    vertices: list[Vertex]
    curves: list[CurveAtPoint] = field(default_factory=list)


@functools.lru_cache(maxsize=4096)
def spiral_end(length_m: float, radius_m: float, kind: str = "clothoid") -> tuple[float, float]:
    """Local end point ``(Xs, Ys)`` of a spiral from curvature 0 to ``1/radius_m``.

    Every shape turns the heading by ``Ls / 2R`` (docs/geometry.md), so only the end point
    depends on the kind. Remembered: the editor lays every curve again at each move of a
    dragged point, and only the moved point's neighbours' deflections change, not their
    spirals.
    """
    if length_m == 0:
        return 0.0, 0.0
    if kind != "clothoid":
        seg = Segment(SPIRAL_KINDS[kind], length_m, 0.0, 1.0 / radius_m)
        x, y, _, _ = HorizontalAlignment((0.0, 0.0), 0.0, [seg]).end_state()
        return x, y
    _, _, sum_x, sum_y = clothoid_panels(length_m, 0.0, 0.0, 1.0 / (radius_m * length_m))
    return float(sum_x[-1]), float(sum_y[-1])


def _name(i: int) -> str:
    return f"pi[{i}]"


def solve_points(points: list[ControlPoint], closed: bool) -> PiSolution:
    """Lay the spiral–arc–spiral curves and return segments and the vertical polygon.

    Raises
    ------
    InputError
        Naming the point (``pi[i]``) whose curve does not fit or is impossible.
    """
    n = len(points)
    if n < (3 if closed else 2):
        need = 3 if closed else 2
        raise InputError(f"at least {need} points are needed, got {n}", key="pi")
    xy = np.array([p.position_m[:2] for p in points], dtype=float)
    legs = n if closed else n - 1
    d = np.zeros((legs, 2))
    ell = np.zeros(legs)
    for i in range(legs):
        j = (i + 1) % n
        v = xy[j] - xy[i]
        ell[i] = math.hypot(*v)
        if ell[i] < limits.MIN_LENGTH_M:
            raise InputError(
                f"coincides horizontally with {_name(i)} (points at least "
                f"{limits.MIN_LENGTH_M:g} m apart in plan)",
                key=_name(j),
            )
        d[i] = v / ell[i]
    curves: dict[int, CurveAtPoint] = {}
    turning = range(n) if closed else range(1, n - 1)
    for i in turning:
        din, dout = d[(i - 1) % legs], d[i % legs]
        delta = math.atan2(din[0] * dout[1] - din[1] * dout[0], float(din @ dout))
        p = points[i]
        if abs(delta) < _STRAIGHT_THROUGH_RAD:
            continue
        if p.radius_m is None:
            raise InputError(
                f"radius_m is required: the route turns {math.degrees(delta):.3g}° here",
                key=_name(i),
            )
        R, Ls = p.radius_m, p.spiral_m
        theta_s = Ls / (2 * R)
        if 2 * theta_s > abs(delta) + 1e-12:
            raise InputError(
                f"spirals too long for the deflection: {Ls:g} m spirals turn "
                f"{math.degrees(2 * theta_s):.3g}° but the route turns only "
                f"{math.degrees(abs(delta)):.3g}° (spiral_m ≤ {R * abs(delta):.4g} m)",
                key=_name(i),
            )
        if abs(delta) > math.radians(179.0):
            raise InputError(
                f"deflection {math.degrees(delta):.4g}° is too sharp for a curve", key=_name(i)
            )
        Xs, Ys = spiral_end(Ls, R, p.spiral_kind)
        shift = Ys - R * (1 - math.cos(theta_s))
        k = Xs - R * math.sin(theta_s)
        T = (R + shift) * math.tan(abs(delta) / 2) + k
        arc = max(R * (abs(delta) - 2 * theta_s), 0.0)
        curves[i] = CurveAtPoint(i, delta, T, Ls, arc, R)
    straight = np.zeros(legs)
    for i in range(legs):
        j = (i + 1) % n
        t_out = curves[i].tangent_m if i in curves else 0.0
        t_in = curves[j].tangent_m if j in curves else 0.0
        straight[i] = ell[i] - t_out - t_in
        if straight[i] < -1e-9:
            raise InputError(
                f"curves at {_name(i)} and {_name(j)} do not fit: their tangents need "
                f"{t_out + t_in:.4g} m but the points are {ell[i]:.4g} m apart",
                key=_name(j) if t_in else _name(i),
            )
        straight[i] = max(straight[i], 0.0)

    segments: list[Segment] = []
    mids: dict[int, float] = {}  # station of each curve's midpoint
    u = 0.0

    def add(seg_kind: str, length: float, k0: float = 0.0, k1: float = 0.0) -> None:
        nonlocal u
        if length <= 1e-12:
            return
        segments.append(Segment(seg_kind, length, k0, k1))
        u += length

    def add_curve(i: int) -> None:
        c = curves.get(i)
        if c is None:
            mids[i] = u
            return
        kappa = math.copysign(1.0 / c.radius_m, c.deflection_rad)
        curves[i] = replace(c, start_station_m=u)
        spiral = SPIRAL_KINDS[points[i].spiral_kind]
        add(spiral, c.spiral_m, 0.0, kappa)
        mids[i] = u + 0.5 * c.arc_m
        add("arc", c.arc_m, kappa, kappa)
        add(spiral, c.spiral_m, kappa, 0.0)

    if closed:
        last = legs - 1
        t_last = curves[last].tangent_m if last in curves else 0.0
        half = 0.5 * straight[last]
        start = xy[last] + d[last] * (t_last + half)
        add("straight", half)
        for i in range(n):
            add_curve(i)
            add("straight", straight[i] if i < n - 1 else half)
        heading = math.atan2(d[last][1], d[last][0])
    else:
        start = xy[0]
        add("straight", straight[0])
        for i in range(1, n - 1):
            add_curve(i)
            add("straight", straight[i])
        heading = math.atan2(d[0][1], d[0][0])
    total = u
    z = [p.position_m[2] for p in points]
    if closed:
        first, lastm = mids[0], mids[n - 1]
        z_start = z[n - 1] + (z[0] - z[n - 1]) * (total - lastm) / (total - lastm + first)
        vertices = [Vertex(0.0, z_start, 0.0, "the start")]
        vertices += [Vertex(mids[i], z[i], points[i].vertical_curve_m, _name(i)) for i in range(n)]
        vertices.append(Vertex(total, z_start, 0.0, "the end"))
    else:
        vertices = [Vertex(0.0, z[0], 0.0, _name(0))]
        vertices += [
            Vertex(mids[i], z[i], points[i].vertical_curve_m, _name(i)) for i in range(1, n - 1)
        ]
        vertices.append(Vertex(total, z[-1], 0.0, _name(n - 1)))
    for a, b in itertools.pairwise(vertices):
        rise, run = abs(b.elevation_m - a.elevation_m), b.station_m - a.station_m
        if rise > limits.MAX_GRADE * run:
            raise InputError(
                f"the grade from {a.name} is {rise / max(run, 1e-300):.4g}; at most "
                f"{limits.MAX_GRADE:g} (points too close in plan for their heights)",
                key=b.name if b.name.startswith("pi[") else a.name,
            )
    return PiSolution(
        (float(start[0]), float(start[1])),
        heading,
        segments,
        vertices,
        [curves[i] for i in sorted(curves)],
    )
