"""Recordings the rerun way: viewer flags, streams that outlive their viewer, runs side by
side (`simulate A B`, `compare`, `sweep --keep`), time axes from 0."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from browser_support import (
    CHROMIUM_ARGS,
    chromium_path,
    colour_pixels,
    free_port,
    not_blank,
    rerun_web_viewer,
    stop_process_group,
    wait_for_port,
)

from atn_viz.cli import main

rc = pytest.importorskip("rerun.chunk")

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"
SHORT = Path(__file__).parent / "data" / "short_controlled.toml"
PAIR = [SCENARIOS / "controlled_planar_4.toml", SCENARIOS / "controlled_planar_feedforward_4.toml"]


def _chunks(path: Path) -> list:
    """A recording's chunks (``stream()`` reads files with and without a footer)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a server's saved stream has no footer
        return list(rc.RrdReader(str(path)).stream().to_chunks())


def _entities(path: Path) -> set[str]:
    return {str(c.entity_path) for c in _chunks(path)}


def _rows(path: Path, entity: str) -> int:
    chunks = _chunks(path)
    return sum(c.num_rows for c in chunks if str(c.entity_path) == entity and not c.is_static)


def _time_axes(path: Path) -> list[dict[str, int]]:
    reader = rc.RrdReader(str(path))
    out = []
    for chunk in reader.store(store=reader.blueprints()[0]).stream().to_chunks():
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if name.endswith("TimeAxis:view_range"):
                out += [v for v in batch.column(name).to_pylist() for v in (v or [])]
    return out


def test_two_scenarios_side_by_side(tmp_path, capsys):
    out = tmp_path / "pair.rrd"
    assert main(["simulate", *map(str, PAIR), "--rrd", str(out)]) == 0
    assert "2 runs side by side" in capsys.readouterr().err
    ents = _entities(out)
    runs = sorted({e.split("/")[2] for e in ents if e.startswith("/runs/")})
    assert len(runs) == 2
    for run in runs:  # each run's vehicle, series and metrics under its own path
        for part in (
            "world/vehicle",
            "world/vehicle/cabin",
            "plots/bogie/tracking_error",
            "run/metrics",
        ):
            assert f"/runs/{run}/{part}" in ents
        assert _rows(out, f"/runs/{run}/plots/bogie/s") == 8001  # 80 s at 100 Hz, all of it
    axes = _time_axes(out)  # every plot opens on the whole run, from 0
    assert axes and all(a["start"] == 0 and a["end"] == 80 * 10**9 for a in axes)


def test_a_single_run_opens_its_plots_at_zero(tmp_path, capsys):
    out = tmp_path / "one.rrd"
    assert main(["simulate", str(SHORT), "--rrd", str(out)]) == 0
    axes = _time_axes(out)
    assert len(axes) >= 10 and all(a["start"] == 0 and a["end"] == 6 * 10**9 for a in axes)
    assert "/plots/bogie/s" in _entities(out)  # one run keeps its plain paths


def test_compare_recordings(tmp_path, capsys):
    a, b = tmp_path / "stiff.rrd", tmp_path / "soft.rrd"
    for scenario, out in zip(PAIR, (a, b), strict=True):
        assert main(["simulate", str(scenario), "--rrd", str(out)]) == 0
    combined = tmp_path / "both.rrd"
    assert main(["compare", str(a), str(b), "--out", str(combined)]) == 0
    ents = _entities(combined)
    for run in ("stiff", "soft"):
        assert f"/runs/{run}/world/vehicle" in ents and f"/runs/{run}/plots/cabin/q" in ents
        assert _rows(combined, f"/runs/{run}/plots/cabin/q") == _rows(a, "/plots/cabin/q")
    assert not any(e.startswith("/plots") for e in ents)
    proc = subprocess.run(["rerun", "rrd", "verify", str(combined)], capture_output=True)
    assert proc.returncode == 0, proc.stderr


def test_compare_refuses_what_is_not_a_run(tmp_path, capsys):
    bogus = tmp_path / "bogus.rrd"
    bogus.write_text("not a recording")
    good = tmp_path / "good.rrd"
    assert main(["simulate", str(SHORT), "--rrd", str(good)]) == 0
    capsys.readouterr()
    assert main(["compare", str(good), str(bogus), "--out", str(tmp_path / "c.rrd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bogus.rrd: not a readable rerun recording" in err[0]
    assert not (tmp_path / "c.rrd").exists()


def test_without_flags_nothing_opens(tmp_path, capsys, monkeypatch):
    import rerun as rr

    def refuse(*args, **kwargs):
        raise AssertionError("a viewer was started")

    for name in ("spawn", "connect_grpc", "serve_grpc", "stdout"):
        monkeypatch.setattr(rr.RecordingStream, name, refuse)
    monkeypatch.setattr(subprocess, "Popen", refuse)
    assert main(["simulate", str(SHORT), "--headless"]) == 0
    assert main(["simulate", str(SHORT), "--rrd", str(tmp_path / "x.rrd")]) == 0


def _rerun_saving_server(tmp_path: Path) -> tuple[subprocess.Popen[bytes], int, Path]:
    """rerun's own gRPC server on 127.0.0.1, saving what it receives."""
    port, received = free_port(), tmp_path / "received.rrd"
    server = subprocess.Popen(
        ["rerun", "--bind", "127.0.0.1", "--port", str(port), "--save", str(received)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "RERUN_ANALYTICS": "false"},
        start_new_session=True,
    )
    wait_for_port(port)
    return server, port, received


def test_connect_streams_to_a_real_rerun_server(tmp_path, capsys):
    server, port, received = _rerun_saving_server(tmp_path)
    own = tmp_path / "own.rrd"
    try:
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        t0 = time.monotonic()
        assert main(["simulate", str(SHORT), "--url", url, "--save", str(own)]) == 0
        assert time.monotonic() - t0 < 30
    finally:
        server.send_signal(signal.SIGINT)  # it writes out what it has
        try:
            server.wait(timeout=20)
        finally:
            stop_process_group(server)
    got = _entities(received)
    assert {"/plots/bogie/s", "/world/vehicle", "/run/metrics"} <= got
    assert _rows(received, "/plots/bogie/s") == _rows(own, "/plots/bogie/s") == 601


def test_a_viewer_that_goes_away_does_not_stop_the_run(tmp_path, capsys):
    """A port that accepts and then closes every connection: the run finishes on time
    and its own recording is complete."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    port = srv.getsockname()[1]

    def close_all() -> None:
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            conn.close()

    threading.Thread(target=close_all, daemon=True).start()
    own = tmp_path / "own.rrd"
    long_run = tmp_path / "long.toml"
    long_run.write_text(
        SHORT.read_text()
        .replace("duration_s = 6.0", "duration_s = 80.0")
        .replace('"../../guideways', f'"{ROOT / "guideways"}')
    )
    try:
        t0 = time.monotonic()
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        assert main(["simulate", str(long_run), "--url", url, "--rrd", str(own)]) == 0
        elapsed = time.monotonic() - t0
    finally:
        srv.close()
    assert elapsed < 20, elapsed  # flushing to the dead viewer is bounded
    assert "went away" in capsys.readouterr().err
    assert _rows(own, "/plots/bogie/s") == 8001


def _piped(args: list[str], out: Path) -> subprocess.CompletedProcess[str]:
    """``python -m atn_viz ARGS --stdout > OUT``; stderr captured."""
    with out.open("wb") as f:
        return subprocess.run(
            [sys.executable, "-m", "atn_viz", *args, "--stdout"],
            stdout=f,
            stderr=subprocess.PIPE,
            text=True,
            timeout=300,
            env={**os.environ, "RERUN_ANALYTICS": "false"},
        )


def test_demo_prints_nothing_on_stdout_but_the_stream(tmp_path):
    out = tmp_path / "demo.rrd"
    proc = _piped(["demo", "--no-editor", "--out", str(tmp_path)], out)
    assert proc.returncode == 0, proc.stderr
    assert "passed: 14 checks" in proc.stderr and "all done" in proc.stderr
    assert _rows(out, "/plots/bogie/s") == 8001


def test_stdout_carries_the_recording_alone(tmp_path):
    out = tmp_path / "piped.rrd"
    proc = _piped(["simulate", str(SHORT)], out)
    assert proc.returncode == 0, proc.stderr
    assert "6.00 s simulated" in proc.stderr  # the table went to stderr
    assert _rows(out, "/plots/bogie/s") == 601


def test_stdout_and_json_both_want_stdout(capsys):
    assert main(["simulate", str(SHORT), "--stdout", "--json"]) == 2
    assert "--stdout" in capsys.readouterr().err


def test_a_streamed_run_equals_an_unstreamed_one():
    import numpy as np

    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.sim.runner import Simulation

    scn, cg = load_scenario(SCENARIOS / "demo_controlled.toml")
    whole = Simulation(scn, cg).run()
    chunks: list = []
    streamed = Simulation(scn, cg).run(on_samples=chunks.append)
    assert len(chunks) > 10  # it came in pieces, as it was computed
    times = np.concatenate([c.t_s for c in chunks])
    assert np.array_equal(times, streamed.t_s)  # every sample once, in order
    assert np.max(np.abs(streamed["s_m"] - whole["s_m"])) < 1e-6  # the run tolerance


def test_sweep_keeps_its_best_and_worst_runs(tmp_path, capsys):
    out, kept = tmp_path / "rows.csv", tmp_path / "kept.rrd"
    sweep = Path(__file__).parent / "data" / "sweep_small.toml"
    assert main(["sweep", str(sweep), "--out", str(out), "--rrd", str(kept), "--keep", "2"]) == 0
    runs = sorted({e.split("/")[2] for e in _entities(kept) if e.startswith("/runs/")})
    assert len(runs) == 4 and sum(r.startswith("best") for r in runs) == 2
    capsys.readouterr()
    assert main(["sweep", str(sweep), "--out", str(out), "--rrd", str(kept), "--by", "x"]) == 2
    assert "--by: not a metric" in capsys.readouterr().err


def test_serve_binds_loopback_only(tmp_path):
    from atn_viz.viz.viewers import Destinations, LiveViewers

    notes: list[str] = []
    live = LiveViewers(Destinations(serve=True), "served", note=notes.append).open()
    try:
        assert live.active and live.web_url is not None
        assert live.server is not None
        args = live.server.args
        assert args[args.index("--bind") + 1] == "127.0.0.1"
        web_port = int(live.web_url.split(":")[2].split("/")[0])
        wait_for_port(web_port)
    finally:
        live.close(wait_for_ctrl_c=False)
    assert live.server.poll() is not None  # stopped with the command, and the real server too
    with socket.socket() as s:
        assert s.connect_ex(("127.0.0.1", web_port)) != 0
    assert any("serving the recording at http://127.0.0.1:" in n for n in notes)


@pytest.mark.slow
def test_two_runs_overlaid_in_rerun_web_viewer(tmp_path, capsys):
    chromium = chromium_path()
    sync_api = pytest.importorskip("playwright.sync_api")
    path = tmp_path / "pair.rrd"
    assert main(["simulate", *map(str, PAIR), "--rrd", str(path)]) == 0
    with rerun_web_viewer(path) as url:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1600, "height": 900})
            page.goto(url)
            shot = tmp_path / "two_runs.png"
            plots = (0.6, 0.07, 1.0, 0.45)  # the top plot: tracking error of both runs
            deadline = time.monotonic() + 180
            blue = red = 0
            while time.monotonic() < deadline:
                time.sleep(2.0)
                page.screenshot(path=str(shot), timeout=120_000)  # (a busy Wasm viewer)
                blue = colour_pixels(shot, plots, "blue")
                red = colour_pixels(shot, plots, "red")
                if blue > 150 and red > 150:
                    break
            browser.close()
        assert not_blank(shot) > 0.05
        assert blue > 150 and red > 150, f"overlay not drawn: {blue} blue, {red} red pixels"


def test_reproduce_saves_a_studys_runs_side_by_side(tmp_path, capsys):
    out = tmp_path / "study.rrd"
    assert main(["reproduce", "controlled-feedforward", "--save", str(out)]) == 0
    runs = sorted({e.split("/")[2] for e in _entities(out) if e.startswith("/runs/")})
    assert runs == ["controlled_planar_4", "controlled_planar_feedforward_4"]
    assert (
        main(["reproduce", "controlled-feedforward", "--save", "a.rrd", "--url", "http://x"]) == 2
    )
    assert "--url: expected a rerun URL" in capsys.readouterr().err


def test_the_viewer_flags_are_reruns_own():
    """The flags are declared without importing rerun: the same options, destinations and
    defaults as ``rr.script_add_args`` (and ``--spawn``)."""
    import argparse

    import rerun as rr

    from atn_viz.viz.viewers import add_viewer_args

    ours, theirs = argparse.ArgumentParser(), argparse.ArgumentParser()
    add_viewer_args(ours)
    rr.script_add_args(theirs)
    theirs.add_argument("--spawn", action="store_true")

    def options(p: argparse.ArgumentParser) -> set[tuple[object, ...]]:
        return {
            (tuple(a.option_strings), a.dest, a.default, a.type, a.nargs, a.const)
            for a in p._actions
        }

    assert options(ours) == options(theirs)
