"""Shared helpers for the real-browser tests: find chromium, free ports, wait for servers."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]


def chromium_path() -> str:
    """Debian's chromium, or skip the test with the reason."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        pytest.skip("chromium is not installed (apt-get install -y chromium); .ci/run installs it")
    return path


def stop_process_group(proc: subprocess.Popen) -> None:  # type: ignore[type-arg]
    """End a server started with ``start_new_session=True`` and everything it spawned
    (``rerun`` is a Python shim that starts the real binary as a child)."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except ProcessLookupError:
        pass
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise TimeoutError(f"nothing listens on 127.0.0.1:{port} after {timeout_s} s")


def not_blank(png: Path) -> float:
    """Standard deviation of the screenshot's pixels: near 0 for a blank page."""
    from matplotlib.image import imread

    img = imread(png)
    return float(img[..., :3].std())


def colour_pixels(png: Path, box: tuple[float, float, float, float], kind: str) -> int:
    """Pixels of a colour family inside ``box`` (fractions x0, y0, x1, y1 of the image)."""
    from matplotlib.image import imread

    img = (imread(png)[..., :3] * 255).astype(int)
    h, w, _ = img.shape
    x0, y0, x1, y1 = box
    part = img[int(y0 * h) : int(y1 * h), int(x0 * w) : int(x1 * w)]
    r, g, b = part[..., 0], part[..., 1], part[..., 2]
    if kind == "blue":  # the cabin (40, 110, 200), lit
        mask = (b > r + 60) & (b > g + 20)
    elif kind == "orange":  # the bogie (230, 120, 30), lit
        mask = (r > 150) & (g > 60) & (g < 170) & (b < 90) & (r > g + 40)
    elif kind == "red":  # a comparison's second run (214, 39, 40)
        mask = (r > 150) & (g < 90) & (b < 90)
    else:
        raise ValueError(kind)
    return int(mask.sum())


@contextlib.contextmanager
def rerun_web_viewer(rrd: Path) -> Iterator[str]:
    """rerun's own web viewer serving ``rrd`` on 127.0.0.1; yields the page's address."""
    web, grpc = free_port(), free_port()
    cmd = ["rerun", "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web)]
    server = subprocess.Popen(
        [*cmd, "--port", str(grpc), str(rrd)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "RERUN_ANALYTICS": "false"},
        start_new_session=True,
    )
    try:
        wait_for_port(web)
        wait_for_port(grpc)
        yield f"http://127.0.0.1:{web}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy"
    finally:
        stop_process_group(server)
