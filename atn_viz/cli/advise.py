"""``atn-viz advise GUIDEWAY``: per curve, the radius and spiral a speed needs, the time the
curve costs and the change that saves most (docs/planning.md)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from atn_viz.cli.common import EXIT_OK, alignment_option, finite_option, load, to_json

HELP = "per curve: the radius and spiral for a speed, the time it costs, a fix"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("guideway", type=Path, help="a guideway: .toml, .ifc, .xml")
    alignment_option(p)
    p.add_argument("--speed", type=float, metavar="V", help="m/s (default: line speed)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    from atn_viz.io.fields import read_toml
    from atn_viz.planning.advice import advise, format_advice

    finite_option(args.speed, 0.01, 1000.0, "--speed", " m/s")
    guideway = load(args.guideway, args.alignment)
    document = read_toml(args.guideway) if args.guideway.suffix.lower() == ".toml" else None
    t0 = time.perf_counter()
    out = advise(guideway, document, args.speed)
    out["wall_s"] = time.perf_counter() - t0
    print(to_json(out) if args.json else format_advice(out))
    return EXIT_OK
