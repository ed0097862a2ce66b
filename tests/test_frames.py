"""Frame accuracy on the shipped layouts (docs/geometry.md, "Accuracy the project must reach")."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from atn_viz import tolerances as tol
from atn_viz.geometry.validation import frame_errors

ANALYTIC = ["circle_100m", "euler_spiral", "s_curve", "demo_loop", "banked_hills"]


def _stations(g, n=20001, laps=1.0):
    return np.linspace(0.0, g.length_m * laps, n)


@pytest.mark.parametrize("name", ANALYTIC)
@pytest.mark.parametrize("frame", ["vertical", "frenet"])
def test_analytic_frames_are_orthonormal(guideway, name, frame):
    g = guideway(name)
    fr = g.evaluate(_stations(g), frame=frame)
    ortho, det = frame_errors(fr.R)
    assert ortho.max() <= tol.ANALYTIC_FRAME_ERROR
    assert det.max() <= tol.ANALYTIC_FRAME_ERROR


def test_circle_frame_equals_the_analytic_one(guideway):
    g = guideway("circle_100m")
    s = np.linspace(0, 15072.0, 50001)
    fr = g.evaluate(s)
    a = s / 100.0
    expected_pos = np.column_stack([100 * np.cos(a), 100 * np.sin(a), 0 * a])
    expected_Sx = np.column_stack([-np.sin(a), np.cos(a), 0 * a])
    expected_Sy = np.column_stack([-np.cos(a), -np.sin(a), 0 * a])  # left = towards the centre
    assert np.abs(fr.position_m - expected_pos).max() < 1e-9
    assert np.abs(fr.R[:, 0] - expected_Sx).max() < 1e-12
    assert np.abs(fr.R[:, 1] - expected_Sy).max() < 1e-12
    assert np.abs(fr.R[:, 2] - [0, 0, 1]).max() < 1e-15
    assert np.abs(fr.k_1pm - [0.0, 0.0, 0.01]).max() < 1e-15
    # dR/ds = k × S: for the circle d Sx/ds = Sy / r
    assert np.abs(fr.dR_ds[:, 0] - expected_Sy / 100.0).max() < 1e-14


def test_table_circle_curvature_over_24_laps(guideway):
    g = guideway("table7_circle")
    s = np.linspace(0.0, 15072.0, 150001)
    fr = g.evaluate(s)
    err = np.abs(fr.curvature_1pm - 0.01)
    assert err.max() <= tol.TABLE_CURVATURE_1PM
    ortho, det = frame_errors(fr.R)
    assert ortho.max() <= tol.ANALYTIC_FRAME_ERROR and det.max() <= tol.ANALYTIC_FRAME_ERROR
    # no growth at the table's ends (the periodic seam) nor with laps: the error near
    # the seam is no worse than twice the error elsewhere, and lap 24 equals lap 1.
    phase = np.mod(s, g.length_m)
    near_seam = (phase < 15.0) | (phase > g.length_m - 15.0)
    assert err[near_seam].max() <= 2.0 * err[~near_seam].max() + 1e-12
    lap1 = g.evaluate(np.linspace(0, 100, 101)).curvature_1pm
    lap24 = g.evaluate(23 * g.length_m + np.linspace(0, 100, 101)).curvature_1pm
    assert np.abs(lap1 - lap24).max() < 1e-12


def test_table_circle_positions_lie_on_the_circle(guideway):
    g = guideway("table7_circle")
    fr = g.evaluate(np.linspace(0, g.length_m, 5001))
    assert np.abs(np.linalg.norm(fr.position_m, axis=1) - 100.0).max() < 1e-8
    assert abs(g.length_m - 200 * np.pi) < 1e-8


def test_euler_spiral_curvature_is_pi_A_s(guideway):
    g = guideway("euler_spiral")
    s = np.linspace(0.0, 1000.0, 100001)
    fr = g.evaluate(s)
    assert np.abs(fr.k_1pm[:, 2] - np.pi * 2.5e-5 * s).max() <= tol.SPIRAL_CURVATURE_1PM
    assert np.abs(fr.dk_ds_1pm2[:, 2] - np.pi * 2.5e-5).max() <= 1e-15


def test_euler_spiral_positions_match_quadrature(guideway):
    """Fresnel closed form vs an independent quadrature of (cos θ, sin θ)."""
    from scipy.integrate import quad

    g = guideway("euler_spiral")
    for s in (10.0, 333.0, 1000.0):
        x = quad(lambda t: np.cos(np.pi * 2.5e-5 * t * t / 2), 0, s, limit=400, epsabs=1e-13)[0]
        y = quad(lambda t: np.sin(np.pi * 2.5e-5 * t * t / 2), 0, s, limit=400, epsabs=1e-13)[0]
        p = g.at(s).position_m[0]
        assert abs(p[0] - x) < tol.ARC_LENGTH_M and abs(p[1] - y) < tol.ARC_LENGTH_M


@pytest.mark.parametrize("name", ["s_curve", "banked_hills", "table7_circle", "demo_loop"])
@pytest.mark.parametrize("frame", ["vertical", "frenet"])
def test_derivatives_match_finite_differences(guideway, name, frame):
    g = guideway(name)
    joints = g.joints_s_m
    s = np.linspace(1.0, g.length_m - 1.0, 3001)
    # stay clear of joints (one-sided derivatives differ there) and of Frenet's undefined spots
    if joints.size:
        s = s[np.min(np.abs(s[:, None] - joints[None, :]), axis=1) > 0.01]
    h = tol.FINITE_DIFFERENCE_STEP_M
    c, p, m = g.evaluate(s, frame), g.evaluate(s + h, frame), g.evaluate(s - h, frame)
    if frame == "frenet":
        # where κ is tiny the Frenet frame spins fast (torsion ~1 rad/m) and h² truncation dominates
        keep = np.minimum(np.minimum(c.curvature_1pm, p.curvature_1pm), m.curvature_1pm) > 2e-3
        c, p, m = c[keep], p[keep], m[keep]
        assert len(c) > 100
    fd1 = (p.R - m.R) / (2 * h)
    fd2 = (p.dR_ds - m.dR_ds) / (2 * h)
    assert np.abs(fd1 - c.dR_ds).max() <= tol.FINITE_DIFFERENCE_FIRST
    assert np.abs(fd2 - c.d2R_ds2).max() <= tol.FINITE_DIFFERENCE_SECOND
    fdk = (p.k_1pm - m.k_1pm) / (2 * h)
    assert np.abs(fdk - c.dk_ds_1pm2).max() <= tol.FINITE_DIFFERENCE_SECOND
    # position: d r/ds = Sx, and |dr/ds| = 1 (3D arc length)
    fdr = (p.position_m - m.position_m) / (2 * h)
    assert np.abs(fdr - c.R[:, 0]).max() <= tol.FINITE_DIFFERENCE_FIRST


def test_darboux_components_match_their_definitions(guideway):
    """k_x = dSy/ds·Sz, k_y = dSz/ds·Sx, k_z = dSx/ds·Sy (docs/model.md)."""
    g = guideway("banked_hills")
    fr = g.evaluate(np.linspace(0, g.length_m, 4001))
    R, dR = fr.R, fr.dR_ds
    kx = np.einsum("ni,ni->n", dR[:, 1], R[:, 2])
    ky = np.einsum("ni,ni->n", dR[:, 2], R[:, 0])
    kz = np.einsum("ni,ni->n", dR[:, 0], R[:, 1])
    assert np.abs(np.column_stack([kx, ky, kz]) - fr.k_1pm).max() < 1e-15
    assert np.abs(fr.k_1pm).max() > 1e-3 and np.abs(fr.k_1pm[:, 0]).max() > 1e-5


def test_closed_guideway_wraps(guideway):
    g = guideway("demo_loop")
    a = g.evaluate(np.array([10.0, 500.0]))
    b = g.evaluate(np.array([10.0, 500.0]) + 3 * g.length_m)
    assert np.abs(a.R - b.R).max() < 1e-9 and np.abs(a.position_m - b.position_m).max() < 1e-9


def test_open_guideway_refuses_stations_beyond_the_end(guideway):
    g = guideway("euler_spiral")
    with pytest.raises(ValueError, match="outside"):
        g.evaluate(np.array([1000.5]))


def test_single_station_equals_vectorized(guideway):
    g = guideway("banked_hills")
    s = np.linspace(0, g.length_m, 37)
    many = g.evaluate(s)
    for i in (0, 5, 36):
        one = g.at(float(s[i]))
        assert np.array_equal(one.R[0], many.R[i]) and np.array_equal(
            one.d2R_ds2[0], many.d2R_ds2[i]
        )


def test_chunked_evaluation_equals_small_blocks(guideway):
    g = guideway("demo_loop")
    s = np.linspace(0, g.length_m, 40000)
    whole = g.evaluate(s)
    part = g.evaluate(s[12345:12400])
    assert np.array_equal(whole.d2R_ds2[12345:12400], part.d2R_ds2)


@pytest.mark.parametrize(
    "name", ["demo_loop", "banked_hills", "table7_circle", "euler_spiral", "s_curve"]
)
@pytest.mark.parametrize("frame", ["vertical", "frenet"])
def test_compiled_assembly_equals_the_array_passes(guideway, monkeypatch, name, frame):
    """Long evaluations assemble the frames station by station in compiled code: the same
    operations in the same order as the whole-array passes, so the same bits."""
    import atn_viz.geometry.guideway as gw

    g = guideway(name)
    s = np.linspace(0.0, g.length_m, 3 * gw._CHUNK + 17)
    monkeypatch.setattr(gw, "_COMPILED_MIN", s.size + 1)
    passes = g.evaluate(s, frame)
    monkeypatch.setattr(gw, "_COMPILED_MIN", s.size)
    compiled = g.evaluate(s, frame)
    # the compiled kernels run without the GIL on the pool's threads: the blocks one after
    # another on this thread give the same bits
    monkeypatch.setattr(gw, "_pool", lambda: SimpleNamespace(map=map))
    serial = g.evaluate(s, frame)
    for name_ in passes.__dataclass_fields__:
        a, b = getattr(passes, name_), getattr(compiled, name_)
        assert np.array_equal(a, b), (name_, float(np.max(np.abs(a - b))))
        assert np.array_equal(b, getattr(serial, name_)), name_


def test_quaternions_of_frames_are_scipys():
    """The frames' quaternions (recordings, the editor) against scipy's Rotation, including
    half turns, where a naive formula divides by zero."""
    from scipy.spatial.transform import Rotation

    from atn_viz.geometry.frames import quaternions_xyzw

    turns = np.array([[np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi], [0, 0, 0], [1e-9, 0, 0]])
    R = np.concatenate(
        [Rotation.random(2000, random_state=4).as_matrix(), Rotation.from_rotvec(turns).as_matrix()]
    )
    q = quaternions_xyzw(np.transpose(R, (0, 2, 1)))  # frames' rows are the matrix's columns
    ref = Rotation.from_matrix(R).as_quat()
    ref *= np.where(ref[:, 3:4] < 0, -1.0, 1.0)
    same_sign = np.max(np.abs(q - ref), axis=1)
    other_sign = np.max(np.abs(q + ref), axis=1)  # w = 0: both signs are the same rotation
    assert np.max(np.minimum(same_sign, other_sign)) < 1e-15 * 10
