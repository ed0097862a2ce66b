"""A network on its site (docs/site.md, "Networks"): each link checked as a guideway of its
own stretch, columns at every link end shared at the nodes, validate and profile on a
network, and bad input as one line naming the file and the key."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from atn_viz.cli import main
from atn_viz.errors import InputError
from atn_viz.io.guideway_file import guideway_from_dict, load_guideway
from atn_viz.network.file import load_network, network_from_dict
from atn_viz.network.site import check_network_site, link_guideway
from atn_viz.site.checks import SITE_CHECKS, check_site, site_of

ROOT = Path(__file__).resolve().parent.parent
NETWORK_SITE = ROOT / "guideways" / "network_demo_site.toml"
NETWORK = ROOT / "guideways" / "network_demo.toml"
#: the link's guideway and its guideway evaluate the same layout at the same stations
EXACT_M = 1e-9
CABIN = {"width_m": 1.6, "length_m": 2.8, "depth_m": 2.6, "design_braking_mps2": 2.5}


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def layout(x0: float, length_m: float, turn: bool = False) -> dict:
    """A straight 8 m up from ``(x0, 0)`` heading east (with a reverse curve when ``turn``)."""
    segments: list[dict] = [{"kind": "straight", "length_m": length_m}]
    if turn:
        segments = [
            {"kind": "straight", "length_m": 30.0},
            {"kind": "arc", "length_m": 40.0, "radius_m": 80.0, "turn": "left"},
            {"kind": "arc", "length_m": 40.0, "radius_m": 80.0, "turn": "right"},
            {"kind": "straight", "length_m": length_m - 110.0},
        ]
    return {
        "start": {"position_m": [x0, 0.0, 8.0], "heading_deg": 0.0},
        "segments": segments,
        "criteria": {"design_speed_mps": 10.0},
    }


def network(site: dict | None = None, columns: dict | None = None, **more) -> dict:
    """Two straight links of 100 m, ``a`` then ``b``, joined at node ``j``."""
    doc = {
        "name": "two links",
        "link": [
            {"name": "a", "layout": layout(0.0, 100.0)},
            {"name": "b", "layout": layout(100.0, 100.0)},
        ],
        "node": [{"name": "j", "kind": "join", "in": ["a"], "out": ["b"]}],
        "site": {"terrain_m": 0.0, "cabin": dict(CABIN), **(site or {})},
        "columns": {"max_span_m": 30.0, "min_span_m": 10.0, **(columns or {})},
        **more,
    }
    return doc


def load(doc: dict, base: Path | None = None):
    return network_from_dict(doc, "net.toml", base or ROOT)


def bad(doc: dict, pattern: str, base: Path | None = None) -> None:
    with pytest.raises(InputError, match=pattern) as info:
        check_network_site(load(doc, base))
    assert "\n" not in str(info.value)


# -- a link as a guideway of its own -------------------------------------------------------


def test_a_link_that_wraps_is_its_guideway_through_the_start():
    """loop_6 runs from 1942 m through the closed loop's start to 60 m: its guideway is the
    loop's at the wrapped stations, its stations continue past the loop's last."""
    net = load_network(NETWORK)
    link = net.links["loop_6"]
    g = link_guideway(link, net.source)
    x = np.linspace(0.0, link.length_m, 401)
    ours, theirs = g.evaluate(x), link.evaluate(x)
    assert np.abs(ours.position_m - theirs.position_m).max() < EXACT_M
    assert np.abs(ours.R - theirs.R).max() < EXACT_M
    loop = link.guideway
    station = g.station_m(x)
    assert station[0] == pytest.approx(float(loop.station_m([link.from_s_m])[0]), abs=EXACT_M)
    assert np.all(np.diff(station) > 0)  # no jump where the loop closes
    assert station[-1] == pytest.approx(float(loop.station_m([loop.length_m])[0]) + 60.0, 1e-9)
    inside = g.joints_s_m
    assert inside.size and inside.min() > 0 and inside.max() < link.length_m
    # the loop's start is a joint of the link, and every loop joint inside it is one
    assert np.min(np.abs(inside - (loop.length_m - link.from_s_m))) < EXACT_M


def test_a_link_over_a_whole_guideway_checks_as_that_guideway():
    """A network of one link over an open guideway's whole length: the same site checks,
    values and columns as ``validate`` of that guideway on the same site."""
    site = {"terrain_m": 0.5, "cabin": dict(CABIN)}
    columns = {"max_span_m": 30.0, "min_span_m": 10.0}
    doc = {"name": "g", **layout(0.0, 250.0, turn=True), "site": site, "columns": columns}
    g = guideway_from_dict(doc, source="g.toml")
    alone = check_site(g, site_of(g))  # type: ignore[arg-type]
    net = load(
        {
            "link": [{"name": "only", "layout": layout(0.0, 250.0, turn=True)}],
            "site": site,
            "columns": columns,
        }
    )
    linked = check_network_site(net).links["only"].report
    for a, b in zip(alone.checks, linked.checks, strict=True):
        assert (a.name, a.passed) == (b.name, b.passed)
        assert a.value == pytest.approx(b.value, abs=EXACT_M), a.name
    assert [c.s_m for c in alone.columns] == pytest.approx([c.s_m for c in linked.columns])
    assert [c.height_m for c in alone.columns] == pytest.approx(
        [c.height_m for c in linked.columns], abs=EXACT_M
    )


# -- columns --------------------------------------------------------------------------------


def test_a_column_at_every_link_end_shared_at_the_node():
    """Two 100 m links: each gets 4 spans of 25 m (the fewest within 30 m), their columns at
    both ends; the one at node j is listed once, carrying both links."""
    rep = check_network_site(load(network()))
    for name in ("a", "b"):
        cols = rep.links[name].report.columns
        assert [c.s_m for c in cols] == pytest.approx([0.0, 25.0, 50.0, 75.0, 100.0])
    assert len(rep.columns) == 9
    (shared,) = [c for c in rep.columns if c.node is not None]
    assert shared.node == "j" and shared.links == ("a", "b")
    assert shared.column.x_m == pytest.approx(100.0)
    assert shared.column.height_m == pytest.approx(8.0 - 1.0)  # beam_depth_m 1 m


def test_given_columns_by_link_and_position_with_the_ends():
    doc = network(column=[{"link": "a", "position_m": 40.0}, {"link": "b", "position_m": 30.0}])
    rep = check_network_site(load(doc))
    assert [c.s_m for c in rep.links["a"].report.columns] == pytest.approx([0, 40, 100])
    span = next(c for c in rep.links["a"].report.checks if c.name == "span")
    assert not span.passed and span.value == pytest.approx(60.0)
    assert np.ravel(span.stretches) == pytest.approx([0.0, 40.0, 40.0, 100.0])
    assert not rep.passed


def test_columns_of_two_links_on_one_footprint_are_one():
    """Beside a diverge the branches' columns may stand within a footprint of each other:
    one column carries both beams. A branch leaving a straight by a reverse curve (R 80 m)
    is 0.6 m aside 10 m on: with a column there on both, one column is listed."""
    doc = network(
        column=[{"link": "a", "position_m": 10.0}, {"link": "b", "position_m": 10.0}],
    )
    doc["link"] = [
        {"name": "a", "layout": layout(0.0, 200.0)},
        {"name": "b", "layout": layout(0.0, 200.0, turn=True)},
    ]
    doc["node"] = []
    doc["link"][1]["layout"]["segments"][0]["length_m"] = 0.0 + 1e-3  # leaves at once
    rep = check_network_site(load(doc))
    a10 = rep.links["a"].report.columns[1]
    b10 = rep.links["b"].report.columns[1]
    apart = float(np.hypot(a10.x_m - b10.x_m, a10.y_m - b10.y_m))
    assert 0.0 < apart < 1.2
    assert sum(1 for c in rep.columns if set(c.links) == {"a", "b"}) == 2  # start and 10 m


def test_a_link_shorter_than_the_shortest_span_fails_span():
    """A link between two nodes has its end columns whatever its length: one too short for
    min_span_m is a failing span, not a placement that cannot be made."""
    doc = network()
    doc["link"].insert(1, {"name": "short", "layout": layout(100.0, 6.0)})
    doc["link"][2]["layout"]["start"]["position_m"][0] = 106.0
    doc["node"] = [
        {"name": "j1", "kind": "join", "in": ["a"], "out": ["short"]},
        {"name": "j2", "kind": "join", "in": ["short"], "out": ["b"]},
    ]
    rep = check_network_site(load(doc))
    assert [c.s_m for c in rep.links["short"].report.columns] == pytest.approx([0.0, 6.0])
    span = next(c for c in rep.links["short"].report.checks if c.name == "span")
    assert not span.passed and span.value == pytest.approx(6.0) and span.limit == 30.0
    assert next(c for c in rep.links["a"].report.checks if c.name == "span").passed


# -- the shipped network on its site -------------------------------------------------------


def test_the_shipped_network_site_passes_with_shared_columns(capsys):
    code, out, _ = run(capsys, "validate", str(NETWORK_SITE), "--json")
    doc = json.loads(out)
    assert code == 0 and doc["passed"]
    site_checks = [c for c in doc["checks"] if "link" in c]
    assert len(site_checks) == 15 * len(SITE_CHECKS)
    assert {c["name"] for c in site_checks} == set(SITE_CHECKS)
    nodes = [c for c in doc["columns"] if c["node"] is not None]
    assert len(nodes) == 10 and all(len(c["links"]) == 3 for c in nodes)
    assert len(doc["columns"]) == 225
    ring = sorted(x["link"] for x in doc["crossings"] if x["zone"] == "Ring Road")
    assert ring == ["loop_5", "loop_6", "siding_3", "spur_2"]
    assert all(x["clearance_m"] >= x["limit_m"] for x in doc["crossings"])
    for c in doc["columns"]:
        assert c["height_m"] == pytest.approx(c["underside_m"] - c["ground_m"])
    code, out, _ = run(capsys, "validate", str(NETWORK_SITE))
    assert code == 0 and "zone_clearance" in out and "link loop_5" in out
    assert "crosses road 'Ring Road' on link spur_2" in out


def test_a_failing_site_check_names_the_link_and_fails_the_network(capsys, tmp_path):
    text = NETWORK_SITE.read_text().replace("ground_clearance_m = 2.5", "ground_clearance_m = 4")
    text = text.replace('"site/', f'"{ROOT / "guideways" / "site"}/')
    text = text.replace('guideway = "', f'guideway = "{ROOT / "guideways"}/')
    (tmp_path / "net.toml").write_text(text)
    code, out, _ = run(capsys, "validate", str(tmp_path / "net.toml"), "--json")
    doc = json.loads(out)
    failing = {c["link"] for c in doc["checks"] if c.get("link") and not c["passed"]}
    assert code == 1 and not doc["passed"] and "loop_6" in failing
    check = next(
        c for c in doc["checks"] if c.get("link") == "loop_6" and c["name"] == "ground_clearance"
    )
    assert check["limit"] == 4.0 and check["failing_stretches_s_m"]
    code, out, _ = run(capsys, "validate", str(tmp_path / "net.toml"))
    assert code == 1 and "ground_clearance    FAIL" in out and "fails on" in out


def test_the_network_site_files_are_what_the_script_makes(tmp_path, monkeypatch):
    """guideways/site/make_demo_site.py remakes the network's site and file byte for byte."""
    import importlib.util

    script = ROOT / "guideways" / "site" / "make_demo_site.py"
    spec = importlib.util.spec_from_file_location("make_demo_site", script)
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    (tmp_path / "site").mkdir()
    monkeypatch.setattr(module, "HERE", tmp_path / "site")
    module.main()
    for name in ("site/network_terrain.tif", "site/network_zones.geojson"):
        assert (tmp_path / name).read_bytes() == (script.parent.parent / name).read_bytes(), name
    assert (tmp_path / "network_demo_site.toml").read_text() == NETWORK_SITE.read_text()


# -- profile on a network ------------------------------------------------------------------


def test_profile_of_a_link_draws_its_sheet(capsys, tmp_path):
    import matplotlib.image

    png = tmp_path / "siding_2.png"
    code, out, _ = run(
        capsys, "profile", str(NETWORK_SITE), "--link", "siding_2", "--plot", str(png)
    )
    assert code == 0 and "Station Street" in out and png.stat().st_size > 10_000
    assert matplotlib.image.imread(png).shape[1] > 1000
    code, out, _ = run(capsys, "profile", str(NETWORK_SITE), "--json")
    doc = json.loads(out)
    assert code == 0 and doc["link"] is None and len(doc["checks"]) == 15 * len(SITE_CHECKS)
    code, out, _ = run(capsys, "profile", str(NETWORK_SITE), "--link", "loop_1", "--json")
    doc = json.loads(out)
    assert {c["link"] for c in doc["checks"]} == {"loop_1"}
    assert doc["columns"][0]["position_m"] == 0.0 and doc["columns"][0]["node"] == "d1"


@pytest.mark.parametrize(
    ("argv", "pattern"),
    [
        (["--plot", "x.png"], r"--plot: a profile sheet is one link's: give --link NAME"),
        (["--link", "nope"], r"--link: no link named 'nope' \(links: loop_1"),
        (["--alignment", "a"], r"--alignment: a network names its links' alignments"),
    ],
)
def test_profile_of_a_network_bad_options(capsys, tmp_path, argv, pattern):
    argv = [a if a != "x.png" else str(tmp_path / a) for a in argv]
    code, _, err = run(capsys, "profile", str(NETWORK_SITE), *argv)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert __import__("re").search(pattern, err)


def test_profile_of_a_network_without_a_site(capsys):
    code, _, err = run(capsys, "profile", str(NETWORK))
    assert code == 2 and "network_demo.toml: site: has no [site]" in err


# -- bad input -----------------------------------------------------------------------------


def test_a_network_without_a_site_has_none():
    assert load_network(NETWORK).site is None


@pytest.mark.parametrize(
    ("rows", "pattern"),
    [
        ([{"link": "c", "position_m": 1.0}], r"net\.toml: column\[0\]\.link: no link named 'c'"),
        ([{"link": "a", "position_m": 150.0}], r"column\[0\]\.position_m: .*100"),
        (
            [{"link": "a", "position_m": 50.0}, {"link": "a", "position_m": 40.0}],
            r"column\[1\]\.position_m: must come after the previous column on link 'a' \(50 m\)",
        ),
        ([{"link": "a", "station_m": 5.0}], r"column\[0\]"),
    ],
)
def test_bad_column_rows(rows, pattern):
    with pytest.raises(InputError, match=pattern) as info:
        load(network(column=rows))
    assert "\n" not in str(info.value)


def test_columns_without_a_site_and_unknown_site_keys():
    doc = network()
    del doc["site"]
    with pytest.raises(InputError, match=r"net\.toml: site: \[columns\] needs a \[site\]"):
        load(doc)
    with pytest.raises(InputError, match=r"net\.toml: site\.terran: unknown key"):
        load(network({"terran": 1.0}))


def test_terrain_that_misses_a_link_names_the_link_and_the_station(tmp_path):
    from atn_viz.io.geotiff import Raster, write_geotiff

    z = np.zeros((20, 70))  # 2 m pixels: x −1 … 139, y −19 … 21
    write_geotiff(tmp_path / "t.tif", Raster(z, 0.0, 20.0, 2.0, -2.0, None), "EPSG:25832")
    doc = network({"terrain": "t.tif", "terrain_m": None})
    del doc["site"]["terrain_m"]
    bad(doc, r"net\.toml: site\.terrain: link 'b': .*no ground at station 39\.25 m", tmp_path)


def test_no_placement_names_the_link(tmp_path):
    from tests.test_site import box, write_zones

    write_zones(tmp_path / "z.geojson", box(110, -30, 160, 30, kind="road", name="Wide Rd"))
    doc = network({"zones": "z.geojson"})
    bad(doc, r"net\.toml: columns\.max_span_m: link 'b': no columns at spans of 10–30 m", tmp_path)


def test_a_node_in_a_road_names_the_link(tmp_path):
    from tests.test_site import box, write_zones

    write_zones(tmp_path / "z.geojson", box(95, -30, 105, 30, kind="road", name="Node Rd"))
    bad(network({"zones": "z.geojson"}), r"columns: link 'a': the guideway's end lies", tmp_path)


def test_the_fleet_reads_a_network_on_its_site():
    """The site changes nothing of the network itself: links, nodes, stations as without."""
    with_site, without = load_network(NETWORK_SITE), load_network(NETWORK)
    assert list(with_site.links) == list(without.links)
    assert with_site.length_m == pytest.approx(without.length_m, abs=EXACT_M)
    assert with_site.stations == without.stations
    g = load_guideway(ROOT / "guideways" / "network_demo_loop.toml")
    assert with_site.links["loop_1"].guideway.length_m == pytest.approx(g.length_m)


def test_a_network_without_a_site_imports_none_of_the_site():
    """validate NETWORK imports the site's code (and shapely, rasterio) only for a site."""
    import subprocess
    import sys

    probe = (
        "import sys; from atn_viz.cli import main; main(['validate', sys.argv[1], '--json']); "
        "names = ('shapely', 'rasterio', 'pyproj', 'atn_viz.network.site', 'atn_viz.site.checks'); "
        "print([m for m in names if m in sys.modules], file=sys.stderr)"
    )
    for path, expected in ((NETWORK, "[]"), (NETWORK_SITE, "'shapely'")):
        done = subprocess.run(
            [sys.executable, "-c", probe, str(path)], capture_output=True, text=True, check=True
        )
        assert expected in done.stderr.strip().splitlines()[-1], done.stderr
    assert "pyproj" not in done.stderr  # the site's CRS is the raster's: no transformation
