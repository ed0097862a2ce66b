"""A network on its site (docs/site.md, "Networks"): each link as a guideway of its own
stretch, its columns placed and its clearances checked by the guideway's site code, the
columns at a node (and those whose footprints overlap near one) shared by its links.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from atn_viz import tolerances as tol
from atn_viz.errors import InputError
from atn_viz.geometry.guideway import Angles, Guideway
from atn_viz.network.model import Link, Network

if TYPE_CHECKING:
    from atn_viz.geometry.validation import Check
    from atn_viz.io.fields import Fields
    from atn_viz.site.checks import SiteReport
    from atn_viz.site.columns import Column
    from atn_viz.site.model import Site

Array = NDArray[np.float64]

#: link stations this close to a link's end are that end (its node's column)
END_M = 1e-6
#: the site's checks whose value is a clearance (the least is the worst); the others'
#: value is the worst when largest (docs/site.md, "Checks")
CLEARANCE_CHECKS = ("ground_clearance", "zone_clearance", "building_clearance")


@dataclass(frozen=True)
class NetworkSite:
    """A network file's ``[site]`` and ``[columns]`` (:class:`~atn_viz.site.model.Site`) and
    its ``[[column]] link, position_m`` rows by link (``None``: every column placed)."""

    site: Site
    positions_m: dict[str, tuple[float, ...]] | None = None


class LinkLayout:
    """A link's stretch of its guideway's layout as a layout of its own: ``s`` from 0 at the
    link's start to its length (through a closed guideway's start when the link wraps)."""

    def __init__(self, link: Link):
        g = link.guideway
        self.parent = g.layout
        self.closed = g.closed
        self.total_m = g.length_m
        self.from_s_m = link.from_s_m
        self.length_m = link.length_m
        self.lap_h_m = float(g.layout.horizontal_distance_m(np.array([g.length_m]))[0])
        self.h0_m = float(g.layout.horizontal_distance_m(np.array([link.from_s_m]))[0])

    @property
    def horizontal_length_m(self) -> float:
        return float(self.horizontal_distance_m(np.array([self.length_m]))[0])

    def _on_parent(self, s: Array) -> tuple[Array, Array]:
        """The guideway's stations in ``[0, L]`` and the laps past its start, shape (n,)."""
        t = self.from_s_m + np.asarray(s, dtype=float)
        if not self.closed:
            return np.clip(t, 0.0, self.total_m), np.zeros_like(t)
        laps = np.floor(t / self.total_m)
        return t - laps * self.total_m, laps

    def _inside(self, t: Array) -> Array:
        """Guideway stations ``t`` (interior points) as link stations inside the link."""
        if self.closed:
            t = np.concatenate([t, t + self.total_m, [self.total_m]])
        s = np.unique(t) - self.from_s_m
        return s[(s > END_M) & (s < self.length_m - END_M)]

    def joints_s_m(self) -> Array:
        return self._inside(np.asarray(self.parent.joints_s_m(), dtype=float))

    def smoothness_breaks_s_m(self) -> Array:
        return self._inside(np.asarray(self.parent.smoothness_breaks_s_m(), dtype=float))

    def horizontal_distance_m(self, s: Array) -> Array:
        t, laps = self._on_parent(s)
        return self.parent.horizontal_distance_m(t) + laps * self.lap_h_m - self.h0_m

    def angles(
        self, s: Array, side: str = "right", compiled: bool = False, order: int = 3
    ) -> Angles:
        t, laps = self._on_parent(s)
        if self.closed and side == "left":  # just before the closed guideway's start
            t = np.where((t == 0.0) & (laps > 0), self.total_m, t)
        return self.parent.angles(t, side, compiled, order)


def link_guideway(link: Link, source: str) -> Guideway:
    """The link as a guideway of its own, open, ``s`` its position along the link; stations
    count as its guideway's from the link's start on (past the end of a closed guideway
    when the link runs through its start), its horizontal curves with them."""
    g = link.guideway
    layout = LinkLayout(link)
    length_h = layout.horizontal_length_m
    curves = []
    for c in g.curves:
        for lap in (0.0, layout.lap_h_m) if g.closed else (0.0,):
            start = c.start_station_m + lap - layout.h0_m
            if math.isfinite(start) and start < length_h and start + 2 * c.spiral_m + c.arc_m > 0:
                curves.append(replace(c, start_station_m=start))
    return Guideway(
        name=f"{link.name} ({g.name})",
        layout=cast(Any, layout),  # a third kind of the Layout protocol
        closed=False,
        frame=g.frame,
        source=source,
        kind=g.kind,
        criteria=g.criteria,
        curves=curves,
        files=g.files,
        start_station_m=g.start_station_m + layout.h0_m,
    )


def read_network_site(top: Fields, net: Network, base_dir: Any) -> NetworkSite:
    """``[site]``, ``[columns]`` and ``[[column]] link, position_m`` of a network file.

    Raises
    ------
    InputError
        One line naming the file and the key (``column[3].position_m``).
    """
    from atn_viz.io.site_file import read_site_tables

    site, rows = read_site_tables(top, base_dir)
    if not rows:
        return NetworkSite(site)
    positions: dict[str, list[float]] = {name: [] for name in net.links}
    for row in rows:
        name = row.take_str("link")
        if name not in net.links:
            raise row.error("link", f"no link named {name[:60]!r}")
        x = row.take_float("position_m", minimum=0.0, maximum=net.links[name].length_m)
        row.done()
        seen = positions[name]
        if seen and x <= seen[-1]:
            raise row.error(
                "position_m",
                f"must come after the previous column on link {name!r} ({seen[-1]:g} m)",
            )
        seen.append(x)
    return NetworkSite(site, {k: tuple(v) for k, v in positions.items()})


@dataclass(frozen=True)
class LinkSite:
    """One link on the site: the link as a guideway and what its site checks found (its
    stations ``s`` are positions along the link)."""

    link: str
    guideway: Guideway
    report: SiteReport


@dataclass(frozen=True)
class NetworkColumn:
    """A column of the network: the first link it stands on, the node it stands at (if
    any) and every link whose beam it carries."""

    column: Column
    link: str
    node: str | None
    links: tuple[str, ...]

    def as_dict(self) -> dict[str, Any]:
        return {
            "link": self.link,
            "position_m": self.column.s_m,
            **self.column.as_dict(),
            "node": self.node,
            "links": list(self.links),
        }


@dataclass(frozen=True)
class NetworkSiteReport:
    """The site's checks of every link, and the network's columns (shared at nodes)."""

    site: Site
    links: dict[str, LinkSite]
    columns: list[NetworkColumn]

    @property
    def checks(self) -> list[tuple[str, Check]]:
        """``(link, check)`` for every link's every site check."""
        return [(name, c) for name, ls in self.links.items() for c in ls.report.checks]

    @property
    def passed(self) -> bool:
        return all(c.passed for _, c in self.checks)


def site_of_network(net: Network) -> NetworkSite | None:
    site = net.site
    assert site is None or isinstance(site, NetworkSite)
    return site


def check_network_site(
    net: Network,
    links: list[str] | None = None,
    step_m: float = tol.VALIDATION_STEP_M,
) -> NetworkSiteReport:
    """The site's checks of each link (``links``: those only), a column at each end of every
    link (at a node, shared by its links) and the rest placed (or given) between.

    Raises
    ------
    InputError
        The network has no site, or a link's site is bad input (the terrain misses it, no
        placement within the span limits): one line naming the link and the key.
    """
    from atn_viz.site.checks import check_site

    ns = site_of_network(net)
    if ns is None:
        raise InputError("the network has no [site] (docs/site.md)", net.source or None, "site")
    out: dict[str, LinkSite] = {}
    for name in links if links is not None else list(net.links):
        link = net.links[name]
        g = link_guideway(link, net.source)
        site = ns.site
        given = ns.positions_m
        if given is None and link.length_m < site.columns.min_span_m:
            given = {name: ()}  # its end columns only: a span the check finds too short
        if given is not None:
            x = _with_ends(given[name], link.length_m)
            stations = tuple(float(v) for v in g.station_m(x))
            site = replace(site, columns=replace(site.columns, stations_m=stations))
        try:
            report = check_site(g, site, step_m)
        except InputError as exc:
            raise InputError(f"link {name!r}: {exc.message}", net.source or None, exc.key) from None
        out[name] = LinkSite(name, g, report)
    return NetworkSiteReport(ns.site, out, shared_columns(net, out, ns.site.columns.footprint_m))


def _with_ends(positions_m: tuple[float, ...], length_m: float) -> Array:
    """Given columns and one at each end of the link (unless given there)."""
    x = np.asarray(positions_m, dtype=float)
    x = x[(x > END_M) & (x < length_m - END_M)]
    return np.concatenate([[0.0], x, [length_m]])


def shared_columns(
    net: Network, links: dict[str, LinkSite], footprint_m: float
) -> list[NetworkColumn]:
    """The network's columns: one at each node for all its links, and where two links'
    columns stand closer than ``footprint_m`` in plan (beside a diverge or a merge, where
    the beams are still close), one column carrying both beams."""
    keyed: dict[Any, list[Any]] = {}  # key → [column, link, node, links]
    for name, ls in links.items():
        length = net.links[name].length_m
        start, end = net.start_node(name), net.end_node(name)
        for c in ls.report.columns:
            node = None
            if c.s_m <= END_M and start is not None:
                node = start.name
            elif c.s_m >= length - END_M and end is not None:
                node = end.name
            key: Any = ("node", node) if node is not None else ("link", name, c.s_m)
            if key in keyed:
                if name not in keyed[key][3]:
                    keyed[key][3].append(name)
            else:
                keyed[key] = [c, name, node, [name]]
    rows = list(keyed.values())
    xy = np.array([[r[0].x_m, r[0].y_m] for r in rows]).reshape(-1, 2)
    merged = np.zeros(len(rows), dtype=bool)
    for i in range(len(rows)):
        if merged[i]:
            continue
        d = np.hypot(*(xy[i + 1 :] - xy[i]).T)
        for j in np.flatnonzero(d < footprint_m) + i + 1:
            if merged[j] or set(rows[j][3]) <= set(rows[i][3]):
                continue  # one link's own columns are a span apart
            merged[j] = True
            rows[i][3] += [n for n in rows[j][3] if n not in rows[i][3]]
    return [
        NetworkColumn(r[0], r[1], r[2], tuple(r[3]))
        for r, m in zip(rows, merged, strict=True)
        if not m
    ]


def margin_of(check: Check) -> float:
    """How far a site check is inside its limit (negative: beyond it; ``inf``: no value)."""
    if check.value is None or check.limit is None:
        return math.inf
    if check.name in CLEARANCE_CHECKS:
        return check.value - check.limit
    return check.limit - check.value


def worst_by_check(report: NetworkSiteReport) -> list[tuple[str, Check, list[str]]]:
    """For each site check, the link where it is worst (a failing one first, else the
    least margin) and the links where it fails."""
    from atn_viz.site.checks import SITE_CHECKS

    out = []
    for check_name in SITE_CHECKS:
        rows = [(link, c) for link, c in report.checks if c.name == check_name]
        failing = [link for link, c in rows if not c.passed]
        link, check = min(rows, key=lambda r: (r[1].passed, margin_of(r[1])))
        out.append((link, check, failing))
    return out


def network_site_json(report: NetworkSiteReport) -> dict[str, Any]:
    """``checks`` (each link's site checks, ``link`` named), ``columns`` (the network's, shared
    at nodes) and ``crossings`` (``link`` named) of a network on its site."""
    from atn_viz.site.report import crossings_json

    return {
        "checks": [{**c.as_dict(), "link": link} for link, c in report.checks],
        "columns": [c.as_dict() for c in report.columns],
        "crossings": [
            {"link": name, **x}
            for name, ls in report.links.items()
            for x in crossings_json(ls.guideway, report.site, ls.report)
        ],
    }


def check_rows(report: NetworkSiteReport) -> list[tuple[str, bool, Check, str]]:
    """One row per site check for a table: its name, whether every link passes, the worst
    link's check and a message naming that link (and the links it fails on)."""
    rows = []
    for link, c, failing in worst_by_check(report):
        where = f"link {link}" + ("" if c.at_s_m is None else f", {c.at_s_m:.2f} m along it")
        message = f"{where}: {c.message}" if c.message else where
        if failing:
            shown = ", ".join(failing[:6]) + (" …" if len(failing) > 6 else "")
            message = f"fails on {len(failing)} link(s) ({shown}); worst {message}"
        rows.append((c.name, not failing, c, message))
    return rows


def format_network_site(report: NetworkSiteReport) -> str:
    """The site's summary under a network's checks: terrain, columns, crossings by link."""
    from atn_viz.site.report import crossing_lines, site_line

    site = report.site
    lines = [f"{site_line(site)}, {len(report.links)} link(s)"]
    cols = report.columns
    if cols:
        heights = [c.column.height_m for c in cols]
        at_nodes = sum(c.node is not None for c in cols)
        beside = sum(c.node is None and len(c.links) > 1 for c in cols)
        lines.append(
            f"columns: {len(cols)} ({site.columns.beam} beam), {min(heights):.2f}–"
            f"{max(heights):.2f} m tall; {at_nodes} at nodes, {beside} beside them carrying two "
            "links' beams"
        )
    for name, ls in report.links.items():
        lines += crossing_lines(ls.guideway, site, ls.report, f" on link {name}")
    return "\n".join(lines)
