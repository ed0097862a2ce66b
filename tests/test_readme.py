"""The README's promises: its Python example runs, its quick start matches CI."""

from __future__ import annotations

import os
import re
from pathlib import Path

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
