"""``atn-viz plan GUIDEWAY``: the fastest comfortable speed profile, where it is held down
and by what; ``--simulate`` rides it (docs/planning.md)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from atn_viz.cli.common import (
    EXIT_OK,
    EXIT_RUN_FAILED,
    alignment_option,
    check_outputs,
    engine_option,
    finite_option,
    inputs_of,
    load,
    png_option,
    progress_printer,
    simulation,
    to_json,
    write,
    write_run_recording,
)
from atn_viz.errors import InputError, printable

HELP = "the fastest comfortable speed profile along a guideway (docs/planning.md)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("guideway", type=Path, help="a guideway: .toml, .ifc, .xml")
    alignment_option(p)
    p.add_argument("--from", dest="from_s", type=float, metavar="S", help="start station, m")
    p.add_argument("--to", dest="to_s", type=float, metavar="S", help="end station, m")
    p.add_argument(
        "--stop", type=float, nargs="+", default=[], metavar="S", help="intermediate stops, m"
    )
    p.add_argument("--dwell-s", type=float, metavar="T", help="dwell at each stop (default 20 s)")
    p.add_argument("--step-m", type=float, metavar="H", help="grid step (default 1 m)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--csv", type=Path, help="write the profile: s_m, t_s, v_mps, a_mps2, …")
    p.add_argument("--plot", type=Path, metavar="F.png", help="speed against station, limits")
    p.add_argument(
        "--simulate", action="store_true", help="ride the plan (controlled general model)"
    )
    p.add_argument("--rrd", type=Path, help="with --simulate: write the ride's recording")
    engine_option(p)


def run(args: argparse.Namespace) -> int:
    from atn_viz.planning.output import format_plan, plot_plan, write_plan_csv
    from atn_viz.planning.speed import plan_trip, trip_of

    if args.rrd is not None and not args.simulate:
        raise InputError("a recording needs --simulate", key="--rrd")
    finite_option(args.step_m, 0.05, 50.0, "--step-m", " m")
    png_option(args.plot)
    guideway = load(args.guideway, args.alignment)
    inputs = inputs_of(args.guideway, guideway)
    check_outputs([(args.csv, "--csv"), (args.plot, "--plot"), (args.rrd, "--rrd")], inputs)
    trip = trip_of(guideway, args.from_s, args.to_s, tuple(args.stop), args.dwell_s)
    t0 = time.perf_counter()
    plan = plan_trip(guideway, trip, step_m=args.step_m)
    wall = time.perf_counter() - t0
    if args.csv is not None:
        rows = write(args.csv, lambda p: write_plan_csv(plan, p), inputs, "--csv")
        print(f"wrote {args.csv} ({rows} stations)", file=sys.stderr)
    if args.plot is not None:
        write(args.plot, lambda p: plot_plan(plan, p), inputs, "--plot")
        print(f"wrote {args.plot}", file=sys.stderr)
    ride = _ride_plan(plan, args, inputs) if args.simulate else None
    if args.json:
        out = {**plan.as_dict(), "wall_s": wall}
        if ride is not None:
            out["ride"] = ride
        print(to_json(out))
    else:
        print(format_plan(plan))
        if ride is not None:
            print(f"ride: {ride['summary']}")
    if ride is not None and ride["failed"]:
        return EXIT_RUN_FAILED
    return EXIT_OK


def _ride_plan(plan: Any, args: argparse.Namespace, inputs: list[Path]) -> dict[str, Any]:
    """``plan --simulate``: ride the plan (docs/planning.md, "Ride it"); the ride's metrics
    and how close it kept to each planned limit."""
    from atn_viz.sim.ride import ride_ratios, ride_scenario

    scenario = ride_scenario(plan)
    result = simulation(scenario, engine=args.engine).run(progress_printer())
    if args.rrd is not None:
        write_run_recording(args.rrd, result, scenario, inputs, "--rrd")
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
