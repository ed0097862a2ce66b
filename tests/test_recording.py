"""Recordings: read back with rerun's own reader, verified by `rerun rrd verify`, and viewed
in rerun's web viewer in a real headless browser."""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun")
import rerun.chunk as rc

from atn_viz.cli import main
from atn_viz.io.scenario_file import load_scenario
from atn_viz.sim.runner import Simulation
from atn_viz.viz.recording import SCENE_RATE_HZ, SERIES, SUSPENSION_SERIES, write_recording_file

sys.path.insert(0, str(Path(__file__).parent))
from browser_support import (
    CHROMIUM_ARGS,
    chromium_path,
    colour_pixels,
    not_blank,
    rerun_web_viewer,
)

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
DATA = Path(__file__).parent / "data"

ENTITIES_3D = [
    "/world/guideway/centreline",
    "/world/guideway/beam",
    "/world/guideway/stations",
    "/world/vehicle",
    "/world/vehicle/bogie",
    "/world/vehicle/cabin",
    "/world/vehicle/cabin/body",
    "/world/vehicle/cabin/arm",
    "/world/forces/propulsion",
    "/world/forces/wind",
    "/world/forces/specific_force",
    "/world/reference",
]


def _read(path: Path) -> dict[str, dict[str, list]]:
    """Entity path → column name → values, concatenated over the file's chunks."""
    out: dict[str, dict[str, list]] = {}
    import pyarrow as pa

    for chunk in rc.RrdReader(path).store().stream().to_chunks():
        batch = chunk.to_record_batch()
        cols = {}
        for name, column in zip(batch.schema.names, batch.columns, strict=True):
            if pa.types.is_duration(column.type):  # nanoseconds, as plain integers
                column = column.cast(pa.int64())
            cols[name] = column.to_pylist()
        entity = out.setdefault(chunk.entity_path, {})
        for name, values in cols.items():
            entity.setdefault(name, []).extend(values)
    return out


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    scn, cg = load_scenario(SCENARIOS / "demo_controlled.toml")
    result = Simulation(scn, cg).run()
    path = tmp_path_factory.mktemp("rrd") / "demo.rrd"
    write_recording_file(result, scn, path)
    return result, scn, path


def test_entities_and_series_read_back(demo):
    result, _, path = demo
    data = _read(path)
    for entity in ENTITIES_3D:
        assert entity in data, entity
    n = len(result.t_s)
    for entity, key, scale, _, _ in SERIES:
        cols = data["/" + entity]
        values = np.array([v[0] for v in cols["Scalars:scalars"]])
        assert len(values) == n, entity
        np.testing.assert_allclose(
            values,
            result[key] * scale,
            rtol=0,
            atol=1e-9 * max(1, np.abs(result[key] * scale).max()),
        )
        t = np.array(cols["sim_time"]) / 1e9
        np.testing.assert_allclose(t, result.t_s, atol=2e-9)
    # the vehicle's pose follows the bogie, one transform per tick of the scene's clock
    scene = np.arange(0, n, round(1.0 / (SCENE_RATE_HZ * (result.t_s[1] - result.t_s[0]))))
    tr = np.array([v[0] for v in data["/world/vehicle"]["Transform3D:translation"]])
    assert tr.shape == (scene.size, 3) and scene.size < n
    np.testing.assert_allclose(tr[:, 0], result["x_m"][scene], atol=1e-3)  # float32 storage
    quat = np.array([v[0] for v in data["/world/vehicle/cabin"]["Transform3D:quaternion"]])
    q = 2 * np.arctan2(quat[:, 0], quat[:, 3])
    np.testing.assert_allclose(q, result["q_rad"][scene], atol=1e-6)
    # a rigid run records no suspension: no pitch or bounce series, the body does not move
    assert np.abs(quat[:, 1:3]).max() == 0
    for entity, *_ in SUSPENSION_SERIES:
        assert "/" + entity not in data, entity
    assert not any(k.startswith("Transform3D") for k in data["/world/vehicle/cabin/body"])


def test_suspended_run_records_pitch_bounce_and_cabin_roll(tmp_path):
    """demo_suspended's first 20 s (it accelerates: the cabin swings back): the cabin's pose
    is rolled by φ and pitched by θ, its body hangs b lower, and the plots gain the joints."""
    from dataclasses import replace

    scn, cg = load_scenario(SCENARIOS / "demo_suspended.toml")
    scn = replace(scn, duration_s=20.0)
    result = Simulation(scn, cg).run()
    assert result.end_reason == "duration"
    path = tmp_path / "suspended.rrd"
    write_recording_file(result, scn, path)
    data = _read(path)
    for entity, key, scale, _, _, _ in SUSPENSION_SERIES:
        values = np.array([v[0] for v in data["/" + entity]["Scalars:scalars"]])
        np.testing.assert_allclose(values, result[key] * scale, rtol=0, atol=1e-9)
    assert np.abs(result["pitch_rad"]).max() > 1e-3  # the swing is there to be seen
    assert np.abs(result["bounce_m"]).max() > 1e-5
    n = len(result.t_s)
    scene = np.arange(0, n, round(1.0 / (SCENE_RATE_HZ * (result.t_s[1] - result.t_s[0]))))
    quat = np.array([v[0] for v in data["/world/vehicle/cabin"]["Transform3D:quaternion"]])
    assert quat.shape == (scene.size, 4)
    phi = 2 * np.arctan2(quat[:, 0], quat[:, 3])
    theta = 2 * np.arctan2(quat[:, 1], quat[:, 3])
    np.testing.assert_allclose(phi, result["cabin_roll_rad"][scene], atol=1e-6)
    np.testing.assert_allclose(theta, result["pitch_rad"][scene], atol=1e-6)
    # roll compliance: the cabin's roll is not the actuator's
    assert np.abs(result["cabin_roll_rad"] - result["q_rad"]).max() > 1e-5
    body = np.array([v[0] for v in data["/world/vehicle/cabin/body"]["Transform3D:translation"]])
    np.testing.assert_allclose(body[:, 2], -result["bounce_m"][scene], atol=1e-7)
    arm = np.array([v[0] for v in data["/world/vehicle/cabin/arm"]["Transform3D:scale"]])
    l_c = scn.vehicle.arm_length_m
    np.testing.assert_allclose(arm[:, 2], 1 + result["bounce_m"][scene] / l_c, atol=1e-7)
    assert (
        subprocess.run(
            ["rerun", "rrd", "verify", str(path)], capture_output=True, check=False
        ).returncode
        == 0
    )


def test_metrics_and_scenario_text(demo):
    result, scn, path = demo
    data = _read(path)
    metrics = data["/run/metrics"]["TextDocument:text"][0][0]
    assert scn.name in metrics and "end:** duration" in metrics
    assert f"{result.metrics['max_tracking_error_m']:.6g}" in metrics
    scenario = data["/run/scenario"]["TextDocument:text"][0][0]
    assert 'kind = "feedback_linearization"' in scenario


def test_blueprint_is_saved_and_file_verifies(demo):
    _, _, path = demo
    reader = rc.RrdReader(path)
    assert len(reader.blueprints()) == 1 and len(reader.recordings()) == 1
    rerun = shutil.which("rerun")
    assert rerun is not None
    proc = subprocess.run(
        [rerun, "rrd", "verify", str(path)], capture_output=True, text=True, check=False
    )
    assert proc.returncode == 0, proc.stderr
    assert path.stat().st_size <= 10 * 1024 * 1024


def test_failed_run_leaves_a_complete_recording(tmp_path, capsys):
    rrd = tmp_path / "diverge.rrd"
    assert main(["simulate", str(DATA / "diverge.toml"), "--rrd", str(rrd)]) == 3
    assert rrd.exists() and not list(tmp_path.glob(".*partial*"))
    data = _read(rrd)
    assert "failed: diverged" in data["/run/metrics"]["TextDocument:text"][0][0]
    assert len(data["/plots/cabin/q"]["Scalars:scalars"]) > 10
    assert (
        subprocess.run(
            ["rerun", "rrd", "verify", str(rrd)], capture_output=True, check=False
        ).returncode
        == 0
    )


def test_no_half_file_under_the_final_name(tmp_path, demo, monkeypatch):
    """A crash while writing leaves nothing under the final name."""
    result, scn, _ = demo
    import atn_viz.viz.recording as recording

    def boom(*args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(recording, "log_text", boom)
    target = tmp_path / "crash.rrd"
    with pytest.raises(RuntimeError):
        write_recording_file(result, scn, target)
    assert not target.exists() and list(tmp_path.iterdir()) == []


def test_reproduce_writes_one_recording_per_run(tmp_path, capsys):
    assert main(["reproduce", "controlled-feedforward", "--rrd-dir", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.glob("*.rrd"))
    assert names == ["controlled_planar_4.rrd", "controlled_planar_feedforward_4.rrd"]


@pytest.mark.slow
def test_web_viewer_shows_the_recording(demo, tmp_path):
    """rerun's own web viewer, served locally, in headless chromium (Playwright)."""
    chromium = chromium_path()
    sync_api = pytest.importorskip("playwright.sync_api")
    path = demo[2]
    with rerun_web_viewer(path) as url:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            logs: list[str] = []
            page.on("console", lambda m: logs.append(m.text))
            page.goto(url)
            # the viewer draws on a canvas: wait until the recording is loaded and drawn,
            # then look for the vehicle in the 3D view (left 58 % of the page)
            shot = tmp_path / "rerun_web_viewer.png"
            deadline = time.monotonic() + 180
            cabin = bogie = 0
            while time.monotonic() < deadline:
                time.sleep(2.0)
                page.screenshot(path=str(shot), timeout=120_000)  # (a busy Wasm viewer)
                cabin = colour_pixels(shot, (0.0, 0.07, 0.58, 0.82), "blue")
                bogie = colour_pixels(shot, (0.0, 0.07, 0.58, 0.82), "orange")
                if cabin > 500 and bogie > 50:
                    break
            browser.close()
        assert any("Wasm loaded" in line for line in logs)
        assert not_blank(shot) > 0.05
        assert cabin > 500 and bogie > 50, (
            f"vehicle not visible: {cabin} cabin, {bogie} bogie pixels"
        )


def _blueprint_names(path: Path) -> list[str]:
    """Every view's name in a recording's blueprint."""
    reader = rc.RrdReader(path)
    names: list[str] = []
    for chunk in reader.store(store=reader.blueprints()[0]).stream().to_chunks():
        batch = chunk.to_record_batch()
        for column, values in zip(batch.schema.names, batch.columns, strict=True):
            if column.endswith(":display_name"):
                names += [v for row in values.to_pylist() for v in (row or [])]
    return names


def test_a_suspended_run_beside_a_rigid_one(tmp_path):
    """compare: the suspended run's series renamed for it, tabs for them; the rigid run none."""
    from dataclasses import replace

    from atn_viz.viz.recording import compare_recordings

    paths = []
    for name in ("demo_controlled", "demo_suspended"):
        scn, cg = load_scenario(SCENARIOS / f"{name}.toml")
        scn = replace(scn, duration_s=4.0)
        paths.append(tmp_path / f"{name}.rrd")
        write_recording_file(Simulation(scn, cg).run(), scn, paths[-1])
    assert "pitch θ [deg]" in _blueprint_names(paths[1])
    assert "pitch θ [deg]" not in _blueprint_names(paths[0])
    out = tmp_path / "both.rrd"
    compare_recordings(paths, out)
    data = _read(out)
    for entity, *_ in SUSPENSION_SERIES:
        assert f"/runs/demo_suspended/{entity}" in data
        assert f"/runs/demo_controlled/{entity}" not in data
    names = data["/runs/demo_suspended/plots/cabin/pitch"]["SeriesLines:names"]
    assert ["pitch θ [deg] · demo_suspended"] in names
    assert "pitch θ [deg]" in _blueprint_names(out)


@pytest.mark.parametrize("scenario", ["demo_controlled.toml", "diverge.toml"])
def test_the_command_records_from_a_second_process_as_it_would_itself(tmp_path, scenario):
    """``atn-viz simulate --rrd`` in a fresh process writes the recording from a forked
    child (atn_viz.cli.background); read back, it holds what the command's own process
    writes (rerun already imported: no fork), but for the wall time in the metrics text and
    the recording's start time. A failed run (exit 3) is recorded the same way."""
    path = (SCENARIOS if scenario.startswith("demo") else DATA) / scenario
    code = 3 if scenario == "diverge.toml" else 0
    forked, own = tmp_path / "forked.rrd", tmp_path / "own.rrd"
    cli = [sys.executable, "-m", "atn_viz.cli", "simulate", str(path), "--rrd"]
    assert subprocess.run([*cli, str(forked)], capture_output=True).returncode == code
    here = (
        "import sys, rerun; from atn_viz.cli import main; "
        f"sys.exit(main(['simulate', {str(path)!r}, '--rrd', {str(own)!r}]))"
    )
    assert subprocess.run([sys.executable, "-c", here], capture_output=True).returncode == code
    assert sorted(p.name for p in tmp_path.iterdir()) == ["forked.rrd", "own.rrd"]
    a, b = _read(forked), _read(own)
    assert sorted(a) == sorted(b)
    differ = {
        (entity, column)
        for entity in a
        for column in a[entity]
        if "RowId" not in column and a[entity][column] != b[entity].get(column)
    }
    assert differ <= {
        ("/__properties", "RecordingInfo:start_time"),
        ("/run/metrics", "TextDocument:text"),
    }
    lines_a, lines_b = (x["/run/metrics"]["TextDocument:text"][0][0].split("\n") for x in (a, b))
    assert len(lines_a) == len(lines_b) > 20
    assert [x for x in lines_a if "wall_s" not in x] == [x for x in lines_b if "wall_s" not in x]


def test_the_guideway_scene_is_built_once_per_layout():
    """The beam and centreline are swept once per guideway layout, closure and frame: a
    second recording of the guideway reuses them, another guideway gets its own."""
    from dataclasses import replace

    from atn_viz.io.guideway_file import load_guideway
    from atn_viz.io.mesh import BeamSection, beam_arrays
    from atn_viz.viz.recording import guideway_scene

    loop = load_guideway(ROOT / "guideways" / "demo_loop.toml")
    curve = load_guideway(ROOT / "guideways" / "s_curve.toml")
    first = guideway_scene(loop)
    assert guideway_scene(loop) is first
    other = guideway_scene(curve)
    vertices, faces = beam_arrays(curve, BeamSection())
    assert np.array_equal(other.beam_vertices_m, vertices)
    assert np.array_equal(other.beam_faces, faces)
    assert other.centreline_m.shape[0] < first.centreline_m.shape[0]  # 578 m against 2 km
    assert guideway_scene(replace(loop, frame="frenet")) is not first
    assert not first.beam_vertices_m.flags.writeable  # shared: nobody may change it
    # the least recently used goes first: the loop, used again, outlives three others
    from atn_viz.viz import recording

    for i in range(3):
        assert guideway_scene(loop) is first
        guideway_scene(replace(curve, frame="frenet" if i % 2 else "vertical", closed=i == 2))
    assert guideway_scene(loop) is first and len(recording._SCENES) == recording._SCENES_KEPT
