"""Known answers for the thesis studies 1, 2, 3 and 7 (docs/studies.md), with the reasons."""

from __future__ import annotations

import json

import numpy as np
import pytest

from atn_viz.cli import main
from atn_viz.sim import studies


@pytest.fixture(scope="module")
def study1():
    return studies.planar_comparison()


@pytest.fixture(scope="module")
def study3():
    return studies.general_comparison()


@pytest.mark.slow
def test_study1_three_models_agree(study1):
    pairs = {(p["a"], p["b"]): p["max_abs_diff"] for p in study1.data["pairs"]}
    assert set(pairs) == {("hand", "general"), ("hand", "sympy"), ("general", "sympy")}
    for d in pairs.values():
        # issue target 1e-6 m after 300 s (thesis: 9.3e-6 m); the models differ by rounding,
        # so what remains is the integrator's step-sequence noise at rtol = 1e-10
        assert d["s_m"] <= 1e-6
        assert d["q_rad"] <= 1e-6 and d["s_dot_mps"] <= 1e-7
    run = study1.results[0]
    assert run.t_s[-1] == 300.0 and run["s_m"][-1] > 14000  # 24 laps at ~50 m/s


@pytest.mark.slow
def test_study1_gust_is_what_moves_the_cabin(study1):
    run = study1.results[0]
    before = run["t_s"] < 100
    # no damping, no gust before 100 s: the swing about the centrifugal tilt repeats
    q = run["q_rad"][before]
    assert q.min() < -2.0 and q.max() <= 1e-9
    assert abs(np.ptp(run["energy_J"][before]) / run["energy_J"][0]) < 1e-9


def test_study3_point_table_general_model(study3):
    d = study3.data["pairs"][0]["max_abs_diff"]
    assert d["s_m"] <= 1e-4  # issue target; thesis 4.6e-2 m


def test_study2_frame_validation_figures():
    data = studies.frame_validation().data
    thesis = {"max_orthonormality_error": 1e-4, "max_det_error": 1e-6}
    for case in data["cases"]:
        for key, worst in thesis.items():
            assert case[key] <= worst * 1e-4, (case["name"], key)
        assert max(case["max_unit_vector_error"]) <= 2.5e-6 * 1e-4
    by = {(c["name"], c["frame"]): c for c in data["cases"]}
    assert by[("circle, analytic segments", "vertical")]["max_curvature_error_1pm"] <= 1e-15
    # the quintic interpolant's own curvature error on 100 points (h = 6.28 m): the figure
    # is set by the spline, 2.2e-10 1/m (docs/geometry.md asks ≤ 1e-8); degree 7 removes it
    quintic = by[("circle, 100-point table", "vertical")]["max_curvature_error_1pm"]
    assert quintic <= 1e-8
    assert by[("circle, table, degree-7 spline", "vertical")]["max_curvature_error_1pm"] <= 1e-11


def test_study7_euler_spiral(capsys):
    assert main(["reproduce", "euler-spiral", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)["studies"]["euler-spiral"]
    assert data["end_reason"] == "end_of_guideway" and data["t_end_s"] < 120
    assert data["curvature_vs_pi_A_s_1pm"] <= 1e-10
    assert data["max_orthonormality_error"] <= 1e-12 and data["max_det_error"] <= 1e-12
    assert max(data["max_unit_vector_error"]) <= 1e-12  # against θ = π A s² / 2
    states = data["states"]
    assert states[0]["s_m"] == 0.0 and states[0]["s_dot_mps"] == 0.0
    assert abs(states[-1]["s_m"] - 1000.0) < 1e-6
    # the cabin swings out (q < 0 on a left turn) more as the curve tightens: after the gust,
    # |q| follows the curvature up
    late = [s for s in states if s["t_s"] >= 80]
    tilts = [abs(s["q_rad"]) for s in late]
    assert all(np.diff(tilts) > 0) and all(s["q_rad"] < 0 for s in late)
    assert (
        np.corrcoef([s["curvature_1pm"] for s in states], [abs(s["q_rad"]) for s in states])[0, 1]
        > 0.8
    )


def test_reproduce_rejects_unknown_study(capsys):
    assert main(["reproduce", "no-such-study"]) == 2
    assert "unknown study" in capsys.readouterr().err
