"""The three formulations of the equations of motion agree; forces behave as docs/model.md says."""

from __future__ import annotations

import math

import numpy as np
import pytest
from dynamics_support import frame_rows, random_inputs

from atn_viz.dynamics.derivation import sympy_accelerations
from atn_viz.dynamics.forces import WindGust, arm_friction_torque, davis_resistance
from atn_viz.dynamics.general import general_mass_forcing, solve_2x2
from atn_viz.dynamics.planar import Circle, planar_mass_forcing

#: agreement of s̈, q̈ between formulations, relative to the size of the terms
AGREEMENT = 1e-12


def _general(fr, p):
    rows, k, dk = frame_rows(fr)
    mf = general_mass_forcing(
        rows,
        k,
        dk,
        p["s_dot"],
        np.cos(p["q"]),
        np.sin(p["q"]),
        p["q_dot"],
        p["m_B"],
        p["m_C"],
        p["l_c"],
        p["g"],
        p["F_R"],
        p["T_arm"],
        list(p["wind"]),
    )
    return solve_2x2(mf, p["F_P"], p["T_A"]), mf


def _sympy(fr, p, i):
    return sympy_accelerations(
        fr.R[i],
        fr.dR_ds[i],
        fr.d2R_ds2[i],
        p["s_dot"][i],
        p["q"][i],
        p["q_dot"][i],
        p["m_B"][i],
        p["m_C"][i],
        p["l_c"][i],
        p["g"][i],
        p["F_P"][i],
        p["T_A"][i],
        p["F_R"][i],
        p["T_arm"][i],
        p["wind"][:, i],
    )


def _scale(mf, p):
    """Size of the terms in each equation, for a relative comparison."""
    s1 = np.abs(mf.f1) + np.abs(p["F_P"]) + mf.M11 * 1.0
    s2 = np.abs(mf.f2) + np.abs(p["T_A"]) + mf.M22 * 1.0
    return s1 / mf.M11, s2 / mf.M22


def test_planar_general_sympy_agree_on_the_circle(guideway):
    g = guideway("circle_100m")
    rng = np.random.default_rng(7)
    n = 3000
    s = rng.uniform(0, g.length_m, n)
    fr = g.evaluate(s)
    p = random_inputs(rng, n)
    (sdd_g, qdd_g), mf = _general(fr, p)
    circle = Circle.of(g)
    mp = planar_mass_forcing(
        circle.curvature_1pm,
        circle.phase0_rad,
        s,
        p["s_dot"],
        p["q"],
        p["q_dot"],
        p["m_B"],
        p["m_C"],
        p["l_c"],
        p["g"],
        p["F_R"],
        p["T_arm"],
        list(p["wind"]),
    )
    sdd_p, qdd_p = solve_2x2(mp, p["F_P"], p["T_A"])
    sc1, sc2 = _scale(mf, p)
    assert np.max(np.abs(sdd_g - sdd_p) / sc1) <= AGREEMENT
    assert np.max(np.abs(qdd_g - qdd_p) / sc2) <= AGREEMENT
    for i in range(0, n, 3):
        sdd_s, qdd_s = _sympy(fr, p, i)
        assert abs(sdd_s - sdd_g[i]) / sc1[i] <= AGREEMENT
        assert abs(qdd_s - qdd_g[i]) / sc2[i] <= AGREEMENT


@pytest.mark.parametrize("name", ["banked_hills", "demo_loop", "s_curve"])
def test_general_and_sympy_agree_on_3d_guideways(guideway, name):
    g = guideway(name)
    rng = np.random.default_rng(11)
    n = 1200
    fr = g.evaluate(rng.uniform(0, g.length_m, n))
    assert np.abs(fr.k_1pm[:, 0]).max() > 0  # twist present where it should be tested
    p = random_inputs(rng, n)
    (sdd_g, qdd_g), mf = _general(fr, p)
    sc1, sc2 = _scale(mf, p)
    for i in range(n):
        sdd_s, qdd_s = _sympy(fr, p, i)
        assert abs(sdd_s - sdd_g[i]) / sc1[i] <= AGREEMENT
        assert abs(qdd_s - qdd_g[i]) / sc2[i] <= AGREEMENT


def test_mass_matrix_coupling_is_the_twist(guideway):
    """M12 = m_C l_c² k_x: zero on the circle, non-zero where the frame twists."""
    g = guideway("banked_hills")
    fr = g.evaluate(np.linspace(0, g.length_m, 500))
    rows, k, dk = frame_rows(fr)
    one = np.ones(500)
    mf = general_mass_forcing(
        rows,
        k,
        dk,
        10 * one,
        one,
        0 * one,
        0 * one,
        1000,
        200,
        0.8,
        9.8,
        0 * one,
        0 * one,
        [0 * one] * 3,
    )
    assert np.allclose(mf.M12, 200 * 0.64 * fr.k_1pm[:, 0], rtol=0, atol=1e-14)
    assert np.abs(mf.M12).max() > 1e-3


def test_davis_resistance_zero_at_rest_and_odd():
    v = np.array([-10.0, 0.0, 10.0])
    r = davis_resistance(v, 20.0, 5.0, 0.7)
    assert r[1] == 0.0 and r[2] == 20 + 50 + 70 and r[0] == -r[2]


def test_arm_friction_opposes_the_swing():
    gamma = (0.025, 100.0, 10.0, 0.025, 100.0, 0.0)
    q_dot = np.linspace(-3, 3, 61)
    T = arm_friction_torque(q_dot, 0.75, 100.0, 9.8, gamma)
    assert np.all(T * q_dot >= 0) and T[30] == 0.0
    assert np.allclose(T, -T[::-1])
    assert np.all(arm_friction_torque(q_dot, 0.75, 100.0, 9.8, None) == 0)


def test_wind_gust_shape():
    w = WindGust(518.0, 20.0, 60.0, (0.0, 2.0, 0.0))
    assert w.direction == (0.0, 1.0, 0.0)
    assert w.magnitude_N(20.0) == 0.0 and w.magnitude_N(60.0) == 0.0 and w.magnitude_N(70.0) == 0.0
    assert math.isclose(w.magnitude_N(40.0), 518.0, rel_tol=1e-15)
    t = np.linspace(20, 60, 4001)
    f = np.array([w.magnitude_N(x) for x in t])
    assert np.allclose(f, f[::-1], atol=1e-9)  # symmetric: the falling half mirrors the rising
    assert np.all(np.diff(f[:2001]) >= 0)
    # zero first and second derivative at the ends: f ~ c u³ near u = 0
    h = 1e-3
    assert w.magnitude_N(20 + h) < 518 * 1e-6
