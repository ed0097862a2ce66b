"""The simulator's Chebyshev track equals the exact guideway evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from atn_viz.errors import InputError
from atn_viz.geometry.track import Track

NAMES = ["circle_100m", "table7_circle", "euler_spiral", "s_curve", "demo_loop", "banked_hills"]


@pytest.mark.parametrize("name", NAMES)
def test_track_matches_exact_frames(guideway, name):
    g = guideway(name)
    tr = Track(g)
    s = np.linspace(0.0, g.length_m, 30001)
    a, b = g.evaluate(s), tr.evaluate(s)
    assert np.abs(a.R - b.R).max() <= 5e-14
    assert np.abs(a.k_1pm - b.k_1pm).max() <= 1e-14
    assert np.abs(a.dk_ds_1pm2 - b.dk_ds_1pm2).max() <= 1e-13
    assert np.abs(a.position_m - b.position_m).max() <= 1e-10


@pytest.mark.parametrize("name", ["demo_loop", "euler_spiral"])
def test_single_station_equals_vectorized(guideway, name):
    g = guideway(name)
    tr = Track(g)
    s = np.linspace(0.0, g.length_m, 97)
    fr = tr.evaluate(s)
    for i, x in enumerate(s):
        st = tr.station(float(x))
        assert np.abs(np.array(st.rows) - fr.R[i]).max() < 1e-13  # θ up to 39 rad: 39 ε
        assert np.abs(np.array(st.dk) - fr.dk_ds_1pm2[i]).max() < 1e-17
        assert np.abs(np.array(st.position) - fr.position_m[i]).max() < 1e-12


def test_stretch_extends_smoothly_past_its_joint(guideway):
    """Inside a stretch the series continue the piece's own curve, not the next one's."""
    g = guideway("s_curve")
    tr = Track(g)
    j = tr.boundaries[1]  # the first spiral starts here: curvature grows from 0 after it
    before = tr.stretch_of(j - 1.0)
    past = tr.station(j + 0.5, before)  # the straight, extended
    inside = tr.station(j + 0.5)  # the spiral
    assert abs(past.k[2]) < 1e-12 and inside.k[2] > 1e-4


def test_frenet_refused_where_undefined(guideway):
    with pytest.raises(InputError, match="frenet"):
        Track(guideway("s_curve"), frame="frenet")
    Track(guideway("circle_100m"), frame="frenet")  # defined everywhere: fine
