"""GeoTIFF elevation models read with rasterio: one band of elevations on a north-up grid.

The grid, its pixel-centre coordinates and its CRS are returned as plain arrays and text;
:class:`atn_viz.site.terrain.GridTerrain` samples them (docs/site.md, "Terrain").
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.io.fields import file_problem

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Raster:
    """One band of elevations, metres; ``NaN`` where the file has no data.

    Pixel ``[i, j]``'s centre is at ``(e0_m + j dx_m, n0_m + i dy_m)`` in the raster's CRS
    (``dy_m < 0`` for the usual north-up file).
    """

    z_m: Array  # shape (rows, cols)
    e0_m: float
    n0_m: float
    dx_m: float
    dy_m: float
    crs_wkt: str | None


def read_geotiff(path: Path, key: str = "terrain") -> Raster:
    """The first band of the GeoTIFF at ``path``.

    Raises
    ------
    InputError
        One line naming ``path`` (and ``key``, the file key that named it): unreadable,
        rotated or sheared, larger than :data:`~atn_viz.limits.MAX_RASTER_CELLS`, no data.
    """
    import warnings

    import rasterio
    from rasterio.errors import NotGeoreferencedWarning, RasterioError

    source = str(path)
    problem = file_problem(path)
    if problem is not None:
        raise InputError(f"terrain file {problem}", source, key)
    try:
        with warnings.catch_warnings():
            # a raster without a geotransform is refused below, not warned about
            warnings.simplefilter("ignore", NotGeoreferencedWarning)
            ds = rasterio.open(path)
        with ds:
            if ds.transform.is_identity and ds.crs is None:
                raise InputError(
                    "the raster is not georeferenced (no geotransform): where is it?",
                    source,
                    key,
                )
            rows, cols = ds.height, ds.width
            if rows * cols > limits.MAX_RASTER_CELLS:
                raise InputError(
                    f"a {cols} × {rows} raster is beyond {limits.MAX_RASTER_CELLS:,} cells "
                    "(crop it to the route)",
                    source,
                    key,
                )
            if rows < 2 or cols < 2:
                raise InputError(f"a {cols} × {rows} raster: at least 2 × 2 pixels", source, key)
            t = ds.transform
            if t.b != 0.0 or t.d != 0.0:
                raise InputError(
                    "a rotated or sheared raster is not read (warp it north-up)", source, key
                )
            band = ds.read(1, masked=True)
            crs = ds.crs.to_wkt() if ds.crs else None
    except RasterioError as exc:
        raise InputError(f"not a readable raster ({str(exc)[:120]})", source, key) from None
    z = np.ma.filled(band.astype(np.float64), np.nan)
    if not np.isfinite(z).any():
        raise InputError("the raster holds no elevations (all nodata)", source, key)
    if np.nanmax(np.abs(z)) > limits.MAX_COORDINATE_M:
        raise InputError(f"elevations beyond ±{limits.MAX_COORDINATE_M:g} m", source, key)
    if not (t.a > 0 and t.e != 0 and np.isfinite([t.a, t.e, t.c, t.f]).all()):
        raise InputError(f"pixel size {t.a:g} × {t.e:g}: not a usable grid", source, key)
    return Raster(z, t.c + 0.5 * t.a, t.f + 0.5 * t.e, float(t.a), float(t.e), crs)


def write_geotiff(path: Path, raster: Raster, crs: str | None = None) -> None:
    """Write ``raster`` as a one-band float32 GeoTIFF (the shipped demo site's terrain)."""
    import rasterio
    from rasterio.transform import Affine

    rows, cols = raster.z_m.shape
    dx, dy = raster.dx_m, raster.dy_m
    transform = Affine(dx, 0.0, raster.e0_m - 0.5 * dx, 0.0, dy, raster.n0_m - 0.5 * dy)
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=rows,
        width=cols,
        count=1,
        dtype="float32",
        crs=crs or raster.crs_wkt,
        transform=transform,
        nodata=-9999.0,
        compress="deflate",
    ) as ds:
        ds.write(np.where(np.isfinite(raster.z_m), raster.z_m, -9999.0).astype(np.float32), 1)
