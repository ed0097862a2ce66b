"""What a designer would have drawn through surveyed points: straights, arcs and clothoids.

:func:`fit_points` segments the points' curvature into constant (straight, arc) and linear
(clothoid) pieces, then refines every length and curvature by nonlinear least squares on the
points' distances from the alignment; the vertical profile is fitted the same way, as
tangents joined by vertical curves at PVIs (docs/guideways.md, "Segments").
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz import limits
from atn_viz import tolerances as tol
from atn_viz.errors import InputError
from atn_viz.geometry.guideway import AnalyticLayout, Guideway
from atn_viz.geometry.horizontal import HorizontalAlignment, Segment
from atn_viz.geometry.vertical import Vertex, VerticalProfile

Array = NDArray[np.float64]

#: the largest distance of a point from the fitted alignment unless told (a survey's mm)
DEFAULT_TOLERANCE_M = tol.FIT_TOLERANCE_M
#: the least squares' work in all, in layouts of the alignment: dense points off a designed
#: alignment take a few hundred (the demo loop's 1,000 points every 2 m: ~450); sparse
#: ones, whose pieces the curvature cannot show, would wander for minutes
MAX_EVALUATIONS = 3000
#: fewest points a fit is made from (a straight, an arc and a spiral need some each)
MIN_POINTS = 6
#: curvature below this is zero (a straight), and a joint's curvature jump smaller than this
#: is no jump (1e-7 1/m is a 10,000 km radius)
_ZERO_CURVATURE_1PM = 1e-7
#: segmentation's curvature tolerance to start from, and the least it is refined to
_START_CURVATURE_TOL_1PM = 2e-4
_LEAST_CURVATURE_TOL_1PM = 2e-7


@dataclass(frozen=True)
class CurvatureJump:
    """A joint where the fitted curvature jumps (an arc meeting a straight without a spiral)."""

    station_m: float
    from_1pm: float
    to_1pm: float


@dataclass(frozen=True)
class Fit:
    """A fitted alignment and how far the points lie from it.

    Attributes
    ----------
    start_xyz_m : (float, float, float)
    heading_rad : float
    segments : list of Segment
        The horizontal chain, lengths in plan.
    vertices : list of Vertex
        The vertical profile's tangent polygon: the start, the PVIs, the end.
    vertical_curve_kind : {"smooth", "parabolic"}
    closed : bool
    horizontal_offsets_m : ndarray, shape (n,)
        Each point's distance in plan from the fitted alignment.
    vertical_offsets_m : ndarray, shape (n,)
        Each point's height above the fitted profile at its station.
    stations_m : ndarray, shape (n,)
        Each point's horizontal station on the fitted alignment.
    """

    start_xyz_m: tuple[float, float, float]
    heading_rad: float
    segments: list[Segment]
    vertices: list[Vertex]
    vertical_curve_kind: str
    closed: bool
    horizontal_offsets_m: Array
    vertical_offsets_m: Array
    stations_m: Array
    jumps: list[CurvatureJump] = field(default_factory=list)

    @property
    def max_distance_m(self) -> float:
        """The largest distance of a point from the fitted alignment (plan and height)."""
        return float(np.max(np.hypot(self.horizontal_offsets_m, self.vertical_offsets_m)))

    @property
    def joints_m(self) -> Array:
        """Horizontal stations where segments start (the first is 0)."""
        lengths = [g.length_m for g in self.segments]
        return np.concatenate(([0.0], np.cumsum(lengths)[:-1]))

    def guideway(self, name: str) -> Guideway:
        """The fitted alignment as a segments guideway (what ``atn-viz fit`` writes)."""
        h = HorizontalAlignment(self.start_xyz_m[:2], self.heading_rad, self.segments)
        profile = VerticalProfile(self.vertices, self.vertical_curve_kind)
        return Guideway(name, AnalyticLayout(h, profile), closed=self.closed, kind="segments")


def fit_points(
    points_m: Array,
    closed: bool | None = None,
    tolerance_m: float = DEFAULT_TOLERANCE_M,
    source: str | None = None,
    max_evaluations: int = MAX_EVALUATIONS,
) -> Fit:
    """Straights, arcs and clothoids (and a vertical profile) through surveyed points.

    Parameters
    ----------
    points_m : ndarray, shape (n, 3)
        The points in order along the route.
    closed : bool, optional
        A loop (the last point is followed by the first); ``None``: a loop when the last
        point lies within two spacings of the first and the route returns to its heading.
    tolerance_m : float
        The segmentation is refined until every point lies this close to the alignment
        (or it can be refined no further: the result says how close they are).
    max_evaluations : int
        At most this many layouts of the alignment in all (the least squares' work): the
        closest fit found by then is returned.

    Raises
    ------
    InputError
        Too few points, points that repeat, or a table no alignment can be fitted to.
    """
    pts = np.asarray(points_m, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise InputError("points must be rows of x, y, z", source, "rows")
    if not np.all(np.isfinite(pts)):
        row = int(np.flatnonzero(~np.all(np.isfinite(pts), axis=1))[0])
        raise InputError("not finite", source, f"row {row + 2}")
    if closed is not False and len(pts) > 1 and np.linalg.norm(pts[-1] - pts[0]) < 1e-9:
        pts = pts[:-1]  # a loop's last row repeating its first
        closed = True
    if len(pts) < MIN_POINTS:
        raise InputError(
            f"a fit needs at least {MIN_POINTS} points, got {len(pts)}", source, "rows"
        )
    xy = pts[:, :2]
    chords = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    if np.any(chords < limits.MIN_LENGTH_M):
        i = int(np.flatnonzero(chords < limits.MIN_LENGTH_M)[0])
        raise InputError(
            f"point {i + 2} is {chords[i]:.3g} m from point {i + 1} in plan "
            f"(points at least {limits.MIN_LENGTH_M:g} m apart)",
            source,
            f"row {i + 3}",
        )
    if closed is None:
        closed = _looks_closed(xy)
    spacing_m = float(np.median(chords))
    budget = [max_evaluations]
    best: tuple[float, Any] | None = None
    tol_k = _START_CURVATURE_TOL_1PM
    while True:
        try:
            found = _fit_plan(xy, closed, tol_k, tolerance_m, budget)
        except _OutOfBudget:
            if best is None:
                raise InputError(
                    f"no alignment fits these points within {max_evaluations} layouts "
                    "(too few points for the curves they sample?)",
                    source,
                ) from None
            break
        except (ValueError, np.linalg.LinAlgError, InputError) as exc:
            if best is None and tol_k <= _LEAST_CURVATURE_TOL_1PM:
                raise InputError(f"no alignment fits these points ({exc})", source) from None
            found = None
        if found is not None:
            worst = float(np.max(np.abs(found[3])))
            # a finer segmentation that does not halve the distance finds only the points'
            # own scatter (or too few points per piece): refining on costs without gaining
            stalled = best is not None and worst > 0.5 * best[0]
            # points a quarter of a spacing off: the pieces are wrong, not their lengths, and
            # a finer cut of the same sparse points will not find them (docs/studies.md)
            stalled = stalled or worst > 0.25 * spacing_m
            if best is None or worst < best[0]:
                best = (worst, found)
            if worst <= tolerance_m or stalled:
                break
        elif best is not None:
            break
        if tol_k <= _LEAST_CURVATURE_TOL_1PM:
            break
        tol_k = max(tol_k / 4.0, _LEAST_CURVATURE_TOL_1PM)
    assert best is not None
    start_xy, heading, segments, offsets, u = best[1]
    length = float(sum(g.length_m for g in segments))
    vertices, kind, dz = _fit_profile(u, pts[:, 2], length, closed, tolerance_m)
    return Fit(
        (float(start_xy[0]), float(start_xy[1]), float(vertices[0].elevation_m)),
        float(heading),
        segments,
        vertices,
        kind,
        closed,
        np.abs(offsets),
        dz,
        u,
        _jumps(segments, closed),
    )


def _looks_closed(xy: Array) -> bool:
    chords = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    gap = float(np.linalg.norm(xy[0] - xy[-1]))
    if gap > 2.0 * float(np.median(chords)):
        return False
    h0 = xy[1] - xy[0]
    h1 = xy[-1] - xy[-2]
    cos = float(np.dot(h0, h1) / (np.linalg.norm(h0) * np.linalg.norm(h1)))
    return cos > math.cos(math.radians(30.0))


def _jumps(segments: list[Segment], closed: bool) -> list[CurvatureJump]:
    out = []
    u = 0.0
    pairs = list(itertools.pairwise(segments))
    if closed:
        pairs.append((segments[-1], segments[0]))
    for a, b in pairs:
        u += a.length_m
        if abs(a.end_curvature_1pm - b.start_curvature_1pm) > _ZERO_CURVATURE_1PM:
            station = u if b is not segments[0] or len(segments) == 1 else 0.0
            out.append(CurvatureJump(station, a.end_curvature_1pm, b.start_curvature_1pm))
    return out


# --- plan: segmentation ------------------------------------------------------------------


@dataclass
class _Piece:
    """A run of points whose curvature is constant or linear in station."""

    first: int
    last: int
    intercept: float
    slope: float

    def kind(self, tol_k: float, u: Array) -> str:
        span = u[self.last] - u[self.first]
        if abs(self.slope) * span <= tol_k:
            mid = self.intercept + self.slope * 0.5 * (u[self.first] + u[self.last])
            return "straight" if abs(mid) <= tol_k else "arc"
        return "spiral"


def _discrete_curvature(xy: Array, closed: bool) -> tuple[Array, Array]:
    """Stations (cumulative arc) and curvature at each point from its neighbours' chords."""
    ring = np.vstack((xy, xy[:1])) if closed else xy
    d = np.diff(ring, axis=0)
    c = np.linalg.norm(d, axis=1)
    phi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    if closed:
        turn = np.diff(np.concatenate((phi[-1:] - 2 * np.pi * _turns(phi), phi)))
        turn = (turn + np.pi) % (2 * np.pi) - np.pi
        half = 0.5 * (np.concatenate((c[-1:], c[:-1])) + c)
    else:
        turn = np.concatenate(([np.nan], np.diff(phi), [np.nan]))
        half = np.concatenate(([np.nan], 0.5 * (c[:-1] + c[1:]), [np.nan]))
    kappa = turn / half
    # a chord c of an arc of curvature κ spans c (1 + (κc)²/24) along it
    k_chord = np.nan_to_num(np.diff(phi)) if not closed else None
    arc = c.copy()
    if k_chord is not None and c.size > 1:
        k_mid = np.concatenate(([k_chord[0]], k_chord)) / np.maximum(c, 1e-12)
        arc = c * (1.0 + (k_mid * c) ** 2 / 24.0)
    u = np.concatenate(([0.0], np.cumsum(arc)))
    if not closed:
        kappa[0], kappa[-1] = kappa[1], kappa[-2]
        return u[: len(xy)], kappa
    return u, kappa


def _turns(phi: Array) -> int:
    return round((phi[-1] - phi[0]) / (2 * np.pi))


def _line(u: Array, k: Array) -> tuple[float, float, float]:
    """Least-squares line ``k = a + b u``; its largest residual."""
    if u.size == 1:
        return float(k[0]), 0.0, 0.0
    A = np.stack([np.ones_like(u), u - u[0]], axis=1)
    (a, b), *_ = np.linalg.lstsq(A, k, rcond=None)
    res = k - (a + b * (u - u[0]))
    return float(a - b * u[0]), float(b), float(np.max(np.abs(res)))


def _split(u: Array, k: Array, first: int, last: int, tol_k: float, out: list[_Piece]) -> None:
    """Split ``[first, last]`` into lines within ``tol_k``, at the best two-line split."""
    a, b, worst = _line(u[first : last + 1], k[first : last + 1])
    if worst <= tol_k or last - first < 3:
        out.append(_Piece(first, last, a, b))
        return
    best, best_at = math.inf, first + 1
    for m in range(first + 1, last - 1):
        s1 = _sse(u[first : m + 1], k[first : m + 1])
        s2 = _sse(u[m + 1 : last + 1], k[m + 1 : last + 1])
        if s1 + s2 < best:
            best, best_at = s1 + s2, m
    _split(u, k, first, best_at, tol_k, out)
    _split(u, k, best_at + 1, last, tol_k, out)


def _sse(u: Array, k: Array) -> float:
    if u.size < 3:
        return 0.0
    A = np.stack([np.ones_like(u), u - u[0]], axis=1)
    _, res, *_ = np.linalg.lstsq(A, k, rcond=None)
    return float(res[0]) if res.size else 0.0


@dataclass
class _Plan:
    """The segmentation as pieces ready for refinement."""

    kinds: list[str]
    lengths: list[float]
    start_k: list[float]
    end_k: list[float]


def _segment(u: Array, k: Array, closed: bool, tol_k: float) -> _Plan:
    pieces: list[_Piece] = []
    _split(u, k, 0, len(k) - 1, tol_k, pieces)
    # pieces of fewer than 3 points are where the estimate smears a joint: the joint is
    # placed by the neighbours' lines (or in the middle of the smear)
    kept = [p for p in pieces if p.last - p.first >= 2] or pieces
    # merge neighbours of the same kind and curvature
    merged: list[_Piece] = [kept[0]]
    for p in kept[1:]:
        q = merged[-1]
        kq, kp = q.kind(tol_k, u), p.kind(tol_k, u)
        if kq == kp and _same_line(q, p, u, kp, tol_k):
            ua, ub = u[q.first : p.last + 1], k[q.first : p.last + 1]
            a, b, _ = _line(ua, ub)
            merged[-1] = _Piece(q.first, p.last, a, b)
        else:
            merged.append(p)
    total = float(u[-1])
    kinds = [p.kind(tol_k, u) for p in merged]
    # joints between pieces: where their lines meet, else the middle of the gap
    joints = [0.0]
    for (p, kp), (q, kq) in zip(
        zip(merged[:-1], kinds[:-1], strict=True),
        zip(merged[1:], kinds[1:], strict=True),
        strict=True,
    ):
        lo, hi = float(u[p.last]), float(u[q.first])
        at = 0.5 * (lo + hi)
        if kp == "spiral" or kq == "spiral":
            cp, bp = _level(p, kp, u, tol_k)
            cq, bq = _level(q, kq, u, tol_k)
            if abs(bp - bq) > 1e-15:
                meet = (cq - cp) / (bp - bq)
                lo2 = float(u[max(p.first, p.last - 3)])
                hi2 = float(u[min(q.last, q.first + 3)])
                if lo2 < meet < hi2:
                    at = meet
        joints.append(at)
    joints.append(total)
    lengths = list(np.diff(joints))
    starts, ends = [], []
    for p, kind, a, b in zip(merged, kinds, joints[:-1], joints[1:], strict=True):
        c0, slope = _level(p, kind, u, tol_k)
        starts.append(c0 + slope * a)
        ends.append(c0 + slope * b)
    plan = _Plan(kinds, [float(x) for x in lengths], starts, ends)
    return _arcs_at_peaks(plan, float(np.median(np.diff(u))), tol_k)


def _arcs_at_peaks(plan: _Plan, spacing_m: float, tol_k: float) -> _Plan:
    """The plan with an arc wherever the curvature rises and falls again: an arc shorter
    than the points' spacing leaves no run of constant curvature for the segmentation to
    see, only a peak between two spirals (or a short spiral smeared over the peak). The
    refinement sets the arc's length; a designer's spiral–arc–spiral is what it starts from."""
    kinds, lengths = list(plan.kinds), list(plan.lengths)
    starts, ends = list(plan.start_k), list(plan.end_k)

    def rising(i: int) -> bool:
        return abs(ends[i]) > abs(starts[i])

    i = 0
    while i < len(kinds) - 1:
        a, b = i, i + 1
        peak = abs(ends[a]) > tol_k and kinds[a] == "spiral" and rising(a)
        if peak and kinds[b] == "spiral" and not rising(b) and ends[a] * starts[b] > 0:
            # a peak between two spirals: an arc of half a spacing at their joint
            k = 0.5 * (ends[a] + starts[b])
            arc = min(0.5 * spacing_m, 0.25 * lengths[a], 0.25 * lengths[b])
            lengths[a] -= 0.5 * arc
            lengths[b] -= 0.5 * arc
            ends[a] = starts[b] = k
            kinds.insert(b, "arc")
            lengths.insert(b, arc)
            starts.insert(b, k)
            ends.insert(b, k)
            i += 2
            continue
        c = i + 2
        smeared = (
            peak
            and c < len(kinds)
            and kinds[b] == "spiral"
            and kinds[c] == "spiral"
            and not rising(c)
            and lengths[b] <= 3.0 * spacing_m
        )
        if smeared:
            # a short spiral over the peak: the arc the points were too sparse to show
            k = 0.5 * (starts[b] + ends[b])
            kinds[b] = "arc"
            starts[b] = ends[b] = ends[a] = starts[c] = k
            i += 3
            continue
        i += 1
    return _Plan(kinds, lengths, starts, ends)


def _level(p: _Piece, kind: str, u: Array, tol_k: float) -> tuple[float, float]:
    """The piece's curvature line ``k = c + b u`` by kind (a straight's is zero)."""
    if kind == "straight":
        return 0.0, 0.0
    if kind == "arc":
        return p.intercept + p.slope * 0.5 * (u[p.first] + u[p.last]), 0.0
    return p.intercept, p.slope


def _same_line(q: _Piece, p: _Piece, u: Array, kind: str, tol_k: float) -> bool:
    """Neighbouring pieces of one kind that one line would fit: equal where they meet, and
    (spirals) of slopes that differ by less than the tolerance over their span."""
    if kind == "straight":
        return True
    at = 0.5 * (u[q.last] + u[p.first])
    if abs((q.intercept + q.slope * at) - (p.intercept + p.slope * at)) > 2.0 * tol_k:
        return False
    span = u[p.last] - u[q.first]
    return kind == "arc" or abs(q.slope - p.slope) * span <= 2.0 * tol_k


# --- plan: refinement --------------------------------------------------------------------


class _OutOfBudget(Exception):
    """The least squares used up ``max_evaluations``."""


def _fit_plan(
    xy: Array, closed: bool, tol_k: float, tolerance_m: float, budget: list[int]
) -> tuple[Array, float, list[Segment], Array, Array]:
    """Segment, refine, then merge neighbours the refinement made alike and refine again."""
    u_est, k_est = _discrete_curvature(xy, closed)
    u0 = u_est[: len(xy)]
    plan = _segment(u0, k_est, closed, tol_k)
    found = _refine(xy, closed, plan, u0, tol_k, budget)
    spacing_m = float(np.median(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
    while True:
        merged = _merge_alike(found[2])
        if merged is None or float(np.max(np.abs(found[3]))) > 0.25 * spacing_m:
            return found  # nothing alike, or pieces too wrong for merging to mend
        scale = float(np.sum(merged.lengths)) / max(float(np.sum(plan.lengths)), 1e-9)
        try:
            again = _refine(xy, closed, merged, found[4] * scale, tol_k, budget)
        except (ValueError, InputError, np.linalg.LinAlgError):
            return found
        worst_before = float(np.max(np.abs(found[3])))
        if float(np.max(np.abs(again[3]))) > max(tolerance_m, 1.01 * worst_before):
            return found
        found, plan = again, merged


def _merge_alike(segments: list[Segment]) -> _Plan | None:
    """The plan with neighbouring straights, arcs of one radius and spirals of one
    sharpness (within 5 %) joined into one; ``None`` when there are none."""
    kinds: list[str] = []
    lengths: list[float] = []
    starts: list[float] = []
    ends: list[float] = []
    changed = False
    for g in segments:
        kind = g.kind
        if kind == "spiral" and abs(g.end_curvature_1pm - g.start_curvature_1pm) <= (
            _ZERO_CURVATURE_1PM + 1e-6 * abs(g.start_curvature_1pm)
        ):
            # a spiral whose curvature does not change is an arc (the refinement's way of
            # growing one the segmentation split)
            kind = "arc"
            g = Segment.arc(g.length_m, 0.5 * (g.start_curvature_1pm + g.end_curvature_1pm))
            changed = True
        if (
            kinds
            and kinds[-1] == kind
            and abs(ends[-1] - g.start_curvature_1pm)
            <= (_ZERO_CURVATURE_1PM + 1e-3 * abs(g.start_curvature_1pm))
        ):
            prev_c = (ends[-1] - starts[-1]) / lengths[-1]
            same = g.kind in ("straight", "arc") or abs(prev_c - g.sharpness_1pm2) <= 0.05 * max(
                abs(prev_c), abs(g.sharpness_1pm2)
            )
            if same:
                lengths[-1] += g.length_m
                ends[-1] = g.end_curvature_1pm
                changed = True
                continue
        kinds.append(kind)
        lengths.append(g.length_m)
        starts.append(g.start_curvature_1pm)
        ends.append(g.end_curvature_1pm)
    return _Plan(kinds, lengths, starts, ends) if changed else None


def _refine(
    xy: Array, closed: bool, plan: _Plan, u_start: Array, tol_k: float, budget: list[int]
) -> tuple[Array, float, list[Segment], Array, Array]:
    """Every length and curvature of ``plan`` by nonlinear least squares on the points'
    distances from the alignment (``u_start``: the points' stations to start from)."""
    n_seg = len(plan.kinds)
    # curvature unknowns: one per arc, one per spiral end unless tied to a neighbour
    # (continuous curvature) or to zero (a straight, or an end estimated at zero)
    k_index: list[list[int]] = [[-1, -1] for _ in range(n_seg)]
    k_init: list[float] = []

    def new(value: float) -> int:
        k_init.append(value)
        return len(k_init) - 1

    for i, kind in enumerate(plan.kinds):
        if kind == "arc":
            j = new(plan.start_k[i])
            k_index[i] = [j, j]
    for i, kind in enumerate(plan.kinds):
        if kind != "spiral":
            continue
        prev = i - 1 if i > 0 else (n_seg - 1 if closed else None)
        nxt = i + 1 if i < n_seg - 1 else (0 if closed else None)
        for end, neighbour, side in ((0, prev, 1), (1, nxt, 0)):
            if k_index[i][end] != -1:
                continue
            value = plan.start_k[i] if end == 0 else plan.end_k[i]
            if neighbour is not None:
                nk = plan.kinds[neighbour]
                if nk == "straight":
                    continue  # tied to zero
                k_index[i][end] = k_index[neighbour][side] if nk == "arc" else -1
                if nk == "spiral":
                    j = k_index[neighbour][side]
                    if j == -1:
                        j = new(value)
                        k_index[neighbour][side] = j
                    k_index[i][end] = j
                continue
            if abs(value) > tol_k:
                k_index[i][end] = new(value)
    heading0 = math.atan2(xy[1, 1] - xy[0, 1], xy[1, 0] - xy[0, 0])
    # the start heading: the first chord's, less half its turn
    heading0 -= 0.5 * plan.start_k[0] * float(np.linalg.norm(xy[1] - xy[0]))
    x0 = np.concatenate(([xy[0, 0], xy[0, 1], heading0], plan.lengths, k_init))
    # a closed chain turns whole times round: as many as the plan's curvature says
    total_turn = sum(
        0.5 * (a + b) * L for a, b, L in zip(plan.start_k, plan.end_k, plan.lengths, strict=True)
    )
    turns = round(total_turn / (2 * np.pi)) if closed else 0
    u_state = np.asarray(u_start, dtype=float).copy()
    inner = np.arange(len(xy)) if closed else np.arange(1, len(xy) - 1)
    weight = 1e3

    chords = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    # bounds on a step's trial values: twice the sharpest curvature the plan starts from
    # (within the tightest radius), each piece at most twice its start, four spacings and
    # a tenth of the whole (an arc put at a peak may have to grow from half a spacing)
    k_start = max([abs(k) for k in (*plan.start_k, *plan.end_k)] + [0.0])
    k_max = min(1.0 / limits.MIN_RADIUS_M, 2.0 * k_start + 1e-3)
    reach = 4.0 * float(np.max(chords)) + 0.1 * float(np.sum(plan.lengths))
    longest = [2.0 * L + reach for L in plan.lengths]

    def build(x: Array) -> HorizontalAlignment:
        lengths = x[3 : 3 + n_seg]
        ks = x[3 + n_seg :]
        segs = []
        for i, kind in enumerate(plan.kinds):
            # a step of the least squares may try any value: held within the bounds above,
            # an alignment stays cheap to lay out (a clothoid's cost grows with its turning)
            L = float(np.clip(lengths[i], limits.MIN_LENGTH_M, longest[i]))
            a = 0.0 if k_index[i][0] == -1 else float(np.clip(ks[k_index[i][0]], -k_max, k_max))
            b = 0.0 if k_index[i][1] == -1 else float(np.clip(ks[k_index[i][1]], -k_max, k_max))
            if kind == "straight":
                segs.append(Segment.straight(L))
            elif kind == "arc":
                segs.append(Segment.arc(L, a if a != 0.0 else 1e-300))
            else:
                if a == b:
                    b = a + 1e-300
                segs.append(Segment.spiral(L, a, b))
        return HorizontalAlignment((float(x[0]), float(x[1])), float(x[2]), segs)

    def project(h: HorizontalAlignment, u: Array) -> tuple[Array, Array]:
        L = h.length_m
        for _ in range(4):
            e = h.evaluate(u)
            dx, dy = xy[inner, 0] - e.x_m, xy[inner, 1] - e.y_m
            ct, st = np.cos(e.heading_rad), np.sin(e.heading_rad)
            along = ct * dx + st * dy
            normal = -st * dx + ct * dy
            u = u + along / np.maximum(1.0 - e.curvature_1pm * normal, 0.1)
            u = np.mod(u, L) if closed else np.clip(u, 0.0, L)
        e = h.evaluate(u)
        dx, dy = xy[inner, 0] - e.x_m, xy[inner, 1] - e.y_m
        normal = -np.sin(e.heading_rad) * dx + np.cos(e.heading_rad) * dy
        return u, normal

    def residuals(x: Array) -> Array:
        budget[0] -= 1
        if budget[0] < 0:
            raise _OutOfBudget
        h = build(x)
        scale = h.length_m / max(float(np.sum(plan.lengths)), 1e-9)
        _, normal = project(h, u_state[inner] * scale)
        out = [normal]
        xe, ye, the, _ = h.end_state()
        if closed:
            # the start is the first point (else it could slide along a straight)
            out.append(np.array([x[0] - xy[0, 0], x[1] - xy[0, 1]]))
            closure = [xe - x[0], ye - x[1], h.length_m * (the - x[2] - 2 * np.pi * turns)]
            out.append(weight * np.array(closure))
        else:
            out.append(np.array([x[0] - xy[0, 0], x[1] - xy[0, 1], xe - xy[-1, 0], ye - xy[-1, 1]]))
        lengths = x[3 : 3 + n_seg]
        out.append(1e3 * np.minimum(lengths - limits.MIN_LENGTH_M, 0.0))
        return np.concatenate(out)

    from scipy.optimize import least_squares  # only fitting needs it: off start-up

    x = x0
    for _ in range(3):
        sol = least_squares(
            residuals,
            x,
            method="lm",
            x_scale="jac",
            xtol=1e-13,
            ftol=1e-13,
            gtol=1e-13,
            max_nfev=6 * (len(x) + 1),
        )
        x = sol.x
        h = build(x)
        scale = h.length_m / max(float(np.sum(plan.lengths)), 1e-9)
        u_new, _ = project(h, u_state[inner] * scale)
        u_state[inner] = u_new / scale
        if sol.cost < 1e-24:
            break
    h = build(x)
    u_all = np.zeros(len(xy))
    offsets = np.zeros(len(xy))
    u_in, normal = project(h, u_state[inner] * h.length_m / max(float(np.sum(plan.lengths)), 1e-9))
    u_all[inner], offsets[inner] = u_in, normal
    if not closed:
        u_all[-1] = h.length_m
        xe, ye, _, _ = h.end_state()
        offsets[0] = math.hypot(x[0] - xy[0, 0], x[1] - xy[0, 1])
        offsets[-1] = math.hypot(xe - xy[-1, 0], ye - xy[-1, 1])
    return np.array(x[:2]), float(x[2]), _clean(h.segments), offsets, u_all


def _clean(segments: list[Segment]) -> list[Segment]:
    """The refined segments as a file would give them (no 1e-300 placeholders)."""
    out = []
    for g in segments:
        if g.kind == "arc" and abs(g.start_curvature_1pm) < 1e-200:
            raise InputError("an arc's curvature went to zero")
        out.append(g)
    return out


# --- profile -----------------------------------------------------------------------------


def _fit_profile(
    u: Array, z: Array, length_m: float, closed: bool, tolerance_m: float
) -> tuple[list[Vertex], str, Array]:
    """Tangents joined by vertical curves through the points' heights at stations ``u``."""
    order = np.argsort(u)
    us, zs = u[order], z[order]
    if closed:
        us = np.concatenate((us, [length_m]))
        zs = np.concatenate((zs, zs[:1]))
    du = np.diff(us)
    ok = du > 1e-9
    g = np.diff(zs)[ok] / du[ok]
    spacing = float(np.median(du[ok]))
    # neighbouring chords on a tangent differ by the heights' error (a fifth of the
    # tolerance over a chord), in a vertical curve by Δg h / L: capped at 1e-5, which a 0.5 %
    # change over 200 m seen every 0.5 m still exceeds, so a loose tolerance keeps the curves
    eps_g = min(max(1e-7, 0.2 * tolerance_m / max(spacing, 1e-9)), 1e-5)
    # tangent runs: neighbouring chords of the same grade
    flat = np.abs(np.diff(g)) <= eps_g
    runs: list[tuple[int, int]] = []
    i = 0
    while i < len(flat):
        if flat[i]:
            j = i
            while j < len(flat) and flat[j]:
                j += 1
            runs.append((i, j))  # chords i..j share a grade
            i = j
        else:
            i += 1
    lines = []
    for a, b in runs:
        ua, ub = us[a], us[b + 1]
        sel = (us >= ua - 1e-9) & (us <= ub + 1e-9)
        A = np.stack([np.ones(int(sel.sum())), us[sel]], axis=1)
        (c0, c1), *_ = np.linalg.lstsq(A, zs[sel], rcond=None)
        lines.append((float(ua), float(ub), float(c0), float(c1)))
    z0 = float(zs[0])
    vertices = [Vertex(0.0, z0, 0.0, "the start")]
    for (_, ub0, a0, b0), (ua1, _, a1, b1) in itertools.pairwise(lines):
        if abs(b0 - b1) < eps_g:
            continue
        at = (a1 - a0) / (b0 - b1)
        if not ub0 - 1.0 < at < ua1 + 1.0:
            at = 0.5 * (ub0 + ua1)
        curve = 2.0 * max(at - ub0, ua1 - at, 0.0)
        vertices.append(Vertex(float(at), float(a0 + b0 * at), curve))
    z_end = z0 if closed else float(zs[-1])
    vertices.append(Vertex(length_m, z_end, 0.0, "the end"))
    if len(vertices) == 2:
        prof = VerticalProfile(vertices, "smooth")
        return vertices, "smooth", z - prof.evaluate(u)[0]
    best: tuple[float, list[Vertex], str, Array] | None = None
    for kind in ("smooth", "parabolic"):
        try:
            found = _refine_profile(u, z, vertices, kind, closed)
        except (InputError, ValueError):
            continue
        worst = float(np.max(np.abs(found[1])))
        if best is None or worst < best[0]:
            best = (worst, found[0], kind, found[1])
    if best is None:
        raise InputError("no vertical profile fits these points' heights")
    return best[1], best[2], best[3]


def _refine_profile(
    u: Array, z: Array, vertices: list[Vertex], kind: str, closed: bool
) -> tuple[list[Vertex], Array]:
    from scipy.optimize import least_squares

    inner = vertices[1:-1]
    L = vertices[-1].station_m
    x0 = [vertices[0].elevation_m]
    for v in inner:
        x0 += [v.station_m, v.elevation_m, max(v.curve_m, 1.0)]
    if not closed:
        x0.append(vertices[-1].elevation_m)
    x0a = np.array(x0)

    def make(x: Array) -> list[Vertex]:
        vs = [Vertex(0.0, float(x[0]))]
        for i in range(len(inner)):
            st, el, cv = x[1 + 3 * i : 4 + 3 * i]
            vs.append(Vertex(float(st), float(el), float(max(cv, limits.MIN_LENGTH_M))))
        vs.append(Vertex(L, float(x[0] if closed else x[-1])))
        return vs

    def residuals(x: Array) -> Array:
        try:
            prof = VerticalProfile(make(x), kind)
        except InputError:
            return np.full(len(z) + 1, 1e3)
        r = prof.evaluate(u)[0] - z
        extra = 1e3 * (prof.end_grade - prof.start_grade) if closed else 0.0
        return np.concatenate((r, [extra]))

    sol = least_squares(residuals, x0a, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15)
    vs = make(sol.x)
    prof = VerticalProfile(vs, kind)
    return vs, z - prof.evaluate(u)[0]
