"""Make the demo loop's site: a small GeoTIFF of the ground and a GeoJSON of two roads and a
building, in ETRS89 / UTM 32N around a made-up origin (docs/site.md, "The demo site").

Run from anywhere: ``python guideways/site/make_demo_site.py`` writes
``demo_terrain.tif`` and ``demo_zones.geojson`` beside this script; the same bytes each
time (the terrain is a formula, the zones are literals).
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


def _box(x0: float, y0: float, x1: float, y1: float) -> list[list[list[float]]]:
    e0, n0 = ORIGIN_M
    ring = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
    return [[[e0 + x, n0 + y] for x, y in ring]]


def zones() -> dict:
    """Two roads across the loop and a hall beside its south side (site coordinates)."""

    def feature(name: str, kind: str, ring: list, **more: float) -> dict:
        return {
            "type": "Feature",
            "properties": {"name": name, "kind": kind, **more},
            "geometry": {"type": "Polygon", "coordinates": ring},
        }

    return {
        "type": "FeatureCollection",
        "features": [
            feature("Ring Road", "road", _box(-250.0, 262.0, 850.0, 274.0)),
            feature("Station Street", "road", _box(394.0, 300.0, 406.0, 650.0)),
            feature("Depot Hall", "building", _box(180.0, -2.0, 260.0, 40.0), height_m=12.0),
        ],
    }


def main() -> None:
    x = np.arange(X_RANGE_M[0], X_RANGE_M[1] + PIXEL_M / 2, PIXEL_M)
    y = np.arange(Y_RANGE_M[1], Y_RANGE_M[0] - PIXEL_M / 2, -PIXEL_M)  # north row first
    z = ground_m(x[None, :], y[:, None])
    e0, n0 = ORIGIN_M
    raster = Raster(z, e0 + float(x[0]), n0 + float(y[0]), PIXEL_M, -PIXEL_M, None)
    write_geotiff(HERE / "demo_terrain.tif", raster, CRS)
    text = json.dumps(zones(), indent=1) + "\n"
    (HERE / "demo_zones.geojson").write_text(text)


if __name__ == "__main__":
    main()
