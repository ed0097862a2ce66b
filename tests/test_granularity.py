"""The granularity study (docs/studies.md): known answers on two guideways, two spacings."""

from __future__ import annotations

import pytest

from atn_viz.sim import granularity as gr


@pytest.fixture(scope="module")
def small():
    """The circle and the S-curve every 2 and 10 m: what the whole study does, in seconds."""
    guideways = tuple(g for g in gr.GUIDEWAYS if g[0] in ("thesis circle", "S-curve"))
    data, table = gr.granularity_study((2.0, 10.0), guideways)
    cases = {(c["guideway"], c["method"], c["spacing_m"]): c for c in data["cases"]}
    return data, table, cases


def test_every_case_is_computed_and_tabled(small):
    _, table, cases = small
    assert len(cases) == 2 * 3 * 2 and not any("error" in c for c in cases.values())
    assert table.count("\n") >= 12 and "recommended survey spacing" in table
    for c in cases.values():  # frames built from exact derivatives: orthonormal to rounding
        assert c["max_orthonormality_error"] <= 1e-12 and c["max_det_error"] <= 1e-12


def test_the_fit_recovers_the_segments_so_its_errors_are_rounding(small):
    _, _, cases = small
    for g in ("thesis circle", "S-curve"):
        c = cases[(g, "fit", 2.0)]
        assert c["max_position_error_m"] <= 1e-9 and c["max_curvature_error_1pm"] <= 1e-12
        assert all(c["within"].values())


def test_the_quintic_beats_the_cubic_by_its_order(small):
    _, _, cases = small
    # on the circle (no joints) the interpolants' curvature errors go as h⁴ and h²: from
    # 2 m to 10 m the cubic's grows ~25× (measured 25), and it is ≥ 100× the quintic's
    q2, q10 = (cases[("thesis circle", "quintic", h)]["max_curvature_error_1pm"] for h in (2, 10))
    c2, c10 = (cases[("thesis circle", "cubic", h)]["max_curvature_error_1pm"] for h in (2, 10))
    assert 10 <= c10 / c2 <= 60
    assert c2 >= 100 * q2 and c10 >= 100 * q10
    # the thesis's own curvature tolerance (1e-7 1/m): the quintic keeps it at 10 m on the
    # circle, the cubic not even at 2 m
    assert q10 <= gr.CURVATURE_TOL_1PM < c2


def test_joints_are_what_the_splines_cannot_interpolate(small):
    data, _, cases = small
    # the S-curve's curvature kinks where spirals meet arcs and straights: a spline smears
    # each kink over a spacing, so neither keeps 1e-7 1/m even at 2 m; the fit does
    for method in ("quintic", "cubic"):
        assert (
            cases[("S-curve", method, 2.0)]["max_curvature_error_1pm"] > 1e2 * gr.CURVATURE_TOL_1PM
        )
    rows = {(r["guideway"], r["method"]): r for r in data["largest_spacing_m"]}
    assert rows[("S-curve", "quintic")]["curvature"] is None
    assert rows[("S-curve", "fit")]["all"] is not None
    assert data["recommended_spacing_m"]["quintic"] is None


def test_largest_spacing_stops_at_the_first_failure():
    def case(h, ok):
        return {"spacing_m": h, "within": {"frames": ok}}

    cases = [case(0.5, True), case(2.0, False), case(1.0, True), case(10.0, True)]
    assert gr.largest_spacing(cases, "frames") == 1.0
    assert gr.largest_spacing([case(0.5, False)], "frames") is None


def test_the_figure_is_drawn(small, tmp_path):
    from atn_viz.viz.granularity_figure import granularity_figure

    data, table, _ = small
    png = granularity_figure(data, tmp_path / "granularity.png", table.splitlines()[0])
    assert png.read_bytes().startswith(b"\x89PNG") and png.stat().st_size > 20_000
