"""``atn-viz editor [GUIDEWAY]``: the viser web editor (apps/editor.py; the command line may
import the app, the library never does)."""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path
from types import ModuleType

from atn_viz.cli.common import EXIT_OK, alignment_option
from atn_viz.errors import InputError
from atn_viz.io.fields import file_problem

HELP = "the viser web editor: lay out, check and ride a guideway"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "guideway",
        type=Path,
        nargs="?",
        help="guideway: .toml, .ifc, .xml (default: the demo loop)",
    )
    alignment_option(p)
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 picks a free one)")


def run(args: argparse.Namespace) -> int:
    why = None if args.guideway is None else file_problem(args.guideway)
    if why:
        raise InputError(f"file {why}", str(args.guideway))
    check_port(args.port)
    editor_app().run_editor(args.guideway, host=args.host, port=args.port, alignment=args.alignment)
    return EXIT_OK


def check_port(port: int) -> None:
    if not 0 <= port <= 65535:
        raise InputError(f"must be 0..65535, got {port}", key="--port")


def editor_app() -> ModuleType:
    """The viser editor, ``apps/editor.py``: ``atn_viz._apps.editor`` in a wheel, else the
    checkout's ``apps.editor``."""
    try:
        return importlib.import_module("atn_viz._apps.editor")
    except ModuleNotFoundError as exc:
        if exc.name not in ("atn_viz._apps", "atn_viz._apps.editor"):
            raise
    return importlib.import_module("apps.editor")
