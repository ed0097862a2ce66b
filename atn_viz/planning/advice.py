"""Design advice per curve: what each curve should be to stop costing time (docs/planning.md,
"Advice").

For each curve (a PI's spiral–arc–spiral, or an arc of a segment layout with the transitions
beside it) at speed ``V`` (line speed by default), on a level, unbanked curve:

- ``min_radius_m``: the tilt limit at the arc, ``atan(V²/gR) ≤ max_tilt``:
  ``R ≥ V² / (g tan q_max)`` (with the tilt within its limit the cabin's lateral force is
  zero, docs/geometry.md);
- ``min_spiral_m`` for the current radius: the longer of the lateral-jerk length
  ``L ≥ V³ max g' / (R j_max)`` and the roll-rate length
  ``L ≥ max_u V³ g'(u) cos² q(u) / (g R φ̇_max)``, ``q(u) = atan(V² g(u) / gR)``, for the
  spiral's shape ``κ = g(u/L)/R`` (``g' = 1`` for a clothoid, where the roll rate peaks where
  the spiral starts: ``v³/(gRφ̇)``; docs/geometry.md, "Transition shapes");
- ``time_cost_s``: how much faster the trip's jerk-free bound (docs/planning.md) would be
  with the curve straightened out;
- ``suggestion``: of lengthening the spirals to ``min_spiral_m``, or widening the radius to
  ``min_radius_m`` with spirals to match, the one change that saves most time (planned
  again, with the PI method laying it out: a change that does not fit says so).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from atn_viz.errors import InputError
from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.guideway import Guideway, analytic_layout
from atn_viz.geometry.horizontal import TRANSITION_SHAPES
from atn_viz.geometry.transitions import shape_jet
from atn_viz.planning.speed import (
    jerk_free_bound,
    kinematics,
    leg_stations,
    limit_values,
    trip_of,
)

#: PI spiral kinds and the transition shapes they lay
SHAPE_OF_KIND = {
    "clothoid": "linear",
    "bloss": "bloss",
    "cosine": "cosine",
    "sine": "sine",
    "helmert": "helmert",
}
#: a length or radius is rounded up to this (a designer's step), m
ROUND_M = 0.5
#: a wider radius is tried in steps of this factor, at most this many times
RADIUS_FACTOR, RADIUS_STEPS = 1.15, 10


@dataclass(frozen=True)
class Curve:
    """A curve of the guideway: where it lies and what it is."""

    pi: int | None  # the PI it is laid at (None: a segment layout's arc)
    segment: int | None  # its arc's segment (None: a PI layout)
    radius_m: float
    spiral_m: float  # the longer of its two transitions
    shape: str
    s0_m: float  # from the start of the entry transition
    s1_m: float  # to the end of the exit transition
    #: whether curvature jumps where it is entered or left (no transition there)
    jumps: bool = True


def curves_of(guideway: Guideway) -> list[Curve]:
    """Every curve, from the PI solution or from the segments."""
    layout = analytic_layout(guideway, "advice is per curve of a layout")
    h = layout.horizontal

    def s_at(u: float) -> float:
        return float(layout.profile.arc.s_of_p(np.array([u]))[0])

    out = []
    if guideway.kind == "pi":
        points = guideway.points or []
        for c in guideway.curves:
            if not math.isfinite(c.start_station_m) or c.radius_m <= 0:
                continue
            u0 = c.start_station_m
            u1 = u0 + 2 * c.spiral_m + c.arc_m
            kind = getattr(points[c.index], "spiral_kind", "clothoid") if points else "clothoid"
            out.append(
                Curve(
                    c.index, None, c.radius_m, c.spiral_m, SHAPE_OF_KIND[kind], s_at(u0), s_at(u1)
                )
            )
        return out
    segs = h.segments
    for i, seg in enumerate(segs):
        if seg.kind != "arc":
            continue
        a = b = i
        while a > 0 and segs[a - 1].kind in TRANSITION_SHAPES:
            a -= 1
        while b + 1 < len(segs) and segs[b + 1].kind in TRANSITION_SHAPES:
            b += 1
        spirals = [segs[k] for k in (*range(a, i), *range(i + 1, b + 1))]
        spiral = max((s.length_m for s in spirals), default=0.0)
        shape = TRANSITION_SHAPES[spirals[0].kind] if spirals else "linear"
        radius = 1.0 / abs(seg.start_curvature_1pm) if seg.start_curvature_1pm else math.inf
        u0, u1 = float(h.u0[a]), float(h.u0[b] + segs[b].length_m)
        before = segs[a - 1] if a > 0 else (segs[-1] if guideway.closed else None)
        after = segs[b + 1] if b + 1 < len(segs) else (segs[0] if guideway.closed else None)
        jumps = any(
            n is not None and not math.isclose(k_n, k_c, abs_tol=1e-12)
            for n, k_n, k_c in (
                (before, before.end_curvature_1pm if before else 0.0, segs[a].start_curvature_1pm),
                (after, after.start_curvature_1pm if after else 0.0, segs[b].end_curvature_1pm),
            )
        )
        out.append(Curve(None, i, radius, spiral, shape, s_at(u0), s_at(u1), jumps))
    return out


def min_radius_m(speed: float, c: Criteria) -> float:
    """The tightest arc the cabin passes at ``speed`` within the tilt limit."""
    return speed * speed / (c.gravity_mps2 * math.tan(math.radians(c.max_tilt_deg)))


def min_spiral_m(speed: float, radius: float, shape: str, c: Criteria) -> tuple[float, str]:
    """The shortest transition into ``radius`` at ``speed``, and the limit that sets it."""
    u = np.linspace(0.0, 1.0, 2001)
    g, dg, _, _ = shape_jet(shape, u)
    g_acc = c.gravity_mps2
    jerk = speed**3 * float(np.max(dg)) / (radius * c.max_lateral_jerk_mps3)
    q = np.arctan(speed * speed * g / (g_acc * radius))
    roll = float(np.max(speed**3 * dg * np.cos(q) ** 2)) / (
        g_acc * radius * math.radians(c.max_roll_rate_degps)
    )
    return (jerk, "lateral_jerk") if jerk >= roll else (roll, "roll_rate")


def _bound_time(
    guideway: Guideway, c: Criteria, straighten: tuple[float, float] | None = None
) -> float:
    """The jerk-free bound of the whole trip (optionally with one stretch straightened)."""
    trip = trip_of(guideway)
    L = limit_values(c)
    d, s, C = leg_stations(guideway, trip.from_s_m, 0.0, trip.distance_m)
    if straighten is not None:
        a, b = straighten
        inside = (s >= a) & (s <= b)
        C = C.copy()
        C[inside, 0:4] = 0.0
    h = float(d[1] - d[0])
    return float(kinematics(jerk_free_bound(C, L, h)[1], h)[0][-1])


def _round_up(x: float) -> float:
    return math.ceil(x / ROUND_M - 1e-9) * ROUND_M


def advise(
    guideway: Guideway, document: dict[str, Any] | None = None, speed: float | None = None
) -> dict[str, Any]:
    """The ``advise --json`` object (docs/formats.md). ``document`` is the guideway's file
    as a dictionary: with it, a PI layout's suggestions are laid out and timed."""
    c = guideway.criteria if isinstance(guideway.criteria, Criteria) else Criteria()
    V = float(speed if speed is not None else c.line_speed_mps)
    base = _bound_time(guideway, c)
    rows = []
    for curve in curves_of(guideway):
        r_min = min_radius_m(V, c)
        l_min, spiral_limit = min_spiral_m(V, curve.radius_m, curve.shape, c)
        needs = {
            "tilt": r_min / curve.radius_m,
            spiral_limit: l_min / curve.spiral_m
            if curve.spiral_m > 0
            else (math.inf if curve.jumps else 0.0),
        }
        binding = max(needs, key=lambda k: needs[k])
        margin = 5.0  # the approach and recovery either side are the curve's too
        cost = base - _bound_time(guideway, c, (curve.s0_m - margin, curve.s1_m + margin))
        row: dict[str, Any] = {
            "pi": curve.pi,
            "segment": curve.segment,
            "radius_m": curve.radius_m,
            "spiral_m": curve.spiral_m,
            "shape": curve.shape,
            "from_s_m": curve.s0_m,
            "to_s_m": curve.s1_m,
            "min_radius_m": r_min,
            "min_spiral_m": l_min,
            "binding": binding if needs[binding] > 1.0 else "none",
            "time_cost_s": max(cost, 0.0),
            "suggestion": None,
        }
        if curve.pi is not None and document is not None and needs[binding] > 1.0:
            row["suggestion"] = _best_change(guideway, document, curve, V, c, base)
        rows.append(row)
    return {"guideway": guideway.name, "speed_mps": V, "trip_bound_s": base, "curves": rows}


def _best_change(
    guideway: Guideway, document: dict[str, Any], curve: Curve, V: float, c: Criteria, base: float
) -> dict[str, Any]:
    """Of the changes that let the curve pass at ``V``, the one that saves most time."""
    from atn_viz.io.guideway_file import guideway_from_dict

    assert curve.pi is not None

    def spiral_for(radius: float) -> float:
        need = _round_up(min_spiral_m(V, radius, curve.shape, c)[0])
        return max(need, curve.spiral_m)

    def tried(change: dict[str, float]) -> dict[str, Any]:
        doc = copy.deepcopy(document)
        doc["pi"][curve.pi].update(change)
        try:
            changed = guideway_from_dict(doc, guideway.source, None, frozenset())
        except InputError as exc:
            return {"pi": curve.pi, **change, "saves_s": 0.0, "fits": False, "why_not": exc.message}
        return {"pi": curve.pi, **change, "saves_s": base - _bound_time(changed, c), "fits": True}

    # the spirals alone; else the radius too, widened until spirals long enough fit the turn
    radius = max(curve.radius_m, _round_up(min_radius_m(V, c)))
    options = [tried({"radius_m": curve.radius_m, "spiral_m": spiral_for(curve.radius_m)})]
    for k in range(RADIUS_STEPS + 1):
        r = _round_up(radius * RADIUS_FACTOR**k) if k else radius
        if r == curve.radius_m and k == 0:
            continue
        option = tried({"radius_m": r, "spiral_m": spiral_for(r)})
        options.append(option)
        if option["fits"]:
            break
    fitting = [o for o in options if o["fits"]]
    best = max(fitting, key=lambda o: o["saves_s"]) if fitting else options[0]
    assert best is not None
    return best


def format_advice(out: dict[str, Any]) -> str:
    """What ``atn-viz advise`` prints: a line per curve, its fix below it."""
    lines = [
        f"{out['guideway']}: curves at {out['speed_mps']:.2f} m/s "
        f"(jerk-free trip {out['trip_bound_s']:.2f} s)",
        f"{'curve':>10} {'R [m]':>8} {'Ls [m]':>7} {'R min':>7} {'Ls min':>7} "
        f"{'cost [s]':>8}  binding",
    ]
    for c in out["curves"]:
        name = f"pi[{c['pi']}]" if c["pi"] is not None else f"seg[{c['segment']}]"
        lines.append(
            f"{name:>10} {c['radius_m']:8.1f} {c['spiral_m']:7.1f} {c['min_radius_m']:7.1f} "
            f"{c['min_spiral_m']:7.1f} {c['time_cost_s']:8.2f}  {c['binding']}"
        )
        s = c["suggestion"]
        if s is not None and s["fits"]:
            lines.append(
                f"{'':>10} → radius_m = {s['radius_m']:g}, spiral_m = {s['spiral_m']:g} "
                f"saves {s['saves_s']:.2f} s"
            )
        elif s is not None:
            lines.append(f"{'':>10} → no change fits: {s.get('why_not', '')}")
    return "\n".join(lines)
