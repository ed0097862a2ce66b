"""``atn-viz fit POINTS.csv OUT.toml [--tolerance-m T] [--json]``: straights, arcs and
clothoids fitted to a surveyed point table, written as a segments guideway (docs/guideways.md,
"Fitting a point table")."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from atn_viz.cli.common import EXIT_CHECK_FAILED, EXIT_OK, check_outputs, finite_option, to_json

HELP = "fit straights, arcs and clothoids to a point table (CSV) and write the segments"

#: the loosest tolerance asked for: a survey's points are mm apart from the alignment, not metres
MAX_TOLERANCE_M = 1.0
MIN_TOLERANCE_M = 1e-9


def add_arguments(p: argparse.ArgumentParser) -> None:
    from atn_viz.tolerances import FIT_TOLERANCE_M as DEFAULT_TOLERANCE_M

    p.add_argument("points", type=Path, metavar="POINTS.csv", help="x_m, y_m, z_m [, s_m]")
    p.add_argument("output", type=Path, metavar="OUT", help="the guideway file (.toml)")
    p.add_argument(
        "--tolerance-m",
        type=float,
        default=DEFAULT_TOLERANCE_M,
        metavar="T",
        help=f"every point this close to the alignment (default {DEFAULT_TOLERANCE_M:g} m)",
    )
    p.add_argument("--json", action="store_true", help="print the fit as JSON")


def run(args: argparse.Namespace) -> int:
    from atn_viz.errors import InputError
    from atn_viz.geometry.fit import fit_points
    from atn_viz.io.guideway_file import read_point_csv
    from atn_viz.io.interchange import SUFFIXES, write_guideway

    finite_option(args.tolerance_m, MIN_TOLERANCE_M, MAX_TOLERANCE_M, "--tolerance-m", " m")
    if args.output.suffix.lower() not in SUFFIXES:
        raise InputError(
            f"unknown format {args.output.suffix or '(no suffix)'!r}: use {', '.join(SUFFIXES)}",
            str(args.output),
            "OUT",
        )
    check_outputs([(args.output, "OUT")], [args.points])
    source = str(args.points)
    points, _ = read_point_csv(args.points)
    started = time.perf_counter()
    fit = fit_points(points, tolerance_m=args.tolerance_m, source=source)
    took = time.perf_counter() - started
    try:
        guideway = fit.guideway(f"{args.points.stem} (fitted)")
    except InputError as exc:
        raise exc.located(source) from None
    write_guideway(guideway, args.output)
    report = fit_report(fit, args.tolerance_m)
    if args.json:
        print(to_json({"points": source, "output": str(args.output), **report}))
    else:
        print(format_fit(report, len(points), took))
        print(f"wrote {args.output}")
    return EXIT_OK if report["within_tolerance"] else EXIT_CHECK_FAILED


def fit_report(fit: Any, tolerance_m: float) -> dict[str, Any]:
    """The fit's JSON (docs/guideways.md): distances, segments, PVIs, curvature jumps."""
    segments = []
    for g, start in zip(fit.segments, fit.joints_m, strict=True):
        row: dict[str, Any] = {
            "kind": g.kind,
            "start_m": float(start),
            "length_m": g.length_m,
            "start_curvature_1pm": g.start_curvature_1pm,
            "end_curvature_1pm": g.end_curvature_1pm,
        }
        if g.kind == "arc":
            row["radius_m"] = 1.0 / abs(g.start_curvature_1pm)
        segments.append(row)
    return {
        "closed": fit.closed,
        "tolerance_m": tolerance_m,
        "max_distance_m": fit.max_distance_m,
        "max_horizontal_distance_m": float(fit.horizontal_offsets_m.max()),
        "max_vertical_distance_m": float(abs(fit.vertical_offsets_m).max()),
        "within_tolerance": fit.max_distance_m <= tolerance_m,
        "segments": segments,
        "pvi": [
            {"station_m": v.station_m, "elevation_m": v.elevation_m, "curve_m": v.curve_m}
            for v in fit.vertices[1:-1]
        ],
        "vertical_curve_kind": fit.vertical_curve_kind,
        "curvature_jumps": [
            {"station_m": j.station_m, "from_1pm": j.from_1pm, "to_1pm": j.to_1pm}
            for j in fit.jumps
        ],
    }


def format_fit(report: dict[str, Any], n_points: int, took_s: float) -> str:
    """The fit as the table the command prints."""
    closed = "closed" if report["closed"] else "open"
    lines = [
        f"{len(report['segments'])} segments through {n_points} points ({closed}, {took_s:.2f} s): "
        f"largest distance {report['max_distance_m']:.3g} m "
        f"(plan {report['max_horizontal_distance_m']:.3g}, "
        f"height {report['max_vertical_distance_m']:.3g}), tolerance {report['tolerance_m']:g} m"
        + ("" if report["within_tolerance"] else ": NOT within it"),
        f"{'kind':<10}{'start [m]':>12}{'length [m]':>14}{'radius [m]':>14}"
        f"{'κ start [1/m]':>15}{'κ end [1/m]':>15}",
    ]
    for g in report["segments"]:
        radius = f"{g['radius_m']:.6f}" if "radius_m" in g else "-"
        lines.append(
            f"{g['kind']:<10}{g['start_m']:>12.4f}{g['length_m']:>14.6f}{radius:>14}"
            f"{g['start_curvature_1pm']:>15.7g}{g['end_curvature_1pm']:>15.7g}"
        )
    pvis = report["pvi"]
    lines.append(
        f"vertical: {len(pvis)} PVIs ({report['vertical_curve_kind']} curves)"
        + "".join(
            f"; {v['station_m']:.3f} m at {v['elevation_m']:.4f} m, curve {v['curve_m']:.3f} m"
            for v in pvis[:6]
        )
        + (" …" if len(pvis) > 6 else "")
    )
    jumps = report["curvature_jumps"]
    if not jumps:
        lines.append("curvature jumps: none (every joint continuous in curvature)")
    for j in jumps:
        jump = f"{j['from_1pm']:.6g} → {j['to_1pm']:.6g} 1/m"
        lines.append(f"curvature jumps at {j['station_m']:.3f} m: {jump}")
    return "\n".join(lines)
