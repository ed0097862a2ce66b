"""Guideways in and out of IFC 4.3 and LandXML 1.2, chosen by file suffix (docs/interchange.md).

:func:`convert` writes any guideway as ``.toml``, ``.ifc`` or ``.xml`` and returns one note
per thing the target cannot say exactly. Reading is :mod:`atn_viz.io.guideway_file`'s
(every guideway file, whatever its suffix), so the imports run one way: this module on it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from atn_viz.errors import InputError
from atn_viz.geometry.guideway import Guideway
from atn_viz.io.alignment import document_of
from atn_viz.io.guideway_file import INTERCHANGE_SUFFIXES, alignment_document, load_guideway

# INTERCHANGE_SUFFIXES and alignment_document are guideway_file's (reading); the editor,
# which reads and writes, finds them here beside the writers
__all__ = [
    "INTERCHANGE_SUFFIXES",
    "SUFFIXES",
    "alignment_document",
    "convert",
    "guideway_bytes",
    "write_guideway",
]

#: every suffix a guideway is written in (``.toml`` is atn-viz's own)
SUFFIXES = (".toml", *INTERCHANGE_SUFFIXES)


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

        site = ["the site's terrain and zones are not written (its columns, beam and CRS are)"]
        return [*write_ifc(guideway, out), *(site if guideway.site is not None else [])]
    if suffix == ".xml":
        from atn_viz.io.landxml import write_landxml

        site = ["LandXML keeps the alignment only: the site ([site], [columns]) is not written"]
        return [*write_landxml(guideway, out), *(site if guideway.site is not None else [])]
    from atn_viz.io.alignment import alignment_of
    from atn_viz.io.output import write_text_atomically
    from atn_viz.io.toml_writer import dumps

    notes: list[str] = []
    if document is None:
        data, _ = alignment_of(guideway, for_interchange=False)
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

    if source.resolve() == out.resolve():
        raise InputError("the output would overwrite the input", str(out), "OUT")
    guideway = load_guideway(source, alignment)
    document = None
    if source.suffix.lower() == ".toml" and out.suffix.lower() == ".toml":
        document = read_toml(source)
    return [*guideway.notes, *write_guideway(guideway, out, document)]
