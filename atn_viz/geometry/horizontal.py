"""The horizontal alignment: a chain of straights, circular arcs and transitions.

Curvature is given in horizontal distance ``u``: constant on straights and arcs, linear on
Euler spirals (clothoids), and a Bloss, cosine, sine or Helmert shape on the other
transitions (:mod:`atn_viz.geometry.transitions`). Heading and curvature are analytic;
positions come in closed form for straights, arcs and clothoids (chord formula, Fresnel
integrals) and by composite Gauss–Legendre quadrature (to ~1e-12 m) for the other shapes.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.transitions import SPLIT_AT_HALF, shape_integral, shape_jet

Array = NDArray[np.float64]

#: transition kinds and the curvature shape each follows ("spiral" is the clothoid)
TRANSITION_SHAPES = {
    "spiral": "linear",
    "bloss": "bloss",
    "cosine": "cosine",
    "sine": "sine",
    "helmert": "helmert",
}
SEGMENT_KINDS = ("straight", "arc", *TRANSITION_SHAPES)
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(24)
#: on a clothoid's panel (the heading turns < 0.5 rad, θ quadratic) 10 points already leave
#: an error ~1e-31 of the panel: what each station's partial panel is integrated with
_CLOTHOID_X, _CLOTHOID_W = np.polynomial.legendre.leggauss(10)


@dataclass(frozen=True)
class Segment:
    """One horizontal piece.

    Parameters
    ----------
    kind : {"straight", "arc", "spiral", "bloss", "cosine", "sine", "helmert"}
        A straight, an arc, or a transition whose curvature follows the kind's shape
        from the start to the end curvature ("spiral": linearly, the clothoid).
    length_m : float
        Horizontal length, > 0.
    start_curvature_1pm, end_curvature_1pm : float
        Signed horizontal curvature (+ turns left) at either end.
    """

    kind: str
    length_m: float
    start_curvature_1pm: float = 0.0
    end_curvature_1pm: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in SEGMENT_KINDS:
            raise InputError(f'kind must be one of {SEGMENT_KINDS}, got "{self.kind}"', key="kind")
        if not (math.isfinite(self.length_m) and self.length_m > 0):
            raise InputError(f"must be > 0, got {self.length_m:g}", key="length_m")
        for name in ("start_curvature_1pm", "end_curvature_1pm"):
            if not math.isfinite(getattr(self, name)):
                raise InputError("must be finite", key=name)
        if self.kind == "straight" and (self.start_curvature_1pm or self.end_curvature_1pm):
            raise InputError("a straight has zero curvature", key="kind")
        if self.kind == "arc":
            if self.start_curvature_1pm != self.end_curvature_1pm:
                raise InputError("an arc has constant curvature", key="kind")
            if self.start_curvature_1pm == 0.0:
                raise InputError("an arc needs a finite radius", key="radius_m")
        if self.kind in TRANSITION_SHAPES and self.start_curvature_1pm == self.end_curvature_1pm:
            raise InputError("a transition's curvature must change along it", key="kind")

    @staticmethod
    def straight(length_m: float) -> Segment:
        return Segment("straight", length_m)

    @staticmethod
    def arc(length_m: float, curvature_1pm: float) -> Segment:
        return Segment("arc", length_m, curvature_1pm, curvature_1pm)

    @staticmethod
    def spiral(length_m: float, start_1pm: float, end_1pm: float, kind: str = "spiral") -> Segment:
        return Segment(kind, length_m, start_1pm, end_1pm)

    @property
    def shape(self) -> str:
        """The curvature's shape along the piece (straights and arcs: ``"linear"``, flat)."""
        return TRANSITION_SHAPES.get(self.kind, "linear")

    @property
    def sharpness_1pm2(self) -> float:
        """Mean ``dκ/du`` along the piece (the clothoid's constant one)."""
        return (self.end_curvature_1pm - self.start_curvature_1pm) / self.length_m


@dataclass(frozen=True)
class HorizontalPoint:
    """Horizontal alignment quantities at stations ``u`` (all shape (n,))."""

    x_m: Array
    y_m: Array
    heading_rad: Array
    curvature_1pm: Array
    sharpness_1pm2: Array
    #: ``d²κ/du²`` (zero on straights, arcs and clothoids)
    sharpness_rate_1pm3: Array
    index: NDArray[np.intp]


class HorizontalAlignment:
    """A chain of :class:`Segment` from a start point and heading.

    Parameters
    ----------
    start_xy_m : (float, float)
    heading_rad : float
        Direction of travel at the start, counter-clockwise from +x.
    segments : list of Segment
    previous : HorizontalAlignment, optional
        A chain this one is an edit of (the editor's guideway before a drag's move): the
        pieces both begin with, from the same start, are taken as it laid them; the pieces
        both end with are its own moved rigidly to where the changed ones end (the same
        pieces from another start). So a move lays only the pieces it changed; the chain
        equals one laid afresh to rounding (tests/test_geometry_incremental.py).
    """

    def __init__(
        self,
        start_xy_m: tuple[float, float],
        heading_rad: float,
        segments: list[Segment],
        previous: HorizontalAlignment | None = None,
    ):
        if not segments:
            raise InputError("at least one segment is needed", key="segments")
        self.segments = list(segments)
        n = len(segments)
        self.u0 = np.zeros(n + 1)
        self.x0 = np.zeros(n + 1)
        self.y0 = np.zeros(n + 1)
        self.theta0 = np.zeros(n + 1)
        self.kappa0 = np.array([s.start_curvature_1pm for s in segments] + [0.0])
        self.c = np.array([s.sharpness_1pm2 for s in segments] + [0.0])
        self.lengths = np.array([s.length_m for s in segments] + [1.0])
        #: the pieces of each non-linear shape, by shape
        self.shaped = {
            shape: np.array([i for i, g in enumerate(segments) if g.shape == shape], np.intp)
            for shape in {g.shape for g in segments} - {"linear"}
        }
        self.x0[0], self.y0[0] = start_xy_m
        self.theta0[0] = heading_rad
        for i, seg in enumerate(segments):
            self.u0[i + 1] = self.u0[i] + seg.length_m
        # each clothoid's panels (the heading turns < 0.5 rad over one), integrated once:
        # a station costs its partial panel only (see :meth:`_clothoid_offsets`)
        self._panel_h = np.ones(n + 1)
        self._panel_count = np.zeros(n + 1, dtype=np.intp)
        self._panel_start = np.zeros(n + 1, dtype=np.intp)
        sums_x: list[Array] = []
        sums_y: list[Array] = []
        self._sums_laid = 0
        laid = 0
        for i, j, count in _shared_runs(previous.segments if previous else [], self.segments):
            for k in range(laid, i):
                self._lay(k, sums_x, sums_y)
            assert previous is not None
            self._reuse_run(i, previous, j, count, sums_x, sums_y)
            laid = i + count
        for k in range(laid, n):
            self._lay(k, sums_x, sums_y)
        self._sum_x = np.concatenate(sums_x) if sums_x else np.zeros(0)
        self._sum_y = np.concatenate(sums_y) if sums_y else np.zeros(0)
        self.length_m = float(self.u0[-1])
        # the curvature at the very end, for evaluation at u = L
        self.kappa0[-1] = segments[-1].end_curvature_1pm
        self.c[-1] = 0.0

    def _lay(self, i: int, sums_x: list[Array], sums_y: list[Array]) -> None:
        """Piece ``i`` laid from the end of piece ``i - 1``: its clothoid panels (if it is
        one) appended to ``sums_*``, the start of piece ``i + 1`` set."""
        seg = self.segments[i]
        L = seg.length_m
        if self.c[i] != 0.0 and seg.shape == "linear":
            th0, k0, c = float(self.theta0[i]), float(self.kappa0[i]), float(self.c[i])
            h, panels, sum_x, sum_y = clothoid_panels(L, th0, k0, c)
            self._add_panels(i, h, panels, sum_x, sum_y, sums_x, sums_y)
        if seg.shape == "linear":  # what _evaluate_in does at t = L, without its sorting
            self._lay_linear(i, L, sums_x, sums_y)
        else:
            p = self._evaluate_in(np.array([L]), np.array([i]), sums_x, sums_y)
            self.x0[i + 1], self.y0[i + 1] = p[0][0], p[1][0]
            self.theta0[i + 1] = p[2][0]

    def _add_panels(
        self,
        i: int,
        h: float,
        panels: int,
        sum_x: Array,
        sum_y: Array,
        sums_x: list[Array],
        sums_y: list[Array],
    ) -> None:
        self._panel_h[i], self._panel_count[i] = h, panels
        self._panel_start[i] = self._sums_laid
        self._sums_laid += panels + 1
        sums_x.append(sum_x)
        sums_y.append(sum_y)

    def _reuse_run(
        self,
        i: int,
        previous: HorizontalAlignment,
        j: int,
        count: int,
        sums_x: list[Array],
        sums_y: list[Array],
    ) -> None:
        """Pieces ``i … i + count − 1`` are ``previous``'s pieces ``j …``, laid from this
        chain's start of piece ``i``: as they were where that is their old start, else the
        old ones turned about their old start and moved to the new one (the same pieces
        from another start are the old ones moved rigidly; the clothoid panel sums turn
        with them)."""
        new, old = slice(i + 1, i + count + 1), slice(j + 1, j + count + 1)
        if (self.x0[i], self.y0[i], self.theta0[i]) == (
            previous.x0[j],
            previous.y0[j],
            previous.theta0[j],
        ):
            turn = None
            self.x0[new], self.y0[new] = previous.x0[old], previous.y0[old]
            self.theta0[new] = previous.theta0[old]
        else:
            turn = float(self.theta0[i] - previous.theta0[j])
            c, s = math.cos(turn), math.sin(turn)
            dx, dy = previous.x0[old] - previous.x0[j], previous.y0[old] - previous.y0[j]
            self.x0[new] = self.x0[i] + (c * dx - s * dy)
            self.y0[new] = self.y0[i] + (s * dx + c * dy)
            self.theta0[new] = self.theta0[i] + (previous.theta0[old] - previous.theta0[j])
        for k in range(count):
            panels = int(previous._panel_count[j + k])
            if not panels:
                continue
            at = slice(previous._panel_start[j + k], previous._panel_start[j + k] + panels + 1)
            sum_x, sum_y = previous._sum_x[at], previous._sum_y[at]
            if turn is not None:
                sum_x, sum_y = c * sum_x - s * sum_y, s * sum_x + c * sum_y
            h = float(previous._panel_h[j + k])
            self._add_panels(i + k, h, panels, sum_x, sum_y, sums_x, sums_y)

    def _lay_linear(self, i: int, L: float, sums_x: list[Array], sums_y: list[Array]) -> None:
        """The end of straight, arc or clothoid ``i`` (length ``L``) as the start of the
        next: the same operations as :meth:`_evaluate_in` on the one station ``L``."""
        t = np.array([L])
        at = slice(i, i + 1)
        th0, k0, c = self.theta0[at], self.kappa0[at], self.c[at]
        theta = th0 + k0 * t + 0.5 * c * t * t
        if c[0] == 0.0:  # straight or arc: the chord
            half = 0.5 * k0 * t
            chord = t * np.sinc(half / np.pi)
            mid = th0 + half
            dx, dy = chord * np.cos(mid), chord * np.sin(mid)
        else:
            dx, dy = self._clothoid_offsets(t, np.array([i]), sums_x[-1], sums_y[-1], 0)
        self.x0[i + 1] = (self.x0[at] + dx)[0]
        self.y0[i + 1] = (self.y0[at] + dy)[0]
        self.theta0[i + 1] = theta[0]

    @property
    def joints_m(self) -> Array:
        """Horizontal stations where pieces meet (interior only)."""
        return self.u0[1:-1].copy()

    @property
    def inner_breaks_m(self) -> Array:
        """Stations inside pieces where ``d²κ/du²`` jumps (the middle of Helmert curves)."""
        mids = [
            self.u0[i] + 0.5 * g.length_m
            for i, g in enumerate(self.segments)
            if g.shape in SPLIT_AT_HALF
        ]
        return np.array(mids, dtype=float)

    def end_state(self) -> tuple[float, float, float, float]:
        """``(x, y, heading, curvature)`` at the end of the chain."""
        return (
            float(self.x0[-1]),
            float(self.y0[-1]),
            float(self.theta0[-1]),
            float(self.kappa0[-1]),
        )

    def piece_index(self, u: Array, side: str = "right") -> NDArray[np.intp]:
        """Index of the piece holding each station; at a joint, ``side`` picks which."""
        idx = np.searchsorted(self.u0, u, side=side) - 1  # type: ignore[call-overload]
        return np.clip(idx, 0, len(self.segments) - 1)

    def evaluate(self, u: Array, side: str = "right", compiled: bool = False) -> HorizontalPoint:
        """Position, heading, curvature and ``dκ/du`` at horizontal stations ``u``
        (``compiled``: the clothoids' quadrature in compiled code, the same numbers)."""
        u = np.asarray(u, dtype=float)
        idx = self.piece_index(u, side)
        t = u - self.u0[idx]
        x, y, theta = self._evaluate_in(t, idx, compiled=compiled)
        kappa = self.kappa0[idx] + self.c[idx] * t
        dkappa = self.c[idx].copy()
        d2kappa = np.zeros_like(t)
        for shape, pieces in self.shaped.items():
            sel = np.flatnonzero(np.isin(idx, pieces))
            if sel.size:
                i = idx[sel]
                L, dk = self.lengths[i], self.c[i] * self.lengths[i]
                g, g1, g2, _ = shape_jet(shape, t[sel] / L)
                kappa[sel] = self.kappa0[i] + dk * g
                dkappa[sel] = dk * g1 / L
                d2kappa[sel] = dk * g2 / (L * L)
        return HorizontalPoint(x, y, theta, kappa, dkappa, d2kappa, idx)

    def _evaluate_in(
        self,
        t: Array,
        idx: NDArray[np.intp],
        sums_x: list[Array] | None = None,
        sums_y: list[Array] | None = None,
        compiled: bool = False,
    ) -> tuple[Array, Array, Array]:
        """Position and heading at distance ``t`` into piece ``idx`` (``sums_*``: the panel
        sums while the chain is still being laid out)."""
        th0, k0, c = self.theta0[idx], self.kappa0[idx], self.c[idx]
        theta = th0 + k0 * t + 0.5 * c * t * t
        x = self.x0[idx].copy()
        y = self.y0[idx].copy()
        shaped = np.zeros(t.shape, dtype=bool)
        for shape, pieces in self.shaped.items():
            sel = np.flatnonzero(np.isin(idx, pieces))
            if sel.size:
                shaped[sel] = True
                i = idx[sel]
                L, dk = self.lengths[i], self.c[i] * self.lengths[i]
                theta[sel] = (
                    th0[sel] + k0[sel] * t[sel] + dk * L * shape_integral(shape, t[sel] / L)
                )
                for j in np.unique(i):
                    at = sel[i == j]
                    dx, dy = _shaped_offset(t[at], self.segments[int(j)], float(th0[at[0]]))
                    x[at] += dx
                    y[at] += dy
        const = (c == 0.0) & ~shaped
        if np.any(const):  # straight or arc: chord of length t sinc(κt/2), at mid-heading
            tc, kc = t[const], k0[const]
            half = 0.5 * kc * tc
            chord = tc * np.sinc(half / np.pi)
            mid = th0[const] + half
            x[const] += chord * np.cos(mid)
            y[const] += chord * np.sin(mid)
        spiral = ~const & ~shaped
        if np.any(spiral):
            i = np.asarray(idx)[spiral]
            sum_x = self._sum_x if sums_x is None else np.concatenate(sums_x)
            sum_y = self._sum_y if sums_y is None else np.concatenate(sums_y)
            dx, dy = self._clothoid_offsets(t[spiral], i, sum_x, sum_y, compiled=compiled)
            x[spiral] += dx
            y[spiral] += dy
        return x, y, theta

    def _clothoid_offsets(
        self,
        t: Array,
        i: NDArray[np.intp],
        sum_x: Array,
        sum_y: Array,
        start: NDArray[np.intp] | int | None = None,
        compiled: bool = False,
    ) -> tuple[Array, Array]:
        """``∫_0^t exp(i θ(v)) dv`` on clothoid pieces ``i`` (``θ = θ0 + κ0 v + c v²/2``):
        the piece's whole panels summed (``sum_*``), plus the partial panel by 10-point
        Gauss–Legendre, all stations at once. As exact as the Fresnel integrals to the last
        digits, without their loss of digits far from the clothoid's origin (and without
        ``scipy.special`` on every command's start-up path). ``start``: where the pieces'
        sums begin in ``sum_*`` (default, the whole chain's: each piece's own offset);
        ``compiled``: the partial panels by :func:`clothoid_partials`, the same numbers."""
        h = self._panel_h[i]
        j = np.minimum((t / h).astype(np.intp), self._panel_count[i])
        if compiled:
            rx, ry = np.empty(t.shape), np.empty(t.shape)
            _compiled_partials()(
                j * h,
                np.ascontiguousarray(t, dtype=float),
                self.theta0[i],
                self.kappa0[i],
                self.c[i],
                _CLOTHOID_X,
                _CLOTHOID_W,
                rx,
                ry,
            )
        else:
            th0, k0, c = self.theta0[i][:, None], self.kappa0[i][:, None], self.c[i][:, None]
            rx, ry = _gauss_of(
                j * h, t, lambda v: th0 + k0 * v + 0.5 * c * v * v, (_CLOTHOID_X, _CLOTHOID_W)
            )
        base = (self._panel_start[i] if start is None else start) + j
        return sum_x[base] + rx, sum_y[base] + ry


def _shared_runs(old: list[Segment], new: list[Segment]) -> list[tuple[int, int, int]]:
    """Runs of pieces two chains share, ``(start in new, start in old, count)`` in order:
    of two chains of as many pieces, every run of equal pieces at the same places; else
    the pieces both begin with and, of the rest, those both end with."""
    n, m = len(new), len(old)
    if n == m:
        runs: list[tuple[int, int, int]] = []
        k = 0
        while k < n:
            if old[k] != new[k]:
                k += 1
                continue
            start = k
            while k < n and old[k] == new[k]:
                k += 1
            runs.append((start, start, k - start))
        return runs
    head = 0
    while head < min(n, m) and old[head] == new[head]:
        head += 1
    tail = 0
    while tail < min(n, m) - head and old[m - 1 - tail] == new[n - 1 - tail]:
        tail += 1
    return [r for r in ((0, 0, head), (n - tail, m - tail, tail)) if r[2]]


def clothoid_panels(
    length_m: float, th0: float, k0: float, c: float
) -> tuple[float, int, Array, Array]:
    """A clothoid ``θ(v) = th0 + k0 v + c v²/2`` over ``[0, length_m]`` cut into panels over
    which the heading turns < 0.5 rad: the panel length, their number and the running
    sums of ``∫ exp(i θ) dv`` at the panel edges (``x``, ``y``; from 0)."""
    panels = max(1, math.ceil((abs(k0) + abs(c) * length_m) * length_m / 0.5))
    h = length_m / panels
    edges = np.arange(panels + 1) * h
    px, py = _gauss(edges[:-1], edges[1:], th0, k0, c)
    return h, panels, np.concatenate(([0.0], np.cumsum(px))), np.concatenate(([0.0], np.cumsum(py)))


def _shaped_offset(t: Array, seg: Segment, th0: float) -> tuple[Array, Array]:
    """``∫_0^t exp(i θ(v)) dv`` on a transition of non-linear shape, for stations ``t``.

    Composite 24-point Gauss–Legendre on equal panels over the whole piece, each turning the
    heading < 0.25 rad (an even number of them, so a Helmert curve's middle, where its
    ``d²κ/du²`` jumps, is a panel edge); panels are summed once and shared by the stations.
    """
    L, k0, k1 = seg.length_m, seg.start_curvature_1pm, seg.end_curvature_1pm
    dk = k1 - k0
    turn = max(abs(k0), abs(k1)) * L  # the shapes are monotone: |κ| ≤ max at the ends
    panels = 2 * max(1, math.ceil(turn / 0.5), math.ceil(L / 2000.0))
    h = L / panels
    edges = np.arange(panels + 1) * h
    edges[-1] = L

    def theta(v: Array) -> Array:
        return th0 + k0 * v + dk * L * shape_integral(seg.shape, v / L)

    px, py = _gauss_of(edges[:-1], edges[1:], theta)
    cx = np.concatenate(([0.0], np.cumsum(px)))
    cy = np.concatenate(([0.0], np.cumsum(py)))
    j = np.clip((t / h).astype(np.int64), 0, panels - 1)
    rx, ry = _gauss_of(edges[j], t, theta)
    return cx[j] + rx, cy[j] + ry


def _gauss_of(
    a: Any, b: Any, theta: Any, nodes: tuple[Array, Array] = (_GAUSS_X, _GAUSS_W)
) -> tuple[Array, Array]:
    """``∫_a^b exp(i θ(v)) dv`` by Gauss–Legendre (24 points unless ``nodes`` says), for
    each pair ``a, b``."""
    x, weights = nodes
    a2, b2 = a[:, None], b[:, None]
    v = 0.5 * (b2 - a2) * x[None, :] + 0.5 * (a2 + b2)
    th = theta(v)
    w = 0.5 * (b2 - a2) * weights[None, :]
    return np.sum(w * np.cos(th), axis=1), np.sum(w * np.sin(th), axis=1)


def pairwise_sum(a: Any) -> float:
    """The sum of ``a`` (at most 128 numbers) in numpy's order for a row that long: eight
    running sums, added in pairs, then the remainder one by one (its ``pairwise_sum``)."""
    n = a.size
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    r0, r1, r2, r3, r4, r5, r6, r7 = a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7]
    i = 8
    while i < n - n % 8:
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[i]
        i += 1
    return float(res)


def clothoid_partials(
    a: Any, b: Any, th0: Any, k0: Any, c: Any, nodes: Any, weights: Any, rx: Any, ry: Any
) -> None:
    """:func:`_gauss_of` on clothoids ``θ = th0 + k0 v + c v²/2``, station by station (all
    shape (n,)) into ``rx, ry``: its operations in its order, the node sums in numpy's, so
    the same numbers; compiled by :func:`_compiled_partials` (no (n, 10) temporaries)."""
    m = nodes.size
    px = np.empty(m)
    py = np.empty(m)
    for i in range(a.size):
        half = 0.5 * (b[i] - a[i])
        mid = 0.5 * (a[i] + b[i])
        hc = 0.5 * c[i]
        for k in range(m):
            v = half * nodes[k] + mid
            th = th0[i] + k0[i] * v + hc * v * v
            w = half * weights[k]
            px[k] = w * math.cos(th)
            py[k] = w * math.sin(th)
        rx[i] = pairwise_sum(px)
        ry[i] = pairwise_sum(py)


@functools.cache
def _compiled_partials() -> Any:
    """:func:`clothoid_partials` compiled (numba imported here: long evaluations only)."""
    from atn_viz.jit import compile_shared

    compile_shared(pairwise_sum)
    return compile_shared(clothoid_partials, nogil=True)


def _gauss(a: Any, b: Any, th0: float, k0: float, c: float) -> tuple[Array, Array]:
    """``∫_a^b exp(i θ(v)) dv`` for the clothoid ``θ = th0 + k0 v + c v²/2`` (a panel
    turning < 0.5 rad: 10 points)."""
    return _gauss_of(a, b, lambda v: th0 + k0 * v + 0.5 * c * v * v, (_CLOTHOID_X, _CLOTHOID_W))
