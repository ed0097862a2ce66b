"""The site's part of ``validate`` and ``profile``: a guideway's columns and zone crossings
as JSON, and the summary printed under the checks (docs/site.md)."""

from __future__ import annotations

from typing import Any


def crossings_json(guideway: Any, site: Any, report: Any) -> list[dict[str, Any]]:
    """``crossings: [{zone, kind, from_station_m, to_station_m, clearance_m, limit_m}]``."""
    return [
        {
            "zone": site.zones[x.zone].name,
            "kind": site.zones[x.zone].kind,
            "from_station_m": float(guideway.station_m([x.first_s_m])[0]),
            "to_station_m": float(guideway.station_m([x.last_s_m])[0]),
            "clearance_m": x.clearance_m,
            "limit_m": site.zones[x.zone].clearance_m,
        }
        for x in report.crossings
    ]


def site_json(guideway: Any, site: Any, report: Any) -> dict[str, Any]:
    """``columns`` and ``crossings`` of a guideway on its site (docs/site.md)."""
    return {
        "columns": [c.as_dict() for c in report.columns],
        "crossings": crossings_json(guideway, site, report),
    }


def site_line(site: Any) -> str:
    """``site: <terrain>, <crs> with local (0, 0) at E …, N …, <n> zone(s)``."""
    where = f", {site.crs} with local (0, 0) at E {site.origin_m[0]:.1f}, N {site.origin_m[1]:.1f}"
    return f"site: {site.terrain.label}{where if site.crs else ''}, {len(site.zones)} zone(s)"


def crossing_lines(guideway: Any, site: Any, report: Any, where: str = "") -> list[str]:
    """One line per zone crossing with its clearance against the zone's limit."""
    lines = []
    for x in report.crossings:
        zone = site.zones[x.zone]
        a, b = guideway.station_m([x.first_s_m, x.last_s_m])
        ok = "≥" if x.clearance_m >= zone.clearance_m else "<"
        lines.append(
            f"crosses {zone.kind} {zone.name!r}{where} at stations {a:.1f}–{b:.1f} m: clearance "
            f"{x.clearance_m:.2f} m {ok} {zone.clearance_m:g} m"
        )
    return lines


def format_site(guideway: Any, site: Any, report: Any) -> str:
    """The site's summary under the checks: terrain, CRS, zones, columns, crossings."""
    lines = [site_line(site)]
    cols = report.columns
    if cols:
        heights = [c.height_m for c in cols]
        lines.append(
            f"columns: {len(cols)} ({site.columns.beam} beam), {min(heights):.2f}–"
            f"{max(heights):.2f} m tall, the first at station {cols[0].station_m:.2f} m"
        )
    lines += crossing_lines(guideway, site, report)
    return "\n".join(lines)
