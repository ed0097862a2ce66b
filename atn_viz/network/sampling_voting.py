"""Sampling and Voting (``operate --dispatch sv``): proactive empty-vehicle redistribution
by sampled future requests, after Lees-Miller & Wilson, "Proactive empty vehicle
redistribution for personal rapid transit and taxis", Transportation Planning and
Technology 35(1), 2012 (docs/network.md, "Dispatch").

Every :data:`EVERY_S` the policy draws :data:`SAMPLES` futures of the requests over the next
:data:`HORIZON_S` (Poisson at each origin–destination pair's rate so far, after the
passengers already waiting), and in each one serves them greedily, in the order they come,
by the vehicle that could pick each up soonest: the free ones from where they stand or are
bound, those carrying to a station from its berth once they have set down, each one used
again from its passenger's destination. A free vehicle that a sample uses first at another
station than its own votes for going there; a parked one moves where more than
:data:`VOTE_SHARE` of the samples sent it (the paper's vote, with a threshold), the
front-most parked vehicle of its station going in its place. Assignment of the
passengers who wait is :class:`~atn_viz.network.dispatch.Nearest`'s (by planned arrival,
revisited every step), and so is where a vehicle pushed off a berth goes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from atn_viz.network.dispatch import Nearest, State
from atn_viz.network.fleet import Vehicle
from atn_viz.network.stations import in_platform, parked, send, stored

Array = NDArray[np.float64]

#: how often the samples are drawn and the votes counted, s of simulated time
EVERY_S = 10.0
#: futures drawn each time
SAMPLES = 12
#: how far ahead each one runs, s
HORIZON_S = 360.0
#: a vehicle moves where more than this share of the samples sent it
VOTE_SHARE = 0.8


class SamplingVoting(Nearest):
    """:class:`Nearest`'s assignment, and every :data:`EVERY_S` the free vehicles moved where
    sampled future requests vote to send them (Lees-Miller & Wilson 2012)."""

    name = "sv"

    def __init__(self, seed: int = 0) -> None:
        super().__init__()
        self._next_s = 0.0
        self._rng = np.random.default_rng(seed)
        self._seen = 0  # requests counted into the origin–destination rates so far
        self._od: Array | None = None
        self._T: Array | None = None

    def step(self, state: State, t: float) -> None:
        super().step(state, t)
        if t >= self._next_s:
            self._next_s = t + EVERY_S
            self.vote(state, t)

    # -- what the samples are drawn from --------------------------------------------------
    def station_times(self, state: State) -> Array:
        """``[i, j]``: from standing at station ``i``'s front berth to standing at ``j``'s,
        at the envelopes (0 on the diagonal), s."""
        if self._T is None:
            fleet = state.fleet
            n = len(fleet.station_names)
            T = np.zeros((n, n))
            for i, name in enumerate(fleet.station_names):
                st = fleet.stations[name]
                me = Vehicle([fleet.index[st.link]], st.position_m)
                for j in range(n):
                    if j != i:
                        T[i, j] = fleet.arrival_s(me, j, 0.0)
            self._T = T
        return self._T

    def rates(self, state: State, t: float) -> Array:
        """``[i, j]``: requests per second from station ``i`` to ``j`` so far (one request
        spread uniformly over the pairs as the prior)."""
        fleet = state.fleet
        n = len(fleet.station_names)
        if self._od is None:
            self._od = (np.ones((n, n)) - np.eye(n)) / max(n * (n - 1), 1)
        at = {name: k for k, name in enumerate(fleet.station_names)}
        demand = state.demand
        while self._seen < len(demand) and demand[self._seen].request_s <= t:
            trip = demand[self._seen]
            self._od[at[trip.origin], at[trip.destination]] += 1.0
            self._seen += 1
        return self._od / max(t, 60.0)

    # -- the vote ---------------------------------------------------------------------------
    def vote(self, state: State, t: float) -> None:
        """Draw the samples, count the votes and move the free vehicles they send."""
        fleet, vs = state.fleet, state.vs
        names = fleet.station_names
        n = len(names)
        at = {name: k for k, name in enumerate(names)}
        T = self.station_times(state)
        rate = self.rates(state, t)
        dwell = np.array([fleet.stations[name].dwell_s for name in names])
        # the vehicles a sample may use: where (station) and when (s from now) each is free
        where, when, movable = [], [], []
        for i, me in enumerate(vs):
            if me.trip is None and me.next_trip is None:
                if me.station is None:
                    continue  # (not yet bound anywhere: the base policy sends it to park)
                k = at[me.station]
                where.append(k)
                ready = fleet.arrival_s(me, k, t) if me.target is not None else 0.0
                when.append(max(ready, me.dwell_until - t))
                movable.append(me.target is None and me.dwell_until <= t)
            elif me.carrying and me.trip is not None and me.next_trip is None:
                k = at[state.demand[me.trip].destination]
                where.append(k)
                when.append(state.ready_s(i, k, t))
                movable.append(False)
        if not where:
            return
        pending = [
            (0.0, at[trip.origin], at[trip.destination])
            for queue in state.waiting.values()
            for trip in (state.demand[k] for k in queue)
            if trip.vehicle is None
        ]
        votes = np.zeros((len(where), n))
        future = Requests(rate)
        samples = [pending + future.sample(self._rng, HORIZON_S) for _ in range(SAMPLES)]
        first = first_use(np.array(where), np.array(when), samples, T, dwell)
        used = first >= 0
        np.add.at(votes, (np.nonzero(used)[1], first[used]), 1.0)
        # each vote moves one vehicle from its station: the front-most one parked there
        # and ready (a rear one leaving would push those ahead of it off their berths)
        moves: dict[tuple[int, int], int] = {}
        for c in np.flatnonzero(np.array(movable)):
            j = int(np.argmax(votes[c]))
            if j != where[c] and votes[c, j] > VOTE_SHARE * SAMPLES:
                moves[(where[c], j)] = moves.get((where[c], j), 0) + 1
        for (k, j), count in moves.items():
            standing = [
                me
                for me in vs
                if parked(me)
                and me.station == names[k]
                and me.dwell_until <= t
                and (in_platform(fleet, me) or stored(fleet, me))
            ]
            for me in sorted(standing, key=lambda v: -v.x)[:count]:
                send(fleet, me, names[j])


def sample_requests(
    rng: np.random.Generator, rate: Array, horizon_s: float
) -> list[tuple[float, int, int]]:
    """One future of the requests over ``horizon_s``: ``(time_s, origin, destination)``,
    Poisson at ``rate[origin, destination]`` per second, in the order they come."""
    return Requests(rate).sample(rng, horizon_s)


class Requests:
    """What :func:`sample_requests` draws from, of one table of rates (made once for all
    the samples drawn from it)."""

    def __init__(self, rate: Array):
        self.total = float(rate.sum())
        if self.total > 0.0:
            self.pairs = np.argwhere(rate > 0)
            self.p = rate[rate > 0] / self.total

    def sample(self, rng: np.random.Generator, horizon_s: float) -> list[tuple[float, int, int]]:
        """:func:`sample_requests`."""
        if self.total <= 0.0:
            return []
        m = int(rng.poisson(self.total * horizon_s))
        times = np.sort(rng.uniform(0.0, horizon_s, m))
        od = self.pairs[rng.choice(len(self.pairs), m, p=self.p)]
        return list(zip(times.tolist(), od[:, 0].tolist(), od[:, 1].tolist(), strict=True))


def first_use(
    where: NDArray[np.int64],
    when_s: Array,
    samples: list[list[tuple[float, int, int]]],
    T: Array,
    dwell_s: Array,
) -> NDArray[np.int64]:
    """Serve each sample's requests (``(time_s, origin, destination)`` in the order they
    come) greedily, each by the vehicle that could pick it up soonest, all samples at once,
    and return the station each vehicle serves first in each (−1: none).

    Parameters
    ----------
    where : ndarray, shape (c,)
        the station each vehicle is free at
    when_s : ndarray, shape (c,)
        when it is free there, s from now
    samples : list of ``s`` lists of requests
    T : ndarray, shape (n, n)
        station to station at the envelopes, s (0 on the diagonal)
    dwell_s : ndarray, shape (n,)
        each station's dwell: boarding at the origin, setting down at the destination

    Returns
    -------
    ndarray, shape (s, c)
    """
    S, c = len(samples), len(where)
    m = max((len(r) for r in samples), default=0)
    req = np.zeros((S, m, 3))
    valid = np.zeros((S, m), dtype=bool)
    for k, sample in enumerate(samples):
        if sample:
            req[k, : len(sample)] = sample
            valid[k, : len(sample)] = True
    at = np.tile(where, (S, 1))
    free = np.tile(when_s.astype(float), (S, 1))
    first = np.full((S, c), -1, dtype=np.int64)
    rows = np.arange(S)
    times, origins, destinations = (
        req[:, :, 0],
        req[:, :, 1].astype(np.int64),
        req[:, :, 2].astype(np.int64),
    )
    # the requests every sample has (most: the shorter ones' first)
    every = np.asarray(valid.all(axis=0)).tolist()
    for q in range(m):
        t_r, o, d = times[:, q], origins[:, q], destinations[:, q]
        pickup = np.maximum(free + T[at, o[:, None]], t_r[:, None])
        best = pickup.argmin(axis=1)
        if every[q]:
            r, b = rows, best
        else:
            ok = valid[:, q]
            r, b, o, d = rows[ok], best[ok], o[ok], d[ok]
        fresh = first[r, b] < 0
        first[r[fresh], b[fresh]] = o[fresh]
        free[r, b] = pickup[r, b] + dwell_s[o] + T[o, d] + dwell_s[d]
        at[r, b] = d
    return first
