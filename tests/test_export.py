"""`atn-viz export` and `atn-viz demo`: beam meshes and station tables."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from atn_viz.cli import main
from atn_viz.io.mesh import BeamSection, beam_mesh
from atn_viz.io.stations import STATION_COLUMNS

GUIDEWAYS = Path(__file__).resolve().parent.parent / "guideways"


@pytest.mark.parametrize("ext", [".glb", ".stl", ".obj"])
@pytest.mark.parametrize("name", ["demo_loop", "s_curve"])
def test_mesh_round_trip(tmp_path, ext, name, guideway):
    path = tmp_path / f"beam{ext}"
    assert main(["export", str(GUIDEWAYS / f"{name}.toml"), "--mesh", str(path)]) == 0
    loaded = trimesh.load(str(path), force="mesh")
    built = beam_mesh(guideway(name))
    assert len(loaded.faces) == len(built.faces)
    assert loaded.is_watertight  # closed tube, or capped ends
    # every vertex lies within the section's reach of the centreline
    g = guideway(name)
    s = np.linspace(0, g.length_m, 4000)
    centre = g.evaluate(s).position_m
    sec = BeamSection()
    reach = np.hypot(sec.width_m / 2, sec.offset_m + sec.depth_m) + 1e-6
    v = np.asarray(loaded.vertices)
    if ext == ".glb":  # glTF is y-up: trimesh stores what it was given, so compare as is
        pass
    d = np.min(np.linalg.norm(v[::7, None, :] - centre[None, ::4, :], axis=2), axis=1)
    assert d.max() <= reach + 2.0  # sampled centreline every ~2 m


def test_i_beam_section_is_watertight(tmp_path, guideway):
    mesh = beam_mesh(guideway("euler_spiral"), BeamSection(kind="i_beam"))
    assert mesh.is_watertight and mesh.volume > 0
    area = BeamSection(kind="i_beam")
    flange = area.width_m * area.flange_m * 2 + area.web_m * (area.depth_m - 2 * area.flange_m)
    assert abs(mesh.volume / 1000.0 - flange) / flange < 0.01  # 1000 m long


def test_box_volume_equals_section_times_length(guideway):
    g = guideway("circle_100m")
    mesh = beam_mesh(g)
    sec = BeamSection()
    # a box swept along a circle: the area times the path of its centroid (Pappus)
    assert abs(mesh.volume - sec.width_m * sec.depth_m * g.length_m) / mesh.volume < 1e-4


def test_station_csv(tmp_path, guideway):
    path = tmp_path / "stations.csv"
    assert (
        main(["export", str(GUIDEWAYS / "s_curve.toml"), "--csv", str(path), "--step-m", "2"]) == 0
    )
    header = path.read_text().splitlines()[0].split(",")
    assert header == STATION_COLUMNS
    table = np.loadtxt(path, delimiter=",", skiprows=1)
    g = guideway("s_curve")
    s = table[:, 0]
    assert s[0] == 0.0 and abs(s[-1] - g.length_m) < 1e-9
    for j in g.joints_s_m:
        assert np.min(np.abs(s - j)) < 1e-12
    fr = g.evaluate(s)
    assert np.abs(table[:, 1:4] - fr.position_m).max() < 1e-12
    assert np.abs(table[:, 4:13] - fr.R.reshape(-1, 9)).max() < 1e-14
    assert np.abs(table[:, 16] - fr.curvature_1pm).max() < 1e-15
    regular = s[np.isclose(s % 2.0, 0.0) | np.isclose(s % 2.0, 2.0)]
    assert len(regular) == int(g.length_m // 2) + 1


def test_export_needs_a_target(capsys):
    assert main(["export", str(GUIDEWAYS / "s_curve.toml")]) == 2
    assert "--mesh" in capsys.readouterr().err


def test_export_rejects_unknown_mesh_format(tmp_path, capsys):
    assert main(["export", str(GUIDEWAYS / "s_curve.toml"), "--mesh", str(tmp_path / "x.dwg")]) == 2
    err = capsys.readouterr().err
    assert "x.dwg" in err and ".glb" in err
    assert list(tmp_path.iterdir()) == []


def test_export_bad_step(capsys, tmp_path):
    assert (
        main(
            [
                "export",
                str(GUIDEWAYS / "s_curve.toml"),
                "--csv",
                str(tmp_path / "a.csv"),
                "--step-m",
                "-1",
            ]
        )
        == 2
    )
    assert "--step-m" in capsys.readouterr().err


def test_demo_validates_and_exports(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--no-editor"]) == 0
    out = capsys.readouterr().out
    assert "Demo loop" in out and "passed: 14 checks" in out
    mesh = trimesh.load(str(tmp_path / "demo_loop.glb"), force="mesh")
    assert mesh.is_watertight
    table = np.loadtxt(tmp_path / "demo_loop_stations.csv", delimiter=",", skiprows=1)
    assert table.shape[1] == len(STATION_COLUMNS) and table[-1, 0] > 1900
