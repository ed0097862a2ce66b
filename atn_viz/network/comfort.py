"""Every fleet trip's comfort indices, ISO 2631-1 and EN 12299 (docs/network.md, "Metrics").

A trip is scored from the vehicle's own motion, sampled every fleet step from the moment it
leaves the origin's berth to the moment it stands at the destination's: its speed along the
links it rode and the track there. The cabin is taken on its tilt setpoint ``q_ref`` of
docs/model.md at every instant (what the feedback-linearised tilt controller holds without
gusts or friction), and its specific force is the cabin's of docs/model.md "Kinematics"
with that tilt, its rate and its acceleration. ``operate --ride K`` rides one trip with the
full dynamics instead (gusts, friction, the real tilt), at the cost of a simulation.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from atn_viz.network.model import Network

Array = NDArray[np.float64]

#: the per-trip indices ``operate --csv`` and ``--json`` carry (ISO 2631-1, EN 12299)
TRIP_INDICES = (
    "awd_x_mps2",
    "awd_y_mps2",
    "awk_z_mps2",
    "msdv_z_mps1_5",
    "n_mv",
    "p_ct_standing_pct",
)
#: a trip needs this many samples to be scored
MIN_SAMPLES = 8


class TripSamples:
    """Each carrying trip's motion: time, link, position along it and speed, every step."""

    def __init__(self) -> None:
        self.rows: dict[int, list[tuple[float, int, float, float]]] = {}

    def add(self, trip: int, t: float, link: int, x: float, v: float) -> None:
        rows = self.rows.get(trip)
        if rows is None:
            rows = self.rows[trip] = []
        rows.append((t, link, x, v))


def trip_comfort(net: Network, names: list[str], samples: TripSamples) -> dict[int, dict[str, Any]]:
    """:data:`TRIP_INDICES` of every sampled trip (``None`` where a trip is too short)."""
    from atn_viz.dynamics.general import cabin_kinematics
    from atn_viz.geometry.comfort import apparent_gravity
    from atn_viz.geometry.frames import dot
    from atn_viz.sim.ride import ride_vehicle
    from atn_viz.sim.ride_comfort import indices

    trips = [k for k, r in samples.rows.items() if len(r) >= MIN_SAMPLES]
    if not trips:
        return {}
    vehicle = ride_vehicle()
    l_c, g = vehicle.arm_length_m, vehicle.gravity_mps2
    counts = [len(samples.rows[k]) for k in trips]
    table = np.fromiter(
        itertools.chain.from_iterable(row for k in trips for row in samples.rows[k]),
        float,
        4 * sum(counts),
    ).reshape(-1, 4)
    R, k, dk = _track_at(net, names, table[:, 1].astype(int), table[:, 2])
    out: dict[int, dict[str, Any]] = {}
    start = 0
    for trip, n in zip(trips, counts, strict=True):
        sel = slice(start, start + n)
        start += n
        t, v = table[sel, 0], table[sel, 3]
        Sx, Sy, Sz = ((R[sel, i, 0], R[sel, i, 1], R[sel, i, 2]) for i in range(3))
        rows = (Sx, Sy, Sz)
        kk = (k[sel, 0], k[sel, 1], k[sel, 2])
        dkk = (dk[sel, 0], dk[sel, 1], dk[sel, 2])
        a = np.gradient(v, t)
        f_y, f_z = apparent_gravity(rows, kk, v, g)
        q = np.arctan2(-f_y, f_z)  # the tilt setpoint (docs/model.md)
        q_dot = np.gradient(q, t)
        q_dd = np.gradient(q_dot, t)
        kin = cabin_kinematics(rows, kk, dkk, v, np.cos(q), np.sin(q), q_dot, l_c)
        a_C = [a * kin.P[i] + q_dd * l_c * kin.Ay[i] + kin.a_C0[i] for i in range(3)]
        f = (a_C[0], a_C[1], a_C[2] + g)  # a_C − g_vec
        roll = q_dot + v * kk[0]
        scored, _ = indices(
            t,
            dot(f, rows[0]),
            dot(f, kin.Ay),
            dot(f, kin.Az),
            roll,
            _transitions(t, np.abs(dkk[2]) > 1e-9),
        )
        iso, en = scored["iso2631"], scored["en12299"]
        values = {**iso, **{key: en[key] for key in ("n_mv", "p_ct_standing_pct")}}
        out[trip] = {key: values[key] for key in TRIP_INDICES}
    return out


def _track_at(
    net: Network, names: list[str], link: NDArray[np.int64], x: Array
) -> tuple[Array, Array, Array]:
    """The frame ``R``, curvature and its rate at ``x`` on each sample's link: every
    guideway evaluated once for the samples on all its links (in each link's sample order)."""
    order = np.argsort(link, kind="stable")
    bounds = np.searchsorted(link[order], np.arange(len(names) + 1))
    runs: dict[int, list[NDArray[np.int64]]] = {}
    stations: dict[int, list[Array]] = {}
    guideways = {}
    for i in range(len(names)):
        if bounds[i + 1] > bounds[i]:
            at = order[bounds[i] : bounds[i + 1]]
            ln = net.links[names[i]]
            guideways[id(ln.guideway)] = ln.guideway
            runs.setdefault(id(ln.guideway), []).append(at)
            stations.setdefault(id(ln.guideway), []).append(ln.stations(x[at]))
    R = np.empty((len(x), 3, 3))
    k = np.empty((len(x), 3))
    dk = np.empty((len(x), 3))
    for key, g in guideways.items():
        fr = g.evaluate(np.concatenate(stations[key]))
        at = np.concatenate(runs[key])
        R[at], k[at], dk[at] = fr.R, fr.k_1pm, fr.dk_ds_1pm2
    return R, k, dk


def _transitions(t: Array, changing: NDArray[np.bool_]) -> list[tuple[float, float]]:
    """The times of each run of samples on a stretch where the curvature changes."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], changing.astype(int), [0]])))
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def summary(scores: dict[int, dict[str, Any]]) -> dict[str, Any]:
    """``operate --json``'s ``comfort``: mean, 95th percentile and worst of each index."""
    out: dict[str, Any] = {"trips_scored": len(scores), "tilt": "setpoint"}
    for key in TRIP_INDICES:
        values = [s[key] for s in scores.values() if s[key] is not None and math.isfinite(s[key])]
        out[key] = (
            {
                "mean": float(np.mean(values)),
                "p95": float(np.percentile(values, 95)),
                "max": float(np.max(values)),
            }
            if values
            else None
        )
    return out
