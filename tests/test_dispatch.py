"""Dispatch policies (atn_viz/network/dispatch.py, atn_viz/network/sampling_voting.py):
each one chosen by name, the Sampling-and-Voting pieces on a tiny network of three
stations, determinism, and each proactive policy against ``nearest`` where the requests
all come from one station."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from atn_viz.network.dispatch import POLICIES, policy
from atn_viz.network.file import load_network
from atn_viz.network.operate import Operation, operate
from atn_viz.network.sampling_voting import SamplingVoting, first_use, sample_requests

GUIDEWAYS = Path(__file__).resolve().parent.parent / "guideways"

#: three stations on a one-way loop, A -> B 60 s, B -> C 60 s, C -> A 60 s
T3 = np.array([[0.0, 60.0, 120.0], [120.0, 0.0, 60.0], [60.0, 120.0, 0.0]])
DWELL3 = np.array([30.0, 30.0, 30.0])


@pytest.fixture(scope="module")
def net():
    return load_network(GUIDEWAYS / "network_demo.toml")


def test_every_policy_is_made_by_its_name():
    assert set(POLICIES) == {"nearest", "dtp", "sv"}
    for name in POLICIES:
        assert policy(name).name == name
    assert isinstance(policy("sv"), SamplingVoting)


def test_first_use_serves_each_request_by_the_soonest_vehicle():
    """Two vehicles at A (one free now, one in 50 s), one at C; requests at B at 0 s and
    at A at 10 s. B's is picked up soonest by the one free at A now (60 s, against 110 s
    and C's 120 s); A's by the one free there in 50 s (50 s, against C's 60 s and the
    first one, back from C at 60 + 30 + 60 + 30 + 60 = 240 s)."""
    where = np.array([0, 0, 2])
    when = np.array([0.0, 50.0, 0.0])
    first = first_use(where, when, [[(0.0, 1, 2), (10.0, 0, 1)]], T3, DWELL3)
    assert first.tolist() == [[1, 0, -1]]
    # a third request at B at 20 s: C's vehicle (120 s), against the first one (free at C
    # at 180 s, then 120 s to B) and the second (free at B at 50 + 30 + 60 + 30 = 170 s)
    three = [(0.0, 1, 2), (10.0, 0, 1), (20.0, 1, 0)]
    first = first_use(where, when, [three], T3, DWELL3)
    assert first.tolist() == [[1, 0, 1]]
    # samples served side by side are each served as if alone (one empty, one shorter)
    first = first_use(where, when, [three, [], three[:1]], T3, DWELL3)
    assert first.tolist() == [[1, 0, 1], [-1, -1, -1], [1, -1, -1]]


def test_sampled_requests_follow_the_rates():
    """Poisson at the pairs' rates: 2,000 s of 0.05 /s from A to B and 0.01 /s from C to A
    gives about 100 and 20 (within 4 standard deviations), in time order, no others."""
    rate = np.zeros((3, 3))
    rate[0, 1], rate[2, 0] = 0.05, 0.01
    reqs = sample_requests(np.random.default_rng(3), rate, 2000.0)
    times = [r[0] for r in reqs]
    assert times == sorted(times) and 0.0 <= times[0] and times[-1] <= 2000.0
    pairs = [(o, d) for _, o, d in reqs]
    assert set(pairs) <= {(0, 1), (2, 0)}
    ab, ca = pairs.count((0, 1)), pairs.count((2, 0))
    print(f"A->B {ab} (expected 100), C->A {ca} (expected 20)")
    assert abs(ab - 100) <= 4 * 10 and abs(ca - 20) <= 4 * np.sqrt(20)


def test_sv_is_deterministic(net):
    names = list(net.stations)
    trips = [(names[k % 4], names[(k + 1 + k % 3) % 4], 20.0 * k) for k in range(30)]
    runs = [operate(net, Operation.of(net, 12, 700.0, "sv"), trips) for _ in range(2)]
    for out in runs:
        out.pop("wall_s")
    assert runs[0] == runs[1]
    assert runs[0]["trips_completed"] > 20


@pytest.mark.parametrize("name", ["dtp", "sv"])
def test_a_proactive_policy_beats_nearest_where_requests_come_from_one_station(net, name):
    """Every request from one station (30 in 450 s, to the other three in turn): a
    proactive policy sends vehicles there before they are asked for."""
    names = list(net.stations)
    trips = [(names[0], names[1 + k % 3], 15.0 * k) for k in range(30)]
    waits = {}
    for p in ("nearest", name):
        out = operate(net, Operation.of(net, 12, 900.0, p), trips)
        assert out["dispatch"] == p and out["min_gap_ratio"] >= 1.0
        waits[p] = out["wait_time_mean_s"]
    print(f"mean wait: nearest {waits['nearest']:.1f} s, {name} {waits[name]:.1f} s")
    assert waits[name] < waits["nearest"]


def test_a_vehicle_sent_to_a_siding_gives_up_its_place_at_the_merge_past_it(net):
    """Before the demo's diverge d1 (loop_6 into loop_1 or siding_1; both meet again at m1),
    a vehicle on its way through m1 by loop_1 holds a place in m1's order. Sent to North
    Gate (on siding_1, before m1) it no longer passes m1 and gives the place up (it kept it
    while its route touched one of m1's branches, and the vehicle behind it in the order
    was handed a gap below the brick-wall gap: ratio 0.56 on the 20-station network); sent
    to Library, further on by loop_1 through m1, it keeps it."""
    from atn_viz.network.fleet import Fleet, Vehicle
    from atn_viz.network.stations import send

    fleet = Fleet(net, Operation.of(net, 1, 60.0))
    ix = fleet.index
    m1 = next(m for m, node in fleet.merges.items() if node.name == "m1")
    for station, keeps in (("North Gate", False), ("Library", True)):
        me = Vehicle([ix["loop_6"], ix["loop_1"], ix["loop_2"]], 1.0, index=0)
        me.reserved = {m1: 0}
        send(fleet, me, station)
        assert me.route[:2] == [
            ix["loop_6"],
            ix["siding_1" if station == "North Gate" else "loop_1"],
        ]
        assert (m1 in me.reserved) is keeps


def test_a_vehicle_standing_at_the_platform_takes_over_a_passenger_booked_on_one_on_its_way(
    net,
):
    """A passenger booked on a vehicle still carrying someone to their station, 2 km away,
    is taken over by a free vehicle standing at their platform that was free before (one
    pushed off a berth elsewhere that parked there): before, only a vehicle that had just
    come free could take a passenger over, and this one stood beside them until the other
    had come and set down."""
    from atn_viz.network.dispatch import Nearest, State
    from atn_viz.network.fleet import Fleet, Trip, Vehicle

    fleet = Fleet(net, Operation.of(net, 2, 60.0))
    a, b = fleet.station_names[0], fleet.station_names[1]
    st = fleet.stations[a]
    main = next(i for i, s in enumerate(fleet.succ) if fleet.index[st.link] in s)
    inbound = Vehicle([main], 0.0, v=10.0, trip=0, carrying=True, idle=False, index=0)
    inbound.station = a
    inbound.route = fleet.route_via(main, fleet.index[st.link])
    inbound.target = (fleet.index[st.link], st.position_m)
    standing = Vehicle([fleet.index[st.link]], st.position_m, station=a, index=1)
    demand = [Trip(b, a, 0.0, pickup_s=0.0), Trip(a, b, 5.0)]
    state = State(fleet, [inbound, standing], demand, {a: [1], b: []})
    state.book(0, 1)
    booked_s = state.ready_s(0, 0, 10.0)
    assert booked_s > 60.0  # its ride and the set-down
    nearest = Nearest()
    nearest._free = {1}  # free at the last step too: not one that has just come free
    nearest.step(state, 10.0)
    assert demand[1].vehicle == 1 and standing.trip == 1
    assert inbound.next_trip is None  # its booking went
    print(f"booked on one {booked_s:.0f} s away; taken over by the one at the platform")


def test_a_standing_candidate_is_asked_afresh_once_it_stands_elsewhere(net):
    """The soonest of the candidates standing ready is kept from step to step while the same
    ones stand where they stood: one that stood at the far station, too far to take over a
    passenger booked on an empty vehicle on its way, and then stands at the passenger's own
    platform takes them over at the next step (kept by the vehicles' numbers alone, the
    far station's arrival would still be the soonest)."""
    from atn_viz.network.dispatch import Nearest, State
    from atn_viz.network.fleet import Fleet, Trip, Vehicle

    fleet = Fleet(net, Operation.of(net, 2, 60.0))
    a = fleet.station_names[0]
    st = fleet.stations[a]
    main = next(i for i, s in enumerate(fleet.succ) if fleet.index[st.link] in s)
    on_way = Vehicle([main], 0.0, v=10.0, index=0)
    # the station from whose front berth the way to a's is longest
    far = max(
        fleet.station_names[1:],
        key=lambda n: fleet.arrival_s(
            Vehicle([fleet.index[fleet.stations[n].link]], fleet.stations[n].position_m), 0, 0.0
        ),
    )
    standing = Vehicle(
        [fleet.index[fleet.stations[far].link]],
        fleet.stations[far].position_m,
        station=far,
        index=1,
    )
    demand = [Trip(a, far, 0.0)]
    state = State(fleet, [on_way, standing], demand, {name: [] for name in fleet.station_names})
    state.waiting[a].append(0)
    state.assign(0, 0, a)
    booked_s, far_s = state.ready_s(0, 0, 10.0), fleet.arrival_s(standing, 0, 10.0)
    print(f"booked vehicle {booked_s:.1f} s away, the free one at {far} {far_s:.1f} s")
    assert far_s > booked_s - 5.0 and booked_s > 10.0  # no take-over from there
    nearest = Nearest()
    nearest._free = {1}
    nearest.step(state, 10.0)
    assert demand[0].vehicle == 0
    standing.route, standing.x, standing.station = [fleet.index[st.link]], st.position_m, a
    nearest.step(state, 10.25)
    assert demand[0].vehicle == 1 and standing.trip == 0 and on_way.trip is None


def test_a_standing_vehicles_arrival_is_the_same_float_with_its_way_kept(net):
    """A vehicle standing in its dwell: its way from where it stands is kept (by link and
    place) and its wait added to it, in the order a fresh computation adds them; the same
    spots asked with one wait and then another give, bit for bit, what a fleet asked with the
    second wait alone gives (a kept arrival would carry the first wait)."""
    from atn_viz.network.fleet import Fleet, Vehicle

    op = Operation.of(net, 1, 60.0)
    kept, fresh = Fleet(net, op), Fleet(net, op)
    spots = [
        (link, x)
        for link in range(len(kept.names))
        for x in np.linspace(0.0, kept.length_m[link], 7).tolist()
    ]
    t = 100.0
    for link, x in spots:
        for k in range(len(kept.station_names)):
            kept.arrival_s(Vehicle([link], x, dwell_until=t + 7.3), k, t)
    same = 0
    for link, x in spots:
        for k in range(len(kept.station_names)):
            for dwell_until in (t + 0.9, t - 1.0):  # in its dwell, and its dwell over
                me = Vehicle([link], x, dwell_until=dwell_until)
                got, want = kept.arrival_s(me, k, t), fresh.arrival_s(me, k, t)
                assert got == want, (link, x, k, dwell_until)
                same += 1
    print(f"{same} arrivals of {len(spots)} spots identical to a fresh fleet's")


def test_nearest_keeps_its_free_set_as_the_fleets(net, monkeypatch):
    """Nearest keeps the set of free vehicles revisit and match leave (not the fleet read
    again) and looks for vehicles to send to park among those free before them: on a busy
    10 minutes of the demo the kept set is :meth:`State.free` after every step's match, and
    every parked vehicle was free before revisit."""
    from atn_viz.network import dispatch
    from atn_viz.network.operate import random_trips
    from atn_viz.network.stations import parked

    match, take_up = dispatch.Nearest.match, dispatch.State.take_up_bookings
    seen = {"steps": 0, "before": []}

    def taken_up(self):
        seen["before"] = take_up(self)
        return seen["before"]

    def checked(self, state, t, free):
        match(self, state, t, free)
        assert free == set(state.free(t)), t
        assert {i for i, v in enumerate(state.vs) if parked(v)} <= set(seen["before"]), t
        seen["steps"] += 1

    monkeypatch.setattr(dispatch.State, "take_up_bookings", taken_up)
    monkeypatch.setattr(dispatch.Nearest, "match", checked)
    trips = random_trips(net, 600.0, 600.0, 1)
    out = operate(net, Operation.of(net, 40, 600.0), trips)
    assert seen["steps"] == 2400 and out["trips_completed"] > 30
