"""The validator: every check of docs/geometry.md, the Frenet report, design limits, exit codes."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from atn_viz.cli import main
from atn_viz.geometry.validation import DESIGN_CHECKS, ROLL_CHECKS, validate
from atn_viz.io.guideway_file import guideway_from_dict, load_guideway

GUIDEWAYS = Path(__file__).resolve().parent.parent / "guideways"
SHIPPED = ["circle_100m", "euler_spiral", "table7_circle", "s_curve", "demo_loop", "banked_hills"]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_guideways_pass(name, capsys):
    assert main(["validate", str(GUIDEWAYS / f"{name}.toml"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["passed"] is True
    names = {c["name"] for c in report["checks"]}
    assert {
        "orthonormality",
        "determinant",
        "position_continuity",
        "tangent_continuity",
        "curvature_continuity",
        "lateral_accel",
        "tilt",
        "lateral_jerk",
        "roll_rate",
        "grade",
        "vertical_accel",
    } <= names
    assert ("closure" in names) == (
        name in {"circle_100m", "table7_circle", "demo_loop", "banked_hills"}
    )
    assert report["frame"]["max_orthonormality_error"] <= 1e-12


def test_demo_loop_meets_the_brief(guideway):
    g = guideway("demo_loop")
    assert g.closed and 1800 <= g.length_m <= 2200 and len(g.points) >= 6
    report = validate(g)
    checks = {c.name: c for c in report.checks}
    assert report.passed and not any(c.skipped for c in report.checks)
    assert 0.05 <= checks["grade"].value <= 0.06
    assert g.criteria.design_speed_mps == 12.0


def test_s_curve_lists_frenet_trouble(guideway):
    report = validate(guideway("s_curve"))
    assert report.passed  # the vertical frame rides it
    # straights before, between and after the two curves: three undefined stretches
    assert len(report.frenet_undefined_m) == 3
    first = report.frenet_undefined_m[0]
    assert first[0] == 0.0 and 90 < first[1] < 110
    # the inflection lies on the middle straight, where the Frenet normal flips
    mid = report.frenet_undefined_m[1]
    assert len(report.frenet_flips_m) == 1 and mid[0] < report.frenet_flips_m[0] < mid[1]


def test_frenet_frame_on_s_curve_fails_with_a_message(tmp_path, capsys):
    text = (
        (GUIDEWAYS / "s_curve.toml").read_text().replace('frame = "vertical"', 'frame = "frenet"')
    )
    path = tmp_path / "s_curve_frenet.toml"
    path.write_text(text)
    assert main(["validate", str(path)]) == 1
    out = capsys.readouterr().out
    assert "frenet_frame" in out and "FAIL" in out
    assert 'frame = "frenet" cannot ride this guideway' in out and "flips" in out


def _layout(**extra):
    base = {
        "start": {"position_m": [0.0, 0.0, 0.0]},
        "segments": [
            {"kind": "straight", "length_m": 50.0},
            {"kind": "arc", "length_m": 60.0, "radius_m": 80.0, "turn": "left"},
            {"kind": "straight", "length_m": 50.0},
        ],
    }
    base.update(extra)
    return base


def test_arc_without_spiral_fails_curvature_continuity():
    report = validate(guideway_from_dict(_layout()))
    check = next(c for c in report.checks if c.name == "curvature_continuity")
    assert not check.passed
    assert math.isclose(check.value, 1 / 80, rel_tol=1e-12)
    assert math.isclose(check.at_s_m, 50.0, abs_tol=1e-9)
    assert "jumps at 2 joint(s)" in check.message


def test_parabolic_vertical_curve_fails_and_smooth_passes():
    pvi = [{"station_m": 100.0, "elevation_m": 4.0, "curve_m": 60.0}]
    segs = [{"kind": "straight", "length_m": 200.0}]
    start = {"position_m": [0.0, 0.0, 0.0]}
    smooth = guideway_from_dict({"start": start, "segments": segs, "pvi": pvi})
    parab = guideway_from_dict(
        {"start": start, "segments": segs, "pvi": pvi, "vertical_curve_kind": "parabolic"}
    )
    cc = [
        next(c for c in validate(g).checks if c.name == "curvature_continuity")
        for g in (smooth, parab)
    ]
    assert cc[0].passed
    assert not cc[1].passed
    # parabolic: z'' = Δg / L, a jump in k_y = z'' cos³β, largest where the grade is 0
    # (4 % up to the PVI, level after it)
    expected = 0.04 / 60.0
    assert math.isclose(cc[1].value, expected, rel_tol=1e-9)


def test_grade_kink_fails_tangent_continuity():
    g = guideway_from_dict(
        {
            "start": {"position_m": [0.0, 0.0, 0.0]},
            "segments": [{"kind": "straight", "length_m": 200.0}],
            "pvi": [{"station_m": 100.0, "elevation_m": 3.0}],
        }
    )
    check = next(c for c in validate(g).checks if c.name == "tangent_continuity")
    assert not check.passed
    # 3 % up to the PVI, level after the last PVI: the tangent turns by atan(0.03)
    assert math.isclose(check.value, math.atan(0.03), rel_tol=1e-9)


def test_design_limits_match_closed_forms(guideway):
    """On the thesis circle at 12 m/s: tilt atan(v²κ/g), no lateral force, zero jerk."""
    g = guideway("circle_100m")
    from atn_viz.geometry.criteria import Criteria

    report = validate(g, Criteria(design_speed_mps=12.0, max_tilt_deg=5.0))
    checks = {c.name: c for c in report.checks}
    tilt = math.degrees(math.atan(144 * 0.01 / 9.8))
    assert math.isclose(checks["tilt"].value, tilt, rel_tol=1e-12)
    assert not checks["tilt"].passed  # 8.36° > 5°
    # clamped at 5°, the passenger feels |f_y cos q + f_z sin q| with f_y = v²κ, f_z = g
    q = math.radians(5.0)
    lateral = abs(1.44 * math.cos(q) - 9.8 * math.sin(q))
    assert math.isclose(checks["lateral_accel"].value, lateral, rel_tol=1e-12)
    assert checks["lateral_jerk"].value == 0.0 and checks["roll_rate"].value < 1e-12


def test_spiral_lateral_jerk_is_v3_over_R_Ls(guideway):
    """A clothoid at constant speed: lateral jerk v³ dκ/ds (docs/geometry.md)."""
    g = guideway("s_curve")
    report = validate(g)
    jerk = next(c for c in report.checks if c.name == "lateral_jerk")
    assert math.isclose(jerk.value, 10.0**3 / (80.0 * 40.0), rel_tol=1e-3)  # grade shortens ds


def test_missing_design_speed_skips_limits(guideway, capsys):
    assert main(["validate", str(GUIDEWAYS / "circle_100m.toml")]) == 0
    out = capsys.readouterr().out
    skipped = len(DESIGN_CHECKS) + len(ROLL_CHECKS)
    assert sum(line.split()[1:2] == ["skip"] for line in out.splitlines()) == skipped


def test_human_table_and_exit_code_for_failures(tmp_path, capsys):
    path = tmp_path / "tight.toml"
    path.write_text("""
[start]
position_m = [0.0, 0.0, 0.0]
[[segments]]
kind = "spiral"
length_m = 10.0
end_curvature_1pm = 0.05
[criteria]
design_speed_mps = 15.0
""")
    assert main(["validate", str(path)]) == 1
    out = capsys.readouterr().out
    assert "FAILED" in out and "lateral_jerk" in out and "roll_rate" in out


def test_validate_json_is_strict_json(tmp_path, capsys):
    main(["validate", str(GUIDEWAYS / "euler_spiral.toml"), "--json"])
    report = json.loads(capsys.readouterr().out)
    assert report["guideway"] == "Thesis Euler spiral, A = 2.5e-5"
    assert math.isclose(report["length_m"], 1000.0, rel_tol=1e-15)
    assert report["frenet"]["undefined_at_s_m"] == [[0.0, 0.0]]
    assert set(report["checks"][0]) >= {"name", "passed", "value", "limit", "at_s_m"}


def test_validation_samples_every_quarter_metre(guideway):
    from atn_viz.geometry.validation import sample_stations

    g = guideway("s_curve")
    s = sample_stations(g)
    assert np.max(np.diff(s)) <= 0.25 + 1e-12
    assert all(np.min(np.abs(s - j)) == 0.0 for j in g.joints_s_m)
    assert load_guideway(GUIDEWAYS / "s_curve.toml").length_m == g.length_m


def test_pvi_and_bank_rows_at_both_ends_are_accepted():
    """Design tools export a PVI at the start and one at the end; both are the profile's ends."""
    inner = [{"station_m": 80.0, "elevation_m": 3.0, "curve_m": 40.0}]
    plain = guideway_from_dict(_layout(pvi=inner))  # level after the last PVI
    ends = guideway_from_dict(
        _layout(
            pvi=[
                {"station_m": 0.0, "elevation_m": 0.0},
                *inner,
                {"station_m": 160.0, "elevation_m": 3.0},
            ],
            bank=[
                {"station_m": 0.0, "bank_deg": 0.0},
                {"station_m": 160.0, "bank_deg": 2.0},
            ],
        )
    )
    s = np.linspace(0.0, plain.length_m, 301)
    assert ends.length_m == pytest.approx(plain.length_m, abs=1e-12)
    assert np.max(np.abs(ends.evaluate(s).position_m - plain.evaluate(s).position_m)) < 1e-12
    assert math.degrees(ends.evaluate([ends.length_m]).R[0][1, 2]) != 0.0  # banked at the end
    # an end PVI sets the final grade; rounded stations (a design tool's) snap to the ends
    rising = guideway_from_dict(_layout(pvi=[*inner, {"station_m": 160.0004, "elevation_m": 5.0}]))
    assert rising.evaluate([rising.length_m]).position_m[0, 2] == pytest.approx(5.0, abs=1e-9)
