"""The fastest comfortable ride: minimum-time speed profiles within every limit (docs/planning.md).

A trip runs from rest at ``from`` to rest at ``to`` (stopping at each stop for ``dwell_s``).
Each leg between two rests is planned on a uniform grid in distance, in ``x = v²``:

1. **Jerk-free bound.** The ceiling ``x_max`` (the fastest speed at each station at which
   some acceleration keeps every limit) and the forward–backward pass over it with the
   accelerations each station allows (:mod:`atn_viz.planning.kernel`): exactly minimum-time
   on the grid without a jerk limit.
2. **Jerk-limited plan.** Sequential linear programmes in ``x`` (HiGHS, through highspy),
   starting from the bound. Every constraint of a programme implies the true limit for any
   ``x`` below the previous iterate ``x̄`` (``v ≤ √x̄``), and each iterate is bounded by the
   previous one, which is itself feasible for the next programme: every iterate keeps the
   limits, and the trip time never grows. The roll rate, nonlinear in ``x``, is linearised
   at ``x̄`` and then checked exactly; a station where the check fails gets a tighter
   bound and the programme is solved again.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.control.settings import PlannedProfile
from atn_viz.errors import InputError
from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.guideway import Guideway
from atn_viz.planning import kernel

Array = NDArray[np.float64]

#: the default grid step, and the most stations a leg gets (longer legs get a longer step)
STEP_M = 1.0
MAX_STATIONS = 12_000
#: speeds scanned up to line speed before bisecting the ceiling, and bisection steps
CEILING_SCAN, CEILING_ITERATIONS = 48, 30
#: sequential linear programmes at most, and the relative time gain that ends them
MAX_PROGRAMMES, TIME_TOLERANCE = 6, 2e-4
#: a limit binds where its value is within this fraction of the limit
BINDING_RATIO = 0.97
#: a binding stretch shorter than this is reported as part of the one before it
MIN_STRETCH_M = 5.0
#: the option names a trip's errors name, on the command line and in a scenario
CLI_KEYS = ("--from", "--to", "--stop", "--dwell-s")
SCENARIO_KEYS = ("initial.s_m", "profile.to_s_m", "profile.stops_s_m", "profile.dwell_s")
DEFAULT_DWELL_S = 20.0


@dataclass(frozen=True)
class Trip:
    """From rest at station ``from_s_m`` over ``distance_m`` to rest, stopping ``stops_m``
    (distances along the trip) for ``dwell_s`` each."""

    from_s_m: float
    distance_m: float
    stops_m: tuple[float, ...] = ()
    dwell_s: float = 0.0


def trip_of(
    guideway: Guideway,
    from_s_m: float | None = None,
    to_s_m: float | None = None,
    stops_s_m: tuple[float, ...] = (),
    dwell_s: float | None = None,
    keys: tuple[str, str, str, str] = CLI_KEYS,
) -> Trip:
    """The trip these options describe (default: the whole guideway; one lap from and to
    ``from`` on a closed one). Raises :class:`InputError` naming the option at fault."""
    L = guideway.length_m
    k_from, k_to, k_stop, k_dwell = keys
    for key, value in ((k_from, from_s_m), (k_to, to_s_m), *((k_stop, s) for s in stops_s_m)):
        if value is not None and not (math.isfinite(value) and 0.0 <= value <= L):
            raise InputError(
                f"station {value:g} m is outside the guideway (0 to {L:.6g} m)", key=key
            )
    if dwell_s is not None:
        if not stops_s_m:
            raise InputError("a dwell needs a stop (--stop S)", key=k_dwell)
        if not (math.isfinite(dwell_s) and 0.0 <= dwell_s <= 3600.0):
            raise InputError(f"must be between 0 and 3600 s, got {dwell_s:g}", key=k_dwell)
    start = 0.0 if from_s_m is None else float(from_s_m)
    if guideway.closed:
        end = start if to_s_m is None else float(to_s_m)
        distance = (end - start) % L or L
        to_d = [(s - start) % L for s in stops_s_m]
    else:
        end = L if to_s_m is None else float(to_s_m)
        if end <= start:
            raise InputError(
                f"the trip must run forward on an open guideway: --to {end:g} m is not beyond "
                f"--from {start:g} m",
                key=k_to,
            )
        distance = end - start
        to_d = [s - start for s in stops_s_m]
    for s, d in zip(stops_s_m, to_d, strict=True):
        if not 1.0 <= d <= distance - 1.0:
            raise InputError(f"stop at {s:g} m is not inside the trip", key=k_stop)
    if len(set(np.round(to_d, 6))) != len(to_d):
        raise InputError("two stops at the same station", key=k_stop)
    return Trip(
        start,
        distance,
        tuple(sorted(to_d)),
        (DEFAULT_DWELL_S if dwell_s is None else float(dwell_s)) if stops_s_m else 0.0,
    )


def limit_values(c: Criteria) -> Array:
    """``L`` of :mod:`atn_viz.planning.kernel` from a guideway's criteria."""
    return np.array(
        [
            c.gravity_mps2,
            math.radians(c.max_tilt_deg),
            c.max_lateral_accel_mps2,
            c.max_lateral_jerk_mps3,
            math.radians(c.max_roll_rate_degps),
            c.max_vertical_accel_mps2,
            c.max_accel_mps2,
            c.max_decel_mps2,
            c.max_jerk_mps3,
            c.line_speed_mps,
        ]
    )


@dataclass
class Leg:
    """One leg from rest to rest: stations, ``x = v²`` of the plan and of the bound."""

    d_m: Array  # distance along the trip
    s_m: Array  # guideway station
    C: Array
    x_max: Array
    x_bound: Array
    x: Array
    programmes: int = 0

    @property
    def h(self) -> float:
        return float(self.d_m[1] - self.d_m[0])


@dataclass
class Plan:
    """A planned trip: every station of every leg, in order (docs/planning.md)."""

    guideway: Guideway
    trip: Trip
    criteria: Criteria
    legs: list[Leg]
    #: per station: distance along the trip, station, time, speed, acceleration, jerk
    d_m: Array = field(init=False)
    s_m: Array = field(init=False)
    t_s: Array = field(init=False)
    v_mps: Array = field(init=False)
    a_mps2: Array = field(init=False)
    jerk_mps3: Array = field(init=False)
    #: value / limit of every limit of :data:`~atn_viz.planning.kernel.LIMITS`, (n, 9)
    ratios: Array = field(init=False)
    bound_time_s: float = field(init=False)
    #: each leg's reference table (rows ``t, s, ṡ, s̈``; :func:`profile_of`)
    reference_rows: list[Array] = field(init=False, repr=False)
    _ceilings: dict[str, Array] | None = field(init=False, default=None, repr=False)

    def __post_init__(self) -> None:
        parts: dict[str, list[Array]] = {k: [] for k in ("d", "s", "t", "v", "a", "j", "r")}
        t0, bound = 0.0, 0.0
        L = limit_values(self.criteria)
        self.reference_rows = []
        for n, leg in enumerate(self.legs):
            if n:
                t0 += self.trip.dwell_s
            table, t, v, a, j = leg_motion(leg, self.criteria)
            table[:, 0] += t0
            self.reference_rows.append(table)
            parts["d"].append(leg.d_m)
            parts["s"].append(leg.s_m)
            parts["t"].append(t0 + t)
            parts["v"].append(v)
            parts["a"].append(a)
            parts["j"].append(j)
            parts["r"].append(kernel.ratios(leg.C, L, v * v, a, j))
            t0 += float(t[-1])
            bound += float(kinematics(leg.x_bound, leg.h)[0][-1])
        self.d_m, self.s_m, self.t_s = (np.concatenate(parts[k]) for k in "dst")
        self.v_mps, self.a_mps2, self.jerk_mps3 = (np.concatenate(parts[k]) for k in "vaj")
        self.ratios = np.concatenate(parts["r"])
        self.bound_time_s = bound + self.trip.dwell_s * (len(self.legs) - 1)

    @property
    def trip_time_s(self) -> float:
        return float(self.t_s[-1])

    @property
    def binding(self) -> list[str]:
        """The limit that holds each station (``""`` where none is within 3 % of its own)."""
        names = np.array(kernel.LIMITS)
        worst = np.argmax(self.ratios, axis=1)
        held = self.ratios[np.arange(len(worst)), worst] >= BINDING_RATIO
        out: list[str] = np.where(held, names[worst], "").tolist()
        return out

    def worst(self) -> dict[str, float]:
        """The largest value / limit of each limit over the trip."""
        return {k: float(np.max(self.ratios[:, i])) for i, k in enumerate(kernel.LIMITS)}

    def binding_stretches(self) -> list[dict[str, Any]]:
        """Where the speed is held below line speed, which limit holds it, stretch by stretch
        (a stretch shorter than :data:`MIN_STRETCH_M` joins the one before it)."""
        line = self.criteria.line_speed_mps
        names = self.binding
        runs: list[list[Any]] = []  # [first, last, limit]
        for i, name in enumerate(names):
            if not name or name == "line_speed" or self.v_mps[i] >= line * (1 - 1e-3):
                continue
            last = runs[-1] if runs else None
            if last is not None and last[1] == i - 1 and not self._leg_break(i):
                if last[2] == name or self.d_m[i] - self.d_m[last[0]] < MIN_STRETCH_M:
                    last[1] = i
                    continue
            runs.append([i, i, name])
        merged: list[list[Any]] = []
        for run in runs:
            prev = merged[-1] if merged else None
            joined = prev is not None and prev[1] == run[0] - 1 and not self._leg_break(run[0])
            if (
                prev is not None
                and joined
                and (prev[2] == run[2] or self.d_m[run[1]] - self.d_m[run[0]] < MIN_STRETCH_M)
            ):
                prev[1] = run[1]
            else:
                merged.append(run)
        return [
            {
                "from_s_m": float(self.s_m[a]),
                "to_s_m": float(self.s_m[b]),
                "from_trip_m": float(self.d_m[a]),
                "to_trip_m": float(self.d_m[b]),
                "limit": name,
                "speed_mps": float(np.min(self.v_mps[a : b + 1])),
            }
            for a, b, name in merged
        ]

    def _leg_break(self, i: int) -> bool:
        return 0 < i < len(self.d_m) and self.d_m[i] <= self.d_m[i - 1]

    def losses(self) -> list[dict[str, Any]]:
        """The time each slow stretch costs against riding it at line speed.

        A slow stretch is a run of stations below line speed; its time lost is
        ``∫ (1/v − 1/v_line) ds`` over it, and its limits are those that bind in it, the
        one holding it longest first. Stretches leaving or reaching a rest include the
        time to start or stop.
        """
        line = self.criteria.line_speed_mps
        names = self.binding
        slow = self.v_mps < line * (1 - 1e-3)
        out = []
        i, n = 0, len(slow)
        while i < n:
            if not slow[i]:
                i += 1
                continue
            k = i
            while k + 1 < n and slow[k + 1] and not self._leg_break(k + 1):
                k += 1
            seg = slice(i, k + 1)
            dt = float(self.t_s[k] - self.t_s[i])
            lost = dt - float(self.d_m[k] - self.d_m[i]) / line
            counts: dict[str, int] = {}
            for name in names[seg]:
                if name and name != "line_speed":
                    counts[name] = counts.get(name, 0) + 1
            out.append(
                {
                    "from_s_m": float(self.s_m[i]),
                    "to_s_m": float(self.s_m[k]),
                    "time_lost_s": lost,
                    "min_speed_mps": float(np.min(self.v_mps[seg])),
                    "limits": sorted(counts, key=lambda c: -counts[c]),
                }
            )
            i = k + 1
        return out

    def single_speed(self) -> dict[str, float]:
        """The thesis-style ride for the same limits: one cruise speed, the highest that keeps
        every limit everywhere on the trip at constant speed, reached and left by the
        cosine ramps of docs/model.md (peak acceleration within ``max_accel``/``max_decel``,
        peak jerk ``π a / T`` within ``max_jerk``); its trip time."""
        c = self.criteria
        L = limit_values(c)
        x = min(
            kernel.lowest_ceiling(leg.C, L, CEILING_SCAN, CEILING_ITERATIONS) for leg in self.legs
        )
        v = float(np.sqrt(x))  # the lowest of every ceiling(), without computing them all
        a = min(c.max_accel_mps2, c.max_decel_mps2, math.sqrt(2.0 * c.max_jerk_mps3 * v / math.pi))
        ramp = 2.0 * v / a
        time = 0.0
        for leg in self.legs:
            D = float(leg.d_m[-1] - leg.d_m[0])
            time += D / v + ramp if D >= v * ramp else 2.0 * math.sqrt(2.0 * D / a)
        time += self.trip.dwell_s * (len(self.legs) - 1)
        return {"speed_mps": v, "max_accel_mps2": a, "trip_time_s": time}

    def ceilings(self) -> dict[str, Array]:
        """Each limit's own speed ceiling at constant speed, m/s, at every station."""
        if self._ceilings is None:
            L = limit_values(self.criteria)
            self._ceilings = {
                name: np.sqrt(
                    np.concatenate(
                        [
                            kernel.ceiling(leg.C, L, k, CEILING_SCAN, CEILING_ITERATIONS)
                            for leg in self.legs
                        ]
                    )
                )
                for k, name in enumerate(kernel.CEILINGS)
            }
        return self._ceilings

    def as_dict(self) -> dict[str, Any]:
        """The ``plan --json`` object (docs/formats.md)."""
        single = self.single_speed()
        return {
            "guideway": self.guideway.name,
            "from_s_m": self.trip.from_s_m,
            "distance_m": self.trip.distance_m,
            "stops_trip_m": list(self.trip.stops_m),
            "dwell_s": self.trip.dwell_s,
            "trip_time_s": self.trip_time_s,
            "jerk_free_time_s": self.bound_time_s,
            "jerk_cost_pct": 100.0 * (self.trip_time_s / self.bound_time_s - 1.0),
            "single_speed": single,
            "speedup_pct": 100.0 * (single["trip_time_s"] / self.trip_time_s - 1.0),
            "max_speed_mps": float(np.max(self.v_mps)),
            "binding": self.binding_stretches(),
            "losses": self.losses(),
            "worst_ratio": self.worst(),
            "limits": {
                k: getattr(self.criteria, k) for k in vars(self.criteria) if k != "design_speed_mps"
            },
        }


def kinematics(x: Array, h: float) -> tuple[Array, Array, Array, Array]:
    """Time, speed, acceleration and jerk at the stations of a leg from ``x = v²`` on a grid
    of step ``h`` (constant acceleration between stations; central differences)."""
    x = np.maximum(x, 0.0)
    v = np.sqrt(x)
    dt = 2.0 * h / np.maximum(v[1:] + v[:-1], 1e-300)
    t = np.concatenate([[0.0], np.cumsum(dt)])
    a_mid = np.diff(x) / (2.0 * h)  # between stations
    a = np.empty_like(x)
    a[1:-1] = 0.5 * (a_mid[1:] + a_mid[:-1])
    a[0], a[-1] = a_mid[0], a_mid[-1]
    j = np.zeros_like(x)
    j[1:-1] = v[1:-1] * np.diff(a_mid) / h
    return t, v, a, j


def plan_trip(
    guideway: Guideway,
    trip: Trip,
    criteria: Criteria | None = None,
    step_m: float | None = None,
) -> Plan:
    """The minimum-time plan of ``trip`` on ``guideway`` within ``criteria`` (default: the
    guideway's own ``[criteria]``)."""
    own = guideway.criteria if isinstance(guideway.criteria, Criteria) else Criteria()
    c = criteria or own
    L = limit_values(c)
    ends = [0.0, *trip.stops_m, trip.distance_m]
    legs = []
    for a, b in itertools.pairwise(ends):
        legs.append(_plan_leg(guideway, trip.from_s_m, a, b, L, step_m))
    return Plan(guideway, trip, c, legs)


def leg_stations(
    guideway: Guideway, start_s: float, d0: float, d1: float, step_m: float | None = None
) -> tuple[Array, Array, Array]:
    """A leg's grid: distances along the trip, guideway stations, and ``C`` there."""
    length = d1 - d0
    step = step_m or max(STEP_M, length / MAX_STATIONS)
    n = max(math.ceil(length / step), 8)
    d = np.linspace(d0, d1, n + 1)
    s = start_s + d
    if guideway.closed:
        s = np.mod(s, guideway.length_m)
    else:
        s = np.clip(s, 0.0, guideway.length_m)
    return d, s, kernel.station_rows(guideway.evaluate(s))


def jerk_free_bound(C: Array, L: Array, h: float) -> tuple[Array, Array]:
    """A leg's ceiling (at rest at both ends) and its jerk-free minimum-time ``x = v²``."""
    x_max = kernel.ceiling(C, L, -1, CEILING_SCAN, CEILING_ITERATIONS)
    x_max[0] = x_max[-1] = 0.0
    return x_max, kernel.forward_backward(C, L, x_max, h)


def _plan_leg(
    guideway: Guideway, start_s: float, d0: float, d1: float, L: Array, step_m: float | None
) -> Leg:
    return plan_leg(*leg_stations(guideway, start_s, d0, d1, step_m), L)


def plan_leg(d: Array, s: Array, C: Array, L: Array) -> Leg:
    """The jerk-limited minimum-time leg from rest to rest over stations ``d`` (a uniform
    grid of distances; ``s`` what they are called, ``C`` the track there: any run of
    track, one guideway's or a route's across a network's links)."""
    x_max, bound = jerk_free_bound(C, L, float(d[1] - d[0]))
    leg = Leg(d, s, C, x_max, bound, bound.copy())
    _limit_jerk(leg, L)
    return leg


def _limit_jerk(leg: Leg, L: Array) -> None:
    """Sequential linear programmes from the jerk-free bound (module docstring)."""
    C, h, n = leg.C, leg.h, len(leg.x)
    tighten = np.ones(n)
    x_bar = leg.x_bound.copy()
    best_time = float(kinematics(x_bar, h)[0][-1])
    best = None
    envelope = rest_envelope(leg, L)
    for _ in range(MAX_PROGRAMMES):
        lp = _programme(C, L, h, x_bar, tighten)
        upper = np.minimum(np.minimum(leg.x_max, x_bar), envelope)
        if best is not None and np.array_equal(upper, x_bar) and lp.keeps(x_bar):
            # its bounds are x̄ and its weights positive: x̄ itself is its optimum. Only for
            # an iterate already checked exactly against every limit, never the jerk-free
            # bound: a row is kept to a tolerance, and the bound is no plan until checked
            x = x_bar
        else:
            solved = lp.solve(upper, np.maximum(x_bar, SLOW_X) ** -1.5)
            leg.programmes += 1
            if solved is None:
                break
            x = np.clip(solved, 0.0, upper)
        t, _v, a, j = kinematics(x, h)
        r = kernel.ratios(C, L, x, a, j)
        over = r[:, 5] > 1.0 + 1e-9
        if np.any(over):  # the linearised roll rate let a station through: tighten it
            tighten[over] *= 0.995 / r[over, 5]
            continue
        if np.max(r) > 1.0 + 1e-6:  # only where the limits are out of its numerical range
            worst = kernel.LIMITS[int(np.argmax(np.max(r, axis=0)))]
            raise InputError(
                f"the planner cannot keep the limits this small ({worst} {np.max(r):.6g} "
                "times its limit after the last programme): raise them",
                key=_CRITERION[worst],
            )
        time = float(t[-1])
        improved = best is None or time < best_time * (1 - TIME_TOLERANCE)
        if best is None or time <= best_time:
            best, best_time = x, time
        if not improved:
            break
        x_bar = x
    if best is None and lp.status not in _INFEASIBLE:
        raise InputError(
            f"HiGHS stopped on this leg's jerk-limited programme without an optimum ({lp.status})",
            key="max_jerk_mps3",
        )
    if best is None:
        raise InputError(
            "no jerk-limited profile within the limits on this leg (the limits leave no room "
            "to start or stop: raise max_jerk_mps3 or the acceleration limits)",
            key="max_jerk_mps3",
        )
    leg.x = best


#: the ``[criteria]`` key of each of :data:`~atn_viz.planning.kernel.LIMITS`
_CRITERION = {
    "line_speed": "line_speed_mps",
    "tilt": "max_tilt_deg",
    "lateral_accel": "max_lateral_accel_mps2",
    "vertical_accel": "max_vertical_accel_mps2",
    "lateral_jerk": "max_lateral_jerk_mps3",
    "roll_rate": "max_roll_rate_degps",
    "max_accel": "max_accel_mps2",
    "max_decel": "max_decel_mps2",
    "max_jerk": "max_jerk_mps3",
}


#: HiGHS's statuses of a programme with no solution (others: it stopped short of one)
_INFEASIBLE = ("", "Infeasible", "Primal infeasible or unbounded")
#: the objective's weights ``x̄^{-3/2}`` are taken at no less than this ``x`` (0.5 m/s)²
SLOW_X = 0.5**2
#: how far a row may be off for an ``x`` to keep it, as a fraction of the row's own limit
#: (:func:`_programme` divides each row by it): HiGHS's primal feasibility tolerance
FEASIBILITY = 1e-7


@dataclass
class Programme:
    """One linear programme's rows ``lower ≤ A x ≤ upper`` (``A`` row by row: row ``r`` holds
    ``value[start[r]:start[r+1]]`` in columns ``index[…]``); the bounds ``0 ≤ x ≤ x_up``
    and the weights are given at :meth:`solve`."""

    n: int
    start: NDArray[np.int32]
    index: NDArray[np.int32]
    value: Array
    lower: Array
    upper: Array
    #: HiGHS's model status of the last :meth:`solve` ("" before one)
    status: str = ""

    def activity(self, x: Array) -> Array:
        """``A x``."""
        row = np.repeat(np.arange(len(self.lower)), np.diff(self.start))
        ax = np.bincount(row, self.value * x[self.index], minlength=len(self.lower))
        return np.asarray(ax, dtype=np.float64)

    def keeps(self, x: Array) -> bool:
        """Whether ``x`` keeps every row (to the solver's feasibility tolerance)."""
        ax = self.activity(x)
        tol = FEASIBILITY
        return bool(np.all(ax <= self.upper + tol) and np.all(ax >= self.lower - tol))

    def solve(self, x_up: Array, weight: Array) -> Array | None:
        """The ``x`` in ``0 ≤ x ≤ x_up`` within the rows maximising ``Σ weight x`` (HiGHS's
        dual simplex, as SciPy's ``linprog(method="highs")`` runs it but without presolve and
        without importing ``scipy.optimize``: 0.6 s of a command's start), or ``None`` if
        the solver finds none."""
        import highspy

        solver = highspy.Highs()
        solver.setOptionValue("output_flag", False)
        # without presolve: it removes little from these banded rows and took about a third
        # of the solve
        solver.setOptionValue("presolve", "off")
        # the model from arrays, as they are (a HighsLp's fields copy them element by element:
        # 24 ms for the 25 km line's 12,000 columns and 45,000 rows); all columns continuous
        solver.passModel(
            self.n,
            len(self.lower),
            len(self.value),
            int(highspy.MatrixFormat.kRowwise),
            int(highspy.ObjSense.kMinimize),
            0.0,
            -weight,
            np.zeros(self.n),
            x_up,
            self.lower,
            self.upper,
            self.start,
            self.index,
            self.value,
            np.zeros(self.n, dtype=np.int32),
        )
        solver.run()
        status = solver.getModelStatus()
        self.status = solver.modelStatusToString(status)
        if status != highspy.HighsModelStatus.kOptimal:
            return None
        return np.asarray(solver.getSolution().col_value, dtype=float)


def _programme(C: Array, L: Array, h: float, x_bar: Array, tighten: Array) -> Programme:
    """The rows of the programme linearised at ``x̄`` (docs/planning.md, "The method"), each
    two-sided, built a block of stations at a time."""
    n = len(x_bar)
    kz, dkz = C[:, 0], C[:, 2]
    jerk, lat_jerk, roll = L[8], L[3], L[4]
    v_bar = np.sqrt(np.maximum(x_bar, 0.0))
    inner = np.arange(1, n - 1)
    blocks: list[tuple[NDArray[np.intp], Array, Array, Array]] = []
    # acceleration between stations: −d ≤ (x_{i+1} − x_i) / 2h ≤ A
    i = np.arange(n - 1)
    ones = np.ones(n - 1)
    blocks.append(
        (
            np.column_stack([i, i + 1]),
            np.column_stack([-ones, ones]),
            np.full(n - 1, -2 * h * L[7]),
            np.full(n - 1, 2 * h * L[6]),
        )
    )
    # jerk v x''/2 at inner stations: |x''| ≤ 2 J / √x̄ (v ≤ √x̄)
    moving = inner[v_bar[inner] > 0]
    lim = 2.0 * jerk * h * h / v_bar[moving]
    blocks.append(
        (
            np.column_stack([moving - 1, moving, moving + 1]),
            np.broadcast_to(np.array([1.0, -2.0, 1.0]), (len(moving), 3)),
            -lim,
            lim,
        )
    )
    # lateral jerk v |x dk_z + x' k_z| ≤ J_lat  (x' central): |…| ≤ J_lat / √x̄
    curved = moving[(np.abs(kz[moving]) + np.abs(dkz[moving])) > 0]
    lim = lat_jerk / v_bar[curved]
    blocks.append(
        (
            np.column_stack([curved, curved + 1, curved - 1]),
            np.column_stack([dkz[curved], kz[curved] / (2 * h), -kz[curved] / (2 * h)]),
            -lim,
            lim,
        )
    )
    # roll rate v |A(x) + B x'| ≤ ω |f|², linearised at x̄: A(x̄) + A'(x̄)(x − x̄) + B x'
    A, dA, B, f2 = kernel.roll_linear(C, L, x_bar)
    tilted = moving[(np.abs(A[moving]) + np.abs(B[moving])) > 1e-15]
    lim = roll * f2[tilted] * tighten[tilted] / v_bar[tilted]
    offset = A[tilted] - dA[tilted] * x_bar[tilted]
    blocks.append(
        (
            np.column_stack([tilted, tilted + 1, tilted - 1]),
            np.column_stack([dA[tilted], B[tilted] / (2 * h), -B[tilted] / (2 * h)]),
            -lim - offset,
            lim - offset,
        )
    )
    # every row divided by its half-width, so that the solver's feasibility tolerance
    # (absolute, FEASIBILITY) is that fraction of the row's own limit: a row's bound can be
    # far below 1e-7 (2 J h² / √x̄ with a small jerk limit)
    lower = np.concatenate([lo for _, _, lo, _ in blocks])
    upper = np.concatenate([hi for _, _, _, hi in blocks])
    half = 0.5 * (upper - lower)
    scale = 1.0 / np.where(half > 0.0, half, 1.0)
    width = np.concatenate([np.full(len(lo), c.shape[1]) for c, _, lo, _ in blocks])
    cols = np.concatenate([c.ravel() for c, _, _, _ in blocks])
    vals = np.concatenate([v.ravel() for _, v, _, _ in blocks]) * np.repeat(scale, width)
    kept = vals != 0.0  # an explicit zero is no coefficient
    counts = np.add.reduceat(kept, np.concatenate([[0], np.cumsum(width)[:-1]]))
    return Programme(
        n,
        np.concatenate([[0], np.cumsum(counts)]).astype(np.int32),
        cols[kept].astype(np.int32),
        vals[kept],
        lower * scale,
        upper * scale,
    )


def rest_envelope(leg: Leg, L: Array) -> Array:
    """The fastest ``x`` a jerk-limited start or stop allows at each station.

    From rest with zero acceleration at jerk ``J`` up to acceleration ``A`` (``max_accel``
    leaving, ``max_decel`` arriving): ``v = J τ²/2`` after ``d = J τ³/6`` while ``τ ≤ A/J``,
    so ``x = (J²/4)(6d/J)^{4/3}``; then ``x = v₁² + 2A (d − d₁)`` from
    ``v₁ = A²/2J, d₁ = A³/6J²``. ``d`` is the distance to the rest.
    """
    J = L[8]
    out = np.full(len(leg.d_m), np.inf)
    for d, A in ((leg.d_m - leg.d_m[0], L[6]), (leg.d_m[-1] - leg.d_m, L[7])):
        d = np.maximum(d, 0.0)
        d1, v1 = A**3 / (6.0 * J * J), A * A / (2.0 * J)
        x = np.where(
            d <= d1, 0.25 * J * J * (6.0 * d / J) ** (4.0 / 3.0), v1 * v1 + 2.0 * A * (d - d1)
        )
        out = np.minimum(out, x)
    return out


def profile_of(plan: Plan) -> PlannedProfile:
    """The controller's reference for riding ``plan`` (``[profile] kind = "planned"``): its
    table by time.

    On the grid a leg leaves and reaches rest within one step at full acceleration, so a
    ride would jerk there; the reference replaces the first and last :data:`SPLICE_M` of
    each leg by the time-optimal jerk-limited motion from rest to the plan's state there and
    from it to rest (Ruckig), exact in position, speed and acceleration at both ends.
    """
    table = np.concatenate(plan.reference_rows)
    return PlannedProfile(table, plan.trip.dwell_s, plan.trip, plan.criteria)


#: the stretch at each rest that the reference rides jerk-limited (Ruckig), m
SPLICE_M = 2.0
#: the time step of the spliced stretches, s
SPLICE_DT_S = 0.01
#: the longest jerk-limited motion sampled (at SPLICE_DT_S): a day; longer ones come from
#: limits too small for a vehicle (a line speed of 1e-6 m/s sampled 10^11 points)
MAX_MOTION_S = 86_400.0


def leg_motion(leg: Leg, c: Criteria) -> tuple[Array, Array, Array, Array, Array]:
    """One leg's reference rows, and time, speed, acceleration and jerk at its stations.

    Rows: Ruckig from rest, the plan's accelerations between stations (each at its
    interval's mid-time, linear in between), Ruckig to rest; speeds and positions are
    integrated from the accelerations, so that the rows agree exactly with
    :func:`~atn_viz.control.profile.table_reference`. Stations inside the two Ruckig
    stretches take their motion from it: the plan's times are those a jerk-limited start
    and stop really take.
    """
    t, v, a, j = kinematics(leg.x, leg.h)
    d = leg.d_m
    reach = min(SPLICE_M, 0.25 * float(d[-1] - d[0]))
    k = int(np.searchsorted(d, d[0] + reach))
    last = int(np.searchsorted(d, d[-1] - reach, side="right")) - 1
    start = None
    while start is None and k < last:  # at the edge of the reachable set Ruckig may refuse
        start = _jerk_limited((d[0], 0.0, 0.0), (d[k], v[k], a[k]), c)
        k += start is None
    for m in range(last, k, -1) if start is not None else ():
        assert start is not None
        shift = float(start[-1, 0]) - t[k]
        mid_t = 0.5 * (t[k:m] + t[k + 1 : m + 1]) + shift
        mid_a = np.diff(leg.x[k : m + 1]) / (2.0 * leg.h)
        times = np.concatenate([[start[-1, 0]], mid_t, [t[m] + shift]])
        accel = np.concatenate([[a[k]], mid_a, [a[m]]])
        s, vel = integrate_jerk_linear(times, accel, float(start[-1, 1]), float(start[-1, 2]))
        end = _jerk_limited((s[-1], vel[-1], accel[-1]), (d[-1], 0.0, 0.0), c)
        if end is None:
            continue
        end[:, 0] += float(times[-1])
        table = np.concatenate([start[:-1], np.column_stack([times, s, vel, accel]), end[1:]])
        t, v, a, j = t + shift, v.copy(), a.copy(), j.copy()
        for rows, sel in ((start, slice(0, k)), (end, slice(m + 1, len(d)))):
            _from_rows(rows, d[sel], t, v, a, j, sel)
        v[0] = v[-1] = 0.0
        return table, t, v, a, j
    # a leg too short to leave and reach rest on the plan: one jerk-limited motion
    whole = _jerk_limited((d[0], 0.0, 0.0), (d[-1], 0.0, 0.0), c)
    if whole is None:
        raise InputError(
            f"no jerk-limited motion over the {d[-1] - d[0]:.3g} m leg from {d[0]:.6g} m",
            key="max_jerk_mps3",
        )
    t, v, a, j = (np.empty(len(d)) for _ in range(4))
    _from_rows(whole, d, t, v, a, j, slice(None))
    v[0] = v[-1] = 0.0
    return whole, t, v, a, j


def _from_rows(rows: Array, ds: Array, t: Array, v: Array, a: Array, j: Array, sel: slice) -> None:
    """Time, speed, acceleration and jerk at distances ``ds`` (stations ``sel``) from a
    motion's rows ``t, s, ṡ, s̈``."""
    jerk = np.gradient(rows[:, 3], rows[:, 0]) if len(rows) > 2 else np.zeros(len(rows))
    t[sel] = np.interp(ds, rows[:, 1], rows[:, 0])
    v[sel] = np.interp(ds, rows[:, 1], rows[:, 2])
    a[sel] = np.interp(ds, rows[:, 1], rows[:, 3])
    j[sel] = np.interp(ds, rows[:, 1], jerk)


def integrate_jerk_linear(t: Array, a: Array, s0: float, v0: float) -> tuple[Array, Array]:
    """Position and speed at times ``t`` of an acceleration linear between them."""
    dt = np.diff(t)
    dv = dt * 0.5 * (a[:-1] + a[1:])
    v = np.concatenate([[v0], v0 + np.cumsum(dv)])
    ds = dt * v[:-1] + dt * dt * (a[:-1] / 3.0 + a[1:] / 6.0)
    return np.concatenate([[s0], s0 + np.cumsum(ds)]), v


def _jerk_limited(
    frm: tuple[float, float, float], to: tuple[float, float, float], c: Criteria
) -> Array | None:
    """Rows ``t, s, ṡ, s̈`` of the time-optimal jerk-limited forward motion between two
    states (``None`` if there is none)."""
    from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory

    inp = InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = ([float(x)] for x in frm)
    inp.target_position, inp.target_velocity, inp.target_acceleration = ([float(x)] for x in to)
    inp.max_velocity = [c.line_speed_mps]
    inp.min_velocity = [0.0]  # forward only (time-optimal alone may back up first)
    inp.max_acceleration = [max(c.max_accel_mps2, abs(frm[2]), abs(to[2]))]
    inp.min_acceleration = [-max(c.max_decel_mps2, abs(frm[2]), abs(to[2]))]
    inp.max_jerk = [c.max_jerk_mps3]
    trajectory = Trajectory(1)
    try:
        if Ruckig(1).calculate(inp, trajectory) not in (Result.Working, Result.Finished):
            return None
    except RuckigError:
        return None
    T = trajectory.duration
    if T > MAX_MOTION_S:
        raise InputError(
            f"a jerk-limited motion of {T:.3g} s over {to[0] - frm[0]:.6g} m, more than a day "
            "(MAX_MOTION_S): the speed, acceleration or jerk limits are too small",
            key="line_speed_mps",
        )
    times = np.linspace(0.0, T, max(math.ceil(T / SPLICE_DT_S), 1) + 1)
    out = np.empty((len(times), 4))
    for i, tau in enumerate(times):
        p, v, acc = trajectory.at_time(float(tau))
        out[i] = (tau, p[0], v[0], acc[0])
    return out
