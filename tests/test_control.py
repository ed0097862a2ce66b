"""The controller: profile, gains, the ideal closed loop, the thesis's controlled studies."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from atn_viz.cli import main
from atn_viz.control.profile import reference
from atn_viz.control.settings import Controller, Profile
from atn_viz.errors import InputError
from atn_viz.io.scenario_file import load_scenario
from atn_viz.sim import studies
from atn_viz.sim.runner import Simulation

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


def test_profile_shape():
    p = Profile(max_accel_mps2=5.0, cruise_speed_mps=15.0, distance_m=1000.0, dwell_s=3.0)
    T = p.ramp_s
    assert T == 6.0
    t = np.linspace(0, 90, 360001)
    s, v, a = reference(p, t)
    assert s[t <= 3.0].max() == 0.0 and s[-1] == 1000.0 and v[-1] == 0.0
    assert math.isclose(a.max(), 5.0, rel_tol=1e-7) and math.isclose(a.min(), -5.0, rel_tol=1e-7)
    assert math.isclose(v.max(), 15.0, rel_tol=1e-12)
    jerk = np.gradient(a, t)
    assert math.isclose(np.abs(jerk).max(), math.pi * 5.0 / T, rel_tol=1e-4)
    # s, v, a are consistent (derivatives of each other) and continuous everywhere
    assert np.abs(np.gradient(s, t) - v).max() < 1e-6 and np.abs(np.gradient(v, t) - a).max() < 1e-6
    assert np.abs(np.diff(a)).max() < 1e-3
    # stops exactly at D, at t0 + 2T + (D − v0 T)/v0
    t_stop = 3.0 + 2 * T + (1000.0 - 15.0 * T) / 15.0
    assert reference(p, t_stop)[0] == 1000.0 and abs(reference(p, t_stop - 1e-6)[0] - 1000) < 1e-9


def test_profile_too_short_is_an_error():
    with pytest.raises(InputError, match="shorter than the ramps need"):
        Profile(5.0, 15.0, 80.0)


def test_gains_match_ackermann():
    """The closed-form gains λ², 2λ are Ackermann's for the double integrator."""
    control = pytest.importorskip("control")
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    for lam in (0.4, 4.0, 12.0, 10.0):
        c = Controller(bogie_poles=(-lam, -lam))
        K = np.asarray(control.acker(A, B, [-c.bogie_lambda] * 2)).ravel()
        assert np.allclose(K, [lam * lam, 2 * lam], rtol=1e-12)


def _ideal(name: str, lam: float, feedforward: bool = False, model: str = "planar"):
    """Study-4 scenario with plant = model, no disturbances and a long cruise (3 km)."""
    scn, _ = load_scenario(SCENARIOS / name)
    vehicle = scn.vehicle.replace(arm_friction=None, model=model)
    ctrl = replace(
        scn.controller, bogie_poles=(-lam, -lam), vehicle=None, model=model, feedforward=feedforward
    )
    profile = replace(scn.profile, distance_m=3000.0)
    return replace(
        scn,
        vehicle=vehicle,
        controller=ctrl,
        winds=(),
        profile=profile,
        duration_s=220.0,
        output_rate_hz=20.0,
    )


@pytest.mark.parametrize(("lam", "lag"), [(0.4, 75.0), (4.0, 7.5), (12.0, 2.5)])
def test_ideal_closed_loop_is_the_double_integrator(lam, lag):
    scn = _ideal("controlled_planar_4.toml", lam)
    r = Simulation(scn).run()
    # integrate s̈ = λ²(s_ref − s) − 2λṡ on its own and compare the whole trajectory
    p = scn.profile

    def ode(t, y):
        return [y[1], lam * lam * (float(reference(p, t)[0]) - y[0]) - 2 * lam * y[1]]

    ref = solve_ivp(
        ode,
        (0, scn.duration_s),
        [0.0, 0.0],
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
        dense_output=True,
        max_step=0.5,
    )
    assert np.abs(ref.sol(r.t_s)[0] - r["s_m"]).max() <= 1e-6
    # and at cruise (after the loop settles) the lag is the analytic 2 ṡ / λ
    cruise_end = p.ramp_s + (p.distance_m - p.cruise_speed_mps * p.ramp_s) / p.cruise_speed_mps
    settled = (r.t_s > p.ramp_s + 30.0 / lam) & (r.t_s < cruise_end)
    assert settled.sum() > 50
    err = r["tracking_error_m"][settled] - 2.0 * r["s_dot_mps"][settled] / lam
    assert np.abs(err).max() <= 1e-6
    assert abs(2 * 15.0 / lam - lag) < 1e-12


def test_ideal_feedforward_tracks_exactly_on_3d_guideway():
    """General model for plant and controller on the demo loop: zero tracking error."""
    scn, _ = load_scenario(SCENARIOS / "demo_controlled.toml")
    r = Simulation(replace(scn, winds=())).run()
    assert np.abs(r["tracking_error_m"]).max() <= 1e-6


@pytest.fixture(scope="module")
def study4():
    return studies.controlled_planar()


@pytest.fixture(scope="module")
def study5():
    return studies.no_tilt_control()


def test_study4_peaks_within_the_profile(study4):
    a_max, T = 5.0, 6.0
    for run, lam in zip(study4.data["runs"], (0.4, 4.0, 12.0), strict=True):
        assert run["bogie_poles"] == [-lam, -lam]
        assert run["end_reason"] == "duration"
        # the plant follows the filtered profile: never more than the profile's own peaks,
        # plus a margin for the mass mismatch (1400 vs 1150 kg) the loop has to correct
        assert run["max_bogie_accel_mps2"] <= a_max * 1.02
        assert run["max_bogie_jerk_mps3"] <= math.pi * a_max / T * 1.02
    errors = [r["max_tracking_error_m"] for r in study4.data["runs"]]
    assert errors[0] > errors[1] > errors[2]
    assert abs(errors[2] - 2.5) < 0.05 and abs(errors[1] - 7.5) < 0.1


def test_study5_shows_the_reaction_tilt_control_removes(study4, study5):
    for with_tilt, without in zip(study4.data["runs"], study5.data["runs"], strict=True):
        assert without["max_tilt_power_kW"] == 0.0
        assert (
            without["max_horizontal_reaction_mps2"]
            > 2.5 * with_tilt["max_horizontal_reaction_mps2"]
        )


def test_feedforward_variant():
    data = studies.feedforward().data
    assert data["tracking_error_ratio"] >= 50.0
    assert data["peak_accel_excess"] <= 0.05


def test_general_controller_on_the_s_curve(guideway):
    scn, _ = load_scenario(SCENARIOS / "s_curve_controlled.toml")
    r = Simulation(scn).run()
    g = guideway("s_curve")
    assert np.abs(r["tracking_error_m"]).max() < 1e-6
    fr = g.evaluate(np.clip(r["s_m"], 0, g.length_m))
    kz, dkz = np.abs(fr.k_1pm[:, 2]), np.abs(fr.dk_ds_1pm2[:, 2])
    cruise = np.abs(r["s_dot_mps"] - 12.0) < 1e-3
    arcs = (np.abs(kz - 1 / 80.0) < 1e-6) & cruise
    spirals = (dkz > 1e-6) & cruise
    # on the arcs, once the swing from the spiral has settled (1 s = 12 m past the joints)
    j = g.joints_s_m
    settled = np.min(np.abs(r["s_m"][:, None] - j[None, :]), axis=1) > 12.0
    lateral = np.abs(r["lateral_mps2"])
    assert arcs.sum() > 500 and (arcs & settled).sum() > 200
    assert lateral[arcs & settled].max() < 0.05
    # the transient where a spiral meets an arc, and the spirals, are reported, not hidden
    assert 0.05 < lateral[arcs].max() < 0.2 and lateral[spirals].max() < 0.2


def test_reproduce_json_for_controlled_studies(capsys, tmp_path):
    assert main(["reproduce", "general-controller", "--json", "--plots", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)["studies"]["general-controller"]
    assert [r["bogie_poles"] for r in data["runs"]] == [[-0.4, -0.4], [-4.0, -4.0], [-12.0, -12.0]]
    assert all("max_tracking_error_m" in r for r in data["runs"])
    png = tmp_path / "general_controller.png"
    assert png.stat().st_size > 50_000
    from matplotlib.image import imread

    img = imread(png)
    assert img.shape[0] > 500 and img[..., :3].std() > 0.05  # a real figure, not blank


def test_a_profile_over_an_array_is_its_scalar_value_at_each_time():
    """``reference`` on arrays runs the scalar functions compiled in a loop: the same bits."""
    from atn_viz.control import profile as P
    from atn_viz.io.scenario_file import load_scenario

    for name in ("demo_controlled.toml", "planned_demo.toml"):
        pr = load_scenario(Path(__file__).resolve().parent.parent / "scenarios" / name)[0].profile
        t = np.linspace(-1.0, 120.0, 3000).reshape(3, 1000)
        got = np.stack(P.reference(pr, t), axis=-1)
        scalar = np.array([[P.reference(pr, float(x)) for x in row] for row in t])
        assert np.array_equal(got, scalar), name
