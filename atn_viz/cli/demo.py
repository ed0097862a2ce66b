"""``atn-viz demo``: the main job on the embedded default, the demo loop: validate it,
export it, ride it, then open the editor (README, "Quick start")."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from atn_viz.cli.common import (
    EXIT_CHECK_FAILED,
    EXIT_OK,
    EXIT_RUN_FAILED,
    check_outputs,
    engine_option,
    format_metrics,
    live_viewers,
    load,
    make_folder,
    run_streamed,
    write,
    write_run_recording,
)

HELP = "the main job on the embedded demo loop: validate, export, ride, open the editor"
RECORDS = True


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default: out/)")
    p.add_argument("--no-editor", action="store_true", help="stop after writing the files")
    p.add_argument("--port", type=int, default=8080, help="the editor's port (default 8080)")
    p.add_argument(
        "--no-site",
        action="store_true",
        help="leave out the demo loop's site (guideways/demo_site.toml, docs/site.md): its "
        "checks and the profile sheet out/demo_site_profile.png",
    )
    engine_option(p)


def run(args: argparse.Namespace) -> int:
    from atn_viz.cli.editor import check_port, editor_app
    from atn_viz.cli.validate import format_report
    from atn_viz.geometry.validation import validate
    from atn_viz.io.mesh import export_mesh
    from atn_viz.io.scenario_file import load_scenario
    from atn_viz.io.stations import write_station_csv
    from atn_viz.resources import default_guideway, default_scenario
    from atn_viz.viz.viewers import destinations

    if not args.no_editor:
        check_port(args.port)
    t0 = time.perf_counter()
    where = destinations(args, None)
    check_outputs([(where.file, "--save")], [])
    make_folder(args.out, "--out")
    guideway = load(default_guideway())
    report = validate(guideway)
    print(format_report(report, guideway))
    if not args.no_site:  # the same loop on its shipped site (docs/site.md)
        report.checks += _site(args.out).checks
    mesh = args.out / "demo_loop.glb"
    table = args.out / "demo_loop_stations.csv"
    faces = write(mesh, lambda p: export_mesh(guideway, p), [], "--out")
    rows = write(table, lambda p: write_station_csv(guideway, p), [], "--out")
    print(f"wrote {mesh} ({faces} faces) and {table} ({rows} stations)")
    scenario, controller_guideway = load_scenario(default_scenario())
    live = live_viewers(where, scenario.name)
    result = run_streamed(scenario, controller_guideway, args.engine, live)
    if live is not None:
        live.close(wait_for_ctrl_c=False)
    if where.file is not None:
        write_run_recording(where.file, result, scenario, [], "--save")
    run_csv = args.out / "demo_controlled.csv"
    write(run_csv, lambda p: result.to_csv(p), [], "--out")
    run_rrd = args.out / "demo_controlled.rrd"
    write_run_recording(run_rrd, result, scenario, [], "--out")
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
        print("\nstarting the editor on the demo loop (--no-editor to skip)", flush=True)
        editor_app().run_editor(None, port=args.port)
    return EXIT_OK


def _site(out: Path) -> Any:
    """Check the demo loop on its shipped site, print the site's summary, write the sheet."""
    from atn_viz.cli.validate import format_site
    from atn_viz.resources import guideways_dir
    from atn_viz.site.checks import check_site, site_of
    from atn_viz.viz.profile_sheet import profile_sheet

    guideway = load(guideways_dir() / "demo_site.toml")
    site = site_of(guideway)
    assert site is not None
    report = check_site(guideway, site)
    for c in report.checks:
        value, limit, at = c.cells()
        print(f"{c.name:<22}{'pass' if c.passed else 'FAIL':<8}{value:>12}{limit:>12}{at:>12}")
    print(format_site(guideway, site, report))
    sheet = out / "demo_site_profile.png"
    write(sheet, lambda p: profile_sheet(guideway, site, report, p), [], "--out")
    print(f"wrote {sheet}")
    return report
