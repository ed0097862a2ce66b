"""Where the shipped files live: inside the installed package, or in the checkout (a wheel
carries ``guideways/`` and ``scenarios/`` under ``atn_viz``)."""

from __future__ import annotations

from pathlib import Path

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


def cache_root() -> Path:
    """Where atn-viz keeps what it computed once for a machine: compiled code, route plans
    (``ATN_VIZ_CACHE_DIR``, default ``~/.cache/atn-viz``)."""
    import os

    return Path(os.environ.get("ATN_VIZ_CACHE_DIR") or Path.home() / ".cache" / "atn-viz")


def prune_cache(folder: Path, keep_bytes: int, suffix: str | tuple[str, ...]) -> int:
    """Remove the least recently used files of ``folder`` ending in ``suffix`` (or any of
    several; by modification time: a reader touches what it uses) until the rest take at
    most ``keep_bytes``; returns how many went. A file that cannot be read or removed is
    left (another process may be using the cache)."""
    import os

    entries = []
    try:
        with os.scandir(folder) as it:
            for e in it:
                if e.name.endswith(suffix):
                    try:
                        st = e.stat()
                    except OSError:
                        continue
                    entries.append((st.st_mtime, st.st_size, e.path))
    except OSError:
        return 0
    entries.sort(reverse=True)  # the most recently used first
    total, removed = 0, 0
    for _, size, path in entries:
        total += size
        if total > keep_bytes:
            try:
                os.remove(path)
                removed += 1
            except OSError:
                pass
    return removed
