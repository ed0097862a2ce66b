"""The ground under a guideway: a constant elevation, a raster grid (bilinear between pixel
centres) or a TIN (linear on each triangle), sampled at the guideway's local x, y.

Every terrain answers :meth:`elevation_m` for arrays of points, ``NaN`` where it has no
ground; docs/site.md ("Terrain") gives the formulas.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
#: maps local x, y (arrays) to the raster's or surface's own coordinates
ToSource = Callable[[Array, Array], tuple[Array, Array]]


class Terrain(Protocol):
    @property
    def label(self) -> str:
        """What it is, for messages ("GeoTIFF site.tif", "terrain_m = 3")."""
        ...

    def elevation_m(self, x_m: Array, y_m: Array) -> Array:
        """Ground elevation at local ``x_m, y_m`` (same shape), ``NaN`` outside."""
        ...


@dataclass(frozen=True)
class ConstantTerrain:
    """Level ground at ``z_m`` everywhere (``terrain_m``)."""

    z_m: float
    label: str = "terrain_m"

    def elevation_m(self, x_m: Array, y_m: Array) -> Array:
        return np.full(np.broadcast(np.asarray(x_m), np.asarray(y_m)).shape, float(self.z_m))


def shifted(origin_m: tuple[float, float]) -> ToSource:
    """Local x, y → site coordinates ``(origin_E + x, origin_N + y)``."""
    e0, n0 = origin_m

    def to_site(x: Array, y: Array) -> tuple[Array, Array]:
        return x + e0, y + n0

    return to_site


@dataclass(frozen=True)
class GridTerrain:
    """A raster's elevations, bilinear between pixel centres.

    Pixel ``[i, j]``'s centre is at ``(e0_m + j dx_m, n0_m + i dy_m)`` in the raster's own
    coordinates, reached from local x, y by ``to_source``. Within half a pixel beyond the
    outer centres the edge value holds; beyond that, and next to a nodata pixel, ``NaN``.
    """

    z_m: Array
    e0_m: float
    n0_m: float
    dx_m: float
    dy_m: float
    to_source: ToSource
    label: str = "raster"

    def elevation_m(self, x_m: Array, y_m: Array) -> Array:
        x, y = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
        shape = np.broadcast(x, y).shape
        e, n = self.to_source(np.broadcast_to(x, shape).ravel(), np.broadcast_to(y, shape).ravel())
        rows, cols = self.z_m.shape
        fj = (e - self.e0_m) / self.dx_m
        fi = (n - self.n0_m) / self.dy_m
        inside = (fj >= -0.5) & (fj <= cols - 0.5) & (fi >= -0.5) & (fi <= rows - 0.5)
        fj = np.clip(fj, 0.0, cols - 1.0)
        fi = np.clip(fi, 0.0, rows - 1.0)
        j0 = np.minimum(fj.astype(np.intp), cols - 2)
        i0 = np.minimum(fi.astype(np.intp), rows - 2)
        tj, ti = fj - j0, fi - i0
        flat = self.z_m.ravel()
        k = i0 * cols + j0
        z00, z01 = flat[k], flat[k + 1]
        z10, z11 = flat[k + cols], flat[k + cols + 1]
        top = z00 + tj * (z01 - z00)
        bottom = z10 + tj * (z11 - z10)
        z = top + ti * (bottom - top)
        z[~inside] = np.nan
        return z.reshape(shape)


@dataclass(frozen=True)
class TinTerrain:
    """A triangulated surface (LandXML ``<Surface>``), linear on each triangle.

    ``points_m`` are the vertices ``(E, N, Z)`` in the surface's coordinates, ``triangles``
    index them; points outside every triangle are ``NaN``.
    """

    points_m: Array  # shape (n, 3)
    triangles: NDArray[np.intp]  # shape (m, 3)
    to_source: ToSource
    label: str = "TIN"
    _interp: list[Any] = field(default_factory=list, repr=False, compare=False)

    def _interpolator(self) -> Any:
        if not self._interp:
            import matplotlib.tri as mtri

            p = self.points_m
            # about the first vertex: survey coordinates keep their digits in the finder
            self._interp.append(p[0, :2].copy())
            tri = mtri.Triangulation(p[:, 0] - p[0, 0], p[:, 1] - p[0, 1], self.triangles)
            self._interp.append(mtri.LinearTriInterpolator(tri, p[:, 2]))
        return self._interp

    def elevation_m(self, x_m: Array, y_m: Array) -> Array:
        x, y = np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float)
        shape = np.broadcast(x, y).shape
        e, n = self.to_source(np.broadcast_to(x, shape).ravel(), np.broadcast_to(y, shape).ravel())
        at, interp = self._interpolator()
        z = interp(e - at[0], n - at[1])
        return np.ma.filled(np.ma.asarray(z, dtype=float), np.nan).reshape(shape)
