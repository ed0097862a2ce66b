"""A PI layout built on the guideway before an edit (the editor's drag: only the horizontal
pieces the edit changed laid again, the rest taken or moved rigidly) against a fresh build."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from geometry_support import ring_pis

from atn_viz import tolerances as tol
from atn_viz.geometry.guideway import Guideway
from atn_viz.geometry.horizontal import HorizontalAlignment
from atn_viz.io.guideway_file import guideway_from_dict

KINDS = ("clothoid", "bloss", "clothoid", "helmert")


def _ring(n: int, closed: bool) -> dict:
    """``n`` PIs on a wavy ring (an arc of one when open), spiral kinds mixed."""
    pts = ring_pis(n, closed, KINDS)
    return {"name": "ring", "closed": closed, "pi": pts}


def _differences(a: Guideway, b: Guideway) -> dict[str, float]:
    """Largest differences of two guideways' stations and frames (m, and dimensionless)."""
    s = np.concatenate([np.linspace(0.0, b.length_m, 3001), b.joints_s_m])
    fa, fb = a.evaluate(s), b.evaluate(s)
    ha, hb = a.layout.horizontal, b.layout.horizontal  # type: ignore[union-attr]
    return {
        "length_m": abs(a.length_m - b.length_m),
        "joints_m": float(np.max(np.abs(a.joints_s_m - b.joints_s_m))),
        "horizontal_m": float(np.max(np.abs(a.station_m(s) - b.station_m(s)))),
        "position_m": float(np.max(np.abs(fa.position_m - fb.position_m))),
        "chain_m": float(np.max(np.abs(np.hypot(ha.x0 - hb.x0, ha.y0 - hb.y0)))),
        "R": float(np.max(np.abs(fa.R - fb.R))),
        "k_1pm": float(np.max(np.abs(fa.k_1pm - fb.k_1pm))),
    }


@pytest.mark.parametrize("closed", [True, False])
def test_each_pi_moved_in_turn_on_the_last_build_equals_a_fresh_build(closed, monkeypatch):
    """Every PI moved in turn (plan and height), each build on the one before: stations,
    joints, positions and frames as a fresh build of the same document, to ~1e-12 m, and
    only the pieces a move changes laid: the arcs at the PI and its two neighbours (their
    spirals keep their shape) and the four straights from the PI before them to the one
    after, one more where a loop's first straight is split at the start."""
    laid: list[int] = []
    lay = HorizontalAlignment._lay
    monkeypatch.setattr(
        HorizontalAlignment, "_lay", lambda self, i, *a: (laid.append(i), lay(self, i, *a))[1]
    )
    n = 12
    doc = _ring(n, closed)
    g = guideway_from_dict(copy.deepcopy(doc))
    pieces = len(g.layout.horizontal.segments)  # type: ignore[union-attr]
    rng = np.random.default_rng(3)
    worst: dict[str, float] = {}
    most_laid = 0
    for _ in range(2):
        for i in rng.permutation(n):
            p = doc["pi"][i]["position_m"]
            p[:] = [p[0] + rng.normal(0, 4), p[1] + rng.normal(0, 4), p[2] + rng.normal(0, 0.5)]
            laid.clear()
            g = guideway_from_dict(copy.deepcopy(doc), previous=g)
            most_laid = max(most_laid, len(laid))
            fresh = guideway_from_dict(copy.deepcopy(doc))
            for k, v in _differences(g, fresh).items():
                worst[k] = max(worst.get(k, 0.0), v)
    print(
        f"{'closed' if closed else 'open'}, {pieces} pieces, at most {most_laid} laid a move; "
        "built on the last vs fresh: " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items())
    )
    assert most_laid <= 8 < pieces
    for k in ("length_m", "joints_m", "horizontal_m", "position_m", "chain_m"):
        assert worst[k] <= tol.ARC_LENGTH_M, k
    assert worst["R"] <= tol.ANALYTIC_FRAME_ERROR and worst["k_1pm"] <= 1e-12


def test_a_curve_that_comes_and_goes_changes_the_count_of_pieces():
    """A PI moved onto the line through its neighbours has no curve (three pieces fewer),
    then moved off it again: still a fresh build's guideway."""
    doc = _ring(8, False)
    g = guideway_from_dict(copy.deepcopy(doc))
    count = len(g.layout.horizontal.segments)  # type: ignore[union-attr]
    a, b = doc["pi"][2]["position_m"], doc["pi"][4]["position_m"]
    doc["pi"][3]["position_m"] = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 8.0]
    worst = 0.0
    for dy in (0.0, 60.0):
        doc["pi"][3]["position_m"][1] += dy
        g = guideway_from_dict(copy.deepcopy(doc), previous=g)
        fresh = guideway_from_dict(copy.deepcopy(doc))
        worst = max(worst, *_differences(g, fresh).values())
        if dy == 0.0:
            assert len(g.layout.horizontal.segments) < count  # type: ignore[union-attr]
    print(f"a curve removed and laid again: built on the last vs fresh {worst:.1e}")
    assert worst <= tol.ARC_LENGTH_M


def test_a_build_on_an_unchanged_guideway_is_the_same_chain():
    """Nothing changed: every piece taken as it was (the same numbers, bit for bit)."""
    doc = _ring(10, True)
    g = guideway_from_dict(copy.deepcopy(doc))
    again = guideway_from_dict(copy.deepcopy(doc), previous=g)
    h, k = g.layout.horizontal, again.layout.horizontal  # type: ignore[union-attr]
    for name in ("u0", "x0", "y0", "theta0", "_sum_x", "_sum_y", "_panel_start"):
        assert np.array_equal(getattr(h, name), getattr(k, name)), name
