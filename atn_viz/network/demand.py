"""Demand input (docs/network.md, "Operate"): random trips, a table of trips, and the
origin–destination shares of either (what the capacity bound is computed for)."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.errors import InputError
from atn_viz.network.model import Network

Array = NDArray[np.float64]


def random_trips(
    net: Network, per_hour: float, duration_s: float, seed: int
) -> list[tuple[str, str, float]]:
    """Trips at ``per_hour`` (Poisson), origin and destination uniform over the stations."""
    names = list(net.stations)
    if len(names) < 2:
        raise InputError("random trips need two stations or more", net.source, "station")
    rng = np.random.default_rng(seed)
    out, t = [], 0.0
    while per_hour > 0:
        t += float(rng.exponential(3600.0 / per_hour))
        if t >= duration_s:
            break
        o, d = rng.choice(len(names), 2, replace=False)
        out.append((names[int(o)], names[int(d)], t))
    return out


def read_demand(path: Any, net: Network) -> list[tuple[str, str, float]]:
    """A demand table: ``origin,destination,time_s`` rows (a header line first)."""
    from atn_viz.io.fields import read_input_text

    source = str(path)
    text = read_input_text(Path(path), "demand table (CSV)")
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip() for c in rows[0]] != ["origin", "destination", "time_s"]:
        raise InputError("the first line must be: origin,destination,time_s", source, "row 1")
    out = []
    for k, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 3:
            raise InputError(f"expected 3 columns, got {len(row)}", source, f"row {k}")
        o, d, ts = (c.strip() for c in row)
        for name in (o, d):
            if name not in net.stations:
                raise InputError(f"no station named {name[:60]!r}", source, f"row {k}")
        if o == d:
            raise InputError("origin and destination are the same station", source, f"row {k}")
        try:
            when = float(ts)
        except ValueError:
            raise InputError(f"time_s is not a number: {ts[:40]!r}", source, f"row {k}") from None
        if not (math.isfinite(when) and when >= 0.0):
            raise InputError(f"time_s must be ≥ 0, got {ts[:40]!r}", source, f"row {k}")
        out.append((o, d, when))
    return out


def shares(names: list[str], trips: list[tuple[str, str, float]] | None) -> Array:
    """``[origin, destination]``: each pair's share of the trips (uniform over the pairs of
    different stations when there are none, or for random demand: ``trips=None``)."""
    n = len(names)
    p = np.zeros((n, n))
    if trips:
        at = {name: k for k, name in enumerate(names)}
        for o, d, _ in trips:
            p[at[o], at[d]] += 1.0
    if not p.any():
        p = np.ones((n, n)) - np.eye(n)
    return p / p.sum()
