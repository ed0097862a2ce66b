"""LandXML 1.2 alignments: ``CoordGeom`` lines, curves and spirals, ``Profile`` and ``Cant``.

Parsed behind defusedxml (no DTD, no entities, no network), in Metric or Imperial units
(docs/interchange.md, "LandXML 1.2"). Points are written and read in LandXML's
northing-easting order.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from atn_viz import __version__, limits
from atn_viz.errors import InputError
from atn_viz.geometry.guideway import Guideway
from atn_viz.geometry.horizontal import HorizontalAlignment, Segment
from atn_viz.geometry.vertical import Vertex, VerticalProfile, circular_radius_m
from atn_viz.io.alignment import (
    CRITERIA_PREFIX,
    JOIN_GAP_M,
    AlignmentData,
    alignment_of,
    check_joins,
)
from atn_viz.io.fields import read_input_text
from atn_viz.io.output import write_text_atomically

NAMESPACE = "http://www.landxml.org/schema/LandXML-1.2"
#: metres per unit of ``linearUnit``
LINEAR_UNITS = {
    "meter": 1.0,
    "millimeter": 1e-3,
    "centimeter": 1e-2,
    "kilometer": 1e3,
    "foot": 0.3048,
    "USSurveyFoot": 1200.0 / 3937.0,
}
#: LandXML spiType and the segment kind it becomes
SPIRAL_TYPES = {
    "clothoid": "spiral",
    "bloss": "bloss",
    "cosine": "cosine",
    "sinusoid": "sine",
    "biquadratic": "helmert",
}
SPI_TYPE_OF_KIND = {v: k for k, v in SPIRAL_TYPES.items()}
#: a CantStation's transitionType (a spiType) and the bank ramp shape it becomes
CANT_SHAPES = {"clothoid": "linear", **{k: v for k, v in SPIRAL_TYPES.items() if k != "clothoid"}}
TRANSITION_OF_SHAPE = {v: k for k, v in CANT_SHAPES.items()}
#: the gauge written with cant: 1 m, so appliedCant is sin |φ|
GAUGE_M = 1.0


def _local(tag: Any) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _children(e: ET.Element, name: str) -> list[ET.Element]:
    return [c for c in e if _local(c.tag) == name]


def _child(e: ET.Element, name: str) -> ET.Element | None:
    found = _children(e, name)
    return found[0] if found else None


def parse_xml(path: Path) -> ET.Element:
    """The document's root, parsed without DTDs, entities or external references."""
    import defusedxml.ElementTree as DET
    from defusedxml import DefusedXmlException

    source = str(path)
    text = read_input_text(path, "LandXML file")
    if not text.strip():
        raise InputError("the file is empty", source)
    try:
        root = DET.fromstring(text, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise InputError(
            f"refused: the file declares a DTD or entities ({type(exc).__name__}); LandXML "
            "needs neither",
            source,
        ) from None
    except ET.ParseError as exc:
        raise InputError(f"not well-formed XML ({exc})", source) from None
    if _local(root.tag) != "LandXML":
        raise InputError(f"the root element is <{_local(root.tag)[:40]}>, not <LandXML>", source)
    return root


def _number(
    e: ET.Element, attr: str, source: str, where: str, default: float | None = None
) -> float:
    raw = e.get(attr)
    if raw is None:
        if default is not None:
            return default
        raise InputError(f"{attr} is missing", source, where)
    if raw.strip().upper() == "INF":
        return math.inf
    try:
        x = float(raw)
    except ValueError:
        raise InputError(f"{attr}: not a number: {raw.strip()[:40]!r}", source, where) from None
    if not math.isfinite(x) or abs(x) > limits.MAX_MAGNITUDE:
        raise InputError(f"{attr} = {raw.strip()[:40]} is not a usable number", source, where)
    return x


def _point(
    e: ET.Element | None, name: str, scale: float, source: str, where: str
) -> tuple[float, float]:
    """``(x, y)`` = (easting, northing) of a child like ``<Start>N E [Z]</Start>``."""
    p = _child(e, name) if e is not None else None
    if p is None or not (p.text or "").split():
        raise InputError(f"<{name}> is missing", source, where)
    parts = (p.text or "").split()
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise InputError(
            f"<{name}>: not numbers: {' '.join(parts)[:40]!r}", source, where
        ) from None
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise InputError(f"<{name}>: expected northing easting [elevation]", source, where)
    if max(abs(v) for v in values) * scale > limits.MAX_COORDINATE_M:
        raise InputError(f"<{name}> lies beyond ±{limits.MAX_COORDINATE_M:g} m", source, where)
    return values[1] * scale, values[0] * scale


def _station_text(e: ET.Element, scale: float, source: str, where: str) -> tuple[float, float]:
    parts = (e.text or "").split()
    try:
        sta, elev = (float(v) for v in parts)
    except ValueError:
        raise InputError(
            f"expected 'station elevation', got {' '.join(parts)[:40]!r}", source, where
        ) from None
    if not (math.isfinite(sta) and math.isfinite(elev)):
        raise InputError("not finite", source, where)
    return sta * scale, elev * scale


def _units(root: ET.Element, source: str) -> float:
    units = _child(root, "Units")
    unit = None
    if units is not None:
        metric = _child(units, "Metric")  # an element without children is falsy: no `or`
        unit = metric if metric is not None else _child(units, "Imperial")
    if unit is None:
        raise InputError(
            "no <Units><Metric> or <Imperial>: the lengths' unit is unknown", source, "Units"
        )
    name = unit.get("linearUnit", "")
    if name not in LINEAR_UNITS:
        raise InputError(
            f"linearUnit {name[:40]!r} is not one of {', '.join(LINEAR_UNITS)}", source, "Units"
        )
    return LINEAR_UNITS[name]


def read_landxml(path: Path) -> list[tuple[AlignmentData, list[str]]]:
    """Every ``Alignment`` of the file, with notes on what was read inexactly."""
    source = str(path)
    root = parse_xml(path)
    scale = _units(root, source)
    found = [a for group in _children(root, "Alignments") for a in _children(group, "Alignment")]
    if not found:
        raise InputError("no <Alignments><Alignment> in the file", source)
    out, names = [], set()
    for i, a in enumerate(found):
        name = a.get("name")
        if not name:
            raise InputError("an <Alignment> has no name", source, f"Alignment {i + 1}")
        if name in names:
            raise InputError(f"two alignments are named {name!r}", source, f"Alignment {name!r}")
        names.add(name)
        out.append(_read_alignment(a, name, scale, source))
    return out


def _read_alignment(
    a: ET.Element, name: str, scale: float, source: str
) -> tuple[AlignmentData, list[str]]:
    here = f"Alignment {name!r}"
    geom = _child(a, "CoordGeom")
    if geom is None or len(geom) == 0:
        raise InputError("has no horizontal geometry (<CoordGeom>)", source, here)
    segments: list[Segment] = []
    stated: list[tuple[float, float, float]] = []
    for i, e in enumerate(geom):
        kind = _local(e.tag)
        where = f"{here}: {kind} {i + 1}"
        if kind == "Line":
            x0, y0 = _point(e, "Start", scale, source, where)
            x1, y1 = _point(e, "End", scale, source, where)
            chord = math.hypot(x1 - x0, y1 - y0)
            L = _number(e, "length", source, where, chord / scale) * scale
            if abs(L - chord) > JOIN_GAP_M:
                raise InputError(
                    f"length {L:.6g} m but its ends are {chord:.6g} m apart", source, where
                )
            seg = Segment.straight(_length(L, source, where))
            heading = math.atan2(y1 - y0, x1 - x0)
        elif kind == "Curve":
            x0, y0 = _point(e, "Start", scale, source, where)
            cx, cy = _point(e, "Center", scale, source, where)
            sign = _rotation(e, source, where)
            R = _number(e, "radius", source, where, math.hypot(x0 - cx, y0 - cy) / scale) * scale
            if not R >= limits.MIN_RADIUS_M or math.isinf(R):
                raise InputError(
                    f"radius {R:g} m: at least {limits.MIN_RADIUS_M:g} m", source, where
                )
            if abs(math.hypot(x0 - cx, y0 - cy) - R) > JOIN_GAP_M:
                raise InputError("<Start> is not at radius from <Center>", source, where)
            L = _number(e, "length", source, where) * scale
            seg = Segment.arc(_length(L, source, where), sign / R)
            heading = math.atan2(y0 - cy, x0 - cx) + sign * 0.5 * math.pi
        elif kind == "Spiral":
            x0, y0 = _point(e, "Start", scale, source, where)
            px, py = _point(e, "PI", scale, source, where)
            spi = e.get("spiType", "clothoid")
            if spi not in SPIRAL_TYPES:
                raise InputError(
                    f"spiType {spi[:40]!r} is not supported "
                    f"(atn-viz reads {', '.join(SPIRAL_TYPES)})",
                    source,
                    where,
                )
            sign = _rotation(e, source, where)
            k0, k1 = (
                _curvature(_number(e, key, source, where, math.inf), scale, source, where) * sign
                for key in ("radiusStart", "radiusEnd")
            )
            L = _length(_number(e, "length", source, where) * scale, source, where)
            if k0 == k1:
                seg = Segment.straight(L) if k0 == 0 else Segment.arc(L, k0)
            else:
                seg = Segment(SPIRAL_TYPES[spi], L, k0, k1)
            heading = math.atan2(py - y0, px - x0)
        else:
            raise InputError(
                f"<{kind[:40]}> is not supported in CoordGeom (atn-viz reads Line, Curve, Spiral)",
                source,
                where,
            )
        segments.append(seg)
        stated.append((x0, y0, heading))
    sta_start = _number(a, "staStart", source, here, 0.0) * scale
    data = AlignmentData(name, stated[0][:2], stated[0][2], segments, start_station_m=sta_start)
    check_joins(name, data, stated, source, "element")
    _check_end(geom, data, scale, source, here)
    notes: list[str] = []
    data.vertices = _read_profile(a, data, scale, source, here, notes)
    cant = _child(a, "Cant")
    if cant is not None:
        data.bank = _read_cant(cant, data, scale, source, here)
    data.extras = _read_feature(a, source)
    return data, notes


def _check_end(geom: ET.Element, data: AlignmentData, scale: float, source: str, here: str) -> None:
    """The last element's own ``<End>`` must be where its geometry ends."""
    last = geom[len(geom) - 1]
    if _child(last, "End") is None:
        return
    ex, ey = _point(last, "End", scale, source, here)
    h = HorizontalAlignment(data.start_xy_m, data.heading_rad, data.segments)
    x, y, _, _ = h.end_state()
    gap = math.hypot(ex - x, ey - y)
    if gap > JOIN_GAP_M:
        raise InputError(
            f"its length and radii end {gap:.4g} m from its <End>",
            source,
            f"{here}: {_local(last.tag)} {len(geom)}",
        )


def _length(L: float, source: str, where: str) -> float:
    if not limits.MIN_LENGTH_M <= L <= limits.MAX_LENGTH_M:
        raise InputError(f"length {L:g} m is out of range", source, where)
    return L


def _rotation(e: ET.Element, source: str, where: str) -> float:
    rot = e.get("rot")
    if rot not in ("cw", "ccw"):
        raise InputError(f"rot must be cw or ccw, got {str(rot)[:20]!r}", source, where)
    return 1.0 if rot == "ccw" else -1.0


def _curvature(radius: float, scale: float, source: str, where: str) -> float:
    if math.isinf(radius) or radius == 0.0:
        return 0.0
    R = abs(radius) * scale
    if R < limits.MIN_RADIUS_M:
        raise InputError(f"radius {R:g} m: at least {limits.MIN_RADIUS_M:g} m", source, where)
    return 1.0 / R


def _read_profile(
    a: ET.Element, data: AlignmentData, scale: float, source: str, here: str, notes: list[str]
) -> list[Vertex]:
    L = data.length_m
    profiles = [p for prof in _children(a, "Profile") for p in _children(prof, "ProfAlign")]
    if not profiles:
        notes.append(f"{here}: no <Profile>: read as level at elevation 0")
        return [Vertex(0.0, 0.0, name="the start"), Vertex(L, 0.0, name="the end")]
    prof = profiles[0]
    if len(profiles) > 1:
        notes.append(
            f"{here}: {len(profiles)} ProfAlign; the first ({prof.get('name', '')!r}) is read"
        )
    rows = []
    st = data.start_station_m
    for i, e in enumerate(prof):
        kind = _local(e.tag)
        where = f"{here}: ProfAlign {kind} {i + 1}"
        if kind not in ("PVI", "ParaCurve", "UnsymParaCurve", "CircCurve"):
            raise InputError(
                f"<{kind[:40]}> is not supported (atn-viz reads PVI, ParaCurve, UnsymParaCurve, "
                "CircCurve)",
                source,
                where,
            )
        sta, z = _station_text(e, scale, source, where)
        rows.append((where, kind, sta - st, z, e))
    if len(rows) < 2:
        raise InputError("a profile needs at least its two end PVIs", source, f"{here}: ProfAlign")
    for end in (rows[0], rows[-1]):
        if end[1] != "PVI":
            raise InputError("a profile starts and ends with a <PVI>", source, end[0])
    if abs(rows[0][2]) > JOIN_GAP_M or abs(rows[-1][2] - L) > JOIN_GAP_M:
        raise InputError(
            f"the profile runs from {rows[0][2] + st:.6g} to {rows[-1][2] + st:.6g}, the alignment "
            f"from {st:.6g} to {st + L:.6g}",
            source,
            f"{here}: ProfAlign",
        )
    points = [(0.0, rows[0][3])] + [(r[2], r[3]) for r in rows[1:-1]] + [(L, rows[-1][3])]
    vertices = [Vertex(0.0, rows[0][3], name="the start")]
    for j in range(1, len(rows) - 1):
        where, kind, u, z, e = rows[j]
        g1 = (z - points[j - 1][1]) / (u - points[j - 1][0]) if u > points[j - 1][0] else 0.0
        g2 = (points[j + 1][1] - z) / (points[j + 1][0] - u) if points[j + 1][0] > u else 0.0
        if kind == "PVI":
            vertices.append(Vertex(u, z, 0.0, where))
        elif kind == "ParaCurve":
            vertices.append(
                Vertex(u, z, _number(e, "length", source, where) * scale, where, "parabolic")
            )
        elif kind == "CircCurve":
            length = _number(e, "length", source, where) * scale
            if e.get("radius") is not None and g1 != g2:
                R = _number(e, "radius", source, where) * scale
                expected = circular_radius_m(length, g1, g2)
                if abs(R - expected) > JOIN_GAP_M * max(1.0, expected / 1000.0):
                    raise InputError(
                        f"radius {R:.6g} m disagrees with its length and grades ({expected:.6g} m)",
                        source,
                        where,
                    )
            vertices.append(Vertex(u, z, length, where, "circular"))
        else:  # two parabolas with a common tangent above the PVI's station
            l1 = _number(e, "lengthIn", source, where) * scale
            l2 = _number(e, "lengthOut", source, where) * scale
            vertices.append(
                Vertex(u - 0.5 * l1, z - 0.5 * g1 * l1, l1, where + " (in)", "parabolic")
            )
            vertices.append(
                Vertex(u + 0.5 * l2, z + 0.5 * g2 * l2, l2, where + " (out)", "parabolic")
            )
    vertices.append(Vertex(L, rows[-1][3], name="the end"))
    for v in vertices:
        if v.curve_m and not limits.MIN_LENGTH_M <= v.curve_m <= limits.MAX_LENGTH_M:
            raise InputError(f"curve length {v.curve_m:g} m is out of range", source, v.name)
    try:
        VerticalProfile(vertices, "parabolic")
    except InputError as exc:
        raise exc.located(source, exc.key or f"{here}: ProfAlign") from None
    return vertices


def _read_cant(
    cant: ET.Element, data: AlignmentData, scale: float, source: str, here: str
) -> list[tuple[float, float, str]]:
    where = f"{here}: Cant"
    gauge = _number(cant, "gauge", source, where) * scale
    if not gauge > 0:
        raise InputError("gauge must be > 0", source, where)
    rows: list[tuple[float, float, str]] = []
    for i, e in enumerate(_children(cant, "CantStation")):
        w = f"{where}: CantStation {i + 1}"
        u = _number(e, "station", source, w) * scale - data.start_station_m
        applied = _number(e, "appliedCant", source, w, 0.0) * scale
        if abs(applied) > gauge * math.sin(math.radians(45.0)):
            raise InputError(f"appliedCant {applied:g} m banks more than 45°", source, w)
        side = {"cw": 1.0, "ccw": -1.0}.get(e.get("curvature", "cw"))
        if side is None:
            raise InputError("curvature must be cw or ccw", source, w)
        transition = e.get("transitionType", "clothoid")
        shape = CANT_SHAPES.get(transition)
        if shape is None:
            raise InputError(f"transitionType {transition[:40]!r} is not supported", source, w)
        rows.append((u, side * math.asin(abs(applied) / gauge), shape))
    return rows


def _read_feature(a: ET.Element, source: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for feature in _children(a, "Feature"):
        if feature.get("name") != "atn-viz":
            continue
        for p in _children(feature, "Property"):
            label, value = p.get("label"), p.get("value")
            if label == "closed" and value in ("true", "false"):
                out["closed"] = value == "true"
            if label == "frame" and value in ("vertical", "frenet"):
                out["frame"] = value
            if label and label.startswith(CRITERIA_PREFIX) and value is not None:
                key = label[len(CRITERIA_PREFIX) :]
                out.setdefault("criteria", {})[key] = _number(
                    p, "value", source, f"Feature.{label}"
                )
    return out


def write_landxml(guideway: Guideway, path: Path) -> list[str]:
    """Write the guideway as a LandXML 1.2 alignment; returns the notes of :func:`alignment_of`."""
    data, notes = alignment_of(guideway)
    write_text_atomically(Path(path), landxml_text(data), key="out")
    return notes


def _f(x: float) -> str:
    """A number as LandXML text, every digit kept (round trips are exact)."""
    return repr(float(x))


def _ne(x: float, y: float) -> str:
    return f"{_f(y)} {_f(x)}"


def landxml_text(data: AlignmentData) -> str:
    """The LandXML 1.2 document of one alignment (metres, radians)."""
    now = datetime.now(UTC)
    root = ET.Element(
        "LandXML",
        {
            "xmlns": NAMESPACE,
            "version": "1.2",
            "date": now.strftime("%Y-%m-%d"),
            "time": now.strftime("%H:%M:%S"),
        },
    )
    ET.SubElement(
        ET.SubElement(root, "Units"),
        "Metric",
        {
            "linearUnit": "meter",
            "areaUnit": "squareMeter",
            "volumeUnit": "cubicMeter",
            "angularUnit": "radians",
            "directionUnit": "radians",
        },
    )
    ET.SubElement(root, "Application", {"name": "atn-viz", "version": __version__})
    h = HorizontalAlignment(data.start_xy_m, data.heading_rad, data.segments)
    st = data.start_station_m
    group = ET.SubElement(root, "Alignments")
    a = ET.SubElement(
        group, "Alignment", {"name": data.name, "length": _f(h.length_m), "staStart": _f(st)}
    )
    geom = ET.SubElement(a, "CoordGeom")
    for i, seg in enumerate(data.segments):
        x0, y0, th0 = float(h.x0[i]), float(h.y0[i]), float(h.theta0[i])
        x1, y1, th1 = float(h.x0[i + 1]), float(h.y0[i + 1]), float(h.theta0[i + 1])
        common = {"length": _f(seg.length_m), "staStart": _f(st + float(h.u0[i]))}
        if seg.kind == "straight":
            e = ET.SubElement(geom, "Line", common)
        elif seg.kind == "arc":
            k = seg.start_curvature_1pm
            R = 1.0 / abs(k)
            rot = "ccw" if k > 0 else "cw"
            e = ET.SubElement(
                geom, "Curve", {**common, "rot": rot, "radius": _f(R), "crvType": "arc"}
            )
        else:
            k0, k1 = seg.start_curvature_1pm, seg.end_curvature_1pm
            rot = "ccw" if (k0 + k1) > 0 else "cw"
            e = ET.SubElement(
                geom,
                "Spiral",
                {
                    **common,
                    "rot": rot,
                    "radiusStart": "INF" if k0 == 0 else _f(1.0 / abs(k0)),
                    "radiusEnd": "INF" if k1 == 0 else _f(1.0 / abs(k1)),
                    "spiType": SPI_TYPE_OF_KIND[seg.kind],
                },
            )
            if k0 * k1 < 0:
                raise InputError(
                    "a transition through an inflection has no LandXML spiral (its rot is one way)",
                    key=f"segments[{i}]",
                )
        ET.SubElement(e, "Start").text = _ne(x0, y0)
        if seg.kind == "arc":
            k = seg.start_curvature_1pm
            cx, cy = x0 - math.sin(th0) / k, y0 + math.cos(th0) / k
            ET.SubElement(e, "Center").text = _ne(cx, cy)
        elif seg.kind != "straight":
            ET.SubElement(e, "PI").text = _ne(*_tangent_intersection(x0, y0, th0, x1, y1, th1))
        ET.SubElement(e, "End").text = _ne(x1, y1)
    prof = ET.SubElement(ET.SubElement(a, "Profile"), "ProfAlign", {"name": data.name})
    for i, v in enumerate(data.vertices):
        text = f"{_f(st + v.station_m)} {_f(v.elevation_m)}"
        if 0 < i < len(data.vertices) - 1 and v.curve_m > 0:
            if (v.kind or "parabolic") == "circular":
                g1, g2 = _grades(data.vertices, i)
                attrs = {"length": _f(v.curve_m)}
                if g1 != g2:
                    attrs["radius"] = _f(circular_radius_m(v.curve_m, g1, g2))
                ET.SubElement(prof, "CircCurve", attrs).text = text
            else:
                ET.SubElement(prof, "ParaCurve", {"length": _f(v.curve_m)}).text = text
        else:
            ET.SubElement(prof, "PVI").text = text
    if data.bank:
        cant = ET.SubElement(a, "Cant", {"name": data.name, "gauge": _f(GAUGE_M)})
        for u, phi, shape in data.bank:
            ET.SubElement(
                cant,
                "CantStation",
                {
                    "station": _f(st + u),
                    "appliedCant": _f(GAUGE_M * abs(math.sin(phi))),
                    "curvature": "cw" if phi >= 0 else "ccw",
                    "transitionType": TRANSITION_OF_SHAPE[shape],
                },
            )
    feature = ET.SubElement(a, "Feature", {"name": "atn-viz"})
    ET.SubElement(
        feature,
        "Property",
        {"label": "closed", "value": "true" if data.extras.get("closed") else "false"},
    )
    ET.SubElement(
        feature, "Property", {"label": "frame", "value": str(data.extras.get("frame", "vertical"))}
    )
    for key, value in data.extras.get("criteria", {}).items():
        ET.SubElement(feature, "Property", {"label": CRITERIA_PREFIX + key, "value": _f(value)})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _grades(vertices: list[Vertex], i: int) -> tuple[float, float]:
    a, v, b = vertices[i - 1], vertices[i], vertices[i + 1]
    return (
        (v.elevation_m - a.elevation_m) / (v.station_m - a.station_m),
        (b.elevation_m - v.elevation_m) / (b.station_m - v.station_m),
    )


def _tangent_intersection(
    x0: float, y0: float, th0: float, x1: float, y1: float, th1: float
) -> tuple[float, float]:
    """Where the start and end tangents meet (the spiral's PI); the chord's middle when they
    are parallel."""
    d0 = np.array([math.cos(th0), math.sin(th0)])
    d1 = np.array([math.cos(th1), math.sin(th1)])
    cross = d0[0] * d1[1] - d0[1] * d1[0]
    if abs(cross) < 1e-12:
        return 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    t = ((x1 - x0) * d1[1] - (y1 - y0) * d1[0]) / cross
    return x0 + t * d0[0], y0 + t * d0[1]


def read_surface(
    path: Path, name: str | None = None, key: str = "terrain"
) -> tuple[np.ndarray, np.ndarray]:
    """A LandXML 1.2 TIN ``<Surfaces><Surface><Definition surfType="TIN">``: its points
    ``(E, N, Z)`` in metres, shape (n, 3), and its visible faces as point indices, shape
    (m, 3) (``<F i="1">`` marks an invisible face, left out). ``name`` chooses one of
    several surfaces.
    """
    source = str(path)
    root = parse_xml(path)
    scale = _units(root, source)
    found = [s for group in _children(root, "Surfaces") for s in _children(group, "Surface")]
    if not found:
        raise InputError("no <Surfaces><Surface> in the file", source, key)
    names = [s.get("name", "") for s in found]
    if name is not None:
        if name not in names:
            shown = ", ".join(repr(n) for n in names[:10])
            raise InputError(f"no surface named {name[:80]!r}; the file has {shown}", source, key)
        surface = found[names.index(name)]
    elif len(found) > 1:
        shown = ", ".join(repr(n) for n in names[:10])
        raise InputError(
            f"the file has {len(found)} surfaces; choose one with surface = NAME: {shown}",
            source,
            key,
        )
    else:
        surface = found[0]
    here = f"Surface {surface.get('name', '')!r}"
    definition = _child(surface, "Definition")
    if definition is None or definition.get("surfType", "TIN").upper() != "TIN":
        raise InputError('has no <Definition surfType="TIN">', source, here)
    pnts, faces = _child(definition, "Pnts"), _child(definition, "Faces")
    if pnts is None or faces is None:
        raise InputError("needs <Pnts> and <Faces>", source, here)
    if len(pnts) > limits.MAX_SURFACE_POINTS:
        raise InputError(
            f"{len(pnts)} points; at most {limits.MAX_SURFACE_POINTS:,}", source, f"{here}: Pnts"
        )
    index: dict[str, int] = {}
    xyz = np.empty((len(pnts), 3))
    for i, p in enumerate(pnts):
        where = f"{here}: P {p.get('id', i + 1)}"
        parts = (p.text or "").split()
        try:
            n, e, z = (float(v) for v in parts)
        except ValueError:
            raise InputError("expected 'northing easting elevation'", source, where) from None
        if not all(
            math.isfinite(v) and abs(v) * scale <= limits.MAX_COORDINATE_M for v in (n, e, z)
        ):
            raise InputError(f"beyond ±{limits.MAX_COORDINATE_M:g} m", source, where)
        pid = p.get("id", str(i + 1))
        if pid in index:
            raise InputError("two points have this id", source, where)
        index[pid] = i
        xyz[i] = e * scale, n * scale, z * scale
    triangles = []
    for k, f in enumerate(faces):
        if f.get("i") == "1":
            continue
        ids = (f.text or "").split()
        if len(ids) != 3 or any(v not in index for v in ids):
            raise InputError("a face names three point ids of <Pnts>", source, f"{here}: F {k + 1}")
        triangles.append([index[v] for v in ids])
    if not triangles:
        raise InputError("has no visible faces", source, here)
    return xyz, np.asarray(triangles, dtype=np.intp)
