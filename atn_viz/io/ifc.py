"""IFC 4.3 alignments through IfcOpenShell: read the business logic, write both layers.

Reading takes ``IfcAlignmentHorizontal``, ``IfcAlignmentVertical`` and ``IfcAlignmentCant``
segments exactly into :class:`~atn_viz.io.alignment.AlignmentData`; writing uses
``ifcopenshell.api.alignment``, which also builds the geometric representation viewers
draw (docs/interchange.md, "IFC 4.3").
"""

from __future__ import annotations

import itertools
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.geometry.guideway import AnalyticLayout, Guideway
from atn_viz.geometry.horizontal import HorizontalAlignment, Segment
from atn_viz.geometry.vertical import Vertex, VerticalProfile, curve_reach_m
from atn_viz.io.alignment import (
    CRITERIA_PREFIX,
    JOIN_GAP_M,
    AlignmentData,
    alignment_of,
    check_joins,
)
from atn_viz.io.fields import read_input_text
from atn_viz.io.output import write_atomically

SCHEMA = "IFC4X3_ADD2"
#: horizontal segment types and the segment kinds they become
HORIZONTAL_KINDS = {
    "LINE": "straight",
    "CIRCULARARC": "arc",
    "CLOTHOID": "spiral",
    "BLOSSCURVE": "bloss",
    "COSINECURVE": "cosine",
    "SINECURVE": "sine",
    "HELMERTCURVE": "helmert",
}
IFC_TYPE_OF_KIND = {v: k for k, v in HORIZONTAL_KINDS.items()}
#: cant segment types and the bank ramp shapes they become
CANT_SHAPES = {
    "CONSTANTCANT": "linear",
    "LINEARTRANSITION": "linear",
    "BLOSSCURVE": "bloss",
    "COSINECURVE": "cosine",
    "SINECURVE": "sine",
    "HELMERTCURVE": "helmert",
}
CANT_TYPE_OF_SHAPE = {v: k for k, v in CANT_SHAPES.items() if k != "CONSTANTCANT"}
#: the rail-head distance written with bank (a guideway has no rails: 1 m makes cant = sin φ)
RAIL_HEAD_DISTANCE_M = 1.0
PSET = "AtnViz_Guideway"


def open_ifc(path: Path) -> Any:
    """The parsed file; IFC4X3 (buildingSMART's reference files) is read as IFC4X3_ADD2."""
    import ifcopenshell

    source = str(path)
    text = read_input_text(path, "IFC file")
    if not text.strip():
        raise InputError("the file is empty", source)
    m = re.search(r"FILE_SCHEMA\s*\(\s*\(\s*'([^']*)'", text[:20000], re.IGNORECASE)
    if m is None:
        raise InputError("not an IFC (STEP) file: no FILE_SCHEMA in its header", source)
    schema = m.group(1).upper()
    if schema not in ("IFC4X3", SCHEMA):
        raise InputError(
            f"schema {schema[:40]}: atn-viz reads IFC 4.3 alignments ({SCHEMA})",
            source,
            "FILE_SCHEMA",
        )
    if schema == "IFC4X3":
        text = text[: m.start(1)] + SCHEMA + text[m.end(1) :]
    try:
        return ifcopenshell.file.from_string(text)
    except Exception as exc:  # IfcOpenShell raises its own error types for bad STEP
        reason = str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
        raise InputError(f"not a readable IFC (STEP) file ({reason})", source) from None


def read_ifc(path: Path) -> list[tuple[AlignmentData, list[str]]]:
    """Every ``IfcAlignment`` in the file, with notes on what was read inexactly."""
    f = open_ifc(path)
    return [_read_alignment(f, a, str(path)) for a in alignments(f, str(path))]


def alignments(f: Any, source: str) -> list[Any]:
    """The file's top-level alignments, checked for names (missing, repeated)."""
    import ifcopenshell.api.alignment as al

    found = [a for a in f.by_type("IfcAlignment") if al.get_parent_alignment(a) is None]
    if not found:
        raise InputError("no IfcAlignment in the file", source)
    names: set[str] = set()
    for a in found:
        if not a.Name:
            raise InputError("an IfcAlignment has no Name", source, f"#{a.id()}")
        if a.Name in names:
            raise InputError(f"two alignments are named {a.Name!r}", source, f"#{a.id()}")
        names.add(a.Name)
    return found


def _units(f: Any) -> tuple[float, float]:
    import ifcopenshell.util.unit

    return (
        float(ifcopenshell.util.unit.calculate_unit_scale(f)),
        float(ifcopenshell.util.unit.calculate_unit_scale(f, "PLANEANGLEUNIT")),
    )


def _finite(entity: Any, attr: str, source: str, where: str, default: float | None = None) -> float:
    value = getattr(entity, attr)
    if value is None:
        if default is not None:
            return default
        raise InputError(f"{attr} is missing", source, where)
    x = float(value)
    if not math.isfinite(x) or abs(x) > limits.MAX_MAGNITUDE:
        raise InputError(f"{attr} = {x:g} is not a usable number", source, where)
    return x


def _curvature(radius: float) -> float:
    """IFC radius (signed, + turns left; 0 = infinite) as curvature."""
    return 0.0 if radius == 0.0 else 1.0 / radius


def _read_alignment(f: Any, a: Any, source: str) -> tuple[AlignmentData, list[str]]:
    import ifcopenshell.api.alignment as al

    name = a.Name
    length_scale, angle_scale = _units(f)
    horizontal = al.get_horizontal_layout(a)
    if horizontal is None:
        raise InputError("has no horizontal layout (IfcAlignmentHorizontal)", source, name)
    segments: list[Segment] = []
    stated: list[tuple[float, float, float]] = []
    notes: list[str] = []
    for i, seg in enumerate(al.get_layout_segments(horizontal)):
        p = seg.DesignParameters
        where = f"{name}: IfcAlignmentHorizontalSegment {i + 1} (#{p.id()})"
        kind = HORIZONTAL_KINDS.get(str(p.PredefinedType))
        L = _finite(p, "SegmentLength", source, where) * length_scale
        if L == 0.0:
            continue  # the layout's closing zero-length segment
        if kind is None:
            raise InputError(
                f"segment type {p.PredefinedType} is not supported (atn-viz reads "
                f"{', '.join(HORIZONTAL_KINDS)})",
                source,
                where,
            )
        if not limits.MIN_LENGTH_M <= L <= limits.MAX_LENGTH_M:
            raise InputError(f"SegmentLength {L:g} m is out of range", source, where)
        k0 = _curvature(_finite(p, "StartRadiusOfCurvature", source, where, 0.0) * length_scale)
        k1 = _curvature(_finite(p, "EndRadiusOfCurvature", source, where, 0.0) * length_scale)
        if max(abs(k0), abs(k1)) > 1.0 / limits.MIN_RADIUS_M:
            raise InputError(f"a radius under {limits.MIN_RADIUS_M:g} m", source, where)
        if kind == "arc" and k0 != k1:  # IFC 4.3: an arc's radius is its start radius
            notes.append(
                f"{where}: EndRadiusOfCurvature differs from StartRadiusOfCurvature; the arc "
                "has the start radius, as IFC 4.3 defines it"
            )
            k1 = k0
        if kind != "straight" and k0 == k1:
            kind = "straight" if k0 == 0.0 else "arc"
        if kind == "straight":
            k0 = k1 = 0.0
        segments.append(Segment(kind, L, k0, k1))
        xy = p.StartPoint.Coordinates if p.StartPoint is not None else (0.0, 0.0)
        direction = _finite(p, "StartDirection", source, where, 0.0) * angle_scale
        stated.append((float(xy[0]) * length_scale, float(xy[1]) * length_scale, direction))
    if not segments:
        raise InputError("the horizontal layout has no segments", source, name)
    data = AlignmentData(name, stated[0][:2], stated[0][2], segments)
    check_joins(name, data, stated, source, "IfcAlignmentHorizontalSegment")
    data.vertices = _read_vertical(al.get_vertical_layout(a), data, length_scale, source, name)
    cant = al.get_cant_layout(a)
    if cant is not None:
        data.bank, note = _read_cant(cant, data, length_scale, source, name)
        notes += note
    try:
        data.start_station_m = float(al.get_alignment_start_station(f, a)) * length_scale
    except Exception:  # a referent IfcOpenShell cannot place: stationing from 0
        data.start_station_m = 0.0
    data.extras = _read_pset(a)
    return data, notes


def _read_vertical(
    layout: Any, data: AlignmentData, scale: float, source: str, name: str
) -> list[Vertex]:
    import ifcopenshell.api.alignment as al

    L = data.length_m
    if layout is None:
        return [Vertex(0.0, 0.0, name="the start"), Vertex(L, 0.0, name="the end")]
    rows = []
    for i, seg in enumerate(al.get_layout_segments(layout)):
        p = seg.DesignParameters
        where = f"{name}: IfcAlignmentVerticalSegment {i + 1} (#{p.id()})"
        length = _finite(p, "HorizontalLength", source, where) * scale
        if length == 0.0:
            continue
        kind = str(p.PredefinedType)
        if kind not in ("CONSTANTGRADIENT", "PARABOLICARC", "CIRCULARARC"):
            raise InputError(
                f"vertical segment type {kind} is not supported (atn-viz reads CONSTANTGRADIENT, "
                "PARABOLICARC, CIRCULARARC)",
                source,
                where,
            )
        ua = _finite(p, "StartDistAlong", source, where) * scale
        z = _finite(p, "StartHeight", source, where) * scale
        g1 = _finite(p, "StartGradient", source, where)
        g2 = g1 if kind == "CONSTANTGRADIENT" else _finite(p, "EndGradient", source, where)
        for g in (g1, g2):
            if abs(g) > limits.MAX_GRADE:
                raise InputError(
                    f"gradient {g:g} is steeper than {limits.MAX_GRADE:g}", source, where
                )
        rows.append((where, kind, ua, length, z, g1, g2))
    if not rows:
        raise InputError("the vertical layout has no segments", source, name)
    if abs(rows[0][2]) > JOIN_GAP_M:
        raise InputError(f"starts at {rows[0][2]:.6g} m, not at 0", source, rows[0][0])
    vertices = [Vertex(0.0, rows[0][4], name="the start")]
    cursor = 0.0
    prev_grade = rows[0][5]
    for where, kind, ua, length, z, g1, g2 in rows:
        if abs(ua - cursor) > JOIN_GAP_M:
            raise InputError(
                f"does not join the segment before it: gap {abs(ua - cursor):.4g} m along",
                source,
                where,
            )
        if abs(g1 - prev_grade) > 1e-9 and kind == "CONSTANTGRADIENT" and ua > 0:
            vertices.append(Vertex(ua, z, 0.0, where))  # a grade break without a curve
        elif kind != "CONSTANTGRADIENT" and g1 != g2:
            vkind = "parabolic" if kind == "PARABOLICARC" else "circular"
            before, _ = curve_reach_m(Vertex(0.0, 0.0, length), vkind, g1, g2)
            vertices.append(Vertex(ua + before, z + g1 * before, length, where, vkind))
        cursor, prev_grade = ua + length, g2
    # the end lies on the last grade line, which runs through the last vertex
    end_z = vertices[-1].elevation_m + rows[-1][6] * (L - vertices[-1].station_m)
    if abs(cursor - L) > JOIN_GAP_M:
        raise InputError(
            f"the vertical layout covers {cursor:.6g} m of a {L:.6g} m horizontal layout",
            source,
            f"{name}: IfcAlignmentVertical",
        )
    vertices.append(Vertex(L, end_z, name="the end"))
    try:
        profile = VerticalProfile(vertices, "parabolic")
    except InputError as exc:
        raise exc.located(source, f"{name}: IfcAlignmentVertical") from None
    for where, _, ua, _, z, _, _ in rows:  # each segment's stated height must be on the profile
        gap = abs(float(profile.evaluate(np.array([min(ua, L)]), order=0)[0][0]) - z)
        if gap > JOIN_GAP_M:
            raise InputError(
                f"StartHeight is {gap:.4g} m off the segments before it", source, where
            )
    return vertices


def _read_cant(
    layout: Any, data: AlignmentData, scale: float, source: str, name: str
) -> tuple[list[tuple[float, float, str]], list[str]]:
    import ifcopenshell.api.alignment as al

    d = _finite(layout, "RailHeadDistance", source, f"{name}: IfcAlignmentCant") * scale
    if d <= 0:
        raise InputError("RailHeadDistance must be > 0", source, f"{name}: IfcAlignmentCant")
    rows: list[tuple[float, float, str]] = []
    for i, seg in enumerate(al.get_layout_segments(layout)):
        p = seg.DesignParameters
        where = f"{name}: IfcAlignmentCantSegment {i + 1} (#{p.id()})"
        length = _finite(p, "HorizontalLength", source, where) * scale
        ua = _finite(p, "StartDistAlong", source, where) * scale
        kind = str(p.PredefinedType)
        if kind not in CANT_SHAPES:
            raise InputError(
                f"cant segment type {kind} is not supported "
                f"(atn-viz reads {', '.join(CANT_SHAPES)})",
                source,
                where,
            )

        a0 = _cant_angle(p, "Start", d, scale, source, where)
        a1 = a0 if kind == "CONSTANTCANT" else _cant_angle(p, "End", d, scale, source, where)
        if not rows:
            rows.append((ua, a0, "cosine"))  # the first row: the shape into it is unused
        elif abs(ua - rows[-1][0]) > JOIN_GAP_M:
            raise InputError(
                f"does not join the segment before it: gap {abs(ua - rows[-1][0]):.4g} m along",
                source,
                where,
            )
        elif abs(rows[-1][1] - a0) > 1e-9:
            raise InputError("the cant jumps where this segment starts", source, where)
        if length > 0:
            rows.append((ua + length, a1, CANT_SHAPES[kind]))
    notes = []
    if any(a != b for (_, a, _), (_, b, _) in itertools.pairwise(rows)):
        notes.append(
            f"{name}: cant ramps (in rail height) read as ramps of the bank angle with the same "
            "shape; the angle differs from asin(cant/d) inside them by < φ³/6"
        )
    return rows, notes


def _cant_angle(p: Any, end: str, d: float, scale: float, source: str, where: str) -> float:
    """Bank angle from a cant segment's rail heights at one end (left up = positive)."""
    cl = _finite(p, f"{end}CantLeft", source, where, 0.0) * scale
    cr = _finite(p, f"{end}CantRight", source, where, 0.0) * scale
    ratio = (cl - cr) / d
    if abs(ratio) > math.sin(math.radians(45.0)):
        raise InputError(f"cant {cl - cr:.4g} m banks more than 45°", source, where)
    return math.asin(ratio)


def _read_pset(a: Any) -> dict[str, Any]:
    import ifcopenshell.util.element

    props = ifcopenshell.util.element.get_psets(a).get(PSET, {})
    out: dict[str, Any] = {}
    if isinstance(props.get("Closed"), bool):
        out["closed"] = props["Closed"]
    if props.get("Frame") in ("vertical", "frenet"):
        out["frame"] = props["Frame"]
    criteria = {
        k[len(CRITERIA_PREFIX) :]: v
        for k, v in props.items()
        if k.startswith(CRITERIA_PREFIX) and isinstance(v, (int, float)) and not isinstance(v, bool)
    }
    if criteria:
        out["criteria"] = criteria
    return out


def representation_gap(
    path: Path, alignment: str, guideway: Guideway
) -> tuple[float, float] | None:
    """Largest distance between the file's geometric representation (evaluated by
    IfcOpenShell) and the guideway built from its business logic, and the horizontal
    distance where it occurs; ``None`` when the file has no representation."""
    layout = guideway.layout
    assert isinstance(layout, AnalyticLayout)  # read from business logic: segments
    L = layout.horizontal_length_m
    u = np.unique(np.concatenate([np.linspace(0.0, L, min(20001, int(L) + 2)), layout.joints_u()]))
    found = representation_points(path, alignment, u)
    if found is None:
        return None
    theirs, three_d = found
    hp = layout.horizontal.evaluate(u)
    z = layout.profile.evaluate(u, order=0)[0]
    ours = np.stack([hp.x_m, hp.y_m, z], axis=1)
    gap = np.linalg.norm((theirs - ours)[:, : 3 if three_d else 2], axis=1)
    i = int(np.argmax(gap))
    return float(gap[i]), float(u[i])


def representation_points(
    path: Path, alignment: str, u_m: np.ndarray
) -> tuple[np.ndarray, bool] | None:
    """The file's geometric representation at horizontal distances ``u_m``, evaluated by
    IfcOpenShell: points, shape ``(n, 3)`` in metres, and whether the curve is 3D (a
    gradient or reference curve; a 2D one has ``z = 0``); ``None`` without one."""
    import ifcopenshell.geom
    from ifcopenshell import ifcopenshell_wrapper as wrapper

    f = open_ifc(path)
    a = next(x for x in alignments(f, str(path)) if x.Name == alignment)
    curve = None
    for rep in a.Representation.Representations if a.Representation else []:
        for item in rep.Items:
            if item.is_a("IfcGradientCurve") or item.is_a("IfcSegmentedReferenceCurve"):
                curve = item
            elif item.is_a("IfcCompositeCurve") and curve is None:
                curve = item
    if curve is None or not curve.Segments:
        return None
    settings = ifcopenshell.geom.settings()
    evaluator = wrapper.function_item_evaluator(settings, wrapper.map_shape(settings, curve))
    scale, _ = _units(f)
    points = np.array([np.array(evaluator.evaluate(float(x) / scale))[:3, 3] for x in u_m])
    three_d = curve.is_a("IfcGradientCurve") or curve.is_a("IfcSegmentedReferenceCurve")
    return points * scale, bool(three_d)


def write_ifc(guideway: Guideway, path: Path) -> list[str]:
    """Write the guideway as an IFC4X3_ADD2 alignment; returns the notes of :func:`alignment_of`.

    A guideway with a site (docs/site.md) also gets an ``IfcSite`` holding its columns as
    ``IfcColumn`` and its beam as an ``IfcBeam`` along the alignment, and, when the site
    names a CRS, an ``IfcMapConversion`` to it (:func:`write_site`).
    """
    data, notes = alignment_of(guideway)

    def build(tmp: Path) -> None:
        f = _build_file(data)
        if guideway.site is not None:
            write_site(f, guideway)
        f.write(str(tmp))

    write_atomically(Path(path), build, key="out")
    return notes


#: the beam's width in the IFC model (the site gives its depth)
BEAM_WIDTH_M = 0.8


def write_site(f: Any, guideway: Guideway) -> int:
    """The site's pieces in an IFC file made by :func:`_build_file` (docs/site.md, "IFC").

    - ``IfcSite`` under the project, with the columns and the beam contained in it;
    - each column an ``IfcColumn``: a local placement at ``(x, y, ground)`` and an extruded
      circle of the footprint's diameter up to the beam's underside;
    - the beam an ``IfcBeam`` placed by ``IfcLinearPlacement`` at distance 0 along the
      alignment's ``IfcGradientCurve``, its body an ``IfcDirectrixDerivedReferenceSweptAreaSolid``
      of a rectangle ``BEAM_WIDTH_M`` × ``beam_depth_m`` hanging from the curve;
    - ``IfcRelPositions`` from the alignment to the beam and the columns;
    - with ``[site] crs``: ``IfcMapConversion`` (Eastings, Northings = ``origin_m``, no
      rotation, scale 1) to an ``IfcProjectedCRS`` named by the CRS.

    Returns the number of columns written.
    """
    import ifcopenshell.api.aggregate
    import ifcopenshell.api.georeference
    import ifcopenshell.api.root
    import ifcopenshell.api.spatial
    import ifcopenshell.guid

    from atn_viz.site.columns import columns_at, place_columns
    from atn_viz.site.model import Site

    site = guideway.site
    assert isinstance(site, Site)
    project = f.by_type("IfcProject")[0]
    body_context = _body_context(f)
    ifc_site = ifcopenshell.api.root.create_entity(f, ifc_class="IfcSite", name="Site")
    ifcopenshell.api.aggregate.assign_object(f, products=[ifc_site], relating_object=project)
    origin = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((0.0, 0.0, 0.0)))
    ifc_site.ObjectPlacement = f.createIfcLocalPlacement(None, origin)
    spec = site.columns
    try:
        column_s = place_columns(guideway, spec, site.zones, site.terrain)
    except InputError as exc:
        raise exc.located(guideway.source) from None
    products = []
    for i, c in enumerate(columns_at(guideway, site.terrain, column_s, spec.beam_depth_m)):
        column = ifcopenshell.api.root.create_entity(
            f, ifc_class="IfcColumn", name=f"Column {i + 1} at {c.station_m:.2f} m"
        )
        place = f.createIfcAxis2Placement3D(f.createIfcCartesianPoint((c.x_m, c.y_m, c.ground_m)))
        column.ObjectPlacement = f.createIfcLocalPlacement(ifc_site.ObjectPlacement, place)
        if c.height_m > 0:
            solid = f.createIfcExtrudedAreaSolid(
                f.createIfcCircleProfileDef("AREA", None, None, 0.5 * spec.footprint_m),
                None,
                f.createIfcDirection((0.0, 0.0, 1.0)),
                c.height_m,
            )
            column.Representation = _shape(f, body_context, "SweptSolid", solid)
        products.append(column)
    curve = f.by_type("IfcGradientCurve")[0]
    beam = ifcopenshell.api.root.create_entity(f, ifc_class="IfcBeam", name="Guideway beam")
    at_start = f.createIfcPointByDistanceExpression(
        f.createIfcLengthMeasure(0.0), None, None, None, curve
    )
    beam.ObjectPlacement = f.createIfcLinearPlacement(
        ifc_site.ObjectPlacement, f.createIfcAxis2PlacementLinear(at_start, None, None), None
    )
    profile = f.createIfcRectangleProfileDef(
        "AREA",
        None,
        f.createIfcAxis2Placement2D(f.createIfcCartesianPoint((0.0, -0.5 * spec.beam_depth_m))),
        BEAM_WIDTH_M,
        spec.beam_depth_m,
    )
    length = float(guideway.layout.horizontal_length_m)
    sweep = f.createIfcDirectrixDerivedReferenceSweptAreaSolid(
        profile,
        None,
        curve,
        f.createIfcLengthMeasure(0.0),
        f.createIfcLengthMeasure(length),
        f.createIfcDirection((0.0, 0.0, 1.0)),
    )
    beam.Representation = _shape(f, body_context, "AdvancedSweptSolid", sweep)
    products.append(beam)
    ifcopenshell.api.spatial.assign_container(f, products=products, relating_structure=ifc_site)
    alignment = f.by_type("IfcAlignment")[0]
    f.createIfcRelPositions(ifcopenshell.guid.new(), None, "positions", None, alignment, products)
    if site.crs is not None:
        ifcopenshell.api.georeference.add_georeferencing(f, name=site.crs)
        ifcopenshell.api.georeference.edit_georeferencing(
            f,
            projected_crs={"Name": site.crs},
            coordinate_operation={
                "Eastings": site.origin_m[0],
                "Northings": site.origin_m[1],
                "OrthogonalHeight": 0.0,
                "XAxisAbscissa": 1.0,
                "XAxisOrdinate": 0.0,
                "Scale": 1.0,
            },
        )
    return len(products) - 1


def _body_context(f: Any) -> Any:
    """The model's ``Body`` subcontext, made when missing."""
    for c in f.by_type("IfcGeometricRepresentationSubContext"):
        if c.ContextIdentifier == "Body":
            return c
    model = next(
        c
        for c in f.by_type("IfcGeometricRepresentationContext")
        if c.ContextType == "Model" and not c.is_a("IfcGeometricRepresentationSubContext")
    )
    return f.createIfcGeometricRepresentationSubContext(
        "Body", "Model", None, None, None, None, model, None, "MODEL_VIEW", None
    )


def _shape(f: Any, context: Any, kind: str, item: Any) -> Any:
    rep = f.createIfcShapeRepresentation(context, "Body", kind, (item,))
    return f.createIfcProductDefinitionShape(None, None, (rep,))


def _build_file(data: AlignmentData) -> Any:
    import ifcopenshell.api.alignment as al
    import ifcopenshell.api.nest
    import ifcopenshell.api.project
    import ifcopenshell.api.pset
    import ifcopenshell.api.root
    import ifcopenshell.api.unit
    import ifcopenshell.guid

    f = ifcopenshell.api.project.create_file(version=SCHEMA)  # type: ignore[arg-type]
    ifcopenshell.api.root.create_entity(f, ifc_class="IfcProject", name=data.name)
    ifcopenshell.api.unit.assign_unit(
        f,
        units=[
            ifcopenshell.api.unit.add_si_unit(f, unit_type="LENGTHUNIT"),
            ifcopenshell.api.unit.add_si_unit(f, unit_type="PLANEANGLEUNIT"),
        ],
    )
    a = al.create(f, data.name, include_vertical=True, include_cant=False, include_geometry=False)
    h = HorizontalAlignment(data.start_xy_m, data.heading_rad, data.segments)
    _represent(
        f, a, {"horizontal": _write_horizontal(f, a, h), "vertical": _write_vertical(f, a, data)}
    )
    _place_helmert_halves(_axis_curve(a, "IfcCompositeCurve"), h)
    if data.bank:
        cant = f.createIfcAlignmentCant(
            GlobalId=ifcopenshell.guid.new(), RailHeadDistance=RAIL_HEAD_DISTANCE_M
        )
        ifcopenshell.api.nest.assign_object(f, related_objects=[cant], relating_object=a)
        _write_cant(f, cant, data)
    al.add_stationing_referent(
        f, f"{data.start_station_m:.3f}", a, 0.0, float(data.start_station_m)
    )
    pset = ifcopenshell.api.pset.add_pset(f, product=a, name=PSET)
    ifcopenshell.api.pset.edit_pset(
        f,
        pset=pset,
        properties={
            "Closed": bool(data.extras.get("closed", False)),
            "Frame": str(data.extras.get("frame", "vertical")),
            **{CRITERIA_PREFIX + k: float(v) for k, v in data.extras.get("criteria", {}).items()},
        },
    )
    return f


def _radius(k: float) -> float:
    return 0.0 if k == 0.0 else 1.0 / k


def _create(f: Any, ifc_class: str, **attributes: Any) -> Any:
    """``f.create_entity(ifc_class, **attributes)``, for the many entities of a long layout.

    IfcOpenShell's ``create_entity`` sets each attribute through the instance's
    ``__setitem__``, which asks the instance for its file twice to record an undo step:
    ~40 us an entity, 1.7 s of the 25 km line's 44,000 cant entities. With no transaction
    open (none is here: nothing records undo steps) this sets the same values directly,
    ~8 us; an attribute given as ``None`` is left unset, as ``create_entity`` leaves it.
    The attribute indices are looked up once per class and set of names.
    """
    if f.transaction is not None:
        return f.create_entity(ifc_class, **attributes)
    e = f.create(ifc_class, -1)
    key = (ifc_class, *attributes)
    indices = _ATTRIBUTE_INDICES.get(key)
    if indices is None:
        indices = _ATTRIBUTE_INDICES[key] = tuple(_attribute_index(e, n) for n in attributes)
    set_value = e.set_attribute_value_py
    for i, value in zip(indices, attributes.values(), strict=True):
        if value is not None:
            set_value(i, value)
    return e


_ATTRIBUTE_INDICES: dict[tuple[str, ...], tuple[int, ...]] = {}


def _attribute_index(e: Any, name: str) -> int:
    i = e.get_argument_index(name)
    if not 0 <= i < len(e):
        raise ValueError(f"{e.is_a()} has no attribute {name!r}")
    return int(i)


def _guids(n: int) -> list[str]:
    """``n`` new IFC GlobalIds: what ``ifcopenshell.guid.new`` makes (a random version-4
    UUID, compressed to IFC's 22 base-64 characters), all at once (``new`` costs ~22 us a
    call: 0.5 s of the 25 km line's 22,600 segments)."""
    import os
    from base64 import b64encode

    import ifcopenshell.guid

    # IfcOpenShell's own base-64 alphabet (a private name: where a release has it not, its
    # public `new`, one at a time)
    trans = getattr(ifcopenshell.guid, "_TRANS_STD_TO_IFC", None)
    if not isinstance(trans, dict):
        return [ifcopenshell.guid.new() for _ in range(n)]
    raw = np.zeros((n, 18), dtype=np.uint8)  # two zero bytes before each UUID, as compress
    raw[:, 2:] = np.frombuffer(os.urandom(16 * n), dtype=np.uint8).reshape(n, 16)
    raw[:, 8] = (raw[:, 8] & 0x0F) | 0x40  # version 4
    raw[:, 10] = (raw[:, 10] & 0x3F) | 0x80  # RFC 4122 variant
    text = b64encode(raw.tobytes()).decode().translate(trans)
    return [text[24 * i + 2 : 24 * i + 24] for i in range(n)]


def _nest_layout(f: Any, layout: Any, parameters: list[Any]) -> Any:
    """Put the layout's segments before its closing zero-length one (which
    ``create`` made); returns that closing segment's design parameters."""
    import ifcopenshell.api.alignment as al

    nest = al.get_alignment_segment_nest(layout)
    closing = nest.RelatedObjects[-1]
    made = [
        _create(f, "IfcAlignmentSegment", GlobalId=g, DesignParameters=p)
        for g, p in zip(_guids(len(parameters)), parameters, strict=True)
    ]
    nest.RelatedObjects = (*made, closing)
    return closing.DesignParameters


def _represent(f: Any, a: Any, curvatures: dict[str, list[tuple[float, float]]]) -> None:
    """The geometric representation of the horizontal and vertical layouts.

    What ``ifcopenshell.api.alignment.create_representation`` does, in one pass: IfcOpenShell
    maps each layout segment to its ``IfcCurveSegment`` (one, or two for a Helmert curve), and
    each curve gets its segments at once. The API adds them one at a time, evaluating each
    end point twice with its geometry engine to set the transition codes and rewriting the
    curve each time: 2.0 s for 500 segments, against 0.4 s here. The transition codes here
    come from the exact geometry: positions and headings join by construction, curvature
    is compared as IfcOpenShell compares it (``numpy.isclose``); the closing zero-length
    segment is ``DISCONTINUOUS`` as IfcOpenShell makes it. A test checks both ways make the
    same segments, and that the codes differ only where IfcOpenShell 0.9's engine misreports
    a curvature (a clockwise circle's sign, a polynomial spiral's end) or misplaces a
    Helmert curve's second half, and so marks a jump that is not there.
    """
    import ifcopenshell.api.alignment as al
    from ifcopenshell.api.alignment._create_geometric_representation import (
        _create_geometric_representation,
    )
    from ifcopenshell.api.alignment._map_alignment_segment import _map_alignment_segment

    _create_geometric_representation(f, a)
    for layout, kind in (
        (al.get_horizontal_layout(a), "horizontal"),
        (al.get_vertical_layout(a), "vertical"),
    ):
        ends = [*curvatures[kind], (0.0, 0.0)]  # the closing segment is straight
        segments = al.get_alignment_segment_nest(layout).RelatedObjects
        assert len(segments) == len(ends)
        out = []
        for i, segment in enumerate(segments):
            mapped = [m for m in _map_alignment_segment(f, layout, segment) if m]
            for j, m in enumerate(mapped):
                if i == len(segments) - 1:
                    m.Transition = "DISCONTINUOUS"
                elif j < len(mapped) - 1 or np.isclose(ends[i + 1][0], ends[i][1]):
                    m.Transition = "CONTSAMEGRADIENTSAMECURVATURE"
                else:
                    m.Transition = "CONTSAMEGRADIENT"
                out.append(m)
        al.get_layout_curve(layout).Segments = out


def _write_horizontal(f: Any, a: Any, h: HorizontalAlignment) -> list[tuple[float, float]]:
    """The horizontal layout's segments; returns each one's start and end curvature."""
    import ifcopenshell.api.alignment as al

    parameters = [
        f.createIfcAlignmentHorizontalSegment(
            StartPoint=f.createIfcCartesianPoint((float(h.x0[i]), float(h.y0[i]))),
            StartDirection=float(h.theta0[i]),
            StartRadiusOfCurvature=_radius(seg.start_curvature_1pm),
            EndRadiusOfCurvature=_radius(seg.end_curvature_1pm),
            SegmentLength=float(seg.length_m),
            PredefinedType=IFC_TYPE_OF_KIND[seg.kind],
        )
        for i, seg in enumerate(h.segments)
    ]
    last = _nest_layout(f, al.get_horizontal_layout(a), parameters)
    x, y, th, _ = h.end_state()
    last.StartPoint.Coordinates = (x, y)
    last.StartDirection = th
    return [(s.start_curvature_1pm, s.end_curvature_1pm) for s in h.segments]


def _axis_curve(a: Any, kind: str) -> Any:
    for rep in a.Representation.Representations:
        for item in rep.Items:
            if item.is_a() == kind:
                return item
    raise AssertionError(f"IfcOpenShell made no {kind}")


def _place_helmert_halves(curve: Any, h: HorizontalAlignment) -> None:
    """Place each Helmert curve's second half at the exact midpoint.

    IfcOpenShell 0.9 places it where its own series puts the first half's end, ~1e-4 m and
    ~6e-6 rad off over a 30 m curve; the midpoint and heading are exact here.
    """
    k = 0
    for i, seg in enumerate(h.segments):
        if seg.kind != "helmert":
            k += 1
            continue
        mid = h.evaluate(np.array([h.u0[i] + 0.5 * seg.length_m]))
        th = float(mid.heading_rad[0])
        placement = curve.Segments[k + 1].Placement
        placement.Location.Coordinates = (float(mid.x_m[0]), float(mid.y_m[0]))
        placement.RefDirection.DirectionRatios = (math.cos(th), math.sin(th))
        k += 2


def _write_vertical(f: Any, a: Any, data: AlignmentData) -> list[tuple[float, float]]:
    """The vertical layout's segments; returns each one's start and end z''."""
    import ifcopenshell.api.alignment as al

    profile = VerticalProfile(data.vertices, "parabolic")
    edges = profile.edges
    parameters, curvatures = [], []
    for i in range(len(edges) - 1):
        ua, ub = float(edges[i]), float(edges[i + 1])
        if ub - ua <= 0:
            continue
        za, g1, c1 = (float(v[0]) for v in profile.evaluate(np.array([ua]), "right", 2))
        _, g2, c2 = (float(v[0]) for v in profile.evaluate(np.array([ub]), "left", 2))
        curvatures.append((c1, c2))
        if i in profile.circles:
            kind, radius = "CIRCULARARC", profile.circles[i][2] * profile.circles[i][3]
        elif profile.coef[i, 2] != 0.0:
            kind, radius = "PARABOLICARC", (ub - ua) / (g2 - g1)
        else:
            kind, radius, g2 = "CONSTANTGRADIENT", 0.0, g1
        parameters.append(
            f.createIfcAlignmentVerticalSegment(
                StartDistAlong=ua,
                HorizontalLength=ub - ua,
                StartHeight=za,
                StartGradient=g1,
                EndGradient=g2,
                RadiusOfCurvature=radius if kind != "CONSTANTGRADIENT" else None,
                PredefinedType=kind,
            )
        )
    last = _nest_layout(f, al.get_vertical_layout(a), parameters)
    L = float(edges[-1])
    z, g = (float(v[0]) for v in profile.evaluate(np.array([L]), "left", 1))
    last.StartDistAlong, last.StartHeight, last.StartGradient, last.EndGradient = L, z, g, g
    return curvatures


def _write_cant(f: Any, layout: Any, data: AlignmentData) -> None:
    """The cant layout's segments, one per bank row (a chain's rows included: alignment_of)."""
    import ifcopenshell.guid

    d = RAIL_HEAD_DISTANCE_M
    rows = list(data.bank)
    L = data.length_m
    if rows[0][0] > 0:
        rows.insert(0, (0.0, rows[0][1], "linear"))
    if rows[-1][0] < L:
        rows.append((L, rows[-1][1], "linear"))

    guids = iter(_guids(len(rows)))  # one a segment (len(rows) - 1 and the closing one)

    def segment(ua: float, length: float, a0: float, a1: float, kind: str) -> Any:
        p = _create(
            f,
            "IfcAlignmentCantSegment",
            StartDistAlong=ua,
            HorizontalLength=length,
            StartCantLeft=0.5 * d * math.sin(a0),
            EndCantLeft=0.5 * d * math.sin(a1) if kind != "CONSTANTCANT" else None,
            StartCantRight=-0.5 * d * math.sin(a0),
            EndCantRight=-0.5 * d * math.sin(a1) if kind != "CONSTANTCANT" else None,
            PredefinedType=kind,
        )
        return _create(f, "IfcAlignmentSegment", GlobalId=next(guids), DesignParameters=p)

    made = []
    for (ua, a0, _), (ub, a1, shape) in itertools.pairwise(rows):
        kind = "CONSTANTCANT" if a0 == a1 else CANT_TYPE_OF_SHAPE[shape]
        made.append(segment(ua, ub - ua, a0, a1, kind))
    made.append(segment(L, 0.0, rows[-1][1], rows[-1][1], "CONSTANTCANT"))
    # the nesting ifcopenshell.api.nest.assign_object makes, without its per-object checks
    # (1.6 s for the 25 km line's chains of linear cant ramps)
    f.createIfcRelNests(
        GlobalId=ifcopenshell.guid.new(), RelatingObject=layout, RelatedObjects=made
    )
