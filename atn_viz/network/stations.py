"""Stations (docs/network.md, "Stations"): sending a vehicle to one, its berths (every one
loads and unloads), arriving, and deciding before the diverge whether there is room (a
wave-off only when nothing else can make it)."""

from __future__ import annotations

import itertools
import math

from atn_viz.network.fleet import Fleet, Trip, Vehicle, distance_to
from atn_viz.network.model import Station
from atn_viz.network.motion import stop_distance

#: a vehicle decides whether to enter its station's siding this far before the diverge, m
WAVE_OFF_DECIDE_M = 120.0
#: a siding's queue behind its platform reaches back no nearer its start than this, m (a
#: vehicle standing nearer the diverge would stand beside the main line: the demo's beams
#: are 2.5 m apart 33–34 m after each diverge)
QUEUE_CLEAR_M = 40.0
#: places of a siding a free vehicle leaves to the working ones (it may stand in the rest)
WORKING_RESERVE = 3
#: how near a berth's mark a standing vehicle is at that berth, m
AT_BERTH_M = 1e-6


def send(fleet: Fleet, me: Vehicle, st: str) -> None:
    """Bound for station ``st`` (its front berth: :func:`retarget` moves the stop back to the
    first free berth on the way in); slots at merges no longer on its way are given up. A
    vehicle standing at a berth rides the plan from that berth."""
    station = fleet.stations[st]
    link = fleet.index[station.link]
    at_berth = in_platform(fleet, me) and me.station != st
    old_route = list(me.route)
    keep = me.route[: committed_links(fleet, me)]
    if keep[-1] == link and (len(keep) > 1 or fleet.can_stop(me, station.position_m)):
        me.route = keep
    else:
        me.route = keep[:-1] + fleet.route_via(keep[-1], link)
    me.route_rev += 1
    me.plan = None  # off any plan (moving, or not at a berth) it runs the envelope
    if at_berth:
        me.plan = fleet.plan(me.route, me.x, station.position_m)
        me.ran_m, me.behind_m = 0.0, 0.0
    me.target = (link, station.position_m)
    me.to_go_m = distance_to(me, fleet, *me.target)
    me.station = st
    give_up_slots(fleet, me, old_route)


def committed_links(fleet: Fleet, me: Vehicle) -> int:
    """How many links of its route a vehicle must keep when it changes its route: those it
    reaches within its comfortable braking distance (it cannot take another branch at a
    diverge it could not stop before: a queue there would be a wall)."""
    op = fleet.op
    reach = me.v * me.v / (2 * op.decel_mps2) + op.berth_spacing_m
    d = fleet.length[me.route[0]] - me.x
    k = 1
    while d < reach and k < len(me.route):
        d += fleet.length[me.route[k]]
        k += 1
    return k


def give_up_slots(fleet: Fleet, me: Vehicle, old_route: list[int] | None = None) -> None:
    """After a change of route: the merge slots no longer on the vehicle's way go (the
    merge control reads ``reserved``; :mod:`atn_viz.network.merges` drops them). A slot
    stays only where the new route passes through the merge by the branch the old one
    did (before, one kept while its route touched a branch: a vehicle sent to a station on
    the siding before a merge kept its place there in the main line's order, and the one
    behind it in the order was handed a gap that fell below the brick-wall gap at once)."""
    for m in list(me.reserved):
        through = _through(fleet, m, me.route)
        if through is None or (old_route is not None and through != _through(fleet, m, old_route)):
            del me.reserved[m]


def _through(fleet: Fleet, m: int, route: list[int]) -> int | None:
    """The in-link by which ``route`` passes through merge ``m`` (``None``: it does not)."""
    node = fleet.merges[m]
    ins = {fleet.index[n] for n in node.ins}
    outs = {fleet.index[n] for n in node.outs}
    for a, b in itertools.pairwise(route):
        if a in ins and b in outs:
            return a
    return None


def in_platform(fleet: Fleet, me: Vehicle) -> bool:
    """Whether the vehicle stands at one of its station's berths."""
    if me.station is None or me.v > 0.0:
        return False
    link, berths = fleet.platform[me.station]
    if me.route[0] != link:
        return False
    x = me.x
    for b in berths:
        if abs(x - b) <= AT_BERTH_M:
            return True
    return False


def retarget(fleet: Fleet, vs: list[Vehicle], on_link: list[list[int]], me: Vehicle) -> None:
    """On its station's link, a vehicle's stop is the front-most berth behind every vehicle
    ahead of it before the platform's end (or one berth spacing behind the nearest, in the
    queue behind the platform): vehicles fill the platform from the front."""
    if me.target is None or len(me.route) != 1 or me.target[0] != me.route[0]:
        return
    if me.station is None or me.x > me.target[1] + 1e-6:
        return
    st = fleet.stations[me.station]
    front = st.position_m
    ahead = []  # where the vehicles ahead that stand or stop in this platform will be
    for j in on_link[me.route[0]]:
        other = vs[j]
        if other is me or not (me.x - 1e-9 <= other.x <= front + 1e-6):
            continue
        stopping = other.station == me.station and len(other.route) == 1
        if stopping and other.target is not None and other.v > 0.0:
            ahead.append(other.target[1])  # it will stand at its berth
        else:
            ahead.append(other.x)  # standing, or leaving: where it is
    if not ahead:
        x = front
    else:
        limit = min(ahead) - fleet.op.berth_spacing_m
        x = next((b for b in fleet.berths_m(st) if b <= limit + AT_BERTH_M), limit)
    op = fleet.op
    if x < me.target[1] and x < me.x + stop_distance(me.v, me.a, op.decel_mps2, op.jerk_mps3):
        return  # too late to stop short of it: the following law holds it behind the leader
    x = max(x, me.x)  # it cannot go back
    if x != me.target[1]:
        me.target = (me.target[0], x)
        me.to_go_m = x - me.x


def arrive(
    fleet: Fleet,
    me: Vehicle,
    demand: list[Trip],
    waiting: dict[str, list[int]],
    t: float,
    vs: list[Vehicle] | None = None,
) -> None:
    """A vehicle standing at its station's berth: unload, board, or park. A passenger it
    came for boards the front-most parked vehicle ready ahead of it in the platform instead
    (:func:`front_ready`; ``vs``: the fleet), which leaves without pushing anyone, and this
    one parks."""
    if me.target is None or me.v > 0.0 or me.dwell_until > t or me.station is None:
        return
    if not in_platform(fleet, me):
        if me.trip is None and stored(fleet, me):
            me.target, me.idle, me.to_go_m = None, True, math.inf  # stands in the queue
        return
    st = fleet.stations[me.station]
    if me.trip is None:
        me.target, me.idle, me.to_go_m = None, True, math.inf
        return
    trip = demand[me.trip]
    if not me.carrying and trip.origin == me.station:
        waiting[me.station].remove(me.trip)
        ahead = front_ready(fleet, vs, me, t) if vs is not None else None
        if ahead is not None:  # it boards the one in front, and this one parks
            trip.vehicle = ahead.index
            ahead.trip, ahead.idle = me.trip, False
            me.trip, me.idle, me.target, me.to_go_m = None, True, None, math.inf
            me = ahead
        trip.pickup_s = t
        me.carrying = True
        me.dwell_until = t + st.dwell_s
        send(fleet, me, trip.destination)
        return
    if me.carrying and trip.destination == me.station:
        trip.dropoff_s = t
        fleet.on_plan += me.plan is not None
        me.dwell_until = t + st.dwell_s
        me.trip, me.carrying, me.idle, me.target = None, False, True, None
        me.to_go_m = math.inf


def front_ready(fleet: Fleet, vs: list[Vehicle], me: Vehicle, t: float) -> Vehicle | None:
    """The front-most parked vehicle standing ready (its dwell over) at a berth of the
    platform ``me`` stands at, ahead of it (``None``: none)."""
    best = None
    for v in vs:
        if (
            v is not me
            and v.station == me.station
            and v.x > me.x + AT_BERTH_M
            and v.route[0] == me.route[0]
            and parked(v)
            and v.dwell_until <= t
            and in_platform(fleet, v)
            and (best is None or v.x > best.x)
        ):
            best = v
    return best


def parked(me: Vehicle) -> bool:
    return me.idle and me.target is None and me.trip is None


def stored(fleet: Fleet, me: Vehicle) -> bool:
    """Whether the vehicle stands on its station's siding behind the platform (in the
    queue, waiting for a berth)."""
    if me.station is None or me.v > 0.0:
        return False
    link, berths = fleet.platform[me.station]
    return me.route[0] == link and me.x < berths[-1] - AT_BERTH_M


def blocking(fleet: Fleet, vs: list[Vehicle], on_link: list[list[int]]) -> list[Vehicle]:
    """Parked vehicles at a station that hold up a working one: every one ahead of a
    vehicle ready to leave, and, for those queued behind the platform for a berth, the
    front-most parked ones, as many as must go for the rear-most of them to reach a berth
    beyond those already leaving (the rest move up behind them: :func:`move_up`; before,
    every parked vehicle ahead of the queue was sent away at every step, 170 of 233 pushed
    off a berth in the demo's hour at 70 % of the bound)."""
    out = []
    for link, st in fleet.station_of_link.items():
        last_berth = fleet.berths_m(st)[-1]
        if not any(
            w.target is not None
            and (w.station != st.name or (w.trip is not None and w.x < last_berth - 1e-6))
            for w in map(vs.__getitem__, on_link[link])
        ):
            continue  # none leaving nor queued for a berth: none held up
        here = sorted((vs[i] for i in on_link[link]), key=lambda v: -v.x)
        # the rear-most working vehicle queued for a berth (a free one waits its turn) needs
        # every vehicle ahead of it but the berths less one to leave
        queued = [
            k
            for k, w in enumerate(here)
            if w.station == st.name
            and w.trip is not None
            and w.target is not None
            and w.x < last_berth - 1e-6
        ]
        leaving = sum(w.target is not None and w.station != st.name for w in here)
        staying = max(queued) - leaving if queued else 0  # ahead of it, not leaving
        need = staying - (len(fleet.berths_m(st)) - 1)
        for k, v in enumerate(here):
            if not parked(v) or v.x > st.position_m + 1e-6:
                continue
            if need > 0:
                out.append(v)
                need -= 1
                continue
            for w in here[k + 1 :]:
                if w.target is not None and w.station != st.name:  # leaving
                    out.append(v)
                    break
    return out


def move_up(fleet: Fleet, vs: list[Vehicle], on_link: list[list[int]], t: float) -> None:
    """A parked (or stored) vehicle with room ahead of it (nothing between) moves up: to the
    front-most free berth, or up the queue. The platform fills from the front and its rear
    berths come free for the vehicles arriving."""
    spacing = fleet.op.berth_spacing_m
    for link, st in fleet.station_of_link.items():
        if not any(_free_at(v, st, t) for v in map(vs.__getitem__, on_link[link])):
            continue  # none free to move up
        here = sorted((vs[i] for i in on_link[link]), key=lambda v: -v.x)
        limit = st.position_m  # the front-most place the next vehicle back may stop
        for v in here:
            if v.x > st.position_m + 1e-6:
                continue  # beyond the platform, leaving
            if _free_at(v, st, t) and (in_platform(fleet, v) or stored(fleet, v)):
                b = next((b for b in fleet.berths_m(st) if b <= limit + AT_BERTH_M), limit)
                if b > v.x + AT_BERTH_M:
                    v.target, v.to_go_m, v.plan = (link, b), b - v.x, None
                    v.route_rev += 1
                    limit = b - spacing
                    continue
            moving_up = v.trip is None and v.station == st.name and v.target is not None
            # behind where it will stand (moving up), or where it is
            limit = (v.target[1] if moving_up and v.target is not None else v.x) - spacing


def _free_at(v: Vehicle, st: Station, t: float) -> bool:
    """Whether the vehicle is parked for station ``st``, standing, its dwell over."""
    return parked(v) and v.station == st.name and v.v == 0.0 and v.dwell_until <= t


def siding_room(fleet: Fleet, st: Station) -> int:
    """How many vehicles working at a station its siding takes: its berths and the queue
    behind them, one berth spacing apart, back to :data:`QUEUE_CLEAR_M` from its start."""
    berths = fleet.berths_m(st)
    queue = int((berths[-1] - QUEUE_CLEAR_M) // fleet.op.berth_spacing_m)
    return len(berths) + max(queue, 0)


def room_at(
    fleet: Fleet, vs: list[Vehicle], me: Vehicle, on_link: list[list[int]]
) -> tuple[bool, Vehicle | None]:
    """Before the diverge into its station's siding: whether the vehicle should enter, and,
    where it is full, a parked vehicle there that can leave to make room for one that is
    working. A working vehicle (carrying, or sent for a passenger) enters while the siding
    holds fewer than :func:`siding_room` (counting those already committed); a free one
    leaves :data:`WORKING_RESERVE` of it to them (one waved off rides a whole lap)."""
    siding = me.route[1]
    st = fleet.station_of_link[siding]
    room = siding_room(fleet, st) - (0 if me.trip is not None else WORKING_RESERVE)
    taken = [v for v in vs if v is not me and (v.route[0] == siding or v.committed == siding)]
    if len(taken) < room:
        return True, None
    if me.trip is None:
        return False, None
    idle_there = [vs[i] for i in on_link[siding] if parked(vs[i])]
    return bool(idle_there), (max(idle_there, key=lambda v: v.x) if idle_there else None)


def deciding(fleet: Fleet, me: Vehicle) -> bool:
    """Whether the vehicle is at the point of deciding on its station's siding."""
    if me.target is None or len(me.route) < 2 or me.route[1] != me.target[0]:
        return False
    siding = me.route[1]
    if siding not in fleet.station_of_link:
        return False
    return me.committed != siding and fleet.length_m[me.route[0]] - me.x <= WAVE_OFF_DECIDE_M


def wave_off(fleet: Fleet, me: Vehicle) -> None:
    """It stays on the main line and comes round again."""
    siding = me.route[1]
    other = next((o for o in fleet.succ[me.route[0]] if o != siding), None)
    if other is None or committed_links(fleet, me) > 1:
        me.committed = siding  # too late to take the other branch
        return
    old_route = list(me.route)
    me.route = [me.route[0], *fleet.route(other, siding)]
    me.route_rev += 1
    me.plan = None
    assert me.target is not None
    me.to_go_m = distance_to(me, fleet, *me.target)
    give_up_slots(fleet, me, old_route)
