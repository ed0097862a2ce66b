"""``atn-viz loads SCENARIO``: the vertical and lateral forces the simulated vehicle puts on
the beam, carried to the columns of its guideway's site; per column the largest reactions,
the base moment and the dynamic factor (docs/site.md, "Loads")."""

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
    inputs_of,
    progress_printer,
    simulation,
    to_json,
    write,
)
from atn_viz.errors import InputError

HELP = "loads the simulated vehicle puts on the columns of its guideway's site"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", type=Path, help="a scenario whose guideway has a [site]")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--csv", type=Path, help="write one row per column")
    p.add_argument(
        "--solver",
        choices=("pynite", "three_moment"),
        default="pynite",
        help="the beam: PyNiteFEA's frame model (default) or the three-moment equation",
    )
    engine_option(p)


def run(args: argparse.Namespace) -> int:
    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.site.checks import site_of

    scenario, controller_guideway = load_scenario(args.scenario)
    site = site_of(scenario.guideway)
    if site is None:
        raise InputError(
            "its guideway has no [site]: the loads go to the site's columns (docs/site.md)",
            str(args.scenario),
            "guideway",
        )
    inputs = inputs_of(args.scenario, scenario.guideway, controller_guideway)
    check_outputs([(args.csv, "--csv")], inputs)
    from atn_viz.sim.loads import column_loads_of

    result = simulation(scenario, controller_guideway, args.engine).run(progress_printer())
    if result.end_reason.startswith("failed"):
        print(f"atn-viz: the run {result.end_reason}", file=sys.stderr)
        return EXIT_RUN_FAILED
    report = column_loads_of(result, scenario, site, args.solver)
    rows = [c.as_dict() for c in report.loads]
    if args.csv is not None:
        write(args.csv, lambda p: _write_csv(p, rows), inputs, "--csv")
    if args.json:
        print(
            to_json(
                {
                    "scenario": scenario.name,
                    "beam": site.columns.beam,
                    "solver": args.solver,
                    "end_reason": result.end_reason,
                    "columns": rows,
                }
            )
        )
    else:
        print(_table(scenario.name, site.columns.beam, args.solver, report.loads))
        if args.csv is not None:
            print(f"wrote {args.csv} ({len(rows)} columns)", file=sys.stderr)
    return EXIT_OK


def _write_csv(path: Path, rows: list[dict[str, float | None]]) -> None:
    keys = (
        "station_m",
        "max_vertical_N",
        "max_lateral_N",
        "max_moment_Nm",
        "dynamic_factor",
        "max_beam_moment_Nm",
    )
    lines = [",".join(keys)]
    for r in rows:
        lines.append(",".join("" if r[k] is None else f"{r[k]:.9g}" for k in keys))
    path.write_text("\n".join(lines) + "\n")


def _table(name: str, beam: str, solver: str, loads: list[Any]) -> str:
    """The columns the vehicle loaded, one line each, kN and kN·m."""
    lines = [
        f"{name}: {len(loads)} columns, {beam} beam ({solver})",
        f"{'station [m]':>12}{'vertical [kN]':>15}{'lateral [kN]':>14}{'base M [kN·m]':>15}"
        f"{'dynamic':>10}{'beam M [kN·m]':>15}",
    ]
    for c in loads:
        if not c.max_vertical_N:
            continue  # a column the vehicle never loaded
        factor = "-" if c.dynamic_factor is None else f"{c.dynamic_factor:.4f}"
        lines.append(
            f"{c.station_m:>12.2f}{c.max_vertical_N / 1e3:>15.3f}{c.max_lateral_N / 1e3:>14.3f}"
            f"{c.max_moment_Nm / 1e3:>15.3f}{factor:>10}{c.max_beam_moment_Nm / 1e3:>15.3f}"
        )
    worst = max(loads, key=lambda c: c.max_vertical_N)
    lines.append(
        f"largest vertical reaction {worst.max_vertical_N / 1e3:.3f} kN at station "
        f"{worst.station_m:.2f} m"
    )
    return "\n".join(lines)
