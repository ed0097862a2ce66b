"""Reading guideway files into :class:`Guideway`: TOML (docs/formats.md, "Guideway file"),
and one alignment of an IFC 4.3 or LandXML 1.2 file (docs/interchange.md).

Every key is checked; errors name the file and the key path and exit with status 2.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from atn_viz import limits
from atn_viz.errors import InputError
from atn_viz.geometry.bank import BankProfile
from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.guideway import FRAME_KINDS, AnalyticLayout, Guideway, TableLayout
from atn_viz.geometry.horizontal import (
    SEGMENT_KINDS,
    TRANSITION_SHAPES,
    HorizontalAlignment,
    Segment,
)
from atn_viz.geometry.pi_layout import SPIRAL_KINDS, ControlPoint, solve_points
from atn_viz.geometry.point_table import SPLINE_DEGREES, PointSpline
from atn_viz.geometry.transitions import SHAPES
from atn_viz.geometry.vertical import CURVE_KINDS, Vertex, VerticalProfile
from atn_viz.io.fields import Fields, read_input_text, read_toml

if TYPE_CHECKING:
    from atn_viz.io.alignment import AlignmentData

#: a closed segment layout must meet its start this closely to be accepted
CLOSURE_INPUT_M = 1e-6
CLOSURE_INPUT_RAD = 1e-6
#: a [[pvi]] or [[bank]] row this close to an end of the alignment is on that end
#: (design tools round their stations; a vertex 1 mm from the end would make a wild grade)
END_SNAP_M = 1e-3
#: suffixes of the interchange formats (``.toml`` is atn-viz's own)
INTERCHANGE_SUFFIXES = (".ifc", ".xml")


def load_guideway(path: str | Path, alignment: str | None = None) -> Guideway:
    """Read and build a guideway file: TOML, or IFC 4.3 (``.ifc``) and LandXML 1.2 (``.xml``)
    (docs/interchange.md), whose ``alignment`` names one of several.

    Raises
    ------
    InputError
        One line naming the file and the key for anything malformed or impossible.
    """
    path = Path(path)
    if path.suffix.lower() in INTERCHANGE_SUFFIXES:
        document, notes = alignment_document(path, alignment)
        guideway = guideway_from_dict(document, source=str(path), base_dir=path.parent)
        guideway.notes = tuple(notes)
        return guideway
    if alignment is not None:
        raise InputError("alignment names one of an IFC or LandXML file's alignments", str(path))
    return guideway_from_dict(read_toml(path), source=str(path), base_dir=path.parent)


def read_alignments(path: Path) -> list[tuple[AlignmentData, list[str]]]:
    """Every alignment of an ``.ifc`` or ``.xml`` file, with its reading notes."""
    if path.suffix.lower() == ".ifc":
        from atn_viz.io.ifc import read_ifc

        return read_ifc(path)
    from atn_viz.io.landxml import read_landxml

    return read_landxml(path)


def alignment_document(
    path: Path, alignment: str | None = None, first: bool = False
) -> tuple[dict[str, Any], list[str]]:
    """One alignment of an interchange file as a guideway document, with its reading notes.

    ``alignment`` names it (the only one when None); ``first`` opens the first alignment of
    a file with several (the editor's upload, which has no ``--alignment`` to ask with) and
    says so in a note.
    """
    found = read_alignments(path)
    notes: list[str] = []
    if first and alignment is None and len(found) > 1:
        others = ", ".join(repr(d.name) for d, _ in found[1:6]) + (" …" if len(found) > 6 else "")
        notes.append(
            f"the file has {len(found)} alignments; opened {found[0][0].name!r} (also {others})"
        )
        alignment = found[0][0].name
    data, reading = _pick(found, alignment, str(path))
    from atn_viz.io.alignment import document_of  # (an interchange file's, not TOML's)

    return document_of(data), [*notes, *reading]


def _pick(
    found: list[tuple[AlignmentData, list[str]]], name: str | None, source: str
) -> tuple[AlignmentData, list[str]]:
    """The alignment called ``name``; the only one when ``name`` is None."""
    names = [d.name for d, _ in found]
    shown = ", ".join(repr(n) for n in names[:20]) + (" …" if len(names) > 20 else "")
    if name is None:
        if len(found) == 1:
            return found[0]
        raise InputError(
            f"the file has {len(found)} alignments; choose one with --alignment NAME "
            f'(or alignment = "NAME" in a scenario): {shown}',
            source,
            "alignment",
        )
    for item in found:
        if item[0].name == name:
            return item
    raise InputError(f"no alignment named {name[:80]!r}; the file has {shown}", source, "alignment")


def guideway_from_dict(
    data: dict,
    source: str = "<guideway>",
    base_dir: Path | None = None,
    allowed_files: frozenset[Path] | None = None,
    previous: Guideway | None = None,
) -> Guideway:
    """Build a guideway from a parsed document.

    Parameters
    ----------
    base_dir : Path, optional
        Where file references (``[points] csv``) are resolved; default the working folder.
    allowed_files : frozenset of Path, optional
        For documents from elsewhere (an upload): the only files a reference may name
        (resolved paths); ``None`` allows any, as for the operator's own files.
    previous : Guideway, optional
        A guideway this document is an edit of (the editor's, before a move): the pieces of
        its horizontal chain the edit leaves alone are taken from it, not laid again
        (:class:`HorizontalAlignment`'s ``previous``).
    """
    top = Fields(data, source)
    try:
        return _build(top, source, base_dir or Path.cwd(), allowed_files, previous)
    except InputError as exc:
        if exc.source:
            raise
        raise exc.located(source) from None


def _build(
    top: Fields,
    source: str,
    base_dir: Path,
    allowed_files: frozenset[Path] | None,
    previous: Guideway | None = None,
) -> Guideway:
    name = top.take_str("name", Path(source).stem)
    closed = top.take_bool("closed", False)
    frame = top.take_str("frame", "vertical", FRAME_KINDS)
    curve_kind = top.take_str("vertical_curve_kind", "smooth", CURVE_KINDS)
    start_station = top.take_float(
        "start_station_m", 0.0, minimum=-limits.MAX_COORDINATE_M, maximum=limits.MAX_COORDINATE_M
    )
    criteria = _criteria(top.take_table("criteria"))
    layouts = [k for k in ("segments", "pi", "points") if top.has(k)]
    if top.has("start") and "segments" not in layouts:
        raise top.error("start", "[start] goes with [[segments]], which are missing")
    if len(layouts) != 1:
        found = ", ".join(layouts) or "none"
        raise top.error(
            None, f"exactly one layout is needed: [[segments]], [[pi]] or [points] (found {found})"
        )
    kind = layouts[0]
    bank = _bank(top.take_tables("bank"), start_station)
    points: list[ControlPoint] = []
    curves = []
    layout: AnalyticLayout | TableLayout
    files = [source]
    if kind == "segments":
        layout = _segments_layout(top, closed, curve_kind, bank, start_station)
    elif kind == "pi":
        if top.has("pvi"):
            raise top.error("pvi", "not used with [[pi]]: elevations come from each point's z")
        points = [_control_point(f) for f in top.take_tables("pi")]
        try:
            solution = solve_points(points, closed)
        except InputError as exc:
            raise exc.located(source) from None
        before = previous.layout if previous is not None else None
        horizontal = HorizontalAlignment(
            solution.start_xy_m,
            solution.heading_rad,
            solution.segments,
            before.horizontal if isinstance(before, AnalyticLayout) else None,
        )
        _check_route_meets_points(top, horizontal, points, closed)
        profile = VerticalProfile(solution.vertices, curve_kind)
        layout = AnalyticLayout(horizontal, profile, bank)
        curves = solution.curves
    else:
        if top.has("pvi"):
            raise top.error("pvi", "not used with [points]: elevations come from the table")
        table = top.take_table("points", required=True)
        assert table is not None
        csv_path = _referenced_file(table, "csv", base_dir, allowed_files)
        degree = int(table.take_float("degree", 5.0))
        if degree not in SPLINE_DEGREES or degree != table.data.get("degree", 5):
            raise table.error(
                "degree", f"expected one of {SPLINE_DEGREES}, got {table.data.get('degree')!r}"
            )
        table.done()
        pts, param = read_point_csv(csv_path)
        files.append(str(csv_path))
        try:
            layout = TableLayout(PointSpline(pts, closed, param, degree), bank)
        except InputError as exc:
            raise exc.located(str(csv_path)) from None
        except (ValueError, np.linalg.LinAlgError) as exc:  # scipy's spline refuses the table
            raise InputError(f"no spline through these points ({exc})", str(csv_path)) from None
    beyond = np.flatnonzero(bank.stations > layout.horizontal_length_m + END_SNAP_M)
    if beyond.size:
        raise top.error(
            f"bank[{int(beyond[0])}].station_m",
            f"must lie on the alignment [0, {layout.horizontal_length_m:.6g}] m "
            "(stations are horizontal distances)",
        )
    if closed and bank.bank.size and bank.bank[0] != bank.bank[-1]:
        raise top.error("bank", "a closed guideway must end with the bank it starts with")
    if not layout.length_m <= limits.MAX_LENGTH_M:
        raise top.error(
            kind,
            f"the guideway is {layout.length_m:.4g} m long; at most {limits.MAX_LENGTH_M:g} m "
            "(split a longer route into several guideways)",
        )
    site_keys = any(top.has(k) for k in ("site", "columns", "column"))
    if not site_keys:
        top.done()
    guideway = Guideway(
        name=name,
        layout=layout,
        closed=closed,
        frame=frame,
        source=source,
        kind=kind,
        criteria=criteria,
        points=points,
        curves=curves,
        files=tuple(files),
        start_station_m=start_station,
    )
    if site_keys:  # the site needs the route: read after it (docs/site.md)
        from atn_viz.io.site_file import read_site

        site = read_site(top, guideway, base_dir, allowed_files)
        top.done()
        guideway.site = site
        guideway.files = (*guideway.files, *site.files)
    return guideway


def _referenced_file(
    f: Fields, key: str, base_dir: Path, allowed_files: frozenset[Path] | None
) -> Path:
    """The file a key names, relative to the document's folder; confined to
    ``allowed_files`` when the document came from elsewhere (no absolute paths, no ``..``)."""
    name = f.take_str(key)
    path = base_dir / name
    if allowed_files is not None:
        parts = Path(name).parts
        if Path(name).is_absolute() or ".." in parts or path.resolve() not in allowed_files:
            raise f.error(
                key,
                "an uploaded guideway may name only files uploaded with it "
                "(upload the CSV point table itself)",
            )
    if not path.is_file():
        raise f.error(key, f"file not found: {path}")
    return path


def _criteria(table: Fields | None) -> Criteria:
    if table is None:
        return Criteria()
    defaults = Criteria()
    values: dict[str, float | None] = {}
    for name in defaults.__dataclass_fields__:
        values[name] = table.take_float(name, getattr(defaults, name), positive=True)
    table.done()
    try:
        return Criteria(**values)  # type: ignore[arg-type]
    except InputError as exc:  # max_tilt_deg ≥ 90: named with its table
        raise exc.located(table.source, table.prefix) from None


def _station(row: Fields, start_station: float) -> float:
    """A row's ``station_m`` as horizontal distance from the start of the alignment."""
    low = start_station
    station = row.take_float("station_m", minimum=low, maximum=low + limits.MAX_LENGTH_M)
    return station - start_station


def _bank(rows: list[Fields], start_station: float) -> BankProfile:
    stations, angles, shapes = [], [], []
    for row in rows:
        stations.append(_station(row, start_station))
        bank_deg = row.take_float("bank_deg", minimum=-45.0, maximum=45.0)
        angles.append(math.radians(bank_deg))
        shapes.append(row.take_str("shape", "cosine", SHAPES))
        row.done()
    return BankProfile(stations, angles, shapes)


def _segment(f: Fields) -> Segment:
    kind = f.take_str("kind", choices=SEGMENT_KINDS)
    length = _take_length(f, "length_m")
    if kind == "straight":
        seg = Segment.straight(length)
    elif kind == "arc":
        radius = float(_take_radius(f, "radius_m") or 0.0)
        turn = f.take_str("turn", choices=("left", "right"))
        seg = Segment.arc(length, (1.0 if turn == "left" else -1.0) / radius)
    else:
        assert kind in TRANSITION_SHAPES
        k_max = 1.0 / limits.MIN_RADIUS_M
        k0 = f.take_float("start_curvature_1pm", 0.0, minimum=-k_max, maximum=k_max)
        k1 = f.take_float("end_curvature_1pm", 0.0, minimum=-k_max, maximum=k_max)
        if k0 == k1:
            raise f.error("end_curvature_1pm", f"a {kind}'s curvature must change along it")
        seg = Segment.spiral(length, k0, k1, kind)
    f.done()
    return seg


def _segments_layout(
    top: Fields, closed: bool, curve_kind: str, bank: BankProfile, start_station: float
) -> AnalyticLayout:
    start = top.take_table("start", required=True)
    assert start is not None
    position = start.take_vector("position_m", 3, bound=limits.MAX_COORDINATE_M)
    heading = math.radians(start.take_float("heading_deg", 0.0))
    has_grade = start.has("grade")
    grade = start.take_float("grade", 0.0, minimum=-1.0, maximum=1.0)
    start.done()
    rows = top.take_tables("segments")
    if not rows:
        raise top.error("segments", "at least one [[segments]] entry is needed")
    segments = [_segment(f) for f in rows]
    horizontal = HorizontalAlignment((position[0], position[1]), heading, segments)
    L = horizontal.length_m
    pvi_rows = top.take_tables("pvi")
    if pvi_rows and has_grade:
        raise top.error("start.grade", "give either [start].grade or [[pvi]] rows, not both")
    start_z = position[2]
    vertices = [Vertex(0.0, start_z, 0.0, "the start")]
    end: Vertex | None = None
    for row in pvi_rows:
        station = _station(row, start_station)
        elevation = row.take_float(
            "elevation_m", minimum=-limits.MAX_COORDINATE_M, maximum=limits.MAX_COORDINATE_M
        )
        curve = _take_length(row, "curve_m", optional=True)
        pvi_kind = row.take_str("kind", "", CURVE_KINDS) if row.has("kind") else ""
        row.done()
        if end is not None:
            raise row.error("station_m", f"comes after the PVI at the end ({end.name})")
        at_start, at_end = station <= END_SNAP_M, station >= L - END_SNAP_M
        if station > L + END_SNAP_M:
            raise row.error("station_m", f"must lie on the alignment [0, {L:.6g}] m")
        if (at_start or at_end) and curve > 0.0:
            where = "start" if at_start else "end"
            raise row.error("curve_m", f"a PVI at the {where} of the alignment has no curve")
        if at_start:
            if len(vertices) > 1:
                raise row.error("station_m", "a PVI at the start must come first")
            _same_elevation(row, elevation, start_z, "[start].position_m[2]")
            vertices[0] = Vertex(0.0, elevation, 0.0, row.prefix)
        elif at_end:
            if closed:
                _same_elevation(row, elevation, start_z, "[start].position_m[2] (closed)")
            end = Vertex(L, elevation, 0.0, row.prefix)
        else:
            if station - vertices[-1].station_m < limits.MIN_LENGTH_M:
                raise row.error(
                    "station_m",
                    f"{station:.6g} m must lie at least {limits.MIN_LENGTH_M:g} m after "
                    f"{vertices[-1].name} ({vertices[-1].station_m:.6g} m)",
                )
            vertices.append(Vertex(station, elevation, curve, row.prefix, pvi_kind))
    if end is not None:
        end_z = end.elevation_m
    elif closed:
        end_z = start_z
        if not pvi_rows and grade != 0.0:
            raise top.error("start.grade", "a closed guideway without [[pvi]] rows must be level")
    elif pvi_rows:
        end_z = vertices[-1].elevation_m  # level after the last PVI
    else:
        end_z = start_z + grade * L
    vertices.append(end or Vertex(L, end_z, 0.0, "the end"))
    try:
        profile = VerticalProfile(vertices, curve_kind)
    except InputError as exc:
        raise exc.located(top.source) from None
    if closed:
        _check_closure(top, horizontal, position, heading, profile)
    return AnalyticLayout(horizontal, profile, bank)


def _check_route_meets_points(
    top: Fields, horizontal: HorizontalAlignment, points: list[ControlPoint], closed: bool
) -> None:
    """The laid-out route must end where the points say: at the last PI, or back at its
    start when closed (a safety net under the PI method's own checks)."""
    x, y, _, _ = horizontal.end_state()
    target = horizontal.x0[0], horizontal.y0[0]
    if not closed:
        target = points[-1].position_m[0], points[-1].position_m[1]
    gap = math.hypot(x - target[0], y - target[1])
    if not gap <= CLOSURE_INPUT_M:
        last = f"pi[{len(points) - 1}]"
        raise top.error(
            last,
            f"the laid-out route ends {gap:.4g} m from where it should; check radii and spirals",
        )


def _same_elevation(row: Fields, elevation: float, expected: float, what: str) -> None:
    """A PVI on an end of the alignment must agree with the elevation already given there."""
    if abs(elevation - expected) > CLOSURE_INPUT_M:
        raise row.error(
            "elevation_m",
            f"{elevation:.6g} m disagrees with {what} = {expected:.6g} m at the same station",
        )


def _check_closure(
    top: Fields,
    horizontal: HorizontalAlignment,
    position: tuple[float, ...],
    heading: float,
    profile: VerticalProfile,
) -> None:
    x, y, th, _ = horizontal.end_state()
    gap = math.hypot(x - position[0], y - position[1])
    turn = (th - heading + math.pi) % (2 * math.pi) - math.pi
    if gap > CLOSURE_INPUT_M or abs(turn) > CLOSURE_INPUT_RAD:
        raise top.error(
            "closed",
            f"the segments end {gap:.4g} m from the start, heading off by "
            f"{math.degrees(turn):.3g}°; closed = true needs them to meet",
        )
    if abs(profile.end_grade - profile.start_grade) > CLOSURE_INPUT_RAD:
        raise top.error(
            "pvi",
            f"closed = true: the grade at the end ({profile.end_grade:.4g}) differs from the "
            f"start ({profile.start_grade:.4g})",
        )


def _take_length(f: Fields, key: str, optional: bool = False) -> float:
    """A length within the limits; an ``optional`` one defaults to 0, which means "none"."""
    x = f.take_float(key, 0.0, nonnegative=True) if optional else f.take_float(key, positive=True)
    if optional and x == 0.0:
        return x
    if not limits.MIN_LENGTH_M <= x <= limits.MAX_LENGTH_M:
        raise f.error(
            key, f"must be between {limits.MIN_LENGTH_M:g} and {limits.MAX_LENGTH_M:g} m, got {x:g}"
        )
    return x


def _take_radius(f: Fields, key: str, optional: bool = False) -> float | None:
    """A radius of at least :data:`~atn_viz.limits.MIN_RADIUS_M` (``None``: optional, absent)."""
    if optional and not f.has(key):
        return f.take_float(key, None)
    r = f.take_float(key, positive=True)
    if r < limits.MIN_RADIUS_M:
        raise f.error(key, f"must be ≥ {limits.MIN_RADIUS_M:g} m, got {r:g}")
    return r


def _control_point(f: Fields) -> ControlPoint:
    pos = f.take_vector("position_m", 3, bound=limits.MAX_COORDINATE_M)
    radius = _take_radius(f, "radius_m", optional=True)
    spiral = _take_length(f, "spiral_m", optional=True)
    vcurve = _take_length(f, "vertical_curve_m", optional=True)
    spiral_kind = f.take_str("spiral_kind", "clothoid", tuple(SPIRAL_KINDS))
    f.done()
    try:
        return ControlPoint((pos[0], pos[1], pos[2]), radius, spiral, vcurve, spiral_kind)
    except InputError as exc:
        raise exc.located(f.source, f.prefix) from None


def read_point_csv(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Read a point table with columns ``x_m, y_m, z_m`` and optional ``s_m``."""
    import csv  # (only a point table needs it)

    source = str(path)
    text = read_input_text(path, "point table (CSV)")
    try:
        rows = list(csv.reader(line for line in text.splitlines() if line.strip()))
    except csv.Error as exc:  # a field beyond the csv module's limit, a NUL byte
        raise InputError(f"not a readable CSV table ({exc})", source) from None
    if not rows:
        raise InputError("point table is empty", source)
    if len(rows) - 1 > limits.MAX_ROWS:
        raise InputError(
            f"{len(rows) - 1} rows is more than {limits.MAX_ROWS} allowed", source, "rows"
        )
    header = [h.strip() for h in rows[0]]
    for col in ("x_m", "y_m", "z_m"):
        if col not in header:
            # the header is not echoed: the file may be anything the user pointed at
            raise InputError(
                f"missing column {col} (a point table has x_m, y_m, z_m)", source, "header"
            )
    unknown = [h for h in header if h not in ("x_m", "y_m", "z_m", "s_m")]
    if unknown:
        raise InputError(f"unknown column {unknown[0][:40]!r}", source, "header")
    repeated = [h for i, h in enumerate(header) if h in header[:i]]
    if repeated:
        raise InputError(f"column {repeated[0]} appears twice", source, "header")
    cols = {h: i for i, h in enumerate(header)}
    values = np.zeros((len(rows) - 1, len(header)))
    bound = limits.MAX_COORDINATE_M
    for r, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(f"expected {len(header)} values, got {len(row)}", source, f"row {r}")
        for c, cell in enumerate(row):
            try:
                v = float(cell)
            except ValueError:
                shown = cell.strip()[:40]
                raise InputError(
                    f"{header[c]}: not a number: {shown!r}", source, f"row {r}"
                ) from None
            if not math.isfinite(v):
                raise InputError(f"{header[c]}: not finite: {cell.strip()}", source, f"row {r}")
            if abs(v) > bound:
                raise InputError(f"{header[c]}: {v:g} is beyond ±{bound:g} m", source, f"row {r}")
            values[r - 2, c] = v
    pts = values[:, [cols["x_m"], cols["y_m"], cols["z_m"]]]
    param = values[:, cols["s_m"]] if "s_m" in cols else None
    _check_table_spacing(pts, source)
    return pts, param


def _check_table_spacing(pts: np.ndarray, source: str) -> None:
    """Neighbouring points at least :data:`~atn_viz.limits.MIN_LENGTH_M` apart, no steeper
    than :data:`~atn_viz.limits.MAX_GRADE` (a vertical run has no heading)."""
    if len(pts) < 2:
        return
    step = np.diff(pts, axis=0)
    chord = np.linalg.norm(step, axis=1)
    plan = np.linalg.norm(step[:, :2], axis=1)
    close = np.flatnonzero(chord < limits.MIN_LENGTH_M)
    if close.size:
        i = int(close[0])
        what = "repeats" if chord[i] < 1e-9 else f"is {chord[i]:.3g} m from"
        raise InputError(
            f"point {i + 2} {what} point {i + 1} (points at least {limits.MIN_LENGTH_M:g} m apart)",
            source,
            f"row {i + 3}",
        )
    steep = np.flatnonzero(np.abs(step[:, 2]) > limits.MAX_GRADE * plan)
    if steep.size:
        i = int(steep[0])
        raise InputError(
            f"points {i + 1} and {i + 2} rise {abs(step[i, 2]):.4g} m over {plan[i]:.4g} m in "
            f"plan; the steepest grade is {limits.MAX_GRADE:g}",
            source,
            f"row {i + 3}",
        )
