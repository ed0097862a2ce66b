"""Every fleet trip's comfort indices (atn_viz/network/comfort.py): all trips scored at once
give each trip's numbers as the trip scored alone, the way a single ride is scored."""

from __future__ import annotations

import itertools
import warnings
from pathlib import Path

import numpy as np
import pytest

from atn_viz.network import comfort
from atn_viz.network.comfort import MIN_SAMPLES, TRIP_INDICES, TripSamples, trip_comfort
from atn_viz.network.file import load_network

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "guideways" / "network_demo.toml"


@pytest.fixture(scope="module")
def net():
    return load_network(DEMO)


def _ride(
    net, route: list[str], x0: float, length_m: float, t: np.ndarray
) -> list[tuple[float, int, float, float]]:
    """A vehicle from rest at ``x0`` on ``route[0]`` to rest ``length_m`` further (1 m/s²
    up to 9 m/s and down again), sampled at ``t``, as the fleet samples a trip: time,
    link, position along it, speed (onto the next link past each link's end)."""
    names = list(net.links)
    a, v_max = 1.0, 9.0
    v_top = min(v_max, np.sqrt(a * length_m))
    ramp = v_top / a
    cruise = max(0.0, (length_m - v_top * ramp) / v_top)
    tau = t - t[0]
    up, down = np.minimum(tau, ramp), np.clip(tau - ramp - cruise, 0.0, ramp)
    v = a * up - a * down
    s = 0.5 * a * up**2 + v_top * np.clip(tau - ramp, 0.0, cruise)
    s += v_top * down - 0.5 * a * down**2
    rows, link, x_link = [], 0, x0
    for ti, si, vi in zip(t.tolist(), s.tolist(), v.tolist(), strict=True):
        x = x0 + si
        while x - (x_link - x0) >= net.links[route[link]].length_m and link + 1 < len(route):
            x_link += net.links[route[link]].length_m
            link += 1
        rows.append((ti, names.index(route[link]), x - (x_link - x0), vi))
    return rows


def _trips(net) -> TripSamples:
    rng = np.random.default_rng(7)
    even = np.arange(0.0, 90.0, 0.25)
    jitter = np.cumsum(rng.uniform(0.05, 0.35, 400))  # uneven steps (filtered on a grid)
    samples = TripSamples()
    samples.rows = {
        0: _ride(net, ["loop_4", "loop_5"], 10.0, 600.0, 40.0 + even),
        3: _ride(net, ["loop_4", "loop_5"], 10.0, 600.0, 140.0 + even),  # the same stations
        5: _ride(net, ["spur_1", "spur_2"], 5.0, 400.0, 3.0 + 0.1 * np.arange(700)),
        6: _ride(net, ["siding_2"], 20.0, 200.0, 500.0 + jitter),
        8: _ride(net, ["loop_6", "loop_1"], 2400.0, 500.0, 7.0 + even),  # over the loop's end
        9: _ride(net, ["loop_1"], 0.0, 5.0, 60.0 + even[:12]),  # shorter than N_MV's block
        11: _ride(net, ["loop_2"], 0.0, 1.0, 60.0 + even[: MIN_SAMPLES - 1]),  # too short
    }
    return samples


def _scored_alone(net, rows: list[tuple[float, int, float, float]]) -> dict:
    """One trip scored by itself, as a single ride is: its own track, ``np.gradient`` and
    :func:`atn_viz.sim.ride_comfort.indices` (the simulator's path)."""
    from atn_viz.dynamics.general import cabin_kinematics
    from atn_viz.geometry.comfort import apparent_gravity
    from atn_viz.geometry.frames import dot
    from atn_viz.sim.ride import ride_vehicle
    from atn_viz.sim.ride_comfort import indices

    names = list(net.links)
    vehicle = ride_vehicle()
    l_c, g = vehicle.arm_length_m, vehicle.gravity_mps2
    table = np.array(rows)
    t, v = table[:, 0], table[:, 3]
    R, k, dk = np.empty((len(t), 3, 3)), np.empty((len(t), 3)), np.empty((len(t), 3))
    for i in np.unique(table[:, 1]).astype(int):
        at = table[:, 1] == i
        fr = net.links[names[i]].evaluate(table[at, 2])
        R[at], k[at], dk[at] = fr.R, fr.k_1pm, fr.dk_ds_1pm2
    S = tuple((R[:, i, 0], R[:, i, 1], R[:, i, 2]) for i in range(3))
    kk, dkk = tuple(k.T), tuple(dk.T)
    a = np.gradient(v, t)
    f_y, f_z = apparent_gravity(S, kk, v, g)
    q = np.arctan2(-f_y, f_z)
    q_dot = np.gradient(q, t)
    q_dd = np.gradient(q_dot, t)
    kin = cabin_kinematics(S, kk, dkk, v, np.cos(q), np.sin(q), q_dot, l_c)
    a_C = [a * kin.P[i] + q_dd * l_c * kin.Ay[i] + kin.a_C0[i] for i in range(3)]
    f = (a_C[0], a_C[1], a_C[2] + g)
    changing = np.abs(dkk[2]) > 1e-9
    edges = np.flatnonzero(np.diff(np.concatenate([[0], changing.astype(int), [0]])))
    transitions = [
        (float(t[i]), float(t[j - 1])) for i, j in zip(edges[::2], edges[1::2], strict=True)
    ]
    scored, _ = indices(
        t, dot(f, S[0]), dot(f, kin.Ay), dot(f, kin.Az), q_dot + v * kk[0], transitions
    )
    values = {**scored["iso2631"], **scored["en12299"]}
    return {key: values[key] for key in TRIP_INDICES}


def test_all_trips_at_once_score_each_trip_as_scored_alone(net):
    """Bit for bit: the batch's end-to-end samples, per-run gradients, one compiled filter
    call with its state cleared at each trip and the vectorised indices mix no trip with
    its neighbours (two trips over the same stations, a 0.1 s and an uneven sampling, a
    trip over a closed loop's end, one shorter than N_MV's 5 s block, one too short)."""
    samples = _trips(net)
    names = list(net.links)
    scores = trip_comfort(net, names, samples)
    assert set(scores) == {k for k, r in samples.rows.items() if len(r) >= MIN_SAMPLES}
    for k in scores:
        assert scores[k] == _scored_alone(net, samples.rows[k]), k
    assert scores[9]["n_mv"] is None and scores[0]["n_mv"] is not None
    assert scores[0]["p_ct_standing_pct"] is not None  # loop_4 → loop_5 has transitions
    # in another order, and each trip alone: the same numbers
    backwards = TripSamples()
    backwards.rows = dict(reversed(samples.rows.items()))
    assert trip_comfort(net, names, backwards) == scores
    for k in scores:
        one = TripSamples()
        one.rows = {k: samples.rows[k]}
        assert trip_comfort(net, names, one) == {k: scores[k]}


def test_gradients_by_runs_are_numpys_of_each_run():
    """``np.gradient`` of each run, even steps and uneven ones, down to two samples, runs
    starting where the one before ends."""
    rng = np.random.default_rng(2)
    runs = [
        np.arange(50) * 0.25,
        12.25 + np.cumsum(np.r_[0.0, rng.uniform(0.1, 0.4, 29)]),  # from where the first ends
        5.0 + np.arange(40) * 0.1,
        np.array([3.0, 3.5]),
        np.cumsum(rng.uniform(0.1, 0.4, 3)),
    ]
    t = np.concatenate(runs)
    f = rng.normal(size=t.size)
    starts = np.concatenate([[0], np.cumsum([r.size for r in runs])])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no division by the step from one run to the next
        got = comfort._gradient_runs(f, t, starts)
    for a, b in itertools.pairwise(starts):
        assert np.array_equal(got[a:b], np.gradient(f[a:b], t[a:b]))
