"""The editor's state: the design document, its last valid guideway, undo/redo, autosave.

Pure logic, no viser: every GUI callback calls one method here, and the app redraws what
:attr:`EditorState.version` says changed. An edit that makes the layout impossible keeps
the edited document (nothing is lost) and the last valid guideway (nothing breaks), and
records which point is at fault.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from atn_viz import tolerances as tol
from atn_viz.errors import InputError
from atn_viz.geometry.criteria import Criteria
from atn_viz.geometry.guideway import Guideway
from atn_viz.geometry.validation import Check, Report, validate
from atn_viz.io.fields import parse_toml, read_toml
from atn_viz.io.guideway_file import guideway_from_dict
from atn_viz.io.interchange import INTERCHANGE_SUFFIXES, alignment_document, guideway_bytes
from atn_viz.io.toml_writer import dumps

#: while a point is dragged the validator samples this coarsely (joints always, both sides);
#: the full 0.25 m check runs when the drag ends
DRAG_VALIDATION_STEP_M = 1.0
#: uploads larger than this are refused
MAX_UPLOAD_BYTES = 5 * 1024 * 1024
UNDO_DEPTH = 200
AUTOSAVE_SUFFIX = ".autosave.toml"
CRITERIA_KEYS = (
    "design_speed_mps",
    "max_lateral_accel_mps2",
    "max_tilt_deg",
    "max_lateral_jerk_mps3",
    "max_roll_rate_degps",
    "max_roll_accel_degps2",
    "max_grade",
    "max_vertical_accel_mps2",
    "max_accel_mps2",
    "max_decel_mps2",
    "max_jerk_mps3",
    "line_speed_mps",
)


@dataclass
class Problem:
    """Why the current document is not the guideway on screen."""

    message: str
    point: int | None  # the offending PI, when the error names one


@dataclass
class EditorState:
    """The design being edited.

    Parameters
    ----------
    doc : dict
        The guideway document (what its TOML file holds).
    path : Path, optional
        Where it came from; the autosave goes beside it (else into ``workdir``).
    """

    doc: dict[str, Any]
    path: Path | None = None
    workdir: Path = field(default_factory=Path.cwd)
    guideway: Guideway | None = None
    report: Report | None = None
    problem: Problem | None = None
    version: int = 0
    undo_stack: list[dict[str, Any]] = field(default_factory=list)
    redo_stack: list[dict[str, Any]] = field(default_factory=list)
    autosave_enabled: bool = True
    validate_step_m: float | None = None
    #: an uploaded document may name only these files (``None``: the operator's own file)
    allowed_files: frozenset[Path] | None = None
    #: what reading an IFC or LandXML design could not say exactly (empty for TOML)
    notes: list[str] = field(default_factory=list)
    #: the site's checks of the guideway on screen (docs/site.md), ``None`` without a site
    site_report: Any = None
    #: set by the app while a point is dragged: a rebuild leaves validation for later
    #: (:meth:`revalidate`), and :attr:`report` is the last guideway's until then
    defer_validation: bool = False
    #: the report (and site report) belong to an earlier guideway than the one on screen
    report_stale: bool = False

    # -- construction -------------------------------------------------------------------
    @classmethod
    def open(cls, path: Path, alignment: str | None = None, **kwargs: Any) -> EditorState:
        """Open a guideway file: ``.toml``, or one alignment of an ``.ifc`` / ``.xml`` file
        (read-only segments). Raises :class:`InputError` when it is not a valid one."""
        path = Path(path)
        notes: list[str] = []
        if path.suffix.lower() in INTERCHANGE_SUFFIXES:
            doc, notes = alignment_document(path, alignment)
        else:
            doc = read_toml(path)
        state = cls(doc, path, notes=notes, **kwargs)
        state._rebuild()
        if state.guideway is None:
            assert state.problem is not None
            raise InputError(state.problem.message, str(path))
        return state

    @property
    def editable(self) -> bool:
        """Only control-point layouts are edited; segments and point tables are read-only."""
        return "pi" in self.doc

    @property
    def points(self) -> list[dict[str, Any]]:
        return list(self.doc.get("pi", []))

    @property
    def source(self) -> str:
        return str(self.path) if self.path else "<editor>"

    @property
    def base_dir(self) -> Path:
        return self.path.parent if self.path else self.workdir

    @property
    def autosave_path(self) -> Path:
        if self.path is not None:
            return self.path.with_name(self.path.stem + AUTOSAVE_SUFFIX)
        return self.workdir / ("atn-viz-design" + AUTOSAVE_SUFFIX)

    # -- rebuilding ---------------------------------------------------------------------
    def _rebuild(self, fresh: bool = False) -> bool:
        """Build the guideway from the document; keep the last valid one on failure.

        While a drag is on (:attr:`defer_validation`) the guideway on screen is handed to
        the build, which lays again only the horizontal pieces the move changed (equal to a
        fresh build to rounding, ~1e-12 m); the drag's end builds it afresh
        (:meth:`end_gesture`), so rounding does not add up over drags.
        """
        previous = self.guideway if self.defer_validation and not fresh else None
        try:
            g = guideway_from_dict(
                copy.deepcopy(self.doc), self.source, self.base_dir, self.allowed_files, previous
            )
        except InputError as exc:
            self.problem = Problem(exc.one_line(), _point_index(exc))
            self.version += 1
            return False
        self.guideway = g
        self._built_on_previous = previous is not None
        self.problem = None
        if self.defer_validation:
            self.report_stale = True
        else:
            self.report, self.report_stale = self._validate(g), False
        self.version += 1
        return True

    def _validate(self, g: Guideway) -> Report:
        step = tol.VALIDATION_STEP_M if self.validate_step_m is None else self.validate_step_m
        report = validate(g, step_m=step)
        self.site_report = None
        if g.site is not None:  # the clearances and columns, at the same step (docs/site.md)
            from atn_viz.site.checks import check_site
            from atn_viz.site.model import Site

            assert isinstance(g.site, Site)
            try:
                self.site_report = check_site(g, g.site, step)
                report.checks += self.site_report.checks
            except InputError as exc:  # no placement of the columns: shown as the span check
                report.checks.append(Check("span", False, None, None, None, exc.one_line()))
        return report

    def revalidate(self) -> None:
        """Validate the guideway on screen again at the current step (after a drag ends)."""
        if self.guideway is not None:
            self.report, self.report_stale = self._validate(self.guideway), False
            self.version += 1

    def begin_gesture(self) -> None:
        """A drag starts: its many moves become one undo step and one autosave."""
        self._gesture, self._gesture_pushed = True, False

    def end_gesture(self) -> None:
        """The drag ended: autosave what it changed, once; a guideway built on the one
        before it is built afresh (validation left to :meth:`revalidate`, which follows)."""
        changed = self._gesture and self._gesture_pushed
        self._gesture = self._gesture_pushed = False
        if changed:
            self.autosave()
        if self._built_on_previous:
            deferred, self.defer_validation = self.defer_validation, True
            try:
                self._rebuild(fresh=True)
            finally:
                self.defer_validation = deferred

    _gesture = False
    _gesture_pushed = False
    _built_on_previous = False

    def _edit(self, change: Any) -> bool:
        """Apply ``change(doc)`` to a copy, push undo, rebuild, autosave (within a gesture:
        undo is pushed by its first edit and the autosave waits for its end)."""
        if not self.editable:
            self.problem = Problem(
                "this layout is read-only in the editor (only [[pi]] layouts are edited)", None
            )
            self.version += 1
            return False
        before = self.doc  # never changed in place once replaced: the undo stack keeps it
        new = copy.deepcopy(self.doc)
        change(new)
        if new == before:
            return True
        if not self._gesture_pushed:
            self.undo_stack.append(before)
            del self.undo_stack[:-UNDO_DEPTH]
            self.redo_stack.clear()
            self._gesture_pushed = self._gesture
        self.doc = new
        ok = self._rebuild()
        if not self._gesture:
            self.autosave()
        return ok

    # -- edits --------------------------------------------------------------------------
    def move_point(self, i: int, position_m: tuple[float, float, float]) -> bool:
        """Move PI ``i`` (the gizmo's drag); returns False when the layout became impossible."""
        if not all(math.isfinite(v) for v in position_m):
            self.problem = Problem(f"pi[{i}]: position must be finite", i)
            self.version += 1
            return False

        def change(doc: dict[str, Any]) -> None:
            doc["pi"][i]["position_m"] = [float(v) for v in position_m]

        return self._edit(change)

    def set_point(self, i: int, **values: float | None) -> bool:
        """Set ``radius_m``, ``spiral_m`` or ``vertical_curve_m`` of PI ``i`` (None removes it)."""
        allowed = {"radius_m", "spiral_m", "vertical_curve_m"}
        unknown = set(values) - allowed
        if unknown:
            raise ValueError(f"unknown PI field {sorted(unknown)[0]}")

        def change(doc: dict[str, Any]) -> None:
            for k, v in values.items():
                if v is None:
                    doc["pi"][i].pop(k, None)
                else:
                    doc["pi"][i][k] = float(v)

        return self._edit(change)

    def _refuse_read_only(self) -> bool:
        self.problem = Problem(
            "this layout is read-only in the editor (only [[pi]] layouts are edited)", None
        )
        self.version += 1
        return False

    def add_point_after(self, i: int) -> bool:
        """A new PI halfway to the next one (or beyond the last, along the last leg)."""
        if not self.editable:
            return self._refuse_read_only()
        pts = self.points
        n = len(pts)
        a = pts[i]["position_m"]
        if i + 1 < n or self.doc.get("closed", False):
            b = pts[(i + 1) % n]["position_m"]
            new = [0.5 * (a[k] + b[k]) for k in range(3)]
        else:
            prev = pts[i - 1]["position_m"] if i > 0 else [a[0] - 100.0, a[1], a[2]]
            new = [2 * a[k] - prev[k] for k in range(3)]

        def change(doc: dict[str, Any]) -> None:
            template = {k: v for k, v in doc["pi"][i].items() if k != "position_m"}
            if "radius_m" not in template:
                template = {"radius_m": 100.0, "spiral_m": 40.0, "vertical_curve_m": 40.0}
            doc["pi"].insert(i + 1, {"position_m": new, **template})

        return self._edit(change)

    def delete_point(self, i: int) -> bool:
        if not self.editable:
            return self._refuse_read_only()
        if len(self.points) <= (3 if self.doc.get("closed", False) else 2):
            self.problem = Problem("cannot delete: the layout needs its remaining points", i)
            self.version += 1
            return False

        def change(doc: dict[str, Any]) -> None:
            del doc["pi"][i]

        return self._edit(change)

    def set_criteria(self, **values: float | None) -> bool:
        """Set design criteria; ``None`` removes one (no design speed: limits skipped)."""
        unknown = set(values) - set(CRITERIA_KEYS)
        if unknown:
            raise ValueError(f"unknown criterion {sorted(unknown)[0]}")

        def change(doc: dict[str, Any]) -> None:
            crit = doc.setdefault("criteria", {})
            for k, v in values.items():
                if v is None:
                    crit.pop(k, None)
                else:
                    crit[k] = float(v)
            if not crit:
                del doc["criteria"]

        if not self.editable:  # criteria are design settings: allowed on read-only layouts
            change(self.doc)
            return self._rebuild()
        return self._edit(change)

    def criteria(self) -> Criteria:
        """The criteria the open document says (defaults where it says nothing)."""
        g = self.guideway
        return g.criteria if g is not None and isinstance(g.criteria, Criteria) else Criteria()

    def undo(self) -> bool:
        if not self.undo_stack:
            return False
        self.redo_stack.append(copy.deepcopy(self.doc))
        self.doc = self.undo_stack.pop()
        self._rebuild()
        self.autosave()
        return True

    def redo(self) -> bool:
        if not self.redo_stack:
            return False
        self.undo_stack.append(copy.deepcopy(self.doc))
        self.doc = self.redo_stack.pop()
        self._rebuild()
        self.autosave()
        return True

    # -- files --------------------------------------------------------------------------
    def to_toml(self) -> str:
        return dumps(self.doc)

    def load_bytes(self, name: str, content: bytes, files: frozenset[Path] = frozenset()) -> None:
        """Replace the design with an uploaded TOML file, which may name only ``files``
        (the files uploaded with it; none for a plain upload), or with the first alignment of
        an uploaded ``.ifc`` / ``.xml`` file (its reading notes go to :attr:`notes`).

        Raises
        ------
        InputError
            Too large, not a guideway format, not UTF-8, or not a valid guideway; the
            design is unchanged.
        """
        if len(content) > MAX_UPLOAD_BYTES:
            raise InputError(f"upload of {len(content) / 1e6:.1f} MB refused (limit 5 MB)", name)
        suffix = Path(name).suffix.lower()
        notes: list[str] = []
        if suffix in INTERCHANGE_SUFFIXES:
            doc, notes = _uploaded_alignment(name, content)
        elif suffix == ".toml":
            try:
                text = content.decode("utf-8-sig")
            except UnicodeDecodeError:
                raise InputError("not UTF-8 text", name) from None
            doc = parse_toml(text, name)
        else:
            raise InputError(
                "only .toml, .ifc and .xml guideway files (and .csv point tables) are accepted",
                name,
            )
        files = frozenset(f.resolve() for f in files)
        guideway_from_dict(copy.deepcopy(doc), name, self.base_dir, files)  # check, then replace
        self.allowed_files = files
        self.notes = notes
        self.undo_stack.append(copy.deepcopy(self.doc))
        self.redo_stack.clear()
        self.doc = doc
        self._rebuild()
        self.autosave()

    def export_bytes(self, suffix: str) -> tuple[bytes, list[str]]:
        """The design as an ``.ifc`` or ``.xml`` file's bytes, with what that format could
        not say exactly; refused while the layout is impossible (the TOML download keeps
        the edited document)."""
        if self.problem is not None or self.guideway is None:
            raise InputError(
                "the layout is impossible; fix it first (the .toml download keeps your edits)",
                self.source,
            )
        return guideway_bytes(self.guideway, suffix)

    def save(self, path: Path) -> Path:
        """Write the document as TOML (temporary file, then rename)."""
        from atn_viz.io.output import write_text_atomically

        return write_text_atomically(Path(path), self.to_toml())

    def autosave(self) -> Path | None:
        """Write the current document beside the opened file (every change calls this)."""
        if not self.autosave_enabled:
            return None
        return self.save(self.autosave_path)

    def pending_restore(self) -> dict[str, Any] | None:
        """The autosaved document, if there is one that differs from what is open."""
        p = self.autosave_path
        if not p.is_file():
            return None
        try:
            doc = read_toml(p)
        except InputError:  # an unreadable autosave is not offered
            return None
        return doc if doc != self.doc else None

    def restore(self) -> bool:
        """Take the autosaved document back (undoable)."""
        doc = self.pending_restore()
        if doc is None:
            return False
        self.undo_stack.append(copy.deepcopy(self.doc))
        self.redo_stack.clear()
        self.doc = doc
        self._rebuild()
        return True


def _uploaded_alignment(name: str, content: bytes) -> tuple[dict[str, Any], list[str]]:
    """The first alignment of an uploaded IFC or LandXML file (read from a scratch copy;
    errors name the uploaded file, not the copy)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="atn-viz-upload-") as tmp:
        copy_path = Path(tmp) / ("upload" + Path(name).suffix.lower())
        copy_path.write_bytes(content)
        try:
            return alignment_document(copy_path, first=True)
        except InputError as exc:
            message = exc.message.replace(str(copy_path), name)
            raise InputError(message, name, exc.key) from None


def _point_index(exc: InputError) -> int | None:
    """The first ``pi[i]`` an error names (its key first, then its message)."""
    for text in (exc.key or "", exc.message):
        m = re.search(r"pi\[(\d+)\]", text)
        if m:
            return int(m.group(1))
    return None
