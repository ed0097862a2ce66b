"""Network files and ``validate NETWORK`` (docs/network.md)."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from atn_viz.cli import main
from atn_viz.network.file import load_network
from atn_viz.network.validate import validate_network

ROOT = Path(__file__).resolve().parent.parent
DEMO = ROOT / "guideways" / "network_demo.toml"


@pytest.fixture
def demo_copy(tmp_path):
    for name in ("network_demo_loop.toml", "network_demo_spur.toml"):
        shutil.copy(ROOT / "guideways" / name, tmp_path)
    text = DEMO.read_text()

    def write(new_text: str) -> Path:
        path = tmp_path / "net.toml"
        path.write_text(new_text)
        return path

    return text, write


def test_the_demo_network_validates(capsys):
    net = load_network(DEMO)
    assert len(net.stations) == 4 and all(s.offline for s in net.stations.values())
    report = validate_network(net)
    assert report.passed
    checks = {c.name: c for c in report.checks}
    assert checks["node_position"].value < 1e-9
    assert checks["node_tangent"].value < 1e-9 and checks["node_curvature"].value < 1e-9
    # every diverge and merge is measured both ways, and the beams part within the siding
    assert len(report.clearances) == 20
    assert all(0 < c.clear_m < 60 for c in report.clearances)
    assert main(["validate", str(DEMO), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["passed"] and out["stations"] == 4 and out["links"] == 15


def test_clearance_is_where_the_beams_are_that_far_apart():
    """Independently: sample the siding and the main line and find the first station where
    the nearest main-line point is 2.5 m away."""
    import numpy as np

    net = load_network(DEMO)
    report = validate_network(net)
    clear = next(c for c in report.clearances if c.node == "d1" and c.link == "siding_1")
    siding, main_line = net.links["siding_1"], net.links["loop_1"]
    x = np.linspace(0.0, 60.0, 24001)
    p = siding.evaluate(x).position_m
    q = main_line.evaluate(np.linspace(0.0, main_line.length_m, 40001)).position_m
    d = np.min(np.linalg.norm(p[:, None, :2][::40] - q[None, ::8, :2], axis=2), axis=1)
    first = x[::40][np.argmax(d >= 2.5)]
    assert clear.clear_m == pytest.approx(first, abs=0.5)


BAD = [
    # (replace this, with this, the one line must contain)
    (
        "position_m = [60.0, 0.0, 8.0]",
        "position_m = [60.01, 0.0, 8.0]",
        "node 'd1' joins link 'loop_6' to 'siding_1' with a gap",
    ),
    (
        "heading_deg = 0.0\n[[link.layout.segments]]",
        "heading_deg = 1.0\n[[link.layout.segments]]",
        "with a kink",
    ),
    (
        'out = ["loop_1", "siding_1"]',
        'out = ["loop_1", "nowhere"]',
        "node[0].out: no link named 'nowhere'",
    ),
    (
        'out = ["loop_1", "siding_1"]',
        'out = ["loop_1"]',
        "node[0].out: a diverge has 2 link(s) here, got 1",
    ),
    ('kind = "diverge"', 'kind = "crossing"', "node[0].kind"),
    (
        'link = "siding_1"',
        'link = "loop_5"',
        "station[0].offline: station 'North Gate' is on a main line",
    ),
    ("berths = 4", "berths = 2.5", "station[0].berths: expected a whole number"),
    ('name = "loop_2"', 'name = "loop_1"', "two links are named 'loop_1'"),
    ("beam_clearance_m = 2.5", "beam_clearance_m = -1.0", "criteria.beam_clearance_m"),
    (
        'guideway = "network_demo_loop.toml"',
        'guideway = "missing.toml"',
        "link[0].guideway: guideway file not found",
    ),
    ("to_s_m = 317.61352196732213\n", "to_s_m = 60.5\n", "link[0].to_s_m: the link is 0.5 m long"),
    ('kind = "merge"', 'kind = "merge"\nspeed = 3', "node[1].speed"),
]


@pytest.mark.parametrize(("old", "new", "expect"), BAD)
def test_bad_networks_are_one_line(demo_copy, old, new, expect, capsys):
    text, write = demo_copy
    assert old in text, old
    path = write(text.replace(old, new, 1))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expect in err, err


def test_a_curvature_jump_at_a_node_is_refused(demo_copy, capsys):
    text, write = demo_copy
    first = text.index("start_curvature_1pm = 0.0\nend_curvature_1pm = -0.01")
    path = write(
        text[:first]
        + text[first:].replace("start_curvature_1pm = 0.0", "start_curvature_1pm = -0.005", 1)
    )
    assert main(["validate", str(path)]) == 2
    assert "curvature jump" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("old", "new", "failing"),
    [
        ("beam_clearance_m = 2.5", "beam_clearance_m = 40.0", "beam_clearance"),
        ('[[node]]\nname = "m1"', '[[node]]\nname = "m1x"', None),
    ],
)
def test_validation_failures_exit_1(demo_copy, old, new, failing, capsys):
    text, write = demo_copy
    if failing is None:  # drop the merge m1: siding_1 and loop_1 end nowhere, loop_2 starts nowhere
        block = re.search(r'\[\[node\]\]\nname = "m1"\n.*?\n\n', text, re.S)
        assert block is not None
        # a station then has no way on either: its link is no longer off-line
        text = text.replace(block.group(0), "").replace(
            'link = "siding_1"\nposition_m', 'link = "siding_1"\noffline = false\nposition_m'
        )
        failing = "dead_ends"
    else:
        text = text.replace(old, new, 1)
    path = write(text)
    assert main(["validate", str(path), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    failed = {c["name"] for c in out["checks"] if not c["passed"]}
    assert failing in failed, failed
    if failing == "dead_ends":
        assert "stations_reachable" in failed


def test_the_shipped_demo_is_what_its_generator_makes(tmp_path):
    from atn_viz.network.demo import TWENTY_STATIONS, LoopNetwork, write

    write(LoopNetwork(), tmp_path)
    for name in ("network_demo.toml", "network_demo_loop.toml", "network_demo_spur.toml"):
        assert (tmp_path / name).read_text() == (ROOT / "guideways" / name).read_text(), name
    twenty = load_network(write(TWENTY_STATIONS, tmp_path, "twenty.toml"))
    report = validate_network(twenty)
    assert len(twenty.stations) == 20 and report.passed
