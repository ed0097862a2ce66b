"""Stations, laps and joints: runs that dwell, rest on a joint, or go round many times, in
both directions and on both engines, end as the physics says (never "no progress")."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from atn_viz.control.settings import OpenLoop
from atn_viz.geometry.stations import wrap_station, wrap_stations
from atn_viz.geometry.track import Track
from atn_viz.io.scenario_file import load_scenario
from atn_viz.scenario import Initial
from atn_viz.sim.runner import Simulation

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
ENGINES = ("reference", "compiled")
#: the profile ends at rest at D; the controller holds it there to well under a millimetre
HOLD_M = 1e-3


def _demo():  # type: ignore[no-untyped-def]
    return load_scenario(SCENARIOS / "demo_controlled.toml")


def _open_loop(**changes):  # type: ignore[no-untyped-def]
    scn, _ = load_scenario(SCENARIOS / "demo_open_loop.toml")
    return replace(scn, winds=(), **changes)


def _run(scn, cg, engine):  # type: ignore[no-untyped-def]
    return Simulation(scn, cg, engine=engine).run()


def test_wrap_station_is_modulo_when_closed_and_clipped_when_open():
    assert wrap_station(2081.5, 2000.0, True) == pytest.approx(81.5)
    assert wrap_station(-20.0, 2000.0, True) == pytest.approx(1980.0)
    assert wrap_station(-20.0, 2000.0, False) == 0.0
    assert wrap_station(2081.5, 2000.0, False) == 2000.0
    s = np.array([-20.0, 5.0, 2081.5])
    assert np.allclose(wrap_stations(s, 2000.0, True), [1980.0, 5.0, 81.5])
    assert np.allclose(wrap_stations(s, 2000.0, False), [0.0, 5.0, 2000.0])


def test_locate_finds_the_lap_and_stretch_past_rounding():
    scn, _ = _demo()
    track = Track.of(scn.guideway)
    L, B = track.length_m, track.boundaries
    for lap in (0, 1, 7, -1, -3):
        for j in range(len(B) - 1):
            mid = lap * L + 0.5 * (B[j] + B[j + 1])
            at = track.locate(mid)
            assert at.stretch == j and at.offset_m == pytest.approx(lap * L)
            assert at.lo_m <= mid <= at.hi_m
        # on a joint (up to the rounding of the lap): a stretch that holds it within
        # the hysteresis, so the integrator leaves it only after moving
        joint = lap * L + B[3]
        for forward in (True, False):
            at = track.locate(joint, forward)
            assert at.stretch in (2, 3)
            assert at.lo_m - track.hysteresis_m < joint < at.hi_m + track.hysteresis_m
    # exactly on a joint: the stretch after it going forward, before it going backward
    assert track.locate(B[3], forward=True).stretch == 3
    assert track.locate(B[3], forward=False).stretch == 2
    # a whole number of laps that rounds just below itself is the start of the next lap
    s = math.nextafter(2 * L, 0.0)
    at = track.locate(s)
    assert at.lo_m <= s + track.hysteresis_m and at.hi_m >= s


@pytest.mark.parametrize("engine", ENGINES)
def test_a_dwell_at_the_start_holds_and_then_rides(engine):
    scn, cg = _demo()
    dwell = replace(scn, profile=replace(scn.profile, dwell_s=5.0), duration_s=90.0)
    r = _run(dwell, cg, engine)
    assert r.end_reason == "duration"
    early = r.t_s < 5.0
    assert np.max(np.abs(r["s_m"][early])) < HOLD_M  # held at the joint at s = 0
    assert abs(r["s_m"][-1] - 700.0) < HOLD_M


@pytest.mark.parametrize("engine", ENGINES)
def test_a_dwell_on_an_open_guideway_does_not_leave_it(engine):
    scn, cg = load_scenario(SCENARIOS / "s_curve_controlled.toml")
    dwell = replace(scn, profile=replace(scn.profile, dwell_s=5.0), duration_s=scn.duration_s + 5)
    r = _run(dwell, cg, engine)
    assert not r.failed, r.end_reason
    assert abs(r["s_m"][-1] - scn.profile.distance_m) < HOLD_M


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("s0", [0.0, "joint"])
def test_at_rest_with_no_force_stays_put(engine, s0):
    scn = _open_loop(open_loop=OpenLoop(propulsion_N=0.0), duration_s=20.0)
    track = Track.of(scn.guideway)
    start = float(track.boundaries[2]) if s0 == "joint" else 0.0
    level = scn.guideway.at(start).grade[0] == 0.0
    r = _run(replace(scn, initial=Initial(s_m=start)), None, engine)
    assert r.end_reason == "duration"
    if level:
        assert np.max(np.abs(r["s_m"] - start)) < 1e-9
    else:  # on a grade it rolls away from the joint: it must get off it
        assert abs(r["s_m"][-1] - start) > 1.0


@pytest.mark.parametrize("engine", ENGINES)
def test_a_controlled_trip_of_more_than_one_lap(engine):
    scn, cg = _demo()
    L = scn.guideway.length_m
    trip = replace(scn, profile=replace(scn.profile, distance_m=2500.0), duration_s=240.0)
    r = _run(trip, cg, engine)
    assert r.end_reason == "duration"
    assert abs(r["s_m"][-1] - 2500.0) < HOLD_M
    joints = Track.of(scn.guideway).boundaries.size - 1  # joints per lap, counting s = 0
    # every joint passed once: the first lap's, and the second lap's up to 2500 − L
    second = np.count_nonzero(Track.of(scn.guideway).boundaries[1:] < 2500.0 - L)
    assert r.joint_stops == joints + second


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("direction", [+1, -1])
def test_many_laps_open_loop_in_both_directions(engine, direction):
    scn = _open_loop()
    L = scn.guideway.length_m
    # a push in the direction of travel: faster than the grades can stop it
    push = 600.0 * direction
    run = replace(
        scn,
        open_loop=OpenLoop(propulsion_N=push),
        initial=Initial(s_m=20.0, s_dot_mps=12.0 * direction),
        duration_s=600.0,
    )
    r = _run(run, None, engine)
    assert r.end_reason == "duration", r.end_reason
    laps = abs(r["s_m"][-1] - 20.0) / L
    assert laps > 3.0
    assert np.all(np.diff(r["s_m"]) * direction > 0)  # it never turned round
    # stations on the guideway: the sampled position matches the station's, lap after lap
    x = scn.guideway.evaluate(wrap_stations(r["s_m"], L, True)).position_m[:, 0]
    assert np.max(np.abs(x - r["x_m"])) < 1e-9


def test_the_engines_agree_across_laps_and_joints():
    scn = _open_loop(
        open_loop=OpenLoop(propulsion_N=-600.0),
        initial=Initial(s_m=20.0, s_dot_mps=-12.0),
        duration_s=300.0,
    )
    a, b = (_run(scn, None, e) for e in ENGINES)
    assert a.joint_stops == b.joint_stops
    assert np.max(np.abs(a["s_m"] - b["s_m"])) < 1e-6
