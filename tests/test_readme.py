"""The README's promises: its Python example runs, its quick start matches CI."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def test_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert blocks
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        namespace: dict[str, object] = {}
        exec(compile(blocks[0], "README.md", "exec"), namespace)
    finally:
        os.chdir(cwd)
    assert namespace["report"].passed  # type: ignore[attr-defined]
    assert namespace["fr"].R.shape == (1001, 3, 3)  # type: ignore[attr-defined]


def test_quick_start_is_two_commands_and_ci_runs_both_in_a_fresh_venv():
    quick = README.split("## Quick start", 1)[1]
    commands = re.findall(r"```bash\n(.*?)```", quick, flags=re.S)[0].strip().splitlines()
    assert len(commands) == 2
    ci = (ROOT / ".ci" / "run").read_text()
    lines = [line.strip() for line in ci.splitlines()]
    # the first as written, in the non-blocking form the README documents
    assert "--no-editor" in README.split("## The editor", 1)[0]
    assert commands[0] + " --no-editor" in lines
    assert commands[1] in lines  # the second verbatim
    # both inside a virtual environment made by the script, after it is activated
    venv = next(i for i, line in enumerate(lines) if line.startswith("python3 -m venv"))
    activate = next(i for i, line in enumerate(lines) if "/bin/activate" in line)
    assert venv < activate < lines.index(commands[0] + " --no-editor")
    assert "--system-site-packages" not in ci


def test_every_cited_doc_is_in_the_repository():
    """Code and docs cite docs/*.md, which the repository holds (never files outside it)."""
    cited: set[str] = set()
    for path in [ROOT / "README.md", *ROOT.glob("docs/*.md"), *ROOT.glob("atn_viz/**/*.py")]:
        text = path.read_text()
        cited |= set(re.findall(r"docs/([a-z_]+\.md)", text))
        cited |= {m for m in re.findall(r"\]\(([a-z_]+\.md)", text) if path.parent.name == "docs"}
        assert not re.search(r"\b(FORMATS|GEOMETRY|MODEL|SCENARIOS)\.md\b", text), path
    assert {"formats.md", "geometry.md", "model.md", "studies.md"} <= cited
    missing = [name for name in cited if not (ROOT / "docs" / name).is_file()]
    assert not missing, missing


def test_the_wheel_claims_no_generic_top_level_name(tmp_path):
    """The wheel installs atn_viz only; the editor travels inside it as atn_viz._apps."""
    import subprocess
    import sys
    import zipfile

    pytest.importorskip("hatchling")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("atn_viz-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"atn_viz"}
    assert "atn_viz/_apps/editor.py" in names and "atn_viz/_data/guideways/demo_loop.toml" in names
