"""A fleet on the demo network (docs/network.md, "Operate"): safety under adversarial demand,
checked from the vehicles' positions, not from the controller's own bookkeeping."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from atn_viz.cli import main
from atn_viz.network.comfort import TRIP_INDICES
from atn_viz.network.file import load_network
from atn_viz.network.operate import DT_S, Operation, operate

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "guideways" / "network_demo.toml"


@pytest.fixture(scope="module")
def net():
    return load_network(DEMO)


def _adversarial(names: list[str]) -> list[tuple[str, str, float]]:
    """A burst between two stations, then everyone to one station, then random."""
    rng = np.random.default_rng(5)
    trips = [(names[0], names[1], float(t)) for t in np.arange(0.0, 300.0, 1.5)]
    trips += [(names[k % 3], names[3], 300.0 + 0.5 * k) for k in range(150)]
    trips += [
        (names[a], names[b], float(rng.uniform(0, 900)))
        for a, b in rng.integers(0, 4, (200, 2))
        if a != b
    ]
    return trips


@pytest.mark.parametrize("vehicles", [6, 16, 40])
def test_no_gap_is_ever_below_the_brick_wall_gap(net, vehicles):
    """Every step, every vehicle that follows another on the same link keeps at least the
    distance to stop at emergency deceleration plus the margin (the leader stopped dead)."""
    op = Operation(vehicles=vehicles, duration_s=900.0)
    worst = [np.inf]

    def check(t, vs, waiting):
        by_link: dict[int, list] = {}
        for v in vs:
            by_link.setdefault(v.route[0], []).append(v)
        for group in by_link.values():
            group.sort(key=lambda v: v.x)
            for follower, leader in itertools.pairwise(group):
                gap = leader.x - follower.x - op.vehicle_length_m
                need = follower.v**2 / (2 * op.emergency_decel_mps2) + op.headway_margin_m
                worst[0] = min(worst[0], gap / need)

    out = operate(net, op, _adversarial(list(net.stations)), on_step=check)
    assert worst[0] >= 1.0 - 1e-9
    assert out["min_gap_ratio"] >= 1.0
    # overloaded on purpose (500 trips in 15 min); the fleet still keeps moving them
    assert out["trips_completed"] >= 10, out["trips_completed"]


def test_the_compiled_motion_loop_runs_the_reference_run(net):
    """atn_viz/network/motion.py moves the fleet exactly as the reference Python path does:
    the same metrics and the same trips, to the last bit, under adversarial demand."""
    runs = {}
    for engine in ("reference", "compiled"):
        log: list[dict] = []
        out = operate(
            net,
            Operation.of(net, 16, 600.0),
            _adversarial(list(net.stations)),
            trip_log=log,
            engine=engine,
        )
        out.pop("wall_s")
        runs[engine] = (out, log)
    assert runs["compiled"][0]["trips_completed"] > 5
    assert runs["compiled"] == runs["reference"]


def test_a_lone_vehicle_runs_its_planned_profile(net):
    """Unobstructed, a carrying vehicle's speed is the plan's where it is, its acceleration
    and jerk keep the limits (its acceleration ramps within each step, so its jerk is
    exactly within the limit, the final stop at the berth too), and it arrives when the
    plan does (the unobstructed time, within two steps)."""
    from atn_viz.network.plans import END_M, END_STEP_M, TABLE_DT_S

    def planned_speed(p, d):  # the plan's speed where it has run d (its own tables)
        if d < END_M:
            t = np.interp(d, END_STEP_M * np.arange(len(p.t_leaving)), p.t_leaving)
        elif d > p.distance_m - END_M:
            d_end = d - (p.distance_m - END_M)
            t = np.interp(d_end, END_STEP_M * np.arange(len(p.t_arriving)), p.t_arriving)
        else:
            t = np.interp(d, p.step_m * np.arange(len(p.t_at_d)), p.t_at_d)
        return np.interp(t, TABLE_DT_S * np.arange(len(p.v_at_t)), p.v_at_t)

    names = list(net.stations)
    op = Operation.of(net, 4, 400.0)
    seen: list[tuple[float, float, float]] = []

    def watch(t, vs, waiting):
        for v in vs:
            if v.carrying and v.plan is not None and v.dwell_until <= t:
                d = min(max(v.ran_m - v.behind_m, 0.0), v.plan.distance_m)
                seen.append((v.v, planned_speed(v.plan, d), v.a))

    log: list[dict] = []
    out = operate(net, op, [(names[0], names[2], 1.0)], on_step=watch, trip_log=log)
    assert out["trips_completed"] == 1
    v, planned, a = np.array(seen).T
    assert len(v) > 100
    # within 0.3 m/s: the plan's own jerk reaches 1.1x the limit over a step (the planner's
    # grid), which the vehicle, held to the limit, follows a little late
    assert np.max(np.abs(v - planned)) < 0.3
    assert np.max(a) <= op.accel_mps2 + 1e-9 and np.min(a) >= -op.decel_mps2 - 1e-9
    assert np.max(np.abs(np.diff(a))) / DT_S <= op.jerk_mps3 + 1e-9
    assert log[0]["max_jerk_mps3"] <= op.jerk_mps3 + 1e-9
    assert abs(log[0]["ride_s"] - log[0]["unobstructed_s"]) <= 2 * DT_S + 1e-9


def test_without_plans_the_fleet_rides_the_envelopes_and_keeps_its_gaps(monkeypatch):
    """Where the planner finds no profile for a route, its vehicles ride the links' speed
    envelopes instead (the path of a vehicle waved off): the run goes on, every trip is
    still served within the brick-wall gap, and none counts as ridden on its plan."""
    import atn_viz.network.fleet as fleet_module
    from atn_viz.errors import InputError

    def refuse(*args, **kwargs):
        raise InputError("no jerk-limited profile", key="max_jerk_mps3")

    monkeypatch.setattr(fleet_module, "plan_route", refuse)
    fresh = load_network(DEMO)  # no plans kept from other tests
    names = list(fresh.stations)
    trips = [(names[k % 4], names[(k + 1) % 4], 20.0 * k) for k in range(12)]
    out = operate(fresh, Operation.of(fresh, 6, 900.0), trips)
    assert out["trips_completed"] == 12
    assert out["trips_on_plan"] == 0 and out["trip_time_ratio_mean"] is None
    assert out["min_gap_ratio"] >= 1.0
    assert out["comfort"]["trips_scored"] == 12


def test_a_route_is_planned_as_the_planner_plans_its_guideway(net):
    """The loop's links are stretches of one guideway: the plan along them, link after
    link, is the planner's own on that guideway (docs/planning.md)."""
    from atn_viz.network.plans import plan_route, strictest
    from atn_viz.planning.speed import Trip, plan_trip

    links = [net.links[n] for n in ("loop_2", "loop_3", "loop_4")]
    assert len({id(link.guideway) for link in links}) == 1
    x0, x1 = 20.0, links[-1].length_m - 15.0
    crit = strictest(links, 15.0)
    mine = plan_route(links, x0, x1, crit, step_m=2.0)
    g = links[0].guideway
    distance = sum(link.length_m for link in links[:-1]) - x0 + x1
    theirs = plan_trip(g, Trip(links[0].from_s_m + x0, distance), crit, step_m=2.0)
    assert mine.distance_m == pytest.approx(distance)
    assert mine.trip_time_s == pytest.approx(theirs.trip_time_s, rel=1e-9)


def test_a_routes_stations_are_each_links_own_evaluated_once_a_guideway(net):
    """The planner's rows along a route (a siding, stretches of the loop, another siding;
    every guideway evaluated once for all its links) are, to the bit, those of each link
    evaluated on its own at its own stations."""
    from atn_viz.network.fleet import Fleet
    from atn_viz.network.plans import route_rows
    from atn_viz.planning.kernel import station_rows

    fleet = Fleet(net, Operation.of(net, 4, 60.0))
    a, b = max(
        itertools.permutations(fleet.stations.values(), 2),
        key=lambda ab: len(fleet.route_via(fleet.index[ab[0].link], fleet.index[ab[1].link])),
    )
    route = fleet.route_via(fleet.index[a.link], fleet.index[b.link])
    links = [net.links[fleet.names[i]] for i in route]
    assert len({id(link.guideway) for link in links}) < len(links) > 3
    lengths = np.array([link.length_m for link in links])
    starts = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    along = np.linspace(a.position_m - 5.5, starts[-1] + b.position_m, 1501)
    which = np.clip(np.searchsorted(starts, along, side="right") - 1, 0, len(links) - 1)
    own = np.vstack(
        [
            station_rows(links[k].evaluate(np.clip(along[which == k] - starts[k], 0, lengths[k])))
            for k in np.unique(which)
        ]
    )
    assert np.array_equal(route_rows(links, starts, lengths, along), own)


def test_route_plans_are_kept_on_disk_by_what_they_depend_on(net, tmp_path, monkeypatch):
    """A plan is made once a machine: the second time it is read from the cache, the same
    to the bit; other limits (or another guideway) are another plan."""
    import dataclasses

    from atn_viz.network import plans
    from atn_viz.network.plans import plan_route, strictest

    monkeypatch.setenv("ATN_VIZ_CACHE_DIR", str(tmp_path))
    links = [net.links[n] for n in ("loop_2", "loop_3")]
    crit = strictest(links, 15.0)
    made = plan_route(links, 20.0, 100.0, crit, step_m=2.0)
    assert len(list((tmp_path / "plans").iterdir())) == 1
    planned = []
    monkeypatch.setattr(plans, "_store_plan", lambda key, plan: planned.append(key))
    again = plan_route(links, 20.0, 100.0, crit, step_m=2.0)
    assert planned == []  # read back, not planned
    for field in dataclasses.fields(made):
        assert np.array_equal(getattr(again, field.name), getattr(made, field.name))
    slower = plan_route(links, 20.0, 100.0, dataclasses.replace(crit, line_speed_mps=9.0), 2.0)
    assert len(planned) == 1 and slower.trip_time_s > made.trip_time_s


def test_a_plan_on_disk_is_found_without_evaluating_its_route_and_is_keyed_by_the_track(
    net, tmp_path, monkeypatch
):
    """A stored plan is looked up by its guideways' digests (each guideway evaluated once a
    fleet run), not by evaluating the route's stations again; a guideway that is the same
    track to the bit (read again) finds it, another track does not."""
    import dataclasses

    from atn_viz.geometry.bank import BankProfile
    from atn_viz.geometry.guideway import AnalyticLayout, Guideway
    from atn_viz.network import plans
    from atn_viz.network.model import Link
    from atn_viz.network.plans import guideway_digest, plan_route, strictest

    monkeypatch.setenv("ATN_VIZ_CACHE_DIR", str(tmp_path))
    links = [net.links[n] for n in ("loop_2", "loop_3")]
    crit = strictest(links, 15.0)
    made = plan_route(links, 20.0, 100.0, crit, step_m=2.0)

    def refuse(*args, **kwargs):
        raise AssertionError("the route was evaluated for a stored plan")

    monkeypatch.setattr(plans, "route_rows", refuse)
    again = load_network(DEMO)  # the same files: other objects, the same track
    same = [again.links[n] for n in ("loop_2", "loop_3")]
    digests: dict = {}
    found = plan_route(same, 20.0, 100.0, crit, step_m=2.0, digests=digests)
    assert found.trip_time_s == made.trip_time_s
    assert len(digests) == 1  # both links on one guideway: evaluated once
    # another track of the same length: banked by 1e-8 rad all along
    g = links[0].guideway
    assert isinstance(g, Guideway) and isinstance(g.layout, AnalyticLayout)
    L = g.layout.horizontal_length_m
    banked = AnalyticLayout(
        g.layout.horizontal, g.layout.profile, BankProfile([0.0, L], [1e-8, 1e-8])
    )
    other = dataclasses.replace(g, layout=banked)
    assert other.length_m == g.length_m
    assert guideway_digest(other) != guideway_digest(g)

    # a cant ramp moved by less than the digest's step between two of its stations: another
    def ramped(at: float) -> Guideway:
        bank = BankProfile([at, at + 0.1], [0.0, 0.01])
        return dataclasses.replace(
            g, layout=AnalyticLayout(g.layout.horizontal, g.layout.profile, bank)
        )

    assert guideway_digest(ramped(100.1)) != guideway_digest(ramped(100.2))
    moved = [Link(ln.name, other, ln.from_s_m, ln.length_m) for ln in links]
    with pytest.raises(AssertionError, match="evaluated"):
        plan_route(moved, 20.0, 100.0, crit, step_m=2.0)  # not found: planned anew


def test_a_plan_file_cut_short_or_of_another_layout_is_planned_anew(net, tmp_path, monkeypatch):
    """A plan file that cannot be read as one (cut short, garbage, another array) is no
    error: the plan is made again, the same."""
    from atn_viz.network import plans
    from atn_viz.network.plans import plan_route, strictest

    monkeypatch.setenv("ATN_VIZ_CACHE_DIR", str(tmp_path))
    links = [net.links[n] for n in ("loop_2", "loop_3")]
    crit = strictest(links, 15.0)
    made = plan_route(links, 20.0, 100.0, crit, step_m=2.0)
    (path,) = (tmp_path / "plans").iterdir()
    whole = path.read_bytes()
    stored: list[str] = []
    monkeypatch.setattr(plans, "_store_plan", lambda key, plan: stored.append(key))
    for k, bad in enumerate((whole[: len(whole) // 2], b"not a plan", None)):
        if bad is None:
            np.save(path, np.arange(12.0))  # an array, not a plan's layout
        else:
            path.write_bytes(bad)
        again = plan_route(links, 20.0, 100.0, crit, step_m=2.0)
        assert len(stored) == k + 1 and again.trip_time_s == made.trip_time_s
        assert np.array_equal(again.v_at_t, made.v_at_t)


def test_the_plans_on_disk_keep_the_most_recently_used_within_their_budget(
    net, tmp_path, monkeypatch
):
    """The plans' folder never grows past its budget: a process's first stored plan prunes
    it, the least recently used first (a plan read back counts as used)."""
    import os

    from atn_viz.network import plans
    from atn_viz.network.plans import plan_route, strictest

    monkeypatch.setenv("ATN_VIZ_CACHE_DIR", str(tmp_path))
    folder = tmp_path / "plans"
    folder.mkdir()
    for k, age in enumerate((400, 300, 200, 100)):  # four older plans of 100 kB each
        old = folder / f"old{k}{'.npz' if k == 1 else '.npy'}"  # (one of the .npz of before)
        old.write_bytes(bytes(100_000))
        os.utime(old, (1e9 - age, 1e9 - age))
    os.utime(folder / "old0.npy")  # the oldest written, but just read: kept
    monkeypatch.setattr(plans, "PLAN_CACHE_BYTES", 250_000)
    monkeypatch.setattr(plans, "_PRUNED", [])
    links = [net.links[n] for n in ("loop_2", "loop_3")]
    plan_route(links, 20.0, 100.0, strictest(links, 15.0), step_m=2.0)
    kept = sorted(f.name for f in folder.iterdir() if f.name.startswith("old"))
    assert kept == ["old0.npy", "old3.npy"]  # the two most recently used of the old four
    assert len(list(folder.iterdir())) == 3  # and the plan just made


def test_every_trip_is_scored_for_comfort_and_agrees_with_its_full_dynamics_ride(tmp_path):
    """Each completed trip's ISO 2631 / EN 12299 indices (the cabin on its tilt setpoint)
    against the same trip ridden by the full model on the route it rode: the fore-and-aft
    and vertical ones agree within 10 % (the lateral ones, where the full model's gust and
    tilt lag add sway, are not compared), and the full ride's tilt keeps near its setpoint
    (a kink in the ridden route, as a link's first metres left out, throws it off)."""
    from atn_viz.network.ride import Tracks, ride_trip

    net = load_network(DEMO)
    names = list(net.stations)
    tracks = Tracks(list(net.links))
    second = Tracks(list(net.links), trip=1)  # what `--ride 2` keeps: that trip's vehicle

    def both(*step):
        tracks(*step)
        second(*step)

    log: list[dict] = []
    trips = [(names[0], names[2], 1.0), (names[3], names[1], 5.0)]
    out = operate(net, Operation.of(net, 4, 500.0), trips, on_step=both, trip_log=log)
    assert sum(map(len, second.rows)) < sum(map(len, tracks.rows)) / 3
    assert out["trips_completed"] == 2 and out["comfort"]["trips_scored"] == 2
    for row in log:
        assert all(row[k] is not None and row[k] >= 0.0 for k in TRIP_INDICES)
    assert out["comfort"]["n_mv"]["max"] == max(r["n_mv"] for r in log)
    for row in log:
        ride, _ = ride_trip(net, tracks, row, net.stations[row["origin"]].dwell_s)
        assert np.max(np.abs(ride.series["tilt_error_rad"])) < 0.1
        iso = ride.metrics["comfort"]["iso2631"]
        for key in ("awd_x_mps2", "awk_z_mps2", "msdv_z_mps1_5"):
            assert row[key] == pytest.approx(iso[key], rel=0.1), key
    alone, _ = ride_trip(net, second, log[1], net.stations[log[1]["origin"]].dwell_s)
    assert alone.metrics == ride.metrics | {"wall_s": alone.metrics["wall_s"]}


def test_operate_json_and_csv(tmp_path, capsys):
    csv = tmp_path / "trips.csv"
    argv = ["operate", str(DEMO), "--vehicles", "12", "--trips-per-hour", "300"]
    assert main([*argv, "--duration-s", "900", "--json", "--csv", str(csv)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in (
        "trips_requested",
        "trips_completed",
        "wait_time_mean_s",
        "wait_time_p95_s",
        "trip_time_ratio_mean",
        "min_gap_ratio",
        "merge_delay_mean_s",
        "merge_stops",
        "emergency_brakings",
        "links",
        "wall_s",
    ):
        assert key in out, key
    bound = out["bound"]
    assert set(bound) >= {
        "trips_per_hour",
        "empty_share",
        "vehicle_s_per_trip",
        "line_trips_per_hour",
        "limited_by",
    }
    # random demand is uniform: the demo's limit for 12 vehicles (issue 23)
    assert round(bound["trips_per_hour"]) == 181 and bound["limited_by"] == "fleet"
    assert out["min_gap_ratio"] >= 1.0
    assert set(out["links"]) == set(load_network(DEMO).links)
    assert all("vehicles_per_hour" in v for v in out["links"].values())
    assert set(out["merges"]) == {
        n.name for n in load_network(DEMO).nodes.values() if n.kind == "merge"
    }
    assert all(v["vehicles_per_hour"] > 0 for v in out["merges"].values())
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("origin,destination,request_s,pickup_s,dropoff_s")
    assert rows[0].endswith("max_decel_mps2,max_jerk_mps3," + ",".join(TRIP_INDICES))
    assert len(rows) - 1 == out["trips_requested"]
    assert out["comfort"]["trips_scored"] == out["trips_completed"] > 0


@pytest.mark.parametrize(
    ("text", "args", "expect"),
    [
        ("origin,destination,time_s\nNorth Gate,Nowhere,5\n", [], "row 2: no station named"),
        ("from,to,when\n", [], "row 1: the first line must be"),
        ("origin,destination,time_s\nLibrary,Library,5\n", [], "row 2: origin and destination"),
        ("origin,destination,time_s\nLibrary,Stadium,soon\n", [], "row 2: time_s is not a number"),
        (None, ["--vehicles", "500"], "--vehicles: a fleet of 500 is more than"),
        (None, ["--duration-s", "-5"], "--duration-s"),
        (None, ["--dispatch", "fastest"], "--dispatch: no dispatch policy 'fastest'"),
    ],
)
def test_bad_operate_input_is_one_line(tmp_path, text, args, expect, capsys):
    argv = ["operate", str(DEMO), *args]
    if text is not None:
        demand = tmp_path / "d.csv"
        demand.write_text(text)
        argv += ["--demand", str(demand)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expect in err, err


def test_operate_needs_a_network(capsys):
    assert main(["operate", str(ROOT / "guideways" / "s_curve.toml")]) == 2
    assert "not a network file" in capsys.readouterr().err


def test_the_recording_shows_the_network_vehicles_queues_and_flows(tmp_path, capsys):
    import shutil
    import subprocess

    import rerun.chunk as rc

    path = tmp_path / "op.rrd"
    assert (
        main(["operate", str(DEMO), "--vehicles", "12", "--duration-s", "600", "--rrd", str(path)])
        == 0
    )
    entities = {str(c.entity_path) for c in rc.RrdReader(path).store().stream().to_chunks()}
    assert "/world/vehicles" in entities and "/world/stations" in entities
    assert {f"/world/network/{n}" for n in load_network(DEMO).links} <= entities
    assert "/plots/stations/North_Gate/waiting" in entities
    assert "/plots/links/loop_1/vehicles_per_hour" in entities
    assert "/plots/comfort/n_mv" in entities  # each completed trip's comfort
    rerun = shutil.which("rerun")
    assert rerun is not None
    proc = subprocess.run([rerun, "rrd", "verify", str(path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_a_capacity_sweep_draws_the_curve(tmp_path, capsys):
    import csv as csvlib
    import shutil

    for name in ("network_demo.toml", "network_demo_loop.toml", "network_demo_spur.toml"):
        shutil.copy(ROOT / "guideways" / name, tmp_path)
    sweep = tmp_path / "cap.toml"
    sweep.write_text(
        'base = "network_demo.toml"\nduration_s = 900.0\n'
        "[vary]\nvehicles = [6, 16]\ntrips_per_hour = [60.0, 600.0]\n"
    )
    out, png = tmp_path / "rows.csv", tmp_path / "cap.png"
    assert main(["sweep", str(sweep), "--out", str(out), "--plot", str(png)]) == 0
    rows = list(csvlib.DictReader(out.open()))
    assert len(rows) == 4 and all(float(r["min_gap_ratio"]) >= 1.0 for r in rows)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    printed = capsys.readouterr().out
    assert "6 vehicles: saturates at" in printed and "16 vehicles:" in printed
    # more demand than a small fleet can serve: it serves a smaller share
    by = {(r["vehicles"], r["trips_per_hour"]): r for r in rows}
    share = {
        k: int(r["trips_completed"]) / max(int(r["trips_requested"]), 1) for k, r in by.items()
    }
    assert share[("6", "600.0")] < share[("6", "60.0")]
    for r in rows:  # each run against its fleet's limit
        assert float(r["served_share_of_bound"]) == pytest.approx(
            float(r["completed_per_hour"]) / float(r["bound_trips_per_hour"]), rel=1e-6
        )
    assert "of the bound" in printed


def test_a_network_sweep_refuses_bad_values(tmp_path, capsys):
    sweep = tmp_path / "cap.toml"
    sweep.write_text(f'base = "{DEMO}"\n[vary]\nvehicles = [2.5]\n')
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "r.csv")]) == 2
    assert "vary.vehicles[0]" in capsys.readouterr().err
    sweep.write_text(f'base = "{DEMO}"\n[vary]\nvehicles = [4]\n')
    assert main(["sweep", str(sweep), "--resume", "--out", str(tmp_path / "r.csv")]) == 2
    assert "--resume" in capsys.readouterr().err


def test_a_network_sweep_on_dask_gives_the_local_rows(tmp_path):
    import csv as csvlib

    distributed = pytest.importorskip("dask.distributed")
    sweep = tmp_path / "cap.toml"
    sweep.write_text(
        f'base = "{DEMO}"\nduration_s = 300.0\n'
        "[vary]\nvehicles = [4, 8]\ntrips_per_hour = [120.0]\n"
    )
    local, dask = tmp_path / "local.csv", tmp_path / "dask.csv"
    assert main(["sweep", str(sweep), "--out", str(local)]) == 0
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        argv = ["sweep", str(sweep), "--scheduler", cluster.scheduler_address, "--out", str(dask)]
        assert main(argv) == 0

    def rows(path):
        out = sorted(csvlib.DictReader(path.open()), key=lambda r: int(r["run_id"]))
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in out]

    assert rows(dask) == rows(local)


def test_one_trip_ridden_with_full_dynamics(tmp_path, capsys):
    rrd = tmp_path / "op.rrd"
    argv = ["operate", str(DEMO), "--vehicles", "16", "--trips-per-hour", "200"]
    assert main([*argv, "--duration-s", "900", "--ride", "3", "--json", "--rrd", str(rrd)]) == 0
    ride = json.loads(capsys.readouterr().out)["ride"]
    assert ride["trip"] == 3 and ride["end_reason"] == "duration"
    # the controlled vehicle follows the fleet vehicle's own motion along the route it rode
    assert ride["max_tracking_error_m"] < 0.1
    assert ride["comfort"]["iso2631"]["msdv_z_mps1_5"] > 0
    assert (tmp_path / "op_ride.rrd").is_file()
    assert main([*argv, "--duration-s", "60", "--ride", "999"]) == 2
    assert "--ride" in capsys.readouterr().err


def test_operate_refuses_a_network_whose_stations_do_not_all_connect(tmp_path, capsys):
    import re
    import shutil

    for name in ("network_demo_loop.toml", "network_demo_spur.toml"):
        shutil.copy(ROOT / "guideways" / name, tmp_path)
    text = DEMO.read_text()
    # siding_1 ends nowhere: drop its merge, and let its station be on-line
    block = re.search(r'\[\[node\]\]\nname = "m1"\n.*?\n\n', text, re.S)
    text = text.replace(block.group(0), "").replace(
        'link = "siding_1"\nposition_m', 'link = "siding_1"\noffline = false\nposition_m'
    )
    path = tmp_path / "net.toml"
    path.write_text(text)
    assert main(["operate", str(path), "--duration-s", "60"]) == 2
    err = capsys.readouterr().err
    assert "cannot be reached from" in err and len(err.strip().splitlines()) == 1


# -- the limit (atn_viz/network/bound.py) -------------------------------------------------
def test_the_bound_is_the_fluid_limit_of_the_planned_rides(net):
    """Uniform demand on the demo balances every station (no empty flow): the fleet carries
    F·3600 over the mean planned ride and both dwells an hour (issue 23: 181, 362 and 603
    for 12, 24 and 40 vehicles), and the line's limit is where the busiest link reaches the
    brick-wall capacity at line speed."""
    from atn_viz.network.bound import capacity_bound
    from atn_viz.network.demand import shares
    from atn_viz.network.fleet import Fleet

    names = list(net.stations)
    p = shares(names, None)
    for vehicles, expect in ((12, 181), (24, 362), (40, 603)):
        fleet = Fleet(net, Operation.of(net, vehicles, 3600.0))
        rides = [fleet.planned_time_s(a, b) for a in names for b in names if a != b]
        per_trip = float(np.mean(rides)) + 2 * 30.0
        bound = capacity_bound(fleet, p)
        assert bound["vehicle_s_per_trip"] == pytest.approx(per_trip, rel=1e-9)
        assert bound["empty_share"] == pytest.approx(0.0, abs=1e-9)
        assert bound["trips_per_hour"] == pytest.approx(3600.0 * vehicles / per_trip, rel=1e-9)
        assert round(bound["trips_per_hour"]) == expect
        assert bound["limited_by"] == "fleet"
    # the line: 1/12 of the trips ride each pair's route; the brick-wall headway at 15 m/s
    op = fleet.op
    headway = (
        15.0 / (2 * op.emergency_decel_mps2) + (op.vehicle_length_m + op.headway_margin_m) / 15.0
    )
    flows = {}
    for a in names:
        for b in names:
            if a != b:
                route = fleet.route_via(
                    fleet.index[net.stations[a].link], fleet.index[net.stations[b].link]
                )
                for lk in set(route):
                    flows[lk] = flows.get(lk, 0.0) + 1.0 / 12.0
    assert bound["line_trips_per_hour"] == pytest.approx(3600.0 / headway / max(flows.values()))


def test_one_way_demand_needs_every_vehicle_back_empty(net):
    """All trips from one station to another: the transportation LP sends each vehicle back
    empty, so each trip costs the ride, both dwells and the ride back."""
    from atn_viz.network.bound import capacity_bound
    from atn_viz.network.demand import shares
    from atn_viz.network.fleet import Fleet

    names = list(net.stations)
    fleet = Fleet(net, Operation.of(net, 10, 3600.0))
    p = shares(names, [(names[0], names[2], 0.0)])
    there, back = fleet.planned_time_s(names[0], names[2]), fleet.planned_time_s(names[2], names[0])
    bound = capacity_bound(fleet, p)
    assert bound["vehicle_s_per_trip"] == pytest.approx(there + 60.0 + back, rel=1e-9)
    assert bound["empty_share"] == pytest.approx(back / (there + 60.0 + back), rel=1e-9)
    assert bound["trips_per_hour"] == pytest.approx(36000.0 / (there + 60.0 + back), rel=1e-9)


def test_the_empty_flow_is_linprogs_optimum_without_importing_scipy_optimize():
    """The transportation LP through HiGHS directly: every station balanced, the same least
    cost as SciPy's ``linprog`` to 1e-12 on random demand; and ``operate`` no longer imports
    ``scipy.optimize`` for it (0.3 s of its start)."""
    import subprocess
    import sys

    from scipy.optimize import linprog

    from atn_viz.network.bound import empty_flow

    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(60):
        n = int(rng.integers(2, 21))
        p = rng.random((n, n)) * (rng.random((n, n)) < 0.6)
        np.fill_diagonal(p, 0.0)
        p /= max(p.sum(), 1e-12)
        t = rng.uniform(30.0, 600.0, (n, n))
        e = empty_flow(p, t)
        off = ~np.eye(n, dtype=bool)
        A = np.zeros((n, int(off.sum())))
        for k, (i, j) in enumerate(np.argwhere(off)):
            A[i, k], A[j, k] = 1.0, -1.0
        ref = linprog(t[off], A_eq=A, b_eq=p.sum(0) - p.sum(1), bounds=(0, None), method="highs")
        assert np.all(e >= -1e-12) and np.all(e[~off] == 0.0)
        q = p + e
        assert np.max(np.abs(q.sum(axis=0) - q.sum(axis=1))) < 1e-12
        worst = max(worst, abs(np.sum(e * t) - ref.fun) / ref.fun if ref.fun else 0.0)
    print(f"empty flow's cost against linprog: {worst:.1e} relative at worst")
    assert worst < 1e-12
    code = (
        "import sys; from atn_viz.cli import main\n"
        f"main(['operate', {str(DEMO)!r}, '--vehicles', '4', '--duration-s', '2'])\n"
        "print('scipy.optimize' in sys.modules)"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip().splitlines()[-1] == "False"


# -- comfortable service (atn_viz/network/motion.py) -----------------------------------------
def test_emergency_brakings_count_every_step_below_service_braking(net):
    """``emergency_brakings`` is every vehicle step braked harder than ``max_decel_mps2``
    (counted here from the vehicles' own accelerations), and each trip's ``max_decel_mps2``
    and ``max_jerk_mps3`` are its vehicle's worst while carrying (recomputed here)."""
    op = Operation.of(net, 16, 900.0)
    harder = [0]
    worst: dict[int, list[float]] = {}
    last: dict[int, float] = {}

    def watch(t, vs, waiting):
        for i, v in enumerate(vs):
            if v.a < -op.decel_mps2 - 1e-9:
                harder[0] += 1
            if v.carrying and v.trip is not None and v.dwell_until < t:
                w = worst.setdefault(v.trip, [0.0, 0.0])
                w[0] = max(w[0], -v.a)
                w[1] = max(w[1], abs(v.a - last.get(i, 0.0)) / DT_S)
            last[i] = v.a

    log: list[dict] = []
    names = list(net.stations)
    rng = np.random.default_rng(3)
    trips = [
        (names[a], names[b], float(t))
        for (a, b), t in zip(rng.integers(0, 4, (80, 2)), rng.uniform(0, 700, 80), strict=True)
        if a != b
    ]
    out = operate(net, op, trips, on_step=watch, trip_log=log)
    assert out["emergency_brakings"] == harder[0]
    done = [r for r in log if r["dropoff_s"] is not None]
    assert len(done) > 20
    for r in done:
        k = log.index(r)
        assert r["max_decel_mps2"] == pytest.approx(worst[k][0], abs=1e-9)
    assert np.median([r["max_decel_mps2"] for r in done]) <= op.decel_mps2 + 1e-9


def test_followers_at_line_speed_keep_the_headway_bound(net):
    """Vehicles following at line speed do so at no more than 1.25× the brick-wall time
    headway (the comfortable law's 1.1× the brick-wall gap); and never closer than it."""
    op = Operation.of(net, 40, 1200.0)
    bw = (op.line_speed_mps / (2 * op.emergency_decel_mps2)) + (
        op.vehicle_length_m + op.headway_margin_m
    ) / op.line_speed_mps
    seen: list[float] = []

    def watch(t, vs, waiting):
        for v in vs:
            j = v.leader
            if j < 0 or vs[j].route[0] != v.route[0]:
                continue
            lead = vs[j]
            steady = abs(v.v - lead.v) < 0.05 and abs(v.a) < 0.05 and abs(lead.a) < 0.05
            if steady and v.v > 0.98 * op.line_speed_mps:
                seen.append((lead.x - v.x) / v.v)

    from atn_viz.network.demand import random_trips

    operate(net, op, random_trips(net, 500.0, 1200.0, 2), on_step=watch)
    assert len(seen) > 50
    assert bw - 1e-6 <= min(seen) and np.percentile(seen, 5) <= 1.25 * bw


# -- dispatch policies (atn_viz/network/dispatch.py) ------------------------------------------
def test_dispatch_policies_are_chosen_by_name(net, capsys):
    from atn_viz.errors import InputError
    from atn_viz.network.dispatch import POLICIES, policy

    assert set(POLICIES) == {"nearest", "dtp", "sv"}
    with pytest.raises(InputError, match="dispatch"):
        policy("fastest")
    names = list(net.stations)
    trips = [(names[0], names[1 + k % 3], 15.0 * k) for k in range(30)]  # all from one station
    waits = {}
    for name in POLICIES:
        out = operate(net, Operation.of(net, 12, 900.0, name), trips)
        assert out["dispatch"] == name and out["min_gap_ratio"] >= 1.0
        waits[name] = out["wait_time_mean_s"]
    # the proactive policy keeps vehicles where the requests come from
    assert waits["dtp"] < waits["nearest"]


def test_a_follower_answers_its_leader_braking_within_the_jerk_limit():
    """A vehicle following at line speed as close as the comfortable law lets it answers
    its leader's jerk-limited service stop within the service rate and the jerk limit all
    the way to rest (both ramp their accelerations within each step, atn_viz/network/
    motion.py ``ramp``: before, 1.08 m/s³ on the way and the last step into rest a jolt),
    stands smoothly (braking less than a tenth of a step's jerk when it stops) and keeps
    the brick-wall gap."""
    from atn_viz.network import motion

    op = Operation()
    dt, j, d, de = DT_S, op.jerk_mps3, op.decel_mps2, op.emergency_decel_mps2
    m = op.headway_margin_m
    v_line = op.line_speed_mps
    lo, hi = 0.0, 200.0  # the closest gap the law keeps cruising behind a cruising leader
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        ok = motion._keeps(
            0.0, 0.0, v_line, dt, d, j, de, m, math.inf, np.array([mid, math.inf, math.inf]),
            np.array([v_line, 0.0, 0.0]), np.zeros(3), True,
        )  # fmt: skip
        lo, hi = (lo, mid) if ok else (mid, hi)
    gap = hi
    lv, la, fv, fa = v_line, 0.0, v_line, 0.0
    jerks, ratios, standing = [], [], []
    for step in range(800):
        la1 = la  # the leader: cruising 5 s, then a jerk-limited service stop
        if step >= 20:
            la1 = max(la - j * dt, -d) if lv > la * la / (2 * j) else min(la + j * dt, 0.0)
        want = (v_line - fv) / dt
        gaps = np.array([gap, math.inf, math.inf])
        a = motion.comfortable_accel(
            want, fa, fv, dt, op.accel_mps2, d, j, de, m, math.inf, gaps,
            np.array([lv, 0.0, 0.0]), np.array([la, 0.0, 0.0]),
        )  # fmt: skip
        cap = motion.safe_ramp(fv, fa, gap, dt, de, m + de * dt * dt / 8)
        assert cap >= a  # the brick-wall cap never has to brake for it
        lv1, ldx, la1 = motion.ramp(lv, la, la1, dt)
        fv1, fdx, a_stand = motion.ramp(fv, fa, a, dt)
        if fv1 <= 0.0:
            standing.append(a_stand)
            a = 0.0
        gap += ldx - fdx
        jerks.append((a - fa) / dt)
        ratios.append(gap / (fv1**2 / (2 * de) + m))
        lv, la, fv, fa = lv1, (0.0 if lv1 <= 0.0 else la1), fv1, a
        if lv == 0.0 and fv == 0.0:
            break
    assert lv == 0.0 and fv == 0.0
    assert max(abs(x) for x in jerks) <= j + 1e-9
    assert min(standing) >= -motion.STAND_JOLT * j * dt
    assert min(ratios) >= 1.0
    print(f"max |jerk| {max(abs(x) for x in jerks):.4f} m/s³ (limit {j}), smallest gap ratio "
          f"{min(ratios):.3f}")  # fmt: skip


def test_a_follower_behind_a_leader_easing_off_keeps_the_jerk_limit():
    """Seed 3 of the demo at 422/h (vehicle 25 behind 13 on siding_2, t = 1226.5 s): a
    vehicle speeding up close behind a faster leader rides the brick-wall gap (at 5-6 m/s
    the leader's step is a tenth of the gap, so the following gap does not hold it back);
    the leader then eases its acceleration down at the jerk limit into a service stop. The
    law's look ahead took the leader's step at its present acceleration, which runs up to
    ``jerk dt³/6`` (2.6 mm) further than the leader does: each step the follower found the
    brick-wall gap millimetres short, used up its slack and then had to brake at the service
    rate at once (6.5-7.6 m/s³ here, 6.70 in the run). With the leader's least step
    (``motion.leader_step``) it answers within the jerk limit, whenever the leader eases."""
    from atn_viz.network import motion

    op = Operation()
    dt, j, d, de = DT_S, op.jerk_mps3, op.decel_mps2, op.emergency_decel_mps2
    m = op.headway_margin_m
    worst = []
    for ease_at in range(16):  # the steps the leader speeds up for before it eases off
        gap, fv, fa, lv, la = 6.93, 4.467, 0.662, 5.109, 0.658  # as in the run
        jerks, ratios = [], []
        for step in range(400):
            if step < ease_at:
                la1 = min(la + j * dt, op.accel_mps2)
            else:
                la1 = max(la - j * dt, -d) if lv > la * la / (2 * j) else min(la + j * dt, 0.0)
            want = motion.approach_accel(fv, fa, op.line_speed_mps, dt, j)
            a = motion.comfortable_accel(
                want, fa, fv, dt, op.accel_mps2, d, j, de, m, math.inf,
                np.array([gap, math.inf, math.inf]), np.array([lv, 0.0, 0.0]),
                np.array([la, 0.0, 0.0]),
            )  # fmt: skip
            lv1, ldx, la1 = motion.ramp(lv, la, la1, dt)
            fv1, fdx, _ = motion.ramp(fv, fa, a, dt)
            a = 0.0 if fv1 <= 0.0 else a
            jerks.append(abs(a - fa) / dt)
            gap += ldx - fdx
            ratios.append(gap / (fv1**2 / (2 * de) + m))
            lv, la, fv, fa = lv1, (0.0 if lv1 <= 0.0 else la1), fv1, a
            if lv == 0.0 and fv == 0.0:
                break
        assert lv == 0.0 and fv == 0.0
        assert min(ratios) >= 1.0
        worst.append(max(jerks))
    print(f"worst |jerk| over the 16 leaders: {max(worst):.4f} m/s³ (limit {j})")
    assert max(worst) <= j + 1e-9


@pytest.mark.parametrize("v", [0.044344320396758556, 1e-3, 0.5, 7.0])
def test_a_moving_vehicle_speeding_up_does_not_stand_within_its_step(v):
    """Seed 1 of the demo at 422/h (vehicle 7 creeping up its queue at 0.044 m/s, t =
    159.5 s): a step whose acceleration ramps from +0.298 m/s² to the next float up (a jerk
    of 2e-16) found the root −v/a0 of its speed as 0 and stood still at once, a 1.19 m/s³
    jolt. The roots are now taken without the cancelling difference."""
    from atn_viz.network import motion

    a0 = 0.2978063813848137
    for a1 in (a0, math.nextafter(a0, 1.0), math.nextafter(a0, -1.0)):
        v1, dx, a_end = motion.ramp(v, a0, a1, DT_S)
        assert v1 == pytest.approx(v + 0.5 * (a0 + a1) * DT_S, rel=1e-12)
        assert dx == pytest.approx(v * DT_S + (2 * a0 + a1) * DT_S**2 / 6, rel=1e-12)
        assert a_end == a1


def test_a_working_vehicle_queues_on_the_siding_and_a_free_one_leaves_it_room(net):
    """A siding takes its berths and a queue behind them back to QUEUE_CLEAR_M from its
    start for vehicles that work (before, two more: a carrying vehicle waved off by six
    working ones rode a whole lap); a free vehicle may stand in it but leaves
    WORKING_RESERVE places to the working ones."""
    from atn_viz.network.fleet import Fleet, Vehicle
    from atn_viz.network.stations import QUEUE_CLEAR_M, WORKING_RESERVE, room_at, siding_room

    fleet = Fleet(net, Operation.of(net, 10, 60.0))
    st = next(iter(fleet.stations.values()))
    siding = fleet.index[st.link]
    before = next(i for i, s in enumerate(fleet.succ) if siding in s)
    berths = fleet.berths_m(st)
    queue = siding_room(fleet, st) - len(berths)
    assert queue == int((berths[-1] - QUEUE_CLEAR_M) // fleet.op.berth_spacing_m) > 2
    on_link = [[] for _ in fleet.names]

    def holding(k):  # k vehicles working on the siding
        vs = [Vehicle([siding], berths[-1] - 5.5 * n, trip=n, idle=False) for n in range(k)]
        on_link[siding][:] = list(range(k))
        return vs

    me = Vehicle([before, siding], fleet.length[before] - 100.0, trip=99, idle=False)
    free = Vehicle([before, siding], fleet.length[before] - 100.0)
    assert room_at(fleet, holding(6), me, on_link) == (True, None)
    assert room_at(fleet, holding(siding_room(fleet, st)), me, on_link) == (False, None)
    room = siding_room(fleet, st)
    assert room_at(fleet, holding(room - WORKING_RESERVE - 1), free, on_link) == (True, None)
    assert room_at(fleet, holding(room - WORKING_RESERVE), free, on_link) == (False, None)


def test_a_passenger_is_booked_on_the_vehicle_setting_down_beside_them(net):
    """A passenger who comes to a station a vehicle is carrying someone to is served by
    that vehicle once it has set down, not by a free one sent empty from further (and the
    free one stays where it is)."""
    from atn_viz.network.fleet import Fleet

    op = Operation.of(net, 2, 900.0)
    names = list(net.stations)
    a, b = names[0], names[2]
    ride = Fleet(net, op).planned_time_s(a, b)
    dwell = net.stations[a].dwell_s
    trips = [(a, b, 0.0), (b, a, dwell + ride - 20.0)]
    log: list[dict] = []
    ran: dict[float, list[float]] = {}
    out = operate(
        net,
        op,
        trips,
        trip_log=log,
        on_step=lambda t, vs, w: ran.update({t: [v.empty_m for v in vs]}),
    )
    assert out["trips_completed"] == 2
    first, second = log
    assert second["vehicle"] == first["vehicle"]
    # it waits for the set-down (20 s away and the dwell), not the other's whole ride
    assert second["wait_s"] == pytest.approx(20.0 + dwell, abs=5.0) and second["wait_s"] < ride
    # until it is picked up the other only moves up a berth (before: sent, then recalled)
    assert ran[second["pickup_s"]][1 - first["vehicle"]] < op.berth_spacing_m + 0.01


def test_parked_vehicles_move_up_and_one_at_a_time_leaves_for_a_queue(net):
    """A parked vehicle with free berths ahead of it moves up to the front-most; for a
    working vehicle queued behind a full platform the front-most parked one leaves (before,
    every parked one ahead of it), and none more while one is leaving."""
    from atn_viz.network.fleet import Fleet, Vehicle
    from atn_viz.network.stations import blocking, move_up

    fleet = Fleet(net, Operation.of(net, 10, 60.0))
    st = next(iter(fleet.stations.values()))
    link = fleet.index[st.link]
    berths = fleet.berths_m(st)
    on_link = [[] for _ in fleet.names]
    rear = Vehicle([link], berths[2], station=st.name)
    on_link[link] = [0]
    move_up(fleet, [rear], on_link, 0.0)
    assert rear.target == (link, berths[0]) and rear.trip is None

    vs = [Vehicle([link], x, station=st.name) for x in berths]  # a full platform, parked
    queued = Vehicle([link], berths[-1] - 8.0, v=1.0, trip=0, idle=False, station=st.name)
    queued.target = (link, berths[-1] - fleet.op.berth_spacing_m)
    vs.append(queued)
    on_link[link] = list(range(len(vs)))
    assert blocking(fleet, vs, on_link) == [vs[0]]
    vs[0].station, vs[0].target = "elsewhere", (link + 1, 0.0)  # sent away: leaving
    assert blocking(fleet, vs, on_link) == []


def test_a_vehicle_waiting_at_a_merge_goes_before_the_main_line_once_it_has_waited(net):
    """At a merge's stop line beside a main line that always has a vehicle sooner, a
    siding's vehicle is refused its slot while the main line's would reach the merge first,
    until it has asked for STARVED_S; then it takes its place and the main line's slows
    for it (before, it waited for ever: 200 s and more on the 20-station network)."""
    from atn_viz.network.fleet import Fleet, Vehicle
    from atn_viz.network.merges import STARVED_S, MergeControl

    fleet = Fleet(net, Operation.of(net, 10, 60.0))
    mc = MergeControl(fleet)
    m, node = next(
        (m, n)
        for m, n in fleet.merges.items()
        if any(fleet.index[x] in fleet.station_of_link for x in n.ins)
    )
    siding = next(fleet.index[x] for x in node.ins if fleet.index[x] in fleet.station_of_link)
    main = next(fleet.index[x] for x in node.ins if fleet.index[x] != siding)
    out = fleet.index[node.outs[0]]
    me = Vehicle([siding, out], fleet.length[siding] - mc.zone_m, index=0)
    them = Vehicle([main, out], fleet.length[main] - 150.0, v=15.0, index=1)
    vs = [me, them]
    mc.now_s = 100.0
    d_me = mc.distance_to_merge(me, m)
    d_them = mc.distance_to_merge(them, m)
    assert mc.arrival_s(them, d_them, main) < mc.arrival_s(me, d_me, siding)
    mc.requests[m][1] = (99.0, None, 0.0, d_them, main)
    mc.requests[m][0] = (99.0, None, 0.0, d_me, siding)
    assert mc._may_reserve(vs, 0, m, siding, d_me) is None
    mc.requests[m][0] = (100.0 - STARVED_S, None, 0.0, d_me, siding)
    assert mc._may_reserve(vs, 0, m, siding, d_me) == 0


def test_every_trip_rides_within_the_jerk_and_service_limits(net):
    """Each trip's worst change of acceleration (``max_jerk_mps3``, from leaving its origin's
    berth to standing at its destination's, the final stop and the departure included) and
    hardest braking keep the comfort limits on the demo at 70 % of its bound (20 minutes of
    40 vehicles at 422 trips an hour): the ramped steps, the law's look ahead and smooth
    standing (before, 87 % of trips came to rest still braking, 2.07 m/s³ the median)."""
    from atn_viz.network.demand import random_trips

    op = Operation.of(net, 40, 1200.0)
    log: list[dict] = []
    out = operate(net, op, random_trips(net, 422.0, 1200.0, 3), trip_log=log)
    done = [r for r in log if r["dropoff_s"] is not None]
    assert len(done) > 80
    jerk = max(r["max_jerk_mps3"] for r in done)
    decel = max(r["max_decel_mps2"] for r in done)
    print(f"{len(done)} trips: worst jerk {jerk:.6f} m/s³ (limit {op.jerk_mps3}), worst "
          f"braking {decel:.6f} m/s² (limit {op.decel_mps2})")  # fmt: skip
    assert jerk <= op.jerk_mps3 + 1e-6
    assert decel <= op.decel_mps2 + 1e-9
    assert out["emergency_brakings"] == 0 and out["min_gap_ratio"] >= 1.0


def test_a_passenger_boards_the_front_most_ready_vehicle_of_the_platform(net):
    """A vehicle sent for a passenger that stops at a rear berth, behind a parked vehicle
    standing ready at the front one, hands the passenger to that one, which leaves without
    pushing anyone, and parks (before, it boarded them at the rear berth, and the one in
    front was pushed off its berth to let it out)."""
    from atn_viz.network.fleet import Fleet, Trip, Vehicle
    from atn_viz.network.stations import arrive, blocking

    fleet = Fleet(net, Operation.of(net, 2, 60.0))
    name, other = fleet.station_names[0], fleet.station_names[1]
    st = fleet.stations[name]
    link = fleet.index[st.link]
    berths = fleet.berths_m(st)
    front = Vehicle([link], berths[0], station=name, index=0)
    sent = Vehicle([link], berths[2], trip=0, idle=False, station=name, index=1)
    sent.target = (link, berths[2])
    demand = [Trip(name, other, 0.0, vehicle=1)]
    waiting = {name: [0], other: []}
    vs = [front, sent]
    arrive(fleet, sent, demand, waiting, 20.0, vs)
    assert demand[0].vehicle == 0 and demand[0].pickup_s == 20.0
    assert front.carrying and front.trip == 0 and front.station == other
    assert sent.trip is None and sent.target is None and sent.idle
    assert waiting[name] == []
    on_link = [[] for _ in fleet.names]
    on_link[link] = [0, 1]
    assert blocking(fleet, vs, on_link) == []  # nobody pushed: the front one leaves first


def test_a_standing_vehicles_kept_arrival_is_the_one_computed_afresh(net):
    """Fleet.arrival_s keeps the planned arrival of a vehicle standing with its dwell over
    by where it stands (the dispatch asks it of every parked vehicle every step): asked
    again, moved to another place, in a dwell or moving, it is what a fleet that kept
    nothing computes."""
    from atn_viz.network.fleet import Fleet, place

    op = Operation.of(net, 10, 60.0)
    kept = Fleet(net, op)
    t = 30.0
    me = place(kept)[-1]  # standing on a link of the main line
    stations = range(len(kept.station_names))

    def afresh(**state):
        fresh = Fleet(net, op)
        copy = place(fresh)[-1]
        for key, value in {"x": me.x, "v": me.v, "a": me.a, **state}.items():
            setattr(copy, key, value)
        return [fresh.arrival_s(copy, k, t) for k in stations]

    standing = [kept.arrival_s(me, k, t) for k in stations]
    assert [kept.arrival_s(me, k, t) for k in stations] == standing == afresh()
    me.x += 40.0  # stands further on: its own time, not the one kept for where it was
    further = [kept.arrival_s(me, k, t) for k in stations]
    assert further == afresh() != standing
    me.dwell_until = t + 7.0  # in a dwell there: the wait is added
    assert [kept.arrival_s(me, k, t) for k in stations] == [7.0 + a for a in further]
    me.dwell_until, me.v = -1.0, 2.0  # moving
    assert [kept.arrival_s(me, k, t) for k in stations] == afresh(v=2.0)
