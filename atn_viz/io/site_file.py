"""Reading a guideway file's ``[site]``, ``[columns]`` and ``[[column]]`` tables into a
:class:`~atn_viz.site.model.Site` (docs/site.md): terrain, CRS, zones, cabin and columns.

Every key is checked; a terrain that misses the route names the first station it misses.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.io.fields import Fields
from atn_viz.site.columns import BEAM_KINDS, ColumnSpec
from atn_viz.site.envelope import Cabin
from atn_viz.site.model import Site
from atn_viz.site.terrain import ConstantTerrain, GridTerrain, Terrain, TinTerrain, shifted

if TYPE_CHECKING:
    from atn_viz.geometry.guideway import Guideway
    from atn_viz.site.terrain import ToSource

SITE_KEYS = ("site", "columns", "column")
RASTER_SUFFIXES = (".tif", ".tiff")


def has_site(top: Fields) -> bool:
    return any(top.has(k) for k in SITE_KEYS)


def read_site(
    top: Fields,
    guideway: Guideway,
    base_dir: Path,
    allowed_files: frozenset[Path] | None = None,
) -> Site:
    """The site of a guideway document (its ``[site]``, ``[columns]``, ``[[column]]``).

    Raises
    ------
    InputError
        One line naming the file and the key.
    """
    site, rows = read_site_tables(top, base_dir, allowed_files)
    if rows:
        stations = _column_stations(rows, guideway)
        site = replace(site, columns=replace(site.columns, stations_m=stations))
    return site


def read_site_tables(
    top: Fields, base_dir: Path, allowed_files: frozenset[Path] | None = None
) -> tuple[Site, list[Fields]]:
    """``[site]`` and ``[columns]`` of a guideway or a network document, and its
    ``[[column]]`` rows left to the caller to read (a guideway gives them by station, a
    network by link and position, docs/site.md).

    Raises
    ------
    InputError
        One line naming the file and the key.
    """
    table = top.take_table("site")
    columns_table = top.take_table("columns")
    column_rows = top.take_tables("column")
    if table is None:
        what = "[columns]" if columns_table is not None else "[[column]]"
        raise top.error("site", f"{what} needs a [site] (terrain_m = 0 for level ground at z = 0)")
    origin = table.take_vector("origin_m", 2, (0.0, 0.0), bound=limits.MAX_COORDINATE_M)
    origin_m = (float(origin[0]), float(origin[1]))
    crs = table.take_str("crs") if table.has("crs") else None
    files: list[str] = []
    terrain = _terrain(table, origin_m, crs, base_dir, allowed_files, files)
    zones: list[Any] = []
    if table.has("zones"):
        from atn_viz.io.geojson import read_zones

        path = _file(table, "zones", base_dir, allowed_files)
        zones = cached(path, ("zones", origin_m), lambda: read_zones(path, origin_m))
        files.append(str(path))
    ground_clearance = table.take_float("ground_clearance_m", 2.5, nonnegative=True, maximum=1000.0)
    cabin = _cabin(table.take_table("cabin"))
    table.done()
    spec = _columns(columns_table)
    site = Site(terrain, tuple(zones), crs, origin_m, cabin, ground_clearance, spec, tuple(files))
    return site, column_rows


def _file(f: Fields, key: str, base_dir: Path, allowed_files: frozenset[Path] | None) -> Path:
    name = f.take_str(key)
    path = base_dir / name
    if allowed_files is not None:
        parts = Path(name).parts
        if Path(name).is_absolute() or ".." in parts or path.resolve() not in allowed_files:
            raise f.error(key, "an uploaded guideway may name only files uploaded with it")
    if not path.is_file():
        raise f.error(key, f"file not found: {path}")
    return path


def _transformer(
    table: Fields,
    source_crs: str | None,
    crs: str | None,
    label: str,
    origin_m: tuple[float, float],
) -> ToSource | None:
    """Site CRS → the raster's CRS, when both are known and differ (pyproj; whether they
    differ is asked of rasterio first, which has them already: pyproj takes 0.1 s to import)."""
    if source_crs is None or crs is None:
        return None
    from rasterio.crs import CRS as RasterCRS
    from rasterio.errors import CRSError as RasterCRSError

    try:
        if RasterCRS.from_user_input(crs) == RasterCRS.from_wkt(source_crs):
            return None
    except RasterCRSError:
        pass  # pyproj decides, and names what is wrong
    from pyproj import CRS, Transformer
    from pyproj.exceptions import CRSError, ProjError

    try:
        site_crs = CRS.from_user_input(crs)
    except CRSError:
        raise table.error(
            "crs", f"not a coordinate reference system pyproj knows: {crs[:60]!r}"
        ) from None
    try:
        file_crs = CRS.from_user_input(source_crs)
    except CRSError:
        raise table.error("terrain", f"{label}: its CRS is not one pyproj knows") from None
    if site_crs.equals(file_crs, ignore_axis_order=True):
        return None
    try:
        t = Transformer.from_crs(site_crs, file_crs, always_xy=True)
    except ProjError as exc:
        raise table.error("crs", f"cannot transform to {label}'s CRS ({str(exc)[:80]})") from None

    def transform(e: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y = t.transform(e, n)
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)

    # a transformation that gives no finite point for the site's origin cannot be used
    probe = transform(np.array([origin_m[0]]), np.array([origin_m[1]]))
    if not np.isfinite(probe).all():
        raise table.error("crs", f"cannot transform {crs[:60]!r} to {label}'s CRS")
    return transform


def _terrain(
    table: Fields,
    origin_m: tuple[float, float],
    crs: str | None,
    base_dir: Path,
    allowed_files: frozenset[Path] | None,
    files: list[str],
) -> Terrain:
    if table.has("terrain") == table.has("terrain_m"):
        raise table.error(
            None, "give exactly one of terrain (a GeoTIFF or LandXML file) or terrain_m"
        )
    if table.has("terrain_m"):
        z = table.take_float(
            "terrain_m", minimum=-limits.MAX_COORDINATE_M, maximum=limits.MAX_COORDINATE_M
        )
        return ConstantTerrain(z, f"terrain_m = {z:g}")
    path = _file(table, "terrain", base_dir, allowed_files)
    files.append(str(path))
    to_site = shifted(origin_m)
    suffix = path.suffix.lower()
    if suffix in RASTER_SUFFIXES:
        from atn_viz.io.geotiff import read_geotiff

        if table.has("surface"):
            raise table.error("surface", "names a LandXML surface; the terrain is a GeoTIFF")

        def grid() -> GridTerrain:
            try:
                raster = read_geotiff(path, table.path("terrain"))
            except InputError as exc:
                raise exc.located(table.source) from None
            t = _transformer(table, raster.crs_wkt, crs, f"GeoTIFF {path.name}", origin_m)
            return GridTerrain(
                raster.z_m,
                raster.e0_m,
                raster.n0_m,
                raster.dx_m,
                raster.dy_m,
                to_site if t is None else _then(to_site, t),
                f"GeoTIFF {path.name}",
            )

        return cached(path, ("raster", origin_m, crs), grid)
    if suffix == ".xml":
        from atn_viz.io.landxml import read_surface

        name = table.take_str("surface") if table.has("surface") else None

        def read() -> TinTerrain:
            tin = TinTerrain(
                *read_surface(path, name, table.path("terrain")),
                to_site,
                f"LandXML surface {path.name}",
            )
            try:  # matplotlib's triangle finder refuses overlapping or repeated faces
                tin.elevation_m(np.zeros(1), np.zeros(1))
            except (RuntimeError, ValueError) as exc:
                raise InputError(
                    f"not a usable TIN ({str(exc)[:80]}: faces overlap or repeat)",
                    str(path),
                    table.path("terrain"),
                ) from None
            return tin

        return cached(path, ("surface", name, origin_m), read)
    raise table.error(
        "terrain", f"expected a GeoTIFF (.tif) or LandXML (.xml) file, got {path.name[:60]!r}"
    )


def _then(first: ToSource, second: ToSource) -> ToSource:
    def both(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return second(*first(x, y))

    return both


def _cabin(table: Fields | None) -> Cabin:
    if table is None:
        return Cabin()
    d = Cabin()
    values = {name: table.take_float(name, getattr(d, name)) for name in d.__dataclass_fields__}
    table.done()
    try:
        return Cabin(**values)
    except InputError as exc:
        raise exc.located(table.source, table.prefix) from None


def _columns(table: Fields | None) -> ColumnSpec:
    d = ColumnSpec()
    values: dict[str, Any] = {}
    if table is not None:
        for name in ("max_span_m", "min_span_m", "beam_depth_m", "footprint_m", "max_height_m"):
            values[name] = table.take_float(name, getattr(d, name), positive=True, maximum=1e4)
        values["stiffness_Nm2"] = table.take_float("stiffness_Nm2", d.stiffness_Nm2, positive=True)
        values["mass_kg_per_m"] = table.take_float(
            "mass_kg_per_m", d.mass_kg_per_m, nonnegative=True
        )
        values["beam"] = table.take_str("beam", d.beam, BEAM_KINDS)
        table.done()
    try:
        return ColumnSpec(**values)
    except InputError as exc:
        raise exc.located(table.source if table else None, "columns") from None


def _column_stations(rows: list[Fields], guideway: Guideway) -> tuple[float, ...]:
    """``[[column]] station_m`` of a guideway, as it counts stations, ascending."""
    lo = guideway.start_station_m
    hi = float(guideway.station_m(np.array([guideway.length_m]))[0])
    stations: list[float] = []
    for row in rows:
        st = row.take_float("station_m", minimum=lo - 1e-6, maximum=hi + 1e-6)
        row.done()
        if stations and st <= stations[-1]:
            raise row.error(
                "station_m", f"must come after the previous column ({stations[-1]:g} m)"
            )
        stations.append(st)
    return tuple(stations)


#: terrains and zones read, by file (resolved path, modification time, size) and what
#: else shaped them: the editor rebuilds the guideway on every drag of a point
_READ: dict[tuple[Any, ...], Any] = {}
_READ_KEEP = 8


def cached(path: Path, extra: tuple[Any, ...], read: Any) -> Any:
    """``read()``, or what it gave for the same unchanged file and ``extra`` before."""
    st = path.stat()
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size, *extra)
    if key not in _READ:
        while len(_READ) >= _READ_KEEP:
            del _READ[next(iter(_READ))]
        _READ[key] = read()
    return _READ[key]
