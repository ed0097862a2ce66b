"""The guideway: a layout plus its frame choice, evaluated at arc-length stations.

:meth:`Guideway.evaluate` is vectorized over stations, :meth:`Guideway.at` takes one; the
simulator reads the same frames through :class:`atn_viz.geometry.track.Track`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.geometry.arclength import ArcLengthMap
from atn_viz.geometry.bank import BankProfile
from atn_viz.geometry.frames import Frames, frames_from_angles
from atn_viz.geometry.horizontal import HorizontalAlignment
from atn_viz.geometry.jets import Jet, atan2, reparametrize
from atn_viz.geometry.pi_layout import ControlPoint, CurveAtPoint
from atn_viz.geometry.point_table import PointSpline
from atn_viz.geometry.stations import distinct_sorted, wrap_stations
from atn_viz.geometry.vertical import VerticalProfile

if TYPE_CHECKING:
    from concurrent.futures import ThreadPoolExecutor

Array = NDArray[np.float64]

FRAME_KINDS = ("vertical", "frenet")

#: stations per block in :meth:`Guideway.evaluate` (keeps the temporaries in cache)
_CHUNK = 16384
_POOL: ThreadPoolExecutor | None = None
#: stations from which an evaluation assembles its frames and integrates its clothoids in
#: compiled code: the same bits, ~0.16 µs a station less CPU (10⁶ stations of the demo loop
#: on one thread: 0.57 -> 0.41 s), but numba and the kernels load once a process (0.5-1.2 s
#: on the benchmark machine), which one evaluation repays only from a few million stations:
#: for processes that evaluate in bulk; no command's own evaluations come near this many
_COMPILED_MIN = 1 << 18


def _pool() -> ThreadPoolExecutor:
    """The evaluation's threads, started at the first long evaluation (imported there too:
    concurrent.futures brings logging and queue, ~9 ms of a short command's start-up)."""
    global _POOL
    if _POOL is None:
        from concurrent.futures import ThreadPoolExecutor

        _POOL = ThreadPoolExecutor(max_workers=max(1, min(4, os.cpu_count() or 1)))
    return _POOL


@dataclass(frozen=True)
class Angles:
    """What a layout hands the frame builder: s-jets of yaw, pitch and roll (``bank``)."""

    position_m: Array
    theta: Jet
    beta: Jet
    bank: Jet
    grade: Array


class Layout(Protocol):
    length_m: float

    def joints_s_m(self) -> Array: ...

    def smoothness_breaks_s_m(self) -> Array: ...

    def angles(self, s: Array, side: str, compiled: bool = False, order: int = 3) -> Angles: ...

    def horizontal_distance_m(self, s: Array) -> Array: ...


def _atan_jet(x: Jet) -> Jet:
    """``atan(x)`` as a jet (derivatives 1/(1+x²), −2x/(1+x²)², (6x²−2)/(1+x²)³), to the
    order of ``x``."""
    v = x.d[0]
    q = 1.0 / (1.0 + v * v)
    outer = [np.arctan(v), q, -2.0 * v * q * q]
    if x.order >= 3:
        outer.append((6.0 * v * v - 2.0) * q**3)
    return x.compose(outer[: x.order + 1])


class AnalyticLayout:
    """Segments (or solved PIs): horizontal chain, vertical profile, optional bank."""

    def __init__(
        self,
        horizontal: HorizontalAlignment,
        profile: VerticalProfile,
        bank: BankProfile | None = None,
    ):
        self.horizontal = horizontal
        self.profile = profile
        self.bank = bank or BankProfile([], [])
        if abs(profile.arc.edges[-1] - horizontal.length_m) > 1e-6:
            raise InputError("vertical profile and horizontal alignment differ in length")
        self.length_m = profile.arc.length

    @property
    def horizontal_length_m(self) -> float:
        """Length in plan (the distance bank and PVI stations are measured in)."""
        return float(self.horizontal.length_m)

    def horizontal_distance_m(self, s: Array) -> Array:
        """Horizontal distance along the plan at 3D stations ``s``."""
        return np.asarray(self.profile.arc.p_of_s(s)[0], dtype=float)

    def joints_u(self) -> Array:
        L = self.horizontal.length_m
        u = np.concatenate((self.horizontal.joints_m, self.profile.joints_m, self.bank.joints_m))
        u = distinct_sorted(u[(u > 1e-9) & (u < L - 1e-9)])
        return u

    def joints_s_m(self) -> Array:
        if self._joints_s_m is None:  # the layout does not change: its joints found once
            self._joints_s_m = self.profile.arc.s_of_p(self.joints_u())
        return self._joints_s_m.copy()

    _joints_s_m: Array | None = None

    def smoothness_breaks_s_m(self) -> Array:
        """Stations where some derivative may jump: the joints, and the middle of Helmert
        curves (where ``d²κ/du²`` jumps)."""
        inner = self.horizontal.inner_breaks_m
        if inner.size == 0:
            return self.joints_s_m()
        return np.sort(np.concatenate([self.joints_s_m(), self.profile.arc.s_of_p(inner)]))

    def angles(
        self, s: Array, side: str = "right", compiled: bool = False, order: int = 3
    ) -> Angles:
        """The s-jets of yaw and pitch at stations ``s`` to ``order`` (3, or 2: what the
        frames need; the lower derivatives are the same either way; ``compiled``: the
        quadratures in compiled code, the same numbers)."""
        u, _ = self.profile.arc.p_of_s(s, side)
        u = np.clip(u, 0.0, self.horizontal.length_m)
        h = self.horizontal.evaluate(u, side, compiled)
        z = self.profile.evaluate(u, side, order + 1)
        gamma = Jet(z[1 : order + 2])
        beta_u = _atan_jet(gamma)
        du_ds = beta_u.cos()  # du/ds = cos β, as a jet in u
        theta_u = Jet(
            [h.heading_rad, h.curvature_1pm, h.sharpness_1pm2, h.sharpness_rate_1pm3][: order + 1]
        )
        theta = reparametrize(theta_u, du_ds)
        beta = reparametrize(beta_u, du_ds)
        bank = reparametrize(self.bank.evaluate(u, side, 2), du_ds)
        position = np.stack([h.x_m, h.y_m, z[0]], axis=-1)
        return Angles(position, theta, beta, bank, z[1])


class TableLayout:
    """A point table fitted by a 5th-order spline; bank stations are horizontal distances."""

    def __init__(self, spline: PointSpline, bank: BankProfile | None = None):
        self.spline = spline
        self.bank = bank or BankProfile([], [])

        def speed(t: Array, _idx: NDArray[np.intp]) -> Array:
            return np.asarray(np.linalg.norm(spline._derivs[0](t), axis=-1), dtype=float)

        def horizontal_speed(t: Array, _idx: NDArray[np.intp]) -> Array:
            return np.asarray(np.linalg.norm(spline._derivs[0](t)[:, :2], axis=-1), dtype=float)

        self.arc = ArcLengthMap(spline.knots, speed)
        self.horizontal_arc = ArcLengthMap(spline.knots, horizontal_speed)
        self.length_m = self.arc.length

    @property
    def horizontal_length_m(self) -> float:
        """Length in plan (the distance bank stations are measured in)."""
        return float(self.horizontal_arc.length)

    def horizontal_distance_m(self, s: Array) -> Array:
        """Horizontal distance along the plan at 3D stations ``s``."""
        t, _ = self.arc.p_of_s(s)
        return np.asarray(self.horizontal_arc.s_of_p(t), dtype=float)

    def joints_s_m(self) -> Array:
        # spline knots are C4 joints: no jumps, but listed so the validator checks them
        stations = self.bank.joints_m
        if stations.size:
            t, _ = self.horizontal_arc.p_of_s(stations)
            return np.asarray(self.arc.s_of_p(t), dtype=float)
        return np.zeros(0)

    def smoothness_breaks_s_m(self) -> Array:
        """The spline's knots (its 5th derivative jumps there) and the bank stations."""
        return np.concatenate([self.arc.s_of_p(self.spline.knots), self.joints_s_m()])

    def angles(
        self, s: Array, side: str = "right", compiled: bool = False, order: int = 3
    ) -> Angles:
        """The s-jets of yaw and pitch at stations ``s``, to the spline's third derivative
        whatever ``order`` asks (at least that); nothing here is compiled (``compiled``)."""
        t, _ = self.arc.p_of_s(s, side)
        r = self.spline.derivatives(t)
        T = [Jet([r[1][:, i], r[2][:, i], r[3][:, i], r[4][:, i]]) for i in range(3)]
        horiz = (T[0] * T[0] + T[1] * T[1]).sqrt()
        theta_t = atan2(T[1], T[0])
        beta_t = atan2(T[2], horiz)
        dt_ds = (horiz * horiz + T[2] * T[2]).sqrt().reciprocal()
        theta = reparametrize(theta_t, dt_ds)
        beta = reparametrize(beta_t, dt_ds)
        u = self.horizontal_arc.s_of_p(t)
        phi_u = self.bank.evaluate(u, side)
        bank_t = Jet([u, *horiz.d[:3]]).compose(phi_u.d)
        bank = reparametrize(bank_t.truncate(2), dt_ds)
        return Angles(r[0], theta, beta, bank, T[2].d[0] / horiz.d[0])


@dataclass
class Guideway:
    """A guideway ready to evaluate.

    Parameters
    ----------
    name : str
    layout : AnalyticLayout or TableLayout
    closed : bool
        ``s`` wraps modulo the length.
    frame : {"vertical", "frenet"}
        The frame the vehicle rides in (docs/model.md).
    """

    name: str
    layout: AnalyticLayout | TableLayout
    closed: bool = False
    frame: str = "vertical"
    source: str = ""
    kind: str = "segments"
    criteria: object | None = None
    points: list[ControlPoint] = field(default_factory=list)
    curves: list[CurveAtPoint] = field(default_factory=list)
    #: the files it was read from (the guideway file, a point table): never overwritten
    files: tuple[str, ...] = ()
    #: the station at the start: ``station_m = start_station_m + horizontal distance``
    start_station_m: float = 0.0
    #: what reading it from an interchange file could not take exactly (docs/interchange.md)
    notes: tuple[str, ...] = ()
    #: where it stands (``[site]``, ``[columns]``: an :class:`atn_viz.site.model.Site`, read
    #: by atn_viz/io/site_file.py, docs/site.md); ``None`` for a guideway in empty space
    site: object | None = None

    def __post_init__(self) -> None:
        if self.frame not in FRAME_KINDS:
            raise InputError(f"expected one of {FRAME_KINDS}, got {self.frame!r}", key="frame")

    @property
    def length_m(self) -> float:
        return float(self.layout.length_m)

    @property
    def joints_s_m(self) -> Array:
        """Stations (3D arc length) where layout pieces meet, interior only."""
        return self.layout.joints_s_m()

    def station_m(self, s_m: Array) -> Array:
        """Stations as IFC and LandXML count them: ``start_station_m`` + horizontal distance,
        at 3D stations ``s_m`` in ``[0, L]`` (the end of a closed guideway is its last station)."""
        s = np.clip(np.atleast_1d(np.asarray(s_m, dtype=float)), 0.0, self.length_m)
        return self.start_station_m + self.layout.horizontal_distance_m(s)

    def wrap(self, s: Array) -> Array:
        """Stations brought into ``[0, L]``: modulo ``L`` when closed, checked when open."""
        s = np.asarray(s, dtype=float)
        L = self.length_m
        if not self.closed and s.size and (np.min(s) < -1e-9 or np.max(s) > L + 1e-9):
            raise ValueError(f"station outside the open guideway [0, {L:.6g}] m")
        return wrap_stations(s, L, self.closed)

    def evaluate(self, s_m: Array, frame: str | None = None, side: str = "right") -> Frames:
        """Positions, frames and derivatives at stations ``s_m`` (shape (n,)).

        Parameters
        ----------
        s_m : array_like, shape (n,)
            3D arc length from the start; wrapped when the guideway is closed.
        frame : {"vertical", "frenet"}, optional
            Defaults to the guideway's own frame.
        side : {"right", "left"}
            At a joint, evaluate the piece after (right) or before (left) it.
        """
        s_in = np.atleast_1d(np.asarray(s_m, dtype=float))
        if s_in.ndim != 1:
            raise ValueError("s_m must be one-dimensional")
        if not np.all(np.isfinite(s_in)):
            raise ValueError("stations must be finite")
        s = self.wrap(s_in)
        if self.closed and side == "left":
            s = np.where(s == 0.0, self.length_m, s)
        use = frame or self.frame
        n = s.size
        if n <= _CHUNK:
            return self._evaluate_block(s_in, s, use, side)
        # cache-sized blocks on a small thread pool: numpy releases the GIL in its loops
        out = Frames.empty(n)
        compiled = n >= _COMPILED_MIN

        def fill(a: int) -> None:
            block = slice(a, min(a + _CHUNK, n))
            self._evaluate_block(s_in[block], s[block], use, side, out[block], compiled)

        list(_pool().map(fill, range(0, n, _CHUNK)))
        return out

    def _evaluate_block(
        self,
        s_in: Array,
        s: Array,
        frame: str,
        side: str,
        out: Frames | None = None,
        compiled: bool = False,
    ) -> Frames:
        # the frames take the angles' first two derivatives; Frenet's roll, their third
        order = 3 if (frame or self.frame) == "frenet" else 2
        a = self.angles(s, frame, side, compiled, order)
        return frames_from_angles(
            s_in, a.position_m, a.theta, a.beta, a.bank, a.grade, out, compiled
        )

    def angles(
        self,
        s: Array,
        frame: str | None = None,
        side: str = "right",
        compiled: bool = False,
        order: int = 3,
    ) -> Angles:
        """Yaw, pitch and roll s-jets at stations in ``[0, L]`` (roll: bank, or Frenet's),
        to ``order`` at least (a segments layout's yaw and pitch: exactly, 2 or 3; the same
        numbers either way); ``compiled``: what can be, in compiled code, the same numbers."""
        a = self.layout.angles(s, side, compiled, order)
        if (frame or self.frame) == "frenet":
            return Angles(a.position_m, a.theta, a.beta, frenet_roll(a.theta, a.beta), a.grade)
        return a

    def at(self, s_m: float, frame: str | None = None) -> Frames:
        """The guideway at one station (``len(result) == 1``)."""
        return self.evaluate(np.array([s_m]), frame)


def frenet_roll(theta: Jet, beta: Jet) -> Jet:
    """Roll of the Frenet normal from the vertical frame, ``atan2(β', θ' cos β)``, as an s-jet.

    Undefined (returned as 0) where the curvature vanishes; it jumps by π at inflections.
    """
    y = beta.derivative()
    x = theta.derivative() * beta.cos()
    with np.errstate(divide="ignore", invalid="ignore"):
        roll = atan2(y, x)
    return Jet([roll.d[0], *(np.where(np.isfinite(d), d, 0.0) for d in roll.d[1:])])


def analytic_layout(guideway: Guideway, what: str) -> AnalyticLayout:
    """The guideway's segments; a point-table guideway has none, and ``what`` needs them
    (one line naming the file and ``points``)."""
    if not isinstance(guideway.layout, AnalyticLayout):
        raise InputError(
            f"a point-table guideway has no segments: {what} (lay it out with [[pi]] or "
            "[[segments]])",
            guideway.source or None,
            "points",
        )
    return guideway.layout
