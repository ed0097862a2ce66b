"""GeoJSON zones (RFC 7946 feature collections of polygons) read into :class:`Zone` objects,
checked with shapely: each feature's ``kind``, its numbers and a valid polygon (docs/site.md).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.io.fields import read_input_text
from atn_viz.site.zones import KIND_DEFAULTS, ZONE_KINDS, Zone


def read_zones(path: Path, origin_m: tuple[float, float] = (0.0, 0.0)) -> list[Zone]:
    """The polygons of the GeoJSON file at ``path``, moved by ``−origin_m`` into the
    guideway's local x, y.

    Raises
    ------
    InputError
        One line naming the file and the feature's key (``features[3].properties.kind``).
    """
    import shapely
    from shapely.geometry import shape

    source = str(path)
    text = read_input_text(path, "GeoJSON file")
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, RecursionError, ValueError) as exc:
        raise InputError(f"not valid JSON ({str(exc)[:80]})", source) from None
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise InputError('expected a GeoJSON object with "type": "FeatureCollection"', source)
    features = doc.get("features")
    if not isinstance(features, list):
        raise InputError("expected a list of features", source, "features")
    if len(features) > limits.MAX_ZONES:
        raise InputError(
            f"{len(features)} features; at most {limits.MAX_ZONES}", source, "features"
        )
    zones = []
    for i, feature in enumerate(features):
        where = f"features[{i}]"
        if not isinstance(feature, dict) or feature.get("type") != "Feature":
            raise InputError('expected an object with "type": "Feature"', source, where)
        props = feature.get("properties")
        if not isinstance(props, dict):
            raise InputError("expected an object of properties", source, f"{where}.properties")
        geometry = feature.get("geometry")
        kind_of = geometry.get("type") if isinstance(geometry, dict) else None
        if kind_of not in ("Polygon", "MultiPolygon"):
            raise InputError(
                f"expected a Polygon or MultiPolygon, got {str(kind_of)[:40]}",
                source,
                f"{where}.geometry",
            )
        coords = geometry.get("coordinates")  # type: ignore[union-attr]
        _check_coordinates(coords, source, f"{where}.geometry.coordinates")
        try:
            polygon = shape(geometry)
        except (ValueError, TypeError, AttributeError, IndexError, shapely.errors.GEOSException):
            raise InputError(
                "not a polygon's rings of [E, N] positions", source, f"{where}.geometry"
            ) from None
        if not polygon.is_valid:
            reason = shapely.is_valid_reason(polygon)
            raise InputError(f"not a valid polygon ({reason[:80]})", source, f"{where}.geometry")
        if polygon.area <= 0.0:
            raise InputError("the polygon has no area", source, f"{where}.geometry")
        polygon = shapely.transform(polygon, lambda xy: xy - origin_m)
        zones.append(_zone(props, polygon, i, source, f"{where}.properties"))
    return zones


def _check_coordinates(value: Any, source: str, where: str, depth: int = 0) -> int:
    """Nested lists of finite numbers within the coordinate limit; returns the vertex count."""
    if depth > 4 or not isinstance(value, list):
        raise InputError("expected nested lists of positions", source, where)
    if value and not isinstance(value[0], list):  # a position [E, N] or [E, N, Z]
        if len(value) not in (2, 3) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in value
        ):
            raise InputError("a position is [E, N] numbers", source, where)
        if not all(math.isfinite(v) and abs(v) <= limits.MAX_COORDINATE_M for v in value):
            raise InputError(f"a position beyond ±{limits.MAX_COORDINATE_M:g} m", source, where)
        return 1
    count = sum(_check_coordinates(v, source, where, depth + 1) for v in value)
    if count > limits.MAX_ZONE_VERTICES:
        raise InputError(f"more than {limits.MAX_ZONE_VERTICES:,} vertices", source, where)
    return count


def _zone(props: dict[str, Any], polygon: Any, index: int, source: str, where: str) -> Zone:
    kind = props.get("kind")
    if kind not in KIND_DEFAULTS:
        options = ", ".join(ZONE_KINDS)
        raise InputError(
            f"expected one of {options}, got {str(kind)[:40]!r}", source, f"{where}.kind"
        )
    defaults = KIND_DEFAULTS[kind]
    values: dict[str, Any] = {}
    for key in ("clearance_m", "height_m"):
        v = props.get(key, defaults[key])
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= v <= 1000.0:
            raise InputError(
                f"expected a number from 0 to 1000, got {str(v)[:40]}", source, f"{where}.{key}"
            )
        values[key] = float(v)
    allowed = props.get("columns_allowed", defaults["columns_allowed"])
    if not isinstance(allowed, bool):
        raise InputError(
            f"expected true or false, got {str(allowed)[:40]}", source, f"{where}.columns_allowed"
        )
    name = props.get("name", f"{kind} {index}")
    if not isinstance(name, str):
        raise InputError("expected a string", source, f"{where}.name")
    return Zone(kind, polygon, values["clearance_m"], values["height_m"], allowed, name[:80])
