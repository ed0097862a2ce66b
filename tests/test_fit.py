"""``atn-viz fit``: the segments a designer drew, recovered from points sampled off them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from atn_viz.cli import main
from atn_viz.geometry.fit import fit_points
from atn_viz.geometry.guideway import AnalyticLayout
from atn_viz.io.guideway_file import guideway_from_dict, load_guideway

ROOT = Path(__file__).resolve().parent.parent
GUIDEWAYS = ROOT / "guideways"

#: what the issue asks the fit to recover a segment's length, radius and spiral length to
RECOVERY_M = 1e-3


def _write_points(path: Path, points: np.ndarray) -> Path:
    np.savetxt(path, points, delimiter=",", header="x_m,y_m,z_m", comments="", fmt="%.17g")
    return path


def _sampled(guideway, spacing_m: float) -> np.ndarray:
    """Points every ``spacing_m`` of the 3D station (a closed loop's start not repeated)."""
    L = guideway.length_m
    s = np.linspace(0.0, L, round(L / spacing_m) + 1)
    if guideway.closed:
        s = s[:-1]
    return guideway.evaluate(s).position_m


def _grade_changes(vertices: list) -> list:
    """The vertices where the grade changes, and the ends."""
    keep = [vertices[0]]
    for a, v, b in zip(vertices, vertices[1:], vertices[2:], strict=False):
        g1 = (v.elevation_m - a.elevation_m) / (v.station_m - a.station_m)
        g2 = (b.elevation_m - v.elevation_m) / (b.station_m - v.station_m)
        if g1 != g2:
            keep.append(v)
    return [*keep, vertices[-1]]


def _horizontal(guideway) -> list:
    assert isinstance(guideway.layout, AnalyticLayout)
    return guideway.layout.horizontal.segments


@pytest.mark.parametrize("name", ["circle_100m", "euler_spiral", "s_curve", "demo_loop"])
def test_fit_recovers_the_shipped_segments_from_points_every_2_m(name, tmp_path, capsys):
    original = load_guideway(GUIDEWAYS / f"{name}.toml")
    csv = _write_points(tmp_path / f"{name}.csv", _sampled(original, 2.0))
    out = tmp_path / f"{name}_fitted.toml"
    assert main(["fit", str(csv), str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["within_tolerance"] and report["max_distance_m"] <= 1e-6
    fitted = load_guideway(out)  # what was written reads back as a segments guideway
    assert fitted.closed == original.closed
    want, got = _horizontal(original), _horizontal(fitted)
    assert [g.kind for g in got] == [g.kind for g in want]
    for a, b in zip(want, got, strict=True):
        assert abs(a.length_m - b.length_m) <= RECOVERY_M  # straights', arcs', spirals'
        if a.kind == "arc":
            assert abs(1 / a.start_curvature_1pm - 1 / b.start_curvature_1pm) <= RECOVERY_M
        # a spiral's end curvatures: its radii at either end, to the same 1 mm where finite
        for ka, kb in (
            (a.start_curvature_1pm, b.start_curvature_1pm),
            (a.end_curvature_1pm, b.end_curvature_1pm),
        ):
            assert (ka == kb == 0.0) or abs(1 / ka - 1 / kb) <= RECOVERY_M
    # the vertical profile too: every PVI's station, elevation and curve within 1 mm
    # (a PVI between equal grades, like the demo loop's first, changes nothing: no points
    # can show it, and the fit draws none)
    pv_want = _grade_changes(original.layout.profile.vertices)
    pv_got = fitted.layout.profile.vertices
    assert len(pv_got) == len(pv_want)
    for a, b in zip(pv_want, pv_got, strict=True):
        assert abs(a.station_m - b.station_m) <= RECOVERY_M
        assert abs(a.elevation_m - b.elevation_m) <= RECOVERY_M
        assert abs(a.curve_m - b.curve_m) <= RECOVERY_M
    assert report["curvature_jumps"] == []  # every shipped curve has its spirals
    assert abs(fitted.length_m - original.length_m) <= RECOVERY_M


def test_an_arc_without_spirals_is_a_curvature_jump_where_it_starts_and_ends(tmp_path, capsys):
    g = guideway_from_dict(
        {
            "start": {"position_m": [0.0, 0.0, 5.0], "heading_deg": 30.0},
            "segments": [
                {"kind": "straight", "length_m": 50.0},
                {"kind": "arc", "length_m": 60.0, "radius_m": 100.0, "turn": "right"},
                {"kind": "straight", "length_m": 40.0},
            ],
        },
        "jumps",
    )
    csv = _write_points(tmp_path / "jumps.csv", _sampled(g, 2.0))
    assert main(["fit", str(csv), str(tmp_path / "jumps.toml")]) == 0
    text = capsys.readouterr().out
    assert "curvature jumps at 50.000 m: 0 → -0.01 1/m" in text
    assert "curvature jumps at 110.000 m: -0.01 → 0 1/m" in text
    assert "radius" in text and "100.000000" in text


def test_a_point_off_the_alignment_is_reported_and_fails_the_tolerance(tmp_path, capsys):
    """The can-fail check: a survey point 5 mm off the S-curve is not hidden by the fit."""
    g = load_guideway(GUIDEWAYS / "s_curve.toml")
    points = _sampled(g, 2.0)
    points[150, 0] += 0.005  # across the middle straight (it runs along +y)
    csv = _write_points(tmp_path / "bumped.csv", points)
    code = main(["fit", str(csv), str(tmp_path / "bumped.toml"), "--json"])
    report = json.loads(capsys.readouterr().out)
    assert code == 1 and not report["within_tolerance"]
    # least squares spreads the bump over its neighbours but cannot take most of it away
    assert 0.002 <= report["max_distance_m"] <= 0.005
    # a tolerance looser than the bump passes
    assert main(["fit", str(csv), str(tmp_path / "loose.toml"), "--tolerance-m", "0.01"]) == 0


def test_fit_points_in_the_library_says_how_far_every_point_is():
    g = load_guideway(GUIDEWAYS / "euler_spiral.toml")
    fit = fit_points(_sampled(g, 5.0))
    assert not fit.closed and len(fit.segments) == 1
    assert fit.horizontal_offsets_m.shape == (201,) and fit.max_distance_m <= 1e-9
    assert abs(fit.segments[0].end_curvature_1pm - np.pi * 2.5e-5 * 1000.0) <= 1e-9


BAD_TABLES = {
    "too_few.csv": (
        "x_m,y_m,z_m\n0,0,0\n1,0,0\n2,0,0\n3,0,0\n4,0,0\n",
        "rows: a fit needs at least 6",
    ),
    "word.csv": ("x_m,y_m,z_m\n0,0,0\n1,zero,0\n", "row 3: y_m: not a number: 'zero'"),
    "nan.csv": ("x_m,y_m,z_m\n0,0,0\n1,nan,0\n", "row 3: y_m: not finite: nan"),
    "repeat.csv": ("x_m,y_m,z_m\n0,0,0\n1,0,0\n1,0,0\n2,0,0\n", "row 4: point 3 repeats point 2"),
    "columns.csv": ("x_m,y_m\n0,0\n", "header: missing column z_m"),
}


@pytest.mark.parametrize("name", sorted(BAD_TABLES))
def test_bad_point_tables_are_one_line_naming_the_file(name, tmp_path, capsys):
    text, message = BAD_TABLES[name]
    csv = tmp_path / name
    csv.write_text(text)
    out = tmp_path / "out.toml"
    assert main(["fit", str(csv), str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"atn-viz: error: {csv}: ")
    assert message in err, err
    assert not out.exists()


def test_bad_options_and_outputs_are_one_line(tmp_path, capsys):
    csv = GUIDEWAYS / "table7_circle.csv"
    for argv, message in (
        ([str(tmp_path / "x.toml"), "--tolerance-m", "0"], "--tolerance-m: must be between"),
        ([str(tmp_path / "x.txt")], "unknown format '.txt'"),
        ([str(csv)], "OUT"),  # would write over its input
    ):
        assert main(["fit", str(csv), *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
