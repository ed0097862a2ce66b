"""Malformed and impossible guideway files: exit 2, one line naming the file and the key."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from atn_viz.cli import main

BAD = Path(__file__).parent / "bad_inputs"
CASES = sorted(BAD.glob("*.toml"))


def _expected(path: Path) -> str:
    first = path.read_text().splitlines()[0]
    assert first.startswith("# expect: "), f"{path.name} must start with '# expect: KEY'"
    return first.removeprefix("# expect: ").strip()


def test_there_are_at_least_30_cases():
    assert len(CASES) >= 30


@pytest.mark.parametrize("path", CASES, ids=lambda p: p.stem)
@pytest.mark.parametrize("command", ["validate", "export"])
def test_bad_file_gives_one_clear_line(path, command, capsys, tmp_path):
    extra = ["--csv", str(tmp_path / "out.csv")] if command == "export" else []
    code = main([command, str(path), *extra])
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith("atn-viz: error: ")
    assert "Traceback" not in line
    assert _expected(path) in line
    named = [path.name, *(p.name for p in BAD.glob("*.csv"))]
    assert any(name in line for name in named), line
    assert not (tmp_path / "out.csv").exists()


def test_missing_file_and_directory(capsys, tmp_path):
    assert main(["validate", str(tmp_path / "nope.toml")]) == 2
    assert "nope.toml: file not found" in capsys.readouterr().err
    assert main(["validate", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_not_utf8(capsys, tmp_path):
    path = tmp_path / "binary.toml"
    path.write_bytes(b"\xff\xfe\x00name")
    assert main(["validate", str(path)]) == 2
    assert "binary.toml: not UTF-8" in capsys.readouterr().err


def test_unknown_key_suggests_the_right_one(capsys):
    main(["validate", str(BAD / "unknown_segment_key.toml")])
    assert 'did you mean "length_m"' in capsys.readouterr().err


def test_curve_that_does_not_fit_names_both_points(capsys):
    main(["validate", str(BAD / "pi_curve_does_not_fit.toml")])
    err = capsys.readouterr().err
    assert "pi[1]" in err and "pi[2]" in err and "do not fit" in err


def test_real_process_prints_no_traceback():
    """The installed entry point, as a user runs it."""
    proc = subprocess.run(
        [sys.executable, "-m", "atn_viz.cli", "validate", str(BAD / "nan_length.toml")],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "nan_length.toml: segments[0].length_m: expected a finite number" in proc.stderr
