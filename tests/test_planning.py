"""The speed planner (docs/planning.md): limits kept, optimality against independent optima,
the ride, the command and its bad input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from atn_viz.cli import main
from atn_viz.errors import InputError
from atn_viz.geometry.comfort import specific_force_components, tilt_setpoint
from atn_viz.geometry.criteria import Criteria
from atn_viz.io.guideway_file import guideway_from_dict, load_guideway
from atn_viz.planning.speed import plan_trip, trip_of

ROOT = Path(__file__).resolve().parent.parent
GUIDEWAYS = ROOT / "guideways"


def _straight(length: float = 600.0) -> object:
    return guideway_from_dict(
        {
            "name": "straight",
            "start": {"position_m": [0.0, 0.0, 0.0], "heading_deg": 0.0},
            "segments": [{"kind": "straight", "length_m": length}],
        }
    )


@pytest.fixture(scope="module")
def plans():
    out = {}
    for name in ("demo_loop", "s_curve", "banked_hills"):
        g = load_guideway(GUIDEWAYS / f"{name}.toml")
        out[name] = plan_trip(g, trip_of(g))
    return out


@pytest.mark.parametrize("name", ["demo_loop", "s_curve", "banked_hills"])
def test_every_limit_holds_at_the_local_speed(plans, name):
    """validate's own formulas at the planned speed, and lateral jerk and roll rate by
    differentiating the planned motion in time (not the planner's expressions)."""
    p = plans[name]
    c = p.criteria
    g = p.guideway
    fr = g.evaluate(p.s_m)
    v = p.v_mps
    q_ref = tilt_setpoint(fr, v, c.gravity_mps2)
    assert np.max(np.abs(np.degrees(q_ref))) <= c.max_tilt_deg * (1 + 1e-9)
    f_y, f_z = specific_force_components(fr, v, c.gravity_mps2)
    q = np.clip(q_ref, -math.radians(c.max_tilt_deg), math.radians(c.max_tilt_deg))
    assert np.max(np.abs(f_y * np.cos(q) + f_z * np.sin(q))) <= c.max_lateral_accel_mps2 + 1e-9
    assert np.max(v * v * np.abs(fr.k_1pm[:, 1])) <= c.max_vertical_accel_mps2 * (1 + 1e-9)
    assert np.max(v) <= c.line_speed_mps * (1 + 1e-9)
    # in time: the same stations, their times; central differences inside each leg
    inner = (np.diff(p.t_s[:-1]) > 0) & (np.diff(p.t_s[1:]) > 0)
    idx = np.arange(1, len(v) - 1)[inner]
    dt = p.t_s[idx + 1] - p.t_s[idx - 1]
    lateral = v * v * fr.k_1pm[:, 2]
    lat_jerk = (lateral[idx + 1] - lateral[idx - 1]) / dt
    roll = (q_ref[idx + 1] - q_ref[idx - 1]) / dt
    accel = (v[idx + 1] - v[idx - 1]) / dt
    # the grid is 1 m: differences across a station carry O(h) error at curvature joints
    assert np.max(np.abs(lat_jerk)) <= c.max_lateral_jerk_mps3 * 1.05
    assert np.max(np.abs(np.degrees(roll))) <= c.max_roll_rate_degps * 1.05
    assert np.max(accel) <= c.max_accel_mps2 * 1.02
    assert np.min(accel) >= -c.max_decel_mps2 * 1.02
    assert np.max(np.abs(p.jerk_mps3)) <= c.max_jerk_mps3 * (1 + 1e-6)
    assert max(p.worst().values()) <= 1 + 1e-6


def test_jerk_free_bound_is_the_trapezoid_on_a_straight():
    """Without curves the minimum time is accelerate, cruise, brake: known in closed form."""
    g = _straight()
    c = Criteria()
    p = plan_trip(g, trip_of(g), step_m=0.25)
    v, A, D = c.line_speed_mps, c.max_accel_mps2, c.max_decel_mps2
    exact = 600.0 / v + v / (2 * A) + v / (2 * D)
    assert p.bound_time_s == pytest.approx(exact, rel=2e-3)
    assert p.trip_time_s >= p.bound_time_s


def test_jerk_limited_plan_is_near_ruckigs_optimum_on_a_straight():
    """Ruckig's time-optimal jerk-limited rest-to-rest motion is the true optimum here: the
    plan cannot beat it and comes within 1 %."""
    from ruckig import InputParameter, Ruckig, Trajectory

    g = _straight()
    c = Criteria()
    p = plan_trip(g, trip_of(g))
    inp = InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [600.0], [0.0], [0.0]
    inp.max_velocity, inp.max_jerk = [c.line_speed_mps], [c.max_jerk_mps3]
    inp.max_acceleration, inp.min_acceleration = [c.max_accel_mps2], [-c.max_decel_mps2]
    traj = Trajectory(1)
    Ruckig(1).calculate(inp, traj)
    assert traj.duration * (1 - 1e-3) <= p.trip_time_s <= traj.duration * 1.01


def _first_programme(name: str):
    """A leg's first linear programme (at the jerk-free bound), its bounds and weights."""
    from atn_viz.planning import speed

    g = load_guideway(GUIDEWAYS / f"{name}.toml")
    trip = trip_of(g)
    L = speed.limit_values(g.criteria)
    d, s, C = speed.leg_stations(g, trip.from_s_m, 0.0, trip.distance_m)
    x_max, bound = speed.jerk_free_bound(C, L, float(d[1] - d[0]))
    leg = speed.Leg(d, s, C, x_max, bound, bound.copy())
    lp = speed._programme(C, L, leg.h, bound, np.ones(len(d)))
    upper = np.minimum(np.minimum(x_max, bound), speed.rest_envelope(leg, L))
    return speed, leg, L, lp, upper, np.maximum(bound, speed.SLOW_X) ** -1.5


@pytest.mark.parametrize("name", ["demo_loop", "s_curve"])
def test_the_two_sided_programme_is_linprogs(name):
    """Each limit one two-sided row, handed to HiGHS from arrays, is the programme SciPy's
    linprog solves with every row as two one-sided ones: the same optimum."""
    from scipy.optimize import linprog
    from scipy.sparse import csr_matrix, vstack

    _, _, _, lp, upper, w = _first_programme(name)
    A = csr_matrix((lp.value, lp.index, lp.start), shape=(len(lp.lower), lp.n))
    ref = linprog(
        -w,
        A_ub=vstack([A, -A]),
        b_ub=np.concatenate([lp.upper, -lp.lower]),
        bounds=np.column_stack([np.zeros(lp.n), upper]),
        method="highs",
    )
    assert ref.status == 0
    x = lp.solve(upper, w)
    assert x is not None
    gap = np.max(np.abs(x - ref.x)) / np.max(ref.x)
    print(f"{name}: highspy against linprog, largest difference {gap:.2e} of the top x")
    assert gap < 1e-9
    assert lp.keeps(x)


@pytest.mark.parametrize("name", ["demo_loop", "s_curve"])
def test_a_programme_that_the_last_iterate_keeps_is_not_solved(name):
    """The programme after the plan's last one (bounded by that iterate, linearised there):
    the iterate keeps its rows, and solving it returns the iterate itself, as the planner
    takes it without solving."""
    speed, leg, L, _, _, _ = _first_programme(name)
    speed._limit_jerk(leg, L)
    assert leg.programmes == 1
    lp = speed._programme(leg.C, L, leg.h, leg.x, np.ones(len(leg.x)))
    upper = np.minimum(np.minimum(leg.x_max, leg.x), speed.rest_envelope(leg, L))
    assert np.array_equal(upper, leg.x) and lp.keeps(leg.x)
    x = lp.solve(upper, np.maximum(leg.x, speed.SLOW_X) ** -1.5)
    assert x is not None
    print(f"{name}: the solved programme's x differs by {np.max(np.abs(x - leg.x)):.2e}")
    assert np.max(np.abs(x - leg.x)) <= 1e-9 * np.max(leg.x)
    # and an iterate that breaks a row is not kept
    broken = leg.x.copy()
    broken[len(broken) // 2] *= 0.5
    assert not lp.keeps(broken)


def test_rows_far_below_the_solver_tolerance_are_kept_to_their_own_limit():
    """Limits so small that the rows' own bounds (2 J h² / √x̄ ~ 1e-10) are far below
    HiGHS's absolute feasibility tolerance (1e-7): the jerk-free bound kept every row to
    that tolerance and was taken unsolved, 2.8 times over the jerk limit (an AssertionError,
    a traceback); each row divided by its own limit, the plan keeps every limit."""
    from dataclasses import replace

    from atn_viz.planning import kernel, speed

    g = load_guideway(GUIDEWAYS / "demo_loop.toml")
    trip = trip_of(g)
    c = replace(g.criteria, max_accel_mps2=1e-9, max_decel_mps2=1e-9, max_jerk_mps3=1e-12)
    L = speed.limit_values(c)
    leg = speed.plan_leg(*speed.leg_stations(g, trip.from_s_m, 0.0, trip.distance_m), L)
    assert leg.programmes >= 1  # the bound never keeps every limit: a programme is solved
    _t, _v, a, j = speed.kinematics(leg.x, leg.h)
    worst = float(np.max(kernel.ratios(leg.C, L, leg.x, a, j)))
    print(f"accel 1e-9 m/s^2, jerk 1e-12 m/s^3: worst value / limit {worst:.12f}")
    assert worst <= 1.0 + 1e-9


def test_the_jerk_limit_costs_a_few_percent_on_a_trip_with_curves(plans):
    for name in ("demo_loop", "s_curve"):
        p = plans[name]
        assert p.bound_time_s <= p.trip_time_s <= p.bound_time_s * 1.05, name
    # and the single-speed ride for the same limits is slower
    assert plans["s_curve"].single_speed()["trip_time_s"] > plans["s_curve"].trip_time_s


def test_binding_stretches_name_the_limit_that_holds(plans):
    p = plans["s_curve"]
    names = {b["limit"] for b in p.binding_stretches()}
    assert "lateral_jerk" in names and "max_accel" in names and "max_decel" in names
    for b in p.binding_stretches():
        assert b["from_trip_m"] <= b["to_trip_m"]
        assert b["speed_mps"] < p.criteria.line_speed_mps


def test_stops_dwell_and_legs():
    g = load_guideway(GUIDEWAYS / "demo_loop.toml")
    p = plan_trip(g, trip_of(g, 100.0, None, (700.0, 1400.0), 30.0))
    rest = np.flatnonzero(p.v_mps == 0.0)
    stops = p.d_m[rest]
    assert np.any(np.isclose(stops, 600.0)) and np.any(np.isclose(stops, 1300.0))
    dwell = np.diff(p.t_s)
    assert np.count_nonzero(np.isclose(dwell, 30.0)) == 2
    assert p.s_m[0] == pytest.approx(100.0) and p.d_m[-1] == pytest.approx(g.length_m)


@pytest.mark.parametrize("name", ["demo_loop", "s_curve"])
def test_the_ride_keeps_every_planned_limit_within_5_percent(plans, name):
    from atn_viz.sim.ride import ride, ride_ratios

    result, scenario = ride(plans[name])
    assert not result.failed, result.end_reason
    assert scenario.winds and scenario.vehicle.arm_friction is not None  # gust and friction
    ratios = ride_ratios(result, plans[name])
    assert set(ratios) == set(plans[name].worst())
    assert max(ratios.values()) <= 1.05, ratios
    # the recording's reference speed is the plan's
    assert np.nanmax(result["s_dot_ref_mps"]) == pytest.approx(plans[name].v_mps.max(), rel=1e-3)


def test_plan_command_json_csv_plot(tmp_path, capsys):
    csv, png = tmp_path / "p.csv", tmp_path / "p.png"
    args = [
        "plan",
        str(GUIDEWAYS / "s_curve.toml"),
        "--json",
        "--csv",
        str(csv),
        "--plot",
        str(png),
    ]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("trip_time_s", "binding", "losses", "jerk_free_time_s", "single_speed", "wall_s"):
        assert key in out
    assert {"from_s_m", "to_s_m", "limit", "speed_mps"} <= set(out["binding"][0])
    header = csv.read_text().splitlines()[0]
    assert header == "s_m,t_s,v_mps,a_mps2,jerk_mps3,binding"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = np.genfromtxt(csv, delimiter=",", skip_header=1, usecols=(1, 2))
    assert rows[-1, 0] == pytest.approx(out["trip_time_s"])


def test_a_planned_scenario_rides(tmp_path):
    from atn_viz.control.settings import PlannedProfile
    from atn_viz.io.scenario_file import load_scenario

    scn, _ = load_scenario(ROOT / "scenarios" / "planned_demo.toml")
    assert isinstance(scn.profile, PlannedProfile)
    text = (ROOT / "scenarios" / "planned_demo.toml").read_text()
    text = text.replace("../guideways/", str(GUIDEWAYS) + "/")
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('kind = "planned"', 'kind = "planned"\nmax_jerk_mps3 = -1.0'))
    with pytest.raises(InputError, match=r"profile\.max_jerk_mps3"):
        load_scenario(bad)


@pytest.mark.parametrize(
    ("args", "expect"),
    [
        (["--from", "300", "--to", "100"], "--to: the trip must run forward"),
        (["--stop", "5000"], "--stop: station 5000 m is outside"),
        (["--dwell-s", "10"], "--dwell-s: a dwell needs a stop"),
        (["--from", "nan"], "--from"),
        (["--rrd", "x.rrd"], "--rrd: a recording needs --simulate"),
        (["--plot", "x.svg"], "--plot: the figure is a PNG"),
        (["--step-m", "0"], "--step-m"),
    ],
)
def test_bad_plan_options_are_one_line(args, expect, capsys):
    assert main(["plan", str(GUIDEWAYS / "s_curve.toml"), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expect in err, err


@pytest.mark.parametrize("value", ["0.0", "-1.0", "nan"])
def test_limits_at_or_below_zero_or_nan_are_refused(tmp_path, value, capsys):
    text = (GUIDEWAYS / "s_curve.toml").read_text()
    path = tmp_path / "g.toml"
    path.write_text(
        text + f"\n[criteria]\nmax_decel_mps2 = {value}\n"
        if "[criteria]" not in text
        else text.replace("[criteria]", f"[criteria]\nmax_decel_mps2 = {value}")
    )
    assert main(["plan", str(path)]) == 2
    err = capsys.readouterr().err
    assert "max_decel_mps2" in err and len(err.strip().splitlines()) == 1


def _with_criteria(tmp_path, lines: str) -> Path:
    text = (GUIDEWAYS / "s_curve.toml").read_text()
    path = tmp_path / "g.toml"
    path.write_text(text.replace("[criteria]", f"[criteria]\n{lines}"))
    return path


def test_a_line_speed_too_small_for_a_vehicle_is_one_line(tmp_path, capsys):
    """1e-6 m/s: the jerk-limited motion over the short leg lasts 3e6 s, which the reference
    sampled every 10 ms (10^11 points: the planner ran for minutes); now refused at once."""
    assert main(["plan", str(_with_criteria(tmp_path, "line_speed_mps = 1e-6"))]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "line_speed_mps" in err and "more than a day" in err


def test_a_limit_the_planner_cannot_keep_is_one_line(monkeypatch, capsys):
    """Where the last programme's plan still breaks a limit (limits out of the planner's
    numerical range) the error names that limit's key, not an AssertionError's traceback."""
    from atn_viz.planning import kernel

    real = kernel.ratios

    def over(C, L, x, a, j):  # the jerk column 1.5 times its limit at one station
        r = real(C, L, x, a, j)
        r[len(r) // 2, kernel.LIMITS.index("max_jerk")] = 1.5
        return r

    monkeypatch.setattr(kernel, "ratios", over)
    assert main(["plan", str(GUIDEWAYS / "s_curve.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "max_jerk_mps3" in err and "1.5 times" in err, err


def test_a_solver_stopped_short_is_not_called_no_profile(monkeypatch, capsys):
    """HiGHS held to one simplex iteration stops without an optimum: the one line says so,
    not that the limits leave no profile."""
    import highspy

    run = highspy.Highs.run

    def one_iteration(self):
        self.setOptionValue("simplex_iteration_limit", 1)
        return run(self)

    monkeypatch.setattr(highspy.Highs, "run", one_iteration)
    assert main(["plan", str(GUIDEWAYS / "s_curve.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Iteration limit reached" in err, err


def test_a_sweep_varies_the_planned_limits(tmp_path):
    import csv

    sweep = tmp_path / "s.toml"
    sweep.write_text(
        f'base = "{ROOT / "scenarios" / "planned_demo.toml"}"\n'
        "[vary]\nmax_jerk_mps3 = [0.5, 1.0]\nline_speed_mps = [12.0]\n"
    )
    out = tmp_path / "s.csv"
    assert main(["sweep", str(sweep), "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert [r["max_jerk_mps3"] for r in rows] == ["0.5", "1.0"]
    # a gentler jerk limit rides gentler: lower bogie jerk, and the comfort columns are there
    jerks = [float(r["max_bogie_jerk_mps3"]) for r in rows]
    assert jerks[0] < jerks[1] <= 1.05
    assert all(float(r["msdv_z_mps1_5"]) > 0 for r in rows)


def test_a_sweep_of_plan_limits_needs_a_planned_base(tmp_path, capsys):
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        f'base = "{ROOT / "scenarios" / "demo_controlled.toml"}"\n[vary]\nmax_jerk_mps3 = [0.5]\n'
    )
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "s.csv")]) == 2
    assert "vary.max_jerk_mps3" in capsys.readouterr().err


def test_advice_per_curve(capsys):
    from atn_viz.io.fields import read_toml
    from atn_viz.planning.advice import advise, min_radius_m, min_spiral_m

    c = Criteria()
    V = 15.0
    # the formulas: tilt radius, lateral-jerk spiral v³/(R j), clothoid roll spiral v³/(gRφ̇)
    assert min_radius_m(V, c) == pytest.approx(V**2 / (c.gravity_mps2 * math.tan(math.radians(25))))
    jerk_len = V**3 / (80.0 * c.max_lateral_jerk_mps3)
    roll_len = V**3 / (c.gravity_mps2 * 80.0 * math.radians(c.max_roll_rate_degps))
    assert min_spiral_m(V, 80.0, "linear", c)[0] == pytest.approx(max(jerk_len, roll_len), rel=1e-9)
    # a Bloss spiral peaks at 1.5× a clothoid's curvature rate
    assert min_spiral_m(V, 80.0, "bloss", c)[0] == pytest.approx(1.5 * jerk_len, rel=1e-6)
    path = GUIDEWAYS / "s_curve.toml"
    out = advise(load_guideway(path), read_toml(path))
    assert out["speed_mps"] == c.line_speed_mps
    for curve in out["curves"]:
        assert curve["binding"] == "lateral_jerk" and curve["time_cost_s"] > 0
        s = curve["suggestion"]
        assert s["fits"] and s["saves_s"] > 0
        # the suggested curve passes at line speed: its own minimum spiral is what it has
        assert min_spiral_m(V, s["radius_m"], curve["shape"], c)[0] <= s["spiral_m"]
    assert main(["advise", str(path), "--speed", "10", "--json"]) == 0
    slow = json.loads(capsys.readouterr().out)
    assert all(c["binding"] == "none" for c in slow["curves"])  # designed for 12 m/s
    assert main(["advise", str(path), "--speed", "-3"]) == 2
    assert "--speed" in capsys.readouterr().err


@pytest.mark.parametrize("args", [["--to", "100.5"], ["--to", "103"], ["--stop", "2"]])
def test_short_legs_start_and_stop_jerk_limited(args, capsys):
    """Legs too short for the plan's own start and stop ride one jerk-limited motion."""
    full = ["plan", str(GUIDEWAYS / "s_curve.toml"), "--from", "100", *args, "--json"]
    if args[0] == "--stop":
        full = ["plan", str(GUIDEWAYS / "s_curve.toml"), *args, "--json"]
    assert main(full) == 0
    out = json.loads(capsys.readouterr().out)
    assert max(out["worst_ratio"].values()) <= 1 + 1e-6


@pytest.mark.parametrize("name", ["demo_loop", "s_curve", "banked_hills", "euler_spiral"])
@pytest.mark.parametrize("tight", [False, True])
def test_the_lowest_ceiling_is_the_lowest_of_every_ceiling(name, tight):
    """``kernel.lowest_ceiling`` (what the single cruise speed needs, without every ceiling
    at every station) is bit for bit the lowest of the six ``kernel.ceiling`` arrays."""
    from dataclasses import replace

    from atn_viz.planning import kernel
    from atn_viz.planning.speed import (
        CEILING_ITERATIONS,
        CEILING_SCAN,
        leg_stations,
        limit_values,
    )

    g = load_guideway(GUIDEWAYS / f"{name}.toml")
    c = g.criteria or Criteria()
    if tight:  # every limit nearer: the tilt and roll rate bind, some stations at low speed
        c = replace(c, max_tilt_deg=4.0, max_roll_rate_degps=2.0, max_lateral_jerk_mps3=0.2)
    L = limit_values(c)
    _, _, C = leg_stations(g, 0.0, 0.0, g.length_m)
    every = [kernel.ceiling(C, L, k, CEILING_SCAN, CEILING_ITERATIONS) for k in range(6)]
    lowest = min(float(np.min(x)) for x in every)
    assert kernel.lowest_ceiling(C, L, CEILING_SCAN, CEILING_ITERATIONS) == lowest
    assert lowest < L[9] ** 2  # some limit holds the speed below line speed somewhere
