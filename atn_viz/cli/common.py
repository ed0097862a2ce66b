"""What the commands share: exit codes, the shared options, loading, writing, JSON, progress.

Each command module (``atn_viz/cli/<command>.py``) owns its options and checks them once.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from atn_viz.errors import InputError

if TYPE_CHECKING:
    from atn_viz.geometry.guideway import Guideway

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_RUN_FAILED = 0, 1, 2, 3


def alignment_option(p: argparse.ArgumentParser) -> None:
    """``--alignment NAME``: which alignment of an IFC or LandXML file."""
    p.add_argument(
        "--alignment", metavar="NAME", help="which alignment of an IFC or LandXML file (by name)"
    )


def engine_option(parser: argparse.ArgumentParser) -> None:
    """``--engine auto|compiled|reference``."""
    parser.add_argument(
        "--engine",
        choices=("auto", "compiled", "reference"),
        default="auto",
        help="compiled (numba) where it applies, else the reference Python path (default auto)",
    )


def fleet_engine(args: argparse.Namespace) -> str:
    """A fleet's motion loop for ``--engine``: compiled unless the reference is asked for."""
    return "reference" if args.engine == "reference" else "compiled"


def png_option(path: Path | None, key: str = "--plot") -> None:
    """A figure option names a PNG file."""
    if path is not None and path.suffix.lower() != ".png":
        raise InputError("the figure is a PNG: give F.png", str(path), key)


def finite_option(value: float | None, low: float, high: float, key: str, unit: str = "") -> None:
    """A number option within ``[low, high]`` (``None``: not given)."""
    if value is not None and not (math.isfinite(value) and low <= value <= high):
        raise InputError(f"must be between {low:g} and {high:g}{unit}, got {value:g}", key=key)


def load(path: Path, alignment: str | None = None) -> Guideway:
    """A guideway file of any kind (``.toml``, ``.ifc``, ``.xml``)."""
    from atn_viz.io.guideway_file import load_guideway

    return load_guideway(path, alignment)


def is_network(path: Path) -> bool:
    """A ``.toml`` file with ``[[link]]`` rows is a network (docs/network.md)."""
    from atn_viz.io.fields import file_problem, read_toml

    if path.suffix.lower() != ".toml" or file_problem(path):
        return False
    from atn_viz.network.file import is_network_document

    return is_network_document(read_toml(path))


def inputs_of(*sources: Any) -> list[Path]:
    """The files a command reads (paths, guideways' own files), never to be written over."""
    out: list[Path] = []
    for s in sources:
        if s is None:
            continue
        out += [Path(f) for f in s.files] if hasattr(s, "files") else [Path(s)]
    return out


def check_outputs(targets: list[tuple[Path | None, str]], inputs: list[Path]) -> None:
    """Every output option checked before any work (docs/formats.md, "Outputs")."""
    from atn_viz.io.output import output_target

    for target, key in targets:
        if target is not None:
            output_target(target, inputs, key)


def write(path: Path, writer: Any, inputs: list[Path], key: str) -> Any:
    """``writer(tmp_path)`` under a temporary name, renamed when complete."""
    from atn_viz.io.output import write_atomically

    return write_atomically(path, writer, inputs=inputs, key=key)


def make_folder(folder: Path, key: str) -> None:
    """An output folder, made if missing and able to hold files; one line when not."""
    from atn_viz.io.output import output_folder

    output_folder(folder, key)


def to_json(obj: Any) -> str:
    """Strict JSON (no NaN): a value that is not a finite number is ``null``."""
    import json  # (only --json needs it)

    return json.dumps(_finite(obj), indent=2, allow_nan=False)


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def num(x: Any) -> str:
    """A number in three figures, ``-`` for none."""
    return "-" if x is None else f"{x:.3g}"


def progress_printer() -> Any:
    """A progress callback drawing a bar on stderr when it is a terminal, else None."""
    if not sys.stderr.isatty():
        return None
    last = [-1]

    def show(fraction: float) -> None:
        pct = int(fraction * 100)
        if pct != last[0]:
            last[0] = pct
            bar = "#" * (pct // 4)
            print(f"\r  simulating [{bar:<25}] {pct:3d}%", end="", file=sys.stderr, flush=True)
            if pct >= 100:
                print(file=sys.stderr)

    return show


def format_metrics(metrics: dict[str, Any]) -> str:
    """A run's metrics, one per line."""
    from atn_viz.sim.result import flat_metrics

    lines = []
    for key, value in flat_metrics(metrics).items():
        shown = (
            f"{value:.6g}" if isinstance(value, float) else ("-" if value is None else str(value))
        )
        lines.append(f"{key:<32}{shown}")
    return "\n".join(lines)


def say_if_compiling(engine: str) -> None:
    """The first compiled run on a machine compiles for a while: say so before it starts."""
    if engine == "compiled":
        try:
            from atn_viz.sim import compiled
        except ImportError:  # no numba: the runs take the reference path
            return
        if not compiled.is_cached():
            print(
                "compiling the simulator for this machine (once, ~15 s; cached after)…",
                file=sys.stderr,
                flush=True,
            )


def live_viewers(where: Any, name: str) -> Any:
    """Live viewer streams when the flags ask for any (else ``None``: nothing opens)."""
    if not where.live:
        return None
    from atn_viz.viz.viewers import LiveViewers

    return LiveViewers(where, name).open()


def simulation(scenario: Any, controller_guideway: Any = None, engine: str = "auto") -> Any:
    """A :class:`Simulation`, saying so first when it has to compile."""
    from atn_viz.sim.runner import Simulation

    sim = Simulation(scenario, controller_guideway, engine=engine)
    say_if_compiling(sim.engine)
    return sim


def run_streamed(scenario: Any, controller_guideway: Any, engine: str, live: Any) -> Any:
    """Run a scenario; with live viewers, its samples go to them as they are computed."""
    sim = simulation(scenario, controller_guideway, engine)
    if live is None or not live.active:
        return sim.run(progress_printer())
    from atn_viz.viz import recording

    live.log(lambda r: r.send_blueprint(recording.run_blueprint(scenario)))
    live.log(lambda r: recording.log_scene(r, scenario))

    def stream(chunk: Any) -> None:
        live.log(lambda r: recording.log_samples(r, chunk, scenario))

    result = sim.run(progress_printer(), on_samples=stream)
    live.log(lambda r: recording.log_text(r, result, scenario))
    return result


def write_run_recording(
    path: Path, result: Any, scenario: Any, inputs: list[Path], key: str
) -> None:
    """One run's recording, written atomically."""
    from atn_viz.viz.recording import write_recording

    write(path, lambda p: write_recording(result, scenario, p), inputs, key)


def record_side_by_side(runs: list[tuple[str, Any, Any]], where: Any, title: str) -> None:
    """Runs side by side: into the ``--save`` file, and to the live viewers if asked."""
    from atn_viz.viz import recording

    if where.file is not None:
        write(where.file, lambda p: recording.write_comparison(runs, p), [], "--save")
        print(f"wrote {where.file} ({len(runs)} runs side by side)", file=sys.stderr)
    live = live_viewers(where, title)
    if live is not None:
        slugs = recording.run_slugs([name for name, _, _ in runs])
        duration = max(float(r.t_s[-1]) for _, r, _ in runs)
        live.log(lambda r: r.send_blueprint(recording.comparison_blueprint(slugs, duration)))
        live.log(lambda r: recording.log_comparison(r, runs))
        live.close()
