"""atn-viz benchmarks: ``python benchmarks/run.py [--json] [NAME ...]`` (FORMATS.md, "Benchmarks").

Each benchmark runs several times and reports the median; where a baseline applies it is
measured in the same process, and ``ratio`` is baseline / value (> 1: we are faster).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
GUIDEWAYS = ROOT / "guideways"

Result = dict[str, Any]
BENCHMARKS: dict[str, Callable[[int], Result]] = {}


def benchmark(name: str) -> Callable[[Callable[[int], Result]], Callable[[int], Result]]:
    def register(fn: Callable[[int], Result]) -> Callable[[int], Result]:
        BENCHMARKS[name] = fn
        return fn

    return register


def median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def result(value: float, unit: str, baseline: float | None, note: str) -> Result:
    ratio = baseline / value if baseline is not None and value > 0 else None
    return {"value": value, "unit": unit, "baseline": baseline, "ratio": ratio, "note": note}


@benchmark("frames_1e6")
def frames_1e6(repeats: int) -> Result:
    """Frames and derivatives at 1,000,000 stations of the demo loop (target ≤ 0.5 s)."""
    import numpy as np

    import atn_viz.geometry.guideway as gw
    from atn_viz.io.guideway_file import load_guideway

    g = load_guideway(GUIDEWAYS / "demo_loop.toml")
    s = np.linspace(0.0, g.length_m, 1_000_000)
    g.evaluate(s[:1000])  # warm the thread pool
    value = median_time(lambda: g.evaluate(s), repeats)
    # baseline: the same formulas as one whole-array numpy pass on one thread
    chunk = gw._CHUNK
    gw._CHUNK = s.size
    try:
        base = median_time(lambda: g.evaluate(s), repeats)
    finally:
        gw._CHUNK = chunk
    return result(
        value,
        "s",
        base,
        "target ≤ 0.5 s; baseline: one whole-array pass (no cache blocks, one thread)",
    )


@benchmark("validate_demo_cli")
def validate_demo_cli(repeats: int) -> Result:
    """``atn-viz validate`` on the demo loop, wall time including interpreter start-up."""
    cmd = [sys.executable, "-m", "atn_viz.cli", "validate", str(GUIDEWAYS / "demo_loop.toml")]

    def run() -> None:
        subprocess.run(cmd, check=True, capture_output=True)

    value = median_time(run, repeats)
    base = median_time(
        lambda: subprocess.run(
            [sys.executable, "-c", "import numpy, scipy"], check=True, capture_output=True
        ),
        repeats,
    )
    return result(
        value,
        "s",
        base,
        "target ≤ 1.5 s; baseline: bare `python -c 'import numpy, scipy'` start-up",
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument(
        "names", nargs="*", help=f"benchmarks to run (default all): {', '.join(BENCHMARKS)}"
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--repeats", type=int, default=5, help="runs per benchmark (median reported)")
    args = p.parse_args(argv)
    unknown = [n for n in args.names if n not in BENCHMARKS]
    if unknown:
        print(
            f"run.py: error: unknown benchmark {unknown[0]!r}; known: {', '.join(BENCHMARKS)}",
            file=sys.stderr,
        )
        return 2
    out: dict[str, Result] = {}
    for name in args.names or list(BENCHMARKS):
        if not args.json:
            print(f"running {name} …", file=sys.stderr, flush=True)
        out[name] = BENCHMARKS[name](args.repeats)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{'benchmark':<22}{'value':>12} {'unit':<6}{'baseline':>12}{'ratio':>8}  note")
        for name, r in out.items():
            base = "-" if r["baseline"] is None else f"{r['baseline']:.4g}"
            ratio = "-" if r["ratio"] is None else f"{r['ratio']:.2f}"
            print(f"{name:<22}{r['value']:>12.4g} {r['unit']:<6}{base:>12}{ratio:>8}  {r['note']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
