"""A guideway's site (``[site]``, ``[columns]``): terrain, zones, the cabin's envelope and
the column specification, read by :mod:`atn_viz.io.site_file` (docs/site.md)."""

from __future__ import annotations

from dataclasses import dataclass

from atn_viz.site.columns import ColumnSpec
from atn_viz.site.envelope import Cabin
from atn_viz.site.terrain import Terrain
from atn_viz.site.zones import Zone


@dataclass(frozen=True)
class Site:
    """Where a guideway stands.

    Parameters
    ----------
    terrain : Terrain
        Sampled at local x, y.
    zones : tuple of Zone
        In local x, y.
    crs : str or None
        The site's coordinate reference system (as ``[site] crs`` names it).
    origin_m : (float, float)
        ``(E, N)`` of the guideway's local origin in ``crs``.
    cabin : Cabin
    ground_clearance_m : float
        The envelope's least height above the terrain anywhere.
    columns : ColumnSpec
    files : tuple of str
        The files it was read from (terrain, zones).
    """

    terrain: Terrain
    zones: tuple[Zone, ...]
    crs: str | None
    origin_m: tuple[float, float]
    cabin: Cabin
    ground_clearance_m: float
    columns: ColumnSpec
    files: tuple[str, ...] = ()
