"""Where the shipped files and the editor app live: inside the installed package, or in the
checkout (a wheel carries ``guideways/``, ``scenarios/`` and ``apps/`` under ``atn_viz``)."""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType

DEFAULT_GUIDEWAY = "demo_loop.toml"
DEFAULT_SCENARIO = "demo_controlled.toml"


def guideways_dir() -> Path:
    """The folder of shipped guideway files (``guideways/``)."""
    packaged = Path(__file__).parent / "_data" / "guideways"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / "guideways"


def scenarios_dir() -> Path:
    """The folder of shipped scenario files (``scenarios/``)."""
    packaged = Path(__file__).parent / "_data" / "scenarios"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / "scenarios"


def default_guideway() -> Path:
    """The embedded default: the closed demo loop."""
    return guideways_dir() / DEFAULT_GUIDEWAY


def default_scenario() -> Path:
    """The embedded default run: the controlled trip on the demo loop."""
    return scenarios_dir() / DEFAULT_SCENARIO


def editor_app() -> ModuleType:
    """The viser editor, ``apps/editor.py``: ``atn_viz._apps.editor`` in a wheel, else the
    checkout's ``apps.editor``."""
    try:
        return importlib.import_module("atn_viz._apps.editor")
    except ModuleNotFoundError as exc:
        if exc.name not in ("atn_viz._apps", "atn_viz._apps.editor"):
            raise
    return importlib.import_module("apps.editor")
