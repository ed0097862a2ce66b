"""The editor end to end in a real headless browser (Debian chromium + Playwright)."""

from __future__ import annotations

import contextlib
import re
import shutil
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from browser_support import CHROMIUM_ARGS, chromium_path, not_blank

ROOT = Path(__file__).resolve().parent.parent


def _wait_text(page, text: str, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    body = ""
    while time.monotonic() < deadline:
        body = page.evaluate("document.body.innerText")
        if text in body:
            return body
        time.sleep(0.5)
    raise AssertionError(f"{text!r} did not appear; the page shows: {body[:600]}")


@contextlib.contextmanager
def editor_in_browser(tmp_path: Path) -> Iterator[tuple[Any, Any, Any]]:
    """The editor on a copy of the demo loop, open in headless chromium, checks passed."""
    chromium = chromium_path()
    sync_api = pytest.importorskip("playwright.sync_api")
    from apps.editor import EditorApp
    from atn_viz.viz.editor_state import EditorState

    shutil.copy(ROOT / "guideways" / "demo_loop.toml", tmp_path / "loop.toml")
    state = EditorState.open(tmp_path / "loop.toml")
    app = EditorApp(state, port=0, out_dir=tmp_path)
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1500, "height": 900})
            page.goto(f"http://127.0.0.1:{app.port}/")
            _wait_text(page, "all checks pass", 30)
            yield app, state, page
            browser.close()
    finally:
        app.stop()


@pytest.mark.slow
def test_edit_simulate_and_play_in_the_browser(tmp_path):
    with editor_in_browser(tmp_path) as (app, state, page):
        # change PI 0's radius through the GUI
        radius = page.get_by_label("Radius [m]")
        radius.fill("95")
        radius.press("Enter")
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and state.doc["pi"][0].get("radius_m") != 95.0:
            time.sleep(0.2)
        assert state.doc["pi"][0]["radius_m"] == 95.0
        _wait_text(page, f"{state.guideway.length_m:.1f} m", 20)  # the panel shows the new length
        # the Check tab's marks are text the stock fonts have (see test_editor)
        page.get_by_role("tab", name="Check").click()
        assert "✓ pass" in _wait_text(page, "orthonormality", 20)
        # simulate and wait for the playback
        page.get_by_role("tab", name="Simulate").click()
        page.get_by_role("button", name="Simulate").click()
        body = _wait_text(page, "simulated 80.0 s", 60)
        assert "Download recording" in body and "max tracking error [m]" in body
        page.get_by_label("Play").check()
        time.sleep(2.5)  # playback runs; WebGL renders in software
        shot = tmp_path / "editor.png"
        page.screenshot(path=str(shot))
    assert app.playing and app.play_time > 0.5
    rrds = list(tmp_path.glob("loop_run*.rrd"))
    assert len(rrds) == 1 and rrds[0].stat().st_size > 100_000
    assert not_blank(shot) > 0.05


def test_plan_tab_in_the_browser(tmp_path):
    """Plan, see the trip time and the speed plot in the Plan tab, apply a suggestion."""
    with editor_in_browser(tmp_path) as (_app, state, page):
        page.get_by_role("tab", name="Plan").click()
        page.get_by_role("button", name="Plan the fastest comfortable ride").click()
        body = _wait_text(page, "Trip time", 30)
        assert "planned speed" in body and "One cruise speed" in body
        radius = state.doc["pi"][2]["radius_m"]
        page.get_by_role("button", name=re.compile(r"^pi\[2\]: R")).click()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and state.doc["pi"][2]["radius_m"] == radius:
            time.sleep(0.2)
        assert state.doc["pi"][2]["radius_m"] != radius
