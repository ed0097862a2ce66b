"""Zones of a site: roads, rails, water, buildings and keep-out areas the guideway passes
over or beside, each with its clearance and whether a column may stand in it (docs/site.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from atn_viz.errors import InputError

#: each kind's defaults (docs/site.md, "Zones"): ``clearance_m`` is the height the cabin's
#: envelope keeps above the zone's ground (for a building: the plan distance it keeps from
#: the footprint), ``columns_allowed`` whether a column's footprint may touch it
KIND_DEFAULTS: dict[str, dict[str, Any]] = {
    "road": {"clearance_m": 5.5, "columns_allowed": False, "height_m": 0.0},
    "rail": {"clearance_m": 7.0, "columns_allowed": False, "height_m": 0.0},
    "water": {"clearance_m": 5.0, "columns_allowed": False, "height_m": 0.0},
    "building": {"clearance_m": 3.0, "columns_allowed": False, "height_m": 10.0},
    "keep_out": {"clearance_m": 2.5, "columns_allowed": False, "height_m": 0.0},
}
ZONE_KINDS = tuple(KIND_DEFAULTS)


@dataclass(frozen=True)
class Zone:
    """One polygon of a site, in the guideway's local x, y (metres).

    Parameters
    ----------
    kind : {"road", "rail", "water", "building", "keep_out"}
    polygon : shapely.Polygon or shapely.MultiPolygon
        Valid, in local coordinates.
    clearance_m : float
        Vertical clearance above the zone's ground, or a building's plan distance.
    height_m : float
        A building's height above its ground (drawn in the profile and the editor).
    columns_allowed : bool
    name : str
        The feature's ``name`` property, or ``"<kind> <index>"``.
    """

    kind: str
    polygon: Any
    clearance_m: float
    height_m: float
    columns_allowed: bool
    name: str

    def __post_init__(self) -> None:
        if self.kind not in KIND_DEFAULTS:
            raise InputError(f"expected one of {ZONE_KINDS}, got {self.kind!r}", key="kind")
        if not self.clearance_m >= 0.0:
            raise InputError(f"must be ≥ 0, got {self.clearance_m}", key="clearance_m")
        if not self.height_m >= 0.0:
            raise InputError(f"must be ≥ 0, got {self.height_m}", key="height_m")
