"""The site's checks of ``atn-viz validate``: spans, column heights, columns in zones, the
envelope's clearance above the ground and each zone, and its plan distance to buildings.

Sampled every 0.25 m (and at every joint) like the geometry's checks (docs/site.md, "Checks").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from atn_viz import tolerances as tol
from atn_viz.errors import InputError
from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.guideway import Guideway
from atn_viz.geometry.validation import Check, sample_stations
from atn_viz.site.columns import (
    CANDIDATE_STEP_M,
    Column,
    columns_at,
    forbidden,
    place_columns,
)
from atn_viz.site.envelope import Envelope, envelope
from atn_viz.site.model import Site

Array = NDArray[np.float64]

SITE_CHECKS = (
    "span",
    "column_height",
    "column_zone",
    "ground_clearance",
    "zone_clearance",
    "building_clearance",
)


@dataclass(frozen=True)
class ZoneCrossing:
    """A stretch where the envelope is over a zone, with its least clearance."""

    zone: int
    first_s_m: float
    last_s_m: float
    clearance_m: float
    at_s_m: float


@dataclass(frozen=True)
class SiteReport:
    """What :func:`check_site` found; ``clearance_m[i]`` is the envelope's least height above
    the terrain at ``envelope.s_m[i]``, ``ground_m`` the terrain under the beam's line."""

    checks: list[Check]
    columns: list[Column]
    envelope: Envelope
    clearance_m: Array
    ground_m: Array
    crossings: list[ZoneCrossing]


def site_of(guideway: Guideway) -> Site | None:
    site = getattr(guideway, "site", None)
    assert site is None or isinstance(site, Site)
    return site


def check_site(guideway: Guideway, site: Site, step_m: float = tol.VALIDATION_STEP_M) -> SiteReport:
    """Run the site's checks on ``guideway`` (docs/site.md, "Checks")."""
    crit = guideway.criteria if isinstance(guideway.criteria, Criteria) else Criteria()
    s = sample_stations(guideway, step_m)
    frames = guideway.evaluate(s)
    spec = site.columns
    env = envelope(frames, site.cabin, spec.beam_depth_m, crit)
    low = env.low_m
    ground_low = site.terrain.elevation_m(low[:, :, 0], low[:, :, 1])  # (n, 8)
    height = low[:, :, 2] - ground_low
    clearance = np.min(height, axis=1)
    ground = site.terrain.elevation_m(frames.position_m[:, 0], frames.position_m[:, 1])
    _check_coverage(guideway, site, s, frames.position_m, ground)
    try:
        grid = max(CANDIDATE_STEP_M, step_m)  # a drag's coarser step places coarser
        column_s = place_columns(guideway, spec, site.zones, site.terrain, grid)
    except InputError as exc:
        raise exc.located(guideway.source) from None
    columns = columns_at(guideway, site.terrain, column_s, spec.beam_depth_m)
    crossings, zone_check = _zone_clearance(site, env, height, s)
    checks = [
        _span_check(guideway, column_s, spec.min_span_m, spec.max_span_m),
        _height_check(columns, spec.max_height_m),
        _column_zone_check(site, columns),
        _minimum_check(
            "ground_clearance", clearance, s, site.ground_clearance_m, "m above the terrain"
        ),
        zone_check,
        _building_check(site, env, s),
    ]
    return SiteReport(checks, columns, env, clearance, ground, crossings)


def _check_coverage(guideway: Guideway, site: Site, s: Array, xyz: Array, ground: Array) -> None:
    """The terrain must have ground under the route's line at every sampled station: else
    bad input naming ``site.terrain`` and the first station missed (ground missing under a
    swung corner beside the line fails ``ground_clearance`` instead)."""
    missing = ~np.isfinite(ground)
    if missing.any():
        i = int(np.argmax(missing))
        station = float(guideway.station_m(s[i : i + 1])[0])
        raise InputError(
            f"{site.terrain.label} does not cover the route: no ground at station "
            f"{station:.2f} m (x {xyz[i, 0]:.1f}, y {xyz[i, 1]:.1f} m local)",
            guideway.source,
            "site.terrain",
        )


def runs(mask: NDArray[np.bool_], s: Array) -> tuple[tuple[float, float], ...]:
    """Contiguous runs of ``mask`` as ``(first, last)`` stations."""
    if not mask.any():
        return ()
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return tuple((float(s[a]), float(s[b])) for a, b in zip(starts, ends, strict=True))


def _stretch_text(stretches: tuple[tuple[float, float], ...]) -> str:
    shown = ", ".join(f"s {a:.2f}–{b:.2f} m" for a, b in stretches[:4])
    return shown + (f" and {len(stretches) - 4} more" if len(stretches) > 4 else "")


def _minimum_check(name: str, values: Array, s: Array, limit: float, what: str) -> Check:
    """``values ≥ limit`` everywhere; the worst is the smallest (``NaN``: off the terrain)."""
    off = ~np.isfinite(values)
    if off.all():
        return Check(name, False, None, limit, None, "the envelope is nowhere over the terrain")
    i = int(np.nanargmin(values))
    bad = (values < limit) | off
    stretches = runs(bad, s)
    msg = ""
    if stretches:
        msg = f"below {limit:g} {what} on {len(stretches)} stretch(es): {_stretch_text(stretches)}"
        if off.any():
            msg += " (part of it off the terrain)"
    return Check(
        name, not bad.any(), float(values[i]), limit, float(s[i]), msg, stretches=stretches
    )


def _spans(guideway: Guideway, column_s: Array) -> tuple[Array, Array]:
    """Spans between neighbouring columns along the beam, and where each starts."""
    if guideway.closed and column_s.size:
        ends = np.append(column_s, column_s[0] + guideway.length_m)
    else:
        ends = column_s
    return np.diff(ends), ends[:-1]


def _span_check(guideway: Guideway, column_s: Array, lo: float, hi: float) -> Check:
    spans, starts = _spans(guideway, column_s)
    if spans.size == 0:
        return Check("span", False, None, hi, None, "fewer than two columns")
    bad = (spans > hi + 1e-9) | (spans < lo - 1e-9)
    i = int(np.argmax(spans))
    stretches = tuple(
        (float(a), float(a + b)) for a, b in zip(starts[bad], spans[bad], strict=True)
    )
    msg = f"{len(spans)} spans of {spans.min():.2f}–{spans.max():.2f} m (limits {lo:g}–{hi:g} m)"
    if bad.any():
        msg += f"; outside the limits: {_stretch_text(stretches)}"
    return Check(
        "span", not bad.any(), float(spans[i]), hi, float(starts[i]), msg, stretches=stretches
    )


def _height_check(columns: list[Column], limit: float) -> Check:
    if not columns:
        return Check("column_height", False, None, limit, None, "no columns")
    h = np.array([c.height_m for c in columns])
    s = np.array([c.s_m for c in columns])
    bad = ~(h > 0.0) | (h > limit)
    i = int(np.nanargmax(np.where(np.isfinite(h), h, -np.inf)))
    msg = f"{len(h)} columns of {np.nanmin(h):.2f}–{np.nanmax(h):.2f} m"
    if bad.any():
        msg += "; above the limit or not above the ground at s " + ", ".join(
            f"{x:.2f}" for x in s[bad][:6]
        )
    stretches = tuple((float(x), float(x)) for x in s[bad])
    return Check(
        "column_height", not bad.any(), float(h[i]), limit, float(s[i]), msg, stretches=stretches
    )


def _column_zone_check(site: Site, columns: list[Column]) -> Check:
    if not columns:
        return Check("column_zone", True, 0.0, 0.0, None)
    x = np.array([c.x_m for c in columns])
    y = np.array([c.y_m for c in columns])
    inside = forbidden(site.zones, x, y, 0.5 * site.columns.footprint_m)
    bad = np.flatnonzero(inside >= 0)
    if bad.size == 0:
        return Check("column_zone", True, 0.0, 0.0, None)
    first = columns[int(bad[0])]
    zone = site.zones[int(inside[bad[0]])]
    msg = (
        f"{bad.size} column(s) stand where a zone forbids them; the first at station "
        f"{first.station_m:.2f} m in {zone.kind} {zone.name!r}"
    )
    stretches = tuple((columns[int(k)].s_m, columns[int(k)].s_m) for k in bad)
    return Check("column_zone", False, float(bad.size), 0.0, first.s_m, msg, stretches=stretches)


def _zone_clearance(
    site: Site, env: Envelope, height: Array, s: Array
) -> tuple[list[ZoneCrossing], Check]:
    """Each non-building zone: the envelope's least height above the ground over it, at the
    stations where a bottom corner's lowest point lies in the zone."""
    import shapely

    crossings: list[ZoneCrossing] = []
    worst: tuple[float, float, float, int] | None = None  # margin, clearance, at, zone
    fails: list[tuple[float, float]] = []
    low = env.low_m
    for k, zone in enumerate(site.zones):
        if zone.kind == "building":
            continue
        xmin, ymin, xmax, ymax = zone.polygon.bounds
        near = np.flatnonzero(
            (low[:, :, 0].max(axis=1) >= xmin)
            & (low[:, :, 0].min(axis=1) <= xmax)
            & (low[:, :, 1].max(axis=1) >= ymin)
            & (low[:, :, 1].min(axis=1) <= ymax)
        )
        if near.size == 0:
            continue
        inside = shapely.contains_xy(zone.polygon, low[near, :, 0], low[near, :, 1])
        over = np.where(inside, height[near], np.inf).min(axis=1)
        mask = np.zeros(len(s), dtype=bool)
        mask[near] = inside.any(axis=1)
        clear = np.full(len(s), np.inf)
        clear[near] = over
        for a, b in runs(mask, s):
            part = (s >= a) & (s <= b)
            i = int(np.argmin(np.where(part, clear, np.inf)))
            crossings.append(ZoneCrossing(k, a, b, float(clear[i]), float(s[i])))
            margin = clear[i] - zone.clearance_m
            if worst is None or margin < worst[0]:
                worst = (margin, float(clear[i]), float(s[i]), k)
        fails += runs(mask & ~(clear >= zone.clearance_m), s)
    if worst is None:
        return crossings, Check(
            "zone_clearance", True, None, None, None, "the envelope crosses no zone"
        )
    margin, value, at, k = worst
    zone = site.zones[k]
    msg = f"least over {zone.kind} {zone.name!r} ({len(crossings)} crossing(s))"
    if fails:
        msg += f"; too low on {_stretch_text(tuple(sorted(fails)))}"
    return crossings, Check(
        "zone_clearance",
        not fails,
        value,
        zone.clearance_m,
        at,
        msg,
        stretches=tuple(sorted(fails)),
    )


def _building_check(site: Site, env: Envelope, s: Array) -> Check:
    """The plan distance from the envelope's corners to each building's footprint."""
    import shapely

    worst: tuple[float, float, float, int] | None = None
    fails: list[tuple[float, float]] = []
    plan = env.plan_m
    for k, zone in enumerate(site.zones):
        if zone.kind != "building":
            continue
        xmin, ymin, xmax, ymax = zone.polygon.bounds
        reach = zone.clearance_m + 1.0
        near = np.flatnonzero(
            (plan[:, :, 0].max(axis=1) >= xmin - reach)
            & (plan[:, :, 0].min(axis=1) <= xmax + reach)
            & (plan[:, :, 1].max(axis=1) >= ymin - reach)
            & (plan[:, :, 1].min(axis=1) <= ymax + reach)
        )
        distance = np.full(len(s), np.inf)
        if near.size:
            points = shapely.points(plan[near, :, 0], plan[near, :, 1])
            distance[near] = shapely.distance(points, zone.polygon).min(axis=1)
        if near.size == 0:  # far from every corner: the distance from the route's points
            points = shapely.points(plan[:, 0, 0], plan[:, 0, 1])
            distance = np.asarray(shapely.distance(points, zone.polygon), dtype=float)
        i = int(np.argmin(distance))
        margin = distance[i] - zone.clearance_m
        if worst is None or margin < worst[0]:
            worst = (margin, float(distance[i]), float(s[i]), k)
        fails += runs(distance < zone.clearance_m, s)
    if worst is None:
        return Check("building_clearance", True, None, None, None, "no building on the site")
    _, value, at, k = worst
    zone = site.zones[k]
    msg = f"nearest: {zone.name!r}"
    if fails:
        msg += f"; too close on {_stretch_text(tuple(sorted(fails)))}"
    return Check(
        "building_clearance",
        not fails,
        value,
        zone.clearance_m,
        at,
        msg,
        stretches=tuple(sorted(fails)),
    )
