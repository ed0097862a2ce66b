"""The ``atn-viz`` command: parse, call the library, print (docs/formats.md, "Command line").

Bad input of any kind is one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from atn_viz.errors import InputError, printable

if TYPE_CHECKING:
    from atn_viz.geometry.guideway import Guideway

EXIT_OK, EXIT_CHECK_FAILED, EXIT_BAD_INPUT, EXIT_RUN_FAILED = 0, 1, 2, 3


#: the commands that record: they take rerun's viewer flags (docs/formats.md, "Live viewers")
RECORDING_COMMANDS = ("demo", "simulate", "reproduce", "sweep", "compare")


def _parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser; rerun's viewer flags go on the chosen recording command only, so other
    commands (``validate``) start without importing rerun."""
    p = argparse.ArgumentParser(
        prog="atn-viz",
        description="Design, validate and simulate guideways for suspended ATN vehicles.",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    d = sub.add_parser(
        "demo",
        help="the main job on the embedded demo loop: validate, export, ride, open the editor",
    )
    d.add_argument("--out", type=Path, default=Path("out"), help="output folder (default: out/)")
    d.add_argument("--no-editor", action="store_true", help="stop after writing the files")
    d.add_argument("--port", type=int, default=8080, help="the editor's port (default 8080)")
    _engine_option(d)

    v = sub.add_parser("validate", help="frame, continuity and design checks of a guideway")
    v.add_argument("guideway", type=Path, help="a guideway: .toml, .ifc (IFC 4.3), .xml (LandXML)")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    _alignment_option(v)

    cv = sub.add_parser(
        "convert", help="a guideway from one format to another: .toml, .ifc, .xml (by suffix)"
    )
    cv.add_argument("input", type=Path, metavar="IN")
    cv.add_argument("output", type=Path, metavar="OUT")
    _alignment_option(cv)

    sm = sub.add_parser("simulate", help="run scenarios; print their metrics")
    sm.add_argument(
        "scenario", type=Path, nargs="+", help="one scenario, or several to record side by side"
    )
    sm.add_argument("--csv", type=Path, help="write the time series (docs/formats.md columns)")
    sm.add_argument("--rrd", type=Path, help="write a rerun recording (the same as --save)")
    sm.add_argument("--json", action="store_true", help="print the metrics as JSON")
    _engine_option(sm)

    rp = sub.add_parser("reproduce", help="rerun the thesis studies and print their tables")
    rp.add_argument("studies", nargs="*", metavar="STUDY", help="study names (default: all)")
    rp.add_argument("--json", action="store_true", help="print one JSON object")
    rp.add_argument("--plots", type=Path, metavar="DIR", help="write PNG figures here")
    rp.add_argument("--rrd-dir", type=Path, metavar="DIR", help="write one recording per run")

    sw = sub.add_parser("sweep", help="run every combination of a sweep file's parameters")
    sw.add_argument("sweep", type=Path)
    sw.add_argument("--workers", type=int, default=1, help="local processes (default 1)")
    sw.add_argument(
        "--scheduler", metavar="ADDRESS", help="a Dask distributed scheduler, tcp://host:port"
    )
    sw.add_argument(
        "--out", type=Path, default=Path("sweep.csv"), help="F.csv or F.parquet (default sweep.csv)"
    )
    sw.add_argument("--resume", action="store_true", help="skip the runs already in --out")
    sw.add_argument("--rrd", type=Path, help="record the --keep best and worst runs side by side")
    sw.add_argument("--keep", type=int, default=3, help="runs kept from each end (default 3)")
    sw.add_argument(
        "--by", default="max_tracking_error_m", help="the metric that ranks them (lower is better)"
    )
    sw.add_argument(
        "--plot", type=Path, metavar="F.png", help="a network sweep: draw the capacity curve"
    )
    _engine_option(sw)

    cp = sub.add_parser("compare", help="recordings of runs side by side in one recording")
    cp.add_argument("recordings", type=Path, nargs="+", metavar="RUN.rrd")
    cp.add_argument(
        "--out", type=Path, default=Path("compare.rrd"), help="the combined recording (compare.rrd)"
    )

    ed = sub.add_parser("editor", help="the viser web editor: lay out, check and ride a guideway")
    ed.add_argument(
        "guideway",
        type=Path,
        nargs="?",
        help="guideway: .toml, .ifc, .xml (default: the demo loop)",
    )
    _alignment_option(ed)
    ed.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    ed.add_argument(
        "--port", type=int, default=8080, help="port (default 8080; 0 picks a free one)"
    )

    pl = sub.add_parser(
        "plan", help="the fastest comfortable speed profile along a guideway (docs/planning.md)"
    )
    pl.add_argument("guideway", type=Path, help="a guideway: .toml, .ifc, .xml")
    _alignment_option(pl)
    pl.add_argument("--from", dest="from_s", type=float, metavar="S", help="start station, m")
    pl.add_argument("--to", dest="to_s", type=float, metavar="S", help="end station, m")
    pl.add_argument(
        "--stop", type=float, nargs="+", default=[], metavar="S", help="intermediate stops, m"
    )
    pl.add_argument("--dwell-s", type=float, metavar="T", help="dwell at each stop (default 20 s)")
    pl.add_argument("--step-m", type=float, metavar="H", help="grid step (default 1 m)")
    pl.add_argument("--json", action="store_true", help="print one JSON object")
    pl.add_argument("--csv", type=Path, help="write the profile: s_m, t_s, v_mps, a_mps2, …")
    pl.add_argument("--plot", type=Path, metavar="F.png", help="speed against station, limits")
    pl.add_argument(
        "--simulate", action="store_true", help="ride the plan (controlled general model)"
    )
    pl.add_argument("--rrd", type=Path, help="with --simulate: write the ride's recording")
    _engine_option(pl)

    ad = sub.add_parser(
        "advise", help="per curve: the radius and spiral for a speed, the time it costs, a fix"
    )
    ad.add_argument("guideway", type=Path, help="a guideway: .toml, .ifc, .xml")
    _alignment_option(ad)
    ad.add_argument("--speed", type=float, metavar="V", help="m/s (default: line speed)")
    ad.add_argument("--json", action="store_true", help="print one JSON object")

    op = sub.add_parser("operate", help="run a fleet on a network (docs/network.md)")
    op.add_argument("network", type=Path, help="a network file ([[link]] rows)")
    op.add_argument("--vehicles", type=int, default=10, help="fleet size (default 10)")
    src = op.add_mutually_exclusive_group()
    src.add_argument("--demand", type=Path, metavar="TRIPS.csv", help="origin,destination,time_s")
    src.add_argument(
        "--trips-per-hour", type=float, metavar="R", help="random trips (default 120/h)"
    )
    op.add_argument("--duration-s", type=float, default=3600.0, help="default 3600 s")
    op.add_argument("--seed", type=int, default=1, help="random trips' seed (default 1)")
    op.add_argument("--json", action="store_true", help="print one JSON object")
    op.add_argument("--csv", type=Path, help="write one row per trip")
    op.add_argument("--rrd", type=Path, help="write the run's rerun recording")
    op.add_argument(
        "--ride",
        type=int,
        metavar="K",
        help="ride trip K (the K-th row of --csv) with full dynamics; with --rrd, F_ride.rrd",
    )
    _engine_option(op)

    e = sub.add_parser("export", help="beam mesh (.glb/.stl/.obj) or station table (.csv)")
    e.add_argument("guideway", type=Path)
    _alignment_option(e)
    e.add_argument("--mesh", type=Path, help="mesh file; format by extension")
    e.add_argument("--csv", type=Path, help="station table")
    e.add_argument("--step-m", type=float, default=1.0, help="station spacing (default 1 m)")
    e.add_argument("--section", choices=("box", "i_beam"), default="box", help="beam cross-section")
    if command in RECORDING_COMMANDS:
        from atn_viz.viz.viewers import add_viewer_args

        add_viewer_args(
            {"demo": d, "simulate": sm, "reproduce": rp, "sweep": sw, "compare": cp}[command]
        )
    return p


def _alignment_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--alignment", metavar="NAME", help="which alignment of an IFC or LandXML file (by name)"
    )


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    command = next((w for w in words if not w.startswith("-")), None)
    args = _parser(command).parse_args(argv)
    if args.command is None:
        _parser().print_help()
        return EXIT_OK
    handler = {
        "demo": _demo,
        "validate": _validate,
        "export": _export,
        "simulate": _simulate,
        "reproduce": _reproduce,
        "editor": _editor,
        "sweep": _sweep,
        "compare": _compare,
        "convert": _convert,
        "plan": _plan,
        "advise": _advise,
        "operate": _operate,
    }[args.command]
    try:
        # floating-point warnings would print beside the one-line error: the code checks
        # finiteness itself wherever a value matters
        # --stdout carries the recording alone: every other line goes to stderr
        to_stderr = (
            contextlib.redirect_stdout(sys.stderr)
            if getattr(args, "stdout", False)
            else contextlib.nullcontext()
        )
        with np.errstate(all="ignore"), to_stderr:
            return int(handler(args))
    except InputError as exc:
        print(f"atn-viz: error: {exc.one_line()}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("atn-viz: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`atn-viz … | head`): stop quietly
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


def _load(path: Path, alignment: str | None = None) -> Guideway:
    from atn_viz.io.guideway_file import load_guideway

    return load_guideway(path, alignment)


def _validate(args: argparse.Namespace) -> int:
    if _is_network(args.guideway):
        return _validate_network(args)
    from atn_viz.geometry.validation import validate

    guideway = _load(args.guideway, args.alignment)
    report = validate(guideway)
    gap = None
    if args.guideway.suffix.lower() == ".ifc":
        from atn_viz.io.ifc import representation_gap

        gap = representation_gap(args.guideway, guideway.name, guideway)
    if args.json:
        out = report.as_dict()
        out["notes"] = list(guideway.notes)
        if args.guideway.suffix.lower() == ".ifc":
            out["representation_gap"] = (
                None
                if gap is None
                else {"value_m": gap[0], "at_station_m": gap[1] + guideway.start_station_m}
            )
        print(_json(out))
    else:
        print(format_report(report, guideway))
        for note in guideway.notes:
            print(f"note: {note}")
        if args.guideway.suffix.lower() == ".ifc":
            if gap is None:
                print("IFC geometric representation: none in the file (business logic only)")
            else:
                print(
                    f"IFC geometric representation vs business logic: largest distance "
                    f"{gap[0]:.3g} m at station {gap[1] + guideway.start_station_m:.3f} m "
                    "(the representation evaluated by IfcOpenShell)"
                )
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def _convert(args: argparse.Namespace) -> int:
    from atn_viz.io.interchange import SUFFIXES, convert

    for path, key in ((args.input, "IN"), (args.output, "OUT")):
        if path.suffix.lower() not in SUFFIXES:
            raise InputError(
                f"unknown format {path.suffix or '(no suffix)'!r}: use {', '.join(SUFFIXES)}",
                str(path),
                key,
            )
    started = time.perf_counter()
    notes = convert(args.input, args.output, args.alignment)
    for note in notes:
        print(f"inexact: {note}")
    took = time.perf_counter() - started
    print(f"wrote {args.output} ({len(notes)} inexact, {took:.2f} s)")
    return EXIT_OK


def format_report(report: Any, guideway: Any) -> str:
    """The human table of ``atn-viz validate``."""
    kind = "closed" if guideway.closed else "open"
    lines = [
        f"{report.guideway}: {report.length_m:.3f} m, {kind}, {guideway.kind} layout, "
        f"frame {guideway.frame}",
        f"{'check':<22}{'result':<8}{'worst':>12}{'limit':>12}{'at s [m]':>12}",
    ]
    for c in report.checks:
        result = "skip" if c.skipped else ("pass" if c.passed else "FAIL")
        value, limit, at = c.cells()
        lines.append(f"{c.name:<22}{result:<8}{value:>12}{limit:>12}{at:>12}")
        if c.message and not c.skipped and (not c.passed or c.limit is None):
            lines.append(f"    {c.message}")
    fr = report.frenet
    note = f"Frenet frame: orthonormality {fr.max_orthonormality_error:.2g} where defined"
    if report.frenet_undefined_m:
        spans = ", ".join(f"{a:.1f}–{b:.1f}" for a, b in report.frenet_undefined_m[:4])
        more = " …" if len(report.frenet_undefined_m) > 4 else ""
        note += f"; undefined (κ = 0) at s {spans}{more} m"
    if report.frenet_flips_m:
        note += "; flips at s " + ", ".join(f"{x:.1f}" for x in report.frenet_flips_m[:6]) + " m"
    lines.append(note)
    failed = [c.name for c in report.checks if not c.passed]
    total = len(report.checks)
    if failed:
        lines.append(f"FAILED: {len(failed)} of {total} checks ({', '.join(failed)})")
    else:
        skipped = sum(c.skipped for c in report.checks)
        lines.append(
            f"passed: {total - skipped} checks" + (f", {skipped} skipped" if skipped else "")
        )
    return "\n".join(lines)


def _progress_printer() -> Any:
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
    from atn_viz.sim.result import flat_metrics

    lines = []
    for key, value in flat_metrics(metrics).items():
        shown = (
            f"{value:.6g}" if isinstance(value, float) else ("-" if value is None else str(value))
        )
        lines.append(f"{key:<32}{shown}")
    return "\n".join(lines)


def _engine_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--engine",
        choices=("auto", "compiled", "reference"),
        default="auto",
        help="compiled (numba) where it applies, else the reference Python path (default auto)",
    )


def _fleet_engine(args: argparse.Namespace) -> str:
    """A fleet's motion loop for ``--engine``: compiled unless the reference is asked for."""
    return "reference" if args.engine == "reference" else "compiled"


def _say_if_compiling(engine: str) -> None:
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


def _simulate(args: argparse.Namespace) -> int:
    from atn_viz.io.output import output_target
    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.viz.viewers import destinations

    where = destinations(args, args.rrd)
    loaded = [load_scenario(path) for path in args.scenario]
    if len(loaded) > 1 and args.csv is not None:
        raise InputError("one scenario per time-series CSV; give one scenario", key="--csv")
    inputs = _inputs(*args.scenario, *(x for scn, cg in loaded for x in (scn.guideway, cg)))
    for target, key in ((args.csv, "--csv"), (where.file, "--rrd")):
        if target is not None:
            output_target(target, inputs, key)
    if len(loaded) > 1:
        return _simulate_several(args, loaded, where, inputs)
    scenario, controller_guideway = loaded[0]
    live = _live(where, scenario.name)
    result = _run_streamed(scenario, controller_guideway, args.engine, live)
    if args.csv is not None:
        _write(args.csv, lambda p: result.to_csv(p), inputs, "--csv")
        print(f"wrote {args.csv} ({len(result.t_s)} samples)", file=sys.stderr)
    if where.file is not None:
        from atn_viz.viz.recording import write_recording

        _write(where.file, lambda p: write_recording(result, scenario, p), inputs, "--rrd")
        print(f"wrote {where.file}", file=sys.stderr)
    if args.json:
        print(_json({"scenario": scenario.name, **result.metrics}))
    else:
        print(
            f"{scenario.name}: {result.t_s[-1]:.2f} s simulated, {len(result.t_s)} samples "
            f"({result.engine} engine)"
        )
        print(format_metrics(result.metrics))
        if result.curvature_jumps:
            print("note: the guideway has curvature jumps; the integrator stopped at each joint")
    if live is not None:
        live.close()
    if result.failed:
        print(f"atn-viz: run failed: {printable(result.end_reason)}", file=sys.stderr)
        return EXIT_RUN_FAILED
    return EXIT_OK


def _live(where: Any, name: str) -> Any:
    """Live viewer streams when the flags ask for any (else ``None``: nothing opens)."""
    if not where.live:
        return None
    from atn_viz.viz.viewers import LiveViewers

    return LiveViewers(where, name).open()


def _run_streamed(scenario: Any, controller_guideway: Any, engine: str, live: Any) -> Any:
    """Run a scenario; with live viewers, its samples go to them as they are computed."""
    from atn_viz.sim.runner import Simulation

    sim = Simulation(scenario, controller_guideway, engine=engine)
    _say_if_compiling(sim.engine)
    if live is None or not live.active:
        return sim.run(_progress_printer())
    from atn_viz.viz import recording

    live.log(lambda r: r.send_blueprint(recording.run_blueprint(scenario)))
    live.log(lambda r: recording.log_scene(r, scenario))

    def stream(chunk: Any) -> None:
        live.log(lambda r: recording.log_samples(r, chunk, scenario))

    result = sim.run(_progress_printer(), on_samples=stream)
    live.log(lambda r: recording.log_text(r, result, scenario))
    return result


def _simulate_several(
    args: argparse.Namespace, loaded: list[Any], where: Any, inputs: list[Path]
) -> int:
    """Several scenarios: run each, record them side by side (one colour per run); the
    outputs were checked against ``inputs`` before the runs."""
    from atn_viz.sim.runner import Simulation

    runs = []
    for scenario, cg in loaded:
        sim = Simulation(scenario, cg, engine=args.engine)
        _say_if_compiling(sim.engine)
        runs.append((scenario.name, sim.run(_progress_printer()), scenario))
    _record_side_by_side(runs, where, " vs ".join(name for name, _, _ in runs))
    if args.json:
        print(_json({"runs": [{"scenario": name, **r.metrics} for name, r, _ in runs]}))
    else:
        for name, r, _ in runs:
            print(f"{name}: {r.t_s[-1]:.2f} s simulated ({r.engine} engine)")
            print(format_metrics(r.metrics))
    failed = [r for _, r, _ in runs if r.failed]
    for r in failed:
        print(f"atn-viz: run failed: {r.name}: {printable(r.end_reason)}", file=sys.stderr)
    return EXIT_RUN_FAILED if failed else EXIT_OK


def _compare(args: argparse.Namespace) -> int:
    from atn_viz.viz import recording
    from atn_viz.viz.viewers import destinations

    where = destinations(args, args.out, "--out")
    assert where.file is not None
    for path in args.recordings:
        if not path.is_file():
            raise InputError("file not found", str(path))
    slugs = _write(
        where.file,
        lambda p: recording.compare_recordings(list(args.recordings), p),
        list(args.recordings),
        "--out",
    )
    print(f"wrote {where.file}: {', '.join(slugs)} side by side")
    live = _live(where, " vs ".join(slugs))
    if live is not None:
        from rerun.chunk import RrdReader

        reader = RrdReader(str(where.file))
        chunks = list(reader.store().stream().to_chunks())
        duration = recording.recording_duration_s(chunks)
        live.log(lambda r: r.send_blueprint(recording.comparison_blueprint(slugs, duration)))
        live.log(lambda r: r.send_chunks(chunks))
        live.close()
    return EXIT_OK


def _inputs(*sources: Any) -> list[Path]:
    """The files a command reads (paths, guideways' own files), never to be written over."""
    out: list[Path] = []
    for s in sources:
        if s is None:
            continue
        out += [Path(f) for f in s.files] if hasattr(s, "files") else [Path(s)]
    return out


def _write(path: Path, write: Any, inputs: list[Path], key: str) -> Any:
    from atn_viz.io.output import write_atomically

    return write_atomically(path, write, inputs=inputs, key=key)


def _json(obj: Any) -> str:
    """Strict JSON (no NaN): a value that is not a finite number is ``null``."""
    return json.dumps(_finite(obj), indent=2, allow_nan=False)


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    return obj


def _reproduce(args: argparse.Namespace) -> int:
    from atn_viz.sim import studies

    names = args.studies or list(studies.STUDIES)
    unknown = [n for n in names if n not in studies.STUDIES]
    if unknown:
        raise InputError(
            f"unknown study {unknown[0]!r}; known: {', '.join(studies.STUDIES)}", key="reproduce"
        )
    from atn_viz.viz.viewers import destinations

    where = destinations(args, None)
    out: dict[str, Any] = {}
    runs: list[tuple[str, Any, Any]] = []
    for name in names:
        if not args.json:
            print(f"== {name} ==", flush=True)
        study = studies.STUDIES[name]()
        _study_outputs(study, args.plots, args.rrd_dir)
        runs += [(Path(scn.source).stem or scn.name, r, scn) for r, scn in study.sources]
        out[name] = study.data
        if not args.json:
            print(study.table, flush=True)
            print()
    if args.json:
        print(_json({"studies": out}))
    if runs and (where.file is not None or where.live):
        _record_side_by_side(runs, where, "the thesis studies")
    return EXIT_OK


def _record_side_by_side(runs: list[tuple[str, Any, Any]], where: Any, title: str) -> None:
    """Runs side by side: into the ``--save`` file, and to the live viewers if asked."""
    from atn_viz.viz import recording

    if where.file is not None:
        _write(where.file, lambda p: recording.write_comparison(runs, p), [], "--save")
        print(f"wrote {where.file} ({len(runs)} runs side by side)", file=sys.stderr)
    live = _live(where, title)
    if live is not None:
        slugs = recording.run_slugs([name for name, _, _ in runs])
        duration = max(float(r.t_s[-1]) for _, r, _ in runs)
        live.log(lambda r: r.send_blueprint(recording.comparison_blueprint(slugs, duration)))
        live.log(lambda r: recording.log_comparison(r, runs))
        live.close()


def _study_outputs(study: Any, plots: Path | None, rrd_dir: Path | None) -> None:
    """A study's figure (controlled studies) and one recording per run, where asked for."""
    for folder, key in ((plots, "--plots"), (rrd_dir, "--rrd-dir")):
        if folder is not None:
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise InputError(
                    f"cannot make the folder: {exc.strerror}", str(folder), key
                ) from None
    if plots is not None and study.figure:
        from atn_viz.viz.plots import controlled_figure

        title = study.table.splitlines()[0]
        png = plots / f"{study.figure}.png"
        _write(
            png, lambda p: controlled_figure(study.results, study.labels, p, title), [], "--plots"
        )
    if rrd_dir is not None:
        from atn_viz.viz.recording import write_recording

        for result, scn in study.sources:
            rrd = rrd_dir / f"{Path(scn.source).stem}.rrd"
            _write(rrd, lambda p, r=result, s=scn: write_recording(r, s, p), [], "--rrd-dir")


def _network_sweep_base(path: Path) -> Path | None:
    """The network a sweep file's ``base`` names, if it names a network."""
    from atn_viz.io.fields import read_toml

    data = read_toml(path)
    base = data.get("base") if isinstance(data, dict) else None
    if isinstance(base, str) and _is_network(path.parent / base):
        return path.parent / base
    return None


def _capacity_sweep(args: argparse.Namespace, base: Path) -> int:
    from atn_viz.io.fields import Fields, read_toml
    from atn_viz.io.output import output_target
    from atn_viz.network.capacity import (
        check_network_sweep_options,
        knee,
        load_capacity_sweep,
        plot_capacity,
        run_capacity_sweep,
    )
    from atn_viz.network.file import load_network

    check_network_sweep_options(args.resume)
    if args.rrd is not None:
        raise InputError("a network sweep has no recording; run operate --rrd", key="--rrd")
    top = Fields(read_toml(args.sweep), str(args.sweep))
    top.take_str("base")
    sweep = load_capacity_sweep(top, base)
    net = load_network(base)  # a broken network is one line now, not a row per run
    inputs = [args.sweep, base]
    output_target(args.out, inputs, "--out")
    if args.plot is not None:
        if args.plot.suffix.lower() != ".png":
            raise InputError("the figure is a PNG: give F.png", str(args.plot), "--plot")
        output_target(args.plot, inputs, "--plot")
    t0 = time.perf_counter()

    def progress(done: int, total: int) -> None:
        print(f"  sweep: {done}/{total} runs", file=sys.stderr, flush=True)

    rows = run_capacity_sweep(
        sweep, args.out, args.workers, progress, args.scheduler, _fleet_engine(args)
    )
    print(f"{len(rows)} runs in {time.perf_counter() - t0:.1f} s; rows in {args.out}")
    for n in sweep.vehicles:
        k = knee(rows, n)
        print(f"  {n} vehicles: " + (f"saturates at {k:g} trips/h" if k else "no knee in range"))
    if args.plot is not None:
        _write(
            args.plot, lambda p: plot_capacity(rows, p, f"{net.name}: capacity"), inputs, "--plot"
        )
        print(f"wrote {args.plot}", file=sys.stderr)
    return EXIT_OK


def _sweep(args: argparse.Namespace) -> int:
    from atn_viz.sim.sweep import check_rank_metric, load_sweep, run_sweep
    from atn_viz.viz.viewers import destinations

    if args.workers < 1:
        raise InputError(f"must be ≥ 1, got {args.workers}", key="--workers")
    if args.keep < 1:
        raise InputError(f"must be ≥ 1, got {args.keep}", key="--keep")
    if not args.sweep.is_file():
        raise InputError("file not found", str(args.sweep))
    base = _network_sweep_base(args.sweep)
    if base is not None:
        return _capacity_sweep(args, base)
    if args.plot is not None:
        raise InputError("only a network sweep draws a capacity curve", key="--plot")
    check_rank_metric(args.by)
    where = destinations(args, args.rrd)
    if where.file is not None:
        from atn_viz.io.output import output_target

        output_target(where.file, [args.sweep], "--rrd")
    if not args.out.parent.exists():
        raise InputError("folder does not exist", str(args.out.parent), "--out")
    sweep = load_sweep(args.sweep)
    _say_if_compiling("reference" if args.engine == "reference" else "compiled")
    t0 = time.perf_counter()
    tty = sys.stderr.isatty()

    def progress(done: int, total: int) -> None:
        if tty or done == total or done % max(1, total // 20) == 0:
            rate = done / max(time.perf_counter() - t0, 1e-9)
            end = "" if tty and done < total else "\n"
            print(
                f"\r  sweep: {done}/{total} runs ({rate:.1f}/s)",
                end=end,
                file=sys.stderr,
                flush=True,
            )

    live = _live(where, f"sweep {args.sweep.stem}")
    on_row = None
    if live is not None:
        from atn_viz.viz.recording import log_sweep_row

        def on_row(row: dict[str, Any]) -> None:
            live.log(lambda r: log_sweep_row(r, row, args.by))

    ran = run_sweep(
        sweep,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        progress=progress,
        engine=args.engine,
        on_row=on_row,
    )
    print(
        f"{ran} runs in {time.perf_counter() - t0:.1f} s ({sweep.size} in the sweep); "
        f"rows in {args.out}"
    )
    if live is not None:
        live.close(wait_for_ctrl_c=where.file is None)
    if where.file is not None:
        _record_kept_runs(sweep, args, where)
    return EXIT_OK


def _record_kept_runs(sweep: Any, args: argparse.Namespace, where: Any) -> None:
    """The ``--keep`` best and worst runs by ``--by``, run again and recorded side by side."""
    from atn_viz.sim.runner import Simulation
    from atn_viz.sim.sweep import ranked_rows, scenario_for

    chosen = ranked_rows(args.out, args.by, args.keep)
    params = dict(sweep.runs())
    runs = []
    for label, row in chosen:
        scn, cg = scenario_for(str(sweep.base), params[int(row["run_id"])])
        runs.append((label, Simulation(scn, cg, engine=args.engine).run(), scn))
    if runs:
        _record_side_by_side(
            runs, replace(where, connect=None, serve=False, stdout=False, spawn=False), args.by
        )


def _editor(args: argparse.Namespace) -> int:
    from atn_viz.resources import editor_app

    if args.guideway is not None and not args.guideway.is_file():
        raise InputError("file not found", str(args.guideway))
    if not 0 <= args.port <= 65535:
        raise InputError(f"must be 0..65535, got {args.port}", key="--port")
    editor_app().run_editor(args.guideway, host=args.host, port=args.port, alignment=args.alignment)
    return EXIT_OK


def _is_network(path: Path) -> bool:
    """A ``.toml`` file with ``[[link]]`` rows is a network (docs/network.md)."""
    if path.suffix.lower() != ".toml" or not path.is_file():
        return False
    from atn_viz.io.fields import read_toml
    from atn_viz.network.file import is_network_document

    return is_network_document(read_toml(path))


def _validate_network(args: argparse.Namespace) -> int:
    from atn_viz.network.file import load_network
    from atn_viz.network.validate import format_network_report, validate_network

    if args.alignment is not None:
        raise InputError("a network names its links' alignments itself", key="--alignment")
    report = validate_network(load_network(args.guideway))
    print(_json(report.as_dict()) if args.json else format_network_report(report))
    return EXIT_OK if report.passed else EXIT_CHECK_FAILED


def _plan(args: argparse.Namespace) -> int:
    from atn_viz.io.output import output_target
    from atn_viz.planning.output import format_plan, plot_plan, write_plan_csv
    from atn_viz.planning.speed import plan_trip, trip_of

    if args.rrd is not None and not args.simulate:
        raise InputError("a recording needs --simulate", key="--rrd")
    if args.step_m is not None and not (math.isfinite(args.step_m) and 0.05 <= args.step_m <= 50):
        raise InputError(f"must be between 0.05 and 50 m, got {args.step_m:g}", key="--step-m")
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        raise InputError("the figure is a PNG: give F.png", str(args.plot), "--plot")
    guideway = _load(args.guideway, args.alignment)
    inputs = _inputs(args.guideway, guideway)
    for target, key in ((args.csv, "--csv"), (args.plot, "--plot"), (args.rrd, "--rrd")):
        if target is not None:
            output_target(target, inputs, key)
    trip = trip_of(guideway, args.from_s, args.to_s, tuple(args.stop), args.dwell_s)
    t0 = time.perf_counter()
    plan = plan_trip(guideway, trip, step_m=args.step_m)
    wall = time.perf_counter() - t0
    if args.csv is not None:
        rows = _write(args.csv, lambda p: write_plan_csv(plan, p), inputs, "--csv")
        print(f"wrote {args.csv} ({rows} stations)", file=sys.stderr)
    if args.plot is not None:
        _write(args.plot, lambda p: plot_plan(plan, p), inputs, "--plot")
        print(f"wrote {args.plot}", file=sys.stderr)
    ride = None
    if args.simulate:
        ride = _ride_plan(plan, args, inputs)
    if args.json:
        out = {**plan.as_dict(), "wall_s": wall}
        if ride is not None:
            out["ride"] = ride
        print(_json(out))
    else:
        print(format_plan(plan))
        if ride is not None:
            print(f"ride: {ride['summary']}")
    if ride is not None and ride["failed"]:
        return EXIT_RUN_FAILED
    return EXIT_OK


def _advise(args: argparse.Namespace) -> int:
    from atn_viz.io.fields import read_toml
    from atn_viz.planning.advice import advise, format_advice

    if args.speed is not None and not (math.isfinite(args.speed) and 0 < args.speed <= 1000):
        raise InputError(f"must be a speed in m/s > 0, got {args.speed:g}", key="--speed")
    guideway = _load(args.guideway, args.alignment)
    document = read_toml(args.guideway) if args.guideway.suffix.lower() == ".toml" else None
    t0 = time.perf_counter()
    out = advise(guideway, document, args.speed)
    out["wall_s"] = time.perf_counter() - t0
    print(_json(out) if args.json else format_advice(out))
    return EXIT_OK


def _operate(args: argparse.Namespace) -> int:
    from atn_viz.io.output import output_target
    from atn_viz.network.file import load_network
    from atn_viz.network.operate import Operation, operate, random_trips, read_demand

    if not 1 <= args.vehicles <= 2000:
        raise InputError(f"must be 1..2000, got {args.vehicles}", key="--vehicles")
    if not (math.isfinite(args.duration_s) and 0 < args.duration_s <= 86400):
        raise InputError(f"must be 0 to 86400 s, got {args.duration_s:g}", key="--duration-s")
    rate = 120.0 if args.trips_per_hour is None else args.trips_per_hour
    if not (math.isfinite(rate) and 0 <= rate <= 1e5):
        raise InputError(f"must be 0 to 100000, got {rate:g}", key="--trips-per-hour")
    if not _is_network(args.network):
        raise InputError("not a network file (it has no [[link]] rows)", str(args.network))
    net = load_network(args.network)
    inputs = [args.network, *((args.demand,) if args.demand else ())]
    for target, key in ((args.csv, "--csv"), (args.rrd, "--rrd")):
        if target is not None:
            output_target(target, inputs, key)
    if args.demand is not None:
        trips = read_demand(args.demand, net)
    else:
        trips = random_trips(net, rate, args.duration_s, args.seed)
    op = Operation.of(net, args.vehicles, args.duration_s)
    log: list[Any] = []
    recorder = None
    if args.rrd is not None:
        from atn_viz.network.recording import Recorder

        recorder = Recorder(net, list(net.links))
    tracks = None
    if args.ride is not None:
        if args.ride < 1:
            raise InputError(f"trips are numbered from 1, got {args.ride}", key="--ride")
        from atn_viz.network.ride import Tracks

        tracks = Tracks(list(net.links))

    def on_step(t: float, vs: Any, waiting: Any) -> None:
        for listener in (recorder, tracks):
            if listener is not None:
                listener(t, vs, waiting)

    engine = _fleet_engine(args)
    if engine == "compiled":
        from atn_viz.network import motion

        if not motion.is_cached():
            print(
                "compiling the fleet's motion loop for this machine (once, ~5 s; cached after)…",
                file=sys.stderr,
                flush=True,
            )
    out = operate(net, op, trips, _progress_printer(), on_step=on_step, trip_log=log, engine=engine)
    if tracks is not None:
        out["ride"] = _ride_trip(net, tracks, log, args, inputs)
    if recorder is not None:
        from atn_viz.network.recording import write_operate_recording

        _write(args.rrd, lambda p: write_operate_recording(recorder, out, p, log), inputs, "--rrd")
        print(f"wrote {args.rrd}", file=sys.stderr)
    if args.csv is not None:
        from atn_viz.network.operate import write_trips_csv

        _write(args.csv, lambda p: write_trips_csv(log, p), inputs, "--csv")
        print(f"wrote {args.csv} ({len(log)} trips)", file=sys.stderr)
    if args.json:
        print(_json(out))
    else:
        print(
            f"{out['network']}: {out['vehicles']} vehicles, {out['duration_s']:g} s: "
            f"{out['trips_completed']} of {out['trips_requested']} trips; wait "
            f"{_num(out['wait_time_mean_s'])} s mean, {_num(out['wait_time_p95_s'])} s p95; "
            f"trip time ×{_num(out['trip_time_ratio_mean'])} of unobstructed; smallest gap "
            f"{_num(out['min_gap_ratio'])} × the safe one; merge delay "
            f"{_num(out['merge_delay_mean_s'])} s mean; {_comfort_words(out['comfort'])} "
            f"({out['wall_s']:.1f} s)"
        )
    return EXIT_OK


def _ride_trip(
    net: Any, tracks: Any, log: list[Any], args: argparse.Namespace, inputs: list[Path]
) -> dict[str, Any]:
    """``operate --ride K``: trip K with full dynamics (docs/network.md)."""
    from atn_viz.network.ride import ride_trip

    if args.ride > len(log):
        raise InputError(f"the run had {len(log)} trips, not {args.ride}", key="--ride")
    trip = log[args.ride - 1]
    result, scenario = ride_trip(net, tracks, trip, net.stations[trip["origin"]].dwell_s)
    if args.rrd is not None:
        from atn_viz.viz.recording import write_recording

        path = args.rrd.with_name(args.rrd.stem + "_ride.rrd")
        _write(path, lambda p: write_recording(result, scenario, p), inputs, "--rrd")
        print(f"wrote {path}", file=sys.stderr)
    return {"trip": args.ride, **{k: trip[k] for k in ("origin", "destination")}, **result.metrics}


def _comfort_words(c: dict[str, Any]) -> str:
    """``operate``'s comfort in a phrase: EN 12299 N_MV and P_CT over the trips scored."""
    n_mv, p_ct = c["n_mv"], c["p_ct_standing_pct"]
    if n_mv is None or p_ct is None:
        return "no completed trip to score for comfort"
    return (
        f"N_MV {n_mv['mean']:.2f} mean ({n_mv['p95']:.2f} p95), P_CT standing "
        f"{p_ct['max']:.1f} % worst over {c['trips_scored']} trips"
    )


def _num(x: Any) -> str:
    return "-" if x is None else f"{x:.3g}"


def _ride_plan(plan: Any, args: argparse.Namespace, inputs: list[Path]) -> dict[str, Any]:
    """``plan --simulate``: ride the plan (docs/planning.md, "Ride it"); the ride's metrics
    and how close it kept to each planned limit."""
    from atn_viz.planning.ride import ride_ratios, ride_scenario
    from atn_viz.sim.runner import Simulation

    scenario = ride_scenario(plan)
    sim = Simulation(scenario, engine=args.engine)
    _say_if_compiling(sim.engine)
    result = sim.run(_progress_printer())
    if args.rrd is not None:
        from atn_viz.viz.recording import write_recording

        _write(args.rrd, lambda p: write_recording(result, scenario, p), inputs, "--rrd")
        print(f"wrote {args.rrd}", file=sys.stderr)
    ratios = ride_ratios(result, plan) if not result.failed else {}
    worst = max(ratios, key=lambda k: ratios[k]) if ratios else None
    summary = (
        f"{result.t_s[-1]:.2f} s simulated ({result.end_reason}); largest ride value / planned "
        f"limit {ratios[worst]:.3f} ({worst})"
        if worst
        else f"failed: {printable(result.end_reason)}"
    )
    return {
        "summary": summary,
        "failed": result.failed,
        "end_reason": result.end_reason,
        "duration_s": float(result.t_s[-1]),
        "limit_ratio": ratios,
        "metrics": result.metrics,
    }


def _export(args: argparse.Namespace) -> int:
    from atn_viz.io.output import output_target
    from atn_viz.io.stations import station_count

    if args.mesh is None and args.csv is None:
        raise InputError("give --mesh F.glb/.stl/.obj and/or --csv F", key="export")
    if args.mesh is not None:
        from atn_viz.io.mesh import check_mesh_path

        check_mesh_path(args.mesh)
    guideway = _load(args.guideway, args.alignment)
    inputs = _inputs(args.guideway, guideway)
    station_count(guideway, args.step_m, key="--step-m")  # before anything is written
    for target, key in ((args.csv, "--csv"), (args.mesh, "--mesh")):
        if target is not None:
            output_target(target, inputs, key)
    if args.csv is not None:
        from atn_viz.io.stations import write_station_csv

        rows = _write(
            args.csv, lambda p: write_station_csv(guideway, p, args.step_m), inputs, "--csv"
        )
        print(f"wrote {args.csv} ({rows} stations)")
    if args.mesh is not None:
        from atn_viz.io.mesh import BeamSection, export_mesh

        section = BeamSection(kind=args.section)
        faces = _write(
            args.mesh, lambda p: export_mesh(guideway, p, section, args.step_m), inputs, "--mesh"
        )
        print(f"wrote {args.mesh} ({faces} faces)")
    return EXIT_OK


def _demo(args: argparse.Namespace) -> int:
    """The main job on the embedded default: validate the demo loop, export it, ride it."""
    from atn_viz.geometry.validation import validate
    from atn_viz.io.mesh import export_mesh
    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.io.stations import write_station_csv
    from atn_viz.resources import default_guideway, default_scenario

    t0 = time.perf_counter()
    guideway = _load(default_guideway())
    report = validate(guideway)
    print(format_report(report, guideway))
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"cannot make the folder: {exc.strerror}", str(args.out), "--out"
        ) from None
    mesh = args.out / "demo_loop.glb"
    table = args.out / "demo_loop_stations.csv"
    faces = _write(mesh, lambda p: export_mesh(guideway, p), [], "--out")
    rows = _write(table, lambda p: write_station_csv(guideway, p), [], "--out")
    print(f"wrote {mesh} ({faces} faces) and {table} ({rows} stations)")
    scenario, controller_guideway = load_scenario(default_scenario())
    from atn_viz.viz.viewers import destinations

    where = destinations(args, None)
    live = _live(where, scenario.name)
    result = _run_streamed(scenario, controller_guideway, args.engine, live)
    if live is not None:
        live.close(wait_for_ctrl_c=False)
    if where.file is not None:
        from atn_viz.viz.recording import write_recording

        _write(where.file, lambda p: write_recording(result, scenario, p), [], "--save")
    run_csv = args.out / "demo_controlled.csv"
    _write(run_csv, lambda p: result.to_csv(p), [], "--out")
    from atn_viz.viz.recording import write_recording

    run_rrd = args.out / "demo_controlled.rrd"
    _write(run_rrd, lambda p: write_recording(result, scenario, p), [], "--out")
    print(
        f"\n{scenario.name}: {result.t_s[-1]:.1f} s simulated ({result.end_reason}, "
        f"{result.engine} engine, {result.metrics['wall_s']:.3f} s)"
    )
    print(format_metrics(result.metrics))
    print(f"wrote {run_csv} ({len(result.t_s)} samples) and {run_rrd} (open it: rerun {run_rrd})")
    print(f"all done in {time.perf_counter() - t0:.2f} s")
    if result.failed:
        return EXIT_RUN_FAILED
    if not report.passed:
        return EXIT_CHECK_FAILED
    if not args.no_editor:
        from atn_viz.resources import editor_app

        print("\nstarting the editor on the demo loop (--no-editor to skip)", flush=True)
        editor_app().run_editor(None, port=args.port)
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
