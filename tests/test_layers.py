"""The package's imports run one way (docs/architecture.md): a layer imports only layers
below it (or its own), the library never imports the app, and no two modules import each
other. Every import counts, at the top of a module or inside a function."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import atn_viz

PACKAGE = Path(atn_viz.__file__).parent

#: the layers from the bottom up (docs/architecture.md); a module's layer is its sub-package,
#: or, for a module directly in atn_viz/, the entry here
RANKS = {
    "base": 0,
    "geometry": 1,
    "dynamics": 2,
    "control": 3,
    "io": 4,
    "planning": 4,
    "scenario": 4,
    "site": 4,
    "sim": 5,
    "network": 6,
    "viz": 7,
    "cli": 8,
    "front": 8,
}
TOP_LEVEL = {
    "atn_viz": "front",  # the package's own door: load_guideway
    "atn_viz.__main__": "front",
    "atn_viz.errors": "base",
    "atn_viz.limits": "base",
    "atn_viz.tolerances": "base",
    "atn_viz.jit": "base",
    "atn_viz.resources": "base",
    "atn_viz.scenario": "scenario",
}
APPS = re.compile(r"^(atn_viz\._)?apps(\.|$)")


def _modules() -> dict[str, Path]:
    out = {}
    for f in PACKAGE.rglob("*.py"):
        parts = ("atn_viz", *f.relative_to(PACKAGE).with_suffix("").parts)
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = f
    return out


def _layer(module: str) -> str:
    if module in TOP_LEVEL:
        return TOP_LEVEL[module]
    layer = module.split(".")[1]
    assert layer in RANKS, f"{module}: a layer docs/architecture.md does not name"
    return layer


def _imports(path: Path, modules: dict[str, Path]) -> set[str]:
    """The package's modules ``path`` imports, anywhere in it."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        found |= {n for n in names if n in modules}
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {
        m: {n for n in _imports(f, modules) if n != m and not m.startswith(n + ".")}
        for m, f in modules.items()
    }


def test_every_layer_imports_only_the_layers_below_it():
    wrong = [
        f"{m} ({_layer(m)}) imports {n} ({_layer(n)})"
        for m, names in _graph().items()
        for n in names
        if RANKS[_layer(n)] > RANKS[_layer(m)]
    ]
    assert wrong == []


def test_the_library_never_imports_the_app():
    """Only the command line may start the editor in apps/ (by import or by name)."""
    wrong = []
    for m, f in _modules().items():
        if _layer(m) == "cli":
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            names: list[str] = []
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                names = [node.value]
            wrong += [f"{m}: {n}" for n in names if APPS.match(n)]
    assert wrong == []


def test_no_two_modules_import_each_other():
    graph = _graph()
    cycles = []
    for start in graph:  # a short cycle through ``start`` (depth-first, bounded)
        stack = [(start, [start])]
        while stack:
            node, path = stack.pop()
            for n in graph.get(node, ()):
                if n == start:
                    cycles.append(" → ".join([*path, n]))
                elif n not in path and len(path) < 6 and n > start:
                    stack.append((n, [*path, n]))
    assert cycles == []


def test_the_layer_check_finds_a_wrong_import(tmp_path, monkeypatch):
    """The checks above can fail: a geometry module importing the simulator is found."""
    fake = tmp_path / "atn_viz"
    (fake / "geometry").mkdir(parents=True)
    (fake / "sim").mkdir()
    (fake / "geometry" / "bad.py").write_text("from atn_viz.sim import runner\n")
    (fake / "sim" / "runner.py").write_text("import apps.editor\n")
    monkeypatch.setattr(f"{__name__}.PACKAGE", fake)
    graph = _graph()
    assert graph["atn_viz.geometry.bad"] == {"atn_viz.sim.runner"}
    try:
        test_every_layer_imports_only_the_layers_below_it()
    except AssertionError as exc:
        assert "atn_viz.geometry.bad (geometry) imports atn_viz.sim.runner (sim)" in str(exc)
    else:
        raise AssertionError("the wrong import was not found")


#: what a command that does not use them must not import (docs/architecture.md, "Start-up")
HEAVY = (
    "rerun",
    "viser",
    "ifcopenshell",
    "numba",
    "trimesh",
    "matplotlib",
    "sympy",
    "scipy.signal",
    "scipy.special",
    "scipy.integrate",
    "atn_viz.sim",
    "atn_viz.jit",
    "atn_viz.network.operate",
    "rasterio",
    "pyproj",
    "shapely",
    "Pynite",
    "atn_viz.site",
    "numpy.ma",  # np.unique imports it on its first call: geometry.stations.distinct_sorted
)


def _imported_by(*argv: str) -> set[str]:
    """The modules an ``atn-viz`` command imports, run in a fresh interpreter."""
    import subprocess
    import sys

    code = (
        "import sys\nfrom atn_viz.cli import main\ncode = main(sys.argv[1:])\n"
        "print(' '.join(sorted(sys.modules)), file=sys.stderr)\nsys.exit(code)"
    )
    run = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True)
    assert run.returncode in (0, 1), run.stderr
    return set(run.stderr.splitlines()[-1].split())


def test_validate_and_export_import_only_what_they_use(tmp_path):
    guideways = Path(atn_viz.__file__).resolve().parent.parent / "guideways"
    for argv in (
        ("validate", str(guideways / "demo_loop.toml")),
        ("validate", str(guideways / "s_curve.toml"), "--json"),
        ("export", str(guideways / "demo_loop.toml"), "--csv", str(tmp_path / "st.csv")),
    ):
        modules = _imported_by(*argv)
        heavy = sorted(m for m in modules if any(m == h or m.startswith(h + ".") for h in HEAVY))
        assert heavy == [], argv
        # csv for a point table alone, the interchange reader (io.alignment) for an IFC or
        # LandXML file alone, json for --json alone
        assert not {"csv", "atn_viz.io.alignment"} & modules, argv
        assert ("json" in modules) == ("--json" in argv), argv
        # the parser of a command named first holds that command's options alone
        commands = {m.rsplit(".", 1)[1] for m in modules if m.startswith("atn_viz.cli.")}
        assert commands - {"common", "__main__"} == {argv[0]}, (argv, sorted(commands))


def test_simulate_loads_numba_without_scipy_linalg_and_records_from_a_second_process(tmp_path):
    """``simulate --rrd --csv``: numba finds BLAS without ``scipy.linalg`` being imported
    (atn_viz.jit) and is imported without yaml, and the recording is written by a forked
    child (atn_viz.cli.background), so the command's own process never imports rerun; both
    files are written."""
    scenarios = Path(atn_viz.__file__).resolve().parent.parent / "scenarios"
    rrd, csv = tmp_path / "run.rrd", tmp_path / "run.csv"
    modules = _imported_by(
        "simulate", str(scenarios / "demo_controlled.toml"), "--rrd", str(rrd), "--csv", str(csv)
    )
    assert "numba" in modules and "atn_viz.sim.compiled" in modules
    assert "scipy.linalg" not in modules
    assert not any(m == "rerun" or m.startswith("rerun.") for m in modules)
    # numba imported without yaml: there is no .numba_config.yaml here (atn_viz.jit)
    assert "yaml" not in modules
    assert rrd.stat().st_size > 1_000_000 and csv.read_text().count("\n") == 8002
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "run.rrd"]


def test_small_algebra_commands_start_blas_with_one_thread():
    """validate starts OpenBLAS with one thread (atn_viz.cli.one_blas_thread) unless the
    environment names a number itself; a command that does not say so leaves it alone."""
    import os
    import subprocess
    import sys

    guideway = str(Path(atn_viz.__file__).resolve().parent.parent / "guideways" / "s_curve.toml")
    code = (
        "import os, sys\nfrom atn_viz.cli import main\nmain(sys.argv[1:])\n"
        "print(os.environ.get('OPENBLAS_NUM_THREADS'), file=sys.stderr)"
    )

    def threads(*argv: str, **env: str) -> str:
        environ = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
        run = subprocess.run(
            [sys.executable, "-c", code, *argv],
            capture_output=True,
            text=True,
            env={**environ, **env},
        )
        return run.stderr.splitlines()[-1]

    assert threads("validate", guideway) == "1"
    assert threads("validate", guideway, OPENBLAS_NUM_THREADS="2") == "2"
    assert threads("advise", guideway) == "None"


def test_numba_reads_its_config_file_where_there_is_one(tmp_path):
    """numba is imported without yaml only where no ``.numba_config.yaml`` asks for it
    (atn_viz.jit): with one in the working folder, its settings still apply."""
    import os
    import subprocess
    import sys

    code = (
        "import sys\nimport atn_viz.jit\nfrom numba.core import config\n"
        "print('yaml' in sys.modules, config.DISABLE_PERFORMANCE_WARNINGS)"
    )
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = str(Path(atn_viz.__file__).resolve().parent.parent)

    def run() -> str:
        out = subprocess.run(
            [sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True
        )
        assert out.returncode == 0, out.stderr
        return out.stdout.strip()

    assert run() == "False 0"
    (tmp_path / ".numba_config.yaml").write_text("disable_performance_warnings: 1\n")
    assert run() == "True 1"
