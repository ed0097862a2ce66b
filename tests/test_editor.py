"""The editor without a browser: its state object, and the GUI handles driving it in-process."""

from __future__ import annotations

import copy
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest

from atn_viz.errors import InputError
from atn_viz.io.guideway_file import load_guideway
from atn_viz.viz.editor_state import EditorState

ROOT = Path(__file__).resolve().parent.parent
GUIDEWAYS = ROOT / "guideways"


@pytest.fixture
def design(tmp_path):
    """A copy of the demo loop to edit (so autosaves land in tmp_path)."""
    path = tmp_path / "loop.toml"
    shutil.copy(GUIDEWAYS / "demo_loop.toml", path)
    return EditorState.open(path)


def test_move_rebuilds_and_autosaves(design):
    before = design.guideway.length_m
    assert design.move_point(1, (470.0, -40.0, 8.0))
    assert design.problem is None and design.guideway.length_m > before
    saved = tomllib.loads(design.autosave_path.read_text())
    assert saved["pi"][1]["position_m"] == [470.0, -40.0, 8.0]
    assert design.report.passed


def test_impossible_edit_keeps_the_last_valid_guideway(design):
    good = design.guideway
    assert not design.set_point(2, radius_m=5000.0)
    assert design.problem.point == 2 and "do not fit" in design.problem.message
    assert design.guideway is good  # still on screen
    assert design.doc["pi"][2]["radius_m"] == 5000.0  # nothing lost: the edit is kept
    assert tomllib.loads(design.autosave_path.read_text())["pi"][2]["radius_m"] == 5000.0
    assert design.set_point(2, radius_m=70.0) and design.problem is None


def test_spirals_too_long_are_shown_at_the_point(design):
    assert not design.set_point(4, spiral_m=400.0)
    assert design.problem.point == 4 and "spirals too long" in design.problem.message


def test_add_delete_undo_redo(design):
    n = len(design.points)
    original = [p["position_m"] for p in design.points]
    assert design.add_point_after(0)
    assert len(design.points) == n + 1
    mid = np.mean([original[0], original[1]], axis=0)
    assert np.allclose(design.points[1]["position_m"], mid)
    assert design.delete_point(3) and len(design.points) == n
    assert design.undo() and len(design.points) == n + 1
    assert design.undo() and [p["position_m"] for p in design.points] == original
    assert not design.undo()
    assert design.redo() and len(design.points) == n + 1
    design.move_point(0, (5.0, 5.0, 8.0))
    assert not design.redo()  # a new edit clears the redo stack


def test_criteria_edit_changes_the_verdict(design):
    assert design.report.passed
    assert design.set_criteria(max_lateral_jerk_mps3=0.3)
    check = next(c for c in design.report.checks if c.name == "lateral_jerk")
    assert not check.passed and check.limit == 0.3


def test_save_and_load_round_trip(design, tmp_path):
    design.move_point(3, (565.0, 425.0, 25.0))
    out = design.save(tmp_path / "saved.toml")
    again = load_guideway(out)
    assert again.length_m == design.guideway.length_m
    fresh = EditorState.open(out)
    assert fresh.doc == design.doc


def test_restore_after_a_crash(tmp_path):
    path = tmp_path / "loop.toml"
    shutil.copy(GUIDEWAYS / "demo_loop.toml", path)
    first = EditorState.open(path)
    first.move_point(1, (480.0, -30.0, 8.0))  # then the server is killed
    second = EditorState.open(path)  # the file itself was never written
    assert second.doc["pi"][1]["position_m"] == [450.0, -40.0, 8.0]
    assert second.pending_restore() is not None
    assert second.restore() and second.doc["pi"][1]["position_m"] == [480.0, -30.0, 8.0]
    assert second.pending_restore() is None
    assert second.undo() and second.doc["pi"][1]["position_m"] == [450.0, -40.0, 8.0]


@pytest.mark.parametrize("name", ["circle_100m", "table7_circle"])
def test_segment_and_table_layouts_are_read_only(tmp_path, name):
    for f in GUIDEWAYS.glob(f"{name}*"):
        shutil.copy(f, tmp_path / f.name)
    st = EditorState.open(tmp_path / f"{name}.toml")
    assert not st.editable and st.guideway is not None
    length = st.guideway.length_m
    assert not st.add_point_after(0)
    assert "read-only" in st.problem.message and st.guideway.length_m == length
    assert st.set_criteria(design_speed_mps=10.0)  # criteria still apply


def test_uploads_are_checked(design):
    with pytest.raises(InputError, match="limit 5 MB"):
        design.load_bytes("big.toml", b"#" * (5 * 1024 * 1024 + 1))
    with pytest.raises(InputError, match=r"only \.toml"):
        design.load_bytes("evil.py", b"import os")
    with pytest.raises(InputError, match="not valid TOML"):
        design.load_bytes("bad.toml", b"name = ")
    with pytest.raises(InputError, match="pi"):
        design.load_bytes("bad.toml", b"[[pi]]\nposition_m = [0.0, 0.0, 0.0]\n")
    assert design.guideway.name == "Demo loop"  # unchanged by any rejection
    design.load_bytes("s.toml", (GUIDEWAYS / "s_curve.toml").read_bytes())
    assert design.guideway.name == "S-curve demo"


# -- the app, driven through its GUI handles (no browser) ---------------------------------


@pytest.fixture
def app(design, tmp_path):
    from apps.editor import EditorApp

    a = EditorApp(design, port=0, out_dir=tmp_path, background=False)
    yield a
    a.stop()


def test_server_listens_on_loopback_by_default(app):
    assert app.server.get_host() == "127.0.0.1"


def test_gui_radius_input_edits_the_selected_point(app):
    app.point_pick.value = "PI 2"
    assert app.selected == 2 and app.radius.value == 70.0
    app.radius.value = 75.0  # fires the callback in-process
    assert app.state.doc["pi"][2]["radius_m"] == 75.0 and app.state.problem is None
    app.radius.value = 9000.0
    assert app.state.problem.point == 2
    assert "⚠" in app.status.content and "last valid guideway stays" in app.status.content
    assert app.problem_marker.visible


def test_gizmo_drag_coalesces_and_validates_fully_on_release(app):
    app.dragging = True
    for x in (452.0, 455.0, 458.0):
        app.request_move(1, (x, -40.0, 8.0))
    app.process_pending()  # only the latest position is built
    assert app.state.doc["pi"][1]["position_m"] == [458.0, -40.0, 8.0]
    assert len(app.state.undo_stack) == 1
    assert app.state.report.checks  # validated (coarsely) while dragging
    app.end_drag()
    app.process_pending()
    assert app.state.validate_step_m is None and app.state.report.passed


def test_colour_by_and_failing_check_buttons(app):
    app.colour_by.value = "comfort margin"
    assert app.quantity == "comfort margin"
    app.criteria_inputs["max_lateral_jerk_mps3"].value = 0.3
    assert any(b.label.startswith("Show lateral_jerk") for b in app._check_buttons)
    check = next(c for c in app.state.report.checks if c.name == "lateral_jerk")
    p = app.show_station(check.at_s_m)
    assert app.check_marker.visible and np.allclose(app.check_marker.position, p)


def test_simulate_and_play_back(app):
    app.sim_inputs["duration"].value = 30.0
    app.simulate(wait=True)
    assert app.result is not None and app.rrd_path.exists() and app.rrd_path.suffix == ".rrd"
    assert app.result.t_s[-1] == 30.0 and "simulated 30.0 s" in app.message
    assert app.rrd_btn.visible and "max tracking error [m]" in app.metrics_md.content
    app.speed.value = 2.0
    app.advance(5.0)  # ten seconds of run at double speed
    assert abs(app.play_time - 10.0) < 1e-9
    r = app.result
    i = int(np.searchsorted(r.t_s, 10.0))
    expected = app.state.guideway.at(float(r["s_m"][i])).position_m[0]
    assert np.allclose(app.vehicle_frame.position, expected, atol=1e-6)
    assert r["s_m"][i] > 15.0
    app.time_slider.value = 3.0
    assert abs(app.play_time - 3.0) < 1e-9


def test_simulate_a_suspended_cabin_and_play_back_its_pitch_and_bounce(app):
    """The Simulate tab's suspension: off by default (rigid), each joint ticked with its
    values, the cabin posed by its own roll and pitch and hanging lower by the bounce."""
    assert app.scenario().vehicle.suspension is None
    app.sim_inputs["duration"].value = 12.0  # the start's acceleration swings the cabin back
    for joint in ("pitch", "roll", "bounce"):
        app.susp_joints[joint].value = True
    app.susp_inputs["pitch_stiffness_Nm_per_rad"].value = 1500.0
    app.susp_inputs["hanger_stiffness_N_per_m"].value = 2.0e4  # soft: a bounce to be seen
    susp = app.scenario().vehicle.suspension
    assert susp is not None and susp.pitch and susp.roll and susp.bounce
    assert susp.pitch_stiffness_Nm_per_rad == 1500.0 and susp.actuator_inertia_kgm2 == 10.0
    app.simulate(wait=True)
    r = app.result
    assert r is not None and r.end_reason == "duration", app.message
    assert "pitch_stiffness_Nm_per_rad = 1500" in app.run_scenario.text
    labels = [s["label"] for s in app.run_plot.series]
    assert labels[-3:] == ["pitch θ [deg]", "bounce b [mm]", "cabin roll φ [deg]"]
    np.testing.assert_allclose(app.run_plot.data[-3], np.degrees(r["pitch_rad"]))
    i = int(np.argmax(np.abs(r["bounce_m"])))
    app.time_slider.value = float(r.t_s[i])
    theta, phi, b = r["pitch_rad"][i], r["cabin_roll_rad"][i], r["bounce_m"][i]
    assert abs(theta) > 1e-3 and abs(b) > 1e-4
    w, x, y, _z = app.cabin_frame.wxyz
    assert abs(2 * np.arctan2(y, w) - theta) < 1e-9 and abs(2 * np.arctan2(x, w) - phi) < 1e-9
    # viser sends a position only when it moves by more than np.allclose's tolerance
    assert abs(app.cabin_body.position[2] - (-0.9 - b)) < 1e-5
    # unticked again: the rigid cabin, as before
    for joint in ("pitch", "roll", "bounce"):
        app.susp_joints[joint].value = False
    assert app.scenario().vehicle.suspension is None


@pytest.mark.parametrize(
    ("joint", "key", "value", "expect"),
    [
        ("roll", "roll_stiffness_Nm_per_rad", 0.0, "must be between 1 and 1e+08, got 0"),
        ("bounce", "hanger_stiffness_N_per_m", 5.0, "must be between 10 and 1e+09, got 5"),
        ("pitch", "pitch_damping_Nms", float("nan"), "must be between 0 and 1e+07, got nan"),
    ],
)
def test_bad_suspension_values_are_one_line(app, joint, key, value, expect):
    app.susp_joints[joint].value = True
    app.susp_inputs[key].value = value
    app.simulate(wait=True)
    assert app.result is None
    assert app.message == f"⚠ cannot simulate: vehicle.suspension.{key}: {expect}", app.message
    assert "\n" not in app.status.content.strip().splitlines()[0]


def test_csv_upload_opens_read_only(app):
    content = (GUIDEWAYS / "table7_circle.csv").read_bytes()
    app.load_upload("my survey.csv", content)
    assert not app.state.editable and app.state.guideway.kind == "points"
    # an uploaded table opens as an open guideway through its 100 points: 99 intervals
    assert abs(app.state.guideway.length_m - 0.99 * 628.3185) < 1e-3


def test_the_simulator_is_warmed_in_the_background(design, tmp_path):
    """At start the editor compiles (or loads) the simulator off the GUI thread; a run after
    it uses the compiled engine."""
    from apps.editor import EditorApp

    a = EditorApp(design, port=0, out_dir=tmp_path, background=True)
    try:
        assert a.warm_up_thread is not None and a.warm_up_thread.daemon
        a.warm_up_thread.join(timeout=120)
        assert not a.warm_up_thread.is_alive()
        a.sim_inputs["duration"].value = 5.0
        a.simulate(wait=True)
        assert a.result is not None and a.result.engine == "compiled"
        assert "compiled engine" in a.message
    finally:
        a.stop()


# -- uploads cannot reach other files on the server ------------------------------------


@pytest.mark.parametrize(
    "reference",
    [
        "table7_circle.csv",  # a real table beside the opened file: still not uploaded
        str(GUIDEWAYS / "table7_circle.csv"),  # absolute
        "../../../../../../etc/passwd",  # out of the folder
        "sub/../table7_circle.csv",
    ],
)
@pytest.mark.parametrize("host", ["127.0.0.1", "0.0.0.0"])
def test_an_uploaded_guideway_cannot_name_server_files(tmp_path, reference, host):
    from apps.editor import EditorApp

    for name in ("table7_circle.toml", "table7_circle.csv"):
        shutil.copy(GUIDEWAYS / name, tmp_path / name)
    state = EditorState.open(tmp_path / "table7_circle.toml")  # the operator's: may name it
    assert state.guideway.kind == "points"
    app = EditorApp(state, host=host, port=0, out_dir=tmp_path, background=False)
    try:
        before = app.state.doc
        upload = f'closed = true\n[points]\ncsv = "{reference}"\n'.encode()
        with pytest.raises(InputError) as err:
            app.load_upload("evil.toml", upload)
        message = err.value.one_line()
        assert "points.csv: an uploaded guideway may name only files uploaded with it" in message
        assert "root:" not in message
        assert app.state.doc == before and app.state.guideway.kind == "points"
        # through the GUI handle: rejected with the reason on screen, nothing changed
        app._on_upload(type("U", (), {"name": "evil.toml", "content": upload})())
        assert "rejected" in app.message and "uploaded guideway may name only" in app.message
    finally:
        app.stop()


def test_an_uploaded_csv_table_is_the_one_file_its_guideway_names(app, tmp_path):
    content = (GUIDEWAYS / "table7_circle.csv").read_bytes()
    app.load_upload("../../up one.csv", content)  # the name is cut to a safe base name
    assert (tmp_path / "up_one.csv").read_bytes() == content
    assert app.state.allowed_files == frozenset({(tmp_path / "up_one.csv").resolve()})
    assert app.state.guideway.files[-1] == str(tmp_path / "up_one.csv")


# -- what a designer sees -----------------------------------------------------------------


def test_a_drag_over_many_polls_is_one_undo_step_and_one_autosave(app, monkeypatch):
    saves = []
    real_save = app.state.save
    monkeypatch.setattr(app.state, "save", lambda p: saves.append(p) or real_save(p))
    depth = len(app.state.undo_stack)
    app.begin_drag()
    for x in (452.0, 455.0, 458.0, 461.0):  # the worker polls between each
        app.request_move(1, (x, -40.0, 8.0))
        app.process_pending()
    app.request_move(1, (463.0, -40.0, 8.0))
    app.end_drag()
    app.process_pending()
    assert len(app.state.undo_stack) == depth + 1 and len(saves) == 1
    assert tomllib.loads(saves[0].read_text())["pi"][1]["position_m"] == [463.0, -40.0, 8.0]
    app.state.undo()  # back to before the drag, in one step
    assert app.state.doc["pi"][1]["position_m"] != [452.0, -40.0, 8.0]


def test_criteria_inputs_follow_the_open_document(app):
    speed = app.criteria_inputs["design_speed_mps"]
    assert speed.value == 12.0  # the demo loop's file says 12
    upload = (GUIDEWAYS / "s_curve.toml").read_text().replace("design_speed_mps = 10.0", "")
    app.load_upload("no_speed.toml", upload.encode())
    assert speed.value == 0.0  # none: shown as 0, not as some default speed
    assert app.criteria_inputs["max_tilt_deg"].value == 25.0
    app._history(app.state.undo)
    assert speed.value == 12.0
    speed.value = 0.0  # the user clears it: the limits are skipped
    assert "design_speed_mps" not in app.state.doc.get("criteria", {})
    assert any(c.skipped for c in app.state.report.checks)


def test_an_end_point_shows_no_curve_inputs(app, tmp_path):
    app.load_upload("s.toml", (GUIDEWAYS / "s_curve.toml").read_bytes())  # an open layout
    app.point_pick.value = "PI 0"
    assert not app.radius.visible and app.end_note.visible
    app.point_pick.value = "PI 1"
    assert app.radius.visible and not app.end_note.visible
    last = f"PI {len(app.state.points) - 1}"
    app.point_pick.value = last
    assert not app.radius.visible


def test_the_profile_legend_names_each_series_once(app):
    for q in ("curvature", "required tilt"):
        app.colour_by.value = q
        labels = [s["label"] for s in app.profile_plot.series]
        assert len(labels) == len(set(labels))


def test_metrics_read_as_words_with_units(app):
    app.sim_inputs["duration"].value = 5.0
    app.simulate(wait=True)
    text = app.metrics_md.content
    assert "| max tracking error [m] |" in text and "max_tracking_error_m" not in text
    assert "| max bogie accel [m/s²] |" in text and "| end reason |" in text


def test_panel_text_renders_in_a_stock_debian_browser(app):
    """Every character the panels show is in DejaVu Sans (Debian's default font, shipped with
    matplotlib too), so no mark renders as an empty box where no emoji font is installed."""
    from fontTools.ttLib import TTFont
    from matplotlib import font_manager

    cmap = TTFont(font_manager.findfont("DejaVu Sans")).getBestCmap()
    app.criteria_inputs["max_lateral_jerk_mps3"].value = 0.3  # a failing check
    app.state.set_point(2, radius_m=9000.0)  # a problem at a point
    app.redraw()
    app.sim_inputs["duration"].value = 2.0
    app.simulate(wait=True)
    shown = app.checks_md.content + app.status.content + app.metrics_md.content
    assert "✗" in app.checks_md.content and "✓" in app.checks_md.content
    missing = sorted({c for c in shown if ord(c) > 127 and ord(c) not in cmap})
    assert not missing, missing


def test_the_editor_writes_nothing_the_readme_does_not_name(design, tmp_path, monkeypatch):
    """Run recordings go to the app's own temporary folder, gone when it stops."""
    from apps.editor import EditorApp

    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    design.autosave_enabled = False
    a = EditorApp(design, port=0, background=False)
    try:
        a.sim_inputs["duration"].value = 2.0
        a.simulate(wait=True)
        assert a.rrd_path is not None and a.rrd_path.is_file()
        assert work not in a.rrd_path.parents and list(work.iterdir()) == []
    finally:
        a.stop()
    assert not a.rrd_path.exists()


def test_an_upload_with_a_huge_integer_is_one_clear_refusal(app):
    before = app.state.doc
    with pytest.raises(InputError) as err:
        app.load_upload("big.toml", ("name = " + "9" * 5000 + "\n").encode())
    assert "big.toml: not valid TOML (an integer with thousands of digits)" in err.value.one_line()
    assert app.state.doc == before


# -- IFC 4.3 and LandXML 1.2 in the editor -------------------------------------------------


def test_an_ifc_file_opens_read_only_with_its_segments(tmp_path):
    from atn_viz.io.alignment import centreline_gap_m

    source = ROOT / "tests/data/bsi/horizontal/BlossCurve_100.0_1000_300_1_Meter.ifc"
    shutil.copy(source, tmp_path / source.name)
    st = EditorState.open(tmp_path / source.name)
    assert not st.editable and st.guideway.kind == "segments"
    assert centreline_gap_m(st.guideway, load_guideway(source)) == 0.0
    assert st.autosave_path.suffix == ".toml" and st.autosave_path.parent == tmp_path


@pytest.mark.parametrize("suffix", [".ifc", ".xml"])
def test_download_then_upload_gives_back_the_design(app, suffix):
    from atn_viz.io.alignment import centreline_gap_m

    before = app.state.guideway
    content = app.download_alignment(None, suffix)
    assert content is not None
    said = [
        float(n.split("up to ")[1].split()[0])
        for n in app.files_md.content.splitlines()
        if "vertical curve" in n
    ]
    assert said and "Written inexactly" in app.files_md.content  # the demo loop's smooth curves
    app.load_upload("back" + suffix, content)
    after = app.state.guideway
    assert not app.state.editable and after.name == before.name
    assert after.criteria == before.criteria  # carried in atn-viz's own property set / feature
    gap = centreline_gap_m(before, after, samples_per_m=8.0)
    assert gap == pytest.approx(max(said), rel=5e-3)  # the download said how far it moves
    assert app.state.undo() and app.state.editable  # one undo step back to the PI layout


def test_a_landxml_upload_with_several_alignments_opens_the_first_and_says_so(app, tmp_path):
    from atn_viz.io.interchange import convert

    for name in ("s_curve", "euler_spiral"):
        convert(GUIDEWAYS / f"{name}.toml", tmp_path / f"{name}.xml")
    first = (tmp_path / "s_curve.xml").read_text()
    second = (tmp_path / "euler_spiral.xml").read_text()
    body = second.split("<Alignments>")[1].split("</Alignments>")[0]
    both = first.replace("</Alignments>", body + "</Alignments>")
    app.load_upload("two.xml", both.encode())
    assert app.state.guideway.name == "S-curve demo"
    assert "2 alignments" in app.files_md.content and "Euler" in app.files_md.content


@pytest.mark.parametrize(
    ("name", "content", "expect"),
    [
        ("bad.ifc", b"ISO-10303-21;\nnonsense", "bad.ifc: not an IFC"),
        ("bad.xml", b"<LandXML>", "bad.xml: not well-formed XML"),
        ("gap.xml", (ROOT / "tests/bad_inputs/interchange/gap.xml").read_bytes(), "gap.xml:"),
    ],
)
def test_a_bad_interchange_upload_is_one_line_and_changes_nothing(app, name, content, expect):
    before = app.state.guideway
    app._on_upload(type("Upload", (), {"name": name, "content": content})())
    assert app.message.startswith("⚠ rejected: " + expect), app.message
    assert "atn-viz-upload" not in app.message  # names the upload, not the scratch copy
    assert app.state.guideway is before and app.state.editable


def test_no_interchange_download_of_an_impossible_layout(app):
    assert not app.state.set_point(2, radius_m=5000.0)
    assert app.download_alignment(None, ".ifc") is None
    assert "fix it first" in app.message


# -- the Plan tab ---------------------------------------------------------------------------


def test_plan_tab_plans_colours_and_applies_advice(app):
    assert app.replan()
    assert app.plan is not None and "Trip time" in app.plan_md.content
    before = app.plan.trip_time_s
    assert app.plan_plot is not None and app._advice_buttons  # the demo loop's curves cost time
    app.colour_by.value = "binding limit"  # fires the callback: the centreline by binding limit
    assert app.quantity == "binding limit"
    app.colour_by.value = "planned speed"
    suggestion = next(c["suggestion"] for c in app.advice["curves"] if c["suggestion"]["fits"])
    undo_depth = len(app.state.undo_stack)
    assert app.apply_advice(suggestion)
    pt = app.state.points[suggestion["pi"]]
    assert (pt["radius_m"], pt["spiral_m"]) == (suggestion["radius_m"], suggestion["spiral_m"])
    assert len(app.state.undo_stack) == undo_depth + 1  # one undo step
    assert app.plan.trip_time_s < before  # re-planned: the change saves time
    assert app.state.undo() and app.state.points[suggestion["pi"]] != pt


def test_ride_the_plan_from_the_editor(app):
    app.ride_plan(wait=True)
    assert app.result is not None and not app.result.failed, app.message
    assert app.run_scenario.profile.table[-1, 1] == pytest.approx(app.state.guideway.length_m)
    assert "comfort" in app.result.metrics


# -- a drag's scene: only the blocks it moves, the same arrays as a fresh build -----------


def _loop_design(tmp_path, n: int, closed: bool, kind: str = "smooth") -> EditorState:
    """``n`` PIs round a 600 m circle (all of it closed, three quarters open), hilly, with
    vertical curves of ``kind`` (on a loop, some between grades equal but for rounding)."""
    from geometry_support import ring_pis

    pts = ring_pis(n, closed)
    doc = {"name": "ring", "closed": closed, "pi": pts, "criteria": {"design_speed_mps": 12.0}}
    doc["vertical_curve_kind"] = kind
    state = EditorState(doc, None, tmp_path, autosave_enabled=False)
    assert state._rebuild()
    return state


@pytest.mark.parametrize(
    ("closed", "kind"), [(True, "smooth"), (False, "smooth"), (True, "circular")]
)
def test_a_drag_rebuilds_only_the_blocks_it_moves_and_matches_a_fresh_scene(tmp_path, closed, kind):
    """Each PI moved in turn (plan and height): the scene updated from the last one equals
    the scene built from nothing, station by station, to the s ↔ u map's exactness."""
    from atn_viz import tolerances as tol
    from atn_viz.io.mesh import BeamSection
    from atn_viz.viz.editor_scene import PAST_JOINT_M, SceneBuilder

    n = 12
    state = _loop_design(tmp_path, n, closed, kind)
    builder = SceneBuilder()
    first = builder.build(state.guideway, state.criteria())
    first_blocks = range(n + 1 if closed else n - 1)
    assert first.reused == 0 and first.evaluated == len(first_blocks)
    rng = np.random.default_rng(7)
    worst_m = worst_value = 0.0
    for i in rng.permutation(n):
        x, y, z = state.points[i]["position_m"]
        dx, dy, dz = rng.normal(0.0, 4.0), rng.normal(0.0, 4.0), rng.normal(0.0, 0.5)
        assert state.move_point(int(i), (x + dx, y + dy, z + dz)), state.problem
        g, crit = state.guideway, state.criteria()
        updated, fresh = builder.build(g, crit), SceneBuilder().build(g, crit)
        # the moved PI's blocks only: the six whose PIs reach it (PIs two before to three
        # after); of a loop's two that meet at s = 0 (PIs n - 2 … 2 and n - 3 … 1), those
        # that reach it, in place of the ones that wrap past the start
        most = 7 if closed else 6
        assert updated.evaluated <= most and updated.reused == len(first_blocks) - updated.evaluated
        assert updated.s_m.shape == fresh.s_m.shape
        for a, b in (
            (updated.s_m, fresh.s_m),
            (updated.position_m, fresh.position_m),
            (updated.beam_vertices(), fresh.beam_vertices()),
        ):
            worst_m = max(worst_m, float(np.max(np.abs(a - b))))
        for a, b in ((updated.Sy, fresh.Sy), (updated.Sz, fresh.Sz)):
            assert np.max(np.abs(a - b)) < tol.ANALYTIC_FRAME_ERROR
        for key, v in fresh.values.items():
            scale = max(1.0, float(np.max(np.abs(v))))
            worst_value = max(worst_value, float(np.max(np.abs(updated.values[key] - v))) / scale)
        assert np.array_equal(updated.beam_faces(), fresh.beam_faces())
        # the rings kept block by block are those swept through the stations
        swept = updated.beam_vertices(BeamSection())
        assert np.array_equal(updated.beam_vertices(), swept)
        # a fresh build samples as the station grid does: every step, every joint, the end
        s = fresh.s_m
        assert np.max(np.diff(s)) <= fresh.step_m + 1e-9 and s[-1] == g.length_m
        near = np.min(np.abs(g.joints_s_m[:, None] - s[None, :]), axis=1)
        assert np.max(near) <= 2 * PAST_JOINT_M
    print(f"updated vs fresh scene: {worst_m:.1e} m, values {worst_value:.1e} relative")
    assert worst_m < tol.ARC_LENGTH_M and worst_value < 1e-9


def test_a_drag_builds_on_the_last_guideway_and_its_end_builds_afresh(tmp_path):
    """While a drag is on, each move's guideway is built on the one before (its stations
    and frames a fresh build's to ~1e-12 m); when it ends, the guideway is built afresh."""
    from atn_viz import tolerances as tol
    from atn_viz.io.guideway_file import guideway_from_dict

    state = _loop_design(tmp_path, 12, True)
    state.begin_gesture()
    state.defer_validation = True  # as the app sets it while a point is dragged
    worst_m = worst_R = 0.0
    for step in range(1, 9):
        x, y, z = state.points[5]["position_m"]
        assert state.move_point(5, (x + 0.5 * step, y - 0.3 * step, z + 0.05 * step))
        assert state._built_on_previous and state.report_stale
        fresh = guideway_from_dict(copy.deepcopy(state.doc))
        s = np.concatenate([np.linspace(0.0, fresh.length_m, 2001), fresh.joints_s_m])
        a, b = state.guideway.evaluate(s), fresh.evaluate(s)
        worst_m = max(worst_m, float(np.max(np.abs(a.position_m - b.position_m))))
        worst_m = max(worst_m, float(np.max(np.abs(state.guideway.joints_s_m - fresh.joints_s_m))))
        worst_R = max(worst_R, float(np.max(np.abs(a.R - b.R))))
    state.defer_validation = False
    state.end_gesture()
    assert not state._built_on_previous
    fresh = guideway_from_dict(copy.deepcopy(state.doc))
    s = np.linspace(0.0, fresh.length_m, 2001)
    assert np.array_equal(state.guideway.evaluate(s).position_m, fresh.evaluate(s).position_m)
    print(f"a drag's guideway vs fresh builds: {worst_m:.1e} m, frames {worst_R:.1e}")
    assert worst_m <= tol.ARC_LENGTH_M and worst_R <= tol.ANALYTIC_FRAME_ERROR


def test_a_banked_layout_is_one_block_rebuilt_each_time(tmp_path):
    """Bank stations are distances from the start, which a drag moves: no reuse."""
    from atn_viz.viz.editor_scene import SceneBuilder

    shutil.copy(GUIDEWAYS / "banked_hills.toml", tmp_path / "banked_hills.toml")
    state = EditorState.open(tmp_path / "banked_hills.toml")
    builder = SceneBuilder()
    builder.build(state.guideway, state.criteria())
    x, y, z = state.points[1]["position_m"]
    assert state.move_point(1, (x + 3.0, y, z)), state.problem
    again = builder.build(state.guideway, state.criteria())
    fresh = SceneBuilder().build(state.guideway, state.criteria())
    assert (again.reused, again.evaluated) == (0, 1)
    assert np.array_equal(again.position_m, fresh.position_m)


def test_a_drag_draws_at_once_and_validates_when_the_moves_pause(app):
    """The scene follows the move; the Check tab follows at the next tick without one."""
    import time

    from atn_viz.geometry.validation import validate
    from atn_viz.viz.editor_scene import SceneBuilder
    from atn_viz.viz.editor_state import DRAG_VALIDATION_STEP_M

    app.begin_drag()
    before = app.state.report
    app.request_move(1, (452.0, -40.0, 8.0))
    app._validated_at = time.monotonic()  # one just ran: this move's waits for a pause
    app.process_pending()
    assert app.state.report_stale and app.state.report is before
    assert "checking the drag" in app.status.content
    fresh = SceneBuilder().build(app.state.guideway, app.state.criteria())
    assert np.allclose(app._beam.vertices, fresh.beam_vertices(), atol=1e-4)  # float32
    assert np.allclose(app._centreline.points[:, 0], fresh.position_m[:-1] + 1.2 * fresh.Sz[:-1])
    app.process_pending()  # no new move: the drag's validation follows
    assert not app.state.report_stale and app.state.report is not before
    expect = validate(app.state.guideway, step_m=DRAG_VALIDATION_STEP_M)
    got = {c.name: c.value for c in app.state.report.checks}
    assert all(got[c.name] == c.value for c in expect.checks)
    app.end_drag()
    app.process_pending()
    assert app.state.validate_step_m is None and app.state.report.passed


# -- the sampled controller in the Simulate tab (docs/model.md, "Sampled-data control") ---


def test_a_sampled_controller_from_the_simulate_tab_and_what_it_saw(app):
    """The Controller folder: unticked, the continuous controller (as before); ticked, the
    rate, delay, sensor noise and estimator as ``[controller]`` and ``[sensors]`` say them;
    the run plot gains what the controller read and estimated against what happened, and
    the playback shows its estimate as a ghost cabin."""
    from apps.editor import VIEW_SERIES

    scn = app.scenario()
    assert scn.controller.rate_hz is None and scn.sensors is None and not scn.sampled
    app.sim_inputs["duration"].value = 12.0
    app.ctrl_sampled.value = True
    app.ctrl_inputs["rate_hz"].value = 50.0
    sigma_m = 0.02  # 2 cm on s: well above what the hold adds between outputs
    app.sensor_inputs["s_m"].value = sigma_m
    scn = app.scenario()
    assert scn.sampled and scn.controller.rate_hz == 50.0 and scn.controller.delay_s == 0.005
    assert scn.sensors.s_m == sigma_m and scn.sensors.q_rad == 0.0005
    assert scn.sensors.seed == 1 and scn.sensors.estimator == "kalman"
    app.simulate(wait=True)
    r = app.result
    assert r is not None and r.end_reason == "duration", app.message
    assert "# rate_hz = 50" in app.run_scenario.text
    assert '# estimator = "kalman"' in app.run_scenario.text
    labels = [s["label"] for s in app.run_plot.series]
    assert labels[-4:] == [label for _, _, label, _ in VIEW_SERIES]
    np.testing.assert_allclose(app.run_plot.data[-4], 1000.0 * (r["measured_s_m"] - r["s_m"]))
    # each reading is s at its sample plus the sensor's noise: the readings spread by σ,
    # the Kalman filter's estimates far less
    t_k = np.floor(r.t_s * 50.0 + 1e-9) / 50.0
    s_k = np.interp(t_k, r.t_s, r["s_m"])
    spread = float(np.std(r["measured_s_m"] - s_k))
    estimate = float(np.std(r["estimated_s_m"] - s_k))
    print(
        f"readings spread {1000 * spread:.2f} mm (σ {1000 * sigma_m:g} mm), "
        f"estimates {1000 * estimate:.2f} mm"
    )
    assert abs(spread / sigma_m - 1.0) < 0.1 and estimate < 0.5 * spread
    # the playback's ghost: the estimated s along the guideway, tilted by the estimated q
    assert app.estimate_frame.visible
    app.time_slider.value = 6.0
    i = int(np.clip(np.searchsorted(r.t_s, 6.0), 0, len(r.t_s) - 1))
    expected = app.state.guideway.at(float(r["estimated_s_m"][i])).position_m[0]
    assert np.allclose(app.estimate_frame.position, expected, atol=1e-5)
    w, x, _, _ = app.estimate_cabin_frame.wxyz
    assert abs(2 * np.arctan2(x, w) - r["estimated_q_rad"][i]) < 1e-5
    # unticked again: the continuous controller, and a continuous run shows no ghost
    app.ctrl_sampled.value = False
    assert app.scenario().sensors is None and app.scenario().controller.rate_hz is None
    app.sim_inputs["duration"].value = 2.0
    app.simulate(wait=True)
    assert not app.run_scenario.sampled and not app.estimate_frame.visible
    assert len(app.run_plot.series) == 4


@pytest.mark.parametrize(
    ("name", "key", "value", "expect"),
    [
        ("rate_hz", "controller.rate_hz", 20000.0, "must be in (0, 10000] Hz, got 20000"),
        ("delay_s", "controller.delay_s", 2.0, "must be between 0 and 1 s, got 2"),
        ("q_rad", "sensors.q_rad", 2.0, "must be between 0 and 1, got 2"),
        ("seed", "sensors.seed", -3, "must be an integer ≥ 0, got -3"),
    ],
)
def test_bad_controller_values_are_one_line(app, name, key, value, expect):
    app.ctrl_sampled.value = True
    inputs = {**app.ctrl_inputs, **app.sensor_inputs, "seed": app.sensor_seed}
    inputs[name].value = value
    app.simulate(wait=True)
    assert app.result is None
    assert app.message == f"⚠ cannot simulate: {key}: {expect}", app.message
