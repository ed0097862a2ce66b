"""``atn-viz operate NETWORK``: a fleet on a network running planned profiles under
brick-wall headways and slot-reserved merges (docs/network.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from atn_viz.cli.common import (
    EXIT_OK,
    check_outputs,
    engine_option,
    finite_option,
    fleet_engine,
    is_network,
    num,
    progress_printer,
    to_json,
    write,
    write_run_recording,
)
from atn_viz.errors import InputError

HELP = "run a fleet on a network (docs/network.md)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("network", type=Path, help="a network file ([[link]] rows)")
    p.add_argument("--vehicles", type=int, default=10, help="fleet size (default 10)")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--demand", type=Path, metavar="TRIPS.csv", help="origin,destination,time_s")
    src.add_argument(
        "--trips-per-hour", type=float, metavar="R", help="random trips (default 120/h)"
    )
    p.add_argument("--duration-s", type=float, default=3600.0, help="default 3600 s")
    p.add_argument("--seed", type=int, default=1, help="random trips' seed (default 1)")
    p.add_argument(
        "--dispatch",
        default="nearest",
        metavar="POLICY",
        help="dispatch policy: nearest, dtp or sv (docs/network.md, default nearest)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--csv", type=Path, help="write one row per trip")
    p.add_argument("--rrd", type=Path, help="write the run's rerun recording")
    p.add_argument(
        "--ride",
        type=int,
        metavar="K",
        help="ride trip K (the K-th row of --csv) with full dynamics; with --rrd, F_ride.rrd",
    )
    engine_option(p)


def run(args: argparse.Namespace) -> int:
    from atn_viz.network.demand import shares
    from atn_viz.network.dispatch import policy
    from atn_viz.network.file import load_network
    from atn_viz.network.operate import Operation, operate, random_trips, read_demand

    if not 1 <= args.vehicles <= 2000:
        raise InputError(f"must be 1..2000, got {args.vehicles}", key="--vehicles")
    if not 0 < args.duration_s <= 86400:
        raise InputError(f"must be 0 to 86400 s, got {args.duration_s:g}", key="--duration-s")
    finite_option(args.trips_per_hour, 0.0, 1e5, "--trips-per-hour")
    if args.seed < 0:
        raise InputError(f"must be ≥ 0, got {args.seed}", key="--seed")
    if args.ride is not None and args.ride < 1:
        raise InputError(f"trips are numbered from 1, got {args.ride}", key="--ride")
    policy(args.dispatch)  # an unknown policy is one line naming --dispatch
    if not is_network(args.network):
        raise InputError("not a network file (it has no [[link]] rows)", str(args.network))
    net = load_network(args.network)
    inputs = [args.network, *((args.demand,) if args.demand else ())]
    check_outputs([(args.csv, "--csv"), (args.rrd, "--rrd")], inputs)
    pattern = None  # a table's own origin-destination shares; random demand is uniform
    if args.demand is not None:
        trips = read_demand(args.demand, net)
    else:
        rate = 120.0 if args.trips_per_hour is None else args.trips_per_hour
        trips = random_trips(net, rate, args.duration_s, args.seed)
        pattern = shares(list(net.stations), None)
    op = Operation.of(net, args.vehicles, args.duration_s, args.dispatch)
    log: list[Any] = []
    recorder = None
    if args.rrd is not None:
        from atn_viz.network.recording import Recorder

        recorder = Recorder(net, list(net.links))
    tracks = None
    if args.ride is not None:
        from atn_viz.network.ride import Tracks

        tracks = Tracks(list(net.links), trip=args.ride - 1)

    def on_step(t: float, vs: Any, waiting: Any) -> None:
        for listener in (recorder, tracks):
            if listener is not None:
                listener(t, vs, waiting)

    engine = fleet_engine(args)
    if engine == "compiled":
        from atn_viz.network import motion

        if not motion.is_cached():
            print(
                "compiling the fleet's motion loop for this machine (once, ~5 s; cached after)…",
                file=sys.stderr,
                flush=True,
            )
    out = operate(
        net,
        op,
        trips,
        progress_printer(),
        on_step=on_step,
        trip_log=log,
        engine=engine,
        pattern=pattern,
    )
    if tracks is not None:
        out["ride"] = _ride_trip(net, tracks, log, args, inputs)
    if recorder is not None:
        from atn_viz.network.recording import write_operate_recording

        write(args.rrd, lambda p: write_operate_recording(recorder, out, p, log), inputs, "--rrd")
        print(f"wrote {args.rrd}", file=sys.stderr)
    if args.csv is not None:
        from atn_viz.network.operate import write_trips_csv

        write(args.csv, lambda p: write_trips_csv(log, p), inputs, "--csv")
        print(f"wrote {args.csv} ({len(log)} trips)", file=sys.stderr)
    if args.json:
        print(to_json(out))
    else:
        print(
            f"{out['network']}: {out['vehicles']} vehicles, {out['duration_s']:g} s: "
            f"{out['trips_completed']} of {out['trips_requested']} trips; wait "
            f"{num(out['wait_time_mean_s'])} s mean, {num(out['wait_time_p95_s'])} s p95; "
            f"trip time ×{num(out['trip_time_ratio_mean'])} of unobstructed; smallest gap "
            f"{num(out['min_gap_ratio'])} × the safe one; merge delay "
            f"{num(out['merge_delay_mean_s'])} s mean, {out['merge_stops']} stops; "
            f"{out['emergency_brakings']} emergency brakings; the bound "
            f"{out['bound']['trips_per_hour']:.0f} trips/h ({out['bound']['limited_by']}); "
            f"{_comfort_words(out['comfort'])} "
            f"({out['wall_s']:.1f} s)"
        )
    return EXIT_OK


def _ride_trip(
    net: Any, tracks: Any, log: list[Any], args: argparse.Namespace, inputs: list[Path]
) -> dict[str, Any]:
    """``operate --ride K``: trip K with full dynamics (docs/network.md)."""
    from atn_viz.network.ride import ride_trip

    if args.ride > len(log):
        raise InputError(f"the run had {len(log)} trips, not {args.ride}", key="--ride")
    trip = log[args.ride - 1]
    result, scenario = ride_trip(net, tracks, trip, net.stations[trip["origin"]].dwell_s)
    if args.rrd is not None:
        path = args.rrd.with_name(args.rrd.stem + "_ride.rrd")
        write_run_recording(path, result, scenario, inputs, "--rrd")
        print(f"wrote {path}", file=sys.stderr)
    return {"trip": args.ride, **{k: trip[k] for k in ("origin", "destination")}, **result.metrics}


def _comfort_words(c: dict[str, Any]) -> str:
    """``operate``'s comfort in a phrase: EN 12299 N_MV and P_CT over the trips scored."""
    n_mv, p_ct = c["n_mv"], c["p_ct_standing_pct"]
    if n_mv is None or p_ct is None:
        return "no completed trip to score for comfort"
    return (
        f"N_MV {n_mv['mean']:.2f} mean ({n_mv['p95']:.2f} p95), P_CT standing "
        f"{p_ct['max']:.1f} % worst over {c['trips_scored']} trips"
    )
