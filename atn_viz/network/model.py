"""A network's links, nodes and stations, and its graph (docs/network.md)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.geometry.frames import Frames
from atn_viz.geometry.guideway import Guideway

Array = NDArray[np.float64]

NODE_KINDS = {"diverge": (1, 2), "merge": (2, 1), "join": (1, 1)}


@dataclass(frozen=True)
class Link:
    """A one-way guideway run from ``from_s_m`` for ``length_m`` (wrapping on a closed one)."""

    name: str
    guideway: Guideway
    from_s_m: float
    length_m: float

    def stations(self, x: Any) -> Array:
        """Guideway stations of link stations ``x`` (0 at the link's start)."""
        s = self.from_s_m + np.asarray(x, dtype=float)
        g = self.guideway
        return np.mod(s, g.length_m) if g.closed else np.clip(s, 0.0, g.length_m)

    def evaluate(self, x: Any, side: str = "right") -> Frames:
        return self.guideway.evaluate(self.stations(x), side=side)

    def end_frames(self) -> tuple[Frames, Frames]:
        """The frame where the link starts (just after) and where it ends (just before)."""
        g = self.guideway
        start = g.evaluate(self.stations([0.0]), side="right")
        end_s = self.from_s_m + self.length_m
        at_end = g.length_m if (g.closed and math.isclose(end_s % g.length_m, 0.0)) else None
        s_end = np.array([at_end]) if at_end is not None else self.stations([self.length_m])
        return start, g.evaluate(s_end, side="left")


@dataclass(frozen=True)
class Node:
    """Where link ends meet: ``ins`` end here, ``outs`` start here."""

    name: str
    kind: str
    ins: tuple[str, ...]
    outs: tuple[str, ...]


@dataclass(frozen=True)
class Station:
    """Berths on a link, ``position_m`` along it, off the main line unless said otherwise."""

    name: str
    link: str
    position_m: float
    berths: int
    dwell_s: float
    offline: bool = True


@dataclass
class Network:
    """Links, nodes and stations, read from a network file (docs/network.md)."""

    name: str
    links: dict[str, Link]
    nodes: dict[str, Node]
    stations: dict[str, Station]
    criteria: dict[str, float] = field(default_factory=dict)
    source: str = ""
    #: the planned profiles fleet runs have made on it, by route, ends and limits
    plans: dict[Any, Any] = field(default_factory=dict, repr=False, compare=False)
    #: where it stands (``[site]``, ``[columns]``, ``[[column]]``: an
    #: :class:`atn_viz.network.site.NetworkSite`, docs/site.md); ``None`` in empty space
    site: object | None = field(default=None, repr=False, compare=False)

    # -- the graph ------------------------------------------------------------------------
    def start_node(self, link: str) -> Node | None:
        return next((n for n in self.nodes.values() if link in n.outs), None)

    def end_node(self, link: str) -> Node | None:
        return next((n for n in self.nodes.values() if link in n.ins), None)

    def successors(self, link: str) -> tuple[str, ...]:
        node = self.end_node(link)
        return node.outs if node is not None else ()

    def reachable(self, start: str, avoid: str | None = None) -> set[str]:
        """Links reachable from the end of ``start`` (not through ``avoid``)."""
        seen: set[str] = set()
        todo = deque(self.successors(start))
        while todo:
            link = todo.popleft()
            if link in seen or link == avoid:
                continue
            seen.add(link)
            todo.extend(self.successors(link))
        return seen

    def path_length_m(self, start: str, end: str, avoid: str | None = None) -> float:
        """The shortest run from the start of link ``start`` to the end of link ``end``
        (not through ``avoid``), m; ``inf`` if there is none."""
        import heapq

        best = {start: self.links[start].length_m}
        heap = [(best[start], start)]
        while heap:
            d, link = heapq.heappop(heap)
            if link == end:
                return d
            if d > best.get(link, math.inf):
                continue
            for nxt in self.successors(link):
                if nxt == avoid:
                    continue
                dn = d + self.links[nxt].length_m
                if dn < best.get(nxt, math.inf):
                    best[nxt] = dn
                    heapq.heappush(heap, (dn, nxt))
        return math.inf

    @property
    def length_m(self) -> float:
        return float(sum(link.length_m for link in self.links.values()))
