"""Property tests on random valid layouts: frames, joints, the s ↔ u map, derivatives."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from atn_viz import tolerances as tol
from atn_viz.errors import InputError
from atn_viz.geometry.guideway import AnalyticLayout, Guideway
from atn_viz.geometry.horizontal import HorizontalAlignment, Segment
from atn_viz.geometry.validation import frame_errors
from atn_viz.geometry.vertical import Vertex, VerticalProfile
from atn_viz.io.guideway_file import guideway_from_dict

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@st.composite
def pi_layouts(draw):
    """Random open PI layouts built from legs and deflections that usually fit."""
    n_turns = draw(st.integers(1, 4))
    heading = draw(st.floats(-math.pi, math.pi))
    x, y, z = 0.0, 0.0, draw(st.floats(0, 20))
    points = [{"position_m": [x, y, z]}]
    for i in range(n_turns + 1):
        leg = draw(st.floats(250.0, 600.0))
        x, y = x + leg * math.cos(heading), y + leg * math.sin(heading)
        z = z + draw(st.floats(-0.04, 0.04)) * leg
        point = {"position_m": [x, y, z]}
        if i < n_turns:
            delta = draw(st.floats(0.2, 1.6)) * draw(st.sampled_from([-1, 1]))
            radius = draw(st.floats(40.0, 150.0))
            point["radius_m"] = radius
            fraction = draw(st.one_of(st.just(0.0), st.floats(0.05, 0.45)))
            point["spiral_m"] = fraction * radius * abs(delta)
            point["vertical_curve_m"] = draw(st.floats(20.0, 80.0))  # no grade kinks
            heading += delta
        points.append(point)
    kind = draw(st.sampled_from(["smooth", "parabolic"]))
    return {"pi": points, "vertical_curve_kind": kind}


@st.composite
def segment_chains(draw):
    """Random curvature-continuous segment chains (spirals join every change)."""
    kappa = 0.0
    segments = []
    for _ in range(draw(st.integers(1, 6))):
        target = draw(st.sampled_from([0.0, 1 / 80, -1 / 60, 1 / 200, -1 / 30]))
        if target != kappa:
            segments.append(Segment.spiral(draw(st.floats(10.0, 120.0)), kappa, target))
            kappa = target
        length = draw(st.floats(5.0, 150.0))
        segments.append(Segment.straight(length) if kappa == 0 else Segment.arc(length, kappa))
    return segments


def _build(layout: dict) -> Guideway:
    try:
        return guideway_from_dict(layout)
    except InputError:
        assume(False)
        raise


def _check_frames(g: Guideway) -> None:
    s = np.linspace(0.0, g.length_m, 801)
    fr = g.evaluate(np.concatenate([s, g.joints_s_m]))
    ortho, det = frame_errors(fr.R)
    assert ortho.max() <= tol.ANALYTIC_FRAME_ERROR
    assert det.max() <= tol.ANALYTIC_FRAME_ERROR


def _joint_jumps(g: Guideway) -> tuple[float, float, float]:
    j = g.joints_s_m
    if j.size == 0:
        return 0.0, 0.0, 0.0
    a, b = g.evaluate(j, side="left"), g.evaluate(j, side="right")
    dpos = np.linalg.norm(a.position_m - b.position_m, axis=1).max()
    dtan = np.linalg.norm(a.R[:, 0] - b.R[:, 0], axis=1).max()
    dk = np.linalg.norm(a.k_1pm - b.k_1pm, axis=1).max()
    return float(dpos), float(dtan), float(dk)


@SETTINGS
@given(pi_layouts())
def test_pi_layouts_frames_and_joints(layout):
    g = _build(layout)
    _check_frames(g)
    dpos, dtan, dk = _joint_jumps(g)
    assert dpos <= tol.POSITION_CONTINUITY_M
    assert dtan <= tol.TANGENT_CONTINUITY_RAD
    if layout["vertical_curve_kind"] == "smooth" and all(
        p.get("spiral_m", 1.0) > 0 and p.get("vertical_curve_m", 1.0) > 0 for p in layout["pi"]
    ):
        assert dk <= tol.CURVATURE_CONTINUITY_1PM


@SETTINGS
@given(pi_layouts())
def test_pi_layout_passes_through_its_tangents(layout):
    """Every curve's tangent points lie on the PI polygon's legs (the PI method's geometry)."""
    g = _build(layout)
    xy = np.array([p["position_m"][:2] for p in layout["pi"]])
    for c in g.curves:
        i = c.index
        d_in = (xy[i] - xy[i - 1]) / np.linalg.norm(xy[i] - xy[i - 1])
        ts = xy[i] - c.tangent_m * d_in  # where the entry spiral starts
        p = g.layout.horizontal.evaluate(np.array([c.start_station_m]))
        assert math.hypot(p.x_m[0] - ts[0], p.y_m[0] - ts[1]) < 1e-6
        d_out = (xy[i + 1] - xy[i]) / np.linalg.norm(xy[i + 1] - xy[i])
        st_ = xy[i] + c.tangent_m * d_out  # where the exit spiral ends
        q = g.layout.horizontal.evaluate(np.array([c.start_station_m + 2 * c.spiral_m + c.arc_m]))
        assert math.hypot(q.x_m[0] - st_[0], q.y_m[0] - st_[1]) < 1e-6


@SETTINGS
@given(segment_chains(), st.floats(-0.05, 0.05), st.floats(0, 2 * math.pi))
def test_segment_chains(segments, grade, heading):
    h = HorizontalAlignment((10.0, -5.0), heading, segments)
    L = h.length_m
    profile = VerticalProfile([Vertex(0.0, 3.0), Vertex(L, 3.0 + grade * L)])
    g = Guideway("chain", AnalyticLayout(h, profile))
    _check_frames(g)
    dpos, dtan, dk = _joint_jumps(g)
    assert dpos <= tol.POSITION_CONTINUITY_M
    assert dtan <= tol.TANGENT_CONTINUITY_RAD
    assert dk <= tol.CURVATURE_CONTINUITY_1PM
    assert abs(g.length_m - L * math.sqrt(1 + grade * grade)) < tol.ROUND_TRIP_M


@SETTINGS
@given(
    st.floats(-0.08, 0.08),
    st.one_of(st.floats(1e-17, 1e-12), st.floats(1e-6, 0.1)),
    st.sampled_from([1.0, -1.0]),
    st.floats(10.0, 120.0),
)
def test_a_circular_vertical_curve_keeps_its_elevation(grade, change, sign, curve_m):
    """A circular vertical curve from ``grade`` to ``grade ± change``, down to rounding's
    difference (a radius ~1e19 m): it meets its grades at both ends, lies between its first
    tangent and its chord, and where the radius allows (≤ 1e7 m) it is the circle worked
    out in long double."""
    run = 400.0
    z1 = 5.0 + grade * run
    g2 = grade + sign * change
    p = VerticalProfile(
        [Vertex(0.0, 5.0), Vertex(run, z1, curve_m), Vertex(2 * run, z1 + g2 * run)], "circular"
    )
    i = int(p.arc.piece_of_p(np.array([run]))[0])
    assume(i in p.circles)  # grades equal after rounding: no curve
    wa, za, R, bend = p.circles[i]
    ua, ub = float(p.edges[i]), float(p.edges[i + 1])
    u = np.linspace(ua, ub, 41)
    z = p.evaluate(u)[0]
    assert abs(z[0] - (5.0 + grade * ua)) <= 1e-9 and abs(z[-1] - (z1 + g2 * (ub - run))) <= 1e-9
    tangent = 5.0 + grade * u
    chord = z[0] + (z[-1] - z[0]) * (u - ua) / (ub - ua)
    assert np.all(bend * (z - tangent) >= -1e-9) and np.all(bend * (chord - z) >= -1e-9)
    if R <= 1e7:
        ld = np.longdouble
        w = ld(wa) + (u.astype(ld) - ld(ua))
        exact = ld(za) + ld(bend) * (
            np.sqrt(ld(R) ** 2 - ld(wa) ** 2) - np.sqrt(ld(R) ** 2 - w * w)
        )
        assert float(np.max(np.abs(z - exact))) <= 1e-11


@SETTINGS
@given(pi_layouts(), st.lists(st.floats(0, 1), min_size=1, max_size=30))
def test_s_u_round_trip(layout, fractions):
    g = _build(layout)
    arc = g.layout.profile.arc
    s = np.array(fractions) * g.length_m
    u, _ = arc.p_of_s(s)
    assert np.abs(arc.s_of_p(u) - s).max() <= tol.ROUND_TRIP_M
    u2 = np.array(fractions) * arc.edges[-1]
    s2 = arc.s_of_p(u2)
    assert np.abs(arc.p_of_s(s2)[0] - u2).max() <= tol.ROUND_TRIP_M
    # and s really is 3D arc length: |dr/ds| = 1 by central differences
    inner = np.clip(s, 1.0, g.length_m - 1.0)
    h = 1e-4
    step = g.evaluate(inner + h).position_m - g.evaluate(inner - h).position_m
    assert np.abs(np.linalg.norm(step, axis=1) / (2 * h) - 1.0).max() < 1e-7


@SETTINGS
@given(pi_layouts())
def test_derivatives_against_finite_differences(layout):
    g = _build(layout)
    s = np.linspace(1.0, g.length_m - 1.0, 301)
    j = g.joints_s_m
    if j.size:
        s = s[np.min(np.abs(s[:, None] - j[None, :]), axis=1) > 0.01]
    h = tol.FINITE_DIFFERENCE_STEP_M
    c, p, m = g.evaluate(s), g.evaluate(s + h), g.evaluate(s - h)
    assert np.abs((p.R - m.R) / (2 * h) - c.dR_ds).max() <= tol.FINITE_DIFFERENCE_FIRST
    assert np.abs((p.dR_ds - m.dR_ds) / (2 * h) - c.d2R_ds2).max() <= tol.FINITE_DIFFERENCE_SECOND


@SETTINGS
@given(
    st.lists(
        st.one_of(
            st.floats(allow_nan=True, allow_infinity=True),
            st.sampled_from([0.0, -0.0, 1.0, math.nan]),
        ),
        max_size=60,
    )
)
def test_distinct_sorted_is_np_unique(values):
    """Stations made distinct without numpy.ma: np.unique's values, order, signed zeros and
    single NaN, bit for bit."""
    from atn_viz.geometry.stations import distinct_sorted

    x = np.array(values, dtype=float)
    got, want = distinct_sorted(x), np.unique(x)
    assert got.shape == want.shape
    assert np.array_equal(got, want, equal_nan=True)
    assert np.array_equal(np.signbit(got), np.signbit(want))
