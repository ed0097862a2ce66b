"""atn-viz: guideway design, validation and simulation for suspended ATN vehicles.

The package is organised as geometry ← dynamics ← control ← sim ← viz; `io` reads files.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from atn_viz.errors import InputError

if TYPE_CHECKING:
    from atn_viz.geometry.guideway import Guideway

__version__ = "0.1.0"

__all__ = ["InputError", "__version__", "load_guideway"]


def load_guideway(path: str) -> Guideway:
    """Read a guideway TOML file and return a :class:`atn_viz.geometry.Guideway`."""
    from atn_viz.io.guideway_file import load_guideway as _load

    return _load(path)
