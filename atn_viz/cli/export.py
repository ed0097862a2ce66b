"""``atn-viz export GUIDEWAY``: the beam swept along the frame as a mesh, and the station
table (docs/formats.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from atn_viz.cli.common import EXIT_OK, alignment_option, check_outputs, inputs_of, load, write
from atn_viz.errors import InputError

HELP = "beam mesh (.glb/.stl/.obj) or station table (.csv)"
ONE_BLAS_THREAD = True  # its matrices are small (atn_viz.cli.one_blas_thread)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("guideway", type=Path)
    alignment_option(p)
    p.add_argument("--mesh", type=Path, help="mesh file; format by extension")
    p.add_argument("--csv", type=Path, help="station table")
    p.add_argument("--step-m", type=float, default=1.0, help="station spacing (default 1 m)")
    p.add_argument("--section", choices=("box", "i_beam"), default="box", help="beam cross-section")


def run(args: argparse.Namespace) -> int:
    from atn_viz.io.stations import station_count

    if args.mesh is None and args.csv is None:
        raise InputError("give --mesh F.glb/.stl/.obj and/or --csv F", key="export")
    if args.mesh is not None:
        from atn_viz.io.mesh import check_mesh_path

        check_mesh_path(args.mesh)
    guideway = load(args.guideway, args.alignment)
    inputs = inputs_of(args.guideway, guideway)
    station_count(guideway, args.step_m, key="--step-m")  # before anything is written
    check_outputs([(args.csv, "--csv"), (args.mesh, "--mesh")], inputs)
    if args.csv is not None:
        from atn_viz.io.stations import write_station_csv

        rows = write(
            args.csv, lambda p: write_station_csv(guideway, p, args.step_m), inputs, "--csv"
        )
        print(f"wrote {args.csv} ({rows} stations)")
    if args.mesh is not None:
        from atn_viz.io.mesh import BeamSection, export_mesh

        section = BeamSection(kind=args.section)
        faces = write(
            args.mesh, lambda p: export_mesh(guideway, p, section, args.step_m), inputs, "--mesh"
        )
        print(f"wrote {args.mesh} ({faces} faces)")
    return EXIT_OK
