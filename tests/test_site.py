"""The site (docs/site.md): terrain sampling, the envelope's clearance in closed form, zone
crossings, buildings, column placement and every bad input as one line naming file and key."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.io.guideway_file import guideway_from_dict
from atn_viz.site.checks import check_site, site_of
from atn_viz.site.envelope import Cabin

#: clearances are sums and products of a few lengths and sines: exact to rounding
EXACT_M = 1e-9
#: a stretch's ends are stations of the 0.25 m grid: within one step of the true edge
GRID_M = 0.25

Z_M = 10.0
BEAM_M = 1.0
CABIN = {"width_m": 1.6, "length_m": 2.8, "depth_m": 2.6, "design_braking_mps2": 0.0}


def straight(site: dict, length_m: float = 100.0, columns: dict | None = None, **top) -> dict:
    doc = {
        "name": "straight",
        "start": {"position_m": [0.0, 0.0, Z_M], "heading_deg": 0.0},
        "segments": [{"kind": "straight", "length_m": length_m}],
        "criteria": {"design_speed_mps": 10.0},
        "site": {"cabin": dict(CABIN), **site},
        **top,
    }
    doc["columns"] = {"beam_depth_m": BEAM_M, **(columns or {})}
    return doc


def report(doc: dict, base: Path | None = None):
    g = guideway_from_dict(doc, source="g.toml", base_dir=base)
    site = site_of(g)
    assert site is not None
    return g, check_site(g, site)


def check(rep, name: str):
    (c,) = [c for c in rep.checks if c.name == name]
    return c


# -- the envelope in closed form ---------------------------------------------------------


def test_flat_site_clearance_is_beam_underside_less_cabin_depth_less_terrain():
    _, rep = report(straight({"terrain_m": 1.5}))
    c = check(rep, "ground_clearance")
    expected = (Z_M - BEAM_M) - CABIN["depth_m"] - 1.5
    assert c.passed and c.value == pytest.approx(expected, abs=EXACT_M)
    assert np.allclose(rep.clearance_m, expected, atol=EXACT_M)


def test_braking_swings_the_cabin_corner_down():
    """Fore-and-aft swing p = atan(b/g): the lowest corner is D cos p + (ℓ/2) sin p below."""
    doc = straight({"terrain_m": 0.0})
    doc["site"]["cabin"]["design_braking_mps2"] = 3.0
    _, rep = report(doc)
    p = math.atan2(3.0, 9.8)
    D = BEAM_M + CABIN["depth_m"]
    expected = Z_M - (D * math.cos(p) + 0.5 * CABIN["length_m"] * math.sin(p))
    assert check(rep, "ground_clearance").value == pytest.approx(expected, abs=EXACT_M)


@pytest.mark.parametrize("speed_mps", [4.0, 12.0])
def test_tilt_to_the_setpoint_on_a_circle(speed_mps):
    """On a level circle the cabin tilts from 0 to q = atan(v²/(R g)); its bottom corner's
    depth D cos q + (w/2) sin q is largest at atan(w/(2D)) when the range reaches it."""
    R = 60.0
    doc = {
        "name": "circle",
        "closed": True,
        "start": {"position_m": [0.0, 0.0, Z_M], "heading_deg": 0.0},
        "segments": [{"kind": "arc", "length_m": 2 * math.pi * R, "radius_m": R, "turn": "left"}],
        "criteria": {"design_speed_mps": speed_mps, "max_tilt_deg": 40.0},
        "site": {"cabin": dict(CABIN), "terrain_m": 0.0},
        "columns": {"beam_depth_m": BEAM_M},
    }
    _, rep = report(doc)
    q = math.atan(speed_mps**2 / (R * 9.8))
    D, h = BEAM_M + CABIN["depth_m"], 0.5 * CABIN["width_m"]
    q_peak = math.atan2(h, D)
    depth = math.hypot(D, h) if q >= q_peak else D * math.cos(q) + h * math.sin(q)
    assert q < q_peak if speed_mps == 4.0 else q > q_peak  # both branches are exercised
    assert check(rep, "ground_clearance").value == pytest.approx(Z_M - depth, abs=1e-9)


# -- terrain ------------------------------------------------------------------------------


def plane(e, n):
    return 3.0 + 0.01 * e - 0.02 * n


def write_plane_tif(path: Path, e0: float, n0: float, crs: str = "EPSG:25832") -> None:
    from atn_viz.io.geotiff import Raster, write_geotiff

    e = e0 + 2.0 * np.arange(120)
    n = n0 + 40.0 - 2.0 * np.arange(60)
    z = plane(e[None, :], n[:, None])
    write_geotiff(path, Raster(z, float(e[0]), float(n[0]), 2.0, -2.0, None), crs)


def test_geotiff_terrain_is_bilinear_and_placed_by_the_origin(tmp_path):
    """Bilinear interpolation is exact on a plane; local x, y are E − E0, N − N0."""
    origin = (500_000.0, 5_400_000.0)
    write_plane_tif(tmp_path / "t.tif", origin[0] - 10.0, origin[1] - 20.0)
    doc = straight({"terrain": "t.tif", "crs": "EPSG:25832", "origin_m": list(origin)})
    g, rep = report(doc, tmp_path)
    terrain = site_of(g).terrain  # type: ignore[union-attr]
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-5, 200, 1000), rng.uniform(-15, 15, 1000)
    got = terrain.elevation_m(x, y)
    assert np.allclose(got, plane(x + origin[0], y + origin[1]), atol=1e-4)  # float32 file
    assert np.isnan(terrain.elevation_m(np.array([400.0]), np.array([0.0])))[0]
    assert rep.columns[0].ground_m == pytest.approx(plane(*origin), abs=1e-4)


def test_geotiff_in_another_crs_is_reached_through_pyproj(tmp_path):
    """A raster in ETRS89 / UTM 33N under a site in UTM 32N: z is sampled where pyproj puts
    the point (the plane, in the raster's own coordinates, is exact under bilinear)."""
    from pyproj import Transformer

    origin = (800_000.0, 5_400_000.0)
    t = Transformer.from_crs("EPSG:25832", "EPSG:25833", always_xy=True)
    e33, n33 = t.transform(*origin)
    write_plane_tif(tmp_path / "t.tif", e33 - 60.0, n33 - 20.0, "EPSG:25833")
    doc = straight({"terrain": "t.tif", "crs": "EPSG:25832", "origin_m": list(origin)}, 50.0)
    g, _ = report(doc, tmp_path)
    x, y = np.array([0.0, 20.0, 45.0]), np.array([0.0, 5.0, -8.0])
    e, n = t.transform(x + origin[0], y + origin[1])
    got = site_of(g).terrain.elevation_m(x, y)  # type: ignore[union-attr]
    assert np.allclose(got, plane(np.asarray(e), np.asarray(n)), atol=1e-4)


def write_tin(path: Path) -> None:
    pts = [(-20.0, -20.0), (150.0, -20.0), (150.0, 20.0), (-20.0, 20.0), (60.0, 0.0)]
    lines = "".join(f'<P id="{i + 1}">{n} {e} {plane(e, n)}</P>' for i, (e, n) in enumerate(pts))
    faces = "".join(f"<F>{a} {b} 5</F>" for a, b in ((1, 2), (2, 3), (3, 4), (4, 1)))
    path.write_text(
        '<?xml version="1.0"?><LandXML xmlns="http://www.landxml.org/schema/LandXML-1.2" '
        'version="1.2"><Units><Metric linearUnit="meter"/></Units><Surfaces>'
        f'<Surface name="ground"><Definition surfType="TIN"><Pnts>{lines}</Pnts>'
        f"<Faces>{faces}</Faces></Definition></Surface></Surfaces></LandXML>"
    )


def test_landxml_tin_terrain_is_linear_on_its_triangles(tmp_path):
    write_tin(tmp_path / "s.xml")
    g, rep = report(straight({"terrain": "s.xml"}), tmp_path)
    x, y = np.linspace(0, 100, 7), np.linspace(-10, 10, 7)
    got = site_of(g).terrain.elevation_m(x, y)  # type: ignore[union-attr]
    assert np.allclose(got, plane(x, y), atol=1e-9)
    D = BEAM_M + CABIN["depth_m"]
    # the lowest corner is over ground raised by 0.02 × half the width at the far end
    assert check(rep, "ground_clearance").value == pytest.approx(
        Z_M - D - plane(100.0 + 1.4, -0.8), abs=1e-9
    )


def test_a_tin_whose_faces_overlap_is_one_line(tmp_path):
    write_tin(tmp_path / "s.xml")
    text = (tmp_path / "s.xml").read_text().replace("<F>1 2 5</F>", "<F>1 2 5</F><F>2 1 5</F>")
    (tmp_path / "s.xml").write_text(text)
    bad(straight({"terrain": "s.xml"}), tmp_path, r"s\.xml: site\.terrain: not a usable TIN")


def test_a_million_terrain_samples(tmp_path):
    write_plane_tif(tmp_path / "t.tif", -10.0, -20.0)
    g, _ = report(straight({"terrain": "t.tif"}), tmp_path)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0, 200, 10**6), rng.uniform(-15, 15, 10**6)
    z = site_of(g).terrain.elevation_m(x, y)  # type: ignore[union-attr]
    assert np.allclose(z, plane(x, y), atol=1e-4)


# -- zones --------------------------------------------------------------------------------


def write_zones(path: Path, *features: dict) -> None:
    path.write_text(json.dumps({"type": "FeatureCollection", "features": list(features)}))


def box(x0, y0, x1, y1, **props):
    ring = [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]
    return {
        "type": "Feature",
        "properties": props,
        "geometry": {"type": "Polygon", "coordinates": [ring]},
    }


def test_a_road_under_the_route_is_crossed_with_its_own_clearance(tmp_path):
    """A road 10 m wide across the route at x 40–50: the bottom corners (±1.4 m along) are
    over it from x 38.6 to 51.4; the clearance there is the flat site's."""
    write_zones(tmp_path / "z.geojson", box(40, -30, 50, 30, kind="road", name="Main St"))
    _, rep = report(straight({"terrain_m": 0.0, "zones": "z.geojson"}), tmp_path)
    (crossing,) = rep.crossings
    assert crossing.first_s_m == pytest.approx(38.6, abs=GRID_M)
    assert crossing.last_s_m == pytest.approx(51.4, abs=GRID_M)
    expected = Z_M - BEAM_M - CABIN["depth_m"]  # 6.4 m, above the road's 5.5 m
    c = check(rep, "zone_clearance")
    assert c.passed and c.value == pytest.approx(expected, abs=EXACT_M) and c.limit == 5.5
    # columns kept out of the road (footprint radius 0.6 m)
    xs = np.array([col.x_m for col in rep.columns])
    assert not np.any((xs > 40 - 0.6) & (xs < 50 + 0.6))


def test_a_zone_asking_more_fails_on_its_stretch(tmp_path):
    write_zones(tmp_path / "z.geojson", box(40, -30, 50, 30, kind="rail"))
    _, rep = report(straight({"terrain_m": 0.0, "zones": "z.geojson"}), tmp_path)
    c = check(rep, "zone_clearance")
    assert not c.passed and c.limit == 7.0
    ((a, b),) = c.stretches
    assert a == pytest.approx(38.6, abs=GRID_M) and b == pytest.approx(51.4, abs=GRID_M)
    assert "failing_stretches_s_m" in c.as_dict()


def test_building_clearance_is_the_plan_distance(tmp_path):
    """A building 3.5 m beside the line: the cabin's side (half width 0.8 m, no tilt on a
    straight) is 2.7 m from it, short of the 3 m default; too close from where the cabin's
    front corner comes within 3 m of the building's corner, √(3² − 2.7²) before it."""
    write_zones(tmp_path / "z.geojson", box(30, 3.5, 60, 20, kind="building", name="Hall"))
    _, rep = report(straight({"terrain_m": 0.0, "zones": "z.geojson"}), tmp_path)
    c = check(rep, "building_clearance")
    assert c.value == pytest.approx(3.5 - 0.8, abs=EXACT_M) and not c.passed
    ((a, b),) = c.stretches
    reach = math.sqrt(3.0**2 - 2.7**2)
    assert a == pytest.approx(30 - 1.4 - reach, abs=GRID_M)
    assert b == pytest.approx(60 + 1.4 + reach, abs=GRID_M)


# -- columns ------------------------------------------------------------------------------


def test_columns_at_even_spans_and_their_heights():
    _, rep = report(straight({"terrain_m": 2.0}, columns={"max_span_m": 30.0}))
    stations = [c.station_m for c in rep.columns]
    assert stations == pytest.approx([0.0, 25.0, 50.0, 75.0, 100.0], abs=1e-9)
    assert all(c.height_m == pytest.approx(Z_M - BEAM_M - 2.0) for c in rep.columns)
    assert check(rep, "span").passed and check(rep, "span").value == pytest.approx(25.0)


def test_columns_avoid_a_zone_with_the_fewest_spans(tmp_path):
    """Columns at most 30 m apart, none in x 20–45 (a road, with the 0.6 m footprint
    radius): still 4 spans, every one within the limits."""
    write_zones(tmp_path / "z.geojson", box(20, -30, 45, 30, kind="road"))
    _, rep = report(straight({"terrain_m": 0.0, "zones": "z.geojson"}), tmp_path)
    x = np.array([c.x_m for c in rep.columns])
    assert len(x) == 5 and not np.any((x > 19.4) & (x < 45.6))
    assert np.all(np.diff(x) <= 30.0 + 1e-9) and np.all(np.diff(x) >= 10.0 - 1e-9)
    assert check(rep, "column_zone").passed


def test_explicit_columns_are_checked():
    doc = straight({"terrain_m": 0.0}, columns={"max_span_m": 30.0, "max_height_m": 5.0})
    doc["column"] = [{"station_m": 0.0}, {"station_m": 40.0}, {"station_m": 100.0}]
    _, rep = report(doc)
    span, height = check(rep, "span"), check(rep, "column_height")
    assert not span.passed and span.value == pytest.approx(60.0)
    assert np.allclose(span.stretches, [(0.0, 40.0), (40.0, 100.0)])
    assert not height.passed and height.value == pytest.approx(Z_M - BEAM_M)


def test_explicit_column_in_a_road_fails_column_zone(tmp_path):
    write_zones(tmp_path / "z.geojson", box(40, -30, 50, 30, kind="road", name="Main St"))
    doc = straight({"terrain_m": 0.0, "zones": "z.geojson"})
    doc["column"] = [{"station_m": s} for s in (0.0, 25.0, 45.0, 75.0, 100.0)]
    _, rep = report(doc, tmp_path)
    c = check(rep, "column_zone")
    assert not c.passed and c.value == 1.0 and "Main St" in c.message


def test_no_placement_is_one_line():
    doc = straight(
        {"terrain_m": 0.0}, columns={"max_span_m": 12.0, "min_span_m": 11.0}, length_m=30.0
    )
    with pytest.raises(InputError, match=r"g\.toml: columns\.max_span_m: no columns at spans"):
        report(doc)


# -- bad input: one line naming the file and the key ---------------------------------------


def bad(doc: dict, base: Path | None, pattern: str) -> None:
    with pytest.raises(InputError, match=pattern) as info:
        guideway_from_dict(doc, source="g.toml", base_dir=base)
    assert "\n" not in str(info.value)


def test_terrain_that_misses_the_route_names_the_first_station(tmp_path):
    write_plane_tif(tmp_path / "t.tif", -10.0, -20.0)  # covers x −11 … 229
    with pytest.raises(
        InputError, match=r"g\.toml: site\.terrain: .*no ground at station 229\.25 m"
    ):
        report(straight({"terrain": "t.tif"}, 300.0), tmp_path)


def test_unreadable_raster(tmp_path):
    (tmp_path / "t.tif").write_text("not a raster")
    bad(straight({"terrain": "t.tif"}), tmp_path, r"t\.tif: site\.terrain: not a readable raster")


def test_a_raster_without_georeferencing(tmp_path, recwarn):
    import rasterio

    with rasterio.open(
        tmp_path / "t.tif", "w", driver="GTiff", height=4, width=4, count=1, dtype="float32"
    ) as ds:
        ds.write(np.zeros((4, 4), np.float32), 1)
    bad(
        straight({"terrain": "t.tif"}),
        tmp_path,
        r"t\.tif: site\.terrain: the raster is not georeferenced",
    )
    assert not [w for w in recwarn if "georeferenced" in str(w.message).lower()]  # no warning line


def test_raster_beyond_the_size_limit(tmp_path, monkeypatch):
    write_plane_tif(tmp_path / "t.tif", -10.0, -20.0)
    monkeypatch.setattr(limits, "MAX_RASTER_CELLS", 1000)
    bad(straight({"terrain": "t.tif"}), tmp_path, r"t\.tif: site\.terrain: a 120 × 60 raster")


def test_crs_that_cannot_be_used(tmp_path):
    write_plane_tif(tmp_path / "t.tif", -10.0, -20.0)
    bad(
        straight({"terrain": "t.tif", "crs": "EPSG:999999"}),
        tmp_path,
        r"g\.toml: site\.crs: not a coordinate",
    )


def test_invalid_polygon(tmp_path):
    bowtie = {
        "type": "Feature",
        "properties": {"kind": "road"},
        "geometry": {
            "type": "Polygon",
            "coordinates": [[[0, 0], [10, 10], [10, 0], [0, 10], [0, 0]]],
        },
    }
    write_zones(tmp_path / "z.geojson", box(0, 50, 1, 51, kind="water"), bowtie)
    bad(
        straight({"terrain_m": 0.0, "zones": "z.geojson"}),
        tmp_path,
        r"z\.geojson: features\[1\]\.geometry: not a valid polygon \(Self-intersection",
    )


def test_zone_kind_and_values(tmp_path):
    write_zones(tmp_path / "z.geojson", box(0, 50, 1, 51, kind="street"))
    bad(
        straight({"terrain_m": 0.0, "zones": "z.geojson"}),
        tmp_path,
        r"features\[0\]\.properties\.kind: expected one of road",
    )
    write_zones(tmp_path / "z.geojson", box(0, 50, 1, 51, kind="road", clearance_m=-1))
    bad(
        straight({"terrain_m": 0.0, "zones": "z.geojson"}),
        tmp_path,
        r"features\[0\]\.properties\.clearance_m",
    )


@pytest.mark.parametrize(
    ("site", "pattern"),
    [
        ({}, r"g\.toml: site: give exactly one of terrain"),
        ({"terrain_m": 0.0, "terain": "x"}, r"g\.toml: site\.terain: unknown key"),
        ({"terrain": "missing.tif"}, r"g\.toml: site\.terrain: file not found"),
        ({"terrain_m": 0.0, "cabin": {"width_m": 0.0}}, r"g\.toml: site\.cabin\.width_m"),
        ({"terrain_m": 0.0, "origin_m": [1.0]}, r"g\.toml: site\.origin_m: expected a list of 2"),
    ],
)
def test_bad_site_keys(tmp_path, site, pattern):
    doc = straight({})
    doc["site"] = site
    bad(doc, tmp_path, pattern)


def test_columns_without_a_site():
    doc = straight({"terrain_m": 0.0})
    del doc["site"]
    bad(doc, None, r"g\.toml: site: \[columns\] needs a \[site\]")


def test_bad_column_keys():
    doc = straight({"terrain_m": 0.0}, columns={"min_span_m": 40.0})
    bad(doc, None, r"g\.toml: columns\.min_span_m: min_span_m 40 must be")
    doc = straight({"terrain_m": 0.0}, columns={"beam": "box"})
    bad(doc, None, r"g\.toml: columns\.beam: expected one of")
    doc = straight({"terrain_m": 0.0})
    doc["column"] = [{"station_m": 50.0}, {"station_m": 20.0}]
    bad(doc, None, r"g\.toml: column\[1\]\.station_m: must come after")


def test_a_guideway_without_a_site_has_none():
    doc = straight({"terrain_m": 0.0})
    del doc["site"], doc["columns"]
    g = guideway_from_dict(doc, source="g.toml")
    assert g.site is None and Cabin().depth_m == 2.6


# -- the shipped demo site -------------------------------------------------------------------

DEMO_SITE = Path(__file__).resolve().parent.parent / "guideways" / "demo_site.toml"


def test_the_demo_site_passes_and_crosses_both_roads():
    from atn_viz.io.guideway_file import load_guideway

    g = load_guideway(DEMO_SITE)
    site = site_of(g)
    assert site is not None
    rep = check_site(g, site)
    assert all(c.passed for c in rep.checks), [c for c in rep.checks if not c.passed]
    crossed = sorted({site.zones[c.zone].name for c in rep.crossings})
    assert crossed == ["Ring Road", "Station Street"]
    assert len(rep.crossings) == 3  # the ring road twice, the street once
    assert check(rep, "building_clearance").value > 10.0  # the hall stands well clear


def test_the_demo_site_files_are_what_the_script_makes(tmp_path, monkeypatch):
    """guideways/site/make_demo_site.py remakes the shipped files byte for byte."""
    import importlib.util

    script = DEMO_SITE.parent / "site" / "make_demo_site.py"
    spec = importlib.util.spec_from_file_location("make_demo_site", script)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    (tmp_path / "site").mkdir()  # the network's file is written beside its site folder
    monkeypatch.setattr(module, "HERE", tmp_path / "site")
    module.main()
    for name in ("demo_terrain.tif", "demo_zones.geojson"):
        assert (tmp_path / "site" / name).read_bytes() == (script.parent / name).read_bytes()


def test_the_profile_sheet_draws_the_zones(tmp_path):
    import matplotlib.image

    from atn_viz.io.guideway_file import load_guideway
    from atn_viz.viz.profile_sheet import KIND_COLOURS, profile_sheet

    g = load_guideway(DEMO_SITE)
    site = site_of(g)
    assert site is not None
    path = profile_sheet(g, site, check_site(g, site), tmp_path / "sheet.png")
    image = matplotlib.image.imread(path)
    assert image.shape[:2] == (1210, 1540)
    assert KIND_COLOURS["building"] == "#d62728"
    r, g_, b = image[:, :, 0], image[:, :, 1], image[:, :, 2]
    reddish = (r > 0.75) & (g_ < 0.55) & (b < 0.55)  # the hall's fill over the terrain
    assert reddish.sum() > 2000


def test_ifc_has_the_columns_the_beam_and_the_map_conversion(tmp_path):
    """IfcColumn at each column (placed at x, y, ground; extruded to the underside), one
    IfcBeam placed along the IfcGradientCurve, IfcMapConversion to the site's CRS; the file
    is valid and its alignment reads back as before."""
    import ifcopenshell
    import ifcopenshell.validate

    from atn_viz.io.guideway_file import load_guideway
    from atn_viz.io.ifc import read_ifc, write_ifc

    g = load_guideway(DEMO_SITE)
    site = site_of(g)
    assert site is not None
    rep = check_site(g, site)
    out = tmp_path / "site.ifc"
    write_ifc(g, out)
    f = ifcopenshell.open(str(out))
    columns = f.by_type("IfcColumn")
    assert len(columns) == len(rep.columns)
    for ifc_column, c in zip(columns, rep.columns, strict=True):
        at = ifc_column.ObjectPlacement.RelativePlacement.Location.Coordinates
        assert at == pytest.approx((c.x_m, c.y_m, c.ground_m), abs=1e-9)
        (solid,) = ifc_column.Representation.Representations[0].Items
        assert solid.Depth == pytest.approx(c.height_m)
        assert solid.SweptArea.Radius == pytest.approx(0.5 * site.columns.footprint_m)
    (beam,) = f.by_type("IfcBeam")
    where = beam.ObjectPlacement.RelativePlacement.Location
    assert where.BasisCurve.is_a("IfcGradientCurve") and where.DistanceAlong.wrappedValue == 0.0
    (positions,) = f.by_type("IfcRelPositions")
    assert positions.RelatingPositioningElement.is_a("IfcAlignment")
    assert len(positions.RelatedProducts) == len(columns) + 1
    (conversion,) = f.by_type("IfcMapConversion")
    assert (conversion.Eastings, conversion.Northings) == site.origin_m
    assert conversion.TargetCRS.Name == "EPSG:25832"
    logger = ifcopenshell.validate.json_logger()
    ifcopenshell.validate.validate(f, logger)
    assert logger.statements == []
    ((data, _),) = read_ifc(out)
    assert data.name == g.name


# -- properties ----------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(
    roll=st.floats(-0.6, 0.6),
    pitch=st.floats(-0.15, 0.15),
    yaw=st.floats(-3.1, 3.1),
    q_lo=st.floats(-0.7, 0.7),
    width=st.floats(0.1, 2.0),
    depth=st.floats(0.2, 4.0),
    swing=st.floats(0.0, 0.6),
)
def test_the_lowest_point_is_the_lowest_over_the_tilt_range(
    roll, pitch, yaw, q_lo, width, depth, swing
):
    """The closed form's lowest point of ``base + cos q U + sin q V`` over [q_lo, q_hi]
    is never above a dense sampling of q, and within rounding of its best."""
    from atn_viz.site.envelope import _lowest

    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    _, Sy, Sz = (Rz @ Ry @ Rx).T  # rows Sx, Sy, Sz of the frame, world coordinates
    q_hi = q_lo + swing
    b, gamma = width / 2, -depth
    U, V = b * Sy + gamma * Sz, b * Sz - gamma * Sy
    low = _lowest(np.zeros((1, 3)), U[None], V[None], np.array([q_lo]), np.array([q_hi]))
    q = np.linspace(q_lo, q_hi, 4001)
    z = np.cos(q) * U[2] + np.sin(q) * V[2]
    assert low[0, 2] <= z.min() + 1e-12
    assert low[0, 2] >= z.min() - 0.5 * (swing / 4000) ** 2 * math.hypot(U[2], V[2]) - 1e-12


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(5.0, 40.0), min_size=1, max_size=6), st.booleans())
def test_reactions_balance_any_load(spans, closed):
    """Equilibrium: a unit load anywhere on the beam is carried by the columns in full."""
    from atn_viz.site.columns import ColumnSpec
    from atn_viz.site.loads import influence_lines

    ends = np.concatenate([[0.0], np.cumsum(spans)])
    columns = ends[:-1] if closed else ends
    if len(columns) < 2:
        return
    lines = influence_lines(
        columns,
        ColumnSpec(beam="continuous", min_span_m=1.0, max_span_m=50.0),
        float(ends[-1]) if closed else None,
        solver="three_moment",
    )
    x = np.linspace(0.0, float(ends[-1]), 97)
    assert np.allclose(lines.at(x).sum(axis=0), 1.0, atol=1e-9)


_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**30), 10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.floats(-1e9, 1e9), max_size=3),
    st.dictionaries(st.sampled_from(["width_m", "depth_m", "x"]), st.floats(-10, 10), max_size=2),
)
_SITE_KEYS = [
    "terrain",
    "terrain_m",
    "crs",
    "origin_m",
    "zones",
    "ground_clearance_m",
    "cabin",
    "surface",
    "x",
]
_COLUMN_KEYS = ["max_span_m", "min_span_m", "beam_depth_m", "footprint_m", "beam", "max_height_m"]


@settings(max_examples=80, deadline=None)
@given(
    site=st.dictionaries(st.sampled_from(_SITE_KEYS), _VALUES, max_size=4),
    columns=st.dictionaries(st.sampled_from(_COLUMN_KEYS), _VALUES, max_size=3),
    features=st.lists(
        st.fixed_dictionaries(
            {"kind": st.sampled_from(["road", "rail", "building", "x", ""]), "clearance_m": _VALUES}
        ),
        max_size=3,
    ),
)
def test_hostile_sites_are_input_errors_or_checks(tmp_path_factory, site, columns, features):
    """Anything in [site] and [columns] (and in a zone's properties) is either read and
    checked, or one InputError naming the file: never another exception."""
    tmp = tmp_path_factory.mktemp("hostile")
    write_zones(tmp / "z.geojson", *(box(40, -30, 50, 30, **f) for f in features))
    if site.get("zones") is not None:
        site["zones"] = "z.geojson"
    doc = straight({"terrain_m": 0.0, **site}, columns=columns)
    try:
        g = guideway_from_dict(doc, source="g.toml", base_dir=tmp)
        s = site_of(g)
        assert s is not None
        check_site(g, s, step_m=1.0)
    except InputError as exc:
        assert "\n" not in str(exc) and exc.source in ("g.toml", str(tmp / "z.geojson"))


def test_interchange_says_what_of_the_site_it_cannot_write(tmp_path):
    from atn_viz.io.interchange import convert

    ifc = convert(DEMO_SITE, tmp_path / "g.ifc")
    xml = convert(DEMO_SITE, tmp_path / "g.xml")
    assert any("terrain and zones are not written" in n for n in ifc)
    assert any("the site ([site], [columns]) is not written" in n for n in xml)
    plain = convert(DEMO_SITE.parent / "demo_loop.toml", tmp_path / "h.xml")
    assert not any("site" in n for n in plain)
