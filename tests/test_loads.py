"""Loads on the columns (docs/site.md, "Loads"): PyNiteFEA's beam against closed-form
influence lines, the three-moment equation, and the vehicle's forces in closed form."""

from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

from atn_viz.io.guideway_file import guideway_from_dict
from atn_viz.scenario import Scenario
from atn_viz.sim.loads import beam_loads
from atn_viz.site.columns import ColumnSpec
from atn_viz.site.loads import column_loads, influence_lines, simple_span_reactions

#: a linear solve of a few dozen unknowns: rounding only
SOLVE = 1e-12


@pytest.mark.parametrize("solver", ["pynite", "three_moment"])
def test_simple_spans_follow_the_closed_form_influence_lines(solver):
    """Released at every column, each span carries its load alone: R = 1 − x/ℓ, x/ℓ."""
    columns = np.array([0.0, 20.0, 50.0, 62.0])
    lines = influence_lines(columns, ColumnSpec(beam="simple", min_span_m=5.0), None, solver=solver)
    for k, (a, b) in enumerate(itertools.pairwise(columns)):
        x = np.linspace(0.0, b - a, 9)
        left, right = simple_span_reactions(x, b - a)
        r = lines.at(a + x)
        assert np.allclose(r[k], left, atol=SOLVE) and np.allclose(r[k + 1], right, atol=SOLVE)
        others = np.delete(r, [k, k + 1], axis=0)
        assert np.allclose(others, 0.0, atol=SOLVE)


@pytest.mark.parametrize("solver", ["pynite", "three_moment"])
def test_two_equal_continuous_spans_in_closed_form(solver):
    """A unit load at the middle of the first of two equal spans: the support moment is
    −3ℓ/32, so the reactions are 13/32, 22/32 and −3/32; at a along the span the moment
    is −a (ℓ² − a²)/(4ℓ²), the same cubic."""
    spec = ColumnSpec(beam="continuous")
    lines = influence_lines(np.array([0.0, 10.0, 20.0]), spec, None, solver=solver)
    assert lines.at(np.array([5.0]))[:, 0] == pytest.approx([13 / 32, 22 / 32, -3 / 32], abs=SOLVE)
    a = np.linspace(0.0, 10.0, 11)
    moment = lines.moments_at(a)
    assert moment[1] == pytest.approx(-a * (100.0 - a**2) / 400.0, abs=1e-12)
    assert np.allclose(moment[[0, 2]], 0.0, atol=1e-12)  # the beam's ends carry none
    simple = influence_lines(
        np.array([0.0, 10.0, 20.0]), ColumnSpec(beam="simple"), None, solver=solver
    )
    assert np.allclose(simple.moments_at(a), 0.0, atol=1e-12)


@pytest.mark.parametrize("closed", [None, 118.0])
def test_pynite_and_the_three_moment_equation_agree(closed):
    """The FE model and Clapeyron's equation, for a continuous beam of uneven spans (and a
    loop, jointed at its first column); the reactions always sum to the load."""
    columns = np.array([0.0, 20.0, 50.0, 80.0, 95.0])
    spec = ColumnSpec(beam="continuous", min_span_m=5.0)
    fe = influence_lines(columns, spec, closed, solver="pynite")
    cl = influence_lines(columns, spec, closed, solver="three_moment")
    x = np.linspace(0.0, closed or 95.0, 233)
    assert np.abs(fe.at(x) - cl.at(x)).max() < 1e-9
    assert np.abs(fe.moments_at(x) - cl.moments_at(x)).max() < 1e-8  # N·m per N
    assert np.allclose(fe.at(x).sum(axis=0), 1.0, atol=1e-9)


def test_loaded_spans_only():
    columns = np.array([0.0, 20.0, 40.0, 60.0])
    lines = influence_lines(columns, ColumnSpec(beam="continuous"), None, np.array([1]))
    assert np.allclose(lines.at(np.array([10.0, 50.0])), 0.0)
    assert lines.at(np.array([30.0]))[:, 0].sum() == pytest.approx(1.0, abs=SOLVE)


def test_column_loads_take_the_largest_reaction_and_the_dynamic_factor():
    """A load of 1.2 × its static value rolling over two simple spans: each column's largest
    vertical reaction is 1.2 P (when the load stands over it), the factor 1.2; the base
    moment is the lateral reaction times the height."""
    columns = np.array([0.0, 30.0, 60.0])
    lines = influence_lines(columns, ColumnSpec(beam="simple"), None, solver="three_moment")
    s = np.linspace(0.0, 60.0, 241)
    static = np.full_like(s, 1000.0)
    loads, vertical, _ = column_loads(
        lines, s, 1.2 * static, np.full_like(s, 50.0), static, columns, np.array([5.0, 6.0, 7.0])
    )
    assert [c.max_vertical_N for c in loads] == pytest.approx([1200.0] * 3)
    assert [c.dynamic_factor for c in loads] == pytest.approx([1.2] * 3)
    assert [c.max_moment_Nm for c in loads] == pytest.approx([250.0, 300.0, 350.0])
    assert vertical.shape == (3, 241)


def _circle(radius_m: float):
    return guideway_from_dict(
        {
            "closed": True,
            "start": {"position_m": [0.0, 0.0, 10.0]},
            "segments": [
                {
                    "kind": "arc",
                    "length_m": 2 * math.pi * radius_m,
                    "radius_m": radius_m,
                    "turn": "left",
                }
            ],
        },
        source="circle.toml",
    )


def test_a_vehicle_tilted_to_the_setpoint_pushes_the_beam_outward_by_m_v2_over_r():
    """On a level circle at speed v, the cabin at q = atan(v²/(R g)) feels only Az
    (√(g² + (v²/R)²)); the beam carries (m_B + m_C) g down and (m_B + m_C) v²/R outward."""
    R, v = 50.0, 10.0
    g = _circle(R)
    scenario = Scenario(guideway=g, duration_s=10.0)
    veh = scenario.vehicle
    n = 50
    q = math.atan(v**2 / (R * veh.gravity_mps2))
    series = {
        "t_s": np.linspace(0.0, 5.0, n),
        "s_m": np.linspace(0.0, 50.0, n),
        "s_dot_mps": np.full(n, v),
        "s_ddot_mps2": np.zeros(n),
        "q_rad": np.full(n, -q),  # a left turn: the cabin swings to the right, −Sy
        "longitudinal_mps2": np.zeros(n),
        "lateral_mps2": np.zeros(n),
        "vertical_mps2": np.full(n, math.hypot(veh.gravity_mps2, v**2 / R)),
    }
    loads = beam_loads(SimpleNamespace(series=series), scenario)  # type: ignore[arg-type]
    m = veh.bogie_mass_kg + veh.cabin_mass_kg
    assert np.allclose(loads.vertical_N, m * veh.gravity_mps2, rtol=1e-12)
    assert np.allclose(loads.lateral_N, -m * v**2 / R, rtol=1e-12)
    assert np.allclose(loads.static_vertical_N, m * veh.gravity_mps2, rtol=1e-12)
