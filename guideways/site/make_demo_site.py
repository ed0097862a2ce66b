"""Make the demo sites: the demo loop's (a small GeoTIFF of the ground and a GeoJSON of two
roads and a building) and the demo network's (its ground with two roads and a brook in
cuttings, a depot and a keep-out area, and ``guideways/network_demo_site.toml``: the demo
network with them), in ETRS89 / UTM 32N around made-up origins (docs/site.md, "The demo
site", "Networks").

Run from anywhere: ``python guideways/site/make_demo_site.py`` writes
``demo_terrain.tif``, ``demo_zones.geojson``, ``network_terrain.tif`` and
``network_zones.geojson`` beside this script and ``network_demo_site.toml`` beside the
network it copies; the same bytes each time (the terrains are formulas, the zones literals).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from atn_viz.io.geotiff import Raster, write_geotiff

HERE = Path(__file__).resolve().parent
CRS = "EPSG:25832"
#: (E, N) of the demo loop's local origin (guideways/demo_site.toml's origin_m)
ORIGIN_M = (500_000.0, 5_400_000.0)
#: the raster: 5 m pixels over local x −250 … 850, y −200 … 650
PIXEL_M = 5.0
X_RANGE_M = (-250.0, 850.0)
Y_RANGE_M = (-200.0, 650.0)


def ground_m(x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """The ground at local x, y: a valley floor at −1 m rising to the north, with low hills."""
    return -1.0 + 8.0 * (y_m / 500.0) ** 2 + 0.8 * np.sin(x_m / 90.0) * np.cos(y_m / 70.0)


def _box(
    x0: float, y0: float, x1: float, y1: float, origin_m: tuple[float, float] = ORIGIN_M
) -> list[list[list[float]]]:
    e0, n0 = origin_m
    ring = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
    return [[[e0 + x, n0 + y] for x, y in ring]]


def feature(name: str, kind: str, ring: list, **more: float) -> dict:
    return {
        "type": "Feature",
        "properties": {"name": name, "kind": kind, **more},
        "geometry": {"type": "Polygon", "coordinates": ring},
    }


def zones() -> dict:
    """Two roads across the loop and a hall beside its south side (site coordinates)."""

    return {
        "type": "FeatureCollection",
        "features": [
            feature("Ring Road", "road", _box(-250.0, 262.0, 850.0, 274.0)),
            feature("Station Street", "road", _box(394.0, 300.0, 406.0, 650.0)),
            feature("Depot Hall", "building", _box(180.0, -2.0, 260.0, 40.0), height_m=12.0),
        ],
    }


def _write_raster(
    path: Path,
    ground: object,
    x_range_m: tuple[float, float],
    y_range_m: tuple[float, float],
    pixel_m: float,
    origin_m: tuple[float, float],
) -> None:
    x = np.arange(x_range_m[0], x_range_m[1] + pixel_m / 2, pixel_m)
    y = np.arange(y_range_m[1], y_range_m[0] - pixel_m / 2, -pixel_m)  # north row first
    z = ground(x[None, :], y[:, None])  # type: ignore[operator]
    e0, n0 = origin_m
    raster = Raster(z, e0 + float(x[0]), n0 + float(y[0]), pixel_m, -pixel_m, None)
    write_geotiff(path, raster, CRS)


# -- the demo network's site (guideways/network_demo.toml: level at 8 m, 6.6 km) -------------
NETWORK = HERE.parent / "network_demo.toml"
#: (E, N) of the demo network's local origin
NETWORK_ORIGIN_M = (501_000.0, 5_401_000.0)
NETWORK_PIXEL_M = 10.0
NETWORK_X_RANGE_M = (-250.0, 1050.0)
NETWORK_Y_RANGE_M = (-200.0, 1600.0)
#: the cuttings: (name, kind, centre line (x0, y0, x1, y1), half width, floor elevation, m)
CUTTINGS = (
    ("Ring Road", "road", (-250.0, 600.0, 1050.0, 600.0), 6.0, -2.0),
    ("Station Street", "road", (500.0, -200.0, 500.0, 300.0), 6.0, -2.0),
    ("Mill Brook", "water", (220.0, 1250.0, 470.0, 1600.0), 5.0, -1.5),
)
#: a cutting's banks: the ground falls to its floor within this of its centre line, m
CUTTING_REACH_M = 18.0


def network_ground_m(x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """The network's ground: a low plain (−0.4 … 1.4 m) with the roads and the brook in
    cuttings, their floors at −2 m and −1.5 m."""
    base = 0.3 + 0.7 * np.sin(x_m / 140.0) * np.cos(y_m / 170.0) + 0.4 * (y_m / 1400.0)
    for _, _, (x0, y0, x1, y1), _, floor in CUTTINGS:
        dx, dy = x1 - x0, y1 - y0
        t = np.clip(((x_m - x0) * dx + (y_m - y0) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        d = np.hypot(x_m - (x0 + t * dx), y_m - (y0 + t * dy))
        w = np.exp(-((d / CUTTING_REACH_M) ** 6))
        base = base - (base - floor) * w
    return base


def _band(x0: float, y0: float, x1: float, y1: float, half_m: float) -> list[list[list[float]]]:
    """A straight band ``half_m`` either side of a centre line (site coordinates)."""
    e0, n0 = NETWORK_ORIGIN_M
    length = float(np.hypot(x1 - x0, y1 - y0))
    nx, ny = -(y1 - y0) / length * half_m, (x1 - x0) / length * half_m
    ring = [(x0 + nx, y0 + ny), (x1 + nx, y1 + ny), (x1 - nx, y1 - ny), (x0 - nx, y0 - ny)]
    return [[[e0 + x, n0 + y] for x, y in [*ring, ring[0]]]]


def network_zones() -> dict:
    """The cuttings' roads and brook, a depot inside the loop's south side and a substation's
    keep-out area across the spur's second siding (site coordinates)."""
    o = NETWORK_ORIGIN_M
    return {
        "type": "FeatureCollection",
        "features": [
            *(feature(name, kind, _band(*line, half)) for name, kind, line, half, _ in CUTTINGS),
            feature("Depot", "building", _box(150.0, 20.0, 260.0, 60.0, o), height_m=8.0),
            feature("Substation", "keep_out", _box(855.0, 770.0, 892.0, 790.0, o)),
        ],
    }


NETWORK_SITE = """
[site]
terrain = "site/network_terrain.tif"
crs = "EPSG:25832"
origin_m = [501000.0, 5401000.0]
zones = "site/network_zones.geojson"
ground_clearance_m = 2.5

[site.cabin]
width_m = 1.6
length_m = 2.8
depth_m = 2.6
design_braking_mps2 = 2.5

[columns]
max_span_m = 30.0
min_span_m = 10.0
beam_depth_m = 1.0
footprint_m = 1.2
max_height_m = 30.0
beam = "continuous"
"""


def network_document() -> str:
    """guideways/network_demo.toml with the site under it."""
    lines = NETWORK.read_text().splitlines()
    body = "\n".join(line for line in lines if not line.startswith("#"))
    head = (
        "# The demo network (guideways/network_demo.toml, the same links, nodes and stations)\n"
        "# on its site: a plain with two roads and a brook in cuttings, a depot and a keep-out\n"
        '# area, made by guideways/site/make_demo_site.py (docs/site.md, "Networks"). The\n'
        "# columns are placed per link at spans of 10–30 m, one at every node.\n"
    )
    return (
        head
        + body.strip("\n").replace('name = "Network demo"', 'name = "Network demo on its site"', 1)
        + "\n"
        + NETWORK_SITE
    )


def main() -> None:
    _write_raster(HERE / "demo_terrain.tif", ground_m, X_RANGE_M, Y_RANGE_M, PIXEL_M, ORIGIN_M)
    text = json.dumps(zones(), indent=1) + "\n"
    (HERE / "demo_zones.geojson").write_text(text)
    _write_raster(
        HERE / "network_terrain.tif",
        network_ground_m,
        NETWORK_X_RANGE_M,
        NETWORK_Y_RANGE_M,
        NETWORK_PIXEL_M,
        NETWORK_ORIGIN_M,
    )
    text = json.dumps(network_zones(), indent=1) + "\n"
    (HERE / "network_zones.geojson").write_text(text)
    (HERE.parent / "network_demo_site.toml").write_text(network_document())


if __name__ == "__main__":
    main()
