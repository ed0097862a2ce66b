"""Columns under the beam: placed at spans within the limits and outside every zone that
forbids them (the fewest columns, then the most even spans), or given by station.

Spans are measured along the beam (3D arc length ``s``); docs/site.md ("Columns").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.site.zones import Zone

if TYPE_CHECKING:
    from atn_viz.geometry.guideway import Guideway
    from atn_viz.site.terrain import Terrain

Array = NDArray[np.float64]

BEAM_KINDS = ("simple", "continuous")
#: the placement looks for column stations on this grid along the beam
CANDIDATE_STEP_M = 0.5


@dataclass(frozen=True)
class ColumnSpec:
    """``[columns]``: span limits, the beam and the column footprint (metres; SI).

    ``stations_m`` are explicit ``[[column]] station_m`` (as the guideway counts stations);
    ``None`` lets :func:`place_columns` choose.
    """

    max_span_m: float = 30.0
    min_span_m: float = 10.0
    beam_depth_m: float = 1.0
    footprint_m: float = 1.2
    max_height_m: float = 30.0
    beam: str = "simple"
    #: the beam's bending stiffness E I (a steel box 1.0 m deep: 210 GPa × 0.01 m⁴)
    stiffness_Nm2: float = 2.1e9
    #: the beam's mass per metre (its self-weight is not in the vehicle's reactions)
    mass_kg_per_m: float = 600.0
    stations_m: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.min_span_m <= self.max_span_m:
            raise InputError(
                f"min_span_m {self.min_span_m:g} must be > 0 and ≤ max_span_m {self.max_span_m:g}",
                key="min_span_m",
            )
        if self.beam not in BEAM_KINDS:
            raise InputError(f"expected one of {BEAM_KINDS}, got {self.beam!r}", key="beam")


@dataclass(frozen=True)
class Column:
    """One column: where it stands and how tall it is (metres; x, y local)."""

    s_m: float
    station_m: float
    x_m: float
    y_m: float
    ground_m: float
    underside_m: float

    @property
    def height_m(self) -> float:
        """From the ground to the beam's underside."""
        return self.underside_m - self.ground_m

    def as_dict(self) -> dict[str, float]:
        return {
            "station_m": self.station_m,
            "x_m": self.x_m,
            "y_m": self.y_m,
            "ground_m": self.ground_m,
            "underside_m": self.underside_m,
            "height_m": self.height_m,
        }


def forbidden(
    zones: list[Zone] | tuple[Zone, ...], x_m: Array, y_m: Array, radius_m: float
) -> NDArray[np.intp]:
    """Index of the first zone forbidding a column of footprint radius ``radius_m`` at each
    point, ``-1`` where none does, shape (n,)."""
    out = np.full(np.shape(x_m), -1, dtype=np.intp)
    if not zones:
        return out
    import shapely

    x, y = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
    for k, zone in enumerate(zones):
        if zone.columns_allowed:
            continue
        x0, y0, x1, y1 = zone.polygon.bounds
        box = (x > x0 - radius_m) & (x < x1 + radius_m) & (y > y0 - radius_m) & (y < y1 + radius_m)
        idx = np.flatnonzero(box & (out < 0))
        if idx.size:
            d = shapely.distance(shapely.points(x[idx], y[idx]), zone.polygon)
            out[idx[d < radius_m]] = k
    return out


def station_to_s(guideway: Guideway, stations_m: Array) -> Array:
    """3D stations ``s`` of stations as the guideway counts them (``start_station_m`` +
    horizontal distance), by inverting the monotone map sampled every 0.25 m."""
    L = guideway.length_m
    s = np.append(np.arange(0.0, L, 0.25), L)
    return np.interp(stations_m, guideway.station_m(s), s)


def columns_at(
    guideway: Guideway, terrain: Terrain, s_m: Array, beam_depth_m: float
) -> list[Column]:
    """Columns at 3D stations ``s_m``: the ground under the beam's line and its underside."""
    s_m = np.asarray(s_m, dtype=float)
    if s_m.size == 0:
        return []
    frames = guideway.evaluate(s_m)
    x, y, z = frames.position_m.T
    ground = terrain.elevation_m(x, y)
    stations = guideway.station_m(s_m)
    return [
        Column(float(s), float(st), float(a), float(b), float(g), float(c - beam_depth_m))
        for s, st, a, b, g, c in zip(s_m, stations, x, y, ground, z, strict=True)
    ]


def place_columns(
    guideway: Guideway,
    spec: ColumnSpec,
    zones: list[Zone] | tuple[Zone, ...],
    terrain: Terrain,
    step_m: float = CANDIDATE_STEP_M,
) -> Array:
    """3D stations of the columns: ``spec.stations_m`` when given, else placed (on a grid
    of ``step_m``: the editor's drag looks coarser, the checks at :data:`CANDIDATE_STEP_M`).

    The placement looks at stations every :data:`CANDIDATE_STEP_M` where no zone forbids
    the column's footprint and the terrain has ground, and by dynamic programming takes the
    fewest columns whose spans lie in ``[min_span_m, max_span_m]``, then the smallest sum
    of squared differences from the even span ``L / ceil(L / max_span_m)``. An open
    guideway has a column at each end; a closed one starts from the allowed station nearest
    its start.

    Raises
    ------
    InputError
        No placement exists: names ``columns.max_span_m`` and the first station past which
        no allowed column can be reached.
    """
    if spec.stations_m is not None:
        return np.sort(station_to_s(guideway, np.asarray(spec.stations_m, dtype=float)))
    L = guideway.length_m
    count = max(2, math.floor(L / step_m) + 1)
    s = np.linspace(0.0, L, count)
    if guideway.closed:
        s = s[:-1]
    frames = guideway.evaluate(s)
    x, y = frames.position_m[:, 0], frames.position_m[:, 1]
    ok = (forbidden(zones, x, y, 0.5 * spec.footprint_m) < 0) & np.isfinite(
        terrain.elevation_m(x, y)
    )
    if guideway.closed:
        if not ok.any():
            raise InputError("no station of the loop may hold a column", key="columns")
        first = int(np.argmin(np.where(ok, np.minimum(s, L - s), np.inf)))
        order = np.concatenate([np.arange(first, len(s)), np.arange(0, first)])
        line = np.append(np.where(order >= first, s[order], s[order] + L), s[first] + L)
        allowed = np.append(ok[order], True)
        chosen = _shortest(line, allowed, spec, guideway)
        return np.sort(np.mod(chosen[:-1], L))
    for end, where in ((0, "start"), (len(s) - 1, "end")):
        if not ok[end]:
            raise InputError(
                f"the guideway's {where} lies in a zone that forbids columns (or off the terrain)",
                key="columns",
            )
    return _shortest(s, ok, spec, guideway)


def _shortest(
    line: Array, allowed: NDArray[np.bool_], spec: ColumnSpec, guideway: Guideway
) -> Array:
    """The cheapest chain of allowed stations from ``line[0]`` to ``line[-1]`` (evenly
    spaced): a span of ``d`` steps joins ``i − d`` to ``i``, ``d`` from the shortest span's
    steps to the longest's, so the stations of a block as long as the shortest span depend
    only on those before the block and are solved together."""
    total = line[-1] - line[0]
    target = total / max(1, math.ceil(total / spec.max_span_m - 1e-9))
    n = len(line)
    h = (line[-1] - line[0]) / max(1, n - 1)
    d_min = max(1, math.ceil((spec.min_span_m - 1e-9) / h))
    d_max = math.floor((spec.max_span_m + 1e-9) / h)
    big = 1e12
    cost = np.full(n, np.inf)
    previous = np.full(n, -1, dtype=np.intp)
    cost[0] = 0.0
    d = np.arange(d_min, d_max + 1)
    for i0 in range(1, n, d_min):
        i = np.arange(i0, min(n, i0 + d_min))
        j = i[:, None] - d[None, :]  # (block, spans)
        valid = j >= 0
        jj = np.where(valid, j, 0)
        c = np.where(valid, cost[jj] + big + (line[i][:, None] - line[jj] - target) ** 2, np.inf)
        k = np.argmin(c, axis=1)
        best = c[np.arange(len(i)), k]
        keep = allowed[i] & np.isfinite(best)
        cost[i[keep]] = best[keep]
        previous[i[keep]] = jj[np.arange(len(i)), k][keep]
    if not math.isfinite(cost[-1]):
        reached = line[np.isfinite(cost)]
        far = float(guideway.station_m(np.array([min(reached[-1], guideway.length_m)]))[0])
        raise InputError(
            f"no columns at spans of {spec.min_span_m:g}–{spec.max_span_m:g} m avoid the zones "
            f"past station {far:.1f} m (raise max_span_m or allow columns in a zone)",
            key="columns.max_span_m",
        )
    chain = [n - 1]
    while chain[-1] != 0:
        chain.append(int(previous[chain[-1]]))
    return line[np.array(chain[::-1])]
