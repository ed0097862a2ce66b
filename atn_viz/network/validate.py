"""``atn-viz validate NETWORK`` (docs/network.md): every link's own checks, continuity at every
node, beam clearance after diverges and before merges, reachability, no dead ends; on a site,
every link's site checks (docs/site.md, "Networks")."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from atn_viz import tolerances as tol
from atn_viz.geometry.validation import Check, Report, validate
from atn_viz.network.file import join_errors
from atn_viz.network.model import Network

if TYPE_CHECKING:
    from atn_viz.network.site import NetworkSiteReport

#: the beams' separation is sampled every this along the branch
CLEARANCE_STEP_M = 0.25


@dataclass
class Clearance:
    """Where the two beams at a diverge (or merge) are ``beam_clearance_m`` apart."""

    node: str
    link: str  # the branch measured along
    other: str
    clear_m: float | None  # from the node along ``link`` (None: never within the links)

    def as_dict(self) -> dict[str, Any]:
        return {"node": self.node, "link": self.link, "other": self.other, "clear_m": self.clear_m}


@dataclass
class NetworkReport:
    network: Network
    checks: list[Check]
    guideways: dict[str, Report]
    clearances: list[Clearance] = field(default_factory=list)
    #: every link's site checks, when the network has a ``[site]``
    site: NetworkSiteReport | None = None

    @property
    def passed(self) -> bool:
        return (
            all(c.passed for c in self.checks)
            and all(r.passed for r in self.guideways.values())
            and (self.site is None or self.site.passed)
        )

    def as_dict(self) -> dict[str, Any]:
        net = self.network
        out = {
            "network": net.name,
            "links": len(net.links),
            "nodes": len(net.nodes),
            "stations": len(net.stations),
            "length_m": net.length_m,
            "passed": self.passed,
            "checks": [c.as_dict() for c in self.checks],
            "clearance": [c.as_dict() for c in self.clearances],
            "guideways": {name: r.as_dict() for name, r in self.guideways.items()},
        }
        if self.site is not None:
            from atn_viz.network.site import network_site_json

            extra = network_site_json(self.site)
            out["checks"] += extra.pop("checks")
            out.update(extra)
        return out


def validate_network(net: Network) -> NetworkReport:
    checks = _join_checks(net)
    clearances = _clearances(net)
    limit = net.criteria["beam_clearance_m"]
    never = [c for c in clearances if c.clear_m is None]
    worst = max((c.clear_m for c in clearances if c.clear_m is not None), default=None)
    checks.append(
        Check(
            "beam_clearance",
            not never,
            worst,
            None,
            None,
            (
                "beams closer than "
                f"{limit:g} m all along {', '.join(f'{c.link} (node {c.node})' for c in never)}"
                if never
                else f"the longest run before the beams are {limit:g} m apart, m"
            ),
        )
    )
    checks += _graph_checks(net)
    guideways: dict[str, Report] = {}
    for link in net.links.values():
        g = link.guideway
        key = f"{g.name} ({g.source})" if g.source else g.name
        if key not in guideways:
            guideways[key] = validate(g)
    site = None
    if net.site is not None:
        from atn_viz.network.site import check_network_site

        site = check_network_site(net)
    return NetworkReport(net, checks, guideways, clearances, site)


def _join_checks(net: Network) -> list[Check]:
    rows = [(node.name, *e) for node in net.nodes.values() for e in join_errors(net, node)]
    out = []
    for i, (name, limit) in enumerate(
        (
            ("node_position", tol.POSITION_CONTINUITY_M),
            ("node_tangent", tol.TANGENT_CONTINUITY_RAD),
            ("node_curvature", tol.CURVATURE_CONTINUITY_1PM),
        )
    ):
        if not rows:
            out.append(Check(name, True, None, limit, None, "no nodes"))
            continue
        worst = max(rows, key=lambda r: r[3 + i])
        value = float(worst[3 + i])
        message = f"node {worst[0]!r} ({worst[1]} → {worst[2]})"
        out.append(Check(name, value <= limit, value, limit, None, message))
    return out


def _clearances(net: Network) -> list[Clearance]:
    from scipy.spatial import cKDTree

    limit = net.criteria["beam_clearance_m"]
    out = []
    for node in net.nodes.values():
        if node.kind == "join":
            continue
        pair = node.outs if node.kind == "diverge" else node.ins
        leaving = node.kind == "diverge"
        for a, b in (pair, pair[::-1]):
            la, lb = net.links[a], net.links[b]
            xa = np.arange(0.0, la.length_m + 1e-9, CLEARANCE_STEP_M)
            xb = np.arange(0.0, lb.length_m + 1e-9, CLEARANCE_STEP_M / 2)
            if not leaving:  # before a merge: from the node backwards
                xa = la.length_m - xa
                xb = lb.length_m - xb
            pa = la.evaluate(xa).position_m
            pb = lb.evaluate(xb).position_m
            d, _ = cKDTree(pb).query(pa)
            apart = np.flatnonzero(d >= limit)
            clear = (
                float(np.abs(xa[apart[0]] - (0.0 if leaving else la.length_m)))
                if apart.size
                else None
            )
            out.append(Clearance(node.name, a, b, clear))
    return out


def _graph_checks(net: Network) -> list[Check]:
    dead_ends = sorted(n for n in net.links if net.end_node(n) is None)
    no_way_in = sorted(n for n in net.links if net.start_node(n) is None)
    out = [
        Check(
            "dead_ends",
            not dead_ends and not no_way_in,
            float(len(dead_ends) + len(no_way_in)),
            0.0,
            None,
            "; ".join(
                x
                for x in (
                    f"links ending at no node: {', '.join(dead_ends)}" if dead_ends else "",
                    f"links starting at no node: {', '.join(no_way_in)}" if no_way_in else "",
                )
                if x
            ),
        )
    ]
    unreachable = []
    stations = list(net.stations.values())
    for a in stations:
        reach = net.reachable(a.link)
        for b in stations:
            if b is a:
                continue
            same_link_ahead = b.link == a.link and b.position_m > a.position_m
            if not (same_link_ahead or b.link in reach):
                unreachable.append(f"{b.name} from {a.name}")
    out.append(
        Check(
            "stations_reachable",
            not unreachable,
            float(len(unreachable)),
            0.0,
            None,
            ("unreachable: " + ", ".join(unreachable[:8]) + (" …" if len(unreachable) > 8 else ""))
            if unreachable
            else f"every station reaches every other ({len(stations)} stations)",
        )
    )
    return out


def format_network_report(report: NetworkReport) -> str:
    net = report.network
    lines = [
        f"{net.name}: {len(net.links)} links ({net.length_m / 1000:.2f} km), "
        f"{len(net.nodes)} nodes, {len(net.stations)} stations",
        f"{'check':<20}{'result':<8}{'worst':>12}{'limit':>10}  where",
    ]
    for c in report.checks:
        value, limit, _ = c.cells()
        lines.append(
            f"{c.name:<20}{'pass' if c.passed else 'FAIL':<8}{value:>12}{limit:>10}  {c.message}"
        )
    if report.site is not None:
        from atn_viz.network.site import check_rows

        for name, passed, c, message in check_rows(report.site):
            value, limit, _ = c.cells()
            lines.append(
                f"{name:<20}{'pass' if passed else 'FAIL':<8}{value:>12}{limit:>10}  {message}"
            )
    for cl in report.clearances:
        where = "never" if cl.clear_m is None else f"after {cl.clear_m:.2f} m"
        lines.append(f"  clearance at {cl.node}: {cl.link} is clear of {cl.other} {where}")
    for name, r in report.guideways.items():
        failed = [c.name for c in r.checks if not c.passed]
        lines.append(
            f"guideway {name}: "
            + ("passed" if not failed else f"FAILED ({', '.join(failed)})")
            + f" ({len(r.checks)} checks)"
        )
    if report.site is not None:
        from atn_viz.network.site import format_network_site

        lines.append(format_network_site(report.site))
    lines.append("passed" if report.passed else "FAILED")
    return "\n".join(lines)
