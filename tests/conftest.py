"""Shared fixtures: the shipped guideways, loaded once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from atn_viz.io.guideway_file import load_guideway

ROOT = Path(__file__).resolve().parent.parent
GUIDEWAYS = ROOT / "guideways"


@pytest.fixture(scope="session")
def guideway():
    cache: dict[str, object] = {}

    def get(name: str):  # type: ignore[no-untyped-def]
        if name not in cache:
            cache[name] = load_guideway(GUIDEWAYS / f"{name}.toml")
        return cache[name]

    return get
