"""IFC 4.3 and LandXML 1.2: buildingSMART's reference points, round trips, IfcOpenShell as a
witness, the chains that write smooth vertical curves and bank ramps, stationing, alignment
choice and bad files (docs/interchange.md)."""

from __future__ import annotations

import itertools
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atn_viz.cli import main
from atn_viz.geometry.guideway import Guideway
from atn_viz.geometry.vertical import Vertex, VerticalProfile, smooth_as_parabolic
from atn_viz.io.alignment import CHAIN_BANK_RAD, CHAIN_Z_M, centreline_gap_m, document_of
from atn_viz.io.guideway_file import guideway_from_dict, load_guideway
from atn_viz.io.ifc import read_ifc, representation_gap, representation_points, write_ifc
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
        # the chains' parabolas are ~1 m long: 64 samples a metre find the worst to < 0.1 %
        measured = centreline_gap_m(g, load_guideway(out), samples_per_m=64.0)
        assert said and max(said) == pytest.approx(measured, rel=5e-3), notes  # 3 digits
        assert max(said) <= CHAIN_Z_M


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
        # and against the guideway written, its smooth vertical curves and all
        gap = representation_gap(out, g.name, g)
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


# --- the chains: a smooth vertical curve as parabolic ones, a bank ramp as linear cant ramps

#: the issue's example: a 40 m smooth curve into a 3 m rise (0 to 5 % grade), which one
#: parabolic curve of the same length missed by 0.0625 m
HILL = """
name = "hill"
[start]
position_m = [0.0, 0.0, 0.0]
[[segments]]
kind = "straight"
length_m = 120.0
[[pvi]]
station_m = 60.0
elevation_m = 0.0
curve_m = 40.0
[[pvi]]
station_m = 120.0
elevation_m = 3.0
"""


def _said(notes: list[str], what: str) -> float:
    [note] = [n for n in notes if what in n]
    return float(note.split("up to ")[1].split()[0].rstrip("°"))


def test_a_smooth_curve_is_parabolic_curves_within_1e5_m(tmp_path):
    """Checked three ways: IfcOpenShell's own evaluation of the exported IfcGradientCurve,
    the IFC vertical layout's own numbers, and the LandXML read back."""
    import ifcopenshell
    import ifcopenshell.api.alignment as al

    source = tmp_path / "hill.toml"
    source.write_text(HILL)
    g = load_guideway(source)
    u = np.linspace(0.0, 120.0, 48001)  # every 2.5 mm: the parabolas are 0.95 m long
    z = g.layout.profile.evaluate(u, order=0)[0]
    ifc, xml = tmp_path / "hill.ifc", tmp_path / "hill.xml"
    said = _said(convert(source, ifc), "smooth vertical curve")
    assert _said(convert(source, xml), "smooth vertical curve") == said
    assert 1e-6 < said <= 0.5 * CHAIN_Z_M  # laid out to half the limit (CHAIN_SHARE)

    points, three_d = representation_points(ifc, "hill", u)
    assert three_d
    witness = np.abs(points[:, 2] - z).max()
    assert witness <= CHAIN_Z_M and witness == pytest.approx(said, rel=5e-3)
    assert np.abs(points[:, :2] - np.stack([u, 0 * u], axis=1)).max() < 1e-12

    # the layout: PARABOLICARCs between the grade lines, each starting at the elevation and
    # grade the one before it ends with
    f = ifcopenshell.open(str(ifc))
    rows = [
        s.DesignParameters
        for s in al.get_layout_segments(al.get_vertical_layout(f.by_type("IfcAlignment")[0]))
    ][:-1]  # the closing zero-length segment
    kinds = [p.PredefinedType for p in rows]
    assert kinds[0] == kinds[-1] == "CONSTANTGRADIENT" and set(kinds[1:-1]) == {"PARABOLICARC"}
    assert len(kinds) - 2 == 42  # the bound asks for 21 pieces of two parabolas each
    for p, q in itertools.pairwise(rows):
        end = p.StartHeight + 0.5 * (p.StartGradient + p.EndGradient) * p.HorizontalLength
        assert q.StartDistAlong == pytest.approx(p.StartDistAlong + p.HorizontalLength, abs=1e-12)
        assert q.StartHeight == pytest.approx(end, abs=1e-12)
        assert q.StartGradient == pytest.approx(p.EndGradient, abs=1e-14)
    assert rows[-1].StartHeight + 0.05 * rows[-1].HorizontalLength == pytest.approx(3.0)

    back = load_guideway(xml).layout.profile
    assert np.abs(back.evaluate(u, order=0)[0] - z).max() == pytest.approx(said, rel=5e-3)
    a, b = back.evaluate(back.joints_m, "left", 1), back.evaluate(back.joints_m, "right", 1)
    assert np.abs(a[0] - b[0]).max() < 1e-12 and np.abs(a[1] - b[1]).max() < 1e-12


@settings(max_examples=60, deadline=None)
@given(
    length=st.floats(1.0, 600.0),
    grade_in=st.floats(-0.3, 0.3),
    grade_out=st.floats(-0.3, 0.3),
)
def test_the_parabolic_chain_keeps_its_bound(length, grade_in, grade_out):
    """Any smooth curve: elevation within the tolerance, elevation and grade continuous
    at every joint, the same elevation and grade where the chain ends."""
    tolerance = 1e-5
    pvi = Vertex(1000.0, 50.0, length, "pvi")
    ends = [
        Vertex(0.0, 50.0 - 1000.0 * grade_in, name="start"),
        Vertex(2000.0, 50.0 + 1000.0 * grade_out, name="end"),
    ]
    smooth = VerticalProfile([ends[0], pvi, ends[1]], "smooth")
    chain = smooth_as_parabolic(pvi, grade_in, grade_out, tolerance)
    written = VerticalProfile([ends[0], *chain, ends[1]], "parabolic")
    u = np.linspace(1000.0 - 0.5 * length, 1000.0 + 0.5 * length, 64 * len(chain) + 1)
    gap = np.abs(smooth.evaluate(u, order=0)[0] - written.evaluate(u, order=0)[0]).max()
    assert gap <= tolerance
    joints = written.joints_m
    a, b = written.evaluate(joints, "left", 1), written.evaluate(joints, "right", 1)
    assert np.abs(a[0] - b[0]).max() < 1e-9 and np.abs(a[1] - b[1]).max() < 1e-9
    ua = np.array([1000.0 + 0.5 * length])
    for k in (0, 1):
        assert written.evaluate(ua, order=1)[k][0] == pytest.approx(
            smooth.evaluate(ua, order=1)[k][0], abs=1e-9
        )


def test_the_parabolic_chain_keeps_its_parabolas_readable():
    """No parabola shorter than the shortest curve a file may hold (limits.MIN_LENGTH_M):
    a curve too short to cut stays one parabolic curve."""
    pvi = Vertex(10.0, 0.0, 0.0015, "pvi")
    [one] = smooth_as_parabolic(pvi, 0.0, 0.5, 1e-5, min_length_m=1e-3)
    assert (one.curve_m, one.kind) == (0.0015, "parabolic")
    chain = smooth_as_parabolic(replace(pvi, curve_m=0.0042), 0.0, 0.5, 1e-12, 1e-3)
    assert len(chain) == 4 and min(v.curve_m for v in chain) >= 1e-3


#: bank ramps of every shape, two abutting, one too small to need a chain
BANKED = """
name = "banked"
[start]
position_m = [100.0, 200.0, 10.0]
heading_deg = 20.0
[[segments]]
kind = "straight"
length_m = 320.0
[[bank]]
station_m = 20.0
bank_deg = 0.0
[[bank]]
station_m = 80.0
bank_deg = 6.0
[[bank]]
station_m = 150.0
bank_deg = -3.0
[[bank]]
station_m = 170.0
bank_deg = -3.0
[[bank]]
station_m = 200.0
bank_deg = 4.0
shape = "bloss"
[[bank]]
station_m = 240.0
bank_deg = 0.0
shape = "helmert"
[[bank]]
station_m = 260.0
bank_deg = 0.5
shape = "sine"
[[bank]]
station_m = 300.0
bank_deg = 12.0
shape = "linear"
"""


def _ifc_bank_rad(path: Path, u: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Bank from the file's cant layout as IFC 4.3 defines it, written out here: each
    segment's rail heights follow its type's formula, ``φ = asin((left − right) / d)``."""
    import ifcopenshell
    import ifcopenshell.api.alignment as al

    formulas = {
        "CONSTANTCANT": lambda x: 0.0 * x,
        "LINEARTRANSITION": lambda x: x,
        "BLOSSCURVE": lambda x: x * x * (3.0 - 2.0 * x),
        "COSINECURVE": lambda x: 0.5 * (1.0 - np.cos(np.pi * x)),
        "SINECURVE": lambda x: x - np.sin(2.0 * np.pi * x) / (2.0 * np.pi),
        "HELMERTCURVE": lambda x: np.where(x < 0.5, 2.0 * x * x, 1.0 - 2.0 * (1.0 - x) ** 2),
    }
    f = ifcopenshell.open(str(path))
    cant = al.get_cant_layout(f.by_type("IfcAlignment")[0])
    d = cant.RailHeadDistance
    out = np.full_like(u, np.nan)
    kinds = []
    for seg in al.get_layout_segments(cant):
        p = seg.DesignParameters
        if p.HorizontalLength == 0:
            continue
        kinds.append(p.PredefinedType)
        x = (u - p.StartDistAlong) / p.HorizontalLength
        on = (x >= 0) & (x <= 1)
        start = p.StartCantLeft - p.StartCantRight
        end = start if p.EndCantLeft is None else p.EndCantLeft - p.EndCantRight
        out[on] = np.arcsin((start + (end - start) * formulas[p.PredefinedType](x[on])) / d)
    assert not np.isnan(out).any()
    return out, kinds


def _bank_rad(g: Guideway, u: np.ndarray) -> np.ndarray:
    return g.layout.bank.evaluate(u).d[0]  # type: ignore[union-attr]


def test_bank_ramps_are_cant_within_1e4_degrees(tmp_path):
    """IFC: the cant layout evaluated here by IFC 4.3's own formulas; LandXML: read back."""
    source = tmp_path / "banked.toml"
    source.write_text(BANKED)
    g = load_guideway(source)
    u = np.linspace(0.0, 320.0, 320001)  # every mm: the linear cant ramps are ~0.4 m long
    phi = _bank_rad(g, u)
    ifc, xml = tmp_path / "banked.ifc", tmp_path / "banked.xml"
    said = math.radians(_said(convert(source, ifc), "bank written as cant"))
    theirs, kinds = _ifc_bank_rad(ifc, u)
    # the note gives the worse of the two readings of a linear cant ramp: linear in cant
    # (IFC's and LandXML's definition) and linear in angle (how atn-viz reads it back)
    in_cant = np.abs(theirs - phi).max()
    note = [n for n in convert(source, xml) if "bank" in n]
    in_angle = np.abs(_bank_rad(load_guideway(xml), u) - phi).max()
    assert max(in_cant, in_angle) <= CHAIN_BANK_RAD
    assert max(in_cant, in_angle) == pytest.approx(said, rel=5e-3)
    assert said > 0.5 * CHAIN_BANK_RAD  # the chains are as long as they need be, no longer
    # the half-degree sine ramp is one sine cant ramp; the rest are chains of linear ones
    assert kinds.count("SINECURVE") == 1 and kinds.count("LINEARTRANSITION") > 300
    assert not {"COSINECURVE", "BLOSSCURVE", "HELMERTCURVE"} & set(kinds)
    assert "5 ramp(s) as" in note[0] and "1 ramp(s) as one cant ramp" in note[0], note


@pytest.mark.parametrize("suffix", [".ifc", ".xml"])
def test_a_round_trip_keeps_the_geometry(suffix, tmp_path):
    """.toml → .ifc/.xml → .toml: centreline within 1e-5 m at every 6 cm, bank within
    1e-4°, whatever was written as chains."""
    (tmp_path / "hill.toml").write_text(HILL)
    (tmp_path / "banked.toml").write_text(BANKED)
    paths = [tmp_path / "hill.toml", tmp_path / "banked.toml"]
    paths += [GUIDEWAYS / f"{n}.toml" for n in ("demo_loop", "banked_hills", "s_curve")]
    for path in paths:
        g = load_guideway(path)
        out, toml = tmp_path / (path.stem + suffix), tmp_path / (path.stem + suffix + ".toml")
        convert(path, out)
        convert(out, toml)
        back = load_guideway(toml)
        gap = centreline_gap_m(g, back, samples_per_m=16.0)
        assert gap <= CHAIN_Z_M, (path.name, gap)
        u = np.linspace(0.0, g.layout.horizontal_length_m, 20001)
        assert np.abs(_bank_rad(back, u) - _bank_rad(g, u)).max() <= CHAIN_BANK_RAD, path.name


def test_direct_entity_creation_writes_what_create_entity_writes():
    """ifc._create (the cant's and the layouts' segments, without create_entity's undo
    bookkeeping) makes the same entities, attribute for attribute, None left unset; it
    refuses a name the class does not have, and records undo steps when a transaction is
    open, as create_entity does."""
    import ifcopenshell.api.project

    import atn_viz.io.ifc as ifc

    f = ifcopenshell.api.project.create_file(version=ifc.SCHEMA)
    cases = [
        (
            "IfcAlignmentCantSegment",
            {
                "StartDistAlong": 12.5,
                "HorizontalLength": 3.25,
                "StartCantLeft": 0.1,
                "EndCantLeft": None,
                "StartCantRight": -0.1,
                "EndCantRight": None,
                "PredefinedType": "CONSTANTCANT",
            },
        ),
        ("IfcAlignmentSegment", {"GlobalId": "0" * 22, "DesignParameters": None}),
    ]
    point = f.createIfcCartesianPoint((1.0, 2.0))
    cases.append(
        (
            "IfcAlignmentHorizontalSegment",
            {
                "StartPoint": point,
                "StartDirection": 0.5,
                "SegmentLength": 9.0,
                "StartRadiusOfCurvature": 0.0,
                "EndRadiusOfCurvature": -250.0,
                "PredefinedType": "CLOTHOID",
            },
        )
    )
    for ifc_class, attributes in cases:
        ours, theirs = (
            ifc._create(f, ifc_class, **attributes),
            f.create_entity(ifc_class, **attributes),
        )
        assert ours.is_a() == theirs.is_a() == ifc_class
        assert list(ours) == list(theirs), ifc_class
        assert ours.to_string().split("=", 1)[1] == theirs.to_string().split("=", 1)[1]
    with pytest.raises(ValueError, match="no attribute"):
        ifc._create(f, "IfcAlignmentSegment", Nonsense=1.0)
    f.begin_transaction()
    made = ifc._create(
        f,
        "IfcAlignmentCantSegment",
        StartDistAlong=1.0,
        HorizontalLength=2.0,
        StartCantLeft=0.0,
        StartCantRight=0.0,
        PredefinedType="CONSTANTCANT",
    )
    f.end_transaction()
    count = len(f.by_type("IfcAlignmentCantSegment"))
    f.undo()
    assert len(f.by_type("IfcAlignmentCantSegment")) == count - 1, made


def test_batched_global_ids_are_what_ifcopenshell_makes():
    """ifc._guids (the segments' GlobalIds, made at once) gives IFC GlobalIds as
    ifcopenshell.guid.new does: 22 characters of IFC's alphabet, each the compression of a
    random version-4 RFC 4122 UUID (compress(expand(g)) == g), all different."""
    import string
    import uuid

    import ifcopenshell.guid

    import atn_viz.io.ifc as ifc

    alphabet = set(string.digits + string.ascii_letters + "_$")
    made = ifc._guids(20000)
    assert len(made) == len(set(made)) == 20000
    for g in made:
        assert len(g) == 22 and set(g) <= alphabet and g[0] in "0123", g
        u = uuid.UUID(ifcopenshell.guid.expand(g))
        assert (u.version, u.variant) == (4, uuid.RFC_4122), g
        assert ifcopenshell.guid.compress(u.hex) == g
    assert ifc._guids(0) == []


def test_global_ids_without_ifcopenshells_private_alphabet(monkeypatch):
    """A release without guid._TRANS_STD_TO_IFC (a private name the batch reads): the ids
    come from its public guid.new, one at a time, still valid and all different."""
    import types
    import uuid

    import ifcopenshell
    import ifcopenshell.guid

    import atn_viz.io.ifc as ifc

    public = types.SimpleNamespace(new=ifcopenshell.guid.new)  # the module without the name
    monkeypatch.setattr(ifcopenshell, "guid", public)
    made = ifc._guids(50)
    monkeypatch.undo()
    assert len(set(made)) == 50
    for g in made:
        assert uuid.UUID(ifcopenshell.guid.expand(g)).version == 4
        assert ifcopenshell.guid.compress(ifcopenshell.guid.expand(g)) == g


def test_one_ramp_gaps_are_each_ramps_own_bit_for_bit():
    """alignment._one_ramp_gaps_rad (ramps in blocks, φ inside a ramp from its two rows)
    gives, for ramps of every shape, exactly what the bank's own evaluation of each ramp
    alone gives: max |asin(sin φa + (sin φb − sin φa) g(x)) − φ(u)| at 401 stations."""
    import atn_viz.io.alignment as alignment
    from atn_viz.geometry.bank import BankProfile
    from atn_viz.geometry.transitions import SHAPES, shape_jet

    rng = np.random.default_rng(7)
    n = 300
    stations = np.cumsum(rng.uniform(0.5, 200.0, n)) + 1.0e4
    bank_rad = np.where(rng.random(n) < 0.25, 0.0, rng.uniform(-0.6, 0.6, n))
    shapes = [SHAPES[k] for k in rng.integers(0, len(SHAPES), n)]
    bank = BankProfile(stations.tolist(), bank_rad.tolist(), shapes)
    ramps = np.flatnonzero(bank.bank[1:] != bank.bank[:-1]) + 1
    assert len(ramps) > alignment._GAP_BLOCK  # more than one block
    assert {shapes[i] for i in ramps} == set(SHAPES)
    expected = []
    for i in ramps:
        a, b = bank.stations[i - 1], bank.stations[i]
        u = np.linspace(a, b, alignment._NOTE_SAMPLES)
        phi = bank.evaluate(u, order=0).d[0]
        g = shape_jet(shapes[i], (u - a) / (b - a), 0)[0]
        sa, sb = math.sin(phi[0]), math.sin(phi[-1])
        expected.append(np.max(np.abs(np.arcsin(sa + (sb - sa) * g) - phi)))
    assert np.array_equal(alignment._one_ramp_gaps_rad(bank, ramps), np.array(expected))
