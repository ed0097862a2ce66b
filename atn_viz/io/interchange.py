"""Guideways in and out of IFC 4.3 and LandXML 1.2, chosen by file suffix (docs/interchange.md).

:func:`load_alignment` reads one alignment of an ``.ifc`` or ``.xml`` file as a guideway;
:func:`convert` writes any guideway as ``.toml``, ``.ifc`` or ``.xml`` and returns one note
per thing the target cannot say exactly.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from atn_viz.errors import InputError
from atn_viz.geometry.guideway import Guideway
from atn_viz.io.alignment import AlignmentData, document_of

#: suffixes of the interchange formats (``.toml`` is atn-viz's own)
INTERCHANGE_SUFFIXES = (".ifc", ".xml")
SUFFIXES = (".toml", *INTERCHANGE_SUFFIXES)


def read_alignments(path: Path) -> list[tuple[AlignmentData, list[str]]]:
    """Every alignment of an ``.ifc`` or ``.xml`` file, with its reading notes."""
    if path.suffix.lower() == ".ifc":
        from atn_viz.io.ifc import read_ifc

        return read_ifc(path)
    from atn_viz.io.landxml import read_landxml

    return read_landxml(path)


def pick(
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


def alignment_document(
    path: Path, alignment: str | None = None, first: bool = False
) -> tuple[dict[str, Any], list[str]]:
    """One alignment of an interchange file as a guideway document, with its reading notes.

    ``first`` opens the first alignment of a file with several (the editor's upload, which
    has no ``--alignment`` to ask with) and says so in a note.
    """
    found = read_alignments(path)
    notes: list[str] = []
    if first and alignment is None and len(found) > 1:
        others = ", ".join(repr(d.name) for d, _ in found[1:6]) + (" …" if len(found) > 6 else "")
        notes.append(
            f"the file has {len(found)} alignments; opened {found[0][0].name!r} (also {others})"
        )
        alignment = found[0][0].name
    data, reading = pick(found, alignment, str(path))
    return document_of(data), [*notes, *reading]


def load_alignment(path: Path, alignment: str | None = None) -> Guideway:
    """One alignment of an interchange file as a guideway (its reading notes in ``notes``)."""
    from atn_viz.io.guideway_file import guideway_from_dict

    document, notes = alignment_document(path, alignment)
    guideway = guideway_from_dict(document, source=str(path), base_dir=path.parent)
    guideway.notes = tuple(notes)
    return guideway


def write_guideway(
    guideway: Guideway, out: Path, document: dict[str, Any] | None = None
) -> list[str]:
    """Write ``guideway`` in the format ``out``'s suffix names; returns the notes.

    ``document`` is the guideway document to write as ``.toml`` when the guideway came
    from one (kept as it is, PI layouts and all); otherwise its segments are written.
    """
    suffix = out.suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(
            f"unknown output format {out.suffix!r}: use {', '.join(SUFFIXES)}", str(out)
        )
    if suffix == ".ifc":
        from atn_viz.io.ifc import write_ifc

        return write_ifc(guideway, out)
    if suffix == ".xml":
        from atn_viz.io.landxml import write_landxml

        return write_landxml(guideway, out)
    from atn_viz.io.alignment import alignment_of
    from atn_viz.io.output import write_text_atomically
    from atn_viz.io.toml_writer import dumps

    notes: list[str] = []
    if document is None:
        data, _ = alignment_of(guideway, cant_as_sine=False)
        data.vertices = list(guideway.layout.profile.vertices)  # type: ignore[union-attr]
        kind = guideway.layout.profile.kind  # type: ignore[union-attr]
        document = document_of(data)
        document["vertical_curve_kind"] = kind
        if guideway.criteria is not None:
            document["criteria"] = {
                k: v for k, v in vars(guideway.criteria).items() if v is not None
            }
    write_text_atomically(out, dumps(document), key="out")
    return notes


def guideway_bytes(guideway: Guideway, suffix: str) -> tuple[bytes, list[str]]:
    """``guideway`` as the bytes of an ``.ifc`` or ``.xml`` file, with the writing notes
    (for downloads: written to a scratch folder of its own, then read back)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="atn-viz-") as tmp:
        out = Path(tmp) / f"guideway{suffix}"
        notes = write_guideway(guideway, out)
        return out.read_bytes(), notes


def convert(source: Path, out: Path, alignment: str | None = None) -> list[str]:
    """Read ``source`` (any format), write ``out``; reading and writing notes, in order."""
    from atn_viz.io.fields import read_toml
    from atn_viz.io.guideway_file import load_guideway

    if source.resolve() == out.resolve():
        raise InputError("the output would overwrite the input", str(out), "OUT")
    guideway = load_guideway(source, alignment)
    document = None
    if source.suffix.lower() == ".toml" and out.suffix.lower() == ".toml":
        document = read_toml(source)
    return [*guideway.notes, *write_guideway(guideway, out, document)]
