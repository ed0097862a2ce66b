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
Vec = tuple[Array, Array, Array]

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
    """:data:`TRIP_INDICES` of every sampled trip (``None`` where a trip is too short).

    All trips at once: their samples end to end, the kinematics of all of them in one
    pass of array operations, every trip's filters in one compiled call
    (:func:`~atn_viz.sim.ride_comfort.indices_runs`): each trip's numbers as if scored
    alone (a test)."""
    from atn_viz.sim.ride import ride_vehicle
    from atn_viz.sim.ride_comfort import indices_runs

    trips = [k for k, r in samples.rows.items() if len(r) >= MIN_SAMPLES]
    if not trips:
        return {}
    vehicle = ride_vehicle()
    counts = [len(samples.rows[k]) for k in trips]
    chain = itertools.chain.from_iterable
    table = np.fromiter(
        chain(chain(samples.rows[k] for k in trips)), float, 4 * sum(counts)
    ).reshape(-1, 4)
    t, link, x, v = table.T.copy()  # (each a contiguous column)
    starts = np.concatenate([[0], np.cumsum(counts)])
    track = _track_at(net, names, link.astype(int), x)
    force = _cabin_force(track, t, v, starts, vehicle.arm_length_m, vehicle.gravity_mps2)
    changing = np.abs(track[14]) > 1e-9  # dk_z/ds: a curve transition
    ax, ay, az, roll = force
    scored = indices_runs(t, ax, ay, az, roll, starts, _transitions(t, changing, starts))
    out: dict[int, dict[str, Any]] = {}
    for trip, one in zip(trips, scored, strict=True):
        iso, en = one["iso2631"], one["en12299"]
        values = {**iso, **{key: en[key] for key in ("n_mv", "p_ct_standing_pct")}}
        out[trip] = {key: values[key] for key in TRIP_INDICES}
    return out


#: samples the cabin's kinematics take at a time (their dozens of temporaries stay in cache)
BLOCK = 8192


def _cabin_force(
    track: Array, t: Array, v: Array, starts: NDArray[np.intp], l_c: float, g: float
) -> Array:
    """The cabin's specific force along ``Ax, Ay, Az`` and its roll velocity in the world
    (shape (4, n)) with the tilt on its setpoint, at every sample of the runs
    ``starts[r]:starts[r + 1]`` (``track`` of :func:`_track_at`): the derivatives in time
    run by run, the rest sample by sample, :data:`BLOCK` samples at a time."""
    from atn_viz.dynamics.general import cabin_kinematics
    from atn_viz.geometry.comfort import apparent_gravity
    from atn_viz.geometry.frames import dot

    def rows(at: slice) -> tuple[Vec, Vec, Vec]:
        """``Sx, Sy, Sz`` at the samples ``at``, each its three world components."""
        Sx, Sy, Sz = (track[3 * i : 3 * i + 3, at] for i in range(3))
        return (Sx[0], Sx[1], Sx[2]), (Sy[0], Sy[1], Sy[2]), (Sz[0], Sz[1], Sz[2])

    whole = slice(None)
    a = _gradient_runs(v, t, starts)
    f_y, f_z = apparent_gravity(rows(whole), (track[9], track[10], track[11]), v, g)
    q = np.arctan2(-f_y, f_z)  # the tilt setpoint (docs/model.md)
    q_dot = _gradient_runs(q, t, starts)
    q_dd = _gradient_runs(q_dot, t, starts)
    out = np.empty((4, t.size))
    for first in range(0, t.size, BLOCK):
        at = slice(first, first + BLOCK)
        S = rows(at)
        k = (track[9, at], track[10, at], track[11, at])
        dk = (track[12, at], track[13, at], track[14, at])
        vb, qb, qd = v[at], q[at], q_dot[at]
        kin = cabin_kinematics(S, k, dk, vb, np.cos(qb), np.sin(qb), qd, l_c)
        a_C = [a[at] * kin.P[i] + q_dd[at] * l_c * kin.Ay[i] + kin.a_C0[i] for i in range(3)]
        f = (a_C[0], a_C[1], a_C[2] + g)  # a_C − g_vec
        out[0, at], out[1, at], out[2, at] = dot(f, S[0]), dot(f, kin.Ay), dot(f, kin.Az)
        out[3, at] = qd + vb * k[0]
    return out


def _gradient_runs(f: Array, t: Array, starts: NDArray[np.intp]) -> Array:
    """``np.gradient(f[run], t[run])`` of each run ``starts[r]:starts[r + 1]`` (at least two
    samples each), all runs at once and the same numbers: central differences inside a
    run (numpy's even-step form where the run's steps are all equal, its uneven one
    elsewhere), one-sided at each run's ends."""
    first, last = starts[:-1], starts[1:] - 1
    dt = np.diff(t)  # dt[i] = t[i + 1] − t[i]; dt[last[r]] crosses to the next run
    out = np.empty_like(f)
    # inside the runs, at i: the steps dt[i − 1] and dt[i]; the step from one run to the
    # next (which may be 0) is replaced by one of the run's own, where it only enters
    # values each run's ends overwrite
    step = dt.copy()
    step[last[:-1]] = dt[first[:-1]]
    uniform = np.minimum.reduceat(step, first) == np.maximum.reduceat(step, first)
    inner = (f[2:] - f[:-2]) / (2.0 * step[1:])
    if not np.all(uniform):
        uneven = np.repeat(~uniform, np.diff(starts))[1:-1]
        dx1, dx2 = step[:-1][uneven], step[1:][uneven]
        a = -(dx2) / (dx1 * (dx1 + dx2))
        b = (dx2 - dx1) / (dx1 * dx2)
        c = dx1 / (dx2 * (dx1 + dx2))
        inner[uneven] = a * f[:-2][uneven] + b * f[1:-1][uneven] + c * f[2:][uneven]
    out[1:-1] = inner
    out[first] = (f[first + 1] - f[first]) / dt[first]
    out[last] = (f[last] - f[last - 1]) / dt[last - 1]
    return out


def _track_at(net: Network, names: list[str], link: NDArray[np.int64], x: Array) -> Array:
    """The frame ``R`` (rows ``Sx, Sy, Sz``), the curvature ``k`` and its rate ``dk/ds`` at
    ``x`` on each sample's link, as rows (shape (15, n): ``R`` row by row, then ``k``,
    ``dk/ds``): every guideway evaluated once at the distinct stations of all the samples
    on its links (vehicles standing, or started alike, share many)."""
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
    tracks = []
    where = np.empty(len(x), dtype=np.intp)  # each sample's column of the tracks
    columns = 0
    for key, g in guideways.items():
        distinct, each = np.unique(np.concatenate(stations[key]), return_inverse=True)
        fr = g.evaluate(distinct)
        tracks.append(np.concatenate([fr.R.reshape(-1, 9).T, fr.k_1pm.T, fr.dk_ds_1pm2.T]))
        where[np.concatenate(runs[key])] = each + columns
        columns += distinct.size
    return np.take(np.concatenate(tracks, axis=1), where, axis=1)


def _transitions(
    t: Array, changing: NDArray[np.bool_], starts: NDArray[np.intp]
) -> list[list[tuple[float, float]]]:
    """The times of each run of samples on a stretch where the curvature changes, for each
    trip ``starts[r]:starts[r + 1]`` (a run ends where its trip does)."""
    n = changing.size
    at_start = np.zeros(n, dtype=bool)
    at_start[starts[:-1]] = True
    at_end = np.zeros(n, dtype=bool)
    at_end[starts[1:] - 1] = True
    before = np.concatenate([[False], changing[:-1]]) & ~at_start
    after = np.concatenate([changing[1:], [False]]) & ~at_end
    a = np.flatnonzero(changing & ~before)
    b = np.flatnonzero(changing & ~after)
    trip = np.searchsorted(starts, a, side="right") - 1
    out: list[list[tuple[float, float]]] = [[] for _ in range(starts.size - 1)]
    for r, t0, t1 in zip(trip.tolist(), t[a].tolist(), t[b].tolist(), strict=True):
        out[r].append((t0, t1))
    return out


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
