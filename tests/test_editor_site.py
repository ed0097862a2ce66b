"""The editor on a guideway with a site (docs/site.md, "The editor"): the site's checks in
the Check tab, the terrain, zones and columns in the scene, a failing clearance marked where
it is, and a dragged point re-checked within the drag budget."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from atn_viz.site.checks import SITE_CHECKS
from atn_viz.viz import site_scene
from atn_viz.viz.editor_state import DRAG_VALIDATION_STEP_M, EditorState

GUIDEWAYS = Path(__file__).resolve().parent.parent / "guideways"
#: the editor's drag budget (benchmarks/run.py editor_pi_move: 0.05 s), with room for a
#: shared CI machine
DRAG_BUDGET_S = 0.25


@pytest.fixture
def design(tmp_path):
    shutil.copy(GUIDEWAYS / "demo_site.toml", tmp_path / "demo_site.toml")
    shutil.copytree(GUIDEWAYS / "site", tmp_path / "site")
    return EditorState.open(tmp_path / "demo_site.toml")


def test_the_site_checks_are_in_the_report(design):
    names = [c.name for c in design.report.checks]
    assert all(name in names for name in SITE_CHECKS)
    assert design.report.passed and len(design.site_report.columns) == 67


def test_lowering_a_point_fails_the_clearance_where_it_is(design):
    """PI 0 brought down to 5 m: the cabin's envelope (≈ 3.8 m under the line) comes within
    2.5 m of the ground there, and only near it."""
    design.move_point(0, (0.0, 0.0, 5.0))
    c = next(c for c in design.report.checks if c.name == "ground_clearance")
    assert not c.passed and c.stretches
    g = design.guideway
    first, last = c.stretches[0][0], c.stretches[-1][1]
    assert min(first, g.length_m - last) < 300.0 or first < 300.0  # about PI 0 (s = 0)
    where = g.evaluate(np.array([c.at_s_m])).position_m[0]
    assert np.hypot(where[0], where[1]) < 300.0


def test_a_drag_rechecks_the_site_within_the_budget(design):
    design.validate_step_m = DRAG_VALIDATION_STEP_M
    design.begin_gesture()
    design.move_point(1, (452.0, -40.0, 8.0))  # warm
    times = []
    for x in (454.0, 456.0, 458.0):
        t0 = time.perf_counter()
        design.move_point(1, (x, -40.0, 8.0))
        times.append(time.perf_counter() - t0)
    design.end_gesture()
    assert design.site_report is not None and design.site_report.envelope.s_m.size > 1000
    assert min(times) < DRAG_BUDGET_S, times


def test_scene_pieces(design):
    g, site, report = design.guideway, design.guideway.site, design.site_report
    xy = g.evaluate(np.linspace(0, g.length_m, 100)).position_m[:, :2]
    surface = site_scene.terrain_surface(site, xy.min(0) - 50, xy.max(0) + 50, n=40)
    assert surface.faces.shape == (2 * 39 * 39, 3)  # the terrain covers the box
    segments, colours = site_scene.zone_outlines(site)
    assert segments.shape[1:] == (2, 3) and colours.shape == segments.shape
    hall = next(z for z in site.zones if z.kind == "building")
    roof = segments[(colours[:, 0] == site_scene.ZONE_RGB["building"]).all(axis=1)][:, 0]
    ground = site.terrain.elevation_m(roof[:, 0], roof[:, 1])
    assert np.allclose(roof[:, 2] - ground, hall.height_m + site_scene.LIFT_M)  # at its roof
    bands = site_scene.height_bands(surface)
    assert sum(len(f) for f, _ in bands) == len(surface.faces) and len(bands) > 1
    columns = site_scene.column_segments(report)
    assert columns.shape == (67, 2, 3)
    assert np.allclose(columns[:, 1, 2] - columns[:, 0, 2], [c.height_m for c in report.columns])


@pytest.fixture
def app(design, tmp_path):
    from apps.editor import EditorApp

    a = EditorApp(design, port=0, out_dir=tmp_path, background=False)
    yield a
    a.stop()


def test_the_app_draws_the_site_and_shows_a_failing_clearance(app):
    drawn = app._site_drawn
    assert drawn == site_scene.drawn_key(app.state.guideway.site) and app.site_plot is not None
    app.state.move_point(1, (452.0, -40.0, 8.0))  # a drag rebuilds the site, not the terrain
    app.redraw()
    assert app._site_drawn == drawn
    app.state.move_point(0, (0.0, 0.0, 5.0))
    app.redraw()
    buttons = [b for b in app._check_buttons if b.label.startswith("Show ground_clearance")]
    assert buttons and app.site_failures is not None  # the failing stretch drawn in red
    segments = site_scene.failing_segments(
        app.state.guideway, app.state.guideway.site, app.state.site_report
    )
    assert len(segments) and np.hypot(*segments[0, 0, :2]) < 300.0  # near PI 0
    check = next(c for c in app.state.report.checks if c.name == "ground_clearance")
    p = app.show_station(check.at_s_m)
    assert app.check_marker.visible and np.allclose(app.check_marker.position, p)
    app.state.move_point(0, (0.0, 0.0, 8.0))  # back up: the red marks go
    app.redraw()
    assert app.state.report.passed and app.site_failures is None
