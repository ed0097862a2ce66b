"""The profile sheet of a guideway on its site (``atn-viz profile --plot``, matplotlib): the
profile along the stations and the plan with the zones (docs/site.md, "The profile sheet").
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from atn_viz.geometry.guideway import Guideway
from atn_viz.site.checks import SiteReport
from atn_viz.site.model import Site

#: fill colour of each zone kind, on the plan and behind the profile's crossings
KIND_COLOURS = {
    "road": "#7f7f7f",
    "rail": "#8c564b",
    "water": "#1f77b4",
    "building": "#d62728",
    "keep_out": "#9467bd",
}
#: the plan's terrain is sampled on a grid of this many points a side
PLAN_GRID = 240


def _stretch_stations(guideway: Guideway, a: float, b: float) -> tuple[float, float]:
    st = guideway.station_m(np.array([a, b]))
    return float(st[0]), float(st[1])


def profile_sheet(guideway: Guideway, site: Site, report: SiteReport, path: Path) -> Path:
    """Write the sheet to ``path`` (PNG, or any format matplotlib knows by the suffix).

    Top: elevation against station: the beam (its line and underside), the cabin's envelope
    (its lowest point), the ground line under the beam, the columns, each zone crossing with
    its clearance and limit, failing stretches in red. Bottom: the plan over the terrain's
    contours, with the zones, the route, the columns and the crossings.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    env = report.envelope
    s = env.s_m
    frames = guideway.evaluate(s)
    station = guideway.station_m(s)
    z = frames.position_m[:, 2]
    depth = site.columns.beam_depth_m
    fig, (ax, plan) = plt.subplots(
        2, 1, figsize=(14, 11), gridspec_kw={"height_ratios": [1.0, 1.35]}
    )
    ax.fill_between(station, z - depth, z, color="#4d4d4d", alpha=0.8, lw=0, label="beam")
    ax.fill_between(
        station,
        env.lowest_z_m,
        z - depth,
        color="#ffbf00",
        alpha=0.35,
        lw=0,
        label="cabin envelope (tilted, swung)",
    )
    ax.plot(station, env.lowest_z_m, color="#b07f00", lw=0.8)
    ground = report.ground_m
    floor = float(np.nanmin(ground)) - 2.0
    ax.fill_between(station, floor, ground, color="#8fbc8f", alpha=0.6, lw=0)
    ax.plot(station, ground, color="#2e6b2e", lw=1.0, label="ground under the beam")
    for c in report.columns:
        ax.plot([c.station_m, c.station_m], [c.ground_m, c.underside_m], color="#333", lw=1.6)
    if report.columns:
        ax.plot([], [], color="#333", lw=1.6, label=f"columns ({len(report.columns)})")
    for crossing in report.crossings:
        zone = site.zones[crossing.zone]
        a, b = _stretch_stations(guideway, crossing.first_s_m, crossing.last_s_m)
        ax.axvspan(a, b, color=KIND_COLOURS[zone.kind], alpha=0.25, lw=0)
        at = float(guideway.station_m(np.array([crossing.at_s_m]))[0])
        i = int(np.argmin(np.abs(s - crossing.at_s_m)))
        low, g = float(env.lowest_z_m[i]), float(ground[i])
        ok = crossing.clearance_m >= zone.clearance_m
        ax.annotate(
            "",
            xy=(at, g),
            xytext=(at, low),
            arrowprops={"arrowstyle": "<->", "color": "k" if ok else "r", "lw": 0.9},
        )
        ax.text(
            at + 8.0,
            0.5 * (low + g),
            f"{zone.name}\n{crossing.clearance_m:.2f} m {'≥' if ok else '<'} "
            f"{zone.clearance_m:g} m",
            ha="left",
            va="center",
            fontsize=7,
            color="k" if ok else "r",
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "none", "alpha": 0.8},
        )
    for check in report.checks:
        for a_s, b_s in check.stretches:
            a, b = _stretch_stations(guideway, a_s, b_s)
            ax.axvspan(a, max(b, a + 0.5), color="r", alpha=0.3, lw=0)
    _station_ticks(ax, station)
    _curve_band(ax, guideway)
    ax.set_xlim(float(station[0]), float(station[-1]))
    ax.set_ylim(floor, float(np.max(z)) + 7.0)
    ax.set_xlabel("station [m]")
    ax.set_ylabel("elevation [m]")
    worst = next(c for c in report.checks if c.name == "ground_clearance")
    ax.set_title(
        f"{guideway.name}: profile — least ground clearance {worst.value:.2f} m "
        f"(limit {worst.limit:g} m)",
        fontsize=10,
    )
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, 0.92), fontsize=8, ncol=3)
    ax.grid(alpha=0.3)
    _plan(plan, guideway, site, report, frames.position_m)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _station_ticks(ax: Any, station: np.ndarray) -> None:
    """Chainage every 100 m along the top edge (the stations the sheet counts)."""
    top = ax.secondary_xaxis("top")
    ticks = np.arange(np.ceil(station[0] / 100.0) * 100.0, station[-1] + 1e-9, 100.0)
    top.set_xticks(ticks)
    top.set_xticklabels([f"{t / 1000:.1f}k" for t in ticks], fontsize=7)


def _curve_band(ax: Any, guideway: Guideway) -> None:
    """The horizontal curves as a band along the top (spirals light, arcs darker), each
    named by its PI and radius: the alignment's curvature diagram, as profile sheets have."""
    import math

    from matplotlib.transforms import blended_transform_factory

    band = blended_transform_factory(ax.transData, ax.transAxes)
    for c in guideway.curves:
        if not math.isfinite(c.start_station_m) or c.radius_m <= 0:
            continue
        a = guideway.start_station_m + c.start_station_m
        arc0, arc1 = a + c.spiral_m, a + c.spiral_m + c.arc_m
        b = arc1 + c.spiral_m
        ax.fill_between([a, b], 0.965, 1.0, transform=band, color="#9ecae1", lw=0)
        ax.fill_between([arc0, arc1], 0.965, 1.0, transform=band, color="#3182bd", lw=0)
        ax.text(
            0.5 * (a + b),
            0.955,
            f"PI {c.index}  R {c.radius_m:g}",
            transform=band,
            ha="center",
            va="top",
            fontsize=6.5,
            color="#08519c",
        )


def _plan(ax: Any, guideway: Guideway, site: Site, report: SiteReport, xyz: np.ndarray) -> None:
    from matplotlib.patches import Patch

    x, y = xyz[:, 0], xyz[:, 1]
    pad = 60.0
    x0, x1, y0, y1 = x.min() - pad, x.max() + pad, y.min() - pad, y.max() + pad
    gx, gy = np.meshgrid(np.linspace(x0, x1, PLAN_GRID), np.linspace(y0, y1, PLAN_GRID))
    gz = site.terrain.elevation_m(gx, gy)
    if np.isfinite(gz).any() and np.nanmax(gz) > np.nanmin(gz):
        filled = ax.contourf(gx, gy, gz, levels=14, cmap="Greens", alpha=0.55)
        ax.contour(gx, gy, gz, levels=14, colors="#2e6b2e", linewidths=0.3)
        ax.figure.colorbar(filled, ax=ax, shrink=0.7, label="ground [m]")
    handles = []
    for zone in site.zones:
        geoms = getattr(zone.polygon, "geoms", [zone.polygon])
        colour = KIND_COLOURS[zone.kind]
        for poly in geoms:
            ex, ey = poly.exterior.xy
            ax.fill(ex, ey, color=colour, alpha=0.45 if zone.kind != "building" else 0.7, lw=0)
            ax.plot(ex, ey, color=colour, lw=0.8)
        c = zone.polygon.representative_point()
        if x0 <= c.x <= x1 and y0 <= c.y <= y1:
            ax.text(c.x, c.y, zone.name, fontsize=7, ha="center", va="center")
    for kind in sorted({z.kind for z in site.zones}):
        handles.append(Patch(color=KIND_COLOURS[kind], alpha=0.6, label=kind))
    plan_pts = report.envelope.plan_m
    ax.fill(np.nan, np.nan)
    ax.plot(x, y, color="k", lw=1.2, label="beam")
    reach = np.linalg.norm(plan_pts - xyz[:, None, :2], axis=2).max(axis=1)
    ax.plot([], [], color="#ffbf00", lw=4, alpha=0.5, label=f"envelope (≤ {reach.max():.1f} m off)")
    ax.scatter(
        [c.x_m for c in report.columns],
        [c.y_m for c in report.columns],
        s=9,
        c="#333",
        zorder=5,
        label="columns",
    )
    for crossing in report.crossings:
        part = (report.envelope.s_m >= crossing.first_s_m) & (
            report.envelope.s_m <= crossing.last_s_m
        )
        ax.plot(x[part], y[part], color="#ffbf00", lw=4, alpha=0.8)
    for check in report.checks:
        for a, b in check.stretches:
            part = (report.envelope.s_m >= a - 0.3) & (report.envelope.s_m <= b + 0.3)
            ax.plot(x[part], y[part], "r", lw=3)
    ax.set_aspect("equal")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("x [m] (local)")
    ax.set_ylabel("y [m] (local)")
    crs = (
        f" — {site.crs}, origin E {site.origin_m[0]:.1f}, N {site.origin_m[1]:.1f}"
        if site.crs
        else ""
    )
    ax.set_title(f"plan{crs}", fontsize=10)
    ax.legend(
        handles=[*ax.get_legend_handles_labels()[0], *handles],
        loc="center",
        bbox_to_anchor=(0.5, 0.36),
        fontsize=8,
    )
    ax.grid(alpha=0.2)
