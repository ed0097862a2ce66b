"""The recording of a fleet run (``operate --rrd``, docs/network.md): the network, every vehicle
moving, station queues and link flows as time series."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from atn_viz.network.model import Network

#: samples per second of the vehicles' positions in the recording
RATE_HZ = 2.0
#: link flows are counted over windows this long, s
FLOW_WINDOW_S = 300.0
TIMELINE = "sim_time"


class Recorder:
    """Collects a fleet run (``operate(..., on_step=recorder)``) for its recording."""

    def __init__(self, net: Network, fleet_names: list[str]):
        self.net = net
        self.names = fleet_names
        self.times: list[float] = []
        self.where: list[list[tuple[int, float, bool]]] = []  # per sample: (link, x, loaded)
        self.waiting: dict[str, list[int]] = {s: [] for s in net.stations}
        self._next = 0.0

    def __call__(
        self, t: float, vs: list[Any], waiting: dict[str, list[int]] | None = None
    ) -> None:
        if t + 1e-9 < self._next:
            return
        self._next = t + 1.0 / RATE_HZ
        self.times.append(t)
        self.where.append([(v.route[0], v.x, v.carrying) for v in vs])
        for s, queue in (waiting or {}).items():
            self.waiting[s].append(sum(1 for _ in queue))


#: the trips' comfort indices the recording plots, one point a trip when it is set down
PLOTTED_COMFORT = ("n_mv", "awd_x_mps2", "p_ct_standing_pct")


def write_operate_recording(
    rec: Recorder, out: dict[str, Any], path: Path, trips: list[dict[str, Any]] | None = None
) -> None:
    """Write the run's ``.rrd``: the links as lines, stations as labelled points, vehicles
    (blue empty, orange carrying) on the ``sim_time`` timeline, queues and flows as plots,
    and each completed trip's comfort (``trips``: the trip log) when it is set down."""
    import rerun as rr
    import rerun.blueprint as rrb

    net = rec.net
    stream = rr.RecordingStream(application_id="atn-viz", recording_id=f"operate-{net.name}")
    stream.set_time(TIMELINE, duration=0.0)
    for name, link in net.links.items():
        x = np.linspace(0.0, link.length_m, max(int(link.length_m / 2.0), 2))
        stream.log(
            f"world/network/{_slug(name)}",
            rr.LineStrips3D([link.evaluate(x).position_m], colors=[(110, 110, 110)]),
            static=True,
        )
    pts = [net.links[s.link].evaluate([s.position_m]).position_m[0] for s in net.stations.values()]
    stream.log(
        "world/stations",
        rr.Points3D(pts, labels=list(net.stations), radii=2.0, colors=[(40, 160, 80)]),
        static=True,
    )
    T = np.array(rec.times)
    n = len(rec.where[0]) if rec.where else 0
    if n and len(T):
        links = np.array([[w[0] for w in row] for row in rec.where])
        xs = np.array([[w[1] for w in row] for row in rec.where])
        loaded = np.array([[w[2] for w in row] for row in rec.where])
        pos = np.zeros((len(T), n, 3))
        for k, name in enumerate(rec.names):
            sel = links == k
            if sel.any():
                pos[sel] = net.links[name].evaluate(xs[sel]).position_m + np.array([0, 0, 1.0])
        colours = np.where(loaded[..., None], np.array([240, 140, 30]), np.array([40, 90, 200]))
        stream.send_columns(
            "world/vehicles",
            [rr.TimeColumn(TIMELINE, duration=T)],
            rr.Points3D.columns(
                positions=pos.reshape(-1, 3), colors=colours.reshape(-1, 3).astype(np.uint8)
            ).partition([n] * len(T)),
        )
        stream.log("world/vehicles", rr.Points3D.from_fields(radii=1.5), static=True)
        for s, queue in rec.waiting.items():
            if queue:
                stream.send_columns(
                    f"plots/stations/{_slug(s)}/waiting",
                    [rr.TimeColumn(TIMELINE, duration=T[: len(queue)])],
                    rr.Scalars.columns(scalars=np.array(queue, dtype=float)),
                )
        # flows: vehicles entering each link per hour, over the last window
        moved = np.vstack([np.zeros((1, n), bool), links[1:] != links[:-1]])
        for k, name in enumerate(rec.names):
            entered = np.cumsum(np.sum(moved & (links == k), axis=1)).astype(float)
            back = np.interp(T - FLOW_WINDOW_S, T, entered, left=0.0)
            span = np.clip(T - T[0], 1.0, FLOW_WINDOW_S)
            stream.send_columns(
                f"plots/links/{_slug(name)}/vehicles_per_hour",
                [rr.TimeColumn(TIMELINE, duration=T)],
                rr.Scalars.columns(scalars=(entered - back) * 3600.0 / span),
            )
    done = sorted((r for r in trips or () if r.get("n_mv") is not None), key=_dropoff)
    for key in PLOTTED_COMFORT if done else ():
        path_ = f"plots/comfort/{key}"
        stream.log(path_, rr.SeriesPoints(markers="circle", marker_sizes=3.0), static=True)
        stream.send_columns(
            path_,
            [rr.TimeColumn(TIMELINE, duration=np.array([_dropoff(r) for r in done]))],
            rr.Scalars.columns(scalars=np.array([r[key] for r in done], dtype=float)),
        )
    lines = ["| metric | value |", "|---|---|"]
    for key, value in _flat(out):
        lines.append(
            f"| {key} | {value:.4g} |" if isinstance(value, float) else f"| {key} | {value} |"
        )
    stream.log(
        "run/metrics",
        rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )
    blueprint = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="network and vehicles"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="plots/stations", name="waiting passengers"),
                rrb.TimeSeriesView(origin="plots/links", name="link flows [veh/h]"),
                rrb.TimeSeriesView(origin="plots/comfort", name="each trip's comfort"),
                rrb.TextDocumentView(origin="run/metrics", name="metrics"),
            ),
            column_shares=[3, 2],
        )
    )
    stream.save(str(path), default_blueprint=blueprint)
    stream.flush()


def _dropoff(trip: dict[str, Any]) -> float:
    return float(trip["dropoff_s"])


def _flat(out: dict[str, Any]) -> list[tuple[str, Any]]:
    """The run's metrics as ``key, value`` rows: the comfort summary's as ``comfort.KEY``
    (its mean, 95th percentile and worst), the per-link and per-merge tables left out."""
    rows: list[tuple[str, Any]] = []
    for key, value in out.items():
        if key in ("links", "merges"):
            continue
        if key == "comfort":
            for k, v in value.items():
                if isinstance(v, dict):
                    spread = " / ".join(f"{v[s]:.3g}" for s in ("mean", "p95", "max"))
                    rows.append((f"comfort.{k} (mean / p95 / max)", spread))
                else:
                    rows.append((f"comfort.{k}", "-" if v is None else v))
            continue
        rows.append((key, value))
    return rows


def _slug(name: str) -> str:
    """A name as one entity-path part (rerun splits on ``/`` and refuses spaces)."""
    import re

    return re.sub(r"[^A-Za-z0-9_-]", "_", name) or "_"
