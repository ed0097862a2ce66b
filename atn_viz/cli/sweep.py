"""``atn-viz sweep SWEEP``: every combination of a sweep file's parameters, locally or on
Dask (docs/scenarios.md); a sweep whose ``base`` is a network is a capacity sweep
(docs/network.md)."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from atn_viz.cli.common import (
    EXIT_OK,
    check_outputs,
    engine_option,
    fleet_engine,
    is_network,
    live_viewers,
    png_option,
    record_side_by_side,
    say_if_compiling,
    write,
)
from atn_viz.errors import InputError
from atn_viz.io.fields import file_problem

HELP = "run every combination of a sweep file's parameters"
#: local worker processes at most (each is a Python process of ~100 MB)
MAX_WORKERS = 1024
RECORDS = True


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("sweep", type=Path)
    p.add_argument("--workers", type=int, default=1, help="local processes (default 1)")
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="a Dask distributed scheduler, tcp://host:port"
    )
    p.add_argument(
        "--out", type=Path, default=Path("sweep.csv"), help="F.csv or F.parquet (default sweep.csv)"
    )
    p.add_argument("--resume", action="store_true", help="skip the runs already in --out")
    p.add_argument("--rrd", type=Path, help="record the --keep best and worst runs side by side")
    p.add_argument("--keep", type=int, default=3, help="runs kept from each end (default 3)")
    p.add_argument(
        "--by", default="max_tracking_error_m", help="the metric that ranks them (lower is better)"
    )
    p.add_argument(
        "--plot", type=Path, metavar="F.png", help="a network sweep: draw the capacity curve"
    )
    engine_option(p)


def run(args: argparse.Namespace) -> int:
    from atn_viz.sim.sweep import check_rank_metric, load_sweep, run_sweep
    from atn_viz.viz.viewers import destinations

    if not 1 <= args.workers <= MAX_WORKERS:
        raise InputError(f"must be 1..{MAX_WORKERS}, got {args.workers:.6g}", key="--workers")
    if args.keep < 1:
        raise InputError(f"must be ≥ 1, got {args.keep}", key="--keep")
    why = file_problem(args.sweep)
    if why:
        raise InputError(f"file {why}", str(args.sweep))
    base = _network_sweep_base(args.sweep)
    if base is not None:
        return _capacity_sweep(args, base)
    if args.plot is not None:
        raise InputError("only a network sweep draws a capacity curve", key="--plot")
    check_rank_metric(args.by)
    where = destinations(args, args.rrd)
    check_outputs([(where.file, "--rrd"), (args.out, "--out")], [args.sweep])
    sweep = load_sweep(args.sweep)
    say_if_compiling(fleet_engine(args))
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

    live = live_viewers(where, f"sweep {args.sweep.stem}")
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
    ids = {int(row["run_id"]) for _, row in chosen}
    params = {i: p for i, p in sweep.runs() if i in ids}  # not a million dicts: the kept ones
    runs = []
    for label, row in chosen:
        scn, cg = scenario_for(str(sweep.base), params[int(row["run_id"])])
        runs.append((label, Simulation(scn, cg, engine=args.engine).run(), scn))
    if runs:
        record_side_by_side(
            runs, replace(where, connect=None, serve=False, stdout=False, spawn=False), args.by
        )


def _network_sweep_base(path: Path) -> Path | None:
    """The network a sweep file's ``base`` names, if it names a network."""
    from atn_viz.io.fields import read_toml

    data = read_toml(path)
    base = data.get("base") if isinstance(data, dict) else None
    if isinstance(base, str) and is_network(path.parent / base):
        return path.parent / base
    return None


def _capacity_sweep(args: argparse.Namespace, base: Path) -> int:
    from atn_viz.io.fields import Fields, read_toml
    from atn_viz.network.capacity import (
        knee,
        load_capacity_sweep,
        plot_capacity,
        run_capacity_sweep,
    )
    from atn_viz.network.file import load_network

    if args.resume:
        raise InputError("a network's capacity sweep cannot resume (it reruns)", key="--resume")
    if args.rrd is not None:
        raise InputError("a network sweep has no recording; run operate --rrd", key="--rrd")
    png_option(args.plot)
    top = Fields(read_toml(args.sweep), str(args.sweep))
    top.take_str("base")
    sweep = load_capacity_sweep(top, base)
    net = load_network(base)  # a broken network is one line now, not a row per run
    inputs = [args.sweep, base]
    check_outputs([(args.out, "--out"), (args.plot, "--plot")], inputs)
    t0 = time.perf_counter()

    def progress(done: int, total: int) -> None:
        print(f"  sweep: {done}/{total} runs", file=sys.stderr, flush=True)

    rows = run_capacity_sweep(
        sweep, args.out, args.workers, progress, args.scheduler, fleet_engine(args)
    )
    print(f"{len(rows)} runs in {time.perf_counter() - t0:.1f} s; rows in {args.out}")
    for n in sweep.vehicles:
        k = knee(rows, n)
        bound = next(r["bound_trips_per_hour"] for r in rows if r["vehicles"] == n)
        share = f" ({k / bound:.0%} of the bound, {bound:.0f})" if k else ""
        print(
            f"  {n} vehicles: "
            + (
                f"saturates at {k:g} trips/h{share}"
                if k
                else f"no knee in range (bound {bound:.0f})"
            )
        )
    if args.plot is not None:
        write(
            args.plot, lambda p: plot_capacity(rows, p, f"{net.name}: capacity"), inputs, "--plot"
        )
        print(f"wrote {args.plot}", file=sys.stderr)
    return EXIT_OK
