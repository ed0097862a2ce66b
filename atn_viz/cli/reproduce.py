"""``atn-viz reproduce [STUDY ...]``: rerun the thesis studies and print their tables;
figures and one recording per run on request (docs/studies.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from atn_viz.cli.common import (
    EXIT_OK,
    check_outputs,
    make_folder,
    record_side_by_side,
    to_json,
    write,
    write_run_recording,
)
from atn_viz.errors import InputError

HELP = "rerun the thesis studies and print their tables"
RECORDS = True


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("studies", nargs="*", metavar="STUDY", help="study names (default: all)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plots", type=Path, metavar="DIR", help="write PNG figures here")
    p.add_argument("--rrd-dir", type=Path, metavar="DIR", help="write one recording per run")


def run(args: argparse.Namespace) -> int:
    from atn_viz.sim import studies

    names = args.studies or list(studies.STUDIES)
    unknown = [n for n in names if n not in studies.STUDIES]
    if unknown:
        raise InputError(
            f"unknown study {unknown[0]!r}; known: {', '.join(studies.STUDIES)}", key="reproduce"
        )
    from atn_viz.viz.viewers import destinations

    where = destinations(args, None)
    check_outputs([(where.file, "--save")], [])
    for folder, key in ((args.plots, "--plots"), (args.rrd_dir, "--rrd-dir")):
        if folder is not None:
            make_folder(folder, key)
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
        print(to_json({"studies": out}))
    if runs and (where.file is not None or where.live):
        record_side_by_side(runs, where, "the thesis studies")
    return EXIT_OK


def _study_outputs(study: Any, plots: Path | None, rrd_dir: Path | None) -> None:
    """A study's figure (controlled studies) and one recording per run, where asked for."""
    if plots is not None and study.figure == "granularity":
        from atn_viz.viz.granularity_figure import granularity_figure

        title = study.table.splitlines()[0]
        png = plots / f"{study.figure}.png"
        write(png, lambda p: granularity_figure(study.data, p, title), [], "--plots")
    elif plots is not None and study.figure == "suspension":
        from atn_viz.viz.suspension_figure import suspension_figure

        title = study.table.splitlines()[0]
        png = plots / f"{study.figure}.png"
        braking = study.results[1]
        write(png, lambda p: suspension_figure(study.data, braking, p, title), [], "--plots")
    elif plots is not None and study.figure == "sampled":
        from atn_viz.viz.sampled_figure import sampled_figure

        title = study.table.splitlines()[0]
        png = plots / f"{study.figure}.png"
        write(png, lambda p: sampled_figure(study.data, study.results, p, title), [], "--plots")
    elif plots is not None and study.figure:
        from atn_viz.viz.plots import controlled_figure

        title = study.table.splitlines()[0]
        png = plots / f"{study.figure}.png"
        write(
            png, lambda p: controlled_figure(study.results, study.labels, p, title), [], "--plots"
        )
    if rrd_dir is not None:
        for result, scn in study.sources:
            write_run_recording(
                rrd_dir / f"{Path(scn.source).stem}.rrd", result, scn, [], "--rrd-dir"
            )
