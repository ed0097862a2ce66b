"""``atn-viz simulate SCENARIO ...``: run scenarios, print their metrics, write the time
series and the recording; several scenarios are recorded side by side (docs/scenarios.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from atn_viz.cli.common import (
    EXIT_OK,
    EXIT_RUN_FAILED,
    check_outputs,
    engine_option,
    format_metrics,
    inputs_of,
    live_viewers,
    progress_printer,
    record_side_by_side,
    run_streamed,
    simulation,
    to_json,
    write,
    write_run_recording,
)
from atn_viz.errors import InputError, printable

HELP = "run scenarios; print their metrics"
RECORDS = True  # takes rerun's viewer flags (docs/formats.md, "Live viewers")
ONE_BLAS_THREAD = True  # its matrices are small (atn_viz.cli.one_blas_thread)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "scenario", type=Path, nargs="+", help="one scenario, or several to record side by side"
    )
    p.add_argument("--csv", type=Path, help="write the time series (docs/formats.md columns)")
    p.add_argument("--rrd", type=Path, help="write a rerun recording (the same as --save)")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")
    engine_option(p)


def run(args: argparse.Namespace) -> int:
    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.viz.viewers import destinations

    where = destinations(args, args.rrd)
    loaded = [load_scenario(path) for path in args.scenario]
    if len(loaded) > 1 and args.csv is not None:
        raise InputError("one scenario per time-series CSV; give one scenario", key="--csv")
    inputs = inputs_of(*args.scenario, *(x for scn, cg in loaded for x in (scn.guideway, cg)))
    check_outputs([(args.csv, "--csv"), (where.file, "--rrd")], inputs)
    if len(loaded) > 1:
        return _simulate_several(args, loaded, where)
    scenario, controller_guideway = loaded[0]
    live = live_viewers(where, scenario.name)
    record = where.file
    from atn_viz.cli import background  # (pickle) only where a run is recorded

    # the recording written beside the run by a second process (atn_viz.cli.background)
    writer = (
        background.start(
            _load_rerun, lambda r: write_run_recording(record, r, scenario, inputs, "--rrd")
        )
        if record is not None and live is None and (not record.exists() or record.is_file())
        else None
    )
    try:
        result = run_streamed(scenario, controller_guideway, args.engine, live)
        if writer is not None:
            writer.send(result)
        if args.csv is not None:
            write(args.csv, lambda p: result.to_csv(p), inputs, "--csv")
            print(f"wrote {args.csv} ({len(result.t_s)} samples)", file=sys.stderr)
        if record is not None:
            done, writer = writer is not None and writer.wait(), None
            if not done:
                write_run_recording(record, result, scenario, inputs, "--rrd")
            print(f"wrote {record}", file=sys.stderr)
    finally:
        if writer is not None:
            writer.cancel()
    if args.json:
        print(to_json({"scenario": scenario.name, **result.metrics}))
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


def _load_rerun() -> None:
    """What the recording's writer imports while the run is computed."""
    import rerun  # noqa: F401

    import atn_viz.viz.recording  # noqa: F401


def _simulate_several(args: argparse.Namespace, loaded: list[Any], where: Any) -> int:
    """Several scenarios: run each, record them side by side (one colour per run); the
    outputs were checked against the inputs before the runs."""
    runs = []
    for scenario, cg in loaded:
        result = simulation(scenario, cg, args.engine).run(progress_printer())
        runs.append((scenario.name, result, scenario))
    record_side_by_side(runs, where, " vs ".join(name for name, _, _ in runs))
    if args.json:
        print(to_json({"runs": [{"scenario": name, **r.metrics} for name, r, _ in runs]}))
    else:
        for name, r, _ in runs:
            print(f"{name}: {r.t_s[-1]:.2f} s simulated ({r.engine} engine)")
            print(format_metrics(r.metrics))
    failed = [r for _, r, _ in runs if r.failed]
    for r in failed:
        print(f"atn-viz: run failed: {r.name}: {printable(r.end_reason)}", file=sys.stderr)
    return EXIT_RUN_FAILED if failed else EXIT_OK
