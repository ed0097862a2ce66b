"""``atn-viz convert IN OUT``: a guideway between ``.toml``, ``.ifc`` and ``.xml``, printing
what the target cannot say exactly (docs/interchange.md)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from atn_viz.cli.common import EXIT_OK, alignment_option
from atn_viz.errors import InputError

HELP = "a guideway from one format to another: .toml, .ifc, .xml (by suffix)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", type=Path, metavar="IN")
    p.add_argument("output", type=Path, metavar="OUT")
    alignment_option(p)


def run(args: argparse.Namespace) -> int:
    from atn_viz.io.interchange import SUFFIXES, convert

    for path, key in ((args.input, "IN"), (args.output, "OUT")):
        if path.suffix.lower() not in SUFFIXES:
            raise InputError(
                f"unknown format {path.suffix or '(no suffix)'!r}: use {', '.join(SUFFIXES)}",
                str(path),
                key,
            )
    started = time.perf_counter()
    notes = convert(args.input, args.output, args.alignment)
    for note in notes:
        print(f"inexact: {note}")
    took = time.perf_counter() - started
    print(f"wrote {args.output} ({len(notes)} inexact, {took:.2f} s)")
    return EXIT_OK
