"""What a fleet run measured (docs/network.md, "Metrics"): ``operate --json``'s object, the
``--csv`` row of every trip, and the ride comfort the trips were scored for."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np

from atn_viz.network.comfort import TRIP_INDICES, TripSamples, summary, trip_comfort
from atn_viz.network.fleet import Fleet, Trip, Vehicle
from atn_viz.network.merges import MergeControl

#: ``operate --csv`` columns
TRIP_COLUMNS = (
    "origin",
    "destination",
    "request_s",
    "pickup_s",
    "dropoff_s",
    "vehicle",
    "wait_s",
    "ride_s",
    "unobstructed_s",
    "max_decel_mps2",
    "max_jerk_mps3",
    *TRIP_INDICES,
)


def results(
    fleet: Fleet,
    vs: list[Vehicle],
    demand: list[Trip],
    requested: int,
    samples: TripSamples,
    merges: MergeControl,
    entries: Any,
    stats: Any,
    trip_log: list[dict[str, Any]] | None,
) -> dict[str, Any]:
    """The run's metrics (``wall_s`` and ``bound`` are the caller's); rows into ``trip_log``."""
    net, op = fleet.net, fleet.op
    completed = [d for d in demand if d.dropoff_s is not None]
    for k in [k for k in samples.rows if demand[k].dropoff_s is None]:
        del samples.rows[k]  # still riding at the end: not a whole trip
    scores = trip_comfort(net, fleet.names, samples)
    waits = [d.pickup_s - d.request_s for d in demand if d.pickup_s is not None]
    unobstructed: dict[tuple[str, str], float | None] = {}
    ratios = []
    for d in completed:
        key = (d.origin, d.destination)
        if key not in unobstructed:
            unobstructed[key] = fleet.planned_time_s(*key)
        assert d.pickup_s is not None and d.dropoff_s is not None
        dwell = fleet.stations[d.origin].dwell_s  # boarding: the lone ride starts after it
        alone = unobstructed[key]
        if alone is not None:
            ratios.append((d.dropoff_s - d.pickup_s - dwell) / alone)
    if trip_log is not None:
        for n, d in enumerate(demand[:requested]):
            key = (d.origin, d.destination)
            ride = None
            if d.dropoff_s is not None and d.pickup_s is not None:
                ride = d.dropoff_s - d.pickup_s - fleet.stations[d.origin].dwell_s
            done = d.dropoff_s is not None
            trip_log.append(
                {
                    "origin": d.origin,
                    "destination": d.destination,
                    "request_s": d.request_s,
                    "pickup_s": d.pickup_s,
                    "dropoff_s": d.dropoff_s,
                    "vehicle": d.vehicle,
                    "wait_s": None if d.pickup_s is None else d.pickup_s - d.request_s,
                    "ride_s": ride,
                    "unobstructed_s": unobstructed.get(key),
                    "max_decel_mps2": d.max_decel_mps2 if done else None,
                    "max_jerk_mps3": d.max_jerk_mps3 if done else None,
                    **{k: scores[n][k] if n in scores else None for k in TRIP_INDICES},
                }
            )
    hours = op.duration_s / 3600.0
    min_ratio, emergencies = float(stats[0]), int(stats[1])
    if min_ratio < 1.0 - 1e-9:
        raise AssertionError(f"a gap fell below the safe gap (ratio {min_ratio:.6f})")
    delays = [x for d in merges.delays.values() for x in d]
    return {
        "network": net.name,
        "vehicles": op.vehicles,
        "duration_s": op.duration_s,
        "dispatch": op.dispatch,
        "trips_requested": requested,
        "trips_completed": len(completed),
        "wait_time_mean_s": float(np.mean(waits)) if waits else None,
        "wait_time_p95_s": float(np.percentile(waits, 95)) if waits else None,
        "trip_time_ratio_mean": float(np.mean(ratios)) if ratios else None,
        "min_gap_ratio": None if math.isinf(min_ratio) else float(min_ratio),
        "merge_delay_mean_s": float(np.mean(delays)) if delays else 0.0,
        "merge_stops": int(sum(merges.stops.values())),
        "merges": {
            fleet.merges[m].name: {
                "vehicles_per_hour": len(d) / hours,
                "delay_mean_s": float(np.mean(d)) if d else 0.0,
                "stops": merges.stops[m],
            }
            for m, d in merges.delays.items()
        },
        "emergency_brakings": emergencies,
        "trips_on_plan": fleet.on_plan,
        "empty_km": float(sum(v.empty_m for v in vs) / 1000.0),
        "carrying_km": float(sum(v.carrying_m for v in vs) / 1000.0),
        "comfort": summary(scores),
        "vehicle_utilisation": float(np.mean([v.busy_s for v in vs]) / op.duration_s),
        "links": {
            n: {"vehicles_per_hour": float(entries[i] / hours)} for i, n in enumerate(fleet.names)
        },
    }


def write_trips_csv(rows: list[dict[str, Any]], path: Any) -> None:
    """One row per requested trip (empty cells where it was not picked up or set down)."""
    with Path(path).open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(TRIP_COLUMNS)
        for r in rows:
            w.writerow(
                [
                    "" if r[k] is None else (f"{r[k]:.3f}" if isinstance(r[k], float) else r[k])
                    for k in TRIP_COLUMNS
                ]
            )
