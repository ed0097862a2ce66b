"""atn-viz: guideway design, validation and simulation for suspended ATN vehicles.

The package is organised as geometry ← dynamics ← control ← sim ← viz; `io` reads files.
"""

from atn_viz.errors import InputError

__version__ = "0.1.0"

__all__ = ["InputError", "__version__", "load_guideway"]


def load_guideway(path: str):  # type: ignore[no-untyped-def]
    """Read a guideway TOML file and return a :class:`atn_viz.geometry.Guideway`."""
    from atn_viz.io.guideway_file import load_guideway as _load

    return _load(path)
