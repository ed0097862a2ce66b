"""The site's commands end to end (docs/site.md): validate's site checks and JSON,
profile's sheet, loads per column, and bad input as one line with exit status 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from atn_viz.cli import main
from atn_viz.site.checks import SITE_CHECKS

ROOT = Path(__file__).resolve().parent.parent
SITE = ROOT / "guideways" / "demo_site.toml"
COLUMN_KEYS = {"station_m", "x_m", "y_m", "ground_m", "underside_m", "height_m"}


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def site_copy(tmp_path):
    shutil.copy(SITE, tmp_path / "demo_site.toml")
    shutil.copytree(SITE.parent / "site", tmp_path / "site")
    return tmp_path / "demo_site.toml"


def test_validate_adds_the_site_checks_and_columns(capsys):
    code, out, _ = run(capsys, "validate", str(SITE), "--json")
    doc = json.loads(out)
    assert code == 0 and doc["passed"]
    names = [c["name"] for c in doc["checks"]]
    assert all(n in names for n in SITE_CHECKS)
    assert len(doc["columns"]) == 67 and set(doc["columns"][0]) == COLUMN_KEYS
    c = doc["columns"][5]
    assert c["height_m"] == pytest.approx(c["underside_m"] - c["ground_m"])
    assert sorted({x["zone"] for x in doc["crossings"]}) == ["Ring Road", "Station Street"]
    code, out, _ = run(capsys, "validate", str(SITE))
    assert code == 0 and "ground_clearance" in out and "crosses road 'Ring Road'" in out


def test_validate_without_a_site_is_unchanged(capsys):
    code, out, _ = run(capsys, "validate", str(ROOT / "guideways" / "demo_loop.toml"), "--json")
    doc = json.loads(out)
    assert code == 0 and "columns" not in doc and "crossings" not in doc
    assert not any(c["name"] in SITE_CHECKS for c in doc["checks"])


def test_a_failing_clearance_is_exit_1_with_its_stretch(capsys, site_copy):
    text = site_copy.read_text().replace("ground_clearance_m = 2.5", "ground_clearance_m = 4.5")
    site_copy.write_text(text)
    code, out, _ = run(capsys, "validate", str(site_copy), "--json")
    doc = json.loads(out)
    check = next(c for c in doc["checks"] if c["name"] == "ground_clearance")
    assert code == 1 and not check["passed"] and check["limit"] == 4.5
    assert check["failing_stretches_s_m"] and check["value"] == pytest.approx(3.97, abs=0.01)


def test_bad_site_input_is_one_line_naming_file_and_key(capsys, site_copy):
    site_copy.write_text(site_copy.read_text().replace('crs = "EPSG:25832"', 'crs = "EPSG:0"'))
    code, out, err = run(capsys, "validate", str(site_copy))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and f"{site_copy}: site.crs: not a coordinate" in err


def test_profile_sheet(capsys, tmp_path):
    sheet = tmp_path / "sheet.png"
    code, out, _ = run(capsys, "profile", str(SITE), "--plot", str(sheet))
    assert code == 0 and sheet.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "columns: 67" in out
    code, out, _ = run(capsys, "profile", str(SITE), "--json")
    assert code == 0 and len(json.loads(out)["columns"]) == 67


def test_profile_needs_a_site_and_a_png(capsys, tmp_path):
    code, _, err = run(capsys, "profile", str(ROOT / "guideways" / "demo_loop.toml"))
    assert code == 2 and "site: has no [site]" in err
    code, _, err = run(capsys, "profile", str(SITE), "--plot", str(tmp_path / "sheet.jpg"))
    assert code == 2 and "--plot" in err


def test_loads_per_column(capsys, tmp_path):
    """A 20 s start of the demo trip: the vehicle starts at station 0 standing, so the first
    column's largest reaction is at least the static m g, and the factor stays near 1 on a
    gentle controlled start."""
    scenario = (ROOT / "scenarios" / "demo_site_loads.toml").read_text()
    scenario = scenario.replace("duration_s = 80.0", "duration_s = 20.0")
    scenario = scenario.replace('"../guideways/demo_site.toml"', json.dumps(str(SITE)))
    path = tmp_path / "loads.toml"
    path.write_text(scenario)
    csv = tmp_path / "loads.csv"
    code, out, _ = run(
        capsys, "loads", str(path), "--json", "--csv", str(csv), "--solver", "three_moment"
    )
    doc = json.loads(out)
    assert code == 0 and len(doc["columns"]) == 67 and doc["beam"] == "continuous"
    first = doc["columns"][0]
    assert first["max_vertical_N"] >= 1500.0 * 9.8 - 1e-6
    assert first["dynamic_factor"] == pytest.approx(1.0, abs=0.05)
    rows = csv.read_text().splitlines()
    assert rows[0] == (
        "station_m,max_vertical_N,max_lateral_N,max_moment_Nm,dynamic_factor,max_beam_moment_Nm"
    )
    assert doc["columns"][0]["max_beam_moment_Nm"] < 1e-6  # the loop's joint: rounding
    assert doc["columns"][1]["max_beam_moment_Nm"] > 0.0  # over a continuous beam's bearing
    assert len(rows) == 68


def test_loads_needs_a_site(capsys):
    code, _, err = run(capsys, "loads", str(ROOT / "scenarios" / "demo_controlled.toml"))
    assert code == 2 and "guideway: its guideway has no [site]" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["profile", "{D}"],
        ["profile", "{D}/none.toml"],
        ["profile", "{G}", "--plot", "{D}/a_file/x.png"],
        ["profile", "{G}", "--plot", "{D}/no/such/x.png"],
        ["profile", "{G}", "--plot", "/proc/atn-viz-x.png"],
        ["profile", "{G}", "--plot", "{D}/fifo.png"],
        ["profile", "{G}", "--plot", "{D}/" + "a" * 300 + ".png"],
        ["profile", "{G}", "--alignment", "x"],
        ["loads", "{D}"],
        ["loads", "{G}"],
        ["loads", "{S}", "--csv", "{D}/a_file/x.csv"],
        ["loads", "{S}", "--csv", "{D}/fifo.csv"],
        ["loads", "{S}", "--solver", "x"],
        ["loads", "{S}", "--engine", "x"],
    ],
)
def test_odd_inputs_and_outputs_are_one_line_at_once(capsys, tmp_path, argv):
    """Odd paths and values for the site's commands: refused before any work (the loads
    scenario would run for seconds), one line naming what is wrong, exit status 2."""
    import os
    import time

    (tmp_path / "a_file").write_text("x")
    os.mkfifo(tmp_path / "fifo.png")
    os.mkfifo(tmp_path / "fifo.csv")
    names = {
        "D": str(tmp_path),
        "G": str(SITE),
        "S": str(ROOT / "scenarios" / "demo_site_loads.toml"),
    }
    filled = [
        w.replace("{D}", names["D"]).replace("{G}", names["G"]).replace("{S}", names["S"])
        for w in argv
    ]
    t0 = time.perf_counter()
    code, _, err = run(capsys, *filled)
    assert time.perf_counter() - t0 < 5.0
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("atn-viz: error: "), err


def test_demo_with_its_site(capsys, tmp_path):
    """``demo``: the demo loop's run as always, plus its site's checks and the sheet
    (``--no-site`` leaves them out)."""
    code, out, _ = run(capsys, "demo", "--no-editor", "--out", str(tmp_path))
    assert code == 0 and "ground_clearance" in out and "crosses road 'Ring Road'" in out
    assert (tmp_path / "demo_site_profile.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "demo_controlled.rrd").is_file()


def test_demo_without_its_site(capsys, tmp_path):
    """``demo --no-site``: the demo loop alone, no site checks, no sheet."""
    code, out, _ = run(capsys, "demo", "--no-editor", "--no-site", "--out", str(tmp_path))
    assert code == 0 and "ground_clearance" not in out
    assert not (tmp_path / "demo_site_profile.png").exists()
