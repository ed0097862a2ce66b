"""Reading network files (docs/network.md): ``[[link]]``, ``[[node]]``, ``[[station]]``, and
the site under them (``[site]``, ``[columns]``, ``[[column]]``: docs/site.md, "Networks").

Every error is one line naming the file and the row (``link[2].to_s_m``, ``node[0].out``,
``station[3].link``); joins that leave a gap, kink or curvature jump beyond
:data:`JOIN_GAP_M`, :data:`JOIN_KINK_RAD`, :data:`JOIN_CURVATURE_1PM` are refused here, naming
the node, since no vehicle could run over them.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.geometry.guideway import Guideway
from atn_viz.io.fields import Fields, file_problem, parse_toml, read_input_text
from atn_viz.network.model import NODE_KINDS, Link, Network, Node, Station

#: a join is refused (bad input) beyond these; within them ``validate`` reports the values
JOIN_GAP_M = 1e-3
JOIN_KINK_RAD = 1e-3
JOIN_CURVATURE_1PM = 1e-3
#: ``[criteria]`` keys of a network file and their defaults
NETWORK_CRITERIA = {
    "beam_clearance_m": 2.5,
    # the fleet (atn-viz operate): brick-wall headway at emergency braking, plus a margin
    "emergency_decel_mps2": 4.0,
    "headway_margin_m": 2.0,
    "vehicle_length_m": 3.0,
}
MAX_LINKS = 1000


def is_network_document(data: dict[str, Any]) -> bool:
    """A network file is a TOML file with ``[[link]]`` rows."""
    return isinstance(data, dict) and "link" in data


def load_network(path: Path) -> Network:
    """Read and check a network file (raises :class:`InputError`, one line)."""
    path = Path(path)
    source = str(path)
    data = parse_toml(read_input_text(path), source)
    return network_from_dict(data, source, path.parent)


def network_from_dict(data: dict[str, Any], source: str, base: Path) -> Network:
    top = Fields(data, source)
    name = top.take_str("name", Path(source).stem)
    crit = top.take_table("criteria")
    criteria = dict(NETWORK_CRITERIA)
    if crit is not None:
        for key, default in NETWORK_CRITERIA.items():
            criteria[key] = crit.take_float(key, default, positive=True)
        crit.done()
    rows = top.take_tables("link")
    if not rows:
        raise top.error("link", "a network needs [[link]] rows")
    if len(rows) > MAX_LINKS:
        raise top.error("link", f"{len(rows)} links; at most {MAX_LINKS}")
    cache: dict[tuple[str, str | None], Guideway] = {}
    links: dict[str, Link] = {}
    for f in rows:
        link = _link(f, base, cache, source)
        if link.name in links:
            raise f.error("name", f"two links are named {link.name!r}")
        links[link.name] = link
    nodes: dict[str, Node] = {}
    ends: dict[str, str] = {}
    starts: dict[str, str] = {}
    for f in top.take_tables("node"):
        node = _node(f, links)
        if node.name in nodes:
            raise f.error("name", f"two nodes are named {node.name!r}")
        for key, names, seen in (("in", node.ins, ends), ("out", node.outs, starts)):
            for n in names:
                if n in seen:
                    where = "ends" if key == "in" else "starts"
                    raise f.error(key, f"link {n!r} already {where} at node {seen[n]!r}")
                seen[n] = node.name
        nodes[node.name] = node
    stations: dict[str, Station] = {}
    for f in top.take_tables("station"):
        st = _station(f, links)
        if st.name in stations:
            raise f.error("name", f"two stations are named {st.name!r}")
        stations[st.name] = st
    from atn_viz.io.site_file import has_site

    site_keys = has_site(top)
    if not site_keys:
        top.done()
    net = Network(name, links, nodes, stations, criteria, source)
    for i, node in enumerate(nodes.values()):
        _check_join(net, node, source, f"node[{i}]")
    for i, st in enumerate(stations.values()):
        if st.offline and not offline_ok(net, st):
            raise InputError(
                f"station {st.name!r} is on a main line, not off-line: its link "
                f"{st.link!r} must leave by a diverge and rejoin by a merge that the other "
                "branch reaches by a run no longer (or say offline = false)",
                source,
                f"station[{i}].offline",
            )
    if site_keys:  # the site needs the links: read after them (docs/site.md, "Networks")
        from atn_viz.network.site import read_network_site

        net.site = read_network_site(top, net, base)
        top.done()
    return net


def _link(f: Fields, base: Path, cache: dict[Any, Guideway], source: str) -> Link:
    from atn_viz.io.guideway_file import guideway_from_dict, load_guideway

    name = f.take_str("name")
    layout = f.take_table("layout")
    if layout is not None and f.has("guideway"):
        raise f.error("layout", "give a guideway file or an inline [link.layout], not both")
    if layout is not None:
        doc = dict(layout.data)
        doc.setdefault("name", name)
        layout._used.update(layout.data)  # the guideway reader checks these keys itself
        g = guideway_from_dict(doc, f"{source}: {f.path('layout')}", base)
    else:
        file = f.take_str("guideway")
        alignment = f.take_str("alignment") if f.has("alignment") else None
        key = (file, alignment)
        if key not in cache:
            gpath = base / file
            why = file_problem(gpath)
            if why:
                raise f.error("guideway", f"guideway file {why}: {gpath}")
            cache[key] = load_guideway(gpath, alignment)
        g = cache[key]
    L = g.length_m
    start = f.take_float("from_s_m", 0.0, minimum=0.0, maximum=L)
    end = f.take_float("to_s_m", None, minimum=0.0, maximum=L)
    if g.closed:
        stop = start if end is None else end
        length = (stop - start) % L or L
    else:
        stop = L if end is None else end
        if stop <= start:
            raise f.error("to_s_m", f"must be beyond from_s_m = {start:g} m (links run forward)")
        length = stop - start
    if length < 1.0:
        raise f.error("to_s_m", f"the link is {length:.3g} m long; at least 1 m")
    f.done()
    return Link(name, g, float(start), float(length))


def _names(f: Fields, key: str, links: dict[str, Link], count: int, kind: str) -> tuple[str, ...]:
    raw = f.data.get(key)
    if not isinstance(raw, list) or not all(isinstance(x, str) for x in raw):
        raise f.error(key, "expected a list of link names")
    f._used.add(key)
    if len(raw) != count:
        raise f.error(key, f"a {kind} has {count} link(s) here, got {len(raw)}")
    for n in raw:
        if n not in links:
            raise f.error(key, f"no link named {n[:60]!r}")
    if len(set(raw)) != len(raw):
        raise f.error(key, "a link is named twice")
    return tuple(raw)


def _node(f: Fields, links: dict[str, Link]) -> Node:
    name = f.take_str("name")
    kind = f.take_str("kind", choices=tuple(NODE_KINDS))
    n_in, n_out = NODE_KINDS[kind]
    node = Node(
        name, kind, _names(f, "in", links, n_in, kind), _names(f, "out", links, n_out, kind)
    )
    f.done()
    return node


def _station(f: Fields, links: dict[str, Link]) -> Station:
    name = f.take_str("name")
    link = f.take_str("link")
    if link not in links:
        raise f.error("link", f"no link named {link[:60]!r}")
    L = links[link].length_m
    position = f.take_float("position_m", minimum=0.0, maximum=L)
    berths = f.take_float("berths", 3.0, minimum=1.0, maximum=100.0)
    if berths != int(berths):
        raise f.error("berths", f"expected a whole number, got {berths:g}")
    dwell = f.take_float("dwell_s", 30.0, nonnegative=True, maximum=limits.MAX_DURATION_S)
    offline = f.take_bool("offline", True)
    f.done()
    return Station(name, link, position, int(berths), dwell, offline)


def offline_ok(net: Network, st: Station) -> bool:
    """Whether the station's link is a siding: it leaves a diverge and rejoins at a merge,
    and the diverge's other branch reaches that merge without it, by a run no longer than
    the siding (so through vehicles take the other way and pass the station by)."""
    start, end = net.start_node(st.link), net.end_node(st.link)
    if start is None or end is None or start.kind != "diverge" or end.kind != "merge":
        return False
    other = next(o for o in start.outs if o != st.link)
    other_in = next(i for i in end.ins if i != st.link)
    bypass = net.path_length_m(other, other_in, avoid=st.link)
    return bypass <= net.links[st.link].length_m + 1e-6


def join_errors(net: Network, node: Node) -> list[tuple[str, str, float, float, float]]:
    """``(in, out, gap_m, kink_rad, curvature_jump_1pm)`` for each pair the node joins."""
    out = []
    for a in node.ins:
        _, end = net.links[a].end_frames()
        for b in node.outs:
            start, _ = net.links[b].end_frames()
            gap = float(np.linalg.norm(end.position_m[0] - start.position_m[0]))
            cos = float(np.clip(np.dot(end.R[0, 0], start.R[0, 0]), -1.0, 1.0))
            kink = math.acos(cos)
            jump = float(np.linalg.norm(end.k_1pm[0, 1:] - start.k_1pm[0, 1:]))
            out.append((a, b, gap, kink, jump))
    return out


def _check_join(net: Network, node: Node, source: str, key: str) -> None:
    for a, b, gap, kink, jump in join_errors(net, node):
        what = None
        if not (math.isfinite(gap) and gap <= JOIN_GAP_M):
            what = f"a gap of {gap:.4g} m"
        elif kink > JOIN_KINK_RAD:
            what = f"a kink of {math.degrees(kink):.4g}°"
        elif jump > JOIN_CURVATURE_1PM:
            what = f"a curvature jump of {jump:.4g} 1/m (a branch leaves by a transition)"
        if what is not None:
            raise InputError(
                f"node {node.name!r} joins link {a!r} to {b!r} with {what}", source, key
            )
