"""IFC 4.3 and LandXML 1.2: buildingSMART's reference points, round trips, IfcOpenShell as a
witness, stationing, alignment choice and bad files (docs/interchange.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from atn_viz.cli import main
from atn_viz.io.alignment import centreline_gap_m, document_of
from atn_viz.io.guideway_file import guideway_from_dict, load_guideway
from atn_viz.io.ifc import read_ifc, representation_gap, write_ifc
from atn_viz.io.interchange import convert
from atn_viz.io.landxml import write_landxml

HERE = Path(__file__).parent
BSI = HERE / "data" / "bsi"
GUIDEWAYS = HERE.parent / "guideways"
BAD = HERE / "bad_inputs" / "interchange"
#: the reference set is checked to this (the Railway Room's own harness accepts 1 mm)
BSI_TOLERANCE_M = 1e-6
ROUND_TRIP_M = 1e-9
#: IfcOpenShell's evaluation of an exported file, a witness with µm errors of its own
WITNESS_M = 1e-5

BAD_EXPECT = {
    "bad_curvature_side.xml": "curvature must be cw or ccw",
    "bad_number.xml": "length: not a number",
    "bad_point.xml": "expected northing easting",
    "bad_rot.xml": "rot must be cw or ccw",
    "bad_unit.xml": "linearUnit 'furlong'",
    "billion_laughs.xml": "DTD or entities",
    "cant_gap.ifc": "CantSegment 3 (#76): does not join the segment before it: gap 0.5 m along",
    "cant_too_much.xml": "more than 45°",
    "duplicate_name.xml": "two alignments are named 'A1'",
    "empty.ifc": "empty",
    "empty.xml": "empty",
    "external_entity.xml": "DTD or entities",
    "gap.ifc": "does not join",
    "gap.xml": "gap 0.5 m",
    "huge_coordinate.xml": "beyond",
    "ifc2x3.ifc": "schema IFC2X3",
    "kink.xml": "kink 0.573°",
    "malformed.ifc": "no segments",
    "malformed.xml": "not well-formed XML",
    "missing_name.xml": "has no name",
    "nan_length.xml": "not a usable number",
    "negative_length.ifc": "out of range",
    "no_alignment.ifc": "no IfcAlignment",
    "no_alignments.xml": "no <Alignments>",
    "no_coordgeom.xml": "no horizontal geometry",
    "no_horizontal.ifc": "no horizontal layout",
    "no_schema.ifc": "no FILE_SCHEMA",
    "no_units.xml": "no <Units>",
    "not_landxml.xml": "not <LandXML>",
    "profile_ends_with_curve.xml": "ends with a <PVI>",
    "profile_short.xml": "the profile runs from 0 to 100",
    "tiny_radius.xml": "at least 1 m",
    "unknown_element.xml": "<IrregularLine> is not supported",
    "unknown_profile_element.xml": "<ProfSurf> is not supported",
    "unknown_spitype.xml": "spiType 'weinerBogen'",
    "unknown_type.ifc": "segment type CUBIC",
    "unnamed_alignment.ifc": "has no Name",
    "vertical_clothoid.ifc": "vertical segment type CLOTHOID",
    "viennese.ifc": "segment type VIENNESEBEND",
}


def _reference(path: Path) -> np.ndarray:
    return np.loadtxt(path.with_suffix(".txt"), skiprows=2)


@pytest.mark.parametrize(
    "path", sorted(BSI.glob("*/*.ifc")), ids=lambda p: f"{p.parent.name}/{p.stem}"
)
def test_bsi_reference_points(path):
    [(data, _)] = read_ifc(path)
    layout = guideway_from_dict(document_of(data), str(path)).layout
    ref = _reference(path)
    if path.parent.name == "horizontal":  # distance_along, x, y
        hp = layout.horizontal.evaluate(ref[:, 0])
        err = np.hypot(hp.x_m - ref[:, 1], hp.y_m - ref[:, 2])
    else:  # index, distance_along, 0, z
        err = np.abs(layout.profile.evaluate(ref[:, 1], order=0)[0] - ref[:, 3])
    assert err.max() <= BSI_TOLERANCE_M


def _exact_guideways(tmp_path: Path) -> list[Path]:
    """Shipped guideways the formats say exactly, and ones using every segment kind,
    parabolic and circular vertical curves, bank shapes and a start station."""
    out = [GUIDEWAYS / "euler_spiral.toml", GUIDEWAYS / "circle_100m.toml"]
    s_curve = (GUIDEWAYS / "s_curve.toml").read_text()
    for kind in ("clothoid", "bloss", "cosine", "sine", "helmert"):
        p = tmp_path / f"s_{kind}.toml"
        text = s_curve.replace("spiral_m = 40.0", f'spiral_m = 40.0\nspiral_kind = "{kind}"')
        p.write_text(
            text.replace(
                'frame = "vertical"', 'frame = "vertical"\nvertical_curve_kind = "parabolic"'
            )
        )
        out.append(p)
    p = tmp_path / "mixed.toml"
    p.write_text(
        """
name = "mixed"
start_station_m = 1200.0
[criteria]
design_speed_mps = 11.5
max_roll_rate_degps = 6.0
[start]
position_m = [5000.0, 6000.0, 20.0]
heading_deg = 130.0
[[segments]]
kind = "straight"
length_m = 40.0
[[segments]]
kind = "bloss"
length_m = 30.0
end_curvature_1pm = 0.01
[[segments]]
kind = "arc"
length_m = 25.0
radius_m = 100.0
turn = "left"
[[segments]]
kind = "helmert"
length_m = 30.0
start_curvature_1pm = 0.01
end_curvature_1pm = 0.002
[[segments]]
kind = "cosine"
length_m = 30.0
start_curvature_1pm = 0.002
[[segments]]
kind = "sine"
length_m = 30.0
end_curvature_1pm = -0.008
[[segments]]
kind = "spiral"
length_m = 20.0
start_curvature_1pm = -0.008
[[pvi]]
station_m = 1260.0
elevation_m = 22.0
curve_m = 30.0
kind = "circular"
[[pvi]]
station_m = 1320.0
elevation_m = 21.0
curve_m = 20.0
kind = "parabolic"
[[bank]]
station_m = 1240.0
bank_deg = 0.0
[[bank]]
station_m = 1270.0
bank_deg = 5.0
shape = "bloss"
"""
    )
    out.append(p)
    return out


@pytest.mark.parametrize("suffix", [".ifc", ".xml"])
def test_round_trips_are_exact_where_the_format_is(suffix, tmp_path):
    for path in _exact_guideways(tmp_path):
        g = load_guideway(path)
        out = tmp_path / (path.stem + suffix)
        notes = convert(path, out)
        back = load_guideway(out)
        assert centreline_gap_m(g, back) <= ROUND_TRIP_M, path.name
        assert back.start_station_m == pytest.approx(g.start_station_m, abs=1e-9)
        assert back.closed == g.closed and back.frame == g.frame
        assert back.criteria == g.criteria  # atn-viz's own property set / feature
        assert not [n for n in notes if "vertical curve" in n], notes
        toml = tmp_path / (path.stem + suffix + ".toml")
        convert(out, toml)
        assert centreline_gap_m(g, load_guideway(toml)) <= ROUND_TRIP_M


@pytest.mark.parametrize("suffix", [".ifc", ".xml"])
def test_printed_deviation_is_the_measured_one(suffix, tmp_path):
    for name in ("demo_loop", "banked_hills", "s_curve"):
        g = load_guideway(GUIDEWAYS / f"{name}.toml")
        out = tmp_path / f"{name}{suffix}"
        notes = convert(GUIDEWAYS / f"{name}.toml", out)
        said = [float(n.split("up to ")[1].split()[0]) for n in notes if "vertical curve" in n]
        measured = centreline_gap_m(g, load_guideway(out), samples_per_m=8.0)
        assert said and max(said) == pytest.approx(measured, rel=5e-3), notes  # 3 digits


def test_ifcopenshell_evaluates_exported_files_as_we_do(tmp_path):
    paths = [
        *_exact_guideways(tmp_path)[1:],
        *(GUIDEWAYS / f"{n}.toml" for n in ("demo_loop", "banked_hills", "s_curve")),
    ]
    for path in paths:
        g = load_guideway(path)
        out = tmp_path / (path.stem + ".ifc")
        write_ifc(g, out)
        back = load_guideway(out)
        gap = representation_gap(out, back.name, back)
        assert gap is not None and gap[0] <= WITNESS_M, (path.name, gap)


def _curve_segments(path: Path) -> list[tuple[str, str, np.ndarray, str, tuple]]:
    import ifcopenshell

    out = []
    f = ifcopenshell.open(str(path))
    for kind in ("IfcCompositeCurve", "IfcGradientCurve"):
        for curve in f.by_type(kind, include_subtypes=False):
            for s in curve.Segments:
                place = s.Placement
                at = [*place.Location.Coordinates, *(place.RefDirection.DirectionRatios or ())]
                parent = s.ParentCurve
                params = tuple(
                    round(v, 9) if isinstance(v, float) else v
                    for v in parent
                    if isinstance(v, (float, int, str))
                )
                length = float(s.SegmentLength.wrappedValue)
                out.append((kind, s.Transition, np.array([*at, length]), parent.is_a(), params))
    return out


CONTINUITY = ("DISCONTINUOUS", "CONTINUOUS", "CONTSAMEGRADIENT", "CONTSAMEGRADIENTSAMECURVATURE")


def test_the_one_pass_representation_is_ifcopenshells_own(tmp_path, monkeypatch):
    """The representation written in one pass equals what IfcOpenShell's
    ``create_representation`` makes segment by segment: the same curve segments, parent
    curves, placements and transition codes."""
    import ifcopenshell.api.alignment as al

    import atn_viz.io.ifc as ifc

    paths = [
        *_exact_guideways(tmp_path),
        *(GUIDEWAYS / f"{n}.toml" for n in ("demo_loop", "banked_hills", "s_curve")),
    ]
    for path in paths:
        g = load_guideway(path)
        ours, theirs = tmp_path / "ours.ifc", tmp_path / "theirs.ifc"
        write_ifc(g, ours)
        with monkeypatch.context() as m:
            m.setattr(ifc, "_represent", lambda f, a, _: al.create_representation(f, a))
            write_ifc(g, theirs)
        a, b = _curve_segments(ours), _curve_segments(theirs)
        assert len(a) == len(b) > 2, path.name
        for x, y in zip(a, b, strict=True):
            assert (x[0], x[3], x[4]) == (y[0], y[3], y[4]), (path.name, x, y)
            assert np.allclose(x[2], y[2], rtol=0, atol=1e-9), (path.name, x, y)
        # transition codes: ours say what the exact geometry written does at each joint
        written = load_guideway(ours).layout  # smooth vertical curves are parabolic there
        h, profile = written.horizontal, written.profile

        def plan_curvature(u: float, side: str, h=h) -> float:
            return h.evaluate(np.array([u]), side).curvature_1pm[0]

        def z_curvature(u: float, side: str, profile=profile) -> float:
            return profile.evaluate(np.array([u]), side, 2)[2][0]

        for kind, curvature in (
            ("IfcCompositeCurve", plan_curvature),
            ("IfcGradientCurve", z_curvature),
        ):
            rows = [(x, y) for x, y in zip(a, b, strict=True) if x[0] == kind]
            u = 0.0
            for i, (x, y) in enumerate(rows):
                if i == len(rows) - 1:
                    assert x[1] == y[1] == "DISCONTINUOUS"
                    continue
                # the joint: along the plan (a gradient segment starts at its distance along)
                u = u + abs(x[2][-1]) if kind == "IfcCompositeCurve" else rows[i + 1][0][2][0]
                # the closing zero-length segment is straight (and level)
                right = 0.0 if i == len(rows) - 2 else curvature(u + 1e-6, "right")
                same = np.isclose(right, curvature(u - 1e-6, "left"))
                assert x[1] == ("CONTSAMEGRADIENTSAMECURVATURE" if same else "CONTSAMEGRADIENT")
                # IfcOpenShell's own codes are never more continuous than ours; they are less
                # where its engine misreports a curvature (a clockwise circle's sign, a
                # polynomial spiral's end) or misplaces a Helmert curve's second half
                assert CONTINUITY.index(y[1]) <= CONTINUITY.index(x[1]), (path.name, x, y)


def test_ifcopenshell_is_the_one_off_on_the_thesis_euler_spiral(tmp_path):
    """Six turns of clothoid: IfcOpenShell's series drifts ~u³ (1.6 mm at 1 km) while our
    point agrees with an independent 4000-panel Gauss–Legendre integral."""
    g = load_guideway(GUIDEWAYS / "euler_spiral.toml")
    out = tmp_path / "e.ifc"
    write_ifc(g, out)
    gap, at = representation_gap(out, g.name, load_guideway(out))
    h = g.layout.horizontal
    seg = h.segments[0]
    x, w = np.polynomial.legendre.leggauss(20)
    edges = np.linspace(0.0, seg.length_m, 4001)
    a, b = edges[:-1, None], edges[1:, None]
    v = 0.5 * (b - a) * x + 0.5 * (a + b)
    th = 0.5 * seg.sharpness_1pm2 * v * v
    ref = (np.sum(0.5 * (b - a) * w * np.cos(th)), np.sum(0.5 * (b - a) * w * np.sin(th)))
    x_end, y_end, _, _ = h.end_state()
    assert math.hypot(x_end - ref[0], y_end - ref[1]) < 1e-9
    assert 1e-4 < gap < 1e-2 and at == pytest.approx(seg.length_m)


def test_station_column_and_start_station(tmp_path):
    path = _exact_guideways(tmp_path)[-1]
    g = load_guideway(path)
    out = tmp_path / "st.csv"
    assert main(["export", str(path), "--csv", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    station = table[:, header.index("station_m")]
    assert station[0] == pytest.approx(1200.0)
    assert station[-1] == pytest.approx(1200.0 + g.layout.horizontal_length_m)
    # the PVI at station 1260 sits 60 m along the plan
    assert g.layout.profile.vertices[1].station_m == pytest.approx(60.0)


def test_several_alignments_need_a_name(tmp_path, capsys):
    g = load_guideway(GUIDEWAYS / "s_curve.toml")
    text = tmp_path / "one.xml"
    write_landxml(g, text)
    body = text.read_text()
    start, end = body.index("<Alignment "), body.index("</Alignment>") + len("</Alignment>")
    second = body[start:end].replace('name="S-curve demo"', 'name="Spur"')
    two = tmp_path / "two.xml"
    two.write_text(body[:end] + second + body[end:])
    assert main(["validate", str(two)]) == 2
    err = capsys.readouterr().err
    assert "2 alignments" in err and "'S-curve demo', 'Spur'" in err
    assert main(["validate", str(two), "--alignment", "Spur"]) in (0, 1)
    assert main(["validate", str(two), "--alignment", "Nope"]) == 2
    assert "no alignment named 'Nope'" in capsys.readouterr().err


def test_us_survey_feet_and_northing_easting(tmp_path):
    """The same line and arc in metres and in US survey feet read alike."""
    ft = 1200.0 / 3937.0

    def doc(unit: str, k: float) -> str:
        n = lambda v: repr(v / k)  # noqa: E731
        return f"""<?xml version="1.0"?>
<LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2" version="1.2">
<Units><{"Imperial" if k != 1 else "Metric"} linearUnit="{unit}"/></Units>
<Alignments><Alignment name="A" staStart="{n(100.0)}"><CoordGeom>
<Line><Start>{n(1000.0)} {n(2000.0)}</Start><End>{n(1100.0)} {n(2000.0)}</End></Line>
<Curve rot="cw" radius="{n(50.0)}" length="{n(50.0 * math.pi / 2)}"><Start>{n(1100.0)} {n(2000.0)}</Start>
<Center>{n(1100.0)} {n(2050.0)}</Center><End>{n(1150.0)} {n(2050.0)}</End></Curve>
</CoordGeom><Profile><ProfAlign name="p"><PVI>{n(100.0)} {n(5.0)}</PVI>
<PVI>{n(100.0 + 100.0 + 25.0 * math.pi)} {n(5.0)}</PVI></ProfAlign></Profile></Alignment></Alignments></LandXML>
"""  # noqa: E501

    for unit, k in (("meter", 1.0), ("USSurveyFoot", ft)):
        p = tmp_path / f"{unit}.xml"
        p.write_text(doc(unit, k))
        g = load_guideway(p)
        h = g.layout.horizontal
        assert (h.x0[0], h.y0[0]) == pytest.approx((2000.0, 1000.0))  # easting, northing
        assert h.theta0[0] == pytest.approx(math.pi / 2)  # due north
        x, y, _, _ = h.end_state()
        assert (x, y) == pytest.approx((2050.0, 1150.0), abs=1e-9)
        assert g.start_station_m == pytest.approx(100.0)


def test_bad_files_are_at_least_30_and_all_listed():
    files = sorted(p.name for p in BAD.iterdir())
    assert len(files) >= 30
    assert files == sorted(BAD_EXPECT)


@pytest.mark.parametrize("name", sorted(BAD_EXPECT))
def test_bad_interchange_file_gives_one_line(name, capsys):
    code = main(["validate", str(BAD / name)])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("atn-viz: error: ")
    assert name in lines[0] and BAD_EXPECT[name] in lines[0], lines[0]


def test_convert_prints_each_inexact_thing(tmp_path, capsys):
    assert main(["convert", str(GUIDEWAYS / "banked_hills.toml"), str(tmp_path / "b.ifc")]) == 0
    out = capsys.readouterr().out.splitlines()
    inexact = [line for line in out if line.startswith("inexact: ")]
    assert any("smooth vertical curve" in line for line in inexact)
    assert any("bank written as cant" in line for line in inexact)
    assert out[-1].startswith(f"wrote {tmp_path / 'b.ifc'} ({len(inexact)} inexact")
    assert main(["convert", str(GUIDEWAYS / "s_curve.toml"), str(tmp_path / "x.dwg")]) == 2


def _io_imports(module: str) -> set[str]:
    """The ``atn_viz.io`` modules a module imports anywhere in it (function bodies too)."""
    import ast

    import atn_viz.io

    path = Path(atn_viz.io.__file__).parent / f"{module}.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("atn_viz.io."):
            found.add(node.module.rsplit(".", 1)[1])  # type: ignore[union-attr]
        elif isinstance(node, ast.Import):
            found |= {
                a.name.rsplit(".", 1)[1] for a in node.names if a.name.startswith("atn_viz.io.")
            }
    return found


def test_reading_and_writing_import_one_way():
    """guideway_file reads every format; interchange writes and converts on top of it."""
    assert "guideway_file" in _io_imports("interchange")
    for module in ("guideway_file", "alignment", "ifc", "landxml"):
        assert "interchange" not in _io_imports(module), module
    for module in ("alignment", "ifc", "landxml"):
        assert "guideway_file" not in _io_imports(module), module
