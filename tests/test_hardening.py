"""Hostile input and output paths: one line and exit 2, nothing half-written, nothing lost."""

from __future__ import annotations

import csv
import os
import shutil
from pathlib import Path

import pytest

from atn_viz.cli import main

ROOT = Path(__file__).resolve().parent.parent
GUIDEWAYS = ROOT / "guideways"
DATA = Path(__file__).parent / "data"


def _one_error_line(capsys) -> str:  # type: ignore[no-untyped-def]
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("atn-viz: error: ") and "Traceback" not in err
    return lines[0]


@pytest.fixture
def s_curve(tmp_path: Path) -> Path:
    path = tmp_path / "s_curve.toml"
    shutil.copy(GUIDEWAYS / "s_curve.toml", path)
    return path


def test_export_onto_its_own_input_is_refused_and_the_input_kept(s_curve, capsys):
    before = s_curve.read_bytes()
    assert main(["export", str(s_curve), "--csv", str(s_curve)]) == 2
    assert "is also an input of this command" in _one_error_line(capsys)
    assert s_curve.read_bytes() == before


def test_export_onto_a_point_tables_csv_is_refused(tmp_path, capsys):
    for name in ("table7_circle.toml", "table7_circle.csv"):
        shutil.copy(GUIDEWAYS / name, tmp_path / name)
    table = tmp_path / "table7_circle.csv"
    before = table.read_bytes()
    assert main(["export", str(tmp_path / "table7_circle.toml"), "--csv", str(table)]) == 2
    assert "is also an input" in _one_error_line(capsys)
    assert table.read_bytes() == before


def test_export_through_a_symlink_keeps_the_link(s_curve, tmp_path, capsys):
    real = tmp_path / "real.csv"
    real.write_text("old\n")
    link = tmp_path / "link.csv"
    link.symlink_to(real)
    assert main(["export", str(s_curve), "--csv", str(link)]) == 0
    assert link.is_symlink() and link.resolve() == real
    assert real.read_text().startswith("s_m,x_m")


def test_a_symlink_onto_the_input_is_refused(s_curve, tmp_path, capsys):
    link = tmp_path / "sneaky.csv"
    link.symlink_to(s_curve)
    before = s_curve.read_bytes()
    assert main(["export", str(s_curve), "--csv", str(link)]) == 2
    assert "is also an input" in _one_error_line(capsys)
    assert s_curve.read_bytes() == before


@pytest.mark.parametrize("option", ["--csv", "--mesh"])
def test_an_output_that_is_a_directory(s_curve, tmp_path, capsys, option):
    folder = tmp_path / "out.glb"
    folder.mkdir()
    assert main(["export", str(s_curve), option, str(folder)]) == 2
    assert "is a directory" in _one_error_line(capsys)


def test_too_many_stations_writes_nothing(s_curve, tmp_path, capsys):
    csv_out, mesh_out = tmp_path / "t.csv", tmp_path / "m.glb"
    code = main(
        ["export", str(s_curve), "--csv", str(csv_out), "--mesh", str(mesh_out), "--step-m", "1e-4"]
    )
    assert code == 2
    line = _one_error_line(capsys)
    assert "--step-m" in line and "stations is more than" in line
    assert list(tmp_path.iterdir()) == [s_curve]  # not even a temporary file


def test_simulate_outputs_are_checked_before_the_run(tmp_path, capsys):
    scenario = ROOT / "scenarios" / "demo_open_loop.toml"
    assert main(["simulate", str(scenario), "--rrd", str(tmp_path)]) == 2
    assert "--rrd" in _one_error_line(capsys)
    assert main(["simulate", str(scenario), "--csv", str(scenario)]) == 2
    assert "is also an input" in _one_error_line(capsys)


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom", "fifo"])
def test_devices_and_fifos_are_refused_without_reading(tmp_path, capsys, device):
    if device == "fifo":
        device = str(tmp_path / "pipe.toml")
        os.mkfifo(device)  # reading it would block for ever
    assert main(["validate", device]) == 2
    assert "not a regular file" in _one_error_line(capsys)


def test_a_file_larger_than_the_limit_is_refused_unread(tmp_path, capsys):
    big = tmp_path / "big.toml"
    with big.open("wb") as f:  # sparse: 3 GB on paper, nothing on disk
        f.truncate(3 * 2**30)
    assert main(["validate", str(big)]) == 2
    assert "MiB is larger than a TOML file may be" in _one_error_line(capsys)


def test_a_file_name_with_a_newline_stays_on_one_line(tmp_path, capsys):
    path = tmp_path / "two\nlines.toml"
    path.write_text("name = 3\n")
    assert main(["validate", str(path)]) == 2
    assert "two\\nlines.toml" in _one_error_line(capsys)


def test_a_csv_with_a_byte_order_mark_is_read(tmp_path):
    rows = (GUIDEWAYS / "table7_circle.csv").read_text()
    (tmp_path / "t.csv").write_bytes(b"\xef\xbb\xbf" + rows.encode())
    (tmp_path / "t.toml").write_text('closed = true\n[points]\ncsv = "t.csv"\n')
    assert main(["validate", str(tmp_path / "t.toml")]) == 0


def test_an_error_never_shows_a_file_the_user_did_not_write(tmp_path, capsys):
    secret = tmp_path / "secret.txt"
    secret.write_text("root:x:0:0:the-secret-line\n")
    (tmp_path / "g.toml").write_text('[points]\ncsv = "secret.txt"\n')
    assert main(["validate", str(tmp_path / "g.toml")]) == 2
    line = _one_error_line(capsys)
    assert "missing column x_m" in line and "the-secret-line" not in line and "x:0:0" not in line


def _sweep(tmp_path: Path, extra: str = "") -> Path:
    path = tmp_path / "sweep.toml"
    path.write_text(f'base = "{DATA / "short_controlled.toml"}"\n[vary]\n{extra}')
    return path


def test_resume_refuses_a_foreign_csv(tmp_path, capsys):
    out = tmp_path / "mine.csv"
    out.write_text("when,what\n2026,groceries\n")
    before = out.read_bytes()
    sweep = _sweep(tmp_path, "cabin_mass_kg = [100.0, 200.0]\n")
    assert main(["sweep", str(sweep), "--out", str(out), "--resume"]) == 2
    assert "not this sweep's output" in _one_error_line(capsys)
    assert out.read_bytes() == before


def test_an_unreachable_scheduler_writes_nothing(tmp_path, capsys):
    out = tmp_path / "rows.csv"
    sweep = _sweep(tmp_path, "cabin_mass_kg = [100.0]\n")
    assert main(["sweep", str(sweep), "--out", str(out), "--scheduler", "garbage://::x"]) == 2
    assert "--scheduler" in _one_error_line(capsys)
    assert not out.exists()


def test_a_finished_parquet_sweep_leaves_no_journal_and_resumes(tmp_path, capsys):
    pq = pytest.importorskip("pyarrow.parquet")
    out = tmp_path / "rows.parquet"
    sweep = _sweep(tmp_path, "cabin_mass_kg = [100.0, 200.0]\n")
    assert main(["sweep", str(sweep), "--out", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rows.parquet", "sweep.toml"]
    sweep.write_text(sweep.read_text().replace("200.0]", "200.0, 300.0]"))
    assert main(["sweep", str(sweep), "--out", str(out), "--resume"]) == 0
    assert "1 runs" in capsys.readouterr().out  # only the new one ran
    table = pq.read_table(out)
    assert table.column("run_id").to_pylist() == [0, 1, 2]


def test_sweep_rows_use_the_scenario_pole_convention(tmp_path):
    out = tmp_path / "rows.csv"
    sweep = _sweep(tmp_path, "bogie_poles = [[-3.0, -3.0], -5.0]\n")
    assert main(["sweep", str(sweep), "--out", str(out)]) == 0
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["bogie_poles"] for r in rows] == ["-3.0", "-5.0"]
    assert all(r["end_reason"] == "duration" for r in rows)
